//! The band between turned twins (issue 40): a buckled cylinder whose rods
//! are actuated with `κ2* = a cos(2u/R0)`. Turning by half the
//! circumference is then a symmetry, and a turn by a quarter is not: the
//! mode-1 buckle lies in one of two directions and its twin, turned by half
//! the circumference, lies on the other side. The band between them starts
//! along the turn ([`pellicle::jobs::turns::turn_path`]); straight, it would
//! pass their mean, a state without mode 1. The scene is
//! `configs/surface/turned.toml`.

mod common;

use pellicle::jobs::surface::{self, SurfaceGuess};
use pellicle::model::surface::SurfaceModel;
use pellicle::numerics::landscape::Landscape;

fn f64s(f: &hdf5::File, name: &str) -> Vec<f64> {
    f.dataset(name).unwrap().read_raw().unwrap()
}

/// `∂E/∂a` at `a = 0` of the buckle `x0` of the scene without actuation,
/// turned by every whole knot spacing (exact shifts of its rings): the
/// central difference over `a = ±ε`, exact for the energy's quadratic
/// dependence on the spontaneous strain.
fn slopes_around(n_u: usize, x0: &[f64]) -> Vec<f64> {
    let eps = 1e-3;
    let model = |a: f64| {
        SurfaceModel::new(&common::scene(&common::turned_scene(Some(a), 16, n_u))).unwrap()
    };
    let (up, down) = (model(eps), model(-eps));
    (0..n_u)
        .map(|k| {
            let x = up.shifted(x0, k);
            (up.landscape.energy(&x).unwrap() - down.landscape.energy(&x).unwrap()) / (2.0 * eps)
        })
        .collect()
}

/// The amplitude of the harmonic `cos(2θ − φ)` of `samples` taken at the
/// turns `θ_k = 2πk/N`: the part of `∂E/∂a` the actuation `cos(2u)` sees
/// (the turned state's `m = 2` content turns as `e^{2iθ}`), whatever the
/// angle at which the mesh holds the buckle.
fn half_turn_harmonic(samples: &[f64]) -> f64 {
    let n = samples.len() as f64;
    let (c, s) = samples
        .iter()
        .enumerate()
        .fold((0.0, 0.0), |(c, s), (k, y)| {
            let phase = 4.0 * std::f64::consts::PI * k as f64 / n;
            (c + y * phase.cos(), s + y * phase.sin())
        });
    2.0 / n * c.hypot(s)
}

/// The shipped scene of the turned twins (a = 0.02, n = 16, n_u = 12; the
/// others here are it with another `a`, `n_u`: [`common::turned_scene`]).
const TURNED: &str = "configs/surface/turned.toml";

/// `minima` on [`TURNED`] with the two buckles as guesses: two
/// minima of one energy (1e-10), one the other turned by half the
/// circumference (its rings shifted by n_u/2, 1e-6), and the band between
/// them resolved, converged to a first-order saddle of the 2-D Hessian.
/// Its barrier is linear in `a` for small `a`: by the envelope theorem its
/// slope is the spread over the turns of `∂E/∂a` at the buckle of the scene
/// without actuation (twice its `cos 2θ` harmonic) (here `a` = 0.02 is small: the barriers at 0.02, 0.05
/// and 0.1 over `a` agree to 2.4 % at n_u = 8), to 0.5 % (0.12 % measured). `neb --network` on
/// the network reproduces the edge (1e-9) and exits 0.
#[test]
fn the_band_between_turned_twins_runs_along_the_turn_to_a_first_order_saddle() {
    let (a, n_u) = (0.02, 12);
    let dir = common::tmpdir("surface-turn-band");
    let net = dir.join("net.h5");
    let s = TURNED;
    let guesses = "mode:1:0.05,mode:1:-0.05";
    let run = common::run_to(
        &[
            "minima",
            s,
            "--guesses",
            guesses,
            "--rounds",
            "0",
            "--neighbours",
            "1",
        ],
        &net,
    );
    println!("{}", common::success_stdout(&run));
    let f = hdf5::File::open(&net).unwrap();
    let e = f64s(&f, "minima/energy");
    assert_eq!(e.len(), 2, "{e:?}");
    assert!((e[0] - e[1]).abs() <= 1e-10 * e[0], "{e:?}");
    let c = f64s(&f, "minima/coefficients/r");
    let per = c.len() / 2;
    let (r0, r1) = (&c[..per], &c[per..]);
    let worst = r0
        .chunks(n_u)
        .zip(r1.chunks(n_u))
        .flat_map(|(p, q)| (0..n_u).map(move |k| (p[(k + n_u / 2) % n_u] - q[k]).abs()))
        .fold(0.0, f64::max);
    assert!(
        worst < 1e-6,
        "the twins are not turned by half: {worst:.1e}"
    );
    assert_eq!(f64s(&f, "edges/first_order"), [1.0]);
    let barrier = f64s(&f, "edges/forward")[0];
    let scene = common::scene(&common::turned_scene(None, 16, n_u));
    let mode = SurfaceGuess::Mode {
        m: 1,
        amplitude: 0.05,
        base: "compressed".parse().unwrap(),
    };
    let x0 = surface::relax(&scene, &mode).unwrap().relaxation.x;
    let spread = 2.0 * half_turn_harmonic(&slopes_around(n_u, &x0));
    println!(
        "barrier / a = {:.6e}, envelope slope {spread:.6e}",
        barrier / a
    );
    assert!(
        (barrier / a - spread).abs() <= 5e-3 * spread,
        "{} vs {spread}",
        barrier / a
    );
    let through = dir.join("through.h5");
    let run = common::run_to(&["neb", s, "--network", net.to_str().unwrap()], &through);
    common::assert_exit(&run, 0);
    let saddle: f64 = hdf5::File::open(&through)
        .unwrap()
        .group("saddle")
        .unwrap()
        .attr("energy")
        .unwrap()
        .read_scalar()
        .unwrap();
    let top = f64s(&f, "edges/saddle_energy")[0];
    assert!((saddle - top).abs() <= 1e-9 * top, "{saddle} vs {top}");
}

/// Without actuation every turn is a symmetry: the two buckles are turned
/// copies of one minimum, and a band between them is refused, naming them,
/// before any band iteration (no file written).
#[test]
fn a_band_between_turned_copies_of_one_minimum_is_refused() {
    let dir = common::tmpdir("surface-turn-refused");
    let scene_file = dir.join("buckled.toml");
    std::fs::write(&scene_file, common::turned_scene(None, 16, 8)).unwrap();
    let out = dir.join("p.h5");
    let run = common::run_to(&["neb", scene_file.to_str().unwrap()], &out);
    let e = common::assert_exit(&run, 1);
    assert!(
        e.contains("turned copies of one minimum") && e.contains("mode:1:0.05"),
        "{e}"
    );
    assert!(!out.exists());
}
