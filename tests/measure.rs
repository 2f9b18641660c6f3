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
