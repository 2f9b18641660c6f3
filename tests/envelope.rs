//! The RTE DyCoV GFM phase-jump envelope (`gfmcheck::envelope`): DyCoV 0d1f7f26 parity on its
//! test resource, closed-form checks of the physical mode, invariants, the check rule and
//! parameter validation. Reference: `reference/envelopes-rte-dycov.md` §1–§5.

use gfmcheck::envelope::{self, Compat, Envelope, EnvelopeParams, Regime};
use gfmcheck::Error;
use proptest::prelude::*;

const RESOURCE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/fixtures/external/dynawo-dycov-gfm-phase-jump/Underdamped_PhaseJump_DeltaP_event.csv"
);

/// Parameters of DyCoV's `Underdamped_PhaseJump_DeltaP_event.csv` (note §2).
fn resource_params() -> EnvelopeParams {
    EnvelopeParams {
        d: 200.0,
        h_s: 10.0,
        xeff_pu: 0.06,
        scr: 10.0,
        dtheta_rad: (-8.0f64).to_radians(),
        p0_pu: 0.8,
        ratio_min: 0.8,
        ratio_max: 1.2,
        margin_high: 0.2,
        margin_low: 0.5,
        tunnel_pn_pu: 0.02,
        tunnel_variation: 0.05,
        p_min_pu: -1.1,
        p_max_pu: 1.1,
        event_time_s: 0.2,
        emt_delay_s: envelope::DYCOV_EMT_DELAY_S,
        wb_rad_s: envelope::DYCOV_WB_RAD_S,
        u0_pu: envelope::DEFAULT_U0_PU,
        ugr_pu: envelope::DEFAULT_UGR_PU,
    }
}

/// Wide power limits and no EMT delay, so the nominal curve is never clipped nor shifted.
fn unclipped(mut p: EnvelopeParams) -> EnvelopeParams {
    p.p_min_pu = -5.0;
    p.p_max_pu = 5.0;
    p.emt_delay_s = 0.0;
    p
}

/// Overdamped variant: D 600 gives eps ≈ 1.51 (every ratio pair stays above 1).
fn overdamped() -> EnvelopeParams {
    EnvelopeParams {
        d: 600.0,
        ..resource_params()
    }
}

/// eps = 1 exactly: X = 15.5 + 1/2 = 16, Wb = 8, H = 1 → X/(2 H Wb) = 1, eps = D/2 = 1.
fn critical() -> EnvelopeParams {
    EnvelopeParams {
        d: 2.0,
        h_s: 1.0,
        xeff_pu: 15.5,
        scr: 2.0,
        wb_rad_s: 8.0,
        dtheta_rad: -0.5,
        ..resource_params()
    }
}

/// Reads the resource with std only: (time, P PCC, P down, P up) rows.
fn read_resource() -> Vec<[f64; 4]> {
    let text = std::fs::read_to_string(RESOURCE).expect("resource CSV");
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap().trim_start_matches('\u{feff}').trim(),
        "Time (s);P PCC (pu);P down (pu);P up (pu)"
    );
    lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let v: Vec<f64> = l.trim().split(';').map(|c| c.parse().unwrap()).collect();
            [v[0], v[1], v[2], v[3]]
        })
        .collect()
}

fn max_abs_err(a: &[f64], b: &[f64]) -> (f64, usize) {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .enumerate()
        .fold(
            (0.0, 0),
            |(m, k), (i, e)| if e > m { (e, i) } else { (m, k) },
        )
}

fn sign(p: &EnvelopeParams) -> f64 {
    if p.dtheta_rad > 0.0 {
        1.0
    } else {
        -1.0
    }
}

fn assert_contains(env: &Envelope, what: &str) {
    for i in 0..env.time_s.len() {
        let (lo, pcc, hi) = (env.p_down_pu[i], env.p_pcc_pu[i], env.p_up_pu[i]);
        assert!(
            lo.is_finite() && pcc.is_finite() && hi.is_finite(),
            "{what}: non-finite at t = {}",
            env.time_s[i]
        );
        assert!(
            lo <= pcc && pcc <= hi,
            "{what}: t = {}: {lo} ≤ {pcc} ≤ {hi} fails",
            env.time_s[i]
        );
    }
}

// ---------------------------------------------------------------- (1) DyCoV 0d1f7f26 parity

#[test]
fn compat_matches_dycov_resource_on_every_row() {
    let rows = read_resource();
    assert_eq!(rows.len(), 264);
    // The test's time axis: linspace(0, 1.315, 264), dt = 5 ms exactly.
    let env = envelope::compute(&resource_params(), 1.315, 0.005, Compat::Dycov0d1f7f26).unwrap();
    assert_eq!(env.time_s.len(), rows.len());
    let col = |j: usize| rows.iter().map(|r| r[j]).collect::<Vec<_>>();
    let (et, ip) = max_abs_err(&env.time_s, &col(0));
    let (e_pcc, i_pcc) = max_abs_err(&env.p_pcc_pu, &col(1));
    let (e_down, i_down) = max_abs_err(&env.p_down_pu, &col(2));
    let (e_up, i_up) = max_abs_err(&env.p_up_pu, &col(3));
    eprintln!(
        "max |csv − computed|: time {et:.2e} (row {ip}), P PCC {e_pcc:.2e} (row {i_pcc}), \
         P down {e_down:.2e} (row {i_down}), P up {e_up:.2e} (row {i_up})"
    );
    for (name, e) in [
        ("Time", et),
        ("P PCC", e_pcc),
        ("P down", e_down),
        ("P up", e_up),
    ] {
        assert!(e <= 1e-3, "{name}: max abs error {e}");
    }
    // The file is printed with 4 significant digits: ≤ 5e-5 below 1 pu, ≤ 5e-4 at 1.1 pu.
    assert!(e_pcc <= 5.1e-5 && e_down <= 5.1e-5 && e_up <= 5.1e-4);
    // First non-flat row at 0.220 s = 0.2 + 4·5 ms (note §2).
    let k = env.p_pcc_pu.iter().position(|&v| v != 0.8).unwrap();
    assert!((env.time_s[k] - 0.22).abs() < 1e-12);
}

#[test]
fn compat_resource_derived_terms_match_note() {
    let env = envelope::compute(&resource_params(), 1.315, 0.005, Compat::Dycov0d1f7f26).unwrap();
    let s = env.summary;
    let near = |name: &str, got: f64, want: f64, tol: f64| {
        assert!((got - want).abs() <= tol, "{name}: {got} vs {want}");
    };
    near("X", s.x_pu, 0.16, 1e-12);
    near("eps", s.epsilon, 0.505, 5e-4);
    near("eps min", s.epsilon_ratio_min, 0.361, 5e-4);
    near("eps max", s.epsilon_ratio_max, 0.664, 5e-4);
    near("wn", s.omega_n_rad_s, 9.91, 5e-3);
    near("s", s.sigma_per_s, 5.0, 1e-9);
    near("ppk", s.p_peak_pu, 0.8727, 5e-5);
    near("tv", s.tunnel_pu, 0.0436, 5e-5);
    assert_eq!(s.regime, Regime::Underdamped);
}

#[test]
fn compat_uses_absolute_time() {
    // DyCoV evaluates at absolute t and zeroes t < te: te = 0.2 shows the te = 0 response
    // from 0.2 s on (note §1). Without the EMT shift the two agree sample by sample.
    let mut late = resource_params();
    late.emt_delay_s = 0.0;
    let early = EnvelopeParams {
        event_time_s: 0.0,
        ..late
    };
    let a = envelope::compute(&late, 1.0, 0.005, Compat::Dycov0d1f7f26).unwrap();
    let b = envelope::compute(&early, 1.0, 0.005, Compat::Dycov0d1f7f26).unwrap();
    for i in 40..a.time_s.len() {
        assert_eq!(a.p_pcc_pu[i], b.p_pcc_pu[i]);
        assert_eq!(a.p_down_pu[i], b.p_down_pu[i]);
        assert_eq!(a.p_up_pu[i], b.p_up_pu[i]);
    }
}

#[test]
fn compat_minus_one_term_gives_nonzero_initial_slope() {
    // d/dt e^{−st}[cos − ((s − 1)/wd) sin] at 0 is 1 − 2s; the swing equation gives 0.
    let p = EnvelopeParams {
        event_time_s: 0.0,
        ..unclipped(resource_params())
    };
    let dt = 1e-5;
    let env = envelope::compute(&p, 0.01, dt, Compat::Dycov0d1f7f26).unwrap();
    let dp = |i: usize| sign(&p) * (p.p0_pu - env.p_pcc_pu[i]);
    let slope = (-3.0 * dp(0) + 4.0 * dp(1) - dp(2)) / (2.0 * dt);
    let want = env.summary.p_peak_pu * (1.0 - 2.0 * env.summary.sigma_per_s);
    assert!(
        (slope - want).abs() < 1e-3 * want.abs(),
        "{slope} vs {want}"
    );
}

// ---------------------------------------------------------------- (2) physical mode

#[test]
fn physical_jump_is_ppk_with_the_note_sign() {
    for deg in [-8.0f64, 8.0] {
        let p = EnvelopeParams {
            dtheta_rad: deg.to_radians(),
            ..unclipped(resource_params())
        };
        let env = envelope::compute(&p, 1.0, 1e-3, Compat::Physical).unwrap();
        let ppk = deg.to_radians().abs() * p.u0_pu * p.ugr_pu / (p.xeff_pu + 1.0 / p.scr);
        let k = 200; // t = 0.2 s = te
        assert!((env.time_s[k] - 0.2).abs() < 1e-12);
        assert!(env.p_pcc_pu[..k].iter().all(|&v| v == 0.8));
        // Δθ > 0: P drops by ppk; Δθ < 0: P rises by ppk (note §1).
        let want = 0.8 - deg.signum() * ppk;
        assert!(
            (env.p_pcc_pu[k] - want).abs() < 1e-12,
            "{deg}°: {} vs {want}",
            env.p_pcc_pu[k]
        );
        // Pre-event band is P0, zero width.
        assert!(env.p_down_pu[..k].iter().all(|&v| v == 0.8));
        assert!(env.p_up_pu[..k].iter().all(|&v| v == 0.8));
    }
}

#[test]
fn physical_emt_delay_moves_the_jump() {
    let p = resource_params(); // te 0.2, EMT delay 0.02, clip at 1.1
    let env = envelope::compute(&p, 1.315, 0.005, Compat::Physical).unwrap();
    assert!(env.p_pcc_pu[..44].iter().all(|&v| v == 0.8));
    // 0.8 + 0.8727 is clipped to Pmax = 1.1.
    assert_eq!(env.p_pcc_pu[44], 1.1);
}

#[test]
fn physical_zero_initial_slope() {
    for p in [
        unclipped(resource_params()),
        unclipped(overdamped()),
        unclipped(critical()),
    ] {
        let dt = 1e-5;
        let env = envelope::compute(&p, 0.25, dt, Compat::Physical).unwrap();
        let k = env.time_s.iter().position(|&t| t >= 0.2 - 1e-12).unwrap();
        let dp = |i: usize| sign(&p) * (p.p0_pu - env.p_pcc_pu[i]);
        let slope = (-3.0 * dp(k) + 4.0 * dp(k + 1) - dp(k + 2)) / (2.0 * dt);
        let scale = env.summary.p_peak_pu * env.summary.omega_n_rad_s;
        assert!(
            slope.abs() < 1e-6 * scale,
            "eps {}: slope {slope} (scale {scale})",
            env.summary.epsilon
        );
        assert!((dp(k) - env.summary.p_peak_pu).abs() < 1e-12);
    }
}

#[test]
fn physical_nominal_satisfies_swing_equation() {
    // ΔP'' + 2 s ΔP' + wn² ΔP = 0 after the event, s = D/(4H), wn² = Wb U0 Ugr/(2 H X).
    for p in [
        unclipped(resource_params()),
        unclipped(overdamped()),
        unclipped(critical()),
        EnvelopeParams {
            d: 0.0,
            ..unclipped(resource_params())
        },
    ] {
        let dt = 1e-4;
        let env = envelope::compute(&p, 3.0, dt, Compat::Physical).unwrap();
        let x = p.xeff_pu + 1.0 / p.scr;
        let wn2 = p.wb_rad_s * p.u0_pu * p.ugr_pu / (2.0 * p.h_s * x);
        let s = p.d / (4.0 * p.h_s);
        let dp = |i: usize| sign(&p) * (p.p0_pu - env.p_pcc_pu[i]);
        let k0 = env.time_s.iter().position(|&t| t >= 0.2 - 1e-12).unwrap();
        let scale = env.summary.p_peak_pu * wn2;
        let mut worst: f64 = 0.0;
        for i in k0 + 2..env.time_s.len() - 1 {
            let d2 = (dp(i + 1) - 2.0 * dp(i) + dp(i - 1)) / (dt * dt);
            let d1 = (dp(i + 1) - dp(i - 1)) / (2.0 * dt);
            worst = worst.max((d2 + 2.0 * s * d1 + wn2 * dp(i)).abs() / scale);
        }
        assert!(
            worst < 1e-4,
            "eps {}: residual {worst}",
            env.summary.epsilon
        );
    }
}

#[test]
fn physical_overdamped_matches_dycov_expanded_formula_from_the_event() {
    // DyCoV's overdamped ΔP (note §1), written out here independently, at τ = t − te.
    let p = unclipped(overdamped());
    let env = envelope::compute(&p, 2.0, 1e-3, Compat::Physical).unwrap();
    let x = p.xeff_pu + 1.0 / p.scr;
    let eps = p.d / 2.0 * (x / (2.0 * p.h_s * p.wb_rad_s)).sqrt();
    let wn = (p.wb_rad_s / (2.0 * p.h_s * x)).sqrt();
    assert!(eps > 1.0);
    let wd = wn * (eps * eps - 1.0).sqrt();
    let (a, b) = (eps * wn + wd, eps * wn - wd);
    let big_a = 1.0 / (b - a);
    let big_b = -big_a;
    let ppk = p.dtheta_rad.abs() / x;
    let h = p.h_s;
    for (i, &t) in env.time_s.iter().enumerate().skip(200) {
        let tau = t - 0.2;
        let dp = ppk / (2.0 * h)
            * (2.0 * h * big_a * (1.0 - a * (-a * tau).exp())
                + 2.0 * h * big_b * (1.0 - b * (-b * tau).exp())
                + p.d * big_a * (-a * tau).exp()
                + p.d * big_b * (-b * tau).exp());
        let got = sign(&p) * (p.p0_pu - env.p_pcc_pu[i]);
        assert!((got - dp).abs() < 1e-12, "t = {t}: {got} vs {dp}");
    }
}

#[test]
fn physical_band_contains_nominal_everywhere() {
    let mut cases = Vec::new();
    for base in [resource_params(), overdamped(), critical()] {
        for deg in [-8.0f64, 3.0] {
            for (te, emt) in [(0.0, 0.0), (0.0, 0.02), (0.3, 0.02), (0.2, 0.0)] {
                cases.push(EnvelopeParams {
                    dtheta_rad: deg.to_radians(),
                    event_time_s: te,
                    emt_delay_s: emt,
                    ..base
                });
            }
        }
    }
    for p in cases {
        let env = envelope::compute(&p, 2.0, 1e-3, Compat::Physical).unwrap();
        assert_contains(&env, &format!("{p:?}"));
        // After the event the band has width, unless both bounds sit on the same clip.
        let k = ((p.event_time_s + p.emt_delay_s) / 1e-3).round() as usize + 1;
        for i in k..env.time_s.len() {
            let (u, d) = (env.p_up_pu[i], env.p_down_pu[i]);
            assert!(
                u > d || u == p.p_max_pu || d == p.p_min_pu,
                "t {}: {d} {u}",
                env.time_s[i]
            );
        }
    }
}

#[test]
fn physical_is_time_shift_invariant() {
    let dt = 1e-3;
    let a = EnvelopeParams {
        event_time_s: 0.1,
        ..resource_params()
    };
    let b = EnvelopeParams {
        event_time_s: 0.4,
        ..resource_params()
    };
    let ea = envelope::compute(&a, 1.5, dt, Compat::Physical).unwrap();
    let eb = envelope::compute(&b, 1.8, dt, Compat::Physical).unwrap();
    let shift = 300;
    for i in 0..ea.time_s.len() {
        for (x, y) in [
            (ea.p_pcc_pu[i], eb.p_pcc_pu[i + shift]),
            (ea.p_down_pu[i], eb.p_down_pu[i + shift]),
            (ea.p_up_pu[i], eb.p_up_pu[i + shift]),
        ] {
            assert!((x - y).abs() < 1e-9, "i = {i}: {x} vs {y}");
        }
    }
    // The EMT delay is a pure time shift: (te, delay) = (te + delay, 0).
    let c = EnvelopeParams {
        event_time_s: 0.12,
        emt_delay_s: 0.0,
        ..a
    };
    let ec = envelope::compute(&c, 1.5, dt, Compat::Physical).unwrap();
    for i in 0..ea.time_s.len() {
        assert!((ea.p_pcc_pu[i] - ec.p_pcc_pu[i]).abs() < 1e-9);
        assert!((ea.p_down_pu[i] - ec.p_down_pu[i]).abs() < 1e-9);
        assert!((ea.p_up_pu[i] - ec.p_up_pu[i]).abs() < 1e-9);
    }
}

#[test]
fn critical_damping_is_finite_and_continuous() {
    let p = critical();
    let env = envelope::compute(&p, 5.0, 1e-3, Compat::Physical).unwrap();
    assert_eq!(env.summary.epsilon, 1.0);
    assert_eq!(env.summary.regime, Regime::Critical);
    for d in [2.0 * (1.0 - 1e-9), 2.0 * (1.0 + 1e-9)] {
        let q = EnvelopeParams { d, ..p };
        let near = envelope::compute(&q, 5.0, 1e-3, Compat::Physical).unwrap();
        let (e, _) = max_abs_err(&env.p_pcc_pu, &near.p_pcc_pu);
        assert!(e < 1e-7, "D = {d}: {e}");
    }
    // DyCoV divides by zero here; compat mode stays finite.
    for q in [
        p,
        EnvelopeParams {
            d: 2.0 + 1e-13,
            ..p
        },
    ] {
        let c = envelope::compute(&q, 5.0, 1e-3, Compat::Dycov0d1f7f26).unwrap();
        assert!(c
            .p_pcc_pu
            .iter()
            .chain(&c.p_down_pu)
            .chain(&c.p_up_pu)
            .all(|v| v.is_finite()));
    }
}

// ---------------------------------------------------------------- (3) invariants

fn arb_params() -> impl Strategy<Value = (EnvelopeParams, f64)> {
    (
        (
            0.0..400.0f64,
            0.5..20.0f64,
            0.0..0.5f64,
            1.0..20.0f64,
            1.0..30.0f64,
            any::<bool>(),
            -0.9..0.9f64,
        ),
        (
            0.5..1.0f64,
            1.0..2.0f64,
            0.0..1.0f64,
            0.0..1.0f64,
            0.0..0.05f64,
            0.0..0.1f64,
        ),
        (
            -1.2..-0.95f64,
            0.95..1.2f64,
            0.0..0.5f64,
            prop_oneof![Just(0.0), Just(0.02)],
            prop_oneof![Just(0.001), Just(0.002), Just(0.005)],
        ),
    )
        .prop_map(
            |(
                (d, h, xeff, scr, deg, neg, p0),
                (rmin, rmax, mh, ml, pn, var),
                (pmin, pmax, te, emt, dt),
            )| {
                (
                    EnvelopeParams {
                        d,
                        h_s: h,
                        xeff_pu: xeff,
                        scr,
                        dtheta_rad: if neg { -deg } else { deg }.to_radians(),
                        p0_pu: p0,
                        ratio_min: rmin,
                        ratio_max: rmax,
                        margin_high: mh,
                        margin_low: ml,
                        tunnel_pn_pu: pn,
                        tunnel_variation: var,
                        p_min_pu: pmin,
                        p_max_pu: pmax,
                        event_time_s: te,
                        emt_delay_s: emt,
                        wb_rad_s: envelope::DYCOV_WB_RAD_S,
                        u0_pu: 1.0,
                        ugr_pu: 1.0,
                    },
                    dt,
                )
            },
        )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn physical_band_orders_and_clips((p, dt) in arb_params()) {
        let env = envelope::compute(&p, p.event_time_s + 1.5, dt, Compat::Physical).unwrap();
        for i in 0..env.time_s.len() {
            let (lo, pcc, hi) = (env.p_down_pu[i], env.p_pcc_pu[i], env.p_up_pu[i]);
            prop_assert!(lo <= pcc && pcc <= hi, "t {}: {} {} {}", env.time_s[i], lo, pcc, hi);
            prop_assert!(lo >= p.p_min_pu && hi <= p.p_max_pu);
        }
    }

    #[test]
    fn compat_is_finite_and_clips_p_pcc((p, dt) in arb_params()) {
        let env = envelope::compute(&p, p.event_time_s + 1.5, dt, Compat::Dycov0d1f7f26).unwrap();
        let tv = p.tunnel_pu();
        for i in 0..env.time_s.len() {
            let (lo, pcc, hi) = (env.p_down_pu[i], env.p_pcc_pu[i], env.p_up_pu[i]);
            prop_assert!(lo.is_finite() && pcc.is_finite() && hi.is_finite());
            prop_assert!(pcc >= p.p_min_pu && pcc <= p.p_max_pu);
            // Each bound carries either the [Pmin, Pmax] or the ±(1 − tv) clip (note §1).
            let (floor, ceil) = (p.p_min_pu.min(-1.0 + tv), p.p_max_pu.max(1.0 - tv));
            prop_assert!(lo >= floor - 1e-15 && hi <= ceil + 1e-15);
        }
    }
}

// ---------------------------------------------------------------- (4) check()

#[test]
fn check_passes_the_nominal_curve() {
    let p = resource_params();
    let env = envelope::compute(&p, 1.315, 0.005, Compat::Physical).unwrap();
    let start = envelope::default_check_start_s(&p);
    assert!((start - 0.22).abs() < 1e-15);
    let r = envelope::check(&env, &env.time_s, &env.p_pcc_pu, start, 0.0).unwrap();
    assert!(r.pass, "{r:?}");
    assert_eq!(r.violations, 0);
    assert_eq!(r.first_violation_s, None);
    assert_eq!(r.worst_excursion_pu, 0.0);
    assert_eq!(r.samples_checked, 264 - 44);
    assert_eq!(r.samples_not_checked, 44);
    // Compat envelope too (it is also a valid band around its own P PCC).
    let c = envelope::compute(&p, 1.315, 0.005, Compat::Dycov0d1f7f26).unwrap();
    assert!(
        envelope::check(&c, &c.time_s, &c.p_pcc_pu, start, 0.0)
            .unwrap()
            .pass
    );
}

#[test]
fn check_reports_the_first_violation() {
    let p = resource_params();
    let env = envelope::compute(&p, 1.315, 0.005, Compat::Physical).unwrap();
    let start = envelope::default_check_start_s(&p);
    let k = 120;
    let mut trace = env.p_pcc_pu.clone();
    trace[k] = env.p_up_pu[k] + 0.01;
    trace[k + 30] = env.p_down_pu[k + 30] - 0.02;
    let r = envelope::check(&env, &env.time_s, &trace, start, 0.0).unwrap();
    assert!(!r.pass);
    assert_eq!(r.first_violation_s, Some(env.time_s[k]));
    assert_eq!(r.violations, 2);
    assert!((r.worst_excursion_pu - 0.02).abs() < 1e-12);
    assert_eq!(r.worst_excursion_s, Some(env.time_s[k + 30]));
    // A tolerance larger than both excursions passes.
    assert!(
        envelope::check(&env, &env.time_s, &trace, start, 0.025)
            .unwrap()
            .pass
    );
    // A non-finite value in the window is a violation.
    let mut nan = env.p_pcc_pu.clone();
    nan[200] = f64::NAN;
    let r = envelope::check(&env, &env.time_s, &nan, start, 0.0).unwrap();
    assert!(!r.pass);
    assert_eq!(r.first_violation_s, Some(env.time_s[200]));
}

#[test]
fn check_interpolates_and_ignores_pre_start_samples() {
    let p = resource_params();
    let env = envelope::compute(&p, 1.315, 0.005, Compat::Physical).unwrap();
    let start = envelope::default_check_start_s(&p);
    // A measured trace on a 1 ms grid, equal to the linearly interpolated nominal curve,
    // with garbage before the window (the band is zero-width there).
    let t: Vec<f64> = (0..=1315).map(|i| i as f64 * 1e-3).collect();
    let lerp = |x: f64| {
        let j = ((x / 0.005).floor() as usize).min(env.time_s.len() - 2);
        let w = (x - env.time_s[j]) / 0.005;
        env.p_pcc_pu[j] + w * (env.p_pcc_pu[j + 1] - env.p_pcc_pu[j])
    };
    let v: Vec<f64> = t
        .iter()
        .map(|&x| if x < start { 0.0 } else { lerp(x) })
        .collect();
    let r = envelope::check(&env, &t, &v, start, 1e-12).unwrap();
    assert!(r.pass, "{r:?}");
    assert_eq!(r.samples_checked, t.iter().filter(|&&x| x >= start).count());
    // The band right after start_s comes from samples at or after start_s: a measured sample
    // at 0.2212 s is judged against the 0.225 s band, not a blend with the pre-event P0.
    let env_late = envelope::compute(
        &EnvelopeParams {
            event_time_s: 0.2012,
            ..p
        },
        1.315,
        0.005,
        Compat::Physical,
    )
    .unwrap();
    let start_late = 0.2212;
    let r = envelope::check(
        &env_late,
        &[start_late],
        &[env_late.p_pcc_pu[45]],
        start_late,
        0.0,
    )
    .unwrap();
    assert_eq!(r.samples_checked, 1);
    assert!(r.pass, "{r:?}");
    // Nothing in the window: no verdict to pass.
    let r = envelope::check(&env, &t[..100], &v[..100], start, 0.0).unwrap();
    assert!(!r.pass);
    assert_eq!(r.samples_checked, 0);
}

#[test]
fn check_rejects_bad_inputs() {
    let env = envelope::compute(&resource_params(), 1.0, 0.005, Compat::Physical).unwrap();
    let field = |r: gfmcheck::Result<envelope::EnvelopeCheck>| match r {
        Err(Error::Envelope { param, .. }) => param,
        other => panic!("expected a settings error, got {other:?}"),
    };
    assert_eq!(
        field(envelope::check(&env, &[0.3, 0.4], &[0.8], 0.22, 0.0)),
        "p_pu"
    );
    assert_eq!(
        field(envelope::check(&env, &[0.3], &[0.8], 0.22, -1e-3)),
        "tol_pu"
    );
    assert_eq!(
        field(envelope::check(&env, &[0.3], &[0.8], f64::NAN, 0.0)),
        "start_s"
    );
    let mut broken = env.clone();
    broken.p_up_pu.pop();
    assert_eq!(
        field(envelope::check(&broken, &[0.3], &[0.8], 0.22, 0.0)),
        "envelope"
    );
}

// ---------------------------------------------------------------- (5) validation

#[test]
fn invalid_params_name_the_field() {
    let base = resource_params();
    let field = |p: EnvelopeParams, t_end: f64, dt: f64| {
        let names: Vec<&'static str> = [Compat::Physical, Compat::Dycov0d1f7f26]
            .into_iter()
            .map(|compat| match envelope::compute(&p, t_end, dt, compat) {
                Err(Error::Envelope {
                    param: field,
                    reason,
                    ..
                }) => {
                    assert!(!reason.is_empty());
                    field
                }
                other => panic!("{p:?}: expected a settings error, got {other:?}"),
            })
            .collect();
        assert_eq!(names[0], names[1]);
        names[0]
    };
    assert_eq!(
        field(EnvelopeParams { h_s: 0.0, ..base }, 1.0, 0.005),
        "h_s"
    );
    assert_eq!(
        field(EnvelopeParams { h_s: -1.0, ..base }, 1.0, 0.005),
        "h_s"
    );
    assert_eq!(
        field(EnvelopeParams { scr: 0.0, ..base }, 1.0, 0.005),
        "scr"
    );
    assert_eq!(
        field(EnvelopeParams { scr: -3.0, ..base }, 1.0, 0.005),
        "scr"
    );
    assert_eq!(field(base, 1.0, 0.0), "dt_s");
    assert_eq!(field(base, 1.0, -0.005), "dt_s");
    assert_eq!(field(base, 1.0, f64::NAN), "dt_s");
    assert_eq!(field(base, 1.0, 2.0), "dt_s");
    assert_eq!(field(base, 1.0, 1e-9), "dt_s");
    assert_eq!(field(base, 0.1, 0.005), "t_end_s");
    assert_eq!(field(base, f64::INFINITY, 0.005), "t_end_s");
    assert_eq!(field(EnvelopeParams { d: -1.0, ..base }, 1.0, 0.005), "d");
    assert_eq!(
        field(
            EnvelopeParams {
                d: f64::NAN,
                ..base
            },
            1.0,
            0.005
        ),
        "d"
    );
    assert_eq!(
        field(
            EnvelopeParams {
                dtheta_rad: 0.0,
                ..base
            },
            1.0,
            0.005
        ),
        "dtheta_deg"
    );
    assert_eq!(
        field(
            EnvelopeParams {
                dtheta_rad: 4.0,
                ..base
            },
            1.0,
            0.005
        ),
        "dtheta_deg"
    );
    assert_eq!(
        field(
            EnvelopeParams {
                wb_rad_s: 0.0,
                ..base
            },
            1.0,
            0.005
        ),
        "wb_rad_s"
    );
    assert_eq!(
        field(
            EnvelopeParams {
                ratio_min: 0.0,
                ..base
            },
            1.0,
            0.005
        ),
        "ratio_min"
    );
    assert_eq!(
        field(
            EnvelopeParams {
                p_max_pu: -2.0,
                ..base
            },
            1.0,
            0.005
        ),
        "p_max_pu"
    );
    assert_eq!(
        field(EnvelopeParams { p0_pu: 1.5, ..base }, 1.0, 0.005),
        "p0_pu"
    );
    assert_eq!(
        field(
            EnvelopeParams {
                emt_delay_s: -0.02,
                ..base
            },
            1.0,
            0.005
        ),
        "emt_delay_s"
    );
    assert_eq!(
        field(
            EnvelopeParams {
                event_time_s: -0.1,
                ..base
            },
            1.0,
            0.005
        ),
        "event_time_s"
    );
    assert_eq!(
        field(
            EnvelopeParams {
                xeff_pu: -0.1,
                ..base
            },
            1.0,
            0.005
        ),
        "xeff_pu"
    );
}

// ---------------------------------------------------------------- CLI-facing helpers

#[test]
fn compat_names_and_csv_output() {
    assert_eq!(Compat::default(), Compat::Physical);
    for c in [Compat::Physical, Compat::Dycov0d1f7f26] {
        assert_eq!(c.as_str().parse::<Compat>().unwrap(), c);
        assert_eq!(c.to_string(), c.as_str());
    }
    assert!("dycov-latest".parse::<Compat>().is_err());
    let p = EnvelopeParams {
        event_time_s: 0.01,
        ..resource_params()
    };
    let env = envelope::compute(&p, 0.01, 0.005, Compat::Physical).unwrap();
    let csv = env.to_csv();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], "time_s,p_pcc_pu,p_down_pu,p_up_pu");
    assert_eq!(lines.len(), 4);
    assert_eq!(lines[1], "0,0.8,0.8,0.8");
    assert_eq!(lines[3], "0.01,0.8,0.8,0.8");
}
