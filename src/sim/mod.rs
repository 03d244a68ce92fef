//! A run: the closed loop of plant and controller at a fixed control period, its observers,
//! metrics and outcome.
//!
//! - [`setup`]: the scene, model and references runs share, and the impact calibration;
//! - [`drive`]: the one closed-loop driver and its small observers;
//! - [`metrics`]: the metric table and the lift tracker;
//! - [`classify`]: the outcome as a pure function of what was measured;
//! - [`record`]: the trace recorder.
//!
//! [`run_with`] composes them: `plant.set_state(q0, 0)`, then every period
//! `s = plant.sense()`, `cmd = controller.step(&s)`, the observers, `plant.step(&cmd)`. The
//! controller only ever sees the [`crate::interface::SensorReading`].

pub mod classify;
pub mod drive;
pub mod faults;
pub mod metrics;
pub mod record;
pub mod setup;

pub use classify::{LiftEnd, LiftTolerances, RunEnd};
pub use metrics::{LiftMetrics, MetricDef, IMPACT_SETTLED_DV, METRIC_NAMES, METRIC_TABLE};
pub use setup::{controller_settings, ImpactCalibration, ModeScope, Setup};

use crate::control::qp::QpConfig;
use crate::control::{Controller, StepOutput, Variant};
use crate::interface::SensorReading;
use crate::model::{VecJ, NJ};
use crate::outcome::Outcome;
use crate::plant::Plant;
use crate::scenario::Scenario;
use crate::trace::Trace;
use anyhow::Result;
use drive::{
    drive, DivergenceGuard, Flow, LastReading, Observer, QpStats, StopWhenGaveUp, TorqueRatio,
};
use faults::Faults;
use metrics::{LiftTracker, TrackerSettings};
use record::TraceRecorder;
use serde::Serialize;
use std::time::Instant;

/// The controller side of a run.
#[derive(Clone, Debug, PartialEq)]
pub struct RunOptions {
    /// Name of the initial configuration (`nominal`, `p1`, …).
    pub config: String,
    pub variant: Variant,
    pub use_direction_task: bool,
    /// End time (s); `None`: `timing.post_tf` with the box, `timing.ante_tf` without.
    pub t_end: Option<f64>,
    /// Time at which the summary's tracking errors are taken (s).
    pub t_check: f64,
    /// QP tunables (regularisation, tolerances, iteration limit).
    pub qp: QpConfig,
    /// Explicit initial joint angles (rad), e.g. a sweep's randomly perturbed configuration;
    /// `None`: the scenario's configuration named `config`. `config` labels the run either way.
    pub q0: Option<[VecJ; 2]>,
    /// Seed of the `[sensors]`/`[actuators]` fault streams ([`faults`]); a sweep passes the
    /// run's perturbation seed.
    pub fault_seed: u64,
}

impl Default for RunOptions {
    fn default() -> Self {
        Self {
            config: "nominal".into(),
            variant: Variant::OpenLoop,
            use_direction_task: true,
            t_end: None,
            t_check: 0.9,
            qp: QpConfig::default(),
            q0: None,
            fault_seed: 0,
        }
    }
}

/// The scene side of a [`run`]: free motion, or the box with a pose perturbation (the
/// post-impact reference stays the nominal setup's).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BoxPlacement {
    /// No box and no platform.
    Absent,
    /// The box, shifted by `offset` (m) and yawed by `yaw` (rad about z) from the scenario's
    /// pose.
    Present { offset: [f64; 3], yaw: f64 },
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
    pub variant: Variant,
    pub box_present: bool,
    pub direction_task: bool,
    pub outcome: Outcome,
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
    /// Box-lift metrics (NaN where not applicable, e.g. without the box).
    #[serde(flatten)]
    pub lift: LiftMetrics,
}

/// A finished run.
#[derive(Clone, Debug)]
pub struct RunResult {
    pub trace: Trace,
    pub summary: Summary,
}

/// Builds the setup (calibrated when the box is present) and runs.
pub fn run(scenario: &Scenario, placement: BoxPlacement, opts: &RunOptions) -> Result<RunResult> {
    let setup = match placement {
        BoxPlacement::Absent => Setup::new(scenario, false)?,
        BoxPlacement::Present { offset, yaw } => {
            let mut scene = scenario.scene()?;
            scene.box_offset = nalgebra::Vector3::from(offset);
            scene.box_yaw = yaw;
            Setup::calibrated(scenario, &scene)?.0
        }
    };
    run_with(scenario, &setup, opts)
}

/// The pad errors and joint angles at the step nearest `t_check`.
struct CheckSampler {
    t_check: f64,
    best: Option<(f64, [ArmErrors; 2], [[f64; NJ]; 2])>,
}

impl Observer for CheckSampler {
    fn after(&mut self, s: &SensorReading, _out: &StepOutput, ctrl: &Controller) -> Flow {
        let dist = (s.t - self.t_check).abs();
        if self.best.is_none_or(|c| dist < c.0) {
            let tm = ctrl.telemetry();
            let e = [0, 1].map(|a| ArmErrors {
                pos_m: tm[a].pos_err,
                ori_rad: tm[a].ori_err,
                dir: tm[a].dir_err,
            });
            let q = [0, 1].map(|a| std::array::from_fn(|j| s.q[a][j]));
            self.best = Some((dist, e, q));
        }
        Flow::Continue
    }
}

/// The observers of one run.
struct RunObservers {
    guard: DivergenceGuard,
    qp: QpStats,
    ratio: TorqueRatio,
    check: CheckSampler,
    lift: Option<LiftTracker>,
    recorder: TraceRecorder,
    last: LastReading,
}

/// Runs the closed loop on a prepared setup (`setup.scene.box_present` decides the box).
pub fn run_with(scenario: &Scenario, setup: &Setup, opts: &RunOptions) -> Result<RunResult> {
    let q0 = match opts.q0 {
        Some(q) => q,
        None => scenario.initial_q(&opts.config)?,
    };
    let dt = scenario.timing.control_period;
    let box_run = setup.scene.box_present;
    let default_end = if box_run {
        scenario.timing.post_tf
    } else {
        scenario.timing.ante_tf
    };
    let t_end = opts.t_end.unwrap_or(default_end);
    let n_steps = (t_end / dt).round().max(0.0) as usize;
    let mut plant = Plant::new(&setup.desc, &setup.scene, setup.bases)?;
    plant.set_state(&q0, &[VecJ::zeros(); 2]);
    let settings = controller_settings(scenario, &setup.scene, opts, ModeScope::AllModes);
    let mut o = RunObservers {
        guard: DivergenceGuard::new(&setup.model),
        qp: QpStats::with_capacity(n_steps),
        ratio: TorqueRatio::new(&setup.model),
        check: CheckSampler {
            t_check: opts.t_check,
            best: None,
        },
        lift: box_run.then(|| {
            LiftTracker::new(TrackerSettings {
                crit: settings.contact,
                pad_side: setup.scene.pad_side,
                max_tau: [0, 1].map(|a| setup.model.arms[a].max_torque),
                dt,
                tau: scenario.timing.tau,
                intermediate_timeout: scenario.timing.intermediate_timeout,
            })
        }),
        recorder: TraceRecorder::with_capacity(n_steps),
        last: LastReading::default(),
    };
    let mut ctrl = Controller::new(
        setup.model.clone(),
        setup.refs.clone(),
        &scenario.gains,
        settings,
    );
    let start = Instant::now();
    {
        let mut list: Vec<&mut dyn Observer> = vec![
            &mut o.guard,
            &mut o.qp,
            &mut o.ratio,
            &mut o.check,
            &mut o.recorder,
            &mut o.last,
        ];
        if let Some(l) = o.lift.as_mut() {
            list.push(l);
        }
        let mut give_up = StopWhenGaveUp;
        list.push(&mut give_up);
        let mut faults = Faults::new(
            &scenario.sensors,
            &scenario.actuators,
            [0, 1].map(|a| setup.model.arms[a].max_torque),
            dt,
            opts.fault_seed,
        );
        drive(&mut plant, &mut ctrl, n_steps, &mut faults, &mut list);
    }
    let wall = start.elapsed().as_secs_f64();
    let mut r = summarize(scenario, opts, &ctrl, o, t_end, wall);
    if box_run {
        record_perturbation(&mut r.summary.lift, scenario, setup, opts, &q0);
    }
    Ok(r)
}

/// The perturbation the run got: the box pose offset from the nominal pose and the largest
/// initial joint offset from the named configuration (0 when it has no name).
fn record_perturbation(
    m: &mut LiftMetrics,
    scenario: &Scenario,
    setup: &Setup,
    opts: &RunOptions,
    q0: &[VecJ; 2],
) {
    m.box_offset_x = setup.scene.box_offset.x;
    m.box_offset_y = setup.scene.box_offset.y;
    m.box_yaw_deg = setup.scene.box_yaw.to_degrees();
    m.joint_perturbation_max_deg = scenario.initial_q(&opts.config).map_or(f64::NAN, |q| {
        (0..2)
            .map(|a| (q0[a] - q[a]).amax().to_degrees())
            .fold(0.0, f64::max)
    });
}

/// The lift metrics of a run and how it ended (`None`: free motion; `Some(None)`: no step
/// recorded). The final box error is taken for runs that neither diverged nor failed the QP.
fn lift_result(
    tracker: Option<LiftTracker>,
    last: Option<SensorReading>,
    ctrl: &Controller,
    t_end: f64,
    failed: bool,
) -> (LiftMetrics, Option<Option<LiftEnd>>) {
    let Some(mut tr) = tracker else {
        return (LiftMetrics::nan(), None);
    };
    if failed {
        return (tr.m, None);
    }
    let end = last.map(|s| {
        tr.finish(&s, ctrl.references(), t_end);
        let (full_contact, held) = tr.contact_state(&s);
        LiftEnd {
            gave_up: ctrl.gave_up(),
            full_contact,
            held,
        }
    });
    (tr.m, Some(end))
}

/// The summary of a finished run: metrics, outcome, statistics.
fn summarize(
    scenario: &Scenario,
    opts: &RunOptions,
    ctrl: &Controller,
    mut o: RunObservers,
    t_end: f64,
    wall: f64,
) -> RunResult {
    let box_run = o.lift.is_some();
    let map_events = o
        .lift
        .as_mut()
        .map(|l| std::mem::take(&mut l.map_events))
        .unwrap_or_default();
    let (diverged, qp_failed) = (o.guard.diverged, o.qp.failed());
    let (mut lift, lift_end) = lift_result(o.lift, o.last.0, ctrl, t_end, diverged || qp_failed);
    let ev = ctrl.events();
    lift.t_leave_ante = ev.t_leave_ante.unwrap_or(f64::NAN);
    lift.t_enter_post = ev.t_enter_post.unwrap_or(f64::NAN);
    if ctrl.settings().variant.has_intermediate_mode() {
        lift.intermediate_duration = lift.t_enter_post - lift.t_leave_ante;
        if ev.t_leave_ante.is_some() {
            lift.intermediate_timed_out = f64::from(u8::from(ev.gave_up || ev.timed_out));
        }
    }
    let end = RunEnd {
        diverged,
        qp_failed,
        qp_failures: o.qp.failures,
        lift: lift_end,
    };
    let outcome = Outcome::classify(&end, &lift, &LiftTolerances::default());
    let (_, errors, q_at) =
        o.check
            .best
            .unwrap_or((0.0, [ArmErrors::default(); 2], [[0.0; NJ]; 2]));
    let (median, max) = o.qp.solve_time_median_max();
    let mut trace = o.recorder.trace;
    record::impact_map_columns(&mut trace, &map_events)
        .expect("the impact-map columns have one value per trace row");
    let summary = Summary {
        scenario: scenario.name.clone(),
        config: opts.config.clone(),
        variant: opts.variant,
        box_present: box_run,
        direction_task: opts.use_direction_task,
        outcome,
        t_end,
        control_period: scenario.timing.control_period,
        n_steps: trace.n_rows(),
        t_check: opts.t_check,
        errors_at_check: errors,
        q_at_check: q_at,
        max_torque_ratio: o.ratio.max_ratio,
        qp_failures: o.qp.failures,
        qp_solve_us_median: median,
        qp_solve_us_max: max,
        qp_iterations_max: o.qp.iterations_max,
        wall_time_s: wall,
        lift,
    };
    RunResult { trace, summary }
}
