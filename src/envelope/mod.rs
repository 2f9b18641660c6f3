//! RTE DyCoV grid-forming phase-jump envelope: the nominal active-power response to a grid
//! phase jump and the band `[P_down, P_up]` around it.
//!
//! What it does: for a GFM unit described by its swing-equation parameters (damping `D`,
//! inertia `H`, effective reactance `Xeff`) on a grid of short-circuit ratio `SCR`, it computes
//! the nominal response `P_PCC(t)` to a grid phase jump `Δθ` at `te`, and the envelope built
//! from it the way RTE's DyCoV tool does (reference note `envelopes-rte-dycov.md` §1): the min
//! and max of five curves (nominal, the `(D·r, H/r)` pairs for `r` = RatioMin and RatioMax, and
//! two margin curves), widened by a time tunnel, offset by `P0` with the sign of `Δθ` and
//! clipped. [`check()`] then compares a measured trace with the band, using **gfmcheck's own**
//! pass rule: DyCoV defines none (note §4).
//!
//! Two modes ([`Compat`]):
//! - [`Compat::Physical`] (default) is the physically consistent form. Every correction of
//!   DyCoV is listed on that variant.
//! - [`Compat::Dycov0d1f7f26`] reproduces DyCoV at commit `0d1f7f26`, quirks included. It
//!   matches DyCoV's test resource `Underdamped_PhaseJump_DeltaP_event.csv` to 1e-3 on every
//!   row (note §2; see `tests/envelope.rs`) and `PhaseJump_S_VolAngStep1_OC2.csv` to its
//!   printed precision (`tests/rte_versions.rs`).
//! - [`Compat::DycovB7576cb0`] reproduces DyCoV at commit `b7576cb0` on that version's
//!   `Overdamped_PhaseJump_DeltaP_event.csv`, to its printed precision. No "DyCoV-compatible"
//!   claim is made for any other DyCoV version (note §5 lists how later versions differ).
//!
//! What it does not do: it does not run DyCoV's hybrid mode (two D/H pairs, note §1,
//! "Production timing"), read Producer.ini or PCS files, derive `Δθ` from a PCS expression
//! such as `0.3(Xeff + Xgrid)` (note §3: the caller passes the angle), model the other GFM
//! tests (RoCoF, SCR jump, amplitude step), or plot anything. It is a small-signal envelope:
//! it gives no verdict on current limiting (see [`crate::bound`] for that).
//!
//! ```
//! use gfmcheck::envelope::{self, Compat, EnvelopeParams};
//! // D 200, H 10 s, Xeff 0.06 pu, SCR 10 (X = 0.16 pu); an RTE-IGFM1-style jump of
//! // −0.3·X rad, so ppk = |Δθ|·U0·Ugr/X = 0.3 pu (note §3).
//! let p = EnvelopeParams {
//!     d: 200.0, h_s: 10.0, xeff_pu: 0.06, scr: 10.0, dtheta_rad: -0.3 * 0.16,
//!     p0_pu: 0.5, ratio_min: 0.9, ratio_max: 1.1, margin_high: 0.5, margin_low: 0.5,
//!     tunnel_pn_pu: 0.02, tunnel_variation: 0.05, p_min_pu: -1.0, p_max_pu: 1.0,
//!     event_time_s: 0.2, emt_delay_s: 0.02, wb_rad_s: envelope::DYCOV_WB_RAD_S,
//!     u0_pu: envelope::DEFAULT_U0_PU, ugr_pu: envelope::DEFAULT_UGR_PU,
//! };
//! let env = envelope::compute(&p, 1.0, 0.005, Compat::Physical)?;
//! // A negative jump makes P rise: P0 + ppk at te + EMT delay = 0.22 s, flat before.
//! let k = env.time_s.iter().position(|&t| t >= 0.22 - 1e-9).unwrap();
//! assert!((env.p_pcc_pu[k - 1] - 0.5).abs() < 1e-12);
//! assert!((env.p_pcc_pu[k] - 0.8).abs() < 1e-9);
//! let start = envelope::default_check_start_s(&p);
//! let verdict = envelope::check(&env, &env.time_s, &env.p_pcc_pu, start, 0.0)?;
//! assert!(verdict.pass);
//! # Ok::<(), gfmcheck::Error>(())
//! ```

mod check;
mod forms;

use crate::error::{Error, Result};
use crate::numfmt::tidy;
pub use check::{check, default_check_start_s, EnvelopeCheck};
use forms::*;
use serde::{Deserialize, Serialize};

/// Base angular frequency DyCoV uses for RTE (rad/s): `Wb = 314` in PCS_RTE-IGFM1 and in the
/// test resource (note §2, §3). It is 314 exactly, not 2π·50 = 314.159…
pub const DYCOV_WB_RAD_S: f64 = 314.0;
/// Default converter-voltage magnitude `U0` (pu), as in DyCoV's tests (note §2).
pub const DEFAULT_U0_PU: f64 = 1.0;
/// Default grid-voltage magnitude `Ugr` (pu), as in DyCoV's tests and PCS (note §2, §3).
pub const DEFAULT_UGR_PU: f64 = 1.0;
/// DyCoV's EMT delay (s): `emt_delay` in Producer.ini, `EMT_DELAY_S` in constants (note §1, §5).
pub const DYCOV_EMT_DELAY_S: f64 = 0.02;
/// Delay of the margin curves (s), DyCoV's `*_DELAY_S` (note §1 curves 4–5, §5).
pub const MARGIN_DELAY_S: f64 = 0.01;
/// Start offset of the time tunnel (s), DyCoV's `TIME_TUNNEL_START_OFFSET` (note §1, §5).
pub const TUNNEL_START_OFFSET_S: f64 = 0.02;
/// Time constant of the time tunnel (s), DyCoV's `TIME_TUNNEL_EXP_TAU` (note §1, §5).
pub const TUNNEL_TAU_S: f64 = 0.3;
/// Largest time axis [`compute`] builds (samples; 10 s at 10 µs): a finer `dt` is rejected, not
/// allocated, so that the rendered table (≈ 150 bytes a sample in JSON) stays within ~150 MB.
pub const MAX_SAMPLES: usize = 1_000_000;

/// Relative guard on time comparisons (a fraction of `dt`), so that e.g. the sample at
/// 40·0.005 s counts as "at te = 0.2 s" whatever the rounding of `40·dt`.
const TIME_GUARD: f64 = 1e-9;
/// In compat mode, `wd/wn` below this uses the critically damped limit instead of DyCoV's
/// overdamped formula, which divides by `b − a = −2 wd`.
const COMPAT_CRITICAL_WD: f64 = 1e-6;

/// Inputs of the envelope, per unit on the plant rating (`Snom`), angles in radians, time in
/// seconds. Names follow DyCoV's `[GFM Parameters]` and PCS keys (note §1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EnvelopeParams {
    /// Damping constant `D` (pu power per pu frequency), ≥ 0.
    pub d: f64,
    /// Inertia constant `H` (s), > 0.
    pub h_s: f64,
    /// Effective reactance of the unit `Xeff` (pu), ≥ 0.
    pub xeff_pu: f64,
    /// Short-circuit ratio of the grid; `Xgrid = 1/SCR`. > 0.
    pub scr: f64,
    /// Grid phase jump `Δθ` (rad), non-zero, `|Δθ| ≤ π`. The command line takes degrees.
    /// A positive jump makes the active power drop first, a negative one makes it rise
    /// (note §1, "Sign, P0, clipping").
    pub dtheta_rad: f64,
    /// Pre-event active power `P0` (pu), within `[p_min_pu, p_max_pu]`.
    pub p0_pu: f64,
    /// `RatioMin`: the curve with `(D·RatioMin, H/RatioMin)` bounds the band. > 0.
    pub ratio_min: f64,
    /// `RatioMax`: the curve with `(D·RatioMax, H/RatioMax)` bounds the band. > 0.
    pub ratio_max: f64,
    /// `MarginHigh` (fraction), ≥ 0.
    pub margin_high: f64,
    /// `MarginLow` (fraction), ≥ 0.
    pub margin_low: f64,
    /// `FinalAllowedTunnelPn` (pu), ≥ 0.
    pub tunnel_pn_pu: f64,
    /// `FinalAllowedTunnelVariation` (fraction of the peak power step), ≥ 0.
    pub tunnel_variation: f64,
    /// Lower power limit `Pmin` (pu), e.g. `p_min_injection/Snom`.
    pub p_min_pu: f64,
    /// Upper power limit `Pmax` (pu), > `p_min_pu`.
    pub p_max_pu: f64,
    /// Event time `te` (s), ≥ 0 (the time axis starts at 0 s).
    pub event_time_s: f64,
    /// EMT delay (s), ≥ 0; 0 is DyCoV's RMS mode (`EMT = False`), DyCoV uses
    /// [`DYCOV_EMT_DELAY_S`] in EMT mode.
    pub emt_delay_s: f64,
    /// Base angular frequency `Wb` (rad/s), > 0; DyCoV/RTE use [`DYCOV_WB_RAD_S`].
    pub wb_rad_s: f64,
    /// Converter voltage `U0` (pu), > 0; default [`DEFAULT_U0_PU`].
    pub u0_pu: f64,
    /// Grid voltage `Ugr` (pu), > 0; default [`DEFAULT_UGR_PU`].
    pub ugr_pu: f64,
}

impl EnvelopeParams {
    /// Checks every field; the error names the field (its library name).
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &'static str, value: f64, reason: &str| -> Result<()> {
            Err(Error::Envelope {
                param: field,
                value,
                reason: reason.to_string(),
            })
        };
        let finite = [
            ("d", self.d),
            ("h_s", self.h_s),
            ("xeff_pu", self.xeff_pu),
            ("scr", self.scr),
            ("dtheta_rad", self.dtheta_rad),
            ("p0_pu", self.p0_pu),
            ("ratio_min", self.ratio_min),
            ("ratio_max", self.ratio_max),
            ("margin_high", self.margin_high),
            ("margin_low", self.margin_low),
            ("tunnel_pn_pu", self.tunnel_pn_pu),
            ("tunnel_variation", self.tunnel_variation),
            ("p_min_pu", self.p_min_pu),
            ("p_max_pu", self.p_max_pu),
            ("event_time_s", self.event_time_s),
            ("emt_delay_s", self.emt_delay_s),
            ("wb_rad_s", self.wb_rad_s),
            ("u0_pu", self.u0_pu),
            ("ugr_pu", self.ugr_pu),
        ];
        for (field, value) in finite {
            if !value.is_finite() {
                return bad(field, value, "must be a finite number");
            }
        }
        let positive = [
            ("h_s", self.h_s, "the inertia constant H must be > 0 s"),
            ("scr", self.scr, "the short-circuit ratio must be > 0"),
            (
                "ratio_min",
                self.ratio_min,
                "must be > 0 (it scales D and divides H)",
            ),
            (
                "ratio_max",
                self.ratio_max,
                "must be > 0 (it scales D and divides H)",
            ),
            (
                "wb_rad_s",
                self.wb_rad_s,
                "the base angular frequency must be > 0 rad/s",
            ),
            ("u0_pu", self.u0_pu, "the converter voltage must be > 0 pu"),
            ("ugr_pu", self.ugr_pu, "the grid voltage must be > 0 pu"),
        ];
        for (field, value, reason) in positive {
            if value <= 0.0 {
                return bad(field, value, reason);
            }
        }
        let non_negative = [
            ("d", self.d, "the damping constant D must be ≥ 0"),
            (
                "xeff_pu",
                self.xeff_pu,
                "the effective reactance must be ≥ 0 pu",
            ),
            ("margin_high", self.margin_high, "must be ≥ 0"),
            ("margin_low", self.margin_low, "must be ≥ 0"),
            ("tunnel_pn_pu", self.tunnel_pn_pu, "must be ≥ 0 pu"),
            ("tunnel_variation", self.tunnel_variation, "must be ≥ 0"),
            (
                "event_time_s",
                self.event_time_s,
                "must be ≥ 0 s (the time axis starts at 0 s)",
            ),
            (
                "emt_delay_s",
                self.emt_delay_s,
                "must be ≥ 0 s (0 = RMS, no delay)",
            ),
        ];
        for (field, value, reason) in non_negative {
            if value < 0.0 {
                return bad(field, value, reason);
            }
        }
        if self.dtheta_rad == 0.0 || self.dtheta_rad.abs() > std::f64::consts::PI {
            return bad(
                "dtheta_deg",
                self.dtheta_rad.to_degrees(),
                "the phase jump must be non-zero and within ±180° (in degrees)",
            );
        }
        if self.p_max_pu <= self.p_min_pu {
            return Err(Error::Envelope {
                param: "p_max_pu",
                value: self.p_max_pu,
                reason: format!("must be > p-min = {}", self.p_min_pu),
            });
        }
        if self.p0_pu < self.p_min_pu || self.p0_pu > self.p_max_pu {
            return Err(Error::Envelope {
                param: "p0_pu",
                value: self.p0_pu,
                reason: format!(
                    "the pre-event power must lie within [p-min, p-max] = [{}, {}]",
                    self.p_min_pu, self.p_max_pu
                ),
            });
        }
        Ok(())
    }

    /// Total reactance `X = Xeff + 1/SCR` (pu).
    pub fn x_total_pu(&self) -> f64 {
        self.xeff_pu + 1.0 / self.scr
    }

    /// Peak power step `ppk = |Δθ|·U0·Ugr/X` (pu), the jump of `P_PCC` at the event.
    pub fn p_peak_pu(&self) -> f64 {
        self.dtheta_rad.abs() * self.u0_pu * self.ugr_pu / self.x_total_pu()
    }

    /// Static tunnel `tv = max(FinalAllowedTunnelPn, FinalAllowedTunnelVariation·ppk)` (pu).
    pub fn tunnel_pu(&self) -> f64 {
        self.tunnel_pn_pu
            .max(self.tunnel_variation * self.p_peak_pu())
    }
}

/// Which semantics [`compute`] follows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Compat {
    /// Physically consistent form (default). Corrections of DyCoV 0d1f7f26 (note §1):
    /// 1. Time is measured from the event, `τ = t − te` (DyCoV evaluates at absolute `t`, so
    ///    a non-zero `te` shows the te = 0 response cut at `te`).
    /// 2. Underdamped response `e^{−sτ}[cos(ωd τ) + (s/ωd) sin(ωd τ)]`, the solution of the
    ///    swing equation with zero initial slope (DyCoV has `(s − 1)/ωd`).
    /// 3. `eps = 1` uses the critically damped limit `e^{−sτ}(1 + sτ)`; the overdamped and
    ///    underdamped forms are evaluated so that they are continuous there (DyCoV divides by
    ///    zero), and `eps = 1` takes the overdamped margin family, as DyCoV's comment intends
    ///    (its code sends `eps = 1` to the underdamped branch).
    /// 4. Overdamped "min" margin curve `(1 − MarginLow)·ΔP` (DyCoV: `1 + MarginLow`), and
    ///    overdamped "max" margin curve `(1 + MarginHigh)·ΔP` delayed (DyCoV: `MarginHigh·ΔP`,
    ///    which lies below the nominal curve, unlike its underdamped counterpart
    ///    `(1 + MarginHigh)·ppk·e^{−sτ}`).
    /// 5. The time tunnel runs on `τ` and is never negative:
    ///    `tv·max(0, 1 − e^{(0.02 − τ)/0.3})` (DyCoV's is negative for `t < 0.02 s` and then
    ///    narrows the band inside the min/max of the curves).
    /// 6. Both bounds are clipped to `[Pmin, Pmax]` and ordered sample by sample (DyCoV clips
    ///    one of them to `±(1 − tv)`, which depends on the sign of `Δθ` and can exclude the
    ///    pre-event operating point, then swaps them by their last sample).
    /// 7. Delays (EMT and the 10 ms margin delay) are exact time shifts on any grid
    ///    (DyCoV shifts by `max(1, int(τ/dt))` samples, so one sample even when the delay is 0
    ///    or shorter than `dt`).
    ///
    /// Kept as in DyCoV: the `(D·r, H/r)` ratio pairs (a3044557 uses `H·r`, note §5), each
    /// pair's own `eps` for its regime, the nominal `eps` for the margin family, the margin
    /// heads (0, except the underdamped "max" curve which holds `(1 + MarginHigh)·ppk`), the
    /// static tunnel `tv`, and the clip of `P_PCC` to `[Pmin, Pmax]`.
    #[default]
    #[cfg_attr(feature = "cli", value(name = "physical"))]
    #[serde(rename(deserialize = "physical"))]
    Physical,
    /// DyCoV at commit `0d1f7f26` exactly, quirks included (note §1, §5): absolute time, the
    /// `(s − 1)/ωd` term, sample shifts of `max(1, int(τ/dt))`, `(1 + MarginLow)·ΔP` and
    /// `MarginHigh·ΔP` overdamped margins, the `±(1 − tv)` clip of one bound, the swap on the
    /// last sample, the fixed 10 ms margin delay and tunnel constants. Departures, all where
    /// DyCoV has no usable answer: at `eps = 1` DyCoV's code takes its underdamped branch (the
    /// test is `eps > 1`) with `ωd = 0` and divides by zero; `sin(ωd t)/ωd` is replaced by its
    /// limit `t`. Just above 1 (`ωd/ωn < 1e-6`) its overdamped formula (`A = 1/(b − a)`)
    /// loses all precision and its critically damped limit `e^{−st}(1 + st)` is used. Time
    /// comparisons (`t < te`, `int(τ/dt)`) carry a 1e-9·dt guard against rounding. The EMT
    /// delay is the parameter `emt_delay_s` (DyCoV hard-codes 0.02 s; 0 means `EMT = False`).
    #[cfg_attr(feature = "cli", value(name = "dycov-0d1f7f26"))]
    #[serde(rename(deserialize = "dycov-0d1f7f26"))]
    Dycov0d1f7f26,
    /// DyCoV at commit `b7576cb0`: as `dycov-0d1f7f26` but for the two changes that version's
    /// own resource (`Overdamped_PhaseJump_DeltaP_event.csv` @b7576cb0) shows: the ratio pairs
    /// are `(D·r, H·r)` (not `H/r`), and a delay of τ is `int(τ/dt) + 1` samples (not
    /// `max(1, int(τ/dt))`). Verified on that overdamped resource only: the underdamped form,
    /// the clips and the swap are taken as at `0d1f7f26`, which no resource of this version
    /// exercises.
    #[cfg_attr(feature = "cli", value(name = "dycov-b7576cb0"))]
    #[serde(rename(deserialize = "dycov-b7576cb0"))]
    DycovB7576cb0,
}

impl Compat {
    /// The name used on the command line (`physical`, `dycov-0d1f7f26`).
    pub fn as_str(self) -> &'static str {
        match self {
            Compat::Physical => "physical",
            Compat::Dycov0d1f7f26 => "dycov-0d1f7f26",
            Compat::DycovB7576cb0 => "dycov-b7576cb0",
        }
    }
}

impl std::fmt::Display for Compat {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for Compat {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "physical" => Ok(Compat::Physical),
            "dycov-0d1f7f26" | "0d1f7f26" => Ok(Compat::Dycov0d1f7f26),
            "dycov-b7576cb0" | "b7576cb0" => Ok(Compat::DycovB7576cb0),
            other => Err(format!(
                "unknown compat mode '{other}': use 'physical', 'dycov-0d1f7f26' or 'dycov-b7576cb0'"
            )),
        }
    }
}

/// Damping regime of a (D, H) pair.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Regime {
    /// `eps < 1`: oscillating response.
    Underdamped,
    /// `eps = 1` exactly.
    Critical,
    /// `eps > 1`.
    Overdamped,
}

impl Regime {
    fn of(eps: f64) -> Regime {
        if eps < 1.0 {
            Regime::Underdamped
        } else if eps == 1.0 {
            Regime::Critical
        } else {
            Regime::Overdamped
        }
    }
}

/// Derived quantities of an envelope (note §1, "Common terms").
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EnvelopeSummary {
    /// Total reactance `X = Xeff + 1/SCR` (pu).
    pub x_pu: f64,
    /// Damping ratio `eps = D/2·sqrt(X/(2 H Wb U0 Ugr))` of the nominal pair.
    pub epsilon: f64,
    /// `eps` of the `(D·RatioMin, H/RatioMin)` pair.
    pub epsilon_ratio_min: f64,
    /// `eps` of the `(D·RatioMax, H/RatioMax)` pair.
    pub epsilon_ratio_max: f64,
    /// Natural angular frequency `wn = sqrt(Wb U0 Ugr/(2 H X))` (rad/s).
    pub omega_n_rad_s: f64,
    /// Decay rate `s = eps·wn = D/(4H)` (1/s).
    pub sigma_per_s: f64,
    /// Peak power step `ppk = |Δθ| U0 Ugr/X` (pu).
    pub p_peak_pu: f64,
    /// Static tunnel `tv` (pu).
    pub tunnel_pu: f64,
    /// Regime of the nominal pair. It also picks the margin-curve family: `eps > 1` gives the
    /// overdamped margins in compat mode (DyCoV's test), `eps ≥ 1` in physical mode (DyCoV's
    /// comment: "critically damped systems are grouped with overdamped").
    pub regime: Regime,
}

/// The envelope on a uniform time axis `t_i = i·dt`, `0 ≤ t_i ≤ t_end`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Envelope {
    /// Time axis (s), absolute (the event is at `event_time_s` on this axis).
    pub time_s: Vec<f64>,
    /// Nominal active power at the PCC (pu).
    pub p_pcc_pu: Vec<f64>,
    /// Lower bound of the band (pu).
    pub p_down_pu: Vec<f64>,
    /// Upper bound of the band (pu).
    pub p_up_pu: Vec<f64>,
    /// Semantics used.
    pub compat: Compat,
    /// Derived quantities.
    pub summary: EnvelopeSummary,
}

impl Envelope {
    /// CSV text with header `time_s,p_pcc_pu,p_down_pu,p_up_pu`, one row per sample, numbers
    /// [`crate::numfmt::tidy`] in Rust's shortest round-trip form, `\n` line endings.
    pub fn to_csv(&self) -> String {
        let mut out = String::with_capacity(32 + self.time_s.len() * 64);
        out.push_str("time_s,p_pcc_pu,p_down_pu,p_up_pu\n");
        for i in 0..self.time_s.len() {
            out.push_str(&format!(
                "{},{},{},{}\n",
                tidy(self.time_s[i]),
                tidy(self.p_pcc_pu[i]),
                tidy(self.p_down_pu[i]),
                tidy(self.p_up_pu[i])
            ));
        }
        out
    }
}

/// One (D, H) pair's swing-equation constants.
#[derive(Debug, Clone, Copy)]
struct Pair {
    /// The pair's damping and inertia.
    d: f64,
    h_s: f64,
    eps: f64,
    wn: f64,
    /// `eps·wn` (DyCoV's form; equal to D/(4H) up to rounding).
    s: f64,
    ppk: f64,
}

impl Pair {
    fn new(p: &EnvelopeParams, d: f64, h: f64) -> Pair {
        let x = p.x_total_pu();
        let u = p.u0_pu * p.ugr_pu;
        let eps = d / 2.0 * (x / (2.0 * h * p.wb_rad_s * u)).sqrt();
        let wn = (p.wb_rad_s * u / (2.0 * h * x)).sqrt();
        Pair {
            d,
            h_s: h,
            eps,
            wn,
            s: eps * wn,
            ppk: p.p_peak_pu(),
        }
    }

    /// Physical response `ΔP(τ)` for `τ ≥ 0`: the swing-equation solution with `ΔP(0) = ppk`,
    /// `ΔP'(0) = 0`, i.e. `ΔP'' + 2 s ΔP' + wn² ΔP = 0`. Evaluated without cancellation for
    /// every `eps` (continuous across `eps = 1`).
    fn physical(&self, tau: f64) -> f64 {
        let (s, wn, eps) = (self.s, self.wn, self.eps);
        let shape = match Regime::of(eps) {
            Regime::Underdamped => {
                let wd = wn * (1.0 - eps * eps).sqrt();
                let x = wd * tau;
                let sinc = if x == 0.0 { 1.0 } else { x.sin() / x };
                (-s * tau).exp() * (x.cos() + s * tau * sinc)
            }
            Regime::Critical => (-s * tau).exp() * (1.0 + s * tau),
            Regime::Overdamped => {
                // Roots a = wn(eps + r), b = wn/(eps + r) = wn(eps − r), r = sqrt(eps² − 1).
                let r = (eps * eps - 1.0).sqrt();
                let wd = wn * r;
                let a = wn * (eps + r);
                let b = wn / (eps + r);
                // e^{−sτ} cosh(wd τ) + s e^{−sτ} sinh(wd τ)/wd, with
                // e^{−sτ} sinh(wd τ)/wd = τ e^{−bτ} (1 − e^{−2 wd τ})/(2 wd τ).
                let y = 2.0 * wd * tau;
                let g = if y == 0.0 { 1.0 } else { -(-y).exp_m1() / y };
                0.5 * ((-b * tau).exp() + (-a * tau).exp()) + s * tau * (-b * tau).exp() * g
            }
        };
        self.ppk * shape
    }

    /// DyCoV 0d1f7f26's `ΔP(t)` at absolute `t`, regime by `eps > 1` (note §1).
    fn dycov(&self, t: f64, d: f64, h: f64) -> f64 {
        let (s, wn, eps, ppk) = (self.s, self.wn, self.eps, self.ppk);
        if eps > 1.0 {
            let wd = wn * (eps * eps - 1.0).sqrt();
            if wd < COMPAT_CRITICAL_WD * wn {
                // DyCoV's formula is singular here (A = 1/(b − a)); its limit as wd → 0.
                return ppk * (-s * t).exp() * (1.0 + s * t);
            }
            let (alpha, beta) = (s + wd, s - wd);
            let a = 1.0 / (beta - alpha);
            let b = -a;
            let term1 = 2.0 * h * a * (1.0 - alpha * (-alpha * t).exp());
            let term2 = 2.0 * h * b * (1.0 - beta * (-beta * t).exp());
            let term3 = d * a * (-alpha * t).exp();
            let term4 = d * b * (-beta * t).exp();
            ppk / (2.0 * h) * (term1 + term2 + term3 + term4)
        } else {
            let wd = wn * (1.0 - eps * eps).sqrt();
            // The "− 1" is DyCoV's (note §1); sin(wd t)/wd → t as wd → 0.
            let sin_over_wd = if wd == 0.0 { t } else { (wd * t).sin() / wd };
            (-s * t).exp() * ((wd * t).cos() - (s - 1.0) * sin_over_wd) * ppk
        }
    }
}

/// Number of samples on `[0, t_end]` with step `dt` (`t_end/dt` within 1e-9 of an integer
/// counts as that integer).
fn sample_count(t_end: f64, dt: f64) -> Result<usize> {
    let r = t_end / dt;
    let k = r.round();
    let steps = if (r - k).abs() <= TIME_GUARD * r.max(1.0) {
        k
    } else {
        r.floor()
    };
    if steps + 1.0 > MAX_SAMPLES as f64 {
        return Err(Error::Envelope {
            param: "dt_s",
            value: dt,
            reason: format!(
                "t-end/dt = {r:.3e} gives more than {MAX_SAMPLES} samples; use a larger dt"
            ),
        });
    }
    Ok(steps as usize + 1)
}

/// DyCoV's `_apply_delay`: `n` samples of `head` in front, cut back to the length.
fn shift(signal: &[f64], n: usize, head: f64) -> Vec<f64> {
    let len = signal.len();
    let n = n.min(len);
    let mut out = vec![head; n];
    out.extend_from_slice(&signal[..len - n]);
    out
}

/// DyCoV's delay sample count: `max(1, int(τ/dt))` at 0d1f7f26, `int(τ/dt) + 1` at b7576cb0
/// (guarded against rounding).
fn dycov_delay_samples(tau: f64, dt: f64, compat: Compat) -> usize {
    let whole = (tau / dt + TIME_GUARD).floor() as usize;
    match compat {
        Compat::DycovB7576cb0 => whole + 1,
        _ => whole.max(1),
    }
}

/// numpy's `minimum(maximum(x, lo), hi)`: never panics, `hi` wins if `lo > hi`.
fn clip(x: f64, lo: f64, hi: f64) -> f64 {
    x.max(lo).min(hi)
}

/// Computes the envelope on `t_i = i·dt`, `0 ≤ t_i ≤ t_end_s`.
///
/// Errors ([`Error::Envelope`], naming the field): any parameter out of range (see
/// [`EnvelopeParams::validate`]), `dt ≤ 0`, `t_end < event_time`, `dt > t_end` (fewer than
/// two samples), or more than [`MAX_SAMPLES`] samples.
pub fn compute(p: &EnvelopeParams, t_end_s: f64, dt_s: f64, compat: Compat) -> Result<Envelope> {
    p.validate()?;
    if !(dt_s.is_finite() && dt_s > 0.0) {
        return Err(Error::Envelope {
            param: "dt_s",
            value: dt_s,
            reason: "the time step must be a finite number > 0 s".into(),
        });
    }
    if !(t_end_s.is_finite() && t_end_s >= p.event_time_s) {
        return Err(Error::Envelope {
            param: "t_end_s",
            value: t_end_s,
            reason: format!(
                "must be a finite time ≥ the event time {} s",
                p.event_time_s
            ),
        });
    }
    if dt_s > t_end_s {
        return Err(Error::Envelope {
            param: "dt_s",
            value: dt_s,
            reason: format!("must be ≤ t-end = {t_end_s} s (at least two samples)"),
        });
    }
    let n = sample_count(t_end_s, dt_s)?;
    let time_s: Vec<f64> = (0..n).map(|i| i as f64 * dt_s).collect();

    let nominal = Pair::new(p, p.d, p.h_s);
    let h_of = |r: f64| match compat {
        Compat::DycovB7576cb0 => p.h_s * r,
        _ => p.h_s / r,
    };
    let pair_min = Pair::new(p, p.d * p.ratio_min, h_of(p.ratio_min));
    let pair_max = Pair::new(p, p.d * p.ratio_max, h_of(p.ratio_max));
    let summary = EnvelopeSummary {
        x_pu: p.x_total_pu(),
        epsilon: nominal.eps,
        epsilon_ratio_min: pair_min.eps,
        epsilon_ratio_max: pair_max.eps,
        omega_n_rad_s: nominal.wn,
        sigma_per_s: nominal.s,
        p_peak_pu: nominal.ppk,
        tunnel_pu: p.tunnel_pu(),
        regime: Regime::of(nominal.eps),
    };
    let (p_pcc_pu, p_down_pu, p_up_pu) = match compat {
        Compat::Physical => physical(p, &time_s, dt_s, [nominal, pair_min, pair_max]),
        Compat::Dycov0d1f7f26 | Compat::DycovB7576cb0 => {
            dycov(p, &time_s, dt_s, [nominal, pair_min, pair_max], compat)
        }
    };
    Ok(Envelope {
        time_s,
        p_pcc_pu,
        p_down_pu,
        p_up_pu,
        compat,
        summary,
    })
}
