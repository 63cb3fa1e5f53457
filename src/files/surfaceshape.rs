//! Shape files of shapes without axial symmetry (a scene with
//! `discretization.n_u`; `docs/files.md`, "Shapes without axial
//! symmetry"): a shape file of the same format and version whose root holds
//! what an axisymmetric one does — the energy and its terms, the solver's
//! report, the `v` spline — with `coefficients`, `fixed` and `samples` of
//! the state's `u`-average (its axisymmetric part) and `surface/x` the 2-D
//! surface itself, plus the group `around`: the 2-D coefficients of each
//! field on `(coefficient_v, coefficient_u)`, the fields, strains and
//! energy density sampled on `(v, u)`, the basis in `u`, the Hessian's
//! inertia and the re-evaluation on the finer rule.

use crate::error::{Error, Result};
use crate::files::h5::{self, attr_bool, attr_f64, attr_u64, dataset, err, mask};
use crate::files::shapefile::{self, STRAIN_META, U_GRID, V_GRID};
use crate::jobs::guess::Named;
use crate::jobs::outcome::Estimate;
use crate::jobs::surface::{SurfaceRelaxed, RULE_TOLERANCE};
use crate::jobs::surface_adapt::{SurfaceAdapted, SurfaceLevel};
use crate::jobs::surface_guess::{NamedSurface, SurfaceGuess};
use crate::model::samples::Samples;
use crate::model::surface::SurfaceModel;
use crate::model::surface_samples::SurfaceSamples;
use crate::scene::{Scene, SurfaceFile};
use std::path::Path;

/// The group of a shape file that holds the 2-D shape.
pub const GROUP: &str = "around";

/// Everything a 2-D shape file records.
pub struct SurfaceRecord<'a> {
    pub scene: &'a Scene,
    pub relaxed: &'a SurfaceRelaxed,
    /// The `u`-average sampled by the axisymmetric model.
    pub mean_samples: &'a Samples,
    /// The 2-D state sampled on the same grids.
    pub samples: &'a SurfaceSamples,
    pub guess: String,
    /// The discretization error estimate, where one was made.
    pub estimate: Option<&'a Estimate>,
    /// The levels of `relax --adapt`, where the mesh was refined.
    pub adapted: Option<&'a SurfaceAdapted>,
}

/// Writes `rec` to `path` atomically.
pub fn write(path: &Path, rec: &SurfaceRecord) -> Result<()> {
    h5::write_atomically(path, |file| fill(file, rec).map_err(err(path)))
}

fn fill(file: &hdf5::File, rec: &SurfaceRecord) -> hdf5::Result<()> {
    let (scene, r) = (rec.scene, rec.relaxed);
    let surface = &r.surface;
    let rel = &r.relaxation;
    h5::attr_str(file, "format", shapefile::FORMAT)?;
    attr_u64(file, "format_version", shapefile::FORMAT_VERSION)?;
    h5::attr_str(file, "pellicle_version", env!("CARGO_PKG_VERSION"))?;
    h5::attr_str(file, "scene", &scene.source)?;
    h5::attr_str(file, "scene_name", &scene.name)?;
    h5::attr_str(file, "model", scene.model.name())?;
    h5::attr_str(file, "guess", &rec.guess)?;
    shapefile::write_solver(file, rel)?;
    if let Some(e) = rec.estimate {
        shapefile::write_estimate(file, e)?;
    }
    if let Some(a) = rec.adapted {
        write_adapt(file, a)?;
    }
    let axis = &surface.axisymmetric;
    shapefile::write_spline(file, axis)?;
    shapefile::write_energy(file, scene, rel.energy, &r.breakdown)?;
    shapefile::write_coefficients(file, scene, axis, &surface.mean_over_u(&rel.x))?;
    shapefile::write_samples(file, rec.mean_samples)?;
    let stored = scene.output.surfaces_of(SurfaceFile::Shape);
    shapefile::write_surface(
        file,
        rec.mean_samples,
        stored.then_some(&rec.samples.points[..]),
    )?;
    write_around(file, scene, r, rec.samples)
}

/// The `adapt` group of `relax --adapt` on a 2-D scene: one row per level
/// (as an axisymmetric shape file's, with `n_u` and the energy rises that
/// chose the directions refined).
fn write_adapt(file: &hdf5::File, a: &SurfaceAdapted) -> hdf5::Result<()> {
    let g = adapt_group(file, (a.converged, &a.reason), a.tolerance)?;
    let columns: [Column<SurfaceLevel>; 6] = [
        (
            "n",
            |l| l.n as f64,
            "1",
            "coefficients per field along the cell of each level",
        ),
        (
            "n_u",
            |l| l.n_u as f64,
            "1",
            "coefficients per field around the cell of each level",
        ),
        (
            "energy",
            |l| l.energy,
            "energy",
            "minimum energy of each level",
        ),
        (
            "fine_energy",
            |l| l.fine_energy,
            "energy",
            "minimum energy of each level with every span bisected along and around the cell",
        ),
        (
            "estimate",
            |l| l.estimate,
            "1",
            "estimated relative energy error of each level against its bisection",
        ),
        (
            "seconds",
            |l| l.seconds,
            "s",
            "wall time from the start of the refinement to the end of each level",
        ),
    ];
    write_levels(&g, &a.levels, &columns)?;
    let m = a.levels.len();
    let rises = [
        ("coarsened_u", "refined_u", "around"),
        ("coarsened_v", "refined_v", "along"),
    ];
    for (k, (name, flag, way)) in rises.into_iter().enumerate() {
        // stored where every level's is defined (an interpolated state
        // outside the landscape has none)
        let values: Option<Vec<f64>> = a.levels.iter().map(|l| l.coarsened[k]).collect();
        if let Some(values) = values {
            let what = format!("energy rise of the bisected minimum interpolated back to the level's mesh {way} the cell");
            dataset(&g, name, &values, &[("level", m)], "energy", &what)?;
        }
        let refined: Vec<u8> = a.levels.iter().map(|l| u8::from(l.refined[k])).collect();
        let what = format!("whether the next level refined the mesh {way} the cell");
        mask(&g, flag, &refined, "level", &what)?;
    }
    Ok(())
}

/// The group `adapt` of a 2-D refinement (`relax --adapt`, `neb --adapt`):
/// whether it met its `tolerance` and why it stopped, and the least share
/// of the larger rise for which a direction is refined.
pub fn adapt_group(
    file: &hdf5::File,
    (converged, reason): (bool, &str),
    tolerance: f64,
) -> hdf5::Result<hdf5::Group> {
    let g = file.create_group("adapt")?;
    attr_bool(&g, "converged", converged)?;
    h5::attr_str(&g, "reason", reason)?;
    attr_f64(&g, "tolerance", tolerance)?;
    attr_f64(&g, "share", crate::jobs::surface_adapt::SHARE)?;
    Ok(g)
}

/// A dataset on `level`: its name, value per level, units and description.
pub type Column<L> = (&'static str, fn(&L) -> f64, &'static str, &'static str);

/// The `columns` of `levels` in `g`, each on the dimension `level`.
pub fn write_levels<L>(g: &hdf5::Group, levels: &[L], columns: &[Column<L>]) -> hdf5::Result<()> {
    for &(name, column, units, what) in columns {
        let values: Vec<f64> = levels.iter().map(column).collect();
        dataset(g, name, &values, &[("level", levels.len())], units, what)?;
    }
    Ok(())
}

/// The group [`GROUP`].
fn write_around(
    file: &hdf5::File,
    scene: &Scene,
    r: &SurfaceRelaxed,
    s: &SurfaceSamples,
) -> hdf5::Result<()> {
    let surface = &r.surface;
    let g = file.create_group(GROUP)?;
    write_basis(&g, scene, surface)?;
    attr_u64(
        &g,
        "negative_eigenvalues",
        r.negative.map_or(u64::MAX, |k| k as u64),
    )?;
    attr_bool(&g, "inertia_known", r.negative.is_some())?;
    attr_bool(&g, "is_minimum", r.is_minimum())?;
    attr_f64(&g, "finer_rule_energy", r.rule.finer_energy)?;
    attr_f64(
        &g,
        "finer_rule_relative_difference",
        r.rule.relative_difference,
    )?;
    attr_f64(&g, "finer_rule_gradient_norm", r.rule.finer_gradient_norm)?;
    attr_f64(&g, "turned_energy", r.rule.turned_energy)?;
    attr_f64(&g, "turned_relative_difference", r.rule.turn_difference)?;
    attr_f64(&g, "rule_tolerance", r.rule_tolerance)?;
    attr_bool(&g, "resolved", r.resolved())?;
    attr_f64(&g, "seconds", r.seconds)?;
    write_states(&g, scene, surface, &[(&r.relaxation.x, s)], None)
}

/// What every 2-D state of `surface` (the model of `scene`) shares, in the
/// group `g`: the basis in `u` (`n_u`, `degree_u`, `q_u`, `period`, `R0`,
/// `knots_u`), the finer rule's points, the dimensions `coefficient_v` and
/// `coefficient_u`, and the masks `fixed` of the rings the ends fix.
pub(crate) fn write_basis(
    g: &hdf5::Group,
    scene: &Scene,
    surface: &SurfaceModel,
) -> hdf5::Result<()> {
    let knots = &surface.landscape.u.knots;
    let (n_u, n_v) = (surface.n_u(), surface.n_v());
    attr_u64(g, "n_u", n_u as u64)?;
    attr_u64(g, "degree_u", knots.degree() as u64)?;
    attr_u64(g, "q_u", surface.landscape.u.q as u64)?;
    attr_f64(g, "period", knots.period())?;
    attr_f64(g, "R0", scene.r0)?;
    attr_u64(g, "finer_rule_q_u", 2 * surface.landscape.u.q as u64)?;
    attr_u64(g, "finer_rule_q_v", 2 * surface.landscape.v.q as u64)?;
    let period = knots.period();
    let u_knots: Vec<f64> = (0..=n_u).map(|i| period * i as f64 / n_u as f64).collect();
    dataset(
        g,
        "knots_u",
        &u_knots,
        &[("knot_u", n_u + 1)],
        "length",
        "uniform periodic knots in u on [0, 2 pi R0] (the basis wraps around)",
    )?;
    h5::dimension(g, "coefficient_v", n_v)?;
    h5::dimension(g, "coefficient_u", n_u)?;
    let fixed = g.create_group("fixed")?;
    for (f, name) in scene.field_names().iter().enumerate() {
        let m: Vec<u8> = (0..n_v)
            .map(|jv| surface.dofs().is_fixed(jv * n_u, f) as u8)
            .collect();
        mask(&fixed, name, &m, "coefficient_v", "1 where the boundary conditions fix the whole ring of coefficients at this v index, 0 where it is free")?;
    }
    Ok(())
}

/// The 2-D `states` (free coefficients of `surface` and their samples, all
/// on the same grids) in the group `g`: [`write_coefficients`] and
/// [`write_samples`].
pub(crate) fn write_states(
    g: &hdf5::Group,
    scene: &Scene,
    surface: &SurfaceModel,
    states: &[(&[f64], &SurfaceSamples)],
    image: Option<&str>,
) -> hdf5::Result<()> {
    let xs: Vec<&[f64]> = states.iter().map(|(x, _)| *x).collect();
    write_coefficients(g, scene, surface, &xs, image)?;
    let samples: Vec<&SurfaceSamples> = states.iter().map(|(_, s)| *s).collect();
    write_samples(g, scene, &samples, image)
}

/// The leading dimension `image` of `count` stacked states (none without).
fn lead(image: Option<&str>, count: usize) -> Vec<(&str, usize)> {
    image.map(|d| (d, count)).into_iter().collect()
}

/// The group `coefficients` of the 2-D states `xs` (free coefficients of
/// `surface`) in `g`: each field's full arrays on `(coefficient_v,
/// coefficient_u)`; with `image` (the name of the group's dimension of the
/// states), stacked on it first.
pub(crate) fn write_coefficients(
    g: &hdf5::Group,
    scene: &Scene,
    surface: &SurfaceModel,
    xs: &[&[f64]],
    image: Option<&str>,
) -> hdf5::Result<()> {
    let (n_u, n_v) = (surface.n_u(), surface.n_v());
    let mut dims = lead(image, xs.len());
    dims.extend([("coefficient_v", n_v), ("coefficient_u", n_u)]);
    let coeffs = g.create_group("coefficients")?;
    let c: Vec<[Vec<f64>; 3]> = xs.iter().map(|x| surface.coefficients(x)).collect();
    for (f, name) in scene.field_names().iter().enumerate() {
        let (units, meaning) = shapefile::field_meta(name);
        let all: Vec<f64> = c.iter().flat_map(|c| c[f].iter().copied()).collect();
        dataset(
            &coeffs,
            name,
            &all,
            &dims,
            units,
            &format!("tensor-product B-spline coefficients of {} (full array, fixed ones included; row: v index, column: u index)", meaning.replace("(v)", "(u, v)")),
        )?;
    }
    Ok(())
}

/// The group `samples` of the 2-D `states`' samples (all on the same grids)
/// in `g`: the grids, the fields, strains and energy density on `(v, u)`;
/// with `image`, stacked on it first.
pub(crate) fn write_samples(
    g: &hdf5::Group,
    scene: &Scene,
    states: &[&SurfaceSamples],
    image: Option<&str>,
) -> hdf5::Result<()> {
    let stacked = |each: &dyn Fn(&SurfaceSamples) -> &[f64]| -> Vec<f64> {
        states
            .iter()
            .flat_map(|s| each(s).iter().copied())
            .collect()
    };
    let samples = g.create_group("samples")?;
    let first = states
        .first()
        .ok_or_else(|| hdf5::Error::from("no 2-D state to write".to_string()))?;
    let (nv, nu) = (first.v.len(), first.u.len());
    dataset(&samples, "v", &first.v, &[("v", nv)], "length", V_GRID)?;
    dataset(&samples, "u", &first.u, &[("u", nu)], "length", U_GRID)?;
    let mut grid = lead(image, states.len());
    grid.extend([("v", nv), ("u", nu)]);
    for (f, name) in scene.field_names().iter().enumerate() {
        let (units, meaning) = shapefile::field_meta(name);
        let all = stacked(&|s| &s.fields[f]);
        dataset(
            &samples,
            name,
            &all,
            &grid,
            units,
            &meaning.replace("(v)", "(u, v)"),
        )?;
    }
    for (k, (name, units, desc)) in STRAIN_META.iter().enumerate() {
        let all = stacked(&|s| &s.strains[k]);
        dataset(&samples, name, &all, &grid, units, desc)?;
    }
    dataset(
        &samples,
        "energy_density",
        &stacked(&|s| &s.density),
        &grid,
        "energy/length^2",
        "energy density w(u, v) per unit reference area (before the factor rho)",
    )
}

/// The 2-D guess `named` with its shape files read: a 2-D shape file of
/// `scene` (its arrays fitting `surface`), an axisymmetric one (also as a
/// mode's base; refused there where it is a 2-D shape), or a built-in guess.
pub fn resolve(named: NamedSurface, scene: &Scene, surface: &SurfaceModel) -> Result<SurfaceGuess> {
    Ok(match named {
        NamedSurface::Axisymmetric(g) => SurfaceGuess::Axisymmetric(g),
        NamedSurface::Mode { m, amplitude, base } => {
            if let Named::File(p) = &base {
                if is_surface(p)? {
                    return Err(Error::Guess {
                        guess: base.to_string(),
                        reason: "a shape without axial symmetry, not an axisymmetric state: give it as the guess itself".into(),
                    });
                }
            }
            SurfaceGuess::Mode {
                m,
                amplitude,
                base: shapefile::resolve(base)?,
            }
        }
        NamedSurface::File(p) if is_surface(&p)? => {
            let coefficients = read_for(&p, scene, surface)?;
            SurfaceGuess::Saved {
                path: p,
                coefficients,
            }
        }
        NamedSurface::File(p) => SurfaceGuess::Axisymmetric(shapefile::resolve(Named::File(p))?),
    })
}

/// Whether the shape file at `path` holds a shape without axial symmetry.
pub fn is_surface(path: &Path) -> Result<bool> {
    let file = h5::open(path, shapefile::FORMAT, "shape")?;
    Ok(file.link_exists(GROUP))
}

/// The full 2-D coefficient arrays `[r, ψ, z]` (each `n_v n_u`, index `jv n_u
/// + iu`) of the 2-D shape at `path`, refused where its scene differs from
/// `scene` or its arrays do not fit `surface`.
pub fn read_for(path: &Path, scene: &Scene, surface: &SurfaceModel) -> Result<[Vec<f64>; 3]> {
    let saved = shapefile::read_shape(path)?;
    // the discretization compared includes n_u, p_u, q_u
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
    let file = h5::open(path, shapefile::FORMAT, "shape")?;
    let mut states = read_coefficients(&file, path, scene, surface, 1)?;
    Ok(states.remove(0))
}

/// The 2-D coefficient arrays `[r, ψ, z]` of `states` states stored in the
/// group `around/coefficients` of `file` (read from `path`; one state, or
/// stacked on a first axis), each `n_v n_u` entries of `surface`'s basis;
/// refused, naming the dataset, where one has another size or a non-finite
/// entry, or is missing.
pub fn read_coefficients(
    file: &hdf5::File,
    path: &Path,
    scene: &Scene,
    surface: &SurfaceModel,
    states: usize,
) -> Result<Vec<[Vec<f64>; 3]>> {
    let e = err(path);
    let g = file.group(&format!("{GROUP}/coefficients")).map_err(&e)?;
    let n = surface.n_u() * surface.n_v();
    let mut out: Vec<[Vec<f64>; 3]> = vec![Default::default(); states];
    for (f, name) in scene.field_names().iter().enumerate() {
        let c = g
            .dataset(name)
            .and_then(|d| h5::read_f64s(&d))
            .map_err(&e)?;
        if c.len() != states * n || c.iter().any(|x| !x.is_finite()) {
            return Err(Error::file(
                path,
                format!("`{GROUP}/coefficients/{name}`: expected {states} × {n} finite coefficients (states × n_v × n_u = {states} × {} × {})", surface.n_v(), surface.n_u()),
            ));
        }
        for (k, state) in out.iter_mut().enumerate() {
            state[f] = c[k * n..(k + 1) * n].to_vec();
        }
    }
    Ok(out)
}

/// Each 2-D state's checks ([`RuleCheck`], states along the dimension
/// `axis`, e.g. `image` or `point`), in the group `g`: its energy, relative
/// difference and gradient on the finer rule, its energy and relative
/// difference turned half a knot spacing about the axis, and the mask
/// `resolved` (the finer rule within [`RULE_TOLERANCE`]).
///
/// [`RuleCheck`]: crate::model::surface::RuleCheck
pub fn write_checks(
    g: &hdf5::Group,
    rules: &[crate::model::surface::RuleCheck],
    axis: &str,
) -> hdf5::Result<()> {
    type Column = fn(&crate::model::surface::RuleCheck) -> f64;
    let columns: [(&str, Column, &str, String); 5] = [
        ("finer_rule_energy", |r| r.finer_energy, "energy", format!("each {axis}'s energy on twice the Gauss points per span in u and v")),
        ("finer_rule_relative_difference", |r| r.relative_difference, "1", format!("|finer-rule energy - energy| / |finer-rule energy| of each {axis}")),
        ("finer_rule_gradient_norm", |r| r.finer_gradient_norm, "energy/length^1.5", format!("the gradient's dual L2 norm on the finer rule at each {axis}")),
        ("turned_energy", |r| r.turned_energy, "energy", format!("each {axis}'s energy turned half a knot spacing about the axis (the actuation with it)")),
        ("turned_relative_difference", |r| r.turn_difference, "1", format!("|turned energy - energy| / |energy| of each {axis}")),
    ];
    for (name, column, units, what) in columns {
        let values: Vec<f64> = rules.iter().map(column).collect();
        dataset(g, name, &values, &[(axis, rules.len())], units, &what)?;
    }
    let resolved: Vec<u8> = rules
        .iter()
        .map(|r| u8::from(r.resolved(RULE_TOLERANCE)))
        .collect();
    mask(
        g,
        "resolved",
        &resolved,
        axis,
        &format!("1 where the {axis}'s energy on the finer rule agrees to rule_tolerance"),
    )
}
