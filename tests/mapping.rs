//! Channel mapping: aliases, derived power and current from phase and dq quantities (checked
//! against closed forms), unit and base conversions, the filter, and jump detection.

use gfmcheck::mapping::{space_vector, MappingSpec, SignConvention};
use gfmcheck::series::low_pass;
use gfmcheck::trace::Trace;
use proptest::prelude::*;
use std::f64::consts::{PI, SQRT_2};

fn trace(time_s: Vec<f64>, chans: Vec<(&str, &str, Vec<f64>)>) -> Trace {
    Trace::from_columns(
        time_s,
        chans
            .into_iter()
            .map(|(n, u, v)| (n.to_string(), u.to_string(), v)),
    )
}

fn spec(map: &[(&str, &str)]) -> MappingSpec {
    MappingSpec {
        map: map
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect(),
        ..MappingSpec::default()
    }
}

/// A balanced set: v = V̂ cos(ωt − k·120°), i = Î cos(ωt − k·120° − ψ).
fn balanced(
    v_peak: f64,
    i_peak: f64,
    psi: f64,
    unit_v: &'static str,
    unit_i: &'static str,
) -> Trace {
    let t: Vec<f64> = (0..200).map(|k| k as f64 * 1e-4).collect();
    let w = 2.0 * PI * 60.0;
    let ph = |amp: f64, shift: f64, k: usize| {
        t.iter()
            .map(|&x| amp * (w * x - k as f64 * 2.0 * PI / 3.0 - shift).cos())
            .collect::<Vec<_>>()
    };
    trace(
        t.clone(),
        vec![
            ("va", unit_v, ph(v_peak, 0.0, 0)),
            ("vb", unit_v, ph(v_peak, 0.0, 1)),
            ("vc", unit_v, ph(v_peak, 0.0, 2)),
            ("ia", unit_i, ph(i_peak, psi, 0)),
            ("ib", unit_i, ph(i_peak, psi, 1)),
            ("ic", unit_i, ph(i_peak, psi, 2)),
        ],
    )
}

#[test]
fn three_phase_power_and_current_match_closed_forms() {
    // Physical: p = Σ v·i = (3/2) V̂ Î cos ψ exactly (balanced); |i| = Î.
    let t = balanced(28.17, 2.5, 0.3, "kV", "kA");
    let mut s = spec(&[("p_abc", "va,vb,vc,ia,ib,ic"), ("i2_abc", "ia,ib,ic")]);
    s.p_base_mw = Some(100.0);
    s.i_base_ka = Some(2.0);
    let m = s.apply("syn", &t).unwrap();
    let p_mw = 1.5 * 28.17 * 2.5 * 0.3f64.cos();
    for (p, i) in m.p_poi_pu.iter().zip(m.i2_pu.as_ref().unwrap()) {
        assert!((p - p_mw / 100.0).abs() < 1e-9, "{p}");
        assert!((i - 2.5 / (SQRT_2 * 2.0)).abs() < 1e-12, "{i}");
    }
    // Peak-based pu: P_pu = (2/3) Σ v·i = V̂ Î cos ψ.
    let t = balanced(1.0, 1.2, 0.2, "pu", "pu");
    let m = spec(&[("p_abc", "va,vb,vc,ia,ib,ic"), ("i2_abc", "ia,ib,ic")])
        .apply("syn", &t)
        .unwrap();
    assert!((m.p_poi_pu[7] - 1.2 * 0.2f64.cos()).abs() < 1e-12);
    assert!((m.i2_pu.as_ref().unwrap()[7] - 1.2).abs() < 1e-12);
    assert!(m.provenance.iter().any(|p| p.contains("(2/3)")));
}

/// The phase voltages' space vector, `(2/3)(va + a·vb + a²·vc)`, is `V̂ e^{jωt}` for the
/// balanced set `V̂ cos(ωt − k·120°)`: its α and β components are `V̂ cos ωt` and `V̂ sin ωt`
/// (the angle the `jump_angle` cross-check demodulates), from `v_abc` alone (P mapped
/// otherwise) or from the voltages of `p_abc`, in any voltage unit. `i_abc` without `v_abc`
/// is refused, naming the fix.
#[test]
fn the_phase_voltages_give_the_voltage_vector() {
    let w = 2.0 * PI * 60.0;
    let check = |t: &Trace, amp: f64, ab: &[Vec<f64>; 2]| {
        for (k, x) in t.time_s.iter().enumerate() {
            assert!((ab[0][k] - amp * (w * x).cos()).abs() < 1e-9);
            assert!((ab[1][k] - amp * (w * x).sin()).abs() < 1e-9);
        }
    };
    let pu = balanced(1.02, 1.1, 0.3, "pu", "pu");
    let m = spec(&[("p_poi", "ia"), ("v_abc", "va,vb,vc")])
        .apply("syn", &pu)
        .unwrap();
    check(&pu, 1.02, m.v_alpha_beta.as_ref().unwrap());
    assert!(m.q_poi_pu.is_none());
    assert!((m.v_poi_pu.as_ref().unwrap()[5] - 1.02).abs() < 1e-12);
    let kv = balanced(28.17, 2.5, 0.3, "kV", "kA");
    let mut s = spec(&[("p_abc", "va,vb,vc,ia,ib,ic")]);
    s.p_base_mw = Some(100.0);
    check(
        &kv,
        28.17,
        s.apply("syn", &kv).unwrap().v_alpha_beta.as_ref().unwrap(),
    );
    let e = spec(&[("p_poi", "ia"), ("i_abc", "ia,ib,ic")])
        .apply("syn", &pu)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("i_abc is mapped without v_abc") && e.contains("v_abc=VA,VB,VC"),
        "{e}"
    );
}

/// v_abc + i_abc give P, Q, |i2| and |v|: for a balanced set with the current lagging by ψ,
/// `Q = (3/2) V̂ Î sin ψ` (physical) and `V̂ Î sin ψ` in peak-based pu.
#[test]
fn phase_quantities_give_the_operating_point() {
    let t = balanced(1.0, 1.2, 0.2, "pu", "pu");
    let m = spec(&[("v_abc", "va,vb,vc"), ("i_abc", "ia,ib,ic")])
        .apply("syn", &t)
        .unwrap();
    let q = m.q_poi_pu.as_ref().unwrap();
    let (i2, v) = (m.i2_pu.as_ref().unwrap(), m.v_poi_pu.as_ref().unwrap());
    for (k, qk) in q.iter().enumerate() {
        assert!((m.p_poi_pu[k] - 1.2 * 0.2f64.cos()).abs() < 1e-12);
        assert!((qk - 1.2 * 0.2f64.sin()).abs() < 1e-12, "{qk}");
        assert!((i2[k] - 1.2).abs() < 1e-12);
        assert!((v[k] - 1.0).abs() < 1e-12);
    }
    let t = balanced(28.17, 2.5, 0.3, "kV", "kA");
    let mut s = spec(&[("v_abc", "va,vb,vc"), ("i_abc", "ia,ib,ic")]);
    s.p_base_mw = Some(100.0);
    s.i_base_ka = Some(2.0);
    let m = s.apply("syn", &t).unwrap();
    let q_mvar = 1.5 * 28.17 * 2.5 * 0.3f64.sin();
    assert!((m.q_poi_pu.as_ref().unwrap()[5] - q_mvar / 100.0).abs() < 1e-9);
    assert!(m.v_poi_pu.is_none(), "no voltage base: |v| is not made up");
    // Without a current channel the trace is power-only, said in the provenance.
    let t = trace(vec![0.0, 1.0], vec![("P_poi", "pu", vec![1.0, 1.0])]);
    let m = spec(&[]).apply("syn", &t).unwrap();
    assert!(m.i2_pu.is_none());
    assert!(m.provenance.iter().any(|p| p.contains("power-only")));
}

/// Unit-less pu phase columns with the power unit declared as pu get the pu factor (2/3), and
/// an explicit `i2` is not overridden by `i_abc`.
#[test]
fn declared_pu_and_explicit_current_win() {
    let mut t = balanced(1.0, 1.2, 0.2, "", "");
    t.channels.push(gfmcheck::trace::Channel {
        name: "I_rms".into(),
        unit: "pu".into(),
        values: vec![0.7; t.time_s.len()],
    });
    let mut s = spec(&[
        ("v_abc", "va,vb,vc"),
        ("i_abc", "ia,ib,ic"),
        ("i2", "I_rms"),
    ]);
    s.p_unit = Some("pu".into());
    let m = s.apply("syn", &t).unwrap();
    assert!(
        (m.p_poi_pu[3] - 1.2 * 0.2f64.cos()).abs() < 1e-12,
        "{}",
        m.p_poi_pu[3]
    );
    assert!((m.q_poi_pu.as_ref().unwrap()[3] - 1.2 * 0.2f64.sin()).abs() < 1e-12);
    assert_eq!(m.i2_pu.as_ref().unwrap()[3], 0.7);
}

#[test]
fn dq_power_and_magnitude() {
    let t = trace(
        vec![0.0, 1e-3],
        vec![
            ("vd", "pu", vec![1.0, 1.0]),
            ("vq", "pu", vec![0.1, 0.0]),
            ("id", "pu", vec![0.9, 1.0]),
            ("iq", "pu", vec![-0.2, 0.3]),
        ],
    );
    let m = spec(&[("p_dq", "vd,vq,id,iq"), ("i2_dq", "id,iq")])
        .apply("syn", &t)
        .unwrap();
    assert!((m.p_poi_pu[0] - (0.9 - 0.02)).abs() < 1e-15);
    assert!((m.i2_pu.as_ref().unwrap()[1] - (1.0f64 + 0.09).sqrt()).abs() < 1e-15);
}

#[test]
fn aliases_sums_signs_and_units() {
    let t = trace(
        vec![0.0, 1.0],
        vec![
            ("Pa", "MW", vec![10.0, 11.0]),
            ("Pb", "MW", vec![10.0, 11.0]),
            ("Pc", "MW", vec![10.0, 11.0]),
            ("I_POI [kA]", "kA", vec![1.0, 1.1]),
        ],
    );
    let mut s = spec(&[("p_poi", "Pa+Pb+Pc"), ("i2", "I_POI [kA]")]);
    s.p_base_mw = Some(30.0);
    s.i_base_ka = Some(1.0);
    s.sign = SignConvention::Load;
    let m = s.apply("syn", &t).unwrap();
    assert_eq!(m.p_poi_pu, vec![-1.0, -1.1]);
    assert_eq!(m.i2_pu, Some(vec![1.0, 1.1]));
    // Alias proposal: one candidate each.
    let t = trace(
        vec![0.0, 1.0],
        vec![
            ("P_poi", "pu", vec![1.0, 1.0]),
            ("i2", "pu", vec![1.0, 1.0]),
            ("Q", "pu", vec![0.0, 0.0]),
        ],
    );
    let m = MappingSpec::default().apply("syn", &t).unwrap();
    assert!(m.provenance.iter().any(|p| p.contains("alias")));
}

#[test]
fn mapping_errors_list_candidates_and_fixes() {
    let t = trace(
        vec![0.0, 1.0],
        vec![
            ("P", "pu", vec![1.0, 1.0]),
            ("Ppoi", "pu", vec![1.0, 1.0]),
            ("i2", "pu", vec![1.0, 1.0]),
        ],
    );
    let e = MappingSpec::default().apply("f.csv", &t).unwrap_err();
    assert!(
        e.message.contains("ambiguous") && e.message.contains("Ppoi"),
        "{e}"
    );
    let e = spec(&[("p_poi", "nope")]).apply("f.csv", &t).unwrap_err();
    assert!(e.fix.contains("Ppoi"), "{e}");
    let e = spec(&[("bogus", "P")]).apply("f.csv", &t).unwrap_err();
    assert!(e.message.contains("unknown mapping key"), "{e}");
    let t = trace(
        vec![0.0, 1.0],
        vec![
            ("P", "MW", vec![1.0, 1.0]),
            ("i2", "furlong", vec![1.0, 1.0]),
        ],
    );
    let e = spec(&[("p_poi", "P")]).apply("f.csv", &t).unwrap_err();
    assert!(e.fix.contains("p_base_mw"), "{e}");
    let mut s = spec(&[("p_poi", "P")]);
    s.p_base_mw = Some(1.0);
    let e = s.apply("f.csv", &t).unwrap_err();
    assert!(e.message.contains("unknown current unit"), "{e}");
}

#[test]
fn jump_is_detected_from_the_angle_step() {
    let time: Vec<f64> = (0..100).map(|k| k as f64 * 1e-3).collect();
    let angle: Vec<f64> = time
        .iter()
        .map(|&t| if t < 0.0405 { 179.0 } else { -156.0 })
        .collect();
    let t = trace(
        time,
        vec![
            ("P", "pu", vec![1.0; 100]),
            ("I", "pu", vec![1.0; 100]),
            ("ang", "deg", angle),
        ],
    );
    let m = spec(&[("p_poi", "P"), ("i2", "I"), ("angle", "ang")])
        .apply("syn", &t)
        .unwrap();
    assert_eq!(m.jump_time_s, Some(0.041));
}

#[test]
fn low_pass_matches_the_closed_form_step_response() {
    // Step of height 1 at t = 0+ on a linear-in-between grid: y(t) = 1 − e^{−t/τ} after the
    // first (ramp) interval; compare at the nodes using the exact ramp-then-step solution.
    let h = 1e-4;
    let tau = 1e-3;
    let time: Vec<f64> = (0..200).map(|k| k as f64 * h).collect();
    let mut x: Vec<f64> = (0..200).map(|k| if k == 0 { 0.0 } else { 1.0 }).collect();
    low_pass(&time, &mut x, tau);
    // Ramp over [0, h] then constant: y(h) = 1 − τ/h (1 − e^{−h/τ}), y(t) = 1 − (1 − y(h)) e^{−(t−h)/τ}.
    let yh = 1.0 - tau / h * (1.0 - (-h / tau).exp());
    for (k, &y) in x.iter().enumerate().skip(1) {
        let exact = 1.0 - (1.0 - yh) * (-(time[k] - h) / tau).exp();
        assert!((y - exact).abs() < 1e-12, "k {k}: {y} vs {exact}");
    }
}

proptest! {
    #[test]
    fn space_vector_is_the_phase_peak_of_any_balanced_set(amp in 0.0f64..10.0, th in -PI..PI) {
        let s = space_vector(amp * th.cos(), amp * (th - 2.0 * PI / 3.0).cos(), amp * (th + 2.0 * PI / 3.0).cos());
        prop_assert!((s - amp).abs() < 1e-9 * amp.max(1.0));
    }

    #[test]
    fn per_unit_results_do_not_depend_on_the_physical_base(scale in 0.1f64..1000.0) {
        let t = |k: f64| trace(vec![0.0, 1.0], vec![("P", "MW", vec![50.0 * k, 60.0 * k]), ("I", "kA", vec![1.0 * k, 1.2 * k])]);
        let mut s = spec(&[("p_poi", "P"), ("i2", "I")]);
        s.p_base_mw = Some(50.0);
        s.i_base_ka = Some(1.0);
        let a = s.apply("a", &t(1.0)).unwrap();
        s.p_base_mw = Some(50.0 * scale);
        s.i_base_ka = Some(scale);
        let b = s.apply("b", &t(scale)).unwrap();
        for (x, y) in a.p_poi_pu.iter().zip(&b.p_poi_pu) { prop_assert!((x - y).abs() < 1e-12); }
        for (x, y) in a.i2_pu.iter().flatten().zip(b.i2_pu.iter().flatten()) { prop_assert!((x - y).abs() < 1e-12); }
    }
}

// ---------------------------------------------------------------------------------------------
// The mapping cases of issue 10, one test each.

/// A two-group trace in pu: P3:PIBR1_2, P3:Q, P4:Q and a current P3:I, each value known.
fn grouped() -> Trace {
    let t: Vec<f64> = (0..5).map(|k| k as f64 * 0.01).collect();
    trace(
        t,
        vec![
            ("P3:PIBR1_2", "pu", vec![0.5; 5]),
            ("P3:Q", "pu", vec![0.1; 5]),
            ("P4:Q", "pu", vec![0.2; 5]),
            ("P3:I", "pu", vec![1.1; 5]),
        ],
    )
}

/// The message of mapping `map` over [`grouped`], which must fail.
fn grouped_error(map: &[(&str, &str)]) -> String {
    spec(map).apply("f", &grouped()).unwrap_err().to_string()
}

#[test]
fn a_channel_is_mapped_by_its_description_alone() {
    let t = grouped();
    let m = spec(&[("p_poi", "PIBR1_2"), ("i2", "I")])
        .apply("f", &t)
        .unwrap();
    assert_eq!(m.p_poi_pu, vec![0.5; 5]);
    assert_eq!(m.i2_pu.unwrap(), vec![1.1; 5]);
    // Q is the description of two channels: the group prefix disambiguates.
    let e = grouped_error(&[("p_poi", "Q")]);
    assert!(
        e.contains("ambiguous") && e.contains("P3:Q") && e.contains("P4:Q"),
        "{e}"
    );
    let m = spec(&[("p_poi", "P4:Q"), ("i2", "I")])
        .apply("f", &t)
        .unwrap();
    assert_eq!(m.p_poi_pu, vec![0.2; 5]);
}

#[test]
fn keep_takes_a_description_alone() {
    use gfmcheck::trace::{delimited, ReadOptions};
    let csv = b"time,P3:PIBR1_2,P3:Q,P4:Q\n0,1,2,3\n0.01,1,2,3\n";
    let keep = |k: &str| ReadOptions {
        keep: Some(vec![k.to_string()]),
        ..ReadOptions::default()
    };
    let t = delimited::parse_bytes("f.csv", csv, &keep("PIBR1_2")).unwrap();
    let names: Vec<&str> = t.channels.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names, ["P3:PIBR1_2"]);
    let e = delimited::parse_bytes("f.csv", csv, &keep("Q"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("ambiguous") && e.contains("P4:Q"), "{e}");
}

#[test]
fn expressions_take_sums_differences_and_constant_factors() {
    let t = grouped();
    let p = |expr: &str| {
        spec(&[("p_poi", expr), ("i2", "I")])
            .apply("f", &t)
            .unwrap()
            .p_poi_pu[0]
    };
    // By hand: PIBR1_2 = 0.5, P3:Q = 0.1, P4:Q = 0.2.
    assert!((p("2*PIBR1_2") - 1.0).abs() < 1e-15);
    assert!((p("PIBR1_2*2") - 1.0).abs() < 1e-15);
    assert!((p("PIBR1_2/4") - 0.125).abs() < 1e-15);
    assert!((p("PIBR1_2 - P3:Q") - 0.4).abs() < 1e-15);
    assert!((p("-P3:Q+P4:Q") - 0.1).abs() < 1e-15);
    assert!((p("0.5*P3:Q + 0.5*P4:Q - 1e-1*PIBR1_2") - 0.1).abs() < 1e-15);
    assert!((p("P3:PIBR1_2+P3:Q+P4:Q") - 0.8).abs() < 1e-15);
    let e = grouped_error(&[("p_poi", "2*nope"), ("i2", "I")]);
    assert!(e.contains("not in the file") && e.contains("A+B+C"), "{e}");
}

#[test]
fn the_readers_time_column_can_be_mapped() {
    use gfmcheck::trace::{delimited, ReadOptions};
    let csv = b"time_s,P_poi_pu,i2_pu\n0,1,1\n0.01,1,1\n0.02,1,1\n";
    let t = delimited::parse_bytes("f.csv", csv, &ReadOptions::default()).unwrap();
    let m = spec(&[("time", "time_s")]).apply("f.csv", &t).unwrap();
    assert_eq!(*m.time_s, vec![0.0, 0.01, 0.02]);
    assert!(m.provenance.iter().any(|p| p.contains("own time axis")));
}

#[test]
fn units_are_inferred_from_names_and_stated() {
    let t: Vec<f64> = vec![0.0, 0.01];
    let tr = trace(
        t.clone(),
        vec![("P_poi_pu", "", vec![0.9; 2]), ("I (kA)", "", vec![2.0; 2])],
    );
    let m = MappingSpec {
        i_base_ka: Some(4.0),
        ..spec(&[("p_poi", "P_poi_pu"), ("i2", "I (kA)")])
    }
    .apply("f", &tr)
    .unwrap();
    assert_eq!(m.p_poi_pu, vec![0.9; 2]);
    assert_eq!(m.i2_pu.unwrap(), vec![0.5; 2], "2 kA over a 4 kA base");
    assert!(m
        .provenance
        .iter()
        .any(|p| p == "unit of 'P_poi_pu' inferred from its name: pu"));
    assert!(m
        .provenance
        .iter()
        .any(|p| p.contains("'I (kA)' inferred from its name: kA")));
    // A power in MW by its bracket needs the base, as a stated MW does.
    let tr = trace(
        t,
        vec![("P [MW]", "", vec![50.0; 2]), ("i2_pu", "", vec![1.0; 2])],
    );
    let e = spec(&[("p_poi", "P [MW]")])
        .apply("f", &tr)
        .unwrap_err()
        .to_string();
    assert!(e.contains("no power base"), "{e}");
}

#[test]
fn phase_lists_give_their_order_in_the_message() {
    let e = grouped_error(&[("p_abc", "PIBR1_2")]);
    assert!(e.contains("VA,VB,VC,IA,IB,IC"), "{e}");
    let e = grouped_error(&[("p_poi", "PIBR1_2"), ("i2_dq", "I")]);
    assert!(e.contains("ID,IQ"), "{e}");
}

#[test]
fn a_hostile_expression_is_refused_or_parsed_in_bounded_time() {
    // 65 signs are refused; 63 between names that never resolve are tried (the memoised
    // split stays quadratic) and refused as not in the file.
    let many = vec!["x"; 66].join("+");
    let e = grouped_error(&[("p_poi", &many), ("i2", "I")]);
    assert!(e.contains("too long") && e.contains("64 operators"), "{e}");
    let near = vec!["x"; 64].join("-");
    let e = grouped_error(&[("p_poi", &near), ("i2", "I")]);
    assert!(e.contains("not in the file"), "{e}");
    let long = "P".repeat(2000);
    let e = grouped_error(&[("p_poi", &long), ("i2", "I")]);
    assert!(e.contains("2000 characters"), "{e}");
}

/// Fuzz finding (fuzz/artifacts/mapping, `scripts/fuzz.sh`): a multi-byte character right
/// after a sign was sliced through when looking for a factor. Now an error naming the file.
#[test]
fn a_multibyte_character_in_an_expression_is_an_error_not_a_panic() {
    let t = grouped();
    for expr in ["a+b-cśҚ2f", "PIBR1_2*ś", "ś/2", "2*ś"] {
        let e = spec(&[("p_poi", expr), ("i2", "I")])
            .apply("f", &t)
            .unwrap_err();
        assert!(e.to_string().contains("not in the file"), "{expr}: {e}");
    }
}

#[test]
fn an_expression_that_overflows_is_refused() {
    let e = grouped_error(&[("p_poi", "1e308*P3:I + 1e308*P3:I"), ("i2", "I")]);
    assert!(e.contains("overflows to inf at sample 1"), "{e}");
}
