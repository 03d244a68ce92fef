//! Model identities: mounting, FK, Jacobians and J̇q̇ vs finite differences, CRBA vs RNEA,
//! box body. (Model vs the rapier plant is in tests/plant.rs.)

use nalgebra::{Matrix3, Vector3, Vector6};
use refspread::model::spatial::{rotation_angle, skew};
use refspread::model::{
    ArmData, ArmModel, Jac, MatJ, Pose, VecJ, KUKA1, KUKA2, LINK4, NJ, PAD_LINK,
};
use refspread::scene::SceneConfig;

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
    fn vec(&mut self, scale: f64) -> VecJ {
        VecJ::from_fn(|_, _| self.next() * scale)
    }
}

fn model() -> refspread::model::Model {
    SceneConfig::default().model().unwrap()
}

#[test]
fn fk_at_q0_puts_pads_at_thesis_pose() {
    let cfg = SceneConfig::default();
    let m = cfg.model().unwrap();
    let want_p = [
        Vector3::new(0.0, 0.37, 0.63),
        Vector3::new(0.0, -0.37, 0.63),
    ];
    let want_r = [
        Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0),
        Matrix3::new(-1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0),
    ];
    for a in [KUKA1, KUKA2] {
        let mut d = ArmData::default();
        m.arms[a].forward_kinematics(&mut d, &VecJ::from(cfg.mounting.q0[a]));
        let pad = m.arms[a].pad_pose(&d);
        assert!((pad.p - want_p[a]).norm() < 1e-9, "arm {a}: {:?}", pad.p);
        assert!((pad.r - want_r[a]).norm() < 1e-9, "arm {a}: {:?}", pad.r);
    }
}

#[test]
fn mounting_matches_robot_model_notes() {
    // shared/robot-model.md: kuka1 base ≈ (−0.505, 0.144, 1.004), mirror-symmetric kuka2.
    let m = model();
    let b1 = m.arms[KUKA1].base;
    let b2 = m.arms[KUKA2].base;
    assert!(
        (b1.p - Vector3::new(-0.505, 0.144, 1.004)).norm() < 2e-3,
        "{:?}",
        b1.p
    );
    assert!(
        (b2.p - Vector3::new(-0.505, -0.144, 1.004)).norm() < 2e-3,
        "{:?}",
        b2.p
    );
    let r1 = Matrix3::new(
        0.8682, -0.4962, -0.0005, 0.0005, -0.0001, 1.0, -0.4962, -0.8682, 0.0002,
    );
    assert!((b1.r - r1).norm() < 2e-3, "{:?}", b1.r);
    // kuka2's base is kuka1's reflected in y = 0 with its x axis flipped
    let s = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, 1.0));
    let flip = Matrix3::from_diagonal(&Vector3::new(-1.0, 1.0, 1.0));
    assert!((b2.r - s * b1.r * flip).norm() < 1e-9);
    assert!((b2.p - s * b1.p).norm() < 1e-9);
}

fn fk_pose(arm: &ArmModel, q: &VecJ, link: usize, placement: &Pose) -> Pose {
    let mut d = ArmData::default();
    arm.forward_kinematics(&mut d, q);
    arm.frame_pose(&d, link, placement)
}

fn log_vee(r: &Matrix3<f64>) -> Vector3<f64> {
    let th = rotation_angle(r);
    let v = Vector3::new(
        r[(2, 1)] - r[(1, 2)],
        r[(0, 2)] - r[(2, 0)],
        r[(1, 0)] - r[(0, 1)],
    );
    if th < 1e-12 {
        0.5 * v
    } else {
        v * (th / (2.0 * th.sin()))
    }
}

#[test]
fn jacobians_match_finite_differences_of_fk() {
    let m = model();
    let mut rng = Rng(7);
    let frames = [
        (PAD_LINK, m.arms[0].pad),
        (
            LINK4,
            Pose::from_translation(Vector3::new(0.01, -0.02, 0.1)),
        ),
        (2, Pose::IDENTITY),
    ];
    for trial in 0..20 {
        let a = trial % 2;
        let arm = &m.arms[a];
        let q = rng.vec(1.5);
        let mut d = ArmData::default();
        arm.forward_kinematics(&mut d, &q);
        for (link, pl) in frames {
            let x = arm.frame_pose(&d, link, &pl);
            let mut j = Jac::zeros();
            arm.point_jacobian(&d, link, &x.p, &mut j);
            let h = 1e-6;
            for c in 0..NJ {
                let mut qp = q;
                qp[c] += h;
                let mut qm = q;
                qm[c] -= h;
                let xp = fk_pose(arm, &qp, link, &pl);
                let xm = fk_pose(arm, &qm, link, &pl);
                let dp = (xp.p - xm.p) / (2.0 * h);
                let dw = log_vee(&(xp.r * xm.r.transpose())) / (2.0 * h);
                let col = j.column(c);
                let err_lin = (Vector3::new(col[0], col[1], col[2]) - dp).norm();
                let err_ang = (Vector3::new(col[3], col[4], col[5]) - dw).norm();
                assert!(
                    err_lin < 1e-6 && err_ang < 1e-6,
                    "link {link} col {c}: {err_lin:e} {err_ang:e}"
                );
            }
        }
    }
}

#[test]
fn jdot_qdot_matches_finite_differences() {
    let m = model();
    let mut rng = Rng(11);
    for trial in 0..20 {
        let arm = &m.arms[trial % 2];
        let q = rng.vec(1.5);
        let dq = rng.vec(2.0);
        let pl = if trial % 3 == 0 {
            Pose::from_translation(Vector3::new(0.0, 0.05, 0.1))
        } else {
            arm.pad
        };
        let link = if trial % 3 == 0 { LINK4 } else { PAD_LINK };
        let mut d = ArmData::default();
        arm.forward_kinematics(&mut d, &q);
        arm.forward_velocity(&mut d, &dq);
        let p = arm.frame_pose(&d, link, &pl).p;
        let jdqd = arm.point_jdot_qdot(&d, link, &p);
        // d/dt (J(q(t)) q̇) with q(t) = q + t q̇, q̇ constant
        let h = 1e-6;
        let jv = |qq: &VecJ| {
            let mut dd = ArmData::default();
            arm.forward_kinematics(&mut dd, qq);
            let pp = arm.frame_pose(&dd, link, &pl).p;
            let mut j = Jac::zeros();
            arm.point_jacobian(&dd, link, &pp, &mut j);
            j * dq
        };
        let fd: Vector6<f64> = (jv(&(q + dq * h)) - jv(&(q - dq * h))) / (2.0 * h);
        assert!(
            (fd - jdqd).norm() < 1e-5,
            "trial {trial}: {:e}",
            (fd - jdqd).norm()
        );
        // the velocity pass agrees with J q̇
        let mut j = Jac::zeros();
        arm.point_jacobian(&d, link, &p, &mut j);
        assert!((arm.point_velocity(&d, link, &p) - j * dq).norm() < 1e-12);
    }
}

#[test]
fn mass_matrix_is_symmetric_positive_definite_and_matches_rnea() {
    let m = model();
    let mut rng = Rng(3);
    for trial in 0..30 {
        let arm = &m.arms[trial % 2];
        let q = rng.vec(2.0);
        let dq = rng.vec(2.0);
        let ddq = rng.vec(5.0);
        let mut d = ArmData::default();
        arm.update(&mut d, &q, &dq);
        let mm = d.mass_matrix;
        assert!((mm - mm.transpose()).norm() < 1e-14);
        let eig = mm.symmetric_eigenvalues();
        assert!(eig.min() > 1e-4, "min eigenvalue {}", eig.min());
        // RNEA(q, q̇, q̈) = M q̈ + h
        let tau = arm.rnea(&d, &dq, &ddq, true);
        assert!(
            (tau - (mm * ddq + d.nle)).norm() < 1e-10,
            "{:e}",
            (tau - (mm * ddq + d.nle)).norm()
        );
        // CRBA columns = RNEA(q, 0, e_i) without gravity
        for c in 0..NJ {
            let mut e = VecJ::zeros();
            e[c] = 1.0;
            let col = arm.rnea(&d, &VecJ::zeros(), &e, false);
            assert!((col - mm.column(c)).norm() < 1e-12);
        }
        // G = RNEA(q, 0, 0) and h(q, 0) = G
        assert!((d.gravity - arm.rnea(&d, &VecJ::zeros(), &VecJ::zeros(), true)).norm() < 1e-14);
    }
}

#[test]
fn coriolis_is_consistent_with_mass_matrix_derivative() {
    // Ṁ − 2C is skew ⇔ q̇ᵀ(Ṁ q̇ − 2 C q̇) = 0, with C q̇ = h − G.
    let m = model();
    let mut rng = Rng(5);
    for _ in 0..10 {
        let arm = &m.arms[0];
        let q = rng.vec(1.5);
        let dq = rng.vec(1.5);
        let mut d = ArmData::default();
        arm.update(&mut d, &q, &dq);
        let cdq = d.nle - d.gravity;
        let h = 1e-6;
        let mmat = |qq: &VecJ| {
            let mut dd = ArmData::default();
            arm.forward_kinematics(&mut dd, qq);
            let mut mm = MatJ::zeros();
            arm.crba(&dd, &mut mm);
            mm
        };
        let mdot = (mmat(&(q + dq * h)) - mmat(&(q - dq * h))) / (2.0 * h);
        let s = dq.dot(&(mdot * dq)) - 2.0 * dq.dot(&cdq);
        assert!(s.abs() < 1e-6, "{s:e}");
    }
}

#[test]
fn pad_mass_rescales_with_side() {
    let cfg = SceneConfig::default();
    let d20 = cfg.arm_description().unwrap();
    assert!((d20.pad.inertia.mass - 0.2 * 0.2 * 0.01 * 2700.0).abs() < 1e-9);
    let d10 = d20.with_pad_side(0.10).unwrap();
    assert!((d10.pad.inertia.mass - d20.pad.inertia.mass / 4.0).abs() < 1e-12);
    let l7 = d10.link7_with_pad();
    assert!((l7.mass - (0.3 + d10.pad.inertia.mass)).abs() < 1e-12);
    assert!(d20.with_pad_side(-0.1).is_err());
    assert!(d20.with_pad_side(f64::NAN).is_err());
}

#[test]
fn box_body_dynamics() {
    let m = model();
    let b = &m.box_body;
    let pose = Pose::new(
        refspread::model::spatial::axis_angle(&Vector3::new(0.0, 0.6, 0.8), 0.3),
        Vector3::new(0.0, 0.0, 0.8),
    );
    let mm = b.mass_matrix(&pose);
    assert!((mm - mm.transpose()).norm() < 1e-15);
    assert!((mm[(0, 0)] - 1.5).abs() < 1e-15);
    let w = Vector3::new(0.3, -0.2, 0.5);
    let h = b.bias(&pose, &w);
    assert!((h[2] - 1.5 * 9.81).abs() < 1e-12);
    // point Jacobian: velocity of a point on the box = v_c + ω × r
    let p = pose.p + Vector3::new(0.0, 0.15, 0.05);
    let j = b.point_jacobian(&pose, &p);
    let nu = Vector6::new(0.1, 0.2, 0.3, w.x, w.y, w.z);
    let vp = j * nu;
    let expect = Vector3::new(0.1, 0.2, 0.3) + w.cross(&(p - pose.p));
    assert!((Vector3::new(vp[0], vp[1], vp[2]) - expect).norm() < 1e-15);
    assert!((skew(&w) * (p - pose.p) - w.cross(&(p - pose.p))).norm() < 1e-15);
    let jd = b.point_jdot_nu(&pose, &w, &p);
    assert!((Vector3::new(jd[0], jd[1], jd[2]) - w.cross(&w.cross(&(p - pose.p)))).norm() < 1e-15);
}

/// The torque-compensated impact map: the projection is the M-orthogonal projection onto the
/// sticking-contact velocities (J P v = 0, P² = P, energy does not grow), and the free step
/// with τ = h leaves ν unchanged.
#[test]
fn impact_map_projection_and_free_step() {
    use refspread::model::impact::{generalized_velocity, ImpactSystem, VecV};
    let m = model();
    let mut rng = Rng(7);
    let q0 = [
        VecJ::from_column_slice(&[0.1166, -0.9095, 0.0021, -1.3013, -0.0019, -0.9313, 0.6383]),
        VecJ::from_column_slice(&[-0.1166, 0.9095, -0.0021, 1.3013, 0.0019, 0.9313, -0.6383]),
    ];
    let q = [q0[0] + rng.vec(0.05), q0[1] + rng.vec(0.05)];
    let dq = [rng.vec(0.5), rng.vec(0.5)];
    let box_pose = Pose::new(Matrix3::identity(), Vector3::new(0.0, 0.0, 0.8));
    let (v, w) = (Vector3::new(0.1, -0.05, 0.2), Vector3::new(0.2, 0.1, -0.3));
    let sys = ImpactSystem::at(&m, &q, &dq, &box_pose, &w);
    let nu = generalized_velocity(&dq, &v, &w);
    for contact in [[true, true], [true, false], [false, true]] {
        let p = sys.project(&nu, contact).unwrap();
        for (a, &touching) in contact.iter().enumerate() {
            let rel = sys.j.fixed_rows::<6>(6 * a) * p;
            if touching {
                assert!(rel.norm() < 1e-9, "pad {a} relative twist {rel}");
            }
        }
        let pp = sys.project(&p, contact).unwrap();
        assert!((pp - p).norm() < 1e-9 * (1.0 + p.norm()));
        assert!(sys.energy_norm(&p) <= sys.energy_norm(&nu) * (1.0 + 1e-12));
        // M-orthogonal: the removed part is M-orthogonal to what is kept
        let removed: VecV = nu - p;
        assert!((removed.dot(&(sys.m * p))).abs() < 1e-9 * (1.0 + sys.energy_norm(&nu).powi(2)));
    }
    assert_eq!(sys.project(&nu, [false, false]).unwrap(), nu);
    // τ = the arms' bias and an unactuated box: the box falls freely, the arms keep ν
    let tau = [0, 1].map(|a| VecJ::from_fn(|i, _| sys.h[7 * a + i]));
    let dt = 1e-3;
    let next = sys.free_step(&nu, &tau, dt).unwrap();
    for i in 0..14 {
        assert!((next[i] - nu[i]).abs() < 1e-9, "joint {i}");
    }
    assert!((next[16] - (nu[16] - 9.81 * dt)).abs() < 1e-9);
}

/// The jump operators of the impact map (jump-aware-qp): for random ν at a random state,
/// P ν = ν − G ν against `project`, H = M G, and the system built from a controller
/// workspace equals the one `at` builds.
#[test]
fn impact_jump_operators_match_the_projection() {
    use refspread::model::impact::{generalized_velocity, ImpactSystem};
    let m = model();
    let mut rng = Rng(11);
    let q0 = [
        VecJ::from_column_slice(&[0.1166, -0.9095, 0.0021, -1.3013, -0.0019, -0.9313, 0.6383]),
        VecJ::from_column_slice(&[-0.1166, 0.9095, -0.0021, 1.3013, 0.0019, 0.9313, -0.6383]),
    ];
    for _ in 0..5 {
        let q = [q0[0] + rng.vec(0.1), q0[1] + rng.vec(0.1)];
        let dq = [rng.vec(0.5), rng.vec(0.5)];
        let box_pose = Pose::new(Matrix3::identity(), Vector3::new(0.0, 0.0, 0.8));
        let (v, w) = (Vector3::new(0.1, -0.05, 0.2), Vector3::new(0.2, 0.1, -0.3));
        let sys = ImpactSystem::at(&m, &q, &dq, &box_pose, &w);
        let mut data = m.data();
        m.update(&mut data, &q, &dq);
        let from = ImpactSystem::from_data(&m, &data, &box_pose, &w);
        assert!((from.m - sys.m).norm() <= 1e-12 * sys.m.norm());
        assert!((from.j - sys.j).norm() <= 1e-12 * sys.j.norm());
        assert!((from.h - sys.h).norm() <= 1e-12 * sys.h.norm());
        let nu = generalized_velocity(&dq, &v, &w);
        for contact in [[true, true], [true, false], [false, true], [false, false]] {
            let (g, h) = sys.jump_operators(contact).unwrap();
            let p = sys.project(&nu, contact).unwrap();
            let err = (nu - g * nu - p).norm();
            assert!(err <= 1e-12 * (1.0 + nu.norm()), "{contact:?}: P ν {err:e}");
            let mg = sys.m * g;
            assert!(
                (h - mg).norm() <= 1e-12 * (1.0 + h.norm()),
                "{contact:?}: H = M G"
            );
        }
    }
}
