//! The command lines this program builds for itself (a sweep point's process,
//! `pellicle::cli::sweep::point_line`, through `pellicle::cli::argv`) parse
//! back, through the command line's own definitions, to the arguments they
//! were built from: every kind of point, negative numbers, floats that need
//! all their digits, defaults left out; and what cannot be passed on is
//! refused by name.

use clap::Parser;
use pellicle::cli::argv::{self, Global};
use pellicle::cli::line::{Cli, Command};
use pellicle::cli::{branch, compare, minima, neb, relax, sweep};
use pellicle::sweep::plan::{ContinueFile, Job};
use pellicle::sweep::run::Invocation;
use std::ffi::OsString;
use std::path::{Path, PathBuf};

/// `line` (after the program's name) parsed by the program's parser.
fn parse(line: Vec<OsString>) -> Cli {
    let all = std::iter::once(OsString::from("pellicle")).chain(line.clone());
    Cli::try_parse_from(all).unwrap_or_else(|e| panic!("{line:?} does not parse: {e}"))
}

/// The line of `command`'s arguments `args` under `--max-hours hours`,
/// parsed back.
fn round_trip<A: clap::Args + serde::Serialize>(name: &str, args: &A, hours: f64) -> Cli {
    parse(argv::line(&Global { max_hours: hours }, name, args).unwrap())
}

#[test]
fn every_command_with_every_field_set_parses_back_to_itself() {
    let hours = 0.1 + 0.2; // 0.30000000000000004: every digit must survive
    let g = Global { max_hours: hours };
    let r = relax::Args {
        scene: "a scene.toml".into(),
        guess: "twist:-0.5".into(),
        output: Some("out/x.h5".into()),
        adapt: Some(1e-7),
        max_n: 512,
        no_estimate: false,
    };
    assert_eq!(
        round_trip("relax", &r, hours),
        Cli {
            command: Command::Relax(r),
            global: g.clone()
        }
    );
    let n = neb::Args {
        scene: Some("s.toml".into()),
        from: None,
        to: None,
        initial: None,
        network: None,
        output: Some("-dash.h5".into()),
        adapt: Some(3e-4),
        max_n: 100,
        no_estimate: true,
        checkpoint: None,
        resume: None,
    };
    assert_eq!(
        round_trip("neb", &n, hours),
        Cli {
            command: Command::Neb(n),
            global: g.clone()
        }
    );
    let c = branch::Args {
        scene: Some("s.toml".into()),
        param: Some("boundary.delta".into()),
        to: Some(-1.25),
        from: Some(-1e-300),
        guess: "bulge:-2".into(),
        output: Some("b.h5".into()),
        step: Some(0.013),
        max_step: Some(1.0 / 3.0),
        max_points: Some(7),
        no_switch: false,
        switch_all: true,
        barriers: 0,
        checkpoint: Some("c.h5".into()),
        resume: None,
    };
    assert_eq!(
        round_trip("continue", &c, hours),
        Cli {
            command: Command::Continue(c),
            global: g.clone()
        }
    );
    let m = minima::Args {
        scene: "s.toml".into(),
        output: None,
        guesses: Some("twist:-8..8/0.1,cylinder".into()),
        neighbours: 0,
        rounds: 3,
        quiet: 1,
    };
    assert_eq!(
        round_trip("minima", &m, hours),
        Cli {
            command: Command::Minima(m),
            global: g.clone()
        }
    );
    let s = sweep::Args {
        sweep: "sw.toml".into(),
        jobs: 3,
        shard: Some("1/4".into()),
        status: false,
        merge: false,
    };
    assert_eq!(
        round_trip("sweep", &s, hours),
        Cli {
            command: Command::Sweep(s),
            global: g
        }
    );
}

#[test]
fn defaults_are_left_out_and_equal_the_parsers() {
    let plain: relax::Args = argv::defaults(&[Path::new("s.toml").as_os_str()]).unwrap();
    let line = argv::line(&Global { max_hours: 24.0 }, "relax", &plain).unwrap();
    assert_eq!(line, ["relax", "s.toml"].map(OsString::from));
    let Command::Relax(parsed) = parse(line).command else {
        panic!("not relax")
    };
    assert_eq!(parsed, plain);
    assert_eq!(plain.guess, "compressed");
    assert_eq!(plain.max_n, 4096);
    let c: branch::Args = argv::defaults(&[]).unwrap();
    assert_eq!(
        (c.barriers, c.guess.as_str(), c.scene),
        (8, "compressed", None)
    );
}

#[test]
fn a_list_argument_is_refused_by_name() {
    let a = compare::Args {
        scene: "r.toml".into(),
        k: vec![1e2, 1e3],
    };
    let e = argv::argv(&a).unwrap_err().to_string();
    assert!(e.contains("the argument k "), "{e}");
}

/// The parsed command of the point line of `invocation`.
fn point(invocation: Invocation) -> Command {
    parse(pellicle::cli::sweep::point_line(&invocation).unwrap()).command
}

#[test]
fn every_kind_of_sweep_point_parses_back_to_its_invocation() {
    let (scene, result, ck) = (
        Path::new("/s/p1.toml"),
        Path::new("/s/p1.h5"),
        Path::new("/s/p1.checkpoint.h5"),
    );
    let Command::Relax(r) = point(Invocation::Start {
        job: Job::Relax,
        scene,
        result,
        checkpoint: None,
        guess: Some("twist:-1"),
        continuation: None,
    }) else {
        panic!("not relax")
    };
    assert_eq!(
        (r.scene.as_path(), r.output.as_deref(), r.guess.as_str()),
        (scene, Some(result), "twist:-1")
    );
    assert_eq!((r.adapt, r.no_estimate), (None, false));
    let Command::Neb(n) = point(Invocation::Start {
        job: Job::Neb,
        scene,
        result,
        checkpoint: Some(ck),
        guess: None,
        continuation: None,
    }) else {
        panic!("not neb")
    };
    assert_eq!(
        (
            n.scene.as_deref(),
            n.output.as_deref(),
            n.checkpoint.as_deref()
        ),
        (Some(scene), Some(result), Some(ck))
    );
    let along = ContinueFile {
        param: "moduli.T".into(),
        to: -3.5,
        from: Some(-0.25),
    };
    let Command::Continue(c) = point(Invocation::Start {
        job: Job::Continue,
        scene,
        result,
        checkpoint: Some(ck),
        guess: None,
        continuation: Some(&along),
    }) else {
        panic!("not continue")
    };
    assert_eq!(
        (c.param.as_deref(), c.to, c.from),
        (Some("moduli.T"), Some(-3.5), Some(-0.25))
    );
    assert_eq!(
        (c.guess.as_str(), c.checkpoint.as_deref(), c.barriers),
        ("compressed", Some(ck), 8)
    );
    for job in [Job::Neb, Job::Continue] {
        let resumed = match point(Invocation::Resume {
            job,
            checkpoint: ck,
        }) {
            Command::Neb(a) => (a.resume, a.scene),
            Command::Continue(a) => (a.resume, a.scene),
            _ => panic!("{job:?} resumes as another command"),
        };
        assert_eq!(resumed, (Some(PathBuf::from(ck)), None));
    }
    let e = pellicle::cli::sweep::point_line(&Invocation::Resume {
        job: Job::Relax,
        checkpoint: ck,
    })
    .unwrap_err();
    assert!(e.to_string().contains("relax point"), "{e}");
}
