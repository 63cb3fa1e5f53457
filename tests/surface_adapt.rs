//! `relax --adapt TOL` on a scene with `discretization.n_u` (issue 40, item
//! 4; `src/jobs/surface_adapt.rs`): the 2-D mesh refined level by level,
//! around the cell (`n_u` doubled), along it (the spans the energy lost to
//! the bisection marks) or both, as the bisected minimum's energy rise when
//! interpolated back to each direction says, until the estimate is at most
//! TOL; and `neb --adapt TOL`
//! (`src/jobs/surface_band_adapt.rs`), its ends and then its band refined
//! so. The small bent scene
//! of the command-line tests (n = n_u = 8, `κ2* = 0.15 cos(u/R0)`) and the
//! same scene without its actuation around the cell (an axisymmetric
//! minimum); the turned twins of `configs/surface/turned.toml` at n = n_u =
//! 8 for the band (and, in process, the band kept where the next one fails).

mod common;

use pellicle::scene::Scene;
use std::path::{Path, PathBuf};

/// The one-sided actuation of the bent scene, removed for the axisymmetric one.
const AROUND: &str = "[[spontaneous.around]]\nstrain = \"kappa2\"\nm = 1\ncos = 0.15\n";

fn data(f: &hdf5::File, name: &str) -> Vec<f64> {
    f.dataset(name).unwrap().read_raw().unwrap()
}

fn flags(f: &hdf5::File, name: &str) -> Vec<u8> {
    f.dataset(name).unwrap().read_raw().unwrap()
}

fn attr<T: hdf5::H5Type>(g: &hdf5::Group, name: &str) -> T {
    g.attr(name).unwrap().read_scalar().unwrap()
}

/// The small bent scene in `dir`, without its actuation around the cell
/// where `axisymmetric`, with `n` and `n_u` of its own where given.
fn scene(dir: &Path, name: &str, axisymmetric: bool, mesh: Option<(usize, usize)>) -> PathBuf {
    let small = std::fs::read_to_string(common::small_bent(dir, "")).unwrap();
    assert!(small.contains(AROUND) && small.contains("\nn = 8\n") && small.contains("\nn_u = 8\n"));
    let mut text = if axisymmetric {
        small.replace(AROUND, "")
    } else {
        small
    };
    if let Some((n, n_u)) = mesh {
        text = text
            .replace("\nn = 8\n", &format!("\nn = {n}\n"))
            .replace("\nn_u = 8\n", &format!("\nn_u = {n_u}\n"));
    }
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

/// `pellicle relax SCENE --guess twist:2 ARGS -o OUT`: its exit status
/// checked, the file opened.
fn relax(scene: &Path, args: &[&str], out: &Path, code: i32) -> (hdf5::File, String) {
    let args = [&["--guess", "twist:2"], args].concat();
    run("relax", scene, &args, out, code)
}

/// `pellicle COMMAND SCENE ARGS -o OUT`: its exit status checked, the file
/// opened, stderr.
fn run(command: &str, scene: &Path, args: &[&str], out: &Path, code: i32) -> (hdf5::File, String) {
    let run = common::bin()
        .arg(command)
        .arg(scene)
        .args(args)
        .arg("-o")
        .arg(out)
        .output()
        .unwrap();
    let stderr = common::assert_exit(&run, code);
    (hdf5::File::open(out).unwrap(), stderr)
}

/// The scene the file `f` stores.
fn stored_scene(f: &hdf5::File) -> Scene {
    let text: hdf5::types::VarLenUnicode = f.attr("scene").unwrap().read_scalar().unwrap();
    Scene::from_toml(text.as_str(), "stored", "the file").unwrap()
}

/// The root attribute `name` of the file `f`.
fn root(f: &hdf5::File, name: &str) -> f64 {
    f.attr(name).unwrap().read_scalar().unwrap()
}

/// `pellicle neb SCENE ARGS -o OUT` ([`run`]).
fn neb(scene: &Path, args: &[&str], out: &Path, code: i32) -> (hdf5::File, String) {
    run("neb", scene, args, out, code)
}

/// The levels' `n` grow by the spans bisected (some, at most all `n − p`)
/// where `refined_v` says and stay where not, `n_u` doubles where
/// `refined_u` says; the last level refines nothing.
fn levels_follow_their_flags(f: &hdf5::File) {
    let (n, n_u) = (data(f, "adapt/n"), data(f, "adapt/n_u"));
    let (ru, rv) = (flags(f, "adapt/refined_u"), flags(f, "adapt/refined_v"));
    let p = 3.0;
    for k in 0..n.len() - 1 {
        let along = if rv[k] == 1 {
            n[k + 1] > n[k] && n[k + 1] <= 2.0 * (n[k] - p) + p
        } else {
            n[k + 1] == n[k]
        };
        assert!(along, "level {k}: n {} → {}", n[k], n[k + 1]);
        let around = if ru[k] == 1 { 2.0 * n_u[k] } else { n_u[k] };
        assert_eq!(n_u[k + 1], around, "level {k}");
        assert!(ru[k] + rv[k] > 0, "level {k} refines something");
    }
    assert_eq!((ru[n.len() - 1], rv[n.len() - 1]), (0, 0));
    // the choice is the rule of src/jobs/surface_adapt.rs applied to the
    // stored rises: a direction whose rise is at least a quarter of the
    // larger (both where neither rises)
    if let (Ok(du), Ok(dv)) = (
        f.dataset("adapt/coarsened_u"),
        f.dataset("adapt/coarsened_v"),
    ) {
        let (du, dv): (Vec<f64>, Vec<f64>) = (du.read_raw().unwrap(), dv.read_raw().unwrap());
        for k in 0..n.len() - 1 {
            let top = du[k].max(dv[k]);
            let rule = |d: f64| u8::from(top <= 0.0 || d >= 0.25 * top);
            assert_eq!((ru[k], rv[k]), (rule(du[k]), rule(dv[k])), "level {k}");
        }
    }
}

/// An axisymmetric minimum: interpolating the bisected minimum back around
/// the cell costs nothing (a `u`-independent state is held exactly by any
/// `n_u`: its rise is rounding, below 1e-12 of the energy), so every level
/// bisects spans along the cell only and `n_u` stays 8. Along the cell it is
/// refined as the axisymmetric model's `relax --adapt` refines the same
/// scene without `n_u` (another model's code for the energy, the
/// indicators and the estimate): the same `n` level by level, the same
/// energies (1e-10) and, at the last level, the same knots (1e-12) or
/// their mirror images `v → L0 − v` (the scene is symmetric end to end).
/// The estimate falls level by level to within TOL.
#[test]
fn an_axisymmetric_minimum_is_refined_along_the_cell_only() {
    let dir = common::tmpdir("surface-adapt-axi");
    let s = scene(&dir, "axi", true, None);
    let (f, _) = relax(&s, &["--adapt", "1e-5"], &dir.join("axi.h5"), 0);
    levels_follow_their_flags(&f);
    let (n_u, energy) = (data(&f, "adapt/n_u"), data(&f, "adapt/energy"));
    assert!(n_u.len() >= 3 && n_u.iter().all(|&m| m == 8.0), "{n_u:?}");
    let last = energy[energy.len() - 1];
    for (k, rise) in data(&f, "adapt/coarsened_u").iter().enumerate() {
        assert!(rise.abs() < 1e-12 * last, "level {k}: {rise:e}");
    }
    let estimate = data(&f, "adapt/estimate");
    assert!(estimate.windows(2).all(|w| w[1] < w[0]), "{estimate:?}");
    assert!(estimate[estimate.len() - 1] <= 1e-5);
    assert_eq!(attr::<u8>(&f.group("adapt").unwrap(), "converged"), 1);
    let flat = std::fs::read_to_string(&s)
        .unwrap()
        .replace("n_u = 8\n", "");
    let flat_path = dir.join("flat.toml");
    std::fs::write(&flat_path, flat).unwrap();
    let (g, _) = relax(&flat_path, &["--adapt", "1e-5"], &dir.join("flat.h5"), 0);
    assert_eq!(data(&g, "adapt/n"), data(&f, "adapt/n"));
    for (a, b) in data(&g, "adapt/energy").iter().zip(&energy) {
        assert!((a - b).abs() <= 1e-10 * b, "{a} against {b}");
    }
    let (ka, kb) = (
        stored_knots(&stored_scene(&f)),
        stored_knots(&stored_scene(&g)),
    );
    // the scene is symmetric end to end: a tie between two mirror spans
    // falls by rounding, and either half may be refined first
    let l0 = stored_scene(&f).l0;
    let mirrored: Vec<f64> = kb.iter().rev().map(|k| l0 - k).collect();
    let same =
        |k: &[f64]| k.len() == ka.len() && ka.iter().zip(k).all(|(a, b)| (a - b).abs() <= 1e-12);
    assert!(same(&kb) || same(&mirrored), "{ka:?} vs {kb:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The bent minimum: spans along the cell are bisected while their rise
/// dominates (n = 8, 10, 14, 17, 20, recorded from a run); at n = 20 the
/// rise around the cell is the larger and the next level refines both
/// (`n_u` 8 → 16). The last level (n = 29, n_u = 16) is within TOL, its
/// file's scene has that mesh, and its energy is a plain `relax` on that
/// mesh (the file's scene) from the guess (another start, the same
/// minimum) to 1e-9; the file's estimate is the last level's.
#[test]
fn the_bent_minimum_is_refined_around_the_cell_where_that_pays() {
    let dir = common::tmpdir("surface-adapt-bent");
    let s = scene(&dir, "bent", false, None);
    let (f, stderr) = relax(&s, &["--adapt", "1e-5"], &dir.join("bent.h5"), 0);
    assert!(stderr.contains("next: n_u doubled"), "{stderr}");
    levels_follow_their_flags(&f);
    assert_eq!(
        data(&f, "adapt/n"),
        vec![8.0, 10.0, 14.0, 17.0, 20.0, 25.0, 29.0]
    );
    assert_eq!(
        data(&f, "adapt/n_u"),
        vec![8.0, 8.0, 8.0, 8.0, 8.0, 16.0, 16.0]
    );
    let (du, dv) = (data(&f, "adapt/coarsened_u"), data(&f, "adapt/coarsened_v"));
    assert!(dv[0] > 4.0 * du[0] && du[4] > dv[4], "{du:?} {dv:?}");
    let estimate = data(&f, "adapt/estimate");
    let last = estimate[estimate.len() - 1];
    assert!(last <= 1e-5, "{estimate:?}");
    let stored: f64 = attr(&f.group("solver").unwrap(), "error_estimate");
    assert_eq!(stored.to_bits(), last.to_bits());
    let energy = data(&f, "adapt/energy");
    let e_last = energy[energy.len() - 1];
    let fine = scene_file(&f, &dir, "fine");
    let (g, _) = relax(&fine, &["--no-estimate"], &dir.join("fine.h5"), 0);
    let e: f64 = attr(&g, "energy");
    assert!((e - e_last).abs() <= 1e-9 * e_last, "{e} against {e_last}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The scene the file `f` stores, written to `dir/NAME.toml`.
fn scene_file(f: &hdf5::File, dir: &Path, name: &str) -> PathBuf {
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, &stored_scene(f).source).unwrap();
    path
}

/// A tolerance the cap `--max-n` does not let the refinement reach: exit 2,
/// the warning names the cap, and the file holds the last level allowed,
/// marked not converged with the reason.
#[test]
fn a_refinement_stopped_by_max_n_exits_2_with_its_last_level() {
    let dir = common::tmpdir("surface-adapt-cap");
    let s = scene(&dir, "bent", false, None);
    let (f, stderr) = relax(
        &s,
        &["--adapt", "1e-8", "--max-n", "16"],
        &dir.join("cap.h5"),
        2,
    );
    assert!(stderr.contains("--max-n 16"), "{stderr}");
    let g = f.group("adapt").unwrap();
    assert_eq!(attr::<u8>(&g, "converged"), 0);
    let reason: hdf5::types::VarLenUnicode = g.attr("reason").unwrap().read_scalar().unwrap();
    assert!(
        reason.as_str().contains("--max-n 16"),
        "{}",
        reason.as_str()
    );
    let n = data(&f, "adapt/n");
    assert!(n.len() >= 2 && n.iter().all(|&n| n <= 16.0), "{n:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `neb --adapt` on the small bent scene (its ends the bent twisted minimum
/// and its mirror twin): each end refined as `relax --adapt` refines it (a
/// line per level on stderr, both to the last level of `relax --adapt` on
/// the same guess at 1e-4, n_u = 8), the band on that mesh (the path file's
/// scene has its knots), its ends' energies those of that `relax` (1e-9). Only the ends are refined: the
/// band passes snapped states that the mesh around the cell does not
/// resolve, which the turn check reports (exit 3, written). The same scene
/// with its knots along the cell listed (`discretization.knots`, those of
/// n = 8 written out) is refined the same way, each span cut at its
/// midpoint, and gives the same band (every image's energy to 1e-10).
#[test]
fn neb_adapt_runs_the_band_on_its_ends_adapted_mesh() {
    let dir = common::tmpdir("surface-adapt-neb");
    let uniform = scene(&dir, "bent", false, None);
    let listed = dir.join("listed.toml");
    let text = std::fs::read_to_string(&uniform).unwrap();
    let knots = stored_knots(&common::scene(&text));
    std::fs::write(
        &listed,
        text.replace("\nn = 8\n", &format!("\nknots = {knots:?}\n")),
    )
    .unwrap();
    let mut paths = vec![];
    for (name, s) in [("uniform", &uniform), ("listed", &listed)] {
        let end_file = dir.join(format!("{name}-end.h5"));
        let (g, _) = relax(s, &["--adapt", "1e-4"], &end_file, 0);
        let ends = stored_scene(&g);
        let n = ends.discretization.n;
        let args = ["--adapt", "1e-4", "--no-estimate"];
        let (f, stderr) = neb(s, &args, &dir.join(format!("{name}.h5")), 3);
        for end in ["from", "to"] {
            assert!(
                stderr.contains(&format!("endpoint {end}: adapt: n = {n}, n_u = 8")),
                "{stderr}"
            );
        }
        assert!(
            stderr.contains("not resolved by the mesh around the cell"),
            "{stderr}"
        );
        let stored = stored_scene(&f);
        assert_eq!(stored.discretization.around.map(|a| a.n), Some(8));
        assert_eq!(stored_knots(&stored), stored_knots(&ends));
        let energy = data(&f, "images/energy");
        let e: f64 = attr(&g, "energy");
        for end in [energy[0], energy[energy.len() - 1]] {
            assert!((end - e).abs() <= 1e-9 * e, "{end} against {e}");
        }
        paths.push((stored_knots(&stored), energy));
    }
    let [(ka, ea), (kb, eb)] = &paths[..] else {
        unreachable!()
    };
    assert_eq!(ka.len(), kb.len());
    assert!(
        ka.iter().zip(kb).all(|(a, b)| (a - b).abs() <= 1e-12),
        "{ka:?} vs {kb:?}"
    );
    assert_eq!(ea.len(), eb.len());
    for (a, b) in ea.iter().zip(eb) {
        assert!((a - b).abs() <= 1e-10 * a.abs(), "{ea:?} vs {eb:?}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The interior knots along the cell of `scene`.
fn stored_knots(scene: &Scene) -> Vec<f64> {
    scene.discretization.knots(scene.l0).interior().to_vec()
}

/// `neb --adapt` refines the band itself, not only its ends: the turned
/// twins (`configs/surface/turned.toml` at n = n_u = 8, whose ends are
/// already within 3e-2) run a band whose barrier's estimate is above 3e-2,
/// then one on the mesh refined as the bisected barrier says (`n_u`
/// doubled and some, not all, spans along the cell bisected: the share
/// of the indicators that would meet the tolerance), started from the
/// first band interpolated, until the estimate is at most 3e-2. The first
/// and the last level's barrier are those of a plain `neb` on its mesh
/// (the scene, and the file's scene with its knots listed) from the
/// straight band (1e-8), and so are their estimates (1e-6).
#[test]
fn neb_adapt_refines_the_band_until_its_barrier_estimate_meets_the_tolerance() {
    let dir = common::tmpdir("surface-adapt-band");
    let mesh = |n: usize, n_u: usize| {
        let p = dir.join(format!("turned-{n}-{n_u}.toml"));
        std::fs::write(&p, common::turned_scene(Some(0.02), n, n_u)).unwrap();
        p
    };
    let (f, stderr) = neb(&mesh(8, 8), &["--adapt", "3e-2"], &dir.join("path.h5"), 0);
    let g = f.group("adapt").unwrap();
    assert_eq!(attr::<u8>(&g, "converged"), 1, "{stderr}");
    levels_follow_their_flags(&f);
    let (n, n_u) = (data(&f, "adapt/n"), data(&f, "adapt/n_u"));
    let (estimate, barrier) = (
        data(&f, "adapt/estimate"),
        data(&f, "adapt/forward_barrier"),
    );
    let last = n.len() - 1;
    assert!(
        last >= 1 && estimate[0] > 3e-2 && estimate[last] <= 3e-2,
        "{estimate:?}"
    );
    assert!(estimate[..last].iter().all(|e| *e > 3e-2), "{estimate:?}");
    assert!(n[1] > n[0] && n[1] < 2.0 * (n[0] - 3.0) + 3.0, "{n:?}");
    assert_eq!(flags(&f, "adapt/estimated"), vec![1; last + 1]);
    assert_eq!(root(&f, "barrier_error_estimate"), estimate[last]);
    let scene = stored_scene(&f);
    assert_eq!(
        (
            scene.discretization.n as f64,
            scene.discretization.around.map(|a| a.n as f64)
        ),
        (n[last], Some(n_u[last]))
    );
    for (k, mesh) in [(0, mesh(8, 8)), (last, scene_file(&f, &dir, "last"))] {
        let out = dir.join(format!("plain-{k}.h5"));
        let (plain, _) = neb(&mesh, &[], &out, 0);
        for (name, adapted, tol) in [
            ("forward_barrier", barrier[k], 1e-8),
            ("barrier_error_estimate", estimate[k], 1e-6),
        ] {
            let b = root(&plain, name);
            assert!(
                (b - adapted).abs() <= tol * b,
                "level {k}: {name} {b} against {adapted}"
            );
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A band that stalls among states the mesh around the cell does not
/// resolve (the small bent scene with 11 images: its straight band stalls,
/// images turned half a knot spacing change by up to 0.47) is the mesh's,
/// so `neb --adapt` doubles `n_u` after it rather than stop there: with
/// `--max-n 8` the reason names the stall and the next level, n_u = 16
/// (exit 2, the band not converged). Before, the stall ended the
/// refinement whatever the mesh.
#[test]
fn neb_adapt_refines_around_the_cell_after_a_band_that_stalls_among_unresolved_states() {
    let dir = common::tmpdir("surface-adapt-band-stall");
    let s = scene(&dir, "bent", false, None);
    let text = std::fs::read_to_string(&s).unwrap();
    assert!(text.contains("\nimages = 5\n"));
    std::fs::write(&s, text.replace("\nimages = 5\n", "\nimages = 11\n")).unwrap();
    let args = ["--adapt", "1e-3", "--max-n", "8"];
    let (f, stderr) = neb(&s, &args, &dir.join("path.h5"), 2);
    let reason: hdf5::types::VarLenUnicode = f
        .group("adapt")
        .unwrap()
        .attr("reason")
        .unwrap()
        .read_scalar()
        .unwrap();
    let reason = reason.as_str();
    assert!(reason.contains("the band did not converge ("), "{reason}");
    assert!(
        reason.contains("not resolved by the mesh around the cell"),
        "{reason}"
    );
    assert!(
        reason.contains("(n = 8, n_u = 16) would have more than --max-n 8"),
        "{reason}\n{stderr}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Where the band passes states the mesh around the cell does not resolve
/// (the small bent scene's snapped shapes), `neb --adapt` doubles `n_u`
/// without an estimate; `--max-n` stops it there: exit 3 (the path is the
/// mesh's), the one band written with no estimate, and the reason named.
#[test]
fn neb_adapt_refines_around_the_cell_where_the_band_is_not_resolved_there() {
    let dir = common::tmpdir("surface-adapt-band-turn");
    let s = scene(&dir, "bent", false, None);
    let args = ["--adapt", "1e-3", "--max-n", "13"];
    let (f, stderr) = neb(&s, &args, &dir.join("path.h5"), 3);
    // one band, on the mesh the file's scene has; the next would double n_u alone
    let d = stored_scene(&f).discretization;
    let (n, n_u) = (d.n, d.around.map_or(0, |a| a.n));
    assert!(n <= 13 && n_u <= 13, "n = {n}, n_u = {n_u}");
    let next = format!(
        "(n = {n}, n_u = {}) would have more than --max-n 13",
        2 * n_u
    );
    assert!(
        stderr.contains("not resolved by the mesh around the cell") && stderr.contains(&next),
        "{stderr}"
    );
    let g = f.group("adapt").unwrap();
    assert_eq!(attr::<u8>(&g, "converged"), 0);
    assert_eq!(
        (data(&f, "adapt/n"), data(&f, "adapt/n_u")),
        (vec![n as f64], vec![n_u as f64])
    );
    assert!(data(&f, "adapt/turned_relative_difference")[0] > 1e-3);
    assert_eq!(flags(&f, "adapt/estimated"), vec![0]);
    assert!(f.dataset("adapt/estimate").is_err() && f.attr("barrier_error_estimate").is_err());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Watches the bands of `neb --adapt` and lets every one begin fresh until
/// `failing` is set; from then on a band begins from a saved state that
/// does not fit it (as a checkpoint of another run would), so it fails.
struct FailAfter {
    failing: std::rc::Rc<std::cell::Cell<bool>>,
}

impl pellicle::numerics::neb::BandObserver for FailAfter {
    fn iteration(&mut self, _: &pellicle::numerics::neb::HistoryRow, _: Option<usize>) {}

    fn begin(&mut self) -> pellicle::numerics::neb::Begin {
        if !self.failing.get() {
            return pellicle::numerics::neb::Begin::Fresh;
        }
        pellicle::numerics::neb::Begin::Resume(pellicle::numerics::neb::BandState {
            images: vec![vec![0.0]; 3],
            iteration: 0,
            history: vec![],
            climbing_on: false,
            memory: vec![],
        })
    }
}

/// Where the next level's band fails (here: it begins from a saved state
/// of another run, from the first band after the first level is shown),
/// `neb --adapt` keeps the band before it: the turned twins at n = n_u = 8
/// with 1e-2 (whose first band asks for a finer one) end with that band on
/// its own mesh, one level, not converged, and the reason naming the
/// failed band's mesh and its error.
#[test]
fn neb_adapt_keeps_the_band_before_one_that_fails() {
    use pellicle::jobs::{guess, surface_adapt, surface_band_adapt};
    let scene = Scene::from_toml(
        &common::turned_scene(Some(0.02), 8, 8),
        "turned",
        "turned.toml",
    )
    .unwrap();
    let surface = pellicle::model::surface::SurfaceModel::new(&scene).unwrap();
    let end = |name: &str| {
        let named: pellicle::jobs::surface_guess::NamedSurface =
            guess::band_end(&scene, name).unwrap().parse().unwrap();
        pellicle::files::surfaceshape::resolve(named, &scene, &surface).unwrap()
    };
    let (from, to) = (end("from"), end("to"));
    let (tol, max_n) = (1e-2, 64);
    let ends = surface_adapt::band_ends(&scene, (&from, &to), (tol, max_n), &|_, _| {}).unwrap();
    let failing = std::rc::Rc::new(std::cell::Cell::new(false));
    let mut observer = FailAfter {
        failing: failing.clone(),
    };
    let mut shown = vec![];
    let mut show = |l: &surface_band_adapt::BandLevel| {
        shown.push((l.n, l.n_u, l.refined));
        failing.set(true);
    };
    let a = surface_band_adapt::adapt(ends, (tol, max_n), &mut observer, &mut show).unwrap();
    assert_eq!(shown.len(), 1);
    let (n, n_u, refined) = shown[0];
    assert!(
        refined.iter().any(|r| *r),
        "the first level asks for a finer one"
    );
    assert_eq!(a.levels.len(), 1);
    assert!(!a.converged);
    assert_eq!((a.scene.discretization.n, a.surface.n_u()), (n, n_u));
    let images = &a.path.chain.whole.band.images;
    assert!(images.iter().all(|x| x.len() == images[0].len()));
    assert!(
        a.reason.starts_with("the band on n = ")
            && a.reason.contains("failed")
            && a.reason.contains("does not fit"),
        "{}",
        a.reason
    );
    assert!(
        !a.reason
            .contains(&format!("the band on n = {n}, n_u = {n_u} ")),
        "{}",
        a.reason
    );
}
