//! The equivalent-current inversion (`DipCurve::equivalent`) recovers a limit it was built
//! from: the optimum's own dip at a known I_max, off the inversion's grid, inverts back to that
//! I_max. The grid spacing is the only approximation (linear interpolation inside a cell), so
//! the error bound stated in the documentation is what is asserted.

mod common;
use common::base;
use gfmcheck::bound::BoundSettings;
use gfmcheck::conditions::PqReference;
use gfmcheck::equivalent::{DipCurve, EquivalentStatus, Reading};
use gfmcheck::mono::MonoSettings;
use std::sync::Arc;

#[test]
fn inversion_recovers_the_limit_a_dip_was_taken_at() {
    let plant = base(-25.0, PqReference::Poi);
    let s = BoundSettings::default().validate().unwrap();
    // The dips are taken on a curve of their own, so the inversion never sees the solve at
    // the true limit.
    let probe = DipCurve::new(&plant, &s, Reading::new(None, Arc::new(Vec::new()), 0.0));
    // Limits off both grids (I_th + k·5e-3 and I_th + k·0.02), spread over the curve.
    for (i_true, grid_pu, max_err_pu) in [
        (1.2537, 5e-3, 1e-4),
        (1.3121, 5e-3, 1e-4),
        (1.4013, 5e-3, 1e-4),
        (1.3121, 0.02, 1e-3),
    ] {
        // A fresh curve for each case: no point of another case's inversion inside.
        let curve = DipCurve::new(&plant, &s, Reading::new(None, Arc::new(Vec::new()), 0.0));
        let measured = curve.i_mono_measured(&MonoSettings::default()).unwrap();
        assert!(i_true < measured.i_mono_pu.expect("I_mono on the paper's case"));
        let dip = probe.dip_seen(&probe.solve(i_true).unwrap());
        let e = curve
            .equivalent(dip, 1e-6, &measured, 0.02, (None, grid_pu))
            .unwrap();
        assert_eq!(e.status, EquivalentStatus::Found);
        let i_eq = e.i_max_equivalent_pu.unwrap();
        assert!(
            (i_eq - i_true).abs() < max_err_pu,
            "grid {grid_pu}: I_eq {i_eq} for a dip taken at {i_true}"
        );
    }
}

#[test]
fn traces_under_the_same_conditions_share_their_solves() {
    // Two dips a few thousandths of a pu apart in current fall in one grid cell: the second
    // inversion solves nothing the first did not.
    let plant = base(-25.0, PqReference::Poi);
    let s = BoundSettings {
        step_s: 2e-4,
        ..BoundSettings::default()
    }
    .validate()
    .unwrap();
    let reading = Reading::new(None, Arc::new(Vec::new()), 0.0);
    let curve = DipCurve::new(&plant, &s, reading);
    let measured = curve.i_mono_measured(&MonoSettings::default()).unwrap();
    let probe = DipCurve::new(&plant, &s, Reading::new(None, Arc::new(Vec::new()), 0.0));
    let dips: Vec<f64> = [1.3011, 1.3032]
        .iter()
        .map(|&i| probe.dip_seen(&probe.solve(i).unwrap()))
        .collect();
    let before = curve.points().len();
    let first = curve
        .equivalent(dips[0], 1e-6, &measured, 0.02, (None, 5e-3))
        .unwrap();
    assert_eq!(first.status, EquivalentStatus::Found);
    let after_first = curve.points().len();
    curve
        .equivalent(dips[1], 1e-6, &measured, 0.02, (None, 5e-3))
        .unwrap();
    assert!(
        after_first > before,
        "the first inversion solved on the grid"
    );
    assert_eq!(curve.points().len(), after_first);
}

/// Through a 1 ms filter the Proposition-1 dip's tail reaches past the raw window start. At
/// SCR 5 that tail alone is deeper than the dip tolerance at every limit, so a reading that
/// counted it would find no I_mono at all; read from the filtered geometric end, the measured
/// I_mono exists and is at most the paper's, as a filter can only smooth a dip away. At X/R
/// 10 an optimum that limits during the geometric dip is still climbing out of it at the
/// filtered frozen response's return, by a few millipu up to I_max ≈ 2: read as a dip, that
/// climb put the measured I_mono at 1.99 pu, 25 % above the paper's 1.58
/// (`geometric_tail_s`).
#[test]
fn the_filtered_geometric_tail_is_no_phase2_dip() {
    for xr in [6.0, 10.0] {
        let mut c = gfmcheck::conditions::TestConditions::new();
        (c.scr, c.xr) = (5.0, xr);
        let plant = gfmcheck::plant::Plant::new(&c).unwrap();
        let s = BoundSettings::default().validate().unwrap();
        let times: Vec<f64> = (0..=4000).map(|k| 0.1 + k as f64 * 5e-5).collect();
        let reading = Reading::new(Some(1.0), Arc::new(times.clone()), 0.2);
        let end = reading.geometric_end_s(&plant);
        let curve = DipCurve::new(&plant, &s, reading);
        let ms = MonoSettings::default();
        let raw = curve
            .i_mono(&ms)
            .unwrap()
            .i_mono_pu
            .expect("the paper's I_mono at SCR 5");
        let measured = curve.i_mono_measured(&ms).unwrap();
        let seen = measured.i_mono_pu.expect("a measured I_mono");
        assert!(
            seen <= raw + ms.tol_pu,
            "X/R {xr}: measured {seen} vs raw {raw}"
        );
        // The exemption is the filtered frozen response's own return to P_pre, after the raw one.
        let b = curve.solve(raw).unwrap();
        assert!(
            end > b.window_start_s && end < 1.0 / 60.0,
            "{end} vs {}",
            b.window_start_s
        );
        let unfiltered = Reading::new(None, Arc::new(times), 0.2);
        assert_eq!(unfiltered.geometric_end_s(&plant), 0.0);
    }
}
