//! The exact solve (the fast path): when no inequality is active at the optimum, the QP's
//! solution is that of the equality-constrained least-squares problem, i.e. of the KKT system
//! `[P Aₑᵀ; Aₑ 0] [χ; ν] = [−c; bₑ]`. P is block diagonal (the tasks' declared columns: the two
//! arms are independent before contact; arms, box and contact-force weights after) and positive
//! definite (ε > 0), so the system is solved by block Cholesky factors of P and the Schur
//! complement S = Aₑ P⁻¹ Aₑᵀ:
//! `χ₀ = −P⁻¹ c`, `S ν = Aₑ χ₀ − bₑ`, `χ = χ₀ − P⁻¹ Aₑᵀ ν`.
//!
//! If χ violates inequality rows, an active set takes over: the violated rows join the
//! equalities (all at once, in row order), an active row whose multiplier is negative leaves
//! (the most negative first), and the Schur system is solved again, until χ is feasible with
//! all active multipliers ≥ 0 — the KKT conditions of the convex QP, so χ is its optimum. If
//! that does not happen within [`MAX_ACTIVE_SET_ITERATIONS`], or a factor is not positive
//! definite (a degenerate working set), the caller runs Clarabel. The result is the same
//! optimum (rounded differently, and without the interior-point tolerance).

use super::problem::{Problem, TaskRows};
use nalgebra::{DMatrix, DVector};
use std::ops::Range;

/// Working-set changes the exact active-set solve may take before it hands over to Clarabel.
pub const MAX_ACTIVE_SET_ITERATIONS: usize = 30;

/// Largest task (rows) whose block may be factored by Woodbury.
const LOW_RANK_MAX: usize = 8;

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

/// The factors of P's diagonal blocks.
#[derive(Clone)]
struct Factors {
    /// How each block is factored.
    kind: Vec<BlockFactor>,
    /// Cholesky factors (lower triangles, in place of a copy of P) and their pivots' inverses.
    chol_p: DMatrix<f64>,
    inv_diag_p: Vec<f64>,
    /// The low-rank factors' storage (`LOW_RANK_MAX`² and `LOW_RANK_MAX` per block).
    lowrank_k: Vec<f64>,
    lowrank_inv: Vec<f64>,
}

/// The active-set workspace.
#[derive(Clone)]
struct ActiveSet {
    /// Y = P⁻¹ A_Wᵀ (one column per working row), the Schur complement S = A_W Y, its pivots'
    /// inverses and the multipliers ν.
    y: DMatrix<f64>,
    schur: Vec<f64>,
    inv_diag_s: Vec<f64>,
    nu: Vec<f64>,
    /// χ₀ = −P⁻¹ c and the candidate χ.
    x0: DVector<f64>,
    x: DVector<f64>,
    /// The working set's inequality rows.
    active: Vec<usize>,
    /// Aᵀ (n × m, column-major: the rows of A contiguous; filled for the working rows).
    a_t: Vec<f64>,
    /// Inequality check: A χ and Σ|aᵢⱼ χⱼ| per row.
    row_ax: Vec<f64>,
    row_mag: Vec<f64>,
}

/// The exact solver's workspace.
#[derive(Clone)]
pub(super) struct Exact {
    factors: Factors,
    set: ActiveSet,
    /// Inequality rows active at the last successful solve.
    pub active_last: usize,
}

impl Exact {
    /// Workspace for `n` variables, `m` constraint rows of which `n_in` inequalities.
    pub fn new(n: usize, m: usize, n_in: usize) -> Exact {
        Exact {
            factors: Factors {
                kind: Vec::with_capacity(n),
                chol_p: DMatrix::zeros(n, n),
                inv_diag_p: vec![0.0; n],
                lowrank_k: vec![0.0; n * LOW_RANK_MAX * LOW_RANK_MAX],
                lowrank_inv: vec![0.0; n * LOW_RANK_MAX],
            },
            set: ActiveSet {
                y: DMatrix::zeros(n, m.min(n)),
                schur: vec![0.0; m.min(n).pow(2)],
                inv_diag_s: vec![0.0; m.min(n)],
                nu: vec![0.0; m.min(n)],
                x0: DVector::zeros(n),
                x: DVector::zeros(n),
                active: Vec::with_capacity(n_in),
                a_t: vec![0.0; n * m],
                row_ax: vec![0.0; m],
                row_mag: vec![0.0; m],
            },
            active_last: 0,
        }
    }

    /// The exact solution of the assembled problem into `x`; false (and `x` untouched) when it
    /// does not settle (see the module docs).
    pub fn solve(&mut self, pb: &Problem, x: &mut DVector<f64>) -> bool {
        if !self.factors.factor(pb) {
            return false;
        }
        let solver = self.factors.solver(pb);
        let set = &mut self.set;
        set.start(pb, &solver);
        for _ in 0..MAX_ACTIVE_SET_ITERATIONS {
            if !set.solve_working_set(pb) {
                return false;
            }
            if set.drop_negative_multiplier(pb.n_eq) {
                continue;
            }
            match set.add_violated_rows(pb, &solver) {
                None => return false,
                Some(0) => {
                    x.as_mut_slice().copy_from_slice(set.x.as_slice());
                    self.active_last = set.active.len();
                    return true;
                }
                Some(_) => {}
            }
        }
        false
    }
}

impl Factors {
    /// Factors P block by block: a block that holds a single task of k rows with 2k < its size
    /// is εI + GᵀG (G = √w H): Woodbury, P⁻¹ = (I − Gᵀ(εI + GGᵀ)⁻¹G)/ε, factors the k × k
    /// matrix only (the 32 cone weights under the 2-row force task); the others get a Cholesky
    /// factor (lower triangle of `chol_p`). False if a factor is not positive definite.
    fn factor(&mut self, pb: &Problem) -> bool {
        let n = pb.layout.n;
        // P is symmetric positive semi-definite: its largest entry is on the diagonal
        let mut scale: f64 = 0.0;
        for i in 0..n {
            scale = scale.max(pb.p[(i, i)].abs());
        }
        if !(scale.is_finite() && scale > 0.0) {
            return false;
        }
        let tol = 1e-13 * scale;
        let eps = pb.eps;
        self.kind.clear();
        let p = pb.p.as_slice();
        for (b, blk) in pb.blocks().iter().enumerate() {
            let mut inside = pb
                .task_rows
                .iter()
                .filter(|t| t.cols.start >= blk.start && t.cols.end <= blk.end && t.k > 0);
            let single = match (inside.next(), inside.next()) {
                (Some(t), None) => Some(t),
                _ => None,
            };
            let low_rank = single.filter(|t| {
                !pb.g_overflow
                    && eps > 0.0
                    && t.k <= LOW_RANK_MAX
                    && 2 * t.k < blk.len()
                    && t.cols == *blk
            });
            if let Some(t) = low_rank {
                if !self.factor_low_rank(pb, b, blk, t, scale) {
                    return false;
                }
            } else {
                let l = self.chol_p.as_mut_slice();
                for j in blk.clone() {
                    for i in j..blk.end {
                        l[j * n + i] = p[j * n + i];
                    }
                }
                if !chol_in_place(l, &mut self.inv_diag_p, n, blk.clone(), tol) {
                    return false;
                }
                self.kind.push(BlockFactor::Cholesky);
            }
        }
        true
    }

    /// The k × k factor εI + G Gᵀ of block `b` (one task `t` of k rows spans it).
    fn factor_low_rank(
        &mut self,
        pb: &Problem,
        b: usize,
        blk: &Range<usize>,
        t: &TaskRows,
        scale: f64,
    ) -> bool {
        let n = pb.layout.n;
        let kk = t.k;
        let g = &pb.g_rows;
        let km = &mut self.lowrank_k[b * LOW_RANK_MAX * LOW_RANK_MAX..];
        for jj in 0..kk {
            let gj = &g[(t.row + jj) * n + blk.start..(t.row + jj) * n + blk.end];
            for ii in jj..kk {
                let gi = &g[(t.row + ii) * n + blk.start..(t.row + ii) * n + blk.end];
                km[jj * kk + ii] = dot4(gi, gj) + if ii == jj { pb.eps } else { 0.0 };
            }
        }
        let inv = &mut self.lowrank_inv[b * LOW_RANK_MAX..(b + 1) * LOW_RANK_MAX];
        if !chol_in_place(&mut km[..kk * kk], inv, kk, 0..kk, 1e-13 * scale) {
            return false;
        }
        self.kind.push(BlockFactor::LowRank { row: t.row, k: kk });
        true
    }

    fn solver<'a>(&'a self, pb: &'a Problem) -> BlockSolver<'a> {
        BlockSolver {
            n: pb.layout.n,
            kind: &self.kind,
            chol: self.chol_p.as_slice(),
            inv_diag: &self.inv_diag_p,
            g: &pb.g_rows,
            lowrank_k: &self.lowrank_k,
            lowrank_inv: &self.lowrank_inv,
            eps: pb.eps,
        }
    }
}

impl ActiveSet {
    /// χ₀ = −P⁻¹ c, the equality rows of Aᵀ and their columns of Y; an empty active set.
    fn start(&mut self, pb: &Problem, solver: &BlockSolver) {
        let n = pb.layout.n;
        let (ne, m) = (pb.n_eq, pb.m());
        for j in 0..n {
            self.x[j] = -pb.c[j];
        }
        for (b, blk) in pb.blocks().iter().enumerate() {
            solver.solve(b, blk.clone(), &mut self.x.as_mut_slice()[blk.clone()]);
        }
        // Aᵀ (row i of A contiguous at i n): the equality rows now; an inequality row when it
        // enters the working set
        let a = pb.a.as_slice();
        let at = &mut self.a_t[..n * m];
        for i in 0..ne {
            for j in 0..n {
                at[i * n + j] = a[j * m + i];
            }
        }
        self.x0.as_mut_slice().copy_from_slice(self.x.as_slice());
        self.active.clear();
        let y = self.y.as_mut_slice();
        for e in 0..ne {
            y_column(pb, solver, &self.a_t, e, &mut y[e * n..(e + 1) * n]);
        }
    }

    /// Row of A of working-set entry q (the equalities, then the active inequalities).
    #[inline]
    fn row(&self, ne: usize, q: usize) -> usize {
        if q < ne {
            q
        } else {
            self.active[q - ne]
        }
    }

    /// χ for the current working set: S = A_W Y (lower triangle), r = A_W χ₀ − b_W, S ν = r,
    /// χ = χ₀ − Y ν. False if S is not positive definite or χ is not finite.
    fn solve_working_set(&mut self, pb: &Problem) -> bool {
        let n = pb.layout.n;
        let ne = pb.n_eq;
        let k = ne + self.active.len();
        self.x.as_mut_slice().copy_from_slice(self.x0.as_slice());
        if k > 0 {
            self.schur_complement(pb, k);
            let y = self.y.as_slice();
            for q in 0..k {
                let rq = self.row(ne, q);
                self.nu[q] = dot4(&self.a_t[rq * n..(rq + 1) * n], self.x0.as_slice()) - pb.b[rq];
            }
            let s = &mut self.schur[..k * k];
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
                    // slices: nalgebra's matrix iterator checks its column end at every step
                    let x = self.x.as_mut_slice();
                    for (xj, &yj) in x.iter_mut().zip(&y[q * n..(q + 1) * n]) {
                        *xj -= yj * v;
                    }
                }
            }
        }
        self.x.as_slice().iter().all(|v| v.is_finite())
    }

    /// The lower triangle of S = A_W Y over the blocks both rows touch.
    fn schur_complement(&mut self, pb: &Problem, k: usize) {
        let n = pb.layout.n;
        let ne = pb.n_eq;
        let (at, y) = (&self.a_t, self.y.as_slice());
        let s = &mut self.schur[..k * k];
        for f in 0..k {
            let rf = if f < ne { f } else { self.active[f - ne] };
            for e in f..k {
                let re = if e < ne { e } else { self.active[e - ne] };
                let mut acc = 0.0;
                for (b, blk) in pb.blocks().iter().enumerate() {
                    if pb.row_in_block(re, b) && pb.row_in_block(rf, b) {
                        acc += dot4(
                            &at[re * n + blk.start..re * n + blk.end],
                            &y[f * n + blk.start..f * n + blk.end],
                        );
                    }
                }
                s[f * k + e] = acc;
            }
        }
    }

    /// An active inequality with a negative multiplier (the most negative) leaves the working
    /// set; true if one left.
    fn drop_negative_multiplier(&mut self, ne: usize) -> bool {
        let n = self.x.len();
        let k = ne + self.active.len();
        let nu_max = self.nu[..k].iter().fold(0.0f64, |acc, v| acc.max(v.abs()));
        let mut leave: Option<(usize, f64)> = None;
        for q in ne..k {
            let v = self.nu[q];
            if v < -1e-9 * (1.0 + nu_max) && leave.is_none_or(|(_, w)| v < w) {
                leave = Some((q, v));
            }
        }
        let Some((q, _)) = leave else {
            return false;
        };
        self.active.remove(q - ne);
        self.y.as_mut_slice().copy_within((q + 1) * n..k * n, q * n);
        true
    }

    /// Every other inequality row A χ ≤ b, with a small tolerance relative to the row's size
    /// |b| + Σ|aᵢⱼ χⱼ| (column by column, so that the loops vectorise); all violated rows
    /// enter (in row order). The number that entered, `None` if the working set is full.
    fn add_violated_rows(&mut self, pb: &Problem, solver: &BlockSolver) -> Option<usize> {
        let n = pb.layout.n;
        let (ne, m) = (pb.n_eq, pb.m());
        let a = pb.a.as_slice();
        let (ax, mag) = (&mut self.row_ax[..m], &mut self.row_mag[..m]);
        ax.fill(0.0);
        mag.fill(0.0);
        for j in 0..n {
            let xj = self.x[j];
            let col = &a[j * m + ne..(j + 1) * m];
            for ((o, g), &aij) in ax[ne..].iter_mut().zip(&mut mag[ne..]).zip(col) {
                let t = aij * xj;
                *o += t;
                *g += t.abs();
            }
        }
        let y = self.y.as_mut_slice();
        let mut entered = 0;
        for i in ne..m {
            let bi = pb.b[i];
            if ax[i] - bi > 1e-9 * (1.0 + bi.abs() + mag[i]) && !self.active.contains(&i) {
                let k = ne + self.active.len();
                if k >= n.min(m) {
                    return None;
                }
                self.active.push(i);
                let at = &mut self.a_t[..n * m];
                for j in 0..n {
                    at[i * n + j] = a[j * m + i];
                }
                y_column(pb, solver, &self.a_t, i, &mut y[k * n..(k + 1) * n]);
                entered += 1;
            }
        }
        Some(entered)
    }
}

/// The column P⁻¹ aᵢ of Y for row i of A (`at` holds that row), block by block.
fn y_column(pb: &Problem, solver: &BlockSolver, at: &[f64], row: usize, ycol: &mut [f64]) {
    let n = pb.layout.n;
    for (b, blk) in pb.blocks().iter().enumerate() {
        let yb = &mut ycol[blk.clone()];
        if pb.row_in_block(row, b) {
            yb.copy_from_slice(&at[row * n + blk.start..row * n + blk.end]);
            solver.solve(b, blk.clone(), yb);
        } else {
            yb.fill(0.0);
        }
    }
}

/// The factored blocks of P.
struct BlockSolver<'a> {
    n: usize,
    kind: &'a [BlockFactor],
    chol: &'a [f64],
    inv_diag: &'a [f64],
    g: &'a [f64],
    lowrank_k: &'a [f64],
    lowrank_inv: &'a [f64],
    eps: f64,
}

impl BlockSolver<'_> {
    /// r ← P_bb⁻¹ r for block `b` (`r` holds that block's rows).
    fn solve(&self, b: usize, blk: Range<usize>, r: &mut [f64]) {
        match self.kind[b] {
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
