//! # gfmcheck
//!
//! Audits grid-forming (GFM) inverter phase-jump compliance tests against the physical bound
//! of M. A. Awal et al., *Quantifying Implicit Overload Mandates in Phase Jump Requirements
//! for Grid Forming Inverters* (the paper; equation labels below are its LaTeX labels).
//!
//! Data flows one way: test conditions → [`plant`] → [`dip`] (Proposition 1) and
//! [`ideal`] (frozen-voltage Phase 1) → [`bound`] (the Phase-2 OCP, eq. ocp) → [`mono`]
//! (I_max^mono, eq. Imono) → [`sweep`]. The bound solved by [`bound::compute`] is
//!
//! ```text
//! min_vc  ∫0^T |vc − vc_ref|² dt + w_T (i2(T) − i2_ss)ᵀ Q_T (i2(T) − i2_ss) + w_r ∫0^T |dvc/dt|² dt
//! s.t.    di2/dt = A_g i2 + (ωb/Lt)(vc − vg),  i2(0) = i2(t_lim),  |i2| ≤ I_max,  |vc| ≤ V_max
//! ```
//!
//! ```
//! use gfmcheck::{bound::BoundSettings, conditions::TestConditions, mono, plant::Plant};
//! // The paper's base case: −25°, SCR 3, X/R 6, L2 0.15 pu, P_pre 1 pu.
//! let plant = Plant::new(&TestConditions::new())?;
//! let dip = gfmcheck::dip::proposition1(&plant);
//! assert!((dip.gamma - 0.15 / (0.15 + 1.0 / 3.0)).abs() < 1e-12);
//! let coarse = BoundSettings { step_s: 2e-4, ..BoundSettings::default() };
//! let m = mono::search(&plant, &coarse, &mono::MonoSettings::default())?;
//! assert_eq!(m.status, mono::MonoStatus::Found);
//! // Bad conditions are errors, not numbers:
//! let mut bad = TestConditions::new();
//! bad.scr = 0.0;
//! assert!(Plant::new(&bad).is_err());
//! # Ok::<(), gfmcheck::Error>(())
//! ```
//!
//! Conventions: per unit on the plant rating, time in seconds, angles in radians inside the
//! library (degrees only at the command-line edge), dq frame rotating at ω0 = 2π f_nom with
//! `d` on the infinite-bus voltage, generator sign convention.
#![deny(missing_docs)]

pub mod audit;
pub mod bound;
pub mod check;
pub mod conditions;
pub mod declaration;
pub mod dip;
pub mod dq;
pub mod envelope;
pub mod equivalent;
pub mod error;
pub(crate) mod geometric;
pub mod ideal;
pub mod mapping;
pub mod measure;
pub mod mono;
pub mod numfmt;
pub mod plant;
pub mod report;
pub mod rules;
pub mod series;
pub mod sim;
pub mod sweep;
#[cfg(feature = "demo")]
pub mod synth;
pub(crate) mod toml_spans;
pub mod trace;
pub mod variation;
pub mod verdict;

pub use error::{Error, InputError, Location, Result};
