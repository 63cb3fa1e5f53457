//! Kinematics and strains of an axisymmetric pellicle (MODEL.md §1–2), generic over
//! the number type so that one formula gives values, gradients and Hessians
//! (through forward-mode dual numbers).

use crate::numerics::scalar::Scalar;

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

/// The fundamental forms at one point and what the strains are built from.
///
/// Constructed only where the surface is regular: `r > 0` and
/// `h = √(r'² + z'²) > 0` (then `G > 0` and `D = √(EG − F²) = r h / R0 > 0`).
/// The subexpressions that several strains share are computed once (each
/// operation on a dual number costs a pass over its derivatives).
#[derive(Clone, Copy, Debug)]
pub struct Frame<T> {
    jet: Jet<T>,
    r0: f64,
    /// `F = r²ψ'/R0`
    pub f_metric: T,
    /// `G = r'² + r²ψ'² + z'²`
    pub g_metric: T,
    sqrt_g: T,
    /// `h = √(r'² + z'²)`
    h: T,
    /// `D = √(EG − F²)` with `E = r²/R0²`, computed as the exact simplification
    /// `r h / R0`.
    d: T,
    /// `e = x_uu·N = −r z'/(R0² h)`
    e_second: T,
    /// `f = x_uv·N = −r ψ' z'/(R0 h)`
    f_second: T,
    /// `g = x_vv·N = (z'(r'' − r ψ'²) − r' z'')/h`
    g_second: T,
    /// `r ψ'`
    r_dpsi: T,
}

impl<T: Scalar> Frame<T> {
    /// The frame at `jet` on a pellicle of reference radius `r0`, or `None` where the
    /// surface is singular (`r ≤ 0`, `h = 0`) or a value is not finite.
    #[inline(always)]
    pub fn new(jet: Jet<T>, r0: f64) -> Option<Self> {
        let Jet {
            r,
            dr,
            ddr,
            dpsi,
            dz,
            ddz,
            ..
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
        let frame = Frame {
            jet,
            r0,
            f_metric: r * r_dpsi / r0,
            g_metric,
            sqrt_g: g_metric.sqrt(),
            h,
            d: r * h / r0,
            e_second,
            f_second: e_second * dpsi * r0,
            g_second,
            r_dpsi,
        };
        frame.g_second.re().is_finite().then_some(frame)
    }

    /// The frame of the jet's values (real parts), equal to the bit to
    /// [`Frame::new`] on them: a dual number's value follows the `f64` formula.
    pub fn values(&self) -> Frame<f64> {
        let jet = Jet::from_array(self.jet.to_array().map(|x| x.re()));
        Frame {
            jet,
            r0: self.r0,
            f_metric: self.f_metric.re(),
            g_metric: self.g_metric.re(),
            sqrt_g: self.sqrt_g.re(),
            h: self.h.re(),
            d: self.d.re(),
            e_second: self.e_second.re(),
            f_second: self.f_second.re(),
            g_second: self.g_second.re(),
            r_dpsi: self.r_dpsi.re(),
        }
    }

    /// The first fundamental form's `E = r²/R0²` (no strain reads it; computed
    /// on request).
    pub fn e_metric(&self) -> T {
        self.jet.r * self.jet.r / (self.r0 * self.r0)
    }

    /// Rod stretch `λ_rod = √G`.
    #[inline(always)]
    pub fn lambda_rod(&self) -> T {
        self.sqrt_g
    }

    /// Connector stretch `λ_con = D/√G`.
    #[inline(always)]
    pub fn lambda_con(&self) -> T {
        self.d / self.sqrt_g
    }

    /// Geodesic curvature of the rod `κ1 = −(G m − F n)/(G D)` with
    /// `m = r(r ψ'' + 2 r' ψ')/R0`, `n = r' r'' + z' z'' + r ψ'(r ψ'' + r' ψ')`.
    #[inline(always)]
    pub fn kappa1(&self) -> T {
        let Jet {
            r,
            dr,
            ddr,
            dpsi,
            ddpsi,
            dz,
            ddz,
        } = self.jet;
        let (q, s) = (r * ddpsi, dr * dpsi);
        let m = r * (q + s * 2.0) / self.r0;
        let n = dr * ddr + dz * ddz + self.r_dpsi * (q + s);
        -(self.g_metric * m - self.f_metric * n) / (self.g_metric * self.d)
    }

    /// Normal curvature of the rod `κ2 = g/√G`.
    #[inline(always)]
    pub fn kappa2(&self) -> T {
        self.g_second / self.sqrt_g
    }

    /// Twist `τ = (F g − G f)/(√G D)`.
    #[inline(always)]
    pub fn tau(&self) -> T {
        (self.f_metric * self.g_second - self.g_metric * self.f_second) / (self.sqrt_g * self.d)
    }

    /// Normal curvature of the connectors `κ_con = (e G² − 2 f F G + g F²)/(G D²)`,
    /// computed as `(G (e G − 2 f F) + g F²)/(G D²)`.
    #[inline(always)]
    pub fn kappa_con(&self) -> T {
        let (ff, gg) = (self.f_metric, self.g_metric);
        (gg * (self.e_second * gg - self.f_second * ff * 2.0) + self.g_second * (ff * ff))
            / (gg * (self.d * self.d))
    }

    /// Gaussian curvature `K = (e g − f²)/(E G − F²)` from the fundamental forms.
    pub fn gaussian_curvature(&self) -> T {
        let (e, f) = (self.e_second, self.f_second);
        (e * self.g_second - f * f) / (self.d * self.d)
    }

    /// Strain `i` in [`Strains::to_array`] order.
    #[inline(always)]
    pub fn strain(&self, i: usize) -> T {
        match i {
            0 => self.lambda_rod(),
            1 => self.lambda_con(),
            2 => self.kappa1(),
            3 => self.kappa2(),
            4 => self.tau(),
            _ => self.kappa_con(),
        }
    }

    /// The derivatives by the jet `[r, r', r'', ψ', ψ'', z', z'']` of a function
    /// of the strains, from its derivatives `bar` by the strains
    /// ([`Strains::to_array`] order; `None` for a strain it does not depend on,
    /// which is then not evaluated) and the strains' values `strains` (those of
    /// the `Some` entries are read). This is the strains' vector–Jacobian
    /// product by reverse-mode differentiation written out: each line is the
    /// adjoint of one line of [`Frame::new`] or of a strain, taken in reverse
    /// order, so that it costs a small multiple of the strains themselves.
    /// Evaluated in [`crate::numerics::scalar::Grad`] it gives the second
    /// derivatives as well (forward over reverse).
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
        let (g, sg, f, d, h, rp) = (
            self.g_metric,
            self.sqrt_g,
            self.f_metric,
            self.d,
            self.h,
            self.r_dpsi,
        );
        let (es, fs, gs) = (self.e_second, self.f_second, self.g_second);
        let zero = T::from(0.0);
        // adjoints of G, √G, F, D, g, e, f, r ψ', h and of the jet
        let (mut g_b, mut sg_b, mut f_b, mut d_b) = (zero, zero, zero, zero);
        let (mut gs_b, mut es_b, mut fs_b, mut rp_b, mut h_b) = (zero, zero, zero, zero, zero);
        let [mut r_b, mut dr_b, mut ddr_b, mut dpsi_b, mut ddpsi_b, mut dz_b, mut ddz_b] =
            [zero; 7];
        // λ_rod = √G
        if let Some(b) = bar[0] {
            sg_b = sg_b + b;
        }
        // λ_con = D/√G
        if let Some(b) = bar[1] {
            let t = b / sg;
            d_b = d_b + t;
            sg_b = sg_b - t * strains[1];
        }
        // κ1 = −(G m − F n)/(G D), m = r(q + 2s)/R0, n = r'r'' + z'z'' + rψ'(q + s),
        // q = r ψ'', s = r' ψ'
        if let Some(b) = bar[2] {
            let (q, s) = (r * ddpsi, dr * dpsi);
            let m = r * (q + s * 2.0) / r0;
            let n = dr * ddr + dz * ddz + rp * (q + s);
            let den = g * d;
            let num_b = -(b / den);
            let den_b = -(b * strains[2] / den);
            g_b = g_b + num_b * m + den_b * d;
            d_b = d_b + den_b * g;
            f_b = f_b - num_b * n;
            let m_b = num_b * g / r0;
            let n_b = -(num_b * f);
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
        }
        // κ2 = g/√G
        if let Some(b) = bar[3] {
            let t = b / sg;
            gs_b = gs_b + t;
            sg_b = sg_b - t * strains[3];
        }
        // τ = (F g − G f)/(√G D)
        if let Some(b) = bar[4] {
            let den = sg * d;
            let num_b = b / den;
            let den_b = -(b * strains[4] / den);
            f_b = f_b + num_b * gs;
            gs_b = gs_b + num_b * f;
            g_b = g_b - num_b * fs;
            fs_b = fs_b - num_b * g;
            sg_b = sg_b + den_b * d;
            d_b = d_b + den_b * sg;
        }
        // κ_con = (G (e G − 2 f F) + g F²)/(G D²)
        if let Some(b) = bar[5] {
            let dd = d * d;
            let den = g * dd;
            let num_b = b / den;
            let den_b = -(b * strains[5] / den);
            g_b = g_b + num_b * (es * g * 2.0 - fs * f * 2.0) + den_b * dd;
            es_b = es_b + num_b * g * g;
            fs_b = fs_b - num_b * f * g * 2.0;
            f_b = f_b + num_b * (gs * f - fs * g) * 2.0;
            gs_b = gs_b + num_b * f * f;
            d_b = d_b + den_b * g * d * 2.0;
        }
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
        // √G, and G = h² + (r ψ')²
        g_b = g_b + sg_b / (sg * 2.0);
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
        let (g, f, d, sg) = (self.g_metric, self.f_metric, self.d, self.sqrt_g);
        // g = (z'(r'' − r ψ'²) − r' z'')/h
        let (gs_ddr, gs_ddz) = (dz / self.h, -(dr / self.h));
        // κ1 = −(G m − F n)/(G D): ∂m/∂ψ'' = r²/R0, ∂n/∂(r'', ψ'', z'') = (r', r·rψ', z')
        let gd = g * d;
        let kappa1 = [
            f * dr / gd,
            -((g * r * r / self.r0 - f * self.r_dpsi * r) / gd),
            f * dz / gd,
        ];
        let through_g = |c: T| [gs_ddr * c, zero, gs_ddz * c];
        [
            [zero; 3],
            [zero; 3],
            kappa1,
            through_g(T::from(1.0) / sg),
            through_g(f / (sg * d)),
            through_g(f * f / (g * d * d)),
        ]
    }

    /// All six strains.
    pub fn strains(&self) -> Strains<T> {
        Strains {
            lambda_rod: self.lambda_rod(),
            lambda_con: self.lambda_con(),
            kappa1: self.kappa1(),
            kappa2: self.kappa2(),
            tau: self.tau(),
            kappa_con: self.kappa_con(),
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
