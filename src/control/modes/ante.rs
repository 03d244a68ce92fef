//! The ante-impact mode (sec 3.4.2, eq 3.79): position, orientation and direction tasks of both
//! arms on the extended ante-impact references, joint torque limits. The intermediate mode runs
//! the same QP on its own joint state, with or without the feedback terms (eq 3.80).

use super::StepTiming;
use crate::control::qp::{Qp, QpConfig, QpDims, QpReport};
use crate::control::settings::Gains;
use crate::control::tasks::TaskGains;
use crate::control::tasks::{
    Constraint, DirectionTask, OrientationTask, PositionTask, Task, TaskContext, TorqueLimits,
    VarLayout,
};
use crate::interface::TorqueCommand;
use crate::model::{Data, Model, VecJ, NJ};
use crate::trajectory::reference::References;

/// Constraint blocks a strategy may add to the ante-impact QP ([`AnteMode::solve_with`]).
pub const MAX_EXTRA: usize = 4;

/// Whether the tasks keep their PD feedback terms.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Feedback {
    /// The tasks' PD laws (eq 3.79).
    Pd,
    /// The reference accelerations only, kp = kd = 0 (eq 3.80).
    FeedforwardOnly,
    /// Position feedback without velocity feedback, kd = 0 (the interim mode of van Steen et
    /// al., ACC 2022: "velocity feedback is disabled").
    PositionOnly,
}

/// The ante-impact QP: its tasks, constraints and solver, and the q̈ of its last solve.
pub struct AnteMode {
    gains: Gains,
    pos: [PositionTask; 2],
    ori: [OrientationTask; 2],
    dir: [DirectionTask; 2],
    torque: [TorqueLimits; 2],
    qp: Qp,
    /// Joint accelerations of the last solve (zero after a failure).
    pub ddq: [VecJ; 2],
}

/// The pads' position and orientation tasks of both arms on the extended ante-impact
/// references at t = 0 (table 4.3 gains): the ante-impact mode's, and the post-impact mode's
/// for pads outside the contact set.
pub fn pad_tasks(refs: &References, gains: &Gains) -> ([PositionTask; 2], [OrientationTask; 2]) {
    let r0 = [refs.ante_at(0, 0.0), refs.ante_at(1, 0.0)];
    let pos = [0, 1].map(|a| PositionTask {
        arm: a,
        gains: gains.position,
        reference: r0[a].pos,
    });
    let ori = [0, 1].map(|a| OrientationTask {
        arm: a,
        gains: gains.orientation,
        reference: r0[a].ori,
    });
    (pos, ori)
}

impl AnteMode {
    pub fn new(refs: &References, gains: &Gains, torque_scale: f64, qp: &QpConfig) -> AnteMode {
        let r0 = [refs.ante_at(0, 0.0), refs.ante_at(1, 0.0)];
        let (pos, ori) = pad_tasks(refs, gains);
        let dir = [0, 1].map(|a| DirectionTask {
            arm: a,
            gains: gains.direction,
            u_body: refs.u_body[a],
            reference: r0[a].dir,
        });
        let torque = [0, 1].map(|a| TorqueLimits {
            arm: a,
            scale: torque_scale,
        });
        let mut mode = AnteMode {
            gains: gains.clone(),
            pos,
            ori,
            dir,
            torque,
            qp: Qp::new(VarLayout::joints_only(), QpDims::default(), qp.clone()),
            ddq: [VecJ::zeros(); 2],
        };
        mode.qp = mode.qp_with(&[], qp);
        mode
    }

    /// A QP of this mode's tasks and torque limits plus the constraint rows `extra` (their
    /// columns may couple the arms), for [`AnteMode::solve_with`].
    pub fn qp_with(&self, extra: &[&dyn Constraint], config: &QpConfig) -> Qp {
        let ([p0, p1], [o0, o1], [d0, d1], [t0, t1]) =
            (&self.pos, &self.ori, &self.dir, &self.torque);
        let cons = Self::constraints(t0, t1, extra);
        let dims = QpDims::of(&[p0, o0, d0, p1, o1, d1], &cons[..2 + extra.len()]);
        Qp::new(VarLayout::joints_only(), dims, config.clone())
    }

    /// The torque limits of both arms followed by `extra` (at most [`MAX_EXTRA`]).
    fn constraints<'a>(
        t0: &'a TorqueLimits,
        t1: &'a TorqueLimits,
        extra: &[&'a dyn Constraint],
    ) -> [&'a dyn Constraint; 2 + MAX_EXTRA] {
        assert!(
            extra.len() <= MAX_EXTRA,
            "at most {MAX_EXTRA} extra constraints"
        );
        let mut cons: [&dyn Constraint; 2 + MAX_EXTRA] = [t0; 2 + MAX_EXTRA];
        cons[1] = t1;
        cons[2..2 + extra.len()].copy_from_slice(extra);
        cons
    }

    /// An exact copy, if its QP can be copied ([`Qp::try_clone`]).
    pub fn try_clone(&self) -> Option<AnteMode> {
        Some(AnteMode {
            gains: self.gains.clone(),
            pos: self.pos.clone(),
            ori: self.ori.clone(),
            dir: self.dir.clone(),
            torque: self.torque.clone(),
            qp: self.qp.try_clone()?,
            ddq: self.ddq,
        })
    }

    /// The tasks' references at t and their gains.
    pub fn set_references(&mut self, refs: &References, t: f64, feedback: Feedback) {
        self.set_references_at(refs, [t, t], feedback);
    }

    /// The tasks' references of arm a at its own time `t[a]` (a phase, for a time-invariant
    /// reference) and their gains.
    pub fn set_references_at(&mut self, refs: &References, t: [f64; 2], feedback: Feedback) {
        let g = &self.gains;
        let strip = |x: TaskGains| match feedback {
            Feedback::Pd => x,
            Feedback::FeedforwardOnly => TaskGains {
                kp: 0.0,
                kd: 0.0,
                weight: x.weight,
            },
            Feedback::PositionOnly => TaskGains { kd: 0.0, ..x },
        };
        for (a, &ta) in t.iter().enumerate() {
            let r = refs.ante_at(a, ta);
            self.pos[a].reference = r.pos;
            self.ori[a].reference = r.ori;
            self.dir[a].reference = r.dir;
            self.pos[a].gains = strip(g.position);
            self.ori[a].gains = strip(g.orientation);
            self.dir[a].gains = strip(g.direction);
        }
    }

    /// Assembles and solves the QP on the workspace `data` (the measured state or the
    /// intermediate mode's reference state): τ = M q̈ + h (eq 2.29b), or gravity compensation
    /// when the QP failed.
    pub fn solve(
        &mut self,
        model: &Model,
        data: &Data,
        use_direction_task: bool,
        timing: &mut StepTiming,
    ) -> (TorqueCommand, QpReport) {
        self.solve_with(None, model, data, use_direction_task, &[], timing)
    }

    /// [`AnteMode::solve`] with the constraint rows `extra` after the torque limits, on `qp`
    /// (built by [`AnteMode::qp_with`] the same `extra`; `None`: the mode's own QP, for no
    /// extra rows).
    pub fn solve_with(
        &mut self,
        qp: Option<&mut Qp>,
        model: &Model,
        data: &Data,
        use_direction_task: bool,
        extra: &[&dyn Constraint],
        timing: &mut StepTiming,
    ) -> (TorqueCommand, QpReport) {
        let qp = match qp {
            Some(q) => q,
            None => &mut self.qp,
        };
        let layout = *qp.layout();
        let ctx = TaskContext {
            model,
            data,
            layout: &layout,
        };
        let [p0, p1] = &self.pos;
        let [o0, o1] = &self.ori;
        let [d0, d1] = &self.dir;
        let all: [&dyn Task; 6] = [p0, o0, d0, p1, o1, d1];
        let tasks: &[&dyn Task] = if use_direction_task {
            &all
        } else {
            &[p0, o0, p1, o1]
        };
        let [t0, t1] = &self.torque;
        let cons = Self::constraints(t0, t1, extra);
        qp.assemble(&ctx, tasks, &cons[..2 + extra.len()]);
        timing.assemble_us += qp.last_assemble_us();
        let report = qp.solve();
        let mut cmd = TorqueCommand::default();
        for a in 0..2 {
            let d = &data.arms[a];
            if report.status.is_ok() {
                let x = qp.solution();
                let c0 = layout.arm_ddq[a];
                for j in 0..NJ {
                    self.ddq[a][j] = x[c0 + j];
                }
                cmd.tau[a] = d.mass_matrix * self.ddq[a] + d.nle;
            } else {
                self.ddq[a].fill(0.0);
                cmd.tau[a] = d.gravity;
            }
        }
        (cmd, report)
    }

    /// The pad position task's gains of arm `a` as last set (zero without feedback, eq 3.80).
    pub fn position_gains(&self, a: usize) -> TaskGains {
        self.pos[a].gains
    }

    /// The references set by the last [`AnteMode::set_references`] (for telemetry).
    pub fn references(&self, a: usize) -> crate::trajectory::reference::AnteSample {
        crate::trajectory::reference::AnteSample {
            pos: self.pos[a].reference,
            ori: self.ori[a].reference,
            dir: self.dir[a].reference,
        }
    }
}
