//! The group `stability` of shape and path files: the check of each
//! axisymmetric state against non-axisymmetric modes ([`crate::jobs::stability`])
//! as arrays on `(state, mode)`, and the eigenvectors of the unstable modes on
//! `vector`. The layout is documented in `docs/files.md` ("Stability").

use crate::files::h5::{self, attr_u64, dataset, mask, strings};
use crate::jobs::stability::Stability;

/// Writes the group `stability` of `parent`: for each `(name, check)` of
/// `states` (all of one `max_mode`), per mode the number of unstable
/// directions and the lowest eigenvalues, the verdict, and the unstable
/// eigenvectors.
pub fn write(parent: &hdf5::Group, states: &[(&str, &Stability, bool)]) -> hdf5::Result<()> {
    let Some((_, first, _)) = states.first() else {
        return Ok(());
    };
    let g = parent.create_group("stability")?;
    let (ns, nm) = (states.len(), first.modes.len());
    attr_u64(&g, "max_mode", first.max_mode as u64)?;
    let names: Vec<&str> = states.iter().map(|s| s.0).collect();
    strings(
        &g,
        "state",
        &names,
        "state",
        "the state checked (the shape; a band's start, end and saddle)",
    )?;
    let modes: Vec<f64> = first.modes.iter().map(|c| c.m as f64).collect();
    dataset(
        &g,
        "mode",
        &modes,
        &[("mode", nm)],
        "1",
        "the Fourier mode m of the perturbation a(v) cos(mu/R0) + b(v) sin(mu/R0)",
    )?;
    let negative: Vec<f64> = states
        .iter()
        .flat_map(|(_, s, _)| s.modes.iter().map(|c| c.negative as f64))
        .collect();
    dataset(&g, "negative", &negative, &[("state", ns), ("mode", nm)], "1", "unstable directions of each mode (negative eigenvalues of its block, a pair counted twice): 0 where the mode is stable")?;
    let k = states
        .iter()
        .flat_map(|(_, s, _)| s.modes.iter().map(|c| c.lowest.len()))
        .min()
        .unwrap_or(0);
    let lowest: Vec<f64> = states
        .iter()
        .flat_map(|(_, s, _)| s.modes.iter().flat_map(|c| c.lowest[..k].iter().copied()))
        .collect();
    dataset(&g, "lowest_eigenvalues", &lowest, &[("state", ns), ("mode", nm), ("eigenvalue", k)], "energy/length^3", "the lowest eigenvalues of each mode's block, H v = lambda M v in the L2 metric of the surface averaged over u, ascending, with multiplicity")?;
    let verdicts: Vec<String> = states
        .iter()
        .map(|(_, s, saddle)| {
            let v = s.verdict();
            if *saddle {
                v.as_saddle()
            } else {
                v.as_minimum()
            }
        })
        .collect();
    let verdicts: Vec<&str> = verdicts.iter().map(String::as_str).collect();
    strings(
        &g,
        "verdict",
        &verdicts,
        "state",
        "the verdict on the state's non-axisymmetric modes",
    )?;
    let stable: Vec<u8> = states
        .iter()
        .map(|(_, s, _)| u8::from(s.verdict().is_stable()))
        .collect();
    mask(
        &g,
        "stable",
        &stable,
        "state",
        "1 where no mode checked has an unstable direction",
    )?;
    write_vectors(&g, states)
}

/// The group `vectors`: every unstable eigenvector of every state, with its
/// state, mode and eigenvalue, as full coefficient arrays of `a` and `b`.
fn write_vectors(g: &hdf5::Group, states: &[(&str, &Stability, bool)]) -> hdf5::Result<()> {
    let all: Vec<(usize, usize, &crate::model::modes::ModeVector)> = states
        .iter()
        .enumerate()
        .flat_map(|(i, (_, s, _))| {
            s.modes
                .iter()
                .flat_map(move |c| c.unstable.iter().map(move |v| (i, c.m, v)))
        })
        .collect();
    if all.is_empty() {
        return Ok(());
    }
    let v = g.create_group("vectors")?;
    let nv = all.len();
    let on = [("vector", nv)];
    let col = |f: &dyn Fn(&(usize, usize, &crate::model::modes::ModeVector)) -> f64| {
        all.iter().map(f).collect::<Vec<f64>>()
    };
    dataset(
        &v,
        "state_index",
        &col(&|x| x.0 as f64),
        &on,
        "1",
        "the state of each vector (index on stability/state)",
    )?;
    dataset(
        &v,
        "m",
        &col(&|x| x.1 as f64),
        &on,
        "1",
        "the mode of each vector",
    )?;
    dataset(
        &v,
        "lambda",
        &col(&|x| x.2.lambda),
        &on,
        "energy/length^3",
        "the eigenvalue of each vector (negative)",
    )?;
    let n = all[0].2.shape.a[0].len();
    h5::dimension(&v, "coefficient", n)?;
    for (f, field) in ["r", "psi", "z"].iter().enumerate() {
        for (part, pick) in [("a", 0usize), ("b", 1)] {
            let data: Vec<f64> = all
                .iter()
                .flat_map(|x| {
                    let s = &x.2.shape;
                    if pick == 0 { &s.a[f] } else { &s.b[f] }.iter().copied()
                })
                .collect();
            dataset(
                &v,
                &format!("{part}_{field}"),
                &data,
                &[("vector", nv), ("coefficient", n)],
                "field units",
                &format!("the eigenvector's {part}_{field} coefficients: delta {field} = a(v) cos(mu/R0) + b(v) sin(mu/R0), full arrays (zero at fixed ones), unit in the metric"),
            )?;
        }
    }
    Ok(())
}
