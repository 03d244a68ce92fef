//! The controller's own model of the robot scene: kinematics and dynamics of both arms
//! (from the same URDF as the plant) and of the box. It never reads the simulator.
//!
//! [`Model`] is read-only; [`Data`] is the reusable workspace, filled by [`Model::update`].

pub mod arm;
pub mod box_body;
pub mod description;
pub mod ik;
pub mod impact;
pub mod mounting;
pub mod pose_error;
pub mod spatial;

pub use arm::{ArmData, ArmModel, Jac, MatJ, VecJ, LINK4, PAD_LINK};
pub use box_body::BoxModel;
pub use description::{ArmDescription, Inertia, PadDesc, NJ};
pub use pose_error::pose_error;
pub use spatial::Pose;

use nalgebra::Vector3;

/// Arm index: `KUKA1` is the left arm (at +y), `KUKA2` the right arm (at −y).
pub const KUKA1: usize = 0;
pub const KUKA2: usize = 1;
pub const ARM_NAMES: [&str; 2] = ["kuka1", "kuka2"];

/// Both arms and the box.
#[derive(Clone, Debug)]
pub struct Model {
    pub arms: [ArmModel; 2],
    pub box_body: BoxModel,
}

/// Workspace for [`Model`].
#[derive(Clone, Debug, Default)]
pub struct Data {
    pub arms: [ArmData; 2],
}

impl Model {
    pub fn new(
        desc: &ArmDescription,
        bases: [Pose; 2],
        box_body: BoxModel,
        gravity: Vector3<f64>,
    ) -> Model {
        Model {
            arms: [
                ArmModel::new(desc, bases[0], gravity),
                ArmModel::new(desc, bases[1], gravity),
            ],
            box_body,
        }
    }

    pub fn data(&self) -> Data {
        Data::default()
    }

    /// FK, velocities, M, h and G of both arms.
    pub fn update(&self, d: &mut Data, q: &[VecJ; 2], dq: &[VecJ; 2]) {
        for a in 0..2 {
            self.arms[a].update(&mut d.arms[a], &q[a], &dq[a]);
        }
    }

    /// FK and velocities of both arms only (the first part of [`Model::update`], to the same
    /// bits): enough for poses, velocities and J̇q̇; M, h and G are left as they were.
    pub fn update_kinematics(&self, d: &mut Data, q: &[VecJ; 2], dq: &[VecJ; 2]) {
        for a in 0..2 {
            self.arms[a].forward_kinematics(&mut d.arms[a], &q[a]);
            self.arms[a].forward_velocity(&mut d.arms[a], &dq[a]);
        }
    }
}
