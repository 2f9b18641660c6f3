//! The steady state solved from the state-space matrices against independent phasor algebra.

mod common;
use common::close;
use gfmcheck::conditions::{GridImpedance, LcFilter, PqReference, TestConditions};
use gfmcheck::plant::Plant;
use nalgebra::DVector;
use proptest::prelude::*;

/// Complex helpers for the independent check.
fn cmul(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0)
}

#[test]
fn filter_steady_state_matches_phasor_circuit() {
    let mut c = TestConditions::new();
    c.filter = Some(LcFilter {
        l1_pu: 0.1,
        r1_pu: 0.005,
        cf_pu: 0.05,
        rf_pu: 0.01,
    });
    let p = Plant::new(&c).unwrap();
    let f = p.steady.filter.as_ref().unwrap();
    let (i1, i2, vcap) = (f.i1_pu, p.steady.i2_pu, f.vcap_pu);
    // Capacitor: i1 − i2 = j Cf vcap (steady state at ω = ωb).
    close("cap d", i1.x - i2.x, -0.05 * vcap.y, 1e-12);
    close("cap q", i1.y - i2.y, 0.05 * vcap.x, 1e-12);
    // Node: vt = vcap + Rf (i1 − i2); grid side: vt = vg + Zt i2.
    let zt = cmul((p.rt_pu(), p.lt_pu()), (i2.x, i2.y));
    close("vt d", p.steady.vc_pu.x, 1.0 + zt.0, 1e-12);
    close("vt q", p.steady.vc_pu.y, zt.1, 1e-12);
    // Inverter: vi = vt + (R1 + jL1) i1.
    let z1 = cmul((0.005, 0.1), (i1.x, i1.y));
    close("vi d", f.vi_pu.x, p.steady.vc_pu.x + z1.0, 1e-12);
    close("vi q", f.vi_pu.y, p.steady.vc_pu.y + z1.1, 1e-12);
    // And the state-space derivative vanishes there.
    let ss = p.state_space();
    let x = DVector::from_vec(vec![i1.x, i1.y, vcap.x, vcap.y, i2.x, i2.y]);
    let dx = &ss.a * x
        + &ss.b * DVector::from_vec(vec![f.vi_pu.x, f.vi_pu.y])
        + &ss.bg * DVector::from_vec(vec![1.0, 0.0]);
    assert!(dx.norm() < 1e-9, "dx = {dx}");
}

#[test]
fn magnitude_convention_scales_the_grid_impedance() {
    let mut c = TestConditions::new();
    c.zg = GridImpedance::Magnitude;
    let p = Plant::new(&c).unwrap();
    close(
        "|Zg|",
        (p.lg_pu.powi(2) + p.rg_pu.powi(2)).sqrt(),
        1.0 / 3.0,
        1e-12,
    );
    close("X/R", p.lg_pu / p.rg_pu, 6.0, 1e-12);
}

#[test]
fn impossible_operating_points_are_errors() {
    let mut c = TestConditions::new();
    c.scr = 1.0;
    c.p_pre_pu = 5.0;
    assert!(matches!(
        Plant::new(&c),
        Err(gfmcheck::Error::NoSteadyState(_))
    ));
    let mut c = TestConditions::new().with_dtheta_deg(180.0);
    c.scr = 3.0;
    assert!(matches!(
        Plant::new(&c),
        Err(gfmcheck::Error::Conditions {
            field: "dtheta_deg",
            ..
        })
    ));
    for (field, mutate) in [
        (
            "scr",
            (|c: &mut TestConditions| c.scr = 0.0) as fn(&mut TestConditions),
        ),
        ("xr", |c| c.xr = -1.0),
        ("l2_pu", |c| c.l2_pu = f64::NAN),
    ] {
        let mut c = TestConditions::new();
        mutate(&mut c);
        match Plant::new(&c) {
            Err(gfmcheck::Error::Conditions { field: f, .. }) => assert_eq!(f, field),
            other => panic!("{field}: expected a Conditions error, got {other:?}"),
        }
    }
}

proptest! {
    #[test]
    fn declared_power_is_delivered_at_the_declared_point(
        scr in 1.5f64..20.0, xr in 1.0f64..20.0, p in -1.0f64..1.0, q in -0.4f64..0.4, r in 0usize..3,
    ) {
        let mut c = TestConditions::new();
        c.scr = scr; c.xr = xr; c.p_pre_pu = p; c.q_pre_pu = q;
        c = c.with_pq_ref([PqReference::Poi, PqReference::Grid, PqReference::Terminal][r]);
        let Ok(plant) = Plant::new(&c) else { return Ok(()) };
        let s = &plant.steady;
        let v = match c.p_ref {
            PqReference::Grid => s.vg_pu,
            PqReference::Poi => s.v2_pu,
            PqReference::Terminal => s.vc_pu,
        };
        let i = s.i2_pu;
        // S = v i*: P = v·i, Q = vq id − vd iq
        prop_assert!((v.dot(&i) - p).abs() < 1e-10);
        prop_assert!((v.y * i.x - v.x * i.y - q).abs() < 1e-10);
    }

    #[test]
    fn p_and_q_can_be_referenced_at_different_points(
        scr in 1.5f64..20.0, xr in 1.0f64..20.0, p in -1.0f64..1.0, q in -0.4f64..0.4,
        rp in 0usize..3, rq in 0usize..3,
    ) {
        let refs = [PqReference::Poi, PqReference::Grid, PqReference::Terminal];
        let mut c = TestConditions::new();
        c.scr = scr; c.xr = xr; c.p_pre_pu = p; c.q_pre_pu = q;
        c.p_ref = refs[rp];
        c.q_ref = refs[rq];
        let Ok(plant) = Plant::new(&c) else { return Ok(()) };
        let s = &plant.steady;
        let at = |r: PqReference| match r {
            PqReference::Grid => s.vg_pu,
            PqReference::Poi => s.v2_pu,
            PqReference::Terminal => s.vc_pu,
        };
        let i = s.i2_pu;
        // P at its point, Q at its own (S = v i*).
        prop_assert!((at(c.p_ref).dot(&i) - p).abs() < 1e-10);
        let vq = at(c.q_ref);
        prop_assert!((vq.y * i.x - vq.x * i.y - q).abs() < 1e-10);
    }
}
