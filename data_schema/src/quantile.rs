//! The one quantile definition of every figure Tipiano prints or stores.

/// The `q`-quantile of `sorted` (ascending, no NaN), interpolating linearly between the two
/// nearest ranks: rank `q · (n − 1)`, counted from 0. This is numpy's default
/// (`numpy.quantile(…, method="linear")`), pandas' `Series.quantile` and R's type 7, so a
/// figure can be checked with any of them. `None` for no values.
///
/// ```
/// use data_schema::quantile::quantile;
/// assert_eq!(quantile(&[1.0, 2.0, 4.0, 8.0], 0.5), Some(3.0));
/// assert_eq!(quantile(&[1.0, 2.0, 4.0, 8.0], 0.25), Some(1.75));
/// assert_eq!(quantile(&[], 0.5), None);
/// ```
///
/// # Panics
/// If `q` is outside `0..=1`.
pub fn quantile(sorted: &[f64], q: f64) -> Option<f64> {
    assert!((0.0..=1.0).contains(&q), "quantile {q} outside 0..=1");
    let n = sorted.len();
    if n == 0 {
        return None;
    }
    let rank = q * (n - 1) as f64;
    let (lo, frac) = (rank.floor() as usize, rank - rank.floor());
    let hi = (lo + 1).min(n - 1);
    Some(sorted[lo] + (sorted[hi] - sorted[lo]) * frac)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numpy_linear_quantiles_of_a_small_sample() {
        // numpy.quantile([3, 1, 4, 1, 5, 9, 2, 6], [0, .05, .25, .5, .75, .95, 1]) →
        // [1. 1. 1.75 3.5 5.25 7.95 9.]
        let mut v = [3.0, 1.0, 4.0, 1.0, 5.0, 9.0, 2.0, 6.0];
        v.sort_by(f64::total_cmp);
        for (q, expected) in [
            (0.0, 1.0),
            (0.05, 1.0),
            (0.25, 1.75),
            (0.5, 3.5),
            (0.75, 5.25),
            (0.95, 7.95),
            (1.0, 9.0),
        ] {
            let got = quantile(&v, q).unwrap();
            assert!((got - expected).abs() < 1e-12, "q {q}: {got} vs {expected}");
        }
        assert_eq!(quantile(&[2.5], 0.95), Some(2.5));
    }
}
