//! What a job on a scene needs in memory, estimated before it starts, so that
//! a scene that would not fit is refused with the estimate instead of running
//! until the allocator aborts or the machine swaps.
//!
//! The estimate counts the large arrays, in bytes of `f64`: the model's basis
//! values at the Gauss points and one banded Hessian; per image of a band its
//! coefficients, gradient, Hessian and the band's local model of it (four
//! banded matrices in all); and the samples an output file holds while it is
//! written (a shape file one surface of `samples_v × samples_u` points and
//! about 40 sampled fields; a path file that for every image, all held before
//! the serial HDF5 writes). The limit is half the machine's physical memory
//! (`MemTotal` of `/proc/meminfo`; 8 GiB where it cannot be read).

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

/// An estimate: bytes in all, and the part with the key that drives it most.
#[derive(Clone, Debug, PartialEq)]
pub struct Estimate {
    pub bytes: f64,
    /// The key whose value drives the largest part, and what that part is.
    pub key: &'static str,
    pub what: String,
}

/// The memory estimate of `job` on `scene`.
pub fn estimate(scene: &Scene, job: Job) -> Estimate {
    let d = &scene.discretization;
    let (n, p, q) = (d.n as f64, d.p as f64, d.q as f64);
    let fields = scene.field_names().len() as f64;
    let dim = fields * n;
    let band = fields * (p + 1.0);
    let hessian = dim * (band + 1.0) * F64;
    let model = n * q * (p + 1.0) * 3.0 * F64 + hessian;
    let (sv, su) = (scene.output.samples_v as f64, scene.output.samples_u as f64);
    let shape_samples = (sv * su * 3.0 + sv * FIELDS_PER_SAMPLE) * F64;
    let images = match job {
        Job::Shape => 1.0,
        Job::Band => scene.neb.images as f64 + 2.0,
    };
    let per_image = match job {
        Job::Shape => 3.0 * dim * F64,
        Job::Band => 4.0 * hessian + 3.0 * dim * F64,
    };
    // the key named is the one furthest above its default (n = 16, 15 images,
    // 201 × 65 samples): the one to lower
    let (over_n, over_images) = (n / 16.0, images / 17.0);
    let (over_v, over_u) = (sv / 201.0, su / 65.0);
    let parts = [
        (
            model + images * per_image,
            if over_images > over_n {
                "neb.images"
            } else {
                "discretization.n"
            },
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
            if over_images > over_u.max(over_v) {
                "neb.images"
            } else if over_u >= over_v {
                "output.samples_u"
            } else {
                "output.samples_v"
            },
            format!(
                "{images} sampled surface{} of {sv} × {su} points",
                if images > 1.0 { "s" } else { "" }
            ),
        ),
    ];
    let bytes = parts.iter().map(|p| p.0).sum();
    let (_, key, what) = parts
        .into_iter()
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .unwrap_or((0.0, "discretization.n", String::new()));
    Estimate { bytes, key, what }
}

/// The machine's physical memory in bytes (`MemTotal`), if it can be read.
pub fn physical_memory() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024.0)
}

/// Refuses `job` on `scene` where its [`estimate`] exceeds half of `memory`
/// bytes, naming the key that drives it and the estimate.
pub fn check_within(scene: &Scene, job: Job, memory: f64) -> Result<()> {
    let e = estimate(scene, job);
    if e.bytes <= 0.5 * memory {
        return Ok(());
    }
    Err(Error::Scene {
        file: scene.name.clone(),
        key: e.key.into(),
        reason: format!(
            "the job would need about {} of memory ({}), more than half of this machine's {}: lower it",
            gigabytes(e.bytes),
            e.what,
            gigabytes(memory)
        ),
    })
}

/// [`check_within`] this machine's memory.
pub fn check(scene: &Scene, job: Job) -> Result<()> {
    check_within(
        scene,
        job,
        physical_memory().unwrap_or(8.0 * 1024f64.powi(3)),
    )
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

    /// The path file of the default scene holds 17 surfaces of 201 × 65
    /// points: 17 · (201 · 65 · 3 + 201 · 40) · 8 bytes = 6.4 MB, the bulk of
    /// its estimate; `samples_u = 1e7` makes one shape's surface the 48.24 GB
    /// that the allocator once failed to find.
    #[test]
    fn the_estimate_counts_the_surfaces_and_the_band() {
        let band = estimate(&scene("", ""), Job::Band);
        let surfaces = 17.0 * (201.0 * 65.0 * 3.0 + 201.0 * 40.0) * 8.0;
        assert!(
            band.bytes > surfaces && band.bytes < 1.2 * surfaces,
            "{band:?}"
        );
        let wide = estimate(&scene("samples_u = 65", "samples_u = 10000000"), Job::Shape);
        assert!((wide.bytes - 48.24e9).abs() < 0.01 * 48.24e9, "{wide:?}");
        assert_eq!(wide.key, "output.samples_u");
        let fine = estimate(&scene("n = 16", "n = 100000000"), Job::Shape);
        assert_eq!(fine.key, "discretization.n");
        assert_eq!(
            estimate(&scene("n = 16", "n = 100000000"), Job::Band).key,
            "discretization.n"
        );
        let many = estimate(&scene("images = 15", "images = 1000000"), Job::Band);
        assert_eq!(many.key, "neb.images");
    }

    #[test]
    fn a_scene_beyond_half_the_memory_is_refused_naming_the_key() {
        let s = scene("samples_u = 65", "samples_u = 10000000");
        assert!(check_within(&s, Job::Shape, 200e9).is_ok());
        let err = check_within(&s, Job::Shape, 64e9).unwrap_err().to_string();
        assert!(
            err.contains("output.samples_u") && err.contains("48.2 GB") && err.contains("64.0 GB"),
            "{err}"
        );
        assert!(check_within(&scene("", ""), Job::Band, 1e9).is_ok());
    }
}
