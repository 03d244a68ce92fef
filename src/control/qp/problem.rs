//! The problem data of the QP: the dense cost P, c and constraint rows A, b assembled from the
//! tasks and constraints, the tasks' rows √w H kept for the low-rank factors, and the
//! structure the tasks and constraints declare (their columns: the structural non-zeros of P
//! and A and the diagonal blocks of P).

use super::QpDims;
use crate::control::tasks::{Constraint, ConstraintKind, Task, TaskContext, VarLayout};
use nalgebra::{DMatrix, DVector};
use std::ops::Range;

/// Rows of the task buffer kept for the low-rank block factors.
pub(super) const G_ROWS: usize = 48;

/// One task's rows in the low-rank buffer.
#[derive(Clone, Debug)]
pub(super) struct TaskRows {
    pub cols: Range<usize>,
    pub row: usize,
    pub k: usize,
}

/// One entry of the declared structure: a task's columns, or a constraint block's kind, rows
/// and columns (clamped to the variables).
#[derive(Clone, Debug, PartialEq, Eq)]
enum Declared {
    Task {
        cols: Range<usize>,
    },
    Constraint {
        kind: ConstraintKind,
        rows: usize,
        cols: Range<usize>,
    },
}

/// Where each constraint's rows go in A and b: equalities from row 0, inequalities from `n_eq`,
/// each constraint's rows after the last one's of its kind. Shared by the assembly and the
/// clearing of its writes, so that both see the same rows.
#[derive(Clone)]
struct ConstraintRows {
    next_eq: usize,
    next_in: usize,
    n_eq: usize,
    m: usize,
}

impl ConstraintRows {
    fn new(n_eq: usize, m: usize) -> Self {
        ConstraintRows {
            next_eq: 0,
            next_in: n_eq,
            n_eq,
            m,
        }
    }

    /// The next `k` rows of `kind`; `Err((end, limit))`, with nothing taken, when they would end
    /// past that kind's rows (an assembly error).
    fn take(&mut self, kind: ConstraintKind, k: usize) -> Result<Range<usize>, (usize, usize)> {
        let (row, limit) = match kind {
            ConstraintKind::Equality => (&mut self.next_eq, self.n_eq),
            ConstraintKind::Inequality => (&mut self.next_in, self.m),
        };
        let end = *row + k;
        if end > limit {
            return Err((end, limit));
        }
        let rows = *row..end;
        *row = end;
        Ok(rows)
    }

    /// Whether every row of both kinds was taken.
    fn filled(&self) -> bool {
        self.next_eq == self.n_eq && self.next_in == self.m
    }
}

/// The declared structure and what is derived from it.
#[derive(Clone)]
struct Structure {
    /// The declared structure the masks and blocks were built from (rebuilt only when it
    /// changes), and the current step's.
    declared: Vec<Declared>,
    declared_new: Vec<Declared>,
    /// The diagonal blocks of P: maximal column ranges that no task's declared columns cross
    /// (`[q̈₁] [q̈₂]` before contact, `[q̈₁] [q̈₂] [box lin] [box ang] [λ]` after).
    blocks: Vec<Range<usize>>,
    /// `row_in_block[i * n_blocks + b]`: row i of A has a structural non-zero in block b.
    row_in_block: Vec<bool>,
    /// Structural non-zeros of the upper triangle of P (index `j n + i`, i ≤ j) and of A
    /// (index `j m + i`), and scratch copies to detect a change (which rebuilds Clarabel).
    p_mask: Vec<bool>,
    a_mask: Vec<bool>,
    p_mask_new: Vec<bool>,
    a_mask_new: Vec<bool>,
}

/// The assembled QP `min ½ χᵀ P χ + cᵀ χ  s.t.  A χ (= | ≤) b` (equality rows first).
#[derive(Clone)]
pub(super) struct Problem {
    pub layout: VarLayout,
    pub n_eq: usize,
    pub n_in: usize,
    /// ε of the ½ ε ‖χ‖² regularisation.
    pub eps: f64,
    pub p: DMatrix<f64>,
    pub c: DVector<f64>,
    pub a: DMatrix<f64>,
    pub b: DVector<f64>,
    /// One task's H and η (`max_task_dim` rows).
    h: DMatrix<f64>,
    eta: DVector<f64>,
    /// Set when the assembled rows do not match the declared dimensions.
    pub assembly_error: bool,
    /// The tasks' rows √w H (row-major, `G_ROWS` × n; only the task's own columns written),
    /// their column ranges and first rows, and whether they all fitted.
    pub g_rows: Vec<f64>,
    pub task_rows: Vec<TaskRows>,
    pub g_overflow: bool,
    structure: Structure,
}

impl Problem {
    pub fn new(layout: VarLayout, dims: QpDims, eps: f64) -> Problem {
        let n = layout.n;
        let m = dims.n_eq + dims.n_in;
        Problem {
            layout,
            n_eq: dims.n_eq,
            n_in: dims.n_in,
            eps,
            p: DMatrix::zeros(n, n),
            c: DVector::zeros(n),
            a: DMatrix::zeros(m, n),
            b: DVector::zeros(m),
            h: DMatrix::zeros(dims.max_task_dim, n),
            eta: DVector::zeros(dims.max_task_dim),
            assembly_error: false,
            g_rows: vec![0.0; G_ROWS * n],
            task_rows: Vec::with_capacity(G_ROWS),
            g_overflow: false,
            structure: Structure {
                declared: Vec::with_capacity(32),
                declared_new: Vec::with_capacity(32),
                blocks: Vec::with_capacity(n),
                row_in_block: Vec::with_capacity(m * n),
                p_mask: vec![false; n * n],
                a_mask: vec![false; m * n],
                p_mask_new: vec![false; n * n],
                a_mask_new: vec![false; m * n],
            },
        }
    }

    /// Rows of A.
    pub fn m(&self) -> usize {
        self.n_eq + self.n_in
    }

    pub fn blocks(&self) -> &[Range<usize>] {
        &self.structure.blocks
    }

    /// Whether row i of A has a structural non-zero in block b.
    #[inline]
    pub fn row_in_block(&self, i: usize, b: usize) -> bool {
        self.structure.row_in_block[i * self.structure.blocks.len() + b]
    }

    /// Structural non-zeros of P's upper triangle and of A (column-major masks).
    pub fn masks(&self) -> (&[bool], &[bool]) {
        (&self.structure.p_mask, &self.structure.a_mask)
    }

    /// Builds P, c, A, b from the tasks and constraints (no allocation). True when the
    /// structural non-zeros changed (the Clarabel solver must be rebuilt).
    pub fn assemble(
        &mut self,
        ctx: &TaskContext,
        tasks: &[&dyn Task],
        constraints: &[&dyn Constraint],
    ) -> bool {
        let n = self.layout.n;
        self.assembly_error = false;
        self.clear_last_assembly();
        if cfg!(debug_assertions) {
            // so that the check of each constraint's columns sees this assembly's writes alone
            self.a.as_mut_slice().fill(0.0);
        }
        for i in 0..n {
            self.p[(i, i)] = self.eps;
        }
        self.c.as_mut_slice().fill(0.0);
        self.task_rows.clear();
        self.g_overflow = false;
        for (i, t) in tasks.iter().enumerate() {
            self.add_task(ctx, i, *t);
        }
        self.fill_constraints(ctx, constraints);
        self.update_structure(tasks, constraints)
    }

    /// Zeroes what the last assembly wrote into P and A, read off the declared structure it
    /// left: its tasks' column squares of P, and its constraints' rows ([`ConstraintRows`], as
    /// [`Self::fill_constraints`] placed them) × declared columns of A. P and A are then zero but
    /// on P's diagonal (slice fills, i.e. memset; nalgebra's `fill` walks a strided iterator).
    fn clear_last_assembly(&mut self) {
        let (n, m) = (self.layout.n, self.m());
        let (p, a) = (self.p.as_mut_slice(), self.a.as_mut_slice());
        let mut placed = ConstraintRows::new(self.n_eq, m);
        for d in &self.structure.declared {
            match d {
                Declared::Task { cols } => {
                    let c = cols.start.min(n)..cols.end.min(n);
                    for j in c.clone() {
                        p[j * n + c.start..j * n + c.end].fill(0.0);
                    }
                }
                Declared::Constraint { kind, rows, cols } => {
                    // a constraint that did not fit was not filled (an assembly error)
                    if let Ok(r) = placed.take(*kind, *rows) {
                        for j in cols.clone() {
                            a[j * m + r.start..j * m + r.end].fill(0.0);
                        }
                    }
                }
            }
        }
    }

    /// Adds `w Hᵀ H` and `w Hᵀ η` of one task over its declared columns, and keeps √w H.
    fn add_task(&mut self, ctx: &TaskContext, index: usize, t: &dyn Task) {
        let n = self.layout.n;
        let k = t.dim();
        let cols = t.columns(&self.layout);
        let fits = k <= self.h.nrows() && cols.end <= n && cols.start <= cols.end;
        debug_assert!(
            fits,
            "task {index}: {k} rows on columns {cols:?} do not fit the QP's {} task rows × {n} \
                 columns (size the QP with QpDims::of its tasks)",
            self.h.nrows()
        );
        if !fits {
            self.assembly_error = true;
            return;
        }
        // Only the task's rows of its declared columns are read below, so only they need zeros
        // (a contiguous run per column); debug builds clear all of H so that the check of
        // writes outside the declared columns sees this task's writes alone.
        if cfg!(debug_assertions) {
            self.h.as_mut_slice().fill(0.0);
        } else {
            let hr = self.h.nrows();
            let hv = self.h.as_mut_slice();
            for j in cols.clone() {
                hv[j * hr..j * hr + k].fill(0.0);
            }
        }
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

    /// A and b: each constraint's rows, equalities from row 0, inequalities from `n_eq`.
    fn fill_constraints(&mut self, ctx: &TaskContext, constraints: &[&dyn Constraint]) {
        self.b.as_mut_slice().fill(0.0);
        let mut placed = ConstraintRows::new(self.n_eq, self.m());
        for (index, con) in constraints.iter().enumerate() {
            let k = con.dim();
            let rows = match placed.take(con.kind(), k) {
                Ok(rows) => rows,
                Err((end, limit)) => {
                    debug_assert!(
                        false,
                        "constraint {index} ({:?}, {k} rows) ends at row {end} past {limit} \
                         (size the QP with QpDims::of its constraints)",
                        con.kind()
                    );
                    self.assembly_error = true;
                    continue;
                }
            };
            let mut av = self.a.rows_mut(rows.start, k);
            let mut bv = self.b.rows_mut(rows.start, k);
            con.fill(ctx, &mut av, &mut bv);
            let cols = con.columns(&self.layout);
            debug_assert!(
                (0..self.layout.n)
                    .filter(|j| !cols.contains(j))
                    .all(|j| rows.clone().all(|i| self.a[(i, j)] == 0.0)),
                "constraint {index} wrote outside its declared columns"
            );
        }
        let filled = placed.filled();
        debug_assert!(
            filled,
            "the constraints fill {} equality and {} inequality rows, the QP has {} and {} \
                 (size the QP with QpDims::of its constraints)",
            placed.next_eq,
            placed.next_in - self.n_eq,
            self.n_eq,
            self.n_in
        );
        if !filled {
            self.assembly_error = true;
        }
    }

    /// Structural non-zeros and diagonal blocks from the declared columns, rebuilt only when
    /// the declared structure changes. True when the masks changed.
    fn update_structure(&mut self, tasks: &[&dyn Task], constraints: &[&dyn Constraint]) -> bool {
        let n = self.layout.n;
        let st = &mut self.structure;
        st.declared_new.clear();
        for t in tasks {
            let cols = t.columns(&self.layout);
            st.declared_new.push(Declared::Task { cols });
        }
        for con in constraints {
            let r = con.columns(&self.layout);
            st.declared_new.push(Declared::Constraint {
                kind: con.kind(),
                rows: con.dim(),
                cols: r.start.min(n)..r.end.min(n),
            });
        }
        if st.declared_new == st.declared && !st.blocks.is_empty() {
            return false;
        }
        std::mem::swap(&mut st.declared, &mut st.declared_new);
        self.build_p_mask_and_blocks(tasks);
        self.build_a_mask(constraints);
        let st = &mut self.structure;
        if st.p_mask_new != st.p_mask || st.a_mask_new != st.a_mask {
            std::mem::swap(&mut st.p_mask, &mut st.p_mask_new);
            std::mem::swap(&mut st.a_mask, &mut st.a_mask_new);
            return true;
        }
        false
    }

    /// P's structural non-zeros (the diagonal and each task's columns) and its diagonal blocks.
    fn build_p_mask_and_blocks(&mut self, tasks: &[&dyn Task]) {
        let n = self.layout.n;
        let st = &mut self.structure;
        st.p_mask_new.fill(false);
        for i in 0..n {
            st.p_mask_new[i * n + i] = true;
        }
        // linked[j]: some task couples column j − 1 and column j (the blocks' boundaries)
        let mut linked = [false; 128];
        let big = n > linked.len();
        for t in tasks {
            let r = t.columns(&self.layout);
            let r = r.start.min(n)..r.end.min(n);
            for j in r.clone() {
                for i in r.start..=j {
                    st.p_mask_new[j * n + i] = true;
                }
                if j > r.start && !big {
                    linked[j] = true;
                }
            }
        }
        st.blocks.clear();
        if big {
            // one block (the fast path then factors P whole)
            st.blocks.push(0..n);
        } else {
            let mut start = 0;
            for (j, &l) in linked.iter().enumerate().take(n).skip(1) {
                if !l {
                    st.blocks.push(start..j);
                    start = j;
                }
            }
            st.blocks.push(start..n);
        }
    }

    /// A's structural non-zeros (each constraint's rows × declared columns) and the rows'
    /// blocks.
    fn build_a_mask(&mut self, constraints: &[&dyn Constraint]) {
        let n = self.layout.n;
        let m = self.m();
        let st = &mut self.structure;
        st.a_mask_new.fill(false);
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
                    st.a_mask_new[j * m + i] = true;
                }
            }
        }
        let nb = st.blocks.len();
        st.row_in_block.clear();
        for e in 0..m {
            for b in 0..nb {
                let any = st.blocks[b].clone().any(|j| st.a_mask_new[j * m + e]);
                st.row_in_block.push(any);
            }
        }
    }
}
