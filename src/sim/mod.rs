//! A run: the closed loop of plant and controller at a fixed control period, its observers,
//! metrics and outcome.
//!
//! - [`setup`]: the scene, model and references runs share, and the impact calibration;
//! - [`drive`]: the one closed-loop driver and its small observers;
//! - [`metrics`]: the metric table and the definitions' constants;
//! - [`tracker`]: the lift tracker that computes every metric;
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
pub mod tracker;

pub use classify::{LiftTolerances, RunEnd};
pub use drive::QpSummary;
pub use metrics::{LiftMetrics, MetricDef, IMPACT_SETTLED_DV, METRIC_NAMES, METRIC_TABLE};
pub use setup::{controller_settings, ImpactCalibration, ModeScope, Setup};
pub use tracker::{LiftEnd, LiftState};

use crate::control::qp::QpConfig;
use crate::control::{Controller, StepOutput, Variant};
use crate::interface::SensorReading;
use crate::model::{VecJ, NJ};
use crate::outcome::Outcome;
use crate::plant::Plant;
use crate::scenario::Scenario;
use crate::trace::Trace;
use anyhow::Result;
use drive::{DivergenceGuard, Flow, LastReading, Observer, QpStats, StopWhenGaveUp};
use faults::Faults;
use record::TraceRecorder;
use serde::Serialize;
use std::time::Instant;
use tracker::{LiftTracker, Perturbation, RunClose, TrackerSettings};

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

/// What one run produced, as the tables keep it: ONE record from the simulation to
/// `runs.parquet` (outcome, `error`, metrics, QP columns), `timing.parquet` (the QP times) and
/// `summary.json`.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct RunRecord {
    pub outcome: Outcome,
    /// Why a run ended without a result of its simulation (the `error` column): the runner's
    /// error, the panic, or the measurement behind `infeasible_post_state`.
    #[serde(skip)]
    pub note: Option<String>,
    #[serde(flatten)]
    pub qp: QpSummary,
    /// The metrics (NaN where not applicable, e.g. without the box; null in the tables).
    #[serde(flatten)]
    pub metrics: LiftMetrics,
}

impl RunRecord {
    /// A run that was not simulated: this outcome, NaN metrics, no QP statistics.
    pub fn new(outcome: Outcome) -> Self {
        RunRecord {
            outcome,
            note: None,
            qp: QpSummary::NONE,
            metrics: LiftMetrics::nan(),
        }
    }

    /// A run that ended so, for this reason (the `error` column).
    pub fn noted(outcome: Outcome, note: String) -> Self {
        RunRecord {
            note: Some(note),
            ..RunRecord::new(outcome)
        }
    }
}

/// A run's `summary.json`: who it is, what it measured at `t_check`, and its record.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    pub config: String,
    pub variant: Variant,
    pub box_present: bool,
    pub direction_task: bool,
    pub t_end: f64,
    pub control_period: f64,
    pub n_steps: usize,
    pub t_check: f64,
    /// Tracking errors at `t_check`, per arm (kuka1, kuka2).
    pub errors_at_check: [ArmErrors; 2],
    /// Joint angles at `t_check` (rad), per arm.
    pub q_at_check: [[f64; NJ]; 2],
    /// max over steps, arms and joints of |τ| / τ_max (`peak_tau_ratio`, also without the box).
    pub max_torque_ratio: f64,
    /// Wall time of the closed loop (s), without the setup.
    pub wall_time_s: f64,
    /// The outcome, the QP statistics and the metrics.
    #[serde(flatten)]
    pub record: RunRecord,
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
            Setup::calibrated_for(scenario, &scene, opts.variant.ante_family())?.0
        }
    };
    run_with(scenario, &setup, opts)
}

/// The pad errors and joint angles at the step nearest `t_check`.
#[derive(Clone)]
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
#[derive(Clone)]
struct RunObservers {
    guard: DivergenceGuard,
    qp: QpStats,
    check: CheckSampler,
    /// Every run's metrics (a free-motion run keeps only the torque ratio of them).
    lift: LiftTracker,
    recorder: TraceRecorder,
    last: LastReading,
}

/// Runs the closed loop on a prepared setup (`setup.scene.box_present` decides the box).
pub fn run_with(scenario: &Scenario, setup: &Setup, opts: &RunOptions) -> Result<RunResult> {
    run_controller(scenario, setup, opts, opts.variant.entry())
}

/// [`run_with`] with the controller of a registry row: a row of
/// [`crate::control::CONTROLLERS`], or one built elsewhere (a test's example controller;
/// `opts.variant` then only labels the run).
pub fn run_controller(
    scenario: &Scenario,
    setup: &Setup,
    opts: &RunOptions,
    entry: &crate::control::ControllerEntry,
) -> Result<RunResult> {
    let mut run = RunState::new(scenario, setup, opts, entry)?;
    let start = Instant::now();
    run.drive(&mut |_, _| false);
    let wall = start.elapsed().as_secs_f64();
    Ok(run.finish(scenario, setup, opts, wall))
}

/// The runs of several controller variants that differ in nothing else (the same scenario,
/// setup, initial state and fault seed: `opts` equal but for `variant`), to the same bits as
/// [`run_controller`] for each, with their common prefix simulated once: every variant runs
/// the same ante-impact mode on the same readings until the first reading at which one of
/// their switch policies leaves it (the first detected impact, or τ for `AtNominalTau`). The
/// loop pauses there, before that step's controller step; plant, controller, faults and
/// observers are forked ([`Plant::fork`], [`Controller::fork`]) and each variant goes on from
/// its copy. The rows must be of one ante-impact family (the caller groups them so). A
/// variant whose controller cannot be forked (a QP that needed Clarabel in the prefix) runs
/// on its own from the start. Each result's `wall_time_s` is its own part plus an equal share
/// of the prefix. `keep` turns each result into what the caller keeps as soon as it is done
/// (e.g. without its trace), so that the group's traces are not all held at once.
pub fn run_variants<T>(
    scenario: &Scenario,
    setup: &Setup,
    opts: &[RunOptions],
    entries: &[&crate::control::ControllerEntry],
    mut keep: impl FnMut(RunResult) -> T,
) -> Result<Vec<T>> {
    assert_eq!(opts.len(), entries.len(), "one registry row per variant");
    let Some((first, rest)) = opts.split_first() else {
        return Ok(Vec::new());
    };
    for o in rest {
        let same = RunOptions {
            variant: first.variant,
            ..o.clone()
        };
        anyhow::ensure!(
            same == *first,
            "the runs of a shared prefix differ beyond their variant"
        );
    }
    let mut lead = RunState::new(scenario, setup, first, entries[0])?;
    let policies: Vec<crate::control::SwitchPolicy> = entries.iter().map(|e| e.switch).collect();
    let start = Instant::now();
    lead.drive(&mut |ctrl, s| policies.iter().any(|&p| ctrl.leaves_ante(p, s)));
    let prefix = start.elapsed().as_secs_f64() / opts.len() as f64;
    // one fork at a time from the paused lead (a fork holds a plant, a controller with its
    // references and a trace: one alive at a time keeps memory flat in the variant count)
    let mut out = Vec::with_capacity(opts.len());
    for (o, e) in rest.iter().zip(&entries[1..]) {
        out.push(match lead.fork(e, o.variant) {
            Some(mut run) => {
                let start = Instant::now();
                run.drive(&mut |_, _| false);
                let wall = prefix + start.elapsed().as_secs_f64();
                keep(run.finish(scenario, setup, o, wall))
            }
            None => keep(run_controller(scenario, setup, o, e)?),
        });
    }
    let start = Instant::now();
    lead.drive(&mut |_, _| false);
    let wall = prefix + start.elapsed().as_secs_f64();
    out.insert(0, keep(lead.finish(scenario, setup, first, wall)));
    Ok(out)
}

/// Everything of one run in progress: plant, controller, fault channel, observers and where
/// the loop stands.
struct RunState {
    plant: Plant,
    ctrl: Controller,
    faults: Faults,
    o: RunObservers,
    at: drive::LoopState,
    n_steps: usize,
    t_end: f64,
    q0: [VecJ; 2],
}

impl RunState {
    /// The run of `opts` with the controller of `entry`, at its first step.
    fn new(
        scenario: &Scenario,
        setup: &Setup,
        opts: &RunOptions,
        entry: &crate::control::ControllerEntry,
    ) -> Result<RunState> {
        let q0 = match opts.q0 {
            Some(q) => q,
            None => scenario.initial_q(&opts.config)?,
        };
        let dt = scenario.timing.control_period;
        let default_end = if setup.scene.box_present {
            scenario.timing.post_tf
        } else {
            scenario.timing.ante_tf
        };
        let t_end = opts.t_end.unwrap_or(default_end);
        let n_steps = (t_end / dt).round().max(0.0) as usize;
        let mut plant = Plant::new(&setup.desc, &setup.scene, setup.bases)?;
        plant.set_state(&q0, &[VecJ::zeros(); 2]);
        let settings = controller_settings(scenario, &setup.scene, opts, ModeScope::AllModes);
        let max_tau = [0, 1].map(|a| setup.model.arms[a].max_torque);
        let o = RunObservers {
            guard: DivergenceGuard::new(&setup.model),
            qp: QpStats::with_capacity(n_steps),
            check: CheckSampler {
                t_check: opts.t_check,
                best: None,
            },
            lift: LiftTracker::new(TrackerSettings {
                crit: settings.contact,
                pad_side: setup.scene.pad_side,
                max_tau,
                timing: settings.timing,
            }),
            recorder: TraceRecorder::with_capacity(n_steps),
            last: LastReading::default(),
        };
        let ctrl = Controller::with_entry(setup.model.clone(), setup.refs.clone(), settings, entry);
        let faults = Faults::new(
            &scenario.sensors,
            &scenario.actuators,
            max_tau,
            dt,
            opts.fault_seed,
        );
        Ok(RunState {
            plant,
            ctrl,
            faults,
            o,
            at: drive::LoopState::default(),
            n_steps,
            t_end,
            q0,
        })
    }

    /// Drives the loop on, pausing where `pause` says ([`drive::drive_from`]).
    fn drive(&mut self, pause: &mut dyn FnMut(&Controller, &SensorReading) -> bool) -> bool {
        let o = &mut self.o;
        let mut give_up = StopWhenGaveUp;
        let mut list: [&mut dyn Observer; 7] = [
            &mut o.guard,
            &mut o.qp,
            &mut o.check,
            &mut o.recorder,
            &mut o.last,
            &mut o.lift,
            &mut give_up,
        ];
        drive::drive_from(
            &mut self.plant,
            &mut self.ctrl,
            self.n_steps,
            &mut self.faults,
            &mut list,
            &mut self.at,
            pause,
        )
    }

    /// This run as the run of the registry row `entry` (labelled `variant`) would be at the
    /// same point, if its controller can be forked ([`Controller::fork`]).
    fn fork(&self, entry: &crate::control::ControllerEntry, variant: Variant) -> Option<RunState> {
        Some(RunState {
            ctrl: self.ctrl.fork(entry, variant)?,
            plant: self.plant.fork(),
            faults: self.faults.clone(),
            o: self.o.clone(),
            at: self.at,
            n_steps: self.n_steps,
            t_end: self.t_end,
            q0: self.q0,
        })
    }

    /// The finished run's result (`wall`: its closed loop's wall time, s).
    fn finish(self, scenario: &Scenario, setup: &Setup, opts: &RunOptions, wall: f64) -> RunResult {
        let box_run = setup.scene.box_present;
        let perturbation = box_run.then(|| perturbation(scenario, setup, opts, &self.q0));
        summarize(
            scenario,
            opts,
            &self.ctrl,
            self.o,
            self.t_end,
            wall,
            perturbation,
        )
    }
}

/// The perturbation a box run got: the box pose offset from the nominal pose and the largest
/// initial joint offset from the named configuration (NaN when it has no name).
fn perturbation(
    scenario: &Scenario,
    setup: &Setup,
    opts: &RunOptions,
    q0: &[VecJ; 2],
) -> Perturbation {
    Perturbation {
        box_offset: setup.scene.box_offset,
        box_yaw_deg: setup.scene.box_yaw.to_degrees(),
        joint_max_deg: scenario.initial_q(&opts.config).map_or(f64::NAN, |q| {
            (0..2)
                .map(|a| (q0[a] - q[a]).amax().to_degrees())
                .fold(0.0, f64::max)
        }),
    }
}

/// The summary of a finished run: its record (metrics, outcome, QP statistics) and what it
/// measured at `t_check`.
fn summarize(
    scenario: &Scenario,
    opts: &RunOptions,
    ctrl: &Controller,
    mut o: RunObservers,
    t_end: f64,
    wall: f64,
    perturbation: Option<Perturbation>,
) -> RunResult {
    let map_events = std::mem::take(&mut o.lift.map_events);
    let (diverged, qp_failed) = (o.guard.diverged, o.qp.failed());
    let max_torque_ratio = o.lift.torque_ratio();
    // the final box error is taken for runs that neither diverged nor failed the QP
    let last = o.last.0.filter(|_| !(diverged || qp_failed));
    let (metrics, lift) = o.lift.finish(&RunClose {
        ctrl,
        last: last.as_ref(),
        t_end,
        perturbation,
    });
    let end = RunEnd {
        diverged,
        qp_failed,
        qp_failures: o.qp.failures,
        lift,
    };
    let record = RunRecord {
        outcome: end.outcome(&metrics, &LiftTolerances::default()),
        note: None,
        qp: o.qp.summary(),
        metrics,
    };
    let (_, errors, q_at) =
        o.check
            .best
            .unwrap_or((0.0, [ArmErrors::default(); 2], [[0.0; NJ]; 2]));
    let mut trace = o.recorder.trace;
    record::impact_map_columns(&mut trace, &map_events)
        .expect("the impact-map columns have one value per trace row");
    let summary = Summary {
        scenario: scenario.name.clone(),
        config: opts.config.clone(),
        variant: opts.variant,
        box_present: perturbation.is_some(),
        direction_task: opts.use_direction_task,
        t_end,
        control_period: scenario.timing.control_period,
        n_steps: trace.n_rows(),
        t_check: opts.t_check,
        errors_at_check: errors,
        q_at_check: q_at,
        max_torque_ratio,
        wall_time_s: wall,
        record,
    };
    RunResult { trace, summary }
}
