//! A landscape of three fields on a surface: tensor-product B-splines,
//! periodic in `u` ([`crate::discretization::periodic`]: uniform knots,
//! `n_u` coefficients) and clamped in `v` ([`Basis`]: `n_v` coefficients),
//! `f(u, v) = Σ c_{jv, iu} N_iu(u) M_jv(v)`, and an energy
//! `prefactor · ∫∫ w(y(u, v)) du dv` of a density of the 18-number jet `y`
//! of [`crate::physics::surface`] (each field's value and its `∂u, ∂v, ∂uu,
//! ∂uv, ∂vv`) by the product of the two Gauss rules.
//!
//! The coefficients are ordered `v`-major, `(jv, iu, f) → (jv n_u + iu) · 3 +
//! f`, as in [`Dofs`] with `jv n_u + iu` as its spline index: two
//! coefficients share a point only where their `v` indices differ by at most
//! `p_v` (their `u` indices by anything, the basis wrapping around), so the
//! Hessian is banded with half-bandwidth `3 n_u (p_v + 1) − 1`.
//!
//! Gradient and Hessian are exact: the density gives its own by the jet
//! ([`SurfaceDensity`]), and the chain rule to a point's `3 (p_u + 1)(p_v +
//! 1)` local coefficients is applied to them (`Φᵀ H_w Φ` per pair of fields,
//! `Φ` the `6 × (p_u + 1)(p_v + 1)` matrix of the basis products that make a
//! field's six jet entries), never by differentiating through the
//! coefficients. Knows no pellicle: a density is any function of the jet.

use crate::discretization::bspline::Basis;
use crate::discretization::dofs::Dofs;
use crate::discretization::periodic::PeriodicBasis;
use crate::numerics::banded::SymBanded;
use crate::numerics::landscape::Landscape;
use crate::numerics::wide::on_avx2;
use crate::physics::surface::{ENTRIES, JET};

/// Fields of a surface landscape (`r, ψ, z` for the pellicle).
pub const FIELDS: usize = 3;

/// The derivative orders `(in u, in v)` of each jet entry of a field, in
/// [`crate::physics::surface`]'s order (value, `∂u`, `∂v`, `∂uu`, `∂uv`,
/// `∂vv`).
pub const ORDERS: [(usize, usize); ENTRIES] = [(0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2)];

/// The density's Hessian by the jet (`18 × 18`).
pub type JetHessian = [[f64; JET]; JET];

/// An energy density per unit area `du dv` of the jet of three fields at a
/// quadrature point (which it may depend on, e.g. through actuation).
pub trait SurfaceDensity: Sync {
    /// The density at point `point` for jet `y`, or `None` where the surface
    /// is not admissible there.
    fn eval(&self, point: usize, y: &[f64; JET]) -> Option<f64>;

    /// The density and its gradient by the jet, or `None`.
    fn eval_gradient(&self, point: usize, y: &[f64; JET]) -> Option<(f64, [f64; JET])>;

    /// The density, its gradient and its symmetric Hessian by the jet, or `None`.
    fn eval_hessian(&self, point: usize, y: &[f64; JET]) -> Option<(f64, [f64; JET], JetHessian)>;
}

/// The landscape of the free coefficients of three tensor-product fields
/// under a [`SurfaceDensity`].
#[derive(Clone, Debug)]
pub struct TensorLandscape<D> {
    /// The periodic basis in `u` and its rule.
    pub u: PeriodicBasis,
    /// The clamped basis in `v` and its rule.
    pub v: Basis,
    /// Free and fixed coefficients: `n_v n_u` splines (index `jv n_u + iu`)
    /// of [`FIELDS`] fields.
    pub dofs: Dofs,
    pub density: D,
    /// Constant factor in front of the integral (`ρ` for the pellicle).
    pub prefactor: f64,
}

/// A point's local coefficient slots: for local `(a, b)` (`u`, `v`) the
/// interleaved index of field 0, `((jv0 + b) n_u + iu(a)) · 3`, at `a (p_v +
/// 1) + b`.
fn slots<D>(l: &TensorLandscape<D>, ku: usize, kv: usize, out: &mut Vec<usize>) {
    let (mu, mv) = (l.u.knots.degree() + 1, l.v.degree() + 1);
    let nu = l.u.knots.n();
    let jv0 = l.v.first[kv];
    out.clear();
    for a in 0..mu {
        let iu = l.u.index(ku, a);
        for b in 0..mv {
            out.push(((jv0 + b) * nu + iu) * FIELDS);
        }
    }
}

impl<D: SurfaceDensity> TensorLandscape<D> {
    /// Number of coefficients per field in `u`.
    pub fn n_u(&self) -> usize {
        self.u.knots.n()
    }

    /// Number of coefficients per field in `v`.
    pub fn n_v(&self) -> usize {
        self.v.n()
    }

    /// Number of quadrature points (`u` points × `v` points; point `kv ·
    /// u_points + ku`).
    pub fn points(&self) -> usize {
        self.u.points() * self.v.points()
    }

    /// The quadrature weight of point `k` (area: `Σ = period · L`).
    pub fn weight(&self, k: usize) -> f64 {
        let nu = self.u.points();
        self.u.weight[k % nu] * self.v.weight[k / nu]
    }

    /// Half-bandwidth of the Hessian: `3 n_u (p_v + 1) − 1`.
    pub fn bandwidth(&self) -> usize {
        FIELDS * self.n_u() * (self.v.degree() + 1) - 1
    }

    /// Contractions in `v` at `v` point `kv` of the interleaved full
    /// coefficients `c`: `t[(iu · 3 + f) · 3 + β] = Σ_b c_{(jv0 + b, iu), f}
    /// M_b⁽ᵝ⁾(v_kv)` for every `iu`, so that the jet at a `u` point is a short
    /// sum over its `p_u + 1` functions.
    #[inline(always)]
    fn contract_v(&self, c: &[f64], kv: usize, t: &mut [f64]) {
        let nu = self.n_u();
        let jv0 = self.v.first[kv];
        t.iter_mut().for_each(|x| *x = 0.0);
        for beta in 0..3 {
            for (b, m) in self.v.at(beta, kv).iter().enumerate() {
                let row = &c[(jv0 + b) * nu * FIELDS..(jv0 + b + 1) * nu * FIELDS];
                for iu in 0..nu {
                    for f in 0..FIELDS {
                        t[(iu * FIELDS + f) * 3 + beta] += m * row[iu * FIELDS + f];
                    }
                }
            }
        }
    }

    /// The jet at `u` point `ku` from the contractions `t` of its `v` point.
    #[inline(always)]
    fn jet(&self, t: &[f64], ku: usize) -> [f64; JET] {
        let mut y = [0.0; JET];
        for (e, &(alpha, beta)) in ORDERS.iter().enumerate() {
            for (a, n) in self.u.at(alpha, ku).iter().enumerate() {
                let iu = self.u.index(ku, a);
                for f in 0..FIELDS {
                    y[f * ENTRIES + e] += n * t[(iu * FIELDS + f) * 3 + beta];
                }
            }
        }
        y
    }

    /// The jet at every quadrature point for free coefficients `x` (point
    /// order as [`TensorLandscape::points`]).
    pub fn jets(&self, x: &[f64]) -> Vec<[f64; JET]> {
        let mut c = Vec::new();
        self.dofs.fill(x, &mut c);
        let mut t = vec![0.0; self.n_u() * FIELDS * 3];
        let mut out = Vec::with_capacity(self.points());
        for kv in 0..self.v.points() {
            self.contract_v(&c, kv, &mut t);
            for ku in 0..self.u.points() {
                out.push(self.jet(&t, ku));
            }
        }
        out
    }

    /// The energy of each quadrature point, `prefactor · weight · w` (energy
    /// units; their sum is the energy), or `None` where the surface is
    /// inadmissible.
    pub fn point_energies(&self, x: &[f64]) -> Option<Vec<f64>> {
        self.jets(x)
            .iter()
            .enumerate()
            .map(|(k, y)| Some(self.prefactor * self.weight(k) * self.density.eval(k, y)?))
            .collect()
    }

    /// Energy and, where `grad` is given, its gradient by the free
    /// coefficients (written there).
    fn evaluate(&self, x: &[f64], grad: Option<&mut [f64]>) -> Option<f64> {
        let (nu, npu) = (self.n_u(), self.u.points());
        let mut c = Vec::new();
        self.dofs.fill(x, &mut c);
        let mut t = vec![0.0; nu * FIELDS * 3];
        let want = grad.is_some();
        let mut full = if want { vec![0.0; c.len()] } else { vec![] };
        let mut acc = vec![0.0; if want { nu * FIELDS * 3 } else { 0 }];
        let mut total = 0.0;
        for kv in 0..self.v.points() {
            self.contract_v(&c, kv, &mut t);
            acc.iter_mut().for_each(|x| *x = 0.0);
            for ku in 0..npu {
                let k = kv * npu + ku;
                let y = self.jet(&t, ku);
                let w = self.weight(k);
                if !want {
                    total += w * self.density.eval(k, &y)?;
                    continue;
                }
                let (e, g) = self.density.eval_gradient(k, &y)?;
                total += w * e;
                for (ent, &(alpha, beta)) in ORDERS.iter().enumerate() {
                    for (a, n) in self.u.at(alpha, ku).iter().enumerate() {
                        let iu = self.u.index(ku, a);
                        for f in 0..FIELDS {
                            acc[(iu * FIELDS + f) * 3 + beta] += w * n * g[f * ENTRIES + ent];
                        }
                    }
                }
            }
            if want {
                let jv0 = self.v.first[kv];
                for beta in 0..3 {
                    for (b, m) in self.v.at(beta, kv).iter().enumerate() {
                        let row = &mut full[(jv0 + b) * nu * FIELDS..(jv0 + b + 1) * nu * FIELDS];
                        for iu in 0..nu {
                            for f in 0..FIELDS {
                                row[iu * FIELDS + f] += m * acc[(iu * FIELDS + f) * 3 + beta];
                            }
                        }
                    }
                }
            }
        }
        if let Some(grad) = grad {
            self.dofs.free_entries(&full, grad);
            grad.iter_mut().for_each(|g| *g *= self.prefactor);
        }
        let e = self.prefactor * total;
        e.is_finite().then_some(e)
    }

    /// Energy, gradient (written to `grad`) and Hessian (written to `hess`,
    /// of the landscape's dimension and [`TensorLandscape::bandwidth`]).
    /// (`any`: the chain rule of any number of local slots even where the
    /// compiler knows theirs, for the tests.)
    fn evaluate_hessian(
        &self,
        x: &[f64],
        grad: &mut [f64],
        hess: &mut SymBanded,
        any: bool,
    ) -> Option<f64> {
        let this = self;
        on_avx2!(<D: SurfaceDensity> TensorLandscape::<D>::evaluate_hessian_here,
            (this: &TensorLandscape<D>, x: &[f64], grad: &mut [f64], hess: &mut SymBanded, any: bool)
                -> Option<f64>)
    }

    /// [`TensorLandscape::evaluate_hessian`] for the instructions of its
    /// caller (inlined into each).
    #[inline(always)]
    fn evaluate_hessian_here(
        &self,
        x: &[f64],
        grad: &mut [f64],
        hess: &mut SymBanded,
        any: bool,
    ) -> Option<f64> {
        let (nu, npu) = (self.n_u(), self.u.points());
        let (mu, mv) = (self.u.knots.degree() + 1, self.v.degree() + 1);
        let local = mu * mv;
        let mut c = Vec::new();
        self.dofs.fill(x, &mut c);
        let mut t = vec![0.0; nu * FIELDS * 3];
        let mut full_g = vec![0.0; c.len()];
        let kd = self.bandwidth();
        let mut full_h = SymBanded::zeros(c.len(), kd);
        let mut slot = Vec::with_capacity(local);
        // Φ[e][l]: the basis product of jet entry e at local slot l
        let mut phi = vec![0.0; ENTRIES * local];
        let mut th = vec![0.0; ENTRIES * local];
        let mut block = vec![0.0; local * local];
        let mut total = 0.0;
        for kv in 0..self.v.points() {
            self.contract_v(&c, kv, &mut t);
            for ku in 0..npu {
                let k = kv * npu + ku;
                let y = self.jet(&t, ku);
                let (e, g, h) = self.density.eval_hessian(k, &y)?;
                let w = self.weight(k);
                total += w * e;
                slots(self, ku, kv, &mut slot);
                for (ent, &(alpha, beta)) in ORDERS.iter().enumerate() {
                    let (nu_a, nv_b) = (self.u.at(alpha, ku), self.v.at(beta, kv));
                    let row = &mut phi[ent * local..(ent + 1) * local];
                    for a in 0..mu {
                        for b in 0..mv {
                            row[a * mv + b] = nu_a[a] * nv_b[b];
                        }
                    }
                }
                let point = Point {
                    phi: &phi,
                    g: &g,
                    h: &h,
                    w,
                    slot: &slot,
                };
                match if any { 0 } else { local } {
                    16 => point.add::<16>(&mut full_g, &mut full_h),
                    20 => point.add::<20>(&mut full_g, &mut full_h),
                    25 => point.add::<25>(&mut full_g, &mut full_h),
                    _ => point.add_any(local, &mut full_g, &mut full_h, (&mut th, &mut block)),
                }
            }
        }
        self.dofs.free_entries(&full_g, grad);
        grad.iter_mut().for_each(|g| *g *= self.prefactor);
        self.dofs.free_band(&full_h, hess);
        scale(hess, self.prefactor);
        let e = self.prefactor * total;
        e.is_finite().then_some(e)
    }
}

/// One quadrature point's share of the gradient and Hessian: `Φ` (the
/// basis products of each jet entry at each local slot, `ENTRIES × local`
/// row-major), the density's gradient `g` and Hessian `h` by the jet, the
/// point's weight `w` and its slots' interleaved indices of field 0.
struct Point<'a> {
    phi: &'a [f64],
    g: &'a [f64; JET],
    h: &'a JetHessian,
    w: f64,
    slot: &'a [usize],
}

/// Adds `v` to entry `(i, j)` of the upper band of `full`, or to its mirror
/// `(j, i)` below the diagonal: for the diagonal blocks (`same`) only
/// `i ≤ j` (the lower half mirrors it), for the others every entry.
#[inline(always)]
fn add_entry(full: &mut SymBanded, i: usize, j: usize, v: f64, same: bool) {
    if i <= j {
        full.upper_row_mut(i)[j - i] += v;
    } else if !same {
        full.upper_row_mut(j)[i - j] += v;
    }
}

impl Point<'_> {
    /// Adds the point's `w Φᵀ g` to `full_g` and `w Φᵀ H_fg Φ` per pair of
    /// fields `f ≤ g` to `full_h`, for `L` local slots known to the compiler.
    #[inline(always)]
    fn add<const L: usize>(&self, full_g: &mut [f64], full_h: &mut SymBanded) {
        let phi: [[f64; L]; ENTRIES] =
            std::array::from_fn(|e| std::array::from_fn(|l| self.phi[e * L + l]));
        for f in 0..FIELDS {
            for l in 0..L {
                let mut s = 0.0;
                for (e, row) in phi.iter().enumerate() {
                    s += self.g[f * ENTRIES + e] * row[l];
                }
                full_g[self.slot[l] + f] += self.w * s;
            }
        }
        for f in 0..FIELDS {
            for gf in f..FIELDS {
                let mut th = [[0.0; L]; ENTRIES];
                for (e1, out) in th.iter_mut().enumerate() {
                    for (e2, p) in phi.iter().enumerate() {
                        let hv = self.w * self.h[f * ENTRIES + e1][gf * ENTRIES + e2];
                        for l in 0..L {
                            out[l] += hv * p[l];
                        }
                    }
                }
                for l1 in 0..L {
                    let mut row = [0.0; L];
                    for (p, t) in phi.iter().zip(&th) {
                        let c = p[l1];
                        for l2 in 0..L {
                            row[l2] += c * t[l2];
                        }
                    }
                    let i = self.slot[l1] + f;
                    for (l2, v) in row.iter().enumerate() {
                        add_entry(full_h, i, self.slot[l2] + gf, *v, f == gf);
                    }
                }
            }
        }
    }

    /// [`Point::add`] for any number `local` of slots, in the work arrays
    /// `th` (`ENTRIES × local`) and `block` (`local × local`).
    fn add_any(
        &self,
        local: usize,
        full_g: &mut [f64],
        full_h: &mut SymBanded,
        (th, block): (&mut [f64], &mut [f64]),
    ) {
        let phi = self.phi;
        for f in 0..FIELDS {
            for l in 0..local {
                let s: f64 = (0..ENTRIES)
                    .map(|e| self.g[f * ENTRIES + e] * phi[e * local + l])
                    .sum();
                full_g[self.slot[l] + f] += self.w * s;
            }
        }
        for f in 0..FIELDS {
            for gf in f..FIELDS {
                th.iter_mut().for_each(|x| *x = 0.0);
                for e1 in 0..ENTRIES {
                    let out = &mut th[e1 * local..(e1 + 1) * local];
                    for e2 in 0..ENTRIES {
                        let hv = self.w * self.h[f * ENTRIES + e1][gf * ENTRIES + e2];
                        for (o, p) in out.iter_mut().zip(&phi[e2 * local..(e2 + 1) * local]) {
                            *o += hv * p;
                        }
                    }
                }
                block.iter_mut().for_each(|x| *x = 0.0);
                for e1 in 0..ENTRIES {
                    let trow = &th[e1 * local..(e1 + 1) * local];
                    for l1 in 0..local {
                        let p = phi[e1 * local + l1];
                        let out = &mut block[l1 * local..(l1 + 1) * local];
                        for (o, tv) in out.iter_mut().zip(trow) {
                            *o += p * tv;
                        }
                    }
                }
                for l1 in 0..local {
                    let i = self.slot[l1] + f;
                    for l2 in 0..local {
                        add_entry(
                            full_h,
                            i,
                            self.slot[l2] + gf,
                            block[l1 * local + l2],
                            f == gf,
                        );
                    }
                }
            }
        }
    }
}

/// Multiplies every entry of `h` by `s`.
fn scale(h: &mut SymBanded, s: f64) {
    for i in 0..h.n() {
        h.upper_row_mut(i).iter_mut().for_each(|x| *x *= s);
    }
}

impl<D: SurfaceDensity> Landscape for TensorLandscape<D> {
    fn dim(&self) -> usize {
        self.dofs.free()
    }

    fn energy(&self, x: &[f64]) -> Option<f64> {
        self.evaluate(x, None)
    }

    fn gradient(&self, x: &[f64]) -> Option<(f64, Vec<f64>)> {
        let mut grad = vec![0.0; self.dim()];
        let e = self.gradient_into(x, &mut grad)?;
        Some((e, grad))
    }

    fn hessian(&self, x: &[f64]) -> Option<(f64, Vec<f64>, SymBanded)> {
        let mut grad = vec![0.0; self.dim()];
        let mut hess = SymBanded::zeros(self.dim(), self.bandwidth());
        let e = self.hessian_into(x, &mut grad, &mut hess)?;
        Some((e, grad, hess))
    }

    fn gradient_into(&self, x: &[f64], grad: &mut [f64]) -> Option<f64> {
        let e = self.evaluate(x, Some(grad))?;
        grad.iter().all(|g| g.is_finite()).then_some(e)
    }

    /// `hess` must have the landscape's dimension and
    /// [`TensorLandscape::bandwidth`].
    fn hessian_into(&self, x: &[f64], grad: &mut [f64], hess: &mut SymBanded) -> Option<f64> {
        assert!(
            hess.n() == self.dim() && hess.kd() == self.bandwidth(),
            "hessian_into: the matrix has the wrong shape"
        );
        let e = self.evaluate_hessian(x, grad, hess, false)?;
        (grad.iter().all(|g| g.is_finite()) && hess.is_finite()).then_some(e)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::discretization::bspline::Knots;
    use crate::discretization::periodic::PeriodicKnots;

    /// A smooth density coupling every jet entry, depending on the point.
    struct Toy;

    impl Toy {
        fn parts(&self, point: usize, y: &[f64; JET]) -> f64 {
            let c = 1.0 + 0.01 * (point % 7) as f64;
            let s: f64 = y
                .iter()
                .enumerate()
                .map(|(i, v)| (0.3 + 0.1 * i as f64) * v)
                .sum();
            let q: f64 = y
                .iter()
                .enumerate()
                .map(|(i, v)| (1.0 + 0.05 * i as f64) * v * v)
                .sum();
            c * q + 0.2 * s * s * s + (0.5 * s).sin()
        }
    }

    impl SurfaceDensity for Toy {
        fn eval(&self, point: usize, y: &[f64; JET]) -> Option<f64> {
            Some(self.parts(point, y))
        }
        fn eval_gradient(&self, point: usize, y: &[f64; JET]) -> Option<(f64, [f64; JET])> {
            let (e, g, _) = self.eval_hessian(point, y)?;
            Some((e, g))
        }
        fn eval_hessian(
            &self,
            point: usize,
            y: &[f64; JET],
        ) -> Option<(f64, [f64; JET], JetHessian)> {
            let c = 1.0 + 0.01 * (point % 7) as f64;
            let a: [f64; JET] = std::array::from_fn(|i| 0.3 + 0.1 * i as f64);
            let s: f64 = y.iter().zip(&a).map(|(v, w)| v * w).sum();
            let ds = 0.6 * s * s + 0.5 * (0.5 * s).cos();
            let dds = 1.2 * s - 0.25 * (0.5 * s).sin();
            let g = std::array::from_fn(|i| 2.0 * c * (1.0 + 0.05 * i as f64) * y[i] + ds * a[i]);
            let h = std::array::from_fn(|i| {
                std::array::from_fn(|j| {
                    dds * a[i] * a[j]
                        + if i == j {
                            2.0 * c * (1.0 + 0.05 * i as f64)
                        } else {
                            0.0
                        }
                })
            });
            Some((self.parts(point, y), g, h))
        }
    }

    fn toy(n_u: usize, p_u: usize, n_v: usize, p_v: usize) -> TensorLandscape<Toy> {
        TensorLandscape {
            u: PeriodicBasis::new(PeriodicKnots::new(n_u, p_u, 2.5), p_u + 1),
            v: Basis::new(Knots::clamped(n_v, p_v, 1.7), p_v + 1),
            dofs: Dofs::new(n_u * n_v, FIELDS, |i, f| (i < n_u && f != 1).then_some(0.2)),
            density: Toy,
            prefactor: 1.3,
        }
    }

    /// The chain rule for local sizes the compiler knows (16, 20, 25) gives
    /// the any-size chain rule's gradient and Hessian to rounding; the
    /// gradient matches central differences of the energy and the Hessian
    /// those of the gradient (1e-6 of the largest entry), also where `n_u =
    /// p_u + 1` (every function on every span).
    #[test]
    fn the_chain_rule_is_exact_and_the_fixed_sizes_agree() {
        for (n_u, p_u, n_v, p_v) in [(5, 3, 6, 3), (4, 3, 5, 4), (6, 4, 7, 4), (7, 5, 6, 3)] {
            let land = toy(n_u, p_u, n_v, p_v);
            let dim = land.dim();
            let x: Vec<f64> = (0..dim).map(|i| 0.3 * (0.7 * i as f64).sin()).collect();
            let (mut g1, mut g2) = (vec![0.0; dim], vec![0.0; dim]);
            let (mut h1, mut h2) = (
                SymBanded::zeros(dim, land.bandwidth()),
                SymBanded::zeros(dim, land.bandwidth()),
            );
            let e1 = land.evaluate_hessian(&x, &mut g1, &mut h1, false).unwrap();
            let e2 = land.evaluate_hessian(&x, &mut g2, &mut h2, true).unwrap();
            assert_eq!(e1, e2);
            let scale = h2.to_dense().amax();
            assert!((h1.to_dense() - h2.to_dense()).amax() <= 1e-14 * scale);
            assert!(g1
                .iter()
                .zip(&g2)
                .all(|(a, b)| (a - b).abs() <= 1e-14 * scale));
            let (_, g) = land.gradient(&x).unwrap();
            let gs = g.iter().fold(0.0_f64, |a, b| a.max(b.abs()));
            assert!(g.iter().zip(&g1).all(|(a, b)| (a - b).abs() <= 1e-13 * gs));
            let eps = 1e-6;
            for i in 0..dim {
                let (mut a, mut b) = (x.clone(), x.clone());
                a[i] += eps;
                b[i] -= eps;
                let fd = (land.energy(&a).unwrap() - land.energy(&b).unwrap()) / (2.0 * eps);
                assert!((fd - g[i]).abs() <= 1e-6 * gs, "g[{i}]: {fd} vs {}", g[i]);
                let (ga, gb) = (land.gradient(&a).unwrap().1, land.gradient(&b).unwrap().1);
                for j in 0..dim {
                    let fd = (ga[j] - gb[j]) / (2.0 * eps);
                    assert!((fd - h1.get(i, j)).abs() <= 1e-6 * scale, "H[{i}, {j}]");
                }
            }
        }
    }
}
