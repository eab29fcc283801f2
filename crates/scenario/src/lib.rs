//! The scenario of one run (TOML, `version = 1`), in the study's own terms.
//!
//! Input comes in two stages: [`RawScenario`] is what the file says (every field optional
//! where the paper gives a default, unknown keys refused), and [`Scenario`] is the resolved,
//! checked scenario with every default written out. [`Scenario::to_toml`] writes the
//! resolved form, which reads back to the same scenario.
//!
//! Lengths of the domain are in bed diameters d; everything else is SI.

pub mod defaults;
pub mod flow;
mod intruders;
mod raw;
mod resolve;

pub use flow::{Chute, ControlledVelocity, Flow, FlowSpec, ProfileShape, WallDriven};
pub use intruders::{IntruderSpec, Placement};
pub use raw::{RawScenario, FORMAT_VERSION};
pub use resolve::{
    BedMaterial, Durations, EngineOptions, LidSpec, NormalModel, Sampling, Scenario,
    TangentialScheme,
};

use thiserror::Error;

/// A scenario that cannot run, with the field, the value and the reason.
#[derive(Debug, Error, PartialEq)]
pub enum ScenarioError {
    #[error("scenario is not valid TOML or has a wrong type: {0}")]
    Parse(String),
    /// As [`ScenarioError::Parse`], for a text segforce put together (a Python dict, a
    /// campaign's case): its syntax is segforce's, so only a key or a type can be wrong.
    #[error("scenario has an unknown key or a wrong type: {0}")]
    Generated(String),
    #[error("scenario field `{field}` = {value}: {reason}")]
    Invalid {
        field: String,
        value: String,
        reason: String,
    },
}

/// A number as a reader expects it in a message: plain where that is short, else in
/// scientific notation (1e-300, not three hundred zeros).
pub(crate) struct Number(pub f64);

impl std::fmt::Display for Number {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let v = self.0;
        if v == 0.0 || !v.is_finite() || (1e-4..1e7).contains(&v.abs()) {
            write!(f, "{v}")
        } else {
            write!(f, "{v:e}")
        }
    }
}

impl ScenarioError {
    pub(crate) fn invalid(
        field: &str,
        value: impl std::fmt::Display,
        reason: impl Into<String>,
    ) -> Self {
        ScenarioError::Invalid {
            field: shortened(field),
            value: shortened(&value.to_string()),
            reason: reason.into(),
        }
    }
}

/// `text` as a message quotes it: whole where it is short, else its start and its length
/// (a value of 100 MB given by mistake is not echoed back).
pub fn shortened(text: &str) -> String {
    cut(text, 60)
}

/// `text` whole up to twice `shown` bytes, else its first `shown` and its length.
fn cut(text: &str, shown: usize) -> String {
    if text.len() <= 2 * shown {
        return text.to_string();
    }
    let end = (0..=shown)
        .rev()
        .find(|&k| text.is_char_boundary(k))
        .unwrap_or(0);
    format!("{}… ({} bytes)", &text[..end], text.len())
}

/// The most bytes [`read_input`] takes from one file: a scenario is a few kilobytes, and a
/// campaign of 100,000 listed values a few megabytes.
pub const MAX_INPUT_BYTES: u64 = 64 << 20;

/// The text of a scenario or campaign file (or `base` file) at `path`, refused, with the
/// reason, beyond [`MAX_INPUT_BYTES`] (a `/dev/zero` given by mistake is not read to the
/// end of memory) or where it is not UTF-8.
pub fn read_input(path: &std::path::Path) -> std::io::Result<String> {
    use std::io::Read;
    let mut bytes = Vec::new();
    std::fs::File::open(path)?
        .take(MAX_INPUT_BYTES + 1)
        .read_to_end(&mut bytes)?;
    if bytes.len() as u64 > MAX_INPUT_BYTES {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!(
                "more than {} MiB: not a scenario or campaign file, which is text of a few \
                 kilobytes",
                MAX_INPUT_BYTES >> 20
            ),
        ));
    }
    String::from_utf8(bytes).map_err(|_| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            "not UTF-8 text: not a scenario or campaign file",
        )
    })
}

/// The unit of each scenario key's value, as a table's column of it carries (`d`: bed
/// diameters; `1`: dimensionless).
pub const KEY_UNITS: [(&str, &str); 50] = [
    ("version", "1"),
    ("seed", "1"),
    ("bed.diameter", "m"),
    ("bed.density", "kg/m^3"),
    ("bed.polydispersity", "1"),
    ("bed.youngs_modulus", "Pa"),
    ("bed.poisson_ratio", "1"),
    ("bed.restitution", "1"),
    ("bed.friction", "1"),
    ("domain.length", "d"),
    ("domain.width", "d"),
    ("domain.depth", "d"),
    ("flow.type", "1"),
    ("flow.overburden_pressure", "Pa"),
    ("flow.shear_rate", "1/s"),
    ("flow.normalized_curvature", "1"),
    ("flow.profile", "1"),
    ("flow.exponent", "1"),
    ("flow.length", "d"),
    ("flow.stabilizing_coefficient", "N s/m"),
    ("flow.gravity", "m/s^2"),
    ("flow.angle", "deg"),
    ("lid.mass", "kg/m^2"),
    ("lid.damping", "Pa s/m"),
    ("intruder.size_ratio", "1"),
    ("intruder.density_ratio", "1"),
    ("intruder.spring_stiffness", "N/m"),
    ("intruder.tether_height", "1"),
    ("intruder.count", "1"),
    ("intruder.tether_heights", "1"),
    ("intruder.min_separation", "d"),
    ("time.time_step", "s"),
    ("time.settling", "s"),
    ("time.shear_ramp", "s"),
    ("time.transient", "s"),
    ("time.averaging", "s"),
    ("time.target_error", "N"),
    ("time.max_averaging", "s"),
    ("sampling.intruder_interval", "s"),
    ("sampling.profile_interval", "s"),
    ("sampling.bin_width", "d"),
    ("sampling.snapshot_interval", "s"),
    ("sampling.checkpoint_interval", "s"),
    ("engine.skin", "d"),
    ("engine.tangential_scheme", "1"),
    ("engine.normal_model", "1"),
    ("engine.characteristic_velocity", "m/s"),
    ("engine.threads", "1"),
    ("engine.max_overlap_fraction", "1"),
    ("engine.max_rayleigh_fraction", "1"),
];

/// The unit of the scenario key `key` ([`KEY_UNITS`]); empty for a key it does not list.
pub fn unit_of(key: &str) -> &'static str {
    KEY_UNITS
        .iter()
        .find(|(k, _)| *k == key)
        .map_or("", |(_, unit)| unit)
}

/// Reads and resolves a scenario from TOML text a user wrote: a parser's error names the key
/// and its line.
pub fn parse(text: &str) -> Result<Scenario, ScenarioError> {
    let raw: RawScenario =
        toml::from_str(text).map_err(|e| ScenarioError::Parse(one_line(&e, text, true)))?;
    raw.resolve()
}

/// As [`parse`], for a text segforce put together (a file with `--set` applied, a campaign's
/// case, a Python dict): its lines are not the user's, so an error names the key alone.
pub fn parse_generated(text: &str) -> Result<Scenario, ScenarioError> {
    let raw: RawScenario =
        toml::from_str(text).map_err(|e| ScenarioError::Generated(one_line(&e, text, false)))?;
    raw.resolve()
}

/// The scenario text `text` with the key `key` (dotted: `flow.overburden_pressure`, `seed`)
/// set to `value`, a TOML value (`1000`, `"chute"`, `[0.3, 0.5]`; a bare word is taken as a
/// string). The text is checked only when it is parsed: an unknown key or a wrong value is
/// refused there as in a file, naming it.
pub fn with_override(text: &str, key: &str, value: &str) -> Result<String, ScenarioError> {
    let mut table: toml::Table =
        toml::from_str(text).map_err(|e| ScenarioError::Parse(one_line(&e, text, true)))?;
    let value: toml::Value = match toml::from_str::<toml::Table>(&format!("v = {value}")) {
        Ok(mut t) => t.remove("v").expect("the key just parsed"),
        Err(_) => toml::Value::String(value.to_string()),
    };
    let path: Vec<&str> = key.split('.').collect();
    if path.iter().any(|part| part.is_empty()) {
        return Err(ScenarioError::invalid(
            key,
            &value,
            "not a scenario key: name it as in the file, `table.field` (e.g. `flow.gravity`)",
        ));
    }
    let (last, tables) = path.split_last().expect("split gives one part at least");
    let mut here = &mut table;
    for (depth, part) in tables.iter().enumerate() {
        let entry = here
            .entry(part.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        here = entry.as_table_mut().ok_or_else(|| {
            ScenarioError::invalid(
                key,
                &value,
                format!("`{}` is a value, not a table", path[..=depth].join(".")),
            )
        })?;
    }
    here.insert(last.to_string(), value);
    Ok(toml::to_string(&table).expect("a TOML table writes"))
}

/// toml's message on one line, with the dotted key it is about (`flow.shear_rate`) where
/// its place in `text` shows one, and that place's line where `with_line`.
fn one_line(e: &toml::de::Error, text: &str, with_line: bool) -> String {
    // A parser's message may quote the value (an unknown variant of a megabyte).
    let message = cut(&e.message().trim().replace('\n', " "), 300);
    let Some(span) = e.span() else {
        return message;
    };
    let start = span.start.min(text.len());
    let line = text[..start].matches('\n').count() + 1;
    match (key_at(text, start), with_line) {
        (Some(key), true) => format!("`{key}` (line {line}): {message}"),
        (Some(key), false) => format!("`{key}`: {message}"),
        (None, true) => format!("line {line}: {message}"),
        (None, false) => message,
    }
}

/// The dotted key whose line holds byte `at` of the TOML `text` (or, in a value written over
/// several lines, the last key before it), under the table header before it.
fn key_at(text: &str, at: usize) -> Option<String> {
    let line_end = text[at..].find('\n').map_or(text.len(), |k| at + k);
    let lines: Vec<&str> = text[..line_end].lines().collect();
    let name = |s: &str| {
        let s = s.trim().trim_matches('"');
        (!s.is_empty()
            && s.chars()
                .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.')))
        .then(|| s.to_string())
    };
    let header = |line: &str| {
        let t = line.trim();
        t.starts_with('[')
            .then(|| name(t.trim_start_matches('[').split(']').next().unwrap_or("")))
            .flatten()
    };
    let here = lines.last().copied().unwrap_or("");
    if let Some(table) = header(here) {
        return Some(table);
    }
    let key_line = lines
        .iter()
        .rposition(|l| header(l).is_none() && l.contains('='))?;
    let key = name(lines[key_line].split('=').next().unwrap_or(""))?;
    let table = lines[..key_line].iter().rev().find_map(|l| header(l));
    Some(match table {
        Some(table) => format!("{table}.{key}"),
        None => key,
    })
}
