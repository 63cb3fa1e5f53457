//! The turn check of every 2-D state (issue 40, "no spurious states"): the
//! state turned half a knot spacing about the axis, its actuation with it
//! ([`SurfaceModel::turned`], [`SurfaceModel::turned_model`]), keeps its
//! energy in the continuum, so the relative change measures what the mesh
//! around the cell does not resolve. Tested: a whole knot spacing is the
//! exact cyclic shift and keeps the energy to rounding with the actuation
//! turned (the sign of the actuation's turn); the bent minimum, whose energy
//! converges in `n_u`, changes by less than 1e-7; the buckled cell of
//! `thesis/fig4.1-c-1-1-100`, which the finer rule passes (1e-4) but whose
//! energy moves by 6 % from `n_u = 12` to 16, changes by more than 10 %,
//! and by less on the finer mesh.

mod common;

use pellicle::jobs::guess::Guess;
use pellicle::jobs::surface::{self, SurfaceGuess};
use pellicle::model::surface::SurfaceModel;
use pellicle::numerics::landscape::Landscape;
use pellicle::scene::Scene;

/// `scene` with `n_u` coefficients around the cell (and `n` along it where
/// given).
fn around(scene: &Scene, n_u: usize) -> Scene {
    let text = scene.source.replace(
        "[discretization]",
        &format!("[discretization]\nn_u = {n_u}\n"),
    );
    Scene::from_toml(&text, &scene.name, "test").unwrap()
}

/// The bent scene's twisted minimum (n = n_u = 16): relaxed and certified.
fn bent() -> surface::SurfaceRelaxed {
    let scene = common::config("surface/bent");
    let r = surface::relax(&scene, &SurfaceGuess::Axisymmetric(Guess::Twist(2.0))).unwrap();
    assert!(r.is_minimum(), "{:?}", r.not_minimum());
    r
}

#[test]
fn a_whole_knot_spacing_is_the_cyclic_shift_and_keeps_the_energy() {
    let scene = common::config("surface/bent");
    let r = bent();
    let (s, x) = (&r.surface, &r.relaxation.x);
    let h = s.landscape.u.knots.spacing();
    let n_u = s.n_u();
    for k in 1..3 {
        let turned = s.turned(x, k as f64 * h).unwrap();
        let shifted = s.shifted(x, n_u - k);
        let worst = turned
            .iter()
            .zip(&shifted)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(
            worst < 1e-12,
            "turn by {k} spacings: {worst:.2e} from the shift"
        );
        let model = SurfaceModel::turned_model(&scene, 4, 4, k as f64 * h).unwrap();
        let (e, et) = (
            s.landscape.energy(x).unwrap(),
            model.landscape.energy(&turned).unwrap(),
        );
        assert!(
            (e - et).abs() < 1e-12 * e,
            "{e} against {et} turned by {k} spacings"
        );
        // the actuation turned the other way does not keep it: the test sees the sign
        let wrong = SurfaceModel::turned_model(&scene, 4, 4, -(k as f64) * h).unwrap();
        let ew = wrong.landscape.energy(&turned).unwrap();
        assert!(
            (e - ew).abs() > 1e-3 * e,
            "{e} against {ew} with the actuation turned back"
        );
    }
}

#[test]
fn the_bent_minimum_keeps_its_energy_turned_half_a_spacing() {
    let r = bent();
    println!(
        "bent: turned relative difference {:.3e}",
        r.rule.turn_difference
    );
    assert!(r.rule.turn_difference < 1e-7, "{:?}", r.rule);
    assert!(r.rule.turn_warning(surface::RULE_TOLERANCE).is_none());
}

#[test]
fn the_buckled_cell_that_the_mesh_does_not_resolve_is_flagged() {
    let thesis = common::config("thesis/fig4.1-c-1-1-100");
    let guess = SurfaceGuess::Mode {
        m: 1,
        amplitude: 0.05,
        base: Guess::Compressed,
    };
    let [coarse, fine] = [12, 16].map(|n_u| {
        let r = surface::relax(&around(&thesis, n_u), &guess).unwrap();
        println!(
            "n_u = {n_u}: E = {:.12}, finer rule {:.2e}, turned {:.3e}",
            r.relaxation.energy, r.rule.relative_difference, r.rule.turn_difference
        );
        assert!(r.relaxation.status.accepted() && r.negative == Some(0));
        assert!(r.resolved(), "the finer rule passes it: {:?}", r.rule);
        r
    });
    let (e12, e16) = (coarse.relaxation.energy, fine.relaxation.energy);
    assert!(
        (e12 - e16).abs() > 0.03 * e16,
        "{e12} and {e16}: resolved in n_u"
    );
    assert!(coarse.rule.turn_difference > 0.1, "{:?}", coarse.rule);
    assert!(fine.rule.turn_difference < coarse.rule.turn_difference);
    assert!(fine.rule.turn_warning(surface::RULE_TOLERANCE).is_some());
}
