//! The plant: a rapier3d-f64 simulation of the scene (the only module of the crate that
//! imports rapier).
//!
//! # Scene
//! - Two arms (`kuka1` = index 0 at +y, `kuka2` = index 1 at −y), each a reduced-coordinate
//!   multibody of seven revolute joints rooted at a **fixed** base body at `world_from_base`.
//!   Every link body frame *is* the URDF link frame (the joint frames are built so that
//!   `link_i = link_{i−1} · origin_i · Rot(axis_i, q_i)`, exactly as the controller's model).
//!   Link inertias come from the URDF; link 7 carries the pad's mass merged in
//!   ([`ArmDescription::link7_with_pad`]), so the plant's mass data equal the model's.
//!   Joint damping is zeroed (rapier's default is 0.1 on angular DOFs), no motors, no limits.
//! - Colliders: only the pads (a `side × side × thickness` cuboid at the pad's plate centre,
//!   zero density since its mass is already in link 7), the box and the platform. **Arm links
//!   have no colliders**: the arms cannot touch each other, the box or the platform except
//!   through the pads (as in the thesis, only pad–box contact matters).
//! - The box: a dynamic uniform cuboid at [`SceneConfig::box_pose`], resting on a fixed pillar
//!   (`platform_size_xy`, from z = 0 to [`SceneConfig::platform_top`]) centred under the
//!   nominal box centre.
//! - Materials: friction `scene.friction` (same value everywhere, so the combine rule is moot),
//!   restitution `scene.restitution` with [`CoefficientCombineRule::Min`], `contact_margin` on the
//!   pad and box colliders.
//! - Integration: `dt = scene.dt`; rapier's substeps `num_solver_iterations` are
//!   `scene.solver_iterations` while a pad's AABB is within [`CONTACT_MARGIN`] of the box's
//!   (tested before every step), `scene.hold_solver_iterations` once both pads have touched the
//!   box without a break for `scene.hold_after`, and `scene.free_solver_iterations` otherwise
//!   (the convergence studies in bench/README.md: 1 substep in free flight and 2 in the held
//!   grasp change no outcome rate or metric distribution); `num_internal_pgs_iterations =
//!   scene.pgs_iterations`; the Coulomb friction model (per-point tangent impulses are then reported),
//!   contact softness `(contact_natural_frequency, contact_damping_ratio)` for both the
//!   dynamic–dynamic and the against-fixed contacts, contact recycling off (every step
//!   recomputes the contact geometry, so the reported points are current). No body sleeps.
//!
//! # Actuation
//! rapier has no generalized-force API. A joint torque τᵢ is applied as the body torque
//! `+τᵢ zᵢ` on link i and `−τᵢ zᵢ` on its parent (zᵢ: the joint's world axis at the start of
//! the step; the parent of link 1 is the fixed base, where the reaction goes nowhere).
//! rapier's multibody projects user torques through the links' body Jacobians; link i's
//! angular Jacobian is its parent's plus zᵢ in column i, so the pair yields exactly τᵢ on
//! joint i and nothing on the other joints (within a step the world torque is held while the
//! parent turns by ~ω·dt, a relative effect of ~(ω dt)²/2 on joint i only). With one
//! substep the realised q̈ equals M⁻¹(τ − G) of the controller's model to round-off (see
//! `tests/plant.rs`). User forces and torques persist in rapier: they are reset every step.
//!
//! # Sensing
//! Joint positions/velocities are read from the multibody's generalized coordinates (the
//! angular-x slot of each revolute joint; angles are not wrapped); the box pose and its
//! centre-of-mass linear and angular velocity (world) from its rigid body. Pad contact forces
//! come from the narrow phase's pad–box contact pair, through its *solver* manifolds (contact
//! clustering may replace the raw manifolds): for each solver contact, the manifold point's
//! normal impulse and 2-D tangent impulse (totals over the step's substeps) divided by `dt`.
//! The impulse on collider 1's body is `λₙ d + λ₁ t₁ + λ₂ t₂` with `d = −normal`,
//! `t₁ = d.orthonormal_vector()`, `t₂ = d × t₁` — the tangent basis rapier's contact
//! constraints build from the normal (`compute_tangent_contact_directions`); the sign is
//! flipped when the pad is collider 2. The listed points are the manifold points on the pad
//! (without the contact skin), in the pad frame.
//!
//! # Layout
//! `world.rs` builds the rapier world (and checks the physical preconditions of a scene),
//! `contact.rs` reads the contact forces of a pair (the pad reports and the platform support
//! force), `convert.rs` converts math types at the rapier boundary; this file steps and senses.

mod contact;
mod convert;
#[cfg(test)]
mod tests;
mod world;

use contact::for_each_contact_force;
use convert::{from_rpose, from_rvec, to_rvec};
use world::{build_world, check_physics, World};

use crate::interface::{PadContact, SensorReading, TorqueCommand, MAX_CONTACT_POINTS};
use crate::model::description::{ArmDescription, NJ};
use crate::model::{Pose, VecJ};
use crate::scene::SceneConfig;
use nalgebra::Vector3;
use rapier3d_f64::math::{Pose as RPose, Vector as RVec};
use rapier3d_f64::parry::bounding_volume::BoundingVolume;
use rapier3d_f64::prelude::{ColliderHandle, MultibodyJoint};
use thiserror::Error;

/// Distance (m) by which the pad and box AABBs are enlarged for the free-flight test of
/// [`SceneConfig::free_solver_iterations`]: 1 cm is ≥ 30 control steps ahead of a contact at
/// the ≤ 0.3 m/s approach speeds of the lift.
pub const CONTACT_MARGIN: f64 = 0.01;

/// Control steps per substep regime (see [`Plant::step_counts`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StepCounts {
    /// A pad within [`CONTACT_MARGIN`] of the box: `solver_iterations`.
    pub contact: u64,
    /// Both pads in contact for `hold_after`: `hold_solver_iterations`.
    pub hold: u64,
    /// Otherwise: `free_solver_iterations`.
    pub free: u64,
}

/// Index of a revolute joint's coordinate in rapier's 6-slot joint coordinates (angular x).
const REVOLUTE_COORD: usize = 3;

/// Why a [`Plant`] could not be built.
#[derive(Debug, Error)]
pub enum PlantError {
    /// A scene setting is out of range (non-positive dt, zero solver iterations, …).
    #[error("invalid scene: {0}")]
    Scene(String),
    /// The arm description does not have the expected structure.
    #[error("invalid arm description: {0}")]
    Description(String),
    /// rapier refused a multibody joint (should not happen for a serial chain).
    #[error("rapier refused the multibody joint {joint} of arm {arm}")]
    Joint { arm: usize, joint: usize },
}

/// The simulated scene (`Send`: plants can run on worker threads, one per run).
pub struct Plant {
    desc: ArmDescription,
    scene: SceneConfig,
    bases: [Pose; 2],
    world: World,
    /// Whether the world has been stepped since it was built.
    stepped: bool,
    time: f64,
    /// Joint axes in the child link frames.
    axes: [Vector3<f64>; NJ],
    /// pad_from_collider: the pad collider (plate centre) in the pad frame.
    pad_from_collider: Pose,
    /// Per-body torque workspace: index 0 = base, 1..=7 = links.
    torque_ws: [RVec; NJ + 1],
    /// Joint state after the last step or `set_state` (what `sense` reports).
    q_now: [VecJ; 2],
    dq_now: [VecJ; 2],
    last_acc: [VecJ; 2],
    /// Control steps run with the contact-phase and with the free-flight substep count.
    steps_contact: u64,
    steps_hold: u64,
    steps_free: u64,
    /// Consecutive steps with both pads in contact with the box.
    held_steps: u64,
}

impl std::fmt::Debug for Plant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Plant")
            .field("time", &self.time)
            .field("dt", &self.scene.dt)
            .field("solver_iterations", &self.scene.solver_iterations)
            .field("free_solver_iterations", &self.scene.free_solver_iterations)
            .field("box_present", &self.scene.box_present)
            .finish_non_exhaustive()
    }
}

impl Plant {
    /// A copy of the plant at this instant that steps on exactly as this one would
    /// ([`World::fork`]): for runs that share a prefix.
    pub fn fork(&self) -> Plant {
        Plant {
            desc: self.desc.clone(),
            scene: self.scene.clone(),
            bases: self.bases,
            world: self.world.fork(),
            stepped: self.stepped,
            time: self.time,
            axes: self.axes,
            pad_from_collider: self.pad_from_collider,
            torque_ws: self.torque_ws,
            q_now: self.q_now,
            dq_now: self.dq_now,
            last_acc: self.last_acc,
            steps_contact: self.steps_contact,
            steps_hold: self.steps_hold,
            steps_free: self.steps_free,
            held_steps: self.held_steps,
        }
    }

    /// Builds the scene (see the module documentation). The arms start at q = 0, at rest:
    /// call [`Plant::set_state`] to place them.
    pub fn new(
        desc: &ArmDescription,
        scene: &SceneConfig,
        bases: [Pose; 2],
    ) -> Result<Plant, PlantError> {
        check_physics(desc, scene)?;
        let world = build_world(desc, scene, &bases)?;
        let mut axes = [Vector3::zeros(); NJ];
        for (a, j) in axes.iter_mut().zip(desc.joints.iter()) {
            *a = j.axis;
        }
        let pad_from_collider = Pose::from_translation(desc.pad.plate_center);
        Ok(Plant {
            desc: desc.clone(),
            scene: scene.clone(),
            bases,
            world,
            stepped: false,
            time: 0.0,
            axes,
            pad_from_collider,
            torque_ws: [RVec::ZERO; NJ + 1],
            q_now: [VecJ::zeros(); 2],
            dq_now: [VecJ::zeros(); 2],
            last_acc: [VecJ::zeros(); 2],
            steps_contact: 0,
            steps_hold: 0,
            steps_free: 0,
            held_steps: 0,
        })
    }

    /// Resets the plant: both arms at joint state (q, q̇), the box back at its initial pose at
    /// rest, time 0, no contact history (the rapier world is rebuilt if it has been stepped, so
    /// the result does not depend on what happened before).
    pub fn set_state(&mut self, q: &[VecJ; 2], dq: &[VecJ; 2]) {
        if self.stepped {
            self.world = build_world(&self.desc, &self.scene, &self.bases)
                .expect("the scene was valid at construction");
            self.stepped = false;
        }
        self.time = 0.0;
        self.last_acc = [VecJ::zeros(); 2];
        self.steps_contact = 0;
        self.steps_hold = 0;
        self.steps_free = 0;
        self.held_steps = 0;
        let World { w, arms, .. } = &mut self.world;
        for (a, arm) in arms.iter().enumerate() {
            let (mb, _) = w
                .multibody_joints
                .get_mut(arm.joints[0])
                .expect("arm multibody exists");
            let mut disp = [0.0; NJ];
            for i in 0..NJ {
                // Fresh joint (zero coordinate), then a displacement of exactly q.
                let link = mb.link_mut(arm.link_id[i]).expect("arm link exists");
                link.joint = MultibodyJoint::new(arm.joint_data[i], false);
                disp[arm.dof[i]] = q[a][i];
            }
            mb.apply_displacements(&disp);
            {
                let mut v = mb.generalized_velocity_mut();
                for i in 0..NJ {
                    v[arm.dof[i]] = dq[a][i];
                }
            }
            mb.forward_kinematics(&w.bodies, false);
            mb.update_rigid_bodies(&mut w.bodies, true);
            // The world is fresh (never stepped): every body still carries rapier's
            // "all changed" flags, so the first step moves the pad colliders to these poses.
            if let Some(plate) = arm.plate {
                // The skin at rest: the plate where the rigid pad would be, moving with link 7.
                let l7 = &w.bodies[arm.links[NJ - 1]];
                let pose = *l7.position() * convert::to_rpose(&arm.link7_from_plate);
                let com = pose * w.bodies[plate].local_center_of_mass();
                let (lin, ang) = (l7.velocity_at_point(com), l7.angvel());
                let b = &mut w.bodies[plate];
                b.set_position(pose, true);
                b.set_linvel(lin, true);
                b.set_angvel(ang, true);
            }
        }
        (self.q_now, self.dq_now) = self.read_joint_state();
    }

    /// Applies the joint torques (as equal and opposite body torques on each joint's child
    /// and parent links about the joint's world axis) and advances one control period.
    pub fn step(&mut self, cmd: &TorqueCommand) {
        let World { w, arms, .. } = &mut self.world;
        for (a, arm) in arms.iter().enumerate() {
            self.torque_ws.fill(RVec::ZERO);
            for i in 0..NJ {
                let tau = cmd.tau[a][i];
                let rot = w.bodies[arm.links[i]].position().rotation;
                let t = rot * to_rvec(&self.axes[i]) * tau;
                self.torque_ws[i + 1] += t;
                self.torque_ws[i] -= t;
            }
            // The base is fixed: its torque (the reaction of joint 1) goes nowhere.
            w.bodies[arm.base].reset_torques(false);
            for i in 0..NJ {
                let body = &mut w.bodies[arm.links[i]];
                body.reset_forces(false);
                body.reset_torques(false);
                body.add_torque(self.torque_ws[i + 1], false);
            }
        }
        let near = self.pads_near_box();
        let both = self.world.box_body.is_some_and(|(_, bc)| {
            self.world.arms.iter().all(|arm| {
                self.world
                    .w
                    .narrow_phase
                    .contact_pair(arm.pad, bc)
                    .is_some_and(|p| p.has_any_active_contact())
            })
        });
        self.held_steps = if both { self.held_steps + 1 } else { 0 };
        let held = self.held_steps as f64 * self.scene.dt >= self.scene.hold_after;
        let World { w, .. } = &mut self.world;
        w.integration_parameters.num_solver_iterations = if near && held {
            self.steps_hold += 1;
            self.scene.hold_solver_iterations
        } else if near {
            self.steps_contact += 1;
            self.scene.solver_iterations
        } else {
            self.steps_free += 1;
            self.scene.free_solver_iterations
        };
        w.step();
        self.stepped = true;
        self.time += self.scene.dt;
        let (q, dq) = self.read_joint_state();
        for ((acc, after), before) in self.last_acc.iter_mut().zip(&dq).zip(&self.dq_now) {
            *acc = (after - before) / self.scene.dt;
        }
        self.q_now = q;
        self.dq_now = dq;
    }

    /// Joint positions and velocities of both arms, read from the multibodies (once after each
    /// step and after [`Plant::set_state`]; [`Plant::sense`] reports the stored copy).
    fn read_joint_state(&self) -> ([VecJ; 2], [VecJ; 2]) {
        let (mut q, mut dq) = ([VecJ::zeros(); 2], [VecJ::zeros(); 2]);
        for (a, arm) in self.world.arms.iter().enumerate() {
            let (mb, _) = self
                .world
                .w
                .multibody_joints
                .get(arm.joints[0])
                .expect("arm multibody exists");
            let v = mb.generalized_velocity();
            for i in 0..NJ {
                q[a][i] = mb
                    .link(arm.link_id[i])
                    .expect("arm link exists")
                    .joint()
                    .coords()[REVOLUTE_COORD];
                dq[a][i] = v[arm.dof[i]];
            }
        }
        (q, dq)
    }

    /// The sensors: joint states, box state and the pad–box contact reports of the last step
    /// (no contacts before the first step). Without a box, the box fields are the defaults
    /// (identity pose, zero twist) and the pad reports are empty.
    pub fn sense(&self) -> SensorReading {
        let mut r = SensorReading {
            t: self.time,
            q: self.q_now,
            dq: self.dq_now,
            ..SensorReading::default()
        };
        if let Some((bh, bc)) = self.world.box_body {
            let b = &self.world.w.bodies[bh];
            r.box_pose = from_rpose(b.position());
            r.box_linvel = from_rvec(b.linvel());
            r.box_angvel = from_rvec(b.angvel());
            for a in 0..2 {
                r.pads[a] = self.pad_contact(a, bc);
            }
        }
        r
    }

    /// Contact report of pad `a` against the box collider `bc`.
    fn pad_contact(&self, a: usize, bc: ColliderHandle) -> PadContact {
        let mut out = PadContact::default();
        let pc = self.world.arms[a].pad;
        let w = &self.world.w;
        let Some(pair) = w.narrow_phase.contact_pair(pc, bc) else {
            return out;
        };
        let mut total = RVec::ZERO;
        let mut tangential = RVec::ZERO;
        for_each_contact_force(pair, pc, 1.0 / self.scene.dt, |c| {
            total += c.total;
            tangential += c.tangential;
            if c.impulse > 0.0 {
                out.normal_force += c.normal;
                if out.n_points < MAX_CONTACT_POINTS {
                    // Contact point on the pad, collider frame → pad frame.
                    out.points[out.n_points] =
                        self.pad_from_collider.transform_point(&from_rvec(c.local));
                    out.point_normal_forces[out.n_points] = c.normal;
                }
                out.n_points += 1;
            }
        });
        out.force_world = from_rvec(total);
        out.tangential_force = tangential.length();
        out
    }

    /// Simulated time (s) since construction or the last [`Plant::set_state`].
    pub fn time(&self) -> f64 {
        self.time
    }

    /// For tests/diagnostics only (not for the controller): joint accelerations realised by
    /// the last step, (q̇_after − q̇_before)/dt.
    pub fn last_joint_acceleration(&self) -> [VecJ; 2] {
        self.last_acc
    }

    /// World pose of collider `h`, from its parent body's current pose (valid before the
    /// first step too, when rapier has not yet moved the colliders).
    fn collider_pose(&self, h: ColliderHandle) -> RPose {
        let w = &self.world.w;
        let col = &w.colliders[h];
        match col.parent() {
            Some(parent) => {
                let rel = col
                    .position_wrt_parent()
                    .copied()
                    .unwrap_or(RPose::IDENTITY);
                *w.bodies[parent].position() * rel
            }
            None => *col.position(),
        }
    }

    /// Whether a pad's AABB, enlarged by [`CONTACT_MARGIN`], overlaps the box's (the test that
    /// selects the contact-phase substep count; false without a box).
    pub fn pads_near_box(&self) -> bool {
        let Some((_, bc)) = self.world.box_body else {
            return false;
        };
        let w = &self.world.w;
        let box_aabb = w.colliders[bc]
            .shape()
            .compute_aabb(&self.collider_pose(bc))
            .loosened(CONTACT_MARGIN);
        self.world.arms.iter().any(|arm| {
            w.colliders[arm.pad]
                .shape()
                .compute_aabb(&self.collider_pose(arm.pad))
                .intersects(&box_aabb)
        })
    }

    /// Control steps run so far (since the last [`Plant::set_state`]) with the contact-phase,
    /// the held-grasp and the free-flight substep counts.
    pub fn step_counts(&self) -> StepCounts {
        StepCounts {
            contact: self.steps_contact,
            hold: self.steps_hold,
            free: self.steps_free,
        }
    }
}
