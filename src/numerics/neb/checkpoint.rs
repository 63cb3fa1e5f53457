//! What a band run needs to continue exactly where it stopped: its state at the
//! top of an iteration ([`BandState`]: the images, the iteration, the history,
//! the climbing switch and the optimizer's memory), and how an observer starts,
//! follows and stops a run through it ([`Begin`], [`Flow`]). Every input of an
//! iteration is in the state or recomputed from it (energies, gradients and
//! Hessians of the images, exactly as before), so a run continued from a state
//! takes the same steps as the run it was taken from, to the bit, with the
//! same number of threads.

use super::band::{Band, HistoryRow, NebError, Result};

/// Named flat arrays of numbers: an optimizer's memory (velocities, time step,
/// L-BFGS pairs, trust radii), in the form a checkpoint file stores. Counts and
/// indices are stored as exact floating-point integers.
pub type Memory = Vec<(String, Vec<f64>)>;

/// A band run's state at the top of an iteration.
#[derive(Clone, Debug, PartialEq)]
pub struct BandState {
    /// All images, endpoints included.
    pub images: Vec<Vec<f64>>,
    /// The iteration about to start.
    pub iteration: usize,
    /// The rows of the iterations before it.
    pub history: Vec<HistoryRow>,
    /// Whether the climbing image is on.
    pub climbing_on: bool,
    /// The optimizer's memory (its names depend on the optimizer).
    pub memory: Memory,
}

/// How a band run begins.
pub type Begin = crate::numerics::resume::Begin<BandState, Band>;

pub use crate::numerics::resume::Flow;

/// The array `name` of `memory`, refused unless it has `len` entries (any
/// length where `len` is `None`).
pub fn entry<'a>(memory: &'a Memory, name: &str, len: Option<usize>) -> Result<&'a [f64]> {
    let (_, v) = memory.iter().find(|(n, _)| n == name).ok_or_else(|| {
        NebError::Saved(format!(
            "the band's saved state has no `{name}`: it was saved by another optimizer"
        ))
    })?;
    match len {
        Some(l) if v.len() != l => Err(NebError::Saved(format!(
            "the band's saved `{name}` has {} entries, not {l}",
            v.len()
        ))),
        _ => Ok(v),
    }
}

/// The count (a non-negative integer) stored as the one entry of `name`.
pub fn count(memory: &Memory, name: &str) -> Result<usize> {
    as_count(entry(memory, name, Some(1))?[0], name)
}

/// The saved number `x` (named `name`) as a count.
pub fn as_count(x: f64, name: &str) -> Result<usize> {
    if x >= 0.0 && x.fract() == 0.0 && x < 2f64.powi(53) {
        Ok(x as usize)
    } else {
        Err(NebError::Saved(format!(
            "the band's saved `{name}` is {x}, not a count"
        )))
    }
}

/// An optional value stored as zero or one entries.
pub fn optional(memory: &Memory, name: &str) -> Result<Option<f64>> {
    let v = entry(memory, name, None)?;
    match v {
        [] => Ok(None),
        [x] => Ok(Some(*x)),
        _ => Err(NebError::Saved(format!(
            "the band's saved `{name}` has {} entries, not 0 or 1",
            v.len()
        ))),
    }
}

/// `rows` vectors of `len` entries, stored back to back in `name`.
pub fn rows(memory: &Memory, name: &str, len: usize) -> Result<Vec<Vec<f64>>> {
    let v = entry(memory, name, None)?;
    if len == 0 || v.len() % len != 0 {
        return Err(NebError::Saved(format!(
            "the band's saved `{name}` has {} entries, not a multiple of {len}",
            v.len()
        )));
    }
    Ok(v.chunks(len).map(<[f64]>::to_vec).collect())
}

/// Refuses saved `images` (of a state or a finished band) that do not fit the
/// run's `start`: as many, of the same dimension, with the same (fixed)
/// endpoints.
pub fn check_against(images: &[Vec<f64>], start: &[Vec<f64>]) -> Result<()> {
    let m = start.len();
    let fits = images.len() == m
        && images.iter().all(|x| x.len() == start[0].len())
        && images[0] == start[0]
        && images[m - 1] == start[m - 1];
    if fits {
        Ok(())
    } else {
        Err(NebError::Saved(
            "the band's saved state does not fit this band (other images or endpoints): it belongs to another run".into(),
        ))
    }
}

/// How a run with the `start` band begins as `begin` says: `Ok(Err(band))` for
/// a band finished before, `Ok(Ok(state))` otherwise (`None`: from the start);
/// refused where the saved band or state does not fit `start`.
pub fn resolve(
    begin: Begin,
    start: &[Vec<f64>],
) -> Result<std::result::Result<Option<BandState>, Band>> {
    match begin {
        Begin::Fresh => Ok(Ok(None)),
        Begin::Resume(state) => {
            check_against(&state.images, start)?;
            Ok(Ok(Some(state)))
        }
        Begin::Done(band) => {
            check_against(&band.images, start)?;
            Ok(Err(band))
        }
    }
}
