//! Stiff scenes: the endpoint finder reaches the rounding floor of double precision
//! and says so, rather than reporting a failure.

mod common;
use common::{default_scene, relax};
use pellicle::jobs::guess::Guess;
use pellicle::jobs::transition::Transition;
use pellicle::scene::Scene;

/// The band of `scene` between the endpoints it names.
fn band(scene: &Scene) -> Transition {
    let name = |g: &Option<String>| g.clone().expect("the scene names its endpoints");
    common::band(scene, &name(&scene.neb.from), &name(&scene.neb.to))
}

/// Every thesis set and every stress scene with two minima converges with the
/// default band (the Newton band) both ways round: at most 500 iterations (300 on
/// the default scene), a first-order saddle refined on the exact Hessian to
/// `|g|_M^-1 <= 1e-10` or the rounding floor, the same saddle energy both ways to
/// 1e-8 relative to the barrier, and images evenly spaced on each side of the
/// climbing image (neighbour distances within 1.5 of each other).
#[test]
fn every_scene_band_converges_both_ways_round() {
    for (name, cap) in [
        ("default", 300),
        ("chiral-1-1-100", 500),
        ("chiral-1-100-1", 500),
        ("chiral-100-1-1", 500),
        ("reduced-switch", 500),
        ("stress/compress-half", 500),
        ("stress/stiff-b1-1e4", 500),
        ("stress/stiff-t1e4", 500),
    ] {
        converges_both_ways_round(name, &common::config(name), cap);
    }
}

/// The rows of the README's stiffness table (the default scene with one modulus
/// changed) converge from the straight band, grown, as
/// [`every_scene_band_converges_both_ways_round`] asks. K = 1e8 is left out: its
/// n = 16 mesh locks, and on finer meshes the band does not converge yet.
#[test]
fn stiffness_table_rows_converge_from_the_straight_band() {
    type Change = fn(&mut pellicle::physics::energy::Moduli);
    let rows: [(&str, Change); 6] = [
        ("K = 1e4", |m| (m.k_rod, m.k_con) = (1e4, 1e4)),
        ("K = 1e6", |m| (m.k_rod, m.k_con) = (1e6, 1e6)),
        ("T = 1e2", |m| m.t = 1e2),
        ("T = 1e4", |m| m.t = 1e4),
        ("B1 = 1e2, B2 = 1", |m| (m.b1, m.b2) = (1e2, 1.0)),
        ("B1 = 1e4, B2 = 1", |m| (m.b1, m.b2) = (1e4, 1.0)),
    ];
    for (name, change) in rows {
        let mut sc = common::config("default");
        change(&mut sc.moduli);
        converges_both_ways_round(name, &sc, 500);
    }
}

/// The checks of [`every_scene_band_converges_both_ways_round`] on `sc`.
fn converges_both_ways_round(name: &str, sc: &Scene, cap: usize) {
    use pellicle::numerics::neb::refine::RefineStop;
    {
        let (from, to) = (sc.neb.from.clone().unwrap(), sc.neb.to.clone().unwrap());
        let runs = [common::band(sc, &from, &to), common::band(sc, &to, &from)];
        let model = pellicle::model::Model::new(sc);
        let metric = pellicle::jobs::transition::metric(sc, &model).unwrap();
        for t in &runs {
            let c = t.band.climbing.expect("a climbing image");
            let dist: Vec<f64> = t
                .band
                .images
                .windows(2)
                .map(|w| {
                    let d: Vec<f64> = w[1].iter().zip(&w[0]).map(|(a, b)| a - b).collect();
                    metric.norm(&d)
                })
                .collect();
            let r = t.refinement.as_ref().expect("refined");
            let last = r.gradient_norms[r.gradient_norms.len() - 1];
            println!(
                "{name}: {} after {} iterations, barrier {:.10}, refinement {} ({last:.1e}), spacing {:.3} | {:.3}",
                t.band.reason,
                t.band.iterations,
                t.profile.forward_barrier,
                r.stop,
                pellicle::numerics::neb::spacing_ratio(&dist[..c]),
                pellicle::numerics::neb::spacing_ratio(&dist[c..])
            );
            assert!(t.band.converged, "{name}: {}", t.band.reason);
            assert!(
                t.band.iterations <= cap,
                "{name}: {} iterations",
                t.band.iterations
            );
            assert!(
                t.saddle.is_first_order(),
                "{name}: {:?}",
                &t.saddle.eigenvalues[..3]
            );
            assert!(
                matches!(
                    r.stop,
                    RefineStop::Converged { .. } | RefineStop::RoundingFloor { .. }
                ),
                "{name}: {}",
                r.stop
            );
            assert!(last <= 1e-10 || matches!(r.stop, RefineStop::RoundingFloor { .. }));
            for side in [&dist[..c], &dist[c..]] {
                assert!(
                    pellicle::numerics::neb::spacing_ratio(side) <= 1.5,
                    "{name}: {dist:?}"
                );
            }
        }
        let barrier = runs[0].profile.forward_barrier;
        let (e1, e2) = (runs[0].saddle.energy, runs[1].saddle.energy);
        assert!(
            (e1 - e2).abs() <= 1e-8 * barrier,
            "{name}: saddle energies {e1} and {e2} (barrier {barrier})"
        );
    }
}

/// With B1 = 100 the band's saddle is the untwisted compressed cylinder, whose
/// energy is the rods' stretching alone: `2π R0 L0 · (K_rod/2)(δ/L0)²`.
#[test]
fn the_b1_100_saddle_is_the_untwisted_compressed_cylinder() {
    let sc = common::config("chiral-100-1-1");
    let t = band(&sc);
    assert!(
        t.band.converged && t.saddle.is_first_order(),
        "{}",
        t.band.reason
    );
    let delta = 0.5; // the scene's boundary.delta
    let closed = 2.0
        * std::f64::consts::PI
        * sc.r0
        * sc.l0
        * 0.5
        * sc.moduli.k_rod
        * (delta / sc.l0).powi(2);
    println!("saddle {:.10} against {closed:.10}", t.saddle.energy);
    assert!(
        (t.saddle.energy - closed).abs() < 1e-7 * closed,
        "{} vs {closed}",
        t.saddle.energy
    );
}

#[test]
fn stiff_moduli_relax_to_minima_at_the_rounding_floor() {
    for (what, k, b1, t) in [
        ("K = 1e8", 1e8, 1.0, 1.0),
        ("B1 = 1e4", 100.0, 1e4, 1.0),
        ("T = 1e4", 100.0, 1.0, 1e4),
    ] {
        let mut sc = default_scene(16);
        sc.moduli.k_rod = k;
        sc.moduli.k_con = k;
        sc.moduli.b1 = b1;
        sc.moduli.t = t;
        let (_, r) = relax(&sc, Guess::Twist(2.0));
        let condition = r.spectrum.condition();
        println!("{what}: {} after {} iterations, |grad| {:.2e}, condition number {condition:.1e}, floor {}", r.status, r.iterations, r.gradient_norm, r.at_rounding_floor());
        assert!(r.is_minimum(), "{what}: {}", r.status);
        // each stops at the rounding floor of its gradient, above the tolerance 1e-9
        assert!(r.at_rounding_floor(), "{what}: {}", r.status);
        // the energy is then within |grad|²/λ_min of the minimum's
        assert!(
            r.gradient_norm.powi(2) / r.spectrum.lowest < 1e-12 * r.energy,
            "{what}"
        );
        assert!(r.energy.is_finite() && r.spectrum.lowest > 0.0);
    }
}

/// The cone within 1e-3 of the embeddability limit: the admissible shapes are
/// a sliver around the exact cone, and the minimum stays inside it. What
/// bounds it, derived rather than measured: `f = R0 γγ'` stays below the
/// embeddability limit 1 everywhere; its mean over `[0, L0]` is fixed by the
/// boundary values, `R0 (γ(L0)² − γ(0)²)/(2 L0) = R0 (B − A)/(2 L0) = 0.999`;
/// so `1 − f ≥ 0` has mean 0.001, and with `|f'| ≤ S` (the minimum's own
/// steepest slope) its largest value `D` satisfies `D²/(2S) ≤ 0.001 L0` (the
/// least area under a peak of height `D` and slope `S`, at an end): `f` stays
/// within `sqrt(0.002 L0 S)` of the limit.
#[test]
fn the_near_limit_cone_relaxes_inside_the_embeddable_sliver() {
    let sc = common::config("stress/near-limit");
    let (model, r) = relax(&sc, Guess::Compressed);
    println!(
        "{} after {} iterations, |grad| {:.2e}",
        r.status, r.iterations, r.gradient_norm
    );
    assert!(r.is_minimum(), "{}", r.status);
    model.check_admissible(&r.x).unwrap();
    let samples = 20000;
    let gamma = model.dofs().field(&r.x, 0);
    let knots = &model.basis().knots;
    let (f, slope): (Vec<f64>, Vec<f64>) = (0..=samples)
        .map(|i| {
            let [g, dg, ddg] = knots.evaluate(&gamma, sc.l0 * i as f64 / samples as f64);
            (sc.r0 * g * dg, sc.r0 * (dg * dg + g * ddg))
        })
        .unzip();
    let (lo, hi) = f
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    // the trapezoid rule's mean of f against the boundary values' (A, B of
    // the scene: γ² = A at the base, B at the top)
    let h = 1.0 / samples as f64;
    let mean = h * (f.iter().sum::<f64>() - 0.5 * (f[0] + f[samples]));
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/configs/stress/near-limit.toml"
    ))
    .unwrap();
    let table: toml::Table = text.parse().unwrap();
    let value = |k: &str| table["boundary"][k].as_float().unwrap();
    let (a, b) = (value("A"), value("B"));
    let exact = sc.r0 * (b - a) / (2.0 * sc.l0);
    let ends = [
        knots.evaluate(&gamma, 0.0)[0],
        knots.evaluate(&gamma, sc.l0)[0],
    ];
    assert!(
        (ends[0].powi(2) - a).abs() < 1e-12 && (ends[1].powi(2) - b).abs() < 1e-12,
        "{ends:?}"
    );
    let steepest = slope.iter().fold(0.0f64, |m, s| m.max(s.abs()));
    let width = (2.0 * (1.0 - exact) * sc.l0 * steepest).sqrt();
    println!("R0 γγ' in [{lo:.6}, {hi:.6}], mean {mean:.9} (exactly {exact}), steepest slope {steepest:.4}: the sliver [{:.6}, 1)", 1.0 - width);
    assert!((mean - exact).abs() < 1e-7, "mean {mean} against {exact}");
    assert!(hi < 1.0, "beyond the embeddability limit: {hi}");
    assert!(
        lo >= 1.0 - width,
        "[{lo}, {hi}] leaves the sliver of width {width}"
    );
}

/// Every scene in configs/stress/ converges: exit 0, a minimum on file with its
/// gradient below the tolerance or at the rounding floor. (A failure would have
/// to exit non-zero with a message and leave an existing output file as it was;
/// none fails since issue 6.)
#[test]
fn every_stress_scene_converges() {
    let dir = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/stress"));
    let tmp = std::env::temp_dir().join(format!("pellicle-stress-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();
    let mut seen = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let scene = pellicle::scene::Scene::load(&path).unwrap();
        let guess = scene
            .neb
            .from
            .clone()
            .unwrap_or_else(|| "compressed".into());
        let out = tmp.join(format!("{}.h5", scene.name));
        std::fs::write(&out, b"earlier").unwrap();
        let run = common::bin()
            .arg("relax")
            .arg(&path)
            .args(["--guess", &guess, "-o"])
            .arg(&out)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&run.stderr);
        println!(
            "{}: exit {:?} {}",
            scene.name,
            run.status.code(),
            stderr.lines().last().unwrap_or("")
        );
        let three_d = stderr.contains("unstable in a non-axisymmetric mode");
        match run.status.code() {
            // a minimum among axisymmetric shapes (the check against
            // non-axisymmetric modes may find it unstable in three dimensions)
            Some(0) | Some(3) if run.status.code() == Some(0) || three_d => {
                let f = hdf5::File::open(&out).unwrap();
                let solver = f.group("solver").unwrap();
                assert_eq!(
                    solver
                        .attr("is_minimum")
                        .unwrap()
                        .read_scalar::<u8>()
                        .unwrap(),
                    1,
                    "{}",
                    scene.name
                );
                let g = solver
                    .attr("gradient_norm")
                    .unwrap()
                    .read_scalar::<f64>()
                    .unwrap();
                let floor = solver
                    .attr("at_rounding_floor")
                    .unwrap()
                    .read_scalar::<u8>()
                    .unwrap()
                    == 1;
                assert!(
                    g <= scene.solver.gradient_tol || floor,
                    "{}: |grad| {g}",
                    scene.name
                );
            }
            code => panic!("{}: exit {code:?}: {stderr}", scene.name),
        }
        seen += 1;
    }
    assert!(seen >= 7);
}

/// Random (seeded) moduli, boundary values and guesses across the stress
/// ranges. What must hold for every one: a guess outside the admissible set
/// is refused by the guess itself, with its reason; from every admissible
/// start the relaxation returns a result (never an error) whose energy is
/// finite, at least 0 (a sum of squares: the default spontaneous strains are
/// the reference cylinder's) and at most the start's (every step a descent),
/// at an admissible shape whose energy it is, with terms of at least 0 that
/// add up to it; a result accepted as converged has its gradient within the
/// tolerance or at the rounding floor, and is called a minimum exactly when
/// every eigenvalue of its (dense) Hessian is positive; no NaN reaches a
/// result, a breakdown, a sample or a report.
#[test]
fn random_admissible_scenes_relax_to_results_that_hold() {
    use nalgebra::SymmetricEigen;
    let mut rng = common::Rng(2026);
    let (mut relaxed, mut refused, mut minima) = (0, 0, 0);
    for case in 0..24 {
        let mut sc = common::default_scene(10);
        let e = |rng: &mut common::Rng, lo: f64, hi: f64| {
            10f64.powf(lo + (hi - lo) * 0.5 * (rng.next() + 1.0))
        };
        sc.moduli.k_rod = e(&mut rng, 0.0, 8.0);
        sc.moduli.k_con = e(&mut rng, 0.0, 8.0);
        sc.moduli.b1 = e(&mut rng, -2.0, 4.0);
        sc.moduli.b2 = e(&mut rng, -2.0, 4.0);
        sc.moduli.t = e(&mut rng, -2.0, 4.0);
        let delta = 2.0 * 0.5 * (rng.next() + 1.0);
        sc.boundary.top[2] = Some(sc.l0 - delta);
        sc.boundary.top[0] = Some(1.0 + 0.9 * rng.next());
        let guess = match case % 4 {
            0 => Guess::Twist(3.0 * rng.next()),
            // necks as deep as the radius (and beyond: refused)
            1 => Guess::Bulge(1.5 * rng.next()),
            2 => Guess::Compressed,
            _ => Guess::Cylinder,
        };
        sc.solver.max_iter = 150;
        let model = pellicle::model::Model::new(&sc);
        let landscape = model.landscape();
        let x0 = match pellicle::jobs::guess::start(&sc, &model, &guess) {
            Ok(x0) => x0,
            Err(e) => {
                let text = e.to_string();
                assert!(
                    text.contains(&guess.to_string()) && !text.contains("NaN"),
                    "case {case}: {text}"
                );
                refused += 1;
                continue;
            }
        };
        let start = landscape.energy(&x0).expect("an admissible start");
        let r = pellicle::numerics::minimize::relax(
            landscape,
            &pellicle::jobs::transition::solver_norms(&sc, &model).unwrap(),
            x0,
            &sc.solver,
            None::<common::Quiet>,
        )
        .unwrap_or_else(|e| panic!("case {case} ({guess}): an admissible start failed: {e}"));
        relaxed += 1;
        let at = format!("case {case} ({guess}, {})", r.status);
        let report = [
            r.energy,
            r.gradient_norm,
            r.spectrum.lowest,
            r.spectrum.lowest_step,
            r.spectrum.highest_step,
        ];
        assert!(report.iter().all(|v| v.is_finite()), "{at}: {report:?}");
        assert!(r.x.iter().all(|v| v.is_finite()), "{at}");
        assert!(r.energy >= 0.0, "{at}: energy {}", r.energy);
        assert!(
            r.energy <= start,
            "{at}: {} above the start's {start}",
            r.energy
        );
        model.check_admissible(&r.x).unwrap();
        assert_eq!(landscape.energy(&r.x), Some(r.energy), "{at}");
        let terms = model.breakdown(&r.x).expect("an admissible shape's terms");
        assert!(
            terms.iter().all(|t| t.is_finite() && *t >= 0.0),
            "{at}: {terms:?}"
        );
        let sum: f64 = terms.iter().sum();
        assert!(
            (sum - r.energy).abs() <= 1e-12 * r.energy.max(1e-300) * 10.0,
            "{at}: {sum} against {}",
            r.energy
        );
        if r.status.accepted() {
            assert!(
                r.gradient_norm <= r.gradient_tol || r.at_rounding_floor(),
                "{at}: |grad| {}",
                r.gradient_norm
            );
            let (_, _, h) = landscape.hessian(&r.x).unwrap();
            let eig = SymmetricEigen::new(h.to_dense()).eigenvalues;
            let (lowest, largest) = eig.iter().fold((f64::INFINITY, 0.0f64), |(a, b), &l| {
                (a.min(l), b.max(l.abs()))
            });
            // positive beyond rounding, as far as a dense eigensolver tells
            let positive = lowest > 1e-10 * largest;
            let indefinite = lowest < -1e-10 * largest;
            assert!(
                if r.is_minimum() {
                    !indefinite
                } else {
                    !positive
                },
                "{at}: called a minimum {}, lowest dense eigenvalue {lowest:e} of {largest:e}",
                r.is_minimum()
            );
            minima += usize::from(r.is_minimum());
        }
        if let Ok(s) = pellicle::model::samples::sample(&sc, &model, &r.x, 21, 9) {
            let mut surface = Vec::new();
            s.surface_into(&mut surface);
            assert!(s
                .strains
                .iter()
                .flatten()
                .chain(&surface)
                .chain(&s.density)
                .all(|v| v.is_finite()));
        }
        let text =
            pellicle::cli::report::relaxation(&sc, landscape.dim(), &guess.to_string(), &r, &terms);
        assert!(
            !text.contains("NaN") && !text.contains("inf"),
            "{at}: {text}"
        );
    }
    println!("relaxed {relaxed} ({minima} minima), guesses refused {refused}");
    // the seed reaches both sides of the admissible set's boundary
    assert!(relaxed > 0 && refused > 0);
}

/// The stiff penalty limit: with `K = 1e8` the full model's minimum on the family-d
/// pair is within 1e-5 (relative) of the reduced one's. The discrete penalty locks
/// on coarse meshes (at n = 64 the gap is 5e-5), so this uses n = 128.
#[test]
fn full_model_at_k_1e8_matches_the_reduced_model() {
    let mut sc = common::config("reduced-d");
    sc.discretization.n = 128;
    let rows = pellicle::jobs::compare::full_versus_reduced(&sc, &[1e8]).unwrap();
    let r = &rows[0];
    println!(
        "K = 1e8, n = 128: full {:.12}, reduced {:.12}, gap {:.3e}",
        r.full_energy, r.reduced_energy, r.gap
    );
    assert!(r.gap.abs() < 1e-5 * r.reduced_energy, "gap {}", r.gap);
}

/// `pellicle` run in the repository's root with `args`, then `-o out`.
fn job(args: &[&str], out: &std::path::Path) -> std::process::Output {
    common::run_to(args, out)
}

/// The energy, the metric norm `‖g‖_{M⁻¹}` of the gradient, its rounding
/// floor and the eigenvalues (ascending) of the dense Hessian of `model` at
/// `x`. The floor: 100 roundings `ε` of each of the gradient's terms,
/// `100 ε ‖|H||x|‖_{M⁻¹}` (the least gradient a double-precision evaluation
/// can resolve, as the README's Numerics defines it); by
/// Sylvester's law of inertia `H v = λ M v` has as many negative eigenvalues
/// as `H`.
fn critical_point(
    model: &pellicle::model::Model,
    metric: &dyn pellicle::numerics::metric::Metric,
    x: &[f64],
) -> (f64, f64, f64, Vec<f64>) {
    let (e, g, h) = model.landscape().hessian(x).expect("inside the domain");
    let dense = h.to_dense();
    let terms: Vec<f64> = (0..x.len())
        .map(|i| (0..x.len()).map(|j| (dense[(i, j)] * x[j]).abs()).sum())
        .collect();
    let floor = 100.0 * f64::EPSILON * metric.dual_norm(&terms);
    let mut eig: Vec<f64> = nalgebra::SymmetricEigen::new(dense)
        .eigenvalues
        .iter()
        .copied()
        .collect();
    eig.sort_by(f64::total_cmp);
    (e, metric.dual_norm(&g), floor, eig)
}

/// Checks the path file `path` of `neb` from its stored coefficients alone
/// (not its flags): every minimum of its chain has a gradient below the
/// solver's tolerance (or its rounding floor) and a positive definite
/// Hessian; every segment's saddle image a gradient below the band's force
/// tolerance and exactly one negative Hessian eigenvalue; each barrier is the
/// saddle's energy less its minimum's (to the saddle refinement's change).
/// Returns the number of segments.
fn verified_path(path: &std::path::Path, name: &str) -> usize {
    use pellicle::files::{h5, pathfile};
    let f = hdf5::File::open(path).unwrap();
    assert_eq!(h5::read_str(&f, "format").unwrap(), "pellicle-path");
    assert_eq!(
        f.attr("converged").unwrap().read_scalar::<u8>().unwrap(),
        1,
        "{name}"
    );
    let sc = h5::stored_scene(&f, path, "stored").unwrap();
    let model = pellicle::model::Model::new(&sc);
    let metric = pellicle::jobs::transition::metric(&sc, &model).unwrap();
    let images = pathfile::read_band(path, &sc, &model).unwrap();
    let chain = pathfile::read_summary(path)
        .unwrap()
        .chain
        .expect("the chain group");
    let at = |k: f64| &images[k as usize];
    let minima: Vec<f64> = chain
        .minimum_images
        .iter()
        .map(|&k| {
            let (e, g, floor, eig) = critical_point(&model, metric.as_ref(), at(k));
            println!(
                "{name}: minimum at image {k}: E = {e:.10}, |g| {g:.1e} (floor {floor:.1e}), lowest eigenvalue {:.3e}",
                eig[0]
            );
            assert!(
                g <= sc.solver.gradient_tol.max(floor),
                "{name}: minimum {k}: |g| {g:e}"
            );
            assert!(
                eig[0] > 0.0,
                "{name}: minimum {k}: eigenvalues {:?}",
                &eig[..3]
            );
            e
        })
        .collect();
    for (i, &k) in chain.saddle_images.iter().enumerate() {
        let (e, g, floor, eig) = critical_point(&model, metric.as_ref(), at(k));
        let negative = eig.iter().filter(|l| **l < 0.0).count();
        println!("{name}: saddle of segment {i} at image {k}: E = {e:.10}, |g| {g:.1e} (floor {floor:.1e}), eigenvalues {:.3e}, {:.3e}", eig[0], eig[1]);
        assert!(
            g <= sc.neb.settings.force_tol.max(floor),
            "{name}: saddle {i}: |g| {g:e}"
        );
        assert_eq!(
            negative,
            1,
            "{name}: saddle {i}: eigenvalues {:?}",
            &eig[..3]
        );
        let (forward, backward) = (chain.forward_barriers[i], chain.backward_barriers[i]);
        let tol = 1e-6 * forward.abs().max(backward.abs());
        assert!(
            (forward - (e - minima[i])).abs() <= tol,
            "{name}: forward barrier {forward} against {}",
            e - minima[i]
        );
        assert!(
            (backward - (e - minima[i + 1])).abs() <= tol,
            "{name}: backward barrier {backward} against {}",
            e - minima[i + 1]
        );
    }
    chain.saddle_images.len()
}

/// `neb` on the stress scene `name` (two minima) through the command line:
/// exit 0 and a path file whose chain [`verified_path`] verifies.
fn stress_band_converges_to_a_verified_saddle(name: &str) {
    let dir = common::tmpdir(&format!("stress-neb-{name}"));
    let out = dir.join("path.h5");
    let run = job(
        &[
            "neb",
            &format!("configs/stress/{name}.toml"),
            "--no-estimate",
        ],
        &out,
    );
    let stderr = common::assert_axisymmetric_success(&run);
    let segments = verified_path(&out, name);
    println!(
        "{name}: {segments} segment(s) verified; {}",
        stderr.lines().last().unwrap_or("")
    );
}

/// A stress scene whose `[neb]` names one endpoint: `neb` refuses it, the
/// scene naming no second endpoint (exit 1, `neb.to`), and `minima` lists
/// `count` minima (exit 0), each one: a gradient below the tolerance and a
/// positive definite Hessian at its stored coefficients, the lowest at the
/// energy `relax` reaches from the scene's `from`.
fn stress_scene_minima(name: &str, count: usize) {
    let dir = common::tmpdir(&format!("stress-one-{name}"));
    let scene = format!("configs/stress/{name}.toml");
    let run = job(&["neb", &scene], &dir.join("path.h5"));
    let stderr = common::assert_exit(&run, 1);
    assert!(
        stderr.contains("neb.to") && stderr.contains("missing"),
        "{name}: {stderr}"
    );
    assert!(!dir.join("path.h5").exists());
    let out = dir.join("net.h5");
    let stdout = common::success_stdout(&job(&["minima", &scene], &out));
    let f = hdf5::File::open(&out).unwrap();
    let m = f.group("minima").unwrap();
    let energies: Vec<f64> = m.dataset("energy").unwrap().read_raw().unwrap();
    assert_eq!(energies.len(), count, "{name}: {stdout}");
    let sc = common::config(&format!("stress/{name}"));
    let model = pellicle::model::Model::new(&sc);
    let n = sc.discretization.n;
    let coefficients: Vec<Vec<f64>> = sc
        .field_names()
        .iter()
        .map(|field| {
            m.dataset(&format!("coefficients/{field}"))
                .unwrap()
                .read_raw()
                .unwrap()
        })
        .collect();
    let metric = pellicle::jobs::transition::metric(&sc, &model).unwrap();
    let (_, direct) = relax(&sc, sc.neb.from.clone().unwrap().parse().unwrap());
    for (k, energy) in energies.iter().enumerate() {
        let row: Vec<Vec<f64>> = coefficients
            .iter()
            .map(|c| c[k * n..(k + 1) * n].to_vec())
            .collect();
        let x = model.dofs().free_of(&row);
        let (e, g, floor, eig) = critical_point(&model, metric.as_ref(), &x);
        println!("{name}: minimum {k}: E = {e:.10} (relax: {:.10}), |g| {g:.1e} (floor {floor:.1e}), lowest eigenvalue {:.3e}", direct.energy, eig[0]);
        assert!((e - energy).abs() <= 1e-12 * e);
        assert!(g <= sc.solver.gradient_tol.max(floor), "{name}: |g| {g:e}");
        assert!(eig[0] > 0.0, "{name}: {:?}", &eig[..3]);
    }
    assert!(
        (energies[0] - direct.energy).abs() <= 1e-9 * energies[0],
        "{name}: {} against relax's {}",
        energies[0],
        direct.energy
    );
}

/// `converge --knobs n` on the stress scene `name`: exit 0, and the study
/// ends with its measured order from its three finest levels above the
/// rounding floor, at least the theory's `2(p − 1)` less 0.5 (a finer mesh
/// gains at least at the rate of cubic splines on a smooth minimum); its
/// files written without a non-finite number.
fn stress_converge_ends_with_its_order(name: &str) {
    let dir = common::tmpdir(&format!("stress-converge-{name}"));
    let stem = dir.join("study");
    let stdout = common::success_stdout(&job(
        &[
            "converge",
            &format!("configs/stress/{name}.toml"),
            "--knobs",
            "n",
        ],
        &stem,
    ));
    let line = stdout
        .lines()
        .find(|l| l.starts_with("knob `n`: observed order "))
        .unwrap_or_else(|| panic!("{name}: no observed order: {stdout}"));
    let order: f64 = line["knob `n`: observed order ".len()..]
        .split_whitespace()
        .next()
        .unwrap()
        .parse()
        .unwrap();
    let p = common::config(&format!("stress/{name}")).discretization.p as f64;
    println!("{name}: {line}");
    assert!(
        line.contains("from its three finest levels above the rounding floor"),
        "{line}"
    );
    assert!(
        order >= 2.0 * (p - 1.0) - 0.5,
        "{name}: observed order {order}"
    );
    let f = hdf5::File::open(stem.with_extension("h5")).unwrap();
    let mut bad = vec![];
    assert!(non_finite_datasets(&f, "", &mut bad) > 0);
    assert!(bad.is_empty(), "{name}: non-finite values in {bad:?}");
}

#[test]
fn stress_compress_half_band_converges_to_a_verified_saddle() {
    stress_band_converges_to_a_verified_saddle("compress-half");
}

#[test]
fn stress_stiff_b1_1e4_band_converges_to_a_verified_saddle() {
    stress_band_converges_to_a_verified_saddle("stiff-b1-1e4");
}

#[test]
fn stress_stiff_t1e4_band_converges_to_a_verified_saddle() {
    stress_band_converges_to_a_verified_saddle("stiff-t1e4");
}

/// `stiff-k1e8` as shipped (n = 16, 98 % off from locking): `neb` adapts its
/// knots by itself (the start's estimate far above `discretization.tolerance`)
/// and its verified barrier lands within 1 % of 13.16121, the converged value
/// the stress scenes' page derives from the family-c and family-b minima.
#[test]
fn stress_stiff_k1e8_band_converges_to_a_verified_saddle() {
    stress_band_converges_to_a_verified_saddle("stiff-k1e8");
    let dir = common::tmpdir("stress-neb-stiff-k1e8-barrier");
    let out = dir.join("path.h5");
    let run = job(&["neb", "configs/stress/stiff-k1e8.toml"], &out);
    let stdout = String::from_utf8_lossy(&run.stdout).to_string();
    common::assert_axisymmetric_success(&run);
    assert!(
        stdout.contains("the knots are adapted to the endpoints and the barrier"),
        "{stdout}"
    );
    let f = hdf5::File::open(&out).unwrap();
    let barrier = f
        .attr("forward_barrier")
        .unwrap()
        .read_scalar::<f64>()
        .unwrap();
    assert!((barrier / 13.16121 - 1.0).abs() < 0.01, "{barrier}");
    let estimate = f
        .attr("barrier_error_estimate")
        .unwrap()
        .read_scalar::<f64>()
        .unwrap();
    assert!(estimate <= 1e-3, "{estimate}");
}

#[test]
fn stress_narrow_base_has_three_minima() {
    // the flip of its compressed minimum relaxes to a twisted pair above it
    stress_scene_minima("narrow-base", 3);
}

#[test]
fn stress_near_limit_has_one_minimum() {
    stress_scene_minima("near-limit", 1);
}

#[test]
fn stress_shear_3_4_has_one_minimum() {
    stress_scene_minima("shear-3.4", 1);
}

#[test]
fn stress_compress_half_converge_ends_with_its_order() {
    stress_converge_ends_with_its_order("compress-half");
}

#[test]
fn stress_narrow_base_converge_ends_with_its_order() {
    stress_converge_ends_with_its_order("narrow-base");
}

#[test]
fn stress_shear_3_4_converge_ends_with_its_order() {
    stress_converge_ends_with_its_order("shear-3.4");
}

#[test]
fn stress_stiff_b1_1e4_converge_ends_with_its_order() {
    stress_converge_ends_with_its_order("stiff-b1-1e4");
}

#[test]
fn stress_stiff_t1e4_converge_ends_with_its_order() {
    stress_converge_ends_with_its_order("stiff-t1e4");
}

#[test]
#[ignore = "the n study's observed order is 3.16 (the stretching penalty locks at K = 1e8 on cubics: issue 11's locking, issue 36)"]
fn stress_stiff_k1e8_converge_ends_with_its_order() {
    stress_converge_ends_with_its_order("stiff-k1e8");
}

/// The near-limit cone's `n` study cannot start: its coarsest levels (8
/// spans) have no embeddable guess (the interpolant of the cone crosses the
/// limit below n ≈ 40, Stress scenes), which `converge` refuses with the
/// guess, the worst value and its `v` (exit 1, no study written).
#[test]
fn stress_near_limit_converge_refuses_its_unembeddable_coarse_levels() {
    let dir = common::tmpdir("stress-converge-near-limit");
    let stem = dir.join("study");
    let run = job(
        &["converge", "configs/stress/near-limit.toml", "--knobs", "n"],
        &stem,
    );
    let stderr = common::assert_exit(&run, 1);
    assert!(
        stderr.contains("guess `compressed`")
            && stderr.contains("no embedding")
            && stderr.contains("at v ="),
        "{stderr}"
    );
    assert!(!stem.with_extension("h5").exists() && !stem.with_extension("csv").exists());
}

/// Walks every group below `g`, pushing the paths of `f64` datasets that hold a
/// non-finite value into `bad`; returns how many datasets it checked.
fn non_finite_datasets(g: &hdf5::Group, prefix: &str, bad: &mut Vec<String>) -> usize {
    let mut checked = 0;
    for name in g.member_names().unwrap() {
        let path = format!("{prefix}/{name}");
        if let Ok(sub) = g.group(&name) {
            checked += non_finite_datasets(&sub, &path, bad);
        } else if let Ok(ds) = g.dataset(&name) {
            if ds.dtype().map(|t| t.is::<f64>()).unwrap_or(false) {
                checked += 1;
                if ds.read_raw::<f64>().unwrap().iter().any(|v| !v.is_finite()) {
                    bad.push(path);
                }
            }
        }
    }
    checked
}

/// Continuation in the stretching modulus: the default scene's band carried over
/// K = 1e2 → 1e4 → 1e5 → 1e6 (each band started from the softer one, its ends
/// relaxed again) converges at every step to a refined first-order saddle within
/// 500 iterations. At K = 1e4, and at K = 1e6 (where the straight band of all
/// images stalled before bands grew, `neb::grow`), the carried-over band reaches
/// the same saddle as a band from scratch.
#[test]
fn a_band_carried_over_from_softer_stretching_converges_at_k_1e6() {
    use pellicle::jobs::transition;
    let mut band: Option<Vec<Vec<f64>>> = None;
    let mut barriers = vec![];
    for k in [1e2, 1e4, 1e5, 1e6] {
        let mut sc = default_scene(16);
        sc.moduli.k_rod = k;
        sc.moduli.k_con = k;
        let model = pellicle::model::Model::new(&sc);
        let t = match band.take() {
            None => common::band(&sc, "twist:2", "twist:-2"),
            Some(b) => {
                let end = |x: &Vec<f64>, what: &str| {
                    transition::endpoint_at(
                        &sc,
                        &model,
                        x.clone(),
                        what.into(),
                        None::<common::Quiet>,
                    )
                    .unwrap()
                };
                let (a, z) = (end(&b[0], "first"), end(&b[b.len() - 1], "last"));
                transition::run(
                    &sc,
                    &model,
                    &a,
                    &z,
                    Some(b),
                    &mut pellicle::numerics::Silent,
                )
                .unwrap()
            }
        };
        println!(
            "K = {k:e}: {} after {} iterations, barrier {:.10}",
            t.band.reason, t.band.iterations, t.profile.forward_barrier
        );
        assert!(
            t.band.converged && t.band.iterations <= 500,
            "K = {k:e}: {}",
            t.band.reason
        );
        assert!(t.saddle.is_first_order(), "K = {k:e}");
        assert!(t.refinement.as_ref().unwrap().stop.succeeded());
        barriers.push(t.profile.forward_barrier);
        band = Some(t.band.images);
    }
    let mut k4 = default_scene(16);
    k4.moduli.k_rod = 1e4;
    k4.moduli.k_con = 1e4;
    let scratch = common::band(&k4, "twist:2", "twist:-2")
        .profile
        .forward_barrier;
    assert!(
        (barriers[1] - scratch).abs() < 1e-8 * scratch,
        "{barriers:?} against {scratch} from scratch"
    );
    // the barrier rises with the stretching modulus
    assert!(barriers.windows(2).all(|w| w[1] > w[0]), "{barriers:?}");
    // and the band grown from the straight one at K = 1e6 finds the same saddle
    let mut k6 = default_scene(16);
    k6.moduli.k_rod = 1e6;
    k6.moduli.k_con = 1e6;
    let grown = common::band(&k6, "twist:2", "twist:-2");
    println!(
        "K = 1e6 from the straight band: {} after {} iterations, barrier {:.10}",
        grown.band.reason, grown.band.iterations, grown.profile.forward_barrier
    );
    assert!(grown.band.converged && grown.band.iterations <= 500);
    assert!(grown.saddle.is_first_order());
    assert!(
        (grown.profile.forward_barrier - barriers[3]).abs() < 1e-8 * barriers[3],
        "{} against {} carried over",
        grown.profile.forward_barrier,
        barriers[3]
    );
}
