//! Files of the formats before stacked images (`tests/data/format-v4`, written
//! by an earlier binary and committed as it wrote them) read to the same
//! numbers, and today's path file (format 5) holds, image by image, exactly the
//! numbers the format-4 file of the same scene held.

mod common;

use pellicle::files::{pathfile, shapefile};
use pellicle::model::Model;
use pellicle::numerics::landscape::Landscape;
use pellicle::scene::Scene;
use std::path::{Path, PathBuf};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/format-v4")
        .join(name)
}

fn scene(name: &str) -> Scene {
    let path = data(name);
    Scene::from_toml(
        &std::fs::read_to_string(&path).unwrap(),
        "old",
        &path.display().to_string(),
    )
    .unwrap()
}

fn f64s(f: &hdf5::File, name: &str) -> Vec<f64> {
    f.dataset(name)
        .unwrap_or_else(|e| panic!("{name}: {e}"))
        .read_raw()
        .unwrap()
}

fn attr(g: &hdf5::Group, name: &str) -> f64 {
    g.attr(name).unwrap().read_scalar::<f64>().unwrap()
}

/// The images' groups of an old path file, in order.
fn image_groups(f: &hdf5::File) -> Vec<String> {
    let mut names = f.group("images").unwrap().member_names().unwrap();
    names.sort();
    names.iter().map(|n| format!("images/{n}")).collect()
}

/// `neb --initial` reads an old band: the coefficients it takes give, through
/// today's model, the energy each image's group stored (an independent route:
/// the group's own `energy` attribute).
#[test]
fn an_old_band_reads_to_its_stored_energies() {
    for (file, toml) in [
        ("path.h5", "tiny.toml"),
        ("path-reduced.h5", "tiny-reduced.toml"),
        ("path-chain.h5", "tiny-chain.toml"),
    ] {
        let sc = scene(toml);
        let model = Model::new(&sc);
        let band = pathfile::read_band(&data(file), &sc, &model).unwrap();
        let f = hdf5::File::open(data(file)).unwrap();
        assert_eq!(
            f.attr("format_version")
                .unwrap()
                .read_scalar::<u64>()
                .unwrap(),
            4
        );
        let groups = image_groups(&f);
        assert_eq!(band.len(), groups.len(), "{file}");
        assert!(band.len() >= 7, "{file}");
        for (x, g) in band.iter().zip(&groups) {
            let stored = attr(&f.group(g).unwrap(), "energy");
            let e = model.energy(x).unwrap();
            assert!(
                (e - stored).abs() <= 1e-12 * stored.abs().max(1e-3),
                "{file} {g}: {e} against {stored}"
            );
        }
    }
}

/// `inspect` and `neb --initial` take an old path file through the binary: the
/// barrier printed is the stored one, and a band started from the converged old
/// band ends where it started.
#[test]
fn the_binary_reads_old_path_and_shape_files() {
    let dir = common::tmpdir("old-files");
    let f = hdf5::File::open(data("path.h5")).unwrap();
    let barrier = f
        .attr("forward_barrier")
        .unwrap()
        .read_scalar::<f64>()
        .unwrap();
    let run = common::bin()
        .arg("inspect")
        .arg(data("path.h5"))
        .output()
        .unwrap();
    let text = common::success_stdout(&run);
    assert!(text.contains(&format!("{barrier:.6}")), "{barrier}: {text}");

    let out = dir.join("again.h5");
    let run = common::bin()
        .arg("neb")
        .arg(data("tiny.toml"))
        .arg("--initial")
        .arg(data("path.h5"))
        .arg("--no-estimate")
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    common::assert_exit(&run, 0);
    let again = hdf5::File::open(&out).unwrap();
    let b = again
        .attr("forward_barrier")
        .unwrap()
        .read_scalar::<f64>()
        .unwrap();
    assert!(
        (b - barrier).abs() < 1e-8 * barrier,
        "{b} against {barrier}"
    );

    // an old shape file is a guess: relaxing from it ends at its energy at once
    let saved = shapefile::read_shape(&data("shape.h5")).unwrap();
    let shape = dir.join("shape.h5");
    let run = common::bin()
        .arg("relax")
        .arg(data("tiny.toml"))
        .arg("--guess")
        .arg(data("shape.h5"))
        .arg("--no-estimate")
        .arg("-o")
        .arg(&shape)
        .output()
        .unwrap();
    common::assert_exit(&run, 0);
    let e = hdf5::File::open(&shape)
        .unwrap()
        .attr("energy")
        .unwrap()
        .read_scalar::<f64>()
        .unwrap();
    assert!(
        (e - saved.energy).abs() < 1e-10 * saved.energy,
        "{e} against {}",
        saved.energy
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The band of the same scene written today (format 5, stacked images) holds,
/// image by image, the numbers of the committed format-4 file: coefficients,
/// every sampled field and strain, the energy and its terms, the flags and
/// origins; with `output.surfaces = true` also the surfaces. (The band is the
/// same computation; a change of the solver that moves it by more than 1e-9
/// relative is a change of results this test is right to report.)
#[test]
fn a_format_5_file_holds_the_numbers_of_the_format_4_file_image_by_image() {
    let dir = common::tmpdir("format-5");
    // the scene of the old file, its surfaces stored
    let toml = std::fs::read_to_string(data("tiny.toml"))
        .unwrap()
        .replacen("[output]\n", "[output]\nsurfaces = true\n", 1);
    assert!(toml.contains("surfaces = true"));
    let scene_path = dir.join("tiny.toml");
    std::fs::write(&scene_path, toml).unwrap();
    let out = dir.join("path.h5");
    let run = common::bin()
        .arg("neb")
        .arg(&scene_path)
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    common::assert_exit(&run, 0);
    let (new, old) = (
        hdf5::File::open(&out).unwrap(),
        hdf5::File::open(data("path.h5")).unwrap(),
    );
    assert_eq!(
        new.attr("format_version")
            .unwrap()
            .read_scalar::<u64>()
            .unwrap(),
        5
    );
    let groups = image_groups(&old);
    let m = groups.len();
    assert_eq!(new.dataset("images/image").unwrap().size(), m);
    let close = |a: &[f64], b: &[f64], what: &str| {
        assert_eq!(a.len(), b.len(), "{what}");
        for (x, y) in a.iter().zip(b) {
            assert!(
                (x - y).abs() <= 1e-9 * y.abs().max(1.0),
                "{what}: {x} against {y}"
            );
        }
    };
    let samples: Vec<String> = old
        .group(&format!("{}/samples", groups[0]))
        .unwrap()
        .member_names()
        .unwrap()
        .into_iter()
        .filter(|n| n != "v")
        .collect();
    assert!(samples.len() >= 16, "{samples:?}");
    for name in &samples {
        let stacked = f64s(&new, &format!("images/{name}"));
        let nv = stacked.len() / m;
        for (k, g) in groups.iter().enumerate() {
            let was = f64s(&old, &format!("{g}/samples/{name}"));
            close(&stacked[k * nv..(k + 1) * nv], &was, &format!("{g} {name}"));
        }
    }
    for field in ["r", "psi", "z"] {
        let stacked = f64s(&new, &format!("images/coefficients/{field}"));
        let n = stacked.len() / m;
        for (k, g) in groups.iter().enumerate() {
            let was = f64s(&old, &format!("{g}/coefficients/{field}"));
            close(
                &stacked[k * n..(k + 1) * n],
                &was,
                &format!("{g} coefficients {field}"),
            );
        }
        let fixed: Vec<u8> = new
            .dataset(&format!("images/fixed/{field}"))
            .unwrap()
            .read_raw()
            .unwrap();
        let was: Vec<u8> = old
            .dataset(&format!("{}/fixed/{field}", groups[0]))
            .unwrap()
            .read_raw()
            .unwrap();
        assert_eq!(fixed, was, "fixed {field}");
    }
    let surface = f64s(&new, "images/surface");
    let per = surface.len() / m;
    let flags = |name: &str| -> Vec<u8> {
        new.dataset(&format!("images/{name}"))
            .unwrap()
            .read_raw()
            .unwrap()
    };
    let origins: Vec<String> = new
        .dataset("images/origin")
        .unwrap()
        .read_raw::<hdf5::types::VarLenUnicode>()
        .unwrap()
        .iter()
        .map(|s| s.to_string())
        .collect();
    for (k, g) in groups.iter().enumerate() {
        let group = old.group(g).unwrap();
        close(
            &surface[k * per..(k + 1) * per],
            &f64s(&old, &format!("{g}/surface/x")),
            g,
        );
        close(
            &[f64s(&new, "images/energy")[k]],
            &[attr(&group, "energy")],
            g,
        );
        let terms = old.group(&format!("{g}/energy")).unwrap();
        for term in ["rod_stretch", "twist", "connector_bending"] {
            close(
                &[f64s(&new, &format!("images/{term}"))[k]],
                &[attr(&terms, term)],
                term,
            );
        }
        let flag = |name: &str| group.attr(name).unwrap().read_scalar::<u8>().unwrap();
        assert_eq!(flags("is_endpoint")[k], flag("is_endpoint"), "{g}");
        assert_eq!(flags("is_minimum")[k], flag("is_minimum"), "{g}");
        let origin = match group.attr("origin") {
            Ok(a) => a
                .read_scalar::<hdf5::types::VarLenUnicode>()
                .unwrap()
                .to_string(),
            Err(_) => String::new(),
        };
        assert_eq!(origins[k], origin, "{g}");
    }
    // the endpoints' relaxations, now on `minimum`
    let status: Vec<f64> = f64s(&new, "chain/solver/gradient_norm");
    for (k, g) in [&groups[0], &groups[m - 1]].iter().enumerate() {
        let solver = old.group(&format!("{g}/solver")).unwrap();
        close(
            &[status[k]],
            &[attr(&solver, "gradient_norm")],
            "gradient_norm",
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A format-5 path file edited by hand is refused by name by `neb --initial`:
/// an image's row missing from one field's coefficients, a field's
/// coefficients missing, and more rows of coefficients than images.
#[test]
fn an_edited_format_5_file_is_refused_naming_the_array() {
    let dir = common::tmpdir("format-5-edited");
    let good = dir.join("good.h5");
    let run = common::bin()
        .arg("neb")
        .arg(data("tiny.toml"))
        .arg("--no-estimate")
        .arg("-o")
        .arg(&good)
        .output()
        .unwrap();
    common::assert_exit(&run, 0);
    let m = hdf5::File::open(&good)
        .unwrap()
        .dataset("images/image")
        .unwrap()
        .size();
    // rewrites `name` as `rows` rows of its width (or removes it for 0)
    let edit = |tag: &str, name: &str, rows: usize| -> PathBuf {
        let path = dir.join(format!("{tag}.h5"));
        std::fs::copy(&good, &path).unwrap();
        let f = hdf5::File::open_rw(&path).unwrap();
        let old = f.dataset(name).unwrap();
        let width = old.shape()[1];
        drop(old);
        f.unlink(name).unwrap();
        if rows > 0 {
            f.new_dataset::<f64>()
                .shape([rows, width])
                .create(name)
                .unwrap()
                .write_raw(&vec![1.0; rows * width])
                .unwrap();
        }
        // closed here, not when dropped: the command below must lock it
        f.close().unwrap();
        path
    };
    let refused = |path: &Path, names: &[&str]| {
        let run = common::bin()
            .arg("neb")
            .arg(data("tiny.toml"))
            .arg("--initial")
            .arg(path)
            .arg("--no-estimate")
            .arg("-o")
            .arg(dir.join("out.h5"))
            .output()
            .unwrap();
        let stderr = common::assert_exit(&run, 1);
        assert!(stderr.contains(&path.display().to_string()), "{stderr}");
        for n in names {
            assert!(stderr.contains(n), "{n}: {stderr}");
        }
        assert!(!dir.join("out.h5").exists(), "nothing is written");
    };
    refused(
        &edit("short", "images/coefficients/psi", m - 1),
        &["images/coefficients/psi", "shape"],
    );
    refused(
        &edit("missing", "images/coefficients/z", 0),
        &["images/coefficients/z"],
    );
    let long = dir.join("long.h5");
    std::fs::copy(&good, &long).unwrap();
    {
        let f = hdf5::File::open_rw(&long).unwrap();
        for field in ["r", "psi", "z"] {
            let name = format!("images/coefficients/{field}");
            let width = f.dataset(&name).unwrap().shape()[1];
            f.unlink(&name).unwrap();
            f.new_dataset::<f64>()
                .shape([m + 1, width])
                .create(name.as_str())
                .unwrap()
                .write_raw(&vec![1.0; (m + 1) * width])
                .unwrap();
        }
    }
    refused(&long, &["path/energy", &format!("{}", m + 1)]);
    std::fs::remove_dir_all(&dir).unwrap();
}
