//! The elastic energy density of MODEL.md §3 and its moduli.

use crate::numerics::scalar::{Grad, Scalar};
use crate::physics::forms::Forms;
use crate::physics::strain::{Frame, Jet};

/// Elastic moduli of a scene (all `≥ 0`): surface density `ρ` multiplies everything.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Moduli {
    pub rho: f64,
    pub k_rod: f64,
    pub k_con: f64,
    pub b1: f64,
    pub b2: f64,
    pub t: f64,
    pub b_con: f64,
}

impl Moduli {
    /// The moduli of the six terms in [`TERM_NAMES`] order.
    pub fn of_terms(&self) -> [f64; 6] {
        [self.k_rod, self.k_con, self.b1, self.b2, self.t, self.b_con]
    }
}

/// Names of the six energy terms, in the order of [`terms`]: rod stretch (`K_rod`),
/// connector stretch (`K_con`), geodesic bending of the rods (`B1`), normal bending
/// of the rods (`B2`), twist (`T`), bending of the connectors (`B_con`).
pub const TERM_NAMES: [&str; 6] = [
    "rod_stretch",
    "connector_stretch",
    "geodesic_bending",
    "normal_bending",
    "twist",
    "connector_bending",
];

/// Spontaneous strains at one point: `[κ1*, κ2*, τ*, κ_con*]`.
pub type Spontaneous = [f64; 4];

/// The six terms of the energy density `w` at one point (energy per unit reference
/// area) of any surface, from its fundamental forms (an axisymmetric
/// [`Frame`] dereferences to its own). A term whose modulus is zero is not
/// evaluated and is returned as zero.
pub fn terms<T: Scalar>(frame: &Forms<T>, moduli: &Moduli, spont: &Spontaneous) -> [T; 6] {
    let zero = T::from(0.0);
    let quad = |k: f64, x: T, x0: f64| -> T {
        let d = x - x0;
        d * d * (0.5 * k)
    };
    let mut out = [zero; 6];
    if moduli.k_rod != 0.0 {
        out[0] = quad(moduli.k_rod, frame.lambda_rod(), 1.0);
    }
    if moduli.k_con != 0.0 {
        out[1] = quad(moduli.k_con, frame.lambda_con(), 1.0);
    }
    if moduli.b1 != 0.0 {
        out[2] = quad(moduli.b1, frame.kappa1(), spont[0]);
    }
    if moduli.b2 != 0.0 {
        out[3] = quad(moduli.b2, frame.kappa2(), spont[1]);
    }
    if moduli.t != 0.0 {
        out[4] = quad(moduli.t, frame.tau(), spont[2]);
    }
    if moduli.b_con != 0.0 {
        out[5] = quad(moduli.b_con, frame.kappa_con(), spont[3]);
    }
    out
}

/// The energy density `w` at one point: the sum of [`terms`].
pub fn density<T: Scalar>(frame: &Forms<T>, moduli: &Moduli, spont: &Spontaneous) -> T {
    let t = terms(frame, moduli, spont);
    t[0] + t[1] + t[2] + t[3] + t[4] + t[5]
}

/// The energy density `w` at a point of any surface with the fundamental
/// forms `forms`, its strains and each term's derivative by its strain,
/// `k (x − x*)` (`None` where the modulus is zero: the term and the strain
/// are not evaluated, and the strain is returned as zero): what a reverse
/// mode through the strains ([`Forms::pull_back`]) starts from.
#[allow(clippy::type_complexity)]
#[inline(always)]
pub fn strain_adjoints<T: Scalar>(
    forms: &Forms<T>,
    moduli: &Moduli,
    spont: &Spontaneous,
) -> (T, [T; 6], [Option<T>; 6]) {
    let zero = T::from(0.0);
    let reference = [1.0, 1.0, spont[0], spont[1], spont[2], spont[3]];
    let mut terms = [zero; 6];
    let mut strains = [zero; 6];
    let mut bar = [None; 6];
    for (i, k) in moduli.of_terms().into_iter().enumerate() {
        if k != 0.0 {
            strains[i] = forms.strain(i);
            let d = strains[i] - reference[i];
            terms[i] = d * d * (0.5 * k);
            bar[i] = Some(d * k);
        }
    }
    let w = terms[0] + terms[1] + terms[2] + terms[3] + terms[4] + terms[5];
    (w, strains, bar)
}

/// The energy density `w` at one point and its derivatives by the jet `[r, r',
/// r'', ψ', ψ'', z', z'']`: each term's derivative by its strain, `k (x − x*)`,
/// pulled back through the strains in reverse mode ([`Frame::pull_back`]). A
/// term whose modulus is zero is not evaluated. The value is [`density`]'s to the
/// bit. Evaluated on a jet of [`crate::numerics::scalar::Grad`] seeded with the
/// jet itself, the derivatives' derivatives are the Hessian by the jet.
pub fn density_gradient<T: Scalar>(
    frame: &Frame<T>,
    moduli: &Moduli,
    spont: &Spontaneous,
) -> (T, [T; 7]) {
    let zero = T::from(0.0);
    let reference = [1.0, 1.0, spont[0], spont[1], spont[2], spont[3]];
    let mut terms = [zero; 6];
    let mut strains = [zero; 6];
    let mut bar = [None; 6];
    for (i, k) in moduli.of_terms().into_iter().enumerate() {
        if k != 0.0 {
            strains[i] = frame.strain(i);
            let d = strains[i] - reference[i];
            terms[i] = d * d * (0.5 * k);
            bar[i] = Some(d * k);
        }
    }
    let w = terms[0] + terms[1] + terms[2] + terms[3] + terms[4] + terms[5];
    (w, frame.pull_back(&strains, bar))
}

/// The jet's first-order entries `r, r', ψ', z'` (indices into
/// [`Jet::to_array`]); the others, `r'', ψ'', z''`, are [`SECOND_ORDER`].
const FIRST_ORDER: [usize; 4] = [0, 1, 3, 5];

/// The jet's second-order entries `r'', ψ'', z''`.
const SECOND_ORDER: [usize; 3] = [2, 4, 6];

/// The energy density `w` at `jet`, its gradient and its Hessian by the jet
/// `[r, r', r'', ψ', ψ'', z', z'']`, or `None` where the surface is singular.
///
/// The columns of the first-order entries `r, r', ψ', z'` are forward over
/// reverse: [`density_gradient`] on a jet of dual numbers seeded with those four
/// (the second-order entries held), symmetrized among themselves. The block of
/// the second-order entries is `Σ_i k_i b_i b_iᵀ` with `b_i` the strains' slopes
/// by them ([`Frame::second_order_slopes`]): each strain is affine in them, so
/// the terms' curvature there is the squares' alone.
#[allow(clippy::type_complexity)]
pub fn density_hessian(
    jet: Jet<f64>,
    r0: f64,
    moduli: &Moduli,
    spont: &Spontaneous,
) -> Option<(f64, [f64; 7], [[f64; 7]; 7])> {
    let values = jet.to_array();
    let seeded = Jet::from_array(std::array::from_fn(|i| {
        match FIRST_ORDER.iter().position(|&f| f == i) {
            Some(a) => Grad::<4>::variable(values[i], a),
            None => Grad::from(values[i]),
        }
    }));
    let frame = Frame::new(seeded, r0)?;
    let (w, g) = density_gradient(&frame, moduli, spont);
    let mut h = [[0.0; 7]; 7];
    for (a, &i) in FIRST_ORDER.iter().enumerate() {
        for (b, &j) in FIRST_ORDER.iter().enumerate() {
            h[i][j] = 0.5 * (g[i].d[b] + g[j].d[a]);
        }
        for &u in &SECOND_ORDER {
            h[u][i] = g[u].d[a];
            h[i][u] = g[u].d[a];
        }
    }
    let slopes = frame.values().second_order_slopes();
    let mut block = [[0.0; 3]; 3];
    for (k, b) in moduli.of_terms().into_iter().zip(slopes) {
        if k != 0.0 {
            for p in 0..3 {
                for q in p..3 {
                    block[p][q] += k * b[p] * b[q];
                }
            }
        }
    }
    for (p, &u) in SECOND_ORDER.iter().enumerate() {
        for (q, &v) in SECOND_ORDER.iter().enumerate().skip(p) {
            h[u][v] += block[p][q];
            h[v][u] = h[u][v];
        }
    }
    Some((w.re, g.map(|x| x.re), h))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::scalar::{Grad, Hess};
    use crate::physics::kinematics::{Full, Kinematics};
    use nalgebra::{Const, U1};
    use num_dual::{Dual2SVec64, DualSVec64};

    /// Every modulus non-zero, of different sizes.
    fn test_moduli() -> Moduli {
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

    fn density_at<T: Scalar>(y: [T; 7]) -> T {
        let jet = Full
            .jet(1.2, y)
            .expect("the full model's jet is its variables");
        let frame = Frame::new(jet, 1.2).expect("a regular jet");
        density(&frame, &test_moduli(), &[0.1, -0.2, 0.3, -0.8])
    }

    /// The reverse-mode gradient ([`density_gradient`] in `f64`), its forward
    /// derivative (in `Grad`) and [`density_hessian`] (symmetric) agree with the
    /// forward-mode gradient and Hessian to rounding, with every modulus and with each one zero alone (its term and
    /// strain skipped), at jets far from and near the reference cylinder.
    #[test]
    fn the_reverse_mode_gradient_and_hessian_agree_with_forward_mode() {
        let full = test_moduli();
        let mut cases = vec![full];
        for i in 0..6 {
            let mut m = full;
            *[
                &mut m.k_rod,
                &mut m.k_con,
                &mut m.b1,
                &mut m.b2,
                &mut m.t,
                &mut m.b_con,
            ][i] = 0.0;
            cases.push(m);
        }
        let spont = [0.1, -0.2, 0.3, -0.8];
        let jets = [
            [1.1, 0.2, -0.3, 0.4, 0.1, 0.9, -0.2],
            [0.7, -0.5, 0.8, -1.2, 0.6, 1.3, 0.4],
            [1.2, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0],
            [0.3, 2.5, -4.0, 3.0, -2.0, 0.1, 5.0],
        ];
        for moduli in cases {
            for y in jets {
                let fw = |y: [Hess<7>; 7]| {
                    let f = Frame::new(Full.jet(1.2, y).unwrap(), 1.2).unwrap();
                    density(&f, &moduli, &spont)
                };
                let h = fw(std::array::from_fn(|j| Hess::<7>::variable(y[j], j)));
                let scale = h.h.iter().flatten().fold(1.0_f64, |a, b| a.max(b.abs()));
                let frame = Frame::new(Full.jet(1.2, y).unwrap(), 1.2).unwrap();
                let (w, g) = density_gradient(&frame, &moduli, &spont);
                assert_eq!(w, density(&frame, &moduli, &spont));
                let seeded = std::array::from_fn(|j| Grad::<7>::variable(y[j], j));
                let frame2 = Frame::new(Full.jet(1.2, seeded).unwrap(), 1.2).unwrap();
                let (w2, g2) = density_gradient(&frame2, &moduli, &spont);
                assert_eq!(w2.re, w);
                let (w3, g3, h3) = density_hessian(Full.jet(1.2, y).unwrap(), 1.2, &moduli, &spont)
                    .expect("a regular jet");
                assert_eq!((w3, g3), (w, g));
                for i in 0..7 {
                    assert!(
                        (g[i] - h.d[i]).abs() <= 1e-13 * scale,
                        "{moduli:?} {y:?} {i}"
                    );
                    assert_eq!(g2[i].re, g[i]);
                    assert!((w2.d[i] - h.d[i]).abs() <= 1e-13 * scale);
                    for j in 0..7 {
                        let e = (g2[i].d[j] - h.second(i, j)).abs();
                        assert!(e <= 1e-13 * scale, "{moduli:?} {y:?} ({i}, {j}): {e:e}");
                        let e = (h3[i][j] - h.second(i, j)).abs();
                        assert!(e <= 1e-13 * scale, "{moduli:?} {y:?} ({i}, {j}): {e:e}");
                        assert_eq!(h3[i][j], h3[j][i]);
                    }
                }
            }
        }
    }

    /// The crate's dual numbers give the density's gradient and Hessian by the
    /// jet as `num-dual` does, to rounding.
    #[test]
    fn the_density_derivatives_agree_with_num_dual() {
        let jets = [
            [1.1, 0.2, -0.3, 0.4, 0.1, 0.9, -0.2],
            [0.7, -0.5, 0.8, -1.2, 0.6, 1.3, 0.4],
            [1.6, 0.05, 0.0, 0.0, 0.0, 0.95, 0.0],
        ];
        for y in jets {
            let g = density_at(std::array::from_fn(|j| Grad::<7>::variable(y[j], j)));
            let h = density_at(std::array::from_fn(|j| Hess::<7>::variable(y[j], j)));
            let gd = density_at::<DualSVec64<7>>(std::array::from_fn(|j| {
                DualSVec64::from_re(y[j]).derivative(j)
            }));
            let hd = density_at::<Dual2SVec64<7>>(std::array::from_fn(|j| {
                Dual2SVec64::from_re(y[j]).derivative(j)
            }));
            let scale = hd.v2.unwrap_generic(Const::<7>, Const::<7>).abs().max();
            let gv = gd.eps.unwrap_generic(Const::<7>, U1);
            let hv = hd.v2.unwrap_generic(Const::<7>, Const::<7>);
            assert_eq!(g.re, density_at(y));
            assert_eq!(h.re, density_at(y));
            for i in 0..7 {
                assert!((g.d[i] - gv[i]).abs() <= 1e-13 * scale, "{i}");
                assert!((h.d[i] - gv[i]).abs() <= 1e-13 * scale, "{i}");
                for j in 0..7 {
                    let e = (h.second(i, j) - hv[(i, j)]).abs();
                    assert!(e <= 1e-13 * scale, "({i}, {j}): {e:e}");
                }
            }
        }
    }
}
