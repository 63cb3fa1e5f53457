//! The barrier profile of a band: energies against arclength, with a cubic Hermite
//! interpolation per segment that uses the tangential forces (as ASE's NEB tools
//! do), from which the barriers and the saddle's position are read.

use super::forces::tangent_at;
use crate::numerics::metric::Metric;
use crate::numerics::vector::axpy;

/// Energies along a band and what its interpolation says.
#[derive(Clone, Debug)]
pub struct Profile {
    /// Arclength of each image from the first (metric distance, cumulative).
    pub s: Vec<f64>,
    pub energies: Vec<f64>,
    /// `dE/ds` at each image (minus the tangential force).
    pub slopes: Vec<f64>,
    /// The highest image energy and its index.
    pub image_max: (usize, f64),
    /// The maximum of the interpolation: `(s, E)`; after [`Profile::set_saddle`],
    /// the refined saddle's arclength and energy.
    pub interpolated_max: (f64, f64),
    /// `E_max − E_first` and `E_max − E_last` of the interpolation, or of the
    /// refined saddle after [`Profile::set_saddle`].
    pub forward_barrier: f64,
    pub backward_barrier: f64,
}

impl Profile {
    /// Takes image `image`, a saddle refined on the exact Hessian with energy
    /// `energy`, as the profile's maximum: the barriers become its energy minus the
    /// endpoints' (not the interpolation's maximum, which differs from it by the
    /// interpolation's error).
    pub fn set_saddle(&mut self, image: usize, energy: f64) {
        let last = self.energies.len() - 1;
        self.interpolated_max = (self.s[image], energy);
        self.forward_barrier = energy - self.energies[0];
        self.backward_barrier = energy - self.energies[last];
    }
}

/// The cubic Hermite interpolant on `[s0, s1]` at `s`.
pub fn hermite(s0: f64, s1: f64, e0: f64, e1: f64, d0: f64, d1: f64, s: f64) -> f64 {
    let h = s1 - s0;
    let t = (s - s0) / h;
    let (t2, t3) = (t * t, t * t * t);
    (2.0 * t3 - 3.0 * t2 + 1.0) * e0
        + (t3 - 2.0 * t2 + t) * h * d0
        + (-2.0 * t3 + 3.0 * t2) * e1
        + (t3 - t2) * h * d1
}

/// The profile of the band `images` (first and last are the endpoints) with energies
/// and Euclidean gradients, distances in `metric`.
pub fn profile(
    metric: &dyn Metric,
    images: &[Vec<f64>],
    energies: &[f64],
    gradients: &[Vec<f64>],
) -> Profile {
    let m = images.len();
    let mut s = vec![0.0; m];
    for i in 1..m {
        s[i] = s[i - 1] + metric.norm(&axpy(&images[i], -1.0, &images[i - 1]));
    }
    let slopes: Vec<f64> = (0..m)
        .map(|i| {
            let tau = if i == 0 || i == m - 1 {
                let (a, b) = if i == 0 {
                    (&images[0], &images[1])
                } else {
                    (&images[m - 2], &images[m - 1])
                };
                let d = axpy(b, -1.0, a);
                let n = metric.norm(&d);
                d.iter().map(|x| x / n).collect()
            } else {
                tangent_at(metric, images, energies, i)
            };
            gradients[i].iter().zip(&tau).map(|(g, t)| g * t).sum()
        })
        .collect();
    let image_max =
        energies
            .iter()
            .cloned()
            .enumerate()
            .fold(
                (0, f64::NEG_INFINITY),
                |a, (i, e)| if e > a.1 { (i, e) } else { a },
            );
    let mut best = (s[image_max.0], image_max.1);
    for i in 0..m - 1 {
        let (s0, s1, e0, e1, d0, d1) = (
            s[i],
            s[i + 1],
            energies[i],
            energies[i + 1],
            slopes[i],
            slopes[i + 1],
        );
        let h = s1 - s0;
        // E'(t) = a t² + b t + c on t ∈ [0, 1].
        let a = 6.0 * e0 + 3.0 * h * d0 - 6.0 * e1 + 3.0 * h * d1;
        let b = -6.0 * e0 - 4.0 * h * d0 + 6.0 * e1 - 2.0 * h * d1;
        let c = h * d0;
        let mut roots = vec![];
        if a.abs() > 1e-300 {
            let disc = b * b - 4.0 * a * c;
            if disc >= 0.0 {
                roots.push((-b + disc.sqrt()) / (2.0 * a));
                roots.push((-b - disc.sqrt()) / (2.0 * a));
            }
        } else if b.abs() > 1e-300 {
            roots.push(-c / b);
        }
        for t in roots.into_iter().filter(|t| (0.0..=1.0).contains(t)) {
            let st = s0 + t * h;
            let e = hermite(s0, s1, e0, e1, d0, d1, st);
            if e > best.1 {
                best = (st, e);
            }
        }
    }
    Profile {
        forward_barrier: best.1 - energies[0],
        backward_barrier: best.1 - energies[m - 1],
        s,
        energies: energies.to_vec(),
        slopes,
        image_max,
        interpolated_max: best,
    }
}
