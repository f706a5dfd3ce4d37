//! Range checks of configuration values whose errors name the value: `[motor] max_speed_cm_s
//! must be a finite number >= 0, got -3` rather than the whole section.

/// `x` is finite and at least `min`; else an error naming `name`.
pub fn at_least(name: &str, x: f32, min: f32) -> Result<(), String> {
    if x.is_finite() && x >= min { Ok(()) } else { Err(format!("{name} must be a finite number >= {min}, got {x}")) }
}

/// `x` is finite and above `min`; else an error naming `name`.
pub fn above(name: &str, x: f32, min: f32) -> Result<(), String> {
    if x.is_finite() && x > min { Ok(()) } else { Err(format!("{name} must be a finite number > {min}, got {x}")) }
}

/// `x` is finite; else an error naming `name`.
pub fn finite(name: &str, x: f32) -> Result<(), String> {
    if x.is_finite() { Ok(()) } else { Err(format!("{name} must be a finite number, got {x}")) }
}

/// `x` is finite and above the value called `than` (`min`); else an error naming both.
pub fn above_other(name: &str, x: f32, than: &str, min: f32) -> Result<(), String> {
    if x.is_finite() && x > min {
        Ok(())
    } else {
        Err(format!("{name} must be a finite number above {than} ({min}), got {x}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_check_names_the_value_and_refuses_what_is_not_a_finite_number_in_range() {
        assert!(at_least("a", 0.0, 0.0).is_ok());
        assert!(above("a", 1e-9, 0.0).is_ok());
        assert!(finite("a", -1e30).is_ok());
        assert!(above_other("a", 3.0, "b", 2.0).is_ok());
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY, -1.0] {
            let e = at_least("[motor] max_speed_cm_s", bad, 0.0).expect_err("refused");
            assert!(e.starts_with("[motor] max_speed_cm_s must be a finite number >= 0, got "), "{e}");
            assert!(above("x", bad, 0.0).is_err());
            assert!(above_other("x", bad, "y", 0.0).is_err());
        }
        assert!(above("x", 0.0, 0.0).is_err());
        assert_eq!(above_other("a", 2.0, "b", 2.0).expect_err("equal"), "a must be a finite number above b (2), got 2");
        for bad in [f32::NAN, f32::INFINITY] {
            assert!(finite("x", bad).is_err());
        }
    }
}
