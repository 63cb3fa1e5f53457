//! HDF5 path files: a band between two endpoints with every image's shape, the
//! profile, the barriers, the saddle and the optimization history. The layout is
//! documented in `docs/files.md` ("Path files").

use crate::error::{Error, Result};
use crate::files::h5::{self, attr_bool, attr_f64, attr_str, attr_u64, dataset, err};
use crate::files::h5::{mask, strings};
use crate::files::images;
use crate::files::shapefile::{solver_entries, write_spline, Entry};
use crate::jobs::adapt::BarrierEstimate;
use crate::jobs::chain::Chain;
use crate::jobs::stability::{Stability, StateChecks};
use crate::jobs::transition::Transition;
use crate::model::samples;
use crate::model::Model;
use crate::numerics::neb::optimizer::OptimizerKind;
use crate::numerics::neb::profile::hermite;
use crate::scene::{Scene, SurfaceFile};
use rayon::prelude::*;
use std::path::Path;

/// Value of the root attribute `format` of a path file.
pub const FORMAT: &str = "pellicle-path";

/// Value of the root attribute `format_version`. 5 stacks every image's
/// quantities in one array on `image` in the group `images` (instead of a
/// group per image), stores the images' surfaces only where the scene asks
/// (`output.surfaces = true`), and the minima's solver reports in
/// `chain/solver`. Before it: 2 added the `chain` group and the images'
/// `is_minimum`; 3 the endpoints' `solver` groups of shape files of version 2
/// (gradients in the dual L² norm); 4 named every dataset's dimensions with
/// HDF5 dimension scales. Versions 1 to 4 are read as before.
pub const FORMAT_VERSION: u64 = 5;

/// Points per segment of the stored interpolated profile.
const PROFILE_POINTS: usize = 20;

/// The dense interpolated profile `(s, E)` of a transition.
pub fn dense_profile(t: &Transition) -> (Vec<f64>, Vec<f64>) {
    let p = &t.profile;
    let (mut s, mut e) = (vec![p.s[0]], vec![p.energies[0]]);
    for i in 0..p.s.len() - 1 {
        for k in 1..=PROFILE_POINTS {
            let si = p.s[i] + (p.s[i + 1] - p.s[i]) * k as f64 / PROFILE_POINTS as f64;
            s.push(si);
            e.push(hermite(
                p.s[i],
                p.s[i + 1],
                p.energies[i],
                p.energies[i + 1],
                p.slopes[i],
                p.slopes[i + 1],
                si,
            ));
        }
    }
    (s, e)
}

/// What `pellicle inspect` shows of a path file: its scene's name and status,
/// the barriers and the saddle, the path's samples and, for a chain, its
/// segments (energies in energy units, arclengths in the band's metric).
pub struct PathSummary {
    pub scene_name: String,
    pub status: String,
    pub forward_barrier: f64,
    pub backward_barrier: f64,
    pub saddle_energy: f64,
    pub saddle_arclength: f64,
    pub arclength: Vec<f64>,
    pub energy: Vec<f64>,
    pub tangential_force: Vec<f64>,
    pub profile_s: Vec<f64>,
    pub profile_energy: Vec<f64>,
    pub chain: Option<ChainSummary>,
}

/// The segments of a chain: the images of its minima and saddles, and per
/// segment the barriers and whether its saddle is first order (1 or 0).
pub struct ChainSummary {
    pub minimum_images: Vec<f64>,
    pub saddle_images: Vec<f64>,
    pub forward_barriers: Vec<f64>,
    pub backward_barriers: Vec<f64>,
    pub first_order: Vec<f64>,
}

/// Reads the summary of the path file at `path`.
pub fn read_summary(path: &Path) -> Result<PathSummary> {
    let file = h5::open(path, FORMAT, "path")?;
    let e = err(path);
    let read = |group: &hdf5::Group, name: &str| {
        group
            .dataset(name)
            .and_then(|d| h5::read_f64s(&d))
            .map_err(&e)
    };
    let p = file.group("path").map_err(&e)?;
    let attr = |name: &str| h5::read_f64(&file, name).map_err(&e);
    let chain = match file.group("chain") {
        Ok(c) => Some(ChainSummary {
            minimum_images: read(&c, "minimum_images")?,
            saddle_images: read(&c, "saddle_images")?,
            forward_barriers: read(&c, "forward_barriers")?,
            backward_barriers: read(&c, "backward_barriers")?,
            first_order: read(&c, "first_order")?,
        }),
        Err(_) => None,
    };
    let summary = PathSummary {
        scene_name: h5::read_str(&file, "scene_name").map_err(&e)?,
        status: h5::read_str(&file, "status").map_err(&e)?,
        forward_barrier: attr("forward_barrier")?,
        backward_barrier: attr("backward_barrier")?,
        saddle_energy: attr("saddle_energy")?,
        saddle_arclength: attr("saddle_arclength")?,
        arclength: read(&p, "arclength")?,
        energy: read(&p, "energy")?,
        tangential_force: read(&p, "tangential_force")?,
        profile_s: read(&p, "profile_s")?,
        profile_energy: read(&p, "profile_energy")?,
        chain,
    };
    check_summary(&summary).map_err(|why| Error::file(path, why))?;
    Ok(summary)
}

/// Refuses a summary whose arrays do not fit together: the per-image arrays of
/// one length (at least 2), the profile's two of one length, a chain's arrays
/// one per segment (one more minimum) with image indices inside the band, and
/// every number finite.
fn check_summary(p: &PathSummary) -> std::result::Result<(), String> {
    let m = p.energy.len();
    if m < 2 || p.arclength.len() != m || p.tangential_force.len() != m {
        return Err(format!(
            "`path/arclength`, `path/energy` and `path/tangential_force` have {}, {m} and {} entries: not one per image of a band",
            p.arclength.len(),
            p.tangential_force.len()
        ));
    }
    if p.profile_s.len() != p.profile_energy.len() {
        return Err("`path/profile_s` and `path/profile_energy` differ in length".into());
    }
    let numbers = [
        &p.arclength,
        &p.energy,
        &p.tangential_force,
        &p.profile_s,
        &p.profile_energy,
    ];
    let attrs = [
        p.forward_barrier,
        p.backward_barrier,
        p.saddle_energy,
        p.saddle_arclength,
    ];
    if numbers.iter().any(|v| v.iter().any(|x| !x.is_finite()))
        || attrs.iter().any(|x| !x.is_finite())
    {
        return Err("the path's numbers are not all finite".into());
    }
    if let Some(c) = &p.chain {
        let k = c.saddle_images.len();
        let lengths_fit = c.minimum_images.len() == k + 1
            && [&c.forward_barriers, &c.backward_barriers, &c.first_order]
                .iter()
                .all(|v| v.len() == k);
        let index = |x: &f64| x.is_finite() && *x >= 0.0 && x.fract() == 0.0 && (*x as usize) < m;
        if !lengths_fit
            || !c.minimum_images.iter().chain(&c.saddle_images).all(index)
            || [&c.forward_barriers, &c.backward_barriers]
                .iter()
                .any(|v| v.iter().any(|x| !x.is_finite()))
        {
            return Err("the `chain` group's arrays do not describe segments of this band".into());
        }
    }
    Ok(())
}

/// The path file `path` opened as a start of a band of `scene`: refused
/// where it belongs to a scene with another configuration space (only
/// moduli and spontaneous strains may differ; with `discretization.n_u`,
/// the discretization around the cell compared too).
pub fn open_band(path: &Path, scene: &Scene) -> Result<hdf5::File> {
    let file = h5::open(path, FORMAT, "path")?;
    let stored = h5::stored_scene(&file, path, "stored")?;
    let diff: Vec<&str> = scene
        .differences(&stored)
        .into_iter()
        .filter(|d| !matches!(*d, "moduli" | "spontaneous strains"))
        .collect();
    if !diff.is_empty() {
        return Err(Error::Mismatch {
            path: path.to_path_buf(),
            reason: format!(
                "this path belongs to another scene (`{}`) with another configuration space: its {} differ from scene `{}` (only moduli and spontaneous strains may differ)",
                stored.name,
                diff.join(", "),
                scene.name
            ),
        });
    }
    Ok(file)
}

/// The free coefficients of every image (endpoints included) of the path file at
/// `path`, as a start for a band of `scene`: refused unless its scene has the same
/// configuration space (model, geometry, boundary conditions, discretization). Its
/// moduli and spontaneous strains may differ (continuation in an energy
/// parameter: the band of a softer scene starts a stiffer one).
pub fn read_band(path: &Path, scene: &Scene, model: &Model) -> Result<Vec<Vec<f64>>> {
    let file = open_band(path, scene)?;
    let e = err(path);
    let version = h5::read_u64(&file, "format_version").map_err(&e)?;
    let coefficients = images::read_coefficients(&file, version, scene.field_names())
        .map_err(|why| Error::file(path, why))?;
    let m = file.dataset("path/energy").map_err(&e)?.size();
    if coefficients.len() != m {
        return Err(Error::file(
            path,
            format!(
                "the file holds the coefficients of {} images but `path/energy` has {m}",
                coefficients.len()
            ),
        ));
    }
    let n = scene.discretization.n;
    coefficients
        .iter()
        .enumerate()
        .map(|(i, c)| {
            if c.iter().flatten().any(|x| !x.is_finite()) || c.iter().any(|v| v.len() != n) {
                return Err(Error::file(
                    path,
                    format!(
                        "image {i}: the stored coefficients are not {n} finite numbers per field"
                    ),
                ));
            }
            Ok(model.dofs().free_of(c))
        })
        .collect()
}

/// Writes the transition path `chain` to `path` atomically: the joined band as the
/// path, its images and its highest saddle, the `chain` group (one segment
/// unless the band met intermediate minima), the `stability` group of the
/// checks that `checks` makes (none: no group), with the barrier's error
/// estimate that `estimate` makes (`None`: none made; `Err`: making it
/// failed); returns the checks and the estimate. The file is written on a
/// thread of its own (HDF5 writes on one thread and this one uses no thread
/// pool), which starts with what needs no samples while the images are
/// sampled on the pool (in parallel; a singular image is then the error, and
/// the file is not written); then `checks` and `estimate` run side by side
/// on the pool, and their groups and attributes are written last.
pub fn write_path<C, E>(
    path: &Path,
    scene: &Scene,
    model: &Model,
    chain: &Chain,
    (checks, estimate): (C, E),
) -> Result<(StateChecks, Option<Result<BarrierEstimate>>)>
where
    C: FnOnce() -> StateChecks + Send,
    E: FnOnce() -> Option<Result<BarrierEstimate>> + Send,
{
    let (sampled_tx, sampled_rx) = std::sync::mpsc::channel();
    let (checked_tx, checked_rx) = std::sync::mpsc::channel();
    let (made_tx, made_rx) = std::sync::mpsc::channel();
    std::thread::scope(|s| {
        let writer = s.spawn(move || {
            // images that could not be sampled, or a check or an estimate
            // that panicked, leave no file (the error or the panic goes on
            // below)
            let sampled = || {
                sampled_rx
                    .recv()
                    .map_err(|_| hdf5::Error::from("the images were not sampled".to_string()))
            };
            let checked = || {
                checked_rx.recv().map_err(|_| {
                    hdf5::Error::from("the stability checks did not finish".to_string())
                })
            };
            let made = || {
                made_rx.recv().map_err(|_| {
                    hdf5::Error::from("the barrier's error estimate did not finish".to_string())
                })
            };
            write_with(path, scene, model, chain, (sampled, checked, made))
        });
        match sample_images(scene, model, chain) {
            // the writer's receivers live until they have received (or failed)
            Ok(sampled) => drop(sampled_tx.send(sampled)),
            Err(e) => {
                drop((sampled_tx, checked_tx, made_tx));
                let _ = writer.join();
                return Err(e);
            }
        }
        // the checks and the estimate are independent: side by side, each
        // sent to the writer when it is made (the writer's receivers live
        // until they have received, or failed)
        let (checks, made) = rayon::join(
            move || {
                let checks = checks();
                let _ = checked_tx.send(checks.clone());
                checks
            },
            move || {
                let made = estimate();
                let _ = made_tx.send(made.as_ref().map(|e| match e {
                    Ok(e) => Ok(e.clone()),
                    Err(why) => Err(why.to_string()),
                }));
                made
            },
        );
        writer
            .join()
            .unwrap_or_else(|panic| std::panic::resume_unwind(panic))
            .map(|()| (checks, made))
    })
}

/// Each image's energy terms and samples (in parallel): a singular image is an
/// error (the first such image's, whatever the number of threads).
fn sample_images(
    scene: &Scene,
    model: &Model,
    chain: &Chain,
) -> Result<Vec<([f64; 6], samples::Samples)>> {
    let sampler =
        samples::Sampler::new(scene, model, scene.output.samples_v, scene.output.samples_u);
    chain
        .whole
        .band
        .images
        .par_iter()
        .map(|x| {
            let b = model
                .breakdown(x)
                .ok_or_else(|| Error::Shape("an image is singular at a quadrature point".into()))?;
            Ok((b, sampler.sample(scene, model, x)?))
        })
        .collect::<Vec<Result<_>>>()
        .into_iter()
        .collect()
}

/// [`write_path`]'s file: what needs no samples first, then the images'
/// terms and samples that `sampled` returns, then the checks and the
/// estimate that `checked` and `estimate` return.
fn write_with(
    path: &Path,
    scene: &Scene,
    model: &Model,
    chain: &Chain,
    (sampled, checked, estimate): (
        impl FnOnce() -> hdf5::Result<Vec<([f64; 6], samples::Samples)>>,
        impl FnOnce() -> hdf5::Result<StateChecks>,
        impl FnOnce() -> hdf5::Result<Option<std::result::Result<BarrierEstimate, String>>>,
    ),
) -> Result<()> {
    let t = &chain.whole;
    h5::write_atomically(path, |file| {
        (|| -> hdf5::Result<()> {
            write_root(file, scene, chain)?;
            write_spline(file, model)?;
            write_path_group(file, t)?;
            write_chain(file, chain)?;
            if !chain.stiffening.is_empty() {
                write_stiffening(file, scene, &chain.stiffening)?;
            }
            write_saddle(file, t)?;
            write_history(file, &t.band.history)?;
            let xs: Vec<&[f64]> = t.band.images.iter().map(|x| &x[..]).collect();
            let sampled = sampled()?;
            let sampled: Vec<([f64; 6], &samples::Samples)> =
                sampled.iter().map(|(b, s)| (*b, s)).collect();
            write_images(
                file,
                (scene, model),
                chain,
                &xs,
                &sampled,
                scene.output.surfaces_of(SurfaceFile::Path),
            )?;
            let checks = checked()?;
            let states: Vec<(&str, &Stability, bool)> = checks
                .iter()
                .map(|(n, st, saddle)| (*n, st, *saddle))
                .collect();
            crate::files::stability::write(file, &states)?;
            match estimate()? {
                Some(Ok(e)) => {
                    attr_f64(file, "barrier_error_estimate", e.relative)?;
                    attr_f64(file, "bisected_forward_barrier", e.fine_barrier)?;
                }
                Some(Err(why)) => attr_str(file, "barrier_unresolved", &why)?,
                None => {}
            }
            Ok(())
        })()
        .map_err(err(path))
    })
}

/// The root attributes: format, scene, the band's status and settings, the
/// endpoints and the barriers (the error estimate's are written last).
pub(super) fn write_root(file: &hdf5::File, scene: &Scene, chain: &Chain) -> hdf5::Result<()> {
    let t = &chain.whole;
    let band = &t.band;
    let (from, to) = (&chain.minima[0], &chain.minima[chain.minima.len() - 1]);
    let s = &t.profile;
    attr_str(file, "format", FORMAT)?;
    attr_u64(file, "format_version", FORMAT_VERSION)?;
    attr_str(file, "pellicle_version", env!("CARGO_PKG_VERSION"))?;
    attr_str(file, "scene", &scene.source)?;
    attr_str(file, "scene_name", &scene.name)?;
    attr_str(file, "model", scene.model.name())?;
    attr_bool(file, "converged", band.converged)?;
    attr_str(file, "status", &band.reason)?;
    attr_u64(file, "iterations", band.iterations as u64)?;
    attr_u64(file, "images", (band.images.len() - 2) as u64)?;
    attr_str(
        file,
        "optimizer",
        &format!("{:?}", scene.neb.settings.optimizer).to_lowercase(),
    )?;
    attr_str(
        file,
        "metric",
        &format!("{:?}", scene.neb.metric).to_lowercase(),
    )?;
    match scene.neb.settings.optimizer {
        OptimizerKind::Newton => attr_f64(file, "shift", scene.neb.settings.shift)?,
        _ => attr_f64(file, "spring", scene.neb.settings.spring)?,
    }
    attr_f64(file, "force_tol", scene.neb.settings.force_tol)?;
    attr_str(file, "from", &from.origin)?;
    attr_str(file, "to", &to.origin)?;
    attr_f64(file, "forward_barrier", s.forward_barrier)?;
    attr_f64(file, "backward_barrier", s.backward_barrier)?;
    attr_f64(file, "saddle_energy", s.interpolated_max.1)?;
    attr_f64(file, "saddle_arclength", s.interpolated_max.0)?;
    attr_f64(file, "image_max_energy", s.image_max.1)?;
    attr_u64(file, "image_max_index", s.image_max.0 as u64)?;
    file.new_attr::<i64>()
        .create("climbing_image")?
        .write_scalar(&band.climbing.map_or(-1, |c| c as i64))?;
    Ok(())
}

/// The `path` group: each image's arclength, energy and forces, and the
/// interpolated profile.
pub(super) fn write_path_group(file: &hdf5::File, t: &Transition) -> hdf5::Result<()> {
    let (s, band) = (&t.profile, &t.band);
    let pg = file.create_group("path")?;
    let m = band.images.len();
    h5::index(
        &pg,
        "image",
        m,
        "index of the image along the band (endpoints first and last)",
    )?;
    dataset(
        &pg,
        "arclength",
        &s.s,
        &[("image", m)],
        "length",
        "arclength of each image along the band in its metric, from the start",
    )?;
    dataset(
        &pg,
        "energy",
        &s.energies,
        &[("image", m)],
        "energy",
        "energy of each image (endpoints first and last)",
    )?;
    dataset(
        &pg,
        "tangential_force",
        &s.slopes.iter().map(|d| -d).collect::<Vec<_>>(),
        &[("image", m)],
        "energy/length",
        "-dE/ds along the band's tangent",
    )?;
    dataset(
        &pg,
        "perpendicular_force",
        &band.perpendicular,
        &[("image", m)],
        "energy/length",
        "norm of the potential force perpendicular to the band (0 at the endpoints)",
    )?;
    let (ps, pe) = dense_profile(t);
    dataset(
        &pg,
        "profile_s",
        &ps,
        &[("profile_s", ps.len())],
        "length",
        "arclength of the interpolated profile (cubic Hermite per segment)",
    )?;
    dataset(
        &pg,
        "profile_energy",
        &pe,
        &[("profile_s", pe.len())],
        "energy",
        "interpolated energy along the band",
    )?;

    Ok(())
}

/// The `images` group ([`images::write`]): each image's shape (its free
/// coefficients `xs` in `model`, terms and samples `sampled`), the minima
/// among them with their origin; the surfaces where `surfaces` is set.
pub(super) fn write_images(
    file: &hdf5::File,
    (scene, model): (&Scene, &Model),
    chain: &Chain,
    xs: &[&[f64]],
    sampled: &[([f64; 6], &samples::Samples)],
    surfaces: bool,
) -> hdf5::Result<()> {
    let band = &chain.whole.band;
    let minimum_images = chain.minimum_images();
    let list: Vec<images::Image> = xs
        .iter()
        .zip(sampled)
        .enumerate()
        .map(|(i, (x, (terms, samples)))| images::Image {
            x,
            energy: band.energies[i],
            terms: *terms,
            samples,
            origin: minimum_images
                .iter()
                .position(|&j| j == i)
                .map(|k| chain.minima[k].origin.as_str()),
        })
        .collect();
    images::write(file, scene, model, &list, surfaces)
}

/// The group `chain/solver`: how the endpoint finder ended for each minimum
/// along the path, one dataset per entry of a shape file's `solver` group, on
/// `minimum`.
fn write_minimum_solvers(chain_group: &hdf5::Group, chain: &Chain) -> hdf5::Result<()> {
    let g = chain_group.create_group("solver")?;
    let k = chain.minima.len();
    let entries: Vec<_> = chain
        .minima
        .iter()
        .map(|e| solver_entries(&e.relaxation))
        .collect();
    for (j, (name, _)) in entries[0].iter().enumerate() {
        let description = format!("the endpoint finder's `{name}` for each minimum along the path (as in a shape file's solver group)");
        let column = entries.iter().map(|row| &row[j].1);
        match &entries[0][j].1 {
            Entry::Str(_) => {
                let texts: Vec<&str> = column
                    .map(|e| match e {
                        Entry::Str(s) => s.as_str(),
                        _ => "",
                    })
                    .collect();
                strings(&g, name, &texts, "minimum", &description)?;
            }
            Entry::Flag(_) => {
                let flags: Vec<u8> = column
                    .map(|e| u8::from(matches!(e, Entry::Flag(true))))
                    .collect();
                mask(&g, name, &flags, "minimum", &description)?;
            }
            Entry::Number(_) | Entry::Count(_) => {
                let numbers: Vec<f64> = column
                    .map(|e| match e {
                        Entry::Number(x) => *x,
                        Entry::Count(c) => *c as f64,
                        _ => 0.0,
                    })
                    .collect();
                let units = match *name {
                    "gradient_norm" | "gradient_tol" | "rounding_floor" => "energy/length",
                    "min_hessian_eigenvalue" => "energy/length^2",
                    _ => "1",
                };
                dataset(&g, name, &numbers, &[("minimum", k)], units, &description)?;
            }
        }
    }
    Ok(())
}

/// The `saddle` group: the highest image's Hessian analysis and refinement.
pub(super) fn write_saddle(file: &hdf5::File, t: &Transition) -> hdf5::Result<()> {
    let sg = file.create_group("saddle")?;
    let sd = &t.saddle;
    attr_u64(&sg, "image", sd.image as u64)?;
    attr_f64(&sg, "energy", sd.energy)?;
    attr_f64(&sg, "gradient_norm", sd.gradient_norm)?;
    attr_f64(&sg, "gradient_metric_norm", t.saddle_force)?;
    attr_u64(&sg, "negative_eigenvalues", sd.negative as u64)?;
    attr_bool(&sg, "is_first_order", sd.is_first_order())?;
    if let Some(r) = &t.refinement {
        attr_bool(&sg, "refined", r.stop.succeeded())?;
        attr_str(&sg, "refinement_stop", &r.stop.to_string())?;
        attr_u64(&sg, "refinement_iterations", r.iterations as u64)?;
        dataset(
                &sg,
                "refinement_gradient_norms",
                &r.gradient_norms,
                &[("refinement_step", r.gradient_norms.len())],
                "energy/length",
                "|g|_M^-1 = sqrt(g^T M^-1 g) at the start and after each accepted Newton step of the saddle refinement",
            )?;
    }
    dataset(
        &sg,
        "eigenvalues",
        &sd.eigenvalues,
        &[("eigenvalue", sd.eigenvalues.len())],
        "energy/length^2",
        "the lowest eigenvalues (at most 8) of H v = lambda M v at the saddle image, ascending",
    )?;
    dataset(
        &sg,
        "unstable_mode",
        &sd.unstable_mode,
        &[("free_coefficient", sd.unstable_mode.len())],
        "1",
        "eigenvector of the lowest eigenvalue on the free coefficients, unit in the metric",
    )?;

    Ok(())
}

/// The `history` group: the band's force and highest energy per iteration.
pub(super) fn write_history(
    file: &hdf5::File,
    hist: &[crate::numerics::neb::HistoryRow],
) -> hdf5::Result<()> {
    let hg = file.create_group("history")?;
    let col = |f: &dyn Fn(&crate::numerics::neb::HistoryRow) -> f64| {
        hist.iter().map(f).collect::<Vec<f64>>()
    };
    dataset(
        &hg,
        "iteration",
        &col(&|r| r.iteration as f64),
        &[("iteration", hist.len())],
        "1",
        "iteration",
    )?;
    dataset(
        &hg,
        "max_force",
        &col(&|r| r.max_force),
        &[("iteration", hist.len())],
        "energy/length",
        "largest force of the convergence test",
    )?;
    dataset(
        &hg,
        "max_energy",
        &col(&|r| r.max_energy),
        &[("iteration", hist.len())],
        "energy",
        "highest image energy",
    )?;
    dataset(
        &hg,
        "seconds",
        &col(&|r| r.seconds),
        &[("iteration", hist.len())],
        "s",
        "wall time since the band started",
    )?;
    Ok(())
}

/// The `stiffening` group: the softened stages the band ran through before the
/// scene's stretching ([`crate::jobs::stiffen`]), one row each, softest first.
fn write_stiffening(
    file: &hdf5::File,
    scene: &Scene,
    stages: &[crate::jobs::stiffen_band::Stage],
) -> hdf5::Result<()> {
    let g = file.create_group("stiffening")?;
    let col = |f: &dyn Fn(&crate::jobs::stiffen_band::Stage) -> f64| {
        stages.iter().map(f).collect::<Vec<f64>>()
    };
    let n = [("stage", stages.len())];
    dataset(
        &g,
        "k_rod",
        &col(&|s| s.factor * scene.moduli.k_rod),
        &n,
        "energy / length²",
        "rod stretching modulus of each stage",
    )?;
    dataset(
        &g,
        "k_con",
        &col(&|s| s.factor * scene.moduli.k_con),
        &n,
        "energy / length²",
        "connector stretching modulus of each stage",
    )?;
    dataset(
        &g,
        "iterations",
        &col(&|s| s.iterations as f64),
        &n,
        "1",
        "band iterations of each stage",
    )?;
    dataset(
        &g,
        "converged",
        &col(&|s| if s.converged { 1.0 } else { 0.0 }),
        &n,
        "1",
        "1 if the stage's band converged",
    )?;
    dataset(
        &g,
        "forward_barrier",
        &col(&|s| s.forward_barrier),
        &n,
        "energy",
        "forward barrier of each stage's band",
    )?;
    Ok(())
}

/// The `chain` group: the minima and saddles along the path and each segment's
/// barriers and band.
pub(super) fn write_chain(file: &hdf5::File, chain: &Chain) -> hdf5::Result<()> {
    let g = file.create_group("chain")?;
    let k = chain.segments.len();
    attr_u64(&g, "segments", k as u64)?;
    attr_u64(&g, "split_iterations", chain.split_iterations as u64)?;
    attr_bool(&g, "capped", chain.capped)?;
    let float = |v: Vec<usize>| v.into_iter().map(|x| x as f64).collect::<Vec<f64>>();
    let per = |f: &dyn Fn(&Transition) -> f64| chain.segments.iter().map(f).collect::<Vec<f64>>();
    let minima: Vec<f64> = chain.minima.iter().map(|e| e.relaxation.energy).collect();
    dataset(
        &g,
        "minimum_images",
        &float(chain.minimum_images()),
        &[("minimum", k + 1)],
        "1",
        "index into images/ of each minimum along the path (the endpoints first and last)",
    )?;
    dataset(
        &g,
        "minimum_energies",
        &minima,
        &[("minimum", k + 1)],
        "energy",
        "energy of each minimum along the path",
    )?;
    let origins: Vec<&str> = chain.minima.iter().map(|e| e.origin.as_str()).collect();
    strings(
        &g,
        "minimum_origins",
        &origins,
        "minimum",
        "how each minimum along the path was made (a guess, a file, or the band it interrupted)",
    )?;
    write_minimum_solvers(&g, chain)?;
    dataset(
        &g,
        "saddle_images",
        &float(chain.saddle_images()),
        &[("segment", k)],
        "1",
        "index into images/ of the saddle of each segment",
    )?;
    let saddles = per(&|t| t.saddle.energy);
    dataset(
        &g,
        "saddle_energies",
        &saddles,
        &[("segment", k)],
        "energy",
        "energy of the saddle of each segment (refined where the refinement succeeded)",
    )?;
    let forward: Vec<f64> = (0..k).map(|i| saddles[i] - minima[i]).collect();
    let backward: Vec<f64> = (0..k).map(|i| saddles[i] - minima[i + 1]).collect();
    dataset(
        &g,
        "forward_barriers",
        &forward,
        &[("segment", k)],
        "energy",
        "saddle energy minus the energy of the minimum before it",
    )?;
    dataset(
        &g,
        "backward_barriers",
        &backward,
        &[("segment", k)],
        "energy",
        "saddle energy minus the energy of the minimum after it",
    )?;
    dataset(
        &g,
        "first_order",
        &per(&|t| f64::from(u8::from(t.saddle.is_first_order()))),
        &[("segment", k)],
        "1",
        "1 where the segment's saddle has exactly one negative Hessian eigenvalue",
    )?;
    dataset(
        &g,
        "converged",
        &per(&|t| f64::from(u8::from(t.band.converged))),
        &[("segment", k)],
        "1",
        "1 where the segment's band converged",
    )?;
    dataset(
        &g,
        "iterations",
        &per(&|t| t.band.iterations as f64),
        &[("segment", k)],
        "1",
        "band iterations of each segment",
    )?;
    Ok(())
}
