//! `jump-aware-qp`: the impact-aware task-space QP of Wang, Dehio, Tanguy and Kheddar (IJRR
//! 2023, arXiv 2006.01987), with the constraint forms of the public `mc_impact_constraints`
//! code (`BoundJointVelocityJump`, `BoundJointTorqueJump`; docs/controllers/jump-aware-qp.md).
//!
//! In the ante-impact mode every control step assumes that the impact happens at the next
//! step: with the pre-impact velocity ν⁻(χ) = ν + Δt S χ (S: the arms' q̈ of χ = [q̈₁; q̈₂]) and
//! the bench's rigid inelastic two-pad map (G, H of [`ImpactSystem::jump_operators`]) the
//! ante-impact QP gets, per arm a, the hard inequality rows
//!
//! ```text
//! q̇_min ≤ q̇_a − G_a ν⁻(χ) ≤ q̇_max              (velocity after the jump)
//! −m τ_max ≤ −H_a ν⁻(χ) / δt ≤ m τ_max           (impulsive torque)
//! ```
//!
//! 56 rows on both arms' columns (the box is shared, so the rows couple the arms). If the QP
//! with them fails, the step is solved again without them (the thesis's ante-impact QP) and
//! counted as relaxed. At the first detected impact the shell switches once to the post-impact
//! QP (`SwitchPolicy::AtFirstImpact`), on the post-impact reference calibrated through this
//! controller's own nominal impact (`AnteFamily::JumpAware`).

use super::ControllerStrategy;
use crate::control::modes::StepTiming;
use crate::control::qp::{Qp, QpReport, QpStatus};
use crate::control::tasks::{Constraint, ConstraintKind, TaskContext, VarLayout};
use crate::control::{Controller, Feedback};
use crate::interface::{SensorReading, TorqueCommand};
use crate::model::impact::{generalized_velocity, ImpactSystem, MatV, VecV};
use crate::model::{Model, VecJ, NJ};
use nalgebra::{DMatrixViewMut, DVectorViewMut, SMatrix, SVector};
use std::ops::Range;

/// The impact duration δt (s): `qpEstimatorParameter::impactDuration` of
/// `mc_impact_predictor`.
pub const IMPACT_DURATION: f64 = 0.005;

/// The torque-jump bound's multiplier m of the rated joint torques: 1.3, the smallest m in
/// steps of 0.1 from 1 with which the bench's nominal calibration finds a feasible
/// post-impact state (m = 1 and 1.2 slow the approach so much that the pads, 5.8 cm behind
/// their reference at the impact, still turn against the box by 0.024 rad/s 50 ms later).
/// The source's example controller uses 3.5 (docs/controllers/jump-aware-qp.md, choice 1).
pub const TORQUE_JUMP_SCALE: f64 = 1.3;

/// Rows of one bound (2 sides × 7 joints × 2 arms).
pub const BOUND_ROWS: usize = 4 * NJ;

/// The rows `A χ ≤ b` of one bound.
pub type BoundRows = (SMatrix<f64, BOUND_ROWS, 14>, SVector<f64, BOUND_ROWS>);

/// The prediction of one step: the impact at the next step, as rows on χ = [q̈₁; q̈₂].
#[derive(Clone, Debug)]
pub struct JumpPrediction {
    /// The sensed generalised velocity ν = [q̇₁; q̇₂; v_box; ω_box].
    pub nu: VecV,
    /// G and H of the two-pad impact ([`ImpactSystem::jump_operators`]).
    pub g: MatV,
    pub h: MatV,
    /// The prediction horizon Δt (the control period) and the impact duration δt.
    pub dt: f64,
    pub impact_duration: f64,
    /// The bounds: the joints' velocity limits and m τ_max (per arm).
    pub max_velocity: [VecJ; 2],
    pub max_tau_jump: [VecJ; 2],
    /// The velocity-jump and torque-jump rows. Row 14a + i bounds joint i of arm a from above,
    /// row 14a + 7 + i from below.
    pub velocity: BoundRows,
    pub torque: BoundRows,
}

impl JumpPrediction {
    /// The prediction from the impact system at the sensed state and the sensed ν; `None` if
    /// the map is singular.
    pub fn new(
        sys: &ImpactSystem,
        nu: VecV,
        model: &Model,
        dt: f64,
        impact_duration: f64,
        torque_jump_scale: f64,
    ) -> Option<JumpPrediction> {
        let (g, h) = sys.jump_operators([true, true])?;
        let max_velocity = [0, 1].map(|a| VecJ::from_column_slice(&model.arms[a].max_velocity));
        let max_tau_jump =
            [0, 1].map(|a| VecJ::from_column_slice(&model.arms[a].max_torque) * torque_jump_scale);
        let gnu = g * nu;
        let hnu = h * nu;
        let mut velocity: BoundRows = (SMatrix::zeros(), SVector::zeros());
        let mut torque: BoundRows = (SMatrix::zeros(), SVector::zeros());
        let k = dt / impact_duration;
        for a in 0..2 {
            for i in 0..NJ {
                let r = 7 * a + i;
                let (up, lo) = (14 * a + i, 14 * a + NJ + i);
                for c in 0..14 {
                    // q̇⁺_r = q̇_r − (G ν)_r − Δt G[r, c] q̈_c
                    velocity.0[(up, c)] = -dt * g[(r, c)];
                    velocity.0[(lo, c)] = dt * g[(r, c)];
                    // Δτ_r = −(H ν)_r/δt − (Δt/δt) H[r, c] q̈_c
                    torque.0[(up, c)] = -k * h[(r, c)];
                    torque.0[(lo, c)] = k * h[(r, c)];
                }
                let (vmax, dq) = (max_velocity[a][i], nu[r]);
                velocity.1[up] = vmax - dq + gnu[r];
                velocity.1[lo] = vmax + dq - gnu[r];
                let tmax = max_tau_jump[a][i];
                torque.1[up] = tmax + hnu[r] / impact_duration;
                torque.1[lo] = tmax - hnu[r] / impact_duration;
            }
        }
        Some(JumpPrediction {
            nu,
            g,
            h,
            dt,
            impact_duration,
            max_velocity,
            max_tau_jump,
            velocity,
            torque,
        })
    }

    /// ν⁻ = ν + Δt S χ for the arms' joint accelerations `ddq`.
    pub fn pre_impact(&self, ddq: &[VecJ; 2]) -> VecV {
        let mut v = self.nu;
        for a in 0..2 {
            for i in 0..NJ {
                v[7 * a + i] += self.dt * ddq[a][i];
            }
        }
        v
    }

    /// The predicted joint velocities after the jump, q̇_a − G_a ν⁻ (the source's form), and
    /// the impulsive torques −H_a ν⁻ / δt, both arms stacked (14).
    pub fn predicted(&self, ddq: &[VecJ; 2]) -> (SVector<f64, 14>, SVector<f64, 14>) {
        let pre = self.pre_impact(ddq);
        let gv = self.g * pre;
        let hv = self.h * pre;
        let dq_post = SVector::<f64, 14>::from_fn(|r, _| self.nu[r] - gv[r]);
        let tau = SVector::<f64, 14>::from_fn(|r, _| -hv[r] / self.impact_duration);
        (dq_post, tau)
    }

    /// Max over joints of |Δτ|/(m τ_max) and of |q̇⁺|/q̇_max at `ddq` (≤ 1: within the bounds).
    pub fn ratios(&self, ddq: &[VecJ; 2]) -> (f64, f64) {
        let (dq_post, tau) = self.predicted(ddq);
        let mut t: f64 = 0.0;
        let mut v: f64 = 0.0;
        for a in 0..2 {
            for i in 0..NJ {
                t = t.max(tau[7 * a + i].abs() / self.max_tau_jump[a][i]);
                v = v.max(dq_post[7 * a + i].abs() / self.max_velocity[a][i]);
            }
        }
        (t, v)
    }
}

/// The largest violation of rows `A χ ≤ b` at χ = [q̈₁; q̈₂], each row's in the exact solver's
/// scale: (aᵢχ − bᵢ)/(1 + |bᵢ| + Σⱼ|aᵢⱼχⱼ|) (≤ 0: satisfied).
pub fn row_violation(rows: &BoundRows, ddq: &[VecJ; 2]) -> f64 {
    let x = SVector::<f64, 14>::from_fn(|r, _| ddq[r / NJ][r % NJ]);
    let mut worst = f64::NEG_INFINITY;
    for i in 0..BOUND_ROWS {
        let (mut ax, mut mag) = (0.0, 0.0);
        for c in 0..14 {
            let t = rows.0[(i, c)] * x[c];
            ax += t;
            mag += t.abs();
        }
        let bi = rows.1[i];
        worst = worst.max((ax - bi) / (1.0 + bi.abs() + mag));
    }
    worst
}

/// Writes `rows` into the QP's A and b at both arms' q̈ columns.
fn fill_rows(
    rows: &BoundRows,
    ctx: &TaskContext,
    a: &mut DMatrixViewMut<'_, f64>,
    b: &mut DVectorViewMut<'_, f64>,
) {
    for arm in 0..2 {
        let c0 = ctx.layout.arm_ddq[arm];
        for i in 0..BOUND_ROWS {
            for j in 0..NJ {
                a[(i, c0 + j)] = rows.0[(i, NJ * arm + j)];
            }
        }
    }
    for i in 0..BOUND_ROWS {
        b[i] = rows.1[i];
    }
}

/// Both arms' q̈ columns (the bounds couple them).
fn arm_columns(layout: &VarLayout) -> Range<usize> {
    let (c0, c1) = (layout.arm_columns(0), layout.arm_columns(1));
    c0.start.min(c1.start)..c0.end.max(c1.end)
}

/// One of the two jump bounds as 28 inequality rows of the QP: the velocity-jump bound
/// ([`JumpPrediction::velocity`]) or the torque-jump bound ([`JumpPrediction::torque`]).
pub struct JumpBound<'a> {
    pub rows: &'a BoundRows,
}

impl Constraint for JumpBound<'_> {
    fn kind(&self) -> ConstraintKind {
        ConstraintKind::Inequality
    }
    fn dim(&self) -> usize {
        BOUND_ROWS
    }
    fn columns(&self, layout: &VarLayout) -> Range<usize> {
        arm_columns(layout)
    }
    fn fill(
        &self,
        ctx: &TaskContext,
        a: &mut DMatrixViewMut<'_, f64>,
        b: &mut DVectorViewMut<'_, f64>,
    ) {
        fill_rows(self.rows, ctx, a, b);
    }
}

/// What one ante-impact step of the controller did (for a [`JumpAware::probe`]).
#[derive(Clone, Debug)]
pub struct JumpStep {
    pub t: f64,
    /// The QP with the bound rows failed; the step ran the thesis's ante-impact QP.
    pub relaxed: bool,
    /// The status of the QP with the bound rows.
    pub bounded_status: QpStatus,
    /// A bound row holds with equality (to 1e-9 of its bound) at the applied q̈.
    pub active: bool,
    /// Max over joints of the predicted |Δτ|/(m τ_max) and |q̇⁺|/q̇_max at the applied q̈.
    pub tau_ratio: f64,
    pub velocity_ratio: f64,
    /// The largest row violation at the applied q̈ ([`row_violation`], both bounds).
    pub violation: f64,
    /// The predicted impulsive torques at the applied q̈ (N m, both arms).
    pub tau_jump: [f64; 14],
}

/// The strategy: the bounds' parameters (ablations set them through a test-built registry
/// row) and the QP with the bound rows.
pub struct JumpAware {
    /// δt (s).
    pub impact_duration: f64,
    /// m of the torque-jump bound m τ_max.
    pub torque_jump_scale: f64,
    /// Whether the velocity-jump rows are in the QP.
    pub velocity_jump_bound: bool,
    /// Called with each ante-impact step's record (tests and measurements).
    pub probe: Option<fn(&JumpStep)>,
    /// The ante-impact QP with the bound rows (built at the first step).
    qp: Option<Qp>,
}

impl JumpAware {
    /// The design's parameters (δt = 5 ms, m = 1, the velocity bound on), no probe.
    pub const fn new() -> JumpAware {
        JumpAware {
            impact_duration: IMPACT_DURATION,
            torque_jump_scale: TORQUE_JUMP_SCALE,
            velocity_jump_bound: true,
            probe: None,
            qp: None,
        }
    }
}

impl Default for JumpAware {
    fn default() -> Self {
        JumpAware::new()
    }
}

/// The registry row's constructor.
pub fn build() -> Box<dyn ControllerStrategy> {
    Box::new(JumpAware::new())
}

impl ControllerStrategy for JumpAware {
    fn ante_step(
        &mut self,
        ctl: &mut Controller,
        s: &SensorReading,
        timing: &mut StepTiming,
    ) -> (TorqueCommand, QpReport) {
        let contact = &ctl.settings.contact;
        if s.pads.iter().any(|p| contact.in_contact(p)) {
            // a pad in contact: the source removes the bounds (`DynamicContact::teardown`);
            // met only when the ante-impact mode outlasts the first impact (the calibration's
            // ante-only run), the shell switches to the post-impact QP there otherwise
            return ctl.ante_on_measured(s, Feedback::Pd, timing);
        }
        ctl.update_measured(s, timing);
        let start = std::time::Instant::now();
        let sys = ImpactSystem::from_data(&ctl.model, &ctl.data, &s.box_pose, &s.box_angvel);
        let nu = generalized_velocity(&s.dq, &s.box_linvel, &s.box_angvel);
        let dt = ctl.settings.timing.control_period;
        let pred = JumpPrediction::new(
            &sys,
            nu,
            &ctl.model,
            dt,
            self.impact_duration,
            self.torque_jump_scale,
        );
        timing.model_us += start.elapsed().as_secs_f64() * 1e6;
        let Some(pred) = pred else {
            // a singular map (not met on the bench): the thesis's step, counted as relaxed
            let out = ctl.ante_step([s.t, s.t], Feedback::Pd, timing);
            self.record(s.t, None, true, QpStatus::SetupFailed, &ctl.ante.ddq);
            return out;
        };
        ctl.ante.set_references(&ctl.refs, s.t, Feedback::Pd);
        let vel = JumpBound {
            rows: &pred.velocity,
        };
        let tau = JumpBound { rows: &pred.torque };
        let both: [&dyn Constraint; 2] = [&vel, &tau];
        let extra: &[&dyn Constraint] = if self.velocity_jump_bound {
            &both
        } else {
            &both[1..]
        };
        let qp = self
            .qp
            .get_or_insert_with(|| ctl.ante.qp_with(extra, &ctl.settings.qp));
        let use_dir = ctl.settings.use_direction_task;
        let (cmd, report) =
            ctl.ante
                .solve_with(Some(qp), &ctl.model, &ctl.data, use_dir, extra, timing);
        if report.status.is_ok() {
            ctl.ante_feedback_telemetry();
            self.record(s.t, Some(&pred), false, report.status, &ctl.ante.ddq);
            return (cmd, report);
        }
        // infeasible with the bounds: the thesis's ante-impact QP, counted (no silent slack)
        let (cmd, mut relaxed) = ctl.ante_step([s.t, s.t], Feedback::Pd, timing);
        relaxed.solve_us += report.solve_us;
        relaxed.iterations += report.iterations;
        self.record(s.t, Some(&pred), true, report.status, &ctl.ante.ddq);
        (cmd, relaxed)
    }
}

impl JumpAware {
    /// Calls the probe with the step's record (the prediction's values at the applied `ddq`).
    fn record(
        &self,
        t: f64,
        pred: Option<&JumpPrediction>,
        relaxed: bool,
        status: QpStatus,
        ddq: &[VecJ; 2],
    ) {
        let Some(probe) = self.probe else {
            return;
        };
        let mut rec = JumpStep {
            t,
            relaxed,
            bounded_status: status,
            active: false,
            tau_ratio: f64::NAN,
            velocity_ratio: f64::NAN,
            violation: f64::NAN,
            tau_jump: [f64::NAN; 14],
        };
        if let Some(p) = pred {
            let (tr, vr) = p.ratios(ddq);
            rec.tau_ratio = tr;
            rec.velocity_ratio = vr;
            rec.active = tr >= 1.0 - 1e-9 || (self.velocity_jump_bound && vr >= 1.0 - 1e-9);
            let mut v = row_violation(&p.torque, ddq);
            if self.velocity_jump_bound {
                v = v.max(row_violation(&p.velocity, ddq));
            }
            rec.violation = v;
            rec.tau_jump = p.predicted(ddq).1.into();
        }
        probe(&rec);
    }
}
