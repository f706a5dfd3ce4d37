//! Small statistics: mean, sample standard deviation, the two-tailed paired t-test.
//!
//! Student's t distribution is `statrs`'s. It replaced a hand-written one (a Lanczos `ln Γ` and
//! the Numerical Recipes continued fraction of the incomplete beta function) after reproducing it
//! to 2e-13 (absolute) over t in [0, 20) at 1 to 99 degrees of freedom, and the values of the test below to
//! 1e-9 (they are exact to 20 digits, from mpmath's regularized incomplete beta). One of the old
//! test's tabulated values was wrong (0.004 247 for t = 3, 49 degrees of freedom, the true value
//! being 0.004 235 9) and had passed only under its 2e-5 tolerance. The mean and the standard
//! deviation stay ours: they define the empty and one-value cases (0) the reports rely on.

use statrs::distribution::{ContinuousCDF, StudentsT};

/// Mean (0 for no data).
pub fn mean(x: &[f64]) -> f64 {
    if x.is_empty() { 0.0 } else { x.iter().sum::<f64>() / x.len() as f64 }
}

/// Sample standard deviation (n − 1; 0 for fewer than two values).
pub fn sd(x: &[f64]) -> f64 {
    if x.len() < 2 {
        return 0.0;
    }
    let m = mean(x);
    (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (x.len() - 1) as f64).sqrt()
}

/// Two-tailed p-value of Student's paired t-test of `a` against `b` (equal lengths).
/// Identical samples give 1; a constant non-zero difference gives 0.
pub fn paired_t_test_p(a: &[f64], b: &[f64]) -> f64 {
    let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    let n = d.len();
    if n < 2 {
        return 1.0;
    }
    let (m, s) = (mean(&d), sd(&d));
    if s == 0.0 {
        return if m == 0.0 { 1.0 } else { 0.0 };
    }
    let t = m / (s / (n as f64).sqrt());
    student_t_two_tailed(t, (n - 1) as f64)
}

/// `P(|T| ≥ |t|)` for Student's t with `df` > 0 degrees of freedom (NaN for other `df`).
pub fn student_t_two_tailed(t: f64, df: f64) -> f64 {
    match StudentsT::new(0.0, 1.0, df) {
        Ok(dist) => 2.0 * dist.sf(t.abs()),
        Err(_) => f64::NAN,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn student_t_matches_tables() {
        // 2·P(T ≥ t) = I_{df/(df+t²)}(df/2, 1/2), from mpmath's `betainc(..., regularized=True)`
        // at 30 digits.
        let cases = [
            (2.0, 10.0, 0.073_388_034_770_740_37),
            (2.228_139, 10.0, 0.049_999_987_452_882_56),
            (3.0, 49.0, 0.004_235_896_230_144_585),
            (-3.0, 49.0, 0.004_235_896_230_144_585),
            (3.0, 48.0, 0.004_271_662_244_184_464),
            (1.0, 1.0, 0.5),
            (0.0, 5.0, 1.0),
        ];
        for (t, df, p) in cases {
            let got = student_t_two_tailed(t, df);
            assert!((got - p).abs() < 1e-9, "t={t} df={df}: {got} vs {p}");
        }
        assert_eq!(student_t_two_tailed(f64::INFINITY, 10.0), 0.0);
        assert!(student_t_two_tailed(1.0, 0.0).is_nan());
    }

    #[test]
    fn paired_test_sees_a_consistent_shift_and_not_noise() {
        let a: Vec<f64> = (0..30).map(|i| 20.0 + (i % 7) as f64).collect();
        let b: Vec<f64> = a.iter().enumerate().map(|(i, x)| x - 3.0 + (i % 3) as f64 * 0.5).collect();
        assert!(paired_t_test_p(&a, &b) < 1e-6);
        assert_eq!(paired_t_test_p(&a, &a), 1.0);
        let c: Vec<f64> = a.iter().enumerate().map(|(i, x)| x + if i % 2 == 0 { 1.0 } else { -1.0 }).collect();
        assert!(paired_t_test_p(&a, &c) > 0.5);
    }

    #[test]
    fn moments() {
        assert_eq!(mean(&[1.0, 2.0, 3.0]), 2.0);
        assert!((sd(&[2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0]) - 2.138_089_935).abs() < 1e-6);
        assert_eq!(sd(&[1.0]), 0.0);
    }
}
