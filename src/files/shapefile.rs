//! HDF5 shape files: one relaxed shape with its scene, coefficients, energy,
//! solver report, sampled fields and strains, and 3D surface. The layout is
//! documented in the README ("Shape files").

use crate::error::{Error, Result};
use crate::files::h5::{self, attr_bool, attr_f64, attr_str, attr_u64, dataset, err, labels, mask};
use crate::jobs::adapt::{Adapted, Estimate};
use crate::jobs::inextensible::Constrained;
use crate::model::samples::Samples;
use crate::model::Model;
use crate::numerics::minimize::{Relaxation, Status};
use crate::physics::energy::TERM_NAMES;
use crate::scene::Scene;
use std::path::Path;

/// Value of the root attribute `format` of a shape file.
pub const FORMAT: &str = "pellicle-shape";
/// Version of the layout: 2 measures the `solver` group's `gradient_norm` in the
/// dual L² norm and `min_hessian_eigenvalue` in the L² metric (version 1: the
/// Euclidean norm and `H` alone) and adds `rounding_floor` and
/// `hessian_condition_number`. Version 1 files are read the same way (their
/// coefficients mean the same). 3 names every dataset's dimensions with HDF5
/// dimension scales (`v`, `u`, `xyz`, `coefficient`, `knot`, `level`, `span`)
/// and gives each a `long_name`; the arrays are those of version 2, and
/// versions 1 and 2 are read the same way.
pub const FORMAT_VERSION: u64 = 3;

/// Everything a shape file records.
pub struct ShapeRecord<'a> {
    pub scene: &'a Scene,
    pub model: &'a Model,
    pub relaxation: &'a Relaxation,
    pub breakdown: [f64; 6],
    pub samples: &'a Samples,
    /// How the initial guess was made (`twist:1.5`, a file name, …).
    pub guess: String,
    /// The refinement levels, when the knots were adapted (`relax --adapt`).
    pub adapted: Option<&'a Adapted>,
    /// The discretization error estimate against the bisected knots, if made.
    pub estimate: Option<&'a Estimate>,
    /// The error bracket of a minimum with projected stretching, if made.
    pub bracket: Option<&'a crate::jobs::adapt::Bracket>,
    /// The height constraint's force and height (reduced model, presets b and c),
    /// and in preset c the held end rotation.
    pub constrained: Option<&'a Constrained>,
}

/// Units and meaning of a model field's coefficients.
fn field_meta(name: &str) -> (&'static str, &'static str) {
    match name {
        "r" => ("length", "radius r(v)"),
        "psi" => ("rad", "rotation psi(v) about the axis"),
        "z" => ("length", "height z(v) along the axis"),
        _ => ("1", "shear gamma(v) along the rods"),
    }
}

const STRAIN_META: [(&str, &str, &str); 6] = [
    ("lambda_rod", "1", "rod stretch sqrt(G)"),
    ("lambda_con", "1", "connector stretch D/sqrt(G)"),
    (
        "kappa1",
        "1/length",
        "geodesic curvature of the rods -(G m - F n)/(G D)",
    ),
    (
        "kappa2",
        "1/length",
        "normal curvature of the rods g/sqrt(G)",
    ),
    (
        "tau",
        "1/length",
        "twist of the rods (F g - G f)/(sqrt(G) D)",
    ),
    (
        "kappa_con",
        "1/length",
        "normal curvature of the connectors (e G^2 - 2 f F G + g F^2)/(G D^2)",
    ),
];

/// Writes `rec` to `path` atomically.
pub fn write_shape(path: &Path, rec: &ShapeRecord) -> Result<()> {
    h5::write_atomically(path, |file| fill(file, rec).map_err(err(path)))
}

fn fill(file: &hdf5::File, rec: &ShapeRecord) -> hdf5::Result<()> {
    let (scene, model, rel, s) = (rec.scene, rec.model, rec.relaxation, rec.samples);
    attr_str(file, "format", FORMAT)?;
    attr_u64(file, "format_version", FORMAT_VERSION)?;
    attr_str(file, "pellicle_version", env!("CARGO_PKG_VERSION"))?;
    attr_str(file, "scene", &scene.source)?;
    attr_str(file, "scene_name", &scene.name)?;
    attr_str(file, "model", scene.model.name())?;
    attr_str(file, "guess", &rec.guess)?;

    write_solver(file, rel)?;
    if let Some(e) = rec.estimate {
        let solver = file.group("solver")?;
        attr_f64(&solver, "error_estimate", e.relative)?;
        attr_f64(&solver, "bisected_energy", e.fine_energy)?;
        attr_bool(&solver, "error_estimate_at_floor", e.at_floor)?;
    }
    if let Some(b) = rec.bracket {
        let solver = file.group("solver")?;
        attr_f64(&solver, "standard_form_energy", b.standard_energy)?;
        attr_f64(&solver, "hidden_stretching", b.width)?;
    }
    if let Some(c) = rec.constrained {
        let solver = file.group("solver")?;
        attr_f64(&solver, "axial_force", c.force)?;
        attr_f64(&solver, "height", c.height)?;
        attr_f64(&solver, "height_target", c.target)?;
        if let Some(r) = &c.rotation {
            attr_f64(&solver, "end_rotation", r.value)?;
            attr_u64(
                &solver,
                "constrained_unstable_directions",
                r.unstable as u64,
            )?;
        }
    }
    write_spline(file, model)?;
    if let Some(a) = rec.adapted {
        write_adapt(file, a)?;
    }
    write_content(
        file,
        scene,
        model,
        (&rel.x, rel.energy, &rec.breakdown),
        s,
        &mut Vec::new(),
    )
}

/// The `adapt` group of `relax --adapt`: one row per refinement level and the
/// last level's indicator per knot span.
fn write_adapt(group: &hdf5::Group, a: &Adapted) -> hdf5::Result<()> {
    let g = group.create_group("adapt")?;
    attr_bool(&g, "converged", a.converged)?;
    attr_str(&g, "reason", &a.reason)?;
    attr_f64(&g, "tolerance", a.tolerance)?;
    let col = |f: &dyn Fn(&crate::jobs::adapt::AdaptLevel) -> f64| {
        a.levels.iter().map(f).collect::<Vec<f64>>()
    };
    let m = a.levels.len();
    dataset(
        &g,
        "n",
        &col(&|l| l.n as f64),
        &[("level", m)],
        "1",
        "coefficients per field of each level",
    )?;
    dataset(
        &g,
        "energy",
        &col(&|l| l.energy),
        &[("level", m)],
        "energy",
        "minimum energy of each level",
    )?;
    dataset(
        &g,
        "fine_energy",
        &col(&|l| l.fine_energy),
        &[("level", m)],
        "energy",
        "minimum energy of each level with every span bisected",
    )?;
    dataset(
        &g,
        "estimate",
        &col(&|l| l.estimate),
        &[("level", m)],
        "1",
        "estimated relative energy error of each level, (energy - fine_energy)/|fine_energy|",
    )?;
    dataset(
        &g,
        "seconds",
        &col(&|l| l.seconds),
        &[("level", m)],
        "s",
        "wall time from the start of the refinement to the end of each level",
    )?;
    dataset(
        &g,
        "indicators",
        &a.indicators,
        &[("span", a.indicators.len())],
        "energy",
        "the last level's error indicator per knot span (in span order; the spans of spline/knots)",
    )?;
    Ok(())
}

/// The `solver` group: how the endpoint finder ended.
pub fn write_solver(group: &hdf5::Group, rel: &Relaxation) -> hdf5::Result<()> {
    let solver = group.create_group("solver")?;
    attr_str(
        &solver,
        "method",
        &format!("{:?}", rel.method).to_lowercase(),
    )?;
    attr_str(&solver, "status", &rel.status.to_string())?;
    attr_bool(&solver, "converged", rel.status == Status::Converged)?;
    attr_f64(&solver, "gradient_norm", rel.gradient_norm)?;
    attr_f64(&solver, "gradient_tol", rel.gradient_tol)?;
    attr_u64(&solver, "iterations", rel.iterations)?;
    attr_u64(&solver, "evaluations", rel.evaluations)?;
    attr_f64(&solver, "min_hessian_eigenvalue", rel.spectrum.lowest)?;
    attr_bool(&solver, "is_minimum", rel.is_minimum())?;
    attr_bool(&solver, "at_rounding_floor", rel.at_rounding_floor())?;
    attr_f64(&solver, "rounding_floor", rel.floor_estimate)?;
    attr_f64(
        &solver,
        "hessian_condition_number",
        rel.spectrum.condition(),
    )?;

    Ok(())
}

/// The `spline` group: degree, `n`, `q` and the knot vector.
pub fn write_spline(group: &hdf5::Group, model: &Model) -> hdf5::Result<()> {
    let spline = group.create_group("spline")?;
    let knots = &model.basis().knots;
    attr_u64(&spline, "degree", knots.degree as u64)?;
    attr_u64(&spline, "n", knots.n() as u64)?;
    attr_u64(&spline, "q", model.basis().q as u64)?;
    dataset(
        &spline,
        "knots",
        &knots.knots,
        &[("knot", knots.knots.len())],
        "length",
        "clamped knot vector in v (p+1 repeated end knots)",
    )?;

    Ok(())
}

/// One shape's content in `group`: attribute `energy` and the groups `energy`,
/// `coefficients`, `fixed`, `samples` and `surface`, of the shape with free
/// coefficients `x`, energy `total` and its terms `breakdown`; `surface` is a
/// buffer for its surface points (kept by the caller across shapes).
pub fn write_content(
    group: &hdf5::Group,
    scene: &Scene,
    model: &Model,
    (x, total, breakdown): (&[f64], f64, &[f64; 6]),
    s: &Samples,
    surface: &mut Vec<f64>,
) -> hdf5::Result<()> {
    write_energy(group, scene, total, breakdown)?;
    write_coefficients(group, scene, model, x)?;
    write_samples(group, s)?;
    write_surface(group, s, surface)
}

/// The attribute `energy` and the group `energy`: the total and each term the
/// scene's model has (energy units).
fn write_energy(
    group: &hdf5::Group,
    scene: &Scene,
    total: f64,
    breakdown: &[f64; 6],
) -> hdf5::Result<()> {
    attr_f64(group, "energy", total)?;
    let energy = group.create_group("energy")?;
    attr_f64(&energy, "total", total)?;
    for (k, (name, value)) in TERM_NAMES.iter().zip(*breakdown).enumerate() {
        if !scene.model.has_term(k) {
            continue;
        }
        attr_f64(&energy, name, value)?;
    }
    attr_str(
        &energy,
        "units",
        "energy (modulus x length), the integral rho * 2 pi R0 * int w dv of each term",
    )?;
    Ok(())
}

/// The groups `coefficients` (each field's full array) and `fixed` (which of
/// them the boundary conditions fix).
fn write_coefficients(
    group: &hdf5::Group,
    scene: &Scene,
    model: &Model,
    x: &[f64],
) -> hdf5::Result<()> {
    let full = model.dofs().fields_of(x);
    h5::dimension(group, "coefficient", model.dofs().n())?;
    let coeffs = group.create_group("coefficients")?;
    let fixed = group.create_group("fixed")?;
    for (f, name) in scene.field_names().iter().enumerate() {
        let (units, meaning) = field_meta(name);
        let desc = format!("B-spline coefficients of {meaning} (full array, fixed ones included)");
        dataset(
            &coeffs,
            name,
            &full[f],
            &[("coefficient", full[f].len())],
            units,
            &desc,
        )?;
        let m: Vec<u8> = (0..full[f].len())
            .map(|i| model.dofs().is_fixed(i, f) as u8)
            .collect();
        mask(
            &fixed,
            name,
            &m,
            "coefficient",
            "1 where the boundary conditions fix the coefficient, 0 where it is free",
        )?;
    }
    Ok(())
}

/// The group `samples`: the fields with two derivatives, the strains and the
/// energy density on the uniform `v` grid.
fn write_samples(group: &hdf5::Group, s: &Samples) -> hdf5::Result<()> {
    let samples = group.create_group("samples")?;
    let nv = s.v.len();
    dataset(
        &samples,
        "v",
        &s.v,
        &[("v", nv)],
        "length",
        "uniform grid of the reference rod coordinate v in [0, L0]",
    )?;
    for field in &s.fields {
        let (name, units) = (field.name, field.units);
        let du = |k: &str| {
            if units == "1" {
                format!("1/{k}")
            } else {
                format!("{units}/{k}")
            }
        };
        dataset(
            &samples,
            name,
            &field.values[0],
            &[("v", nv)],
            units,
            field.description,
        )?;
        dataset(
            &samples,
            &format!("d{name}"),
            &field.values[1],
            &[("v", nv)],
            &du("length"),
            &format!("first v-derivative of {name}"),
        )?;
        dataset(
            &samples,
            &format!("dd{name}"),
            &field.values[2],
            &[("v", nv)],
            &du("length^2"),
            &format!("second v-derivative of {name}"),
        )?;
    }
    for (k, (name, units, desc)) in STRAIN_META.iter().enumerate() {
        dataset(&samples, name, &s.strains[k], &[("v", nv)], units, desc)?;
    }
    dataset(
        &samples,
        "energy_density",
        &s.density,
        &[("v", nv)],
        "energy/length^2",
        "energy density w(v) per unit reference area (before the factor rho)",
    )?;
    Ok(())
}

/// The group `surface`: the surface points on the `u` × `v` grid.
fn write_surface(group: &hdf5::Group, s: &Samples, points: &mut Vec<f64>) -> hdf5::Result<()> {
    let nv = s.v.len();
    s.surface_into(points);
    let surface = group.create_group("surface")?;
    let nu = s.u.len();
    dataset(
        &surface,
        "u",
        &s.u,
        &[("u", nu)],
        "length",
        "circumferential reference coordinate u in [0, 2 pi R0], both ends included",
    )?;
    dataset(
        &surface,
        "v",
        &s.v,
        &[("v", nv)],
        "length",
        "the v grid of the rows",
    )?;
    labels(&surface, "xyz", &["x", "y", "z"], "Cartesian component")?;
    dataset(
        &surface,
        "x",
        points,
        &[("v", nv), ("u", nu), ("xyz", 3)],
        "length",
        "surface points x(u_j, v_i) = (r cos t, r sin t, z), t = u/R0 + psi; shape [n_v, n_u, 3]",
    )?;
    Ok(())
}

/// A shape read back from a file.
#[derive(Clone, Debug)]
pub struct SavedShape {
    pub scene: Scene,
    /// Full coefficient arrays `[r, ψ, z]`.
    pub coefficients: Vec<Vec<f64>>,
    pub energy: f64,
}

/// Reads the shape file at `path`.
pub fn read_shape(path: &Path) -> Result<SavedShape> {
    let file = h5::open(path, FORMAT, "shape")?;
    let e = err(path);
    let scene = h5::stored_scene(&file, path, "saved")?;
    let coeffs = file.group("coefficients").map_err(&e)?;
    let coefficients = scene
        .field_names()
        .iter()
        .map(|f| coeffs.dataset(f).and_then(|d| h5::read_f64s(&d)))
        .collect::<hdf5::Result<Vec<_>>>()
        .map_err(&e)?;
    let energy = h5::read_f64(&file, "energy").map_err(&e)?;
    if coefficients.iter().flatten().any(|x| !x.is_finite()) {
        return Err(Error::file(
            path,
            "the stored coefficients are not all finite",
        ));
    }
    Ok(SavedShape {
        scene,
        coefficients,
        energy,
    })
}

/// Reads a shape from `path` for use in `scene`, refusing one whose scene differs
/// in geometry, moduli, spontaneous strains, boundary conditions or discretization.
pub fn read_shape_for(path: &Path, scene: &Scene) -> Result<SavedShape> {
    let saved = read_shape(path)?;
    let diff = scene.differences(&saved.scene);
    if !diff.is_empty() {
        return Err(Error::Mismatch {
            path: path.to_path_buf(),
            reason: format!(
                "this shape belongs to another scene (`{}`): its {} differ from scene `{}`; relax it with its own scene, or start from a built-in guess",
                saved.scene.name,
                diff.join(", "),
                scene.name
            ),
        });
    }
    let n = scene.discretization.n;
    if saved.coefficients.iter().any(|c| c.len() != n) {
        return Err(Error::Mismatch {
            path: path.to_path_buf(),
            reason: format!("the stored coefficient arrays do not have n = {n} entries"),
        });
    }
    Ok(saved)
}
