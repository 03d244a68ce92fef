//! Mounting of the two arms on the torso, derived from the thesis's initial state:
//! at the nominal q0 the pad frames must sit at the thesis's initial pad poses
//! (positions (0, ±0.37, 0.63), orientations of eqs 4.1/4.2). With the arm's forward
//! kinematics T_base_pad(q0): world_from_base = T_world_pad · T_base_pad(q0)⁻¹.

use super::arm::{ArmData, ArmModel, VecJ};
use super::description::{ArmDescription, NJ};
use super::spatial::Pose;
use nalgebra::{Matrix3, Vector3};

/// The data the mounting is derived from (thesis-data.toml: initial configurations,
/// table 4.1 at t = 0, eqs 4.1/4.2).
#[derive(Clone, Debug, PartialEq)]
pub struct MountingSpec {
    /// Nominal initial joint angles per arm (rad).
    pub q0: [[f64; NJ]; 2],
    /// World pad-frame pose at q0, per arm.
    pub pad_pose: [Pose; 2],
}

/// kuka1's nominal q0 of Appendix C (degrees); kuka2's is its negation.
pub const THESIS_Q0_KUKA1_DEG: [f64; NJ] = [6.68, -52.11, 0.12, -74.56, -0.11, -53.36, 36.57];

impl MountingSpec {
    /// The thesis's values.
    pub fn thesis() -> MountingSpec {
        let q1 = THESIS_Q0_KUKA1_DEG.map(f64::to_radians);
        let q2 = q1.map(|x| -x);
        MountingSpec {
            q0: [q1, q2],
            pad_pose: [
                Pose::new(
                    Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0),
                    Vector3::new(0.0, 0.37, 0.63),
                ),
                Pose::new(
                    Matrix3::new(-1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0),
                    Vector3::new(0.0, -0.37, 0.63),
                ),
            ],
        }
    }

    /// world_from_base of both arms.
    pub fn bases(&self, desc: &ArmDescription) -> [Pose; 2] {
        let mut out = [Pose::IDENTITY; 2];
        for (a, o) in out.iter_mut().enumerate() {
            let arm = ArmModel::new(desc, Pose::IDENTITY, Vector3::zeros());
            let mut d = ArmData::default();
            arm.forward_kinematics(&mut d, &VecJ::from(self.q0[a]));
            let base_pad = arm.pad_pose(&d);
            *o = self.pad_pose[a].compose(&base_pad.inverse());
        }
        out
    }
}
