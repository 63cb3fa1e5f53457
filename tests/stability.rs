//! The check of axisymmetric states against non-axisymmetric modes
//! (`jobs::stability`, issue 37): its verdicts where the answer is known,
//! its refusals of input it cannot take, and the evidence for the default
//! highest mode `stability.modes` (the lowest eigenvalue of each mode at the
//! shipped scenes' relaxed minima).

mod common;

use pellicle::error::Error;
use pellicle::jobs::guess::Guess;
use pellicle::jobs::relax;
use pellicle::jobs::stability::{self, Verdict, LOWEST};
use pellicle::model::modes::ModeBlocks;
use pellicle::model::Model;
use pellicle::scene::{resources, Scene, DEFAULT_MODES};

/// Relaxes `scene` from `guess` as `pellicle relax` does: the model and the
/// state, if it is a minimum among axisymmetric shapes.
fn relaxed_minimum(scene: &Scene, guess: &str) -> Option<(Model, Vec<f64>)> {
    let guess: Guess = guess.parse().unwrap();
    let shape = relax::run(
        scene.clone(),
        &guess,
        None,
        false,
        || None::<common::Quiet>,
        &mut |_| {},
    )
    .ok()?;
    shape
        .relaxation
        .is_minimum()
        .then_some((shape.model, shape.relaxation.x))
}

/// The family-c compressed cylinder (every field held at both ends), whose
/// closed-form spectrum `tests/modes.rs` checks: unstable in modes 0, 1 and 2
/// (the lowest, mode 1: −147.0 at n = 64), stable from mode 3 on.
fn compressed_cylinder() -> (Scene, Model, Vec<f64>) {
    let scene = common::scene(
        "[geometry]\nR0 = 1.0\nL0 = 4.0\n[moduli]\nrho = 1.0\nK_rod = 100.0\nK_con = 100.0\nB1 = 1.0\nB2 = 2.0\nT = 1.0\nB_con = 1.0\n\
         [boundary]\npreset = \"c\"\ndelta = 0.5\n[discretization]\nn = 64\np = 3\n[stability]\nmodes = 6\n",
    );
    let model = Model::new(&scene);
    let x = common::start(&scene, &model, &Guess::Compressed);
    (scene, model, x)
}

/// On the compressed cylinder the check finds modes 1 and 2 unstable (two
/// pairs and one pair: 6 directions), the lowest in mode 1 at the closed
/// form's −147.014 (to 1e-4), with M-orthonormal eigenvectors of the right
/// eigenvalue given as full `a`, `b` arrays (zero at the fixed end
/// coefficients); the parallel check equals the mode-by-mode one; the
/// verdicts' texts say so.
#[test]
fn the_compressed_cylinder_is_unstable_in_modes_one_and_two() {
    let (scene, model, x) = compressed_cylinder();
    let check = stability::check(&scene, &model, &x).unwrap();
    assert_eq!(check.max_mode, 6);
    let counts: Vec<usize> = check.modes.iter().map(|c| c.negative).collect();
    let closed = [-147.01427937082457, -130.86371287104836, -50.68630444019873];
    assert_eq!(counts, [6, 2, 0, 0, 0, 0], "{check:#?}");
    let Verdict::Unstable {
        m,
        lambda,
        directions,
    } = check.verdict()
    else {
        panic!("{:?}", check.verdict())
    };
    assert_eq!((m, directions), (1, 8));
    assert!(
        (lambda - closed[0]).abs() < 1e-4 * closed[0].abs(),
        "{lambda}"
    );
    let blocks = ModeBlocks::new(&model, &x).unwrap();
    for c in &check.modes {
        assert_eq!(c, &stability::check_mode(&blocks, c.m).unwrap());
        assert!(c.lowest.len() >= LOWEST.max(c.negative));
        assert_eq!(c.unstable.len(), c.negative);
        let block = blocks.block(c.m);
        for v in &c.unstable {
            for f in 0..3 {
                for end in [0, model.dofs().n() - 1] {
                    assert_eq!(v.shape.a[f][end], 0.0);
                    assert_eq!(v.shape.b[f][end], 0.0);
                }
            }
            let free = block.free_of(&v.shape);
            let (h, mv) = (block.hessian.mul_vec(&free), block.metric.mul_vec(&free));
            let norm: f64 = free.iter().zip(&mv).map(|(a, b)| a * b).sum();
            assert!((norm - 1.0).abs() < 1e-10);
            let residual = h
                .iter()
                .zip(&mv)
                .map(|(a, b)| (a - v.lambda * b).powi(2))
                .sum::<f64>()
                .sqrt();
            assert!(residual < 1e-7 * v.lambda.abs(), "{residual:e}");
        }
    }
    assert!(check.verdict().as_minimum().contains("unstable in mode 1"));
    assert!(check
        .verdict()
        .as_saddle()
        .starts_with("8 non-axisymmetric unstable directions"));
}

/// The default scene's right-handed twisted minimum (from `twist:2`) is a
/// minimum among all shapes up to the default highest mode.
#[test]
fn the_default_twisted_minimum_is_a_minimum_in_three_dimensions() {
    let scene = common::config("default");
    assert_eq!(scene.stability.modes, DEFAULT_MODES);
    let (model, x) = relaxed_minimum(&scene, "twist:2").expect("the twisted minimum");
    let check = stability::check(&scene, &model, &x).unwrap();
    assert_eq!(check.modes.len(), DEFAULT_MODES);
    assert_eq!(
        check.verdict(),
        Verdict::Stable {
            modes: DEFAULT_MODES
        }
    );
    assert_eq!(
        check.verdict().as_minimum(),
        format!("a minimum among all shapes up to mode {DEFAULT_MODES}")
    );
    for c in &check.modes {
        assert!(c.lowest[0] > 0.0 && c.unstable.is_empty(), "{c:?}");
    }
}

/// The mirror twins of the default scene (`twist:2`, `twist:-2`) are
/// recognised as such (`stability::is_mirror_image`, which lets a band's end
/// reuse its start's check), and rightly: the end's own check has the
/// start's counts and lowest eigenvalues to 1e-9 relative. A state that is
/// not the start's mirror image (the compressed one, the start itself) is
/// not taken for it.
#[test]
fn mirror_twins_have_the_same_check() {
    let scene = common::config("default");
    let (model, a) = relaxed_minimum(&scene, "twist:2").unwrap();
    let (_, b) = relaxed_minimum(&scene, "twist:-2").unwrap();
    assert!(stability::is_mirror_image(&model, &a, &b));
    assert!(stability::is_mirror_image(&model, &b, &a));
    let (ca, cb) = (
        stability::check(&scene, &model, &a).unwrap(),
        stability::check(&scene, &model, &b).unwrap(),
    );
    for (p, q) in ca.modes.iter().zip(&cb.modes) {
        assert_eq!(p.negative, q.negative);
        for (x, y) in p.lowest.iter().zip(&q.lowest) {
            assert!((x - y).abs() <= 1e-9 * x.abs(), "mode {}: {x} vs {y}", p.m);
        }
    }
    let compressed = common::start(&scene, &model, &Guess::Compressed);
    assert!(!stability::is_mirror_image(&model, &a, &compressed));
    assert!(!stability::is_mirror_image(&model, &a, &a));
}

/// The ends' checks that `neb` makes beside the band (`check_ends`) are
/// what `check_path` reports for a path whose ends are those states, and are
/// not taken for other ends: planted checks (marked by an impossible
/// `max_mode`) come back for the band's own end states only; for a start
/// moved by 1e-3 both ends are checked again. The checks themselves are the
/// states' own (`check`).
#[test]
fn a_paths_end_checks_made_beside_the_band_serve_those_ends_only() {
    use pellicle::jobs::transition;
    let scene = common::config("default");
    let model = Model::new(&scene);
    let guess = |g: &Option<String>| g.as_ref().unwrap().parse::<Guess>().unwrap();
    let (a, b, _) = transition::endpoints(
        &scene,
        &model,
        transition::EndpointSource::Guesses(guess(&scene.neb.from), guess(&scene.neb.to)),
        |_| None::<common::Quiet>,
    )
    .unwrap();
    let silent = || -> Box<dyn pellicle::numerics::neb::BandObserver> {
        Box::new(pellicle::numerics::Silent)
    };
    let chain = pellicle::jobs::path::run(
        &scene,
        &model,
        &a,
        &b,
        None,
        &mut |_| silent(),
        &mut |_| {},
        &mut || silent(),
    )
    .unwrap();
    let (xa, xb) = (&a.relaxation.x, &b.relaxation.x);
    let ends = stability::check_ends(&scene, &model, xa, xb)
        .unwrap()
        .unwrap();
    assert_eq!(ends.start.1, stability::check(&scene, &model, xa).unwrap());
    let own_end = stability::check(&scene, &model, xb).unwrap();
    for (p, q) in ends.end.1.modes.iter().zip(&own_end.modes) {
        assert_eq!(p.negative, q.negative);
        for (x, y) in p.lowest.iter().zip(&q.lowest) {
            assert!((x - y).abs() <= 1e-9 * x.abs(), "mode {}: {x} vs {y}", p.m);
        }
    }
    let planted = |mut e: stability::EndChecks| {
        e.start.1.max_mode = 1001;
        e.end.1.max_mode = 1002;
        e
    };
    let max_modes = |ends: Option<stability::EndChecks>| -> Vec<(&str, usize)> {
        stability::check_path(&scene, &model, &chain, ends)
            .unwrap()
            .unwrap()
            .iter()
            .map(|(name, st, _)| (*name, st.max_mode))
            .collect()
    };
    let m = scene.stability.modes;
    assert_eq!(
        max_modes(Some(planted(ends.clone()))),
        [("start", 1001), ("end", 1002), ("saddle", m)]
    );
    let mut elsewhere = planted(ends);
    elsewhere.start.0[0] += 1e-3;
    assert_eq!(
        max_modes(Some(elsewhere)),
        [("start", m), ("end", m), ("saddle", m)]
    );
}

/// Input the check cannot take is refused by name: a mode range on the
/// reduced model and on projected stretching (the scene key, and the
/// check's own refusal of their models naming `model` and
/// `discretization.stretching`), a negative `stability.modes`, an absurd one
/// (by the resource estimate, naming the key), and a state of another scene.
#[test]
fn bad_input_is_refused_by_name() {
    let scene_error = |text: String| -> String {
        Scene::from_toml(&text, "bad", "bad.toml")
            .unwrap_err()
            .to_string()
    };
    let default =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/default.toml"))
            .unwrap();
    let reduced = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/configs/reduced-b.toml"
    ))
    .unwrap();
    // negative
    let e = scene_error(format!("{default}\n[stability]\nmodes = -3\n"));
    assert!(e.contains("`stability.modes`") && e.contains("≥ 0"), "{e}");
    // not an integer
    let e = scene_error(format!("{default}\n[stability]\nmodes = 2.5\n"));
    assert!(e.contains("stability.modes"), "{e}");
    // unknown key
    let e = scene_error(format!("{default}\n[stability]\nmode = 2\n"));
    assert!(e.contains("stability"), "{e}");
    // the reduced model: refused when asked for, off by default
    let e = scene_error(format!("{reduced}\n[stability]\nmodes = 4\n"));
    assert!(
        e.contains("`stability.modes`") && e.contains("reduced model"),
        "{e}"
    );
    let r = Scene::from_toml(&reduced, "reduced", "r").unwrap();
    assert_eq!(r.stability.modes, 0);
    let model = Model::new(&r);
    let x = common::start(&r, &model, &Guess::Compressed);
    let e = stability::check_modes(&r, &model, &x, 2).unwrap_err();
    assert!(
        matches!(&e, Error::Scene { key, .. } if key == "model")
            && e.to_string().contains("γ(u, v)"),
        "{e}"
    );
    // projected stretching
    let projected = default.replace("q = 4", "q = 4\nstretching = \"projected\"");
    let e = scene_error(format!("{projected}\n[stability]\nmodes = 4\n"));
    assert!(
        e.contains("`stability.modes`") && e.contains("projected"),
        "{e}"
    );
    let p = Scene::from_toml(&projected, "projected", "p").unwrap();
    assert_eq!(p.stability.modes, 0);
    let model = Model::new(&p);
    let x = common::start(&p, &model, &Guess::Twist(2.0));
    let e = stability::check_modes(&p, &model, &x, 2).unwrap_err();
    assert!(
        matches!(&e, Error::Scene { key, .. } if key == "discretization.stretching"),
        "{e}"
    );
    // absurd: the resource estimate names the key
    let absurd = Scene::from_toml(
        &format!("{default}\n[stability]\nmodes = 1000000000\n"),
        "absurd",
        "a",
    )
    .unwrap();
    let e = resources::check(&absurd, resources::Job::Shape)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`stability.modes`") && e.contains("hours"),
        "{e}"
    );
    // a state of another scene
    let scene = common::config("default");
    let model = Model::new(&scene);
    let other = common::default_scene(24);
    let other_model = Model::new(&other);
    let x = common::start(&other, &other_model, &Guess::Twist(2.0));
    let e = stability::check(&scene, &model, &x)
        .unwrap_err()
        .to_string();
    assert!(e.contains("another scene"), "{e}");
}

/// Every scene shipped of the full model (`configs/*.toml`, `configs/thesis`,
/// `configs/stress`), with the guesses its minima are relaxed from: the
/// scene's `neb.from`, `compressed`, `twist:1` and `twist:2`.
fn shipped_full_scenes() -> Vec<(Scene, Vec<String>)> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs");
    let mut out = vec![];
    for dir in [root.clone(), root.join("thesis"), root.join("stress")] {
        let mut paths: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "toml"))
            .collect();
        paths.sort();
        for p in paths {
            let scene = Scene::load(&p).unwrap();
            // the reduced model's scenes have no mode blocks
            if scene.model != pellicle::scene::ModelKind::Full {
                continue;
            }
            let mut guesses: Vec<String> = scene.neb.from.iter().cloned().collect();
            for g in ["compressed", "twist:1", "twist:2"] {
                if !guesses.iter().any(|h| h == g) {
                    guesses.push(g.into());
                }
            }
            out.push((scene, guesses));
        }
    }
    out
}

/// The modes beyond 16 checked at every minimum of
/// [`the_default_modes_decide_the_verdict_at_every_shipped_minimum`].
const FAR: [usize; 4] = [24, 32, 48, 64];

/// The lowest eigenvalue of each mode `m = 1 ..= 16` (and at [`FAR`]) at the
/// relaxed minima of every shipped scene of the full model (from the
/// scene's `neb.from`, `compressed`, `twist:1`, `twist:2`): the evidence for
/// [`DEFAULT_MODES`]. The check up to the default mode gives the same verdict
/// as the check of every mode up to 16 and at [`FAR`] at each minimum: where
/// the modes up to the default are stable, no higher one is, and from mode 2
/// on the lowest eigenvalue never falls as `m` grows (it rises, the bending
/// terms stiffening short wavelengths around the circumference, towards a
/// plateau: where the rods slide past each other, `δz = a(v) cos(mu/R0)`
/// costs their stretch alone, at the compressed cylinder exactly
/// `ρ 2πR0 K_rod (π/L0)²` for every `m`); where a mode is unstable, one up to
/// mode 3 is. The table is printed (`--nocapture`).
#[test]
fn the_default_modes_decide_the_verdict_at_every_shipped_minimum() {
    let mut minima = 0;
    let mut decided_by = 0;
    for (scene, guesses) in shipped_full_scenes() {
        let mut seen: Vec<f64> = vec![];
        for g in &guesses {
            let Some((model, x)) = relaxed_minimum(&scene, g) else {
                continue;
            };
            let energy = model.landscape().energy(&x).unwrap();
            if seen
                .iter()
                .any(|e| (e - energy).abs() <= 1e-8 * (1.0 + energy.abs()))
            {
                continue;
            }
            seen.push(energy);
            minima += 1;
            let check = stability::check_modes(&scene, &model, &x, 16).unwrap();
            let blocks = ModeBlocks::new(&model, &x).unwrap();
            let far: Vec<f64> = FAR
                .iter()
                .map(|&m| stability::check_mode(&blocks, m).unwrap().lowest[0])
                .collect();
            let lowest: Vec<f64> = check.modes.iter().map(|c| c.lowest[0]).collect();
            let unstable: Vec<usize> = check
                .modes
                .iter()
                .filter(|c| c.negative > 0)
                .map(|c| c.m)
                .collect();
            println!(
                "{:24} {g:11} E = {energy:9.5}: {} | m = {FAR:?}: {} | unstable {unstable:?}",
                scene.name,
                lowest
                    .iter()
                    .map(|l| format!("{l:.4e}"))
                    .collect::<Vec<_>>()
                    .join(" "),
                far.iter()
                    .map(|l| format!("{l:.4e}"))
                    .collect::<Vec<_>>()
                    .join(" ")
            );
            let default_check = stability::check(&scene, &model, &x).unwrap();
            let stable_far = unstable.is_empty() && far.iter().all(|l| *l > 0.0);
            assert_eq!(
                default_check.verdict().is_stable(),
                stable_far,
                "{} from {g}: {lowest:?} {far:?}",
                scene.name
            );
            if let Some(first) = unstable.first() {
                assert!(*first <= 3, "{} from {g}: {unstable:?}", scene.name);
                decided_by = decided_by.max(*first);
                continue;
            }
            let mut tail = lowest[1..].to_vec();
            tail.extend(&far);
            for w in tail.windows(2) {
                assert!(
                    w[1] >= w[0] - 1e-9 * w[0].abs(),
                    "{} from {g}: the lowest eigenvalue falls from {} to {}",
                    scene.name,
                    w[0],
                    w[1]
                );
            }
        }
    }
    println!("{minima} minima; the unstable ones are unstable in a mode up to {decided_by}");
    assert!(minima >= 30, "{minima} minima");
    assert!(decided_by < DEFAULT_MODES);
}
