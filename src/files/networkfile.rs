//! Network files (format `pellicle-network`): the minima of `pellicle minima`,
//! the other critical points found, the bands between neighbouring minima and
//! their disconnectivity tree; read back as the graph `neb --network` runs on.

use crate::error::{Error, Result};
use crate::files::h5::{self, attr_bool, attr_str, attr_u64, dataset, err, write_atomically};
use crate::jobs::lowest::Graph;
use crate::jobs::minima::Network;
use crate::model::Model;
use crate::numerics::network;
use crate::scene::Scene;
use std::path::Path;

/// Value of the root attribute `format` of a network file.
pub const FORMAT: &str = "pellicle-network";

/// Value of the root attribute `format_version`: 3 adds the disconnectivity
/// tree (`tree/*` on `join`), the symmetries (`symmetries`, of which
/// `mirror_symmetric` is one) and the search's account (`search/*`
/// attributes); 2 named every dataset's dimensions with HDF5 dimension scales
/// (`minimum`, `coefficient`, `saddle`, `edge`) and gave each a `long_name`;
/// its arrays were those of version 1.
pub const FORMAT_VERSION: u64 = 3;

/// Writes `net` to `path` atomically (see [`write_atomically`]).
pub fn write_network(path: &Path, net: &Network) -> Result<()> {
    write_atomically(path, |file| {
        (|| -> hdf5::Result<()> {
            attr_str(file, "format", FORMAT)?;
            attr_u64(file, "format_version", FORMAT_VERSION)?;
            attr_str(file, "pellicle_version", env!("CARGO_PKG_VERSION"))?;
            attr_str(file, "scene", &net.scene.source)?;
            attr_str(file, "scene_name", &net.scene.name)?;
            attr_str(file, "model", net.scene.model.name())?;
            attr_str(file, "guesses", &net.guesses.join(","))?;
            attr_bool(file, "mirror_symmetric", net.mirror())?;
            let symmetries: Vec<&str> = net.symmetries.iter().map(|m| m.name()).collect();
            attr_str(file, "symmetries", &symmetries.join(","))?;
            write_report(&file.create_group("search")?, &net.report)?;
            let m = &net.minima;
            let n = m.len();
            let g = file.create_group("minima")?;
            attr_u64(&g, "count", n as u64)?;
            let col = |f: &dyn Fn(usize) -> f64| (0..n).map(f).collect::<Vec<f64>>();
            dataset(&g, "energy", &col(&|i| m[i].critical.energy), &[("minimum", n)], "energy", "energy of each minimum, ascending")?;
            dataset(&g, "class", &col(&|i| m[i].class as f64), &[("minimum", n)], "1", "minima that the scene's symmetries (the mirror psi -> -psi, the flip v -> L0 - v, where they are symmetries) map onto each other share a class")?;
            dataset(&g, "end_rotation", &col(&|i| m[i].end_rotation), &[("minimum", n)], "rad", "psi(L0)")?;
            dataset(&g, "folds_back", &col(&|i| f64::from(u8::from(m[i].folds_back))), &[("minimum", n)], "1", "1 where the profile turns back along the axis (z' < 0 at a sample): a fold that may pass through itself")?;
            attr_str(&g, "found", &m.iter().map(|c| c.critical.found.as_str()).collect::<Vec<_>>().join("; "))?;
            h5::dimension(&g, "coefficient", m.first().map_or(0, |c| c.coefficients[0].len()))?;
            let coefficients = g.create_group("coefficients")?;
            for (f, name) in net.scene.field_names().iter().enumerate() {
                let len = m.first().map_or(0, |c| c.coefficients[f].len());
                let data: Vec<f64> = m.iter().flat_map(|c| c.coefficients[f].iter().copied()).collect();
                dataset(&coefficients, name, &data, &[("minimum", n), ("coefficient", len)], "field units", &format!("B-spline coefficients of {name} of each minimum (full array); shape [minimum, coefficient]"))?;
            }
            let checks: Vec<(String, &crate::jobs::stability::Stability)> = m
                .iter()
                .enumerate()
                .filter_map(|(k, c)| c.stability.as_ref().map(|s| (format!("minimum {k}"), s)))
                .collect();
            if checks.len() == n {
                let states: Vec<(&str, &crate::jobs::stability::Stability, bool)> =
                    checks.iter().map(|(name, s)| (name.as_str(), *s, false)).collect();
                crate::files::stability::write(&g, &states)?;
            }
            write_saddles(file, &net.saddles)?;
            write_edges(file, &net.edges)?;
            if !net.tree.is_empty() {
                write_tree(&file.create_group("tree")?, &net.tree)?;
            }
            Ok(())
        })()
        .map_err(err(path))
    })
}

/// The group `saddles` (where there are any): each critical point with
/// unstable directions, ascending in energy.
pub(crate) fn write_saddles(
    file: &hdf5::File,
    s: &[crate::numerics::deflation::Critical],
) -> hdf5::Result<()> {
    if !s.is_empty() {
        let k = s.len();
        let g = file.create_group("saddles")?;
        let col = |f: &dyn Fn(usize) -> f64| (0..k).map(f).collect::<Vec<f64>>();
        dataset(
            &g,
            "energy",
            &col(&|i| s[i].energy),
            &[("saddle", k)],
            "energy",
            "energy of each critical point with unstable directions found by the search, ascending",
        )?;
        dataset(
            &g,
            "unstable",
            &col(&|i| s[i].unstable as f64),
            &[("saddle", k)],
            "1",
            "its number of negative eigenvalues of H v = mu M v",
        )?;
        attr_str(
            &g,
            "found",
            &s.iter()
                .map(|c| c.found.as_str())
                .collect::<Vec<_>>()
                .join("; "),
        )?;
    }
    Ok(())
}

/// The group `edges` (where there are any): each converged band's
/// barriers and images.
pub(crate) fn write_edges(file: &hdf5::File, e: &[crate::jobs::minima::Edge]) -> hdf5::Result<()> {
    if !e.is_empty() {
        let k = e.len();
        let g = file.create_group("edges")?;
        let col = |f: &dyn Fn(usize) -> f64| (0..k).map(f).collect::<Vec<f64>>();
        dataset(
            &g,
            "from",
            &col(&|i| e[i].from as f64),
            &[("edge", k)],
            "1",
            "index into minima/ of the band's start",
        )?;
        dataset(
            &g,
            "to",
            &col(&|i| e[i].to as f64),
            &[("edge", k)],
            "1",
            "index into minima/ of the band's end",
        )?;
        dataset(
            &g,
            "saddle_energy",
            &col(&|i| e[i].saddle_energy),
            &[("edge", k)],
            "energy",
            "the band's saddle energy (refined where the refinement succeeded)",
        )?;
        dataset(
            &g,
            "forward",
            &col(&|i| e[i].forward),
            &[("edge", k)],
            "energy",
            "saddle energy minus the start's energy",
        )?;
        dataset(
            &g,
            "backward",
            &col(&|i| e[i].backward),
            &[("edge", k)],
            "energy",
            "saddle energy minus the end's energy",
        )?;
        dataset(
            &g,
            "first_order",
            &col(&|i| f64::from(u8::from(e[i].first_order))),
            &[("edge", k)],
            "1",
            "1 where its saddle has exactly one negative eigenvalue",
        )?;
        dataset(
            &g,
            "iterations",
            &col(&|i| e[i].iterations as f64),
            &[("edge", k)],
            "1",
            "band iterations",
        )?;
        dataset(&g, "mirrored", &col(&|i| e[i].mirrored.map_or(-1.0, |(a, _)| a as f64)), &[("edge", k)], "1", "-1 for a band of its own; else the start (index into minima/) of the band whose symmetric image this is, whose barriers it has by symmetry")?;
        write_bands(&g, e)?;
    }
    Ok(())
}

/// `edges/band`: each edge's band, its images' free coefficients (where
/// every band has as many images), for `neb --network`.
fn write_bands(g: &hdf5::Group, edges: &[crate::jobs::minima::Edge]) -> hdf5::Result<()> {
    let m = edges[0].band.len();
    let dim = edges[0].band.first().map_or(0, Vec::len);
    if m == 0
        || edges
            .iter()
            .any(|e| e.band.len() != m || e.band.iter().any(|x| x.len() != dim))
    {
        return Ok(());
    }
    let data: Vec<f64> = edges
        .iter()
        .flat_map(|e| e.band.iter().flatten().copied())
        .collect();
    dataset(
        g,
        "band",
        &data,
        &[("edge", edges.len()), ("image", m), ("free_coefficient", dim)],
        "field units",
        "each converged band's images (the free coefficients, from its start to its end): the start of neb --network",
    )
}

/// A network file read back as the graph `neb --network` runs on.
pub fn read_graph(path: &Path, scene: &Scene, model: &Model) -> Result<Graph> {
    let file = open_for(path, scene)?;
    let e = err(path);
    let read = |name: &str| {
        file.dataset(name)
            .and_then(|d| h5::read_f64s(&d))
            .map_err(&e)
    };
    let n = scene.discretization.n;
    let fields = scene
        .field_names()
        .iter()
        .map(|f| read(&format!("minima/coefficients/{f}")))
        .collect::<Result<Vec<_>>>()?;
    let count = fields[0].len() / n.max(1);
    if fields
        .iter()
        .any(|c| c.len() != count * n || c.iter().any(|x| !x.is_finite()))
    {
        return Err(Error::file(
            path,
            format!("`minima/coefficients` are not {n} finite numbers per field for each minimum"),
        ));
    }
    let minima: Vec<Vec<f64>> = (0..count)
        .map(|k| {
            let full: Vec<Vec<f64>> = fields
                .iter()
                .map(|c| c[k * n..(k + 1) * n].to_vec())
                .collect();
            model.dofs().free_of(&full)
        })
        .collect();
    let edges = read_edges(&file, path, count, model.dofs().free())?;
    Ok(Graph { minima, edges })
}

/// The network file `path` opened, refused by name unless it is one and
/// belongs to `scene` (the same configuration space and energy).
pub(crate) fn open_for(path: &Path, scene: &Scene) -> Result<hdf5::File> {
    let file = h5::open(path, FORMAT, "network")?;
    let stored = h5::stored_scene(&file, path, "stored")?;
    let diff = scene.differences(&stored);
    if !diff.is_empty() {
        return Err(Error::Mismatch {
            path: path.to_path_buf(),
            reason: format!(
                "this network belongs to another scene (`{}`): its {} differ from scene `{}`; run `pellicle minima` on this scene",
                stored.name,
                diff.join(", "),
                scene.name
            ),
        });
    }
    Ok(file)
}

/// The edges of the network file `file` (at `path`, of `count` minima of
/// `dim` free coefficients): each with its band where the file stores them
/// (`edges/band`), refused by name where an index or an energy is bad.
pub(crate) fn read_edges(
    file: &hdf5::File,
    path: &Path,
    count: usize,
    dim: usize,
) -> Result<Vec<(network::Edge, Vec<Vec<f64>>)>> {
    let e = err(path);
    let read = |name: &str| {
        file.dataset(name)
            .and_then(|d| h5::read_f64s(&d))
            .map_err(&e)
    };
    let mut edges = vec![];
    if file.link_exists("edges") {
        let (from, to, top) = (
            read("edges/from")?,
            read("edges/to")?,
            read("edges/saddle_energy")?,
        );
        let bands = file.dataset("edges/band").ok();
        let band_data = bands.as_ref().map(h5::read_f64s).transpose().map_err(&e)?;
        let m = bands
            .as_ref()
            .map_or(0, |b| b.shape().get(1).copied().unwrap_or(0));
        let index =
            |x: f64| (x.fract() == 0.0 && x >= 0.0 && (x as usize) < count).then_some(x as usize);
        for k in 0..from.len() {
            let (Some(a), Some(b)) = (index(from[k]), to.get(k).copied().and_then(index)) else {
                return Err(Error::file(path, format!("`edges/from` and `edges/to` of edge {k} are not indices of its {count} minima")));
            };
            let saddle = top
                .get(k)
                .copied()
                .filter(|x| x.is_finite())
                .ok_or_else(|| {
                    Error::file(
                        path,
                        format!("`edges/saddle_energy` of edge {k} is missing or not finite"),
                    )
                })?;
            let band = match &band_data {
                Some(d) if d.len() == from.len() * m * dim => (0..m)
                    .map(|i| d[(k * m + i) * dim..(k * m + i + 1) * dim].to_vec())
                    .collect(),
                Some(_) => {
                    return Err(Error::file(
                        path,
                        format!(
                            "`edges/band` is not {} bands of images of {dim} free coefficients",
                            from.len()
                        ),
                    ));
                }
                None => vec![],
            };
            edges.push((network::Edge { a, b, top: saddle }, band));
        }
    }
    Ok(edges)
}

/// The group `search`: what each part of the search added (attributes).
pub(crate) fn write_report(g: &hdf5::Group, r: &crate::jobs::minima::Report) -> hdf5::Result<()> {
    for (name, value) in [
        ("guesses", r.guesses),
        ("from_guesses", r.from_guesses),
        ("from_images", r.from_images),
        ("carried", r.carried),
        ("from_deflation", r.from_deflation),
        ("from_bands", r.from_bands),
        ("deflation_rounds", r.rounds),
        ("band_passes", r.passes),
    ] {
        attr_u64(g, name, value as u64)?;
    }
    attr_bool(g, "settled", r.settled)?;
    attr_bool(g, "closed", r.closed)
}

/// The group `tree`: the disconnectivity tree, one join per row on `join`
/// (minima are the sets `0 … K−1`, join `j` makes the set `K + j`).
pub(crate) fn write_tree(
    g: &hdf5::Group,
    t: &[crate::numerics::network::Join],
) -> hdf5::Result<()> {
    let k = t.len();
    let col =
        |f: &dyn Fn(&crate::numerics::network::Join) -> f64| t.iter().map(f).collect::<Vec<f64>>();
    let on = [("join", k)];
    dataset(
        g,
        "energy",
        &col(&|j| j.energy),
        &on,
        "energy",
        "the saddle energy at which the two sets join (ascending)",
    )?;
    dataset(g, "left", &col(&|j| j.left as f64), &on, "1", "one set joined: a minimum (index into minima/, below the minima's count K) or the set of join j (K + j)")?;
    dataset(
        g,
        "right",
        &col(&|j| j.right as f64),
        &on,
        "1",
        "the other set joined, numbered as left",
    )?;
    dataset(
        g,
        "edge",
        &col(&|j| j.edge as f64),
        &on,
        "1",
        "the band (index into edges/) whose saddle joins them",
    )?;
    Ok(())
}
