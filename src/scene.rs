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
    /// Perturbation of the box width (m): the plant's box is `box_size.y + box_width_error`
    /// between the contact faces (both faces move by half of it, so both pads arrive late for
    /// a narrower box, early for a wider one); the controller's model and the references keep
    /// `box_size` (the planner does not know the error).
    pub box_width_error: f64,
    /// Platform (a fixed pillar from the ground to the box bottom) edge lengths in x and y (m).
    pub platform_size_xy: [f64; 2],
    /// Whether the box (and platform) exist (false: free-motion runs with no impact).
    pub box_present: bool,
    /// Coulomb friction coefficient pad–box and box–platform.
    pub friction: f64,
    /// Restitution coefficient (0: inelastic impacts).
    pub restitution: f64,
    /// rapier's `contact_skin` of the pad and box colliders (m): a contact **margin** (contacts
    /// start this far before the surfaces touch). Not the thesis's skin: see `skin_thickness`.
    pub contact_margin: f64,
    /// Thickness (m) of a compliant skin layer between each pad's plate and its flange (0: rigid
    /// pads, the thesis's final setting). The thesis's Vortex "skin thickness" (sec 4.2, Figs
    /// 4.9/4.10) is a soft layer under the box surface in which pad and box can rotate relative
    /// to each other; in series with a rigid contact that is the same as a soft layer under the
    /// pad. Mapped to a 6-DOF spring-damper by [`crate::scene::SkinLayer`].
    pub skin_thickness: f64,
    /// Young's modulus (Pa) of the skin layer's material.
    pub skin_modulus: f64,
    /// Kelvin–Voigt retardation time (s) of the skin material: damping = time × stiffness.
    pub skin_retardation: f64,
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
    /// The LWR's joint torque limits (176, 176, 100, 100, 100, 38, 38 N m) times this factor,
    /// for the plant's motor saturation and the controller's QP alike: a weaker arm.
    pub torque_limit_scale: f64,
    /// Calibrate the post-impact reference on rigid pads: the calibration's nominal impact is
    /// simulated with `skin_thickness = 0` while the runs' plant keeps the skin (a compliant
    /// gripper whose reference was planned for rigid pads). Not physics: only the calibration
    /// reads it. False: the calibration runs the plant's own pads.
    pub rigid_pad_reference: bool,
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
            box_width_error: 0.0,
            platform_size_xy: [0.20, 0.20],
            box_present: true,
            friction: 0.8,
            restitution: 0.0,
            contact_margin: 0.0,
            skin_thickness: 0.0,
            skin_modulus: SKIN_MODULUS,
            skin_retardation: SKIN_RETARDATION,
            contact_natural_frequency: 60.0,
            contact_damping_ratio: 10.0,
            dt: 1e-3,
            solver_iterations: 4,
            free_solver_iterations: 1,
            hold_solver_iterations: 2,
            hold_after: 0.1,
            pgs_iterations: 1,
            gravity_z: -9.81,
            torque_limit_scale: 1.0,
            rigid_pad_reference: false,
            mounting: MountingSpec::thesis(),
        }
    }
}

impl SceneConfig {
    pub fn gravity(&self) -> Vector3<f64> {
        Vector3::new(0.0, 0.0, self.gravity_z)
    }

    /// The arm description with this scene's pad and torque limits.
    pub fn arm_description(&self) -> Result<ArmDescription, DescriptionError> {
        let mut d = ArmDescription::default_arm();
        if (self.pad_side - d.pad.side).abs() >= 1e-15 {
            d = d.with_pad_side(self.pad_side)?;
        }
        for j in &mut d.joints {
            j.max_torque *= self.torque_limit_scale;
        }
        Ok(d)
    }

    /// Initial (perturbed) box pose.
    pub fn box_pose(&self) -> Pose {
        let (s, c) = self.box_yaw.sin_cos();
        Pose::new(
            Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0),
            self.box_center + self.box_offset,
        )
    }

    /// The box the plant simulates: `box_size` with the width error between the contact faces.
    pub fn plant_box_size(&self) -> Vector3<f64> {
        self.box_size + Vector3::new(0.0, self.box_width_error, 0.0)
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

/// Default Young's modulus of the skin layer (Pa): a soft elastomer (silicone/natural rubber
/// are 1–5 MPa; 1 MPa is the soft end).
pub const SKIN_MODULUS: f64 = 1.0e6;
/// Default retardation time of the skin material (s): damping = time × stiffness (a
/// Kelvin–Voigt solid; 2 ms damps the layer's modes within a few control steps).
pub const SKIN_RETARDATION: f64 = 2.0e-3;

/// The skin as a 6-DOF spring-damper between flange and pad plate, in the pad frame (z = the
/// contact normal): a bonded layer of thickness t, side a, Young's modulus E and shear
/// modulus G = E/3 (an incompressible elastomer) has the small-strain stiffnesses
/// - normal (z): k = E a²/t; shear (x, y): k = G a²/t;
/// - tilt (about x, y): k = E I/t with I = a⁴/12 (the layer's second moment of area);
/// - twist (about z): k = G J/t with J = a⁴/6 (the polar moment of the square);
///
/// and damping c = τ k per axis (τ: the retardation time). A 2 mm layer of 1 MPa under a 10 cm
/// pad tilts by 1 mrad under 4 N m: the pad's flange can turn against the box while the plate
/// stays flat on the face, which is the thesis's infeasible post-impact state (Fig 4.9).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SkinLayer {
    /// Stiffness along x, y, z (N/m) and about x, y, z (N m/rad), pad frame.
    pub stiffness: [f64; 6],
    /// Damping along x, y, z (N s/m) and about x, y, z (N m s/rad).
    pub damping: [f64; 6],
}

impl SkinLayer {
    /// The layer of a scene with pads of side `pad_side` (None: no skin).
    pub fn of(scene: &SceneConfig, pad_side: f64) -> Option<SkinLayer> {
        let t = scene.skin_thickness;
        if t <= 0.0 {
            return None;
        }
        let (e, a) = (scene.skin_modulus, pad_side);
        let g = e / 3.0;
        let area = a * a;
        let (tilt, twist) = (e * a.powi(4) / 12.0 / t, g * a.powi(4) / 6.0 / t);
        let stiffness = [g * area / t, g * area / t, e * area / t, tilt, tilt, twist];
        Some(SkinLayer {
            stiffness,
            damping: stiffness.map(|k| scene.skin_retardation * k),
        })
    }
}
