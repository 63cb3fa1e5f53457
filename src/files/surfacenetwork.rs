//! Network files of a scene with `discretization.n_u` (`pellicle minima` on
//! shapes without axial symmetry; `docs/files.md`, "Network files"): the
//! format and version of an axisymmetric network file, with the 2-D minima
//! in `minima` — each field's coefficients on `(minimum, coefficient_v,
//! coefficient_u)`, the basis in `u`, every minimum's re-evaluation on the
//! finer rule and turned, and its turned copies — and the same `search`,
//! `saddles`, `edges` and `tree` groups; read back as the graph `neb
//! --network` runs on ([`read_graph`]).

use crate::error::{Error, Result};
use crate::files::h5::{self, attr_str, attr_u64, dataset, err, write_atomically};
use crate::files::networkfile::{self, write_edges, write_report, write_saddles, write_tree};
use crate::files::surfaceshape::{write_basis, write_checks, write_coefficients};
use crate::jobs::lowest::Graph;
use crate::jobs::surface_minima::SurfaceNetwork;
use crate::model::surface::SurfaceModel;
use crate::scene::Scene;
use std::path::Path;

/// Writes `net` (of the 2-D model `surface`) to `path` atomically.
pub fn write(path: &Path, net: &SurfaceNetwork, surface: &SurfaceModel) -> Result<()> {
    write_atomically(path, |file| fill(file, net, surface).map_err(err(path)))
}

fn fill(file: &hdf5::File, net: &SurfaceNetwork, surface: &SurfaceModel) -> hdf5::Result<()> {
    let scene = &net.scene;
    attr_str(file, "format", networkfile::FORMAT)?;
    attr_u64(file, "format_version", networkfile::FORMAT_VERSION)?;
    attr_str(file, "pellicle_version", env!("CARGO_PKG_VERSION"))?;
    attr_str(file, "scene", &scene.source)?;
    attr_str(file, "scene_name", &scene.name)?;
    attr_str(file, "model", scene.model.name())?;
    attr_str(file, "guesses", &net.guesses.join(","))?;
    h5::attr_bool(file, "mirror_symmetric", net.symmetries.contains(&"mirror"))?;
    attr_str(file, "symmetries", &net.symmetries.join(","))?;
    write_report(&file.create_group("search")?, &net.report)?;
    write_minima(&file.create_group("minima")?, net, surface)?;
    write_saddles(file, &net.saddles)?;
    write_edges(file, &net.edges)?;
    if !net.tree.is_empty() {
        write_tree(&file.create_group("tree")?, &net.tree)?;
    }
    Ok(())
}

/// The group `minima`: energies, classes, turned copies, the 2-D
/// coefficients and each minimum's checks.
fn write_minima(g: &hdf5::Group, net: &SurfaceNetwork, surface: &SurfaceModel) -> hdf5::Result<()> {
    let m = &net.minima;
    let n = m.len();
    attr_u64(g, "count", n as u64)?;
    let col = |f: &dyn Fn(usize) -> f64| (0..n).map(f).collect::<Vec<f64>>();
    let on = [("minimum", n)];
    dataset(
        g,
        "energy",
        &col(&|i| m[i].critical.energy),
        &on,
        "energy",
        "energy of each minimum, ascending",
    )?;
    dataset(g, "class", &col(&|i| m[i].class as f64), &on, "1", "minima that the mirror (u -> -u, psi -> -psi, where it is a symmetry) maps onto each other share a class")?;
    dataset(
        g,
        "end_rotation",
        &col(&|i| m[i].end_rotation),
        &on,
        "rad",
        "psi(L0) averaged over u",
    )?;
    dataset(g, "turned_copies", &col(&|i| m[i].turned_copies as f64), &on, "1", "copies of each minimum turned about the axis that the search met and did not keep (where every turn is a symmetry)")?;
    attr_str(
        g,
        "found",
        &m.iter()
            .map(|c| c.critical.found.as_str())
            .collect::<Vec<_>>()
            .join("; "),
    )?;
    write_basis(g, &net.scene, surface)?;
    let xs: Vec<Vec<f64>> = m.iter().map(|c| surface.free_of(&c.coefficients)).collect();
    let refs: Vec<&[f64]> = xs.iter().map(Vec::as_slice).collect();
    write_coefficients(g, &net.scene, surface, &refs, Some("minimum"))?;
    let rules: Vec<_> = m.iter().map(|c| c.rule).collect();
    write_checks(g, &rules, "minimum")
}

/// A 2-D network file read back as the graph `neb --network` runs on
/// `surface` (the model of `scene`); refused by name where it belongs to
/// another scene or its coefficients are not `n_v × n_u` finite numbers per
/// field and minimum.
pub fn read_graph(path: &Path, scene: &Scene, surface: &SurfaceModel) -> Result<Graph> {
    let file = networkfile::open_for(path, scene)?;
    let per = surface.n_u() * surface.n_v();
    let read = |name: &str| -> Result<Vec<f64>> {
        file.dataset(&format!("minima/coefficients/{name}"))
            .and_then(|d| h5::read_f64s(&d))
            .map_err(err(path))
    };
    let fields = [read("r")?, read("psi")?, read("z")?];
    let count = fields[0].len() / per.max(1);
    if fields
        .iter()
        .any(|c| c.len() != count * per || c.iter().any(|x| !x.is_finite()))
    {
        return Err(Error::file(
            path,
            format!("`minima/coefficients` are not n_v × n_u = {per} finite numbers per field for each minimum"),
        ));
    }
    let minima: Vec<Vec<f64>> = (0..count)
        .map(|k| surface.free_of(&fields.clone().map(|c| c[k * per..(k + 1) * per].to_vec())))
        .collect();
    let edges = networkfile::read_edges(&file, path, count, surface.dofs().free())?;
    Ok(Graph { minima, edges })
}
