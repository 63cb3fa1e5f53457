//! The writers' calls into HDF5 without `hdf5-metno`'s builders, which make,
//! copy and close several property lists and a datatype for every object (more
//! than half of a path file's writing): the property lists, datatypes and the
//! scalar dataspace are made once per process and shared. The files are the
//! same: the builders' settings (no modification times on datasets, UTF-8
//! attribute names) and in-file types (little-endian `f64`, `u64`, `u8`,
//! `i64`; variable-length UTF-8 strings). The dimension scales' lists
//! (`DIMENSION_LIST`, `REFERENCE_LIST`) are those `H5DSattach_scale` writes,
//! each written once instead of rewritten at every attachment.

use hdf5_sys::h5::hsize_t;
use hdf5_sys::h5i::hid_t;
use hdf5_sys::h5p::H5P_DEFAULT;
use hdf5_sys::h5s::H5S_ALL;
use hdf5_sys::h5t::H5T_cset_t::H5T_CSET_UTF8;
use std::ffi::{c_void, CString};
use std::sync::OnceLock;

/// The value of a scalar attribute.
#[derive(Clone, Copy)]
pub enum Value<'a> {
    F64(f64),
    U64(u64),
    U8(u8),
    /// variable-length UTF-8
    Str(&'a str),
}

/// The values of a dataset, row-major.
#[derive(Clone, Copy)]
pub enum Values<'a> {
    F64(&'a [f64]),
    U8(&'a [u8]),
    I64(&'a [i64]),
}

impl Values<'_> {
    /// The number of values, their bytes, their HDF5 type and where they are.
    fn parts(&self) -> (usize, usize, hid_t, *const c_void) {
        use hdf5_sys::h5t;
        use std::mem::size_of_val;
        match *self {
            Values::F64(v) => (
                v.len(),
                size_of_val(v),
                *h5t::H5T_IEEE_F64LE,
                v.as_ptr().cast(),
            ),
            Values::U8(v) => (
                v.len(),
                size_of_val(v),
                *h5t::H5T_STD_U8LE,
                v.as_ptr().cast(),
            ),
            Values::I64(v) => (
                v.len(),
                size_of_val(v),
                *h5t::H5T_STD_I64LE,
                v.as_ptr().cast(),
            ),
        }
    }
}

/// The objects every write shares (never closed: they live as long as the
/// process and hold no file).
struct Kit {
    /// dataset creation: no modification times (files stay the same from
    /// run to run)
    dcpl: hid_t,
    /// the same with the compact layout (the data in the object header)
    compact: hid_t,
    /// attribute creation: UTF-8 names
    acpl: hid_t,
    scalar: hid_t,
    utf8: hid_t,
    /// `DIMENSION_LIST`: variable-length sequences of object references
    dimension_list: hid_t,
    /// `REFERENCE_LIST`: `{dataset: object reference, dimension: uint}`
    reference_list: hid_t,
}

static KIT: OnceLock<Result<Kit, String>> = OnceLock::new();

fn kit() -> hdf5::Result<&'static Kit> {
    KIT.get_or_init(|| {
        hdf5::sync::sync(|| {
            // SAFETY: plain HDF5 constructors on library constants; the
            // crate's lock serializes calls into the library
            unsafe {
                use hdf5_sys::{h5p, h5s, h5t};
                let dcpl = hdf5::h5check(h5p::H5Pcreate(*h5p::H5P_CLS_DATASET_CREATE))?;
                hdf5::h5check(h5p::H5Pset_obj_track_times(dcpl, 0))?;
                let compact = hdf5::h5check(h5p::H5Pcopy(dcpl))?;
                hdf5::h5check(h5p::H5Pset_layout(
                    compact,
                    hdf5_sys::h5d::H5D_layout_t::H5D_COMPACT,
                ))?;
                let acpl = hdf5::h5check(h5p::H5Pcreate(*h5p::H5P_CLS_ATTRIBUTE_CREATE))?;
                hdf5::h5check(h5p::H5Pset_char_encoding(acpl, H5T_CSET_UTF8))?;
                let scalar = hdf5::h5check(h5s::H5Screate(h5s::H5S_class_t::H5S_SCALAR))?;
                let utf8 = hdf5::h5check(h5t::H5Tcopy(*h5t::H5T_C_S1))?;
                hdf5::h5check(h5t::H5Tset_cset(utf8, H5T_CSET_UTF8))?;
                hdf5::h5check(h5t::H5Tset_strpad(utf8, h5t::H5T_str_t::H5T_STR_NULLTERM))?;
                hdf5::h5check(h5t::H5Tset_size(utf8, h5t::H5T_VARIABLE))?;
                let dimension_list = hdf5::h5check(h5t::H5Tvlen_create(*h5t::H5T_STD_REF_OBJ))?;
                let reference_list = hdf5::h5check(h5t::H5Tcreate(
                    h5t::H5T_class_t::H5T_COMPOUND,
                    std::mem::size_of::<Reference>(),
                ))?;
                hdf5::h5check(h5t::H5Tinsert(
                    reference_list,
                    c"dataset".as_ptr(),
                    std::mem::offset_of!(Reference, dataset),
                    *h5t::H5T_STD_REF_OBJ,
                ))?;
                hdf5::h5check(h5t::H5Tinsert(
                    reference_list,
                    c"dimension".as_ptr(),
                    std::mem::offset_of!(Reference, dimension),
                    *h5t::H5T_NATIVE_UINT,
                ))?;
                Ok(Kit {
                    dcpl,
                    compact,
                    acpl,
                    scalar,
                    utf8,
                    dimension_list,
                    reference_list,
                })
            }
        })
        .map_err(|e: hdf5::Error| e.to_string())
    })
    .as_ref()
    .map_err(|e| hdf5::Error::from(format!("setting up HDF5 writing: {e}")))
}

/// One entry of a scale's `REFERENCE_LIST` (HDF5's `ds_list_t`): a
/// dataset and its axis the scale is attached to.
#[repr(C)]
pub struct Reference {
    dataset: hdf5_sys::h5r::hobj_ref_t,
    dimension: std::os::raw::c_uint,
}

/// An object reference to `obj` (the caller holds the library's lock).
unsafe fn reference(obj: hid_t) -> hdf5::Result<hdf5_sys::h5r::hobj_ref_t> {
    let mut r: hdf5_sys::h5r::hobj_ref_t = 0;
    hdf5::h5check(hdf5_sys::h5r::H5Rcreate(
        std::ptr::from_mut(&mut r).cast(),
        obj,
        c".".as_ptr(),
        hdf5_sys::h5r::H5R_type_t::H5R_OBJECT1,
        -1,
    ))?;
    Ok(r)
}

/// Writes the attribute `name` of `obj` with `n` elements of type `ty` from
/// `data`, replacing one of that name (the caller holds the lock).
unsafe fn list(
    obj: hid_t,
    name: &std::ffi::CStr,
    ty: hid_t,
    n: usize,
    data: *const c_void,
) -> hdf5::Result<()> {
    use hdf5_sys::{h5a, h5s};
    if hdf5::h5check(h5a::H5Aexists(obj, name.as_ptr()))? > 0 {
        hdf5::h5check(h5a::H5Adelete(obj, name.as_ptr()))?;
    }
    let dims = [n as hsize_t];
    let space = hdf5::h5check(h5s::H5Screate_simple(1, dims.as_ptr(), std::ptr::null()))?;
    let a = h5a::H5Acreate2(obj, name.as_ptr(), ty, space, H5P_DEFAULT, H5P_DEFAULT);
    h5s::H5Sclose(space);
    let a = hdf5::h5check(a)?;
    let written = hdf5::h5check(h5a::H5Awrite(a, ty, data));
    h5a::H5Aclose(a);
    written.map(|_| ())
}

/// Attaches the dimension scale `scales[k]` (an open dataset's id) to axis
/// `k` of `ds`: writes the `DIMENSION_LIST` attribute of `ds` as
/// `H5DSattach_scale` does (object references) and returns the entries of
/// the scales' `REFERENCE_LIST`s, which [`reference_list`] writes once per
/// scale (`H5DSattach_scale` rewrites a scale's whole list at every
/// attachment).
pub fn dimension_list(ds: &hdf5::Dataset, scales: &[hid_t]) -> hdf5::Result<Vec<Reference>> {
    let kit = kit()?;
    hdf5::sync::sync(|| {
        // SAFETY: `ds` and the scales are open datasets; `refs` outlives
        // the write that reads it through `vl`
        unsafe {
            let refs = scales
                .iter()
                .map(|&s| reference(s))
                .collect::<hdf5::Result<Vec<_>>>()?;
            let vl: Vec<hdf5_sys::h5t::hvl_t> = refs
                .iter()
                .map(|r| hdf5_sys::h5t::hvl_t {
                    len: 1,
                    p: std::ptr::from_ref(r).cast_mut().cast(),
                })
                .collect();
            list(
                ds.id(),
                c"DIMENSION_LIST",
                kit.dimension_list,
                vl.len(),
                vl.as_ptr().cast(),
            )?;
            let me = reference(ds.id())?;
            Ok((0..scales.len())
                .map(|axis| Reference {
                    dataset: me,
                    dimension: axis as std::os::raw::c_uint,
                })
                .collect())
        }
    })
    .map_err(|e: hdf5::Error| {
        hdf5::Error::from(format!(
            "attaching dimension scales to `{}`: {e}",
            ds.name()
        ))
    })
}

/// Writes the `REFERENCE_LIST` attribute of the dimension scale `scale`:
/// the datasets' axes attached to it.
pub fn reference_list(scale: &hdf5::Dataset, entries: &[Reference]) -> hdf5::Result<()> {
    let kit = kit()?;
    hdf5::sync::sync(|| {
        // SAFETY: `scale` is open and `entries` has the compound type's
        // layout (`repr(C)`, the offsets the type was built with)
        unsafe {
            list(
                scale.id(),
                c"REFERENCE_LIST",
                kit.reference_list,
                entries.len(),
                entries.as_ptr().cast(),
            )
        }
    })
    .map_err(|e| hdf5::Error::from(format!("dimension scale `{}`: {e}", scale.name())))
}

/// `s` as a C string (an interior NUL is an error).
fn cstring(s: &str) -> hdf5::Result<CString> {
    CString::new(s).map_err(|_| hdf5::Error::from(format!("{s:?} holds a NUL character")))
}

/// Writes the scalar attribute `name` of `loc` with `value`.
pub fn attribute(loc: &hdf5::Location, name: &str, value: Value) -> hdf5::Result<()> {
    use hdf5_sys::h5t;
    let c = cstring(name)?;
    let kit = kit()?;
    // the value's bytes (a string: a pointer to its NUL-terminated copy)
    let text = match value {
        Value::Str(s) => {
            Some(cstring(s).map_err(|e| hdf5::Error::from(format!("attribute `{name}`: {e}")))?)
        }
        _ => None,
    };
    let pointer = text.as_ref().map_or(std::ptr::null(), |t| t.as_ptr());
    let (ty, data): (hid_t, *const c_void) = match &value {
        Value::F64(x) => (*h5t::H5T_IEEE_F64LE, std::ptr::from_ref(x).cast()),
        Value::U64(x) => (*h5t::H5T_STD_U64LE, std::ptr::from_ref(x).cast()),
        Value::U8(x) => (*h5t::H5T_STD_U8LE, std::ptr::from_ref(x).cast()),
        Value::Str(_) => (kit.utf8, std::ptr::from_ref(&pointer).cast()),
    };
    hdf5::sync::sync(|| {
        // SAFETY: `loc` is open, `c`, `text` and `pointer` outlive the calls,
        // `data` points to one element of `ty`; the attribute is closed on
        // every path
        unsafe {
            use hdf5_sys::h5a;
            let a = hdf5::h5check(h5a::H5Acreate2(
                loc.id(),
                c.as_ptr(),
                ty,
                kit.scalar,
                kit.acpl,
                H5P_DEFAULT,
            ))?;
            let written = hdf5::h5check(h5a::H5Awrite(a, ty, data));
            h5a::H5Aclose(a);
            written.map(|_| ())
        }
    })
    .map_err(|e| hdf5::Error::from(format!("attribute `{name}`: {e}")))
}

/// The largest dataset (bytes) stored with the compact layout, its data in its
/// object header (which holds at most 64 KiB): one write with the header
/// instead of a header and a block of its own (a path file's ~500 small
/// datasets: 1973 -> 1328 writes). Larger ones are contiguous.
const COMPACT_BYTES: usize = 16 << 10;

/// Creates the dataset `name` with `shape` in `group` and writes `values`
/// (row-major; as many as `shape` holds); compact up to [`COMPACT_BYTES`], else
/// contiguous.
pub fn dataset(
    group: &hdf5::Group,
    name: &str,
    values: Values,
    shape: &[usize],
) -> hdf5::Result<hdf5::Dataset> {
    let c = cstring(name)?;
    let kit = kit()?;
    let (len, bytes, ty, data) = values.parts();
    if len != shape.iter().product::<usize>() {
        return Err(hdf5::Error::from(format!(
            "dataset `{name}`: {len} values for the shape {shape:?}"
        )));
    }
    let layout = if bytes > 0 && bytes <= COMPACT_BYTES {
        kit.compact
    } else {
        kit.dcpl
    };
    let mut dims = [0 as hsize_t; 4];
    if shape.len() > dims.len() {
        return Err(hdf5::Error::from(format!(
            "dataset `{name}`: {} axes, more than {}",
            shape.len(),
            dims.len()
        )));
    }
    for (d, &n) in dims.iter_mut().zip(shape) {
        *d = n as hsize_t;
    }
    hdf5::sync::sync(|| {
        // SAFETY: `group` is open, `c` and `dims` outlive the calls, `data`
        // holds the dataspace's elements of `ty` (checked above; `values`
        // outlives the call); the dataspace is closed on
        // every path and the dataset is owned by the returned handle
        unsafe {
            use hdf5_sys::{h5d, h5s};
            let space = hdf5::h5check(h5s::H5Screate_simple(
                shape.len() as std::os::raw::c_int,
                dims.as_ptr(),
                std::ptr::null(),
            ))?;
            let id = h5d::H5Dcreate2(
                group.id(),
                c.as_ptr(),
                ty,
                space,
                H5P_DEFAULT,
                layout,
                H5P_DEFAULT,
            );
            h5s::H5Sclose(space);
            let ds: hdf5::Dataset = hdf5::from_id(hdf5::h5check(id)?)?;
            hdf5::h5check(h5d::H5Dwrite(
                ds.id(),
                ty,
                H5S_ALL,
                H5S_ALL,
                H5P_DEFAULT,
                data,
            ))?;
            Ok(ds)
        }
    })
}
