//! How the band optimizer turns the NEB forces into step directions. Whatever the
//! preconditioner, an image's direction vanishes exactly where its NEB force does,
//! so the converged band (and the convergence test, which looks at the forces) is
//! the same; only the way there changes.

use super::band::{NebError, Result};
use super::forces::ImageForce;
use super::saddle_free::SaddleFree;
use crate::numerics::banded::SymBanded;
use crate::numerics::metric::Metric;
use rayon::prelude::*;

/// The landscape's exact Hessian at a point `x` into `h`, with `g` for its
/// gradient (both made to the landscape's shape where they are empty); false
/// outside its domain.
pub type HessianFn<'a> = dyn Fn(&[f64], &mut Vec<f64>, &mut SymBanded) -> bool + Sync + 'a;

/// Which preconditioner a band run uses.
#[derive(Clone, Copy)]
pub enum Preconditioning<'a> {
    /// The optimizer follows the NEB forces `F` in the band's metric `M`.
    None,
    /// A fixed SPD matrix `P` (e.g. the endpoints' mean Hessian): the optimizer
    /// follows `P⁻¹ M F` in `P`'s inner product.
    Fixed(&'a dyn Metric),
    /// Each image's own Hessian, shifted by `shift` (> 0, energy per squared metric
    /// length) and recomputed every `refresh` iterations: see [`Local`].
    Local { shift: f64, refresh: usize },
}

/// A preconditioner as the band loop uses it.
pub trait Preconditioner: Send {
    /// Brings its data up to date for the movable `images` at `iteration`.
    fn prepare(&mut self, hessian: &HessianFn, images: &[Vec<f64>], iteration: usize)
        -> Result<()>;

    /// The step direction of movable image `i` (0-based among the movable ones)
    /// with NEB force `force`, unit tangent `tau` and Euclidean gradient `grad`
    /// (`image`: the three) and spring constant `k`, into `out` (of the
    /// images' length); allocates nothing after its first call for a band.
    fn direction(
        &mut self,
        i: usize,
        image: (&ImageForce, &[f64], &[f64]),
        k: f64,
        out: &mut [f64],
    );

    /// The optimizer's inner product of two directions of movable image `i`.
    fn dot(&self, i: usize, a: &[f64], b: &[f64]) -> f64;

    /// The iteration and movable images its data were last made for, where they
    /// depend on the images (a run continued from a saved state prepares it there
    /// again before its first iteration).
    fn anchor(&self) -> Option<(usize, &[Vec<f64>])> {
        None
    }
}

/// The preconditioner of `kind` on the band metric `metric`.
pub fn preconditioner<'a>(
    kind: Preconditioning<'a>,
    metric: &'a dyn Metric,
    dim: usize,
) -> Box<dyn Preconditioner + 'a> {
    match kind {
        Preconditioning::None => Box::new(Plain { metric }),
        Preconditioning::Fixed(p) => Box::new(Fixed {
            metric,
            p,
            lowered: vec![],
        }),
        Preconditioning::Local { shift, refresh } => {
            Box::new(Local::new(metric, dim, shift, refresh))
        }
    }
}

/// No preconditioner: directions are the forces.
struct Plain<'a> {
    metric: &'a dyn Metric,
}

impl Preconditioner for Plain<'_> {
    fn prepare(&mut self, _: &HessianFn, _: &[Vec<f64>], _: usize) -> Result<()> {
        Ok(())
    }

    fn direction(
        &mut self,
        _: usize,
        (force, _, _): (&ImageForce, &[f64], &[f64]),
        _: f64,
        out: &mut [f64],
    ) {
        out.copy_from_slice(&force.force);
    }

    fn dot(&self, _: usize, a: &[f64], b: &[f64]) -> f64 {
        self.metric.dot(a, b)
    }
}

/// One SPD matrix `P` for every image: directions `P⁻¹ M F`.
struct Fixed<'a> {
    metric: &'a dyn Metric,
    p: &'a dyn Metric,
    /// `M F`, a work vector
    lowered: Vec<f64>,
}

impl Preconditioner for Fixed<'_> {
    fn prepare(&mut self, _: &HessianFn, _: &[Vec<f64>], _: usize) -> Result<()> {
        Ok(())
    }

    fn direction(
        &mut self,
        _: usize,
        (force, _, _): (&ImageForce, &[f64], &[f64]),
        _: f64,
        out: &mut [f64],
    ) {
        self.lowered.resize(force.force.len(), 0.0);
        self.metric.lower_into(&force.force, &mut self.lowered);
        self.p.raise_into(&self.lowered, out);
    }

    fn dot(&self, _: usize, a: &[f64], b: &[f64]) -> f64 {
        self.p.dot(a, b)
    }
}

/// Each image's own Hessian `H`, made positive definite by taking the magnitudes of
/// its eigenvalues in the band's metric and adding a shift `μ`: `P = |H| + μM`
/// ([`SaddleFree`], banded), so that soft modes take gradient steps of at most
/// `1/μ`.
///
/// An image's direction is the step `d` that minimizes the local model
/// `½ dᵀP d + ∇E·d` among the steps that move it by `a` along the tangent,
/// `τᵀM d = a`:
///
/// `d = u + w (a − τᵀM u)/(τᵀM w)`, `u = −P⁻¹∇E`, `w = P⁻¹ M τ`,
///
/// where `a` is the spring force over the spring's stiffness `2k`, or for the
/// climbing image `(∇E·τ)/(|τᵀHτ| + μ)`, a Newton step towards the maximum along
/// `τ`. Perpendicular to `τ` this is Newton's step on the potential force; along
/// `τ` the move is carried by the soft directions `w`, so that the springs do not
/// push an image up the stiff walls of a curved valley (which moving along the
/// secant `τ` itself would do). The Hessians (the costly part) are recomputed every
/// `refresh` iterations, in parallel over the images, into the arrays of the
/// last ones (no allocation after the first).
struct Local<'a> {
    metric: &'a dyn Metric,
    /// The metric in banded storage.
    m: SymBanded,
    shift: f64,
    refresh: usize,
    /// The iteration the matrices are of (`None` before the first), the
    /// matrices of the movable images, and the gradients and Hessians they
    /// were made from.
    made_at: Option<usize>,
    spectra: Vec<SaddleFree>,
    hessians: Vec<(Vec<f64>, SymBanded)>,
    /// The movable images they were made at.
    at: Vec<Vec<f64>>,
    /// `M τ`, a work vector
    m_tau: Vec<f64>,
}

impl<'a> Local<'a> {
    fn new(metric: &'a dyn Metric, dim: usize, shift: f64, refresh: usize) -> Self {
        Local {
            metric,
            m: metric.banded(dim),
            shift,
            refresh: refresh.max(1),
            made_at: None,
            spectra: vec![],
            hessians: vec![],
            at: vec![],
            m_tau: vec![],
        }
    }

    #[allow(
        clippy::expect_used,
        reason = "the band loop prepares the preconditioner before it asks for directions"
    )]
    fn spectrum(&self, i: usize) -> &SaddleFree {
        self.spectra.get(i).expect("prepared before use")
    }

    /// The Hessian image `i`'s matrix was made from.
    #[allow(
        clippy::expect_used,
        reason = "the band loop prepares the preconditioner before it asks for directions"
    )]
    fn hessian(&self, i: usize) -> &SymBanded {
        &self.hessians.get(i).expect("prepared before use").1
    }
}

impl Preconditioner for Local<'_> {
    fn prepare(
        &mut self,
        hessian: &HessianFn,
        images: &[Vec<f64>],
        iteration: usize,
    ) -> Result<()> {
        if let Some(at) = self.made_at {
            if iteration < at + self.refresh {
                return Ok(());
            }
        }
        let (shift, m, count) = (self.shift, &self.m, images.len());
        if self.made_at.is_none() {
            // every thread of the pool evaluates a Hessian and makes its `P`
            // now, at the first, so that a later refresh on a thread new to
            // them allocates nothing (the evaluations', the slicing's and the
            // banded products' work arrays are the thread's)
            rayon::broadcast(|_| {
                let (mut g, mut h) = (Vec::new(), SymBanded::default());
                if hessian(&images[0], &mut g, &mut h) {
                    let _ = SaddleFree::new(&h, m, shift);
                    SymBanded::reserve_thread(h.n());
                }
            });
        }
        self.spectra.resize_with(count, SaddleFree::default);
        self.hessians.resize_with(count, Default::default);
        // each matrix from its Hessian alone, as a new one (its modes of the
        // last refresh are not taken as guesses)
        let made = self
            .spectra
            .par_iter_mut()
            .zip(self.hessians.par_iter_mut())
            .zip(images)
            .map(|((p, (g, h)), x)| {
                hessian(x, g, h) && {
                    p.forget_modes();
                    p.update(h, m, shift)
                }
            })
            .reduce(|| true, |a, b| a && b);
        if !made {
            self.made_at = None;
            return Err(NebError::Step(
                "the Hessian of an image is undefined: the local preconditioner cannot be built"
                    .into(),
            ));
        }
        self.made_at = Some(iteration);
        self.at.resize_with(count, Vec::new);
        for (a, x) in self.at.iter_mut().zip(images) {
            a.clear();
            a.extend_from_slice(x);
        }
        Ok(())
    }

    fn anchor(&self) -> Option<(usize, &[Vec<f64>])> {
        self.made_at.map(|i| (i, self.at.as_slice()))
    }

    fn direction(
        &mut self,
        i: usize,
        (force, tau, grad): (&ImageForce, &[f64], &[f64]),
        k: f64,
        out: &mut [f64],
    ) {
        let along = if force.climbing {
            -force.tangential / (self.hessian(i).bilinear(tau, tau).abs() + self.shift)
        } else if k > 0.0 {
            force.spring / (2.0 * k)
        } else {
            0.0
        };
        self.m_tau.resize(tau.len(), 0.0);
        self.metric.lower_into(tau, &mut self.m_tau);
        #[allow(
            clippy::expect_used,
            reason = "the band loop prepares the preconditioner before it asks for directions"
        )]
        let s = self.spectra.get_mut(i).expect("prepared before use");
        s.constrained_step_into(grad, &self.m_tau, along, out);
    }

    fn dot(&self, i: usize, a: &[f64], b: &[f64]) -> f64 {
        self.spectrum(i).dot((self.hessian(i), &self.m), a, b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::metric::BandedMetric;

    const N: usize = 4;

    /// A tridiagonal SPD metric and a symmetric `H = c · A` with `A` tridiagonal,
    /// SPD for `c > 0` (so `|H| = |c| A`).
    fn matrices(c: f64) -> (BandedMetric, SymBanded) {
        let (mut m, mut h) = (SymBanded::zeros(N, 1), SymBanded::zeros(N, 1));
        for i in 0..N {
            m.add(i, i, 2.0 + 0.1 * i as f64);
            h.add(i, i, c * (3.0 + i as f64));
            if i + 1 < N {
                m.add(i, i + 1, 0.5);
                h.add(i, i + 1, -c);
            }
        }
        (BandedMetric::new(m).unwrap(), h)
    }

    fn prepared<'a>(metric: &'a BandedMetric, h: &SymBanded, shift: f64) -> Local<'a> {
        let mut p = Local::new(metric, N, shift, 1);
        let hessian = |_: &[f64], _: &mut Vec<f64>, into: &mut SymBanded| {
            *into = h.clone();
            true
        };
        p.prepare(&hessian, &[vec![0.0; N]], 0).unwrap();
        p
    }

    #[test]
    fn the_local_matrix_is_the_shifted_magnitude_of_the_hessian() {
        let (a, b) = ([1.0, -0.5, 0.25, 2.0], [0.3, 0.7, -1.1, 0.4]);
        for c in [1.5, -1.5] {
            let (metric, h) = matrices(c);
            let p = prepared(&metric, &h, 0.7);
            // |H| = |c| A, so aᵀPb = |c| aᵀAb + 0.7 aᵀMb
            let hb = h.mul_vec(&b);
            let expect = c.signum() * a.iter().zip(&hb).map(|(x, y)| x * y).sum::<f64>()
                + 0.7 * metric.dot(&a, &b);
            let got = p.dot(0, &a, &b);
            assert!(
                (got - expect).abs() < 1e-12 * expect.abs(),
                "{got} vs {expect}"
            );
        }
    }

    #[test]
    fn the_direction_is_the_constrained_newton_step() {
        // an indefinite Hessian: one negative eigenvalue
        let (metric, mut h) = matrices(1.0);
        h.add(0, 0, -6.0);
        let mut p = prepared(&metric, &h, 0.3);
        let grad = [0.4, -1.0, 0.2, 0.7];
        let t = [1.0, 0.5, -0.2, 0.1];
        let tau: Vec<f64> = t.iter().map(|x| x / metric.norm(&t)).collect();
        for (climbing, spring) in [(false, 0.8), (true, 0.0)] {
            let force = ImageForce {
                force: vec![],
                perpendicular: 0.0,
                tangential: -grad.iter().zip(&tau).map(|(g, t)| g * t).sum::<f64>(),
                spring,
                climbing,
            };
            let k = 2.0;
            let mut d = vec![0.0; N];
            p.direction(0, (&force, &tau, &grad), k, &mut d);
            // it moves by a along τ …
            let a = if climbing {
                let curvature: f64 = h.mul_vec(&tau).iter().zip(&tau).map(|(x, y)| x * y).sum();
                -force.tangential / (curvature.abs() + 0.3)
            } else {
                spring / (2.0 * k)
            };
            assert!((metric.dot(&tau, &d) - a).abs() < 1e-12, "{climbing}");
            // … and P d + ∇E vanishes on every z with τᵀM z = 0
            for z0 in [
                [1.0, 0.0, 0.0, 0.0],
                [0.0, 1.0, 0.0, 2.0],
                [0.3, -0.2, 1.0, 0.0],
            ] {
                let z: Vec<f64> = z0
                    .iter()
                    .zip(&tau)
                    .map(|(zi, ti)| zi - metric.dot(&z0, &tau) * ti)
                    .collect();
                let residual =
                    p.dot(0, &z, &d) + z.iter().zip(&grad).map(|(x, g)| x * g).sum::<f64>();
                assert!(residual.abs() < 1e-12, "{climbing}: {residual}");
            }
        }
    }
}
