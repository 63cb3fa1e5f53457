//! One validator per table of a scene file: each turns its table into the
//! scene's typed values or refuses a key with the reason.

use super::check::Checker;
use super::file::{
    CheckpointFile, DiscretizationFile, GeometryFile, ModuliFile, NebFile, OutputFile, SolverFile,
    SpontaneousFile, StabilityFile,
};
use super::{
    Accuracy, Actuation, Around, BandPreconditioner, CheckpointEvery, Discretization, MetricKind,
    ModelKind, NebScene, OutputSettings, PreconditionerKind, StabilitySettings, StrainProfile,
    Stretching, DEFAULT_MODES,
};
use crate::error::Result;
use crate::numerics::minimize::{Method, SolverSettings};
use crate::numerics::neb::optimizer::OptimizerKind;
use crate::numerics::neb::NebSettings;
use crate::physics::energy::Moduli;

/// `[geometry]`: the reference radius and length `(R0, L0)`, both > 0.
pub(super) fn geometry(c: &Checker, g: &GeometryFile) -> Result<(f64, f64)> {
    Ok((
        c.positive("geometry.R0", g.r0)?,
        c.positive("geometry.L0", g.l0)?,
    ))
}

/// `[moduli]`: every modulus ≥ 0, `ρ > 0`, the stretching moduli given for the
/// full model and refused for the reduced one, not all six zero.
pub(super) fn moduli(c: &Checker, model: ModelKind, m: &ModuliFile) -> Result<Moduli> {
    let stretch = |key: &str, k: Option<f64>| -> Result<f64> {
        match (model, k) {
            (ModelKind::Full, Some(k)) => c.non_negative(key, k),
            (ModelKind::Full, None) => c.fail(key, "missing: the full model needs both stretching moduli"),
            (ModelKind::Reduced, None) => Ok(0.0),
            (ModelKind::Reduced, Some(_)) => c.fail(key, "not used by the reduced model, whose rods and connectors are inextensible: remove it"),
        }
    };
    let moduli = Moduli {
        rho: c.positive("moduli.rho", m.rho)?,
        k_rod: stretch("moduli.K_rod", m.k_rod)?,
        k_con: stretch("moduli.K_con", m.k_con)?,
        b1: c.non_negative("moduli.B1", m.b1)?,
        b2: c.non_negative("moduli.B2", m.b2)?,
        t: c.non_negative("moduli.T", m.t)?,
        b_con: c.non_negative("moduli.B_con", m.b_con)?,
    };
    if moduli.of_terms().iter().all(|k| *k == 0.0) {
        return c.fail(
            "moduli",
            "all six moduli are zero: there is no energy to minimize",
        );
    }
    Ok(moduli)
}

/// `[spontaneous]`: `[κ1*, κ2*, τ*, κ_con*]`, defaulting to the reference
/// cylinder's own strains (0, 0, 0, −1/R0).
pub(super) fn spontaneous(
    c: &Checker,
    sp: Option<&SpontaneousFile>,
    r0: f64,
    l0: f64,
) -> Result<[StrainProfile; 4]> {
    Ok([
        c.profile(
            "spontaneous.kappa1",
            sp.and_then(|s| s.kappa1.as_ref()),
            0.0,
            l0,
        )?,
        c.profile(
            "spontaneous.kappa2",
            sp.and_then(|s| s.kappa2.as_ref()),
            0.0,
            l0,
        )?,
        c.profile("spontaneous.tau", sp.and_then(|s| s.tau.as_ref()), 0.0, l0)?,
        c.profile(
            "spontaneous.kappa_con",
            sp.and_then(|s| s.kappa_con.as_ref()),
            -1.0 / r0,
            l0,
        )?,
    ])
}

/// `[[spontaneous.around]]`: each term's strain (one of
/// [`super::STRAIN_NAMES`]), mode `m ≥ 1` and coefficients (constants or `v`
/// tables, 0 where absent; at least one given).
pub(super) fn actuation(
    c: &Checker,
    sp: Option<&SpontaneousFile>,
    l0: f64,
) -> Result<Vec<Actuation>> {
    let Some(terms) = sp.and_then(|s| s.around.as_ref()) else {
        return Ok(vec![]);
    };
    let mut out = vec![];
    for (i, t) in terms.iter().enumerate() {
        let key = |k: &str| format!("spontaneous.around[{i}].{k}");
        let Some(strain) = super::STRAIN_NAMES.iter().position(|n| *n == t.strain) else {
            return c.fail(
                &key("strain"),
                format!(
                    "`{}` is not a spontaneous strain: one of {}",
                    t.strain,
                    super::STRAIN_NAMES.join(", ")
                ),
            );
        };
        if t.m < 1 {
            return c.fail(&key("m"), format!("the mode around the cell must be ≥ 1 (got {}): the part that does not depend on u is the strain's own key, spontaneous.{}", t.m, t.strain));
        }
        if t.cos.is_none() && t.sin.is_none() {
            return c.fail(
                &key("cos"),
                "missing: give `cos` or `sin` (a number or a table { v = [...], value = [...] })",
            );
        }
        out.push(Actuation {
            strain,
            m: usize::try_from(t.m).map_err(|_| crate::error::Error::Scene {
                file: c.file.to_string(),
                key: key("m"),
                reason: format!("{} is beyond this machine's integers", t.m),
            })?,
            cos: c.profile(&key("cos"), t.cos.as_ref(), 0.0, l0)?,
            sin: c.profile(&key("sin"), t.sin.as_ref(), 0.0, l0)?,
        });
    }
    Ok(out)
}

/// `discretization.tolerance` (a relative error in `(0, 1)`, default 1e-3)
/// and `discretization.auto_adapt` (default true).
pub(super) fn accuracy(c: &Checker, d: &DiscretizationFile) -> Result<Accuracy> {
    let tolerance = c.finite("discretization.tolerance", d.tolerance.unwrap_or(1e-3))?;
    if !(tolerance > 0.0 && tolerance < 1.0) {
        return c.fail(
            "discretization.tolerance",
            format!("a relative discretization error must lie in (0, 1), got {tolerance}"),
        );
    }
    Ok(Accuracy {
        tolerance,
        auto_adapt: d.auto_adapt.unwrap_or(true),
    })
}

/// `[discretization]`: degree `p ≥ 3`, `n ≥ p + 1` coefficients or explicit
/// interior knots, `q ≥ 1` Gauss points per span, grading ≥ 1, the stretching
/// form, and the discretization around the cell ([`around`]).
pub(super) fn discretization(
    c: &Checker,
    d: &DiscretizationFile,
    l0: f64,
    model: ModelKind,
) -> Result<Discretization> {
    let p = d.p.unwrap_or(3);
    if p < 3 {
        return c.fail(
            "discretization.p",
            format!(
                "the degree must be ≥ 3 (got {p}): the strains need continuous second derivatives"
            ),
        );
    }
    let interior = match &d.knots {
        None => None,
        Some(k) => Some(interior_knots(c, k, l0, p, d)?),
    };
    let n = match (d.n, &interior) {
        (Some(n), _) => n,
        (None, Some(k)) => k.len() + p + 1,
        (None, None) => {
            return c.fail(
                "discretization.n",
                "missing: give n (coefficients per field) or knots (the interior knots)",
            )
        }
    };
    if n < p + 1 {
        return c.fail(
            "discretization.n",
            format!(
                "needs n ≥ p + 1 = {} coefficients per field (got {n})",
                p + 1
            ),
        );
    }
    let q = d.q.unwrap_or(p + 1);
    if q < 1 {
        return c.fail(
            "discretization.q",
            "needs at least one Gauss point per span",
        );
    }
    let grading = c.finite("discretization.grading", d.grading.unwrap_or(1.0))?;
    if grading < 1.0 {
        return c.fail(
            "discretization.grading",
            format!("must be ≥ 1 (the middle span over an end span; 1 is uniform), got {grading}"),
        );
    }
    let stretching = stretching(c, d)?;
    Ok(Discretization {
        n,
        p,
        q,
        grading,
        interior,
        stretching,
        around: around(c, d, model, stretching)?,
    })
}

/// `discretization.n_u`, `p_u`, `q_u`: none without `n_u` (the axisymmetric
/// model; `p_u` and `q_u` alone are refused); with it the full model and
/// standard stretching, degree `p_u ≥ 3` (default 3), `n_u ≥ p_u + 1`
/// coefficients around the cell, `q_u ≥ p_u + 1` Gauss points per span
/// (default `p_u + 1`).
fn around(
    c: &Checker,
    d: &DiscretizationFile,
    model: ModelKind,
    stretching: Stretching,
) -> Result<Option<Around>> {
    let Some(n) = d.n_u else {
        for (key, given) in [("discretization.p_u", d.p_u), ("discretization.q_u", d.q_u)] {
            if given.is_some() {
                return c.fail(key, "belongs to a surface without axial symmetry: give discretization.n_u (coefficients around the cell) too, or remove it");
            }
        }
        return Ok(None);
    };
    if model == ModelKind::Reduced {
        return c.fail("discretization.n_u", "shapes without axial symmetry exist for the full model only: the reduced model's kinematics of a shear γ(u, v) is not derived; remove n_u or use model = \"full\"");
    }
    if stretching == Stretching::Projected {
        return c.fail("discretization.stretching", "\"projected\" stretching is not implemented for shapes without axial symmetry (discretization.n_u): its strains' moments along v at every u; use \"standard\"");
    }
    let p = d.p_u.unwrap_or(3);
    if p < 3 {
        return c.fail(
            "discretization.p_u",
            format!("the degree around the cell must be ≥ 3 (got {p}): the strains need continuous second derivatives"),
        );
    }
    if n < p + 1 {
        return c.fail(
            "discretization.n_u",
            format!("needs n_u ≥ p_u + 1 = {} coefficients around the cell (got {n}): a periodic spline of degree {p} has p_u + 1 functions on every span", p + 1),
        );
    }
    let q = d.q_u.unwrap_or(p + 1);
    if q < p + 1 {
        return c.fail(
            "discretization.q_u",
            format!("needs q_u ≥ p_u + 1 = {} Gauss points per span around the cell (got {q}): fewer do not integrate the products of two splines exactly, and the energy then admits spurious states", p + 1),
        );
    }
    Ok(Some(Around { n, p, q }))
}

/// `[solver]`: the endpoint finder's settings, and whether it relaxes through
/// nested levels (default true).
pub(super) fn solver(c: &Checker, s: Option<&SolverFile>) -> Result<(SolverSettings, bool)> {
    let solver = SolverSettings {
        method: s.and_then(|s| s.method).unwrap_or(Method::Newton),
        gradient_tol: c.positive(
            "solver.gradient_tol",
            s.and_then(|s| s.gradient_tol).unwrap_or(1e-8),
        )?,
        max_iter: s.and_then(|s| s.max_iter).unwrap_or(500),
        lbfgs_memory: s.and_then(|s| s.lbfgs_memory).unwrap_or(10),
        initial_radius: c.positive(
            "solver.initial_radius",
            s.and_then(|s| s.initial_radius).unwrap_or(0.5),
        )?,
    };
    if solver.max_iter == 0 {
        return c.fail("solver.max_iter", "must be ≥ 1");
    }
    if solver.lbfgs_memory == 0 {
        return c.fail("solver.lbfgs_memory", "must be ≥ 1");
    }
    Ok((solver, s.and_then(|s| s.nested).unwrap_or(true)))
}

/// `[output]`: the default output file (`paths/NAME.h5`) and the sample counts.
pub(super) fn output(c: &Checker, o: Option<&OutputFile>, name: &str) -> Result<OutputSettings> {
    let output = OutputSettings {
        path: o
            .and_then(|o| o.path.clone())
            .unwrap_or_else(|| format!("paths/{name}.h5")),
        samples_v: o.and_then(|o| o.samples_v).unwrap_or(201),
        samples_u: o.and_then(|o| o.samples_u).unwrap_or(65),
        surfaces: o.and_then(|o| o.surfaces),
    };
    if output.samples_v < 2 {
        return c.fail(
            "output.samples_v",
            format!("needs ≥ 2 samples (got {})", output.samples_v),
        );
    }
    if output.samples_u < 3 {
        return c.fail(
            "output.samples_u",
            format!("needs ≥ 3 samples (got {})", output.samples_u),
        );
    }
    Ok(output)
}

/// `[neb]`: the band's endpoints, images and settings; the spring and
/// preconditioner keys are refused with the Newton band, which uses neither.
pub(super) fn neb(c: &Checker, nf: Option<&NebFile>) -> Result<NebScene> {
    let optimizer = nf
        .and_then(|n| n.optimizer)
        .unwrap_or(OptimizerKind::Newton);
    if optimizer == OptimizerKind::Newton {
        let given = |f: fn(&NebFile) -> bool| nf.is_some_and(f);
        for (key, is_given) in [
            ("neb.spring", given(|n| n.spring.is_some())),
            ("neb.preconditioner", given(|n| n.preconditioner.is_some())),
            ("neb.refresh", given(|n| n.refresh.is_some())),
        ] {
            if is_given {
                return c.fail(key, "not used by `optimizer = \"newton\"` (its images are spaced evenly by reparametrization, not springs, and its local models are the images' own Hessians): remove it, or choose `optimizer = \"fire\"` or `\"lbfgs\"`");
            }
        }
    }
    let settings = NebSettings {
        spring: c.positive("neb.spring", nf.and_then(|n| n.spring).unwrap_or(1.0))?,
        climb: nf.and_then(|n| n.climb).unwrap_or(true),
        climb_threshold: c.positive(
            "neb.climb_threshold",
            nf.and_then(|n| n.climb_threshold).unwrap_or(0.1),
        )?,
        force_tol: c.positive(
            "neb.force_tol",
            nf.and_then(|n| n.force_tol).unwrap_or(1e-5),
        )?,
        max_iter: nf.and_then(|n| n.max_iter).unwrap_or(5000),
        optimizer,
        max_step: c.positive("neb.max_step", nf.and_then(|n| n.max_step).unwrap_or(0.2))?,
        shift: match optimizer {
            OptimizerKind::Newton => {
                c.positive("neb.shift", nf.and_then(|n| n.shift).unwrap_or(10.0))?
            }
            _ => 0.0,
        },
    };
    let images = nf.and_then(|n| n.images).unwrap_or(15);
    if images == 0 {
        return c.fail("neb.images", "a band needs at least one movable image");
    }
    Ok(NebScene {
        from: nf.and_then(|n| n.from.clone()),
        to: nf.and_then(|n| n.to.clone()),
        images,
        settings,
        metric: nf.and_then(|n| n.metric).unwrap_or(MetricKind::L2),
        perturbation: c.non_negative(
            "neb.perturbation",
            nf.and_then(|n| n.perturbation).unwrap_or(0.0),
        )?,
        grow: nf.and_then(|n| n.grow).unwrap_or(true),
        lowest_path: nf.and_then(|n| n.lowest_path).unwrap_or(true),
        preconditioner: match optimizer {
            OptimizerKind::Newton => BandPreconditioner::None,
            _ => band_preconditioner(c, nf, settings.spring)?,
        },
    })
}

/// `[checkpoint]`: how often `neb` and `continue` write their checkpoints.
pub(super) fn checkpoint(c: &Checker, cf: Option<&CheckpointFile>) -> Result<CheckpointEvery> {
    Ok(CheckpointEvery {
        iterations: match cf.and_then(|f| f.every) {
            Some(0) => {
                return c.fail(
                    "checkpoint.every",
                    "must be at least 1 (band iterations or branch steps between checkpoints); leave it out for none",
                )
            }
            every => every,
        },
        seconds: cf
            .and_then(|f| f.seconds)
            .map(|s| c.positive("checkpoint.seconds", s))
            .transpose()?,
    })
}

/// `[stability]`: the highest Fourier mode `M` of the check against
/// non-axisymmetric shapes, an integer ≥ 0 (0: no check). The default is
/// [`DEFAULT_MODES`] for the full model with standard stretching and 0 where
/// mode blocks do not exist (the reduced model, projected stretching), where
/// a mode range given explicitly is refused by name. How large an `M` may be
/// is the resource estimate's to say ([`super::resources`]).
pub(super) fn stability(
    c: &Checker,
    s: Option<&StabilityFile>,
    model: ModelKind,
    stretching: Stretching,
) -> Result<StabilitySettings> {
    const KEY: &str = "stability.modes";
    let unsupported = match (model, stretching) {
        (ModelKind::Reduced, _) => Some("the reduced model: its kinematics of a shear γ(u, v) is not derived, so it has no mode blocks; remove the key or set it to 0"),
        (_, Stretching::Projected) => Some("projected stretching (discretization.stretching = \"projected\"): its mode blocks are not implemented; use \"standard\" stretching for the check, or set the key to 0"),
        _ => None,
    };
    let modes = match (s.and_then(|s| s.modes), unsupported) {
        (None, None) => DEFAULT_MODES,
        (None, Some(_)) | (Some(0), Some(_)) => 0,
        (Some(m), _) if m < 0 => {
            return c.fail(
                KEY,
                format!(
                    "must be ≥ 0 (the highest Fourier mode m checked; 0 for no check), got {m}"
                ),
            )
        }
        (Some(_), Some(why)) => return c.fail(KEY, format!("not available with {why}")),
        (Some(m), None) => usize::try_from(m).map_err(|_| crate::error::Error::Scene {
            file: c.file.to_string(),
            key: KEY.into(),
            reason: format!("{m} is beyond this machine's integers"),
        })?,
    };
    Ok(StabilitySettings { modes })
}

/// The band preconditioner of the `[neb]` table (default `local`): `neb.shift` and
/// `neb.refresh` belong to `preconditioner = "local"` and are refused with any other.
fn band_preconditioner(
    c: &Checker,
    nf: Option<&NebFile>,
    spring: f64,
) -> Result<BandPreconditioner> {
    let kind = nf
        .and_then(|n| n.preconditioner)
        .unwrap_or(PreconditionerKind::Local);
    let (shift, refresh) = (nf.and_then(|n| n.shift), nf.and_then(|n| n.refresh));
    if kind != PreconditionerKind::Local {
        for (key, given) in [
            ("neb.shift", shift.is_some()),
            ("neb.refresh", refresh.is_some()),
        ] {
            if given {
                return c.fail(key, "only used with `preconditioner = \"local\"`");
            }
        }
    }
    Ok(match kind {
        PreconditionerKind::None => BandPreconditioner::None,
        PreconditionerKind::Hessian => BandPreconditioner::Hessian,
        PreconditionerKind::Local => {
            let refresh = refresh.unwrap_or(10);
            if refresh == 0 {
                return c.fail(
                    "neb.refresh",
                    "must be at least 1 (iterations between Hessian updates)",
                );
            }
            BandPreconditioner::Local {
                shift: c.positive("neb.shift", shift.unwrap_or(10.0 * spring))?,
                refresh,
            }
        }
    })
}

/// `discretization.stretching`: `"standard"` (the default) or `"projected"`.
fn stretching(c: &Checker, d: &DiscretizationFile) -> Result<Stretching> {
    match d.stretching.as_deref() {
        None | Some("standard") => Ok(Stretching::Standard),
        Some("projected") => Ok(Stretching::Projected),
        Some(other) => c.fail(
            "discretization.stretching",
            format!("unknown form `{other}`: use \"standard\" (the strains squared at the Gauss points) or \"projected\" (their moments against the splines of degree p − 1: locking-free at stiff K)"),
        ),
    }
}

/// The explicit interior knots `k` of `[discretization]`, checked: finite, strictly
/// increasing inside `(0, L0)`, not combined with `grading`, and consistent with
/// `n` if that is given too.
fn interior_knots(
    c: &Checker,
    k: &[f64],
    l0: f64,
    p: usize,
    d: &DiscretizationFile,
) -> Result<Vec<f64>> {
    const KEY: &str = "discretization.knots";
    if d.grading.is_some() {
        return c.fail(
            "discretization.grading",
            "cannot be combined with explicit knots: give one of grading and knots",
        );
    }
    if let Some(n) = d.n.filter(|&n| n != k.len() + p + 1) {
        return c.fail(
            "discretization.n",
            format!(
                "is {n}, but {} interior knots of degree {p} give n = {}: give one of n and knots, or make them agree",
                k.len(),
                k.len() + p + 1
            ),
        );
    }
    for (i, &x) in k.iter().enumerate() {
        if !(x > 0.0 && x < l0) {
            return c.fail(
                KEY,
                format!("knot {i} is {x}: interior knots lie strictly between 0 and L0 = {l0}"),
            );
        }
        if i > 0 && x <= k[i - 1] {
            return c.fail(
                KEY,
                format!(
                    "knot {i} ({x}) is not greater than knot {} ({}): interior knots are strictly increasing",
                    i - 1,
                    k[i - 1]
                ),
            );
        }
    }
    Ok(k.to_vec())
}
