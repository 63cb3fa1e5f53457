//! `pellicle continue` on a scene with `discretization.n_u` (issue 40, items
//! 2 and 4): the one-sided actuation `κ2* = a cos(u/R0)` of
//! `configs/surface/bent.toml` (on a small mesh, n = n_u = 8) followed in
//! `a` (`spontaneous.around.0.cos`) from the bent twisted minimum. Whether
//! the strong actuation snaps the cell or bends it smoothly: the branch
//! bends smoothly and stably up to a fold where the minimum disappears, and
//! the cell snaps past it to a strongly bent minimum. The fold is checked
//! without the continuation (the endpoint finder on either side of it) and
//! by the 2-D Hessian's inertia at the located point; the file's energies
//! are the library's on its stored 2-D coefficients.

mod common;

use pellicle::model::surface::SurfaceModel;
use pellicle::numerics::landscape::Landscape;
use pellicle::numerics::metric::Metric;
use pellicle::scene::Scene;

const KEY: &str = "spontaneous.around.0.cos";

fn f64s(f: &hdf5::Group, name: &str) -> Vec<f64> {
    f.dataset(name).unwrap().read_raw().unwrap()
}

/// Row `i` of the 2-D coefficient arrays under `group` as free coefficients.
fn state(f: &hdf5::File, group: &str, surface: &SurfaceModel, i: usize) -> Vec<f64> {
    let per = surface.n_u() * surface.n_v();
    let c: [Vec<f64>; 3] = ["r", "psi", "z"]
        .map(|name| f64s(f, &format!("{group}/{name}"))[i * per..(i + 1) * per].to_vec());
    surface.free_of(&c)
}

/// The scene and its model at `a`.
fn at(scene: &Scene, a: f64) -> (Scene, SurfaceModel) {
    let s = scene.with_value(KEY, a).unwrap();
    let m = SurfaceModel::new(&s).unwrap();
    (s, m)
}

/// From `a` = 0.05 to 0.4: the branch turns back at one fold (exit 2, as
/// for any branch that turns back) with `a` between 0.2 and 0.3 (measured
/// 0.2464; 0.2347 at n = n_u = 16), every point before it stable; the
/// file's energy at every point is the library's on the stored 2-D
/// coefficients at that `a` (1e-12). At the located fold the 2-D Hessian
/// has one eigenvalue within 1e-3 of zero (inertia at ±1e-3) and none
/// below. The endpoint finder from the fold's state finds a minimum 0.002
/// before it within 0.05 (metric) of the fold's state, and 0.002 past it
/// snaps to a minimum more than 0.3 below in energy: the fold is where the
/// continuation put it, to 2e-3. The snapped minimum the file stores has no
/// negative eigenvalue, its gradient at 1e-6, and its wall within 0.6 R0 of
/// the axis (the twisted cell's stays beyond 0.8 R0); turned half a knot
/// spacing about the axis its energy changes by more than 1e-3 (the mesh
/// does not resolve it: warned of, stored, and as the library computes it),
/// every point's of the branch up to the fold by less.
#[test]
fn one_sided_actuation_bends_the_cell_then_snaps_at_a_located_fold() {
    let dir = common::tmpdir("cli-surface-continue");
    let scene_file = common::small_bent(&dir, "");
    let out = dir.join("branch.h5");
    let run = common::run_to(
        &[
            "continue",
            scene_file.to_str().unwrap(),
            "--param",
            KEY,
            "--from",
            "0.05",
            "--to",
            "0.4",
            "--guess",
            "twist:2",
        ],
        &out,
    );
    let stderr = common::assert_exit(&run, 2);
    assert!(stderr.contains("turned back"), "{stderr}");
    let scene = Scene::load(&scene_file).unwrap();
    let f = hdf5::File::open(&out).unwrap();
    let b = f.group("branches").unwrap();
    let (lambda, energy, unstable) = (
        f64s(&b, "parameter"),
        f64s(&b, "energy"),
        f64s(&b, "unstable"),
    );
    let folds = f64s(&b, "bifurcations/point_index");
    assert_eq!(folds.len(), 1, "one fold");
    let k = folds[0] as usize;
    let fold = lambda[k];
    println!("fold at a = {fold:.10}, E = {:.10}", energy[k]);
    assert!(fold > 0.2 && fold < 0.3, "{fold}");
    assert!(unstable[..k].iter().all(|&u| u == 0.0), "{unstable:?}");
    for i in 0..lambda.len() {
        let (_, surface) = at(&scene, lambda[i]);
        let x = state(&f, "around/coefficients", &surface, i);
        let (e, _) = surface.gradient(&x).unwrap();
        assert!(
            (e - energy[i]).abs() <= 1e-12 * e.abs(),
            "point {i}: {e} vs {}",
            energy[i]
        );
    }
    // the 2-D Hessian at the fold: one eigenvalue at zero, none below
    let (fold_scene, surface) = at(&scene, fold);
    let x = state(&f, "around/coefficients", &surface, k);
    let (_, _, h) = surface.hessian(&x).unwrap();
    let m = surface.l2_metric();
    assert_eq!(h.count_below(&m, -1e-3), Some(0));
    assert_eq!(h.count_below(&m, 1e-3), Some(1));
    // the endpoint finder on either side of the fold
    let metric = surface.metric().unwrap();
    let relaxed = |a: f64| {
        let (s, model) = at(&fold_scene, a);
        let r =
            pellicle::jobs::surface::relax_from(&s, model, x.clone(), std::time::Instant::now())
                .unwrap();
        assert!(r.is_minimum(), "at a = {a}: {:?}", r.not_minimum());
        r
    };
    let before = relaxed(fold - 0.002);
    let d: Vec<f64> = before
        .relaxation
        .x
        .iter()
        .zip(&x)
        .map(|(p, q)| p - q)
        .collect();
    println!(
        "before the fold: E = {:.8}, {:.3e} from the fold's state",
        before.relaxation.energy,
        metric.norm(&d)
    );
    assert!(metric.norm(&d) <= 0.05);
    let past = relaxed(fold + 0.002);
    println!("past the fold: E = {:.8}", past.relaxation.energy);
    assert!(past.relaxation.energy < energy[k] - 0.3);
    // the snapped minimum the file stores
    let jumps = f.group("jumps").unwrap();
    let at_past = f64s(&jumps, "past")[0];
    let (past_scene, surface) = at(&scene, at_past);
    let y = state(&f, "around/jumps/coefficients", &surface, 0);
    let (_, g, h) = surface.hessian(&y).unwrap();
    assert_eq!(h.count_below(&surface.l2_metric(), 0.0), Some(0));
    let metric = surface.metric().unwrap();
    assert!(metric.dual_norm(&g) <= 1e-6, "{}", metric.dual_norm(&g));
    let (low, twisted) = (
        surface.min_radius(&y).unwrap(),
        surface.min_radius(&before.relaxation.x).unwrap(),
    );
    println!("min r: snapped {low:.4}, before the fold {twisted:.4}");
    assert!(low < 0.6 * past_scene.r0 && twisted > 0.8 * past_scene.r0);
    // the mesh around the cell resolves the bend up to the fold, not the
    // snapped minimum: turned half a knot spacing, the branch's points up to
    // the fold keep their energy to 1e-3 and the snapped one does not, as
    // stored, computed here and warned of (at n_u = 8 the saddles that
    // return from the fold do not either: up to 3.4e-2; at n_u = 16 every
    // point is within 7.6e-5, docs/surface.md)
    let points = f64s(&f.group("around").unwrap(), "turned_relative_difference");
    assert!(points[..=k].iter().all(|d| *d < 1e-3), "{points:?}");
    let stored = f64s(
        &f.group("around/jumps").unwrap(),
        "turned_relative_difference",
    )[0];
    let check = surface.rule_check(&y, &past_scene).unwrap();
    println!("snapped minimum turned: {stored:.3e}");
    assert!(stored > 1e-3 && (check.turn_difference - stored).abs() <= 1e-12);
    assert!(
        stderr.contains("snapped minimum of jump 0 is not resolved by the mesh around the cell"),
        "{stderr}"
    );
}

/// The compressed cylinder of family c (every field held at both ends, n =
/// 16), with `extra` lines in its `[discretization]` and the tables `more`.
fn cylinder(dir: &std::path::Path, name: &str, extra: &str, more: &str) -> std::path::PathBuf {
    let text = format!(
        "name = \"{name}\"\n[geometry]\nR0 = 1.0\nL0 = 4.0\n[moduli]\nrho = 1.0\nK_rod = 100.0\nK_con = 100.0\nB1 = 1.0\nB2 = 2.0\nT = 1.0\nB_con = 1.0\n\
         [boundary]\npreset = \"c\"\ndelta = 0.1\n[discretization]\nn = 16\np = 3\n{extra}[output]\nsamples_v = 21\nsamples_u = 9\n{more}"
    );
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, text).unwrap();
    p
}

/// The `continue` of `scene` in the compression from 0.005 to 0.05 from
/// `compressed` (with `args`): exit 0, its branch file.
fn compressed(scene: &std::path::Path, args: &[&str], out: &std::path::Path) -> hdf5::File {
    let mut all = vec![
        "continue",
        scene.to_str().unwrap(),
        "--param",
        "boundary.delta",
        "--from",
        "0.005",
        "--to",
        "0.05",
        "--guess",
        "compressed",
    ];
    all.extend(args);
    common::success_stdout(&common::run_to(&all, out));
    hdf5::File::open(out).unwrap()
}

/// A non-axisymmetric bifurcation of an axisymmetric branch, switched onto
/// (issue 40, item 4): the compressed cylinder continued in `δ` on the
/// surface model. The 2-D Hessian's inertia finds one branch point on the
/// cylinder's branch, where a pair of eigenvalues (mode 1's cos and sin)
/// crosses zero; it converges to the mode-1 onset that the axisymmetric
/// job's mode blocks locate (`[stability] modes = 1`), by more than 16 times
/// from n_u = 8 to 16 (measured 6.1e-5 and 1.6e-6: the spline profiles of
/// the mode around the cell against `cos u/R0`, tests/surface_modes.rs).
/// At n_u = 8 the job switches onto both side branches (± the critical
/// mode): past the onset their cells buckle sideways (RMS distance from
/// their own u-average above 1e-2; the cylinder's points below 1e-10, the
/// located branch point itself, singular along the mode, below 1e-4) at an
/// energy below the cylinder's, and each has at most one unstable direction,
/// its eigenvalue within 1e-2 of zero (−2.3e-3 at δ = 0.05; the cylinder's
/// pair is at −1.2): the buckle turned about the axis, a symmetry of the
/// continuum that only the mesh breaks. Every point is resolved around the
/// cell (turned half a knot spacing, 1e-3).
#[test]
fn the_compressed_cylinder_buckles_sideways_at_the_mode_one_onset() {
    let dir = common::tmpdir("cli-surface-buckle");
    let axial = cylinder(&dir, "cylinder", "", "[stability]\nmodes = 1\n");
    let f = compressed(&axial, &[], &dir.join("axial.h5"));
    let m = f.group("branches/mode_bifurcations").unwrap();
    let (modes, at) = (f64s(&m, "mode"), f64s(&m, "parameter"));
    let onset = at[modes.iter().position(|&k| k == 1.0).unwrap()];
    let mut off = vec![];
    for n_u in [8, 16] {
        let scene_file = cylinder(
            &dir,
            &format!("cylinder-{n_u}"),
            &format!("n_u = {n_u}\n"),
            "",
        );
        let switch: &[&str] = if n_u == 8 { &[] } else { &["--no-switch"] };
        let f = compressed(&scene_file, switch, &dir.join(format!("c{n_u}.h5")));
        let b = f.group("branches").unwrap();
        let bif = f64s(&b, "bifurcations/parameter");
        assert_eq!(bif.len(), 1, "n_u = {n_u}: {bif:?}");
        println!(
            "n_u = {n_u}: branch point at {:.12}, mode-1 onset {onset:.12}",
            bif[0]
        );
        off.push((bif[0] - onset).abs());
        let (unstable, lowest) = (f64s(&b, "unstable"), f64s(&b, "lowest_eigenvalues"));
        let k = f64s(&b, "bifurcations/point_index")[0] as usize;
        // the located branch point itself lies at the crossing (either side)
        assert_eq!(
            (unstable[k - 1], unstable[k + 1]),
            (0.0, 2.0),
            "n_u = {n_u}"
        );
        let turned = f64s(&f.group("around").unwrap(), "turned_relative_difference");
        assert!(turned.iter().all(|d| *d < 1e-3), "{turned:?}");
        if n_u == 16 {
            continue;
        }
        let scene = pellicle::scene::Scene::load(&scene_file).unwrap();
        let surface = SurfaceModel::new(&scene).unwrap();
        let asymmetry = |i: usize| {
            let y = state(&f, "around/coefficients", &surface, i);
            let mean = surface.embed(&surface.mean_over_u(&y)).unwrap();
            let d: Vec<f64> = y.iter().zip(&mean).map(|(p, q)| p - q).collect();
            surface.l2_metric().bilinear(&d, &d).sqrt()
        };
        let (first, points) = (f64s(&b, "first_point"), f64s(&b, "points"));
        assert_eq!(first.len(), 3, "the cylinder and two side branches");
        let energy = f64s(&b, "energy");
        let cylinder_end = energy[points[0] as usize - 1];
        // the branch point itself, where the Hessian is singular along the
        // mode, is fixed along it only to the corrector's tolerance
        let cyl: Vec<f64> = (0..points[0] as usize).map(asymmetry).collect();
        assert!(
            cyl.iter()
                .enumerate()
                .all(|(i, a)| *a < if i == k { 1e-4 } else { 1e-10 }),
            "{cyl:?}"
        );
        for side in 1..3 {
            let (s, n) = (first[side] as usize, points[side] as usize);
            let end = s + n - 1;
            println!(
                "side branch {side}: E = {:.12} at the end (cylinder {cylinder_end:.12}), asymmetry {:.3e}, lowest eigenvalue {:.3e}",
                energy[end],
                asymmetry(end),
                lowest[4 * end]
            );
            assert!(energy[end] < cylinder_end && asymmetry(end) > 1e-2);
            for i in s..=end {
                assert!(unstable[i] <= 1.0, "point {i}: {}", unstable[i]);
                if unstable[i] == 1.0 {
                    assert!(lowest[4 * i] > -1e-2, "point {i}: {}", lowest[4 * i]);
                }
            }
        }
        assert!(lowest[4 * (points[0] as usize - 1)] < -1.0);
    }
    assert!(off[0] > 1e-6 && off[1] * 16.0 < off[0], "{off:?}");
}
