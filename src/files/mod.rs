//! HDF5 files: helpers and atomic writes ([`h5`]), shape files ([`shapefile`]),
//! path files ([`pathfile`], their stacked images in [`images`]), branch files ([`branchfile`]), network files
//! ([`networkfile`]), convergence studies ([`convergefile`]) and the `neb` job's
//! checkpoints ([`checkpointfile`]), readable with
//! h5py.

pub mod branchfile;
pub mod checkpointfile;
pub mod convergefile;
pub mod h5;
pub mod images;
pub mod networkfile;
pub mod pathfile;
pub mod shapefile;
pub mod stability;
pub mod surfaceshape;
