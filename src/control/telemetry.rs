//! What the controller saw and aimed at in its last step, for traces: per arm the measured task
//! quantities, their references and errors; the box quantities of the post-impact mode.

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
