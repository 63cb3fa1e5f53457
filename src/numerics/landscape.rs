//! The seam between physics and numerics: a smooth function of `dim()` free
//! coefficients with exact energy, gradient and Hessian. The endpoint finder
//! and the NEB engine only see this trait.

use crate::numerics::banded::SymBanded;

/// An energy landscape on `ℝ^dim`, possibly defined only on an open subset: points
/// outside it (shapes that cannot exist) are reported as `None`, never as NaN.
pub trait Landscape: Sync {
    /// Number of free coordinates.
    fn dim(&self) -> usize;

    /// Energy at `x`, or `None` if `x` is outside the landscape's domain.
    fn energy(&self, x: &[f64]) -> Option<f64>;

    /// Energy and gradient at `x`, or `None` outside the domain.
    fn gradient(&self, x: &[f64]) -> Option<(f64, Vec<f64>)>;

    /// Energy, gradient and (banded, symmetric) Hessian at `x`, or `None` outside the domain.
    fn hessian(&self, x: &[f64]) -> Option<(f64, Vec<f64>, SymBanded)>;

    /// Energy at `x`, or `None` outside the domain, with the gradient written to
    /// `grad` (of length `dim()`; unspecified when `None`). A landscape that can
    /// evaluate without allocating overrides this; the default copies
    /// [`Landscape::gradient`].
    fn gradient_into(&self, x: &[f64], grad: &mut [f64]) -> Option<f64> {
        let (e, g) = self.gradient(x)?;
        grad.copy_from_slice(&g);
        Some(e)
    }

    /// Energy at `x`, or `None` outside the domain, with the gradient written to
    /// `grad` and the Hessian to `hess` (of the shape [`Landscape::hessian`]
    /// returns; both unspecified when `None`). A landscape that can evaluate
    /// without allocating overrides this; the default copies
    /// [`Landscape::hessian`].
    fn hessian_into(&self, x: &[f64], grad: &mut [f64], hess: &mut SymBanded) -> Option<f64> {
        let (e, g, h) = self.hessian(x)?;
        grad.copy_from_slice(&g);
        *hess = h;
        Some(e)
    }
}

/// Copies of a point that [`energy_noise`] evaluates.
const NOISE_COPIES: usize = 8;

/// The rounding noise of `landscape`'s energy at `x` (energy units): the largest
/// deviation from `E(x)` of the energy of [`NOISE_COPIES`] copies of `x` whose
/// coordinates are moved by `±2ε|xᵢ|` (fixed pseudo-random signs). Such moves
/// change the energy by far less than its rounding (at a minimum by
/// `O(ε²|x|²|H|)`), so what is seen is the rounding of the evaluation itself:
/// the level below which two energies cannot be told apart. `0` if `x` is outside
/// the landscape.
pub fn energy_noise<L: Landscape + ?Sized>(landscape: &L, x: &[f64]) -> f64 {
    let Some(e) = landscape.energy(x) else {
        return 0.0;
    };
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    (0..NOISE_COPIES)
        .filter_map(|_| {
            let y: Vec<f64> = x
                .iter()
                .map(|v| {
                    state = state
                        .wrapping_mul(6_364_136_223_846_793_005)
                        .wrapping_add(1_442_695_040_888_963_407);
                    let sign = if state >> 63 == 1 { 1.0 } else { -1.0 };
                    v + sign * 2.0 * f64::EPSILON * v.abs()
                })
                .collect();
            landscape.energy(&y).map(|ey| (ey - e).abs())
        })
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `E = h Σ_k (Σ_i wᵢ x_{k+i})²` with the five-point second-difference
    /// weights `wᵢ = (−1, 16, −30, 16, −1)/(12h²)`: a discrete `∫ x''²` evaluated
    /// as the pellicle evaluates its curvatures (coefficients times basis
    /// derivatives of size `1/h²`, summed with cancellation), so each second
    /// derivative carries a rounding error of about `ε |x|/h²`.
    struct SecondDifferences;

    impl Landscape for SecondDifferences {
        fn dim(&self) -> usize {
            unreachable!("only the energy is used")
        }
        fn energy(&self, x: &[f64]) -> Option<f64> {
            let h = 1.0 / (x.len() - 1) as f64;
            let w = [-1.0, 16.0, -30.0, 16.0, -1.0].map(|c| c / (12.0 * h * h));
            Some(
                h * x
                    .windows(5)
                    .map(|v| v.iter().zip(&w).map(|(a, b)| a * b).sum::<f64>().powi(2))
                    .sum::<f64>(),
            )
        }
        fn gradient(&self, _: &[f64]) -> Option<(f64, Vec<f64>)> {
            unreachable!("only the energy is used")
        }
        fn hessian(&self, _: &[f64]) -> Option<(f64, Vec<f64>, SymBanded)> {
            unreachable!("only the energy is used")
        }
    }

    /// The same energy in double-double arithmetic (error-free products by FMA,
    /// error-free sums), exact to about `ε²`: the reference the noise is measured
    /// against.
    fn second_differences_exact(x: &[f64]) -> f64 {
        let two_sum = |a: f64, b: f64| {
            let s = a + b;
            let v = s - a;
            (s, (a - (s - v)) + (b - v))
        };
        let add = |(hi, lo): (f64, f64), (b, c): (f64, f64)| {
            let (s, e) = two_sum(hi, b);
            let (s, e2) = two_sum(s, e + lo + c);
            (s, e2)
        };
        let mul = |a: f64, b: f64| {
            let p = a * b;
            (p, a.mul_add(b, -p))
        };
        let h = 1.0 / (x.len() - 1) as f64;
        let w = [-1.0, 16.0, -30.0, 16.0, -1.0].map(|c| c / (12.0 * h * h));
        let mut total = (0.0, 0.0);
        for v in x.windows(5) {
            let c = v
                .iter()
                .zip(&w)
                .fold((0.0, 0.0), |acc, (a, b)| add(acc, mul(*a, *b)));
            let (sq, e) = mul(c.0, c.0);
            total = add(total, (sq, e + 2.0 * c.0 * c.1));
        }
        let (e, lo) = mul(h, total.0);
        e + (lo + h * total.1)
    }

    #[test]
    fn energy_noise_measures_the_rounding_error_of_the_evaluation() {
        // x = 1 + sin(πt)/π² on [0, 1]: ∫ x''² = 1/2; the rounding error of the
        // evaluation grows like ε/h² and more.
        let mut previous = 0.0;
        for n in [100usize, 300, 1000] {
            let x: Vec<f64> = (0..=n)
                .map(|k| {
                    let t = k as f64 / n as f64;
                    1.0 + (std::f64::consts::PI * t).sin() / std::f64::consts::PI.powi(2)
                })
                .collect();
            let e = SecondDifferences.energy(&x).unwrap();
            let error = (e - second_differences_exact(&x)).abs();
            let noise = energy_noise(&SecondDifferences, &x);
            println!("n = {n}: rounding error {error:.2e}, noise estimate {noise:.2e}");
            assert!((e - 0.5).abs() < 1e-3);
            // The estimate is the error's size: within a factor 30 either way …
            assert!(
                noise > error / 30.0 && noise < 30.0 * error.max(f64::EPSILON),
                "n = {n}"
            );
            // … and grows with it.
            assert!(noise > 3.0 * previous, "n = {n}");
            previous = noise;
        }
    }
}
