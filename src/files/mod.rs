//! HDF5 files: helpers and atomic writes ([`h5`]), shape files ([`shapefile`]),
//! path files ([`pathfile`]), branch files ([`branchfile`]) and convergence
//! studies ([`convergefile`]), readable with h5py.

pub mod branchfile;
pub mod convergefile;
pub mod h5;
pub mod pathfile;
pub mod shapefile;
