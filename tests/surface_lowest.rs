//! The lowest path of a 2-D band (`neb.lowest_path`, issue 40,
//! `src/jobs/surface_lowest.rs`): the network around given 2-D minima
//! ([`surface_minima::around`]) and its lowest path against the chain the
//! straight band split into, and `neb` where the straight band stalls and
//! its dips relax to minima the mesh around the cell does not resolve.

mod common;

use pellicle::jobs::chain::Chain;
use pellicle::jobs::lowest::Graph;
use pellicle::jobs::surface_band::{self, Start, SurfacePath};
use pellicle::jobs::transition::Endpoint;
use pellicle::jobs::{guess, surface_lowest, surface_minima};
use pellicle::model::surface::SurfaceModel;
use pellicle::numerics::neb::{BandObserver, BandState, Flow, HistoryRow};
use pellicle::numerics::Silent;
use pellicle::scene::Scene;

/// An observer that stops its band at the top of its `k`-th iteration, as
/// a job's observer does on a signal, and counts the tops it saw.
struct StopAt {
    k: usize,
    tops: usize,
}

impl BandObserver for StopAt {
    fn iteration(&mut self, _row: &HistoryRow, _climbing: Option<usize>) {}

    fn state(&mut self, _state: &dyn Fn() -> BandState) -> Flow {
        self.tops += 1;
        if self.tops == self.k {
            Flow::Stop
        } else {
            Flow::Go
        }
    }
}

/// The scene of the TOML `text`, its 2-D model, and its ends (`neb.from`
/// and `neb.to`) relaxed.
fn ends(text: &str) -> (Scene, SurfaceModel, Endpoint, Endpoint) {
    let scene = Scene::from_toml(text, "small", "small.toml").unwrap();
    let surface = SurfaceModel::new(&scene).unwrap();
    let end = |name: &str| {
        let named: pellicle::jobs::surface_guess::NamedSurface =
            guess::band_end(&scene, name).unwrap().parse().unwrap();
        pellicle::files::surfaceshape::resolve(named, &scene, &surface).unwrap()
    };
    let (a, b) = surface_band::endpoints(&scene, &end("from"), &end("to")).unwrap();
    (scene, surface, a, b)
}

/// The highest saddle of a chain's segments.
fn top(chain: &Chain) -> f64 {
    chain
        .segments
        .iter()
        .map(|t| t.saddle.energy)
        .fold(f64::NEG_INFINITY, f64::max)
}

/// The bent scene at n = 8, n_u = 32 (where its snapped minima are resolved
/// around the cell), 7 images: the straight band between the bent twins
/// splits into three converged bands through the two snapped minima. The
/// network around those four minima (seeded with them, each banded to its
/// nearest other and its mirror twin, the straight band given as known
/// between the ends but none of its segments, so that its pair is not
/// banded again) is an independent route to the same path: its lowest path from
/// `twist:2` to `twist:-2` runs through both snapped minima, every leg
/// converged to a first-order saddle of the 2-D Hessian, with the chain's
/// highest saddle and barrier (1e-8 relative) and every image resolved.
/// What `neb` runs after the straight band ([`surface_lowest::after`]: the
/// network around the minima it met with its segments, the lowest path)
/// says it builds the network and nothing else, and ends at the same
/// highest saddle through both snapped minima, every leg converged and
/// first order, the straight band's iterations counted.
#[test]
fn the_network_around_the_chains_minima_gives_the_chains_path() {
    let dir = common::tmpdir("surface-lowest");
    let text = std::fs::read_to_string(common::small_bent(&dir, ""))
        .unwrap()
        .replace("n_u = 8", "n_u = 32")
        .replace("images = 5", "images = 7");
    let (scene, surface, a, b) = ends(&text);
    let straight =
        surface_band::run(&scene, &surface, (&a, &b), Start::Straight, &mut Silent).unwrap();
    let chain = &straight.chain;
    assert_eq!(chain.minima.len(), 4, "through both snapped minima");
    assert!(chain.converged() && chain.first_order() && straight.resolved());
    let seeds = chain
        .minima
        .iter()
        .map(|m| (m.relaxation.x.clone(), m.origin.clone()))
        .collect();
    let (chain_top, chain_minima) = (top(chain), chain.minima.clone());
    let chain_iterations = chain.iterations_in_all();
    // the straight band known between the ends, none of its segments
    let ends_only = SurfacePath {
        chain: Chain {
            minima: vec![a.clone(), b.clone()],
            segments: vec![],
            ..straight.chain.clone()
        },
        rules: straight.rules.clone(),
    };
    let network =
        surface_minima::around(&scene, &surface, seeds, 1, Some(&ends_only), &mut Silent).unwrap();
    println!(
        "network: {} minima, {} bands, notes {:?}",
        network.minima.len(),
        network.edges.len(),
        network.notes
    );
    assert_eq!(network.minima.len(), 4, "{:?}", network.notes);
    let graph = Graph::from(&network);
    let low = surface_band::run(
        &scene,
        &surface,
        (&a, &b),
        Start::Network(&graph),
        &mut Silent,
    )
    .unwrap();
    let c = &low.chain;
    assert_eq!(c.minima.len(), 4);
    assert!(c.converged() && c.first_order() && low.resolved());
    for m in &c.minima[1..3] {
        let e = m.relaxation.energy;
        assert!(
            chain_minima[1..3]
                .iter()
                .any(|n| (n.relaxation.energy - e).abs() <= 1e-10 * e),
            "{e}"
        );
    }
    let (t0, t1) = (chain_top, top(c));
    println!("highest saddle: the chain's {t0:.12}, the lowest path's {t1:.12}");
    assert!((t0 - t1).abs() <= 1e-8 * t0, "{t0} vs {t1}");
    // what `neb` runs after the straight band: the network around the
    // minima it met (with its segments) and the lowest path through it
    let mut told = vec![];
    let shipped = surface_lowest::after(
        &scene,
        &surface,
        (&a, &b),
        straight,
        (&mut Silent, &mut Silent),
        &mut |what| told.push(what),
    )
    .unwrap();
    println!("{told:?}");
    assert_eq!(told.len(), 1, "{told:?}");
    assert!(
        told[0].starts_with("the band met 2 other minima"),
        "{told:?}"
    );
    let s = &shipped.chain;
    assert_eq!(s.minima.len(), 4);
    assert!(s.converged() && s.first_order() && shipped.resolved());
    assert!(
        s.split_iterations >= chain_iterations,
        "{}",
        s.split_iterations
    );
    let t2 = top(s);
    assert!((t0 - t2).abs() <= 1e-8 * t0, "{t0} vs {t2}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `neb` on the small bent scene with 11 images, whose straight band stalls
/// (n = n_u = 8): its dips relax to minima that the mesh around the cell
/// does not resolve, so the network around them has only the ends and no
/// band joins them (the stalled one is not run again). The job says so
/// (naming the first state set aside) and reports the stalled band (exit 2):
/// the same file, every dataset and attribute but the wall times and the
/// stored scene, as with `neb.lowest_path = false`.
#[test]
fn a_stalled_2d_band_whose_dips_are_not_resolved_is_kept() {
    let dir = common::tmpdir("surface-lowest-stalled");
    let run = |name: &str, extra: &str| {
        let path = common::small_bent(&dir.join(name), "");
        let text = std::fs::read_to_string(&path)
            .unwrap()
            .replace("images = 5", "images = 11")
            .replace("[neb]", &format!("[neb]\n{extra}"));
        std::fs::write(&path, text).unwrap();
        let out = dir.join(format!("{name}.h5"));
        let stderr = common::assert_exit(
            &common::run_to(&["neb", path.to_str().unwrap(), "--no-estimate"], &out),
            2,
        );
        (stderr, out)
    };
    std::fs::create_dir_all(dir.join("low")).unwrap();
    std::fs::create_dir_all(dir.join("kept")).unwrap();
    let (stderr, low) = run("low", "");
    assert!(
        stderr.contains("the band did not converge and its dips relax to")
            && stderr.contains("no lowest path (no chain of the network's converged bands joins")
            && stderr.contains("is set aside: not resolved by the mesh around the cell"),
        "{stderr}"
    );
    let (other, kept) = run("kept", "lowest_path = false");
    assert!(!other.contains("lowest path"), "{other}");
    use common::contents::{contents, differences, wall_time};
    let diff = differences(&contents(&kept), &contents(&low), wall_time);
    // only the stored scene differs (its `neb.lowest_path`)
    assert!(
        diff.iter().all(|(k, _, _)| k.contains("scene")),
        "{diff:#?}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A stop of a network band's observer (a signal in `neb`) ends the search
/// for the network around given 2-D minima with `Error::Stopped`, not a
/// note of a failed band: on the small bent scene (n = n_u = 8) the network
/// around its ends, `twist:2` and `twist:-2`, stopped at the third top of
/// its first band; the same search with an observer that does not stop
/// bands the pair and returns its network.
#[test]
fn a_stop_in_a_network_band_ends_the_search() {
    let dir = common::tmpdir("surface-lowest-stop");
    let text = std::fs::read_to_string(common::small_bent(&dir, "")).unwrap();
    let (scene, surface, a, b) = ends(&text);
    let seeds = || {
        [&a, &b]
            .iter()
            .map(|m| (m.relaxation.x.clone(), m.origin.clone()))
            .collect()
    };
    let mut stop = StopAt { k: 3, tops: 0 };
    let stopped = surface_minima::around(&scene, &surface, seeds(), 1, None, &mut stop);
    assert!(
        matches!(stopped, Err(pellicle::error::Error::Stopped)),
        "{:?}",
        stopped.map(|n| n.notes)
    );
    assert_eq!(stop.tops, 3, "no band after the stopped one");
    let mut go = StopAt { k: 0, tops: 0 };
    let network = surface_minima::around(&scene, &surface, seeds(), 1, None, &mut go).unwrap();
    assert!(go.tops > 3, "{}", go.tops);
    assert!(network.minima.len() >= 2, "{:?}", network.notes);
    std::fs::remove_dir_all(&dir).unwrap();
}
