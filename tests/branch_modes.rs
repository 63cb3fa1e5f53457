//! The non-axisymmetric modes along the branches of `continue`
//! (`jobs::branch_modes`, issue 37): a located change of a mode's unstable
//! directions against the closed form of the compressed cylinder, and on the
//! default scene's twisted branch in `δ` against relaxations on either side
//! of it.

mod common;

use common::cylinder;
use pellicle::jobs::branch::{self, Continuation, Request};
use pellicle::jobs::branch_modes::LOCATE_TOL;
use pellicle::jobs::guess::Guess;
use pellicle::jobs::relax;
use pellicle::numerics::Silent;
use pellicle::scene::Scene;

/// `continue` of `scene` in `boundary.delta` from `from` to `to` from `guess`,
/// without switching onto side branches.
fn follow(scene: &Scene, guess: Guess, from: f64, to: f64) -> Continuation {
    let request = Request {
        key: "boundary.delta".into(),
        from: Some(from),
        to,
        step: None,
        max_step: None,
        max_points: None,
        switch: false,
        switch_all: false,
        barriers: 0,
    };
    let mut quiet = || Box::new(Silent) as Box<dyn pellicle::numerics::neb::BandObserver>;
    branch::run(scene, &guess, &request, &mut Silent, &mut quiet).unwrap()
}

/// The compressed cylinder of family c (every field held at both ends) on
/// `n` coefficients, checked in the modes 1 and 2.
fn cylinder_scene(n: usize) -> Scene {
    common::scene(&format!(
        "[geometry]\nR0 = 1.0\nL0 = 4.0\n[moduli]\nrho = 1.0\nK_rod = 100.0\nK_con = 100.0\nB1 = 1.0\nB2 = 2.0\nT = 1.0\nB_con = 1.0\n\
         [boundary]\npreset = \"c\"\ndelta = 0.1\n[discretization]\nn = {n}\np = 3\n[stability]\nmodes = 2\n"
    ))
}

/// The compression `δ` at which the closed form's lowest mode-1 eigenvalue
/// of the compressed cylinder crosses zero (bisection on `[lo, hi]`, where
/// it changes sign, to 1e-14).
fn closed_form_onset(scene: &Scene, (mut lo, mut hi): (f64, f64)) -> f64 {
    let lowest = |delta: f64| cylinder::spectrum(scene, delta, 1, 30)[0];
    assert!(lowest(lo) > 0.0 && lowest(hi) < 0.0);
    while hi - lo > 1e-14 {
        let mid = 0.5 * (lo + hi);
        if lowest(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Along the compressed cylinder continued in `δ` from 0.005 to 0.1 the first
/// change of mode 1 (near δ = 0.037, before mode 0's twisting at 0.065) is
/// its loss of stability (0 → 2 unstable directions: the
/// pair), located to [`LOCATE_TOL`] of the range, at the closed form's
/// `δ` (`cylinder::spectrum`, tests/modes.rs) to within 2e-8 at n = 32 and
/// at least 8 times closer at n = 32 than at n = 16 (the blocks converge at
/// order 4: 16 times; the location's bracket, below 1e-9, is far smaller). Every point of the branch is the cylinder (`ψ ≡ 0`).
#[test]
fn the_compressed_cylinder_loses_mode_one_at_the_closed_form_compression() {
    let mut errors = vec![];
    for n in [16, 32] {
        let scene = cylinder_scene(n);
        let c = follow(&scene, Guess::Compressed, 0.005, 0.1);
        assert_eq!(c.branches.len(), 1);
        for p in &c.branches[0].coefficients {
            assert!(
                p[1].iter().all(|psi| psi.abs() < 1e-12),
                "n = {n}: psi {:?}",
                p[1]
            );
        }
        let modes = c.modes.as_ref().expect("the scene asks for modes 1 and 2");
        assert_eq!(modes.max_mode, 2);
        assert_eq!(modes.points[0].len(), c.branches[0].branch.points.len());
        let first = modes
            .bifurcations
            .iter()
            .filter(|b| b.m == 1)
            .min_by(|a, b| a.lambda.total_cmp(&b.lambda))
            .expect("mode 1 loses stability on the range");
        assert_eq!((first.before, first.past), (0, 2), "n = {n}");
        assert!(
            first.bracket <= LOCATE_TOL * 0.095,
            "n = {n}: bracket {:e}",
            first.bracket
        );
        let exact = closed_form_onset(&scene, (0.005, 0.05));
        println!(
            "n = {n}: mode 1 loses stability at delta = {:.12} (closed form {exact:.12})",
            first.lambda
        );
        errors.push((first.lambda - exact).abs());
        // mode 1 is stable at every point before it, unstable at the next
        let rows = &modes.points[0];
        assert!(rows[..=first.after].iter().all(|p| p.negative[0] == 0));
        assert_eq!(rows[first.after + 1].negative[0], 2);
    }
    assert!(errors[1] < 2e-8, "{errors:?}");
    assert!(errors[0] > 8.0 * errors[1], "{errors:?}");
}

/// The default scene's right-handed twisted minimum continued in `δ` from
/// 0.05 to 1.2: exactly one mode changes, mode 1, which is unstable (a pair)
/// below a located `δ*` and stable above it up to 1.2; modes 2 to 4 stay
/// stable (their least lowest eigenvalue over the branch positive). The
/// twisted minimum that `relax` finds from `twist:2` at `δ* ∓ 0.002` is
/// unstable in mode 1 below and stable above: the location agrees with an
/// independent route.
#[test]
fn the_twisted_minimum_is_unstable_in_mode_one_below_a_located_compression() {
    let scene = common::config("default");
    let c = follow(&scene, Guess::Twist(2.0), 0.05, 1.2);
    let modes = c.modes.as_ref().unwrap();
    let rows = &modes.points[0];
    assert!(c.branches[0].branch.points.iter().all(|p| p.unstable == 0));
    let [b] = modes.bifurcations.as_slice() else {
        panic!(
            "{:?}",
            modes
                .bifurcations
                .iter()
                .map(|b| (b.m, b.lambda))
                .collect::<Vec<_>>()
        );
    };
    assert_eq!((b.m, b.before, b.past), (1, 2, 0));
    assert!(b.bracket <= LOCATE_TOL * 1.15);
    assert!(rows[..=b.after].iter().all(|p| p.negative[0] == 2));
    assert!(rows[b.after + 1..].iter().all(|p| p.negative[0] == 0));
    for m in 1..4 {
        let least = rows
            .iter()
            .map(|p| p.lowest[m])
            .fold(f64::INFINITY, f64::min);
        assert!(least > 0.0, "mode {}: {least:e}", m + 1);
    }
    println!(
        "mode 1 of the twisted minimum is stable from delta = {:.12}",
        b.lambda
    );
    for (delta, unstable) in [(b.lambda - 2e-3, 2), (b.lambda + 2e-3, 0)] {
        let at = scene.with_value("boundary.delta", delta).unwrap();
        let shape = relax::run(
            at,
            &Guess::Twist(2.0),
            None,
            false,
            || None::<Silent>,
            &mut |_| {},
        )
        .unwrap();
        assert!(shape.relaxation.is_minimum());
        let check = shape.stability.expect("checked").unwrap();
        assert_eq!(check.mode(1).unwrap().negative, unstable, "delta = {delta}");
    }
}
