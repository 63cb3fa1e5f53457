//! The closed forms of MODEL.md §3: the stress-free reference cylinder, helices on
//! the reference cylinder, and the uniformly compressed cylinder.

mod common;
use common::scene;
use pellicle::jobs::guess::Guess;
use pellicle::model::Model;
use pellicle::numerics::vector::norm;
use std::f64::consts::PI;

/// A scene with the ends fixed to a helix `r = R0, ψ = a v, z = b v` (and all six moduli on).
fn helix_scene(r0: f64, l0: f64, a: f64, b: f64, spont: &str) -> pellicle::scene::Scene {
    scene(&format!(
        "[geometry]\nR0 = {r0}\nL0 = {l0}\n[moduli]\nrho = 1.3\nK_rod = 50.0\nK_con = 70.0\nB1 = 1.1\nB2 = 2.3\nT = 0.9\nB_con = 1.7\n\
         {spont}\n[boundary.base]\nr = {r0}\npsi = 0.0\nz = 0.0\n[boundary.top]\nr = {r0}\npsi = {}\nz = {}\n[discretization]\nn = 10\n",
        a * l0,
        b * l0
    ))
}

#[test]
fn reference_cylinder_is_stress_free() {
    for (r0, l0) in [(1.0, 4.0), (0.6, 2.5), (2.0, 7.0)] {
        let sc = helix_scene(r0, l0, 0.0, 1.0, "");
        let model = Model::new(&sc);
        let x = common::start(&sc, &model, &Guess::Cylinder);
        let (e, g) = model.landscape().gradient(&x).unwrap();
        // Energy scale of a unit strain: ρ · 2πR0 L0 · (largest modulus).
        let scale = sc.moduli.rho * 2.0 * PI * r0 * l0 * 70.0;
        assert!(e.abs() < 1e-15 * scale, "R0 = {r0}: energy {e}");
        assert!(norm(&g) < 1e-14 * scale, "R0 = {r0}: gradient {}", norm(&g));
        assert!(model.breakdown(&x).unwrap().iter().all(|t| t.abs() < 1e-13));
        for i in 0..=50 {
            let v = l0 * i as f64 / 50.0;
            let s = model.strains(&x, &[v]).unwrap()[0].to_array();
            let expect = [1.0, 1.0, 0.0, 0.0, 0.0, -1.0 / r0];
            for (got, want) in s.iter().zip(expect) {
                assert!((got - want).abs() < 1e-13, "R0 = {r0}, v = {v}: {s:?}");
            }
        }
    }
}

#[test]
fn helix_strains_and_energy_match_closed_forms() {
    let cases = [
        (1.0, 4.0, 0.3, 0.9, [0.0, 0.0, 0.0, -1.0]),
        (1.5, 3.0, -0.45, 0.8, [0.1, -0.3, 0.2, -0.5]),
        (0.7, 5.0, 1.2, 1.1, [0.0, 0.4, -0.1, -1.2]),
    ];
    for (r0, l0, a, b, sp) in cases {
        let spont = format!(
            "[spontaneous]\nkappa1 = {}\nkappa2 = {}\ntau = {}\nkappa_con = {}\n",
            sp[0], sp[1], sp[2], sp[3]
        );
        let sc = helix_scene(r0, l0, a, b, &spont);
        let model = Model::new(&sc);
        // The linear "compressed" guess between the helix's end values is the helix itself.
        let x = common::start(&sc, &model, &Guess::Compressed);
        let g: f64 = r0 * r0 * a * a + b * b;
        let strains = [
            g.sqrt(),
            b / g.sqrt(),
            0.0,
            -r0 * a * a / g.sqrt(),
            a * b / g.sqrt(),
            -b * b / (r0 * g),
        ];
        for i in 0..=40 {
            let v = l0 * i as f64 / 40.0;
            let s = model.strains(&x, &[v]).unwrap()[0].to_array();
            for (got, want) in s.iter().zip(strains) {
                assert!(
                    (got - want).abs() < 1e-12 * (1.0 + want.abs()),
                    "v = {v}: {s:?} vs {strains:?}"
                );
            }
        }
        let m = sc.moduli;
        let w = 0.5 * m.k_rod * (strains[0] - 1.0).powi(2)
            + 0.5 * m.k_con * (strains[1] - 1.0).powi(2)
            + 0.5 * m.b1 * (strains[2] - sp[0]).powi(2)
            + 0.5 * m.b2 * (strains[3] - sp[1]).powi(2)
            + 0.5 * m.t * (strains[4] - sp[2]).powi(2)
            + 0.5 * m.b_con * (strains[5] - sp[3]).powi(2);
        let exact = m.rho * 2.0 * PI * r0 * l0 * w;
        let e = model.landscape().energy(&x).unwrap();
        assert!(
            (e - exact).abs() < 1e-12 * exact,
            "R0 = {r0}, a = {a}, b = {b}: {e} vs {exact}"
        );
    }
}

#[test]
fn uniform_compression_has_only_rod_stretch() {
    for (r0, l0, delta, k_rod, rho) in [
        (1.0, 4.0, 0.5, 100.0, 1.0),
        (0.8, 3.0, 0.9, 10.0, 2.0),
        (1.7, 6.0, 0.2, 1e4, 0.5),
    ] {
        let sc = scene(&format!(
            "[geometry]\nR0 = {r0}\nL0 = {l0}\n[moduli]\nrho = {rho}\nK_rod = {k_rod}\nK_con = 30.0\nB1 = 1.0\nB2 = 2.0\nT = 1.0\nB_con = 1.0\n\
             [boundary]\npreset = \"b\"\ndelta = {delta}\n[discretization]\nn = 12\n"
        ));
        let model = Model::new(&sc);
        let x = common::start(&sc, &model, &Guess::Compressed);
        let exact = rho * 2.0 * PI * r0 * l0 * k_rod / 2.0 * (delta / l0).powi(2);
        let (e, g) = model.landscape().gradient(&x).unwrap();
        assert!((e - exact).abs() < 1e-12 * exact, "{e} vs {exact}");
        let terms = model.breakdown(&x).unwrap();
        assert!((terms[0] - exact).abs() < 1e-12 * exact);
        assert!(
            terms[1..].iter().all(|t| t.abs() < 1e-12 * exact),
            "{terms:?}"
        );
        // It is a critical point (MODEL.md §6): the gradient vanishes.
        assert!(norm(&g) < 1e-10 * exact, "|grad| = {}", norm(&g));
    }
}

#[test]
fn a_term_with_zero_modulus_contributes_exactly_nothing() {
    // A twisted, bulged shape has every strain away from its reference value.
    let text = "[geometry]\nR0 = 1.0\nL0 = 4.0\n[moduli]\nrho = 1.0\nK_rod = 0.0\nK_con = 10.0\nB1 = 0.0\nB2 = 2.0\nT = 0.0\nB_con = 1.0\n\
                [boundary]\npreset = \"b\"\ndelta = 0.5\n[discretization]\nn = 10\n";
    let sc = scene(text);
    let model = Model::new(&sc);
    let mut x = common::start(&sc, &model, &Guess::Twist(1.0));
    x.iter_mut()
        .enumerate()
        .for_each(|(i, xi)| *xi += 0.01 * (i as f64).sin());
    let t = model.breakdown(&x).unwrap();
    assert_eq!([t[0], t[2], t[4]], [0.0, 0.0, 0.0]);
    assert!(t[1] > 0.0 && t[3] > 0.0 && t[5] > 0.0, "{t:?}");
    assert!(
        (t.iter().sum::<f64>() - model.landscape().energy(&x).unwrap()).abs()
            < 1e-13 * t.iter().sum::<f64>()
    );
}
