//! The task-based QP (thesis eqs 2.25–2.29) assembled from [`Task`]s and [`Constraint`]s and
//! solved every control step: exactly, by block Cholesky factors of P, the Schur complement of
//! the equalities and an active set for the inequalities ([`exact`]), and by Clarabel when
//! that does not settle (the settings below; [`clarabel`]). The problem data and its declared
//! structure are [`problem`]'s; a [`Qp`] is sized by [`QpDims::of`] its tasks and constraints.
//!
//! # Formulation
//! Decision variables χ (for the ante-impact mode χ = [q̈₁; q̈₂] ∈ R¹⁴, see [`VarLayout`]):
//!
//! ```text
//! min_χ  Σ_k ½ w_k ‖H_k χ + η_k‖² + ½ ε ‖χ‖²
//! s.t.   A_eq χ = b_eq,   A_in χ ≤ b_in
//! ```
//!
//! i.e. Clarabel's `½ χᵀ P χ + cᵀ χ` with `P = Σ w_k H_kᵀ H_k + ε I`, `c = Σ w_k H_kᵀ η_k`
//! (eq 2.27; the constant ½ ηᵀη is dropped), `A χ + s = b`, `s ∈ {0}^{n_eq} × R₊^{n_in}`.
//!
//! ε ([`QpConfig::regularisation`], default 0.1) is a small Tikhonov term on q̈. With the
//! direction task off (or near a singularity) the task Hessian is rank-deficient (6 pad rows
//! for 7 joints per arm), so without ε the minimiser is not unique and with a tiny ε the QP is
//! so ill-conditioned that Clarabel stalls (measured: ε = 1e-3 gave `InsufficientProgress` in
//! ~80 % of the steps of the perturbed runs without the direction task, ε = 1e-2 in ~25 %,
//! ε = 0.1 and 1 in none). ε = 0.1 is still small against the task Hessian (w ‖J‖² ~ 10³
//! per task): with all tasks active it changes the tracking errors at 0.9 s by < 0.5 %
//! (measured against ε = 1e-3).
//!
//! # Clarabel settings (see [`QpConfig::clarabel_settings`])
//! - `verbose = false`;
//! - `presolve_enable = false`, `input_sparse_dropzeros = false`: the sparsity pattern (the
//!   blocks of the columns each task/constraint declares, [`Task::columns`]: block-diagonal
//!   per arm in the ante-impact mode) is fixed at the first solve and the solver is then reused;
//!   every later step only overwrites the values with `update_P/q/A/b` (allowed only without
//!   presolve), so the KKT structure and its symbolic factorisation are kept and the problem
//!   data are written in place (a change of the declared pattern rebuilds the solver);
//! - `tol_gap_abs = tol_gap_rel = tol_feas = 1e-8` (Clarabel's defaults): the interior-point
//!   method converges superlinearly at the end, so this costs exactly one iteration more than
//!   1e-6 (measured: 9.0–9.8 vs 8.0–8.8 mean iterations over the thesis runs) and makes the
//!   solver's own error on q̈ negligible next to the model's;
//! - `max_iter = 50`: measured solves take 8–12 iterations (≈ 120 µs median on a shared 2-core
//!   machine); 50 leaves a wide margin and still bounds the worst case. No `time_limit`: a
//!   wall-clock limit would make runs depend on the machine's load;
//! - iterative refinement on (the default): it costs ~40 % of the solve time, but with it off
//!   the thesis runs ended non-converged (→ gravity-compensation fallback) in 67–75 % of the
//!   steps (9–53 % with the cost rescaled to a unit diagonal).
//!
//! A non-converged solve is reported as a [`QpStatus`] (never a panic); the controller then
//! sends the gravity-compensation torque.

pub mod clarabel;
pub mod exact;
pub mod problem;

pub use exact::MAX_ACTIVE_SET_ITERATIONS;

use self::clarabel::ClarabelSolver;
use super::tasks::{Constraint, ConstraintKind, Task, TaskContext, VarLayout};
use exact::Exact;
use nalgebra::DVector;
use problem::Problem;
use std::time::Instant;

/// Outcome of one QP solve.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum QpStatus {
    #[default]
    NotRun,
    Solved,
    /// Solved exactly by the fast path (equality-constrained solve with an active set).
    SolvedExact,
    /// Clarabel's reduced-accuracy success; the solution is used.
    AlmostSolved,
    MaxIterations,
    PrimalInfeasible,
    DualInfeasible,
    NumericalError,
    InsufficientProgress,
    /// Any other Clarabel termination.
    OtherFailure,
    /// The solver could not be set up (bad data or dimensions), or the result was not finite.
    SetupFailed,
}

impl QpStatus {
    pub fn as_str(self) -> &'static str {
        match self {
            QpStatus::NotRun => "not_run",
            QpStatus::Solved => "solved",
            QpStatus::SolvedExact => "solved_exact",
            QpStatus::AlmostSolved => "almost_solved",
            QpStatus::MaxIterations => "max_iterations",
            QpStatus::PrimalInfeasible => "primal_infeasible",
            QpStatus::DualInfeasible => "dual_infeasible",
            QpStatus::NumericalError => "numerical_error",
            QpStatus::InsufficientProgress => "insufficient_progress",
            QpStatus::OtherFailure => "other_failure",
            QpStatus::SetupFailed => "setup_failed",
        }
    }

    /// Whether the solution may be applied.
    pub fn is_ok(self) -> bool {
        matches!(
            self,
            QpStatus::Solved | QpStatus::SolvedExact | QpStatus::AlmostSolved
        )
    }
}

/// Status, iteration count and wall time of the last solve.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct QpReport {
    pub status: QpStatus,
    pub iterations: u32,
    /// Inequality rows held active by an exact (fast-path) solve.
    pub active_constraints: u32,
    /// Wall time of the data update and the solve (µs).
    pub solve_us: f64,
}

/// Tunables of the QP.
#[derive(Clone, Debug, PartialEq)]
pub struct QpConfig {
    /// ε of the ½ ε ‖χ‖² regularisation.
    pub regularisation: f64,
    pub tol: f64,
    pub max_iter: u32,
    /// Clarabel's iterative refinement of the KKT solves (keep on: see the module docs).
    pub iterative_refinement: bool,
    /// Try the exact solution first (block Cholesky / Schur complement with an active set)
    /// and call Clarabel only when it does not settle (see [`exact`]).
    pub fast_path: bool,
}

impl Default for QpConfig {
    fn default() -> Self {
        Self {
            regularisation: 0.1,
            tol: 1e-8,
            max_iter: 50,
            iterative_refinement: true,
            fast_path: true,
        }
    }
}

/// The dimensions of a QP, from the declared dimensions of its tasks and constraints.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct QpDims {
    /// Equality and inequality rows.
    pub n_eq: usize,
    pub n_in: usize,
    /// Rows of the largest task.
    pub max_task_dim: usize,
}

impl QpDims {
    /// The rows the tasks and constraints declare ([`Task::dim`], [`Constraint::dim`]).
    pub fn of(tasks: &[&dyn Task], constraints: &[&dyn Constraint]) -> QpDims {
        let mut d = QpDims {
            max_task_dim: tasks.iter().map(|t| t.dim()).max().unwrap_or(0),
            ..QpDims::default()
        };
        for c in constraints {
            match c.kind() {
                ConstraintKind::Equality => d.n_eq += c.dim(),
                ConstraintKind::Inequality => d.n_in += c.dim(),
            }
        }
        d
    }
}

/// A QP of fixed dimensions: its problem data, the exact solver's workspace and Clarabel.
pub struct Qp {
    config: QpConfig,
    problem: Problem,
    exact: Exact,
    clarabel: ClarabelSolver,
    /// The last successful solution.
    x: DVector<f64>,
    /// Wall time of the last assembly (µs).
    assemble_us: f64,
}

impl Qp {
    /// A QP over `layout.n` variables with the rows of `dims` (see [`QpDims::of`]).
    pub fn new(layout: VarLayout, dims: QpDims, config: QpConfig) -> Qp {
        let n = layout.n;
        let m = dims.n_eq + dims.n_in;
        Qp {
            problem: Problem::new(layout, dims, config.regularisation),
            exact: Exact::new(n, m, dims.n_in),
            clarabel: ClarabelSolver::new(&config, n, dims.n_eq, dims.n_in),
            config,
            x: DVector::zeros(n),
            assemble_us: 0.0,
        }
    }

    pub fn layout(&self) -> &VarLayout {
        &self.problem.layout
    }

    /// An exact copy (problem data, the exact solver's workspace, the last solution), if
    /// Clarabel was never needed so far (`None` otherwise: its solver state is not copied).
    pub fn try_clone(&self) -> Option<Qp> {
        Some(Qp {
            config: self.config.clone(),
            problem: self.problem.clone(),
            exact: self.exact.clone(),
            clarabel: self.clarabel.try_clone()?,
            x: self.x.clone(),
            assemble_us: self.assemble_us,
        })
    }

    /// Builds P, c, A, b from the tasks and constraints (no allocation). Each task's
    /// `Hᵀ H` product runs over its declared columns only.
    pub fn assemble(
        &mut self,
        ctx: &TaskContext,
        tasks: &[&dyn Task],
        constraints: &[&dyn Constraint],
    ) {
        let start = Instant::now();
        let changed = self.problem.assemble(ctx, tasks, constraints);
        self.clarabel.new_data(changed);
        self.assemble_us = start.elapsed().as_secs_f64() * 1e6;
    }

    /// Wall time of the last [`Qp::assemble`] (µs), the tasks' and constraints' fills included.
    pub fn last_assemble_us(&self) -> f64 {
        self.assemble_us
    }

    /// Solves the assembled problem; the solution is [`Qp::solution`] when the status is ok.
    /// With [`QpConfig::fast_path`], the exact solution ([`exact`]) is tried first.
    pub fn solve(&mut self) -> QpReport {
        let start = Instant::now();
        let mut report = QpReport::default();
        let pb = &self.problem;
        if self.config.fast_path && !pb.assembly_error && self.exact.solve(pb, &mut self.x) {
            report.status = QpStatus::SolvedExact;
            report.iterations = 0;
            report.active_constraints = self.exact.active_last as u32;
        } else {
            (report.status, report.iterations) = self.clarabel.solve(pb, &mut self.x);
        }
        report.solve_us = start.elapsed().as_secs_f64() * 1e6;
        report
    }

    /// The last successful solution.
    pub fn solution(&self) -> &DVector<f64> {
        &self.x
    }
}
