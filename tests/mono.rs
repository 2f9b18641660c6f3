//! I_max^mono: bracket properties, agreement with a brute-force scan, convergence in the step,
//! and every status.

mod common;
use common::base;
use gfmcheck::bound::{self, BoundOutcome, BoundSettings, WindowStart};
use gfmcheck::conditions::PqReference;
use gfmcheck::mono::{search, MonoSettings, MonoStatus};
use gfmcheck::plant::Plant;

fn p_min(p: &Plant, s: &BoundSettings, i_max: f64) -> (f64, f64) {
    match bound::compute(p, s, Some(i_max)).unwrap() {
        BoundOutcome::Limited(b) => (b.p_min_ph2_pu, b.p_pre_pu),
        BoundOutcome::NoLimitingPhase { .. } => panic!("limited"),
    }
}

#[test]
fn found_crossing_agrees_with_a_brute_force_scan() {
    let p = base(-25.0, PqReference::Poi);
    let s = BoundSettings {
        step_s: 2e-4,
        ..BoundSettings::default()
    };
    let m = search(&p, &s, &MonoSettings::default()).unwrap();
    assert_eq!(m.status, MonoStatus::Found);
    let (i_mono, i_dip) = (m.i_mono_pu.unwrap(), m.i_dip_pu.unwrap());
    assert!(i_mono - i_dip <= MonoSettings::default().tol_pu + 1e-12);
    let (pm, pre) = p_min(&p, &s, i_mono);
    assert!(pm >= pre - s.dip_tol_pu, "no dip at I_mono");
    let (pd, _) = p_min(&p, &s, i_dip);
    assert!(pd < pre - s.dip_tol_pu, "a dip just below I_mono");
    // Independent: scan I_max upward in 0.01 pu steps; the first dip-free point lies within
    // one scan step above I_mono and every point below I_mono dips.
    let first = (0..200)
        .map(|k| 1.2 + 0.01 * k as f64)
        .find(|&i| p_min(&p, &s, i).0 >= pre - s.dip_tol_pu)
        .unwrap();
    assert!(
        first >= i_mono - 1e-9 && first < i_mono + 0.01 + 1e-9,
        "scan {first} vs search {i_mono}"
    );
}

#[test]
fn halving_the_step_changes_i_mono_by_less_than_0_2_percent() {
    let p = base(-25.0, PqReference::Poi);
    let at = |step_s: f64| {
        let s = BoundSettings {
            step_s,
            ..BoundSettings::default()
        };
        search(&p, &s, &MonoSettings::default())
            .unwrap()
            .i_mono_pu
            .unwrap()
    };
    let (coarse, fine) = (at(5e-5), at(2.5e-5));
    let rel = (coarse - fine).abs() / fine;
    assert!(
        rel < 2e-3,
        "I_mono {coarse} at 50 µs vs {fine} at 25 µs: {:.3} %",
        100.0 * rel
    );
}

#[test]
fn positive_jump_reports_no_limiting_phase() {
    let m = search(
        &base(25.0, PqReference::Poi),
        &BoundSettings::default(),
        &MonoSettings::default(),
    )
    .unwrap();
    assert_eq!(m.status, MonoStatus::NoLimitingPhase);
    assert!(m.i_mono_pu.is_none() && m.i_max_ideal_pu.unwrap() < 1.2);
}

#[test]
fn small_jump_needs_no_overload() {
    // −10° at P_pre 1 (POI): the optimum at I_max = I_th already stays above P_pre.
    let p = base(-10.0, PqReference::Poi);
    let s = BoundSettings::default();
    let m = search(&p, &s, &MonoSettings::default()).unwrap();
    assert_eq!(m.status, MonoStatus::NotNeeded);
    let (pm, pre) = p_min(&p, &s, s.i_th_pu);
    assert!(pm >= pre - s.dip_tol_pu);
}

#[test]
fn literal_window_counts_the_geometric_dip_at_large_jumps() {
    // With the window at t_lim, a −60° jump limits before the Proposition-1 dip is over, so
    // every I_max "dips": the search must say none_in_range, not invent a number.
    let p = base(-60.0, PqReference::Poi);
    let s = BoundSettings {
        window_start: WindowStart::Tlim,
        step_s: 2e-4,
        ..BoundSettings::default()
    };
    let m = search(&p, &s, &MonoSettings::default()).unwrap();
    assert_eq!(m.status, MonoStatus::NoneInRange);
    assert!(m.i_mono_pu.is_none());
}

#[test]
fn overlap_of_limiting_and_geometric_dip_is_flagged() {
    let s = BoundSettings {
        step_s: 2e-4,
        ..BoundSettings::default()
    };
    let flag = |deg: f64| {
        search(&base(deg, PqReference::Poi), &s, &MonoSettings::default())
            .unwrap()
            .limits_during_geometric_dip
            .unwrap()
    };
    // −25°: t_lim 0.84 ms after the frozen response recovered (0.46 ms); −40°: t_lim first.
    assert!(!flag(-25.0));
    assert!(flag(-40.0));
}
