//! The full reference-spreading box lift: impacts, intermediate-mode
//! variants, post-impact multi-robot QP, baselines.

use nalgebra::Vector3;
use rayon::prelude::*;
use refspread::control::{AnteFamily, Variant};
use refspread::outcome::Outcome;
use refspread::scenario::Scenario;
use refspread::sim::{run_with, RunOptions, Setup, Summary};

fn scenario() -> Scenario {
    Scenario::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/thesis.toml"
    )))
    .unwrap()
}

fn run(
    sc: &Scenario,
    base: &Setup,
    config: &str,
    variant: Variant,
    offset_y: f64,
    yaw_deg: f64,
) -> Summary {
    let mut setup = base.clone();
    setup.scene.box_offset = Vector3::new(0.0, offset_y, 0.0);
    setup.scene.box_yaw = yaw_deg.to_radians();
    let opts = RunOptions {
        config: config.into(),
        variant,
        ..RunOptions::default()
    };
    run_with(sc, &setup, &opts).unwrap().summary
}

#[test]
fn post_impact_reference_passes_through_the_measured_impact_state() {
    let sc = scenario();
    let (setup, cal) = Setup::calibrated(&sc, &sc.scene().unwrap()).unwrap();
    // detected, not hard-coded: after the first contact, within the first 50 ms
    assert!(
        cal.t_complete >= cal.t_first_contact && cal.t_complete < cal.t_first_contact + 0.05,
        "{cal:?}"
    );
    let r = setup.refs.post_at(cal.t_complete);
    for k in 0..3 {
        assert!((r.box_pos.pos[k] - cal.box_pos[k]).abs() < 1e-9);
        assert!((r.box_pos.vel[k] - cal.box_vel[k]).abs() < 1e-9);
        assert!((r.box_ori.angvel[k] - cal.box_angvel[k]).abs() < 1e-9);
        for a in 0..2 {
            assert!((r.dir[a].dir[k] - cal.dir[a][k]).abs() < 1e-9);
            assert!((r.dir[a].dirvel[k] - cal.dirvel[a][k]).abs() < 1e-9);
        }
    }
    // box to (0, 0, 1.00) at 2.0 s with zero final velocity
    let f = setup.refs.post_at(2.0);
    assert!(
        (f.box_pos.pos - Vector3::new(0.0, 0.0, 1.0)).norm() < 1e-9 && f.box_pos.vel.norm() < 1e-9
    );
    println!("impact calibration: {cal:?} (thesis, V-REP/Vortex: box velocity (0.13, 0, 0.18) m/s at 1.01 s)");
}

#[test]
fn rs_variants_lift_the_box_from_every_appendix_c_configuration() {
    let sc = scenario();
    let (setup, _) = Setup::calibrated(&sc, &sc.scene().unwrap()).unwrap();
    let configs = sc.config_names();
    assert_eq!(configs.len(), 7);
    let jobs: Vec<(String, Variant)> = configs
        .iter()
        .flat_map(|c| [Variant::OpenLoop, Variant::PartialOpenLoop].map(|v| (c.clone(), v)))
        .collect();
    let out: Vec<Summary> = jobs
        .par_iter()
        .map(|(c, v)| run(&sc, &setup, c, *v, 0.0, 0.0))
        .collect();
    for s in &out {
        println!(
            "{} {}: {} final box error {:.2e} m / {:.2e} rad, impact {:.3} s, full contact {:.3} s, impact-map energy error {:.4}",
            s.config, s.variant, s.record.outcome, s.record.metrics.final_box_pos_err, s.record.metrics.final_box_ori_err,
            s.record.metrics.t_first_impact, s.record.metrics.t_full_contact, s.record.metrics.impact_map_energy_err
        );
        assert_eq!(
            s.record.outcome,
            Outcome::Lifted,
            "{} {}",
            s.config,
            s.variant
        );
        assert_eq!(s.record.qp.failures, 0);
        assert!(s.max_torque_ratio <= 1.0 + 1e-6);
        // the torque metrics agree with the summary's own ratio and with each other
        let m = &s.record.metrics;
        assert_eq!(m.peak_tau_ratio, s.max_torque_ratio);
        assert!(m.peak_tau_jump_post_entry <= m.peak_tau_jump);
        assert!((m.peak_tau_rate - m.peak_tau_jump / sc.timing.control_period).abs() < 1e-9);
        assert_eq!(m.joint_perturbation_max_deg, 0.0);
    }
    // the nominal configuration hits both pads at once, at τ, and its (single-event) impact
    // matches the torque-compensated rigid map within 3 % in the kinetic-energy norm (the
    // literature's simulation-vs-experiment figure is 3.1 %, van Steen et al. 2024)
    let nominal = out
        .iter()
        .find(|s| s.config == "nominal" && s.variant == Variant::OpenLoop)
        .unwrap();
    let m = &nominal.record.metrics;
    assert!(m.impact_spread.abs() < 1e-9, "spread {}", m.impact_spread);
    assert!(m.impact_time_mismatch.abs() < 1e-9);
    assert!(
        m.impact_map_energy_err < 0.03,
        "{}",
        m.impact_map_energy_err
    );
    assert_eq!(m.impact_map_first_event_err, m.impact_map_energy_err);
}

/// Early, late and non-simultaneous impacts (box shifted ±1 cm along y, yawed ±2°): the RS
/// variants lift the box with a real intermediate mode. With the bench's contact law
/// (T_v = 20 ms) they stay off the torque limits and their torque jumps are below no-rs's; with
/// the thesis's (T_v = Δt) no-rs shows the error peaking of Figs 2.3/2.4 when the impact comes
/// early or late.
#[test]
fn rs_variants_survive_early_late_and_non_simultaneous_impacts_and_no_rs_peaks() {
    let default = scenario();
    // the thesis's transition: the relative twist cancelled in one step, no torque blend, no
    // post-impact mode after an intermediate timeout
    let mut thesis = default.clone();
    thesis.timing.contact_velocity_tc = thesis.timing.control_period;
    thesis.timing.post_blend = 0.0;
    thesis.timing.post_after_timeout = false;
    let (setup, _) = Setup::calibrated(&default, &default.scene().unwrap()).unwrap();
    let perturbations = [
        (0.01, 0.0, "box +1 cm y"),
        (-0.01, 0.0, "box -1 cm y"),
        (0.0, 2.0, "box yaw +2°"),
        (0.0, -2.0, "box yaw -2°"),
    ];
    let variants = [Variant::OpenLoop, Variant::PartialOpenLoop, Variant::NoRs];
    let jobs: Vec<(usize, usize, Variant)> = (0..2)
        .flat_map(|k| (0..4).flat_map(move |p| variants.map(|v| (k, p, v))))
        .collect();
    let out: Vec<(usize, usize, Variant, Summary)> = jobs
        .par_iter()
        .map(|&(k, p, v)| {
            let sc = if k == 0 { &default } else { &thesis };
            let (dy, yaw, _) = perturbations[p];
            (k, p, v, run(sc, &setup, "nominal", v, dy, yaw))
        })
        .collect();
    let get = |k: usize, p: usize, v: Variant| {
        &out.iter()
            .find(|o| o.0 == k && o.1 == p && o.2 == v)
            .unwrap()
            .3
    };
    let mut ratios = Vec::new();
    for (p, (_, _, name)) in perturbations.iter().enumerate() {
        for v in [Variant::OpenLoop, Variant::PartialOpenLoop] {
            let s = get(0, p, v);
            let m = &s.record.metrics;
            println!(
                "{name} {}: {} intermediate {:.1} ms, impact events {}/{}, peak post errors {:.2e} m / {:.2e} rad, peak torque jump {:.1} N m, peak |tau|/limit {:.2}",
                s.variant, s.record.outcome, m.intermediate_duration * 1e3, m.impact_events_kuka1, m.impact_events_kuka2,
                m.peak_pos_err_post, m.peak_ori_err_post, m.peak_tau_jump, m.peak_tau_ratio
            );
            assert_eq!(s.record.outcome, Outcome::Lifted, "{name} {}", s.variant);
            // the intermediate mode actually happens: non-zero duration, several impacts
            assert!(m.intermediate_duration > 0.0);
            assert!(m.impact_events_kuka1 + m.impact_events_kuka2 >= 3.0);
            // no input peaks: off the torque limits, jumps below no-rs's
            assert!(m.peak_tau_ratio <= 0.95, "{name} {}", s.variant);
            let n = get(0, p, Variant::NoRs);
            assert!(
                m.peak_tau_jump < n.record.metrics.peak_tau_jump,
                "{name} {}: {} vs no-rs {}",
                s.variant,
                m.peak_tau_jump,
                n.record.metrics.peak_tau_jump
            );
        }
        let n = get(1, p, Variant::NoRs);
        let rs = get(1, p, Variant::OpenLoop);
        let ratio = n.record.metrics.peak_pos_err_post / rs.record.metrics.peak_pos_err_post;
        println!(
            "{name}, thesis contact law: no-rs {} peak post error {:.2e} m ({ratio:.2}x open-loop), peak torque jump {:.1} N m (open-loop {:.1})",
            n.record.outcome, n.record.metrics.peak_pos_err_post, n.record.metrics.peak_tau_jump, rs.record.metrics.peak_tau_jump
        );
        ratios.push(ratio);
    }
    // error peaking of the classical tracking when the impact comes early or late (box
    // shifted), with the thesis's formulation
    assert!(ratios[0] > 1.2 && ratios[1] > 1.2, "{ratios:?}");
}

/// rs-no-intermediate enters the post-impact mode at the first impact, when only one pad
/// touches (box shifted ±1 cm along y): the contact set I_C holds that pad only, so the QP
/// plans no force on the other pad until it touches (eq 2.54 sums over the closed contacts), and
/// the run lifts the box off the torque limits. Before the contact set the QP held the absent
/// pad against the box and diverged (87 of 100 perturbed runs, issue "Reference spreading
/// without input peaks").
#[test]
fn rs_no_intermediate_models_only_the_pads_in_contact_and_lifts() {
    use refspread::trace::ColumnData;
    let sc = scenario();
    let (base, _) = Setup::calibrated(&sc, &sc.scene().unwrap()).unwrap();
    let out: Vec<(f64, refspread::sim::RunResult)> = [0.01, -0.01]
        .par_iter()
        .map(|&dy| {
            let mut setup = base.clone();
            setup.scene.box_offset = Vector3::new(0.0, dy, 0.0);
            let opts = RunOptions {
                variant: Variant::RsNoIntermediate,
                ..RunOptions::default()
            };
            (dy, run_with(&sc, &setup, &opts).unwrap())
        })
        .collect();
    for (dy, r) in &out {
        let s = &r.summary;
        let m = &s.record.metrics;
        let col = |name: &str| match r.trace.column(name) {
            Some(ColumnData::F64(v)) => v.clone(),
            other => panic!("{name}: {other:?}"),
        };
        let t = col("t");
        let k = t
            .iter()
            .position(|&x| (x - m.t_enter_post).abs() < 1e-9)
            .expect("post entry step");
        // at the switch exactly one pad touches; the QP plans no force on the other one
        let sensed = [
            col("kuka1_contact_normal_force"),
            col("kuka2_contact_normal_force"),
        ];
        let planned = [col("kuka1_qp_normal_force"), col("kuka2_qp_normal_force")];
        let touching: Vec<usize> = (0..2).filter(|&a| sensed[a][k] > 0.0).collect();
        println!(
            "box {dy:+} m: {} post at {:.3} s, sensed {:.0}/{:.0} N, planned {:.1}/{:.1} N, spread {:.1} ms, peak |tau|/limit {:.2}, jump {:.1} N m",
            s.record.outcome, m.t_enter_post, sensed[0][k], sensed[1][k], planned[0][k], planned[1][k],
            m.impact_spread * 1e3, m.peak_tau_ratio, m.peak_tau_jump
        );
        assert_eq!(
            touching.len(),
            1,
            "box {dy}: both or neither pad at the switch"
        );
        let other = 1 - touching[0];
        assert!(
            planned[other][k].abs() < 1e-6,
            "planned {}",
            planned[other][k]
        );
        assert!(planned[touching[0]][k] > 0.0);
        assert!((m.t_enter_post - m.t_first_impact).abs() < 1e-9);
        assert_eq!(s.record.outcome, Outcome::Lifted, "box {dy}");
        assert!(m.peak_tau_ratio <= 0.95, "box {dy}: {}", m.peak_tau_ratio);
    }
}

/// Runs a lift with a shadow controller whose QP has the fast path off (Clarabel every step),
/// fed the same sensor readings as the fast-path controller that drives the plant. Returns, per
/// mode, the steps, the exact solves, the exact solves with active inequalities, and the worst
/// relative torque difference.
fn shadow_run(
    variant: Variant,
    joint_offset_deg: f64,
    box_offset_y: f64,
) -> ([usize; 3], [usize; 3], [usize; 3], [f64; 3]) {
    use refspread::control::qp::{QpConfig, QpStatus};
    use refspread::control::{Controller, Mode};
    use refspread::plant::Plant;
    use refspread::sim::{controller_settings, ModeScope};
    let sc = scenario();
    let (mut setup, _) = Setup::calibrated(&sc, &sc.scene().unwrap()).unwrap();
    setup.scene.box_offset.y = box_offset_y;
    let opts = RunOptions {
        variant,
        ..RunOptions::default()
    };
    let st = controller_settings(&sc, &setup.scene, &opts, ModeScope::AllModes);
    let mut slow_st = st.clone();
    // Clarabel at a tolerance well below the default's 1e-8, so that the comparison measures
    // the fast path and not Clarabel's stopping point
    slow_st.qp = QpConfig {
        fast_path: false,
        tol: 1e-10,
        max_iter: 200,
        ..st.qp.clone()
    };
    let mut fast = Controller::new(setup.model.clone(), setup.refs.clone(), st);
    let mut slow = Controller::new(setup.model.clone(), setup.refs.clone(), slow_st);
    let mut plant = Plant::new(&setup.desc, &setup.scene, setup.bases).unwrap();
    let mut q0 = sc.initial_q("nominal").unwrap();
    for (a, q) in q0.iter_mut().enumerate() {
        for (j, v) in q.iter_mut().enumerate() {
            let sign = if (a + j) % 2 == 0 { 1.0 } else { -1.0 };
            *v += sign * joint_offset_deg.to_radians();
        }
    }
    plant.set_state(&q0, &[refspread::model::VecJ::zeros(); 2]);
    let (mut steps, mut exact, mut active) = ([0usize; 3], [0usize; 3], [0usize; 3]);
    let mut worst = [0.0f64; 3];
    let mut unsettled = 0;
    for _ in 0..1500 {
        let s = plant.sense();
        let a = fast.step(&s);
        let b = slow.step(&s);
        assert_eq!(a.mode, b.mode, "t = {}", s.t);
        let m = match a.mode {
            Mode::Ante => 0,
            Mode::Intermediate => 1,
            Mode::Post => 2,
        };
        assert!(a.qp.status.is_ok());
        assert_ne!(b.qp.status, QpStatus::SolvedExact);
        if !b.qp.status.is_ok() {
            // Clarabel did not reach the tight tolerance: no reference for this step
            unsettled += 1;
            plant.step(&a.command);
            continue;
        }
        steps[m] += 1;
        if a.qp.status == QpStatus::SolvedExact {
            exact[m] += 1;
            if a.qp.active_constraints > 0 {
                active[m] += 1;
            }
        }
        for arm in 0..2 {
            let (ta, tb) = (&a.command.tau[arm], &b.command.tau[arm]);
            let d = (ta - tb).amax() / (1.0 + tb.amax());
            worst[m] = worst[m].max(d);
        }
        plant.step(&a.command);
        if fast.gave_up() {
            break;
        }
    }
    println!(
        "{} (joints ±{joint_offset_deg}°, box {box_offset_y} m): steps per mode {steps:?}, \
         exact {exact:?}, exact with active inequalities {active:?}, worst relative torque \
         difference {worst:?}; {unsettled} steps where the reference Clarabel did not settle",
        variant.as_str()
    );
    // (no-rs with the torque limits active at the start: about 6 % of its ante steps)
    assert!(
        unsettled * 10 < steps.iter().sum::<usize>(),
        "{unsettled} unsettled steps"
    );
    (steps, exact, active, worst)
}

/// The exact fast path (block-Cholesky / Schur-complement solves of the equality-constrained
/// problem, with an active set for the inequalities; Clarabel only when that does not settle)
/// gives Clarabel's optimum in every mode: the torque commands of the two controllers agree at
/// every step of a lift with an intermediate mode, and of one that starts with the torque
/// limits active and enters the post-impact mode at the first impact (`no-rs`).
#[test]
fn fast_path_matches_clarabel_in_every_mode() {
    let (steps, exact, _, worst) = shadow_run(Variant::OpenLoop, 0.0, 0.01);
    assert!(
        steps.iter().all(|&n| n > 0),
        "every mode is visited: {steps:?}"
    );
    assert!(
        exact.iter().all(|&n| n > 0),
        "the fast path is used in every mode: {exact:?}"
    );
    for (m, w) in worst.iter().enumerate() {
        assert!(*w < 1e-4, "mode {m}: torques differ by {w} (relative)");
    }
    // partial contact in the post-impact QP: Clarabel takes the steps the active set cannot
    let (steps, exact, _, worst) = shadow_run(Variant::NoRs, 3.0, 0.01);
    assert!(exact[0] + exact[2] > 0 && steps[2] > 0);
    for (m, w) in worst.iter().enumerate() {
        assert!(
            *w < 1e-4,
            "no-rs, mode {m}: torques differ by {w} (relative)"
        );
    }
}

/// The literature's controllers on the registry (`qp-rs-interim`, `blend-at-impact`,
/// `jump-aware-qp`, `time-invariant-rs`) lift the box from the nominal setup and every
/// appendix-C configuration of scenarios/thesis.toml: simultaneous impacts at τ (`jump-aware-qp`,
/// on its own calibration: after τ), no QP failure, within the torque limits, the box on its
/// reference within 1 mm at the end, and (interim modes) the interim mode left at full surface
/// contact, not by the timeout. `time-invariant-rs` runs on its own calibration; from p4 its
/// phases wait (the pads start behind their paths), the impact comes 99 ms late and the box ends
/// within 1 cm of the reference's end; p5 and p6 are left out: their phases wait 225 and 278 ms
/// and the box is still rising at the reference's end (`off_target`; tests/time_invariant.rs,
/// docs/controllers/time-invariant-rs.md).
#[test]
fn literature_controllers_lift_the_box_from_every_appendix_c_configuration() {
    let sc = scenario();
    let (setup, _) = Setup::calibrated(&sc, &sc.scene().unwrap()).unwrap();
    let scene = sc.scene().unwrap();
    // jump-aware-qp and time-invariant-rs approach with their own ante-impact modes: their own
    // calibrations
    let jaq = Variant::JumpAwareQp.ante_family();
    let (own, _) = Setup::calibrated_for(&sc, &scene, jaq).unwrap();
    let ti = Setup::calibrated_for(&sc, &scene, AnteFamily::TimeInvariant)
        .unwrap()
        .0;
    let configs = sc.config_names();
    assert_eq!(configs.len(), 7);
    let mut jobs: Vec<(String, Variant)> = configs
        .iter()
        .flat_map(|c| {
            [
                Variant::QpRsInterim,
                Variant::BlendAtImpact,
                Variant::JumpAwareQp,
            ]
            .map(|v| (c.clone(), v))
        })
        .collect();
    let ti_configs = ["nominal", "p1", "p2", "p3", "p4"];
    jobs.extend(ti_configs.map(|c| (c.to_string(), Variant::TimeInvariantRs)));
    let out: Vec<Summary> = jobs
        .par_iter()
        .map(|(c, v)| match v.ante_family() {
            AnteFamily::TimeInvariant => run(&sc, &ti, c, *v, 0.0, 0.0),
            f if f == jaq => run(&sc, &own, c, *v, 0.0, 0.0),
            _ => run(&sc, &setup, c, *v, 0.0, 0.0),
        })
        .collect();
    for s in &out {
        let m = &s.record.metrics;
        println!(
            "{} {}: {} final box error {:.2e} m, impact {:.3} s, full contact {:.3} s, interim {:.3} s, peak |tau|/max {:.3}, peak jump {:.2} N m",
            s.config, s.variant, s.record.outcome, m.final_box_pos_err, m.t_first_impact,
            m.t_full_contact, m.intermediate_duration, m.peak_tau_ratio, m.peak_tau_jump
        );
        assert_eq!(
            s.record.outcome,
            Outcome::Lifted,
            "{} {}",
            s.config,
            s.variant
        );
        assert_eq!(s.record.qp.failures, 0);
        assert!(s.max_torque_ratio <= 1.0 + 1e-6);
        // jump-aware-qp's bounded approach impacts late from p5 (1.121 s) and p6 (1.354 s,
        // past the ante-impact reference's end): they end 1.4 mm and 7.0 mm off;
        // time-invariant-rs from p4 waits for its pads (impact 99 ms late)
        let final_tol = match (s.variant, s.config.as_str()) {
            (Variant::JumpAwareQp, "p5") => 2e-3,
            (Variant::JumpAwareQp, "p6") | (Variant::TimeInvariantRs, "p4") => 1e-2,
            _ => 1e-3,
        };
        assert!(
            m.final_box_pos_err < final_tol,
            "{} {}",
            s.config,
            s.variant
        );
        if s.variant.ante_family() == jaq {
            // the bounded approach is slower: the impact comes after τ
            assert!(m.t_first_impact > sc.timing.tau, "{}", s.config);
        } else if s.variant == Variant::TimeInvariantRs && s.config == "p4" {
            assert!(m.t_first_impact > sc.timing.tau + 0.09);
            assert!(m.impact_spread.abs() < 1e-9);
        } else {
            assert!((m.t_first_impact - sc.timing.tau).abs() < 1e-9);
            assert!(m.impact_spread.abs() < 1e-9);
        }
        match s.variant {
            Variant::QpRsInterim | Variant::TimeInvariantRs => {
                assert_eq!(m.intermediate_timed_out, 0.0);
                assert!(m.intermediate_duration > 0.0);
            }
            _ => assert!(m.intermediate_duration.is_nan()),
        }
    }
}
