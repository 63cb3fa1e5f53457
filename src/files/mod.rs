//! HDF5 files: helpers and atomic writes ([`h5`]), shape files ([`shapefile`]),
//! path files ([`pathfile`], their stacked images in [`images`]), branch files
//! ([`branchfile`]), network files ([`networkfile`]), the stability group
//! ([`stability`]), shapes, paths and branches without axial symmetry
//! ([`surfaceshape`], [`surfacepath`], [`surfacebranch`], [`surfacenetwork`]), convergence studies ([`convergefile`]), sweep summaries
//! ([`sweepfile`]) and the `neb` and `continue` jobs' checkpoints
//! ([`checkpointfile`]), readable with h5py.

pub mod branchfile;
pub mod checkpointfile;
pub mod convergefile;
pub mod h5;
pub mod images;
pub mod networkfile;
pub mod pathfile;
pub mod shapefile;
pub mod stability;
pub mod surfacebranch;
pub mod surfacenetwork;
pub mod surfacepath;
pub mod surfaceshape;
pub mod sweepfile;
