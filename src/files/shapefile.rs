//! HDF5 shape files: one relaxed shape with its scene, coefficients, energy,
//! solver report, sampled fields and strains, and 3D surface. The layout is
//! documented in `docs/files.md` ("Shape files").

use crate::error::{Error, Result};
use crate::files::h5::{self, attr_bool, attr_f64, attr_str, attr_u64, dataset, err, labels, mask};
use crate::jobs::guess::{Guess, Named};
use crate::jobs::outcome::{AdaptLevel, Adapted, Bracket, Constrained, Estimate};
use crate::model::samples::Samples;
use crate::model::Model;
use crate::numerics::minimize::{Relaxation, Status};
use crate::physics::energy::TERM_NAMES;
use crate::scene::{Scene, SurfaceFile};
use std::path::Path;

/// Value of the root attribute `format` of a shape file.
pub const FORMAT: &str = "pellicle-shape";
/// Version of the layout: 2 measures the `solver` group's `gradient_norm` in the
/// dual L² norm and `min_hessian_eigenvalue` in the L² metric (version 1: the
/// Euclidean norm and `H` alone) and adds `rounding_floor` and
/// `hessian_condition_number`. Version 1 files are read the same way (their
/// coefficients mean the same). 3 names every dataset's dimensions with HDF5
/// dimension scales (`v`, `u`, `xyz`, `coefficient`, `knot`, `level`, `span`)
/// and gives each a `long_name`. 4 leaves out `surface/x` (keeping the grids
/// `surface/u`, `surface/v`) where the scene says `output.surfaces = false`;
/// its arrays are otherwise those of version 3, and versions 1 to 3 are read
/// the same way.
pub const FORMAT_VERSION: u64 = 4;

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
    pub bracket: Option<&'a Bracket>,
    /// The height constraint's force and height (reduced model, presets b and c),
    /// and in preset c the held end rotation.
    pub constrained: Option<&'a Constrained>,
    /// The check against non-axisymmetric modes, if made.
    pub stability: Option<&'a crate::jobs::stability::Stability>,
}

/// Units and meaning of a model field's coefficients.
pub(crate) fn field_meta(name: &str) -> (&'static str, &'static str) {
    match name {
        "r" => ("length", "radius r(v)"),
        "psi" => ("rad", "rotation psi(v) about the axis"),
        "z" => ("length", "height z(v) along the axis"),
        _ => ("1", "shear gamma(v) along the rods"),
    }
}

pub(crate) const STRAIN_META: [(&str, &str, &str); 6] = [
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
        write_estimate(file, e)?;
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
    if let Some(st) = rec.stability {
        crate::files::stability::write(file, &[("shape", st, false)])?;
    }
    write_content(file, scene, model, (&rel.x, rel.energy, &rec.breakdown), s)
}

/// The `adapt` group of `relax --adapt`: one row per refinement level and the
/// last level's indicator per knot span.
fn write_adapt(group: &hdf5::Group, a: &Adapted) -> hdf5::Result<()> {
    let g = group.create_group("adapt")?;
    attr_bool(&g, "converged", a.converged)?;
    attr_str(&g, "reason", &a.reason)?;
    attr_f64(&g, "tolerance", a.tolerance)?;
    let col = |f: &dyn Fn(&AdaptLevel) -> f64| a.levels.iter().map(f).collect::<Vec<f64>>();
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

/// One entry of a solver report: a string, a flag, a number or a count.
pub(crate) enum Entry {
    Str(String),
    Flag(bool),
    Number(f64),
    Count(u64),
}

/// How the endpoint finder ended, entry by entry: the `solver` group's
/// attributes of a shape file, and the `chain/solver` datasets of a path file.
pub(crate) fn solver_entries(rel: &Relaxation) -> [(&'static str, Entry); 12] {
    use Entry::*;
    [
        ("method", Str(format!("{:?}", rel.method).to_lowercase())),
        ("status", Str(rel.status.to_string())),
        ("converged", Flag(rel.status == Status::Converged)),
        ("gradient_norm", Number(rel.gradient_norm)),
        ("gradient_tol", Number(rel.gradient_tol)),
        ("iterations", Count(rel.iterations)),
        ("evaluations", Count(rel.evaluations)),
        ("min_hessian_eigenvalue", Number(rel.spectrum.lowest)),
        ("is_minimum", Flag(rel.is_minimum())),
        ("at_rounding_floor", Flag(rel.at_rounding_floor())),
        ("rounding_floor", Number(rel.floor_estimate)),
        ("hessian_condition_number", Number(rel.spectrum.condition())),
    ]
}

/// The `solver` group: how the endpoint finder ended.
/// The discretization error estimate `e` as attributes of `group`'s
/// `solver` (written by [`write_solver`]).
pub fn write_estimate(group: &hdf5::Group, e: &Estimate) -> hdf5::Result<()> {
    let solver = group.group("solver")?;
    attr_f64(&solver, "error_estimate", e.relative)?;
    attr_f64(&solver, "bisected_energy", e.fine_energy)?;
    attr_bool(&solver, "error_estimate_at_floor", e.at_floor)
}

pub fn write_solver(group: &hdf5::Group, rel: &Relaxation) -> hdf5::Result<()> {
    let solver = group.create_group("solver")?;
    for (name, entry) in solver_entries(rel) {
        match entry {
            Entry::Str(s) => attr_str(&solver, name, &s)?,
            Entry::Flag(b) => attr_bool(&solver, name, b)?,
            Entry::Number(x) => attr_f64(&solver, name, x)?,
            Entry::Count(k) => attr_u64(&solver, name, k)?,
        }
    }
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
/// `coefficients`, `fixed`, `samples` and `surface` (its grids, and its points
/// unless the scene's `output.surfaces` is false), of the shape with free
/// coefficients `x`, energy `total` and its terms `breakdown`.
fn write_content(
    group: &hdf5::Group,
    scene: &Scene,
    model: &Model,
    (x, total, breakdown): (&[f64], f64, &[f64; 6]),
    s: &Samples,
) -> hdf5::Result<()> {
    write_energy(group, scene, total, breakdown)?;
    write_coefficients(group, scene, model, x)?;
    write_samples(group, s)?;
    let mut points = Vec::new();
    let stored = scene.output.surfaces_of(SurfaceFile::Shape);
    if stored {
        s.surface_into(&mut points);
    }
    write_surface(group, s, stored.then_some(&points[..]))
}

/// The attribute `energy` and the group `energy`: the total and each term the
/// scene's model has (energy units).
pub(crate) fn write_energy(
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
pub(crate) fn write_coefficients(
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

/// One sampled quantity of a shape on the `v` grid: its dataset's name, units,
/// description and values (a field, one of its derivatives, a strain, or the
/// energy density).
pub(crate) struct Column<'a> {
    pub name: String,
    pub units: String,
    pub description: String,
    pub values: &'a [f64],
}

/// The sampled quantities of `s` in the order they are written: each field
/// with its first and second `v`-derivatives, the six strains, the energy
/// density.
pub(crate) fn columns(s: &Samples) -> Vec<Column<'_>> {
    let mut out = Vec::with_capacity(s.fields.len() * 3 + 7);
    for field in &s.fields {
        let (name, units) = (field.name, field.units);
        let per = |k: &str| {
            if units == "1" {
                format!("1/{k}")
            } else {
                format!("{units}/{k}")
            }
        };
        out.push(Column {
            name: name.to_string(),
            units: units.to_string(),
            description: field.description.to_string(),
            values: &field.values[0],
        });
        out.push(Column {
            name: format!("d{name}"),
            units: per("length"),
            description: format!("first v-derivative of {name}"),
            values: &field.values[1],
        });
        out.push(Column {
            name: format!("dd{name}"),
            units: per("length^2"),
            description: format!("second v-derivative of {name}"),
            values: &field.values[2],
        });
    }
    for (k, (name, units, desc)) in STRAIN_META.iter().enumerate() {
        out.push(Column {
            name: name.to_string(),
            units: units.to_string(),
            description: desc.to_string(),
            values: &s.strains[k],
        });
    }
    out.push(Column {
        name: "energy_density".into(),
        units: "energy/length^2".into(),
        description: "energy density w(v) per unit reference area (before the factor rho)".into(),
        values: &s.density,
    });
    out
}

/// The description of the `v` grid's coordinate.
pub(crate) const V_GRID: &str = "uniform grid of the reference rod coordinate v in [0, L0]";
/// The description of the `u` grid's coordinate.
pub(crate) const U_GRID: &str =
    "circumferential reference coordinate u in [0, 2 pi R0], both ends included";

/// The group `samples`: the fields with two derivatives, the strains and the
/// energy density on the uniform `v` grid.
pub(crate) fn write_samples(group: &hdf5::Group, s: &Samples) -> hdf5::Result<()> {
    let samples = group.create_group("samples")?;
    let nv = s.v.len();
    dataset(&samples, "v", &s.v, &[("v", nv)], "length", V_GRID)?;
    for c in columns(s) {
        dataset(
            &samples,
            &c.name,
            c.values,
            &[("v", nv)],
            &c.units,
            &c.description,
        )?;
    }
    Ok(())
}

/// The group `surface`: the `u` and `v` grids and, where `points` (the
/// surface points of [`Samples::surface_into`]) are given, the surface `x`.
pub(crate) fn write_surface(
    group: &hdf5::Group,
    s: &Samples,
    points: Option<&[f64]>,
) -> hdf5::Result<()> {
    let (nv, nu) = (s.v.len(), s.u.len());
    let surface = group.create_group("surface")?;
    dataset(&surface, "u", &s.u, &[("u", nu)], "length", U_GRID)?;
    dataset(
        &surface,
        "v",
        &s.v,
        &[("v", nv)],
        "length",
        "the v grid of the rows",
    )?;
    if let Some(points) = points {
        labels(&surface, "xyz", &["x", "y", "z"], "Cartesian component")?;
        dataset(
            &surface,
            "x",
            points,
            &[("v", nv), ("u", nu), ("xyz", 3)],
            "length",
            SURFACE,
        )?;
    }
    Ok(())
}

/// The description of a surface's points.
pub(crate) const SURFACE: &str =
    "surface points x(u_j, v_i) = (r cos t, r sin t, z), t = u/R0 + psi, from the sampled r, psi, z";

pub use crate::jobs::guess::SavedShape;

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
        path: path.to_path_buf(),
        scene,
        coefficients,
        energy,
    })
}

/// Reads a shape from `path` for use in `scene`, refusing one whose scene differs
/// in geometry, moduli, spontaneous strains, boundary conditions or discretization
/// ([`SavedShape::check_for`]).
pub fn read_shape_for(path: &Path, scene: &Scene) -> Result<SavedShape> {
    let saved = read_shape(path)?;
    saved.check_for(scene)?;
    Ok(saved)
}

/// The guess `named` names, its shape file read where it names one: what a
/// job starts from ([`Guess::Shape`]; jobs read no file).
pub fn resolve(named: Named) -> Result<Guess> {
    match named {
        Named::Guess(g) => Ok(g),
        Named::File(p) => Ok(Guess::Shape(Box::new(read_shape(&p)?))),
    }
}

/// The guess the text `name` names (as for `relax --guess`), its shape file
/// read where it names one ([`resolve`]).
pub fn guess(name: &str) -> Result<Guess> {
    resolve(name.parse()?)
}
