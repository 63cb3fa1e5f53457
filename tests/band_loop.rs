//! One band loop for every optimizer (issue 38, item 3): the Newton band and
//! the force-following optimizers (FIRE and L-BFGS, with each of their
//! preconditioners) share one skeleton, `numerics/neb/skeleton.rs`, with the step
//! the part that differs. The skeleton must take the same steps as the two
//! loops it replaced, to the bit: each case below runs the default scene's
//! band (configs/default.toml, its band grown from one movable image as the
//! scene says) and compares what it ends with against values recorded from
//! the code before the change.
//!
//! The records were made at commit de383ba (the last with two loops,
//! `numerics/neb/mod.rs::run` and `numerics/neb/newton.rs::run`) by running
//! this file with `PELLICLE_RECORD=1 cargo test --release --test band_loop --
//! --nocapture`, which prints each case's values in the form of `RECORDS`.

mod common;

use pellicle::jobs::guess::Guess;
use pellicle::jobs::transition;
use pellicle::model::Model;
use pellicle::scene::Scene;

/// What a case's band ends with: its iterations, whether it converged, the
/// transition's saddle energy and forward barrier (`f64::to_bits`), and an
/// FNV-1a hash of the bits of every image's coefficients, and one of its
/// history's largest forces and highest energies (not its seconds).
#[derive(Debug, PartialEq)]
struct Record {
    iterations: usize,
    converged: bool,
    saddle_energy: u64,
    forward_barrier: u64,
    images: u64,
    history: u64,
}

/// The cases: a name, and the `[neb]` lines that replace the default scene's
/// `optimizer` and `shift` lines (its iteration cap of 500 kept: some bands
/// converge, some end at the cap, and both are compared).
const CASES: [(&str, &str); 7] = [
    ("newton", "optimizer = \"newton\"\nshift = 10.0"),
    (
        "fire-none",
        "optimizer = \"fire\"\npreconditioner = \"none\"",
    ),
    (
        "fire-hessian",
        "optimizer = \"fire\"\npreconditioner = \"hessian\"",
    ),
    (
        "fire-local",
        "optimizer = \"fire\"\npreconditioner = \"local\"\nshift = 10.0\nrefresh = 10",
    ),
    (
        "lbfgs-none",
        "optimizer = \"lbfgs\"\npreconditioner = \"none\"",
    ),
    (
        "lbfgs-hessian",
        "optimizer = \"lbfgs\"\npreconditioner = \"hessian\"",
    ),
    (
        "lbfgs-local",
        "optimizer = \"lbfgs\"\npreconditioner = \"local\"\nshift = 10.0\nrefresh = 10",
    ),
];

/// The values of the code before the change (see the module's documentation).
const RECORDS: [(&str, Record); 7] = [
    (
        "newton",
        Record {
            iterations: 38,
            converged: true,
            saddle_energy: 0x4023630b8135e3cc,
            forward_barrier: 0x4014579f74901ab6,
            images: 0x040bfa012ffba8cf,
            history: 0x9ec1171e8b612aef,
        },
    ),
    (
        "fire-none",
        Record {
            iterations: 500,
            converged: false,
            saddle_energy: 0x406ac42cf0a03fd7,
            forward_barrier: 0x406a57f99e0f78df,
            images: 0xb02612a586704907,
            history: 0x8d3374a060664e9d,
        },
    ),
    (
        "fire-hessian",
        Record {
            iterations: 500,
            converged: false,
            saddle_energy: 0x402329f92b972a84,
            forward_barrier: 0x4014563a732e5858,
            images: 0xdc9583dee59ce2e1,
            history: 0x09b7880efc489471,
        },
    ),
    (
        "fire-local",
        Record {
            iterations: 392,
            converged: true,
            saddle_energy: 0x4023630b8135e3ce,
            forward_barrier: 0x4014579f74901aba,
            images: 0x798fe65c90409815,
            history: 0xe0ce533355a18f30,
        },
    ),
    (
        "lbfgs-none",
        Record {
            iterations: 500,
            converged: false,
            saddle_energy: 0x403153e9059555bb,
            forward_barrier: 0x4029747e0d24463d,
            images: 0x615cb1a3a00979a8,
            history: 0x366b77848fa6c8db,
        },
    ),
    (
        "lbfgs-hessian",
        Record {
            iterations: 500,
            converged: false,
            saddle_energy: 0x4023630b8135e1ef,
            forward_barrier: 0x4014579f74901bde,
            images: 0xd4453d19cc7838a2,
            history: 0xf8909351811d711d,
        },
    ),
    (
        "lbfgs-local",
        Record {
            iterations: 125,
            converged: true,
            saddle_energy: 0x4023630b8135e3cb,
            forward_barrier: 0x4014579f74901ab4,
            images: 0x94fabf3c7b02abaa,
            history: 0x71aa70eb550f3372,
        },
    ),
];

/// The default scene with the `[neb]` lines of a case.
fn scene(lines: &str) -> Scene {
    let text = common::config("default").source;
    let mut out = String::new();
    for line in text.lines() {
        let key = line.split('=').next().unwrap_or("").trim();
        match key {
            "optimizer" => {
                out.push_str(lines);
                out.push('\n');
            }
            "shift" => {}
            _ => {
                out.push_str(line);
                out.push('\n');
            }
        }
    }
    Scene::from_toml(&out, "default", "configs/default.toml").unwrap()
}

/// FNV-1a over the bits of `numbers`, in order.
fn hash<'a>(numbers: impl IntoIterator<Item = &'a f64>) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325;
    for x in numbers {
        for b in x.to_bits().to_le_bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x100000001b3);
        }
    }
    h
}

#[test]
fn every_optimizer_takes_the_steps_of_the_loops_before_the_skeleton() {
    let record = std::env::var_os("PELLICLE_RECORD").is_some();
    let base = scene(CASES[0].1);
    let model = Model::new(&base);
    let end = |g: &str| {
        transition::endpoint(
            &base,
            &model,
            &g.parse::<Guess>().unwrap(),
            None::<common::Quiet>,
        )
        .unwrap()
    };
    let (a, b) = (end("twist:2"), end("twist:-2"));
    let mut got = vec![];
    for (name, lines) in CASES {
        let sc = scene(lines);
        assert_eq!(
            sc.solver, base.solver,
            "{name}: only the band's settings differ"
        );
        let t =
            transition::run(&sc, &model, &a, &b, None, &mut pellicle::numerics::Silent).unwrap();
        let r = Record {
            iterations: t.band.iterations,
            converged: t.band.converged,
            saddle_energy: t.saddle.energy.to_bits(),
            forward_barrier: t.profile.forward_barrier.to_bits(),
            images: hash(t.band.images.iter().flatten()),
            history: hash(
                t.band
                    .history
                    .iter()
                    .flat_map(|r| [&r.max_force, &r.max_energy]),
            ),
        };
        println!(
            "    (\n        {name:?},\n        Record {{\n            iterations: {},\n            converged: {},\n            saddle_energy: {:#018x},\n            forward_barrier: {:#018x},\n            images: {:#018x},\n            history: {:#018x},\n        }},\n    ),",
            r.iterations, r.converged, r.saddle_energy, r.forward_barrier, r.images, r.history
        );
        got.push((name, r));
    }
    if record {
        return;
    }
    assert_eq!(got.len(), RECORDS.len());
    for ((name, r), (want_name, want)) in got.iter().zip(&RECORDS) {
        assert_eq!(name, want_name);
        assert_eq!(r, want, "{name}");
    }
}
