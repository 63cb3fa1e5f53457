//! Kinematics and strains of an axisymmetric pellicle (MODEL.md §1–2): the
//! fundamental forms of its jet, and through them the general surface's
//! strains ([`crate::physics::forms`]) and their reverse-mode derivatives by the
//! jet. Generic over the number type so that one formula gives values,
//! gradients and Hessians (through forward-mode dual numbers).

use crate::numerics::scalar::Scalar;
use crate::physics::forms::Forms;

/// The fields and their `v`-derivatives at one point, as far as the strains need
/// them. `ψ` itself and `z` itself do not enter (rotation and translation
/// invariance). Lengths in units of the reference radius's length scale, angles
/// in radians.
#[derive(Clone, Copy, Debug)]
pub struct Jet<T> {
    pub r: T,
    pub dr: T,
    pub ddr: T,
    pub dpsi: T,
    pub ddpsi: T,
    pub dz: T,
    pub ddz: T,
}

/// The six strains of MODEL.md §2, per unit reference length `v`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Strains<T> {
    pub lambda_rod: T,
    pub lambda_con: T,
    pub kappa1: T,
    pub kappa2: T,
    pub tau: T,
    pub kappa_con: T,
}

impl<T: Copy> Jet<T> {
    /// `[r, r', r'', ψ', ψ'', z', z'']`.
    pub fn to_array(&self) -> [T; 7] {
        [
            self.r, self.dr, self.ddr, self.dpsi, self.ddpsi, self.dz, self.ddz,
        ]
    }

    /// The jet of `[r, r', r'', ψ', ψ'', z', z'']`.
    pub fn from_array([r, dr, ddr, dpsi, ddpsi, dz, ddz]: [T; 7]) -> Self {
        Jet {
            r,
            dr,
            ddr,
            dpsi,
            ddpsi,
            dz,
            ddz,
        }
    }
}

impl<T: Copy> Strains<T> {
    /// `[λ_rod, λ_con, κ1, κ2, τ, κ_con]`.
    pub fn to_array(&self) -> [T; 6] {
        [
            self.lambda_rod,
            self.lambda_con,
            self.kappa1,
            self.kappa2,
            self.tau,
            self.kappa_con,
        ]
    }
}

/// The axisymmetric surface at one point (MODEL.md §1): its jet and its
/// fundamental forms, from which the strains follow by the general surface's
/// formula ([`Forms`]; a frame dereferences to its forms, so that
/// `frame.kappa1()` is that formula).
///
/// Constructed only where the surface is regular: `r > 0` and
/// `h = √(r'² + z'²) > 0` (then `G > 0` and `D = √(EG − F²) = r h / R0 > 0`).
/// The forms are computed from the jet with the axisymmetric simplifications
/// (`E = r²/R0²`, `D = r h/R0`, `f = e R0 ψ'`), each shared subexpression once
/// (each operation on a dual number costs a pass over its derivatives).
#[derive(Clone, Copy, Debug)]
pub struct Frame<T> {
    jet: Jet<T>,
    r0: f64,
    /// `F, G, √G, D, e, f, g, m, n`
    pub forms: Forms<T>,
    /// `h = √(r'² + z'²)`
    h: T,
    /// `r ψ'`
    r_dpsi: T,
}

impl<T> std::ops::Deref for Frame<T> {
    type Target = Forms<T>;
    #[inline(always)]
    fn deref(&self) -> &Forms<T> {
        &self.forms
    }
}

impl<T: Scalar> Frame<T> {
    /// The frame at `jet` on a pellicle of reference radius `r0`, or `None` where the
    /// surface is singular (`r ≤ 0`, `h = 0`) or a value is not finite.
    ///
    /// `F = r²ψ'/R0`, `G = r'² + r²ψ'² + z'²`, `D = r h/R0` (the exact
    /// simplification of `√(EG − F²)` with `E = r²/R0²`), `e = −r z'/(R0² h)`,
    /// `f = e R0 ψ'`, `g = (z'(r'' − r ψ'²) − r' z'')/h`,
    /// `m = r(r ψ'' + 2 r' ψ')/R0`, `n = r' r'' + z' z'' + r ψ'(r ψ'' + r' ψ')`.
    #[inline(always)]
    pub fn new(jet: Jet<T>, r0: f64) -> Option<Self> {
        let Jet {
            r,
            dr,
            ddr,
            dpsi,
            ddpsi,
            dz,
            ddz,
        } = jet;
        let h2 = dr * dr + dz * dz;
        if !(r.re() > 0.0) || !(h2.re() > 0.0) || !h2.re().is_finite() {
            return None;
        }
        let h = h2.sqrt();
        let r_dpsi = r * dpsi;
        let g_metric = h2 + r_dpsi * r_dpsi;
        let g_second = (dz * (ddr - r_dpsi * dpsi) - dr * ddz) / h;
        // −e R0² = r z'/h, and f = e R0 ψ'
        let e_second = -((r * dz) / h) / (r0 * r0);
        let (q, s) = (r * ddpsi, dr * dpsi);
        let frame = Frame {
            jet,
            r0,
            forms: Forms {
                f_metric: r * r_dpsi / r0,
                g_metric,
                sqrt_g: g_metric.sqrt(),
                d: r * h / r0,
                e_second,
                f_second: e_second * dpsi * r0,
                g_second,
                m: r * (q + s * 2.0) / r0,
                n: dr * ddr + dz * ddz + r_dpsi * (q + s),
            },
            h,
            r_dpsi,
        };
        frame.forms.g_second.re().is_finite().then_some(frame)
    }

    /// The frame of the jet's values (real parts), equal to the bit to
    /// [`Frame::new`] on them: a dual number's value follows the `f64` formula.
    pub fn values(&self) -> Frame<f64> {
        let jet = Jet::from_array(self.jet.to_array().map(|x| x.re()));
        let f = &self.forms;
        Frame {
            jet,
            r0: self.r0,
            forms: Forms {
                f_metric: f.f_metric.re(),
                g_metric: f.g_metric.re(),
                sqrt_g: f.sqrt_g.re(),
                d: f.d.re(),
                e_second: f.e_second.re(),
                f_second: f.f_second.re(),
                g_second: f.g_second.re(),
                m: f.m.re(),
                n: f.n.re(),
            },
            h: self.h.re(),
            r_dpsi: self.r_dpsi.re(),
        }
    }

    /// The first fundamental form's `E = r²/R0²` (no strain reads it; computed
    /// on request).
    pub fn e_metric(&self) -> T {
        self.jet.r * self.jet.r / (self.r0 * self.r0)
    }

    /// The derivatives by the jet `[r, r', r'', ψ', ψ'', z', z'']` of a function
    /// of the strains, from its derivatives `bar` by the strains
    /// ([`Strains::to_array`] order; `None` for a strain it does not depend on,
    /// which is then not evaluated) and the strains' values `strains` (those of
    /// the `Some` entries are read). This is the strains' vector–Jacobian
    /// product by reverse-mode differentiation written out: the general
    /// formula's adjoint ([`Forms::pull_back_with`], `κ1`'s `m` and `n` taken
    /// back to the jet at once), then that of each line of [`Frame::new`] in
    /// reverse order, so that it costs a small multiple of the strains
    /// themselves. Evaluated in
    /// [`crate::numerics::scalar::Grad`] it gives the second derivatives as
    /// well (forward over reverse).
    #[inline(always)]
    pub fn pull_back(&self, strains: &[T; 6], bar: [Option<T>; 6]) -> [T; 7] {
        let Jet {
            r,
            dr,
            ddr,
            dpsi,
            ddpsi,
            dz,
            ddz,
        } = self.jet;
        let r0 = self.r0;
        let (h, rp) = (self.h, self.r_dpsi);
        let (es, gs) = (self.forms.e_second, self.forms.g_second);
        let zero = T::from(0.0);
        // adjoints of r ψ', h and of the jet
        let (mut rp_b, mut h_b) = (zero, zero);
        let [mut r_b, mut dr_b, mut ddr_b, mut dpsi_b, mut ddpsi_b, mut dz_b, mut ddz_b] =
            [zero; 7];
        // the forms' adjoints; κ1's m = r(q + 2s)/R0 and
        // n = r'r'' + z'z'' + rψ'(q + s) (q = r ψ'', s = r' ψ') taken back
        // to the jet where κ1's adjoint makes theirs
        let adjoint = self.forms.pull_back_with(strains, bar, |m_b, n_b| {
            let (q, s) = (r * ddpsi, dr * dpsi);
            let m_b = m_b / r0;
            r_b = r_b + m_b * (q + s * 2.0);
            let q_b = m_b * r + n_b * rp;
            let s_b = m_b * r * 2.0 + n_b * rp;
            dr_b = dr_b + n_b * ddr + s_b * dpsi;
            ddr_b = ddr_b + n_b * dr;
            dz_b = dz_b + n_b * ddz;
            ddz_b = ddz_b + n_b * dz;
            rp_b = rp_b + n_b * (q + s);
            r_b = r_b + q_b * ddpsi;
            ddpsi_b = ddpsi_b + q_b * r;
            dpsi_b = dpsi_b + s_b * dr;
        });
        let (g_b, f_b, d_b) = (adjoint.g_metric, adjoint.f_metric, adjoint.d);
        let (gs_b, mut es_b, fs_b) = (adjoint.g_second, adjoint.e_second, adjoint.f_second);
        // f = e ψ' R0
        es_b = es_b + fs_b * dpsi * r0;
        dpsi_b = dpsi_b + fs_b * es * r0;
        // e = −r z'/(R0² h)
        let c = -(es_b / (h * (r0 * r0)));
        r_b = r_b + c * dz;
        dz_b = dz_b + c * r;
        h_b = h_b - es_b * es / h;
        // g = (z'(r'' − r ψ'²) − r' z'')/h
        let p_b = gs_b / h;
        h_b = h_b - p_b * gs;
        dz_b = dz_b + p_b * (ddr - rp * dpsi);
        ddr_b = ddr_b + p_b * dz;
        rp_b = rp_b - p_b * dz * dpsi;
        dpsi_b = dpsi_b - p_b * dz * rp;
        dr_b = dr_b - p_b * ddz;
        ddz_b = ddz_b - p_b * dr;
        // D = r h/R0
        r_b = r_b + d_b * h / r0;
        h_b = h_b + d_b * r / r0;
        // F = r (r ψ')/R0
        r_b = r_b + f_b * rp / r0;
        rp_b = rp_b + f_b * r / r0;
        // G = h² + (r ψ')² (√G's share is in g_b)
        rp_b = rp_b + g_b * rp * 2.0;
        // r ψ'
        r_b = r_b + rp_b * dpsi;
        dpsi_b = dpsi_b + rp_b * r;
        // h = √(r'² + z'²), with G's share of h²
        let h2_b = g_b + h_b / (h * 2.0);
        dr_b = dr_b + h2_b * dr * 2.0;
        dz_b = dz_b + h2_b * dz * 2.0;
        [r_b, dr_b, ddr_b, dpsi_b, ddpsi_b, dz_b, ddz_b]
    }

    /// The derivatives of the six strains ([`Strains::to_array`] order) by the
    /// jet's second derivatives `(r'', ψ'', z'')`. Every strain is affine in
    /// them (the stretches do not depend on them; `κ1` through `m` and `n`, and
    /// `κ2`, `τ`, `κ_con` through `g`), so these are constant in them and the
    /// strains' second derivatives among them vanish.
    pub fn second_order_slopes(&self) -> [[T; 3]; 6] {
        let Jet { r, dr, dz, .. } = self.jet;
        let zero = T::from(0.0);
        let f = &self.forms;
        let (g, ff, d, sg) = (f.g_metric, f.f_metric, f.d, f.sqrt_g);
        // g = (z'(r'' − r ψ'²) − r' z'')/h
        let (gs_ddr, gs_ddz) = (dz / self.h, -(dr / self.h));
        // κ1 = −(G m − F n)/(G D): ∂m/∂ψ'' = r²/R0, ∂n/∂(r'', ψ'', z'') = (r', r·rψ', z')
        let gd = g * d;
        let kappa1 = [
            ff * dr / gd,
            -((g * r * r / self.r0 - ff * self.r_dpsi * r) / gd),
            ff * dz / gd,
        ];
        let through_g = |c: T| [gs_ddr * c, zero, gs_ddz * c];
        [
            [zero; 3],
            [zero; 3],
            kappa1,
            through_g(T::from(1.0) / sg),
            through_g(ff / (sg * d)),
            through_g(ff * ff / (g * d * d)),
        ]
    }

    /// All six strains.
    pub fn strains(&self) -> Strains<T> {
        let f = &self.forms;
        Strains {
            lambda_rod: f.lambda_rod(),
            lambda_con: f.lambda_con(),
            kappa1: f.kappa1(),
            kappa2: f.kappa2(),
            tau: f.tau(),
            kappa_con: f.kappa_con(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn helix(r0: f64, a: f64, b: f64) -> Jet<f64> {
        Jet {
            r: r0,
            dr: 0.0,
            ddr: 0.0,
            dpsi: a,
            ddpsi: 0.0,
            dz: b,
            ddz: 0.0,
        }
    }

    #[test]
    fn reference_cylinder_has_reference_strains() {
        for r0 in [0.5, 1.0, 3.0] {
            let s = Frame::new(helix(r0, 0.0, 1.0), r0).unwrap().strains();
            assert_eq!(s.to_array(), [1.0, 1.0, 0.0, 0.0, 0.0, -1.0 / r0]);
        }
    }

    #[test]
    fn helix_closed_forms() {
        for &(r0, a, b) in &[(1.0, 0.3, 0.9), (2.0, -0.7, 1.2), (0.5, 1.5, 0.4)] {
            let s = Frame::new(helix(r0, a, b), r0).unwrap().strains();
            let g: f64 = r0 * r0 * a * a + b * b;
            let expect = [
                g.sqrt(),
                b / g.sqrt(),
                0.0,
                -r0 * a * a / g.sqrt(),
                a * b / g.sqrt(),
                -b * b / (r0 * g),
            ];
            for (x, y) in s.to_array().iter().zip(expect) {
                assert!((x - y).abs() < 1e-14 * (1.0 + y.abs()), "{x} vs {y}");
            }
        }
    }

    #[test]
    fn singular_points_are_refused() {
        assert!(Frame::new(helix(1.0, 0.3, 0.0), 1.0).is_none()); // h = 0
        let mut j = helix(1.0, 0.3, 1.0);
        j.r = 0.0;
        assert!(Frame::new(j, 1.0).is_none());
        j.r = f64::NAN;
        assert!(Frame::new(j, 1.0).is_none());
    }
}
