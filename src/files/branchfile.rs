//! Branch files (format `pellicle-branch`): the branches of `pellicle continue`,
//! every point of every branch stacked on one `point` axis, the located
//! bifurcations and the snap-throughs with their barriers.

use crate::error::Result;
use crate::files::h5::{
    self, attr_f64, attr_str, attr_u64, dataset, err, mask, strings, write_atomically,
};
use crate::jobs::branch::Continuation;
use crate::jobs::branch_modes::{BranchModes, ModeBifurcation, PointModes};
use crate::numerics::continuation::Kind;
use crate::physics::energy::TERM_NAMES;
use std::path::Path;

/// Value of the root attribute `format` of a branch file.
pub const FORMAT: &str = "pellicle-branch";

/// Value of the root attribute `format_version`: 3 stacks the points of every
/// branch on one `point` axis in the group `branches` (each point's branch in
/// `branch_index`, each branch's `origin`, `stop`, `points` and `first_point`
/// on `branch`), the bifurcations of every branch on one `bifurcation` axis
/// and the barrier rows of every jump on one `band` axis, instead of a group
/// per branch and per jump. 2 named every dataset's dimensions with HDF5
/// dimension scales; its arrays were those of version 1. Versions 1 and 2 are
/// read by the Python package as before.
pub const FORMAT_VERSION: u64 = 3;

/// Writes `c` to `path` atomically (see [`write_atomically`]).
pub fn write_branches(path: &Path, c: &Continuation) -> Result<()> {
    write_branches_with(path, c, |_| Ok(()))
}

/// [`write_branches`], with what `more` writes into the file last.
pub fn write_branches_with(
    path: &Path,
    c: &Continuation,
    more: impl FnOnce(&hdf5::File) -> hdf5::Result<()>,
) -> Result<()> {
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
            write_branch_group(&file.create_group("branches")?, c)?;
            more(file)
        })()
        .map_err(err(path))
    })
}

/// The index of each branch's first point among the stacked points, and the
/// number of points in all.
fn first_points(c: &Continuation) -> (Vec<usize>, usize) {
    let mut first = Vec::with_capacity(c.branches.len());
    let mut total = 0;
    for b in &c.branches {
        first.push(total);
        total += b.branch.points.len();
    }
    (first, total)
}

/// The group `branches`: the branches on `branch`, every point of every
/// branch on `point` (branch 0's first), and the bifurcations.
fn write_branch_group(g: &hdf5::Group, c: &Continuation) -> hdf5::Result<()> {
    let (first, n) = first_points(c);
    let nb = c.branches.len();
    h5::index(g, "branch", nb, "index of the branch (0 through the start shape, then the side branches of its branch points)")?;
    let origins: Vec<String> = c.branches.iter().map(|b| b.origin.describe()).collect();
    let origins: Vec<&str> = origins.iter().map(String::as_str).collect();
    strings(g, "origin", &origins, "branch", "where each branch starts")?;
    let stops: Vec<&str> = c
        .branches
        .iter()
        .map(|b| b.branch.stop.describe())
        .collect();
    strings(g, "stop", &stops, "branch", "why each branch ends")?;
    let counts: Vec<f64> = c
        .branches
        .iter()
        .map(|b| b.branch.points.len() as f64)
        .collect();
    dataset(
        g,
        "points",
        &counts,
        &[("branch", nb)],
        "1",
        "the number of points of each branch",
    )?;
    let firsts: Vec<f64> = first.iter().map(|&f| f as f64).collect();
    dataset(
        g,
        "first_point",
        &firsts,
        &[("branch", nb)],
        "1",
        "index of each branch's first point on `point` (its points follow in order along it)",
    )?;
    h5::index(
        g,
        "point",
        n,
        "index of the point among the points of every branch, branch by branch",
    )?;
    let on = [("point", n)];
    let of_point: Vec<f64> = c
        .branches
        .iter()
        .enumerate()
        .flat_map(|(k, b)| std::iter::repeat_n(k as f64, b.branch.points.len()))
        .collect();
    dataset(
        g,
        "branch_index",
        &of_point,
        &on,
        "1",
        "the branch of each point (index on `branch`)",
    )?;
    let points: Vec<&crate::numerics::continuation::Point> =
        c.branches.iter().flat_map(|b| &b.branch.points).collect();
    let col = |f: &dyn Fn(&crate::numerics::continuation::Point) -> f64| {
        points.iter().map(|p| f(p)).collect::<Vec<f64>>()
    };
    let units = "scene units of the parameter";
    dataset(
        g,
        "parameter",
        &col(&|p| p.lambda),
        &on,
        units,
        &format!("the value of `{}` at each point", c.key),
    )?;
    dataset(
        g,
        "energy",
        &col(&|p| p.energy),
        &on,
        "energy",
        "total energy",
    )?;
    let terms = g.create_group("terms")?;
    for (t, name) in TERM_NAMES.iter().enumerate() {
        if c.scene.model.has_term(t) {
            let data: Vec<f64> = c
                .branches
                .iter()
                .flat_map(|b| b.terms.iter().map(|x| x[t]))
                .collect();
            dataset(
                &terms,
                name,
                &data,
                &on,
                "energy",
                &format!("the energy term {name}"),
            )?;
        }
    }
    let ends: Vec<f64> = c
        .branches
        .iter()
        .flat_map(|b| b.end_rotation.iter().copied())
        .collect();
    dataset(
        g,
        "end_rotation",
        &ends,
        &on,
        "rad",
        "psi(L0): the rotation of the top end",
    )?;
    dataset(
        g,
        "gradient_norm",
        &col(&|p| p.gradient_norm),
        &on,
        "energy/length",
        "|grad E|_{M^-1} of the converged corrector",
    )?;
    dataset(
        g,
        "unstable",
        &col(&|p| p.unstable as f64),
        &on,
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
        &col(&|p| p.iterations as f64),
        &on,
        "1",
        "Newton steps of each point's corrector",
    )?;
    dataset(g, "step", &col(&|p| p.step), &on, "1", "the arclength step that reached each point (in |(dx, dlambda/(to - from))|, x in the L2 metric; 0 at a branch's first)")?;
    dataset(
        g,
        "slope",
        &col(&|p| p.slope),
        &on,
        units,
        "d(parameter)/ds of the unit tangent (zero at a fold)",
    )?;
    write_point_fields(g, c, n)?;
    write_bifurcations(g, c, &first)?;
    match &c.modes {
        Some(modes) => write_modes(g, c, modes, &first),
        None => Ok(()),
    }
}

/// The groups `coefficients` (on `point, coefficient`) and `samples` (on
/// `point, sample`) of every point.
fn write_point_fields(g: &hdf5::Group, c: &Continuation, n: usize) -> hdf5::Result<()> {
    let records = &c.branches;
    let len = records[0].coefficients[0][0].len();
    h5::dimension(g, "coefficient", len)?;
    let coefficients = g.create_group("coefficients")?;
    for (f, name) in c.scene.field_names().iter().enumerate() {
        let data: Vec<f64> = records
            .iter()
            .flat_map(|b| b.coefficients.iter().flat_map(|p| p[f].iter().copied()))
            .collect();
        dataset(&coefficients, name, &data, &[("point", n), ("coefficient", len)], "field units", &format!("B-spline coefficients of {name} at each point (full array, fixed ones included); shape [point, coefficient]"))?;
    }
    let m = records[0].samples[0][0].len();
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
        let data: Vec<f64> = records
            .iter()
            .flat_map(|b| b.samples.iter().flat_map(|s| s[k].iter().copied()))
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
    Ok(())
}

/// The group `bifurcations`: every branch's located bifurcations, branch by
/// branch, where there are any.
fn write_bifurcations(g: &hdf5::Group, c: &Continuation, first: &[usize]) -> hdf5::Result<()> {
    let all: Vec<(usize, &crate::numerics::continuation::Bifurcation)> = c
        .branches
        .iter()
        .enumerate()
        .flat_map(|(k, b)| b.branch.bifurcations.iter().map(move |x| (k, x)))
        .collect();
    if all.is_empty() {
        return Ok(());
    }
    let m = all.len();
    let on = [("bifurcation", m)];
    let bg = g.create_group("bifurcations")?;
    let col = |f: &dyn Fn(usize, &crate::numerics::continuation::Bifurcation) -> f64| {
        all.iter().map(|(k, x)| f(*k, x)).collect::<Vec<f64>>()
    };
    let units = "scene units of the parameter";
    dataset(
        &bg,
        "branch_index",
        &col(&|k, _| k as f64),
        &on,
        "1",
        "the branch of each bifurcation (index on `branch`)",
    )?;
    dataset(
        &bg,
        "point_index",
        &col(&|k, x| (first[k] + x.index) as f64),
        &on,
        "1",
        "index of each bifurcation's point on `point`",
    )?;
    dataset(
        &bg,
        "parameter",
        &col(&|k, x| c.branches[k].branch.points[x.index].lambda),
        &on,
        units,
        "the located parameter of each bifurcation",
    )?;
    dataset(
        &bg,
        "bracket",
        &col(&|_, x| x.bracket),
        &on,
        units,
        "width of the final bracket of the location in the parameter",
    )?;
    dataset(
        &bg,
        "crossing",
        &col(&|_, x| x.crossing as f64),
        &on,
        "1",
        "which eigenvalue crosses zero there (0 the lowest)",
    )?;
    let folds: Vec<u8> = all
        .iter()
        .map(|(_, x)| u8::from(x.kind == Kind::Fold))
        .collect();
    mask(&bg, "fold", &folds, "bifurcation", "1 where the bifurcation is a fold (the branch turns back), 0 where it is a branch point (another branch crosses, as at a symmetry-breaking pitchfork)")?;
    let model = crate::model::Model::new(&c.scene);
    let dofs = model.dofs();
    let modes = bg.create_group("mode")?;
    let len = dofs.n();
    for (f, name) in c.scene.field_names().iter().enumerate() {
        let data: Vec<f64> = all
            .iter()
            .flat_map(|(_, x)| (0..len).map(move |i| dofs.index(i, f).map_or(0.0, |k| x.mode[k])))
            .collect();
        dataset(&modes, name, &data, &[("bifurcation", m), ("coefficient", len)], "field units", &format!("the critical eigenvector's {name} coefficients (zero at fixed ones), M-normalized; shape [bifurcation, coefficient]"))?;
    }
    Ok(())
}

/// The groups `modes` (every point's check against the non-axisymmetric
/// modes, on `point, mode`) and `mode_bifurcations` (the located changes of a
/// mode's unstable directions, where there are any).
fn write_modes(
    g: &hdf5::Group,
    c: &Continuation,
    modes: &BranchModes,
    first: &[usize],
) -> hdf5::Result<()> {
    let mg = g.create_group("modes")?;
    attr_u64(&mg, "max_mode", modes.max_mode as u64)?;
    let nm = modes.max_mode;
    let m: Vec<f64> = (1..=nm).map(|m| m as f64).collect();
    dataset(
        &mg,
        "mode",
        &m,
        &[("mode", nm)],
        "1",
        "the Fourier mode m of the perturbation a(v) cos(mu/R0) + b(v) sin(mu/R0)",
    )?;
    let rows: Vec<&PointModes> = modes.points.iter().flatten().collect();
    let dims = [("point", rows.len()), ("mode", nm)];
    let negative: Vec<f64> = rows
        .iter()
        .flat_map(|p| p.negative.iter().map(|&k| k as f64))
        .collect();
    dataset(&mg, "negative", &negative, &dims, "1", "unstable directions of each mode at each point (negative eigenvalues of its block, a pair counted twice)")?;
    let lowest: Vec<f64> = rows.iter().flat_map(|p| p.lowest.iter().copied()).collect();
    dataset(&mg, "lowest_eigenvalue", &lowest, &dims, "energy/length^3", "the lowest eigenvalue of each mode's block at each point, H v = lambda M v in the L2 metric of the surface averaged over u")?;
    if modes.bifurcations.is_empty() {
        return Ok(());
    }
    write_mode_bifurcations(
        &g.create_group("mode_bifurcations")?,
        c,
        &modes.bifurcations,
        first,
    )
}

/// The group `mode_bifurcations`: per located change of a mode's unstable
/// directions its branch, bracket, mode and counts, the critical point's
/// coefficients and the crossing eigenvector.
fn write_mode_bifurcations(
    g: &hdf5::Group,
    c: &Continuation,
    all: &[ModeBifurcation],
    first: &[usize],
) -> hdf5::Result<()> {
    let on = [("mode_bifurcation", all.len())];
    let col = |f: &dyn Fn(&ModeBifurcation) -> f64| all.iter().map(f).collect::<Vec<f64>>();
    let units = "scene units of the parameter";
    for (name, values, units, description) in [
        ("branch_index", col(&|b| b.branch as f64), "1", "the branch of each change (index on `branch`)"),
        ("point_index", col(&|b| (first[b.branch] + b.after) as f64), "1", "the point before each change (index on `point`; the change lies between it and the next)"),
        ("mode", col(&|b| b.m as f64), "1", "the Fourier mode m that changes"),
        ("negative_before", col(&|b| b.before as f64), "1", "the mode's unstable directions at the point before"),
        ("negative_after", col(&|b| b.past as f64), "1", "the mode's unstable directions at the point after"),
        ("parameter", col(&|b| b.lambda), units, "the located parameter of each change (regula falsi on the crossing eigenvalue)"),
        ("bracket", col(&|b| b.bracket), units, "width of the final bracket of the location in the parameter"),
        ("steps", col(&|b| b.steps as f64), "1", "regula falsi steps of the location"),
        ("energy", col(&|b| b.energy), "energy", "the energy of the branch's critical point at the located parameter"),
        ("eigenvalue", col(&|b| b.vector.lambda), "energy/length^3", "the crossing eigenvalue of the mode's block there (near zero)"),
    ] {
        dataset(g, name, &values, &on, units, description)?;
    }
    let len = all[0].coefficients[0].len();
    let dims = [("mode_bifurcation", all.len()), ("coefficient", len)];
    let coefficients = g.create_group("coefficients")?;
    for (f, name) in c.scene.field_names().iter().enumerate() {
        let data: Vec<f64> = all
            .iter()
            .flat_map(|b| b.coefficients[f].iter().copied())
            .collect();
        dataset(&coefficients, name, &data, &dims, "field units", &format!("B-spline coefficients of {name} of the branch's critical point at the located parameter (full array); shape [mode_bifurcation, coefficient]"))?;
    }
    let vector = g.create_group("vector")?;
    for (f, field) in ["r", "psi", "z"].iter().enumerate() {
        for (part, trig) in [("a", "cos"), ("b", "sin")] {
            let data: Vec<f64> = all
                .iter()
                .flat_map(|b| {
                    let shape = &b.vector.shape;
                    let v = if part == "a" {
                        &shape.a[f]
                    } else {
                        &shape.b[f]
                    };
                    v.iter().copied()
                })
                .collect();
            dataset(&vector, &format!("{part}_{field}"), &data, &dims, "field units", &format!("the crossing eigenvector's {trig}(mu/R0) part of {field} (full array, zero at fixed coefficients), M-normalized; shape [mode_bifurcation, coefficient]"))?;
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
        "the fold: index among its branch's bifurcations (the rows of branches/bifurcations/ with its branch_index, in order)",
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
    let stops: Vec<String> = jumps.iter().map(|j| j.barriers_stop.to_string()).collect();
    let stops: Vec<&str> = stops.iter().map(String::as_str).collect();
    strings(
        g,
        "barriers_stop",
        &stops,
        "jump",
        "why each jump's barrier rows end",
    )?;
    write_barriers(&g.create_group("barriers")?, jumps)
}

/// The group `jumps/barriers`: every jump's barrier rows on one `band` axis,
/// jump by jump (each row's jump in `jump_index`).
fn write_barriers(b: &hdf5::Group, jumps: &[crate::jobs::branch::Jump]) -> hdf5::Result<()> {
    let rows: Vec<(usize, &crate::jobs::branch::BarrierRow)> = jumps
        .iter()
        .enumerate()
        .flat_map(|(i, j)| j.barriers.iter().map(move |r| (i, r)))
        .collect();
    let on = [("band", rows.len())];
    let rcol = |f: &dyn Fn(&crate::jobs::branch::BarrierRow) -> f64| {
        rows.iter().map(|(_, r)| f(r)).collect::<Vec<f64>>()
    };
    let units = "scene units of the parameter";
    let of_row: Vec<f64> = rows.iter().map(|(i, _)| *i as f64).collect();
    dataset(
        b,
        "jump_index",
        &of_row,
        &on,
        "1",
        "the jump of each band (index on `jump`)",
    )?;
    dataset(
        b,
        "parameter",
        &rcol(&|r| r.lambda),
        &on,
        units,
        "the parameter of each band (the branch's stable points before the fold, nearest first)",
    )?;
    dataset(
        b,
        "forward",
        &rcol(&|r| r.forward),
        &on,
        "energy",
        "saddle energy minus the energy of the minimum that disappears at the fold",
    )?;
    dataset(
        b,
        "backward",
        &rcol(&|r| r.backward),
        &on,
        "energy",
        "saddle energy minus the energy of the minimum it falls to",
    )?;
    dataset(
        b,
        "first_order",
        &rcol(&|r| f64::from(u8::from(r.first_order))),
        &on,
        "1",
        "1 where the band's saddle has exactly one negative eigenvalue",
    )?;
    dataset(
        b,
        "iterations",
        &rcol(&|r| r.iterations as f64),
        &on,
        "1",
        "band iterations",
    )?;
    Ok(())
}
