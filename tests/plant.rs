//! Tests of the rapier plant (`src/plant`) against the controller's own model.
//!
//! Measured on the default scene (dt = 1 ms, 4 solver iterations; see each test for the
//! number it reached and why the bound is what it is):
//! 1. FK agreement: pad collider pose = model pad pose to 1e-9 at random q, also after stepping.
//! 2. Actuation: realised q̈ = M⁻¹(τ − h) of the model, relative error bounded per case.
//! 3. Box resting on the platform for 1 s drifts little; arms holding q0 never touch it.
//! 4. Contact sensing: pads pressed against the box report points on the pad face, the normal
//!    force and the friction force with the right signs; the box–platform read-out balances a
//!    push (friction sign) and the weight.
//! 5. Energy of a free-swinging arm is kept over 2 s.
//! 6. Determinism: identical runs (and a run after a reset) are bit-identical.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use refspread::interface::{SensorReading, TorqueCommand};
use refspread::model::{ArmData, ArmModel, Jac, MatJ, Model, Pose, VecJ, NJ, PAD_LINK};
use refspread::plant::Plant;
use refspread::scene::SceneConfig;

// ---------------------------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------------------------

/// SplitMix64: small deterministic PRNG.
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [lo, hi).
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        let u = (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * u
    }
}

struct Setup {
    cfg: SceneConfig,
    model: Model,
    plant: Plant,
}

fn setup(cfg: SceneConfig) -> Setup {
    let desc = cfg.arm_description().expect("description");
    let bases = cfg.mounting.bases(&desc);
    let model = cfg.model().expect("model");
    let plant = Plant::new(&desc, &cfg, bases).expect("plant");
    Setup { cfg, model, plant }
}

fn q0(cfg: &SceneConfig) -> [VecJ; 2] {
    [VecJ::from(cfg.mounting.q0[0]), VecJ::from(cfg.mounting.q0[1])]
}

fn random_q(rng: &mut Rng, arm: &ArmModel) -> VecJ {
    VecJ::from_fn(|i, _| rng.uniform(0.8 * arm.lower[i], 0.8 * arm.upper[i]))
}

fn pose_error(a: &Pose, b: &Pose) -> (f64, f64) {
    ((a.p - b.p).norm(), (a.r - b.r).abs().max())
}

fn arm_data(arm: &ArmModel, q: &VecJ, dq: &VecJ) -> ArmData {
    let mut d = ArmData::default();
    arm.update(&mut d, q, dq);
    d
}

/// M⁻¹ b via a Cholesky factorisation of the model's mass matrix.
fn solve_m(m: &MatJ, b: &VecJ) -> VecJ {
    m.cholesky().expect("M is SPD").solve(b)
}

fn rel_err(a: &VecJ, b: &VecJ) -> f64 {
    (a - b).norm() / b.norm().max(1e-12)
}

/// Gravity-compensation torques of both arms at the sensed state.
fn gravity_torques(model: &Model, r: &SensorReading) -> TorqueCommand {
    let mut cmd = TorqueCommand::default();
    for a in 0..2 {
        let mut d = ArmData::default();
        model.arms[a].forward_kinematics(&mut d, &r.q[a]);
        let zero = VecJ::zeros();
        cmd.tau[a] = model.arms[a].rnea(&d, &zero, &zero, true);
    }
    cmd
}

/// Orientation error vector e with R_target ≈ exp(e) R (small-angle, ½ Σ rᵢ × rₜᵢ).
fn orientation_error(r: &Matrix3<f64>, rt: &Matrix3<f64>) -> Vector3<f64> {
    let mut e = Vector3::zeros();
    for k in 0..3 {
        e += r.column(k).cross(&rt.column(k));
    }
    0.5 * e
}

/// Damped least-squares IK of the pad pose, from `q` (test helper only).
fn pad_ik(arm: &ArmModel, target: &Pose, mut q: VecJ) -> VecJ {
    let mut d = ArmData::default();
    let mut j = Jac::zeros();
    for _ in 0..200 {
        arm.forward_kinematics(&mut d, &q);
        let p = arm.pad_pose(&d);
        let ep = target.p - p.p;
        let er = orientation_error(&p.r, &target.r);
        if ep.norm() < 1e-12 && er.norm() < 1e-12 {
            break;
        }
        arm.point_jacobian(&d, PAD_LINK, &p.p, &mut j);
        let jd = DMatrix::from_column_slice(6, NJ, j.as_slice());
        let e = DVector::from_column_slice(&[ep.x, ep.y, ep.z, er.x, er.y, er.z]);
        let jjt = &jd * jd.transpose() + DMatrix::identity(6, 6) * 1e-6;
        let step = jd.transpose() * jjt.lu().solve(&e).expect("DLS solve");
        for i in 0..NJ {
            q[i] += step[i];
        }
    }
    q
}

/// Joint velocity that moves the pad with the linear velocity `v` (no rotation).
fn pad_velocity_to_dq(arm: &ArmModel, q: &VecJ, v: &Vector3<f64>) -> VecJ {
    let mut d = ArmData::default();
    let mut j = Jac::zeros();
    arm.forward_kinematics(&mut d, q);
    let p = arm.pad_pose(&d);
    arm.point_jacobian(&d, PAD_LINK, &p.p, &mut j);
    let jd = DMatrix::from_column_slice(6, NJ, j.as_slice());
    let e = DVector::from_column_slice(&[v.x, v.y, v.z, 0.0, 0.0, 0.0]);
    let jjt = &jd * jd.transpose() + DMatrix::identity(6, 6) * 1e-9;
    let dq = jd.transpose() * jjt.lu().solve(&e).expect("solve");
    VecJ::from_fn(|i, _| dq[i])
}

/// Both pads `gap` away from the box faces (thesis orientation, box-centre height), moving
/// towards the box at `speed`; also returns the pads' outward normals (world).
fn pads_near_box(s: &Setup, gap: f64, speed: f64) -> ([VecJ; 2], [VecJ; 2], [Vector3<f64>; 2]) {
    let half_y = 0.5 * s.cfg.box_size.y;
    let mut q = q0(&s.cfg);
    let mut dq = [VecJ::zeros(); 2];
    let mut normals = [Vector3::zeros(); 2];
    for a in 0..2 {
        let side = if a == 0 { 1.0 } else { -1.0 };
        let r_t = s.cfg.mounting.pad_pose[a].r;
        let target = Pose::new(r_t, Vector3::new(0.0, side * (half_y + gap), s.cfg.box_center.z));
        q[a] = pad_ik(&s.model.arms[a], &target, q[a]);
        let mut d = ArmData::default();
        s.model.arms[a].forward_kinematics(&mut d, &q[a]);
        let e = pose_error(&s.model.arms[a].pad_pose(&d), &target);
        assert!(e.0 < 1e-9 && e.1 < 1e-9, "IK: {e:?}");
        normals[a] = r_t.column(2).into_owned(); // pad z: outward face normal, towards the box
        assert!((normals[a].y + side).abs() < 1e-12);
        dq[a] = pad_velocity_to_dq(&s.model.arms[a], &q[a], &(normals[a] * speed));
    }
    (q, dq, normals)
}

fn bits(r: &SensorReading) -> Vec<u64> {
    let mut v = vec![r.t.to_bits()];
    for a in 0..2 {
        v.extend(r.q[a].iter().map(|x| x.to_bits()));
        v.extend(r.dq[a].iter().map(|x| x.to_bits()));
        let p = &r.pads[a];
        v.push(p.normal_force.to_bits());
        v.push(p.tangential_force.to_bits());
        v.extend(p.force_world.iter().map(|x| x.to_bits()));
        v.push(p.n_points as u64);
        for k in 0..p.listed_points().len() {
            v.extend(p.points[k].iter().map(|x| x.to_bits()));
            v.push(p.point_normal_forces[k].to_bits());
        }
    }
    v.extend(r.box_pose.r.iter().map(|x| x.to_bits()));
    v.extend(r.box_pose.p.iter().map(|x| x.to_bits()));
    v.extend(r.box_linvel.iter().map(|x| x.to_bits()));
    v.extend(r.box_angvel.iter().map(|x| x.to_bits()));
    v
}

// ---------------------------------------------------------------------------------------------
// 1. Joint order / sign and FK agreement
// ---------------------------------------------------------------------------------------------

#[test]
fn pad_pose_matches_model_fk() {
    let mut s = setup(SceneConfig {
        box_present: false,
        ..SceneConfig::default()
    });
    let mut rng = Rng(0x5eed_0001);
    let mut worst = (0.0f64, 0.0f64);
    for _ in 0..20 {
        let q = [random_q(&mut rng, &s.model.arms[0]), random_q(&mut rng, &s.model.arms[1])];
        let dq = [VecJ::zeros(); 2];
        s.plant.set_state(&q, &dq);
        let r = s.plant.sense();
        for a in 0..2 {
            assert_eq!(r.q[a], q[a], "sensed q is the set q");
            let mut d = ArmData::default();
            s.model.arms[a].forward_kinematics(&mut d, &q[a]);
            let e = pose_error(&s.plant.debug_pad_pose(a), &s.model.arms[a].pad_pose(&d));
            worst = (worst.0.max(e.0), worst.1.max(e.1));
            for l in 0..NJ {
                let e = pose_error(&s.plant.debug_link_pose(a, l), &d.o_m[l]);
                assert!(e.0 < 1e-9 && e.1 < 1e-9, "arm {a} link {l}: {e:?}");
            }
        }
    }
    println!("FK agreement at rest: position {:.2e} m, rotation {:.2e}", worst.0, worst.1);
    assert!(worst.0 < 1e-9 && worst.1 < 1e-9, "{worst:?}");

    // After stepping (gravity, no torque): the sensed q still explains the body poses.
    let q = q0(&s.cfg);
    s.plant.set_state(&q, &[VecJ::zeros(); 2]);
    for _ in 0..50 {
        s.plant.step(&TorqueCommand::default());
    }
    let r = s.plant.sense();
    for a in 0..2 {
        assert!((r.q[a] - q[a]).norm() > 1e-4, "the arm moved");
        let mut d = ArmData::default();
        s.model.arms[a].forward_kinematics(&mut d, &r.q[a]);
        let e = pose_error(&s.plant.debug_pad_pose(a), &s.model.arms[a].pad_pose(&d));
        println!("FK agreement after 50 steps, arm {a}: {:.2e} m, {:.2e}", e.0, e.1);
        assert!(e.0 < 1e-9 && e.1 < 1e-9, "{e:?}");
    }
}

// ---------------------------------------------------------------------------------------------
// 2. Actuation: realised q̈ vs the model's forward dynamics
// ---------------------------------------------------------------------------------------------

/// One joint torque at a time, no gravity, at rest: q̈ = M⁻¹ τ.
///
/// Reached: relative error ≲ 1e-5 per joint (4 substeps). The step is a finite-dt
/// integration: over the 1 ms the arm starts moving, so M(q) and the velocity terms change
/// (q̇ ~ q̈ dt, the Coriolis terms ∝ q̇² and rapier's semi-implicit Coriolis/gyroscopic
/// mass-matrix correction ∝ dt q̇), all O(dt) relative to M⁻¹τ.
#[test]
fn single_joint_torque_gives_model_acceleration() {
    let mut s = setup(SceneConfig {
        box_present: false,
        gravity_z: 0.0,
        ..SceneConfig::default()
    });
    let q = q0(&s.cfg);
    let mut worst = 0.0f64;
    for a in 0..2 {
        let d = arm_data(&s.model.arms[a], &q[a], &VecJ::zeros());
        let mut errs = [0.0; NJ];
        for i in 0..NJ {
            let mut cmd = TorqueCommand::default();
            cmd.tau[a][i] = 0.1 * s.model.arms[a].max_torque[i];
            s.plant.set_state(&q, &[VecJ::zeros(); 2]);
            s.plant.step(&cmd);
            let acc = s.plant.last_joint_acceleration();
            let expected = solve_m(&d.mass_matrix, &cmd.tau[a]);
            errs[i] = rel_err(&acc[a], &expected);
            worst = worst.max(errs[i]);
            // The other arm is untouched.
            assert!(acc[1 - a].norm() < 1e-12, "{}", acc[1 - a].norm());
        }
        println!("arm {a}: single-joint relative q̈ error per joint: {errs:.2e?}");
    }
    assert!(worst < 1e-3, "worst relative error {worst:.3e}");
}

/// All torques, gravity on, from rest (q̈ = M⁻¹(τ − G)) and from a moving state
/// (q̈ = M⁻¹(τ − h)), at random configurations.
///
/// Reached (4 substeps): ≲ 1e-4 from rest; from a moving state (|q̇| ≈ 1 rad/s per joint)
/// ~1e-3 against the model at the start state — the O(dt) drift of h(q, q̇) over the step —
/// and a few times smaller against the average of the model at the start and end states.
#[test]
fn full_torque_gives_model_acceleration() {
    let mut s = setup(SceneConfig {
        box_present: false,
        ..SceneConfig::default()
    });
    let mut rng = Rng(0x5eed_0002);
    let (mut worst_rest, mut worst_moving, mut worst_moving_avg) = (0.0f64, 0.0f64, 0.0f64);
    for _ in 0..10 {
        let q = [random_q(&mut rng, &s.model.arms[0]), random_q(&mut rng, &s.model.arms[1])];
        let mut cmd = TorqueCommand::default();
        for a in 0..2 {
            for i in 0..NJ {
                let m = s.model.arms[a].max_torque[i];
                cmd.tau[a][i] = rng.uniform(-0.2 * m, 0.2 * m);
            }
        }
        // From rest.
        s.plant.set_state(&q, &[VecJ::zeros(); 2]);
        s.plant.step(&cmd);
        let acc = s.plant.last_joint_acceleration();
        for a in 0..2 {
            let d = arm_data(&s.model.arms[a], &q[a], &VecJ::zeros());
            let expected = solve_m(&d.mass_matrix, &(cmd.tau[a] - d.gravity));
            worst_rest = worst_rest.max(rel_err(&acc[a], &expected));
        }
        // Moving.
        let dq = [
            VecJ::from_fn(|_, _| rng.uniform(-1.0, 1.0)),
            VecJ::from_fn(|_, _| rng.uniform(-1.0, 1.0)),
        ];
        s.plant.set_state(&q, &dq);
        s.plant.step(&cmd);
        let acc = s.plant.last_joint_acceleration();
        let after = s.plant.sense();
        for a in 0..2 {
            let d0 = arm_data(&s.model.arms[a], &q[a], &dq[a]);
            let e0 = solve_m(&d0.mass_matrix, &(cmd.tau[a] - d0.nle));
            let d1 = arm_data(&s.model.arms[a], &after.q[a], &after.dq[a]);
            let e1 = solve_m(&d1.mass_matrix, &(cmd.tau[a] - d1.nle));
            worst_moving = worst_moving.max(rel_err(&acc[a], &e0));
            worst_moving_avg = worst_moving_avg.max(rel_err(&acc[a], &(0.5 * (e0 + e1))));
        }
    }
    println!(
        "relative q̈ error: from rest {worst_rest:.2e}; moving {worst_moving:.2e} \
         (vs start-state model), {worst_moving_avg:.2e} (vs start/end average)"
    );
    assert!(worst_rest < 1e-3, "{worst_rest:.3e}");
    assert!(worst_moving < 1e-2, "{worst_moving:.3e}");
    assert!(worst_moving_avg < 1e-2, "{worst_moving_avg:.3e}");
}

// ---------------------------------------------------------------------------------------------
// 3. Box at rest, arms away from it
// ---------------------------------------------------------------------------------------------

#[test]
fn box_rests_and_arms_at_q0_do_not_touch_it() {
    let mut s = setup(SceneConfig::default());
    let q = q0(&s.cfg);
    s.plant.set_state(&q, &[VecJ::zeros(); 2]);
    let p0 = s.cfg.box_pose();
    let mut max_joint_drift = 0.0f64;
    for _ in 0..1000 {
        let r = s.plant.sense();
        for a in 0..2 {
            assert_eq!(r.pads[a].n_points, 0, "pad {a} touches the box at t = {}", r.t);
            assert_eq!(r.pads[a].normal_force, 0.0);
            max_joint_drift = max_joint_drift.max((r.q[a] - q[a]).amax());
        }
        let cmd = gravity_torques(&s.model, &r);
        s.plant.step(&cmd);
    }
    let r = s.plant.sense();
    assert!((r.t - 1.0).abs() < 1e-9);
    let drift = (r.box_pose.p - p0.p).norm();
    let rot = (r.box_pose.r - p0.r).abs().max();
    println!(
        "after 1 s: box drift {drift:.2e} m (z {:.2e}), rotation {rot:.2e}, speed {:.2e} m/s; \
         arm joint drift under gravity compensation {max_joint_drift:.2e} rad",
        r.box_pose.p.z - p0.p.z,
        r.box_linvel.norm()
    );
    assert!(drift < 5e-4, "box drift {drift:.3e} m");
    assert!(rot < 1e-3, "box rotation {rot:.3e}");
    assert!(r.box_linvel.norm() < 1e-3);
    // The platform carries the box's weight.
    let support = s.plant.debug_box_support_force();
    let weight = s.cfg.box_mass * -s.cfg.gravity_z;
    println!("platform support force {support:?} (weight {weight:.4} N)");
    assert!((support.z - weight).abs() < 1e-3 * weight, "{support:?}");
    assert!(support.xy().norm() < 1e-3 * weight);
}

// ---------------------------------------------------------------------------------------------
// 4. Contact sensing
// ---------------------------------------------------------------------------------------------

/// Both pads are placed 3 mm from the box faces and moved towards the box at 0.1 m/s, with
/// gravity-compensation torques: they hit the box and the reports must describe it.
#[test]
fn pad_contact_report() {
    let mut s = setup(SceneConfig::default());
    let (q, dq, normals) = pads_near_box(&s, 0.003, 0.1);
    s.plant.set_state(&q, &dq);
    let side = s.cfg.pad_side;
    let skin = s.cfg.contact_skin;
    let mut first_contact = None;
    let mut checked = 0;
    for k in 0..200 {
        let r = s.plant.sense();
        for a in 0..2 {
            let p = &r.pads[a];
            if p.n_points == 0 {
                assert_eq!(p.normal_force, 0.0);
                continue;
            }
            first_contact.get_or_insert(k);
            checked += 1;
            assert!(p.normal_force > 0.0);
            assert!(p.listed_points().len() >= 1);
            let sum: f64 = p.point_normal_forces[..p.listed_points().len()].iter().sum();
            assert!((sum - p.normal_force).abs() <= 1e-9 * p.normal_force.max(1.0));
            for (pt, f) in p.listed_points().iter().zip(p.point_normal_forces.iter()) {
                assert!(*f > 0.0);
                assert!(pt.z.abs() < 1e-6, "point off the pad face: {pt:?}");
                assert!(pt.x.abs() <= 0.5 * side + skin + 1e-9, "{pt:?}");
                assert!(pt.y.abs() <= 0.5 * side + skin + 1e-9, "{pt:?}");
            }
            // The box pushes the pad back, against the pad's outward normal.
            let fn_ = p.force_world.dot(&normals[a]);
            assert!(fn_ < 0.0, "{:?}", p.force_world);
            assert!(
                (fn_ + p.normal_force).abs() < 1e-6 * p.normal_force.max(1.0),
                "normal part {fn_} vs {}",
                p.normal_force
            );
            let tangential = p.force_world - normals[a] * fn_;
            assert!((tangential.norm() - p.tangential_force).abs() < 1e-6 * p.normal_force.max(1.0));
            assert!(p.tangential_force <= s.cfg.friction * p.normal_force * (1.0 + 1e-6) + 1e-9);
        }
        let cmd = gravity_torques(&s.model, &r);
        s.plant.step(&cmd);
    }
    let r = s.plant.sense();
    let k = first_contact.expect("the pads hit the box");
    println!(
        "first contact at step {k}; final: pad forces {:?} / {:?}, normal {:.3} / {:.3} N, \
         tangential {:.3} / {:.3} N, points {} / {}",
        r.pads[0].force_world,
        r.pads[1].force_world,
        r.pads[0].normal_force,
        r.pads[1].normal_force,
        r.pads[0].tangential_force,
        r.pads[1].tangential_force,
        r.pads[0].n_points,
        r.pads[1].n_points
    );
    assert!(k <= 40, "gap 3 mm at 0.1 m/s: contact within ~30 ms (step {k})");
    assert!(checked > 10);
}

/// The tangential read-out has the right sign: a horizontal push on the box resting on the
/// platform is balanced by the friction the platform exerts on the box.
#[test]
fn friction_readout_balances_a_push() {
    let mut s = setup(SceneConfig {
        gravity_z: -9.81,
        ..SceneConfig::default()
    });
    s.plant.set_state(&q0(&s.cfg), &[VecJ::zeros(); 2]);
    let weight = s.cfg.box_mass * 9.81;
    let push = Vector3::new(0.3, -0.2, 0.0) * weight; // |push| < μ·weight = 0.8·weight
    s.plant.debug_push_box(push);
    for _ in 0..300 {
        let r = s.plant.sense();
        let cmd = gravity_torques(&s.model, &r);
        s.plant.step(&cmd);
    }
    let r = s.plant.sense();
    let f = s.plant.debug_box_support_force();
    println!("push {push:?} → platform force {f:?}; box speed {:.2e}", r.box_linvel.norm());
    assert!(r.box_linvel.norm() < 1e-3, "the box sticks");
    assert!((f.x + push.x).abs() < 1e-3 * weight && (f.y + push.y).abs() < 1e-3 * weight, "{f:?}");
    assert!((f.z - weight).abs() < 1e-3 * weight, "{f:?}");
}

// ---------------------------------------------------------------------------------------------
// 5. Energy
// ---------------------------------------------------------------------------------------------

/// Free swinging (τ = 0, gravity, no damping, no box) from q0 with a joint velocity:
/// the model's total energy on the sensed states stays within a bound over 2 s.
#[test]
fn free_swing_keeps_energy() {
    let mut s = setup(SceneConfig {
        box_present: false,
        ..SceneConfig::default()
    });
    let q = q0(&s.cfg);
    let dq = [VecJ::from_fn(|i, _| 0.5 * (-1.0f64).powi(i as i32)), VecJ::zeros()];
    s.plant.set_state(&q, &dq);
    let energy = |s: &Setup, r: &SensorReading, a: usize| {
        let mut d = ArmData::default();
        s.model.arms[a].forward_kinematics(&mut d, &r.q[a]);
        s.model.arms[a].energy(&d, &r.dq[a])
    };
    let r0 = s.plant.sense();
    let e0 = [energy(&s, &r0, 0), energy(&s, &r0, 1)];
    let mut max_dev = [0.0f64; 2];
    let mut kin_max = 0.0f64;
    for _ in 0..2000 {
        s.plant.step(&TorqueCommand::default());
        let r = s.plant.sense();
        for a in 0..2 {
            max_dev[a] = max_dev[a].max((energy(&s, &r, a) - e0[a]).abs());
        }
        let mut d = ArmData::default();
        s.model.arms[1].forward_kinematics(&mut d, &r.q[1]);
        let mut m = MatJ::zeros();
        s.model.arms[1].crba(&d, &mut m);
        kin_max = kin_max.max(0.5 * r.dq[1].dot(&(m * r.dq[1])));
    }
    let r = s.plant.sense();
    let drift = [energy(&s, &r, 0) - e0[0], energy(&s, &r, 1) - e0[1]];
    println!(
        "energy over 2 s: arm 0 (q̇0 = ±0.5 rad/s) E0 {:.4} J, final drift {:.3e} J, max |ΔE| {:.3e} J; \
         arm 1 (from rest) final drift {:.3e} J, max |ΔE| {:.3e} J, max kinetic {kin_max:.3} J",
        e0[0], drift[0], max_dev[0], drift[1], max_dev[1]
    );
    for a in 0..2 {
        assert!(max_dev[a] < 0.05, "arm {a}: energy deviation {:.3e} J", max_dev[a]);
    }
}

// ---------------------------------------------------------------------------------------------
// 6. Determinism
// ---------------------------------------------------------------------------------------------

fn contact_run(s: &mut Setup, q: &[VecJ; 2], dq: &[VecJ; 2]) -> (Vec<Vec<u64>>, usize) {
    s.plant.set_state(q, dq);
    let mut out = Vec::new();
    let mut contacts = 0;
    for _ in 0..150 {
        let r = s.plant.sense();
        out.push(bits(&r));
        contacts += r.pads.iter().filter(|p| p.n_points > 0).count();
        let mut cmd = gravity_torques(&s.model, &r);
        cmd.tau[0][3] += 2.0;
        s.plant.step(&cmd);
    }
    out.push(bits(&s.plant.sense()));
    (out, contacts)
}

#[test]
fn runs_are_bit_identical() {
    let mut s1 = setup(SceneConfig::default());
    let (q, dq, _) = pads_near_box(&s1, 0.003, 0.2);
    let (run1, contacts) = contact_run(&mut s1, &q, &dq);
    assert!(contacts > 50, "the runs include contacts ({contacts})");
    let mut s2 = setup(SceneConfig::default());
    let (run2, _) = contact_run(&mut s2, &q, &dq);
    assert!(run1 == run2, "two plants differ");
    // A reset plant repeats itself too.
    let (run3, _) = contact_run(&mut s1, &q, &dq);
    assert!(run1 == run3, "the run after set_state differs");
}

// ---------------------------------------------------------------------------------------------
// Step cost (ignored; run with `cargo test --release --test plant -- --ignored --nocapture`)
// ---------------------------------------------------------------------------------------------

#[test]
#[ignore]
fn step_cost() {
    for iters in [4, 1] {
        let cfg = SceneConfig {
            solver_iterations: iters,
            ..SceneConfig::default()
        };
        let mut s = setup(cfg);
        s.plant.set_state(&q0(&s.cfg), &[VecJ::zeros(); 2]);
        let mut times = Vec::with_capacity(3000);
        for _ in 0..3000 {
            let r = s.plant.sense();
            let cmd = gravity_torques(&s.model, &r);
            let t = std::time::Instant::now();
            s.plant.step(&cmd);
            times.push(t.elapsed().as_secs_f64());
        }
        let mut sense_times = Vec::with_capacity(1000);
        for _ in 0..1000 {
            let t = std::time::Instant::now();
            let r = s.plant.sense();
            sense_times.push(t.elapsed().as_secs_f64());
            std::hint::black_box(r);
        }
        times.sort_by(f64::total_cmp);
        sense_times.sort_by(f64::total_cmp);
        println!(
            "solver_iterations {iters}: step median {:.1} µs (p90 {:.1} µs), sense median {:.2} µs",
            times[times.len() / 2] * 1e6,
            times[times.len() * 9 / 10] * 1e6,
            sense_times[sense_times.len() / 2] * 1e6
        );
    }
}
