//! The turn about the axis as a pinned symmetry (issue 40): where the
//! actuation does not depend on `u`, every turn is a symmetry of the
//! continuum, and a non-axisymmetric state has a flat direction, the turn's
//! generator ([`pellicle::jobs::turns::generator`]), whose eigenvalue the
//! mesh pins to either sign. The buckle turned half a knot spacing and
//! refined is the critical point at the top of that pinning: one negative
//! eigenvalue, along the turn, which the check off the turn
//! ([`pellicle::numerics::neb::saddle::analyse_off`]) does not count.

mod common;

use pellicle::jobs::surface::{self, SurfaceGuess};
use pellicle::jobs::turns::generator;
use pellicle::model::surface::SurfaceModel;
use pellicle::numerics::landscape::Landscape;
use pellicle::numerics::metric::Metric;
use pellicle::numerics::neb::refine::refine;
use pellicle::numerics::neb::saddle::{analyse, analyse_off};

/// On the turned scene without actuation at n = n_u = 8: at the buckled
/// minimum the generator is a near-flat direction (its Rayleigh quotient
/// within 2e-2 of the second eigenvalue) and no eigenvalue is
/// negative either way; the buckle turned half a knot spacing, refined
/// along the generator, is a critical point (1e-10) above the minimum by
/// less than 1e-3 of it, with one negative eigenvalue of the whole 2-D
/// Hessian, small beside the next, whose eigenvector is the generator
/// (overlap above 0.99); off the turn it has none, and the one along it is
/// reported. The pinning is a cosine of the turn with the knot spacing as
/// its period: the lowest eigenvalue at the minimum and at the top is ±(its
/// rise / 2)(2π/h)² / tᵀMt, to 2 % (0.4 % and 0.5 %). An axisymmetric
/// state has no generator.
#[test]
fn the_top_of_the_pinned_turn_is_a_minimum_off_the_turn() {
    let scene = common::scene(&common::turned_scene(None, 8, 8));
    assert!(!scene.actuation_depends_on_u());
    let mode = SurfaceGuess::Mode {
        m: 1,
        amplitude: 0.05,
        base: "compressed".parse().unwrap(),
    };
    let r = surface::relax(&scene, &mode).unwrap();
    assert_eq!(r.negative, Some(0));
    let s: &SurfaceModel = &r.surface;
    let metric = s.metric().unwrap();
    let x = r.relaxation.x.clone();
    let t = generator(s, &metric, &x).expect("a buckle has a turn");
    let at_min = analyse_off(s, &metric, &x, 0, Some(&t)).unwrap();
    assert_eq!((at_min.negative, at_min.along_symmetry), (0, 0));
    let h = s.hessian(&x).unwrap().2;
    let quotient = h.bilinear(&t, &t) / metric.dot(&t, &t);
    println!(
        "at the minimum: generator's Rayleigh quotient {quotient:.3e}, lowest eigenvalues {:?}",
        &at_min.eigenvalues[..3]
    );
    assert!(
        quotient.abs() <= 2e-2 * at_min.eigenvalues[1],
        "{quotient:e}"
    );

    let half = 0.5 * s.landscape.u.knots.spacing();
    let y0 = s.turned(&x, half).unwrap();
    let ty = generator(s, &metric, &y0).unwrap();
    let refined = refine(s, &metric, &y0, &ty, 1e-10, 1.0, 50).unwrap();
    assert!(refined.stop.succeeded(), "{}", refined.stop);
    let y = refined.x;
    let rise = refined.energy - r.relaxation.energy;
    println!(
        "the top of the pinning: {} ({} steps), E − E_min = {rise:.3e}",
        refined.stop, refined.iterations
    );
    assert!(rise > 0.0 && rise < 1e-3 * r.relaxation.energy, "{rise:e}");
    // a pinning E(c) = E_min + (rise/2)(1 − cos(2πc/h)) has the curvature
    // ±(rise/2)(2π/h)² per unit turn² at its bottom and top
    let spacing = 2.0 * half;
    let curvature = 0.5 * rise * (2.0 * std::f64::consts::PI / spacing).powi(2);
    let predicted = curvature / metric.dot(&t, &t);
    println!(
        "the cosine pinning's eigenvalue {predicted:.4e}, the minimum's lowest {:.4e}",
        at_min.eigenvalues[0]
    );
    let whole = analyse(s, &metric, &y, 0).unwrap();
    println!("its lowest eigenvalues {:?}", &whole.eigenvalues[..3]);
    for (lambda, sign) in [(at_min.eigenvalues[0], 1.0), (whole.eigenvalues[0], -1.0)] {
        assert!(
            (lambda - sign * predicted).abs() <= 2e-2 * predicted,
            "{lambda:e} against {:e}",
            sign * predicted
        );
    }
    assert_eq!((whole.negative, whole.along_symmetry), (1, 0));
    assert!(whole.eigenvalues[0].abs() <= 1e-2 * whole.eigenvalues[1]);
    let ty = generator(s, &metric, &y).unwrap();
    let overlap = metric.dot(&whole.unstable_mode, &ty).abs() / metric.norm(&ty);
    assert!(overlap > 0.99, "overlap {overlap}");
    let off = analyse_off(s, &metric, &y, 0, Some(&ty)).unwrap();
    assert_eq!((off.negative, off.along_symmetry), (0, 1));
    assert_eq!(off.eigenvalues, whole.eigenvalues);

    let axisymmetric = s.embed(&s.mean_over_u(&x)).unwrap();
    assert!(generator(s, &metric, &axisymmetric).is_none());
}
