//! Small helpers over `hdf5-metno`: typed attributes, documented datasets, and
//! atomic file creation.

use crate::error::{Error, Result};
use hdf5::types::VarLenUnicode;
use hdf5::{File, Location};
use std::path::{Path, PathBuf};

/// Converts an HDF5 error into a file error for `path`.
pub fn err(path: &Path) -> impl Fn(hdf5::Error) -> Error + '_ {
    move |e| Error::file(path, format!("HDF5: {e}"))
}

/// Opens the HDF5 file at `path` and checks that its `format` attribute is
/// `format` (a pellicle `kind` file, e.g. "shape"): the one opener of every
/// reader; the error says what was found instead.
pub fn open(path: &Path, format: &str, kind: &str) -> Result<File> {
    let file =
        File::open(path).map_err(|e| Error::file(path, format!("cannot open as HDF5: {e}")))?;
    match read_str(&file, "format") {
        Ok(f) if f == format => Ok(file),
        Ok(f) => Err(Error::file(
            path,
            format!("not a pellicle {kind} file (format `{f}`, expected `{format}`)"),
        )),
        Err(_) if file.attr("format").is_err() => Err(Error::file(
            path,
            format!("not a pellicle {kind} file (no `format` attribute)"),
        )),
        Err(e) => Err(Error::file(
            path,
            format!("not a pellicle {kind} file ({e})"),
        )),
    }
}

/// The scene stored in the `scene` attribute of `file` (read from `path`),
/// parsed and validated; `name` is its name where the text sets none.
pub fn stored_scene(file: &File, path: &Path, name: &str) -> Result<crate::scene::Scene> {
    let text = read_str(file, "scene").map_err(err(path))?;
    crate::scene::Scene::from_toml(
        text.as_str(),
        name,
        &format!("{} (stored scene)", path.display()),
    )
}

/// Writes a scalar `f64` attribute; a non-finite value is an error, never stored.
pub fn attr_f64(loc: &Location, name: &str, x: f64) -> hdf5::Result<()> {
    if !x.is_finite() {
        return Err(hdf5::Error::from(format!(
            "refusing to store attribute `{name}` = {x}"
        )));
    }
    raw::attribute(loc, name, raw::Value::F64(x))
}

/// Writes a scalar `u64` attribute.
pub fn attr_u64(loc: &Location, name: &str, x: u64) -> hdf5::Result<()> {
    raw::attribute(loc, name, raw::Value::U64(x))
}

/// Writes a boolean as a `u8` attribute (0 or 1).
pub fn attr_bool(loc: &Location, name: &str, x: bool) -> hdf5::Result<()> {
    raw::attribute(loc, name, raw::Value::U8(x as u8))
}

/// Writes a variable-length UTF-8 string attribute.
pub fn attr_str(loc: &Location, name: &str, s: &str) -> hdf5::Result<()> {
    raw::attribute(loc, name, raw::Value::Str(s))
}

/// Reads a string attribute: variable-length (UTF-8 or ASCII, as this program
/// and h5py write them) or fixed-length (h5py's `numpy.bytes_`, trailing NULs
/// dropped); refused unless it is UTF-8 text, so that no raw bytes reach a
/// message.
pub fn read_str(loc: &Location, name: &str) -> hdf5::Result<String> {
    use hdf5::types::{FixedAscii, TypeDescriptor, VarLenAscii};
    let attr = loc.attr(name)?;
    let bytes: Vec<u8> = match attr.dtype()?.to_descriptor()? {
        TypeDescriptor::VarLenUnicode => attr.read_scalar::<VarLenUnicode>()?.as_bytes().to_vec(),
        TypeDescriptor::VarLenAscii => attr.read_scalar::<VarLenAscii>()?.as_bytes().to_vec(),
        TypeDescriptor::FixedAscii(n) | TypeDescriptor::FixedUnicode(n) if n <= 1 << 16 => {
            // read into the next size up (HDF5 pads a fixed-length string
            // converted to a longer one)
            let raw = if n <= 256 {
                attr.read_scalar::<FixedAscii<256>>()?.as_bytes().to_vec()
            } else {
                attr.read_scalar::<FixedAscii<65536>>()?.as_bytes().to_vec()
            };
            let end = raw.iter().rposition(|&b| b != 0).map_or(0, |i| i + 1);
            raw[..end].to_vec()
        }
        other => {
            return Err(hdf5::Error::from(format!(
                "attribute `{name}` is not a string (its type is {other})"
            )))
        }
    };
    String::from_utf8(bytes)
        .map_err(|_| hdf5::Error::from(format!("attribute `{name}` is not UTF-8 text")))
}

/// The most entries a dataset this program reads may have (2²⁸, 2 GiB of
/// `f64`): a hostile file can declare a dataset of any extent without storing
/// it, and reading that would exhaust the memory.
pub const MAX_ENTRIES: usize = 1 << 28;

/// Reads the dataset `ds` as `f64`s, refused if it has more than
/// [`MAX_ENTRIES`] entries.
pub fn read_f64s(ds: &hdf5::Dataset) -> hdf5::Result<Vec<f64>> {
    let n = ds.size();
    if n > MAX_ENTRIES {
        return Err(hdf5::Error::from(format!(
            "dataset `{}` has {n} entries, more than any pellicle file holds ({MAX_ENTRIES})",
            ds.name()
        )));
    }
    ds.read_raw()
}

/// Reads an `f64` attribute.
pub fn read_f64(loc: &Location, name: &str) -> hdf5::Result<f64> {
    loc.attr(name)?.read_scalar::<f64>()
}

/// Reads an unsigned integer attribute (any integer type HDF5 converts to
/// `u64` without loss; the files' versions and counts).
pub fn read_u64(loc: &Location, name: &str) -> hdf5::Result<u64> {
    loc.attr(name)?.read_scalar::<u64>()
}

/// One named axis of a dataset: its dimension's name and length. Every axis
/// gets an HDF5 dimension scale of that name (the netCDF-4 convention, which
/// `xarray.open_dataset(…, engine="h5netcdf", group=…)` and netCDF readers
/// read as named dimensions): the dataset of that name and length in the
/// dataset's own group or the nearest group above it (a coordinate, or a
/// [`dimension`], written before the datasets on it), else a new dimension
/// without coordinate values in the dataset's own group. A group of fields
/// (`coefficients`, `terms`) so holds only its fields: their dimensions live
/// in the group above.
pub type Dim<'a> = (&'a str, usize);

mod raw;

/// The H5DS functions of the bundled HDF5's high-level library (linked by
/// `hdf5-metno-sys` with its `hl` feature).
mod ds {
    use hdf5_sys::h5::{herr_t, htri_t};
    use hdf5_sys::h5i::hid_t;
    use std::os::raw::c_char;
    extern "C" {
        pub fn H5DSset_scale(dsid: hid_t, dimname: *const c_char) -> herr_t;
        pub fn H5DSis_scale(did: hid_t) -> htri_t;
        #[cfg(test)]
        pub fn H5DSis_attached(did: hid_t, dsid: hid_t, idx: std::os::raw::c_uint) -> htri_t;
        #[cfg(test)]
        pub fn H5DSget_num_scales(did: hid_t, idx: std::os::raw::c_uint) -> std::os::raw::c_int;
    }
}

/// Makes `ds` a dimension scale named `name` (its `CLASS` and `NAME`).
fn make_scale(ds: &hdf5::Dataset, name: &str) -> hdf5::Result<()> {
    let c = std::ffi::CString::new(name).map_err(|e| hdf5::Error::from(e.to_string()))?;
    // SAFETY: `ds.id()` is an open dataset and `c` a NUL-terminated string that
    // outlives the call; the crate's lock serializes calls into the library.
    hdf5::sync::sync(|| hdf5::h5check(unsafe { ds::H5DSset_scale(ds.id(), c.as_ptr()) }))
        .map_err(|e| hdf5::Error::from(format!("dimension scale `{name}`: {e}")))?;
    Ok(())
}

/// Whether `ds` is a dimension scale (without a failing lookup: HDF5's error
/// stack is costly).
fn is_scale(ds: &hdf5::Dataset) -> bool {
    // SAFETY: `ds.id()` is an open dataset; the crate's lock serializes calls
    // into the library.
    hdf5::sync::sync(|| unsafe { ds::H5DSis_scale(ds.id()) }) > 0
}

/// The `NAME` netCDF gives a dimension without coordinate values.
fn dimension_only(len: usize) -> String {
    format!("This is a netCDF dimension but not a netCDF variable.{len:10}")
}

/// The dimension scale `name` of length `len` for a dataset in `group`: the
/// dataset of that name and shape `[len]` in `group` or the nearest group
/// above it (made a scale if it is not yet one), or a new dimension without
/// coordinate values in `group`; its index in [`SCALES`].
fn scale(group: &hdf5::Group, name: &str, len: usize) -> hdf5::Result<usize> {
    let key = (group.id(), name, len);
    let known = SCALES.with_borrow(|s| {
        s.lookups
            .iter()
            .find(|(g, n, l, _)| (*g, n.as_str(), *l) == key)
            .map(|l| l.3)
    });
    if let Some(k) = known {
        return Ok(k);
    }
    let ds = find_scale(group, name, len)?;
    let path = ds.name();
    Ok(SCALES.with_borrow_mut(|s| {
        let k = match s.scales.iter().position(|sc| sc.path == path) {
            Some(k) => k,
            None => {
                s.scales.push(Scale {
                    path,
                    ds,
                    attached: Vec::new(),
                });
                s.scales.len() - 1
            }
        };
        s.lookups.push((group.id(), name.to_string(), len, k));
        k
    }))
}

/// A dimension scale of the file being written, as [`scale`] found it.
struct Scale {
    /// its path in the file
    path: String,
    ds: hdf5::Dataset,
    /// the axes attached to it so far: its `REFERENCE_LIST`, written when the
    /// file is filled
    attached: Vec<raw::Reference>,
}

/// The dimension scales of the file a thread is writing, and the lookups that
/// found them: (the id of the group looked up from, which HDF5 never gives to
/// a second object; the name; the length; the index in `scales`).
#[derive(Default)]
struct Scales {
    scales: Vec<Scale>,
    lookups: Vec<(hdf5_sys::h5i::hid_t, String, usize, usize)>,
}

thread_local! {
    /// The dimension scales of the file this thread is writing: the datasets of
    /// a group share a few, and looking one up opens groups and datasets.
    /// [`write_atomically`] writes their reference lists and empties it before
    /// the file closes (an open scale would keep the file open).
    static SCALES: std::cell::RefCell<Scales> = std::cell::RefCell::new(Scales::default());
}

/// Writes the `REFERENCE_LIST` of every scale in [`SCALES`] with attachments.
fn write_reference_lists() -> hdf5::Result<()> {
    SCALES.with_borrow(|s| {
        s.scales
            .iter()
            .filter(|s| !s.attached.is_empty())
            .try_for_each(|s| raw::reference_list(&s.ds, &s.attached))
    })
}

/// [`scale`] without the cache.
fn find_scale(group: &hdf5::Group, name: &str, len: usize) -> hdf5::Result<hdf5::Dataset> {
    let mut at = group.clone();
    loop {
        // `link_exists` first: a failing lookup fills HDF5's costly error stack
        if at.link_exists(name) {
            if let Ok(ds) = at.dataset(name) {
                if ds.shape() == [len] {
                    if !is_scale(&ds) {
                        make_scale(&ds, name)?;
                    }
                    return Ok(ds);
                }
            }
        }
        let path = at.name();
        let parent = match path.rfind('/') {
            _ if path == "/" => return new_dimension(group, name, len),
            Some(0) | None => "/",
            Some(i) => &path[..i],
        };
        at = group.file()?.group(parent)?;
    }
}

/// A new dimension `name` of length `len` without coordinate values in
/// `group` (netCDF's marker dataset: no data stored).
fn new_dimension(group: &hdf5::Group, name: &str, len: usize) -> hdf5::Result<hdf5::Dataset> {
    if group.link_exists(name) {
        return Err(hdf5::Error::from(format!(
            "dimension `{name}` of `{}`: the group already has an object of that name",
            group.name()
        )));
    }
    let ds = group.new_dataset::<f32>().shape([len]).create(name)?;
    attr_str(
        &ds,
        "description",
        "a dimension without coordinate values (netCDF's marker: no data stored)",
    )?;
    make_scale(&ds, &dimension_only(len))?;
    Ok(ds)
}

/// Writes the dimension `name` of length `len` without coordinate values in
/// `group`, for the datasets of `group` and of the groups below it (the
/// coefficients of each field in `coefficients/`).
pub fn dimension(group: &hdf5::Group, name: &str, len: usize) -> hdf5::Result<()> {
    new_dimension(group, name, len).map(|_| ())
}

/// Names the axes of `ds` (in `group`) by `dims`, each a dimension scale of
/// the group; a 1-D dataset named as its own dimension is that dimension's
/// coordinate. Its `long_name` is `long_name`.
fn label(
    group: &hdf5::Group,
    ds: &hdf5::Dataset,
    name: &str,
    dims: &[Dim],
    long_name: &str,
) -> hdf5::Result<()> {
    attr_str(ds, "long_name", long_name)?;
    if let [(d, _)] = dims {
        if *d == name {
            return make_scale(ds, name);
        }
    }
    let found = dims
        .iter()
        .map(|(d, len)| scale(group, d, *len))
        .collect::<hdf5::Result<Vec<_>>>()?;
    let ids: Vec<_> = SCALES.with_borrow(|s| found.iter().map(|&k| s.scales[k].ds.id()).collect());
    let entries = raw::dimension_list(ds, &ids)?;
    SCALES.with_borrow_mut(|s| {
        for (&k, e) in found.iter().zip(entries) {
            s.scales[k].attached.push(e);
        }
    });
    Ok(())
}

/// Writes a dataset of `f64` with the named axes `dims` (row-major `data`),
/// with attributes `units`, `description` and `long_name` (the description);
/// a non-finite entry is an error, never stored.
pub fn dataset(
    group: &hdf5::Group,
    name: &str,
    data: &[f64],
    dims: &[Dim],
    units: &str,
    description: &str,
) -> hdf5::Result<()> {
    let shape: Vec<usize> = dims.iter().map(|d| d.1).collect();
    let ds = finite(group, name, data, &shape)?;
    attr_str(&ds, "units", units)?;
    attr_str(&ds, "description", description)?;
    label(group, &ds, name, dims, description)
}

/// Writes the integer coordinate `name` = 0, 1, … `len − 1` of `group`: the
/// index of a dimension that has no other coordinate (images, points).
pub fn index(group: &hdf5::Group, name: &str, len: usize, long_name: &str) -> hdf5::Result<()> {
    let values: Vec<i64> = (0..len as i64).collect();
    let ds = raw::dataset(group, name, raw::Values::I64(&values), &[len])?;
    attr_str(&ds, "units", "1")?;
    attr_str(&ds, "description", long_name)?;
    label(group, &ds, name, &[(name, len)], long_name)
}

/// Writes the string coordinate `name` of `group` with the values `labels`
/// (the components `x`, `y`, `z` of a point).
pub fn labels(
    group: &hdf5::Group,
    name: &str,
    labels: &[&str],
    long_name: &str,
) -> hdf5::Result<()> {
    strings(group, name, labels, name, long_name)
}

/// Writes a `u8` dataset (a mask) on the dimension `dim`, with a description.
pub fn mask(
    group: &hdf5::Group,
    name: &str,
    data: &[u8],
    dim: &str,
    description: &str,
) -> hdf5::Result<()> {
    let ds = raw::dataset(group, name, raw::Values::U8(data), &[data.len()])?;
    attr_str(&ds, "description", description)?;
    label(group, &ds, name, &[(dim, data.len())], description)
}

/// Writes a 1-D dataset of strings on the dimension `dim` (its coordinate
/// where `dim` is `name`), with a description.
pub fn strings(
    group: &hdf5::Group,
    name: &str,
    data: &[&str],
    dim: &str,
    description: &str,
) -> hdf5::Result<()> {
    let values = data
        .iter()
        .map(|s| {
            s.parse::<VarLenUnicode>()
                .map_err(|e| hdf5::Error::from(format!("`{name}`: {e}")))
        })
        .collect::<hdf5::Result<Vec<_>>>()?;
    let ds = group
        .new_dataset::<VarLenUnicode>()
        .shape([data.len()])
        .create(name)?;
    ds.write_raw(&values)?;
    attr_str(&ds, "description", description)?;
    label(group, &ds, name, &[(dim, data.len())], description)
}

/// Writes a dataset of `f64` with `shape` and a description, without named
/// dimensions: the arrays of checkpoint files, which only this program reads
/// (and whose groups it lists, so they hold nothing else).
pub fn array(
    group: &hdf5::Group,
    name: &str,
    data: &[f64],
    shape: &[usize],
    description: &str,
) -> hdf5::Result<()> {
    let ds = finite(group, name, data, shape)?;
    attr_str(&ds, "description", description)
}

/// Writes the dataset `name` of `f64` with `shape` (row-major `data`); a
/// non-finite entry is an error, never stored.
fn finite(
    group: &hdf5::Group,
    name: &str,
    data: &[f64],
    shape: &[usize],
) -> hdf5::Result<hdf5::Dataset> {
    if let Some(i) = data.iter().position(|x| !x.is_finite()) {
        return Err(hdf5::Error::from(format!(
            "refusing to store dataset `{name}`: entry {i} is {}",
            data[i]
        )));
    }
    raw::dataset(group, name, raw::Values::F64(data), shape)
}

/// Starts the HDF5 library (the first call into it does, which takes a
/// large part of a millisecond: docs/benchmarks.md), so that a job can pay
/// for it on a thread that has a core to itself rather than in its writer;
/// later calls cost nothing. A library that cannot start is reported where
/// a file is written.
pub fn warm() {
    let _ = hdf5::plist::FileAccess::try_new();
}

/// The temporary file beside `path` that the process `pid` writes before it
/// replaces `path` ([`write_atomically`]): `.NAME.tmp-PID`.
pub fn temporary(path: &Path, pid: u32) -> PathBuf {
    path.with_file_name(format!(
        ".{}.tmp-{pid}",
        path.file_name().and_then(|n| n.to_str()).unwrap_or("out"),
    ))
}

/// Creates `path` atomically: `fill` writes into a temporary file beside it, which
/// replaces `path` only when `fill` succeeded, so an interrupted or failed run never
/// leaves a half-written file in place of a good one.
pub fn write_atomically(path: &Path, fill: impl FnOnce(&File) -> Result<()>) -> Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .map_err(|e| Error::file(dir, format!("cannot create the output folder: {e}")))?;
    }
    let tmp = temporary(path, std::process::id());
    // scales left by a fill that panicked on this thread belong to that file
    SCALES.take();
    // each object's metadata leaves the cache when the object closes: a path
    // file's thousands of attributes otherwise stay in memory until the file
    // closes, and fresh pages cost more than the early writes (callgrind: 133M
    // -> 127M instructions, 2859 -> 1586 page faults for the default path file)
    let opened = File::with_options()
        .with_fapl(|p| p.evict_on_close(true))
        .create(&tmp);
    let result = opened.map_err(err(&tmp)).and_then(|f| {
        let r = fill(&f).and_then(|_| write_reference_lists().map_err(err(&tmp)));
        // the scales are closed before the file (an open object would keep it
        // open past the sync below)
        SCALES.take();
        drop(f);
        // on disk before it replaces the old file (a crash then leaves one of
        // the two whole)
        r.and_then(|_| {
            std::fs::File::open(&tmp)
                .and_then(|t| t.sync_all())
                .map_err(|e| Error::file(&tmp, format!("cannot write the file to disk: {e}")))
        })
    });
    match result {
        Ok(()) => std::fs::rename(&tmp, path).map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            Error::file(
                path,
                format!("cannot move the finished file into place: {e}"),
            )
        }),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(e)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Whether HDF5's own reader of dimension scales finds `scale` attached to
    /// axis `axis` of `ds` (it checks both the dataset's `DIMENSION_LIST` and
    /// the scale's `REFERENCE_LIST`), and `ds` has one scale on that axis.
    fn attached(ds: &hdf5::Dataset, scale: &hdf5::Dataset, axis: u32) -> bool {
        hdf5::sync::sync(|| {
            // SAFETY: both are open datasets; the lock serializes the calls
            unsafe {
                ds::H5DSis_attached(ds.id(), scale.id(), axis) > 0
                    && ds::H5DSget_num_scales(ds.id(), axis) == 1
            }
        })
    }

    #[test]
    fn scales_shared_across_groups_list_every_attachment() {
        let dir = std::env::temp_dir().join(format!("pellicle-h5-scales-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("scales.h5");
        write_atomically(&path, |file| {
            (|| -> hdf5::Result<()> {
                // a dimension in the root, shared by datasets of two groups
                // (as the coefficients and fixed masks of a shape)
                dimension(file, "coefficient", 4)?;
                for g in ["a", "b"] {
                    let g = file.create_group(g)?;
                    dataset(
                        &g,
                        "r",
                        &[1.0, 2.0, 3.0, 4.0],
                        &[("coefficient", 4)],
                        "1",
                        "r",
                    )?;
                    mask(&g, "m", &[0, 1, 1, 0], "coefficient", "m")?;
                }
                // a coordinate and a 2-D dataset on it and a new dimension
                let s = file.create_group("s")?;
                dataset(&s, "v", &[0.0, 0.5, 1.0], &[("v", 3)], "length", "v")?;
                dataset(&s, "f", &[0.0; 3], &[("v", 3)], "1", "f")?;
                dataset(&s, "x", &[0.0; 6], &[("v", 3), ("u", 2)], "1", "x")?;
                Ok(())
            })()
            .map_err(err(&path))
        })
        .unwrap();
        let f = File::open(&path).unwrap();
        let coefficient = f.dataset("coefficient").unwrap();
        for name in ["a/r", "a/m", "b/r", "b/m"] {
            assert!(
                attached(&f.dataset(name).unwrap(), &coefficient, 0),
                "{name}"
            );
        }
        let (v, u) = (f.dataset("s/v").unwrap(), f.dataset("s/u").unwrap());
        assert!(attached(&f.dataset("s/f").unwrap(), &v, 0));
        let x = f.dataset("s/x").unwrap();
        assert!(attached(&x, &v, 0) && attached(&x, &u, 1));
        assert!(!attached(&x, &u, 0));
        assert_eq!(x.read_raw::<f64>().unwrap(), vec![0.0; 6]);
        assert_eq!(read_str(&x, "units").unwrap(), "1");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn values_that_do_not_fill_their_shape_and_strings_with_nul_are_refused() {
        let dir = std::env::temp_dir().join(format!("pellicle-h5-refused-{}", std::process::id()));
        let path = dir.join("refused.h5");
        let refusal = |fill: &dyn Fn(&File) -> hdf5::Result<()>| {
            let e = write_atomically(&path, |file| fill(file).map_err(err(&path)))
                .unwrap_err()
                .to_string();
            // nothing is left behind
            assert!(!path.exists(), "{e}");
            e
        };
        let e = refusal(&|f| dataset(f, "x", &[1.0, 2.0], &[("v", 3)], "1", "x"));
        assert!(e.contains("`x`") && e.contains("2 values"), "{e}");
        let e = refusal(&|f| attr_str(f, "note", "a\0b"));
        assert!(e.contains("`note`") && e.contains("NUL"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
