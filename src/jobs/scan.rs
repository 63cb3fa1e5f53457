//! Scans of built-in guesses: families of guesses over ranges of amplitudes
//! (`twist:-8..8/0.1` is `twist:-8, twist:-7.9, …, twist:8`), each relaxed by
//! the route `relax` takes for a built-in guess (softened stages where the
//! scene is stiff, then nested levels), in parallel, and the distinct minima
//! they reach.

use crate::error::{Error, Result};
use crate::jobs::guess::{self, Guess, Named};
use crate::model::Model;
use crate::numerics::metric::{same_point, Metric};
use crate::numerics::Silent;
use crate::scene::Scene;
use rayon::prelude::*;

/// The guesses of a comma-separated list of built-in guesses in which an
/// entry `NAME:A..B/STEP` (NAME `twist` or `bulge`) stands for the amplitudes
/// `A, A + STEP, …` up to `B` (both ends included; at most 10⁴ of them). Each
/// refusal names the entry.
pub fn parse_families(list: &str) -> Result<Vec<Guess>> {
    parse_families_with(list, Named::builtin)
}

/// [`parse_families`] where an entry may also name a shape file: each single
/// entry made a [`Guess`] by `resolve` (the caller's, which reads the file).
pub fn parse_families_with(
    list: &str,
    resolve: impl Fn(Named) -> Result<Guess>,
) -> Result<Vec<Guess>> {
    let mut out = vec![];
    for entry in list.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        match family(entry)? {
            Some(g) => out.extend(g),
            None => out.push(resolve(entry.parse()?)?),
        }
    }
    Ok(out)
}

/// The guesses of the family `entry` (`NAME:A..B/STEP`), `None` where it is
/// a single guess.
fn family(entry: &str) -> Result<Option<Vec<Guess>>> {
    let Some((name, range)) = entry.split_once(':') else {
        return Ok(None);
    };
    let Some((span, step)) = range.split_once('/') else {
        return Ok(None);
    };
    let bad = |reason: &str| Error::Guess {
        guess: entry.to_string(),
        reason: reason.to_string(),
    };
    let number = |s: &str| s.trim().parse::<f64>().ok().filter(|x| x.is_finite());
    let (a, b) = span
        .split_once("..")
        .and_then(|(a, b)| Some((number(a)?, number(b)?)))
        .ok_or_else(|| {
            bad("a family is NAME:A..B/STEP with finite numbers, e.g. twist:-8..8/0.1")
        })?;
    let step = number(step)
        .filter(|s| *s > 0.0)
        .ok_or_else(|| bad("the step of a family must be a finite number > 0"))?;
    if b < a {
        return Err(bad("a family runs from A up to B ≥ A"));
    }
    let count = ((b - a) / step + 1e-9).floor() as usize + 1;
    if count > 10_000 {
        return Err(bad(&format!("{count} guesses: a family has at most 10000")));
    }
    let make: fn(f64) -> Guess = match name {
        "twist" => Guess::Twist,
        "bulge" => Guess::Bulge,
        _ => return Err(bad("only twist and bulge have amplitudes")),
    };
    // the amplitudes rounded to the step's decimals, so that `twist:0.3` is
    // the 0.3 a user types
    let digits = (-step.log10()).ceil().max(0.0) as i32 + 1;
    let round = |x: f64| {
        let k = 10f64.powi(digits);
        (x * k).round() / k
    };
    Ok(Some(
        (0..count)
            .map(|i| make(round(a + i as f64 * step)))
            .collect(),
    ))
}

/// A minimum a scan reached: its free coefficients, energy, and the first
/// guess (in the list's order) that reached it.
#[derive(Clone, Debug)]
pub struct Reached {
    pub x: Vec<f64>,
    pub energy: f64,
    pub guess: Guess,
}

/// The distinct minima (by [`same_point`] in `metric`) that the relax route
/// reaches from `guesses` on `scene`, in the order of the guesses that first
/// reach them; guesses that give no start or no minimum are left out.
pub fn minima(
    scene: &Scene,
    model: &Model,
    metric: &dyn Metric,
    guesses: &[Guess],
) -> Vec<Reached> {
    let relaxed: Vec<Option<Reached>> = guesses
        .par_iter()
        .map(|g| {
            let x0 = guess::start(scene, model, g).ok()?;
            let r = crate::jobs::stiffen::relax(scene, model, x0, None::<Silent>).ok()?;
            let rel = r.nested.relaxation;
            (rel.status.accepted() && rel.is_minimum()).then(|| Reached {
                energy: rel.energy,
                x: rel.x,
                guess: g.clone(),
            })
        })
        .collect();
    let mut out: Vec<Reached> = vec![];
    for r in relaxed.into_iter().flatten() {
        if !out.iter().any(|o| same_point(metric, &o.x, &r.x)) {
            out.push(r);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn families_expand_to_their_amplitudes_and_bad_ones_are_refused_by_name() {
        let g = parse_families("compressed, twist:-1..1/0.5,bulge:0.1..0.3/0.1").expect("a list");
        let text: Vec<String> = g.iter().map(|g| g.to_string()).collect();
        assert_eq!(
            text,
            [
                "compressed",
                "twist:-1",
                "twist:-0.5",
                "twist:0",
                "twist:0.5",
                "twist:1",
                "bulge:0.1",
                "bulge:0.2",
                "bulge:0.3"
            ]
        );
        assert_eq!(
            parse_families("twist:-8..8/0.1").expect("a family").len(),
            161
        );
        for (bad, why) in [
            ("twist:1..0/0.1", "B ≥ A"),
            ("twist:0..1/0", "> 0"),
            ("twist:0..1e9/0.01", "at most 10000"),
            ("cylinder:0..1/0.1", "only twist and bulge"),
            ("twist:a..1/0.1", "finite numbers"),
        ] {
            let e = parse_families(bad).expect_err(bad).to_string();
            assert!(e.contains(bad) && e.contains(why), "{bad}: {e}");
        }
    }
}
