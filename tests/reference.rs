//! The extended references built from the thesis conditions and this arm's kinematics.

use nalgebra::Vector3;
use refspread::model::ik::{link4_direction, min_norm_velocity, nearest_on_self_motion, twist};
use refspread::model::{ArmData, Pose};
use refspread::trajectory::reference::{build, AnteSpec, PostSpec, References};

/// The references of the thesis's conditions (scenarios/thesis.toml: tables 4.1, 4.2,
/// 4.4–4.6, eqs 4.1/4.2, with the thesis's measured post-impact state).
fn refs() -> (refspread::model::Model, AnteSpec, PostSpec, References) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/thesis.toml");
    let sc = refspread::scenario::Scenario::load(&path).unwrap();
    let cfg = sc.scene().unwrap();
    let model = cfg.model().unwrap();
    let ante = sc.ante_spec().unwrap();
    let post = sc.post_spec(&cfg);
    let r = build(&model, &ante, &post).unwrap();
    (model, ante, post, r)
}

#[test]
fn ante_boundary_conditions_hold() {
    let (_, ante, _, r) = refs();
    for a in 0..2 {
        for (t, p, v) in [
            (ante.t0, ante.pos[a].t0, ante.vel[a].t0),
            (ante.tau, ante.pos[a].tau, ante.vel[a].tau),
            (ante.tf, ante.pos[a].tf, ante.vel[a].tf),
        ] {
            let s = r.ante_at(a, t);
            assert!((s.pos.pos - p).norm() < 1e-9 && (s.pos.vel - v).norm() < 1e-9);
            assert!((s.ori.rot - ante.rot[a]).norm() < 1e-9 && s.ori.angvel.norm() < 1e-9);
        }
        assert!(r.ante_at(a, ante.tau).pos.acc.norm() < 1e-9);
        let s0 = r.ante_at(a, 0.0);
        assert!((s0.dir.dir - ante.dir_thesis[a].t0.normalize()).norm() < 1e-9);
        assert!(s0.dir.dirvel.norm() < 1e-9);
        // dense: orientation constant, u on the sphere
        for k in 0..=1330 {
            let s = r.ante_at(a, k as f64 * 1e-3);
            assert!((s.ori.rot - ante.rot[a]).norm() < 1e-12);
            assert!((s.dir.dir.norm() - 1.0).abs() < 1e-12);
        }
    }
}

#[test]
fn body_vector_matches_u0_at_nominal_q0() {
    let (model, ante, _, r) = refs();
    for a in 0..2 {
        let (u, _) = link4_direction(
            &model.arms[a],
            &ante.q0[a],
            &ante.q0[a].scale(0.0),
            &r.u_body[a],
        );
        assert!((u - ante.dir_thesis[a].t0.normalize()).norm() < 1e-12);
    }
}

/// At the derived knots, the joint state (q, min-norm q̇) meets all three ante tasks at once.
#[test]
fn ante_reference_is_exactly_trackable_at_tau_and_tf() {
    let (model, ante, _, r) = refs();
    for a in 0..2 {
        let arm = &model.arms[a];
        for (k, t) in [(0usize, ante.tau), (1, ante.tf)] {
            let q = r.knot_q[a][k];
            let s = r.ante_at(a, t);
            let dq = min_norm_velocity(arm, &q, &twist(&s.pos.vel, &s.ori.angvel));
            let mut d = ArmData::default();
            arm.forward_kinematics(&mut d, &q);
            arm.forward_velocity(&mut d, &dq);
            let pad = arm.pad_pose(&d);
            let v = arm.point_velocity(&d, refspread::model::PAD_LINK, &pad.p);
            assert!((pad.p - s.pos.pos).norm() < 1e-9, "pos");
            assert!((pad.r - s.ori.rot).norm() < 1e-9, "rot");
            assert!(
                (Vector3::new(v[0], v[1], v[2]) - s.pos.vel).norm() < 1e-9,
                "vel"
            );
            assert!(
                (Vector3::new(v[3], v[4], v[5]) - s.ori.angvel).norm() < 1e-9,
                "angvel"
            );
            let (u, du) = link4_direction(arm, &q, &dq, &r.u_body[a]);
            assert!(
                (u - s.dir.dir).norm() < 1e-9,
                "dir {}",
                (u - s.dir.dir).norm()
            );
            assert!((du - s.dir.dirvel).norm() < 1e-9, "dirvel");
            for j in 0..7 {
                assert!(q[j] > arm.lower[j] + 0.17 && q[j] < arm.upper[j] - 0.17);
            }
        }
    }
}

#[test]
fn post_boundary_conditions_hold() {
    let (model, _, post, r) = refs();
    for (t, p, v) in [
        (post.t0, post.box_pos_t0, post.box_vel_t0),
        (post.t_state, post.state.box_pos, post.state.box_vel),
        (post.tf, post.box_pos_tf, post.box_vel_tf),
    ] {
        let s = r.post_at(t);
        assert!((s.box_pos.pos - p).norm() < 1e-9 && (s.box_pos.vel - v).norm() < 1e-9);
    }
    let s = r.post_at(post.t_state);
    assert!((s.box_ori.angvel - post.state.box_angvel).norm() < 1e-9);
    // the derived post directions are met by the knot configurations holding the box
    for a in 0..2 {
        for (k, t, bp) in [
            (2usize, post.t0, post.box_pos_t0),
            (3, post.tf, post.box_pos_tf),
        ] {
            let q = r.knot_q[a][k];
            let mut d = ArmData::default();
            model.arms[a].forward_kinematics(&mut d, &q);
            let pad = model.arms[a].pad_pose(&d);
            assert!((pad.p - (bp + post.pad_offset_box[a])).norm() < 1e-9);
            let (u, _) = link4_direction(&model.arms[a], &q, &q.scale(0.0), &r.u_body[a]);
            assert!((u - r.post_at(t).dir[a].dir).norm() < 1e-9);
            assert!(r.post_at(t).dir[a].dirvel.norm() < 1e-9);
        }
    }
}

/// How far the derived directions are from table 4.2/4.6, and how well the interpolated ante
/// direction stays on the self-motion between the knots. At a knot (τ) the reference pose and
/// direction are met by one joint state exactly (< 1e-9); between the knots the De Casteljau
/// curve on S² leaves the set of directions the pose allows by at most 0.029 (measured at
/// t = 0.5 s, both arms), so 0.05 holds it with margin, far below the 0.195 gap of the
/// thesis's u(τ) (which no joint state meets). The closed loop's free-motion direction error
/// (README: 2.6e-3 at t = 0.9 s) is this inconsistency (3.3e-3 there).
#[test]
fn direction_gaps_and_mid_path_consistency_are_bounded() {
    let (model, ante, _, r) = refs();
    for a in 0..2 {
        println!(
            "arm {a}: gap to thesis u at ante tau, ante tf, post t0, post tf = {:?}",
            r.knot_dir_gap[a]
        );
        // the issue: over the whole self-motion the link-4 vector stays >= 0.195 from u(tau)
        assert!(r.knot_dir_gap[a][0] > 0.15 && r.knot_dir_gap[a][0] < 0.5);
        let mut seed = ante.q0[a];
        let mut worst: f64 = 0.0;
        let mut met_tau = false;
        for k in 1..=13 {
            let t = k as f64 * 0.1;
            let s = r.ante_at(a, t);
            let pad = Pose::new(s.ori.rot, s.pos.pos);
            let (pt, overall) =
                nearest_on_self_motion(&model.arms[a], &pad, &seed, &r.u_body[a], &s.dir.dir, 0.0)
                    .unwrap();
            seed = pt.q;
            worst = worst.max(overall);
            println!("  t = {t:.1}: min |u(q) - u_ref| over the self-motion = {overall:.2e}");
            if (t - ante.tau).abs() < 1e-9 {
                assert!(
                    overall < 1e-9,
                    "arm {a}: the knot at tau is not met ({overall:.2e})"
                );
                met_tau = true;
            }
        }
        assert!(met_tau, "the samples must include tau = {}", ante.tau);
        println!("arm {a}: worst mid-path inconsistency {worst:.3e}");
        assert!(
            worst > 1e-3 && worst < 0.05,
            "arm {a}: mid-path inconsistency {worst:.3e}, expected about 0.029"
        );
    }
}

/// The sample cache of a setup's references returns bit for bit what evaluating the curves
/// gives, at every control step of the plant's clock; other times are evaluated.
#[test]
fn sample_table_is_an_exact_cache() {
    use refspread::trajectory::reference::{AnteSample, PostSample};
    let sc = refspread::scenario::Scenario::load(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/thesis.toml"),
    )
    .unwrap();
    let setup = refspread::sim::Setup::new(&sc, true).unwrap();
    assert!(setup.refs.has_sample_table());
    let direct = setup.refs.clone().without_sample_table();
    assert!(!direct.has_sample_table());
    use refspread::trajectory::{R3Sample, S2Sample, So3Sample};
    // every number of a sample, as bits
    fn r3(s: &R3Sample, o: &mut Vec<u64>) {
        for v in [&s.pos, &s.vel, &s.acc] {
            o.extend(v.iter().map(|x| x.to_bits()));
        }
    }
    fn so3(s: &So3Sample, o: &mut Vec<u64>) {
        o.extend(s.rot.iter().map(|x| x.to_bits()));
        for v in [&s.angvel, &s.angacc] {
            o.extend(v.iter().map(|x| x.to_bits()));
        }
    }
    fn s2(s: &S2Sample, o: &mut Vec<u64>) {
        for v in [&s.dir, &s.dirvel, &s.diracc] {
            o.extend(v.iter().map(|x| x.to_bits()));
        }
    }
    fn bits_ante(s: &AnteSample) -> Vec<u64> {
        let mut o = Vec::new();
        r3(&s.pos, &mut o);
        so3(&s.ori, &mut o);
        s2(&s.dir, &mut o);
        o
    }
    fn bits_post(s: &PostSample) -> Vec<u64> {
        let mut o = Vec::new();
        r3(&s.box_pos, &mut o);
        so3(&s.box_ori, &mut o);
        s.dir.iter().for_each(|d| s2(d, &mut o));
        o
    }
    let dt = sc.timing.control_period;
    let mut t = 0.0;
    let n = (sc.timing.post_tf / dt).round() as usize;
    for _ in 0..=n {
        for arm in 0..2 {
            assert_eq!(
                bits_ante(&setup.refs.ante_at(arm, t)),
                bits_ante(&direct.ante_at(arm, t)),
                "ante, arm {arm}, t = {t}"
            );
        }
        assert_eq!(
            bits_post(&setup.refs.post_at(t)),
            bits_post(&direct.post_at(t)),
            "t = {t}"
        );
        t += dt;
    }
    // off the clock: evaluated
    for t in [0.00049, 0.3333, 1.0000001, 5.0] {
        assert_eq!(
            bits_post(&setup.refs.post_at(t)),
            bits_post(&direct.post_at(t))
        );
        assert_eq!(
            bits_ante(&setup.refs.ante_at(1, t)),
            bits_ante(&direct.ante_at(1, t))
        );
    }
}

/// `ante.impact_speed_scale` scales the pads' reference velocities at τ and t_f (and nothing
/// at t0 or in the positions): the reference built from the scenario meets the scaled
/// conditions to 1e-9.
#[test]
fn impact_speed_scale_scales_the_ante_velocities_at_tau_and_tf() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/thesis.toml");
    let mut sc = refspread::scenario::Scenario::load(std::path::Path::new(path)).unwrap();
    let base = sc.ante_spec().unwrap();
    sc.ante.impact_speed_scale = 1.5;
    let scaled = sc.ante_spec().unwrap();
    let cfg = sc.scene().unwrap();
    let model = cfg.model().unwrap();
    let post = sc.post_spec(&cfg);
    let r = build(&model, &scaled, &post).unwrap();
    for a in 0..2 {
        assert_eq!(scaled.vel[a].t0, base.vel[a].t0);
        assert_eq!(scaled.pos[a].tau, base.pos[a].tau);
        for (t, v) in [(scaled.tau, base.vel[a].tau), (scaled.tf, base.vel[a].tf)] {
            let s = r.ante_at(a, t);
            assert!((s.pos.vel - 1.5 * v).norm() < 1e-9, "arm {a} t {t}");
        }
    }
}
