//! The interior-point solve by Clarabel (the settings and their reasons: the module docs of
//! [`super`]): the CSC values of the problem's structural non-zeros and the reusable solver.

use super::problem::Problem;
use super::{QpConfig, QpStatus};
use ::clarabel::algebra::CscMatrix;
use ::clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::DVector;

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

fn status_of(s: SolverStatus) -> QpStatus {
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

/// Clarabel's data and solver for one QP.
pub(super) struct ClarabelSolver {
    settings: DefaultSettings<f64>,
    cones: Vec<SupportedConeT<f64>>,
    /// CSC values of the upper triangle of P (column-major) and of A.
    p_nz: Vec<f64>,
    a_nz: Vec<f64>,
    c_vec: Vec<f64>,
    b_vec: Vec<f64>,
    solver: Option<DefaultSolver<f64>>,
    /// The CSC value arrays hold the current step's data (they are filled only when Clarabel
    /// is needed).
    csc_current: bool,
}

impl ClarabelSolver {
    pub fn new(config: &QpConfig, n: usize, n_eq: usize, n_in: usize) -> ClarabelSolver {
        let m = n_eq + n_in;
        let mut cones = Vec::with_capacity(2);
        if n_eq > 0 {
            cones.push(SupportedConeT::ZeroConeT(n_eq));
        }
        if n_in > 0 {
            cones.push(SupportedConeT::NonnegativeConeT(n_in));
        }
        ClarabelSolver {
            settings: config.clarabel_settings(),
            cones,
            p_nz: Vec::with_capacity(n * (n + 1) / 2),
            a_nz: Vec::with_capacity(m * n),
            c_vec: Vec::with_capacity(n),
            b_vec: Vec::with_capacity(m),
            solver: None,
            csc_current: false,
        }
    }

    /// A copy of the data buffers, if no Clarabel solver was built yet (`None` otherwise: a
    /// built solver carries Clarabel's own state, which is not copied).
    pub fn try_clone(&self) -> Option<ClarabelSolver> {
        if self.solver.is_some() {
            return None;
        }
        Some(ClarabelSolver {
            settings: self.settings.clone(),
            cones: self.cones.clone(),
            p_nz: self.p_nz.clone(),
            a_nz: self.a_nz.clone(),
            c_vec: self.c_vec.clone(),
            b_vec: self.b_vec.clone(),
            solver: None,
            csc_current: self.csc_current,
        })
    }

    /// A new step's data was assembled; `structure_changed`: its non-zero pattern differs
    /// (the solver is rebuilt at the next solve).
    pub fn new_data(&mut self, structure_changed: bool) {
        self.csc_current = false;
        if structure_changed {
            self.solver = None;
        }
    }

    /// Solves the assembled problem into `x` (written only when the status is ok and the
    /// solution finite): the status and the interior-point iterations.
    pub fn solve(&mut self, pb: &Problem, x: &mut DVector<f64>) -> (QpStatus, u32) {
        if !pb.assembly_error {
            self.fill_csc(pb);
        }
        let ready = !pb.assembly_error
            && self
                .p_nz
                .iter()
                .chain(&self.c_vec)
                .chain(&self.a_nz)
                .chain(&self.b_vec)
                .all(|v| v.is_finite())
            && (self.update_solver() || self.build_solver(pb));
        if !ready {
            return (QpStatus::SetupFailed, 0);
        }
        let s = self.solver.as_mut().expect("solver set up");
        s.solve();
        let mut status = status_of(s.solution.status);
        if status.is_ok() {
            if s.solution.x.iter().all(|v| v.is_finite()) {
                x.copy_from_slice(&s.solution.x);
            } else {
                status = QpStatus::SetupFailed;
            }
        }
        (status, s.solution.iterations)
    }

    /// Copies the structural non-zeros of P (upper triangle) and A into the CSC value arrays
    /// Clarabel reads (capacity reserved at construction: no reallocation).
    fn fill_csc(&mut self, pb: &Problem) {
        if self.csc_current {
            return;
        }
        let n = pb.layout.n;
        let m = pb.m();
        let (p_mask, a_mask) = pb.masks();
        self.p_nz.clear();
        for j in 0..n {
            for i in 0..=j {
                if p_mask[j * n + i] {
                    self.p_nz.push(pb.p[(i, j)]);
                }
            }
        }
        self.a_nz.clear();
        for j in 0..n {
            for i in 0..m {
                if a_mask[j * m + i] {
                    self.a_nz.push(pb.a[(i, j)]);
                }
            }
        }
        self.c_vec.clear();
        self.c_vec.extend_from_slice(pb.c.as_slice());
        self.b_vec.clear();
        self.b_vec.extend_from_slice(pb.b.as_slice());
        self.csc_current = true;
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

    fn build_solver(&mut self, pb: &Problem) -> bool {
        let n = pb.layout.n;
        let (p_mask, a_mask) = pb.masks();
        let p = Self::csc_from_mask(n, n, p_mask, &self.p_nz);
        let a = Self::csc_from_mask(pb.m(), n, a_mask, &self.a_nz);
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
}
