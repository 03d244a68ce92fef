//! The closed loop, the one place where plant and controller meet, and the small observers
//! that watch it (in the manner of Drake's `Simulator` with monitors and loggers).
//!
//! Every control period: `s = plant.sense()`; every observer's [`Observer::before`];
//! `out = controller.step(&faults.sense(&s))`; every observer's [`Observer::after`];
//! `plant.step(&faults.actuate(&out.command))`. A [`Flow::Stop`] from any observer ends the run
//! at that point (the remaining observers of that phase still see the step). The controller only
//! ever sees the [`SensorReading`] as the [`Faults`] deliver it; the observers see the true one.

use crate::control::{Controller, StepOutput};
use crate::interface::SensorReading;
use crate::model::{Model, NJ};
use crate::plant::Plant;
use crate::sim::faults::Faults;

/// Whether the loop goes on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Flow {
    Continue,
    Stop,
}

/// Something that watches the closed loop.
pub trait Observer {
    /// On the sensed state, before the controller step (`Stop`: end before stepping).
    fn before(&mut self, _s: &SensorReading) -> Flow {
        Flow::Continue
    }
    /// After the controller step (its output `out`), before the plant step (`Stop`: end
    /// without stepping).
    fn after(&mut self, _s: &SensorReading, _out: &StepOutput, _ctrl: &Controller) -> Flow {
        Flow::Continue
    }
}

/// Runs the closed loop for at most `n_steps` control periods, through the fault channel
/// `faults` ([`Faults::none`]: a perfect boundary).
pub fn drive(
    plant: &mut Plant,
    ctrl: &mut Controller,
    n_steps: usize,
    faults: &mut Faults,
    observers: &mut [&mut dyn Observer],
) {
    let mut at = LoopState::default();
    drive_from(
        plant,
        ctrl,
        n_steps,
        faults,
        observers,
        &mut at,
        &mut |_, _| false,
    );
}

/// Where a closed loop stands: the index of the step it is in and, if [`drive_from`] paused
/// there, that step's true and delivered readings (sensed, seen by every observer's `before`,
/// passed through the faults) that the controller has not seen yet; or that it ended.
#[derive(Clone, Copy, Debug, Default)]
pub struct LoopState {
    pub step: usize,
    pub pending: Option<(SensorReading, SensorReading)>,
    /// An observer stopped the run.
    pub stopped: bool,
}

/// [`drive`] from `at`, pausing before the controller step of the first reading for which
/// `pause(ctrl, delivered reading)` holds (true: paused, `at.pending` holds the readings; false:
/// the run ended). Paused and resumed, it runs the same steps as [`drive`] in one go.
pub fn drive_from(
    plant: &mut Plant,
    ctrl: &mut Controller,
    n_steps: usize,
    faults: &mut Faults,
    observers: &mut [&mut dyn Observer],
    at: &mut LoopState,
    pause: &mut dyn FnMut(&Controller, &SensorReading) -> bool,
) -> bool {
    while !at.stopped && at.step < n_steps {
        let (s, delivered) = match at.pending.take() {
            Some(p) => p,
            None => {
                let s = plant.sense();
                if any_stop(observers.iter_mut().map(|o| o.before(&s))) {
                    at.stopped = true;
                    return false;
                }
                let delivered = faults.sense(&s).into_owned();
                if pause(ctrl, &delivered) {
                    at.pending = Some((s, delivered));
                    return true;
                }
                (s, delivered)
            }
        };
        let out = ctrl.step(&delivered);
        if any_stop(observers.iter_mut().map(|o| o.after(&s, &out, ctrl))) {
            at.stopped = true;
            return false;
        }
        plant.step(&faults.actuate(&out.command));
        at.step += 1;
    }
    false
}

/// Runs every flow of the iterator (no short circuit); whether any said stop.
fn any_stop(flows: impl Iterator<Item = Flow>) -> bool {
    flows.fold(false, |stop, f| stop | (f == Flow::Stop))
}

/// Stops the run on a non-finite state or a joint beyond its limit (+0.01 rad): outcome
/// `diverged`.
#[derive(Clone)]
pub struct DivergenceGuard {
    limits: [([f64; NJ], [f64; NJ]); 2],
    pub diverged: bool,
}

impl DivergenceGuard {
    pub fn new(model: &Model) -> Self {
        let l = |a: usize| (model.arms[a].lower, model.arms[a].upper);
        DivergenceGuard {
            limits: [l(0), l(1)],
            diverged: false,
        }
    }
}

impl Observer for DivergenceGuard {
    fn before(&mut self, s: &SensorReading) -> Flow {
        let finite =
            s.q.iter()
                .chain(&s.dq)
                .all(|v| v.iter().all(|x| x.is_finite()))
                && s.box_pose.p.iter().all(|x| x.is_finite());
        let lim = &self.limits;
        let within = (0..2).all(|a| {
            (0..NJ).all(|j| s.q[a][j] >= lim[a].0[j] - 0.01 && s.q[a][j] <= lim[a].1[j] + 0.01)
        });
        self.diverged = !finite || !within;
        if self.diverged {
            Flow::Stop
        } else {
            Flow::Continue
        }
    }
}

/// QP statistics of a run: failed solves (total and longest streak), iterations, solve times.
#[derive(Clone, Default)]
pub struct QpStats {
    pub failures: usize,
    consecutive: usize,
    pub max_consecutive: usize,
    pub iterations_max: u32,
    /// Solve time of every step (µs).
    pub solve_us: Vec<f64>,
}

impl QpStats {
    pub fn with_capacity(n: usize) -> Self {
        QpStats {
            solve_us: Vec::with_capacity(n),
            ..QpStats::default()
        }
    }

    /// ≥ 10 consecutive failed solves or > 5 % of all: outcome `qp_failed`.
    pub fn failed(&self) -> bool {
        self.max_consecutive >= 10 || self.failures * 20 > self.solve_us.len().max(1)
    }

    /// (median, max) solve time (µs; 0 without steps).
    pub fn solve_time_median_max(&self) -> (f64, f64) {
        let mut sorted = self.solve_us.clone();
        sorted.sort_by(f64::total_cmp);
        let median = crate::math::stats::quantile(&sorted, 0.5).unwrap_or(0.0);
        (median, sorted.last().copied().unwrap_or(0.0))
    }

    /// What the run record keeps of them.
    pub fn summary(&self) -> QpSummary {
        let (median, max) = self.solve_time_median_max();
        QpSummary {
            failures: self.failures as u64,
            iterations_max: u64::from(self.iterations_max),
            solve_us_median: median,
            solve_us_max: max,
        }
    }
}

/// A run's QP statistics as its record keeps them (`runs.parquet`: `qp_failures`,
/// `qp_max_iterations`; `timing.parquet`: the solve times; `summary.json`: all four).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct QpSummary {
    /// Failed solves.
    #[serde(rename = "qp_failures")]
    pub failures: u64,
    /// Most iterations of one solve.
    #[serde(rename = "qp_iterations_max")]
    pub iterations_max: u64,
    /// Median and largest solve time (µs; wall-clock: never in runs.parquet).
    #[serde(rename = "qp_solve_us_median")]
    pub solve_us_median: f64,
    #[serde(rename = "qp_solve_us_max")]
    pub solve_us_max: f64,
}

impl QpSummary {
    /// No solve (a run that was not simulated): no failures, no iterations, no times (NaN).
    pub const NONE: QpSummary = QpSummary {
        failures: 0,
        iterations_max: 0,
        solve_us_median: f64::NAN,
        solve_us_max: f64::NAN,
    };
}

impl Observer for QpStats {
    fn after(&mut self, _s: &SensorReading, out: &StepOutput, _ctrl: &Controller) -> Flow {
        let rep = out.qp;
        if rep.status.is_ok() {
            self.consecutive = 0;
        } else {
            self.failures += 1;
            self.consecutive += 1;
            self.max_consecutive = self.max_consecutive.max(self.consecutive);
        }
        self.iterations_max = self.iterations_max.max(rep.iterations);
        self.solve_us.push(rep.solve_us);
        Flow::Continue
    }
}

/// The last sensor reading the controller acted on.
#[derive(Clone, Default)]
pub struct LastReading(pub Option<SensorReading>);

impl Observer for LastReading {
    fn after(&mut self, s: &SensorReading, _out: &StepOutput, _ctrl: &Controller) -> Flow {
        self.0 = Some(*s);
        Flow::Continue
    }
}

/// Stops the run when the controller gave up (the intermediate mode timed out).
pub struct StopWhenGaveUp;

impl Observer for StopWhenGaveUp {
    fn after(&mut self, _s: &SensorReading, _out: &StepOutput, ctrl: &Controller) -> Flow {
        if ctrl.gave_up() {
            Flow::Stop
        } else {
            Flow::Continue
        }
    }
}
