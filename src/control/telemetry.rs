//! What the controller saw and aimed at in its last step, for traces: per arm the measured task
//! quantities, their references and errors; the box quantities of the post-impact mode; the
//! errors its position tasks fed back.

use crate::control::tasks::TaskGains;
use crate::math::so3;
use crate::model::{ArmData, ArmModel, LINK4, PAD_LINK};
use crate::trajectory::{R3Sample, S2Sample, So3Sample};
use nalgebra::{Matrix3, Vector3};

/// Actual and reference task quantities of one arm at the last step (for traces).
#[derive(Clone, Copy, Debug)]
pub struct ArmTelemetry {
    /// Pad-centre position and velocity (world).
    pub pos: Vector3<f64>,
    pub vel: Vector3<f64>,
    /// world_from_pad and the pad's angular velocity.
    pub rot: Matrix3<f64>,
    pub angvel: Vector3<f64>,
    /// Link-4 direction vector and its velocity.
    pub dir: Vector3<f64>,
    pub dirvel: Vector3<f64>,
    pub ref_pos: R3Sample,
    pub ref_ori: So3Sample,
    pub ref_dir: S2Sample,
    /// ‖p − p_ref‖, ‖log(Rᵀ R_ref)‖, ‖u − u_ref‖.
    pub pos_err: f64,
    pub ori_err: f64,
    pub dir_err: f64,
}

impl Default for ArmTelemetry {
    fn default() -> Self {
        let z = Vector3::zeros();
        Self {
            pos: z,
            vel: z,
            rot: Matrix3::identity(),
            angvel: z,
            dir: z,
            dirvel: z,
            ref_pos: R3Sample {
                pos: z,
                vel: z,
                acc: z,
            },
            ref_ori: So3Sample {
                rot: Matrix3::identity(),
                angvel: z,
                angacc: z,
            },
            ref_dir: S2Sample {
                dir: z,
                dirvel: z,
                diracc: z,
            },
            pos_err: 0.0,
            ori_err: 0.0,
            dir_err: 0.0,
        }
    }
}

impl ArmTelemetry {
    /// The measured pad pose and twist and link-4 direction of `arm` (workspace `d` at the
    /// sensed state; `u_body` the link-4 body vector).
    pub(super) fn measure(&mut self, arm: &ArmModel, d: &ArmData, u_body: &Vector3<f64>) {
        let pad = arm.pad_pose(d);
        let v = arm.point_velocity(d, PAD_LINK, &pad.p);
        let u = d.o_m[LINK4].r * u_body;
        self.pos = pad.p;
        self.vel = Vector3::new(v[0], v[1], v[2]);
        self.rot = pad.r;
        self.angvel = Vector3::new(v[3], v[4], v[5]);
        self.dir = u;
        self.dirvel = d.omega[LINK4].cross(&u);
    }

    /// The references of the current mode and the errors of the measured quantities to them.
    pub(super) fn set_reference(&mut self, pos: R3Sample, ori: So3Sample, dir: S2Sample) {
        self.ref_pos = pos;
        self.ref_ori = ori;
        self.ref_dir = dir;
        self.pos_err = (self.pos - pos.pos).norm();
        self.ori_err = so3::log(&(self.rot.transpose() * ori.rot)).norm();
        self.dir_err = (self.dir - dir.dir).norm();
    }
}

/// Box quantities of the last post-impact step (for traces).
#[derive(Clone, Copy, Debug, Default)]
pub struct BoxTelemetry {
    pub active: bool,
    pub ref_pos: Option<R3Sample>,
    pub ref_ori: Option<So3Sample>,
    /// ‖p − p_ref‖ and ‖log(Rᵀ R_ref)‖ of the box.
    pub pos_err: f64,
    pub ori_err: f64,
    /// Normal force per pad commanded by the QP (N).
    pub qp_normal_force: [f64; 2],
    /// Box acceleration [a_c; ω̇] the QP planned (world).
    pub qp_box_acc: [f64; 6],
}

/// The error one position task's PD law received in a step (thesis eq 2.24 with the PD target
/// of [`crate::control::tasks`]): e_pose = p_ref − p and e_vel = v_ref − v on the state the QP
/// ran on, and the feedback part K_p e_pose + K_d e_vel of the task acceleration it commanded.
/// A term whose gain is zero feeds nothing back: its error counts as zero.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TaskFeedback {
    pub pos_err: Vector3<f64>,
    pub vel_err: Vector3<f64>,
    pub accel: Vector3<f64>,
}

impl TaskFeedback {
    /// No error fed back (a task without feedback, or no task).
    pub const NONE: TaskFeedback = TaskFeedback {
        pos_err: Vector3::new(0.0, 0.0, 0.0),
        vel_err: Vector3::new(0.0, 0.0, 0.0),
        accel: Vector3::new(0.0, 0.0, 0.0),
    };

    /// The feedback of a PD law with `gains` tracking `r` from position `p` and velocity `v`.
    pub fn pd(r: &R3Sample, p: &Vector3<f64>, v: &Vector3<f64>, gains: &TaskGains) -> Self {
        let z = Vector3::zeros();
        let pos_err = if gains.kp != 0.0 { r.pos - p } else { z };
        let vel_err = if gains.kd != 0.0 { r.vel - v } else { z };
        TaskFeedback {
            pos_err,
            vel_err,
            accel: pos_err * gains.kp + vel_err * gains.kd,
        }
    }
}

/// What the controller's position tasks fed back in its last step (the errors of eq 2.19 /
/// 2.22 as its QP received them), and its measured state against both extended references.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FeedbackTelemetry {
    /// Per pad, its position task: ante-impact mode, the intermediate mode's QP (zero for
    /// `open-loop`, whose QP runs on its own joint state, and for `feedforward`, eq 3.80), and
    /// in the post-impact mode a pad outside the contact set I_C (zero for a pad in I_C, held by
    /// the contact constraints, not by a task).
    pub pads: [TaskFeedback; 2],
    /// The box position task (post-impact mode; zero before).
    pub box_task: TaskFeedback,
    /// max over both pads of ‖ᵃv̄_ref(t) − v_pad‖: the measured pad velocities against the
    /// extended ante-impact reference (m/s).
    pub vel_err_vs_ante_ref: f64,
    /// ‖ᵖv̄_ref(t) − v_box‖: the measured box velocity against the extended post-impact
    /// reference (m/s).
    pub vel_err_vs_post_ref: f64,
}

impl FeedbackTelemetry {
    fn tasks(&self) -> [&TaskFeedback; 3] {
        [&self.pads[0], &self.pads[1], &self.box_task]
    }

    /// The largest fed-back position error over the tasks, ‖e_pose‖ (m).
    pub fn pos_err(&self) -> f64 {
        self.tasks()
            .iter()
            .map(|f| f.pos_err.norm())
            .fold(0.0, f64::max)
    }

    /// The largest fed-back velocity error over the tasks, ‖e_vel‖ (m/s).
    pub fn vel_err(&self) -> f64 {
        self.tasks()
            .iter()
            .map(|f| f.vel_err.norm())
            .fold(0.0, f64::max)
    }

    /// The largest feedback acceleration over the tasks, ‖K_p e_pose + K_d e_vel‖ (m/s²).
    pub fn accel(&self) -> f64 {
        self.tasks()
            .iter()
            .map(|f| f.accel.norm())
            .fold(0.0, f64::max)
    }
}
