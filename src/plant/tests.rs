//! The plant's unit tests that read its rapier world directly: the link and pad-collider poses
//! against the controller model's FK, the platform's support force on the resting box, and the
//! friction read-out under a push (the rest of the plant's tests are in tests/plant.rs).

// Joint/arm indices read more clearly than zipped iterators in this kinematics code.
#![allow(clippy::needless_range_loop)]

use super::contact::for_each_contact_force;
use super::convert::{from_rpose, from_rvec, to_rvec};
use super::Plant;
use crate::interface::{SensorReading, TorqueCommand};
use crate::model::{ArmData, ArmModel, Model, Pose, VecJ, NJ};
use crate::scene::SceneConfig;
use nalgebra::Vector3;
use rapier3d_f64::math::{Pose as RPose, Vector as RVec};

/// Ground-truth read-outs of the simulation (no sensor path).
impl Plant {
    /// World pose of arm `arm`'s pad frame, from the pad collider's placement.
    fn pad_pose(&self, arm: usize) -> Pose {
        let w = &self.world.w;
        let h = self.world.arms[arm].pad;
        let col = &w.colliders[h];
        let parent = col.parent().expect("the pad collider has a parent");
        let rel = col
            .position_wrt_parent()
            .copied()
            .unwrap_or(RPose::IDENTITY);
        let world_from_collider = from_rpose(&(*w.bodies[parent].position() * rel));
        world_from_collider.compose(&self.pad_from_collider.inverse())
    }

    /// World pose of link `link` (0-based) of arm `arm`, from its rigid body.
    fn link_pose(&self, arm: usize, link: usize) -> Pose {
        from_rpose(self.world.w.bodies[self.world.arms[arm].links[link]].position())
    }

    /// Total force exerted by the platform on the box, world frame: the same
    /// read-out as the pad reports, for the box–platform pair.
    fn box_support_force(&self) -> Vector3<f64> {
        let (Some((_, bc)), Some(pc)) = (self.world.box_body, self.world.platform) else {
            return Vector3::zeros();
        };
        let Some(pair) = self.world.w.narrow_phase.contact_pair(bc, pc) else {
            return Vector3::zeros();
        };
        let mut total = RVec::ZERO;
        for_each_contact_force(pair, bc, 1.0 / self.scene.dt, |c| total += c.total);
        from_rvec(total)
    }

    /// Adds a constant world force on the box centre for the next steps.
    fn push_box(&mut self, force: Vector3<f64>) {
        if let Some((bh, _)) = self.world.box_body {
            let b = &mut self.world.w.bodies[bh];
            b.reset_forces(true);
            b.add_force(to_rvec(&force), true);
        }
    }
}

/// The plant of a scene and the controller's model of the same scene.
fn plant_and_model(cfg: &SceneConfig) -> (Plant, Model) {
    let desc = cfg.arm_description().expect("description");
    let plant = Plant::new(&desc, cfg, cfg.mounting.bases(&desc)).expect("plant");
    (plant, cfg.model().expect("model"))
}

/// Joint angles uniform in 80 % of the joint ranges, from a SplitMix64 sequence.
fn random_q(state: &mut u64, arm: &ArmModel) -> VecJ {
    VecJ::from_fn(|i, _| {
        let u = (crate::rng::splitmix64(*state) >> 11) as f64 / (1u64 << 53) as f64;
        *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let (lo, hi) = (0.8 * arm.lower[i], 0.8 * arm.upper[i]);
        lo + (hi - lo) * u
    })
}

/// (position, largest rotation-matrix element) difference.
fn pose_error(a: &Pose, b: &Pose) -> (f64, f64) {
    ((a.p - b.p).norm(), (a.r - b.r).abs().max())
}

/// Gravity-compensation torques of both arms at the sensed joint angles (the model's G(q)).
fn gravity_torques(model: &Model, r: &SensorReading) -> TorqueCommand {
    let mut d = model.data();
    model.update(&mut d, &r.q, &[VecJ::zeros(); 2]);
    TorqueCommand {
        tau: [d.arms[0].gravity, d.arms[1].gravity],
    }
}

#[test]
fn pad_pose_matches_model_fk() {
    let cfg = SceneConfig {
        box_present: false,
        ..SceneConfig::default()
    };
    let (mut plant, model) = plant_and_model(&cfg);
    let mut rng = 0x5eed_0001u64;
    let mut worst = (0.0f64, 0.0f64);
    for _ in 0..20 {
        let q = [
            random_q(&mut rng, &model.arms[0]),
            random_q(&mut rng, &model.arms[1]),
        ];
        let dq = [VecJ::zeros(); 2];
        plant.set_state(&q, &dq);
        let r = plant.sense();
        for a in 0..2 {
            assert_eq!(r.q[a], q[a], "sensed q is the set q");
            let mut d = ArmData::default();
            model.arms[a].forward_kinematics(&mut d, &q[a]);
            let e = pose_error(&plant.pad_pose(a), &model.arms[a].pad_pose(&d));
            worst = (worst.0.max(e.0), worst.1.max(e.1));
            for l in 0..NJ {
                let e = pose_error(&plant.link_pose(a, l), &d.o_m[l]);
                assert!(e.0 < 1e-9 && e.1 < 1e-9, "arm {a} link {l}: {e:?}");
            }
        }
    }
    println!(
        "FK agreement at rest: position {:.2e} m, rotation {:.2e}",
        worst.0, worst.1
    );
    assert!(worst.0 < 1e-9 && worst.1 < 1e-9, "{worst:?}");

    // After stepping (gravity, no torque): the sensed q still explains the body poses.
    let q = cfg.mounting.q0.map(VecJ::from);
    plant.set_state(&q, &[VecJ::zeros(); 2]);
    for _ in 0..50 {
        plant.step(&TorqueCommand::default());
    }
    let r = plant.sense();
    for a in 0..2 {
        assert!((r.q[a] - q[a]).norm() > 1e-4, "the arm moved");
        let mut d = ArmData::default();
        model.arms[a].forward_kinematics(&mut d, &r.q[a]);
        let e = pose_error(&plant.pad_pose(a), &model.arms[a].pad_pose(&d));
        println!(
            "FK agreement after 50 steps, arm {a}: {:.2e} m, {:.2e}",
            e.0, e.1
        );
        assert!(e.0 < 1e-9 && e.1 < 1e-9, "{e:?}");
    }
}

#[test]
fn box_rests_and_arms_at_q0_do_not_touch_it() {
    let cfg = SceneConfig::default();
    let (mut plant, model) = plant_and_model(&cfg);
    let q = cfg.mounting.q0.map(VecJ::from);
    plant.set_state(&q, &[VecJ::zeros(); 2]);
    let p0 = cfg.box_pose();
    let mut max_joint_drift = 0.0f64;
    for _ in 0..1000 {
        let r = plant.sense();
        for a in 0..2 {
            assert_eq!(
                r.pads[a].n_points, 0,
                "pad {a} touches the box at t = {}",
                r.t
            );
            assert_eq!(r.pads[a].normal_force, 0.0);
            max_joint_drift = max_joint_drift.max((r.q[a] - q[a]).amax());
        }
        let cmd = gravity_torques(&model, &r);
        plant.step(&cmd);
    }
    let r = plant.sense();
    assert!((r.t - 1.0).abs() < 1e-9);
    let drift = (r.box_pose.p - p0.p).norm();
    let rot = (r.box_pose.r - p0.r).abs().max();
    println!(
        "after 1 s: box drift {drift:.2e} m (z {:.2e}), rotation {rot:.2e}, speed {:.2e} m/s; \
         arm joint drift under gravity compensation {max_joint_drift:.2e} rad",
        r.box_pose.p.z - p0.p.z,
        r.box_linvel.norm()
    );
    // Reached: 4.7e-5 m, all of it the settling into the soft contact (60 Hz, ζ = 10).
    assert!(drift < 2e-4, "box drift {drift:.3e} m");
    assert!(rot < 1e-3, "box rotation {rot:.3e}");
    assert!(r.box_linvel.norm() < 1e-3);
    // The platform carries the box's weight.
    let support = plant.box_support_force();
    let weight = cfg.box_mass * -cfg.gravity_z;
    println!("platform support force {support:?} (weight {weight:.4} N)");
    assert!((support.z - weight).abs() < 1e-3 * weight, "{support:?}");
    assert!(support.xy().norm() < 1e-3 * weight);
}

/// The tangential read-out has the right sign: a horizontal push on the box resting on the
/// platform is balanced by the friction the platform exerts on the box.
#[test]
fn friction_readout_balances_a_push() {
    let cfg = SceneConfig::default();
    let (mut plant, model) = plant_and_model(&cfg);
    plant.set_state(&cfg.mounting.q0.map(VecJ::from), &[VecJ::zeros(); 2]);
    let weight = cfg.box_mass * -cfg.gravity_z;
    let push = Vector3::new(0.3, -0.2, 0.0) * weight; // |push| < μ·weight = 0.8·weight
    plant.push_box(push);
    for _ in 0..300 {
        let r = plant.sense();
        let cmd = gravity_torques(&model, &r);
        plant.step(&cmd);
    }
    let r = plant.sense();
    let f = plant.box_support_force();
    println!(
        "push {push:?} → platform force {f:?}; box speed {:.2e}",
        r.box_linvel.norm()
    );
    assert!(r.box_linvel.norm() < 1e-3, "the box sticks");
    assert!(
        (f.x + push.x).abs() < 1e-3 * weight && (f.y + push.y).abs() < 1e-3 * weight,
        "{f:?}"
    );
    assert!((f.z - weight).abs() < 1e-3 * weight, "{f:?}");
}
