//! The closed metric catalogue ([`Metric`]) and each metric's typed parameters, as compiled at
//! load ([`Compiled`]). What a metric measures is defined in src/measure.rs and
//! `rules/README.md`; how it is evaluated is in `eval`.

use super::*;

/// The closed metric catalogue (definitions in `rules/README.md` and src/measure.rs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Metric {
    /// P moves against the jump after the Proposition-1 exemption.
    OpposingDirection,
    /// `peak_opposing_change_pu` (pu).
    PeakOpposingChange,
    /// `rise_time_s` (s after t0).
    RiseTime,
    /// `displaced_s` (s), from the rise or from the jump.
    SustainedDisplacement,
    /// `settling_time_s` (s after t0).
    SettlesToPre,
    /// `damping_ratio`.
    DampingRatio,
    /// The plant is still connected and P returns.
    NoTrip,
    /// `min_i2_pu` stays above the cessation threshold.
    NoMomentaryCessation,
    /// `i2_max_pu` within the declared I_max (optionally: no limiting at all).
    CurrentWithinDeclaredLimit,
    /// P inside the RTE DyCoV envelope (src/envelope.rs).
    Envelope,
    /// The data do not beat the physical bound.
    OcpBoundConsistency,
    /// Measured Phase-2 dip / OCP bound dip.
    DipVsOcpBound,
    /// Peak-to-peak of P_poi over a late window (pu): the oscillation has settled.
    OscillationSettled,
    /// Late ripple of P_poi about its one-cycle mean over the early ripple (ratio).
    DistortionDissipates,
    /// Opposing change within a short window over the declared Active Phase Jump Power.
    PhaseJumpPower,
    /// The trace's largest sampling step (s): the recording resolution.
    SampleInterval,
    /// Peak rise of |i2| within a window over the ideal voltage source's (ratio).
    CurrentResponse,
    /// Time |i2| spends at the declared current limit after the jump (s).
    LimitDuration,
}

/// Physical dimension of a metric's value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Dim {
    Power,
    Time,
    Ratio,
}

impl Dim {
    pub(super) fn units(self) -> &'static [Unit] {
        match self {
            Dim::Power => &[Unit::Pu, Unit::PuPerDeg],
            Dim::Time => &[Unit::S, Unit::Ms, Unit::Cycle],
            Dim::Ratio => &[Unit::Ratio],
        }
    }
}

impl Metric {
    /// The metric as spelled in a pack.
    pub fn as_str(self) -> &'static str {
        match self {
            Metric::OpposingDirection => "opposing_direction",
            Metric::PeakOpposingChange => "peak_opposing_change",
            Metric::RiseTime => "rise_time",
            Metric::SustainedDisplacement => "sustained_displacement",
            Metric::SettlesToPre => "settles_to_pre",
            Metric::DampingRatio => "damping_ratio",
            Metric::NoTrip => "no_trip",
            Metric::NoMomentaryCessation => "no_momentary_cessation",
            Metric::CurrentWithinDeclaredLimit => "current_within_declared_limit",
            Metric::Envelope => "envelope",
            Metric::OcpBoundConsistency => "ocp_bound_consistency",
            Metric::DipVsOcpBound => "dip_vs_ocp_bound",
            Metric::OscillationSettled => "oscillation_settled",
            Metric::DistortionDissipates => "distortion_dissipates",
            Metric::PhaseJumpPower => "phase_jump_power",
            Metric::SampleInterval => "sample_interval",
            Metric::CurrentResponse => "current_response",
            Metric::LimitDuration => "limit_duration",
        }
    }

    /// Dimension of the threshold; `None`: the metric takes no threshold.
    pub(super) fn threshold_dim(self) -> Option<Dim> {
        match self {
            Metric::PeakOpposingChange | Metric::OscillationSettled => Some(Dim::Power),
            Metric::RiseTime
            | Metric::SustainedDisplacement
            | Metric::SettlesToPre
            | Metric::SampleInterval
            | Metric::LimitDuration => Some(Dim::Time),
            Metric::DampingRatio
            | Metric::DipVsOcpBound
            | Metric::DistortionDissipates
            | Metric::PhaseJumpPower
            | Metric::CurrentResponse => Some(Dim::Ratio),
            _ => None,
        }
    }

    /// Parameter keys the metric accepts (for error hints).
    pub(super) fn param_keys(self) -> &'static str {
        match self {
            Metric::OpposingDirection => "exempt_initial, excursion_tolerance_rel",
            Metric::PeakOpposingChange => "window",
            Metric::RiseTime => "fraction, reference, exempt_initial",
            Metric::SustainedDisplacement => "band_pu, from",
            Metric::SettlesToPre => "band_pu",
            Metric::DampingRatio => "(none)",
            Metric::NoTrip => "i_min_pu, tail, require_return, return_within",
            Metric::NoMomentaryCessation => "i_min_pu, exempt_initial",
            Metric::CurrentWithinDeclaredLimit => "require_not_engaged, tolerance_pu",
            Metric::Envelope => {
                "d, h_s, xeff_pu, clock, ratio_min, ratio_max, margin_high, margin_low, tunnel_pn_pu, \
                 tunnel_variation, p_min_pu, p_max_pu, wb_rad_s, u0_pu, ugr_pu, emt_delay, compat, \
                 dt, horizon, min_span, start_offset, tol_pu"
            }
            Metric::OcpBoundConsistency => "tolerance_pu, i_tolerance_pu",
            Metric::DipVsOcpBound => "floor_pu",
            Metric::OscillationSettled => "at, window",
            Metric::DistortionDissipates => "window, exempt_initial, floor_pu",
            Metric::PhaseJumpPower => "window",
            Metric::SampleInterval => "(none)",
            Metric::CurrentResponse => "window",
            Metric::LimitDuration => "fraction",
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Metric parameters (typed per metric; unknown keys are errors)
// ---------------------------------------------------------------------------------------------

/// Which value "90 % of the initial change" refers to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(super) enum RiseReference {
    /// `initial_change_pu`: the first local maximum after the exemption (src/measure.rs).
    #[default]
    FirstPeak,
    /// `peak_opposing_change_pu`.
    GlobalPeak,
}

/// Where the sustained displacement is counted from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(super) enum DisplacedFrom {
    /// From the rise time (`displaced_s` as measured).
    #[default]
    Rise,
    /// From the jump (`rise_time_s + displaced_s`).
    Jump,
}

#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct DirectionParams {
    pub(super) exempt_initial: Option<Quantity>,
    pub(super) excursion_tolerance_rel: Option<f64>,
}

#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct PeakParams {
    pub(super) window: Option<Quantity>,
}

#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RiseParams {
    pub(super) fraction: Option<f64>,
    pub(super) reference: Option<RiseReference>,
    pub(super) exempt_initial: Option<Quantity>,
}

#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SustainParams {
    pub(super) band_pu: Option<f64>,
    pub(super) from: Option<DisplacedFrom>,
}

#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SettleParams {
    pub(super) band_pu: Option<f64>,
}

#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct NoParams {}

#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct TripParams {
    pub(super) i_min_pu: Option<f64>,
    pub(super) tail: Option<Quantity>,
    pub(super) require_return: Option<bool>,
    pub(super) return_within: Option<Quantity>,
}

#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct CessationParams {
    pub(super) i_min_pu: Option<f64>,
    pub(super) exempt_initial: Option<Quantity>,
}

#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct LimitParams {
    pub(super) require_not_engaged: Option<bool>,
    pub(super) tolerance_pu: Option<f64>,
}

#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ConsistencyParams {
    pub(super) tolerance_pu: Option<f64>,
    pub(super) i_tolerance_pu: Option<f64>,
}

#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct DipRatioParams {
    pub(super) floor_pu: Option<f64>,
}

#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RippleParams {
    pub(super) at: Option<Quantity>,
    pub(super) window: Option<Quantity>,
}

#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct DistortionParams {
    pub(super) window: Option<Quantity>,
    pub(super) exempt_initial: Option<Quantity>,
    pub(super) floor_pu: Option<f64>,
}

#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct PhaseJumpPowerParams {
    pub(super) window: Option<Quantity>,
}

#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct LimitDurationParams {
    pub(super) fraction: Option<f64>,
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct EnvelopeRaw {
    pub(super) d: Option<f64>,
    pub(super) h_s: Option<f64>,
    pub(super) xeff_pu: Option<f64>,
    pub(super) clock: Option<EnvelopeClock>,
    pub(super) ratio_min: Option<f64>,
    pub(super) ratio_max: Option<f64>,
    pub(super) margin_high: Option<f64>,
    pub(super) margin_low: Option<f64>,
    pub(super) tunnel_pn_pu: Option<f64>,
    pub(super) tunnel_variation: Option<f64>,
    pub(super) p_min_pu: Option<f64>,
    pub(super) p_max_pu: Option<f64>,
    pub(super) wb_rad_s: Option<f64>,
    pub(super) u0_pu: Option<f64>,
    pub(super) ugr_pu: Option<f64>,
    pub(super) emt_delay: Option<Quantity>,
    pub(super) compat: Option<Compat>,
    pub(super) dt: Option<Quantity>,
    pub(super) horizon: Option<Quantity>,
    pub(super) min_span: Option<Quantity>,
    pub(super) start_offset: Option<Quantity>,
    pub(super) tol_pu: Option<f64>,
}

/// Which clock the envelope runs on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(super) enum EnvelopeClock {
    /// The envelope's time starts at the jump (DyCoV production: `te = 0`, the trace is shifted
    /// so that its jump is at 0).
    #[default]
    Jump,
    /// The trace's own clock with `te` = the jump instant (DyCoV's test resources, `te = 0.2 s`).
    /// With `compat = "dycov-0d1f7f26"` this reproduces DyCoV's evaluation of its curves at
    /// absolute time; with `physical` it is the same band as `jump`.
    Trace,
}

/// Envelope settings resolved at load (times still in their units: `cycle` needs f_nom).
#[derive(Debug, Clone, Copy)]
pub(super) struct EnvelopeCfg {
    pub(super) raw: EnvelopeRaw,
    /// Default EMT delay from `[measurement].emt_delay_s` (s).
    pub(super) emt_default_s: f64,
    /// Default SCR from `[test_network].scr`.
    pub(super) scr_default: f64,
}

/// A criterion's parameters, typed by metric.
#[derive(Debug, Clone)]
pub(super) enum Compiled {
    Direction(DirectionParams),
    Peak(PeakParams),
    Rise(RiseParams),
    Sustain(SustainParams),
    Settle,
    Damping,
    Trip(TripParams),
    Cessation(CessationParams),
    Limit(LimitParams),
    Envelope(Box<EnvelopeCfg>),
    Consistency(ConsistencyParams),
    DipRatio(DipRatioParams),
    Settled(RippleParams),
    Distortion(DistortionParams),
    PhaseJumpPower(PhaseJumpPowerParams),
    SampleInterval,
    CurrentResponse(PhaseJumpPowerParams),
    LimitDuration(LimitDurationParams),
}
