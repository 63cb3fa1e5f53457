//! The checks every scene value goes through: finite, positive, a profile; a
//! refusal names the key and the reason.

use super::StrainProfile;
use crate::error::{Error, Result};

/// Checks values of a scene file and names the key of a refusal.
pub(super) struct Checker<'a> {
    /// The file, for error messages.
    pub(super) file: &'a str,
}

impl Checker<'_> {
    pub(super) fn fail<T>(&self, key: &str, reason: impl Into<String>) -> Result<T> {
        Err(Error::Scene {
            file: self.file.to_string(),
            key: key.to_string(),
            reason: reason.into(),
        })
    }

    pub(super) fn finite(&self, key: &str, x: f64) -> Result<f64> {
        if x.is_finite() {
            Ok(x)
        } else {
            self.fail(key, format!("must be a finite number (got {x})"))
        }
    }

    pub(super) fn positive(&self, key: &str, x: f64) -> Result<f64> {
        self.finite(key, x)?;
        if x > 0.0 {
            Ok(x)
        } else {
            self.fail(key, format!("must be > 0 (got {x})"))
        }
    }

    pub(super) fn non_negative(&self, key: &str, x: f64) -> Result<f64> {
        self.finite(key, x)?;
        if x >= 0.0 {
            Ok(x)
        } else {
            self.fail(key, format!("must be ≥ 0 (got {x})"))
        }
    }

    pub(super) fn profile(
        &self,
        key: &str,
        value: Option<&toml::Value>,
        default: f64,
        l0: f64,
    ) -> Result<StrainProfile> {
        let Some(value) = value else {
            return Ok(StrainProfile::Constant(default));
        };
        if let Some(x) = value
            .as_float()
            .or_else(|| value.as_integer().map(|i| i as f64))
        {
            return Ok(StrainProfile::Constant(self.finite(key, x)?));
        }
        let Some(table) = value.as_table() else {
            return self.fail(
                key,
                "must be a number or a table { v = [...], value = [...] }",
            );
        };
        if let Some(extra) = table.keys().find(|k| *k != "v" && *k != "value") {
            return self.fail(
                &format!("{key}.{extra}"),
                "unknown key (a table has only `v` and `value`)",
            );
        }
        let numbers = |sub: &str| -> Result<Vec<f64>> {
            let k = format!("{key}.{sub}");
            let Some(arr) = table.get(sub).and_then(|a| a.as_array()) else {
                return self.fail(&k, "missing: a table needs arrays `v` and `value`");
            };
            arr.iter()
                .map(
                    |x| match x.as_float().or_else(|| x.as_integer().map(|i| i as f64)) {
                        Some(x) => self.finite(&k, x),
                        None => self.fail(&k, "must hold numbers only"),
                    },
                )
                .collect()
        };
        let (v, val) = (numbers("v")?, numbers("value")?);
        if v.len() < 2 || v.len() != val.len() {
            return self.fail(
                key,
                format!(
                    "`v` and `value` need the same length ≥ 2 (got {} and {})",
                    v.len(),
                    val.len()
                ),
            );
        }
        if v.windows(2).any(|w| w[1] <= w[0]) {
            return self.fail(&format!("{key}.v"), "must increase strictly");
        }
        if v[0] > 0.0 || v[v.len() - 1] < l0 {
            return self.fail(
                &format!("{key}.v"),
                format!(
                    "must cover [0, L0] = [0, {l0}] (got [{}, {}])",
                    v[0],
                    v[v.len() - 1]
                ),
            );
        }
        Ok(StrainProfile::Table { v, value: val })
    }
}

/// The dotted key of the line holding byte `pos` of `text`: the enclosing `[table]`
/// header joined with the key before `=` (for error messages from the parser).
pub(super) fn key_at(text: &str, pos: usize) -> String {
    let pos = pos.min(text.len());
    let before = text.get(..pos).unwrap_or(text);
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let line = text[line_start..].lines().next().unwrap_or("").trim();
    let key = line.split('=').next().unwrap_or("").trim();
    let header = |l: &str| l.trim_matches(|c| c == '[' || c == ']').trim().to_string();
    if line.starts_with('[') {
        return header(line);
    }
    match text[..line_start]
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| l.starts_with('['))
    {
        Some(t) => format!("{}.{key}", header(t)),
        None => key.to_string(),
    }
}
