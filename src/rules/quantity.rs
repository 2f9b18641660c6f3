//! Numbers with units in a pack: [`Unit`], [`Quantity`], [`Threshold`] and plain [`Range`]s.
//! Conversion of `cycle` needs the test's nominal frequency and happens where a test is known.

use super::*;

/// Unit of a [`Quantity`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Unit {
    /// Per unit on the pack's power base.
    Pu,
    /// Per unit per degree of `|Δθ|`: the threshold is `value·|Δθ|` pu.
    PuPerDeg,
    /// Degrees (reserved: no v1 metric takes an angle threshold).
    Deg,
    /// Seconds.
    S,
    /// Milliseconds.
    Ms,
    /// Cycles of the test's nominal frequency (`1/f_nom` s).
    Cycle,
    /// Dimensionless.
    Ratio,
}

impl Unit {
    /// The unit as spelled in a pack.
    pub fn as_str(self) -> &'static str {
        match self {
            Unit::Pu => "pu",
            Unit::PuPerDeg => "pu_per_deg",
            Unit::Deg => "deg",
            Unit::S => "s",
            Unit::Ms => "ms",
            Unit::Cycle => "cycle",
            Unit::Ratio => "ratio",
        }
    }

    pub(super) fn is_time(self) -> bool {
        matches!(self, Unit::S | Unit::Ms | Unit::Cycle)
    }
}

/// A number with its unit, `{ value = 0.02, unit = "pu_per_deg" }`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Quantity {
    /// The number, in `unit`.
    pub value: f64,
    /// Its unit.
    pub unit: Unit,
}

impl Quantity {
    /// The value in seconds (for time units, with `cycle = 1/f_nom_hz`); `None` otherwise.
    pub fn seconds(&self, f_nom_hz: f64) -> Option<f64> {
        match self.unit {
            Unit::S => Some(self.value),
            Unit::Ms => Some(self.value * 1e-3),
            Unit::Cycle => Some(self.value / f_nom_hz),
            _ => None,
        }
    }
}

/// Acceptance bounds of a criterion, `{ min = Quantity, max = Quantity }` (either or both,
/// inclusive).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Threshold {
    /// The value must be ≥ this.
    pub min: Option<Quantity>,
    /// The value must be ≤ this.
    pub max: Option<Quantity>,
}

/// An inclusive range of plain numbers, `{ min = a, max = b }` (either may be absent).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Range {
    /// Lower end (inclusive); absent: unbounded.
    pub min: Option<f64>,
    /// Upper end (inclusive); absent: unbounded.
    pub max: Option<f64>,
}

impl Range {
    /// `x` lies in the range (with a 1e-9 relative guard).
    pub fn contains(&self, x: f64) -> bool {
        self.min.is_none_or(|a| x >= a - GUARD * a.abs().max(1.0))
            && self.max.is_none_or(|b| x <= b + GUARD * b.abs().max(1.0))
    }

    pub(super) fn text(&self) -> String {
        let lo = self.min.map_or("−∞".to_string(), num);
        let hi = self.max.map_or("∞".to_string(), num);
        format!("[{lo}, {hi}]")
    }
}
