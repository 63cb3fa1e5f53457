//! Branch files of `continue` on a scene with `discretization.n_u` (shapes
//! without axial symmetry; `docs/files.md`, "Branches without axial
//! symmetry"): a branch file of the same format and version whose groups are
//! as for an axisymmetric `continue` (each point's energy terms the 2-D
//! state's, its coefficients, samples and end rotation its `u`-average's),
//! with the group `around`: every point's 2-D coefficients on `(point,
//! coefficient_v, coefficient_u)` and its re-evaluation on the finer rule,
//! and each snapped minimum's 2-D coefficients on `jump`. The 2-D samples
//! of a point are not stored (a pure function of its coefficients).

use crate::error::Result;
use crate::files::branchfile;
use crate::files::h5::{self, attr_bool, attr_f64, dataset};
use crate::files::surfaceshape::{write_basis, write_checks, write_coefficients, GROUP};
use crate::jobs::surface::RULE_TOLERANCE;
use crate::jobs::surface_branch::SurfaceContinuation;
use std::path::Path;

/// Writes the 2-D continuation `sc` to `path` atomically.
pub fn write(path: &Path, sc: &SurfaceContinuation) -> Result<()> {
    branchfile::write_branches_with(path, &sc.continuation, |file| write_around(file, sc))
}

/// The group [`GROUP`] of a 2-D branch file.
fn write_around(file: &hdf5::File, sc: &SurfaceContinuation) -> hdf5::Result<()> {
    let scene = &sc.continuation.scene;
    let g = file.create_group(GROUP)?;
    let n = sc.states.len();
    h5::index(
        &g,
        "point",
        n,
        "index of the point among the points of every branch, branch by branch (as branches/point)",
    )?;
    write_basis(&g, scene, &sc.surface)?;
    let resolved: Vec<u8> = sc
        .rules
        .iter()
        .map(|r| u8::from(r.resolved(RULE_TOLERANCE)))
        .collect();
    attr_f64(&g, "rule_tolerance", RULE_TOLERANCE)?;
    attr_bool(&g, "resolved", resolved.iter().all(|&r| r == 1))?;
    let xs: Vec<&[f64]> = sc.states.iter().map(|x| &x[..]).collect();
    write_coefficients(&g, scene, &sc.surface, &xs, Some("point"))?;
    write_checks(&g, &sc.rules, "point")?;
    if !sc.modes.is_empty() {
        write_modes(&g, sc)?;
    }
    if !sc.landed.is_empty() {
        let jg = g.create_group("jumps")?;
        h5::index(
            &jg,
            "jump",
            sc.landed.len(),
            "index of the snap-through (as jumps/jump)",
        )?;
        let xs: Vec<&[f64]> = sc.landed.iter().map(|(x, _)| &x[..]).collect();
        write_coefficients(&jg, scene, &sc.surface, &xs, Some("jump"))?;
        let jumps = sc.landed.len();
        dataset(
            &jg,
            "turned_energy",
            &sc.landed.iter().map(|(_, r)| r.turned_energy).collect::<Vec<_>>(),
            &[("jump", jumps)],
            "energy",
            "each snapped minimum's energy turned half a knot spacing about the axis (the actuation with it)",
        )?;
        dataset(
            &jg,
            "turned_relative_difference",
            &sc.landed
                .iter()
                .map(|(_, r)| r.turn_difference)
                .collect::<Vec<_>>(),
            &[("jump", jumps)],
            "1",
            "|turned energy - energy| / |energy| of each snapped minimum",
        )?;
    }
    Ok(())
}

/// The group `bifurcations/mode` of `around`: every bifurcation's 2-D
/// critical eigenvector, each field's full arrays (zero at fixed rings) on
/// `(bifurcation, coefficient_v, coefficient_u)`.
fn write_modes(g: &hdf5::Group, sc: &SurfaceContinuation) -> hdf5::Result<()> {
    let surface = &sc.surface;
    let (n_u, n_v) = (surface.n_u(), surface.n_v());
    let bg = g.create_group("bifurcations")?;
    let m = sc.modes.len();
    h5::index(
        &bg,
        "bifurcation",
        m,
        "index of the bifurcation (as branches/bifurcations)",
    )?;
    let mg = bg.create_group("mode")?;
    let zero = surface.coefficients(&vec![0.0; sc.modes[0].len()]);
    let arrays: Vec<[Vec<f64>; 3]> = sc.modes.iter().map(|v| surface.coefficients(v)).collect();
    for (f, name) in sc.continuation.scene.field_names().iter().enumerate() {
        let data: Vec<f64> = arrays
            .iter()
            .flat_map(|a| a[f].iter().zip(&zero[f]).map(|(x, z)| x - z))
            .collect();
        dataset(
            &mg,
            name,
            &data,
            &[("bifurcation", m), ("coefficient_v", n_v), ("coefficient_u", n_u)],
            "field units",
            &format!("the critical eigenvector's 2-D {name} coefficients (zero at fixed rings), unit in the u-averaged L2 metric"),
        )?;
    }
    Ok(())
}
