//! Statistics across pieces: mean, standard deviation, 95 % confidence intervals from the t
//! distribution, and the paired t-test between two methods on the same pieces.

use statrs::distribution::{ContinuousCDF, StudentsT};

/// Mean ± sd and 95 % confidence interval of per-piece values.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Summary {
    /// Number of values.
    pub n: usize,
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (n − 1); 0 for a single value.
    pub sd: f64,
    /// Lower end of the 95 % confidence interval of the mean (equals the mean for n = 1).
    pub ci_low: f64,
    /// Upper end.
    pub ci_high: f64,
}

/// Summarises `values`; `None` when there are none.
pub fn summarize(values: &[f64]) -> Option<Summary> {
    let n = values.len();
    if n == 0 {
        return None;
    }
    let mean = values.iter().sum::<f64>() / n as f64;
    if n == 1 {
        return Some(Summary {
            n,
            mean,
            sd: 0.0,
            ci_low: mean,
            ci_high: mean,
        });
    }
    let sd = (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
    let half = t_quantile(0.975, (n - 1) as f64) * sd / (n as f64).sqrt();
    Some(Summary {
        n,
        mean,
        sd,
        ci_low: mean - half,
        ci_high: mean + half,
    })
}

/// The paired t-test of `a` against `b` (same pieces, same order).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct PairedTest {
    /// Pairs.
    pub n: usize,
    /// Mean of a − b.
    pub mean_difference: f64,
    /// Its 95 % confidence interval.
    pub ci_low: f64,
    /// Upper end.
    pub ci_high: f64,
    /// t statistic.
    pub t: f64,
    /// Degrees of freedom (n − 1).
    pub dof: f64,
    /// Two-sided p-value.
    pub p_value: f64,
}

/// Paired t-test; `None` with fewer than two pairs, lengths that differ, or differences that
/// are all equal (no variance: t is undefined).
pub fn paired_t_test(a: &[f64], b: &[f64]) -> Option<PairedTest> {
    if a.len() != b.len() || a.len() < 2 {
        return None;
    }
    let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    let s = summarize(&d)?;
    if s.sd == 0.0 {
        return None;
    }
    let dof = (s.n - 1) as f64;
    let t = s.mean / (s.sd / (s.n as f64).sqrt());
    let dist = StudentsT::new(0.0, 1.0, dof).ok()?;
    let p_value = 2.0 * (1.0 - dist.cdf(t.abs()));
    Some(PairedTest {
        n: s.n,
        mean_difference: s.mean,
        ci_low: s.ci_low,
        ci_high: s.ci_high,
        t,
        dof,
        p_value,
    })
}

fn t_quantile(p: f64, dof: f64) -> f64 {
    StudentsT::new(0.0, 1.0, dof)
        .expect("positive degrees of freedom")
        .inverse_cdf(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summary_matches_a_hand_computed_interval() {
        // Mean 3, sd sqrt(2.5); t(0.975, 4) = 2.776445; half-width 2.776445 · 1.581139 / 2.236068.
        let s = summarize(&[1.0, 2.0, 3.0, 4.0, 5.0]).unwrap();
        assert_eq!((s.n, s.mean), (5, 3.0));
        assert!((s.sd - 2.5f64.sqrt()).abs() < 1e-12);
        assert!((s.ci_high - (3.0 + 1.963243)).abs() < 1e-5, "{}", s.ci_high);
        assert!(summarize(&[]).is_none());
        assert_eq!(summarize(&[0.7]).unwrap().ci_low, 0.7);
    }

    #[test]
    fn paired_test_matches_a_hand_computed_case() {
        // d = [1, 2, 3, 4]: mean 2.5, sd 1.290994, t = 2.5 / (1.290994 / 2) = 3.872983, dof 3,
        // two-sided p = 0.030466 (t-table).
        let a = [2.0, 4.0, 6.0, 8.0];
        let b = [1.0, 2.0, 3.0, 4.0];
        let t = paired_t_test(&a, &b).unwrap();
        assert!((t.t - 3.872983).abs() < 1e-5, "{}", t.t);
        assert!((t.p_value - 0.030466).abs() < 1e-4, "{}", t.p_value);
        assert!(
            paired_t_test(&a, &a).is_none(),
            "no variance in the differences"
        );
        assert!(paired_t_test(&a[..1], &b[..1]).is_none());
    }
}
