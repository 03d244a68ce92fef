//! Tests of the rapier plant (`src/plant`) against the controller's own model.
//!
//! Default scene (dt = 1 ms, 4 solver iterations) unless stated; each test's comment gives
//! the number it reached and why its bound is what it is (the tests that read the rapier world
//! itself — 1, 3 and the push of 4 — are the plant's unit tests, `src/plant/tests.rs`):
//! 1. FK agreement: link and pad-collider poses = the model's FK to ~1e-15, also after steps.
//! 2. Actuation: realised q̈ vs M⁻¹(τ − h): round-off with 1 solver iteration; with 4, ≤ 1e-4
//!    (one joint, from rest), 5e-4 (all joints, gravity, from rest), 3e-3 (moving, against
//!    the start state; 3e-4 against the start/end mean).
//! 3. The box resting on the platform for 1 s drifts 5e-5 m (contact settling); the platform
//!    carries its weight; arms holding q0 never touch it.
//! 4. Contact sensing: pads hitting and then squeezing the box report points on the pad face,
//!    consistent normal/tangential/total forces and the applied squeeze force (20 N → 20.000 N:
//!    force = impulse / dt); with and without contact skin. The box–platform read-out balances
//!    a horizontal push (friction sign) and the weight.
//! 5. Energy of free-swinging arms over 2 s: max |ΔE| 0.87 J (4 iterations), first order in the
//!    substep.
//! 6. Determinism: identical runs, and a run after a reset, are bit-identical.
//! 7. The vendored rapier's skipped step-start kinematics (vendor/patches/2-forward-kinematics-skip.patch)
//!    still sees a user's displacement between steps: bit for bit a world built at that state
//!    (fails when the skip ignores its inputs).
//!
//! Step cost: `cargo test --release --test plant -- --ignored --nocapture step_cost`.

// Joint/arm indices read more clearly than zipped iterators in this kinematics code.
#![allow(clippy::needless_range_loop)]

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use refspread::interface::{PadContact, SensorReading, TorqueCommand};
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
    [
        VecJ::from(cfg.mounting.q0[0]),
        VecJ::from(cfg.mounting.q0[1]),
    ]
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
        let target = Pose::new(
            r_t,
            Vector3::new(0.0, side * (half_y + gap), s.cfg.box_center.z),
        );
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
// 2. Actuation: realised q̈ vs the model's forward dynamics
// ---------------------------------------------------------------------------------------------

/// Worst relative error, per joint, of the q̈ realised by one step with a single joint torque
/// (10 % of the joint's limit), from rest at q0, gravity off, against M⁻¹τ.
fn single_joint_errors(solver_iterations: usize) -> [[f64; NJ]; 2] {
    let mut s = setup(SceneConfig {
        box_present: false,
        gravity_z: 0.0,
        solver_iterations,
        free_solver_iterations: solver_iterations,
        ..SceneConfig::default()
    });
    let q = q0(&s.cfg);
    let mut out = [[0.0; NJ]; 2];
    for a in 0..2 {
        let d = arm_data(&s.model.arms[a], &q[a], &VecJ::zeros());
        for i in 0..NJ {
            let mut cmd = TorqueCommand::default();
            cmd.tau[a][i] = 0.1 * s.model.arms[a].max_torque[i];
            s.plant.set_state(&q, &[VecJ::zeros(); 2]);
            s.plant.step(&cmd);
            let acc = s.plant.last_joint_acceleration();
            out[a][i] = rel_err(&acc[a], &solve_m(&d.mass_matrix, &cmd.tau[a]));
            // The other arm is untouched.
            assert!(acc[1 - a].norm() < 1e-12, "{}", acc[1 - a].norm());
        }
    }
    out
}

/// One joint torque at a time, no gravity, at rest: q̈ = M⁻¹ τ.
///
/// Reached: with 1 solver iteration (a single substep) the error is round-off, ≤ 3e-13: the
/// torque pairs map exactly onto the joints and the plant's mass matrix is the model's. With
/// 4 substeps, 5e-6 … 1.0e-4 per joint (joint 5, the lightest, is the worst): the later
/// substeps see the arm already moving (q̇ ~ q̈ dt, M(q) changed by ~q̈ dt²), so the error is
/// O(dt²) — it drops 4× when dt is halved (2.6e-5 at 0.5 ms, 6.5e-6 at 0.25 ms for joint 5).
#[test]
fn single_joint_torque_gives_model_acceleration() {
    for (iters, bound) in [(1, 1e-11), (4, 5e-4)] {
        let errs = single_joint_errors(iters);
        for (a, e) in errs.iter().enumerate() {
            println!(
                "{iters} iteration(s), arm {a}: single-joint relative q̈ error per joint: {:?}",
                e.map(|e| format!("{e:.1e}"))
            );
            let worst = e.iter().cloned().fold(0.0, f64::max);
            assert!(
                worst < bound,
                "{iters} iterations: worst relative error {worst:.3e}"
            );
        }
    }
}

/// All torques (random, up to 20 % of the limits), gravity on, at random configurations:
/// from rest against M⁻¹(τ − G), and from a moving state (q̇ uniform in ±1 rad/s) against
/// M⁻¹(τ − h) at the start state and against the mean of the start- and end-state values.
/// Returns the three worst relative errors.
fn full_torque_errors(solver_iterations: usize) -> (f64, f64, f64) {
    let mut s = setup(SceneConfig {
        box_present: false,
        solver_iterations,
        free_solver_iterations: solver_iterations,
        ..SceneConfig::default()
    });
    let mut rng = Rng(0x5eed_0002);
    let (mut worst_rest, mut worst_moving, mut worst_moving_avg) = (0.0f64, 0.0f64, 0.0f64);
    for _ in 0..10 {
        let q = [
            random_q(&mut rng, &s.model.arms[0]),
            random_q(&mut rng, &s.model.arms[1]),
        ];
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
    (worst_rest, worst_moving, worst_moving_avg)
}

/// Reached: from rest, round-off (2.7e-13) with 1 iteration and 5.3e-4 with 4 (the O(dt²)
/// effect of the single-joint test, larger torques). Moving: 3.2e-3 against the model at the
/// start state, with 1 or 4 iterations — q̈ itself changes over the 1 ms step by O(dt)
/// (h(q, q̇) and M(q) drift), and rapier's semi-implicit Coriolis/gyroscopic mass-matrix
/// correction, (M + dt·∂(Cq̇)/∂q̇)⁻¹, is O(dt q̇) too — and 2.6e-4 (4 iterations; 1.0e-3 with
/// 1) against the mean of the start and end states, which cancels most of the first-order part.
#[test]
fn full_torque_gives_model_acceleration() {
    for (iters, b_rest, b_moving, b_avg) in [(1, 1e-11, 1e-2, 1e-2), (4, 2e-3, 1e-2, 1e-3)] {
        let (rest, moving, avg) = full_torque_errors(iters);
        println!(
            "{iters} iteration(s): relative q̈ error from rest {rest:.2e}; moving {moving:.2e} \
             (vs start-state model), {avg:.2e} (vs start/end mean)"
        );
        assert!(rest < b_rest, "{iters} iterations, rest: {rest:.3e}");
        assert!(
            moving < b_moving,
            "{iters} iterations, moving: {moving:.3e}"
        );
        assert!(avg < b_avg, "{iters} iterations, moving vs mean: {avg:.3e}");
    }
}

// ---------------------------------------------------------------------------------------------
// 4. Contact sensing
// ---------------------------------------------------------------------------------------------

/// Both pads are placed 3 mm from the box faces and moved towards the box at 0.1 m/s, with
/// gravity-compensation torques: they hit the box and the reports must describe it.
#[test]
fn pad_contact_report() {
    pad_contact_report_with_skin(0.0);
}

/// The same with a 2 mm contact skin on the pads and the box: the contact starts earlier and
/// the reported points stay on the pad face (the manifold points ignore the skin).
#[test]
fn pad_contact_report_with_contact_margin() {
    pad_contact_report_with_skin(0.002);
}

/// Checks one pad report: points on the pad face, forces consistent with each other.
fn check_pad_report(p: &PadContact, normal: &Vector3<f64>, cfg: &SceneConfig, what: &str) {
    if p.n_points == 0 {
        assert_eq!(p.normal_force, 0.0, "{what}");
        assert_eq!(p.force_world, Vector3::zeros(), "{what}");
        return;
    }
    let side = cfg.pad_side;
    let skin = cfg.contact_margin;
    assert!(p.normal_force > 0.0, "{what}");
    let listed = p.listed_points().len();
    assert!(listed >= 1, "{what}");
    let sum: f64 = p.point_normal_forces[..listed].iter().sum();
    assert!(
        (sum - p.normal_force).abs() <= 1e-9 * p.normal_force.max(1.0),
        "{what}"
    );
    for (pt, f) in p.listed_points().iter().zip(p.point_normal_forces.iter()) {
        assert!(*f > 0.0, "{what}");
        assert!(pt.z.abs() < 1e-6, "{what}: point off the pad face: {pt:?}");
        assert!(pt.x.abs() <= 0.5 * side + skin + 1e-9, "{what}: {pt:?}");
        assert!(pt.y.abs() <= 0.5 * side + skin + 1e-9, "{what}: {pt:?}");
    }
    // The box pushes the pad back, against the pad's outward normal.
    let fn_ = p.force_world.dot(normal);
    assert!(fn_ < 0.0, "{what}: {:?}", p.force_world);
    // The force is N along the (single) manifold normal plus a tangential part orthogonal to
    // it: |F|² = N² + T² exactly. The manifold normal is the box face's, parallel to the pad
    // normal up to the pad's tilt against the face (≲ 2e-3 rad in these runs).
    let f2 = p.normal_force.powi(2) + p.tangential_force.powi(2);
    assert!(
        (p.force_world.norm_squared() - f2).abs() < 1e-9 * f2,
        "{what}: |F|² {} vs N² + T² {f2}",
        p.force_world.norm_squared()
    );
    assert!(
        (fn_ + p.normal_force).abs() < 1e-2 * p.normal_force,
        "{what}: normal part {fn_} vs {}",
        p.normal_force
    );
    assert!(
        p.tangential_force <= cfg.friction * p.normal_force * (1.0 + 1e-6) + 1e-9,
        "{what}: friction cone"
    );
}

/// Gravity compensation + a force `push` along each pad's outward normal (Jᵀf at the pad
/// centre) + joint damping.
fn pressing_torques(model: &Model, r: &SensorReading, push: f64, damping: f64) -> TorqueCommand {
    let mut cmd = gravity_torques(model, r);
    for a in 0..2 {
        let arm = &model.arms[a];
        let mut d = ArmData::default();
        arm.forward_kinematics(&mut d, &r.q[a]);
        let pad = arm.pad_pose(&d);
        let mut j = Jac::zeros();
        arm.point_jacobian(&d, PAD_LINK, &pad.p, &mut j);
        let n = pad.r.column(2) * push;
        let f = nalgebra::Vector6::new(n.x, n.y, n.z, 0.0, 0.0, 0.0);
        cmd.tau[a] += j.transpose() * f - r.dq[a] * damping;
    }
    cmd
}

fn pad_contact_report_with_skin(skin: f64) {
    let mut s = setup(SceneConfig {
        contact_margin: skin,
        ..SceneConfig::default()
    });
    let (q, dq, normals) = pads_near_box(&s, 0.003, 0.1);
    s.plant.set_state(&q, &dq);
    // Impact: gravity compensation only.
    let mut first_contact = None;
    let mut checked = 0;
    for k in 0..100 {
        let r = s.plant.sense();
        for a in 0..2 {
            if r.pads[a].n_points > 0 {
                first_contact.get_or_insert(k);
                checked += 1;
            }
            check_pad_report(
                &r.pads[a],
                &normals[a],
                &s.cfg,
                &format!("impact step {k} pad {a}"),
            );
        }
        let cmd = gravity_torques(&s.model, &r);
        s.plant.step(&cmd);
    }
    let k = first_contact.expect("the pads hit the box");
    assert!(
        k <= 40,
        "gap 3 mm at 0.1 m/s: contact within ~30 ms (step {k})"
    );
    assert!(checked > 10);
    // Squeeze: each arm pushes its pad with `push` newtons along the pad normal; at rest the
    // reported normal force must be that push (force = impulse / dt).
    let push = 20.0;
    let mut mean = [0.0; 2];
    let n_avg = 200;
    for k in 0..1000 {
        let r = s.plant.sense();
        for a in 0..2 {
            check_pad_report(
                &r.pads[a],
                &normals[a],
                &s.cfg,
                &format!("squeeze step {k} pad {a}"),
            );
            if k >= 1000 - n_avg {
                mean[a] += r.pads[a].normal_force / n_avg as f64;
            }
        }
        let cmd = pressing_torques(&s.model, &r, push, 2.0);
        s.plant.step(&cmd);
    }
    let r = s.plant.sense();
    println!(
        "skin {skin}: first contact at step {k}; squeezing with {push} N: mean normal force \
         {:.4} / {:.4} N, final force {:?} / {:?}, tangential {:.3} / {:.3} N, points {} / {}, \
         box moved {:.2e} m",
        mean[0],
        mean[1],
        r.pads[0].force_world,
        r.pads[1].force_world,
        r.pads[0].tangential_force,
        r.pads[1].tangential_force,
        r.pads[0].n_points,
        r.pads[1].n_points,
        (r.box_pose.p - s.cfg.box_pose().p).norm()
    );
    for a in 0..2 {
        assert!(r.pads[a].n_points >= 1);
        assert!(
            (mean[a] - push).abs() < 0.02 * push,
            "pad {a}: {} N",
            mean[a]
        );
    }
}

// ---------------------------------------------------------------------------------------------
// 5. Energy
// ---------------------------------------------------------------------------------------------

/// Free swing over 2 s (τ = 0, gravity, no damping, no box): arm 0 from q0 with q̇ = ±0.5
/// rad/s, arm 1 falling from rest at q0. Returns, per arm, the largest |E(t) − E(0)| of the
/// model's energy on the sensed states, the final E(2 s) − E(0), and the largest kinetic energy.
fn free_swing_energy(solver_iterations: usize) -> [(f64, f64, f64); 2] {
    let mut s = setup(SceneConfig {
        box_present: false,
        solver_iterations,
        free_solver_iterations: solver_iterations,
        ..SceneConfig::default()
    });
    let q = q0(&s.cfg);
    let dq = [
        VecJ::from_fn(|i, _| 0.5 * (-1.0f64).powi(i as i32)),
        VecJ::zeros(),
    ];
    s.plant.set_state(&q, &dq);
    let energies = |s: &Setup, r: &SensorReading| {
        let mut out = [(0.0, 0.0); 2];
        for (a, o) in out.iter_mut().enumerate() {
            let arm = &s.model.arms[a];
            let mut d = ArmData::default();
            arm.forward_kinematics(&mut d, &r.q[a]);
            let mut m = MatJ::zeros();
            arm.crba(&d, &mut m);
            *o = (arm.energy(&d, &r.dq[a]), 0.5 * r.dq[a].dot(&(m * r.dq[a])));
        }
        out
    };
    let e0 = energies(&s, &s.plant.sense());
    let mut out = [(0.0f64, 0.0f64, 0.0f64); 2];
    for _ in 0..2000 {
        s.plant.step(&TorqueCommand::default());
        let e = energies(&s, &s.plant.sense());
        for a in 0..2 {
            let de = e[a].0 - e0[a].0;
            out[a] = (out[a].0.max(de.abs()), de, out[a].2.max(e[a].1));
        }
    }
    out
}

/// Energy of a free-swinging arm.
///
/// Reached (dt = 1 ms): with 4 solver iterations max |ΔE| = 0.87 J (arm 0, E0 = 126 J, kinetic
/// up to 31 J) and 0.49 J (arm 1, kinetic up to 30 J), both slowly dissipative (final ΔE
/// −0.78 J / −0.35 J); with 16 iterations 0.16 J / 0.13 J. The error is first order in the
/// substep (1, 2, 4, 8, 16 iterations: 5.2, 2.6, 0.87, 0.30, 0.16 J for arm 0): rapier's
/// symplectic-Euler substeps with a semi-implicit Coriolis/gyroscopic mass-matrix correction,
/// not a modelling mismatch (the accelerations agree to 1e-5, test 2). Bounds: 1.5 J at 4
/// iterations (rapier's default 0.1 joint damping, left in, dissipates 15 J here) and a ≥ 2.5× smaller error at 16 iterations (convergence).
#[test]
fn free_swing_keeps_energy() {
    let e4 = free_swing_energy(4);
    let e16 = free_swing_energy(16);
    for (name, e) in [("4 iterations", &e4), ("16 iterations", &e16)] {
        println!(
            "energy over 2 s, {name}: arm 0 max |ΔE| {:.3e} J, final ΔE {:.3e} J, max kinetic \
             {:.2} J; arm 1 max |ΔE| {:.3e} J, final ΔE {:.3e} J, max kinetic {:.2} J",
            e[0].0, e[0].1, e[0].2, e[1].0, e[1].1, e[1].2
        );
    }
    for a in 0..2 {
        assert!(e4[a].2 > 10.0, "the arm swings");
        assert!(e4[a].0 < 1.5, "arm {a}: energy deviation {:.3e} J", e4[a].0);
        assert!(
            e16[a].0 < e4[a].0 / 2.5,
            "arm {a}: no convergence in the substep"
        );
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
fn plant_is_send() {
    fn assert_send<T: Send>() {}
    assert_send::<Plant>();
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

/// Median of timed closures.
fn median_us(times: &mut [f64]) -> (f64, f64) {
    times.sort_by(f64::total_cmp);
    (
        times[times.len() / 2] * 1e6,
        times[times.len() * 9 / 10] * 1e6,
    )
}

#[test]
#[ignore]
fn step_cost() {
    for iters in [4, 1] {
        let cfg = SceneConfig {
            solver_iterations: iters,
            free_solver_iterations: iters,
            ..SceneConfig::default()
        };
        let mut s = setup(cfg);
        // Box resting on the platform, arms holding q0.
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
        // Both pads squeezing the box.
        let (q, dq, _) = pads_near_box(&s, 0.003, 0.1);
        s.plant.set_state(&q, &dq);
        let mut squeeze = Vec::with_capacity(2000);
        for k in 0..2500 {
            let r = s.plant.sense();
            let cmd = pressing_torques(&s.model, &r, 20.0, 2.0);
            let t = std::time::Instant::now();
            s.plant.step(&cmd);
            if k >= 500 {
                squeeze.push(t.elapsed().as_secs_f64());
            }
        }
        let mut reset_times = Vec::with_capacity(100);
        for _ in 0..100 {
            s.plant.step(&TorqueCommand::default());
            let t = std::time::Instant::now();
            s.plant.set_state(&q, &dq);
            reset_times.push(t.elapsed().as_secs_f64());
        }
        let (mr, _) = median_us(&mut reset_times);
        let (m, p90) = median_us(&mut times);
        let (ms, _) = median_us(&mut sense_times);
        let (mq, q90) = median_us(&mut squeeze);
        println!(
            "solver_iterations {iters}: step median {m:.1} µs (p90 {p90:.1}) resting, \
             {mq:.1} µs (p90 {q90:.1}) squeezing; sense median {ms:.2} µs; set_state after a \
             step (world rebuild) {mr:.0} µs"
        );
    }
}

/// The free-flight substep count is used exactly while both pads are farther than
/// `CONTACT_MARGIN` (AABB test) from the box, and the contact-phase count otherwise.
#[test]
fn substeps_follow_the_pads_distance_to_the_box() {
    use refspread::plant::{StepCounts, CONTACT_MARGIN};
    let mut s = setup(SceneConfig::default());
    assert_eq!(s.cfg.solver_iterations, 4);
    assert_eq!(s.cfg.free_solver_iterations, 1);
    assert_eq!(s.cfg.hold_solver_iterations, 2);
    // at q0 the pads are ~0.1 m from the box faces
    let q = q0(&s.cfg);
    s.plant.set_state(&q, &[VecJ::zeros(); 2]);
    assert!(!s.plant.pads_near_box());
    for _ in 0..10 {
        let cmd = gravity_torques(&s.model, &s.plant.sense());
        s.plant.step(&cmd);
    }
    let counts = |c: StepCounts| (c.contact, c.hold, c.free);
    assert_eq!(counts(s.plant.step_counts()), (0, 0, 10));
    // pads at rest just outside / inside the margin (the pad AABB is the pad's box here: the
    // pads are axis-aligned at the thesis pose)
    for (gap, near) in [(2.0 * CONTACT_MARGIN, false), (0.5 * CONTACT_MARGIN, true)] {
        let (q, _, _) = pads_near_box(&s, gap, 0.0);
        s.plant.set_state(&q, &[VecJ::zeros(); 2]);
        assert_eq!(s.plant.pads_near_box(), near, "gap {gap}");
        assert_eq!(
            counts(s.plant.step_counts()),
            (0, 0, 0),
            "set_state resets the counts"
        );
        let cmd = gravity_torques(&s.model, &s.plant.sense());
        s.plant.step(&cmd);
        assert_eq!(
            counts(s.plant.step_counts()),
            if near { (1, 0, 0) } else { (0, 0, 1) }
        );
    }
    // pads pressed onto the box faces: the held-grasp count after `hold_after` of contact
    let (q, dq, _) = pads_near_box(&s, 0.002, 0.05);
    s.plant.set_state(&q, &dq);
    let hold_steps = (s.cfg.hold_after / s.cfg.dt).round() as u64;
    for _ in 0..hold_steps + 100 {
        let r = s.plant.sense();
        let cmd = pressing_torques(&s.model, &r, 20.0, 5.0);
        s.plant.step(&cmd);
    }
    let c = s.plant.step_counts();
    println!("pressing: {c:?}");
    assert!(c.hold > 0 && c.hold <= 100, "{c:?}");
    assert_eq!(c.free, 0, "{c:?}");
    // without a box every step is free flight
    let mut nb = setup(SceneConfig {
        box_present: false,
        ..SceneConfig::default()
    });
    let (q, _, _) = pads_near_box(&nb, 0.0, 0.0);
    nb.plant.set_state(&q, &[VecJ::zeros(); 2]);
    assert!(!nb.plant.pads_near_box());
}

/// A two-link pendulum in a bare rapier world (no colliders), built at joint coordinates `q`
/// at rest, with rapier's default joint damping/armature/friction zeroed as in the plant.
fn pendulum(
    q: [f64; 2],
) -> (
    rapier3d_f64::prelude::PhysicsWorld,
    rapier3d_f64::prelude::MultibodyJointHandle,
) {
    use rapier3d_f64::math::{Pose as RPose, Vector as RVec};
    use rapier3d_f64::prelude::*;
    let mut w = PhysicsWorld::new();
    w.gravity = RVec::new(0.0, 0.0, -9.81);
    let mut parent = w.insert_body(RigidBodyBuilder::fixed());
    let mut root = None;
    for i in 0..2 {
        let body = RigidBodyBuilder::dynamic()
            .additional_mass_properties(MassProperties::new(
                RVec::new(0.0, 0.2, 0.05),
                1.0 + i as f64,
                RVec::new(0.01, 0.02, 0.03),
            ))
            .can_sleep(false);
        let child = w.insert_body(body);
        let data = GenericJointBuilder::new(JointAxesMask::LOCKED_REVOLUTE_AXES)
            .local_frame1(RPose::from_translation(RVec::new(0.0, 0.4 * i as f64, 0.0)))
            .contacts_enabled(false)
            .build();
        let h = w
            .multibody_joints
            .insert(parent, child, data, true)
            .unwrap();
        root.get_or_insert(h);
        parent = child;
    }
    let root = root.unwrap();
    let (mb, _) = w.multibody_joints.get_mut(root).unwrap();
    mb.forward_kinematics(&w.bodies, true);
    mb.damping_mut().fill(0.0);
    mb.armature_mut().fill(0.0);
    mb.frictions_mut().fill(0.0);
    mb.apply_displacements(&q);
    mb.forward_kinematics(&w.bodies, false);
    mb.update_rigid_bodies(&mut w.bodies, true);
    (w, root)
}

/// The generalized velocity and the last link's pose after one more step.
fn pendulum_step(
    w: &mut rapier3d_f64::prelude::PhysicsWorld,
    root: rapier3d_f64::prelude::MultibodyJointHandle,
) -> Vec<u64> {
    w.step();
    let (mb, _) = w.multibody_joints.get(root).unwrap();
    let last = w.bodies[mb.link(2).unwrap().rigid_body_handle()].position();
    let (p, r) = (last.translation, last.rotation);
    mb.generalized_velocity()
        .iter()
        .chain(&[p.x, p.y, p.z, r.x, r.y, r.z, r.w])
        .map(|x| x.to_bits())
        .collect()
}

/// The vendored rapier skips a step's first forward-kinematics pass when none of its inputs
/// changed since the last pass (vendor/patches/2-forward-kinematics-skip.patch). A user change in
/// between must still be seen: a pendulum stepped, then displaced and stopped by hand (no
/// forward kinematics called) and stepped again moves bit for bit as one built at that state.
#[test]
fn rapier_sees_a_user_displacement_between_steps() {
    let target = [0.3, -0.2];
    let (mut fresh, h) = pendulum(target);
    let want = pendulum_step(&mut fresh, h);

    let (mut w, h) = pendulum([0.0, 0.0]);
    pendulum_step(&mut w, h);
    let (mb, _) = w.multibody_joints.get_mut(h).unwrap();
    let moved = (1..3).all(|l| mb.link(l).unwrap().joint().coords()[3] != 0.0);
    assert!(moved, "the first step moved both joints");
    let mut links = Vec::new();
    for l in 1..3 {
        // a fresh joint (zero coordinate), then a displacement of exactly the target
        let link = mb.link_mut(l).unwrap();
        link.joint = rapier3d_f64::prelude::MultibodyJoint::new(link.joint.data, false);
        links.push(link.rigid_body_handle());
    }
    mb.apply_displacements(&target);
    mb.generalized_velocity_mut().fill(0.0);
    for b in links {
        let body = &mut w.bodies[b];
        body.set_linvel(Default::default(), false);
        body.set_angvel(Default::default(), false);
    }
    let got = pendulum_step(&mut w, h);
    assert_eq!(
        got, want,
        "the step after a user displacement used stale kinematics"
    );
}
