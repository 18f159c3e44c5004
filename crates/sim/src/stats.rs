//! Statistics of a study over road realisations: the mean, the Student-t confidence interval of
//! the mean, and paired differences (common random numbers: two tire sets on the same roads).
//! The t quantile comes from `statrs` (exact to double precision, where a printed table is
//! rounded to three decimals).

use statrs::distribution::{ContinuousCDF, StudentsT};

/// Two-sided `level` (e.g. 0.95) Student-t quantile for `dof` degrees of freedom; NaN for
/// dof = 0 or a level outside (0, 1).
pub fn t_quantile(level: f64, dof: usize) -> f64 {
    if dof == 0 || !(level > 0.0 && level < 1.0) {
        return f64::NAN;
    }
    match StudentsT::new(0.0, 1.0, dof as f64) {
        Ok(t) => t.inverse_cdf(0.5 + 0.5 * level),
        Err(_) => f64::NAN,
    }
}

/// Mean and 95 % confidence half-width of the mean of `x` (Student t with n − 1 degrees of
/// freedom; NaN half-width for fewer than 2 values, NaN mean for none).
pub fn mean_ci95(x: &[f64]) -> (f64, f64) {
    let n = x.len();
    let m = x.iter().sum::<f64>() / n as f64;
    if n < 2 {
        return (m, f64::NAN);
    }
    let var = x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1) as f64;
    (m, t_quantile(0.95, n - 1) * (var / n as f64).sqrt())
}

/// Paired relative differences in percent, `100·(a_i/b_i − 1)`, and their mean ± 95 % CI: the
/// comparison of two tire sets over the same road realisations.
pub fn paired_relative_difference_pct(a: &[f64], b: &[f64]) -> (Vec<f64>, (f64, f64)) {
    let d: Vec<f64> = a
        .iter()
        .zip(b)
        .map(|(a, b)| 100.0 * (a / b - 1.0))
        .collect();
    let ci = mean_ci95(&d);
    (d, ci)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn t_quantiles_match_published_values() {
        // Two-sided 95 % Student-t quantiles (e.g. NIST/SEMATECH e-Handbook, Table 1.4.2.3):
        // dof 1: 12.706, 2: 4.303, 4: 2.776, 10: 2.228, 30: 2.042; ∞ → 1.960.
        for (dof, t) in [
            (1, 12.706),
            (2, 4.303),
            (4, 2.776),
            (10, 2.228),
            (30, 2.042),
        ] {
            assert_relative_eq!(t_quantile(0.95, dof), t, max_relative = 2e-4);
        }
        assert_relative_eq!(t_quantile(0.95, 100_000), 1.95997, max_relative = 1e-4);
        // dof 1 is the Cauchy distribution: tan(π·0.475) exactly.
        assert_relative_eq!(
            t_quantile(0.95, 1),
            (std::f64::consts::PI * 0.475).tan(),
            max_relative = 1e-9
        );
        assert!(t_quantile(0.95, 0).is_nan());
    }

    #[test]
    fn mean_and_ci_of_known_samples() {
        // 1, 2, 3: mean 2, s = 1, CI = t(2)·1/√3 = 4.302653·0.577350 = 2.484138.
        let (m, c) = mean_ci95(&[1.0, 2.0, 3.0]);
        assert_relative_eq!(m, 2.0);
        assert_relative_eq!(c, 2.484138, max_relative = 1e-6);
        let (m, c) = mean_ci95(&[5.0]);
        assert_eq!(m, 5.0);
        assert!(c.is_nan());
    }

    #[test]
    fn paired_differences_remove_the_common_scatter() {
        // b scatters a lot between realisations; a is always 10 % above it.
        let b = [0.3, 0.5, 0.9, 0.4];
        let a: Vec<f64> = b.iter().map(|x| 1.1 * x).collect();
        let (d, (m, c)) = paired_relative_difference_pct(&a, &b);
        assert_eq!(d.len(), 4);
        assert_relative_eq!(m, 10.0, max_relative = 1e-12);
        assert!(c < 1e-9, "{c}");
        // Unpaired, the CI of either mean is large.
        assert!(mean_ci95(&b).1 > 0.2);
    }
}

/// Kendall's rank correlation τ-b of two paired samples (ties handled as in τ-b): +1 for the
/// same order, −1 for the reverse; NaN for fewer than 2 pairs or a constant sample.
pub fn kendall_tau_b(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len().min(y.len());
    let (mut concordant, mut discordant, mut ties_x, mut ties_y) = (0i64, 0i64, 0i64, 0i64);
    for i in 0..n {
        for j in i + 1..n {
            let dx = (x[i] - x[j]).signum() * f64::from(x[i] != x[j]);
            let dy = (y[i] - y[j]).signum() * f64::from(y[i] != y[j]);
            match (dx == 0.0, dy == 0.0) {
                (true, true) => {}
                (true, false) => ties_x += 1,
                (false, true) => ties_y += 1,
                (false, false) if dx == dy => concordant += 1,
                (false, false) => discordant += 1,
            }
        }
    }
    let n0 = (concordant + discordant + ties_x) as f64;
    let n1 = (concordant + discordant + ties_y) as f64;
    if n0 == 0.0 || n1 == 0.0 {
        return f64::NAN;
    }
    (concordant - discordant) as f64 / (n0 * n1).sqrt()
}

#[cfg(test)]
mod kendall_tests {
    use super::*;

    #[test]
    fn tau_of_known_orders() {
        let a = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(kendall_tau_b(&a, &a), 1.0);
        let r = [5.0, 4.0, 3.0, 2.0, 1.0];
        assert_eq!(kendall_tau_b(&a, &r), -1.0);
        // One adjacent swap among 5: (10 − 2·1)/10 = 0.8.
        assert!((kendall_tau_b(&a, &[2.0, 1.0, 3.0, 4.0, 5.0]) - 0.8).abs() < 1e-12);
        // τ-b with a tie (scipy.stats.kendalltau([1,2,3,4], [1,2,2,3]) = 0.9128709291752769).
        let t = kendall_tau_b(&[1.0, 2.0, 3.0, 4.0], &[1.0, 2.0, 2.0, 3.0]);
        assert!((t - 0.912_870_929_175_276_9).abs() < 1e-12, "{t}");
        assert!(kendall_tau_b(&[1.0], &[1.0]).is_nan());
    }
}
