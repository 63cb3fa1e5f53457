//! The NEB engine and the endpoint finder on textbook potentials, through the same
//! Landscape trait the pellicle uses: Müller–Brown and a curved symmetric double well.

mod common;
use common::Quiet;
use pellicle::numerics::banded::SymBanded;
use pellicle::numerics::landscape::Landscape;
use pellicle::numerics::metric::Euclidean;
use pellicle::numerics::minimize::{self, Method, SolverSettings, Status};
use pellicle::numerics::neb::optimizer::OptimizerKind;
use pellicle::numerics::neb::precondition::Preconditioning;
use pellicle::numerics::neb::{self, profile, saddle, NebSettings};
use pellicle::numerics::Silent;

/// Müller & Brown, Theor. Chim. Acta 53, 75 (1979).
struct MullerBrown;

const A: [f64; 4] = [-200.0, -100.0, -170.0, 15.0];
const AA: [f64; 4] = [-1.0, -1.0, -6.5, 0.7];
const BB: [f64; 4] = [0.0, 0.0, 11.0, 0.6];
const CC: [f64; 4] = [-10.0, -10.0, -6.5, 0.7];
const X0: [f64; 4] = [1.0, 0.0, -0.5, -1.0];
const Y0: [f64; 4] = [0.0, 0.5, 1.5, 1.0];

impl MullerBrown {
    /// Energy, gradient and Hessian `[hxx, hxy, hyy]`, analytic.
    fn all(&self, p: &[f64]) -> (f64, [f64; 2], [f64; 3]) {
        let (mut e, mut g, mut h) = (0.0, [0.0; 2], [0.0; 3]);
        for k in 0..4 {
            let (dx, dy) = (p[0] - X0[k], p[1] - Y0[k]);
            let t = A[k] * (AA[k] * dx * dx + BB[k] * dx * dy + CC[k] * dy * dy).exp();
            let (ux, uy) = (2.0 * AA[k] * dx + BB[k] * dy, BB[k] * dx + 2.0 * CC[k] * dy);
            e += t;
            g[0] += t * ux;
            g[1] += t * uy;
            h[0] += t * (ux * ux + 2.0 * AA[k]);
            h[1] += t * (ux * uy + BB[k]);
            h[2] += t * (uy * uy + 2.0 * CC[k]);
        }
        (e, g, h)
    }
}

impl Landscape for MullerBrown {
    fn dim(&self) -> usize {
        2
    }
    fn energy(&self, x: &[f64]) -> Option<f64> {
        Some(self.all(x).0)
    }
    fn gradient(&self, x: &[f64]) -> Option<(f64, Vec<f64>)> {
        let (e, g, _) = self.all(x);
        Some((e, g.to_vec()))
    }
    fn hessian(&self, x: &[f64]) -> Option<(f64, Vec<f64>, SymBanded)> {
        let (e, g, h) = self.all(x);
        let mut m = SymBanded::zeros(2, 1);
        m.add(0, 0, h[0]);
        m.add(0, 1, h[1]);
        m.add(1, 1, h[2]);
        Some((e, g.to_vec(), m))
    }
}

/// `V = (x² − 1)² + 4(y − x²/2)²`: minima at `(±1, 1/2)` with `V = 0`, a saddle at the
/// origin with `V = 1`; the path between them is curved.
struct CurvedDoubleWell;

impl Landscape for CurvedDoubleWell {
    fn dim(&self) -> usize {
        2
    }
    fn energy(&self, x: &[f64]) -> Option<f64> {
        Some(self.gradient(x)?.0)
    }
    fn gradient(&self, p: &[f64]) -> Option<(f64, Vec<f64>)> {
        let (x, y) = (p[0], p[1]);
        let w = y - 0.5 * x * x;
        Some((
            (x * x - 1.0).powi(2) + 4.0 * w * w,
            vec![4.0 * x * (x * x - 1.0) - 8.0 * w * x, 8.0 * w],
        ))
    }
    fn hessian(&self, p: &[f64]) -> Option<(f64, Vec<f64>, SymBanded)> {
        let (e, g) = self.gradient(p)?;
        let (x, y) = (p[0], p[1]);
        let mut m = SymBanded::zeros(2, 1);
        m.add(
            0,
            0,
            12.0 * x * x - 4.0 - 8.0 * (y - 0.5 * x * x) + 8.0 * x * x,
        );
        m.add(0, 1, -8.0 * x);
        m.add(1, 1, 8.0);
        Some((e, g, m))
    }
}

fn minimum(l: &dyn Landscape, x0: [f64; 2]) -> Vec<f64> {
    let s = SolverSettings {
        method: Method::Newton,
        gradient_tol: 1e-12,
        max_iter: 200,
        lbfgs_memory: 10,
        initial_radius: 0.1,
    };
    let r = minimize::relax(
        l,
        &minimize::Norms::euclidean(2),
        x0.to_vec(),
        &s,
        None::<Quiet>,
    )
    .unwrap();
    assert_eq!(r.status, Status::Converged);
    assert!(r.is_minimum());
    r.x
}

/// The band on `landscape` from the linear path between `from` and `to` with
/// `IMAGES` movable images, Euclidean metric, no preconditioner.
fn band(landscape: &dyn Landscape, from: &[f64], to: &[f64], s: &NebSettings) -> neb::Band {
    neb::run(
        landscape,
        &Euclidean,
        Preconditioning::None,
        neb::interpolate(from, to, IMAGES),
        s,
        &mut Silent,
    )
    .unwrap()
}

/// Movable images of the textbook bands.
const IMAGES: usize = 11;

fn settings(optimizer: OptimizerKind) -> NebSettings {
    NebSettings {
        spring: 5.0,
        climb: true,
        climb_threshold: 5.0,
        force_tol: 1e-7,
        max_iter: 20000,
        optimizer,
        max_step: 0.02,
        shift: 10.0,
    }
}

/// The three minima of Müller–Brown: upper left, lower right, middle.
fn mueller_brown_minima() -> [Vec<f64>; 3] {
    [[-0.56, 1.44], [0.62, 0.03], [-0.05, 0.47]].map(|x0| minimum(&MullerBrown, x0))
}

/// `minimize::converge` (the descent without the certificate's spectrum)
/// ends at the minimum `relax` certifies, from starts beside each of the
/// three Müller–Brown minima (1e-10), with the same energy; held to one
/// iteration from a start far off it refuses, naming the tolerance.
#[test]
fn converge_reaches_the_certified_minima_and_refuses_short_of_the_tolerance() {
    let mut s = SolverSettings {
        method: Method::Newton,
        gradient_tol: 1e-12,
        max_iter: 200,
        lbfgs_memory: 10,
        initial_radius: 0.1,
    };
    let norms = minimize::Norms::euclidean(2);
    for m in mueller_brown_minima() {
        let start = vec![m[0] + 0.02, m[1] - 0.015];
        let (x, e, _) = minimize::converge(&MullerBrown, &norms, start, &s, None::<Quiet>).unwrap();
        let d = ((x[0] - m[0]).powi(2) + (x[1] - m[1]).powi(2)).sqrt();
        assert!(d < 1e-10, "{x:?} vs {m:?}");
        let own = MullerBrown.energy(&m).unwrap();
        assert!((e - own).abs() <= 1e-12 * own.abs(), "{e} vs {own}");
    }
    s.max_iter = 1;
    let err =
        minimize::converge(&MullerBrown, &norms, vec![-0.2, 0.9], &s, None::<Quiet>).unwrap_err();
    assert!(err.to_string().contains("above the tolerance"), "{err}");
}

#[test]
fn mueller_brown_saddles_with_both_optimizers() {
    let mb = MullerBrown;
    let [a, b, c] = mueller_brown_minima();
    for kind in [OptimizerKind::Fire, OptimizerKind::Lbfgs] {
        for (from, to, saddle_at) in [(&a, &c, [-0.822, 0.624]), (&c, &b, [0.212, 0.293])] {
            let s = settings(kind);
            let band = band(&mb, from, to, &s);
            assert!(band.converged, "{kind:?}: {}", band.reason);
            let ci = band.climbing.unwrap();
            let x = &band.images[ci];
            let sd = saddle::analyse(&mb, &Euclidean, x, ci).unwrap();
            println!("{kind:?}: {} iterations, saddle ({:.6}, {:.6}), E = {:.6}, |grad| {:.1e}, eigenvalues {:?}", band.iterations, x[0], x[1], sd.energy, sd.gradient_norm, sd.eigenvalues);
            assert!(
                sd.gradient_norm < 1e-6,
                "{kind:?}: |grad| = {}",
                sd.gradient_norm
            );
            assert!(
                (x[0] - saddle_at[0]).abs() < 1e-3 && (x[1] - saddle_at[1]).abs() < 1e-3,
                "{kind:?}: saddle at {x:?}"
            );
            assert_eq!(sd.negative, 1, "{kind:?}: eigenvalues {:?}", sd.eigenvalues);
            assert!(sd.is_first_order());
        }
    }
}

/// The local (per-image Hessian) preconditioner changes the way to the band, not
/// the band: the same Müller–Brown saddles, to the same tolerance.
#[test]
fn mueller_brown_saddles_with_the_local_preconditioner() {
    let mb = MullerBrown;
    let [a, b, c] = mueller_brown_minima();
    let s = settings(OptimizerKind::Fire);
    for (from, to, saddle_at) in [(&a, &c, [-0.822, 0.624]), (&c, &b, [0.212, 0.293])] {
        let run = |p: Preconditioning| {
            neb::run(
                &mb,
                &Euclidean,
                p,
                neb::interpolate(from, to, IMAGES),
                &s,
                &mut Silent,
            )
            .unwrap()
        };
        let plain = run(Preconditioning::None);
        let band = run(Preconditioning::Local {
            shift: 10.0 * s.spring,
            refresh: 5,
        });
        assert!(band.converged, "{}", band.reason);
        let ci = band.climbing.unwrap();
        let x = &band.images[ci];
        let sd = saddle::analyse(&mb, &Euclidean, x, ci).unwrap();
        println!(
            "local: {} iterations (plain {}), saddle ({:.6}, {:.6}), |grad| {:.1e}",
            band.iterations, plain.iterations, x[0], x[1], sd.gradient_norm
        );
        assert!(sd.gradient_norm < 1e-6, "|grad| = {}", sd.gradient_norm);
        assert!(
            (x[0] - saddle_at[0]).abs() < 1e-3 && (x[1] - saddle_at[1]).abs() < 1e-3,
            "saddle at {x:?}"
        );
        assert!(sd.is_first_order(), "eigenvalues {:?}", sd.eigenvalues);
        // the same band as without it: both converged, image by image
        assert!(plain.converged, "{}", plain.reason);
        assert_eq!(plain.climbing, band.climbing);
        let apart = plain
            .images
            .iter()
            .zip(&band.images)
            .map(|(a, b)| {
                a.iter()
                    .zip(b)
                    .map(|(x, y)| (x - y).abs())
                    .fold(0.0, f64::max)
            })
            .fold(0.0, f64::max);
        println!("the two bands' images at most {apart:.1e} apart");
        assert!(apart < 1e-5, "the bands differ by {apart}");
    }
}

#[test]
fn curved_double_well_barrier_is_exact() {
    let w = CurvedDoubleWell;
    let a = minimum(&w, [-0.9, 0.4]);
    let b = minimum(&w, [1.1, 0.6]);
    for kind in [OptimizerKind::Fire, OptimizerKind::Lbfgs] {
        let s = NebSettings {
            climb_threshold: 0.5,
            ..settings(kind)
        };
        let band = neb::run(
            &w,
            &Euclidean,
            Preconditioning::None,
            neb::interpolate(&a, &b, 9),
            &s,
            &mut Silent,
        )
        .unwrap();
        assert!(band.converged, "{kind:?}: {}", band.reason);
        let p = profile::profile(&Euclidean, &band.images, &band.energies, &band.gradients);
        let ci = band.climbing.unwrap();
        println!(
            "{kind:?}: barrier from the climbing image {:.12}, interpolated {:.12}",
            p.image_max.1, p.interpolated_max.1
        );
        assert_eq!(p.image_max.0, ci);
        assert!(
            (p.forward_barrier - 1.0).abs() < 1e-8 && (p.backward_barrier - 1.0).abs() < 1e-8,
            "{p:?}"
        );
        assert!((band.energies[ci] - 1.0).abs() < 1e-8);
        assert!(
            band.images[ci].iter().all(|v| v.abs() < 1e-4),
            "saddle at {:?}",
            band.images[ci]
        );
        // the band follows the curved valley: its middle images are above the straight line y = 1/2
        assert!(band.images[3][1] < 0.45);
    }
}

#[test]
fn the_band_does_not_depend_on_the_thread_count() {
    let mb = MullerBrown;
    let (a, c) = (minimum(&mb, [-0.56, 1.44]), minimum(&mb, [-0.05, 0.47]));
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let s = NebSettings {
                max_iter: 300,
                ..settings(OptimizerKind::Fire)
            };
            band(&mb, &a, &c, &s)
        })
    };
    let (one, two) = (run(1), run(2));
    let bits = |b: &neb::Band| {
        b.images
            .iter()
            .flatten()
            .map(|x| x.to_bits())
            .collect::<Vec<u64>>()
    };
    assert_eq!(bits(&one), bits(&two));
    assert_eq!(one.iterations, two.iterations);
}

/// The saddle refinement on the exact Hessian takes the three band optimizers'
/// climbing images on Müller–Brown to the same two saddles, to 1e-10 in position
/// and below 1e-12 in gradient, staying index 1.
#[test]
fn mueller_brown_saddles_refine_to_the_same_points_with_every_optimizer() {
    use pellicle::numerics::neb::refine::{refine, RefineStop};
    let mb = MullerBrown;
    let [a, b, c] = mueller_brown_minima();
    for (from, to) in [(&a, &c), (&c, &b)] {
        let refined: Vec<Vec<f64>> = [
            OptimizerKind::Newton,
            OptimizerKind::Fire,
            OptimizerKind::Lbfgs,
        ]
        .iter()
        .map(|&kind| {
            let mut s = settings(kind);
            s.force_tol = 1e-3; // a loose band: the refinement does the rest
            let band = band(&mb, from, to, &s);
            assert!(band.converged, "{kind:?}: {}", band.reason);
            let ci = band.climbing.unwrap();
            let tangent: Vec<f64> = (0..2)
                .map(|k| band.images[ci + 1][k] - band.images[ci - 1][k])
                .collect();
            let r = refine(&mb, &Euclidean, &band.images[ci], &tangent, 1e-12, 0.05, 50).unwrap();
            println!(
                "{kind:?}: {} in {} steps, |g| {:?}",
                r.stop, r.iterations, r.gradient_norms
            );
            assert_eq!(r.stop, RefineStop::Converged { tol: 1e-12 });
            let sd = saddle::analyse(&mb, &Euclidean, &r.x, ci).unwrap();
            assert!(sd.is_first_order() && sd.gradient_norm < 1e-12);
            r.x
        })
        .collect();
        for other in &refined[1..] {
            let gap = (0..2)
                .map(|k| (refined[0][k] - other[k]).abs())
                .fold(0.0, f64::max);
            assert!(gap < 1e-10, "{:?} vs {:?}", refined[0], other);
        }
    }
}

/// Near a saddle the refinement converges quadratically: on the curved double well
/// (saddle at the origin), each gradient norm is at most a constant times the square
/// of the one before.
#[test]
fn saddle_refinement_converges_quadratically() {
    use pellicle::numerics::neb::refine::refine;
    let r = refine(
        &CurvedDoubleWell,
        &Euclidean,
        &[0.08, -0.05],
        &[1.0, 0.0],
        1e-14,
        1.0,
        50,
    )
    .unwrap();
    println!("{}: {:?}", r.stop, r.gradient_norms);
    assert!(r.stop.succeeded(), "{}", r.stop);
    assert!(r.x.iter().all(|v| v.abs() < 1e-12), "{:?}", r.x);
    let g = &r.gradient_norms;
    assert!(g.len() >= 3);
    for w in g.windows(2).filter(|w| w[1] > 1e-13) {
        assert!(w[1] <= 10.0 * w[0] * w[0], "not quadratic: {g:?}");
    }
    let sd = saddle::analyse(&CurvedDoubleWell, &Euclidean, &r.x, 0).unwrap();
    assert!(sd.is_first_order());
}

/// A stiff quadratic bowl `Π = ½ Σ dᵢ (xᵢ − ⅓)²` with `dᵢ` from 1 to 1e14, whose
/// gradient is evaluated as `(dᵢ(0.7 xᵢ))/0.7 − dᵢ/3`, each product rounded
/// to about `ε dᵢ/3`, as the terms of a pellicle gradient are: near the minimum
/// the gradient is rounding noise of size up to 1e-2, so a tolerance of 1e-12 is
/// out of reach.
struct StiffBowl;

const STIFF_DIM: usize = 15;

fn stiffness(i: usize) -> f64 {
    10f64.powi(i as i32)
}

impl Landscape for StiffBowl {
    fn dim(&self) -> usize {
        STIFF_DIM
    }
    fn energy(&self, x: &[f64]) -> Option<f64> {
        Some(
            x.iter()
                .enumerate()
                .map(|(i, v)| 0.5 * stiffness(i) * (v - 1.0 / 3.0).powi(2))
                .sum(),
        )
    }
    fn gradient(&self, x: &[f64]) -> Option<(f64, Vec<f64>)> {
        let g = x
            .iter()
            .enumerate()
            .map(|(i, v)| stiffness(i) * (0.7 * v) / 0.7 - stiffness(i) / 3.0)
            .collect();
        Some((self.energy(x)?, g))
    }
    fn hessian(&self, x: &[f64]) -> Option<(f64, Vec<f64>, SymBanded)> {
        let (e, g) = self.gradient(x)?;
        let mut h = SymBanded::zeros(STIFF_DIM, 0);
        for i in 0..STIFF_DIM {
            h.add(i, i, stiffness(i));
        }
        Some((e, g, h))
    }
}

/// Newton stops at the rounding floor of a stiff landscape, says so and accepts
/// the point, within a few iterations (not by shrinking its trust region for
/// dozens), and the point is the minimum to rounding.
#[test]
fn newton_stops_at_the_rounding_floor_of_a_stiff_bowl() {
    let s = SolverSettings {
        method: Method::Newton,
        gradient_tol: 1e-12,
        max_iter: 200,
        lbfgs_memory: 10,
        initial_radius: 10.0,
    };
    let norms = minimize::Norms::euclidean(STIFF_DIM);
    let r = minimize::relax(&StiffBowl, &norms, vec![0.0; STIFF_DIM], &s, None::<Quiet>).unwrap();
    println!(
        "{} after {} iterations, |g| = {:.2e}, floor {:.2e}",
        r.status, r.iterations, r.gradient_norm, r.floor_estimate
    );
    assert!(matches!(r.status, Status::RoundingFloor(_)), "{}", r.status);
    assert!(r.gradient_norm > s.gradient_tol);
    assert!(r.gradient_norm <= minimize::FLOOR_FACTOR * r.floor_estimate);
    assert!(r.iterations <= 5, "{} iterations", r.iterations);
    assert!(r.is_minimum());
    assert!(r.x.iter().all(|v| (v - 1.0 / 3.0).abs() < 1e-15));
}

/// The Newton band grown from one movable image (`neb::grow`) finds the two
/// Müller–Brown saddles and the exact saddle of the curved double well, the
/// images evenly spaced, and its history holds every stage (four stages: 1, 3, 7
/// and 11 movable images). On these soft two-dimensional landscapes the stages
/// cost iterations (54, 39, 36 against 35, 23, 35 from the straight band); they
/// pay on stiff ones (README, stiffness table).
#[test]
fn a_grown_newton_band_finds_the_textbook_saddles() {
    let mb = MullerBrown;
    let [a, b, c] = mueller_brown_minima();
    let w = CurvedDoubleWell;
    let (left, right) = (minimum(&w, [-0.9, 0.4]), minimum(&w, [1.1, 0.6]));
    let cases: [(&dyn Landscape, &Vec<f64>, &Vec<f64>, [f64; 2]); 3] = [
        (&mb, &a, &c, [-0.822, 0.624]),
        (&mb, &c, &b, [0.212, 0.293]),
        (&w, &left, &right, [0.0, 0.0]),
    ];
    for (landscape, from, to, saddle_at) in cases {
        let s = NebSettings {
            climb_threshold: 0.5,
            ..settings(OptimizerKind::Newton)
        };
        let grown = neb::grow::run(
            landscape,
            &Euclidean,
            Preconditioning::None,
            neb::interpolate(from, to, 1),
            IMAGES,
            &s,
            &mut Silent,
        )
        .unwrap();
        let straight = band(landscape, from, to, &s);
        println!(
            "{saddle_at:?}: grown {} after {} iterations, straight {} after {}",
            grown.reason, grown.iterations, straight.reason, straight.iterations
        );
        assert!(grown.converged && straight.converged, "{}", grown.reason);
        assert_eq!(grown.images.len(), IMAGES + 2);
        assert_eq!(grown.history.len(), grown.iterations + 1 + 3);
        let ci = grown.climbing.expect("a climbing image");
        let x = &grown.images[ci];
        assert!(
            (x[0] - saddle_at[0]).abs() < 1e-3 && (x[1] - saddle_at[1]).abs() < 1e-3,
            "saddle at {x:?}"
        );
        let g = landscape.gradient(x).unwrap().1;
        assert!(g.iter().all(|v| v.abs() <= 1e-6), "{g:?}");
        let dist = neb::distances(&Euclidean, &grown.images);
        for side in [&dist[..ci], &dist[ci..]] {
            assert!(neb::spacing_ratio(side) <= 1.1, "{dist:?}");
        }
    }
}

/// Müller–Brown scaled by 1e11: the rounding floor of its gradient
/// (`ε‖|H||x|‖`, about 1e-2 at the saddles) lies far above the force tolerance
/// 1e-7, so the band cannot reach the tolerance. It stops converged at the
/// floor, says so, and its climbing image is at the saddle.
#[test]
fn a_band_below_its_rounding_floor_stops_converged_at_the_floor() {
    struct Scaled;
    const SCALE: f64 = 1e11;
    impl Landscape for Scaled {
        fn dim(&self) -> usize {
            2
        }
        fn energy(&self, x: &[f64]) -> Option<f64> {
            Some(SCALE * MullerBrown.all(x).0)
        }
        fn gradient(&self, x: &[f64]) -> Option<(f64, Vec<f64>)> {
            let (e, g) = MullerBrown.gradient(x)?;
            Some((SCALE * e, g.iter().map(|v| SCALE * v).collect()))
        }
        fn hessian(&self, x: &[f64]) -> Option<(f64, Vec<f64>, SymBanded)> {
            let (e, g, h) = MullerBrown.hessian(x)?;
            let mut m = SymBanded::zeros(2, 1);
            m.add(0, 0, SCALE * h.get(0, 0));
            m.add(0, 1, SCALE * h.get(0, 1));
            m.add(1, 1, SCALE * h.get(1, 1));
            Some((SCALE * e, g.iter().map(|v| SCALE * v).collect(), m))
        }
    }
    let [a, _, c] = mueller_brown_minima();
    let s = NebSettings {
        climb_threshold: 0.5 * SCALE,
        shift: 10.0 * SCALE,
        ..settings(OptimizerKind::Newton)
    };
    let band = band(&Scaled, &a, &c, &s);
    println!("{} after {} iterations", band.reason, band.iterations);
    assert!(band.converged, "{}", band.reason);
    assert!(band.reason.contains("rounding floor"), "{}", band.reason);
    let x = &band.images[band.climbing.unwrap()];
    assert!(
        (x[0] + 0.822).abs() < 1e-3 && (x[1] - 0.624).abs() < 1e-3,
        "saddle at {x:?}"
    );
}

/// Stops a band at the first top of iteration `at`, keeping its state.
struct StopAt {
    at: usize,
    kept: Option<neb::BandState>,
}

impl neb::BandObserver for StopAt {
    fn iteration(&mut self, _: &neb::HistoryRow, _: Option<usize>) {}

    fn state(&mut self, state: &dyn Fn() -> neb::BandState) -> neb::Flow {
        let s = state();
        if s.iteration == self.at && self.kept.is_none() {
            self.kept = Some(s);
            return neb::Flow::Stop;
        }
        neb::Flow::Go
    }
}

/// Begins a band as `begin` says.
struct BeginWith(Option<neb::Begin>);

impl neb::BandObserver for BeginWith {
    fn iteration(&mut self, _: &neb::HistoryRow, _: Option<usize>) {}

    fn begin(&mut self) -> neb::Begin {
        self.0.take().unwrap_or(neb::Begin::Fresh)
    }
}

/// The first iteration with a climbing image.
struct Climbing(Option<usize>);

impl neb::BandObserver for Climbing {
    fn iteration(&mut self, row: &neb::HistoryRow, climbing: Option<usize>) {
        if climbing.is_some() && self.0.is_none() {
            self.0 = Some(row.iteration);
        }
    }
}

/// Whether two bands are the same to the bit (their histories but for the
/// seconds).
fn same_band(a: &neb::Band, b: &neb::Band) -> bool {
    let rows = |x: &neb::Band| -> Vec<(usize, f64, f64)> {
        x.history
            .iter()
            .map(|r| (r.iteration, r.max_force, r.max_energy))
            .collect()
    };
    a.images == b.images
        && a.energies == b.energies
        && a.gradients == b.gradients
        && a.tangential == b.tangential
        && a.perpendicular == b.perpendicular
        && (a.climbing, a.converged, a.iterations) == (b.climbing, b.converged, b.iterations)
        && a.reason == b.reason
        && rows(a) == rows(b)
}

/// A band stopped at an iteration and continued from the state it kept ends
/// where the band run without a stop ends, to the bit: for the Newton band
/// (trust radii), L-BFGS (pairs, trust radius) and FIRE (velocities, time step)
/// with the local preconditioner (the images its Hessians were made at,
/// refreshed every 5 iterations), at iterations before, around and after the
/// climbing image switches on. A finished band given back is returned as it is.
#[test]
fn a_band_stopped_and_resumed_ends_where_the_uninterrupted_band_ends() {
    let mb = MullerBrown;
    let [a, _, c] = mueller_brown_minima();
    for (kind, pre) in [
        (OptimizerKind::Newton, Preconditioning::None),
        (OptimizerKind::Lbfgs, Preconditioning::None),
        (
            OptimizerKind::Fire,
            Preconditioning::Local {
                shift: 50.0,
                refresh: 5,
            },
        ),
    ] {
        let s = settings(kind);
        let start = neb::interpolate(&a, &c, IMAGES);
        let run = |obs: &mut dyn neb::BandObserver| {
            neb::run(&mb, &Euclidean, pre, start.clone(), &s, obs)
        };
        let whole = run(&mut Silent).unwrap();
        assert!(whole.converged, "{kind:?}: {}", whole.reason);
        let n = whole.iterations;
        let mut seen = Climbing(None);
        run(&mut seen).unwrap();
        let climbs = seen.0.expect("the climbing image switches on");
        for at in [1, 3, climbs, climbs + 1, n / 2, n - 1] {
            let mut stop = StopAt { at, kept: None };
            let err = run(&mut stop).expect_err("stopped");
            assert!(matches!(err, neb::NebError::Stopped), "{err}");
            let state = stop.kept.expect("a state at the stop");
            // the state at the top of iteration `at`: the rows of the
            // iterations before it, those of the uninterrupted band
            assert_eq!(state.iteration, at);
            assert_eq!(state.history.len(), at, "{kind:?}, stopped at {at}");
            let row = |r: &neb::HistoryRow| (r.iteration, r.max_force, r.max_energy);
            assert!(
                state
                    .history
                    .iter()
                    .map(row)
                    .eq(whole.history[..at].iter().map(row)),
                "{kind:?}, stopped at {at}: the kept history differs"
            );
            let resumed = run(&mut BeginWith(Some(neb::Begin::Resume(state)))).unwrap();
            assert!(
                same_band(&whole, &resumed),
                "{kind:?}, stopped at {at} of {n}: resumed band differs ({} iterations, {})",
                resumed.iterations,
                resumed.reason
            );
        }
        let again = run(&mut BeginWith(Some(neb::Begin::Done(whole.clone())))).unwrap();
        assert!(same_band(&whole, &again));
        // a state of another band is refused
        let mut stop = StopAt { at: 2, kept: None };
        let _ = run(&mut stop);
        let mut other = stop.kept.unwrap();
        other.images[0][0] += 1e-9;
        let err = run(&mut BeginWith(Some(neb::Begin::Resume(other)))).unwrap_err();
        assert!(
            matches!(&err, neb::NebError::Saved(m) if m.contains("does not fit")),
            "{err}"
        );
        println!("{kind:?}: {n} iterations, climbing from {climbs}: resumed to the bit");
    }
}

/// Four wells in a bowl with a bump at the centre: `A = (−1.5, 0)` and
/// `B = (1.5, 0)` (depth 3), `C = (0, 1.5)` (depth 2) and `D = (0, −1.5)`
/// (depth 1), Gaussian wells of width 0.6 and a bump of height 4 at the
/// origin: two routes from A to B, over the deep well C and over the shallow
/// well D, the bump closing the direct one. By construction (the landscape
/// is symmetric under `y → −y` but for the wells' depths) the route over C
/// has the lower saddles.
struct TwoRoutes;

impl TwoRoutes {
    const WELLS: [(f64, f64, f64); 4] = [
        (-1.5, 0.0, 3.0),
        (1.5, 0.0, 3.0),
        (0.0, 1.5, 2.0),
        (0.0, -1.5, 1.0),
    ];
    const WIDTH: f64 = 0.6;
    const BUMP: f64 = 4.0;

    /// Energy, gradient and Hessian `[xx, xy, yy]` at `p`.
    fn jet(p: &[f64]) -> (f64, [f64; 2], [f64; 3]) {
        let (x, y) = (p[0], p[1]);
        let mut e = 0.1 * (x * x + y * y);
        let mut g = [0.2 * x, 0.2 * y];
        let mut h = [0.2, 0.0, 0.2];
        let s2 = Self::WIDTH * Self::WIDTH;
        let mut add = |cx: f64, cy: f64, a: f64| {
            let (dx, dy) = (x - cx, y - cy);
            let f = a * (-(dx * dx + dy * dy) / (2.0 * s2)).exp();
            e += f;
            g[0] -= f * dx / s2;
            g[1] -= f * dy / s2;
            h[0] += f * (dx * dx / s2 - 1.0) / s2;
            h[1] += f * dx * dy / (s2 * s2);
            h[2] += f * (dy * dy / s2 - 1.0) / s2;
        };
        for (cx, cy, depth) in Self::WELLS {
            add(cx, cy, -depth);
        }
        add(0.0, 0.0, Self::BUMP);
        (e, g, h)
    }
}

impl Landscape for TwoRoutes {
    fn dim(&self) -> usize {
        2
    }
    fn energy(&self, p: &[f64]) -> Option<f64> {
        Some(Self::jet(p).0)
    }
    fn gradient(&self, p: &[f64]) -> Option<(f64, Vec<f64>)> {
        let (e, g, _) = Self::jet(p);
        Some((e, g.to_vec()))
    }
    fn hessian(&self, p: &[f64]) -> Option<(f64, Vec<f64>, SymBanded)> {
        let (e, g, h) = Self::jet(p);
        let mut m = SymBanded::zeros(2, 1);
        m.add(0, 0, h[0]);
        m.add(0, 1, h[1]);
        m.add(1, 1, h[2]);
        Some((e, g.to_vec(), m))
    }
}

/// On [`TwoRoutes`], the network of the converged bands between its four
/// minima has the minimax path A → C → B (not over the shallow D, nor the
/// direct band), whose highest saddle is below every other route's; and its
/// disconnectivity tree joins A and B through C first, D last.
#[test]
fn the_minimax_path_and_the_tree_of_a_landscape_with_two_routes() {
    use pellicle::numerics::network::{minimax_path, tree, Edge};
    let land = TwoRoutes;
    let [a, b, c, d] =
        [[-1.5, 0.0], [1.5, 0.0], [0.0, 1.5], [0.0, -1.5]].map(|x0| minimum(&land, x0));
    let minima = [a, b, c, d];
    let s = settings(OptimizerKind::Newton);
    let mut edges = vec![];
    for (i, j) in [(0, 2), (2, 1), (0, 3), (3, 1)] {
        let band = band(&land, &minima[i], &minima[j], &s);
        assert!(band.converged, "{i} - {j}: {}", band.reason);
        let top = band
            .energies
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max);
        edges.push(Edge { a: i, b: j, top });
    }
    let (nodes, used) = minimax_path(4, &edges, 0, 1).expect("a path");
    assert_eq!(nodes, [0, 2, 1]);
    let over_c = used
        .iter()
        .map(|&k| edges[k].top)
        .fold(f64::NEG_INFINITY, f64::max);
    let over_d = edges[2].top.max(edges[3].top);
    assert!(over_c < over_d, "over C {over_c}, over D {over_d}");
    let joins = tree(4, &edges);
    assert_eq!(joins.len(), 3);
    // the last join brings in D alone, at the lower of its two saddles
    let last = joins[2];
    assert!(last.left == 3 || last.right == 3, "{joins:?}");
    assert_eq!(last.energy, edges[2].top.min(edges[3].top));
    assert!(joins.windows(2).all(|w| w[0].energy <= w[1].energy));
}
