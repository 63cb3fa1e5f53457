//! The six strains of MODEL.md §2 from the fundamental forms of a surface at one
//! point, and their adjoint (the strains' vector–Jacobian product): the one
//! formula that the axisymmetric frame ([`crate::physics::strain::Frame`]) and
//! the general surface ([`crate::physics::surface`]) share. Generic over the
//! number type; every method is inlined into its caller, so that each caller's
//! compiler sees the whole density.

use crate::numerics::scalar::Scalar;

/// What the strains of MODEL.md §2 are built from at one point of a surface
/// `x(u, v)` (lengths in units of the scene's length scale, `u` and `v` both
/// reference lengths, so that every quantity is dimensionless except where
/// noted): the first fundamental form's `F, G` and `D = √(EG − F²)` (`E`
/// enters only through `D`), `√G`, the second fundamental form `e, f, g`, and
/// `m = x_u·x_vv`, `n = x_v·x_vv`.
///
/// Built only where the surface is regular (`G > 0`, `D > 0`); the builders
/// ([`crate::physics::strain::Frame::new`], [`crate::physics::surface::forms`])
/// refuse the others.
#[derive(Clone, Copy, Debug)]
pub struct Forms<T> {
    /// `F = x_u·x_v`
    pub f_metric: T,
    /// `G = x_v·x_v`
    pub g_metric: T,
    /// `√G`
    pub sqrt_g: T,
    /// `D = √(EG − F²) = |x_u × x_v|`
    pub d: T,
    /// `e = x_uu·N`
    pub e_second: T,
    /// `f = x_uv·N`
    pub f_second: T,
    /// `g = x_vv·N`
    pub g_second: T,
    /// `m = x_u·x_vv`
    pub m: T,
    /// `n = x_v·x_vv`
    pub n: T,
}

/// The adjoints (derivatives of a function of the strains) of the quantities
/// of [`Forms`]: `√G`'s share is folded into `G`'s.
#[derive(Clone, Copy, Debug)]
pub struct FormsAdjoint<T> {
    pub f_metric: T,
    pub g_metric: T,
    pub d: T,
    pub e_second: T,
    pub f_second: T,
    pub g_second: T,
    pub m: T,
    pub n: T,
}

impl<T: Scalar> Forms<T> {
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

    /// Geodesic curvature of the rod `κ1 = −(G m − F n)/(G D)`.
    #[inline(always)]
    pub fn kappa1(&self) -> T {
        -(self.g_metric * self.m - self.f_metric * self.n) / (self.g_metric * self.d)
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

    /// Gaussian curvature `K = (e g − f²)/(E G − F²)`.
    pub fn gaussian_curvature(&self) -> T {
        let (e, f) = (self.e_second, self.f_second);
        (e * self.g_second - f * f) / (self.d * self.d)
    }

    /// Strain `i` in [`crate::physics::strain::Strains::to_array`] order
    /// (`λ_rod, λ_con, κ1, κ2, τ, κ_con`).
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

    /// The derivatives by the quantities of [`Forms`] of a function of the
    /// strains, from its derivatives `bar` by the strains (strain order; `None`
    /// for a strain it does not depend on, then not evaluated) and the
    /// strains' values `strains` (those of the `Some` entries are read): each
    /// block is the adjoint of one strain's line above, so that it costs a
    /// small multiple of the strains themselves. Evaluated in
    /// [`crate::numerics::scalar::Grad`] it carries second derivatives too
    /// (forward over reverse).
    #[inline(always)]
    pub fn pull_back(&self, strains: &[T; 6], bar: [Option<T>; 6]) -> FormsAdjoint<T> {
        let zero = T::from(0.0);
        let (mut m_b, mut n_b) = (zero, zero);
        let mut adjoint = self.pull_back_with(strains, bar, |m, n| (m_b, n_b) = (m, n));
        (adjoint.m, adjoint.n) = (m_b, n_b);
        adjoint
    }

    /// [`Forms::pull_back`] with the adjoints of `m` and `n` (which only `κ1`
    /// reads) handed to `mn` where `κ1`'s are computed, not stored (they are
    /// zero in the result): a caller that takes them back to its own
    /// variables at once keeps them from living through the other strains'
    /// adjoints (the axisymmetric frame's reverse mode, whose speed is
    /// benchmarked).
    #[inline(always)]
    pub fn pull_back_with(
        &self,
        strains: &[T; 6],
        bar: [Option<T>; 6],
        mut mn: impl FnMut(T, T),
    ) -> FormsAdjoint<T> {
        let (g, sg, f, d) = (self.g_metric, self.sqrt_g, self.f_metric, self.d);
        let (es, fs, gs) = (self.e_second, self.f_second, self.g_second);
        let zero = T::from(0.0);
        let (mut g_b, mut sg_b, mut f_b, mut d_b) = (zero, zero, zero, zero);
        let (mut gs_b, mut es_b, mut fs_b) = (zero, zero, zero);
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
        // κ1 = −(G m − F n)/(G D)
        if let Some(b) = bar[2] {
            let den = g * d;
            let num_b = -(b / den);
            let den_b = -(b * strains[2] / den);
            g_b = g_b + num_b * self.m + den_b * d;
            d_b = d_b + den_b * g;
            f_b = f_b - num_b * self.n;
            mn(num_b * g, -(num_b * f));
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
        // √G
        g_b = g_b + sg_b / (sg * 2.0);
        FormsAdjoint {
            f_metric: f_b,
            g_metric: g_b,
            d: d_b,
            e_second: es_b,
            f_second: fs_b,
            g_second: gs_b,
            m: zero,
            n: zero,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::scalar::Hess;

    /// Forms of independent variables: `[F, G, D, e, f, g, m, n]`.
    fn forms<T: Scalar>(y: [T; 8]) -> Forms<T> {
        let [f_metric, g_metric, d, e_second, f_second, g_second, m, n] = y;
        Forms {
            f_metric,
            g_metric,
            sqrt_g: g_metric.sqrt(),
            d,
            e_second,
            f_second,
            g_second,
            m,
            n,
        }
    }

    /// The adjoint of every subset of the strains (one of them, all of them)
    /// equals forward-mode derivatives of the weighted strains by the forms.
    #[test]
    fn the_adjoint_is_the_forward_derivative() {
        let y = [0.3, 1.7, 1.2, -0.8, 0.25, 0.6, -0.4, 0.9];
        let weights = [0.7, -1.1, 0.4, 2.0, -0.3, 1.5];
        let dual = forms(std::array::from_fn(|j| Hess::<8>::variable(y[j], j)));
        let plain = forms(y);
        let strains: [f64; 6] = std::array::from_fn(|i| plain.strain(i));
        for mask in [0b111111u32, 1, 2, 4, 8, 16, 32, 0b101010] {
            let bar = std::array::from_fn(|i| (mask >> i & 1 == 1).then_some(weights[i]));
            let a = plain.pull_back(&strains, bar);
            let mut expect = [0.0; 8];
            for (i, w) in weights.iter().enumerate() {
                if mask >> i & 1 == 1 {
                    let s = dual.strain(i);
                    for (e, d) in expect.iter_mut().zip(s.d) {
                        *e += w * d;
                    }
                }
            }
            let got = [
                a.f_metric, a.g_metric, a.d, a.e_second, a.f_second, a.g_second, a.m, a.n,
            ];
            for (g, e) in got.iter().zip(expect) {
                assert!(
                    (g - e).abs() <= 1e-14 * (1.0 + e.abs()),
                    "{mask:b}: {g} vs {e}"
                );
            }
        }
    }
}
