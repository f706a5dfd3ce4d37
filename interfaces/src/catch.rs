//! The catch geometry of the linear world: when the robot has caught the target. The world
//! decides a catch with it and the reward follows from that catch, so it lives here, in the
//! contract both sides read, rather than in either stage.

/// Whether the robot caught the target while moving from `before_cm` to `after_cm`: it ends
/// within `radius_cm` (paper: δ = 0.007 m), or it passed over the target within the cycle.
pub fn caught(before_cm: f32, after_cm: f32, target_cm: f32, radius_cm: f32) -> bool {
    if (after_cm - target_cm).abs() < radius_cm {
        return true;
    }
    let (b, a) = (before_cm - target_cm, after_cm - target_cm);
    (b < 0.0 && a > 0.0) || (b > 0.0 && a < 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn catch_within_radius_or_by_passing_over() {
        assert!(caught(10.0, 20.3, 20.9, 0.7));
        assert!(!caught(10.0, 20.1, 20.9, 0.7));
        assert!(caught(10.0, 25.0, 20.9, 0.7), "passed over moving right");
        assert!(caught(30.0, 15.0, 20.9, 0.7), "passed over moving left");
        assert!(!caught(30.0, 25.0, 20.9, 0.7));
        assert!(caught(20.9, 20.9, 20.9, 0.7), "standing on it");
    }
}
