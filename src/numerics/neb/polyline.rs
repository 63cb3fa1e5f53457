//! The band as a polyline in a metric: the straight band between two points,
//! its neighbour distances and their spacing ratio, and points at equal
//! arclength along it.

use crate::numerics::metric::Metric;
use crate::numerics::vector::axpy;

/// The linear interpolation with `images` movable images between `a` and `b`.
pub fn interpolate(a: &[f64], b: &[f64], images: usize) -> Vec<Vec<f64>> {
    (0..images + 2)
        .map(|i| axpy(a, i as f64 / (images + 1) as f64, &axpy(b, -1.0, a)))
        .collect()
}

/// The neighbour distances (in `metric`) along the polyline `points`.
pub fn distances(metric: &dyn Metric, points: &[Vec<f64>]) -> Vec<f64> {
    points
        .windows(2)
        .map(|w| metric.norm(&axpy(&w[1], -1.0, &w[0])))
        .collect()
}

/// [`distances`] into `out` (made one shorter than `points`), with `scratch`
/// for each difference.
pub fn distances_into(
    metric: &dyn Metric,
    points: &[Vec<f64>],
    out: &mut Vec<f64>,
    scratch: &mut Vec<f64>,
) {
    out.clear();
    for w in points.windows(2) {
        scratch.clear();
        scratch.extend(w[1].iter().zip(&w[0]).map(|(a, b)| a + -1.0 * b));
        out.push(metric.norm(scratch));
    }
}

/// `count` (≥ 2) points at equal arclength in `metric` along the polyline
/// `points` (at least two), its first and last point included: the start of a band
/// on part of another one, and the string method's reparametrization.
pub fn resample(metric: &dyn Metric, points: &[Vec<f64>], count: usize) -> Vec<Vec<f64>> {
    assert!(count >= 2 && points.len() >= 2, "resample: too few points");
    let mut s = vec![0.0];
    for d in distances(metric, points) {
        s.push(s[s.len() - 1] + d);
    }
    let total = s[points.len() - 1];
    let mut seg = 0;
    (0..count)
        .map(|i| {
            if i == count - 1 {
                return points[points.len() - 1].clone();
            }
            let target = total * i as f64 / (count - 1) as f64;
            while seg + 2 < points.len() && s[seg + 1] < target {
                seg += 1;
            }
            let width = s[seg + 1] - s[seg];
            let t = if width > 0.0 {
                ((target - s[seg]) / width).clamp(0.0, 1.0)
            } else {
                0.0
            };
            axpy(&points[seg], t, &axpy(&points[seg + 1], -1.0, &points[seg]))
        })
        .collect()
}

/// The ratio of the largest to the smallest of the neighbour distances `dist`.
pub fn spacing_ratio(dist: &[f64]) -> f64 {
    let (lo, hi) = dist
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), d| (a.min(*d), b.max(*d)));
    hi / lo.max(f64::MIN_POSITIVE)
}
