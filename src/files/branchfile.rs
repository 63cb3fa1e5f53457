//! Branch files (format `pellicle-branch`): the branches of `pellicle continue`,
//! one group per branch with one row per point, and the located bifurcations.

use crate::error::Result;
use crate::files::h5::{self, attr_f64, attr_str, attr_u64, dataset, err, mask, write_atomically};
use crate::jobs::branch::{BranchRecord, Continuation};
use crate::numerics::continuation::Kind;
use crate::physics::energy::TERM_NAMES;
use std::path::Path;

/// Value of the root attribute `format` of a branch file.
pub const FORMAT: &str = "pellicle-branch";

/// Value of the root attribute `format_version`: 2 names every dataset's
/// dimensions with HDF5 dimension scales (`point`, an integer coordinate in
/// each branch's groups, `eigenvalue`, `coefficient`, `sample`,
/// `bifurcation`, `jump`, `band`) and gives each a `long_name`; its arrays
/// are those of version 1.
pub const FORMAT_VERSION: u64 = 2;

/// Writes `c` to `path` atomically (see [`write_atomically`]).
pub fn write_branches(path: &Path, c: &Continuation) -> Result<()> {
    write_atomically(path, |file| {
        (|| -> hdf5::Result<()> {
            attr_str(file, "format", FORMAT)?;
            attr_u64(file, "format_version", FORMAT_VERSION)?;
            attr_str(file, "pellicle_version", env!("CARGO_PKG_VERSION"))?;
            attr_str(file, "scene", &c.scene.source)?;
            attr_str(file, "given_scene", &c.given)?;
            attr_str(file, "scene_name", &c.scene.name)?;
            attr_str(file, "model", c.scene.model.name())?;
            attr_str(file, "parameter", &c.key)?;
            attr_f64(file, "from", c.settings.from)?;
            attr_f64(file, "to", c.settings.to)?;
            attr_str(file, "guess", &c.guess)?;
            attr_f64(file, "step", c.settings.step)?;
            attr_f64(file, "max_step", c.settings.max_step)?;
            attr_f64(file, "min_step", c.settings.min_step)?;
            attr_f64(file, "gradient_tol", c.settings.tol)?;
            attr_u64(file, "max_points", c.settings.max_points as u64)?;
            attr_u64(file, "branches", c.branches.len() as u64)?;
            if !c.jumps.is_empty() {
                write_jumps(&file.create_group("jumps")?, c)?;
            }
            let group = file.create_group("branches")?;
            for (k, b) in c.branches.iter().enumerate() {
                write_branch(&group.create_group(&format!("{k:03}"))?, c, b)?;
            }
            Ok(())
        })()
        .map_err(err(path))
    })
}

/// One branch's group.
fn write_branch(g: &hdf5::Group, c: &Continuation, b: &BranchRecord) -> hdf5::Result<()> {
    let points = &b.branch.points;
    let n = points.len();
    attr_str(g, "origin", &b.origin.describe())?;
    attr_str(g, "stop", b.branch.stop.describe())?;
    attr_u64(g, "points", n as u64)?;
    let col = |f: &dyn Fn(usize) -> f64| (0..n).map(f).collect::<Vec<f64>>();
    let units = "scene units of the parameter";
    h5::index(g, "point", n, "index of the point along the branch")?;
    dataset(
        g,
        "parameter",
        &col(&|i| points[i].lambda),
        &[("point", n)],
        units,
        &format!("the value of `{}` at each point", c.key),
    )?;
    dataset(
        g,
        "energy",
        &col(&|i| points[i].energy),
        &[("point", n)],
        "energy",
        "total energy",
    )?;
    let terms = g.create_group("terms")?;
    for (t, name) in TERM_NAMES.iter().enumerate() {
        if c.scene.model.has_term(t) {
            dataset(
                &terms,
                name,
                &col(&|i| b.terms[i][t]),
                &[("point", n)],
                "energy",
                &format!("the energy term {name}"),
            )?;
        }
    }
    dataset(
        g,
        "end_rotation",
        &b.end_rotation,
        &[("point", n)],
        "rad",
        "psi(L0): the rotation of the top end",
    )?;
    dataset(
        g,
        "gradient_norm",
        &col(&|i| points[i].gradient_norm),
        &[("point", n)],
        "energy/length",
        "|grad E|_{M^-1} of the converged corrector",
    )?;
    dataset(
        g,
        "unstable",
        &col(&|i| points[i].unstable as f64),
        &[("point", n)],
        "1",
        "number of negative eigenvalues of H v = mu M v (0: a minimum)",
    )?;
    let k = points.iter().map(|p| p.lowest.len()).min().unwrap_or(0);
    let lowest: Vec<f64> = points
        .iter()
        .flat_map(|p| p.lowest[..k].iter().copied())
        .collect();
    dataset(
        g,
        "lowest_eigenvalues",
        &lowest,
        &[("point", n), ("eigenvalue", k)],
        "energy/length^2",
        "the lowest eigenvalues mu of H v = mu M v (L2 metric), ascending; shape [point, k]",
    )?;
    dataset(
        g,
        "corrector_iterations",
        &col(&|i| points[i].iterations as f64),
        &[("point", n)],
        "1",
        "Newton steps of each point's corrector",
    )?;
    dataset(g, "step", &col(&|i| points[i].step), &[("point", n)], "1", "the arclength step that reached each point (in |(dx, dlambda/(to - from))|, x in the L2 metric; 0 at the first)")?;
    dataset(
        g,
        "slope",
        &col(&|i| points[i].slope),
        &[("point", n)],
        "scene units of the parameter",
        "d(parameter)/ds of the unit tangent (zero at a fold)",
    )?;
    let fields = c.scene.field_names();
    h5::dimension(g, "coefficient", b.coefficients[0][0].len())?;
    let coefficients = g.create_group("coefficients")?;
    for (f, name) in fields.iter().enumerate() {
        let len = b.coefficients[0][f].len();
        let data: Vec<f64> = b
            .coefficients
            .iter()
            .flat_map(|p| p[f].iter().copied())
            .collect();
        dataset(&coefficients, name, &data, &[("point", n), ("coefficient", len)], "field units", &format!("B-spline coefficients of {name} at each point (full array, fixed ones included); shape [point, coefficient]"))?;
    }
    let m = b.samples[0][0].len();
    h5::dimension(g, "sample", m)?;
    let samples = g.create_group("samples")?;
    for (k, (name, units, description)) in [
        (
            "v",
            "length",
            "the evenly spaced reference coordinate v in [0, L0] of each point's samples",
        ),
        ("r", "length", "radius r(v)"),
        ("psi", "rad", "rotation psi(v) about the axis"),
        ("z", "length", "height z(v) along the axis"),
    ]
    .into_iter()
    .enumerate()
    {
        let data: Vec<f64> = b
            .samples
            .iter()
            .flat_map(|s| s[k].iter().copied())
            .collect();
        dataset(
            &samples,
            name,
            &data,
            &[("point", n), ("sample", m)],
            units,
            &format!("{description}; shape [point, sample]"),
        )?;
    }
    let bif = &b.branch.bifurcations;
    if !bif.is_empty() {
        let m = bif.len();
        let bg = g.create_group("bifurcations")?;
        let bcol = |f: &dyn Fn(usize) -> f64| (0..m).map(f).collect::<Vec<f64>>();
        dataset(
            &bg,
            "point",
            &bcol(&|j| bif[j].index as f64),
            &[("bifurcation", m)],
            "1",
            "index of each bifurcation's point in the branch's rows",
        )?;
        dataset(
            &bg,
            "parameter",
            &bcol(&|j| points[bif[j].index].lambda),
            &[("bifurcation", m)],
            units,
            "the located parameter of each bifurcation",
        )?;
        dataset(
            &bg,
            "bracket",
            &bcol(&|j| bif[j].bracket),
            &[("bifurcation", m)],
            units,
            "width of the final bracket of the location in the parameter",
        )?;
        dataset(
            &bg,
            "crossing",
            &bcol(&|j| bif[j].crossing as f64),
            &[("bifurcation", m)],
            "1",
            "which eigenvalue crosses zero there (0 the lowest)",
        )?;
        let folds: Vec<u8> = bif.iter().map(|x| u8::from(x.kind == Kind::Fold)).collect();
        mask(&bg, "fold", &folds, "bifurcation", "1 where the bifurcation is a fold (the branch turns back), 0 where it is a branch point (another branch crosses, as at a symmetry-breaking pitchfork)")?;
        let model = crate::model::Model::new(&c.scene);
        let dofs = model.dofs();
        let modes = bg.create_group("mode")?;
        for (f, name) in fields.iter().enumerate() {
            let len = dofs.n();
            let mut data = vec![];
            for x in bif {
                let full: Vec<f64> = (0..len)
                    .map(|i| dofs.index(i, f).map_or(0.0, |k| x.mode[k]))
                    .collect();
                data.extend(full);
            }
            dataset(&modes, name, &data, &[("bifurcation", m), ("coefficient", len)], "field units", &format!("the critical eigenvector's {name} coefficients (zero at fixed ones), M-normalized; shape [bifurcation, coefficient]"))?;
        }
    }
    Ok(())
}

/// The snap-throughs: one row per jump, and each jump's barrier rows.
fn write_jumps(g: &hdf5::Group, c: &Continuation) -> hdf5::Result<()> {
    let jumps = &c.jumps;
    let n = jumps.len();
    let col = |f: &dyn Fn(usize) -> f64| (0..n).map(f).collect::<Vec<f64>>();
    let units = "scene units of the parameter";
    dataset(
        g,
        "branch",
        &col(&|i| jumps[i].branch as f64),
        &[("jump", n)],
        "1",
        "the branch (index into branches/) whose minimum disappears at the fold",
    )?;
    dataset(
        g,
        "bifurcation",
        &col(&|i| jumps[i].bifurcation as f64),
        &[("jump", n)],
        "1",
        "the fold (index into the branch's bifurcations/)",
    )?;
    dataset(
        g,
        "fold",
        &col(&|i| jumps[i].fold),
        &[("jump", n)],
        units,
        "the fold's parameter",
    )?;
    dataset(
        g,
        "past",
        &col(&|i| jumps[i].past),
        &[("jump", n)],
        units,
        "the parameter just past the fold where the shape is relaxed",
    )?;
    dataset(
        g,
        "fold_energy",
        &col(&|i| jumps[i].fold_energy),
        &[("jump", n)],
        "energy",
        "energy at the fold",
    )?;
    dataset(
        g,
        "energy",
        &col(&|i| jumps[i].energy),
        &[("jump", n)],
        "energy",
        "energy of the minimum the shape falls to",
    )?;
    dataset(
        g,
        "fold_end_rotation",
        &col(&|i| jumps[i].fold_end_rotation),
        &[("jump", n)],
        "rad",
        "psi(L0) at the fold",
    )?;
    dataset(
        g,
        "end_rotation",
        &col(&|i| jumps[i].end_rotation),
        &[("jump", n)],
        "rad",
        "psi(L0) of the minimum the shape falls to",
    )?;
    h5::dimension(g, "coefficient", jumps[0].coefficients[0].len())?;
    let coefficients = g.create_group("coefficients")?;
    for (f, name) in c.scene.field_names().iter().enumerate() {
        let len = jumps[0].coefficients[f].len();
        let data: Vec<f64> = jumps
            .iter()
            .flat_map(|j| j.coefficients[f].iter().copied())
            .collect();
        dataset(&coefficients, name, &data, &[("jump", n), ("coefficient", len)], "field units", &format!("B-spline coefficients of {name} of the minimum the shape falls to; shape [jump, coefficient]"))?;
    }
    for (i, j) in jumps.iter().enumerate() {
        let b = g.create_group(&format!("barriers/{i:03}"))?;
        attr_str(&b, "stop", &j.barriers_stop)?;
        let rows = &j.barriers;
        let m = rows.len();
        let rcol = |f: &dyn Fn(&crate::jobs::branch::BarrierRow) -> f64| {
            rows.iter().map(f).collect::<Vec<f64>>()
        };
        dataset(&b, "parameter", &rcol(&|r| r.lambda), &[("band", m)], units, "the parameter of each band (the branch's stable points before the fold, nearest first)")?;
        dataset(
            &b,
            "forward",
            &rcol(&|r| r.forward),
            &[("band", m)],
            "energy",
            "saddle energy minus the energy of the minimum that disappears at the fold",
        )?;
        dataset(
            &b,
            "backward",
            &rcol(&|r| r.backward),
            &[("band", m)],
            "energy",
            "saddle energy minus the energy of the minimum it falls to",
        )?;
        dataset(
            &b,
            "first_order",
            &rcol(&|r| f64::from(u8::from(r.first_order))),
            &[("band", m)],
            "1",
            "1 where the band's saddle has exactly one negative eigenvalue",
        )?;
        dataset(
            &b,
            "iterations",
            &rcol(&|r| r.iterations as f64),
            &[("band", m)],
            "1",
            "band iterations",
        )?;
    }
    Ok(())
}
