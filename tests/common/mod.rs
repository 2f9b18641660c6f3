//! Helpers shared by the integration tests: the paper's base case and assertions.
#![allow(dead_code)]

use gfmcheck::conditions::{PqReference, TestConditions};
use gfmcheck::plant::Plant;

/// The paper's base case (SCR 3, X/R 6, L2 0.15, P_pre 1, Q_pre 0) at `dtheta_deg`, with the
/// operating point referenced at `pq_ref`.
pub fn base(dtheta_deg: f64, pq_ref: PqReference) -> Plant {
    let mut c = TestConditions::new().with_dtheta_deg(dtheta_deg);
    c.pq_ref = pq_ref;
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
