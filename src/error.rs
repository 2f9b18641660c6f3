//! Typed errors of the library.
//!
//! Two kinds, kept apart. An [`InputError`] is a file the user gave that cannot be used (a
//! trace, a conditions file, a rule pack): it names the file, the place in it (line, record,
//! byte, channel, key) and the fix, and has one `Display` for every reader. [`Error`] is
//! everything the library can fail with; its engine variants (conditions, settings, solver)
//! name the *library field* at fault (`v_max_pu`, `dtheta_rad`, the conditions-file key),
//! never a file and never a command-line flag: the binary maps fields to its flags.
//!
//! A failing compliance result is *not* an error (it is a verdict), and neither is "no
//! current-limiting phase" (it is a status). An optimisation that the solver did not solve
//! *is* an error ([`Error::Solver`]): its numbers are never reported.

use serde::Serialize;
use std::fmt;

/// Result alias used throughout the crate.
pub type Result<T> = std::result::Result<T, Error>;

/// Everything the library can fail with.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A declared test condition is out of its physical range.
    #[error("invalid test condition `{field}` = {}: {reason}", num(*.value))]
    Conditions {
        /// Library name of the offending field (`TestConditions` / conditions-file key).
        field: &'static str,
        /// The value given.
        value: f64,
        /// Why it is rejected and what range is accepted.
        reason: String,
    },
    /// The declared operating point has no steady state on this network.
    #[error("no steady state: {0}")]
    NoSteadyState(String),
    /// A bound, search or trace setting is out of range.
    #[error("invalid setting `{field}` = {}: {reason}", num(*.value))]
    Settings {
        /// Library name of the offending setting (a `BoundSettings`, `MonoSettings` or
        /// `MappingSpec` field).
        field: &'static str,
        /// The value given.
        value: f64,
        /// Why it is rejected and what range is accepted.
        reason: String,
    },
    /// An envelope parameter is out of range.
    #[error("invalid envelope parameter `{param}` = {}: {reason}", num(*.value))]
    Envelope {
        /// Library name of the parameter (`EnvelopeParams` field, or `t_end_s`, `dt_s`, `p`).
        param: &'static str,
        /// The value given.
        value: f64,
        /// Why it is rejected and what range is accepted.
        reason: String,
    },
    /// Clarabel did not solve the Phase-2 optimal-control problem.
    #[error("the Phase-2 OCP at I_max = {} pu was not solved: Clarabel status {status} after {iterations} iterations ({hint})", num(*.i_max_pu))]
    Solver {
        /// Current limit of the failed problem (pu); `inf` for the unconstrained problem.
        i_max_pu: f64,
        /// Clarabel's status, spelled as Clarabel spells it.
        status: String,
        /// Interior-point iterations taken.
        iterations: u32,
        /// What the status means and what to try (naming library settings).
        hint: String,
    },
    /// An input file could not be used (names the file, the place and the fix).
    #[error(transparent)]
    Input(#[from] InputError),
    /// A result could not be rendered (serialisation failure; a bug, never user input).
    #[error("cannot render the result: {0}")]
    Render(String),
    /// Clarabel rejected the problem data itself (a bug in the formulation, never user input).
    #[error("Clarabel rejected the problem: {0}")]
    SolverSetup(String),
}

/// Where in a file a problem is.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Location {
    /// 1-based text line.
    Line(usize),
    /// 1-based data record (sample) number.
    Record(usize),
    /// 0-based byte offset.
    Byte(u64),
    /// A named channel or field.
    Channel(String),
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Location::Line(n) => write!(f, "line {n}"),
            Location::Record(n) => write!(f, "record {n}"),
            Location::Byte(n) => write!(f, "byte {n}"),
            Location::Channel(c) => write!(f, "channel '{}'", sanitize(c)),
        }
    }
}

/// An input file that cannot be used: what, where, and how to fix it. Displayed as
/// `FILE: PLACE, key `KEY`: MESSAGE (fix: FIX)`, each part only when known.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct InputError {
    /// The file (as given by the user, or a built-in name).
    pub file: String,
    /// The place in the file, when there is one.
    pub location: Option<Location>,
    /// Dotted key path in a TOML document, e.g. `criteria[2].threshold.min.unit` (array
    /// indices from 0); empty when the error is not about a key.
    pub key: String,
    /// What is wrong.
    pub message: String,
    /// What to do about it.
    pub fix: String,
}

impl InputError {
    /// A new error for `file` at `location`.
    pub fn new(
        file: &str,
        location: Option<Location>,
        message: impl Into<String>,
        fix: impl Into<String>,
    ) -> Self {
        Self {
            file: file.to_string(),
            location,
            key: String::new(),
            message: message.into(),
            fix: fix.into(),
        }
    }

    /// The same error, about the key `key` of a TOML document.
    pub fn at_key(mut self, key: impl Into<String>) -> Self {
        self.key = key.into();
        self
    }

    /// The 1-based line, when the place is a line.
    pub fn line(&self) -> Option<usize> {
        match self.location {
            Some(Location::Line(n)) => Some(n),
            _ => None,
        }
    }
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", sanitize(&self.file))?;
        let mut sep = ": ";
        if let Some(l) = &self.location {
            write!(f, "{sep}{l}")?;
            sep = ", ";
        }
        if !self.key.is_empty() {
            write!(f, "{sep}key `{}`", sanitize(&self.key))?;
        }
        write!(f, ": {}", self.message)?;
        if !self.fix.is_empty() {
            write!(f, " (fix: {})", self.fix)?;
        }
        Ok(())
    }
}

impl std::error::Error for InputError {}

/// Result of a reader or loader.
pub type InputResult<T> = std::result::Result<T, InputError>;

/// A number as a message shows it: the shortest text that reads back to the same `f64`,
/// in exponent form outside [1e-4, 1e6) so that 1e308 is not 309 digits.
pub fn num(x: f64) -> String {
    if x == 0.0 || !x.is_finite() || (1e-4..1e6).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// Control characters in names and paths are shown escaped, so a hostile file name cannot
/// rewrite the terminal.
pub fn sanitize(s: &str) -> String {
    s.chars()
        .flat_map(|c| {
            if c.is_control() {
                c.escape_default().collect::<Vec<_>>()
            } else {
                vec![c]
            }
        })
        .collect()
}
