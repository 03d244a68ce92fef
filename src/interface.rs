//! The plant/controller boundary: the only types both sides share.
//!
//! A [`SensorReading`] is what a real robot's sensors give (joint encoders, a motion-capture
//! estimate of the box, and — in simulation — the pad contact forces from the engine's
//! contact reports). A [`TorqueCommand`] is all the controller sends back.

use crate::model::{Pose, VecJ};
use nalgebra::Vector3;

/// Capacity of the per-pad contact point list.
pub const MAX_CONTACT_POINTS: usize = 16;

/// Contact report of one pad against the box, over the last control period.
#[derive(Clone, Copy, Debug)]
pub struct PadContact {
    /// Sum of the normal force magnitudes over all contact points (N).
    pub normal_force: f64,
    /// Magnitude of the summed tangential (friction) force (N).
    pub tangential_force: f64,
    /// Total contact force exerted by the box on the pad, world coordinates (N).
    pub force_world: Vector3<f64>,
    /// Number of contact points carrying a non-zero normal force (at most
    /// [`MAX_CONTACT_POINTS`] are listed below).
    pub n_points: usize,
    /// Positions of those points in the pad frame (m).
    pub points: [Vector3<f64>; MAX_CONTACT_POINTS],
    /// Normal force of each listed point (N).
    pub point_normal_forces: [f64; MAX_CONTACT_POINTS],
}

impl Default for PadContact {
    fn default() -> Self {
        Self {
            normal_force: 0.0,
            tangential_force: 0.0,
            force_world: Vector3::zeros(),
            n_points: 0,
            points: [Vector3::zeros(); MAX_CONTACT_POINTS],
            point_normal_forces: [0.0; MAX_CONTACT_POINTS],
        }
    }
}

impl PadContact {
    /// The listed contact points.
    pub fn listed_points(&self) -> &[Vector3<f64>] {
        &self.points[..self.n_points.min(MAX_CONTACT_POINTS)]
    }
}

/// Everything the controller may read at one control step.
#[derive(Clone, Copy, Debug)]
pub struct SensorReading {
    /// Simulated time (s).
    pub t: f64,
    /// Joint positions (rad), per arm (kuka1, kuka2).
    pub q: [VecJ; 2],
    /// Joint velocities (rad/s), per arm.
    pub dq: [VecJ; 2],
    /// Box pose (world_from_box), as a motion-capture system would give it.
    pub box_pose: Pose,
    /// Box centre linear velocity and angular velocity, world coordinates.
    pub box_linvel: Vector3<f64>,
    pub box_angvel: Vector3<f64>,
    /// Pad contact reports (kuka1, kuka2).
    pub pads: [PadContact; 2],
}

impl Default for SensorReading {
    fn default() -> Self {
        Self {
            t: 0.0,
            q: [VecJ::zeros(); 2],
            dq: [VecJ::zeros(); 2],
            box_pose: Pose::IDENTITY,
            box_linvel: Vector3::zeros(),
            box_angvel: Vector3::zeros(),
            pads: [PadContact::default(); 2],
        }
    }
}

/// Joint torques for both arms (N m).
#[derive(Clone, Copy, Debug, Default)]
pub struct TorqueCommand {
    pub tau: [VecJ; 2],
}
