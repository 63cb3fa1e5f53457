//! Path files of bands between shapes without axial symmetry (a scene with
//! `discretization.n_u`; `docs/files.md`, "Paths without axial symmetry"): a
//! path file of the same format and version whose root, `path`, `chain`,
//! `saddle` and `history` are as for an axisymmetric band (the energies,
//! barriers and saddle the 2-D model's own, the saddle's order by the 2-D
//! Hessian's inertia), whose `images` hold each image's `u`-average (its
//! axisymmetric part) and the 2-D energy, and which adds the group `around`:
//! every image's 2-D coefficients on `(image, coefficient_v, coefficient_u)`,
//! its fields, strains and energy density on `(image, v, u)`, its surface
//! where the scene asks, and its re-evaluation on the finer rule on `image`;
//! the barrier's error estimate on the bisected mesh as root attributes.

use crate::error::{Error, Result};
use crate::files::h5::{self, attr_bool, attr_f64, attr_str, dataset, err, mask};
use crate::files::pathfile;
use crate::files::shapefile::{write_spline, SURFACE};
use crate::files::surfaceshape::{
    adapt_group, read_coefficients, write_basis, write_checks, write_levels, write_states, Column,
    GROUP,
};
use crate::jobs::surface::RULE_TOLERANCE;
use crate::jobs::surface_band::SurfacePath;
use crate::jobs::surface_band_adapt::{AdaptedPath, BandLevel};
use crate::jobs::surface_estimate::SurfaceEstimate;
use crate::model::samples::{self, Samples};
use crate::model::surface::SurfaceModel;
use crate::model::surface_samples::{self as surface_samples, SurfaceSamples};
use crate::scene::{Scene, SurfaceFile};
use rayon::prelude::*;
use std::path::Path;

/// One image sampled: its `u`-average (free coefficients of the axisymmetric
/// model) and their samples, its 2-D energy terms and 2-D samples.
struct Sampled {
    mean: Vec<f64>,
    mean_samples: Samples,
    terms: [f64; 6],
    samples: SurfaceSamples,
}

/// Writes the 2-D path `p` on `surface` (the model of `scene`) to `path`
/// atomically. The images are sampled first (in parallel): a singular image
/// is an error before anything is written.
pub fn write(
    path: &Path,
    scene: &Scene,
    surface: &SurfaceModel,
    (p, estimate, adapted): (
        &SurfacePath,
        Option<&std::result::Result<SurfaceEstimate, String>>,
        Option<&AdaptedPath>,
    ),
) -> Result<()> {
    let axis = &surface.axisymmetric;
    let (nv, nu) = (scene.output.samples_v, scene.output.samples_u);
    let sampler = samples::Sampler::new(scene, axis, nv, nu);
    let sampled = p
        .chain
        .whole
        .band
        .images
        .par_iter()
        .map(|x| {
            let mean = surface.mean_over_u(x);
            let terms = surface_samples::breakdown(surface, x)
                .ok_or_else(|| Error::Shape("an image is singular at a quadrature point".into()))?;
            Ok(Sampled {
                mean_samples: sampler.sample(scene, axis, &mean)?,
                mean,
                terms,
                samples: surface_samples::sample(scene, surface, x, nv, nu)?,
            })
        })
        .collect::<Result<Vec<Sampled>>>()?;
    let chain = &p.chain;
    let t = &chain.whole;
    h5::write_atomically(path, |file| {
        (|| -> hdf5::Result<()> {
            pathfile::write_root(file, scene, chain)?;
            write_spline(file, axis)?;
            pathfile::write_path_group(file, t)?;
            let means: Vec<&[f64]> = sampled.iter().map(|s| &s.mean[..]).collect();
            let terms: Vec<([f64; 6], &Samples)> =
                sampled.iter().map(|s| (s.terms, &s.mean_samples)).collect();
            pathfile::write_images(file, (scene, axis), chain, &means, &terms, false)?;
            pathfile::write_chain(file, chain)?;
            pathfile::write_saddle(file, t)?;
            pathfile::write_history(file, &t.band.history)?;
            write_around(file, scene, surface, p, &sampled)?;
            match estimate {
                Some(Ok(e)) => {
                    attr_f64(file, "barrier_error_estimate", e.relative)?;
                    attr_f64(file, "bisected_forward_barrier", e.fine_barrier)?;
                }
                Some(Err(why)) => attr_str(file, "barrier_unresolved", why)?,
                None => {}
            }
            if let Some(a) = adapted {
                write_adapt(file, a)?;
            }
            Ok(())
        })()
        .map_err(err(path))
    })
}

/// The `adapt` group of `neb --adapt` on a 2-D scene: one row per band
/// ([`crate::jobs::surface_band_adapt`]).
fn write_adapt(file: &hdf5::File, a: &AdaptedPath) -> hdf5::Result<()> {
    let g = adapt_group(file, (a.converged, &a.reason), a.tolerance)?;
    let columns: [Column<BandLevel>; 6] = [
        (
            "n",
            |l| l.n as f64,
            "1",
            "coefficients per field along the cell of each band",
        ),
        (
            "n_u",
            |l| l.n_u as f64,
            "1",
            "coefficients per field around the cell of each band",
        ),
        (
            "forward_barrier",
            |l| l.barrier,
            "energy",
            "forward barrier of each band",
        ),
        (
            "turned_relative_difference",
            |l| l.turned,
            "1",
            "largest relative energy change over the band's images turned half a knot spacing",
        ),
        (
            "finer_rule_relative_difference",
            |l| l.finer_rule,
            "1",
            "largest relative energy difference over the band's images on the finer rule",
        ),
        (
            "seconds",
            |l| l.seconds,
            "s",
            "wall time from the start of the band's refinement to the end of each band",
        ),
    ];
    write_levels(&g, &a.levels, &columns)?;
    let m = a.levels.len();
    // stored where every band has one (a band the mesh does not resolve has none)
    let estimates: Option<Vec<f64>> = a.levels.iter().map(|l| l.estimate).collect();
    if let Some(values) = estimates {
        let what = "estimated relative error of each band's barrier against its bisection";
        dataset(&g, "estimate", &values, &[("level", m)], "1", what)?;
    }
    let made: Vec<u8> = a
        .levels
        .iter()
        .map(|l| u8::from(l.estimate.is_some()))
        .collect();
    mask(
        &g,
        "estimated",
        &made,
        "level",
        "whether the band's barrier estimate was made",
    )?;
    for (k, (flag, way)) in [("refined_u", "around"), ("refined_v", "along")]
        .into_iter()
        .enumerate()
    {
        let refined: Vec<u8> = a.levels.iter().map(|l| u8::from(l.refined[k])).collect();
        let what = format!("whether the next band's mesh was refined {way} the cell");
        mask(&g, flag, &refined, "level", &what)?;
    }
    Ok(())
}

/// The group [`GROUP`] of a 2-D path file.
fn write_around(
    file: &hdf5::File,
    scene: &Scene,
    surface: &SurfaceModel,
    p: &SurfacePath,
    sampled: &[Sampled],
) -> hdf5::Result<()> {
    let g = file.create_group(GROUP)?;
    let m = sampled.len();
    h5::index(
        &g,
        "image",
        m,
        "index of the image along the band (endpoints first and last)",
    )?;
    write_basis(&g, scene, surface)?;
    attr_f64(&g, "rule_tolerance", RULE_TOLERANCE)?;
    attr_bool(&g, "resolved", p.resolved())?;
    h5::attr_u64(
        &g,
        "saddle_negative_along_turn",
        p.chain.whole.saddle.along_symmetry as u64,
    )?;
    let states: Vec<(&[f64], &SurfaceSamples)> = p
        .chain
        .whole
        .band
        .images
        .iter()
        .zip(sampled)
        .map(|(x, s)| (&x[..], &s.samples))
        .collect();
    write_states(&g, scene, surface, &states, Some("image"))?;
    write_checks(&g, &p.rules, "image")?;
    if scene.output.surfaces_of(SurfaceFile::Path) {
        let first = &sampled[0].samples;
        let (nv, nu) = (first.v.len(), first.u.len());
        h5::labels(&g, "xyz", &["x", "y", "z"], "Cartesian component")?;
        let all: Vec<f64> = sampled
            .iter()
            .flat_map(|s| s.samples.points.iter().copied())
            .collect();
        dataset(
            &g,
            "surface",
            &all,
            &[("image", m), ("v", nv), ("u", nu), ("xyz", 3)],
            "length",
            SURFACE,
        )?;
    }
    Ok(())
}

/// The images of the 2-D path file `path` as free coefficients of
/// `surface` (the model of `scene`): the start of `neb --initial` on a 2-D
/// scene. Refused where the file belongs to a scene with another
/// configuration space ([`pathfile::open_band`]: `n_u`, `p_u`, `q_u`
/// included), has no group `around` (a band of the axisymmetric model), or
/// its coefficients are not one row of `n_v × n_u` finite numbers per image
/// of `path/energy`.
pub fn read_band(path: &Path, scene: &Scene, surface: &SurfaceModel) -> Result<Vec<Vec<f64>>> {
    let file = pathfile::open_band(path, scene)?;
    if file.group(GROUP).is_err() {
        return Err(Error::file(
            path,
            format!("no group `{GROUP}`: a band of the axisymmetric model, not of shapes without axial symmetry; start from two shapes with --from/--to"),
        ));
    }
    let m = file.dataset("path/energy").map_err(err(path))?.size();
    Ok(read_coefficients(&file, path, scene, surface, m)?
        .iter()
        .map(|c| surface.free_of(c))
        .collect())
}
