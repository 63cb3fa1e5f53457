//! The measurements behind the choice of cylindrical fields `r, ψ, z` for the
//! surface model (its module doc, `model::surface`): what Cartesian fields
//! `x(u, v)` would cost where cylindrical ones are exact (the reference
//! cylinder, every axisymmetric state), and what the cylindrical fields cost
//! where Cartesian ones would be smoother (a cell bent towards the axis).

mod common;

use pellicle::discretization::periodic::PeriodicKnots;
use pellicle::jobs::guess::Guess;
use pellicle::model::surface::SurfaceModel;
use pellicle::numerics::gauss;
use pellicle::numerics::minimize;
use pellicle::physics::energy::{self, Moduli};
use pellicle::physics::forms::Forms;
use pellicle::scene::Scene;
use std::f64::consts::PI;

type V3 = [f64; 3];

fn dot(a: &V3, b: &V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: &V3, b: &V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// The forms of MODEL.md §7 from Cartesian vectors `x_u, x_v, x_uu, x_uv,
/// x_vv` (the strains' inputs, as `physics::surface::forms` makes them from
/// the cylindrical jet).
fn cartesian_forms([xu, xv, xuu, xuv, xvv]: [V3; 5]) -> Forms<f64> {
    let normal = cross(&xu, &xv);
    let d = dot(&normal, &normal).sqrt();
    let g = dot(&xv, &xv);
    Forms {
        f_metric: dot(&xu, &xv),
        g_metric: g,
        sqrt_g: g.sqrt(),
        d,
        e_second: dot(&xuu, &normal) / d,
        f_second: dot(&xuv, &normal) / d,
        g_second: dot(&xvv, &normal) / d,
        m: dot(&xu, &xvv),
        n: dot(&xv, &xvv),
    }
}

/// Cartesian periodic cubic splines interpolating the reference cylinder's
/// cross-section `(R0 cos(u/R0), R0 sin(u/R0))` (its `z = v` exact): its
/// energy per unit length and `B_con`, `ρ ∫ w du` with only `K_con` and
/// `B_con` (the other strains vanish), which is 0 for the cylinder itself
/// and for the cylindrical fields (`r = R0`, `ψ = 0`, exact splines). It
/// falls like `h⁴` (`n_u` 8, 16, 32, 64: printed) but is never 0: every
/// axisymmetric state would sit a discretization error away from the
/// axisymmetric model's.
#[test]
fn cartesian_splines_cannot_hold_the_reference_cylinder() {
    let r0 = 1.0;
    let moduli = Moduli {
        rho: 1.0,
        k_rod: 0.0,
        k_con: 100.0,
        b1: 0.0,
        b2: 0.0,
        t: 0.0,
        b_con: 1.0,
    };
    let spont = [0.0, 0.0, 0.0, -1.0 / r0];
    let (xg, wg) = gauss::legendre(8);
    let mut previous = f64::INFINITY;
    for n_u in [8usize, 16, 32, 64] {
        let knots = PeriodicKnots::new(n_u, 3, 2.0 * PI * r0);
        let cx = knots.interpolate(|u| r0 * (u / r0).cos()).unwrap();
        let cy = knots.interpolate(|u| r0 * (u / r0).sin()).unwrap();
        let h = knots.spacing();
        let mut e = 0.0;
        for s in 0..n_u {
            for (x, w) in xg.iter().zip(&wg) {
                let u = h * (s as f64 + 0.5 * (1.0 + x));
                let (px, py) = (knots.evaluate(&cx, u), knots.evaluate(&cy, u));
                let forms = cartesian_forms([
                    [px[1], py[1], 0.0],
                    [0.0, 0.0, 1.0],
                    [px[2], py[2], 0.0],
                    [0.0; 3],
                    [0.0; 3],
                ]);
                e += 0.5 * h * w * energy::density(&forms, &moduli, &spont);
            }
        }
        println!(
            "Cartesian cubic splines, n_u = {n_u}: energy per unit length {e:.3e} (ratio {:.1})",
            previous / e
        );
        assert!(e > 0.0 && e < previous / 12.0);
        previous = e;
    }
}

/// The buckled minimum of `thesis/fig4.1-b-1-1-100` (relaxed at n = 16,
/// n_u = 32 from its compressed state's unstable mode 1; its wall comes
/// within 0.2 R0 of the axis) at its cross-section nearest the axis,
/// interpolated around the cell at n_u = 8, 16 in either representation:
/// the largest error of the position and of `x_uu` against the shape itself.
/// Measurement only (printed; about 15 s).
#[test]
#[ignore]
fn a_cell_bent_towards_the_axis_in_either_representation() {
    let base = common::config("thesis/fig4.1-b-1-1-100");
    let (_, axial) = common::relax(&base, Guess::Compressed);
    let text = base
        .source
        .replace("[discretization]", "[discretization]\nn_u = 32\n");
    let scene = Scene::from_toml(&text, "bent", "test").unwrap();
    let surface = SurfaceModel::new(&scene).unwrap();
    let start = surface.mode_guess(&axial.x, 1, 0.05).unwrap();
    let rel = minimize::relax(
        &surface,
        &surface.norms().unwrap(),
        start,
        &scene.solver,
        None::<common::Quiet>,
    )
    .unwrap();
    assert!(rel.is_minimum());
    let period = 2.0 * PI * scene.r0;
    // the cross-section nearest the axis
    let (mut v_star, mut r_min) = (0.0, f64::INFINITY);
    for j in 0..=200 {
        let v = scene.l0 * j as f64 / 200.0;
        for i in 0..256 {
            let r = surface.jet_at(&rel.x, period * i as f64 / 256.0, v)[0];
            if r < r_min {
                (r_min, v_star) = (r, v);
            }
        }
    }
    // the cross-section's fields and Cartesian position, value and ∂u, ∂uu
    let cyl = |u: f64| {
        let y = surface.jet_at(&rel.x, u, v_star);
        [
            [y[0], y[1], y[3]],
            [y[6], y[7], y[9]],
            [y[12], y[13], y[15]],
        ]
    };
    let cart = |[r, p, z]: [[f64; 3]; 3], u: f64| -> [[f64; 3]; 3] {
        // θ = u/R0 + ψ; x = r cos θ, y = r sin θ
        let (t, tu, tuu) = (u / scene.r0 + p[0], 1.0 / scene.r0 + p[1], p[2]);
        let (c, s) = (t.cos(), t.sin());
        let x = [
            r[0] * c,
            r[1] * c - r[0] * s * tu,
            r[2] * c - 2.0 * r[1] * s * tu - r[0] * (c * tu * tu + s * tuu),
        ];
        let y = [
            r[0] * s,
            r[1] * s + r[0] * c * tu,
            r[2] * s + 2.0 * r[1] * c * tu - r[0] * (s * tu * tu - c * tuu),
        ];
        [x, y, z]
    };
    let turn = (0..1024)
        .map(|i| (1.0 / scene.r0 + cyl(period * i as f64 / 1024.0)[1][1]).abs())
        .fold(0.0, f64::max);
    println!("the cross-section nearest the axis: v = {v_star:.3}, r_min = {r_min:.4}, largest ∂u θ = {turn:.3} (1/R0 on the cylinder)");
    for n_u in [8usize, 16] {
        let knots = PeriodicKnots::new(n_u, 3, period);
        let cyl_fit: Vec<Vec<f64>> = (0..3)
            .map(|f| knots.interpolate(|u| cyl(u)[f][0]).unwrap())
            .collect();
        let cart_fit: Vec<Vec<f64>> = (0..3)
            .map(|f| knots.interpolate(|u| cart(cyl(u), u)[f][0]).unwrap())
            .collect();
        let (mut pos, mut second) = ([0.0_f64; 2], [0.0_f64; 2]);
        for i in 0..1024 {
            let u = period * i as f64 / 1024.0;
            let exact = cart(cyl(u), u);
            let from_cyl = cart(std::array::from_fn(|f| knots.evaluate(&cyl_fit[f], u)), u);
            let from_cart: [[f64; 3]; 3] = std::array::from_fn(|f| knots.evaluate(&cart_fit[f], u));
            for (k, fit) in [from_cyl, from_cart].iter().enumerate() {
                for f in 0..3 {
                    pos[k] = pos[k].max((fit[f][0] - exact[f][0]).abs());
                    second[k] = second[k].max((fit[f][2] - exact[f][2]).abs());
                }
            }
        }
        println!(
            "n_u = {n_u}: largest position error cylindrical {:.2e}, Cartesian {:.2e}; of x_uu cylindrical {:.2e}, Cartesian {:.2e}",
            pos[0], pos[1], second[0], second[1]
        );
    }
}
