//! The closed-form frozen-voltage response (eq. i2_soln, with the rotation sense corrected)
//! against a fine RK4 integration of eq. (i2_frozen), and its peak and t_lim against brute force.

mod common;
use common::{base, close, rk4_held_voltage};
use gfmcheck::conditions::PqReference;
use gfmcheck::dq::{rot, Dq};
use gfmcheck::ideal::IdealResponse;
use gfmcheck::plant::Plant;

fn rk4(p: &Plant, r: &IdealResponse, t_end: f64, n: usize) -> Dq {
    rk4_held_voltage(p, r.i2_0plus_pu, r.vc_0plus_pu, t_end, n)
}

#[test]
fn closed_form_equals_rk4_to_1e_6() {
    for (deg, pq) in [
        (-25.0, PqReference::Grid),
        (-60.0, PqReference::Poi),
        (15.0, PqReference::Terminal),
    ] {
        let p = base(deg, pq);
        let r = IdealResponse::new(&p);
        for t in [0.001, 0.004, 0.0083, 0.02, 0.05] {
            let num = rk4(&p, &r, t, 20_000);
            let err = (r.i2_at(t) - num).norm();
            assert!(err < 1e-6, "Δθ {deg}°, t {t}: |closed − RK4| = {err:e}");
        }
    }
}

#[test]
fn the_papers_printed_rotation_sense_does_not_solve_the_ode() {
    // eq. (i2_soln) as printed: i∞ + e^{−σt} R(−ω0 t)(i2(0+) − i∞).
    let p = base(-25.0, PqReference::Grid);
    let r = IdealResponse::new(&p);
    let t = 0.004;
    let printed = r.i2_inf_pu
        + rot(-p.omega_b_rad_s * t) * (r.i2_0plus_pu - r.i2_inf_pu) * (-p.sigma_per_s() * t).exp();
    let err = (printed - rk4(&p, &r, t, 20_000)).norm();
    assert!(err > 0.1, "the printed sign unexpectedly agrees: {err}");
}

#[test]
fn peak_and_t_lim_match_a_brute_force_scan() {
    let p = base(-25.0, PqReference::Poi);
    let r = IdealResponse::new(&p);
    let (dt, n) = (1e-7, 1_000_000); // 0.1 s at 0.1 µs
    let (mut best, mut tb) = (0.0, 0.0);
    let mut first = None;
    for k in 0..n {
        let t = k as f64 * dt;
        let m = r.i2_mag_at(t);
        if m > best {
            (best, tb) = (m, t);
        }
        if first.is_none() && m >= 1.2 {
            first = Some(t);
        }
    }
    let (peak, t_peak) = r.peak();
    close("I_max^ideal", peak, best, 1e-9);
    close("t_peak", t_peak, tb, 2e-6);
    close("t_lim", r.t_lim_s(1.2).unwrap(), first.unwrap(), 1.1e-7);
    assert!(
        r.t_lim_s(peak + 1e-3).is_none(),
        "a threshold above the peak is never reached"
    );
}

#[test]
fn positive_jump_reduces_the_current() {
    // δ decreases: the frozen response drives less power, |i2| stays below its pre-jump value
    // plus the ringing, which for +25° stays below I_th = 1.2.
    let p = base(25.0, PqReference::Poi);
    let r = IdealResponse::new(&p);
    assert!(r.i2_inf_pu.norm() < p.steady.i2_pu.norm());
    assert!(r.t_lim_s(1.2).is_none());
}
