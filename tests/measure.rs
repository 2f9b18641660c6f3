//! Measurements in both jump directions: the Phase-2 dip is the excursion against the
//! opposing direction, so a positive jump's response mirrored about P_pre measures exactly
//! like the negative jump's.

use gfmcheck::measure::{measure, MeasureSpec};
use proptest::prelude::*;

/// 1 kHz samples from −0.2 s to 0.3 s, the jump at 0.
fn times() -> Vec<f64> {
    (0..=500).map(|k| -0.2 + k as f64 * 1e-3).collect()
}

/// A response: P_pre before the jump, then the opposing rise `a·e^{−t/τ}` of a negative jump
/// with a dip of depth `d` centred at `t_d` (in the window when `t_d` is).
fn response(t: &[f64], p_pre: f64, a: f64, d: f64, t_d: f64) -> Vec<f64> {
    t.iter()
        .map(|&x| {
            if x < 0.0 {
                p_pre
            } else {
                p_pre + a * (-x / 0.02).exp() - d * (-((x - t_d) / 0.004).powi(2)).exp()
            }
        })
        .collect()
}

fn spec(dtheta_rad: f64) -> MeasureSpec {
    MeasureSpec::new(dtheta_rad, 60.0, 1.2, 0.001, 0.05)
}

#[test]
fn a_positive_jump_s_opposing_fall_is_no_dip() {
    let t = times();
    // After a positive jump P must fall: a fall of 0.6 pu, never above P_pre, dips nothing.
    let p: Vec<f64> = response(&t, 1.0, 0.6, 0.0, 0.02)
        .iter()
        .map(|v| 2.0 - v)
        .collect();
    let m = measure(&t, &p, None, 0.0, &spec(0.4)).unwrap();
    assert_eq!(m.dip_window_pu, 0.0);
    assert!((m.peak_opposing_change_pu - 0.6).abs() < 0.05);
    // Read as a negative jump, the same fall is a 0.6 pu dip.
    let wrong = measure(&t, &p, None, 0.0, &spec(-0.4)).unwrap();
    assert!(wrong.dip_window_pu > 0.5, "{}", wrong.dip_window_pu);
}

proptest! {
    #[test]
    fn mirrored_responses_measure_alike(
        p_pre in -1.0f64..1.0,
        a in 0.0f64..1.0,
        d in 0.0f64..0.8,
        t_d in 0.002f64..0.045,
    ) {
        let t = times();
        let neg = response(&t, p_pre, a, d, t_d);
        let pos: Vec<f64> = neg.iter().map(|v| 2.0 * p_pre - v).collect();
        let mn = measure(&t, &neg, None, 0.0, &spec(-0.4)).unwrap();
        let mp = measure(&t, &pos, None, 0.0, &spec(0.4)).unwrap();
        prop_assert!((mn.dip_window_pu - mp.dip_window_pu).abs() < 1e-12);
        prop_assert!((mn.p_min_window_pu - (2.0 * p_pre - mp.p_min_window_pu)).abs() < 1e-12);
        prop_assert!((mn.peak_opposing_change_pu - mp.peak_opposing_change_pu).abs() < 1e-12);
        prop_assert!((mn.initial_excursion_pu - mp.initial_excursion_pu).abs() < 1e-12);
    }
}

/// A damped sinusoid of known ζ: its successive half-wave amplitudes give ζ back exactly
/// (the response shifted by half a period is the same shape scaled by `e^{−ζωT_d/2}`), and
/// ±0.3 % ripple on it (about 20 % of its last counted half-wave) moves the estimate by little,
/// where reading local extrema counted every ripple as a peak.
#[test]
fn damping_ratio_reads_half_waves_not_ripple() {
    let (zeta, f_hz, a) = (0.3f64, 5.0, 0.5);
    let w = std::f64::consts::TAU * f_hz;
    let wd = w * (1.0 - zeta * zeta).sqrt();
    let e = |t: f64| a * (-zeta * w * t).exp() * (wd * t).cos();
    let t: Vec<f64> = (0..1000).map(|k| k as f64 * 1e-3).collect();
    let clean: Vec<f64> = t.iter().map(|&x| 1.0 + e(x)).collect();
    let z = gfmcheck::measure::damping_ratio(&clean, 1.0, 1e-3)
        .unwrap()
        .ratio;
    assert!((z - zeta).abs() < 0.01, "clean: {z}");
    // Deterministic ripple: a linear congruential sequence in ±0.003.
    let mut s = 12345u64;
    let noisy: Vec<f64> = clean
        .iter()
        .map(|v| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            v + 0.003 * (2.0 * (s >> 11) as f64 / (1u64 << 53) as f64 - 1.0)
        })
        .collect();
    let z = gfmcheck::measure::damping_ratio(&noisy, 1.0, 0.006)
        .unwrap()
        .ratio;
    assert!((z - zeta).abs() < 0.05, "with ripple: {z}");
}

/// A held run counts only when the condition holds over `overlap_s` of it: a current held
/// for 3 ms (samples every 0.1 ms) with P dipping in its first sample only is no plateau on
/// the dip; dipping over its first 1.2 ms, it is; with no overlap asked, one sample does.
#[test]
fn a_held_current_must_coincide_with_the_condition_for_the_overlap() {
    use gfmcheck::series::held_above_where;
    let t: Vec<f64> = (0..100).map(|k| k as f64 * 1e-4).collect();
    let i2: Vec<f64> = t
        .iter()
        .map(|&x| if (2e-3..5e-3).contains(&x) { 1.5 } else { 1.0 })
        .collect();
    let k_start = 20;
    let one = |k: usize| k == k_start;
    let early = |k: usize| (k_start..=k_start + 12).contains(&k);
    assert!(!held_above_where(&t, &i2, 0.0, 1.49, 2e-3, 1e-3, one));
    assert!(held_above_where(&t, &i2, 0.0, 1.49, 2e-3, 1e-3, early));
    assert!(held_above_where(&t, &i2, 0.0, 1.49, 2e-3, 0.0, one));
    // Held 1.5 ms only: too short whatever the overlap.
    assert!(!held_above_where(
        &t[..36],
        &i2[..36],
        0.0,
        1.49,
        2e-3,
        0.0,
        early
    ));
}

/// The geometric dip's tail (`series::phase2_extreme`), by hand: P climbs linearly from
/// 0.99 at the window start w0 = 1 ms by 0.01 pu per 0.1 ms sample, so it is back at P_pre =
/// 1 at exactly 1.1 ms, then holds 1.02. With a 0.5 ms allowance and a predicted geometric
/// dip 0.02 pu deep that climb is the tail (the extreme is the 1.0 of its crossing sample);
/// with 0.05 ms, when the climb turns back first (0.995, then 0.993), or when it starts deeper
/// than the predicted dip (0.005 pu), the 0.99 counts; the mirror image after a positive jump
/// reads alike; ripple within the band does not break the climb, beyond it does.
#[test]
fn a_climb_out_of_the_geometric_dip_is_not_a_phase2_dip() {
    use gfmcheck::series::{phase2_extreme, GeometricTail};
    let at = |ps: &[f64]| -> Vec<(f64, f64)> {
        ps.iter()
            .enumerate()
            .map(|(k, &p)| (1e-3 + k as f64 * 1e-4, p))
            .collect()
    };
    let tail = |within_s: f64| GeometricTail {
        start_s: 1e-3,
        within_s,
        depth_pu: 0.02,
    };
    let climb = at(&[0.99, 1.0, 1.02, 1.02]);
    assert_eq!(phase2_extreme(&climb, 1.0, 1.0, tail(5e-4), 0.0), 1.0);
    assert_eq!(phase2_extreme(&climb, 1.0, 1.0, tail(5e-5), 0.0), 0.99);
    // No allowance: the plain minimum.
    assert_eq!(phase2_extreme(&climb, 1.0, 1.0, tail(0.0), 0.0), 0.99);
    // Deeper than the geometric dip itself: a Phase-2 dip, whatever its timing.
    let shallow = GeometricTail {
        depth_pu: 0.005,
        ..tail(5e-4)
    };
    assert_eq!(phase2_extreme(&climb, 1.0, 1.0, shallow, 0.0), 0.99);
    let turns = at(&[0.99, 0.995, 0.993, 1.01]);
    assert_eq!(phase2_extreme(&turns, 1.0, 1.0, tail(5e-4), 0.0), 0.99);
    // A later dip counts in full after the climb.
    let later = at(&[0.99, 1.01, 1.0, 0.97, 1.0]);
    assert_eq!(phase2_extreme(&later, 1.0, 1.0, tail(5e-4), 0.0), 0.97);
    // Mirrored about P_pre = 1 after a positive jump (dir = −1): the largest P, 1.0 and 1.01.
    let mirror =
        |v: &[(f64, f64)]| -> Vec<(f64, f64)> { v.iter().map(|&(t, p)| (t, 2.0 - p)).collect() };
    assert_eq!(
        phase2_extreme(&mirror(&climb), 1.0, -1.0, tail(5e-4), 0.0),
        1.0
    );
    assert_eq!(
        phase2_extreme(&mirror(&turns), 1.0, -1.0, tail(5e-4), 0.0),
        1.01
    );
    // Crossing interpolated between samples: 0.99 → 1.01 crosses at 1.05 ms.
    let coarse = at(&[0.99, 1.01]);
    assert_eq!(phase2_extreme(&coarse, 1.0, 1.0, tail(5.1e-5), 0.0), 1.01);
    assert_eq!(phase2_extreme(&coarse, 1.0, 1.0, tail(4.9e-5), 0.0), 0.99);
    let ripple = at(&[0.99, 0.995, 0.994, 1.01]);
    assert_eq!(phase2_extreme(&ripple, 1.0, 1.0, tail(5e-4), 0.002), 1.01);
    assert_eq!(phase2_extreme(&ripple, 1.0, 1.0, tail(5e-4), 0.0005), 0.99);
    assert!(!phase2_extreme(&[], 1.0, 1.0, tail(5e-4), 0.0).is_finite());
}

proptest! {
    /// Leaving out the climb never reads a deeper dip than the plain minimum, never a
    /// shallower one than the samples from P_pre's first crossing on, leaves out nothing
    /// that starts deeper than the predicted dip, and without an allowance it is the plain
    /// minimum.
    #[test]
    fn the_tail_allowance_only_leaves_out_a_leading_climb(
        ps in proptest::collection::vec(0.9f64..1.1, 1..40),
        within_s in 0.0f64..2e-3,
        depth_pu in 0.0f64..0.1,
        band in 0.0f64..0.01,
    ) {
        use gfmcheck::series::{phase2_extreme, GeometricTail};
        let v: Vec<(f64, f64)> = ps.iter().enumerate().map(|(k, &p)| (k as f64 * 1e-4, p)).collect();
        let plain = ps.iter().copied().fold(f64::INFINITY, f64::min);
        let tail = GeometricTail { start_s: 0.0, within_s, depth_pu };
        let got = phase2_extreme(&v, 1.0, 1.0, tail, band);
        prop_assert!(got >= plain);
        let first_back = ps.iter().position(|&p| p >= 1.0).unwrap_or(0);
        let rest = ps[first_back..].iter().copied().fold(f64::INFINITY, f64::min);
        prop_assert!(got == plain || got == rest);
        if 1.0 - ps[0] > depth_pu {
            prop_assert_eq!(got, plain);
        }
        let none = GeometricTail { within_s: 0.0, ..tail };
        prop_assert_eq!(phase2_extreme(&v, 1.0, 1.0, none, band), plain);
    }
}
