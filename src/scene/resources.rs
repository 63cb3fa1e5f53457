//! What a job on a scene needs in memory and in time, estimated before it
//! starts, so that a scene that would not fit, or would run for days, is
//! refused with the estimate instead of running until the allocator aborts,
//! the machine swaps or the cluster kills it.
//!
//! The memory estimate counts the large arrays, in bytes of `f64`: the model's
//! basis values at the Gauss points and one banded Hessian; per image of a band
//! its coefficients, gradient, Hessian and the band's local model of it (four
//! banded matrices in all); and the samples an output file holds while it is
//! written (a shape file one surface of `samples_v × samples_u` points and
//! about 40 sampled fields; a path file that for every image, all held before
//! the serial HDF5 writes). The limit is half the machine's physical memory
//! (`MemTotal` of `/proc/meminfo`; 8 GiB where it cannot be read).
//!
//! The time estimate is a typical run, not a bound: a cost per Gauss point of
//! one image in one band iteration, a cost per Gauss point of one relaxed shape
//! (its nested levels and its error estimate on the bisected mesh), a cost per
//! output sample, and the band's typical iteration count, all measured on the
//! 2-core AMD EPYC VM of the README (one thread). A band that does not
//! converge runs to `neb.max_iter` iterations, which the estimate does not
//! assume. The limit is [`max_hours`] hours (24 unless `--max-hours` says
//! otherwise).
//!
//! The check against non-axisymmetric modes (`stability.modes = M`) adds, per
//! state checked (a shape; a band's two endpoints and its saddle), the general
//! density's Hessian at every Gauss point and `M` mode blocks of twice the
//! Hessian's size with their slicing: in memory each thread's block and its
//! factorizations, in time a cost per Gauss point and mode.
//!
//! A surface without axial symmetry (`discretization.n_u`) has `3 n n_u`
//! unknowns and a Hessian of half-bandwidth `3 n_u (p + 1)`: in memory the
//! Hessian and the copies its factorizations and slicing keep (about eight
//! for a shape), in time the Hessian's assembly per Gauss point and its
//! banded factorizations, `O(dim · kd²)` each, which grow as `n n_u³` and
//! dominate at large `n_u` ([`surface_memory`], [`surface_time`]). Their
//! discretization error estimates, on the mesh with every span bisected,
//! are not in these: the estimate checks that mesh as a shape of its own
//! and is left out, not the job, where it is beyond the limits
//! (`jobs/surface_estimate.rs`).

use super::Scene;
use crate::error::{Error, Result};

/// Which job the estimate is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Job {
    /// One shape (relax, continue's branch points, minima's critical points).
    Shape,
    /// A band of the scene's `neb.images` (neb, and the bands of continue and
    /// minima).
    Band,
}

/// Bytes of one `f64`.
const F64: f64 = 8.0;

/// Sampled fields per `v` sample in a shape (fields, derivatives, strains,
/// energy density), rounded up.
const FIELDS_PER_SAMPLE: f64 = 40.0;

/// An estimate: the amount in all, and the part with the key that drives it most.
#[derive(Clone, Debug, PartialEq)]
pub struct Estimate {
    /// Bytes ([`memory`]) or seconds ([`time`]).
    pub amount: f64,
    /// The key whose value drives the largest part, and what that part is.
    pub key: &'static str,
    pub what: String,
}

/// The memory estimate of `job` on `scene`, in bytes.
pub fn memory(scene: &Scene, job: Job) -> Estimate {
    if scene.discretization.around.is_some() {
        return surface_memory(scene, job);
    }
    let d = &scene.discretization;
    let (n, p, q) = (d.n as f64, d.p as f64, d.q as f64);
    let fields = scene.field_names().len() as f64;
    let dim = fields * n;
    let band = fields * (p + 1.0);
    let hessian = dim * (band + 1.0) * F64;
    let model = n * q * (p + 1.0) * 3.0 * F64 + hessian;
    let (sv, su) = (scene.output.samples_v as f64, surface_columns(scene, job));
    let shape_samples = (sv * su * 3.0 + sv * FIELDS_PER_SAMPLE) * F64;
    let images = match job {
        Job::Shape => 1.0,
        Job::Band => scene.neb.images as f64 + 2.0,
    };
    let per_image = match job {
        Job::Shape => 3.0 * dim * F64,
        Job::Band => 4.0 * hessian + 3.0 * dim * F64,
    };
    // the check's general-density Hessians (18 × 18 per point) and, per
    // thread, a mode block and its metric with the slicing's copies and LU
    // factor (about eight blocks of 6n × 6(p + 1))
    let check = if scene.stability.modes > 0 {
        let threads = rayon::current_num_threads() as f64;
        n * q * 324.0 * F64 + threads * 8.0 * 6.0 * n * 6.0 * (p + 1.0) * F64
    } else {
        0.0
    };
    let parts = [
        (
            model + images * per_image + check,
            mesh_key(n, images),
            format!(
                "{dim} coefficients{}",
                if images > 1.0 {
                    format!(" in each of {images} images")
                } else {
                    String::new()
                }
            ),
        ),
        (
            images * shape_samples,
            samples_key(images, sv, su),
            format!(
                "{images} sampled surface{} of {sv} × {su} points",
                if images > 1.0 { "s" } else { "" }
            ),
        ),
    ];
    largest(parts)
}

/// The surface points per `v` sample that `job`'s file stores: `samples_u`
/// where it stores its surfaces (`output.surfaces`: a shape file unless the
/// scene says false, a path file only where it says true), else none (the
/// sampled fields alone, counted apart).
fn surface_columns(scene: &Scene, job: Job) -> f64 {
    let file = match job {
        Job::Shape => super::SurfaceFile::Shape,
        Job::Band => super::SurfaceFile::Path,
    };
    if scene.output.surfaces_of(file) {
        scene.output.samples_u as f64
    } else {
        0.0
    }
}

/// The key of a part that grows with the mesh and the images: the one
/// furthest above its default (n = 16, 15 images: 17 in all), the one to lower.
fn mesh_key(n: f64, images: f64) -> &'static str {
    if images / 17.0 > n / 16.0 {
        "neb.images"
    } else {
        "discretization.n"
    }
}

/// The key of the check's part, which grows with the mesh and the modes
/// checked: the one furthest above its default (n = 16,
/// [`super::DEFAULT_MODES`]), the one to lower.
fn check_key(n: f64, modes: f64) -> &'static str {
    if modes / super::DEFAULT_MODES as f64 > n / 16.0 {
        "stability.modes"
    } else {
        "discretization.n"
    }
}

/// The key of a part that grows with the images and their `sv × su` samples:
/// the one furthest above its default (17 images, 201 × 65 samples).
fn samples_key(images: f64, sv: f64, su: f64) -> &'static str {
    let (over_v, over_u) = (sv / 201.0, su / 65.0);
    if images / 17.0 > over_u.max(over_v) {
        "neb.images"
    } else if over_u >= over_v {
        "output.samples_u"
    } else {
        "output.samples_v"
    }
}

/// The sum of `parts`, named by the largest one.
fn largest<const N: usize>(parts: [(f64, &'static str, String); N]) -> Estimate {
    let amount = parts.iter().map(|p| p.0).sum();
    let (_, key, what) = parts
        .into_iter()
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .unwrap_or((0.0, "discretization.n", String::new()));
    Estimate { amount, key, what }
}

/// Seconds per Gauss point of one image in one band iteration: its energy,
/// gradient and Hessian, its share of the band's banded solves and force
/// projection (the default scene's job, its bisected estimate included,
/// measured 1.27 µs at n = 64, 0.95 µs at n = 256 (1.88 s: 17 images × 114
/// iterations × 1024 points) and 1.85 µs at n = 1024 (34 s), where the band
/// no longer fits the cache).
const BAND_SECONDS_PER_POINT: f64 = 1.5e-6;

/// Seconds per Gauss point of one relaxed shape, its nested coarser levels and
/// its error estimate on the bisected mesh included (1.03 s for `relax` of the
/// default scene at n = 4096, 16 384 points: 63 µs).
const SHAPE_SECONDS_PER_POINT: f64 = 60e-6;

/// Seconds per output sample of a surface, sampled and written (1.9 s more for
/// the default job's 17 surfaces at 201 × 6500 points than at 201 × 65: 85 ns).
const SAMPLE_SECONDS: f64 = 100e-9;

/// Seconds per Gauss point of the general density's Hessian at a state, the
/// check's part shared by its modes (3.4–9 µs measured on the default
/// scene's twisted minimum at n = 16, 64, 256 and 1024, one thread).
const CHECK_SECONDS_PER_POINT: f64 = 6e-6;

/// Seconds per Gauss point of one mode block: its assembly (5–14 µs), inertia
/// and lowest eigenpairs (about 20 inertia counts and 2 LU factorizations of
/// the block: 24–35 µs in all, measured as for [`CHECK_SECONDS_PER_POINT`]).
const MODE_SECONDS_PER_POINT: f64 = 30e-6;

/// The states a job checks against non-axisymmetric modes: the shape, or a
/// band's two endpoints and its saddle.
fn checked_states(job: Job) -> f64 {
    match job {
        Job::Shape => 1.0,
        Job::Band => 3.0,
    }
}

/// The part of [`time`] that the check against non-axisymmetric modes takes
/// (seconds; 0 without a check).
pub fn check_time(scene: &Scene, job: Job) -> f64 {
    let modes = scene.stability.modes as f64;
    if modes == 0.0 {
        return 0.0;
    }
    let points = scene.discretization.n as f64 * scene.discretization.q as f64;
    checked_states(job) * points * (CHECK_SECONDS_PER_POINT + modes * MODE_SECONDS_PER_POINT)
}

/// The band's typical iteration count at `n` spans: 38, 49, 77, 114 and 265
/// iterations were measured for the default scene at n = 16, 64, 128, 256 and
/// 1024, which `40 (n/16)^0.45` follows within a factor 1.5.
fn band_iterations(n: f64) -> f64 {
    40.0 * (n / 16.0).max(1.0).powf(0.45)
}

/// The typical run time of `job` on `scene`, in seconds on one thread of the
/// machine the constants were measured on.
pub fn time(scene: &Scene, job: Job) -> Estimate {
    if scene.discretization.around.is_some() {
        return surface_time(scene, job);
    }
    let d = &scene.discretization;
    let n = d.n as f64;
    let points = n * d.q as f64;
    let (sv, su) = (scene.output.samples_v as f64, surface_columns(scene, job));
    let (images, solve, what) = match job {
        Job::Shape => (
            1.0,
            points * SHAPE_SECONDS_PER_POINT,
            format!("one shape of {points} Gauss points"),
        ),
        Job::Band => {
            let images = scene.neb.images as f64 + 2.0;
            let iterations = band_iterations(n);
            (
                images,
                images * iterations * points * BAND_SECONDS_PER_POINT,
                format!(
                    "{images} images × about {iterations:.0} band iterations × {points} Gauss points"
                ),
            )
        }
    };
    let (modes, states) = (scene.stability.modes, checked_states(job));
    largest([
        (solve, mesh_key(n, images), what),
        (
            images * sv * su * SAMPLE_SECONDS,
            samples_key(images, sv, su),
            format!("{images} sampled surface(s) of {sv} × {su} points"),
        ),
        (
            check_time(scene, job),
            check_key(n, modes as f64),
            format!(
                "the check of {states} state(s) against {modes} non-axisymmetric modes × {points} Gauss points"
            ),
        ),
    ])
}

/// Seconds per Gauss point of the surface model's Hessian (the general
/// density's jet Hessian and its chain rule to 48 local coefficients:
/// 10.7–14.5 µs measured at n = 32, n_u = 16 on the README's VM under load,
/// tests/surface_scale.rs).
const SURFACE_HESSIAN_SECONDS_PER_POINT: f64 = 12e-6;

/// Seconds per `dim · kd²` of one banded factorization or inertia count of
/// the surface Hessian (6.9 ms for the Cholesky factor and 5.9 ms for an
/// inertia count at dim = 1456, kd = 191: 0.13 and 0.11 ns).
const FACTOR_SECONDS: f64 = 0.13e-9;

/// Hessians and factorizations of one relaxed surface: about 15 Newton
/// iterations (6–16 measured) and the certificate's slicing (about 150
/// inertia counts), rounded up.
const SURFACE_SHAPE_WORK: (f64, f64) = (20.0, 200.0);

/// Factorizations per image and band iteration of a band of surfaces (its
/// local model and the image's inertia): an extrapolation from the
/// axisymmetric band, not measured on surfaces.
const SURFACE_BAND_FACTORS: f64 = 3.0;

/// Unknowns, half-bandwidth and Gauss points of a surface scene.
fn surface_size(scene: &Scene) -> (f64, f64, f64) {
    let d = &scene.discretization;
    let a = d
        .around
        .map_or((1.0, 1.0, 1.0), |a| (a.n as f64, a.p as f64, a.q as f64));
    let (n, p, q) = (d.n as f64, d.p as f64, d.q as f64);
    (3.0 * n * a.0, 3.0 * a.0 * (p + 1.0), n * q * a.0 * a.2)
}

/// The key of a surface part that grows with both meshes and the images:
/// the one furthest above its default (n = n_u = 16, 17 images).
fn surface_key(scene: &Scene, images: f64) -> &'static str {
    let n = scene.discretization.n as f64;
    let n_u = scene.discretization.around.map_or(0.0, |a| a.n as f64);
    if images / 17.0 > (n / 16.0).max(n_u / 16.0) {
        "neb.images"
    } else if n_u >= n {
        "discretization.n_u"
    } else {
        "discretization.n"
    }
}

/// [`memory`] for a surface: per image the Hessian and the copies of it that
/// its factorizations and slicing keep (eight for a shape; four and the
/// coefficients for each image of a band, as for the axisymmetric band), the
/// density's spontaneous strains at every Gauss point, and the samples.
pub fn surface_memory(scene: &Scene, job: Job) -> Estimate {
    let (dim, kd, points) = surface_size(scene);
    let hessian = dim * (kd + 1.0) * F64;
    let (images, per_image) = match job {
        Job::Shape => (1.0, 8.0 * hessian + 3.0 * dim * F64),
        Job::Band => (
            scene.neb.images as f64 + 2.0,
            4.0 * hessian + 3.0 * dim * F64,
        ),
    };
    let (sv, su) = (scene.output.samples_v as f64, scene.output.samples_u as f64);
    let shape_samples = (sv * su * (3.0 + FIELDS_PER_SAMPLE)) * F64;
    largest([
        (
            images * per_image + points * 5.0 * F64,
            surface_key(scene, images),
            format!(
                "{dim} coefficients of a surface with a Hessian of half-bandwidth {kd}{}",
                if images > 1.0 {
                    format!(" in each of {images} images")
                } else {
                    String::new()
                }
            ),
        ),
        (
            images * shape_samples,
            samples_key(images, sv, su),
            format!("{images} sampled surface(s) of {sv} × {su} points"),
        ),
    ])
}

/// [`time`] for a surface: Hessians per Gauss point and banded
/// factorizations per `dim · kd²` ([`SURFACE_SHAPE_WORK`] for a shape,
/// [`SURFACE_BAND_FACTORS`] per image and iteration of a band).
pub fn surface_time(scene: &Scene, job: Job) -> Estimate {
    let (dim, kd, points) = surface_size(scene);
    let hessian = points * SURFACE_HESSIAN_SECONDS_PER_POINT;
    let factor = dim * kd * kd * FACTOR_SECONDS;
    let (images, solve, what) = match job {
        Job::Shape => {
            let (h, f) = SURFACE_SHAPE_WORK;
            (1.0, h * hessian + f * factor, format!("one surface of {dim} coefficients (half-bandwidth {kd}) and {points} Gauss points"))
        }
        Job::Band => {
            let images = scene.neb.images as f64 + 2.0;
            let iterations = band_iterations(scene.discretization.n as f64);
            (
                images,
                images * iterations * (hessian + SURFACE_BAND_FACTORS * factor),
                format!("{images} images × about {iterations:.0} band iterations of a surface of {dim} coefficients"),
            )
        }
    };
    let (sv, su) = (scene.output.samples_v as f64, scene.output.samples_u as f64);
    largest([
        (solve, surface_key(scene, images), what),
        (
            images * sv * su * SAMPLE_SECONDS,
            samples_key(images, sv, su),
            format!("{images} sampled surface(s) of {sv} × {su} points"),
        ),
    ])
}

/// The longest a job may be estimated to take, in hours: 24, or what
/// [`set_max_hours`] set (the command line's `--max-hours`).
pub fn max_hours() -> f64 {
    f64::from_bits(MAX_HOURS.load(std::sync::atomic::Ordering::Relaxed))
}

/// Sets [`max_hours`] for the rest of the process.
pub fn set_max_hours(hours: f64) {
    MAX_HOURS.store(hours.to_bits(), std::sync::atomic::Ordering::Relaxed);
}

/// The bits of [`max_hours`] (24.0 as an `f64`).
static MAX_HOURS: std::sync::atomic::AtomicU64 =
    std::sync::atomic::AtomicU64::new(0x4038_0000_0000_0000);

/// The machine's physical memory in bytes (`MemTotal`), if it can be read.
pub fn physical_memory() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024.0)
}

/// Refuses `job` on `scene` where its [`memory`] estimate exceeds half of
/// `memory` bytes, or its [`time`] estimate exceeds `hours` hours, naming the
/// key that drives it and the estimate.
pub fn check_within(scene: &Scene, job: Job, memory_bytes: f64, hours: f64) -> Result<()> {
    let e = memory(scene, job);
    if e.amount > 0.5 * memory_bytes {
        return Err(Error::Scene {
            file: scene.name.clone(),
            key: e.key.into(),
            reason: format!(
                "the job would need about {} of memory ({}), more than half of this machine's {}: lower it",
                gigabytes(e.amount),
                e.what,
                gigabytes(memory_bytes)
            ),
        });
    }
    let t = time(scene, job);
    if t.amount > hours * 3600.0 {
        return Err(Error::Scene {
            file: scene.name.clone(),
            key: t.key.into(),
            reason: format!(
                "the job would take about {} ({}, at the rates measured on the README's machine), more than the limit of {hours} hours: lower it, or raise the limit with --max-hours",
                duration(t.amount),
                t.what
            ),
        });
    }
    Ok(())
}

/// [`check_within`] this machine's memory and [`max_hours`].
pub fn check(scene: &Scene, job: Job) -> Result<()> {
    check_within(
        scene,
        job,
        physical_memory().unwrap_or(8.0 * 1024f64.powi(3)),
        max_hours(),
    )
}

/// `seconds` in the unit that reads best: seconds, minutes, hours or days.
fn duration(seconds: f64) -> String {
    match seconds {
        s if s < 10.0 => format!("{s:.2} s"),
        s if s < 120.0 => format!("{s:.0} s"),
        s if s < 7200.0 => format!("{:.0} minutes", s / 60.0),
        s if s < 172_800.0 => format!("{:.1} hours", s / 3600.0),
        s => format!("{:.1} days", s / 86400.0),
    }
}

fn gigabytes(bytes: f64) -> String {
    format!("{:.1} GB", bytes / 1e9)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene(edit: &str, with: &str) -> Scene {
        let text = include_str!("../../configs/default.toml").replace(edit, with);
        Scene::from_toml(&text, "default", "test").expect("a valid scene")
    }

    /// The path file of the default scene with `output.surfaces = true` holds
    /// 17 surfaces of 201 × 65 points: 17 · (201 · 65 · 3 + 201 · 40) · 8
    /// bytes = 6.4 MB, the bulk of its estimate; without them (the default)
    /// the estimate is less by 17 · 201 · 65 · 3 · 8 bytes; `samples_u = 1e7`
    /// makes one shape's surface the 48.24 GB that the allocator once failed
    /// to find.
    #[test]
    fn the_estimate_counts_the_surfaces_and_the_band() {
        let band = memory(
            &scene("samples_u = 65", "samples_u = 65\nsurfaces = true"),
            Job::Band,
        );
        let surfaces = 17.0 * (201.0 * 65.0 * 3.0 + 201.0 * 40.0) * 8.0;
        assert!(
            band.amount > surfaces && band.amount < 1.2 * surfaces,
            "{band:?}"
        );
        let bare = memory(&scene("", ""), Job::Band);
        let points = 17.0 * 201.0 * 65.0 * 3.0 * 8.0;
        assert!(
            (band.amount - bare.amount - points).abs() < 1e-6 * points,
            "{bare:?}"
        );
        let wide = memory(&scene("samples_u = 65", "samples_u = 10000000"), Job::Shape);
        assert!((wide.amount - 48.24e9).abs() < 0.01 * 48.24e9, "{wide:?}");
        assert_eq!(wide.key, "output.samples_u");
        let fine = memory(&scene("n = 16", "n = 100000000"), Job::Shape);
        assert_eq!(fine.key, "discretization.n");
        assert_eq!(
            memory(&scene("n = 16", "n = 100000000"), Job::Band).key,
            "discretization.n"
        );
        let many = memory(&scene("images = 15", "images = 1000000"), Job::Band);
        assert_eq!(many.key, "neb.images");
    }

    /// An absurd number of modes checked is refused by the time it would
    /// take, naming `stability.modes`; the check's part is counted once, and
    /// not at all without a check.
    #[test]
    fn an_absurd_mode_range_is_refused_naming_its_key() {
        let s = scene("[output]", "[stability]\nmodes = 1000000000\n[output]");
        let err = check_within(&s, Job::Shape, 1e15, 24.0)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("stability.modes") && err.contains("non-axisymmetric modes"),
            "{err}"
        );
        let base = time(&scene("", ""), Job::Band);
        let off = scene("[output]", "[stability]\nmodes = 0\n[output]");
        assert_eq!(check_time(&off, Job::Band), 0.0);
        let check = check_time(&scene("", ""), Job::Band);
        assert!(check > 0.0 && (time(&off, Job::Band).amount + check - base.amount).abs() < 1e-12);
        assert!(check_within(&scene("", ""), Job::Band, 1e15, 24.0).is_ok());
    }

    #[test]
    fn a_scene_beyond_half_the_memory_is_refused_naming_the_key() {
        let s = scene("samples_u = 65", "samples_u = 10000000");
        assert!(check_within(&s, Job::Shape, 200e9, 24.0).is_ok());
        let err = check_within(&s, Job::Shape, 64e9, 24.0)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("output.samples_u") && err.contains("48.2 GB") && err.contains("64.0 GB"),
            "{err}"
        );
        assert!(check_within(&scene("", ""), Job::Band, 1e9, 24.0).is_ok());
    }

    /// The default job is estimated at a fraction of a second (0.09 s wall
    /// measured), and the time grows as `n^1.45` with the mesh (its iterations
    /// as `n^0.45`) and linearly with the images and the samples: the
    /// formula's own proportions (against the binary's measured runs:
    /// tests/estimate.rs).
    #[test]
    fn the_time_estimate_scales_with_the_mesh_images_and_samples() {
        let base = time(&scene("", ""), Job::Band);
        assert!(base.amount > 0.01 && base.amount < 1.0, "{base:?}");
        let fine = time(&scene("n = 16", "n = 4096"), Job::Band);
        assert_eq!(fine.key, "discretization.n");
        // the default path file stores no surfaces: no sampling time counted
        let check = |s: &Scene| check_time(s, Job::Band);
        let fine_scene = scene("n = 16", "n = 4096");
        let ratio = (fine.amount - check(&fine_scene)) / (base.amount - check(&scene("", "")));
        assert!((ratio / 256f64.powf(1.45) - 1.0).abs() < 0.2, "{ratio}");
        let many = time(&scene("images = 15", "images = 1500"), Job::Band);
        assert_eq!(many.key, "neb.images");
        let c = check(&scene("", ""));
        assert!(((many.amount - c) / (base.amount - c) / (1502.0 / 17.0) - 1.0).abs() < 1e-12);
        assert!(time(&scene("", ""), Job::Shape).amount < base.amount);
        let wide = time(&scene("samples_u = 65", "samples_u = 650000"), Job::Shape);
        assert_eq!(wide.key, "output.samples_u");
        assert!((wide.amount - 201.0 * 650000.0 * SAMPLE_SECONDS).abs() < 0.01 * wide.amount);
    }

    /// An oversized surface is refused naming the mesh that drives it:
    /// `discretization.n_u` where it is the larger, `discretization.n`
    /// otherwise; the scale point of issue 40 (n = 32, n_u = 16) passes, its
    /// relax estimated at a few seconds; the memory grows as `n n_u²`.
    #[test]
    fn an_oversized_surface_is_refused_naming_its_key() {
        let surface = |n: usize, n_u: usize| scene("n = 16", &format!("n = {n}\nn_u = {n_u}"));
        let small = surface(32, 16);
        assert!(check_within(&small, Job::Shape, 16e9, 24.0).is_ok());
        let t = time(&small, Job::Shape).amount;
        assert!(t > 0.5 && t < 10.0, "{t}");
        let m = |s: &Scene| memory(s, Job::Shape).amount;
        let ratio = m(&surface(32, 128)) / m(&surface(32, 64));
        assert!((ratio / 4.0 - 1.0).abs() < 0.05, "{ratio}");
        let err = check_within(&surface(64, 2048), Job::Shape, 16e9, 24.0)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("`discretization.n_u`") && err.contains("memory"),
            "{err}"
        );
        let err = check_within(&surface(100000, 64), Job::Shape, 1e15, 24.0)
            .unwrap_err()
            .to_string();
        assert!(err.contains("`discretization.n`"), "{err}");
        let err = check_within(&surface(512, 512), Job::Shape, 1e15, 24.0)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("`discretization.n_u`") && err.contains("hours"),
            "{err}"
        );
        // without n_u nothing changes
        assert_eq!(
            memory(&scene("", ""), Job::Shape),
            memory(&scene("n = 16", "n = 16"), Job::Shape)
        );
    }

    /// A mesh that fits in memory but would run for days is refused by its
    /// time, naming `discretization.n`, the hours and the limit; a lower limit
    /// refuses what the default one lets through.
    #[test]
    fn a_scene_beyond_the_time_limit_is_refused_naming_the_key() {
        let s = scene("n = 16", "n = 1000000");
        let err = check_within(&s, Job::Band, 1e15, 24.0)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("discretization.n")
                && err.contains("hours")
                && err.contains("--max-hours"),
            "{err}"
        );
        assert!(check_within(&s, Job::Shape, 1e15, 24.0).is_ok());
        let mid = scene("n = 16", "n = 4096");
        assert!(check_within(&mid, Job::Band, 1e15, 24.0).is_ok());
        assert!(check_within(&mid, Job::Band, 1e15, 0.01).is_err());
    }
}
