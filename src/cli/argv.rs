//! A command's line from its clap definition, and the options every command
//! takes ([`Global`]). A program that starts this one (the sweep runner, for
//! each point) builds a value of the command's `Args` struct and gets its
//! arguments from [`line`]: the flags come from the definition the parser
//! reads, never spelled a second time. `tests/command_line.rs` parses the
//! lines back to the same values.

use crate::error::{Error, Result};
use std::ffi::OsString;

/// The options of every command.
#[derive(clap::Args, serde::Serialize, Clone, Debug, PartialEq)]
pub struct Global {
    /// Refuse a job whose typical run time is estimated above HOURS (the
    /// estimate counts the mesh, the images and the samples; see
    /// docs/hostile-input.md).
    #[arg(
        long,
        global = true,
        value_name = "HOURS",
        default_value_t = 24.0,
        allow_hyphen_values = true
    )]
    pub max_hours: f64,
}

/// The whole line after the program's name: `global`'s options, the command
/// `name` and its arguments `args` (see [`argv`]).
pub fn line<A: clap::Args + serde::Serialize>(
    global: &Global,
    name: &str,
    args: &A,
) -> Result<Vec<OsString>> {
    let mut line = argv(global)?;
    line.push(name.into());
    line.extend(argv(args)?);
    Ok(line)
}

/// The arguments that parse back to `args`, a command's clap `Args` struct
/// whose serde field names are its clap ids: the positional fields in their
/// order, then each field that differs from its default, a `true` switch as
/// `--flag` and any other value as `--flag=VALUE` (so that a negative number
/// is never taken for a flag). A field that serializes to nothing (`None`) is
/// left out.
pub fn argv<A: clap::Args + serde::Serialize>(args: &A) -> Result<Vec<OsString>> {
    let mut definition = A::augment_args(clap::Command::new("command"));
    // the defaults of switches are set when the definition is built
    definition.build();
    let values = match toml::Value::try_from(args) {
        Ok(toml::Value::Table(t)) => t,
        Ok(_) => {
            return Err(Error::System(
                "a command's arguments are not a table".into(),
            ))
        }
        Err(e) => {
            return Err(Error::Argument(format!(
                "cannot pass the arguments on: {e}"
            )))
        }
    };
    let mut positional = vec![];
    let mut flags = vec![];
    for arg in definition.get_arguments() {
        let id = arg.get_id().as_str();
        let Some(value) = values.get(id) else {
            continue;
        };
        let text = scalar(id, value)?;
        if arg.is_positional() {
            positional.push((arg.get_index().unwrap_or(0), OsString::from(text)));
            continue;
        }
        if arg
            .get_default_values()
            .iter()
            .any(|d| d.to_str() == Some(&text))
        {
            continue;
        }
        let long = arg
            .get_long()
            .ok_or_else(|| Error::System(format!("the argument {id} has no long flag")))?;
        match arg.get_action() {
            clap::ArgAction::SetTrue if value.as_bool() == Some(true) => {
                flags.push(OsString::from(format!("--{long}")));
            }
            clap::ArgAction::SetTrue => {}
            _ => flags.push(OsString::from(format!("--{long}={text}"))),
        }
    }
    positional.sort_by_key(|(index, _)| *index);
    Ok(positional
        .into_iter()
        .map(|(_, v)| v)
        .chain(flags)
        .collect())
}

/// The value of a command's `Args` that the command line of its `positional`
/// arguments alone parses to: every other field at its default (or `None`),
/// the definition's requirements not checked (the caller sets what they ask).
pub fn defaults<A: clap::Args + clap::FromArgMatches>(
    positional: &[&std::ffi::OsStr],
) -> Result<A> {
    let definition = A::augment_args(clap::Command::new("command")).ignore_errors(true);
    let line = std::iter::once(std::ffi::OsStr::new("command")).chain(positional.iter().copied());
    let matches = definition
        .try_get_matches_from(line)
        .map_err(|e| Error::System(format!("the command's definition: {e}")))?;
    A::from_arg_matches(&matches)
        .map_err(|e| Error::System(format!("the command's definition: {e}")))
}

/// `value`, one field's value, as its argument's text (a float in its
/// shortest form that reads back to the same number).
fn scalar(id: &str, value: &toml::Value) -> Result<String> {
    match value {
        toml::Value::String(s) => Ok(s.clone()),
        toml::Value::Boolean(b) => Ok(b.to_string()),
        toml::Value::Integer(i) => Ok(i.to_string()),
        toml::Value::Float(f) => Ok(f.to_string()),
        _ => Err(Error::System(format!(
            "the argument {id} is not one value and cannot be passed on"
        ))),
    }
}
