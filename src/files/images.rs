//! The images of a band in a path file: every quantity that differs from image
//! to image stacked in one array whose first dimension is `image` (format 5),
//! what every image shares (the `v` and `u` grids, which coefficients are
//! fixed) once; and the reader of the images' coefficients in this layout and
//! in the one group per image of formats 1 to 4. The layout is documented in
//! `docs/files.md` ("Path files").

use crate::files::h5::{self, attr_f64, dataset, labels, mask, strings};
use crate::files::shapefile::{columns, field_meta, SURFACE, U_GRID, V_GRID};
use crate::model::samples::Samples;
use crate::model::Model;
use crate::physics::energy::TERM_NAMES;
use crate::scene::Scene;

/// One image as the path file stores it.
pub struct Image<'a> {
    /// Free coefficients.
    pub x: &'a [f64],
    /// Total energy and its six terms (energy units).
    pub energy: f64,
    pub terms: [f64; 6],
    pub samples: &'a Samples,
    /// How the image was made where it is a relaxed minimum (an endpoint's
    /// guess or file, or `intermediate minimum …`); `None` for the others.
    pub origin: Option<&'a str>,
}

/// Writes the group `images` of `images` (at least two, all sampled on the
/// same grids): the coordinates `image`, `v` and `u`, the energies, the flags
/// and origins, the sampled fields and strains on `(image, v)`, the
/// coefficients on `(image, coefficient)` with the fixed masks once, and where
/// `surfaces` is set the surfaces on `(image, v, u, xyz)`.
pub fn write(
    file: &hdf5::File,
    scene: &Scene,
    model: &Model,
    images: &[Image],
    surfaces: bool,
) -> hdf5::Result<()> {
    let g = file.create_group("images")?;
    let m = images.len();
    let first = images
        .first()
        .ok_or_else(|| hdf5::Error::from("a band without images".to_string()))?
        .samples;
    let (nv, nu) = (first.v.len(), first.u.len());
    attr_f64(&g, "R0", scene.r0)?;
    h5::index(
        &g,
        "image",
        m,
        "index of the image along the band (endpoints first and last)",
    )?;
    dataset(&g, "v", &first.v, &[("v", nv)], "length", V_GRID)?;
    dataset(&g, "u", &first.u, &[("u", nu)], "length", U_GRID)?;
    write_energies(&g, scene, images)?;
    write_flags(&g, images)?;
    write_samples(&g, images, nv)?;
    write_coefficients(&g, scene, model, images)?;
    if surfaces {
        write_surfaces(&g, images, nv, nu)?;
    }
    Ok(())
}

/// `energy` and each term the model has, on `image`.
fn write_energies(g: &hdf5::Group, scene: &Scene, images: &[Image]) -> hdf5::Result<()> {
    let on = [("image", images.len())];
    let totals: Vec<f64> = images.iter().map(|i| i.energy).collect();
    dataset(
        g,
        "energy",
        &totals,
        &on,
        "energy",
        "total energy of each image",
    )?;
    for (k, name) in TERM_NAMES.iter().enumerate() {
        if !scene.model.has_term(k) {
            continue;
        }
        let term: Vec<f64> = images.iter().map(|i| i.terms[k]).collect();
        dataset(
            g,
            name,
            &term,
            &on,
            "energy",
            &format!("the {name} term of each image's energy, rho * 2 pi R0 * int w dv"),
        )?;
    }
    Ok(())
}

/// `is_endpoint`, `is_minimum` and `origin` (empty where the image is not a
/// minimum), on `image`.
fn write_flags(g: &hdf5::Group, images: &[Image]) -> hdf5::Result<()> {
    let m = images.len();
    let endpoint: Vec<u8> = (0..m).map(|i| u8::from(i == 0 || i == m - 1)).collect();
    mask(
        g,
        "is_endpoint",
        &endpoint,
        "image",
        "1 for the band's two ends",
    )?;
    let minimum: Vec<u8> = images
        .iter()
        .map(|i| u8::from(i.origin.is_some()))
        .collect();
    mask(
        g,
        "is_minimum",
        &minimum,
        "image",
        "1 for the relaxed minima along the path (the ends and any intermediate minimum)",
    )?;
    let origin: Vec<&str> = images.iter().map(|i| i.origin.unwrap_or("")).collect();
    strings(
        g,
        "origin",
        &origin,
        "image",
        "how each minimum was made (a guess, a file, or the band it interrupted); empty for the other images",
    )
}

/// The sampled fields, their derivatives, the strains and the energy density,
/// each on `(image, v)`.
fn write_samples(g: &hdf5::Group, images: &[Image], nv: usize) -> hdf5::Result<()> {
    let per_image: Vec<_> = images.iter().map(|i| columns(i.samples)).collect();
    let mut stacked = Vec::with_capacity(images.len() * nv);
    for (k, c) in per_image[0].iter().enumerate() {
        stacked.clear();
        for cols in &per_image {
            stacked.extend_from_slice(cols[k].values);
        }
        dataset(
            g,
            &c.name,
            &stacked,
            &[("image", images.len()), ("v", nv)],
            &c.units,
            &c.description,
        )?;
    }
    Ok(())
}

/// The group `coefficients` (each field's full arrays on `(image,
/// coefficient)`) and the group `fixed` (which coefficients the boundary
/// conditions fix, the same for every image, on `coefficient`).
fn write_coefficients(
    g: &hdf5::Group,
    scene: &Scene,
    model: &Model,
    images: &[Image],
) -> hdf5::Result<()> {
    let (dofs, m) = (model.dofs(), images.len());
    let n = dofs.n();
    h5::dimension(g, "coefficient", n)?;
    let full: Vec<Vec<Vec<f64>>> = images.iter().map(|i| dofs.fields_of(i.x)).collect();
    let coefficients = g.create_group("coefficients")?;
    let fixed = g.create_group("fixed")?;
    for (f, name) in scene.field_names().iter().enumerate() {
        let (units, meaning) = field_meta(name);
        let stacked: Vec<f64> = full.iter().flat_map(|c| c[f].iter().copied()).collect();
        dataset(
            &coefficients,
            name,
            &stacked,
            &[("image", m), ("coefficient", n)],
            units,
            &format!("B-spline coefficients of {meaning} of each image (full arrays, fixed ones included)"),
        )?;
        let is_fixed: Vec<u8> = (0..n).map(|i| u8::from(dofs.is_fixed(i, f))).collect();
        mask(
            &fixed,
            name,
            &is_fixed,
            "coefficient",
            "1 where the boundary conditions fix the coefficient (in every image), 0 where it is free",
        )?;
    }
    Ok(())
}

/// `surface` on `(image, v, u, xyz)`, with the coordinate `xyz`.
fn write_surfaces(g: &hdf5::Group, images: &[Image], nv: usize, nu: usize) -> hdf5::Result<()> {
    labels(g, "xyz", &["x", "y", "z"], "Cartesian component")?;
    let (mut one, mut all) = (Vec::new(), Vec::with_capacity(images.len() * nv * nu * 3));
    for i in images {
        i.samples.surface_into(&mut one);
        all.extend_from_slice(&one);
    }
    dataset(
        g,
        "surface",
        &all,
        &[("image", images.len()), ("v", nv), ("u", nu), ("xyz", 3)],
        "length",
        SURFACE,
    )
}

/// The full coefficient arrays `[image][field][coefficient]` of the images of
/// the path file `file` of format `version`, `fields` by name: in format 5
/// the arrays `images/coefficients/FIELD` on `(image, coefficient)`, before it
/// the groups `images/NNN/coefficients/FIELD` in the order of their names.
/// The error names the dataset or group that is missing or of the wrong shape.
pub fn read_coefficients(
    file: &hdf5::File,
    version: u64,
    fields: &[&str],
) -> std::result::Result<Vec<Vec<Vec<f64>>>, String> {
    let images = file
        .group("images")
        .map_err(|e| format!("no group `images`: {e}"))?;
    if version < 5 {
        return read_groups(&images, fields);
    }
    let mut per_field = Vec::with_capacity(fields.len());
    let mut shape: Option<Vec<usize>> = None;
    for f in fields {
        let name = format!("images/coefficients/{f}");
        let ds = file
            .dataset(&name)
            .map_err(|e| format!("no dataset `{name}`: {e}"))?;
        let s = ds.shape();
        if s.len() != 2 || shape.as_ref().is_some_and(|first| *first != s) {
            return Err(format!(
                "`{name}` has the shape {s:?}: not one row of coefficients per image, as the other fields"
            ));
        }
        shape = Some(s);
        per_field.push(h5::read_f64s(&ds).map_err(|e| format!("`{name}`: {e}"))?);
    }
    let [m, n] = shape.map_or([0, 0], |s| [s[0], s[1]]);
    Ok((0..m)
        .map(|i| {
            per_field
                .iter()
                .map(|c| c[i * n..(i + 1) * n].to_vec())
                .collect()
        })
        .collect())
}

/// [`read_coefficients`] of the per-image groups of formats 1 to 4.
fn read_groups(
    images: &hdf5::Group,
    fields: &[&str],
) -> std::result::Result<Vec<Vec<Vec<f64>>>, String> {
    let mut names = images
        .member_names()
        .map_err(|e| format!("`images`: {e}"))?;
    names.sort();
    names
        .iter()
        .map(|image| {
            fields
                .iter()
                .map(|f| {
                    let name = format!("{image}/coefficients/{f}");
                    images
                        .dataset(&name)
                        .and_then(|d| h5::read_f64s(&d))
                        .map_err(|e| format!("`images/{name}`: {e}"))
                })
                .collect()
        })
        .collect()
}
