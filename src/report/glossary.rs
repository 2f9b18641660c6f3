//! Human labels, units and one-line definitions of the measurements of
//! [`crate::measure::Measurements`], for the reports' measurement table and its definitions
//! section. `docs/measurements.md` gives the same definitions with their formulas; a test keeps
//! the two, and the struct's fields, in step. Times are shown in ms everywhere in a report.

/// How a measurement's value is shown.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Shown {
    /// Per unit.
    Pu,
    /// Seconds, shown in ms.
    Ms,
    /// A plain number.
    Ratio,
    /// A count, as is.
    Count,
    /// Yes / no.
    Flag,
}

/// One measurement as a reviewer reads it.
#[derive(Debug)]
pub(super) struct Definition {
    /// The field of [`crate::measure::Measurements`] (and the JSON key).
    pub(super) key: &'static str,
    pub(super) label: &'static str,
    pub(super) shown: Shown,
    pub(super) definition: &'static str,
}

const fn d(
    key: &'static str,
    label: &'static str,
    shown: Shown,
    definition: &'static str,
) -> Definition {
    Definition {
        key,
        label,
        shown,
        definition,
    }
}

/// Every measurement, in reading order.
pub(super) const MEASUREMENTS: &[Definition] = &[
    d("t0_s", "jump instant t0 (trace clock)", Shown::Ms, "the declared or detected instant of the phase jump, on the trace's own time axis; every other time is after it"),
    d("p_pre_pu", "P_pre, pre-jump power", Shown::Pu, "mean P_poi over [t0 − pre_window, t0)"),
    d("initial_excursion_pu", "initial excursion (first half cycle)", Shown::Pu, "the non-opposing excursion right after the jump: max(0, −min d(t)) over the first half cycle, d(t) = −sign(Δθ)·(P(t) − P_pre): the Proposition-1 geometric dip, plus any Phase-2 dip that starts inside the half cycle (the key numbers' geometric dip is measured before the limiter engages)"),
    d("t_lim_s", "t_lim, measured (limiter engagement in the trace)", Shown::Ms, "first time after t0 at which |i2| ≥ I_th in the trace (the bound's t_lim is that of its frozen response, in the bound table)"),
    d("p_min_window_pu", "P_min in the Phase-2 window, measured", Shown::Pu, "min P_poi from the Phase-2 dip's start below to the end of the bound's Phase-2 window (max P_poi after a positive jump: the non-opposing extreme), as the trace was recorded (filtered when the trace is)"),
    d("phase2_from_s", "Phase-2 dip read from", Shown::Ms, "the bound's Phase-2 window start, moved to the end of the geometric dip as the trace shows it (behind the declared source impedance, through the trace's filter); or, when the trace was still climbing out of that dip there (from no deeper than it, back at P_pre within geometric_tail_s), the first sample back at P_pre"),
    d("dip_window_pu", "Phase-2 dip, measured", Shown::Pu, "max(0, P_pre − P_min in the Phase-2 window); after a positive jump max(0, P_max − P_pre): the excursion against the opposing direction"),
    d("i2_max_pu", "largest |i2| after the jump", Shown::Pu, "max |i2| over t ≥ t0; none for a power-only trace"),
    d("peak_opposing_change_pu", "peak opposing change", Shown::Pu, "max d(t) over [t0, t0 + peak_window]: how far P moves the way the jump asks (up after a negative jump)"),
    d("t_peak_s", "time of the peak opposing change", Shown::Ms, "the instant of the peak opposing change, after t0"),
    d("initial_change_pu", "initial change (for the rise time)", Shown::Pu, "the first local maximum of d(t) after the exempt half cycle (the peak when d rises monotonically)"),
    d("rise_time_s", "rise time to 90 %", Shown::Ms, "first time after t0 + exempt with d ≥ 0.9 × the initial change, after t0"),
    d("displaced_s", "time displaced after the rise", Shown::Ms, "from the rise time, how long d stays above the displaced band"),
    d("settling_time_s", "settling time", Shown::Ms, "the last time |P − P_pre| exceeds the settling band, after t0; none while P is still outside it at the end"),
    d("damping_ratio", "damping ratio ζ", Shown::Ratio, "from the log decrement δ of the amplitudes a_k of successive half-waves of P − P_pre after the peak (a half-wave runs between exits of a band, the larger of 0.05·settle_band and the pre-jump ripple, on opposite sides; ripple does not split it): δ = 2·mean ln(a_k/a_k+1), ζ = δ/√(4π² + δ²); none with fewer than two half-waves that have peaked. A miss resting on one amplitude ratio of a trace that ends before P settles is inconclusive"),
    d("damping_half_waves", "half-waves behind ζ", Shown::Count, "how many half-waves the damping ratio was read from (0 without one); with two it rests on a single amplitude ratio"),
    d("min_i2_pu", "smallest |i2| after the jump", Shown::Pu, "min |i2| over t ≥ t0; none for a power-only trace"),
    d("momentary_cessation", "momentary cessation", Shown::Flag, "|i2| fell below the cessation threshold after the jump"),
    d("returns", "P returns to P_pre", Shown::Flag, "P_poi is within 5 × the settling band of P_pre at the end of the trace (otherwise no return, or loss of synchronism)"),
];

#[cfg(test)]
mod tests {
    use super::*;

    fn definition(key: &str) -> Option<&'static Definition> {
        MEASUREMENTS.iter().find(|d| d.key == key)
    }

    /// Every field of `Measurements` has a definition, and docs/measurements.md defines each.
    #[test]
    fn every_measurement_is_defined_here_and_in_the_docs() {
        let m = crate::rules::sample_measurements();
        let v = serde_json::to_value(&m).unwrap();
        let keys: Vec<&String> = v.as_object().unwrap().keys().collect();
        assert_eq!(keys.len(), MEASUREMENTS.len());
        let docs = include_str!("../../docs/measurements.md");
        for k in keys {
            assert!(definition(k).is_some(), "no definition of {k}");
            assert!(
                docs.contains(&format!("### `{k}`")),
                "docs/measurements.md has no section for {k}"
            );
        }
    }
}
