//! Building the rapier world of a scene (see "Scene" and "Integration" in the module doc of
//! [`super`]) and the physical preconditions it needs.

use super::convert::{mass_props, to_rpose, to_rvec};
use super::PlantError;
use crate::model::description::{ArmDescription, JointDesc, NJ};
use crate::model::Pose;
use crate::scene::{SceneConfig, SkinLayer};
use nalgebra::Vector3;
use rapier3d_f64::math::Pose as RPose;
use rapier3d_f64::pipeline::CollisionPipeline;
use rapier3d_f64::prelude::{
    CoefficientCombineRule, ColliderBuilder, ColliderHandle, FrictionModel, GenericJoint,
    GenericJointBuilder, IntegrationParameters, JointAxesMask, JointAxis, MotorModel,
    MultibodyJointHandle, PhysicsPipeline, PhysicsWorld, RigidBodyBuilder, RigidBodyHandle,
    SpringCoefficients,
};

/// Handles of one arm.
#[derive(Clone, Debug)]
pub(super) struct ArmHandles {
    /// Fixed base body.
    pub(super) base: RigidBodyHandle,
    /// Link bodies 1..7.
    pub(super) links: [RigidBodyHandle; NJ],
    /// Multibody joint of each link (handle of the joint whose child is link i).
    pub(super) joints: [MultibodyJointHandle; NJ],
    /// The joint generalized-velocity index (assembly id) of each joint.
    pub(super) dof: [usize; NJ],
    /// Link index inside the multibody of each link.
    pub(super) link_id: [usize; NJ],
    /// The joint descriptions (to reset the joint coordinates exactly).
    pub(super) joint_data: [GenericJoint; NJ],
    pub(super) pad: ColliderHandle,
    /// With a skin layer: the pad plate's own body (the pad collider's parent), held to link 7
    /// by the layer's spring-damper; without: the pad collider sits on link 7.
    pub(super) plate: Option<RigidBodyHandle>,
    /// link7_from_collider: the rigid pad plate's pose on link 7 (the skin at rest).
    pub(super) link7_from_plate: Pose,
}

/// The rapier world and the handles into it (rebuilt by [`Plant::set_state`]).
pub(super) struct World {
    pub(super) w: PhysicsWorld,
    pub(super) arms: [ArmHandles; 2],
    /// Box body and collider.
    pub(super) box_body: Option<(RigidBodyHandle, ColliderHandle)>,
    /// Platform collider (read by the plant's unit tests: the support force on the box).
    #[cfg_attr(not(test), allow(dead_code))]
    pub(super) platform: Option<ColliderHandle>,
}

impl World {
    /// A copy that steps on exactly as the original: every part of rapier's state (bodies,
    /// colliders, joints, multibodies with their cached kinematics, islands, broad phase,
    /// narrow phase with its contact manifolds, warm-start impulses and solver contact graph,
    /// CCD) is cloned; the two pipelines, which rapier keeps as workspace only (rebuilt or
    /// re-validated every step: a new pipeline invalidates its memos on its first step), are
    /// new. `tests/shared_prefix.rs` checks that the fork's steps equal the original's to the
    /// bit.
    pub(super) fn fork(&self) -> World {
        let w = &self.w;
        World {
            w: PhysicsWorld {
                gravity: w.gravity,
                integration_parameters: w.integration_parameters,
                physics_pipeline: PhysicsPipeline::new(),
                collision_pipeline: CollisionPipeline::new(),
                islands: w.islands.clone(),
                broad_phase: w.broad_phase.clone(),
                narrow_phase: w.narrow_phase.clone(),
                bodies: w.bodies.clone(),
                colliders: w.colliders.clone(),
                impulse_joints: w.impulse_joints.clone(),
                multibody_joints: w.multibody_joints.clone(),
                soft_bodies: w.soft_bodies.clone(),
                ccd_solver: w.ccd_solver.clone(),
            },
            arms: self.arms.clone(),
            box_body: self.box_body,
            platform: self.platform,
        }
    }
}

/// Each physical precondition of the scene with whether it holds.
fn scene_rules(scene: &SceneConfig) -> Vec<(&'static str, bool)> {
    let pos = |x: f64| x.is_finite() && x > 0.0;
    let nonneg = |x: f64| x.is_finite() && x >= 0.0;
    let mut rules = vec![
        ("dt must be finite and > 0", pos(scene.dt)),
        (
            "solver_iterations must be >= 1",
            scene.solver_iterations >= 1,
        ),
        (
            "free_solver_iterations must be >= 1",
            scene.free_solver_iterations >= 1,
        ),
        ("pgs_iterations must be >= 1", scene.pgs_iterations >= 1),
        (
            "hold_solver_iterations must be >= 1",
            scene.hold_solver_iterations >= 1,
        ),
        (
            "hold_after must be finite and >= 0",
            nonneg(scene.hold_after),
        ),
        (
            "contact_natural_frequency must be finite and > 0",
            pos(scene.contact_natural_frequency),
        ),
        (
            "contact_damping_ratio must be finite and >= 0",
            nonneg(scene.contact_damping_ratio),
        ),
        ("friction must be finite and >= 0", nonneg(scene.friction)),
        (
            "restitution must be in [0, 1]",
            (0.0..=1.0).contains(&scene.restitution),
        ),
        (
            "contact_margin must be finite and >= 0",
            nonneg(scene.contact_margin),
        ),
        ("gravity must be finite", scene.gravity_z.is_finite()),
        (
            "skin_thickness must be finite and >= 0",
            nonneg(scene.skin_thickness),
        ),
        (
            "skin_modulus must be finite and > 0",
            pos(scene.skin_modulus),
        ),
        (
            "skin_retardation must be finite and >= 0",
            nonneg(scene.skin_retardation),
        ),
    ];
    if scene.box_present {
        rules.extend(box_rules(scene));
    }
    rules
}

/// The physical preconditions of the box and the platform (when the scene has a box).
fn box_rules(scene: &SceneConfig) -> Vec<(&'static str, bool)> {
    let pos = |x: f64| x.is_finite() && x > 0.0;
    let mut pose = scene.box_center.iter().chain(scene.box_offset.iter());
    vec![
        ("box_mass must be finite and > 0", pos(scene.box_mass)),
        (
            "box_size (with box_width_error) must be finite and > 0",
            scene.box_size.iter().all(|s| pos(*s))
                && scene.plant_box_size().iter().all(|s| pos(*s)),
        ),
        (
            "platform_size_xy must be finite and > 0",
            scene.platform_size_xy.iter().all(|s| pos(*s)),
        ),
        (
            "the platform top (box bottom) must be above z = 0",
            scene.platform_top() > 0.0,
        ),
        (
            "box pose must be finite",
            pose.all(|v| v.is_finite()) && scene.box_yaw.is_finite(),
        ),
    ]
}

/// Physical preconditions of a sound rapier world, for any [`SceneConfig`] (also one built in
/// code, and with the box pose after the random perturbation draws).
///
/// The user-facing bounds of the scene fields live in one place, the scenario field table
/// ([`crate::scenario::SECTIONS`]), which `refspread validate` applies with file, line and
/// field path. This check does not repeat those study ranges: it only refuses values with
/// which rapier cannot build or step the world (non-finite values, dt ≤ 0, zero iterations,
/// non-positive sizes or mass, negative friction or skin, restitution outside [0, 1], a
/// platform top below the ground, which `validate` also rejects) — a scene from a validated
/// file can still fail here only through the random box-offset draws.
pub(super) fn check_physics(desc: &ArmDescription, scene: &SceneConfig) -> Result<(), PlantError> {
    let rules = scene_rules(scene);
    if let Some((rule, _)) = rules.iter().find(|(_, ok)| !ok) {
        return Err(PlantError::Scene(rule.to_string()));
    }
    if desc.joints.len() != NJ {
        return Err(PlantError::Description(format!(
            "expected {NJ} joints, found {}",
            desc.joints.len()
        )));
    }
    let p = &desc.pad;
    if !(p.side > 0.0 && p.thickness > 0.0) {
        return Err(PlantError::Description(
            "pad side and thickness must be > 0".into(),
        ));
    }
    Ok(())
}

pub(super) fn integration_parameters(scene: &SceneConfig) -> IntegrationParameters {
    let softness =
        SpringCoefficients::new(scene.contact_natural_frequency, scene.contact_damping_ratio);
    IntegrationParameters {
        dt: scene.dt,
        num_solver_iterations: scene.solver_iterations,
        num_internal_pgs_iterations: scene.pgs_iterations,
        contact_softness: softness,
        static_contact_softness: softness,
        friction_model: FrictionModel::Coulomb,
        contact_recycling: false,
        ..IntegrationParameters::default()
    }
}

/// The pad–box and box–platform material (sec 4.2): friction and restitution.
pub(super) fn material(scene: &SceneConfig, b: ColliderBuilder) -> ColliderBuilder {
    b.friction(scene.friction)
        .friction_combine_rule(CoefficientCombineRule::Average)
        .restitution(scene.restitution)
        .restitution_combine_rule(CoefficientCombineRule::Min)
}

/// The revolute joint of URDF joint `j`. Joint frame on the parent: origin_i with its x axis
/// along the joint axis; on the child: the same rotation at the link origin. Then
/// body_to_parent = origin_i · R_a · Rx(q) · R_aᵀ = origin_i · Rot(axis_i, q).
pub(super) fn revolute_joint(j: &JointDesc) -> GenericJoint {
    let ra = GenericJoint::complete_ang_frame(to_rvec(&j.axis));
    let frame1 = to_rpose(&j.origin) * RPose::from_rotation(ra);
    let frame2 = RPose::from_rotation(ra);
    GenericJointBuilder::new(JointAxesMask::LOCKED_REVOLUTE_AXES)
        .local_frame1(frame1)
        .local_frame2(frame2)
        .contacts_enabled(false)
        .build()
}

/// The link bodies and joints of arm `a` (link 7 with the pad's mass), rooted at `base`.
pub(super) fn insert_links(
    w: &mut PhysicsWorld,
    desc: &ArmDescription,
    a: usize,
    base: RigidBodyHandle,
    base_pose: &Pose,
    pad_on_link7: bool,
) -> Result<ArmLinks, PlantError> {
    let mut out = ArmLinks {
        links: [RigidBodyHandle::invalid(); NJ],
        joints: [MultibodyJointHandle::invalid(); NJ],
        joint_data: [GenericJoint::default(); NJ],
    };
    let mut parent = base;
    let mut parent_pose = *base_pose;
    for (i, j) in desc.joints.iter().enumerate() {
        let inertia = if i == NJ - 1 && pad_on_link7 {
            desc.link7_with_pad()
        } else {
            j.link
        };
        let pose = parent_pose.compose(&j.origin);
        let body = RigidBodyBuilder::dynamic()
            .pose(to_rpose(&pose))
            .additional_mass_properties(mass_props(&inertia))
            .can_sleep(false);
        let h = w.insert_body(body);
        let data = revolute_joint(j);
        out.joints[i] = w
            .multibody_joints
            .insert(parent, h, data, true)
            .ok_or(PlantError::Joint { arm: a, joint: i })?;
        out.links[i] = h;
        out.joint_data[i] = data;
        parent = h;
        parent_pose = pose;
    }
    Ok(out)
}

/// Link bodies, joint handles and joint descriptions of one arm.
pub(super) struct ArmLinks {
    pub(super) links: [RigidBodyHandle; NJ],
    pub(super) joints: [MultibodyJointHandle; NJ],
    pub(super) joint_data: [GenericJoint; NJ],
}

/// Resolves the fixed root of arm `a`'s multibody (first forward kinematics), zeroes rapier's
/// default joint damping, armature and friction, and returns each joint's velocity index and
/// link index.
pub(super) fn finish_multibody(
    w: &mut PhysicsWorld,
    a: usize,
    joints: &[MultibodyJointHandle; NJ],
) -> Result<([usize; NJ], [usize; NJ]), PlantError> {
    let (mb, _) = w
        .multibody_joints
        .get_mut(joints[0])
        .ok_or(PlantError::Joint { arm: a, joint: 0 })?;
    mb.forward_kinematics(&w.bodies, true);
    if mb.ndofs() != NJ {
        return Err(PlantError::Description(format!(
            "arm {a}: multibody has {} dofs, expected {NJ}",
            mb.ndofs()
        )));
    }
    mb.damping_mut().fill(0.0);
    mb.armature_mut().fill(0.0);
    mb.frictions_mut().fill(0.0);
    mb.update_rigid_bodies(&mut w.bodies, true);

    let mut dof = [0; NJ];
    let mut link_id = [0; NJ];
    for i in 0..NJ {
        let (mb, id) = w
            .multibody_joints
            .get(joints[i])
            .ok_or(PlantError::Joint { arm: a, joint: i })?;
        let link = mb.link(id).ok_or(PlantError::Joint { arm: a, joint: i })?;
        dof[i] = link.assembly_id();
        link_id[i] = id;
    }
    Ok((dof, link_id))
}

/// Arm `a`: fixed base, links and joints, the pad collider on link 7.
pub(super) fn build_arm(
    w: &mut PhysicsWorld,
    desc: &ArmDescription,
    scene: &SceneConfig,
    a: usize,
    base_pose: &Pose,
) -> Result<ArmHandles, PlantError> {
    let base = w.insert_body(RigidBodyBuilder::fixed().pose(to_rpose(base_pose)));
    let pad = &desc.pad;
    let skin = SkinLayer::of(scene, pad.side);
    let ArmLinks {
        links,
        joints,
        joint_data,
    } = insert_links(w, desc, a, base, base_pose, skin.is_none())?;
    let link7_from_plate = pad.mount.compose(&Pose::from_translation(pad.plate_center));
    let shape = ColliderBuilder::cuboid(0.5 * pad.side, 0.5 * pad.side, 0.5 * pad.thickness)
        .density(0.0)
        .contact_skin(scene.contact_margin);
    let (pad_h, plate) = match skin {
        None => {
            let c = material(scene, shape.position(to_rpose(&link7_from_plate))).build();
            let h = w
                .colliders
                .insert_with_parent(c, links[NJ - 1], &mut w.bodies);
            (h, None)
        }
        Some(layer) => {
            let plate = insert_plate(w, desc, &layer, links[NJ - 1], &link7_from_plate);
            let c = material(scene, shape).build();
            (
                w.colliders.insert_with_parent(c, plate, &mut w.bodies),
                Some(plate),
            )
        }
    };
    let (dof, link_id) = finish_multibody(w, a, &joints)?;
    Ok(ArmHandles {
        base,
        links,
        joints,
        dof,
        link_id,
        joint_data,
        pad: pad_h,
        plate,
        link7_from_plate,
    })
}

/// The pad plate as its own body (the pad's mass and inertia, link 7 bare), held at
/// `link7_from_plate` on link 7 by the skin layer: a joint with no locked axis and a
/// force-based spring-damper motor on each of its six axes (the joint frames are the plate's,
/// so z is the contact normal). The body's pose is set with the arm's ([`super::Plant::set_state`]).
fn insert_plate(
    w: &mut PhysicsWorld,
    desc: &ArmDescription,
    layer: &SkinLayer,
    link7: RigidBodyHandle,
    link7_from_plate: &Pose,
) -> RigidBodyHandle {
    let pad = &desc.pad;
    let inertia = pad
        .inertia
        .transformed(&Pose::from_translation(-pad.plate_center));
    let body = RigidBodyBuilder::dynamic()
        .additional_mass_properties(mass_props(&inertia))
        .can_sleep(false);
    let plate = w.insert_body(body);
    let axes = [
        JointAxis::LinX,
        JointAxis::LinY,
        JointAxis::LinZ,
        JointAxis::AngX,
        JointAxis::AngY,
        JointAxis::AngZ,
    ];
    let mut joint = GenericJointBuilder::new(JointAxesMask::empty())
        .local_frame1(to_rpose(link7_from_plate))
        .local_frame2(RPose::IDENTITY)
        .contacts_enabled(false);
    for (i, axis) in axes.into_iter().enumerate() {
        joint = joint
            .motor_model(axis, MotorModel::ForceBased)
            .motor_position(axis, 0.0, layer.stiffness[i], layer.damping[i]);
    }
    w.impulse_joints.insert(link7, plate, joint.build(), true);
    plate
}

/// The box (a dynamic uniform cuboid at its initial pose) and the fixed platform under it.
pub(super) fn build_box(
    w: &mut PhysicsWorld,
    scene: &SceneConfig,
) -> (RigidBodyHandle, ColliderHandle, ColliderHandle) {
    let s = scene.plant_box_size();
    let body = RigidBodyBuilder::dynamic()
        .pose(to_rpose(&scene.box_pose()))
        .can_sleep(false);
    let bh = w.insert_body(body);
    let col = material(
        scene,
        ColliderBuilder::cuboid(0.5 * s.x, 0.5 * s.y, 0.5 * s.z)
            .mass(scene.box_mass)
            .contact_skin(scene.contact_margin),
    )
    .build();
    let ch = w.colliders.insert_with_parent(col, bh, &mut w.bodies);

    let top = scene.platform_top();
    let [px, py] = scene.platform_size_xy;
    let centre = Vector3::new(scene.box_center.x, scene.box_center.y, 0.5 * top);
    let platform =
        w.insert_body(RigidBodyBuilder::fixed().pose(to_rpose(&Pose::from_translation(centre))));
    let col = material(
        scene,
        ColliderBuilder::cuboid(0.5 * px, 0.5 * py, 0.5 * top),
    )
    .build();
    let plat = w.colliders.insert_with_parent(col, platform, &mut w.bodies);
    (bh, ch, plat)
}

/// Builds the rapier world (arms at q = 0, at rest; box at its initial pose). The insertion
/// order (arm 1, arm 2, box, platform) fixes the handles and the solver order.
pub(super) fn build_world(
    desc: &ArmDescription,
    scene: &SceneConfig,
    bases: &[Pose; 2],
) -> Result<World, PlantError> {
    let mut w = PhysicsWorld::new();
    w.gravity = to_rvec(&scene.gravity());
    w.integration_parameters = integration_parameters(scene);
    let arms = [
        build_arm(&mut w, desc, scene, 0, &bases[0])?,
        build_arm(&mut w, desc, scene, 1, &bases[1])?,
    ];
    let (box_body, platform) = if scene.box_present {
        let (bh, ch, plat) = build_box(&mut w, scene);
        (Some((bh, ch)), Some(plat))
    } else {
        (None, None)
    };
    Ok(World {
        w,
        arms,
        box_body,
        platform,
    })
}
