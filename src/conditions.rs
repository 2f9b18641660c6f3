//! Declared test conditions of a phase-jump test, validated.
//!
//! This module holds what the test specification declares: the jump, the test network (SCR,
//! X/R, the lumped transformer impedance L2/R2 and an optional LC filter) and the pre-disturbance
//! operating point with the point at which it is referenced. It checks ranges and converts
//! degrees to radians at this edge; it does not compute anything physical (see [`crate::plant`]).
//!
//! Per-unit on the plant rating; inductances as per-unit reactance at the nominal frequency
//! and capacitances as per-unit susceptance (paper sec. II). Sign convention: generator
//! (positive P and Q flow from the inverter towards the grid). The dq frame rotates at the
//! nominal angular frequency with its d axis on the infinite-bus voltage, |vg| = 1.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// Where a test's quantities are measured (a pack's `[test_network] measurement_point`, the
/// conditions' `[test] measurement_point`). gfmcheck's physics reads P and |i2| at the POI of
/// the paper's circuit; the other points are declared so a pack's case list can be checked.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum MeasurementPoint {
    /// Point of interconnection.
    Poi,
    /// Point of measurement.
    Pom,
    /// Grid entry point.
    Gep,
    /// Inverter (PGU) terminal.
    Terminal,
}

impl MeasurementPoint {
    /// The point as spelled in a pack or a conditions file.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Poi => "poi",
            Self::Pom => "pom",
            Self::Gep => "gep",
            Self::Terminal => "terminal",
        }
    }
}

/// Where the declared pre-disturbance P and Q are referenced. The paper states
/// `Q_pre = 0` without saying where; the answer moves with this choice.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum PqReference {
    /// At the point of interconnection (between L2 and the grid impedance). Default: grid
    /// codes declare and measure the operating point at the POI.
    Poi,
    /// At the infinite bus (the paper's simplified Proposition 1 holds exactly here).
    Grid,
    /// At the inverter terminal (the filter capacitor node).
    Terminal,
}

impl std::fmt::Display for PqReference {
    /// The value as the command line spells it.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Poi => "poi",
            Self::Grid => "grid",
            Self::Terminal => "terminal",
        })
    }
}

/// How the grid impedance follows from the SCR.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum GridImpedance {
    /// `Lg = 1/SCR`, `Rg = Lg/(X/R)`: the paper's convention (sec. II). Default.
    Reactance,
    /// `|Zg| = 1/SCR`, `Rg = Lg/(X/R)`: the short-circuit-power convention.
    Magnitude,
}

/// Optional inverter LC filter (paper eqs. di1, dvc), all per unit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LcFilter {
    /// Inverter-side choke reactance L1 (pu).
    pub l1_pu: f64,
    /// Inverter-side choke resistance R1 (pu).
    pub r1_pu: f64,
    /// Shunt capacitor susceptance Cf (pu).
    pub cf_pu: f64,
    /// Shunt capacitor series resistance Rf (pu).
    pub rf_pu: f64,
}

/// The declared conditions of one phase-jump test. Build with [`TestConditions::new`] (paper
/// base case) and the `with_*` setters, then [`TestConditions::validate`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TestConditions {
    /// Phase jump of the infinite bus (rad). Negative: the grid angle steps back.
    pub dtheta_rad: f64,
    /// Short-circuit ratio at the POI (> 0).
    pub scr: f64,
    /// X/R ratio of the grid impedance (> 0).
    pub xr: f64,
    /// Lumped MVT + GSU reactance L2 (pu, ≥ 0).
    pub l2_pu: f64,
    /// Lumped MVT + GSU resistance R2 (pu); `None` means `L2/(X/R)`.
    pub r2_pu: Option<f64>,
    /// Optional LC filter; `None`: the terminal is the inverter output.
    pub filter: Option<LcFilter>,
    /// Pre-disturbance active power (pu, generator convention).
    pub p_pre_pu: f64,
    /// Pre-disturbance reactive power (pu, generator convention: positive = export).
    pub q_pre_pu: f64,
    /// The inverter's effective source impedance (pu): the reactance behind which its
    /// internal voltage stays frozen over the first cycle after the jump (a virtual or
    /// physical coupling impedance). 0 (default): a stiff terminal, the paper's Proposition 1.
    /// Used only to predict the geometric dip (`check`'s cross-check and the start of the
    /// measured Phase-2 window), never by the bound, which stays the stiff-terminal frontier.
    pub source_x_pu: f64,
    /// Resistance of that source impedance (pu). Default 0.
    pub source_r_pu: f64,
    /// Where `p_pre_pu` is referenced.
    pub p_ref: PqReference,
    /// Where `q_pre_pu` is referenced (the paper's base case: P at the POI, Q = 0 at the
    /// infinite bus, the only operating point where the printed Proposition 1 is exact).
    pub q_ref: PqReference,
    /// SCR-to-impedance convention.
    pub zg: GridImpedance,
    /// Nominal frequency (Hz); the dq frame rotates at `2π f_nom`.
    pub f_nom_hz: f64,
}

impl Default for TestConditions {
    fn default() -> Self {
        Self::new()
    }
}

/// The opposing direction `−sign(Δθ)` of a phase jump: `+1` for a negative jump (P must
/// rise), `−1` for a positive one (P must fall). The opposing deviation of P is
/// `dir·(P − P_pre)`; its negative part is the non-opposing excursion, which for a negative
/// jump is the paper's dip below P_pre and for a positive one the rise above it.
pub fn opposing_sign(dtheta_rad: f64) -> f64 {
    if dtheta_rad < 0.0 {
        1.0
    } else {
        -1.0
    }
}

/// The non-opposing extreme of `values` for the opposing sign `dir`: the smallest value after
/// a negative jump (`dir = +1`), the largest after a positive one; not finite when `values`
/// is empty.
pub fn non_opposing_extreme(dir: f64, values: impl IntoIterator<Item = f64>) -> f64 {
    dir * values
        .into_iter()
        .map(|v| dir * v)
        .fold(f64::INFINITY, f64::min)
}

impl TestConditions {
    /// [`opposing_sign`] of this test's jump.
    pub fn opposing_sign(&self) -> f64 {
        opposing_sign(self.dtheta_rad)
    }

    /// The paper's base case (sec. VI-A): −25°, SCR 3, X/R 6, L2 0.15 pu, P_pre 1, Q_pre 0 at
    /// the POI, `Lg = 1/SCR`, 60 Hz, no LC filter.
    pub fn new() -> Self {
        Self {
            dtheta_rad: (-25.0f64).to_radians(),
            scr: 3.0,
            xr: 6.0,
            l2_pu: 0.15,
            r2_pu: None,
            filter: None,
            p_pre_pu: 1.0,
            q_pre_pu: 0.0,
            source_x_pu: 0.0,
            source_r_pu: 0.0,
            p_ref: PqReference::Poi,
            q_ref: PqReference::Poi,
            zg: GridImpedance::Reactance,
            f_nom_hz: 60.0,
        }
    }

    /// Both references at `r` (the `pq_ref` shorthand).
    pub fn with_pq_ref(mut self, r: PqReference) -> Self {
        self.p_ref = r;
        self.q_ref = r;
        self
    }

    /// The same test seen from behind the inverter's source impedance: `L2 + Xs`, `R2 + Rs`,
    /// no LC filter, the operating point unchanged. Its frozen-voltage response is the
    /// geometric dip of a source with that impedance. `None` when no impedance is declared.
    pub fn behind_source(&self) -> Option<Self> {
        if self.source_x_pu == 0.0 && self.source_r_pu == 0.0 {
            return None;
        }
        let mut c = self.clone();
        c.r2_pu = Some(self.r2_pu.unwrap_or(self.l2_pu / self.xr) + self.source_r_pu);
        c.l2_pu = self.l2_pu + self.source_x_pu;
        c.filter = None;
        c.source_x_pu = 0.0;
        c.source_r_pu = 0.0;
        Some(c)
    }

    /// Sets the jump from degrees (the only place degrees enter the library).
    pub fn with_dtheta_deg(mut self, dtheta_deg: f64) -> Self {
        self.dtheta_rad = dtheta_deg.to_radians();
        self
    }

    /// Checks every field's range; returns the conditions unchanged when they are valid.
    pub fn validate(self) -> Result<Self> {
        let bad = |field, value, reason: &str| Error::Conditions {
            field,
            value,
            reason: reason.to_string(),
        };
        let dtheta_deg = self.dtheta_rad.to_degrees();
        if !dtheta_deg.is_finite() || dtheta_deg.abs() >= 180.0 || dtheta_deg == 0.0 {
            return Err(bad(
                "dtheta_deg",
                dtheta_deg,
                "a phase jump must satisfy 0° < |Δθ| < 180° (in degrees)",
            ));
        }
        positive("scr", self.scr)?;
        positive("xr", self.xr)?;
        nonnegative("l2_pu", self.l2_pu)?;
        if let Some(r2) = self.r2_pu {
            nonnegative("r2_pu", r2)?;
        }
        if let Some(f) = &self.filter {
            positive("l1_pu", f.l1_pu)?;
            nonnegative("r1_pu", f.r1_pu)?;
            positive("cf_pu", f.cf_pu)?;
            nonnegative("rf_pu", f.rf_pu)?;
        }
        nonnegative("source_x_pu", self.source_x_pu)?;
        nonnegative("source_r_pu", self.source_r_pu)?;
        for (field, v) in [("p_pre_pu", self.p_pre_pu), ("q_pre_pu", self.q_pre_pu)] {
            if !v.is_finite() {
                return Err(bad(field, v, "must be a finite number of pu"));
            }
        }
        if !(1.0..=1000.0).contains(&self.f_nom_hz) {
            return Err(bad(
                "f_nom_hz",
                self.f_nom_hz,
                "the nominal frequency must be from 1 to 1000 Hz (50 or 60 on a grid, 16.7 or 25 \
                 on a railway, 400 on an aircraft)",
            ));
        }
        Ok(self)
    }
}

fn positive(field: &'static str, value: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(Error::Conditions {
            field,
            value,
            reason: "must be a finite number > 0".into(),
        })
    }
}

fn nonnegative(field: &'static str, value: f64) -> Result<()> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(Error::Conditions {
            field,
            value,
            reason: "must be a finite number ≥ 0".into(),
        })
    }
}
