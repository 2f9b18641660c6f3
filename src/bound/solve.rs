//! The only place that talks to Clarabel: conic QP in, primal solution and status out.
//!
//! Status policy: `Solved` is accepted; `AlmostSolved` (Clarabel's reduced tolerances, gap
//! 5e-5, feasibility 1e-4) is accepted with a note that travels with every number derived
//! from it; every other status (infeasible, iteration or time limit, numerical error,
//! insufficient progress, …) becomes [`Error::Solver`] and no number is reported.

use super::formulation::{Cone, Qp};
use crate::error::{Error, Result};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use serde::{Deserialize, Serialize};

/// Accepted solver outcomes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum SolveStatus {
    /// Solved to full tolerance (1e-8).
    Solved,
    /// Solved to Clarabel's reduced tolerances; numbers carry a note.
    AlmostSolved,
}

impl std::fmt::Display for SolveStatus {
    /// Clarabel's own spelling (`Solved`, `AlmostSolved`), as in JSON.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Solved => "Solved",
            Self::AlmostSolved => "AlmostSolved",
        })
    }
}

/// What Clarabel returned for an accepted solve.
#[derive(Debug, Clone)]
pub struct SolveOutput {
    /// Primal solution.
    pub x: Vec<f64>,
    /// Accepted status.
    pub status: SolveStatus,
    /// Interior-point iterations.
    pub iterations: u32,
    /// Clarabel's own solve time (s).
    pub solve_time_s: f64,
}

fn csc(m: usize, n: usize, t: &[(usize, usize, f64)]) -> CscMatrix<f64> {
    let (i, j, v) = t.iter().fold(
        (
            Vec::with_capacity(t.len()),
            Vec::with_capacity(t.len()),
            Vec::with_capacity(t.len()),
        ),
        |(mut i, mut j, mut v), &(r, c, x)| {
            i.push(r);
            j.push(c);
            v.push(x);
            (i, j, v)
        },
    );
    CscMatrix::new_from_triplets(m, n, i, j, v)
}

/// Solves `qp`. `i_max_pu` only labels errors (`inf` for the unconstrained problem).
pub fn solve(qp: &Qp, i_max_pu: f64) -> Result<SolveOutput> {
    let m = qp.b.len();
    let p = csc(qp.n, qp.n, &qp.p);
    let a = csc(m, qp.n, &qp.a);
    let cones: Vec<SupportedConeT<f64>> = qp
        .cones
        .iter()
        .map(|c| match *c {
            Cone::Zero(k) => SupportedConeT::ZeroConeT(k),
            Cone::Soc(k) => SupportedConeT::SecondOrderConeT(k),
        })
        .collect();
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(200)
        .build()
        .map_err(|e| Error::SolverSetup(e.to_string()))?;
    let mut solver = DefaultSolver::new(&p, &qp.q, &a, &qp.b, &cones, settings)
        .map_err(|e| Error::SolverSetup(e.to_string()))?;
    solver.solve();
    let sol = &solver.solution;
    let status = match sol.status {
        SolverStatus::Solved => SolveStatus::Solved,
        SolverStatus::AlmostSolved => SolveStatus::AlmostSolved,
        other => {
            return Err(Error::Solver {
                i_max_pu,
                status: format!("{other:?}"),
                iterations: sol.iterations,
                hint: hint(other).into(),
            })
        }
    };
    Ok(SolveOutput {
        x: sol.x.clone(),
        status,
        iterations: sol.iterations,
        solve_time_s: sol.solve_time,
    })
}

fn hint(status: SolverStatus) -> &'static str {
    use SolverStatus::*;
    match status {
        PrimalInfeasible | AlmostPrimalInfeasible => {
            "no voltage trajectory keeps |i2| ≤ I_max and |vc| ≤ V_max: raise `i_max_pu` or `v_max_pu`"
        }
        DualInfeasible | AlmostDualInfeasible => "the objective is unbounded: check the weights",
        MaxIterations | MaxTime => "the solver ran out of iterations: try a coarser `step_s`",
        _ => "numerical trouble: try another `step_s` or report the case",
    }
}
