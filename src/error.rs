//! Typed errors of the library.
//!
//! Every failure the library can report is one variant here, carrying what went wrong and what
//! to do about it. A failing compliance result is *not* an error (it is a verdict), and neither
//! is "no current-limiting phase" (it is a status). An optimisation that the solver did not
//! solve *is* an error ([`Error::Solver`]): its numbers are never reported.

/// Result alias used throughout the crate.
pub type Result<T> = std::result::Result<T, Error>;

/// Everything the library can fail with.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A declared test condition is out of its physical range.
    #[error("invalid test condition `{field}` = {value}: {reason}")]
    Conditions {
        /// Name of the offending field, as spelled on the command line.
        field: &'static str,
        /// The value given.
        value: f64,
        /// Why it is rejected and what range is accepted.
        reason: String,
    },
    /// The declared operating point has no steady state on this network.
    #[error("no steady state: {0}")]
    NoSteadyState(String),
    /// A bound setting is out of range.
    #[error("invalid bound setting `{field}` = {value}: {reason}")]
    Settings {
        /// Name of the offending setting, as spelled on the command line.
        field: &'static str,
        /// The value given.
        value: f64,
        /// Why it is rejected and what range is accepted.
        reason: String,
    },
    /// Clarabel did not solve the Phase-2 optimal-control problem.
    #[error("the Phase-2 OCP at I_max = {i_max_pu} pu was not solved: Clarabel status {status} after {iterations} iterations ({hint})")]
    Solver {
        /// Current limit of the failed problem (pu); `inf` for the unconstrained problem.
        i_max_pu: f64,
        /// Clarabel's status, spelled as Clarabel spells it.
        status: String,
        /// Interior-point iterations taken.
        iterations: u32,
        /// What the status means and what to try.
        hint: String,
    },
    /// A trace file could not be read (names the file, the place and the fix).
    #[error(transparent)]
    Trace(#[from] crate::trace::TraceError),
    /// A rule pack could not be loaded (names the file, the key and the fix).
    #[error(transparent)]
    Rules(#[from] crate::rules::RulesError),
    /// A conditions file could not be read.
    #[error(transparent)]
    Declaration(#[from] crate::declaration::DeclarationError),
    /// A result could not be rendered (serialisation failure; a bug, never user input).
    #[error("cannot render the result: {0}")]
    Render(String),
    /// Clarabel rejected the problem data itself (a bug in the formulation, never user input).
    #[error("Clarabel rejected the problem: {0}")]
    SolverSetup(String),
}
