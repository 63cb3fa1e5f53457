//! An image's Hessian made positive definite by taking the magnitudes of its
//! eigenvalues, in banded form: the "saddle-free Newton" matrix of Dauphin et al.
//! (2014) with a Levenberg–Marquardt shift `c`,
//!
//! `P = |H| + cM = H + cM + Σᵢ 2|λᵢ| (M vᵢ)(M vᵢ)ᵀ` over the negative modes
//! `H vᵢ = λᵢ M vᵢ`, `vᵢᵀ M vⱼ = δᵢⱼ`,
//!
//! which are found by spectrum slicing ([`crate::numerics::slicing`]). `P` is applied as a
//! banded product plus the rank-`k` term, and inverted by one banded solve with
//! `H + cM` on the modes' `M`-orthogonal complement (which the solve leaves
//! invariant) and by `1/(|λᵢ| + c)` on each mode: `O(dim · kd²)` per use, no dense
//! matrix formed.

use crate::numerics::banded::{BandCholesky, BandLu, SymBanded};
use crate::numerics::slicing::{Mode, Slicing};
use crate::numerics::vector::dot;
use std::cell::RefCell;

thread_local! {
    /// Each thread's slicing work arrays, shared by the matrices it makes:
    /// they hold nothing from one slicing to the next, and one set per image
    /// would be cold in cache at each of its turns (and every image of every
    /// band stage would touch fresh pages). A slicing never starts another,
    /// so the borrow is never nested.
    static SLICING: RefCell<Slicing> = RefCell::new(Slicing::default());
}

thread_local! {
    /// Each thread's products `Hb` and `Mb` of [`SaddleFree::dot`] (which a
    /// band optimizer calls for every image at every iteration).
    static PRODUCTS: RefCell<(Vec<f64>, Vec<f64>)> = const { RefCell::new((Vec::new(), Vec::new())) };
}

/// Room in each of `modes` and `spare` for all of their modes, so that moving
/// modes between them allocates nothing.
fn room_for_all(modes: &mut Vec<Mode>, spare: &mut Vec<Mode>) {
    let total = modes.len() + spare.len();
    modes.reserve(total - modes.len());
    spare.reserve(total - spare.len());
}

/// The modes [`SaddleFree::update`] keeps room for.
const ROOM: usize = 4;

/// The matrix `P = |H| + cM` of one image, and the work vectors of its uses:
/// kept from one iteration to the next, it allocates nothing after the first
/// (unless its Hessian has more than 4 negative modes for the first time, or
/// `A` needs its first LU factor). It keeps no copy of `H` or `M`: its
/// product [`SaddleFree::dot`] is given the `H` and `M` it was made from
/// again.
#[derive(Debug, Default)]
pub struct SaddleFree {
    /// The shift `c` (energy per squared metric length).
    shift: f64,
    /// The shift `c′ ≥ c` of the factored `A = H + c′M`: `c` unless a mode lies
    /// within `1e-3 c` of `−c` (then `c′` is moved up by steps of `2e-3 c` so that
    /// `A` stays well conditioned); `A` equals `P` on the complement of the modes
    /// up to `(c′ − c)M`.
    factored_shift: f64,
    /// The factor of `A`: Cholesky where it is positive definite (no mode
    /// below `−c′`), else LU with interchanges (`lu_used`; `a` holds `A` for
    /// it).
    cholesky: BandCholesky,
    a: SymBanded,
    lu: BandLu,
    lu_used: bool,
    /// The negative modes, ascending, and `M vᵢ`; spare modes, kept for their
    /// vectors' storage.
    modes: Vec<Mode>,
    spare: Vec<Mode>,
    m_modes: Vec<Vec<f64>>,
    /// work vectors of the solves and products
    rest: Vec<f64>,
    along: Vec<f64>,
    u: Vec<f64>,
    w: Vec<f64>,
}

impl SaddleFree {
    /// `P` for the Hessian `h` in the metric `m` with shift `shift` (> 0); `None`
    /// if `h` has non-finite entries.
    pub fn new(h: &SymBanded, m: &SymBanded, shift: f64) -> Option<Self> {
        Self::near(h, m, shift, &[])
    }

    /// [`SaddleFree::new`], its negative modes found from `guess`, those of a
    /// nearby Hessian ([`crate::numerics::slicing::negative_modes_near`]; the
    /// same modes to the slicing's residual tolerance).
    pub fn near(h: &SymBanded, m: &SymBanded, shift: f64, guess: &[Mode]) -> Option<Self> {
        let mut p = SaddleFree {
            modes: guess.to_vec(),
            ..SaddleFree::default()
        };
        p.update(h, m, shift).then_some(p)
    }

    /// Makes this `P` for the Hessian `h` in the metric `m` with shift `shift`
    /// (> 0), its negative modes found from the modes it had (those of a nearby
    /// Hessian: the same image one iteration before), reusing its storage;
    /// false (and this unusable until an update succeeds) if `h` has
    /// non-finite entries or its modes cannot be bracketed.
    pub fn update(&mut self, h: &SymBanded, m: &SymBanded, shift: f64) -> bool {
        if !h.is_finite() {
            return false;
        }
        let n = h.n();
        self.reserve(n, h.kd());
        // room for 4 modes (the first update, or modes given without it)
        while self.modes.len() + self.spare.len() < ROOM {
            self.spare.push(Mode {
                lambda: 0.0,
                v: Vec::with_capacity(n),
            });
        }
        room_for_all(&mut self.modes, &mut self.spare);
        let modes = (&mut self.modes, &mut self.spare);
        let found = SLICING.with_borrow_mut(|s| s.negative_modes(h, m, shift, modes));
        // (again where the slicing made new modes, in the same update)
        room_for_all(&mut self.modes, &mut self.spare);
        if found.is_none() {
            self.modes.clear();
            return false;
        }
        while self.m_modes.len() < self.modes.len() {
            self.m_modes.push(vec![]);
        }
        for (mode, mv) in self.modes.iter().zip(&mut self.m_modes) {
            mv.resize(n, 0.0);
            m.mul_vec_into(&mode.v, mv);
        }
        let mut factored_shift = shift;
        while self
            .modes
            .iter()
            .any(|mode| (mode.lambda + factored_shift).abs() < 1e-3 * shift)
        {
            factored_shift += 2e-3 * shift;
        }
        self.lu_used = !h.cholesky_shifted_into(factored_shift, m, &mut self.cholesky);
        if self.lu_used {
            self.a.copy_from(h);
            self.a.add_scaled(factored_shift, m);
            let (a, lu) = (&self.a, &mut self.lu);
            if !SLICING.with_borrow_mut(|s| a.lu_into(lu, s.band_work())) {
                return false;
            }
        }
        (self.shift, self.factored_shift) = (shift, factored_shift);
        for v in [&mut self.rest, &mut self.along, &mut self.u, &mut self.w] {
            v.resize(n, 0.0);
        }
        true
    }

    /// Room for `P` of `n × n` Hessians of half-bandwidth `kd` (at least the
    /// metric's) and up to 4 negative modes, and for the thread's slicing of
    /// them, so that no update of that shape allocates (a shape already
    /// reserved for costs nothing).
    pub(super) fn reserve(&mut self, n: usize, kd: usize) {
        if (self.a.n(), self.a.kd()) == (n, kd) {
            return;
        }
        self.a.reset(n, kd);
        self.cholesky.reserve(n, kd);
        self.lu.reserve(n, kd);
        if self.m_modes.len() < ROOM {
            self.m_modes.resize_with(ROOM, || Vec::with_capacity(n));
        }
        for v in [&mut self.rest, &mut self.along, &mut self.u, &mut self.w] {
            v.resize(n, 0.0);
        }
        SLICING.with_borrow_mut(|s| s.reserve(n, kd));
    }

    /// Forgets its negative modes (keeping their vectors' storage as spare
    /// modes): the next [`SaddleFree::update`] finds them without guesses, as
    /// [`SaddleFree::new`] does.
    pub(super) fn forget_modes(&mut self) {
        self.spare.append(&mut self.modes);
    }

    /// Exchanges its negative modes (the next [`SaddleFree::update`]'s
    /// guesses) and its spare modes with `modes` and `spare`: a matrix shared
    /// by several images takes up each one's in turn.
    pub(super) fn swap_modes(&mut self, modes: &mut Vec<Mode>, spare: &mut Vec<Mode>) {
        std::mem::swap(&mut self.modes, modes);
        std::mem::swap(&mut self.spare, spare);
    }

    /// The weight of mode `i` in `P − A`: `|λᵢ| + c − (λᵢ + c′)`.
    fn correction(&self, i: usize) -> f64 {
        let lambda = self.modes[i].lambda;
        lambda.abs() + self.shift - (lambda + self.factored_shift)
    }

    /// `P⁻¹ c` for a covector `c` into `x`, with the work vectors `rest` and
    /// `along` (of `c`'s length):
    /// `Σᵢ vᵢ (vᵢ·c)/(|λᵢ| + c) + A⁻¹(c − Σᵢ M vᵢ (vᵢ·c))`.
    fn solve_with(&self, c: &[f64], x: &mut [f64], [rest, along]: [&mut [f64]; 2]) {
        rest.copy_from_slice(c);
        along.iter_mut().for_each(|a| *a = 0.0);
        for (mode, mv) in self.modes.iter().zip(&self.m_modes) {
            let beta = dot(&mode.v, c);
            rest.iter_mut().zip(mv).for_each(|(r, x)| *r -= beta * x);
            let s = beta / (mode.lambda.abs() + self.shift);
            along.iter_mut().zip(&mode.v).for_each(|(a, x)| *a += s * x);
        }
        x.copy_from_slice(rest);
        if self.lu_used {
            self.lu.solve_in_place(x);
        } else {
            self.cholesky.solve_in_place(x);
        }
        x.iter_mut().zip(along.iter()).for_each(|(a, b)| *a += b);
    }

    /// `P⁻¹ c` for a covector `c` into `x`, in this matrix's work vectors.
    pub(super) fn solve_into(&mut self, c: &[f64], x: &mut [f64]) {
        let (mut rest, mut along) = (
            std::mem::take(&mut self.rest),
            std::mem::take(&mut self.along),
        );
        self.solve_with(c, x, [&mut rest, &mut along]);
        (self.rest, self.along) = (rest, along);
    }

    /// `P⁻¹ c` for a covector `c`.
    #[cfg(test)]
    fn solve(&self, c: &[f64]) -> Vec<f64> {
        let n = c.len();
        let mut x = vec![0.0; n];
        self.solve_with(c, &mut x, [&mut vec![0.0; n], &mut vec![0.0; n]]);
        x
    }

    /// `aᵀ P b` for the `h` and `m` this `P` was made from (the products
    /// `Hb`, `Mb` in this thread's [`PRODUCTS`]).
    pub(super) fn dot(&self, (h, m): (&SymBanded, &SymBanded), a: &[f64], b: &[f64]) -> f64 {
        let low_rank: f64 = (0..self.modes.len())
            .map(|i| self.correction(i) * dot(&self.m_modes[i], a) * dot(&self.m_modes[i], b))
            .sum();
        PRODUCTS.with_borrow_mut(|(hb, mb)| {
            for v in [&mut *hb, &mut *mb] {
                v.resize(b.len(), 0.0);
            }
            h.mul_vec_into(b, hb);
            m.mul_vec_into(b, mb);
            hb.iter_mut()
                .zip(mb.iter())
                .for_each(|(x, y)| *x += self.factored_shift * y);
            dot(a, hb) + low_rank
        })
    }

    /// The step `d` minimizing `½ dᵀP d + ∇E·d` (gradient `grad`) among the
    /// steps with `τᵀM d = along` (`m_tau = Mτ`), into `d`, with the work
    /// vectors `[u, w, rest, along]` (of `grad`'s length):
    /// `d = u + w (a − τᵀM u)/(τᵀM w)`, `u = −P⁻¹∇E`, `w = P⁻¹ M τ`.
    fn constrained_step_with(
        &self,
        (grad, m_tau, along): (&[f64], &[f64], f64),
        d: &mut [f64],
        [u, w, rest, spare]: [&mut [f64]; 4],
    ) {
        // −∇E in `d` first
        d.iter_mut().zip(grad).for_each(|(x, g)| *x = -g);
        self.solve_with(d, u, [&mut *rest, &mut *spare]);
        self.solve_with(m_tau, w, [rest, spare]);
        let c = (along - dot(m_tau, u)) / dot(m_tau, w);
        d.iter_mut()
            .zip(u.iter().zip(w.iter()))
            .for_each(|(x, (a, b))| *x = a + c * b);
    }

    /// The step of [`SaddleFree::constrained_step`] into `d`, in this matrix's
    /// work vectors.
    pub(super) fn constrained_step_into(
        &mut self,
        grad: &[f64],
        m_tau: &[f64],
        along: f64,
        d: &mut [f64],
    ) {
        let mut work =
            [&mut self.u, &mut self.w, &mut self.rest, &mut self.along].map(std::mem::take);
        let [u, w, rest, spare] = &mut work;
        self.constrained_step_with((grad, m_tau, along), d, [u, w, rest, spare]);
        [self.u, self.w, self.rest, self.along] = work;
    }

    /// The step `d` minimizing `½ dᵀP d + ∇E·d` (gradient `grad`) among the steps
    /// with `τᵀM d = along` (`m_tau = Mτ`): `d = u + w (a − τᵀM u)/(τᵀM w)`,
    /// `u = −P⁻¹∇E`, `w = P⁻¹ M τ`.
    #[cfg(test)]
    pub(super) fn constrained_step(&self, grad: &[f64], m_tau: &[f64], along: f64) -> Vec<f64> {
        let n = grad.len();
        let mut d = vec![0.0; n];
        let mut work = [(); 4].map(|_| vec![0.0; n]);
        let [u, w, rest, spare] = &mut work;
        self.constrained_step_with((grad, m_tau, along), &mut d, [u, w, rest, spare]);
        d
    }

    /// The lowest mode `(v, λ)` (`vᵀMv = 1`) if it is negative.
    pub(super) fn lowest_negative(&self) -> Option<(&[f64], f64)> {
        self.modes
            .first()
            .map(|mode| (mode.v.as_slice(), mode.lambda))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::slicing::negative_modes;
    use nalgebra::{DMatrix, DVector};

    /// A tridiagonal SPD metric and a banded `H` with eigenvalues of both signs
    /// over many decades.
    fn pencil(n: usize, drops: &[f64]) -> (SymBanded, SymBanded) {
        let (mut m, mut h) = (SymBanded::zeros(n, 1), SymBanded::zeros(n, 2));
        for i in 0..n {
            m.add(i, i, 2.0 + 0.1 * i as f64);
            h.add(i, i, 5.0 + i as f64 - drops.get(i).copied().unwrap_or(0.0));
            if i + 1 < n {
                m.add(i, i + 1, 0.5);
                h.add(i, i + 1, -1.0 + 0.2 * (i as f64).sin());
            }
            if i + 2 < n {
                h.add(i, i + 2, 0.3);
            }
        }
        (m, h)
    }

    /// `max |aᵢ − bᵢ|`.
    fn max_difference(a: &[f64], b: &[f64]) -> f64 {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
    }

    /// `|H| + cM` formed densely from the full eigendecomposition.
    fn dense_p(h: &SymBanded, m: &SymBanded, c: f64) -> DMatrix<f64> {
        let md = m.to_dense();
        let li = md.clone().cholesky().unwrap().l().try_inverse().unwrap();
        let a = &li * h.to_dense() * li.transpose();
        let eig = ((&a + a.transpose()) * 0.5).symmetric_eigen();
        let mv = &md * li.transpose() * &eig.eigenvectors;
        let magnitude = DMatrix::from_diagonal(&eig.eigenvalues.map(|x| x.abs() + c));
        &mv * magnitude * mv.transpose()
    }

    #[test]
    fn it_is_the_shifted_magnitude_of_the_hessian() {
        let n = 20;
        let (a, b) = (
            DVector::from_fn(n, |i, _| (0.7 * i as f64).sin()),
            DVector::from_fn(n, |i, _| (1.1 * i as f64 + 0.3).cos()),
        );
        // positive definite; one negative mode; several over seven decades; a
        // mode at exactly −c (the factored shift moves)
        for (drops, c) in [
            (vec![], 0.7),
            (vec![9.0], 0.7),
            (vec![1e7, 0.0, 9.0, 0.0, 12.0, 0.0, 12.5], 10.0),
            (vec![1e3, 0.0, 0.0, 0.0, 40.0], 3.0),
        ] {
            let (m, h) = pencil(n, &drops);
            let p = SaddleFree::new(&h, &m, c).unwrap();
            let expect = dense_p(&h, &m, c);
            let scale = expect.norm();
            let pab = (a.transpose() * &expect * &b)[0];
            let got = p.dot((&h, &m), a.as_slice(), b.as_slice());
            assert!(
                (got - pab).abs() < 1e-10 * scale,
                "{drops:?}: {got} vs {pab}"
            );
            // P⁻¹ (P a) = a
            let back = p.solve((&expect * &a).as_slice());
            let err = max_difference(&back, a.as_slice());
            assert!(err < 1e-8, "{drops:?}: {err}");
        }
        // with a mode at −c the factored shift moves off it
        let (m, mut h) = pencil(n, &[]);
        h.add_scaled(-30.0, &m);
        let lowest = negative_modes(&h, &m, 1.0).unwrap()[0].lambda;
        let p = SaddleFree::new(&h, &m, -lowest).unwrap();
        assert!(p.factored_shift > -lowest);
        let expect = dense_p(&h, &m, -lowest);
        let back = p.solve((&expect * &a).as_slice());
        let err = max_difference(&back, a.as_slice());
        assert!(err < 1e-8, "at −c: {err}");
    }

    #[test]
    fn the_constrained_step_is_newtons_on_the_complement_of_the_tangent() {
        let (m, h) = pencil(12, &[9.0]);
        let p = SaddleFree::new(&h, &m, 0.3).unwrap();
        let grad: Vec<f64> = (0..12).map(|i| (0.9 * i as f64).sin()).collect();
        let t: Vec<f64> = (0..12).map(|i| 1.0 / (1.0 + i as f64)).collect();
        let norm = dot(&t, &m.mul_vec(&t)).sqrt();
        let tau: Vec<f64> = t.iter().map(|x| x / norm).collect();
        let m_tau = m.mul_vec(&tau);
        for along in [0.0, 0.25] {
            let d = p.constrained_step(&grad, &m_tau, along);
            assert!((dot(&m_tau, &d) - along).abs() < 1e-12);
            // P d + ∇E vanishes on every z with τᵀM z = 0
            for k in 0..12 {
                let mut z = vec![0.0; 12];
                z[k] = 1.0;
                let c = dot(&m_tau, &z);
                z.iter_mut().zip(&tau).for_each(|(a, b)| *a -= c * b);
                let residual = p.dot((&h, &m), &z, &d) + dot(&z, &grad);
                assert!(residual.abs() < 1e-10, "{along}: {residual}");
            }
        }
    }
}
