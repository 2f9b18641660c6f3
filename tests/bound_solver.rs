//! The Clarabel solution of the Phase-2 SOCP against independent checks: residuals, an RK4
//! integration of the continuous dynamics, a dense KKT solve of the unconstrained LQ problem,
//! and the objective against quadrature of eq. (ocp)'s integrals.

mod common;
use common::{base, close, rk4_held_voltage};
use gfmcheck::bound::formulation::{i2_index, vc_index, Cone, Phase2Problem, Qp};
use gfmcheck::bound::{self, solve::solve, BoundOutcome, BoundSettings, Setup};
use gfmcheck::conditions::PqReference;
use gfmcheck::dq::Dq;
use gfmcheck::plant::Plant;
use nalgebra::{DMatrix, DVector};

fn coarse() -> BoundSettings {
    BoundSettings {
        step_s: 4e-4,
        ..BoundSettings::default()
    }
}

fn setup(p: &Plant, s: &BoundSettings, i_max: Option<f64>) -> Phase2Problem {
    match bound::problem(p, s, i_max).unwrap() {
        Setup::Limited(prob, _) => *prob,
        Setup::NoLimitingPhase(_) => panic!("the base case has a limiting phase"),
    }
}

fn objective(qp: &Qp, x: &[f64]) -> f64 {
    let mut f: f64 = qp.q.iter().zip(x).map(|(a, b)| a * b).sum();
    for &(r, c, v) in &qp.p {
        f += if r == c {
            0.5 * v * x[r] * x[r]
        } else {
            v * x[r] * x[c]
        };
    }
    f
}

#[test]
fn residuals_are_below_1e_6_and_the_current_limit_binds() {
    let p = base(-25.0, PqReference::Poi);
    let BoundOutcome::Limited(b) =
        bound::compute(&p, &BoundSettings::default(), Some(1.3)).unwrap()
    else {
        panic!("limited")
    };
    assert!(b.residuals.dynamics_pu < 1e-6, "{:?}", b.residuals);
    assert!(b.residuals.current_violation_pu < 1e-6, "{:?}", b.residuals);
    assert!(b.residuals.voltage_violation_pu < 1e-6, "{:?}", b.residuals);
    let prob = setup(&p, &BoundSettings::default(), Some(1.3));
    let out = solve(&prob.formulate(), 1.3).unwrap();
    let peak = (1..=prob.intervals())
        .map(|k| Dq::new(out.x[i2_index(k)], out.x[i2_index(k) + 1]).norm())
        .fold(0.0, f64::max);
    close("active current limit", peak, 1.3, 1e-6);
}

#[test]
fn exact_zoh_matches_rk4_of_the_continuous_dynamics() {
    let p = base(-25.0, PqReference::Poi);
    let prob = setup(&p, &coarse(), Some(1.3));
    let x = solve(&prob.formulate(), 1.3).unwrap().x;
    let mut start = prob.i2_0_pu;
    for (k, &h) in prob.hs.iter().enumerate() {
        let vc = Dq::new(x[vc_index(k)], x[vc_index(k) + 1]);
        let i = rk4_held_voltage(&p, start, vc, h, 200);
        let sol = Dq::new(x[i2_index(k + 1)], x[i2_index(k + 1) + 1]);
        assert!(
            (i - sol).norm() < 1e-7,
            "interval {k}: {:e}",
            (i - sol).norm()
        );
        start = sol;
    }
}

#[test]
fn unconstrained_optimum_equals_the_dense_kkt_solution() {
    let p = base(-25.0, PqReference::Poi);
    let mut prob = setup(&p, &coarse(), None);
    prob.v_max_pu = None;
    let qp = prob.formulate();
    assert_eq!(qp.cones, vec![Cone::Zero(qp.b.len())]);
    let clarabel = solve(&qp, f64::INFINITY).unwrap().x;
    let (n, m) = (qp.n, qp.b.len());
    let mut kkt = DMatrix::zeros(n + m, n + m);
    for &(r, c, v) in &qp.p {
        kkt[(r, c)] += v;
        if r != c {
            kkt[(c, r)] += v;
        }
    }
    for &(r, c, v) in &qp.a {
        kkt[(n + r, c)] += v;
        kkt[(c, n + r)] += v;
    }
    let rhs = DVector::from_iterator(n + m, qp.q.iter().map(|v| -v).chain(qp.b.iter().copied()));
    let lq = kkt
        .lu()
        .solve(&rhs)
        .expect("KKT of an equality-constrained strictly convex QP is regular");
    let err = (0..n)
        .map(|j| (lq[j] - clarabel[j]).abs())
        .fold(0.0, f64::max);
    assert!(err < 1e-6, "max |x_LQ − x_Clarabel| = {err:e}");
    // A current limit far above the unconstrained peak does not change the optimum.
    let peak = (1..=prob.intervals())
        .map(|k| Dq::new(lq[i2_index(k)], lq[i2_index(k) + 1]).norm())
        .fold(0.0, f64::max);
    prob.i_max_pu = Some(peak + 0.5);
    let capped = solve(&prob.formulate(), peak + 0.5).unwrap().x;
    let err = (0..n)
        .map(|j| (lq[j] - capped[j]).abs())
        .fold(0.0, f64::max);
    assert!(err < 1e-5, "inactive cone moved the optimum by {err:e}");
}

#[test]
fn objective_matches_quadrature_of_the_ocp_integrals() {
    // Differences of the QP objective between two arbitrary points equal differences of J
    // computed from eq. (ocp) directly: Simpson quadrature of |vc − vc_ref|², finite-difference
    // rate term with its anchor, and the terminal penalty.
    let p = base(-25.0, PqReference::Poi);
    let prob = setup(&p, &coarse(), Some(1.3));
    let qp = prob.formulate();
    let pseudo = |seed: u64| -> Vec<f64> {
        let mut s = seed;
        (0..qp.n)
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 0.5
            })
            .collect()
    };
    let j = |x: &[f64]| {
        let v = |k: usize| Dq::new(x[vc_index(k)], x[vc_index(k) + 1]);
        let (mut total, mut tau) = (0.0, 0.0);
        for (k, &h) in prob.hs.iter().enumerate() {
            let n = 64;
            for m in 0..=n {
                let wgt = if m == 0 || m == n {
                    1.0
                } else if m % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
                let t = tau + h * m as f64 / n as f64;
                total += wgt * h / (3.0 * n as f64) * (v(k) - prob.vc_ref(t)).norm_squared();
            }
            if k > 0 {
                total += prob.w_r * (v(k) - v(k - 1)).norm_squared() / (0.5 * (prob.hs[k - 1] + h));
            }
            tau += h;
        }
        total += prob.w_r * (v(0) - prob.vc_0plus_pu).norm_squared() / (0.5 * prob.hs[0]);
        let e = Dq::new(
            x[i2_index(prob.intervals())],
            x[i2_index(prob.intervals()) + 1],
        ) - prob.i2_ss_pu;
        total + prob.w_t * (e.transpose() * prob.q_t * e)[0]
    };
    let (x1, x2) = (pseudo(1), pseudo(2));
    let lhs = objective(&qp, &x1) - objective(&qp, &x2);
    let rhs = j(&x1) - j(&x2);
    close("ΔJ", lhs, rhs, 1e-9 * rhs.abs().max(1.0));
}

#[test]
fn i_max_below_i_th_and_v_max_below_steady_state_are_errors() {
    let p = base(-25.0, PqReference::Poi);
    let e = bound::compute(&p, &BoundSettings::default(), Some(1.1)).unwrap_err();
    assert!(
        matches!(
            e,
            gfmcheck::Error::Settings {
                field: "i_max_pu",
                ..
            }
        ),
        "{e}"
    );
    let s = BoundSettings {
        v_max_pu: 0.9,
        ..BoundSettings::default()
    };
    let e = bound::compute(&p, &s, Some(1.3)).unwrap_err();
    assert!(
        matches!(
            e,
            gfmcheck::Error::Settings {
                field: "v_max_pu",
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn positive_jump_has_no_limiting_phase() {
    let p = base(25.0, PqReference::Poi);
    assert!(matches!(
        bound::compute(&p, &BoundSettings::default(), Some(1.3)).unwrap(),
        BoundOutcome::NoLimitingPhase { .. }
    ));
}

#[test]
fn a_limit_above_the_current_ceiling_is_the_unconstrained_problem() {
    // A huge radius would degrade Clarabel's scaling (AlmostSolved); above the ceiling the
    // cone is dropped and the answer is the unconstrained one, Solved.
    let p = base(-25.0, PqReference::Poi);
    let s = coarse();
    let get = |i: Option<f64>| match bound::compute(&p, &s, i).unwrap() {
        BoundOutcome::Limited(b) => b,
        BoundOutcome::NoLimitingPhase { .. } => panic!("limited"),
    };
    let (huge, free) = (get(Some(1e9)), get(None));
    assert_eq!(huge.solver_status, gfmcheck::bound::SolveStatus::Solved);
    close("P_min", huge.p_min_ph2_pu, free.p_min_ph2_pu, 1e-9);
}

proptest::proptest! {
    #[test]
    fn no_admissible_voltage_drives_the_current_past_the_ceiling(
        seed in 0u64..1000, scr in 1.5f64..10.0, xr in 1.0f64..15.0,
    ) {
        let mut c = gfmcheck::conditions::TestConditions::new();
        c.scr = scr;
        c.xr = xr;
        let Ok(p) = Plant::new(&c) else { return Ok(()) };
        let g = gfmcheck::bound::zoh::GridSide::of(&p);
        let v_max = 1.3;
        let mut i = p.steady.i2_pu;
        let ceiling = bound::current_ceiling_pu(&p, i.norm(), v_max);
        let mut s = seed;
        for _ in 0..400 {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            let ang = (s >> 11) as f64 / (1u64 << 53) as f64 * std::f64::consts::TAU;
            // worst case pushes with full magnitude; random angles, held for 0.2 ms
            i = g.advance(i, Dq::new(ang.cos(), ang.sin()) * v_max, 2e-4);
            proptest::prop_assert!(i.norm() <= ceiling + 1e-12);
        }
    }
}

/// After a positive jump P must fall, so the Phase-2 quantity is the largest P_poi in the
/// window (the excursion against the opposing direction), and the geometric excursion ends
/// when P falls back to P_pre. Checked on the samples of the solved trajectory.
#[test]
fn a_positive_jump_reads_its_non_opposing_extreme() {
    let c = gfmcheck::conditions::TestConditions::new().with_dtheta_deg(60.0);
    let p = Plant::new(&c).unwrap();
    let s = coarse();
    let BoundOutcome::Limited(b) = bound::compute(&p, &s, Some(1.5)).unwrap() else {
        panic!("+60° limits the current");
    };
    assert_eq!(b.opposing_sign, -1.0);
    let in_window = b
        .trajectory
        .iter()
        .filter(|x| x.t_s >= b.window_start_s && x.t_s <= b.window_end_s);
    let (lo, hi) = in_window.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
        (lo.min(x.p_poi_pu), hi.max(x.p_poi_pu))
    });
    assert!(hi - lo > 0.05, "the window holds a response");
    assert!(
        b.p_min_ph2_pu >= hi - 1e-9,
        "{} vs max {hi}",
        b.p_min_ph2_pu
    );
    assert_eq!(b.dip, b.p_min_ph2_pu > b.p_pre_pu + s.dip_tol_pu);
    // The geometric excursion ends when the frozen-voltage P_poi first falls to P_pre: at
    // +60° it is below P_pre from 0+ on (Proposition 1: the POI step is a drop here), at +25°
    // it first rises.
    // `(t, P_pre, P(0), P(t/2), P(t))` of the frozen-voltage response.
    let ideal = |c: &gfmcheck::conditions::TestConditions| {
        let p = Plant::new(c).unwrap();
        let b = match bound::compute(&p, &s, None).unwrap() {
            BoundOutcome::Limited(b) => b,
            BoundOutcome::NoLimitingPhase { .. } => return None,
        };
        let f = gfmcheck::ideal::IdealResponse::new(&p);
        let t = b.ideal_recovery_s.unwrap();
        let at = |x: f64| f.powers_at(x).p_poi_pu;
        Some((t, b.p_pre_pu, at(0.0), at(0.5 * t), at(t)))
    };
    let (t, p_pre, p0, _, _) = ideal(&c).unwrap();
    assert_eq!(t, 0.0);
    assert!(p0 < p_pre);
    let mut c25 = c.clone().with_dtheta_deg(25.0);
    c25.p_pre_pu = -1.0;
    let (t, p_pre, _, p_half, p_t) = ideal(&c25).expect("charging at −1 pu, +25° limits");
    assert!(t > 0.0 && p_half > p_pre, "{t}: {p_half} vs {p_pre}");
    assert!((p_t - p_pre).abs() < 1e-6);
}
