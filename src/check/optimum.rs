//! The GFM-optimal inverter under the declared conditions, as the measurement sees it: the
//! OCP at the declared I_max, the paper's I_mono and I_mono as the test measures it, all on
//! one cached [`DipCurve`] read through the trace's filter at the trace's samples, so that a
//! filtered trace is compared with an equally filtered optimum.

use super::*;

/// The optimum at the declared I_max and the I_mono searches.
pub(super) struct Optimum {
    pub(super) summary: BoundSummary,
    /// The optimum's Phase-2 dip as the trace would show it (pu).
    pub(super) dip_seen_pu: f64,
    /// The paper's I_mono search.
    pub(super) mono: mono::Mono,
    /// I_mono as the test measures it (same as `mono` for an unfiltered trace read at its
    /// own samples, up to sampling).
    pub(super) measured: mono::Mono,
    pub(super) trajectory: Vec<bound::trajectory::Sample>,
}

impl Optimum {
    /// Whether there is a Phase 2 at all.
    pub(super) fn limiting(&self) -> bool {
        self.summary.status == BoundStatus::Solved
    }
}

/// Which I_mono searches to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Searches {
    /// The paper's and the measured one (the declared case).
    Both,
    /// Only the one the class uses (a robustness variation): measured when `true`.
    Used(bool),
}

/// Solves the optimum at `i_max` and the I_mono searches on `curve`.
pub(super) fn optimum(
    curve: &DipCurve,
    plant: &Plant,
    s: &BoundSettings,
    ms: &MonoSettings,
    i_max: f64,
    searches: Searches,
) -> Result<Optimum> {
    let horizon = s.horizon();
    let ideal = IdealResponse::new(plant);
    if ideal.t_lim_s(s.i_th_pu).is_none() {
        let m = mono::search(plant, s, ms)?;
        let p_pre = plant.p_poi_pu(plant.steady.vc_pu, plant.steady.i2_pu, plant.steady.vg_pu);
        let summary = BoundSummary {
            status: BoundStatus::NoLimitingPhase,
            solver_status: None,
            iterations: None,
            t_lim_s: None,
            p_pre_pu: p_pre,
            p_min_ph2_pu: None,
            window_s: (0.5 / plant.conditions.f_nom_hz, horizon - s.window_tail_s),
            notes: vec!["the current never reaches I_th: no Phase 2, no bound dip".into()],
        };
        return Ok(Optimum {
            summary,
            dip_seen_pu: 0.0,
            measured: m.clone(),
            mono: m,
            trajectory: Vec::new(),
        });
    }
    // The searches' common first points (I_th and the first grid steps) and I_max, solved
    // in parallel once.
    // (Accumulated as the search steps, so that the cache keys are the same bits.)
    let grid = std::iter::successors(Some(s.i_th_pu), |i| Some(i + ms.grid_step_pu)).take(4);
    let first: Vec<f64> = match searches {
        Searches::Both => grid.chain([i_max]).collect(),
        Searches::Used(_) => vec![i_max],
    };
    curve.prefetch(&first);
    let (m, measured) = match searches {
        // The two searches share the curve's cache; run side by side.
        Searches::Both => {
            let (raw, seen) = rayon::join(|| curve.i_mono(ms), || curve.i_mono_measured(ms));
            (raw?, seen?)
        }
        Searches::Used(true) => {
            let m = curve.i_mono_measured(ms)?;
            (m.clone(), m)
        }
        Searches::Used(false) => {
            let m = curve.i_mono(ms)?;
            (m.clone(), m)
        }
    };
    let b = curve.solve(i_max)?;
    let summary = BoundSummary {
        status: BoundStatus::Solved,
        solver_status: Some(b.solver_status),
        iterations: Some(b.iterations),
        t_lim_s: Some(b.t_lim_s),
        p_pre_pu: b.p_pre_pu,
        p_min_ph2_pu: Some(b.p_min_ph2_pu),
        window_s: (b.window_start_s, b.window_end_s),
        notes: b.notes.clone(),
    };
    Ok(Optimum {
        dip_seen_pu: curve.dip_seen(&b),
        summary,
        mono: m,
        measured,
        trajectory: b.trajectory.clone(),
    })
}
