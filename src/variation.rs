//! The variations of the uncertainty study: what gfmcheck changes to see how much a result
//! rests on a declared number or an open convention — SCR ±10 %, the limiter threshold I_th
//! ± 0.1 pu, the P/Q reference point, the rate anchor, the P_min window start and the origin
//! of vc_ref — each labelled with the flag and value that set it (`window-start
//! ideal-recovery`), and flagged when it is not physical for the declared plant. [`band`]
//! is I_mono's range over them (`gfmcheck mono --band`); the check re-classifies under each
//! (`crate::check`).

use crate::bound::{BoundSettings, RefOrigin, WindowStart};
use crate::conditions::{PqReference, TestConditions};
use crate::error::Result;
use crate::mono::{self, MonoSettings};
use crate::plant::Plant;
use serde::Serialize;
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
    /// Another limiter threshold I_th (pu): the declared one ± 0.1 pu.
    ITh(f64),
}

impl VariationKind {
    /// Every variation of the study: SCR × 0.9 and × 1.1, I_th ± 0.1 pu (above 1 pu and not
    /// above `i_max_pu`, where a bound exists), then each open convention set to each value it
    /// does not have.
    pub fn all(c: &TestConditions, s: &BoundSettings, i_max_pu: f64) -> Vec<Self> {
        let mut out = vec![Self::ScrFactor(0.9), Self::ScrFactor(1.1)];
        out.extend(
            [s.i_th_pu - 0.1, s.i_th_pu + 0.1]
                .into_iter()
                .map(|i| (i * 1e6).round() / 1e6)
                .filter(|&i| i > 1.0 && i <= i_max_pu)
                .map(Self::ITh),
        );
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

    /// The conditions and settings under this variation.
    pub fn apply(self, c: &mut TestConditions, s: &mut BoundSettings) {
        match self {
            Self::ScrFactor(f) => c.scr *= f,
            Self::PqRef(r) => {
                c.p_ref = r;
                c.q_ref = r;
            }
            Self::RateAnchor(on) => s.rate_anchor = on,
            Self::WindowStart(w) => s.window_start = w,
            Self::RefOrigin(r) => s.ref_origin = r,
            Self::ITh(i) => s.i_th_pu = i,
        }
    }
    /// Whether the variation is physical for `c`: with an LC filter vc is a capacitor voltage
    /// and cannot jump, so the rate anchor cannot be switched off.
    pub fn physical(self, c: &TestConditions) -> bool {
        !(matches!(self, Self::RateAnchor(false)) && c.filter.is_some())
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
            Self::ITh(i) => write!(f, "i-th {i}"),
        }
    }
}

/// I_mono under one variation.
#[derive(Debug, Clone, Serialize)]
pub struct BandRow {
    /// The variation's label.
    pub variation: String,
    /// Whether it is physical for the declared plant (non-physical rows are not in the band).
    pub physical: bool,
    /// I_mono under it (pu); `None` when none exists or its search failed.
    pub i_mono_pu: Option<f64>,
}

/// I_mono's range over the declared case and the physical variations.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Band {
    /// I_mono of the declared case (pu).
    pub i_mono_pu: Option<f64>,
    /// Smallest over the declared case and the physical variations (pu).
    pub low_pu: Option<f64>,
    /// Largest (pu).
    pub high_pu: Option<f64>,
    /// The physical variation that moves I_mono most.
    pub most_sensitive: Option<String>,
}

/// `gfmcheck mono --band`: the band and every variation's I_mono.
#[derive(Debug, Clone, Serialize)]
pub struct MonoBand {
    /// The band.
    #[serde(flatten)]
    pub band: Band,
    /// Every variation.
    pub variations: Vec<BandRow>,
}

/// The band of `base` (the declared case's I_mono) and the variations' rows.
pub fn summarise(base: Option<f64>, rows: &[BandRow]) -> Band {
    let physical: Vec<&BandRow> = rows.iter().filter(|v| v.physical).collect();
    let values: Vec<f64> = base
        .into_iter()
        .chain(physical.iter().filter_map(|v| v.i_mono_pu))
        .collect();
    let most_sensitive = base.and_then(|b| {
        physical
            .iter()
            .filter_map(|v| v.i_mono_pu.map(|i| ((i - b).abs(), v.variation.clone())))
            .max_by(|x, y| x.0.total_cmp(&y.0))
            .map(|x| x.1)
    });
    Band {
        i_mono_pu: base,
        low_pu: values.iter().copied().reduce(f64::min),
        high_pu: values.iter().copied().reduce(f64::max),
        most_sensitive,
    }
}

/// The paper's I_mono and its band over the variations (in parallel), for the declared
/// conditions alone (no trace): `gfmcheck mono --band`. A variation whose plant or search
/// fails has no I_mono; the declared case's failure is an error.
pub fn band(c: &TestConditions, s: &BoundSettings, ms: &MonoSettings) -> Result<MonoBand> {
    use rayon::prelude::*;
    let base = mono::search(&Plant::new(c)?, s, ms)?.i_mono_pu;
    let rows = VariationKind::all(c, s, f64::INFINITY)
        .into_par_iter()
        .map(|k| {
            let (mut cv, mut sv) = (c.clone(), s.clone());
            k.apply(&mut cv, &mut sv);
            let i_mono_pu = Plant::new(&cv)
                .and_then(|p| mono::search(&p, &sv, ms))
                .ok()
                .and_then(|m| m.i_mono_pu);
            BandRow {
                variation: k.to_string(),
                physical: k.physical(&cv),
                i_mono_pu,
            }
        })
        .collect::<Vec<_>>();
    Ok(MonoBand {
        band: summarise(base, &rows),
        variations: rows,
    })
}
