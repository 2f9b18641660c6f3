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
//! Conventions: per unit on the plant rating, time in seconds, angles in radians inside the
//! library (degrees only at the command-line edge), dq frame rotating at ω0 = 2π f_nom with
//! `d` on the infinite-bus voltage, generator sign convention.
#![deny(missing_docs)]

pub mod bound;
pub mod conditions;
pub mod dip;
pub mod dq;
pub mod error;
pub mod ideal;
pub mod mono;
pub mod plant;
pub mod sweep;
pub mod table;

pub use error::{Error, Result};
