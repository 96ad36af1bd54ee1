//! Small statistics over samples: nearest-rank percentiles, RMS, horizontal distances.

use serde::Serialize;

/// Median, 99th percentile and maximum of a quantity, s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Spread {
    /// Median (nearest rank), s.
    pub median_s: f64,
    /// 99th percentile (nearest rank), s.
    pub p99_s: f64,
    /// Maximum, s.
    pub max_s: f64,
    /// Values the figures are over.
    pub count: usize,
}

impl Spread {
    /// The spread of `values` (NaN ignored); `None` when there is none.
    pub fn of(values: impl IntoIterator<Item = f64>) -> Option<Self> {
        let mut v: Vec<f64> = values.into_iter().filter(|x| !x.is_nan()).collect();
        if v.is_empty() {
            return None;
        }
        v.sort_by(f64::total_cmp);
        Some(Self { median_s: nearest_rank(&v, 0.5), p99_s: nearest_rank(&v, 0.99), max_s: v[v.len() - 1], count: v.len() })
    }
}

/// The `p` quantile of sorted, non-empty `v` by nearest rank (the smallest value with at least
/// a fraction `p` of the values at or below it).
fn nearest_rank(v: &[f64], p: f64) -> f64 {
    let rank = (p * v.len() as f64).ceil() as usize;
    v[rank.clamp(1, v.len()) - 1]
}

/// Root mean square of `values` (non-finite ignored); `None` when there is none.
pub fn rms(values: impl IntoIterator<Item = f64>) -> Option<f64> {
    let (sum, n) = values.into_iter().filter(|x| x.is_finite()).fold((0.0, 0usize), |(s, n), x| (s + x * x, n + 1));
    (n > 0).then(|| (sum / n as f64).sqrt())
}

/// Horizontal distance between two points, m.
pub fn horizontal(a: [f64; 3], b: [f64; 3]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spread_is_by_nearest_rank_and_ignores_nan() {
        let s = Spread::of((1..=200).map(f64::from).chain([f64::NAN])).unwrap();
        assert_eq!((s.median_s, s.p99_s, s.max_s, s.count), (100.0, 198.0, 200.0, 200));
        assert_eq!(Spread::of([]), None);
        assert_eq!(Spread::of([f64::NAN]), None);
    }

    #[test]
    fn rms_of_a_constant_is_its_magnitude() {
        assert_eq!(rms([-3.0, 3.0, 3.0, f64::INFINITY]), Some(3.0));
        assert_eq!(rms([]), None);
    }
}
