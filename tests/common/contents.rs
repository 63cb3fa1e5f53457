//! Everything an HDF5 file holds, as text to compare: every group, every
//! dataset and every attribute (on the root, groups and datasets) with its
//! type, shape and values — floats by their bits, the dimension scales'
//! bookkeeping by the names of the objects it refers to. A type this does not
//! know fails the reading instead of being skipped.

use hdf5::types::{FixedAscii, FixedUnicode, FloatSize, TypeDescriptor, VarLenArray};
use hdf5::types::{VarLenAscii, VarLenUnicode};
use hdf5::{Container, ObjectReference, ObjectReference1, ReferencedObject};
use std::collections::BTreeMap;
use std::path::Path;

/// An entry of a dimension scale's `REFERENCE_LIST`.
#[derive(hdf5::H5Type, Clone, Copy)]
#[repr(C)]
struct Attached {
    dataset: ObjectReference1,
    dimension: u32,
}

/// The name of the object `r` refers to in `file`.
fn name_of(file: &hdf5::File, r: &ObjectReference1) -> String {
    match r.dereference(file).expect("a reference that resolves") {
        ReferencedObject::Group(g) => g.name(),
        ReferencedObject::Dataset(d) => d.name(),
        ReferencedObject::Datatype(_) => "a datatype".into(),
    }
}

/// The values of `c` (a dataset or attribute at `at`) as text.
fn values(file: &hdf5::File, c: &Container, at: &str) -> String {
    let shape = c.shape();
    let Ok(desc) = c.dtype().unwrap().to_descriptor() else {
        // the dimension scales' bookkeeping, whose references the crate's
        // type descriptors do not cover
        return if at.ends_with("@DIMENSION_LIST") {
            let lists = c.read_raw::<VarLenArray<ObjectReference1>>().unwrap();
            let names: Vec<Vec<String>> = lists
                .iter()
                .map(|l| l.iter().map(|r| name_of(file, r)).collect())
                .collect();
            format!("DIMENSION_LIST {shape:?} {names:?}")
        } else if at.ends_with("@REFERENCE_LIST") {
            let list = c.read_raw::<Attached>().unwrap();
            let names: Vec<(String, u32)> = list
                .iter()
                .map(|a| (name_of(file, &a.dataset), a.dimension))
                .collect();
            format!("REFERENCE_LIST {shape:?} {names:?}")
        } else {
            panic!("{at}: a type these tests cannot read")
        };
    };
    let text = match &desc {
        TypeDescriptor::Float(FloatSize::U8) => {
            let v: Vec<u64> = c
                .read_raw::<f64>()
                .unwrap()
                .iter()
                .map(|x| x.to_bits())
                .collect();
            format!("{v:?}")
        }
        TypeDescriptor::Float(FloatSize::U4) => {
            let v: Vec<u32> = c
                .read_raw::<f32>()
                .unwrap()
                .iter()
                .map(|x| x.to_bits())
                .collect();
            format!("{v:?}")
        }
        TypeDescriptor::Integer(_) => format!("{:?}", c.read_raw::<i64>().unwrap()),
        TypeDescriptor::Unsigned(_) => format!("{:?}", c.read_raw::<u64>().unwrap()),
        TypeDescriptor::Boolean => format!("{:?}", c.read_raw::<bool>().unwrap()),
        TypeDescriptor::VarLenUnicode => format!("{:?}", c.read_raw::<VarLenUnicode>().unwrap()),
        TypeDescriptor::VarLenAscii => format!("{:?}", c.read_raw::<VarLenAscii>().unwrap()),
        TypeDescriptor::FixedAscii(n) if *n <= 1024 => {
            format!("{:?}", c.read_raw::<FixedAscii<1024>>().unwrap())
        }
        TypeDescriptor::FixedUnicode(n) if *n <= 1024 => {
            format!("{:?}", c.read_raw::<FixedUnicode<1024>>().unwrap())
        }
        TypeDescriptor::Reference(hdf5::types::Reference::Object) => {
            let refs = c.read_raw::<ObjectReference1>().unwrap();
            format!(
                "{:?}",
                refs.iter().map(|r| name_of(file, r)).collect::<Vec<_>>()
            )
        }
        other => panic!("{at}: a type these tests cannot read: {other}"),
    };
    format!("{desc} {shape:?} {text}")
}

/// Every object and attribute of the file at `path` by its full name
/// (`/group/dataset`, `/group/dataset@attribute`), with its values.
pub fn contents(path: &Path) -> BTreeMap<String, String> {
    fn attributes(
        file: &hdf5::File,
        loc: &hdf5::Location,
        at: &str,
        out: &mut BTreeMap<String, String>,
    ) {
        for name in loc.attr_names().unwrap() {
            let a = loc.attr(&name).unwrap();
            let key = format!("{at}@{name}");
            out.insert(key.clone(), values(file, &a, &key));
        }
    }
    fn walk(file: &hdf5::File, g: &hdf5::Group, at: &str, out: &mut BTreeMap<String, String>) {
        attributes(file, g, if at.is_empty() { "/" } else { at }, out);
        for name in g.member_names().unwrap() {
            let full = format!("{at}/{name}");
            if let Ok(d) = g.dataset(&name) {
                out.insert(full.clone(), values(file, &d, &full));
                attributes(file, &d, &full, out);
            } else if let Ok(sub) = g.group(&name) {
                out.insert(full.clone(), "group".into());
                walk(file, &sub, &full, out);
            } else {
                panic!("{full}: neither a group nor a dataset");
            }
        }
    }
    let f = hdf5::File::open(path).unwrap();
    let mut out = BTreeMap::new();
    walk(&f, &f, "", &mut out);
    out
}

/// The differences between two files' [`contents`], but for the entries that
/// `skip` names: `(name, left, right)`, a missing entry as `None`.
pub fn differences(
    a: &BTreeMap<String, String>,
    b: &BTreeMap<String, String>,
    skip: impl Fn(&str) -> bool,
) -> Vec<(String, Option<String>, Option<String>)> {
    let mut out = vec![];
    for k in a.keys().chain(b.keys().filter(|k| !a.contains_key(*k))) {
        if skip(k) {
            continue;
        }
        let (x, y) = (a.get(k), b.get(k));
        if x != y {
            out.push((k.clone(), x.cloned(), y.cloned()));
        }
    }
    out
}

/// Whether the entry `name` of a file's [`contents`] is a wall time (the
/// history's `seconds`), the one thing two runs of one job may write
/// differently.
pub fn wall_time(name: &str) -> bool {
    name.ends_with("/seconds") || name.contains("/seconds@")
}

/// Asserts that the file `out` holds what `expected` (a [`contents`]) holds,
/// every object and attribute to the bit but the wall times (`what` names the
/// run in a failure).
pub fn same_contents(expected: &BTreeMap<String, String>, out: &Path, what: &str) {
    let diff = differences(expected, &contents(out), wall_time);
    assert!(
        diff.is_empty(),
        "{what}: {} entries differ: {:#?}",
        diff.len(),
        &diff[..diff.len().min(3)]
    );
}
