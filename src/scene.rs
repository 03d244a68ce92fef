//! The physical scene both the plant and the controller's model are built from:
//! two arms on a fixed torso, a box on a fixed platform, contact and integration settings.

use crate::model::description::{ArmDescription, DescriptionError};
use crate::model::mounting::MountingSpec;
use crate::model::{BoxModel, Model, Pose};
use nalgebra::{Matrix3, Vector3};

/// Scene settings. Defaults reproduce the thesis setup (sec 4.1–4.2).
#[derive(Clone, Debug, PartialEq)]
pub struct SceneConfig {
    /// Side of the square pads (m). The URDF pad is 0.20 m; other sides rescale mass/inertia.
    pub pad_side: f64,
    /// Box mass (kg), uniform density.
    pub box_mass: f64,
    /// Box edge lengths (m): x (depth, away from the torso), y (between the contact faces), z.
    pub box_size: Vector3<f64>,
    /// Nominal box centre (m); the platform top is at `box_center.z − box_size.z / 2`.
    pub box_center: Vector3<f64>,
    /// Perturbation of the box position (m), applied on top of `box_center`.
    pub box_offset: Vector3<f64>,
    /// Perturbation of the box yaw about world z (rad).
    pub box_yaw: f64,
    /// Platform (a fixed pillar from the ground to the box bottom) edge lengths in x and y (m).
    pub platform_size_xy: [f64; 2],
    /// Whether the box (and platform) exist (false: free-motion runs with no impact).
    pub box_present: bool,
    /// Coulomb friction coefficient pad–box and box–platform.
    pub friction: f64,
    /// Restitution coefficient (0: inelastic impacts).
    pub restitution: f64,
    /// rapier `contact_skin` of the pad and box colliders (m): the "skin-thickness
    /// equivalent" of the thesis's Vortex setting.
    pub contact_skin: f64,
    /// Contact softness: natural frequency (Hz) and damping ratio of rapier's contact constraints.
    pub contact_natural_frequency: f64,
    pub contact_damping_ratio: f64,
    /// Control period (s); one plant step per control step.
    pub dt: f64,
    /// rapier solver iterations (= substeps) per control step while a pad is near the box
    /// (within [`crate::plant::CONTACT_MARGIN`] of it, AABB test) — the contact phase.
    pub solver_iterations: usize,
    /// Substeps per control step while neither pad is near the box (free flight of the
    /// arms; the box rests on its platform). Default 1, fewer than `solver_iterations` (the
    /// convergence study in bench/README.md: no outcome rate or metric distribution changes);
    /// set all three counts equal for uniform substeps.
    pub free_solver_iterations: usize,
    /// Substeps once both pads have been in contact with the box without a break for
    /// `hold_after` seconds (the held grasp, after the impact transients). Default 2, between
    /// the free-flight and the contact-phase counts (same study).
    pub hold_solver_iterations: usize,
    /// Uninterrupted two-pad contact (s) after which `hold_solver_iterations` apply.
    pub hold_after: f64,
    /// rapier's internal PGS iterations per substep (`num_internal_pgs_iterations`).
    pub pgs_iterations: usize,
    /// Gravity along world z (m/s²).
    pub gravity_z: f64,
    /// Where the arms are mounted: derived from these thesis values.
    pub mounting: MountingSpec,
}

impl Default for SceneConfig {
    fn default() -> Self {
        Self {
            pad_side: 0.20,
            box_mass: 1.5,
            box_size: Vector3::new(0.25, 0.30, 0.25),
            box_center: Vector3::new(0.0, 0.0, 0.80),
            box_offset: Vector3::zeros(),
            box_yaw: 0.0,
            platform_size_xy: [0.20, 0.20],
            box_present: true,
            friction: 0.8,
            restitution: 0.0,
            contact_skin: 0.0,
            contact_natural_frequency: 60.0,
            contact_damping_ratio: 10.0,
            dt: 1e-3,
            solver_iterations: 4,
            free_solver_iterations: 1,
            hold_solver_iterations: 2,
            hold_after: 0.1,
            pgs_iterations: 1,
            gravity_z: -9.81,
            mounting: MountingSpec::thesis(),
        }
    }
}

impl SceneConfig {
    pub fn gravity(&self) -> Vector3<f64> {
        Vector3::new(0.0, 0.0, self.gravity_z)
    }

    /// The arm description with this scene's pad.
    pub fn arm_description(&self) -> Result<ArmDescription, DescriptionError> {
        let d = ArmDescription::default_arm();
        if (self.pad_side - d.pad.side).abs() < 1e-15 {
            Ok(d)
        } else {
            d.with_pad_side(self.pad_side)
        }
    }

    /// Initial (perturbed) box pose.
    pub fn box_pose(&self) -> Pose {
        let (s, c) = self.box_yaw.sin_cos();
        Pose::new(
            Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0),
            self.box_center + self.box_offset,
        )
    }

    /// Height of the platform top (m).
    pub fn platform_top(&self) -> f64 {
        self.box_center.z - 0.5 * self.box_size.z
    }

    /// The controller's model of this scene.
    pub fn model(&self) -> Result<Model, DescriptionError> {
        let desc = self.arm_description()?;
        let bases = self.mounting.bases(&desc);
        let b = BoxModel::new(self.box_mass, self.box_size, self.gravity());
        Ok(Model::new(&desc, bases, b, self.gravity()))
    }
}
