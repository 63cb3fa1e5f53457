//! The general surface of MODEL.md §7: fields `r, ψ, z` of both `u` and `v`
//! (`u` periodic with period `2πR0`), `x = r e_r(θ) + z e_z` with
//! `θ = u/R0 + ψ`. A point's local variables are its 18-number jet; from it the
//! vectors `x_u, x_v, x_uu, x_uv, x_vv` in the local frame `(e_r, e_θ, e_z)`,
//! the fundamental forms, and through the one strain formula
//! ([`crate::physics::forms`]) the strains and the density `w` of §3. The
//! axisymmetric jet of [`crate::physics::strain`] is the `u`-independent case
//! ([`axisymmetric`]).

use crate::numerics::scalar::{Hess, Scalar};
use crate::physics::energy::{self, Moduli, Spontaneous};
use crate::physics::forms::Forms;
use crate::physics::strain::Jet;

/// Entries of each field in the jet: the value and its derivatives
/// `∂u, ∂v, ∂uu, ∂uv, ∂vv` (lengths per reference length to the power of the
/// order; `ψ`'s in radians).
pub const ENTRIES: usize = 6;
/// Entry of a field's value.
pub const VALUE: usize = 0;
/// Entry of `∂u`.
pub const DU: usize = 1;
/// Entry of `∂v`.
pub const DV: usize = 2;
/// Entry of `∂uu`.
pub const DUU: usize = 3;
/// Entry of `∂uv`.
pub const DUV: usize = 4;
/// Entry of `∂vv`.
pub const DVV: usize = 5;
/// The jet's length: three fields (`r, ψ, z`) of [`ENTRIES`] each.
pub const JET: usize = 3 * ENTRIES;

/// The jet's entries that the density depends on: all but the values of `ψ`
/// and `z` (rotation about and translation along the axis).
pub const ACTIVE: [usize; JET - 2] = [0, 1, 2, 3, 4, 5, 7, 8, 9, 10, 11, 13, 14, 15, 16, 17];

/// The index in the jet of entry `entry` (of [`ENTRIES`]) of field `field`
/// (0 = `r`, 1 = `ψ`, 2 = `z`).
pub const fn index(field: usize, entry: usize) -> usize {
    field * ENTRIES + entry
}

/// The general jet of a `u`-independent surface with the axisymmetric jet
/// `jet`: every `u`-derivative zero, the values of `ψ` and `z` (which the
/// density does not read) zero.
pub fn axisymmetric<T: Copy + From<f64>>(jet: &Jet<T>) -> [T; JET] {
    let mut y = [T::from(0.0); JET];
    y[index(0, VALUE)] = jet.r;
    y[index(0, DV)] = jet.dr;
    y[index(0, DVV)] = jet.ddr;
    y[index(1, DV)] = jet.dpsi;
    y[index(1, DVV)] = jet.ddpsi;
    y[index(2, DV)] = jet.dz;
    y[index(2, DVV)] = jet.ddz;
    y
}

/// Where an axisymmetric jet's entries `[r, r', r'', ψ', ψ'', z', z'']` sit in
/// the general jet ([`axisymmetric`]).
pub const AXISYMMETRIC: [usize; 7] = [
    index(0, VALUE),
    index(0, DV),
    index(0, DVV),
    index(1, DV),
    index(1, DVV),
    index(2, DV),
    index(2, DVV),
];

type Vector<T> = [T; 3];

#[inline(always)]
fn dot<T: Scalar>(a: &Vector<T>, b: &Vector<T>) -> T {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline(always)]
fn cross<T: Scalar>(a: &Vector<T>, b: &Vector<T>) -> Vector<T> {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// The vectors `[x_u, x_v, x_uu, x_uv, x_vv]` of the surface at jet `y` on a
/// pellicle of reference radius `r0`, by their components on the local frame
/// `(e_r, e_θ, e_z)` at `θ` (MODEL.md §7's table; `θ_u = 1/R0 + ψ_u`).
pub fn vectors<T: Scalar>(y: &[T; JET], r0: f64) -> [Vector<T>; 5] {
    let f = |field: usize, entry: usize| y[index(field, entry)];
    let (r, ru, rv, ruu, ruv, rvv) = (f(0, 0), f(0, DU), f(0, DV), f(0, DUU), f(0, DUV), f(0, DVV));
    let (pu, pv, puu, puv, pvv) = (f(1, DU), f(1, DV), f(1, DUU), f(1, DUV), f(1, DVV));
    let (zu, zv, zuu, zuv, zvv) = (f(2, DU), f(2, DV), f(2, DUU), f(2, DUV), f(2, DVV));
    let tu = pu + 1.0 / r0;
    let (r_tu, r_pv) = (r * tu, r * pv);
    [
        [ru, r_tu, zu],
        [rv, r_pv, zv],
        [ruu - r_tu * tu, ru * tu * 2.0 + r * puu, zuu],
        [ruv - r_tu * pv, ru * pv + rv * tu + r * puv, zuv],
        [rvv - r_pv * pv, rv * pv * 2.0 + r * pvv, zvv],
    ]
}

/// The fundamental forms at jet `y` on a pellicle of reference radius `r0`:
/// `F, G` of `x_u, x_v`, `D = |x_u × x_v|`, `e, f, g` against the normal
/// `N = x_u × x_v / D`, `m = x_u·x_vv`, `n = x_v·x_vv`; `None` where the
/// surface is singular (`r ≤ 0`, `D = 0`, `G = 0`) or a value is not finite.
#[inline(always)]
pub fn forms<T: Scalar>(y: &[T; JET], r0: f64) -> Option<Forms<T>> {
    let r = y[index(0, VALUE)];
    let [xu, xv, xuu, xuv, xvv] = vectors(y, r0);
    let normal = cross(&xu, &xv);
    let d2 = dot(&normal, &normal);
    let g_metric = dot(&xv, &xv);
    // positive and finite (false for NaN)
    let regular = |x: T| x.re() > 0.0 && x.re().is_finite();
    if !(regular(r) && regular(d2) && regular(g_metric)) {
        return None;
    }
    let d = d2.sqrt();
    let forms = Forms {
        f_metric: dot(&xu, &xv),
        g_metric,
        sqrt_g: g_metric.sqrt(),
        d,
        e_second: dot(&xuu, &normal) / d,
        f_second: dot(&xuv, &normal) / d,
        g_second: dot(&xvv, &normal) / d,
        m: dot(&xu, &xvv),
        n: dot(&xv, &xvv),
    };
    let finite = [forms.e_second, forms.f_second, forms.g_second, forms.m, forms.n]
        .iter()
        .all(|x| x.re().is_finite());
    finite.then_some(forms)
}

/// The density `w` of MODEL.md §3 (energy per unit reference area) at jet `y`,
/// or `None` where the surface is singular.
pub fn density<T: Scalar>(
    y: &[T; JET],
    r0: f64,
    moduli: &Moduli,
    spont: &Spontaneous,
) -> Option<T> {
    Some(energy::density(&forms(y, r0)?, moduli, spont))
}

/// The density `w` at jet `y`, its gradient and its (symmetric) Hessian by the
/// jet, or `None` where the surface is singular: [`density`] on second-order
/// dual numbers seeded with the [`ACTIVE`] entries (the rows and columns of
/// the values of `ψ` and `z` are zero).
#[allow(clippy::type_complexity)]
pub fn density_hessian(
    y: &[f64; JET],
    r0: f64,
    moduli: &Moduli,
    spont: &Spontaneous,
) -> Option<(f64, [f64; JET], [[f64; JET]; JET])> {
    const A: usize = JET - 2;
    let mut seeded = [Hess::<A>::from(0.0); JET];
    for (a, &i) in ACTIVE.iter().enumerate() {
        seeded[i] = Hess::variable(y[i], a);
    }
    for i in [index(1, VALUE), index(2, VALUE)] {
        seeded[i] = Hess::from(y[i]);
    }
    let w = density(&seeded, r0, moduli, spont)?;
    let mut g = [0.0; JET];
    let mut h = [[0.0; JET]; JET];
    for (a, &i) in ACTIVE.iter().enumerate() {
        g[i] = w.d[a];
        for (b, &j) in ACTIVE.iter().enumerate() {
            h[i][j] = w.second(a, b);
        }
    }
    Some((w.re, g, h))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::strain::Frame;

    fn moduli() -> Moduli {
        Moduli {
            rho: 1.0,
            k_rod: 30.0,
            k_con: 70.0,
            b1: 1.5,
            b2: 2.5,
            t: 0.7,
            b_con: 1.3,
        }
    }

    /// On a `u`-independent jet the vectors are MODEL.md §1's (`x_u = (r/R0) e_θ`,
    /// `x_vv = (r'' − rψ'²) e_r + (2r'ψ' + rψ'') e_θ + z'' e_z`) and the forms
    /// equal the axisymmetric frame's to rounding.
    #[test]
    fn a_u_independent_jet_gives_the_axisymmetric_forms() {
        let r0 = 1.3;
        let jet = Jet::from_array([1.1, 0.2, -0.3, 0.4, 0.1, 0.9, -0.2]);
        let y = axisymmetric(&jet);
        let [xu, _, _, _, xvv] = vectors(&y, r0);
        assert!(xu[0] == 0.0 && xu[2] == 0.0 && (xu[1] - 1.1 / r0).abs() < 1e-15);
        let expect = [-0.3 - 1.1 * 0.16, 2.0 * 0.2 * 0.4 + 1.1 * 0.1, -0.2];
        for (a, b) in xvv.iter().zip(expect) {
            assert!((a - b).abs() < 1e-15, "{a} vs {b}");
        }
        let general = forms(&y, r0).unwrap();
        let frame = Frame::new(jet, r0).unwrap();
        let pairs = [
            (general.f_metric, frame.f_metric),
            (general.g_metric, frame.g_metric),
            (general.d, frame.d),
            (general.e_second, frame.e_second),
            (general.f_second, frame.f_second),
            (general.g_second, frame.g_second),
            (general.m, frame.m),
            (general.n, frame.n),
        ];
        for (a, b) in pairs {
            assert!((a - b).abs() <= 1e-15 * (1.0 + b.abs()), "{a} vs {b}");
        }
    }

    /// A shift of `ψ` by a constant, and of `z`, does not change the density;
    /// the Hessian's rows of those values are zero; a jet with `r ≤ 0` or
    /// `x_u ∥ x_v` is refused.
    #[test]
    fn values_of_psi_and_z_do_not_enter_and_singular_jets_are_refused() {
        let y: [f64; JET] = std::array::from_fn(|i| 0.1 * ((i * 7 % 11) as f64) - 0.4);
        let mut y = y;
        y[0] = 1.2;
        y[index(2, DV)] = 1.0;
        let sp = [0.1, -0.2, 0.3, -0.8];
        let w = density(&y, 1.0, &moduli(), &sp).unwrap();
        let mut shifted = y;
        shifted[index(1, VALUE)] += 0.7;
        shifted[index(2, VALUE)] -= 2.0;
        assert_eq!(density(&shifted, 1.0, &moduli(), &sp), Some(w));
        let (w2, g, h) = density_hessian(&y, 1.0, &moduli(), &sp).unwrap();
        assert_eq!(w2, w);
        for i in [index(1, VALUE), index(2, VALUE)] {
            assert_eq!(g[i], 0.0);
            assert!(h[i].iter().all(|x| *x == 0.0));
        }
        let mut bad = y;
        bad[0] = 0.0;
        assert!(density(&bad, 1.0, &moduli(), &sp).is_none());
        // x_v = 0: D = 0 and G = 0
        let mut flat = y;
        for f in 0..3 {
            flat[index(f, DV)] = 0.0;
        }
        assert!(density(&flat, 1.0, &moduli(), &sp).is_none());
    }
}
