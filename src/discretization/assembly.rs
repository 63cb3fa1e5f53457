//! A landscape built from a local energy density on B-spline fields: the energy
//! `prefactor · ∫₀^L w(y(v)) dv` by Gauss quadrature, where `y` is a short vector of
//! field values and derivatives at a point. Gradient and Hessian are exact: the
//! density gives its own at each Gauss point ([`Density::eval_gradient`],
//! [`Density::eval_hessian`]; forward-mode dual numbers unless it has better) and
//! they are assembled through the basis functions. A [`StretchProjection`] adds the
//! stretching energy of the strains' moments against the splines of one degree
//! lower (B-bar), `½ K bᵀAb`: its Hessian couples the coefficients that share a
//! moment or two moments that `A` couples, a wider band.

use crate::discretization::bspline::Basis;
use crate::discretization::dofs::Dofs;
use crate::discretization::projection::StretchProjection;
use crate::numerics::banded::SymBanded;
use crate::numerics::landscape::Landscape;
use crate::numerics::scalar::{Grad, Hess, Scalar};
use crate::numerics::vector::dot;
use std::cell::RefCell;

thread_local! {
    /// Each thread's work arrays for the evaluations, grown to the largest
    /// landscape seen and reused, so that an evaluation on a thread allocates
    /// nothing for them after its first. An evaluation holds them while it
    /// runs and never starts another inside it (a density is a local formula
    /// of its point), so the borrow is never nested.
    static WORK: RefCell<Work> = RefCell::new(Work::default());
}

/// The work arrays of one evaluation.
#[derive(Default)]
struct Work {
    /// The interleaved full coefficients ([`Dofs::fill`]).
    coefficients: Vec<f64>,
    /// The gradient by the interleaved full coefficients.
    full_gradient: Vec<f64>,
    /// The Hessian by the interleaved full coefficients (band as the free one's).
    full_hessian: SymBanded,
    /// A point's `t_j = (h B)_j` by local slot, for each local variable `j`
    /// (for the degrees that `by_degree!` reads at run time).
    t: Vec<f64>,
}

/// The two stretching strains (rod `[0]`, connector `[1]`) at every quadrature
/// point `k` with their derivatives, for the projected stretching energy's
/// Hessian ([`SplineLandscape::strain_derivatives`]); `nloc = fields · (p + 1)`
/// local coefficients and `M` local variables per point.
struct StrainDerivatives {
    /// `[(k · M + j) · nloc + α]`: the derivative of local variable `j` by local
    /// coefficient `α` ([`SplineLandscape::chain`] at each point).
    chain: Vec<f64>,
    /// `ε_c` at `[k]`.
    eps: [Vec<f64>; 2],
    /// `∂ε_c/∂c_α` at `[k · nloc + α]`.
    gradient: [Vec<f64>; 2],
    /// `∂²ε_c/∂y_j∂y_l` at `[(k · M + j) · M + l]`.
    second: [Vec<f64>; 2],
}

/// One more than the largest field index of `variables` (0 for none).
const fn fields_of<const M: usize>(variables: &[(usize, usize); M]) -> usize {
    let mut fields = 0;
    let mut j = 0;
    while j < M {
        if variables[j].0 + 1 > fields {
            fields = variables[j].0 + 1;
        }
        j += 1;
    }
    fields
}

/// The quadrature points whose density Hessians an evaluation makes before it
/// assembles them ([`SplineLandscape::local_hessians`]).
const POINT_RUN: usize = 16;

/// The most fields a [`Density`] may have.
pub const MAX_FIELDS: usize = 3;

/// Where each field's variables begin in `variables`: entry `f` is the first
/// variable of a field `≥ f` (`M` if none), so that field `f`'s are `[f] ..
/// [f + 1]`; fails to compile unless the variables belong to at most
/// [`MAX_FIELDS`] fields and are ordered by field and, within one, by strictly
/// increasing derivative order (0, 1, 2: so at most three per field).
const fn field_variables<const M: usize>(
    variables: &[(usize, usize); M],
) -> [usize; MAX_FIELDS + 1] {
    let mut j = 0;
    while j < M {
        assert!(
            variables[j].0 < MAX_FIELDS,
            "a density has at most MAX_FIELDS fields"
        );
        assert!(
            j == 0
                || variables[j - 1].0 < variables[j].0
                || variables[j - 1].0 == variables[j].0 && variables[j - 1].1 < variables[j].1,
            "variables ordered by field and, within a field, by increasing derivative order"
        );
        assert!(variables[j].1 <= 2, "derivative orders 0, 1 and 2");
        j += 1;
    }
    let mut start = [M; MAX_FIELDS + 1];
    let mut f = 0;
    while f <= MAX_FIELDS {
        let mut j = 0;
        while j < M && variables[j].0 < f {
            j += 1;
        }
        start[f] = j;
        f += 1;
    }
    start
}

/// An energy density `w(y)` per unit `v`, of `M` local variables.
pub trait Density<const M: usize>: Sync {
    /// What local variable `j` is: `(field, derivative order)`, with order 0, 1 or 2.
    const VARIABLES: [(usize, usize); M];

    /// The number of fields the variables belong to (one more than the largest
    /// field index).
    const FIELDS: usize = fields_of(&Self::VARIABLES);

    /// The variables of each field `f`, `FIELD_VARIABLES[f] .. FIELD_VARIABLES[f + 1]`
    /// (a density of more than [`MAX_FIELDS`] fields, or whose variables are
    /// not ordered by field and then by increasing derivative order, does not
    /// compile).
    const FIELD_VARIABLES: [usize; MAX_FIELDS + 1] = field_variables(&Self::VARIABLES);

    /// The density at quadrature point `point` for local values `y`, or `None` where
    /// the shape is not admissible there.
    fn eval<T: Scalar>(&self, point: usize, y: [T; M]) -> Option<T>;

    /// The density and its gradient by `y` at quadrature point `point`, or `None`
    /// where the shape is not admissible there; by default [`Density::eval`] on
    /// forward-mode dual numbers.
    fn eval_gradient(&self, point: usize, y: [f64; M]) -> Option<(f64, [f64; M])> {
        let w = self.eval(point, std::array::from_fn(|j| Grad::<M>::variable(y[j], j)))?;
        Some((w.re, w.d))
    }

    /// The density, its gradient and its (symmetric) Hessian by `y` at quadrature
    /// point `point`, or `None` where the shape is not admissible there; by
    /// default [`Density::eval`] on second-order dual numbers.
    #[allow(clippy::type_complexity)]
    fn eval_hessian(&self, point: usize, y: [f64; M]) -> Option<(f64, [f64; M], [[f64; M]; M])> {
        let w = self.eval(point, std::array::from_fn(|j| Hess::<M>::variable(y[j], j)))?;
        let h = std::array::from_fn(|i| std::array::from_fn(|j| w.second(i, j)));
        Some((w.re, w.d, h))
    }

    /// The strains a [`StretchProjection`] projects before squaring them (the rod
    /// and connector stretches minus one) at quadrature point `point`, or `None`
    /// where the shape is not admissible there. Only landscapes with a projection
    /// call it; a density without stretching strains keeps this default.
    fn stretches<T: Scalar>(&self, _point: usize, _y: [T; M]) -> Option<[T; 2]> {
        None
    }
}

/// The landscape of the free spline coefficients under a [`Density`].
#[derive(Clone, Debug)]
pub struct SplineLandscape<D, const M: usize> {
    pub basis: Basis,
    pub dofs: Dofs,
    pub density: D,
    /// Constant factor in front of the integral (`ρ · 2πR0` for the pellicle).
    pub prefactor: f64,
    /// The projected stretching energy, where the scene asks for it (the density
    /// then leaves the stretching terms out).
    pub projection: Option<StretchProjection>,
}

impl<D: Density<M>, const M: usize> SplineLandscape<D, M> {
    /// Half-bandwidth of the Hessian in the free ordering.
    pub fn bandwidth(&self) -> usize {
        let reach = match &self.projection {
            Some(p) => p.coupling.max(self.basis.degree()),
            None => self.basis.degree(),
        };
        self.dofs.fields() * (reach + 1) - 1
    }

    /// The local variables at quadrature point `k` for the interleaved full
    /// coefficients `c` ([`Dofs::fill`]). `P1` is the number `p + 1` of basis
    /// functions per point, or 0 for any degree (see [`by_degree`]).
    fn local<const P1: usize>(&self, c: &[f64], k: usize) -> [f64; M] {
        debug_assert_eq!(self.dofs.fields(), D::FIELDS);
        let m = if P1 > 0 { P1 } else { self.basis.degree() + 1 };
        let fields = D::FIELDS;
        let first = self.basis.first[k] * fields;
        let c = &c[first..first + m * fields];
        let mut y = [0.0; M];
        for (y, (f, d)) in y.iter_mut().zip(D::VARIABLES) {
            for (a, b) in self.basis.at(d, k)[..m].iter().enumerate() {
                *y += b * c[a * fields + f];
            }
        }
        y
    }

    /// The local variables at every quadrature point for free coefficients `x`.
    pub fn local_values(&self, x: &[f64]) -> Vec<[f64; M]> {
        let mut c = Vec::new();
        self.dofs.fill(x, &mut c);
        (0..self.basis.points())
            .map(|k| self.local::<0>(&c, k))
            .collect()
    }

    /// The energy of each quadrature point, `prefactor · weight · w` plus its share
    /// of the projected stretching energy (energy units; their sum is the energy),
    /// or `None` where the shape is inadmissible.
    pub fn point_energies(&self, x: &[f64]) -> Option<Vec<f64>> {
        let projected = self.projected_point_energies(x)?;
        self.local_values(x)
            .into_iter()
            .enumerate()
            .map(|(k, y)| {
                let w = self.density.eval::<f64>(k, y)?;
                Some(self.prefactor * self.basis.weight[k] * w + projected[k][0] + projected[k][1])
            })
            .collect()
    }

    /// Free index of the local coefficient `a` of field `f` at point `k`.
    fn free_index(&self, k: usize, f: usize, a: usize) -> Option<usize> {
        self.dofs.index(self.basis.first[k] + a, f)
    }

    /// `b[j · nloc + f (p + 1) + a]`: the derivative of local variable `j` at point
    /// `k` by the local coefficient `a` of field `f` (`nloc = fields · (p + 1)`).
    fn chain(&self, k: usize, b: &mut [f64]) {
        let m = self.basis.degree() + 1;
        let nloc = self.dofs.fields() * m;
        b.iter_mut().for_each(|v| *v = 0.0);
        for (j, &(f, d)) in D::VARIABLES.iter().enumerate() {
            b[j * nloc + f * m..j * nloc + (f + 1) * m].copy_from_slice(self.basis.at(d, k));
        }
    }

    /// The two stretching strains at every point (values only).
    fn all_stretches(&self, values: &[[f64; M]]) -> Option<[Vec<f64>; 2]> {
        let mut eps = [vec![0.0; values.len()], vec![0.0; values.len()]];
        for (k, y) in values.iter().enumerate() {
            let st = self.density.stretches::<f64>(k, *y)?;
            eps[0][k] = st[0];
            eps[1][k] = st[1];
        }
        Some(eps)
    }

    /// The projected stretching energy over the prefactor, `Σ_c ½ K_c b_cᵀ A b_c`,
    /// for the local variables `values` of every point.
    fn projected_energy(&self, p: &StretchProjection, values: &[[f64; M]]) -> Option<f64> {
        let eps = self.all_stretches(values)?;
        let mut total = 0.0;
        for (c, k) in p.moduli.iter().enumerate() {
            if *k != 0.0 {
                let b = p.moments(&self.basis.weight, &eps[c]);
                total += 0.5 * k * dot(&b, &p.a.mul_vec(&b));
            }
        }
        Some(total)
    }

    /// The projected stretching energy of each quadrature point for the rod
    /// (`[0]`) and connector (`[1]`) strains, `prefactor · weight · ½ K_c ε_c ε̂_c`
    /// (energy units; their sum is the projected energy `½ K bᵀAb`, since `bᵀAb =
    /// Σ_k w_k ε_k ε̂_k`); zeros without a projection.
    pub fn projected_point_energies(&self, x: &[f64]) -> Option<Vec<[f64; 2]>> {
        let mut out = vec![[0.0; 2]; self.basis.points()];
        let Some(p) = &self.projection else {
            return Some(out);
        };
        let eps = self.all_stretches(&self.local_values(x))?;
        for (c, k) in p.moduli.iter().enumerate() {
            if *k != 0.0 {
                let hat = p.smoothed(&p.moments(&self.basis.weight, &eps[c]));
                for (pt, o) in out.iter_mut().enumerate() {
                    o[c] = self.prefactor * self.basis.weight[pt] * 0.5 * k * eps[c][pt] * hat[pt];
                }
            }
        }
        out.iter().flatten().all(|e| e.is_finite()).then_some(out)
    }

    /// Adds the projected stretching energy's gradient (times the prefactor),
    /// `K Σ_k w_k ε̂_k ∇ε_k`, to `grad`; returns the energy over the prefactor.
    fn projected_gradient(
        &self,
        p: &StretchProjection,
        values: &[[f64; M]],
        grad: &mut [f64],
    ) -> Option<f64> {
        let m = self.basis.degree() + 1;
        let nloc = self.dofs.fields() * m;
        let points = values.len();
        let mut b = vec![0.0; M * nloc];
        let mut eps = [vec![0.0; points], vec![0.0; points]];
        let mut gl = [vec![0.0; points * nloc], vec![0.0; points * nloc]];
        for (k, y) in values.iter().enumerate() {
            let yd: [Grad<M>; M] = std::array::from_fn(|j| Grad::variable(y[j], j));
            let st = self.density.stretches(k, yd)?;
            self.chain(k, &mut b);
            for (c, e) in st.iter().enumerate() {
                eps[c][k] = e.re;
                let g = e.d;
                for al in 0..nloc {
                    gl[c][k * nloc + al] = (0..M).map(|j| g[j] * b[j * nloc + al]).sum();
                }
            }
        }
        let mut total = 0.0;
        for (c, kc) in p.moduli.iter().enumerate() {
            if *kc == 0.0 {
                continue;
            }
            let moments = p.moments(&self.basis.weight, &eps[c]);
            total += 0.5 * kc * dot(&moments, &p.a.mul_vec(&moments));
            for (k, e) in p.smoothed(&moments).iter().enumerate() {
                let coef = self.prefactor * kc * self.basis.weight[k] * e;
                for al in 0..nloc {
                    if let Some(i) = self.free_index(k, al / m, al % m) {
                        grad[i] += coef * gl[c][k * nloc + al];
                    }
                }
            }
        }
        Some(total)
    }

    /// Adds the projected stretching energy's gradient and Hessian (times the
    /// prefactor) to `grad` and `hess`; returns the energy over the prefactor.
    /// With `J_i = ∇b_i = Σ_k w_k N_i(v_k) ∇ε_k`: gradient `K Σ_k w_k ε̂_k ∇ε_k`,
    /// Hessian `K (Jᵀ A J + Σ_k w_k ε̂_k ∇²ε_k)`.
    fn projected_hessian(
        &self,
        p: &StretchProjection,
        values: &[[f64; M]],
        grad: &mut [f64],
        hess: &mut SymBanded,
    ) -> Option<f64> {
        let d = self.strain_derivatives(values)?;
        let mut total = 0.0;
        for (c, kc) in p.moduli.iter().enumerate() {
            if *kc == 0.0 {
                continue;
            }
            let moments = p.moments(&self.basis.weight, &d.eps[c]);
            total += 0.5 * kc * dot(&moments, &p.a.mul_vec(&moments));
            let hat = p.smoothed(&moments);
            self.add_projected_local(&d, (c, *kc), &hat, grad, hess);
            self.add_projected_moments(p, *kc, &d.gradient[c], hess);
        }
        Some(total)
    }

    /// The two stretching strains at every point of `values`, with their
    /// derivatives by the local coefficients and by the local variables
    /// (`None` where the density gives no strains at a point).
    fn strain_derivatives(&self, values: &[[f64; M]]) -> Option<StrainDerivatives> {
        let m = self.basis.degree() + 1;
        let nloc = self.dofs.fields() * m;
        let points = values.len();
        let mut b = vec![0.0; points * M * nloc];
        let mut eps = [vec![0.0; points], vec![0.0; points]];
        let mut gl = [vec![0.0; points * nloc], vec![0.0; points * nloc]];
        let mut hy = [vec![0.0; points * M * M], vec![0.0; points * M * M]];
        for (k, y) in values.iter().enumerate() {
            let yd: [Hess<M>; M] = std::array::from_fn(|j| Hess::variable(y[j], j));
            let st = self.density.stretches(k, yd)?;
            let bk = &mut b[k * M * nloc..(k + 1) * M * nloc];
            self.chain(k, bk);
            for (c, e) in st.iter().enumerate() {
                eps[c][k] = e.re;
                for al in 0..nloc {
                    gl[c][k * nloc + al] = (0..M).map(|j| e.d[j] * bk[j * nloc + al]).sum();
                }
                for j in 0..M {
                    for l in 0..M {
                        hy[c][(k * M + j) * M + l] = e.second(j, l);
                    }
                }
            }
        }
        Some(StrainDerivatives {
            chain: b,
            eps,
            gradient: gl,
            second: hy,
        })
    }

    /// Adds the local part of strain `c`'s projected stretching energy (modulus
    /// `kc`, times the prefactor), `K Σ_k w_k ε̂_k (∇ε_k, ∇²ε_k)`, to `grad` and
    /// `hess`; `hat` is the smoothed moments `ε̂` at each point.
    fn add_projected_local(
        &self,
        d: &StrainDerivatives,
        (c, kc): (usize, f64),
        hat: &[f64],
        grad: &mut [f64],
        hess: &mut SymBanded,
    ) {
        let m = self.basis.degree() + 1;
        let nloc = self.dofs.fields() * m;
        let mut hloc = vec![0.0; nloc * nloc];
        let mut hb = vec![0.0; M * nloc];
        for (k, e) in hat.iter().enumerate() {
            let coef = self.prefactor * kc * self.basis.weight[k] * e;
            let bk = &d.chain[k * M * nloc..(k + 1) * M * nloc];
            let h = &d.second[c][k * M * M..(k + 1) * M * M];
            for j in 0..M {
                for al in 0..nloc {
                    hb[j * nloc + al] = (0..M).map(|l| h[j * M + l] * bk[l * nloc + al]).sum();
                }
            }
            for al in 0..nloc {
                hloc[al * nloc..(al + 1) * nloc]
                    .iter_mut()
                    .enumerate()
                    .for_each(|(be, v)| {
                        *v = (0..M).map(|j| bk[j * nloc + al] * hb[j * nloc + be]).sum();
                    });
            }
            for al in 0..nloc {
                let Some(i) = self.free_index(k, al / m, al % m) else {
                    continue;
                };
                grad[i] += coef * d.gradient[c][k * nloc + al];
                for be in 0..nloc {
                    let Some(i2) = self.free_index(k, be / m, be % m) else {
                        continue;
                    };
                    if i <= i2 && hloc[al * nloc + be] != 0.0 {
                        hess.add(i, i2, coef * hloc[al * nloc + be]);
                    }
                }
            }
        }
    }

    /// `J_i = Σ_k w_k N_i(v_k) ∇ε_k` of each moment `i` for one strain's
    /// gradient `gl` by the local coefficients (`gl[k · nloc + α]`): rows of
    /// `width` over the coefficient slots `coefficient · fields + field` from
    /// `reach[i].0 · fields`; with `width`.
    fn moment_rows(&self, p: &StretchProjection, gl: &[f64]) -> (Vec<f64>, usize) {
        let fields = self.dofs.fields();
        let m = self.basis.degree() + 1;
        let nloc = fields * m;
        let width = (m + p.coupling) * fields;
        let mut rows = vec![0.0; p.splines * width];
        for k in 0..gl.len() / nloc {
            for (a, n) in p.at(k).iter().enumerate() {
                let i = p.first[k] + a;
                let base = p.reach[i].0;
                for al in 0..nloc {
                    let slot = (self.basis.first[k] + al % m - base) * fields + al / m;
                    rows[i * width + slot] += self.basis.weight[k] * n * gl[k * nloc + al];
                }
            }
        }
        (rows, width)
    }

    /// Adds the moment part of one strain's projected stretching energy
    /// (modulus `kc`, times the prefactor), `K Jᵀ A J = K Σ_ij A_ij J_i J_jᵀ`, to
    /// `hess`; `gl` is the strain's gradient by the local coefficients.
    fn add_projected_moments(
        &self,
        p: &StretchProjection,
        kc: f64,
        gl: &[f64],
        hess: &mut SymBanded,
    ) {
        let fields = self.dofs.fields();
        let (rows, width) = self.moment_rows(p, gl);
        let free = |i: usize, slot: usize| {
            let base = p.reach[i].0;
            self.dofs.index(base + slot / fields, slot % fields)
        };
        for i in 0..p.splines {
            for j in i..(i + p.a.kd() + 1).min(p.splines) {
                let aij = self.prefactor * kc * p.a.get(i, j);
                let (ri, rj) = (
                    &rows[i * width..(i + 1) * width],
                    &rows[j * width..(j + 1) * width],
                );
                for (s1, x1) in ri.iter().enumerate() {
                    let Some(u) = (*x1 != 0.0).then(|| free(i, s1)).flatten() else {
                        continue;
                    };
                    for (s2, x2) in rj.iter().enumerate() {
                        let Some(v) = (*x2 != 0.0).then(|| free(j, s2)).flatten() else {
                            continue;
                        };
                        // the pair (i, j) and, for i ≠ j, (j, i)
                        if i == j {
                            if u <= v {
                                hess.add(u, v, aij * x1 * x2);
                            }
                        } else if u == v {
                            hess.add(u, v, 2.0 * aij * x1 * x2);
                        } else {
                            hess.add(u, v, aij * x1 * x2);
                        }
                    }
                }
            }
        }
    }
}

/// `$s.$method::<P1>(args)` with `P1 = p + 1` known to the compiler for the
/// common degrees `p = 3 … 7` (so that the local loops are unrolled), and `P1 =
/// 0` (the degree read at run time) for the others.
macro_rules! by_degree {
    ($s:expr, $method:ident, $($arg:expr),*) => {
        match $s.basis.degree() + 1 {
            4 => $s.$method::<4>($($arg),*),
            5 => $s.$method::<5>($($arg),*),
            6 => $s.$method::<6>($($arg),*),
            7 => $s.$method::<7>($($arg),*),
            8 => $s.$method::<8>($($arg),*),
            _ => $s.$method::<0>($($arg),*),
        }
    };
}

impl<D: Density<M>, const M: usize> SplineLandscape<D, M> {
    /// The density's integral over the prefactor, or `None` where the shape is
    /// inadmissible (`P1` as for [`SplineLandscape::local`]).
    fn local_energies<const P1: usize>(&self, x: &[f64], work: &mut Work) -> Option<f64> {
        self.dofs.fill(x, &mut work.coefficients);
        let c = &work.coefficients;
        let mut total = 0.0;
        for k in 0..self.basis.points() {
            total += self.basis.weight[k] * self.density.eval::<f64>(k, self.local::<P1>(c, k))?;
        }
        Some(total)
    }

    /// Writes the density's gradient (times the prefactor) to `grad`; returns its
    /// integral over the prefactor, or `None` where the shape is inadmissible.
    /// The gradient is gathered by the full interleaved coefficients and its free
    /// entries then copied out (`P1` as for [`SplineLandscape::local`]).
    fn local_gradients<const P1: usize>(
        &self,
        x: &[f64],
        work: &mut Work,
        grad: &mut [f64],
    ) -> Option<f64> {
        let vars = D::VARIABLES;
        let m = if P1 > 0 { P1 } else { self.basis.degree() + 1 };
        let fields = D::FIELDS;
        self.dofs.fill(x, &mut work.coefficients);
        work.full_gradient.clear();
        work.full_gradient.resize(work.coefficients.len(), 0.0);
        let (c, full) = (&work.coefficients, &mut work.full_gradient);
        let mut total = 0.0;
        for k in 0..self.basis.points() {
            let (w, dw) = self.density.eval_gradient(k, self.local::<P1>(c, k))?;
            total += self.basis.weight[k] * w;
            let wk = self.basis.weight[k] * self.prefactor;
            let first = self.basis.first[k] * fields;
            let out = &mut full[first..first + m * fields];
            for (j, &(f, d)) in vars.iter().enumerate() {
                let gj = wk * dw[j];
                for (a, n) in self.basis.at(d, k)[..m].iter().enumerate() {
                    out[a * fields + f] += gj * n;
                }
            }
        }
        self.dofs.free_entries(full, grad);
        Some(total)
    }

    /// Writes the density's gradient and Hessian (times the prefactor) to `grad`
    /// and `hess`; returns its integral over the prefactor, or `None` where the
    /// shape is inadmissible (`P1` as for [`SplineLandscape::local`]).
    ///
    /// Both are gathered by the interleaved full coefficients, where a point's
    /// `fields · (p + 1)` coefficients are consecutive (slot `a · fields + f` for
    /// basis function `a` of field `f`), so that its local Hessian `Bᵀ h B` (`B`
    /// the basis values of each local variable) adds to consecutive entries of
    /// the band ([`SplineLandscape::add_point_hessian`] for the degrees the
    /// compiler knows, [`SplineLandscape::add_point_hessian_any`] for the
    /// others); the free rows and columns are then copied out.
    fn local_hessians<const P1: usize>(
        &self,
        x: &[f64],
        work: &mut Work,
        grad: &mut [f64],
        hess: &mut SymBanded,
    ) -> Option<f64> {
        let vars = D::VARIABLES;
        let m = if P1 > 0 { P1 } else { self.basis.degree() + 1 };
        let fields = D::FIELDS;
        let nloc = fields * m;
        self.dofs.fill(x, &mut work.coefficients);
        let size = work.coefficients.len();
        work.full_gradient.clear();
        work.full_gradient.resize(size, 0.0);
        work.full_hessian.reset(size, hess.kd());
        work.t.clear();
        if P1 == 0 {
            work.t.resize(M * nloc, 0.0);
        }
        let (c, full_g, full_h, t) = (
            &work.coefficients,
            &mut work.full_gradient,
            &mut work.full_hessian,
            &mut work.t,
        );
        let mut total = 0.0;
        // the density's derivatives of a run of points first, then their
        // assembly, in the same point order (the same sums): each of the two
        // loops, some 20 KB of code, then stays in the instruction cache,
        // which the two together overflow
        let mut local = [(0.0, [0.0; M], [[0.0; M]; M]); POINT_RUN];
        let points = self.basis.points();
        for start in (0..points).step_by(POINT_RUN) {
            let run = start..(start + POINT_RUN).min(points);
            for (k, out) in run.clone().zip(&mut local) {
                *out = self.density.eval_hessian(k, self.local::<P1>(c, k))?;
            }
            for (k, (w, dw, hw)) in run.zip(&local) {
                total += self.basis.weight[k] * w;
                let wk = self.basis.weight[k] * self.prefactor;
                let first = self.basis.first[k] * fields;
                let out = &mut full_g[first..first + nloc];
                for (j, &(f, d)) in vars.iter().enumerate() {
                    let gj = wk * dw[j];
                    for (a, n) in self.basis.at(d, k)[..m].iter().enumerate() {
                        out[a * fields + f] += gj * n;
                    }
                }
                if P1 > 0 {
                    self.add_point_hessian::<P1>(k, wk, hw, first, full_h);
                } else {
                    self.add_point_hessian_any(k, wk, hw, first, full_h, t);
                }
            }
        }
        self.dofs.free_entries(full_g, grad);
        self.dofs.free_band(full_h, hess);
        Some(total)
    }
}

impl<D: Density<M>, const M: usize> SplineLandscape<D, M> {
    /// Adds `wk Bᵀ h B`, the local Hessian of quadrature point `k` (`h` the
    /// density's Hessian by the local variables, `B` their basis values, `wk`
    /// the point's weight times the prefactor), to the interleaved full Hessian
    /// `full` at its point's first slot `first`, for a degree known to the
    /// compiler (`P1 = p + 1 > 0`), by blocks of fields `f ≤ g`
    /// ([`SplineLandscape::add_block`]).
    fn add_point_hessian<const P1: usize>(
        &self,
        k: usize,
        wk: f64,
        h: &[[f64; M]; M],
        first: usize,
        full: &mut SymBanded,
    ) {
        let n: [[f64; P1]; M] = std::array::from_fn(|j| {
            let nj = self.basis.at(D::VARIABLES[j].1, k);
            std::array::from_fn(|a| nj[a])
        });
        let w = full.kd() + 1;
        let rows = full.rows_mut(first, D::FIELDS * P1);
        // the blocks one by one, so that each one's fields are constants
        self.add_block::<0, 0, P1>(wk, h, &n, w, rows);
        self.add_block::<0, 1, P1>(wk, h, &n, w, rows);
        self.add_block::<0, 2, P1>(wk, h, &n, w, rows);
        self.add_block::<1, 1, P1>(wk, h, &n, w, rows);
        self.add_block::<1, 2, P1>(wk, h, &n, w, rows);
        self.add_block::<2, 2, P1>(wk, h, &n, w, rows);
    }

    /// Adds block `(F, G)` (`F ≤ G`; nothing for a field the density does not
    /// have) of a point's local Hessian `wk Bᵀ h B` to `rows`, the point's rows
    /// of the upper band (each `w` long): `t_j = Σ_{l of G} wk h_jl N_l` for
    /// each variable `j` of field `F`, then row `a` of the block is `Σ_{j of F}
    /// N_j(a) t_j`. Each entry is added once, on or right of the diagonal: the
    /// lower half of a diagonal block is left out, and an entry of an
    /// off-diagonal block below the diagonal goes to its mirror.
    #[inline(always)]
    fn add_block<const F: usize, const G: usize, const P1: usize>(
        &self,
        wk: f64,
        h: &[[f64; M]; M],
        n: &[[f64; P1]; M],
        w: usize,
        rows: &mut [f64],
    ) {
        if G >= D::FIELDS {
            return;
        }
        let (fields, range) = (D::FIELDS, D::FIELD_VARIABLES);
        let vars = range[F]..range[F + 1];
        // a field has at most three variables (orders 0, 1, 2: field_variables)
        let mut t = [[0.0; P1]; 3];
        for (tj, j) in t.iter_mut().zip(vars.clone()) {
            for l in range[G]..range[G + 1] {
                let c = wk * h[j][l];
                for b in 0..P1 {
                    tj[b] += c * n[l][b];
                }
            }
        }
        for a in 0..P1 {
            let mut row = [0.0; P1];
            for (tj, j) in t.iter().zip(vars.clone()) {
                for b in 0..P1 {
                    row[b] += n[j][a] * tj[b];
                }
            }
            let s1 = a * fields + F;
            for (b, v) in row.iter().enumerate() {
                let s2 = b * fields + G;
                if s1 <= s2 {
                    rows[s1 * w + s2 - s1] += v;
                } else if F != G {
                    rows[s2 * w + s1 - s2] += v;
                }
            }
        }
    }

    /// [`SplineLandscape::add_point_hessian`] for any degree, with `t` of
    /// length `M · fields · (p + 1)` as work array: with `t_j = wk (h B)_j` by
    /// slot, row `(a, f)` of the local Hessian is `Σ_{j of field f} N_j(a) t_j`,
    /// added on and right of the diagonal only.
    fn add_point_hessian_any(
        &self,
        k: usize,
        wk: f64,
        h: &[[f64; M]; M],
        first: usize,
        full: &mut SymBanded,
        t: &mut [f64],
    ) {
        let m = self.basis.degree() + 1;
        let (fields, vars) = (D::FIELDS, D::VARIABLES);
        let nloc = fields * m;
        t.iter_mut().for_each(|v| *v = 0.0);
        for (j, tj) in t.chunks_exact_mut(nloc).enumerate() {
            for (l, &(g, dl)) in vars.iter().enumerate() {
                let hjl = wk * h[j][l];
                for (b, n) in self.basis.at(dl, k).iter().enumerate() {
                    tj[b * fields + g] += hjl * n;
                }
            }
        }
        for (j, &(f, d)) in vars.iter().enumerate() {
            let tj = &t[j * nloc..(j + 1) * nloc];
            for (a, &n) in self.basis.at(d, k).iter().enumerate() {
                let slot = a * fields + f;
                let row = &mut full.upper_row_mut(first + slot)[..nloc - slot];
                for (v, tv) in row.iter_mut().zip(&tj[slot..]) {
                    *v += n * tv;
                }
            }
        }
    }
}

impl<D: Density<M>, const M: usize> Landscape for SplineLandscape<D, M> {
    fn dim(&self) -> usize {
        self.dofs.free()
    }

    fn energy(&self, x: &[f64]) -> Option<f64> {
        let mut total = WORK.with_borrow_mut(|work| by_degree!(self, local_energies, x, work))?;
        if let Some(p) = &self.projection {
            total += self.projected_energy(p, &self.local_values(x))?;
        }
        let e = self.prefactor * total;
        e.is_finite().then_some(e)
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

    /// Allocates nothing (after a thread's first evaluation) in the standard
    /// stretching form; the projected form allocates its moment arrays.
    fn gradient_into(&self, x: &[f64], grad: &mut [f64]) -> Option<f64> {
        let mut total =
            WORK.with_borrow_mut(|work| by_degree!(self, local_gradients, x, work, grad))?;
        if let Some(p) = &self.projection {
            total += self.projected_gradient(p, &self.local_values(x), grad)?;
        }
        let e = self.prefactor * total;
        (e.is_finite() && grad.iter().all(|g| g.is_finite())).then_some(e)
    }

    /// Allocates nothing (after a thread's first evaluation) in the standard
    /// stretching form; the projected form allocates its moment arrays. `hess`
    /// must have the landscape's dimension and [`SplineLandscape::bandwidth`].
    fn hessian_into(&self, x: &[f64], grad: &mut [f64], hess: &mut SymBanded) -> Option<f64> {
        assert!(
            hess.n() == self.dim() && hess.kd() == self.bandwidth(),
            "hessian_into: the matrix has the wrong shape"
        );
        let mut total =
            WORK.with_borrow_mut(|work| by_degree!(self, local_hessians, x, work, grad, hess))?;
        if let Some(p) = &self.projection {
            total += self.projected_hessian(p, &self.local_values(x), grad, hess)?;
        }
        let e = self.prefactor * total;
        (e.is_finite() && grad.iter().all(|g| g.is_finite()) && hess.is_finite()).then_some(e)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::discretization::bspline::Knots;

    /// A density of three fields whose variables skip orders and a field's
    /// value, and whose Hessian couples every pair of them.
    struct Coupled;

    impl Density<6> for Coupled {
        const VARIABLES: [(usize, usize); 6] = [(0, 0), (0, 1), (0, 2), (1, 1), (2, 0), (2, 2)];

        fn eval<T: Scalar>(&self, point: usize, y: [T; 6]) -> Option<T> {
            let c = 1.0 + 0.1 * point as f64;
            let s = y[0] * y[1] + y[2] * y[3] * c + y[4] * y[5] + y[1] * y[5] + y[3] * y[4];
            Some(s * s + y[0] * y[0] * y[3] + y[2] * y[4] * y[4] * c + y[5] * y[5] * y[1])
        }
    }

    #[test]
    fn field_variables_are_the_ranges_of_each_field() {
        assert_eq!(Coupled::FIELD_VARIABLES, [0, 3, 4, 6]);
        assert_eq!(field_variables(&[(0, 0), (0, 1), (0, 2)]), [0, 3, 3, 3]);
        assert_eq!(field_variables(&[(0, 1), (2, 0), (2, 2)]), [0, 1, 1, 3]);
    }

    /// The Hessians of the degrees the compiler knows (`p + 1 = 4 … 8`, by
    /// blocks of fields) equal the any-degree assembly's to rounding, with the
    /// same energy and gradient, on a mesh where some coefficients are fixed.
    #[test]
    fn the_fixed_degree_assembly_agrees_with_the_any_degree_one() {
        for p in 3..=7 {
            let n = p + 6;
            let land = SplineLandscape {
                basis: Basis::new(Knots::clamped(n, p, 2.0), p + 1),
                dofs: Dofs::new(n, 3, |i, f| {
                    (i == 0 && f != 1 || i == n - 1 && f == 2).then_some(0.3)
                }),
                density: Coupled,
                prefactor: 1.3,
                projection: None,
            };
            let dim = land.dim();
            let x: Vec<f64> = (0..dim).map(|i| (0.7 * i as f64).sin()).collect();
            let mut work = Work::default();
            let mut fixed = (vec![0.0; dim], SymBanded::zeros(dim, land.bandwidth()));
            let mut any = fixed.clone();
            let e = by_degree!(
                land,
                local_hessians,
                &x,
                &mut work,
                &mut fixed.0,
                &mut fixed.1
            );
            let e0 = land.local_hessians::<0>(&x, &mut work, &mut any.0, &mut any.1);
            assert_eq!(e, e0, "p = {p}");
            assert_eq!(fixed.0, any.0, "p = {p}");
            let (h, h0) = (fixed.1.to_dense(), any.1.to_dense());
            let scale = h0.amax();
            assert!(scale > 1.0, "p = {p}: a Hessian that is not trivial");
            let err = (h - h0).amax();
            assert!(err <= 1e-14 * scale, "p = {p}: {err:e} of {scale:e}");
        }
    }
}
