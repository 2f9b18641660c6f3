//! Proposition 1 in its exact form against its simplified statements and invariants.

mod common;
use common::{base, close};
use gfmcheck::conditions::{PqReference, TestConditions};
use gfmcheck::dip::proposition1;
use gfmcheck::plant::Plant;
use proptest::prelude::*;

#[test]
fn exact_and_simplified_coincide_when_q_is_referenced_at_the_grid() {
    let d = proposition1(&base(-25.0, PqReference::Grid));
    close("i2q(0-)", d.i2q_0minus_pu, 0.0, 1e-15);
    close("P_g(0+)", d.p_g_0plus_pu, d.p_g_0plus_simplified_pu, 1e-12);
    close(
        "P_poi(0+)",
        d.p_poi_0plus_pu,
        d.p_poi_0plus_simplified_pu,
        1e-12,
    );
}

#[test]
fn exact_and_simplified_differ_with_reactive_current() {
    // Q_pre = 0 at the POI leaves i2q(0−) ≠ 0: the simplified (ii) is then wrong by sinΔθ·i2q.
    let d = proposition1(&base(-25.0, PqReference::Poi));
    assert!(d.i2q_0minus_pu.abs() > 1e-3);
    let expected = (-25f64).to_radians().cos() * d.p_g_0minus_pu
        + (-25f64).to_radians().sin() * d.i2q_0minus_pu;
    close("exact P_g(0+)", d.p_g_0plus_pu, expected, 1e-12);
    assert!((d.p_g_0plus_pu - d.p_g_0plus_simplified_pu).abs() > 1e-2);
}

#[test]
fn poi_power_before_the_jump_equals_the_steady_state_v2_dot_i2() {
    // Independent: v2 = vg + (Rg + jLg) i2 in steady state, against the divider of eq. (vmeas).
    let p = base(-25.0, PqReference::Grid);
    let d = proposition1(&p);
    let i = p.steady.i2_pu;
    let v2 = (
        1.0 + p.rg_pu * i.x - p.lg_pu * i.y,
        p.rg_pu * i.y + p.lg_pu * i.x,
    );
    close(
        "P_poi(0-)",
        d.p_poi_0minus_pu,
        v2.0 * i.x + v2.1 * i.y,
        1e-12,
    );
}

proptest! {
    #[test]
    fn invariants_hold_for_any_operating_point(
        deg in -170.0f64..170.0, scr in 1.0f64..20.0, xr in 1.0f64..20.0, l2 in 0.02f64..0.3,
        p in -1.0f64..1.0, q in -0.5f64..0.5, r in 0usize..3,
    ) {
        let mut c = TestConditions::new().with_dtheta_deg(deg);
        c.scr = scr; c.xr = xr; c.l2_pu = l2; c.p_pre_pu = p; c.q_pre_pu = q;
        c = c.with_pq_ref([PqReference::Poi, PqReference::Grid, PqReference::Terminal][r]);
        let Ok(plant) = Plant::new(&c) else { return Ok(()) };
        let d = proposition1(&plant);
        // (i) terminal power invariant; POI step is γ times the grid step (|i2| and vc·i2 invariant)
        prop_assert!((d.p_c_0plus_pu - d.p_c_0minus_pu).abs() < 1e-12);
        let step = d.gamma * (d.p_g_0plus_pu - d.p_g_0minus_pu);
        prop_assert!((d.dp_poi_pu - step).abs() < 1e-12);
    }
}
