//! Helpers shared by the integration tests: the paper's base case and assertions.
#![allow(dead_code)]

use gfmcheck::conditions::{PqReference, TestConditions};
use gfmcheck::dq::Dq;
use gfmcheck::plant::Plant;

/// The paper's base case (SCR 3, X/R 6, L2 0.15, P_pre 1, Q_pre 0) at `dtheta_deg`, with the
/// operating point referenced at `pq_ref`.
pub fn base(dtheta_deg: f64, pq_ref: PqReference) -> Plant {
    let mut c = TestConditions::new().with_dtheta_deg(dtheta_deg);
    c = c.with_pq_ref(pq_ref);
    Plant::new(&c).expect("the paper's base case has a steady state")
}

/// `|a − b| ≤ tol`, with a message naming the quantity.
pub fn close(what: &str, a: f64, b: f64, tol: f64) {
    assert!(
        (a - b).abs() <= tol,
        "{what}: {a} vs {b} (|diff| = {:e} > {tol:e})",
        (a - b).abs()
    );
}

/// RK4 integration of eq. (i2_frozen), `di2/dt = A_g i2 + (ωb/Lt)(vc − vg)`, with `vc` held,
/// from `i0` over `t_s` seconds in `n` steps: the independent reference for closed forms.
pub fn rk4_held_voltage(p: &Plant, i0: Dq, vc: Dq, t_s: f64, n: usize) -> Dq {
    let (s, w, g) = (p.sigma_per_s(), p.omega_b_rad_s, p.grid_side_gain());
    let u = (vc - p.steady.vg_pu) * g;
    let f = |i: Dq| Dq::new(-s * i.x + w * i.y, -w * i.x - s * i.y) + u;
    let h = t_s / n as f64;
    let mut i = i0;
    for _ in 0..n {
        let k1 = f(i);
        let k2 = f(i + k1 * (h / 2.0));
        let k3 = f(i + k2 * (h / 2.0));
        let k4 = f(i + k3 * h);
        i += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
    }
    i
}

/// Random traces for round trips: 1 to `max_ch − 1` channels named by `name(i)` with units
/// cycling `units`, 2 to `max_n − 1` samples, strictly increasing time from 0 with random steps.
pub fn random_trace(
    max_ch: usize,
    max_n: usize,
    name: fn(usize) -> String,
    units: &'static [&'static str],
) -> impl proptest::strategy::Strategy<Value = gfmcheck::trace::Trace> {
    use proptest::prelude::*;
    (1usize..max_ch, 2usize..max_n).prop_flat_map(move |(n_ch, n)| {
        (
            proptest::collection::vec(1e-6f64..1e-2, n),
            proptest::collection::vec(proptest::collection::vec(-1e6f64..1e6, n), n_ch),
        )
            .prop_map(move |(steps, vals)| {
                let time_s = steps
                    .iter()
                    .scan(0.0, |t, h| {
                        let now = *t;
                        *t += h;
                        Some(now)
                    })
                    .collect();
                gfmcheck::trace::Trace::from_columns(
                    time_s,
                    vals.into_iter()
                        .enumerate()
                        .map(|(i, v)| (name(i), units[i % units.len()].to_string(), v)),
                )
            })
    })
}

/// `check` arguments for DyCoV's @b7576cb0 resource against that version's pack with the
/// resource's unit (D 152, H 3 s, Xeff 0.06 pu; −5° at SCR 2, P_pre 0.5, jump at 0.2 s).
pub const DYCOV_B7576CB0: &[&str] = &[
    "fixtures/external/dynawo-dycov-igfm1-b7576cb0/Overdamped_PhaseJump_DeltaP_event.csv",
    "--map",
    "p_poi=Ip PGU (pu)",
    "--rules",
    "rte-dycov-b7576cb0",
    "--i-max",
    "1.5",
    "--dtheta",
    "-5",
    "--jump-time",
    "0.2",
    "--scr",
    "2",
    "--f-nom",
    "50",
    "--p-pre",
    "0.5",
    "--unit-d",
    "152",
    "--unit-h",
    "3",
    "--unit-xeff",
    "0.06",
];
