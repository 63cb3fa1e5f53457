//! A scene from its TOML source, and its source rewritten: [`Scene::load`]
//! and [`Scene::from_toml`] parse the text (refusing unknown keys,
//! [`super::file`]) and validate every value before any work is done
//! ([`super::validate`] per table, [`super::boundary`] for the presets),
//! naming the key and the reason when they refuse one ([`super::check`]);
//! [`Scene::with_value`] and [`Scene::with_knots`] write a changed source and
//! read it again.

use super::check::{key_at, Checker};
use super::file::SceneFile;
use super::{boundary, validate};
use super::{ModelKind, Scene, PARAMETER_TABLES};
use crate::error::{Error, Result};
use std::path::Path;

/// Where in the TOML `text` the parse error `e` is: the key where the parser
/// stopped; its line where it has none; the file where the parser names no
/// place.
pub fn error_key(text: &str, e: &toml::de::Error) -> String {
    match e.span() {
        Some(s) => {
            let key = key_at(text, s.start);
            if key.is_empty() {
                let before = text.get(..s.start).unwrap_or(text);
                format!("line {}", before.matches('\n').count() + 1)
            } else {
                key
            }
        }
        None => "(the file)".into(),
    }
}

impl Scene {
    /// Reads and validates the scene at `path`; the name defaults to the file stem.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| Error::file(path, format!("cannot read the scene: {e}")))?;
        let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("scene");
        Scene::from_toml(&text, stem, &path.display().to_string())
    }

    /// Parses and validates scene text. `default_name` is used when the text sets no
    /// `name`; `file` is only used in error messages.
    pub fn from_toml(text: &str, default_name: &str, file: &str) -> Result<Self> {
        let c = Checker { file };
        let raw: SceneFile = toml::from_str(text).map_err(|e| {
            let key = error_key(text, &e);
            Error::Scene {
                file: file.to_string(),
                key,
                reason: e.message().to_string(),
            }
        })?;
        let name = raw.name.unwrap_or_else(|| default_name.to_string());
        let model = raw.model.unwrap_or(ModelKind::Full);
        // in the order of the file's tables, so that the first refusal is the same
        let (r0, l0) = validate::geometry(&c, &raw.geometry)?;
        let moduli = validate::moduli(&c, model, &raw.moduli)?;
        let spontaneous = validate::spontaneous(&c, raw.spontaneous.as_ref(), r0, l0)?;
        let actuation = validate::actuation(&c, raw.spontaneous.as_ref(), l0)?;
        let boundary = match model {
            ModelKind::Full => boundary::boundary(&c, &raw.boundary, r0, l0)?,
            ModelKind::Reduced => boundary::reduced_boundary(&c, &raw.boundary, r0, l0)?,
        };
        let discretization = validate::discretization(&c, &raw.discretization, l0, model)?;
        if !actuation.is_empty() && discretization.around.is_none() {
            return c.fail(
                "spontaneous.around",
                "an actuation that depends on u needs a surface without axial symmetry: give discretization.n_u (coefficients around the cell)",
            );
        }
        let (solver, solver_nested) = validate::solver(&c, raw.solver.as_ref())?;
        let output = validate::output(&c, raw.output.as_ref(), &name)?;
        let neb = validate::neb(&c, raw.neb.as_ref())?;
        let checkpoint = validate::checkpoint(&c, raw.checkpoint.as_ref())?;
        let accuracy = validate::accuracy(&c, &raw.discretization)?;
        let stability =
            validate::stability(&c, raw.stability.as_ref(), model, discretization.stretching)?;
        Ok(Scene {
            name,
            source: text.to_string(),
            model,
            r0,
            l0,
            moduli,
            spontaneous,
            actuation,
            boundary,
            discretization,
            solver,
            solver_nested,
            output,
            neb,
            checkpoint,
            stability,
            accuracy,
        })
    }

    /// This scene with the explicit interior knots `interior` (strictly
    /// increasing inside `(0, L0)`; degree, rule and everything else unchanged,
    /// also where the scene was changed after it was read). Its source is
    /// rewritten with `discretization.knots` in place of `n` and `grading`
    /// (comments are not kept), so that a file storing it can be read back with
    /// the same knots.
    pub fn with_knots(&self, interior: &[f64]) -> Result<Scene> {
        let fail = |e: String| {
            Error::Solver(format!(
                "cannot rewrite scene `{}` with new knots: {e}",
                self.name
            ))
        };
        if !(interior.windows(2).all(|w| w[0] < w[1])
            && interior.iter().all(|&x| x > 0.0 && x < self.l0))
        {
            return Err(fail(
                "the knots are not strictly increasing inside (0, L0)".into(),
            ));
        }
        let source = self.with_discretization(&fail, |d| {
            d.remove("n");
            d.remove("grading");
            d.insert(
                "knots".into(),
                toml::Value::Array(interior.iter().map(|&x| toml::Value::Float(x)).collect()),
            );
            Ok(())
        })?;
        let mut scene = self.clone();
        scene.source = source;
        scene.discretization.n = interior.len() + scene.discretization.p + 1;
        scene.discretization.grading = 1.0;
        scene.discretization.interior = Some(interior.to_vec());
        Ok(scene)
    }

    /// The number at the dotted key `key` of the scene's source (e.g.
    /// `boundary.delta`, `moduli.T`, `boundary.top.z`), a key of one of the
    /// tables that define the energy landscape ([`PARAMETER_TABLES`]). An error
    /// names the key and why it is not such a number.
    pub fn value(&self, key: &str) -> Result<f64> {
        let table = self.parameter_table(key)?;
        let refuse = |reason: String| self.key_error(key, reason);
        let mut at: &toml::Value = &toml::Value::Table(table);
        for part in key.split('.') {
            at = entry(at, part).ok_or_else(|| {
                refuse(
                    "the scene file does not set it: write its value into the scene to vary it"
                        .into(),
                )
            })?;
        }
        match at {
            toml::Value::Float(x) => Ok(*x),
            toml::Value::Integer(i) => Ok(*i as f64),
            other => Err(refuse(format!(
                "it is a {}, not a number",
                other.type_str()
            ))),
        }
    }

    /// The scene's source with its `[discretization]` table edited by `edit`
    /// (and its name written in), as TOML text; `fail` makes the error of a
    /// source that cannot be read or written, or has no such table.
    fn with_discretization(
        &self,
        fail: &dyn Fn(String) -> Error,
        edit: impl FnOnce(&mut toml::Table) -> Result<()>,
    ) -> Result<String> {
        let mut table: toml::Table =
            toml::from_str(&self.source).map_err(|e| fail(e.to_string()))?;
        let d = table
            .get_mut("discretization")
            .and_then(|d| d.as_table_mut())
            .ok_or_else(|| fail("it has no [discretization] table".into()))?;
        edit(d)?;
        table.insert("name".into(), toml::Value::String(self.name.clone()));
        toml::to_string(&table).map_err(|e| fail(e.to_string()))
    }

    /// This 2-D scene on a mesh of `n` coefficients per field along the
    /// cell and `n_u` around it (`discretization.n`, `discretization.n_u`
    /// rewritten in the source, comments not kept), validated again as a
    /// whole: the levels of `relax --adapt` on a surface. A scene that lists
    /// its knots along the cell (`discretization.knots`) keeps them and is
    /// refused here unless they give `n`: [`Scene::with_knots`] changes them,
    /// [`Scene::with_n_u`] then `n_u`.
    pub fn with_mesh(&self, n: usize, n_u: usize) -> Result<Scene> {
        self.with_counts(&[("n", n), ("n_u", n_u)])
    }

    /// This 2-D scene with `n_u` coefficients around the cell
    /// (`discretization.n_u` rewritten in the source, comments not kept),
    /// its knots along the cell as they are, validated again as a whole.
    pub fn with_n_u(&self, n_u: usize) -> Result<Scene> {
        self.with_counts(&[("n_u", n_u)])
    }

    /// This scene with the `[discretization]` integers `counts` (key, value)
    /// rewritten in the source, validated again as a whole.
    fn with_counts(&self, counts: &[(&str, usize)]) -> Result<Scene> {
        let what = counts
            .iter()
            .map(|(key, value)| format!("{key} = {value}"))
            .collect::<Vec<_>>()
            .join(", ");
        let fail = |e: String| {
            Error::Solver(format!(
                "cannot rewrite scene `{}` with {what}: {e}",
                self.name
            ))
        };
        let text = self.with_discretization(&fail, |d| {
            for &(key, value) in counts {
                let value = i64::try_from(value).map_err(|e| fail(e.to_string()))?;
                d.insert(key.into(), toml::Value::Integer(value));
            }
            Ok(())
        })?;
        Scene::from_toml(&text, &self.name, &format!("{} with {what}", self.name))
    }

    /// This scene with the number `value` at the dotted key `key` (as for
    /// [`Scene::value`]), validated again as a whole: an error names the key
    /// and the reason where the value is refused (a negative modulus, an
    /// impossible boundary value). The source is rewritten (comments are not
    /// kept).
    pub fn with_value(&self, key: &str, value: f64) -> Result<Scene> {
        self.value(key)?;
        let table = self.parameter_table(key)?;
        let parts: Vec<&str> = key.split('.').collect();
        let not_found = || {
            Error::Argument(format!(
                "`{key}` is not a table's number in scene `{}`",
                self.name
            ))
        };
        let mut root = toml::Value::Table(table);
        let mut at = &mut root;
        for part in &parts {
            at = entry_mut(at, part).ok_or_else(not_found)?;
        }
        *at = toml::Value::Float(value);
        let toml::Value::Table(mut table) = root else {
            return Err(not_found());
        };
        table.insert("name".into(), toml::Value::String(self.name.clone()));
        let text = toml::to_string(&table).map_err(|e| self.key_error(key, e.to_string()))?;
        Scene::from_toml(
            &text,
            &self.name,
            &format!("{} with {key} = {value}", self.name),
        )
    }

    /// The scene's source as a TOML table, if `key` lies in one of the
    /// [`PARAMETER_TABLES`].
    fn parameter_table(&self, key: &str) -> Result<toml::Table> {
        let first = key.split('.').next().unwrap_or_default();
        if !PARAMETER_TABLES.contains(&first) || !key.contains('.') {
            return Err(self.key_error(
                key,
                format!(
                    "a parameter is a numeric key of one of the tables [{}] (e.g. boundary.delta, moduli.T)",
                    PARAMETER_TABLES.join("], [")
                ),
            ));
        }
        toml::from_str(&self.source).map_err(|e| self.key_error(key, e.to_string()))
    }

    fn key_error(&self, key: &str, reason: String) -> Error {
        Error::Scene {
            file: self.name.clone(),
            key: key.to_string(),
            reason,
        }
    }
}

/// The entry `part` of a table, or the element of index `part` of an array
/// (as in `spontaneous.around.0.cos`, the first `[[spontaneous.around]]`).
fn entry<'a>(at: &'a toml::Value, part: &str) -> Option<&'a toml::Value> {
    match at {
        toml::Value::Array(a) => part.parse::<usize>().ok().and_then(|i| a.get(i)),
        _ => at.get(part),
    }
}

/// [`entry`], mutable.
fn entry_mut<'a>(at: &'a mut toml::Value, part: &str) -> Option<&'a mut toml::Value> {
    match at {
        toml::Value::Array(a) => part.parse::<usize>().ok().and_then(move |i| a.get_mut(i)),
        _ => at.get_mut(part),
    }
}
