//! The reference-model simulator: its integrator against the closed-form frozen-voltage
//! response (paper eqs. i2_soln, vmeas) and by step halving, every model's initial state an
//! equilibrium, model files, and the validation table's properties (the bound holds; direct
//! current enforcement comes close to it; the indirectly limited VSM needs more).

use gfmcheck::conditions::TestConditions;
use gfmcheck::dq::Dq;
use gfmcheck::ideal::IdealResponse;
use gfmcheck::plant::Plant;
use gfmcheck::sim::circuit::{grid_voltage, steady_state, Meas, Network};
use gfmcheck::sim::model::Model;
use gfmcheck::sim::validate::{self, ValidateSettings};
use gfmcheck::sim::{rates, run, Drive, SimSettings, Source};

/// A stiff source: the terminal voltage frozen at its pre-jump value (no filter).
struct Stiff(Dq);

impl Source for Stiff {
    fn n_states(&self) -> usize {
        0
    }
    fn eval(&self, _: &[f64], _: &Meas, _: &mut [f64]) -> Drive {
        Drive {
            u: self.0,
            limited: false,
            i_ref_pu: f64::NAN,
        }
    }
}

/// Largest error of |i2| and of P_poi over the first 50 ms after the jump against the closed
/// form, at step `h`.
fn stiff_error(h: f64) -> (f64, f64) {
    let plant = Plant::new(&TestConditions::new()).unwrap();
    let s = SimSettings {
        step_s: h,
        duration_s: 0.25,
        t0_s: 0.2,
        output_step_s: h,
    };
    let rec = run(
        &plant,
        &Stiff(plant.steady.vc_pu),
        &steady_state(&plant),
        &s,
    )
    .unwrap();
    let ideal = IdealResponse::new(&plant);
    let (mut ei, mut ep) = (0.0f64, 0.0f64);
    for (k, &t) in rec.t_s.iter().enumerate() {
        let after = t - rec.t0_s;
        if (0.0..=0.05).contains(&after) {
            ei = ei.max((rec.i2_pu[k] - ideal.i2_mag_at(after)).abs());
            ep = ep.max((rec.p_poi_pu[k] - ideal.powers_at(after).p_poi_pu).abs());
        }
    }
    (ei, ep)
}

#[test]
fn integrator_matches_the_closed_form_frozen_voltage_response() {
    // RK4 at 10 µs on a circuit whose fastest mode is ωb ≈ 377 rad/s plus the decay σ: the
    // error is far below anything a test reads.
    let (ei, ep) = stiff_error(1e-5);
    assert!(
        ei < 1e-9 && ep < 1e-9,
        "|i2| error {ei:e}, P_poi error {ep:e}"
    );
}

#[test]
fn step_halving_shows_fourth_order_convergence() {
    // Fourth order: halving the step divides the error by about 16 (≥ 10 accepted).
    let (e40, _) = stiff_error(4e-5);
    let (e20, _) = stiff_error(2e-5);
    assert!(
        e40 / e20 > 10.0,
        "error ratio {} (e40 {e40:e}, e20 {e20:e})",
        e40 / e20
    );
}

#[test]
fn every_model_starts_in_equilibrium() {
    // All derivatives ≈ 0 at the initial state, for P_pre 0.5 and 1.0 (network rates are
    // O(ωb/L) per pu, so 1e-7 pu/s is rounding).
    for kind in ["droop", "vsm", "hybrid"] {
        let model = Model::resolve(kind).unwrap();
        for p_pre in [0.5, 1.0] {
            let mut c = TestConditions::new();
            c.p_pre_pu = p_pre;
            let plant = Plant::new(&model.conditions(&c)).unwrap();
            let (src, x0) = model.build(&plant, 2.0).unwrap();
            let mut dx = vec![1.0; x0.len()];
            let net = Network::new(&plant);
            let vg = grid_voltage(0.0, 0.1, c.dtheta_rad);
            rates(&net, src.as_ref(), &x0, vg, plant.steady.vc_pu, &mut dx);
            let worst = dx.iter().fold(0.0f64, |a, d| a.max(d.abs()));
            assert!(
                worst < 1e-7,
                "{kind} at P_pre {p_pre}: largest rate {worst:e} ({dx:?})"
            );
        }
    }
}

#[test]
fn runs_hold_steady_until_the_jump_and_respect_the_limit() {
    // Before the jump P_poi stays at the declared P_pre; after it |i2| stays within 0.02 pu
    // of I_max (the `check` cross-check's tolerance) for every model.
    for kind in ["droop", "vsm", "hybrid"] {
        let model = Model::resolve(kind).unwrap();
        let s = SimSettings {
            duration_s: 0.3,
            ..SimSettings::default()
        };
        let (_, rec) = model.simulate(&TestConditions::new(), 1.3, &s).unwrap();
        let k0 = rec.t_s.partition_point(|t| *t < rec.t0_s);
        let drift = rec.p_poi_pu[..k0]
            .iter()
            .fold(0.0f64, |a, p| a.max((p - 1.0).abs()));
        assert!(drift < 1e-9, "{kind}: pre-jump drift {drift:e}");
        let top = rec.i2_pu[k0..].iter().copied().fold(0.0, f64::max);
        assert!(top > 1.29 && top <= 1.3 + 0.02, "{kind}: max |i2| {top}");
        assert!(
            rec.limited[k0..].contains(&1.0),
            "{kind}: the limiter never engaged"
        );
    }
}

#[test]
fn model_files_override_keys_and_refuse_bad_ones() {
    let m = Model::parse("m.toml", "kind = \"droop\"\n[droop]\nmp = 0.02\n").unwrap();
    let d = m.droop.unwrap();
    assert_eq!(d.mp, 0.02);
    assert_eq!(d.mq, Model::resolve("droop").unwrap().droop.unwrap().mq);
    let bad = |text: &str| Model::parse("m.toml", text).unwrap_err().to_string();
    let e = bad("kind = \"droop\"\n[droop]\nmpp = 0.02\n");
    assert!(e.contains("m.toml") && e.contains("mpp"), "{e}");
    let e = bad("kind = \"statcom\"\n");
    assert!(e.contains("line 1") && e.contains("statcom"), "{e}");
    let e = bad("kind = \"vsm\"\n[vsm]\nh_s = nan\n");
    assert!(e.contains("vsm.h_s") && e.contains("finite"), "{e}");
    let e = bad("kind = \"vsm\"\n[vsm]\nh_s = -1.0\n");
    assert!(e.contains("line 3") && e.contains("> 0"), "{e}");
    let e = bad("kind = \"vsm\"\n[droop]\nmp = 0.02\n");
    assert!(e.contains("droop") && e.contains("kind"), "{e}");
    assert!(Model::resolve("no-such-model").is_err());
}

/// `validate` on a 0.1 pu grid bisected to 0.01 pu, no trajectories kept.
fn coarse_sweep() -> ValidateSettings {
    ValidateSettings {
        i_step_pu: 0.1,
        bracket_pu: 0.01,
        plot_i_max_pu: vec![],
        ..ValidateSettings::default()
    }
}

#[test]
fn the_bound_holds_and_direct_current_enforcement_comes_close() {
    let models: Vec<(String, Model)> = ["droop", "vsm", "hybrid"]
        .iter()
        .map(|k| (k.to_string(), Model::resolve(k).unwrap()))
        .collect();
    let vs = coarse_sweep();
    let c = TestConditions::new();
    let v = validate::run(&models, &c, &Default::default(), &Default::default(), &vs).unwrap();
    let bound = v.bound_i_mono_pu.expect("the bound's measured I_mono");
    let row = |k: &str| v.models.iter().find(|m| m.model == k).unwrap();
    for m in &v.models {
        if let Some(i) = m.i_mono_pu {
            // No model is monotonic below the bound by more than its own |i2| overshoot.
            let over = m
                .runs
                .iter()
                .find(|r| r.i_max_pu == i)
                .and_then(|r| r.i2_max_pu)
                .unwrap()
                - i;
            assert!(
                i + over.max(0.0) >= bound - vs.bracket_pu,
                "{}: {i} (+{over}) vs bound {bound}",
                m.model
            );
        }
    }
    // The paper's point observations sit beside ours (A1 at 1.2 pu, B1 at 1.4 pu).
    for (k, at) in [("droop", "at 1.2 pu"), ("vsm", "at 1.4 pu")] {
        assert!(
            row(k)
                .notes
                .iter()
                .any(|n| n.contains(at) && n.contains("paper")),
            "{k}: {:?}",
            row(k).notes
        );
    }
    for k in ["droop", "hybrid"] {
        let i = row(k)
            .i_mono_pu
            .unwrap_or_else(|| panic!("{k}: {}", row(k).status));
        assert!(
            (i - bound).abs() / bound <= 0.10,
            "{k}: {i} vs bound {bound}"
        );
    }
    // Every run was read on its model's own geometric end: the unlimited reference ran (a
    // failed one would leave the window at the bound's start and count the tail of the
    // model's longer Proposition-1 dip behind its virtual impedance as a Phase-2 dip).
    for m in &v.models {
        // Only the paper's point observations: no failed reference run.
        assert!(
            m.notes.iter().all(|n| n.contains("the paper's PNNL model")),
            "{}: {:?}",
            m.model,
            m.notes
        );
        for r in &m.runs {
            let w = r.window_start_ms.expect("read on a window");
            assert!(
                w >= v.window_ms.unwrap().0 && w < 1e3 / 60.0,
                "{}: {w}",
                m.model
            );
        }
    }
}

/// The VSM's steady-state limit ImaxSS bounds its angle across Xe (asin(Xe·ImaxSS)) at the
/// PLL's speed: following the run's I_max it limits current almost directly and comes
/// close to the bound; held below the bound's I_mono it caps the recovery power at every
/// I_max, so no fast clamp makes it monotonic (a control deficiency, not a current one).
#[test]
fn the_vsm_steady_state_limit_decides_whether_it_can_recover() {
    let held = Model::parse(
        "held.toml",
        "schema = \"gfmcheck.model/1\"\nkind = \"vsm\"\n\
         [vsm]\nimax_ss_follows_i_max = false\nimax_ss_pu = 1.2\n",
    )
    .unwrap();
    let models = vec![
        ("vsm".to_string(), Model::resolve("vsm").unwrap()),
        ("held".to_string(), held),
    ];
    let vs = ValidateSettings {
        i_lo_pu: 1.3,
        i_hi_pu: 2.1,
        ..coarse_sweep()
    };
    let c = TestConditions::new();
    let v = validate::run(&models, &c, &Default::default(), &Default::default(), &vs).unwrap();
    let bound = v.bound_i_mono_pu.unwrap();
    let i = v.models[0]
        .i_mono_pu
        .expect("the VSM recovers within the range");
    assert!(
        i >= bound - vs.bracket_pu && i <= 1.1 * bound,
        "{i} vs {bound}"
    );
    assert_eq!(
        v.models[1].status, "none_in_range",
        "{:?}",
        v.models[1].runs
    );
    // More current does not remove its dip (0.1 pu and more, growing above 1.4 pu): current
    // is not what it lacks.
    let dips: Vec<f64> = v.models[1].runs.iter().filter_map(|r| r.dip_pu).collect();
    assert!(dips.iter().all(|d| *d >= 0.1), "{dips:?}");
    assert!(dips.last() >= dips.get(1), "{dips:?}");
}

#[test]
fn the_validation_page_and_csv_hold_the_table_and_the_trajectories() {
    let models = vec![("droop".to_string(), Model::resolve("droop").unwrap())];
    let vs = ValidateSettings {
        i_step_pu: 0.2,
        bracket_pu: 0.05,
        plot_i_max_pu: vec![1.3, 2.0],
        ..ValidateSettings::default()
    };
    let c = TestConditions::new();
    let v = validate::run(&models, &c, &Default::default(), &Default::default(), &vs).unwrap();
    let html = gfmcheck::report::validation::html(&v).unwrap();
    assert_eq!(html.matches("<svg").count(), 1, "one figure per model");
    assert!(html.contains("I_max = 1.300 pu") && html.contains("I_max = 2.000 pu"));
    assert!(html.contains("droop (REGFM_A1-like)") && html.contains("1.420"));
    let csv = gfmcheck::report::validation::trajectories_csv(&v).unwrap();
    assert!(csv.starts_with("model,i_max_pu,t_ms,p_poi_pu\n"));
    let rows = csv
        .lines()
        .skip(1)
        .filter(|l| l.starts_with("droop,1.3,"))
        .count();
    assert_eq!(rows, v.models[0].trajectories[0].t_ms.len());
    // JSON keys of the interface.
    let j = serde_json::to_value(&v).unwrap();
    assert!(j["bound_i_mono_pu"].is_number());
    for k in ["model", "i_mono_pu", "gap_pct", "status"] {
        assert!(j["models"][0].get(k).is_some(), "models[0].{k}");
    }
}

/// The rates of `kind` at its equilibrium with controller state `k` (after the network's six)
/// set to `f(its equilibrium value)`.
fn rates_with(kind: &str, k: usize, f: impl Fn(f64) -> f64) -> Vec<f64> {
    let model = Model::resolve(kind).unwrap();
    let plant = Plant::new(&model.conditions(&TestConditions::new())).unwrap();
    let (src, mut x) = model.build(&plant, 2.0).unwrap();
    x[6 + k] = f(x[6 + k]);
    let mut dx = vec![0.0; x.len()];
    let vg = grid_voltage(0.0, 0.1, 0.0);
    rates(
        &Network::new(&plant),
        src.as_ref(),
        &x,
        vg,
        plant.steady.vc_pu,
        &mut dx,
    );
    dx[6..].to_vec()
}

#[test]
fn controller_blocks_respond_as_computed_by_hand() {
    let w0 = 2.0 * std::f64::consts::PI * 60.0;
    // Droop (states Pf, Qf, Vf, xPmax, xPmin, xQmax, xQmin, δ, …): Pf 0.1 pu below Pref →
    // δ' = ω0·mp·0.1 = 377.0·0.01·0.1 rad/s; Pf' = −(−0.1)/TPf = 10 pu/s.
    let d = rates_with("droop", 0, |p| p - 0.1);
    assert!((d[7] - w0 * 0.01 * 0.1).abs() < 1e-9, "droop δ' {}", d[7]);
    assert!((d[0] - 10.0).abs() < 1e-6, "droop Pf' {}", d[0]);
    // Its P-overload PI: Pf at 2.6 pu, above Pmax 2.5 → xPmax' = kipmax·(2.5 − 2.6) = −0.01/s.
    let d = rates_with("droop", 0, |_| 2.6);
    assert!((d[3] + 0.1 * 0.1).abs() < 1e-12, "droop xPmax' {}", d[3]);
    // VSM (… xTp, Δωm at 8): Pf 0.1 below Pref → 2H Δωm' = 0.1 with H = 0.5 s → 0.1 /s.
    let d = rates_with("vsm", 0, |p| p - 0.1);
    assert!((d[8] - 0.1).abs() < 1e-9, "vsm Δωm' {}", d[8]);
    // Hybrid (Pg, Qg, Vf, xPLL, δPLL, Δωm at 5): the VSM branch's P 0.1 above its zero command
    // → Δωm' = −0.1/(2·0.8) = −0.0625 /s.
    let d = rates_with("hybrid", 0, |p| p + 0.1);
    assert!((d[5] + 0.0625).abs() < 1e-9, "hybrid Δωm' {}", d[5]);
}
