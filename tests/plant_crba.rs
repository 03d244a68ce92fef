//! The vendored rapier's recursive multibody dynamics (`vendor/rapier3d-f64`,
//! `src/dynamics/joint/multibody_joint/recursive_dynamics.rs`):
//! 1. rapier's own tests of it (`vendor/rapier3d-f64/tests/multibody_recursive_dynamics.rs`,
//!    compiled here as a module so that `cargo test` runs them): recursive against dense at
//!    random states of a 7-DOF arm and of a branched tree, to 1e-12 relative;
//! 2. the same comparison on the LWR as the plant builds it (both arms, random states within
//!    the joint limits);
//! 3. the LWR's rapier mass matrix and generalized forces against the controller's model
//!    (`ArmModel::crba`, `ArmModel::rnea` with gravity) to 1e-12 relative. The velocity term of
//!    rapier's implicit matrix has no counterpart in the model; it is checked against rapier's
//!    dense computation only (1, 2).

#[path = "../vendor/rapier3d-f64/tests/multibody_recursive_dynamics.rs"]
mod rapier_recursive;

use nalgebra::Vector3;
use rapier3d_f64::math::{Pose as RPose, Real, Rotation, Vector as RVec};
use rapier3d_f64::prelude::*;
use rapier_recursive::{evaluate, insert, recursive_vs_dense, relative_difference, Rng, TOLERANCE};
use refspread::model::{ArmData, ArmModel, MatJ, Pose, VecJ, NJ};
use refspread::scene::SceneConfig;

fn rvec(v: &Vector3<f64>) -> RVec {
    RVec::new(v.x, v.y, v.z)
}

fn rpose(p: &Pose) -> RPose {
    let m = rapier3d_f64::math::Matrix::from_cols_array(&p.r.as_slice().try_into().unwrap());
    RPose::from_parts(rvec(&p.p), Rotation::from_mat3(&m).normalize())
}

/// One arm of the default scene as a rapier multibody in a bare world (no colliders, no pad):
/// the plant's joints (frame on the parent: the URDF origin with its x axis along the joint
/// axis) and link inertias (link 7 with the pad's), without joint damping as in the plant; one
/// step at rest so that the bodies carry their weight.
fn lwr(arm: usize) -> (PhysicsWorld, MultibodyJointHandle, ArmModel) {
    let cfg = SceneConfig::default();
    let desc = cfg.arm_description().expect("description");
    let base = cfg.mounting.bases(&desc)[arm];
    let model = ArmModel::new(&desc, base, Vector3::new(0.0, 0.0, cfg.gravity_z));
    let mut w = PhysicsWorld::new();
    w.gravity = RVec::new(0.0, 0.0, cfg.gravity_z);
    let mut parent = w.insert_body(RigidBodyBuilder::fixed().pose(rpose(&base)));
    let mut first = None;
    for (j, inertia) in desc.joints.iter().zip(&model.inertias) {
        let m = rapier3d_f64::math::Matrix::from_cols_array(
            &inertia.inertia.as_slice().try_into().unwrap(),
        );
        let mprops = MassProperties::with_inertia_matrix(rvec(&inertia.com), inertia.mass, m);
        let child = w.insert_body(
            RigidBodyBuilder::dynamic()
                .additional_mass_properties(mprops)
                .can_sleep(false),
        );
        let frame = RPose::from_rotation(GenericJoint::complete_ang_frame(rvec(&j.axis)));
        let axes = JointAxesMask::LOCKED_REVOLUTE_AXES;
        first.get_or_insert(insert(
            &mut w,
            parent,
            child,
            axes,
            rpose(&j.origin) * frame,
            frame,
        ));
        parent = child;
    }
    let h = first.unwrap();
    // rapier's default joint damping (0.1 N m s per revolute DOF) zeroed, as in the plant; its
    // default armature is zero.
    w.multibody_joints
        .get_mut(h)
        .unwrap()
        .0
        .damping_mut()
        .fill(0.0);
    w.step();
    (w, h, model)
}

/// Puts the arm at joint angles `q` and velocities `dq` (from wherever it is).
fn set_state(w: &mut PhysicsWorld, h: MultibodyJointHandle, q: &VecJ, dq: &VecJ) {
    let (mb, _) = w.multibody_joints.get_mut(h).unwrap();
    let now: Vec<Real> = mb.links().skip(1).map(|l| l.joint().coords()[3]).collect();
    let disp: Vec<Real> = (0..NJ).map(|i| q[i] - now[i]).collect();
    mb.apply_displacements(&disp);
    mb.generalized_velocity_mut().copy_from(dq);
    mb.forward_kinematics(&w.bodies, false);
    mb.update_rigid_bodies(&mut w.bodies, true);
}

/// `check(arm, case, world, handle, model, q, dq)` at 20 random states of each arm (joint angles
/// within 90 % of the limits, velocities within the limits).
fn at_random_states(
    seed: u64,
    mut check: impl FnMut(
        usize,
        usize,
        &mut PhysicsWorld,
        MultibodyJointHandle,
        &ArmModel,
        &VecJ,
        &VecJ,
    ),
) {
    for arm in 0..2 {
        let (mut w, h, model) = lwr(arm);
        let mut rng = Rng(seed + arm as u64);
        for case in 0..20 {
            let q = VecJ::from_fn(|i, _| rng.uniform(0.9 * model.lower[i], 0.9 * model.upper[i]));
            let v = &model.max_velocity;
            let dq = VecJ::from_fn(|i, _| rng.uniform(-v[i], v[i]));
            set_state(&mut w, h, &q, &dq);
            check(arm, case, &mut w, h, &model, &q, &dq);
        }
    }
}

#[test]
fn the_lwr_takes_the_recursive_path_and_it_equals_the_dense_one() {
    at_random_states(100, |arm, case, w, h, _, _, _| {
        let diff = recursive_vs_dense(w, h);
        assert!(
            diff.iter().all(|d| *d <= TOLERANCE),
            "arm {arm}, state {case}: M, dt·D, forces differ by {diff:?} (relative)"
        );
    });
}

#[test]
fn the_lwr_mass_matrix_and_forces_equal_the_model() {
    let (mut worst_m, mut worst_h) = (0.0f64, 0.0f64);
    at_random_states(200, |arm, case, w, h, model, q, dq| {
        let e = evaluate(w, h, true);
        assert!(e.recursive);
        let mut d = ArmData::default();
        model.update(&mut d, q, dq);
        let m = MatJ::from_column_slice(e.mass.as_slice());
        let dm = relative_difference(m.as_slice(), d.mass_matrix.as_slice());
        // rapier's generalized forces are the weight's minus the bias forces: −h(q, q̇).
        let forces: Vec<f64> = e.forces.iter().map(|f| -f).collect();
        let dh = relative_difference(&forces, d.nle.as_slice());
        assert!(
            dm <= TOLERANCE && dh <= TOLERANCE,
            "arm {arm}, state {case}: M differs by {dm:e}, forces by {dh:e} (relative)"
        );
        (worst_m, worst_h) = (worst_m.max(dm), worst_h.max(dh));
    });
    println!("LWR against the model: M {worst_m:.1e}, forces {worst_h:.1e} (relative)");
}
