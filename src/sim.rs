//! The closed loop: plant and controller at a fixed control period.
//!
//! `plant.set_state(q0, 0)`, then every period: `s = plant.sense()`,
//! `cmd = controller.step(&s)`, `plant.step(&cmd)`, and one trace row (the sensed state, the
//! command, the controller's task quantities and its QP report). The controller only ever
//! sees the [`SensorReading`].

use crate::control::qp::QpConfig;
use crate::control::{Controller, ControllerSettings, Variant};
use crate::interface::{SensorReading, TorqueCommand};
use crate::model::{ArmDescription, Model, Pose, ARM_NAMES, NJ};
use crate::plant::Plant;
use crate::scenario::Scenario;
use crate::scene::SceneConfig;
use crate::trace::Trace;
use crate::trajectory::reference::{build, References};
use anyhow::{Context, Result};
use serde::Serialize;
use std::time::Instant;

/// What to run.
#[derive(Clone, Debug, PartialEq)]
pub struct RunOptions {
    /// Name of the initial configuration (`nominal`, `p1`, …).
    pub config: String,
    pub variant: Variant,
    /// Whether the box and its platform exist (false: free motion).
    pub box_present: bool,
    pub use_direction_task: bool,
    /// End time (s); `None`: the end of the extended ante-impact reference.
    pub t_end: Option<f64>,
    /// Time at which the summary's tracking errors are taken (s).
    pub t_check: f64,
    /// QP tunables (regularisation, tolerances, iteration limit).
    pub qp: QpConfig,
}

impl Default for RunOptions {
    fn default() -> Self {
        Self {
            config: "nominal".into(),
            variant: Variant::OpenLoop,
            box_present: false,
            use_direction_task: true,
            t_end: None,
            t_check: 0.9,
            qp: QpConfig::default(),
        }
    }
}

/// The scene, the controller's model and the references of a scenario (shared by runs that
/// differ only in the initial configuration or controller options).
#[derive(Clone, Debug)]
pub struct Setup {
    pub scene: SceneConfig,
    pub desc: ArmDescription,
    pub bases: [Pose; 2],
    pub model: Model,
    pub refs: References,
}

impl Setup {
    pub fn new(scenario: &Scenario, box_present: bool) -> Result<Setup> {
        let mut scene = scenario.scene()?;
        scene.box_present = box_present;
        let desc = scene.arm_description()?;
        let bases = scene.mounting.bases(&desc);
        let model = scene.model()?;
        let refs = build(&model, &scenario.ante_spec()?, &scenario.post_spec(&scene))
            .context("building the reference trajectories")?;
        Ok(Setup {
            scene,
            desc,
            bases,
            model,
            refs,
        })
    }
}

/// Tracking errors of one arm.
#[derive(Clone, Copy, Debug, Default, Serialize, PartialEq)]
pub struct ArmErrors {
    /// ‖p − p_ref‖ (m).
    pub pos_m: f64,
    /// ‖log(Rᵀ R_ref)‖ (rad).
    pub ori_rad: f64,
    /// ‖u − u_ref‖.
    pub dir: f64,
}

/// Metrics of one run (`summary.json`).
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    pub config: String,
    pub variant: String,
    pub box_present: bool,
    pub direction_task: bool,
    /// `ok`, `qp_failures` (some steps fell back to gravity compensation) or `diverged`
    /// (non-finite state).
    pub outcome: String,
    pub t_end: f64,
    pub control_period: f64,
    pub n_steps: usize,
    pub t_check: f64,
    /// Tracking errors at `t_check`, per arm (kuka1, kuka2).
    pub errors_at_check: [ArmErrors; 2],
    /// Joint angles at `t_check` (rad), per arm.
    pub q_at_check: [[f64; NJ]; 2],
    /// max over steps, arms and joints of |τ| / τ_max.
    pub max_torque_ratio: f64,
    pub qp_failures: usize,
    pub qp_solve_us_median: f64,
    pub qp_solve_us_max: f64,
    pub qp_iterations_max: u32,
    /// Wall time of the closed loop (s), without the setup.
    pub wall_time_s: f64,
}

/// A finished run.
#[derive(Clone, Debug)]
pub struct RunResult {
    pub trace: Trace,
    pub summary: Summary,
}

/// Builds the setup and runs.
pub fn run(scenario: &Scenario, opts: &RunOptions) -> Result<RunResult> {
    let setup = Setup::new(scenario, opts.box_present)?;
    run_with(scenario, &setup, opts)
}

/// Runs the closed loop on a prepared setup (`setup.scene.box_present` decides the box).
pub fn run_with(scenario: &Scenario, setup: &Setup, opts: &RunOptions) -> Result<RunResult> {
    let q0 = scenario.initial_q(&opts.config)?;
    let dt = scenario.timing.control_period;
    let t_end = opts.t_end.unwrap_or(scenario.timing.ante_tf);
    let n_steps = (t_end / dt).round().max(0.0) as usize;
    let mut plant = Plant::new(&setup.desc, &setup.scene, setup.bases)?;
    plant.set_state(&q0, &[crate::model::VecJ::zeros(); 2]);
    let settings = ControllerSettings {
        use_direction_task: opts.use_direction_task,
        variant: opts.variant,
        qp: opts.qp.clone(),
        ..ControllerSettings::default()
    };
    let mut ctrl = Controller::new(
        setup.model.clone(),
        setup.refs.clone(),
        &scenario.gains,
        settings,
    );
    let mut trace = Trace::with_capacity(n_steps);
    let mut solve_us = Vec::with_capacity(n_steps);
    let mut max_ratio: f64 = 0.0;
    let mut failures = 0;
    let mut iters_max = 0;
    let mut diverged = false;
    let mut check: Option<(f64, [ArmErrors; 2], [[f64; NJ]; 2])> = None;
    let max_tau = [
        setup.model.arms[0].max_torque,
        setup.model.arms[1].max_torque,
    ];
    let start = Instant::now();
    for _ in 0..n_steps {
        let s = plant.sense();
        let cmd = ctrl.step(&s);
        let rep = ctrl.last_qp();
        if !rep.status.is_ok() {
            failures += 1;
        }
        iters_max = iters_max.max(rep.iterations);
        solve_us.push(rep.solve_us);
        for (tau, lim) in cmd.tau.iter().zip(&max_tau) {
            for (t, l) in tau.iter().zip(lim) {
                max_ratio = max_ratio.max(t.abs() / l);
            }
        }
        let dist = (s.t - opts.t_check).abs();
        if check.is_none_or(|c| dist < c.0) {
            let tm = ctrl.telemetry();
            let e = [0, 1].map(|a| ArmErrors {
                pos_m: tm[a].pos_err,
                ori_rad: tm[a].ori_err,
                dir: tm[a].dir_err,
            });
            let q = [0, 1].map(|a| std::array::from_fn(|j| s.q[a][j]));
            check = Some((dist, e, q));
        }
        record(&mut trace, &s, &cmd, &ctrl);
        let finite =
            s.q.iter()
                .chain(&s.dq)
                .all(|v| v.iter().all(|x| x.is_finite()));
        if !finite {
            diverged = true;
            break;
        }
        plant.step(&cmd);
    }
    let wall = start.elapsed().as_secs_f64();
    let mut sorted = solve_us.clone();
    sorted.sort_by(f64::total_cmp);
    let median = if sorted.is_empty() {
        0.0
    } else {
        sorted[sorted.len() / 2]
    };
    let (_, errors, q_at) = check.unwrap_or((0.0, [ArmErrors::default(); 2], [[0.0; NJ]; 2]));
    let outcome = if diverged {
        "diverged"
    } else if failures > 0 {
        "qp_failures"
    } else {
        "ok"
    };
    let summary = Summary {
        scenario: scenario.name.clone(),
        config: opts.config.clone(),
        variant: opts.variant.as_str().into(),
        box_present: setup.scene.box_present,
        direction_task: opts.use_direction_task,
        outcome: outcome.into(),
        t_end,
        control_period: dt,
        n_steps: trace.n_rows(),
        t_check: opts.t_check,
        errors_at_check: errors,
        q_at_check: q_at,
        max_torque_ratio: max_ratio,
        qp_failures: failures,
        qp_solve_us_median: median,
        qp_solve_us_max: sorted.last().copied().unwrap_or(0.0),
        qp_iterations_max: iters_max,
        wall_time_s: wall,
    };
    Ok(RunResult { trace, summary })
}

/// One trace row (column names: see [`crate::trace`] and the module documentation of
/// [`crate::cli::run`]).
fn record(tr: &mut Trace, s: &SensorReading, cmd: &TorqueCommand, ctrl: &Controller) {
    tr.begin_row();
    tr.put_f64(|| "t".into(), s.t);
    tr.put_str(|| "mode".into(), ctrl.mode().as_str());
    for (a, arm) in ARM_NAMES.iter().enumerate() {
        for j in 0..NJ {
            tr.put_f64(|| format!("{arm}_q_{j}"), s.q[a][j]);
        }
        for j in 0..NJ {
            tr.put_f64(|| format!("{arm}_dq_{j}"), s.dq[a][j]);
        }
        for j in 0..NJ {
            tr.put_f64(|| format!("{arm}_tau_{j}"), cmd.tau[a][j]);
        }
    }
    let tm = ctrl.telemetry();
    for (a, arm) in ARM_NAMES.iter().enumerate() {
        let t = &tm[a];
        tr.put_vec3(|| format!("{arm}_pos"), &t.pos);
        tr.put_vec3(|| format!("{arm}_vel"), &t.vel);
        tr.put_mat3(|| format!("{arm}_rot"), &t.rot);
        tr.put_vec3(|| format!("{arm}_angvel"), &t.angvel);
        tr.put_vec3(|| format!("{arm}_dir"), &t.dir);
        tr.put_vec3(|| format!("{arm}_dirvel"), &t.dirvel);
    }
    tr.put_vec3(|| "box_pos".into(), &s.box_pose.p);
    tr.put_vec3(|| "box_vel".into(), &s.box_linvel);
    for (a, arm) in ARM_NAMES.iter().enumerate() {
        let t = &tm[a];
        tr.put_vec3(|| format!("ref_{arm}_pos"), &t.ref_pos.pos);
        tr.put_vec3(|| format!("ref_{arm}_vel"), &t.ref_pos.vel);
        tr.put_vec3(|| format!("ref_{arm}_acc"), &t.ref_pos.acc);
        tr.put_mat3(|| format!("ref_{arm}_rot"), &t.ref_ori.rot);
        tr.put_vec3(|| format!("ref_{arm}_angvel"), &t.ref_ori.angvel);
        tr.put_vec3(|| format!("ref_{arm}_angacc"), &t.ref_ori.angacc);
        tr.put_vec3(|| format!("ref_{arm}_dir"), &t.ref_dir.dir);
        tr.put_vec3(|| format!("ref_{arm}_dirvel"), &t.ref_dir.dirvel);
        tr.put_vec3(|| format!("ref_{arm}_diracc"), &t.ref_dir.diracc);
    }
    for (a, arm) in ARM_NAMES.iter().enumerate() {
        tr.put_f64(|| format!("{arm}_pos_err"), tm[a].pos_err);
        tr.put_f64(|| format!("{arm}_ori_err"), tm[a].ori_err);
        tr.put_f64(|| format!("{arm}_dir_err"), tm[a].dir_err);
    }
    let rep = ctrl.last_qp();
    tr.put_str(|| "qp_status".into(), rep.status.as_str());
    tr.put_u32(|| "qp_iterations".into(), rep.iterations);
    tr.put_f64(|| "qp_solve_us".into(), rep.solve_us);
    tr.end_row();
}
