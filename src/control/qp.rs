//! The task-based QP (thesis eqs 2.25–2.29) assembled from [`Task`]s and [`Constraint`]s and
//! solved every control step: exactly, by block Cholesky factors of P, the Schur complement of
//! the equalities and an active set for the inequalities (`Qp::try_fast_path`), and by
//! Clarabel when that does not settle (the settings below).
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
use std::ops::Range;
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
    /// and call Clarabel only when it does not settle (see `Qp::try_fast_path`).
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
    /// Wall time of the last assembly (µs).
    assemble_us: f64,
    /// Set when the assembled rows do not match the declared dimensions.
    assembly_error: bool,
    /// Workspace of the block-structured fast path (see `Qp::try_fast_path`): the Cholesky
    /// factors of P's diagonal blocks (lower triangles, in place of a copy of P), Y = P⁻¹Aₑᵀ,
    /// the Schur complement S = Aₑ P⁻¹ Aₑᵀ and its factor, the multipliers ν, the candidate χ.
    chol_p: DMatrix<f64>,
    y: DMatrix<f64>,
    schur: Vec<f64>,
    /// χ₀ = −P⁻¹ c, the working set's inequality rows, and their count at the last solve.
    x0: DVector<f64>,
    active: Vec<usize>,
    active_last: usize,
    nu: Vec<f64>,
    x_fast: DVector<f64>,
    /// Inequality check: A χ and Σ|aᵢⱼ χⱼ| per row.
    row_ax: Vec<f64>,
    row_mag: Vec<f64>,
    /// The tasks' rows √w H (row-major, `G_ROWS` × n; only the task's own columns written),
    /// their column ranges and first rows, and whether they all fitted.
    g_rows: Vec<f64>,
    task_rows: Vec<TaskRows>,
    g_overflow: bool,
    /// How each diagonal block of P is factored, and the low-rank factors' storage
    /// (`LOW_RANK_MAX`² and `LOW_RANK_MAX` per block).
    block_fact: Vec<BlockFactor>,
    lowrank_k: Vec<f64>,
    lowrank_inv: Vec<f64>,
    /// Aᵀ (n × m, column-major: the rows of A contiguous).
    a_t: Vec<f64>,
    /// Inverses of the Cholesky pivots of P's blocks and of S.
    inv_diag_p: Vec<f64>,
    inv_diag_s: Vec<f64>,
    /// The diagonal blocks of P: maximal column ranges that no task's declared columns cross
    /// (`[q̈₁] [q̈₂]` before contact, `[q̈₁] [q̈₂] [box lin] [box ang] [λ]` after).
    blocks: Vec<Range<usize>>,
    /// `row_in_block[i * n_blocks + b]`: row i of A has a structural non-zero in block b.
    row_in_block: Vec<bool>,
    /// The declared structure (columns of every task, kind/rows/columns of every
    /// constraint) the masks and blocks were built from: the masks are rebuilt only when it
    /// changes.
    signature: Vec<(usize, usize, usize)>,
    signature_new: Vec<(usize, usize, usize)>,
    /// The CSC value arrays hold the current step's data (they are filled only when Clarabel
    /// is needed).
    csc_current: bool,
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
            assemble_us: 0.0,
            assembly_error: false,
            chol_p: DMatrix::zeros(n, n),
            y: DMatrix::zeros(n, m.min(n)),
            schur: vec![0.0; m.min(n).pow(2)],
            x0: DVector::zeros(n),
            active: Vec::with_capacity(n_in),
            active_last: 0,
            nu: vec![0.0; m.min(n)],
            x_fast: DVector::zeros(n),
            g_rows: vec![0.0; G_ROWS * n],
            task_rows: Vec::with_capacity(G_ROWS),
            g_overflow: false,
            block_fact: Vec::with_capacity(n),
            lowrank_k: vec![0.0; n * LOW_RANK_MAX * LOW_RANK_MAX],
            lowrank_inv: vec![0.0; n * LOW_RANK_MAX],
            a_t: vec![0.0; n * m],
            row_ax: vec![0.0; m],
            row_mag: vec![0.0; m],
            inv_diag_p: vec![0.0; n],
            inv_diag_s: vec![0.0; m.min(n)],
            blocks: Vec::with_capacity(n),
            row_in_block: Vec::with_capacity(m * n),
            signature: Vec::with_capacity(32),
            signature_new: Vec::with_capacity(32),
            csc_current: false,
            p_mask: vec![false; n * n],
            a_mask: vec![false; m * n],
            p_mask_new: vec![false; n * n],
            a_mask_new: vec![false; m * n],
        }
    }

    pub fn layout(&self) -> &VarLayout {
        &self.layout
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
        self.assemble_inner(ctx, tasks, constraints);
        self.assemble_us = start.elapsed().as_secs_f64() * 1e6;
    }

    /// Wall time of the last [`Qp::assemble`] (µs), the tasks' and constraints' fills included.
    pub fn last_assemble_us(&self) -> f64 {
        self.assemble_us
    }

    fn assemble_inner(
        &mut self,
        ctx: &TaskContext,
        tasks: &[&dyn Task],
        constraints: &[&dyn Constraint],
    ) {
        let n = self.layout.n;
        self.assembly_error = false;
        self.csc_current = false;
        // slice fills (memset): nalgebra's `fill` walks a strided iterator element by element
        self.p.as_mut_slice().fill(0.0);
        for i in 0..n {
            self.p[(i, i)] = self.config.regularisation;
        }
        self.c.as_mut_slice().fill(0.0);
        self.task_rows.clear();
        self.g_overflow = false;
        for t in tasks {
            let k = t.dim();
            let cols = t.columns(&self.layout);
            if k > self.h.nrows() || cols.end > n || cols.start > cols.end {
                self.assembly_error = true;
                continue;
            }
            self.h.as_mut_slice().fill(0.0);
            self.eta.as_mut_slice().fill(0.0);
            let mut hs = self.h.rows_mut(0, k);
            let mut es = self.eta.rows_mut(0, k);
            t.fill(ctx, &mut hs, &mut es);
            debug_assert!(
                (0..n)
                    .filter(|j| !cols.contains(j))
                    .all(|j| (0..k).all(|i| self.h[(i, j)] == 0.0)),
                "a task wrote outside its declared columns"
            );
            let w = t.weight();
            let (s, len) = (cols.start, cols.len());
            let off = self.task_rows.last().map_or(0, |r| r.row + r.k);
            if off + k <= G_ROWS && w >= 0.0 {
                let sw = w.sqrt();
                for i in 0..k {
                    for j in cols.clone() {
                        self.g_rows[(off + i) * n + j] = sw * self.h[(i, j)];
                    }
                }
                self.task_rows.push(TaskRows {
                    cols: cols.clone(),
                    row: off,
                    k,
                });
            } else {
                self.g_overflow = true;
            }
            let hs = self.h.view((0, s), (k, len));
            let es = self.eta.rows(0, k);
            self.p
                .view_mut((s, s), (len, len))
                .gemm_tr(w, &hs, &hs, 1.0);
            self.c.rows_mut(s, len).gemv_tr(w, &hs, &es, 1.0);
        }
        self.a.as_mut_slice().fill(0.0);
        self.b.as_mut_slice().fill(0.0);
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
    }

    /// Copies the structural non-zeros of P (upper triangle) and A into the CSC value arrays
    /// Clarabel reads (capacity reserved at construction: no reallocation).
    fn fill_csc(&mut self) {
        if self.csc_current {
            return;
        }
        let n = self.layout.n;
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
        self.csc_current = true;
    }

    /// Structural non-zeros and diagonal blocks from the declared columns, rebuilt only when
    /// the declared structure changes; a change of the masks drops the solver.
    fn update_pattern(&mut self, tasks: &[&dyn Task], constraints: &[&dyn Constraint]) {
        let n = self.layout.n;
        let m = self.n_eq + self.n_in;
        self.signature_new.clear();
        for t in tasks {
            let r = t.columns(&self.layout);
            self.signature_new.push((usize::MAX, r.start, r.end));
        }
        for con in constraints {
            let r = con.columns(&self.layout);
            let kind = match con.kind() {
                ConstraintKind::Equality => 0,
                ConstraintKind::Inequality => 1,
            };
            self.signature_new
                .push((kind * m + con.dim(), r.start.min(n), r.end.min(n)));
        }
        if self.signature_new == self.signature && !self.blocks.is_empty() {
            return;
        }
        std::mem::swap(&mut self.signature, &mut self.signature_new);
        self.p_mask_new.fill(false);
        for i in 0..n {
            self.p_mask_new[i * n + i] = true;
        }
        // linked[j]: some task couples column j − 1 and column j (the blocks' boundaries)
        let mut linked = [false; 128];
        let big = n > linked.len();
        for t in tasks {
            let r = t.columns(&self.layout);
            let r = r.start.min(n)..r.end.min(n);
            for j in r.clone() {
                for i in r.start..=j {
                    self.p_mask_new[j * n + i] = true;
                }
                if j > r.start && !big {
                    linked[j] = true;
                }
            }
        }
        self.blocks.clear();
        if big {
            // one block (the fast path then factors P whole)
            self.blocks.push(0..n);
        } else {
            let mut start = 0;
            for (j, &l) in linked.iter().enumerate().take(n).skip(1) {
                if !l {
                    self.blocks.push(start..j);
                    start = j;
                }
            }
            self.blocks.push(start..n);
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
                if j >= n {
                    continue;
                }
                for i in rows.clone() {
                    self.a_mask_new[j * m + i] = true;
                }
            }
        }
        let nb = self.blocks.len();
        self.row_in_block.clear();
        for e in 0..m {
            for b in 0..nb {
                let any = self.blocks[b].clone().any(|j| self.a_mask_new[j * m + e]);
                self.row_in_block.push(any);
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
    /// `[P Aₑᵀ; Aₑ 0] [χ; ν] = [−c; bₑ]`. P is block diagonal (the tasks' declared columns:
    /// the two arms are independent before contact; arms, box and contact-force weights after)
    /// and positive definite (ε > 0), so the system is solved by block Cholesky factors of P
    /// and the Schur complement S = Aₑ P⁻¹ Aₑᵀ:
    /// `χ₀ = −P⁻¹ c`, `S ν = Aₑ χ₀ − bₑ`, `χ = χ₀ − P⁻¹ Aₑᵀ ν`.
    /// If χ violates inequality rows, an active set takes over: the violated rows join the
    /// equalities (all at once, in row order), an active row whose multiplier is negative
    /// leaves (the most negative first), and the Schur system is solved again, until χ is
    /// feasible with all active multipliers ≥ 0 — the KKT conditions of the convex QP, so χ
    /// is its optimum. If that does not happen within [`MAX_ACTIVE_SET_ITERATIONS`], or a
    /// factor is not positive definite (a degenerate working set), the caller runs Clarabel.
    /// The result is the same optimum (rounded differently, and without the interior-point
    /// tolerance).
    fn try_fast_path(&mut self) -> bool {
        let n = self.layout.n;
        let ne = self.n_eq;
        let m = ne + self.n_in;
        let nb = self.blocks.len();
        // P is symmetric positive semi-definite: its largest entry is on the diagonal
        let mut scale: f64 = 0.0;
        for i in 0..n {
            scale = scale.max(self.p[(i, i)].abs());
        }
        if !(scale.is_finite() && scale > 0.0) {
            return false;
        }
        let tol = 1e-13 * scale;
        // factor P block by block: a block that holds a single task of k rows with 2k < its
        // size is εI + GᵀG (G = √w H): Woodbury, P⁻¹ = (I − Gᵀ(εI + GGᵀ)⁻¹G)/ε, factors the
        // k × k matrix only (the 32 cone weights under the 2-row force task); the others get
        // a Cholesky factor (lower triangle of chol_p)
        let eps = self.config.regularisation;
        self.block_fact.clear();
        {
            let p = self.p.as_slice();
            let l = self.chol_p.as_mut_slice();
            for (b, blk) in self.blocks.iter().enumerate() {
                let mut inside = self
                    .task_rows
                    .iter()
                    .filter(|t| t.cols.start >= blk.start && t.cols.end <= blk.end && t.k > 0);
                let single = match (inside.next(), inside.next()) {
                    (Some(t), None) => Some(t),
                    _ => None,
                };
                let low_rank = single.filter(|t| {
                    !self.g_overflow
                        && eps > 0.0
                        && t.k <= LOW_RANK_MAX
                        && 2 * t.k < blk.len()
                        && t.cols == *blk
                });
                if let Some(t) = low_rank {
                    let kk = t.k;
                    let km = &mut self.lowrank_k[b * LOW_RANK_MAX * LOW_RANK_MAX..];
                    for jj in 0..kk {
                        let gj =
                            &self.g_rows[(t.row + jj) * n + blk.start..(t.row + jj) * n + blk.end];
                        for ii in jj..kk {
                            let gi = &self.g_rows
                                [(t.row + ii) * n + blk.start..(t.row + ii) * n + blk.end];
                            km[jj * kk + ii] = dot4(gi, gj) + if ii == jj { eps } else { 0.0 };
                        }
                    }
                    let inv = &mut self.lowrank_inv[b * LOW_RANK_MAX..(b + 1) * LOW_RANK_MAX];
                    if !chol_in_place(&mut km[..kk * kk], inv, kk, 0..kk, 1e-13 * scale) {
                        return false;
                    }
                    self.block_fact
                        .push(BlockFactor::LowRank { row: t.row, k: kk });
                } else {
                    for j in blk.clone() {
                        for i in j..blk.end {
                            l[j * n + i] = p[j * n + i];
                        }
                    }
                    if !chol_in_place(l, &mut self.inv_diag_p, n, blk.clone(), tol) {
                        return false;
                    }
                    self.block_fact.push(BlockFactor::Cholesky);
                }
            }
        }
        let solver = BlockSolver {
            n,
            chol: self.chol_p.as_slice(),
            inv_diag: &self.inv_diag_p,
            g: &self.g_rows,
            lowrank_k: &self.lowrank_k,
            lowrank_inv: &self.lowrank_inv,
            eps,
        };
        // χ₀ = −P⁻¹ c
        for j in 0..n {
            self.x_fast[j] = -self.c[j];
        }
        for (b, blk) in self.blocks.iter().enumerate() {
            solver.solve(
                b,
                self.block_fact[b],
                blk.clone(),
                &mut self.x_fast.as_mut_slice()[blk.clone()],
            );
        }
        // Aᵀ (row i of A contiguous at i n) and the working set: the equality rows, then the
        // inequality rows held active (`active`); Y = P⁻¹ A_Wᵀ has one column per working row
        let a = self.a.as_slice();
        {
            // the equality rows now; an inequality row when it enters the working set
            let at = &mut self.a_t[..n * m];
            for i in 0..ne {
                for j in 0..n {
                    at[i * n + j] = a[j * m + i];
                }
            }
        }
        let rib = &self.row_in_block;
        let y_col = |at: &[f64], row: usize, ycol: &mut [f64]| {
            for (b, blk) in self.blocks.iter().enumerate() {
                let yb = &mut ycol[blk.clone()];
                if rib[row * nb + b] {
                    yb.copy_from_slice(&at[row * n + blk.start..row * n + blk.end]);
                    solver.solve(b, self.block_fact[b], blk.clone(), yb);
                } else {
                    yb.fill(0.0);
                }
            }
        };
        self.x0
            .as_mut_slice()
            .copy_from_slice(self.x_fast.as_slice());
        self.active.clear();
        let y = self.y.as_mut_slice();
        for e in 0..ne {
            y_col(&self.a_t, e, &mut y[e * n..(e + 1) * n]);
        }
        for _ in 0..MAX_ACTIVE_SET_ITERATIONS {
            let k = ne + self.active.len();
            let row = |q: usize| if q < ne { q } else { self.active[q - ne] };
            let at = &self.a_t[..n * m];
            self.x_fast
                .as_mut_slice()
                .copy_from_slice(self.x0.as_slice());
            if k > 0 {
                // S = A_W Y (lower triangle), r = A_W χ₀ − b_W, S ν = r, χ = χ₀ − Y ν
                let s = &mut self.schur[..k * k];
                for f in 0..k {
                    let rf = row(f);
                    for e in f..k {
                        let re = row(e);
                        let mut acc = 0.0;
                        for (b, blk) in self.blocks.iter().enumerate() {
                            if rib[re * nb + b] && rib[rf * nb + b] {
                                acc += dot4(
                                    &at[re * n + blk.start..re * n + blk.end],
                                    &y[f * n + blk.start..f * n + blk.end],
                                );
                            }
                        }
                        s[f * k + e] = acc;
                    }
                }
                for q in 0..k {
                    let rq = row(q);
                    self.nu[q] = dot4(&at[rq * n..(rq + 1) * n], self.x0.as_slice()) - self.b[rq];
                }
                let mut s_scale: f64 = 0.0;
                for e in 0..k {
                    s_scale = s_scale.max(s[e * k + e].abs());
                }
                let factored = s_scale.is_finite()
                    && s_scale > 0.0
                    && chol_in_place(s, &mut self.inv_diag_s, k, 0..k, 1e-13 * s_scale);
                if !factored {
                    return false;
                }
                chol_solve(s, &self.inv_diag_s, k, 0..k, &mut self.nu[..k]);
                for q in 0..k {
                    let v = self.nu[q];
                    if v != 0.0 {
                        for (xj, &yj) in self.x_fast.iter_mut().zip(&y[q * n..(q + 1) * n]) {
                            *xj -= yj * v;
                        }
                    }
                }
            }
            if !self.x_fast.iter().all(|v| v.is_finite()) {
                return false;
            }
            // an active inequality with a negative multiplier leaves the working set
            let nu_max = self.nu[..k].iter().fold(0.0f64, |acc, v| acc.max(v.abs()));
            let mut leave: Option<(usize, f64)> = None;
            for q in ne..k {
                let v = self.nu[q];
                if v < -1e-9 * (1.0 + nu_max) && leave.is_none_or(|(_, w)| v < w) {
                    leave = Some((q, v));
                }
            }
            if let Some((q, _)) = leave {
                self.active.remove(q - ne);
                y.copy_within((q + 1) * n..k * n, q * n);
                continue;
            }
            // every other inequality row A x ≤ b, with a small tolerance relative to the
            // row's size |b| + Σ|aᵢⱼ xⱼ| (column by column, so that the loops vectorise); all
            // violated rows enter (in row order)
            let (ax, mag) = (&mut self.row_ax[..m], &mut self.row_mag[..m]);
            ax.fill(0.0);
            mag.fill(0.0);
            for j in 0..n {
                let xj = self.x_fast[j];
                let col = &a[j * m + ne..(j + 1) * m];
                for ((o, g), &aij) in ax[ne..].iter_mut().zip(&mut mag[ne..]).zip(col) {
                    let t = aij * xj;
                    *o += t;
                    *g += t.abs();
                }
            }
            let mut entered = 0;
            for i in ne..m {
                let bi = self.b[i];
                if ax[i] - bi > 1e-9 * (1.0 + bi.abs() + mag[i]) && !self.active.contains(&i) {
                    let k = ne + self.active.len();
                    if k >= n.min(m) {
                        return false;
                    }
                    self.active.push(i);
                    let at = &mut self.a_t[..n * m];
                    for j in 0..n {
                        at[i * n + j] = a[j * m + i];
                    }
                    y_col(&self.a_t, i, &mut y[k * n..(k + 1) * n]);
                    entered += 1;
                }
            }
            if entered == 0 {
                self.x
                    .as_mut_slice()
                    .copy_from_slice(self.x_fast.as_slice());
                self.active_last = self.active.len();
                return true;
            }
        }
        false
    }

    /// Solves the assembled problem; the solution is [`Qp::solution`] when the status is ok.
    /// With [`QpConfig::fast_path`], the exact solution (see `Qp::try_fast_path`) is tried
    /// first.
    pub fn solve(&mut self) -> QpReport {
        let start = Instant::now();
        let mut report = QpReport::default();
        if self.config.fast_path && !self.assembly_error && self.try_fast_path() {
            report.status = QpStatus::SolvedExact;
            report.iterations = 0;
            report.active_constraints = self.active_last as u32;
            report.solve_us = start.elapsed().as_secs_f64() * 1e6;
            self.report = report;
            return report;
        }
        if !self.assembly_error {
            self.fill_csc();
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

/// Working-set changes the exact active-set solve may take before it hands over to Clarabel.
const MAX_ACTIVE_SET_ITERATIONS: usize = 30;

/// Rows of the task buffer kept for the low-rank block factors.
const G_ROWS: usize = 48;
/// Largest task (rows) whose block may be factored by Woodbury.
const LOW_RANK_MAX: usize = 8;

/// One task's rows in the low-rank buffer.
#[derive(Clone, Debug)]
struct TaskRows {
    cols: Range<usize>,
    row: usize,
    k: usize,
}

/// How a diagonal block of P is factored.
#[derive(Clone, Copy, Debug)]
enum BlockFactor {
    Cholesky,
    /// εI + GᵀG with G the `k` task rows from `row` of the buffer.
    LowRank {
        row: usize,
        k: usize,
    },
}

/// The factored blocks of P (see `Qp::try_fast_path`).
struct BlockSolver<'a> {
    n: usize,
    chol: &'a [f64],
    inv_diag: &'a [f64],
    g: &'a [f64],
    lowrank_k: &'a [f64],
    lowrank_inv: &'a [f64],
    eps: f64,
}

impl BlockSolver<'_> {
    /// r ← P_bb⁻¹ r for block `b` (`r` holds that block's rows).
    fn solve(&self, b: usize, f: BlockFactor, blk: Range<usize>, r: &mut [f64]) {
        match f {
            BlockFactor::Cholesky => chol_solve(self.chol, self.inv_diag, self.n, blk, r),
            BlockFactor::LowRank { row, k } => {
                let n = self.n;
                let mut z = [0.0; LOW_RANK_MAX];
                for (i, zi) in z.iter_mut().enumerate().take(k) {
                    *zi = dot4(
                        &self.g[(row + i) * n + blk.start..(row + i) * n + blk.end],
                        r,
                    );
                }
                let km = &self.lowrank_k[b * LOW_RANK_MAX * LOW_RANK_MAX..];
                let inv = &self.lowrank_inv[b * LOW_RANK_MAX..];
                chol_solve(km, inv, k, 0..k, &mut z[..k]);
                for (i, zi) in z.iter().enumerate().take(k) {
                    let gi = &self.g[(row + i) * n + blk.start..(row + i) * n + blk.end];
                    for (o, &g) in r.iter_mut().zip(gi) {
                        *o -= g * zi;
                    }
                }
                let inv_eps = 1.0 / self.eps;
                for o in r.iter_mut() {
                    *o *= inv_eps;
                }
            }
        }
    }
}

/// In-place Cholesky factorisation `P_bb = L Lᵀ` of the diagonal block `blk` of the `n × n`
/// column-major matrix `l` (lower triangle read and overwritten; right-looking, so that the
/// inner loops run down contiguous columns). False if a pivot is ≤ `tol`.
fn chol_in_place(
    l: &mut [f64],
    inv_diag: &mut [f64],
    n: usize,
    blk: Range<usize>,
    tol: f64,
) -> bool {
    let end = blk.end;
    for j in blk {
        let d = l[j * n + j];
        // also false for a NaN pivot
        if d.partial_cmp(&tol) != Some(std::cmp::Ordering::Greater) {
            return false;
        }
        let d = d.sqrt();
        l[j * n + j] = d;
        let inv = 1.0 / d;
        inv_diag[j] = inv;
        for v in &mut l[j * n + j + 1..j * n + end] {
            *v *= inv;
        }
        // trailing update: column k −= L[k, j] · column j (rows k..end)
        for k in j + 1..end {
            let (head, tail) = l.split_at_mut(k * n);
            let colj = &head[j * n + k..j * n + end];
            let lkj = colj[0];
            for (t, &c) in tail[k..end].iter_mut().zip(colj) {
                *t -= lkj * c;
            }
        }
    }
    true
}

/// Solves `L Lᵀ x = r` in place for the factored block `blk` (`r` holds that block's rows):
/// forward substitution by columns (axpy), back substitution by dot products down L's
/// columns (four accumulators).
fn chol_solve(l: &[f64], inv_diag: &[f64], n: usize, blk: Range<usize>, r: &mut [f64]) {
    let s = blk.start;
    let len = blk.len();
    for k in 0..len {
        let col = &l[(s + k) * n + s..(s + k) * n + s + len];
        let v = r[k] * inv_diag[s + k];
        r[k] = v;
        for (o, &c) in r[k + 1..].iter_mut().zip(&col[k + 1..]) {
            *o -= c * v;
        }
    }
    for i in (0..len).rev() {
        let col = &l[(s + i) * n + s..(s + i) * n + s + len];
        let dot = dot4(&col[i + 1..], &r[i + 1..]);
        r[i] = (r[i] - dot) * inv_diag[s + i];
    }
}

/// Dot product with four independent accumulators (the loop is latency-bound otherwise).
#[inline]
fn dot4(a: &[f64], b: &[f64]) -> f64 {
    let len = a.len().min(b.len());
    let (a, b) = (&a[..len], &b[..len]);
    let mut acc = [0.0; 4];
    let chunks = len / 4;
    for q in 0..chunks {
        for u in 0..4 {
            acc[u] += a[4 * q + u] * b[4 * q + u];
        }
    }
    let mut dot = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for q in 4 * chunks..len {
        dot += a[q] * b[q];
    }
    dot
}
