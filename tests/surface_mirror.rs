//! The two symmetries `minima` uses on 2-D scenes (issue 40): the mirror
//! ([`SurfaceModel::mirrored`]: `u → −u`, `ψ → −ψ`), exact on the splines
//! and a symmetry where the actuation keeps it (numerically checked); and the
//! distance of two states up to a turn about the axis ([`best_turn`]),
//! small for turned copies (at the turn that made them) and of order one
//! for distinct shapes.

mod common;

use pellicle::jobs::guess::Guess;
use pellicle::jobs::surface::{self, SurfaceGuess};
use pellicle::jobs::turns::{best_turn, ORBIT};
use pellicle::model::surface::SurfaceModel;
use pellicle::numerics::landscape::Landscape;
use pellicle::physics::surface::{index, DU, DUU, DUV, DV, DVV, VALUE};
use pellicle::scene::Scene;

/// The bent scene at n = n_u = 8 with `extra` appended (TOML), written
/// in a folder of its own (`tag`).
fn bent(tag: &str, extra: &str) -> Scene {
    let dir = common::tmpdir(&format!("surface-mirror-{tag}"));
    Scene::load(&common::small_bent(&dir, extra)).unwrap()
}

/// A state of `surface` with every coefficient moved: the twisted guess
/// embedded plus a smooth non-symmetric perturbation in `u` and `v`.
fn rugged(scene: &Scene, surface: &SurfaceModel) -> Vec<f64> {
    let y = surface::start(
        scene,
        surface,
        &SurfaceGuess::Axisymmetric(Guess::Twist(2.0)),
    )
    .unwrap();
    y.iter()
        .enumerate()
        .map(|(i, v)| v + 0.02 * ((1.3 * i as f64).sin() + 0.5 * (0.7 * i as f64).cos()))
        .collect()
}

/// The mirror image's jet at `(−u, v)` is the state's at `(u, v)`, with the
/// sign of every odd `u` derivative changed and `ψ` negated (1e-12), and
/// the mirror twice is the identity (exactly).
#[test]
fn the_mirror_reflects_the_fields_exactly() {
    let scene = bent("jets", "");
    let surface = SurfaceModel::new(&scene).unwrap();
    let x = rugged(&scene, &surface);
    let y = surface.mirrored(&x);
    assert_eq!(surface.mirrored(&y), x);
    let period = surface.landscape.u.knots.period();
    for (u, v) in [(0.3, 0.7), (1.9, 2.2), (4.4, 3.1), (0.0, 1.0)] {
        let (a, b) = (surface.jet_at(&x, u, v), surface.jet_at(&y, period - u, v));
        for f in 0..3 {
            let field = if f == 1 { -1.0 } else { 1.0 };
            for (e, parity) in [
                (VALUE, 1.0),
                (DU, -1.0),
                (DV, 1.0),
                (DUU, 1.0),
                (DUV, -1.0),
                (DVV, 1.0),
            ] {
                let (p, q) = (a[index(f, e)], b[index(f, e)]);
                assert!(
                    (field * parity * p - q).abs() < 1e-12 * (1.0 + p.abs()),
                    "field {f}, entry {e} at ({u}, {v}): {p} vs {q}"
                );
            }
        }
    }
}

/// The mirror keeps the energy of a state without symmetry where the
/// actuation of `κ2` is `cos(u/R0)` (even), and does not where it is
/// `sin(u/R0)` (odd) or where a spontaneous twist `τ*` picks a handedness;
/// the mirror flips `κ1` (MODEL.md §3), so an actuation of `κ1` by
/// `sin(u/R0)` keeps it.
#[test]
fn the_mirror_is_a_symmetry_only_where_the_scene_is_mirror_symmetric() {
    for (tag, extra, symmetric) in [
        ("even", "", true),
        (
            "odd",
            "[[spontaneous.around]]\nstrain = \"kappa2\"\nm = 1\nsin = 0.1\n",
            false,
        ),
        (
            "odd-of-odd",
            "[[spontaneous.around]]\nstrain = \"kappa1\"\nm = 1\nsin = 0.1\n",
            true,
        ),
    ] {
        let scene = bent(tag, extra);
        let surface = SurfaceModel::new(&scene).unwrap();
        let x = rugged(&scene, &surface);
        let (a, b) = (
            surface.landscape.energy(&x).unwrap(),
            surface.landscape.energy(&surface.mirrored(&x)).unwrap(),
        );
        println!("{extra:?}: E = {a:.12}, mirrored {b:.12}");
        assert_eq!(
            surface.mirror_is_symmetry(&[x.clone()]),
            symmetric,
            "{extra}"
        );
        assert_eq!((a - b).abs() <= 1e-12 * a, symmetric);
    }
    let text = common::config("surface/bent")
        .source
        .replace("[spontaneous]", "[spontaneous]\ntau = 0.3");
    let twisted = Scene::from_toml(&text, "twisted", "test").unwrap();
    let surface = SurfaceModel::new(&twisted).unwrap();
    let x = rugged(&twisted, &surface);
    assert!(!surface.mirror_is_symmetry(&[x]));
}

/// A state turned by a fraction of a knot spacing (or several) is within a
/// small part of [`ORBIT`] of it up to a turn (the interpolation's error),
/// the best turn undoing the turn (to 1e-6 of a spacing), and the
/// bent minimum is far from its mirror twin up to any turn (the actuation
/// pins one side).
#[test]
fn turned_copies_are_close_up_to_a_turn_and_distinct_shapes_are_not() {
    let scene = common::config("surface/bent");
    let r = surface::relax(&scene, &SurfaceGuess::Axisymmetric(Guess::Twist(2.0))).unwrap();
    let (s, x) = (&r.surface, &r.relaxation.x);
    let metric = s.metric().unwrap();
    let h = s.landscape.u.knots.spacing();
    for turn in [0.37 * h, 2.6 * h, 5.0 * h] {
        let y = s.turned(x, turn).unwrap();
        let best = best_turn(s, &metric, x, &y).unwrap();
        let d = best.distance;
        let circumference = s.n_u() as f64 * h;
        let back = (best.by + turn).rem_euclid(circumference);
        let off = back.min(circumference - back);
        println!(
            "turned by {:.2} h: {d:.2e}, turned back by {:.6} h",
            turn / h,
            best.by / h
        );
        assert!(d < 0.1 * ORBIT, "{turn}: {d:.2e}");
        assert!(off < 1e-6 * h, "{turn}: turned back by {} h", best.by / h);
    }
    let twin = s.mirrored(x);
    let d = best_turn(s, &metric, x, &twin).unwrap().distance;
    println!("the mirror twin: {d:.2e}");
    assert!(d > 10.0 * ORBIT, "{d:.2e}");
}
