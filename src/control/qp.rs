//! The task-based QP (thesis eqs 2.25–2.29) assembled from [`Task`]s and [`Constraint`]s and
//! solved with Clarabel every control step.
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

use super::tasks::{Constraint, ConstraintKind, Task, TaskContext, VarLayout};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::{DMatrix, DVector};
use std::time::Instant;

/// Outcome of one QP solve.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum QpStatus {
    #[default]
    NotRun,
    Solved,
    /// Solved exactly by the equality-constrained fast path (no inequality active).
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

    fn from_clarabel(s: SolverStatus) -> QpStatus {
        match s {
            SolverStatus::Solved => QpStatus::Solved,
            SolverStatus::AlmostSolved => QpStatus::AlmostSolved,
            SolverStatus::MaxIterations => QpStatus::MaxIterations,
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                QpStatus::PrimalInfeasible
            }
            SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => {
                QpStatus::DualInfeasible
            }
            SolverStatus::NumericalError => QpStatus::NumericalError,
            SolverStatus::InsufficientProgress => QpStatus::InsufficientProgress,
            _ => QpStatus::OtherFailure,
        }
    }
}

/// Status, iteration count and wall time of the last solve.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct QpReport {
    pub status: QpStatus,
    pub iterations: u32,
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
    /// Try the exact equality-constrained solution first and call Clarabel only when it
    /// violates an inequality (see [`Qp::solve`]).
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

impl QpConfig {
    /// The Clarabel settings (see the module documentation for the reasons).
    pub fn clarabel_settings(&self) -> DefaultSettings<f64> {
        DefaultSettingsBuilder::default()
            .verbose(false)
            .presolve_enable(false)
            .input_sparse_dropzeros(false)
            .tol_gap_abs(self.tol)
            .tol_gap_rel(self.tol)
            .tol_feas(self.tol)
            .max_iter(self.max_iter)
            .iterative_refinement_enable(self.iterative_refinement)
            .build()
            .expect("valid Clarabel settings")
    }
}

/// A QP of fixed dimensions, its dense assembly buffers and the reusable Clarabel solver.
pub struct Qp {
    layout: VarLayout,
    n_eq: usize,
    n_in: usize,
    config: QpConfig,
    settings: DefaultSettings<f64>,
    p: DMatrix<f64>,
    c: DVector<f64>,
    a: DMatrix<f64>,
    b: DVector<f64>,
    h: DMatrix<f64>,
    eta: DVector<f64>,
    /// CSC values of the upper triangle of P (column-major) and of A.
    p_nz: Vec<f64>,
    a_nz: Vec<f64>,
    c_vec: Vec<f64>,
    b_vec: Vec<f64>,
    cones: Vec<SupportedConeT<f64>>,
    solver: Option<DefaultSolver<f64>>,
    x: DVector<f64>,
    report: QpReport,
    /// Set when the assembled rows do not match the declared dimensions.
    assembly_error: bool,
    /// KKT matrix and right-hand side of the equality-constrained fast path.
    kkt: DMatrix<f64>,
    kkt_rhs: DVector<f64>,
    /// Structural non-zeros of the upper triangle of P (index `j n + i`, i ≤ j) and of A
    /// (index `j m + i`), from the tasks' and constraints' declared columns, and scratch
    /// copies to detect a change of structure (which rebuilds the solver).
    p_mask: Vec<bool>,
    a_mask: Vec<bool>,
    p_mask_new: Vec<bool>,
    a_mask_new: Vec<bool>,
}

impl Qp {
    /// A QP over `layout.n` variables with `n_eq` equality and `n_in` inequality rows; no
    /// task has more than `max_task_dim` rows.
    pub fn new(
        layout: VarLayout,
        n_eq: usize,
        n_in: usize,
        max_task_dim: usize,
        config: QpConfig,
    ) -> Qp {
        let n = layout.n;
        let m = n_eq + n_in;
        let mut cones = Vec::with_capacity(2);
        if n_eq > 0 {
            cones.push(SupportedConeT::ZeroConeT(n_eq));
        }
        if n_in > 0 {
            cones.push(SupportedConeT::NonnegativeConeT(n_in));
        }
        let settings = config.clarabel_settings();
        Qp {
            layout,
            n_eq,
            n_in,
            config,
            settings,
            p: DMatrix::zeros(n, n),
            c: DVector::zeros(n),
            a: DMatrix::zeros(m, n),
            b: DVector::zeros(m),
            h: DMatrix::zeros(max_task_dim, n),
            eta: DVector::zeros(max_task_dim),
            p_nz: Vec::with_capacity(n * (n + 1) / 2),
            a_nz: Vec::with_capacity(m * n),
            c_vec: Vec::with_capacity(n),
            b_vec: Vec::with_capacity(m),
            cones,
            solver: None,
            x: DVector::zeros(n),
            report: QpReport::default(),
            assembly_error: false,
            kkt: DMatrix::zeros(n + n_eq, n + n_eq),
            kkt_rhs: DVector::zeros(n + n_eq),
            p_mask: vec![false; n * n],
            a_mask: vec![false; m * n],
            p_mask_new: vec![false; n * n],
            a_mask_new: vec![false; m * n],
        }
    }

    pub fn layout(&self) -> &VarLayout {
        &self.layout
    }

    /// Builds P, c, A, b from the tasks and constraints (no allocation).
    pub fn assemble(
        &mut self,
        ctx: &TaskContext,
        tasks: &[&dyn Task],
        constraints: &[&dyn Constraint],
    ) {
        let n = self.layout.n;
        self.assembly_error = false;
        self.p.fill(0.0);
        for i in 0..n {
            self.p[(i, i)] = self.config.regularisation;
        }
        self.c.fill(0.0);
        for t in tasks {
            let k = t.dim();
            if k > self.h.nrows() {
                self.assembly_error = true;
                continue;
            }
            let mut hs = self.h.rows_mut(0, k);
            let mut es = self.eta.rows_mut(0, k);
            hs.fill(0.0);
            es.fill(0.0);
            t.fill(ctx, &mut hs, &mut es);
            let w = t.weight();
            let hs = self.h.rows(0, k);
            let es = self.eta.rows(0, k);
            self.p.gemm_tr(w, &hs, &hs, 1.0);
            self.c.gemv_tr(w, &hs, &es, 1.0);
        }
        self.a.fill(0.0);
        self.b.fill(0.0);
        let (mut row_eq, mut row_in) = (0, self.n_eq);
        for con in constraints {
            let k = con.dim();
            let row = match con.kind() {
                ConstraintKind::Equality => &mut row_eq,
                ConstraintKind::Inequality => &mut row_in,
            };
            let end = *row + k;
            let limit = match con.kind() {
                ConstraintKind::Equality => self.n_eq,
                ConstraintKind::Inequality => self.n_eq + self.n_in,
            };
            if end > limit {
                self.assembly_error = true;
                continue;
            }
            let mut av = self.a.rows_mut(*row, k);
            let mut bv = self.b.rows_mut(*row, k);
            con.fill(ctx, &mut av, &mut bv);
            *row = end;
        }
        if row_eq != self.n_eq || row_in != self.n_eq + self.n_in {
            self.assembly_error = true;
        }
        self.update_pattern(tasks, constraints);
        // CSC value arrays (capacity reserved at construction: no reallocation)
        let m = self.n_eq + self.n_in;
        self.p_nz.clear();
        for j in 0..n {
            for i in 0..=j {
                if self.p_mask[j * n + i] {
                    self.p_nz.push(self.p[(i, j)]);
                }
            }
        }
        self.a_nz.clear();
        for j in 0..n {
            for i in 0..m {
                if self.a_mask[j * m + i] {
                    self.a_nz.push(self.a[(i, j)]);
                }
            }
        }
        self.c_vec.clear();
        self.c_vec.extend_from_slice(self.c.as_slice());
        self.b_vec.clear();
        self.b_vec.extend_from_slice(self.b.as_slice());
    }

    /// Structural non-zeros from the declared columns; a change drops the solver.
    fn update_pattern(&mut self, tasks: &[&dyn Task], constraints: &[&dyn Constraint]) {
        let n = self.layout.n;
        let m = self.n_eq + self.n_in;
        self.p_mask_new.fill(false);
        for i in 0..n {
            self.p_mask_new[i * n + i] = true;
        }
        for t in tasks {
            let r = t.columns(&self.layout);
            for j in r.clone() {
                for i in r.start..=j {
                    self.p_mask_new[j * n + i] = true;
                }
            }
        }
        self.a_mask_new.fill(false);
        let (mut row_eq, mut row_in) = (0, self.n_eq);
        for con in constraints {
            let row = match con.kind() {
                ConstraintKind::Equality => &mut row_eq,
                ConstraintKind::Inequality => &mut row_in,
            };
            let rows = *row..(*row + con.dim()).min(m);
            *row += con.dim();
            for j in con.columns(&self.layout) {
                for i in rows.clone() {
                    self.a_mask_new[j * m + i] = true;
                }
            }
        }
        if self.p_mask_new != self.p_mask || self.a_mask_new != self.a_mask {
            std::mem::swap(&mut self.p_mask, &mut self.p_mask_new);
            std::mem::swap(&mut self.a_mask, &mut self.a_mask_new);
            self.solver = None;
        }
    }

    fn csc_from_mask(rows: usize, cols: usize, mask: &[bool], values: &[f64]) -> CscMatrix<f64> {
        let mut colptr = Vec::with_capacity(cols + 1);
        let mut rowval = Vec::with_capacity(values.len());
        colptr.push(0);
        for j in 0..cols {
            for i in 0..rows {
                if mask[j * rows + i] {
                    rowval.push(i);
                }
            }
            colptr.push(rowval.len());
        }
        CscMatrix::new(rows, cols, colptr, rowval, values.to_vec())
    }

    fn build_solver(&mut self) -> bool {
        let n = self.layout.n;
        let p = Self::csc_from_mask(n, n, &self.p_mask, &self.p_nz);
        let a = Self::csc_from_mask(self.n_eq + self.n_in, n, &self.a_mask, &self.a_nz);
        match DefaultSolver::new(
            &p,
            &self.c_vec,
            &a,
            &self.b_vec,
            &self.cones,
            self.settings.clone(),
        ) {
            Ok(s) => {
                self.solver = Some(s);
                true
            }
            Err(_) => {
                self.solver = None;
                false
            }
        }
    }

    fn update_solver(&mut self) -> bool {
        let Some(s) = self.solver.as_mut() else {
            return false;
        };
        s.update_P(&self.p_nz).is_ok()
            && s.update_q(&self.c_vec).is_ok()
            && s.update_A(&self.a_nz).is_ok()
            && s.update_b(&self.b_vec).is_ok()
    }

    /// The exact fast path: when no inequality is active at the optimum, the QP's solution is
    /// that of the equality-constrained least-squares problem, i.e. of the KKT system
    /// `[P Aₑᵀ; Aₑ 0] [χ; ν] = [−c; bₑ]`. Solve it (dense, partial pivoting, in place) and
    /// accept χ if it satisfies every inequality row; otherwise the caller runs Clarabel. The
    /// result is the same optimum (rounded differently, and without the interior-point
    /// tolerance).
    fn try_fast_path(&mut self) -> bool {
        let n = self.layout.n;
        let ne = self.n_eq;
        let k = n + ne;
        let kk = &mut self.kkt;
        let r = &mut self.kkt_rhs;
        for j in 0..n {
            for i in 0..n {
                kk[(i, j)] = self.p[(i, j)];
            }
            r[j] = -self.c[j];
        }
        for e in 0..ne {
            for j in 0..n {
                let a = self.a[(e, j)];
                kk[(n + e, j)] = a;
                kk[(j, n + e)] = a;
            }
            for f in 0..ne {
                kk[(n + e, n + f)] = 0.0;
            }
            r[n + e] = self.b[e];
        }
        // Gaussian elimination with partial pivoting (column-major friendly enough for k ≤ 70)
        let mut scale: f64 = 0.0;
        for v in kk.iter() {
            scale = scale.max(v.abs());
        }
        if !(scale.is_finite() && scale > 0.0) {
            return false;
        }
        for col in 0..k {
            let mut piv = col;
            let mut best = kk[(col, col)].abs();
            for row in col + 1..k {
                let v = kk[(row, col)].abs();
                if v > best {
                    best = v;
                    piv = row;
                }
            }
            if best <= 1e-13 * scale {
                return false;
            }
            if piv != col {
                kk.swap_rows(piv, col);
                r.swap_rows(piv, col);
            }
            let d = kk[(col, col)];
            for row in col + 1..k {
                let f = kk[(row, col)] / d;
                if f != 0.0 {
                    for c2 in col..k {
                        let v = kk[(col, c2)];
                        kk[(row, c2)] -= f * v;
                    }
                    let rv = r[col];
                    r[row] -= f * rv;
                }
            }
        }
        for col in (0..k).rev() {
            let mut acc = r[col];
            for c2 in col + 1..k {
                acc -= kk[(col, c2)] * r[c2];
            }
            r[col] = acc / kk[(col, col)];
        }
        if !r.iter().all(|v| v.is_finite()) {
            return false;
        }
        // every inequality row A x ≤ b (small tolerance relative to the row's size)
        for i in ne..ne + self.n_in {
            let mut ax = 0.0;
            let mut mag = self.b[i].abs();
            for j in 0..n {
                let t = self.a[(i, j)] * r[j];
                ax += t;
                mag = mag.max(t.abs());
            }
            if ax > self.b[i] + 1e-9 * (1.0 + mag) {
                return false;
            }
        }
        for j in 0..n {
            self.x[j] = r[j];
        }
        true
    }

    /// Solves the assembled problem; the solution is [`Qp::solution`] when the status is ok.
    /// With [`QpConfig::fast_path`], the exact equality-constrained solution is tried first.
    pub fn solve(&mut self) -> QpReport {
        let start = Instant::now();
        let mut report = QpReport::default();
        if self.config.fast_path && !self.assembly_error && self.try_fast_path() {
            report.status = QpStatus::SolvedExact;
            report.iterations = 0;
            report.solve_us = start.elapsed().as_secs_f64() * 1e6;
            self.report = report;
            return report;
        }
        let ready = !self.assembly_error
            && self
                .p_nz
                .iter()
                .chain(&self.c_vec)
                .chain(&self.a_nz)
                .chain(&self.b_vec)
                .all(|v| v.is_finite())
            && (self.update_solver() || self.build_solver());
        if ready {
            let s = self.solver.as_mut().expect("solver set up");
            s.solve();
            report.status = QpStatus::from_clarabel(s.solution.status);
            report.iterations = s.solution.iterations;
            if report.status.is_ok() {
                if s.solution.x.iter().all(|v| v.is_finite()) {
                    self.x.copy_from_slice(&s.solution.x);
                } else {
                    report.status = QpStatus::SetupFailed;
                }
            }
        } else {
            report.status = QpStatus::SetupFailed;
        }
        report.solve_us = start.elapsed().as_secs_f64() * 1e6;
        self.report = report;
        report
    }

    /// The last successful solution.
    pub fn solution(&self) -> &DVector<f64> {
        &self.x
    }

    pub fn report(&self) -> QpReport {
        self.report
    }

    /// The assembled Hessian P (full symmetric, dense) and linear term c (for tests).
    pub fn cost(&self) -> (&DMatrix<f64>, &DVector<f64>) {
        (&self.p, &self.c)
    }

    /// The assembled constraint rows (equalities first) and right-hand sides (for tests).
    pub fn constraints(&self) -> (&DMatrix<f64>, &DVector<f64>) {
        (&self.a, &self.b)
    }
}
