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
                .filter(|&r| r != c.p_ref || r != c.q_ref)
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
            Self::PqRef(r) => {
                c.p_ref = r;
                c.q_ref = r;
            }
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

/// What the robustness study holds fixed: the declared test, the base evidence and the
/// trace's readings.
pub(super) struct Study<'a> {
    pub(super) input: &'a CheckInput,
    /// The conditions the base bound was solved at (after the operating point stage).
    pub(super) conditions: &'a TestConditions,
    pub(super) base: &'a Evidence,
    pub(super) consistency: &'a [Consistency],
    pub(super) criteria: &'a [CriterionResult],
    pub(super) verdict: &'a Verdict,
    pub(super) measured: &'a Measured,
    pub(super) t0: f64,
    pub(super) reading: &'a Reading,
}

impl VariationKind {
    /// Whether the variation is physical for `c`: with an LC filter vc is a capacitor voltage
    /// and cannot jump, so the rate anchor cannot be switched off.
    fn physical(self, c: &TestConditions) -> bool {
        !(matches!(self, Self::RateAnchor(false)) && c.filter.is_some())
    }
}

/// Recomputes the optimum with SCR ±10 % and each open convention flipped (in parallel), and
/// re-classifies with the same measurements, cross-checks and criteria.
pub(super) fn robustness(st: &Study) -> Robustness {
    use rayon::prelude::*;
    let kinds = VariationKind::all(st.conditions, &st.input.bound);
    let variations: Vec<Variation> = kinds.par_iter().map(|&k| variation(st, k)).collect();
    let physical: Vec<&Variation> = variations.iter().filter(|v| v.physical).collect();
    let base = st.base.i_mono_used();
    let used: Vec<f64> = base
        .into_iter()
        .chain(physical.iter().filter_map(|v| v.i_mono_used_pu))
        .collect();
    let most_sensitive = base.and_then(|b| {
        physical
            .iter()
            .filter_map(|v| {
                v.i_mono_used_pu
                    .map(|i| ((i - b).abs(), v.variation.clone()))
            })
            .max_by(|x, y| x.0.total_cmp(&y.0))
            .map(|x| x.1)
    });
    Robustness {
        class_stable: physical.iter().all(|v| v.class == st.verdict.class),
        band: Band {
            i_mono_pu: base,
            low_pu: used.iter().copied().reduce(f64::min),
            high_pu: used.iter().copied().reduce(f64::max),
            most_sensitive,
        },
        variations,
    }
}

fn variation(st: &Study, kind: VariationKind) -> Variation {
    let (mut c, mut s) = (st.conditions.clone(), st.input.bound.clone());
    kind.apply(&mut c, &mut s);
    let out = |class, i_mono_pu, i_mono_used_pu| Variation {
        variation: kind.to_string(),
        physical: kind.physical(&c),
        class,
        i_mono_pu,
        i_mono_used_pu,
    };
    let reclassify = || -> Result<(Class, Option<f64>, Option<f64>)> {
        let plant = Plant::new(&c)?;
        // Four times the declared case's finest step: at the paper's base case it moves
        // I_mono by 0.17 % (1.4977 → 1.5003 pu), well inside the band this study reports, and
        // solves about four times faster.
        let s = BoundSettings {
            step_s: 4.0 * s.step_s,
            ..s.clone()
        }
        .validate()?;
        let curve = DipCurve::new(&plant, &s, st.reading.clone());
        // Warm-started near the declared case's I_mono on a 0.02 pu grid (doubling), to a
        // 4e-3 pu bracket: the band and the class need no more, and the study stays within
        // its time budget.
        let ms = MonoSettings {
            grid_step_pu: st.input.mono.grid_step_pu.min(0.02),
            tol_pu: st.input.mono.tol_pu.max(4e-3),
            start_pu: st.base.i_mono_used(),
            ..st.input.mono.clone()
        };
        let o = optimum(
            &curve,
            &plant,
            &s,
            &ms,
            st.input.i_max_pu,
            Searches::Used(st.base.filtered),
        )?;
        let mut e = st.base.clone();
        let spec = spec_for(st.input, &c, s.i_th_pu, o.summary.window_s);
        let m = &st.measured;
        if let Ok(mm) = measure(&m.time_s, &m.p_poi_pu, m.i2_pu.as_deref(), st.t0, &spec) {
            e.dip_measured_pu = mm.dip_window_pu;
        }
        e.i_mono_pu = o.mono.i_mono_pu;
        e.i_mono_status = Some(o.mono.status);
        e.i_mono_measured_pu = o.measured.i_mono_pu;
        e.limiting_phase = o.limiting();
        let tol = st.input.pack.consistency().i_eq_pu;
        e.equivalent = match o.limiting() {
            true => {
                let hint = st
                    .base
                    .equivalent
                    .as_ref()
                    .and_then(|q| q.i_max_equivalent_pu);
                let eq = (hint, 4e-3);
                Some(curve.equivalent(e.dip_measured_pu, e.noise_pu, &o.measured, tol, eq)?)
            }
            false => None,
        };
        let class = classify(&e, st.consistency, st.criteria, None).class;
        Ok((class, e.i_mono_pu, e.i_mono_used()))
    };
    match reclassify() {
        Ok((class, raw, used)) => out(class, raw, used),
        Err(_) => out(Class::Inconclusive, None, None),
    }
}
