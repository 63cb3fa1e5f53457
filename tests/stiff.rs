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

/// The cone within 1e-3 of the embeddability limit: the admissible shapes are a
/// sliver around the exact cone (`R0 γγ' < 1` with mean 0.999), and the minimum
/// stays inside it.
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
    let (lo, hi) = common::shear_product_range(&sc, &model, &r.x, 2000);
    println!("R0 γγ' in [{lo:.6}, {hi:.6}]");
    // README: [0.9944, 0.99994]
    assert!(hi < 0.99995 && lo > 0.9943, "[{lo}, {hi}]");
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
        match run.status.code() {
            Some(0) => {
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

/// Random (seeded) moduli, boundary values and guesses across the stress ranges:
/// no NaN ever reaches a result, a breakdown, a sample or a report.
#[test]
fn random_scenes_never_produce_a_nan() {
    let mut rng = common::Rng(2026);
    let mut outcomes = (0, 0);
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
            1 => Guess::Bulge(0.5 * rng.next()),
            2 => Guess::Compressed,
            _ => Guess::Cylinder,
        };
        sc.solver.max_iter = 150;
        let model = pellicle::model::Model::new(&sc);
        let Ok(x0) = pellicle::jobs::guess::start(&sc, &model, &guess) else {
            outcomes.1 += 1;
            continue;
        };
        match pellicle::numerics::minimize::relax(
            model.landscape(),
            &pellicle::jobs::transition::solver_norms(&sc, &model).unwrap(),
            x0,
            &sc.solver,
            None::<common::Quiet>,
        ) {
            Ok(r) => {
                outcomes.0 += 1;
                let report = [
                    r.energy,
                    r.gradient_norm,
                    r.spectrum.lowest,
                    r.spectrum.lowest_step,
                    r.spectrum.highest_step,
                ];
                assert!(
                    report.iter().all(|v| v.is_finite()),
                    "case {case}: {report:?}"
                );
                assert!(r.x.iter().all(|v| v.is_finite()));
                if let Some(b) = model.breakdown(&r.x) {
                    assert!(b.iter().all(|v| v.is_finite()));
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
                let text = pellicle::cli::report::relaxation(
                    &sc,
                    model.landscape().dim(),
                    &guess.to_string(),
                    &r,
                    &model.breakdown(&r.x).unwrap_or([0.0; 6]),
                );
                assert!(
                    !text.contains("NaN") && !text.contains("inf"),
                    "case {case}: {text}"
                );
            }
            Err(e) => {
                outcomes.1 += 1;
                assert!(!e.to_string().contains("NaN"), "case {case}: {e}");
            }
        }
    }
    println!(
        "relaxed {}, refused or failed cleanly {}",
        outcomes.0, outcomes.1
    );
    assert!(outcomes.0 > 0);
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

/// `converge` (the `q` knob) and `neb` also run on every stress scene: each
/// finishes with status 0, or a non-zero status and a message; no file holds a NaN.
#[test]
fn converge_and_neb_on_every_stress_scene_finish_cleanly() {
    let dir = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/stress"));
    let tmp = std::env::temp_dir().join(format!("pellicle-stress-jobs-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_stem().unwrap().to_string_lossy().to_string();
        for args in [vec!["converge", "--knobs", "q", "-o"], vec!["neb", "-o"]] {
            let out = tmp.join(format!("{name}-{}", args[0]));
            let run = common::bin()
                .arg(args[0])
                .arg(&path)
                .args(&args[1..])
                .arg(&out)
                .output()
                .unwrap();
            let stderr = String::from_utf8_lossy(&run.stderr);
            println!(
                "{name} {}: exit {:?} {}",
                args[0],
                run.status.code(),
                stderr.lines().last().unwrap_or("")
            );
            let code = run.status.code().expect("not killed");
            assert!(
                code == 0 || !stderr.trim().is_empty(),
                "{name} {}: exit {code} without a message",
                args[0]
            );
            if args[0] == "neb" && code == 2 {
                // an unconverged band says how it stopped: still falling or stalled
                assert!(
                    stderr.contains("still falling") || stderr.contains("stalled"),
                    "{name}: {stderr}"
                );
            }
            let h5 = if args[0] == "neb" {
                out.clone()
            } else {
                out.with_extension("h5")
            };
            if h5.exists() {
                let f = hdf5::File::open(&h5).unwrap();
                let mut bad = vec![];
                let checked = non_finite_datasets(&f, "", &mut bad);
                assert!(checked > 0, "{name}: no dataset was checked");
                assert!(bad.is_empty(), "{name}: non-finite values in {bad:?}");
            }
        }
    }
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
