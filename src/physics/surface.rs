//! The general surface of MODEL.md §7: fields `r, ψ, z` of both `u` and `v`
//! (`u` periodic with period `2πR0`), `x = r e_r(θ) + z e_z` with
//! `θ = u/R0 + ψ`. A point's local variables are its 18-number jet; from it the
//! vectors `x_u, x_v, x_uu, x_uv, x_vv` in the local frame `(e_r, e_θ, e_z)`,
//! the fundamental forms, and through the one strain formula
//! ([`crate::physics::forms`]) the strains and the density `w` of §3. The
//! axisymmetric jet of [`crate::physics::strain`] is the `u`-independent case
//! ([`axisymmetric`]).

use crate::numerics::scalar::{Grad, Hess, Scalar};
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
/// Inlined, as [`density_hessian`] is.
#[inline(always)]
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
    let finite = [
        forms.e_second,
        forms.f_second,
        forms.g_second,
        forms.m,
        forms.n,
    ]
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

/// The density `w` at jet `y` and its gradient by the jet, or `None` where
/// the surface is singular, by reverse mode: each term's derivative by its
/// strain, `k (x − x*)`, through the strains' adjoint ([`Forms::pull_back`])
/// and then the adjoint of [`forms`] and [`vectors`], line by line in reverse
/// order (a small multiple of the density's own cost). The values of `ψ`
/// and `z` get zero. Evaluated on [`Grad`] it carries the Hessian (forward
/// over reverse: [`density_hessian`]).
#[inline(always)]
pub fn density_gradient<T: Scalar>(
    y: &[T; JET],
    r0: f64,
    moduli: &Moduli,
    spont: &Spontaneous,
) -> Option<(T, [T; JET])> {
    let f = |field: usize, entry: usize| y[index(field, entry)];
    let (r, ru, rv, puu, puv, pvv) = (f(0, 0), f(0, DU), f(0, DV), f(1, DUU), f(1, DUV), f(1, DVV));
    let (pu, pv) = (f(1, DU), f(1, DV));
    let tu = pu + 1.0 / r0;
    let (r_tu, r_pv) = (r * tu, r * pv);
    let [xu, xv, xuu, xuv, xvv] = vectors(y, r0);
    let forms = forms(y, r0)?;
    let (w, strains, bar) = energy::strain_adjoints(&forms, moduli, spont);
    let a = forms.pull_back(&strains, bar);
    let zero = T::from(0.0);
    let normal = cross(&xu, &xv);
    let d = forms.d;
    // e, f, g = (x··N̂)/D with N̂ = x_u × x_v (not normalized)
    let (e_b, f_b, g_b) = (a.e_second / d, a.f_second / d, a.g_second / d);
    let d_b = a.d
        - (a.e_second * forms.e_second + a.f_second * forms.f_second + a.g_second * forms.g_second)
            / d;
    let mut xu_b = [zero; 3];
    let mut xv_b = [zero; 3];
    let mut xuu_b = [zero; 3];
    let mut xuv_b = [zero; 3];
    let mut xvv_b = [zero; 3];
    // D = √(N̂·N̂)
    let n2_b = d_b / (d * 2.0);
    let mut normal_b = [zero; 3];
    for i in 0..3 {
        xuu_b[i] = e_b * normal[i];
        xuv_b[i] = f_b * normal[i];
        xvv_b[i] = g_b * normal[i] + a.m * xu[i] + a.n * xv[i];
        normal_b[i] = e_b * xuu[i] + f_b * xuv[i] + g_b * xvv[i] + n2_b * normal[i] * 2.0;
        // m = x_u·x_vv, n = x_v·x_vv, F = x_u·x_v, G = x_v·x_v
        xu_b[i] = a.m * xvv[i] + a.f_metric * xv[i];
        xv_b[i] = a.n * xvv[i] + a.f_metric * xu[i] + a.g_metric * xv[i] * 2.0;
    }
    // N̂ = x_u × x_v
    let (xu_c, xv_c) = (cross(&xv, &normal_b), cross(&normal_b, &xu));
    for i in 0..3 {
        xu_b[i] = xu_b[i] + xu_c[i];
        xv_b[i] = xv_b[i] + xv_c[i];
    }
    let mut out = [zero; JET];
    let (mut r_b, mut ru_b, mut rv_b) = (zero, zero, zero);
    let (mut pu_b, mut pv_b, mut tu_b, mut r_tu_b, mut r_pv_b) = (zero, zero, zero, zero, zero);
    // x_vv = (r_vv − rψ_v ψ_v, 2 r_v ψ_v + r ψ_vv, z_vv)
    out[index(0, DVV)] = xvv_b[0];
    r_pv_b = r_pv_b - xvv_b[0] * pv;
    pv_b = pv_b - xvv_b[0] * r_pv + xvv_b[1] * rv * 2.0;
    rv_b = rv_b + xvv_b[1] * pv * 2.0;
    r_b = r_b + xvv_b[1] * pvv;
    out[index(1, DVV)] = xvv_b[1] * r;
    out[index(2, DVV)] = xvv_b[2];
    // x_uv = (r_uv − r θ_u ψ_v, r_u ψ_v + r_v θ_u + r ψ_uv, z_uv)
    out[index(0, DUV)] = xuv_b[0];
    r_tu_b = r_tu_b - xuv_b[0] * pv;
    pv_b = pv_b - xuv_b[0] * r_tu + xuv_b[1] * ru;
    ru_b = ru_b + xuv_b[1] * pv;
    rv_b = rv_b + xuv_b[1] * tu;
    tu_b = tu_b + xuv_b[1] * rv;
    r_b = r_b + xuv_b[1] * puv;
    out[index(1, DUV)] = xuv_b[1] * r;
    out[index(2, DUV)] = xuv_b[2];
    // x_uu = (r_uu − r θ_u θ_u, 2 r_u θ_u + r ψ_uu, z_uu)
    out[index(0, DUU)] = xuu_b[0];
    r_tu_b = r_tu_b - xuu_b[0] * tu;
    tu_b = tu_b - xuu_b[0] * r_tu + xuu_b[1] * ru * 2.0;
    ru_b = ru_b + xuu_b[1] * tu * 2.0;
    r_b = r_b + xuu_b[1] * puu;
    out[index(1, DUU)] = xuu_b[1] * r;
    out[index(2, DUU)] = xuu_b[2];
    // x_v = (r_v, r ψ_v, z_v), x_u = (r_u, r θ_u, z_u)
    rv_b = rv_b + xv_b[0];
    r_pv_b = r_pv_b + xv_b[1];
    out[index(2, DV)] = xv_b[2];
    ru_b = ru_b + xu_b[0];
    r_tu_b = r_tu_b + xu_b[1];
    out[index(2, DU)] = xu_b[2];
    // r ψ_v, r θ_u, θ_u = 1/R0 + ψ_u
    r_b = r_b + r_pv_b * pv + r_tu_b * tu;
    pv_b = pv_b + r_pv_b * r;
    tu_b = tu_b + r_tu_b * r;
    pu_b = pu_b + tu_b;
    out[index(0, VALUE)] = r_b;
    out[index(0, DU)] = ru_b;
    out[index(0, DV)] = rv_b;
    out[index(1, DU)] = pu_b;
    out[index(1, DV)] = pv_b;
    Some((w, out))
}

/// The density `w` at jet `y`, its gradient and its (symmetric) Hessian by the
/// jet, or `None` where the surface is singular: [`density_gradient`] on dual
/// numbers seeded with the [`ACTIVE`] entries (forward over reverse), the
/// Hessian symmetrized; the rows and columns of the values of `ψ` and `z`
/// are zero. Inlined into its callers, so that the 2-D Hessian's AVX2 copy
/// ([`crate::numerics::wide`]) builds it with its instructions.
#[allow(clippy::type_complexity)]
#[inline(always)]
pub fn density_hessian(
    y: &[f64; JET],
    r0: f64,
    moduli: &Moduli,
    spont: &Spontaneous,
) -> Option<(f64, [f64; JET], [[f64; JET]; JET])> {
    const A: usize = JET - 2;
    let mut seeded = [Grad::<A>::from(0.0); JET];
    for (a, &i) in ACTIVE.iter().enumerate() {
        seeded[i] = Grad::variable(y[i], a);
    }
    for i in [index(1, VALUE), index(2, VALUE)] {
        seeded[i] = Grad::from(y[i]);
    }
    let (w, gd) = density_gradient(&seeded, r0, moduli, spont)?;
    let mut g = [0.0; JET];
    let mut h = [[0.0; JET]; JET];
    for (a, &i) in ACTIVE.iter().enumerate() {
        g[i] = gd[i].re;
        for (b, &j) in ACTIVE.iter().enumerate() {
            h[i][j] = 0.5 * (gd[i].d[b] + gd[j].d[a]);
        }
    }
    Some((w.re, g, h))
}

/// [`density_hessian`] by second-order forward mode ([`density`] on
/// [`Hess`]): the test oracle of the reverse mode.
#[allow(clippy::type_complexity)]
pub fn density_hessian_forward(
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

    /// The reverse-mode gradient and forward-over-reverse Hessian equal the
    /// second-order forward mode's to 1e-13 of their largest entry, at
    /// random jets with every `u`-derivative nonzero, every modulus nonzero
    /// and each one zero in turn.
    #[test]
    fn the_reverse_mode_agrees_with_forward_mode() {
        let mut seed = 11u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for zero in 0..7 {
            let mut m = moduli();
            if zero < 6 {
                *[
                    &mut m.k_rod,
                    &mut m.k_con,
                    &mut m.b1,
                    &mut m.b2,
                    &mut m.t,
                    &mut m.b_con,
                ][zero] = 0.0;
            }
            for _ in 0..50 {
                let mut y: [f64; JET] = std::array::from_fn(|_| 0.6 * next());
                y[0] = 1.0 + 0.5 * next();
                y[index(2, DV)] = 1.0 + 0.4 * next();
                let r0 = 1.0 + 0.3 * next();
                let sp = [next(), next(), next(), next()];
                let (w, g, h) = density_hessian(&y, r0, &m, &sp).unwrap();
                let (w2, g2, h2) = density_hessian_forward(&y, r0, &m, &sp).unwrap();
                let (_, g1) = density_gradient(&y, r0, &m, &sp).unwrap();
                let scale = h2
                    .iter()
                    .flatten()
                    .chain(&g2)
                    .fold(w2.abs(), |a, b| a.max(b.abs()));
                assert!((w - w2).abs() <= 1e-14 * scale);
                for i in 0..JET {
                    assert!((g[i] - g2[i]).abs() <= 1e-13 * scale, "{zero} g {i}");
                    assert_eq!(g1[i], g[i]);
                    for j in 0..JET {
                        let e = (h[i][j] - h2[i][j]).abs();
                        assert!(e <= 1e-13 * scale, "{zero} ({i}, {j}): {e:e} of {scale:e}");
                    }
                }
            }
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
