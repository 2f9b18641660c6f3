//! How robust the class is: the bound recomputed with SCR ±10 % and each open convention
//! flipped ([`VariationKind`], labelled with the flag spellings), and the test re-classified
//! with the same measurements and criteria.

use super::*;
use std::fmt;

/// One change the robustness study makes to the declared test or the bound conventions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum VariationKind {
    /// SCR multiplied by this factor.
    ScrFactor(f64),
    /// Another reference point for P_pre and Q_pre.
    PqRef(PqReference),
    /// The rate anchor on (`true`) or off.
    RateAnchor(bool),
    /// Another start of the P_min window.
    WindowStart(WindowStart),
    /// Another time origin of the voltage reference.
    RefOrigin(RefOrigin),
}

impl VariationKind {
    /// Every variation of the study for this test: SCR × 0.9 and × 1.1, then each open
    /// convention set to each value it does not have.
    pub fn all(c: &TestConditions, s: &BoundSettings) -> Vec<Self> {
        let mut out = vec![Self::ScrFactor(0.9), Self::ScrFactor(1.1)];
        out.extend(
            [PqReference::Poi, PqReference::Grid, PqReference::Terminal]
                .into_iter()
                .filter(|&r| r != c.pq_ref)
                .map(Self::PqRef),
        );
        out.push(Self::RateAnchor(!s.rate_anchor));
        out.extend(
            [
                WindowStart::Tlim,
                WindowStart::Recovery,
                WindowStart::IdealRecovery,
            ]
            .into_iter()
            .filter(|&w| w != s.window_start)
            .map(Self::WindowStart),
        );
        out.extend(
            [RefOrigin::Tlim, RefOrigin::Jump]
                .into_iter()
                .filter(|&r| r != s.ref_origin)
                .map(Self::RefOrigin),
        );
        out
    }

    fn apply(self, c: &mut TestConditions, s: &mut BoundSettings) {
        match self {
            Self::ScrFactor(f) => c.scr *= f,
            Self::PqRef(r) => c.pq_ref = r,
            Self::RateAnchor(on) => s.rate_anchor = on,
            Self::WindowStart(w) => s.window_start = w,
            Self::RefOrigin(r) => s.ref_origin = r,
        }
    }
}

impl fmt::Display for VariationKind {
    /// `SCR × 0.9`, or the flag and its value as typed on the command line
    /// (`window-start ideal-recovery`).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::ScrFactor(x) => write!(f, "SCR × {x}"),
            Self::PqRef(r) => write!(f, "pq-ref {r}"),
            Self::RateAnchor(on) => write!(f, "rate-anchor {}", if *on { "on" } else { "off" }),
            Self::WindowStart(w) => write!(f, "window-start {w}"),
            Self::RefOrigin(r) => write!(f, "ref-origin {r}"),
        }
    }
}

/// Recomputes the bound with SCR ±10 % and each open convention flipped, and re-classifies
/// with the same measurements and criteria.
pub(super) fn robustness(
    input: &CheckInput,
    base: &Evidence,
    criteria: &[CriterionResult],
    verdict: &Verdict,
    measured: &Measured,
    (t0, filter_ms): (f64, Option<f64>),
) -> Robustness {
    let cases = VariationKind::all(&input.conditions, &input.bound)
        .into_iter()
        .map(|k| {
            let (mut c, mut s) = (input.conditions.clone(), input.bound.clone());
            k.apply(&mut c, &mut s);
            (k.to_string(), c, s)
        });
    let variations: Vec<Variation> = cases
        .map(|(name, c, s)| {
            let outcome =
                Plant::new(&c).and_then(|p| bound_part(&p, &s, &input.mono, input.i_max_pu));
            match outcome {
                Ok(b) => {
                    let mut e = base.clone();
                    let spec = spec_for(input, &c, s.i_th_pu, b.summary.window_s);
                    if let Ok(m) = measure(
                        &measured.time_s,
                        &measured.p_poi_pu,
                        &measured.i2_pu,
                        t0,
                        &spec,
                    ) {
                        e.dip_measured_pu = m.dip_window_pu;
                    }
                    e.i_mono_pu = b.mono.i_mono_pu;
                    e.i_mono_status = Some(b.mono.status);
                    e.dip_bound_pu = Some(filtered_bound_dip(&b, filter_ms));
                    e.limiting_phase = b.summary.status == BoundStatus::Solved;
                    Variation {
                        variation: name,
                        class: classify(&e, criteria, None).class,
                        i_mono_pu: b.mono.i_mono_pu,
                    }
                }
                Err(_) => Variation {
                    variation: name,
                    class: Class::Inconclusive,
                    i_mono_pu: None,
                },
            }
        })
        .collect();
    Robustness {
        class_stable: variations.iter().all(|v| v.class == verdict.class),
        variations,
    }
}
