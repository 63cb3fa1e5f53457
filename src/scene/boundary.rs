//! Boundary conditions: the presets of MODEL.md §6 (families a–d for the full
//! model; `cone`, b and c for the reduced one) and explicit ends, checked.

use super::check::Checker;
use super::file::{BoundaryFile, EndFile, Preset};
use super::{Boundary, FIELD_NAMES};
use crate::error::Result;

/// A preset's parameter: required when `needed`, refused when given but unused.
fn preset_parameter(
    c: &Checker,
    preset: &str,
    key: &str,
    v: Option<f64>,
    needed: bool,
) -> Result<f64> {
    match (v, needed) {
        (Some(x), true) => c.finite(key, x),
        (None, true) => c.fail(key, format!("missing: preset {preset} needs it")),
        (Some(_), false) => c.fail(key, format!("not used by preset {preset}")),
        (None, false) => Ok(0.0),
    }
}

/// Refuses `base`/`top` keys of fields the model does not have.
fn refuse_end_keys(c: &Checker, b: &BoundaryFile, keys: &[&str], why: &str) -> Result<()> {
    for (end, e) in [("base", &b.base), ("top", &b.top)] {
        let Some(e) = e else { continue };
        for (key, given) in [
            ("r", e.r.is_some()),
            ("psi", e.psi.is_some()),
            ("z", e.z.is_some()),
            ("gamma", e.gamma.is_some()),
        ] {
            if given && keys.contains(&key) {
                return c.fail(&format!("boundary.{end}.{key}"), why);
            }
        }
    }
    Ok(())
}

/// Boundary conditions of the full model: a preset of MODEL.md §6 or explicit ends.
pub(super) fn boundary(c: &Checker, b: &BoundaryFile, r0: f64, l0: f64) -> Result<Boundary> {
    let explicit = b.base.is_some() || b.top.is_some();
    refuse_end_keys(c, b, &["gamma"], "the shear γ is the unknown of the reduced model: set `model = \"reduced\"`, or fix r, psi, z")?;
    for (key, given) in [
        ("boundary.A", b.cone_a.is_some()),
        ("boundary.B", b.cone_b.is_some()),
    ] {
        if given {
            return c.fail(key, "only used by the reduced model's preset `cone`");
        }
    }
    let bc = match b.preset {
        Some(_) if explicit => {
            return c.fail(
                "boundary",
                "give either `preset` or explicit `base`/`top` tables, not both",
            )
        }
        None if !explicit => {
            return c.fail(
                "boundary",
                "missing: give `preset` (a, b, c or d) or explicit `base` and `top` tables",
            )
        }
        None => explicit_ends(c, b)?,
        Some(Preset::Cone) => {
            return c.fail(
                "boundary.preset",
                "preset `cone` belongs to the reduced model: set `model = \"reduced\"`",
            )
        }
        Some(preset) => preset_ends(c, b, preset, r0, l0)?,
    };
    check_ends(c, &bc)?;
    Ok(bc)
}

/// The full model's explicit `base`/`top` ends (`[r, ψ, z]`, free where not
/// given); refuses the presets' parameters beside them.
fn explicit_ends(c: &Checker, b: &BoundaryFile) -> Result<Boundary> {
    for (key, given) in [
        ("boundary.delta", b.delta.is_some()),
        ("boundary.R_base", b.r_base.is_some()),
        ("boundary.R_top", b.r_top.is_some()),
    ] {
        if given {
            return c.fail(
                key,
                "only used with a `preset`; with explicit ends give the values in `base`/`top`",
            );
        }
    }
    let end = |e: &Option<EndFile>| {
        e.as_ref()
            .map(|e| vec![e.r, e.psi, e.z])
            .unwrap_or(vec![None; 3])
    };
    Ok(Boundary {
        base: end(&b.base),
        top: end(&b.top),
        height: None,
        rotation_held: false,
    })
}

/// The full model's ends of `preset` (a, b, c or d, not `cone`) on a pellicle
/// of radius `r0` and length `l0`: its parameters (the compression `δ`, the
/// end radii `R_base`, `R_top`; lengths in the units of `r0` and `l0`)
/// required where it uses them, refused where not, and checked (`δ < L0`,
/// radii > 0).
fn preset_ends(
    c: &Checker,
    b: &BoundaryFile,
    preset: Preset,
    r0: f64,
    l0: f64,
) -> Result<Boundary> {
    let (name, needs_delta, needs_rb, needs_rt) = match preset {
        Preset::A => ("a", false, true, false),
        Preset::B => ("b", true, false, false),
        Preset::C => ("c", true, false, false),
        _ => ("d", false, true, true),
    };
    let delta = preset_parameter(c, name, "boundary.delta", b.delta, needs_delta)?;
    let rb = preset_parameter(c, name, "boundary.R_base", b.r_base, needs_rb)?;
    let rt = preset_parameter(c, name, "boundary.R_top", b.r_top, needs_rt)?;
    if needs_delta && delta >= l0 {
        return c.fail("boundary.delta", format!("the compression must be below L0 = {l0} (got {delta}): the ends would meet or cross"));
    }
    if needs_rb && rb <= 0.0 {
        return c.fail("boundary.R_base", format!("must be > 0 (got {rb})"));
    }
    if needs_rt && rt <= 0.0 {
        return c.fail("boundary.R_top", format!("must be > 0 (got {rt})"));
    }
    Ok(match preset {
        Preset::A => Boundary {
            base: vec![Some(rb), Some(0.0), Some(0.0)],
            top: vec![Some(r0), None, None],
            height: None,
            rotation_held: false,
        },
        Preset::B => Boundary {
            base: vec![Some(r0), Some(0.0), Some(0.0)],
            top: vec![Some(r0), None, Some(l0 - delta)],
            height: None,
            rotation_held: false,
        },
        Preset::C => Boundary {
            base: vec![Some(r0), Some(0.0), Some(0.5 * delta)],
            top: vec![Some(r0), Some(0.0), Some(l0 - 0.5 * delta)],
            height: None,
            rotation_held: false,
        },
        _ => Boundary {
            base: vec![Some(rb), Some(0.0), Some(0.0)],
            top: vec![Some(rt), None, None],
            height: None,
            rotation_held: false,
        },
    })
}

/// Refuses full-model ends `bc` that do not make an isolated minimum: a value
/// not finite, a radius not positive, `ψ` or `z` free at both ends (a gauge
/// left free), or the top's `z` not above the base's.
fn check_ends(c: &Checker, bc: &Boundary) -> Result<()> {
    for (end, vals) in [("base", &bc.base), ("top", &bc.top)] {
        for (f, v) in FIELD_NAMES.iter().zip(vals) {
            if let Some(x) = v {
                c.finite(&format!("boundary.{end}.{f}"), *x)?;
            }
        }
        if let Some(r) = vals[0] {
            if r <= 0.0 {
                return c.fail(
                    &format!("boundary.{end}.r"),
                    format!("a radius must be > 0 (got {r})"),
                );
            }
        }
    }
    if bc.base[1].is_none() && bc.top[1].is_none() {
        return c.fail("boundary", "ψ is free at both ends, so the rotation ψ → ψ + c leaves the energy unchanged and no minimum is isolated: fix `psi` at one end");
    }
    if bc.base[2].is_none() && bc.top[2].is_none() {
        return c.fail("boundary", "z is free at both ends, so the translation z → z + c leaves the energy unchanged and no minimum is isolated: fix `z` at one end");
    }
    if let (Some(zb), Some(zt)) = (bc.base[2], bc.top[2]) {
        if zt <= zb {
            return c.fail(
                "boundary.top.z",
                format!("the top must be above the base (z = {zt} at the top, {zb} at the base)"),
            );
        }
    }
    Ok(())
}

/// Boundary conditions of the reduced model: `γ` fixed or free at each end, or the
/// preset `cone` (thesis Fig. 4.3): `γ² = A(1 − v/L0) + B v/L0` at the ends, i.e.
/// `γ(0) = √A`, `γ(L0) = √B`, embeddable as a cone iff `|B − A| ≤ 2L0/R0`.
/// (`ψ(0) = z(0) = 0` by construction, so there is no gauge to fix.)
pub(super) fn reduced_boundary(
    c: &Checker,
    b: &BoundaryFile,
    r0: f64,
    l0: f64,
) -> Result<Boundary> {
    refuse_end_keys(
        c,
        b,
        &["r", "psi", "z"],
        "the reduced model's only field is `gamma` (r, ψ and z follow from it)",
    )?;
    for (key, given) in [
        (
            "boundary.delta",
            b.delta.is_some() && !matches!(b.preset, Some(Preset::B | Preset::C)),
        ),
        ("boundary.R_base", b.r_base.is_some()),
        ("boundary.R_top", b.r_top.is_some()),
    ] {
        if given {
            return c.fail(
                key,
                "not used by the reduced model (its presets: `cone` with A and B, `b` and `c` with delta)",
            );
        }
    }
    let explicit = b.base.is_some() || b.top.is_some();
    let bc = match b.preset {
        Some(_) if explicit => return c.fail("boundary", "give either `preset` or explicit `base`/`top` tables, not both"),
        Some(Preset::Cone) => {
            let a = preset_parameter(c, "cone", "boundary.A", b.cone_a, true)?;
            let bb = preset_parameter(c, "cone", "boundary.B", b.cone_b, true)?;
            for (key, x) in [("boundary.A", a), ("boundary.B", bb)] {
                if x < 0.0 {
                    return c.fail(key, format!("γ² must be ≥ 0 (got {x})"));
                }
            }
            let limit = 2.0 * l0 / r0;
            if (bb - a).abs() > limit {
                return c.fail("boundary.B", format!("the cone is not embeddable: |B − A| = {} exceeds 2 L0/R0 = {limit}", (bb - a).abs()));
            }
            Boundary { base: vec![Some(a.sqrt())], top: vec![Some(bb.sqrt())], height: None, rotation_held: false }
        }
        Some(Preset::B) => {
            let delta = preset_parameter(c, "b", "boundary.delta", b.delta, true)?;
            if !(delta > 0.0 && delta < l0) {
                return c.fail("boundary.delta", format!("the compression must lie strictly between 0 and L0 = {l0} (got {delta}): the reduced model holds the height L0 − δ by a force, which needs a compression"));
            }
            // r = R0 at both ends is γ = 0 there; z(L0) = L0 − δ is the height constraint
            Boundary { base: vec![Some(0.0)], top: vec![Some(0.0)], height: Some(l0 - delta), rotation_held: false }
        }
        Some(Preset::C) => {
            let delta = preset_parameter(c, "c", "boundary.delta", b.delta, true)?;
            if !(delta > 0.0 && delta < l0) {
                return c.fail("boundary.delta", format!("the compression must lie strictly between 0 and L0 = {l0} (got {delta}): the reduced model holds the height L0 − δ by a force, which needs a compression"));
            }
            // as b, and ψ(L0) = 0 held by the shear's symmetry about the middle
            Boundary { base: vec![Some(0.0)], top: vec![Some(0.0)], height: Some(l0 - delta), rotation_held: true }
        }
        Some(_) => return c.fail("boundary.preset", "presets a and d belong to the full model; the reduced model has `cone` (with A, B), `b` and `c` (with delta) or explicit `gamma` at the ends"),
        None => {
            for (key, given) in [("boundary.A", b.cone_a.is_some()), ("boundary.B", b.cone_b.is_some())] {
                if given {
                    return c.fail(key, "only used with `preset = \"cone\"`");
                }
            }
            let end = |e: &Option<EndFile>| vec![e.as_ref().and_then(|e| e.gamma)];
            Boundary { base: end(&b.base), top: end(&b.top), height: None, rotation_held: false }
        }
    };
    for (end, vals) in [("base", &bc.base), ("top", &bc.top)] {
        if let Some(x) = vals[0] {
            c.finite(&format!("boundary.{end}.gamma"), x)?;
        }
    }
    Ok(bc)
}
