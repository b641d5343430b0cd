//! The statistics every report shares: one z-value, one interval estimator.
//!
//! Intervals are normal approximations, `estimate ± Z95 · standard error`: the tables' cells
//! use the pooled SD of a cell's episodes over √n ([`half_width`]); the claims use the
//! standard error of a paired-by-seed difference (`crate::claims`).

/// The two-sided 95% quantile of the standard normal distribution.
pub const Z95: f64 = 1.96;

/// The half width of the 95% interval of a mean with standard deviation `sd` over `n`
/// independent draws (`n` of 0 counts as 1).
pub fn half_width(sd: f64, n: usize) -> f64 {
    Z95 * sd / (n.max(1) as f64).sqrt()
}

/// The half width of the 95% interval of the mean of `m` independent means, given each one's
/// variance `se_i²`: `Z95 · √(Σ se_i²) / m`.
pub fn half_width_of_mean(variances: impl IntoIterator<Item = f64>) -> f64 {
    let (mut var, mut m) = (0.0, 0usize);
    for v in variances {
        var += v;
        m += 1;
    }
    Z95 * var.sqrt() / m.max(1) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_half_width_of_one_mean_is_z_times_the_standard_error() {
        assert_eq!(half_width(10.0, 4), 1.96 * 5.0);
        assert_eq!(half_width(10.0, 0), 1.96 * 10.0);
    }

    #[test]
    fn the_mean_of_two_equal_means_halves_the_summed_variance() {
        let h = half_width_of_mean([9.0, 16.0]);
        assert!((h - 1.96 * 5.0 / 2.0).abs() < 1e-12, "{h}");
    }
}
