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
    /// Box pose perturbation of this run (m, rad about z); the post-impact reference stays
    /// the nominal setup's.
    pub box_offset: [f64; 3],
    pub box_yaw: f64,
    /// Explicit initial joint angles (rad), e.g. a sweep's randomly perturbed configuration;
    /// `None`: the scenario's configuration named `config`. `config` labels the run either way.
    pub q0: Option<[crate::model::VecJ; 2]>,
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
            box_offset: [0.0; 3],
            box_yaw: 0.0,
            q0: None,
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
    /// The setup with the post-impact reference from the scenario file's post-impact state
    /// (for free-motion runs, where no impact happens).
    pub fn new(scenario: &Scenario, box_present: bool) -> Result<Setup> {
        let mut scene = scenario.scene()?;
        scene.box_present = box_present;
        let desc = scene.arm_description()?;
        let bases = scene.mounting.bases(&desc);
        let model = scene.model()?;
        let refs = build(&model, &scenario.ante_spec()?, &scenario.post_spec(&scene))
            .context("building the reference trajectories")?
            .with_sample_table(scene.dt, sample_horizon(scenario));
        Ok(Setup {
            scene,
            desc,
            bases,
            model,
            refs,
        })
    }
}

/// The measured impact of a setup's nominal case (sec 4.2): when it happened, when it was
/// complete, and the post-impact task state read there.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct ImpactCalibration {
    pub t_first_contact: f64,
    /// First step after which both pads are in full surface contact and the box velocity
    /// changes by less than [`IMPACT_SETTLED_DV`] per step.
    pub t_complete: f64,
    pub box_pos: [f64; 3],
    pub box_vel: [f64; 3],
    pub box_angvel: [f64; 3],
    pub dir: [[f64; 3]; 2],
    pub dirvel: [[f64; 3]; 2],
}

/// How far the references' sample cache reaches: the longest run of the scenario.
fn sample_horizon(scenario: &Scenario) -> f64 {
    scenario.timing.ante_tf.max(scenario.timing.post_tf)
}

/// Box velocity change per control step below which the impact counts as complete (m/s).
pub const IMPACT_SETTLED_DV: f64 = 2e-3;

impl Setup {
    /// The setup of a box-lift scenario with the post-impact reference made compatible with
    /// this simulator's impact (sec 3.3.1, 4.2): simulate the nominal configuration tracking
    /// the extended ante-impact reference into the impact, detect the impact's completion,
    /// read the post-impact task state there and build the post-impact reference through it.
    pub fn calibrated(
        scenario: &Scenario,
        scene: &SceneConfig,
    ) -> Result<(Setup, ImpactCalibration)> {
        let mut nominal = scene.clone();
        nominal.box_offset = nalgebra::Vector3::zeros();
        nominal.box_yaw = 0.0;
        nominal.box_present = true;
        let desc = nominal.arm_description()?;
        let bases = nominal.mounting.bases(&desc);
        let model = nominal.model()?;
        let post_spec = scenario.post_spec(&nominal);
        let refs = build(&model, &scenario.ante_spec()?, &post_spec)
            .context("building the reference trajectories")?;
        let q0 = scenario.initial_q("nominal")?;
        let mut plant = Plant::new(&desc, &nominal, bases)?;
        plant.set_state(&q0, &[crate::model::VecJ::zeros(); 2]);
        let settings = controller_settings(
            scenario,
            &nominal,
            Variant::OpenLoop,
            true,
            QpConfig::default(),
            true,
        );
        let crit = settings.contact;
        let mut ctrl = Controller::new(model.clone(), refs.clone(), &scenario.gains, settings);
        let dt = scenario.timing.control_period;
        let n = (scenario.timing.ante_tf / dt).round() as usize;
        let mut first = None;
        let mut prev_v: Option<nalgebra::Vector3<f64>> = None;
        let mut found = None;
        drive(
            &mut plant,
            &mut ctrl,
            n,
            |s| {
                if first.is_none() && (crit.in_contact(&s.pads[0]) || crit.in_contact(&s.pads[1])) {
                    first = Some(s.t);
                }
                if first.is_some() {
                    let full = (0..2).all(|a| crit.full_contact(&s.pads[a], nominal.pad_side));
                    let settled =
                        prev_v.is_some_and(|v| (s.box_linvel - v).norm() < IMPACT_SETTLED_DV);
                    if full && settled {
                        found = Some(*s);
                        return false;
                    }
                }
                prev_v = Some(s.box_linvel);
                true
            },
            |_, _, _| true,
        );
        let (Some(t1), Some(s)) = (first, found) else {
            anyhow::bail!(
                "the nominal run of scenario `{}` did not complete an impact with full surface contact on both pads before t = {} s",
                scenario.name, scenario.timing.ante_tf
            );
        };
        let mut d = model.data();
        model.update(&mut d, &s.q, &s.dq);
        let mut dirs = [(nalgebra::Vector3::zeros(), nalgebra::Vector3::zeros()); 2];
        for (a, dd) in dirs.iter_mut().enumerate() {
            let u = d.arms[a].o_m[crate::model::LINK4].r * refs.u_body[a];
            *dd = (u, d.arms[a].omega[crate::model::LINK4].cross(&u));
        }
        let mut spec = post_spec;
        spec.t_state = s.t;
        spec.state.box_pos = s.box_pose.p;
        spec.state.box_vel = s.box_linvel;
        spec.state.box_rot = s.box_pose.r;
        spec.state.box_angvel = s.box_angvel;
        spec.state.dir = Some(dirs);
        let refs = build(&model, &scenario.ante_spec()?, &spec)
            .context("building the post-impact reference through the measured impact state")?
            .with_sample_table(nominal.dt, sample_horizon(scenario));
        let v3 = |v: &nalgebra::Vector3<f64>| [v.x, v.y, v.z];
        let cal = ImpactCalibration {
            t_first_contact: t1,
            t_complete: s.t,
            box_pos: v3(&s.box_pose.p),
            box_vel: v3(&s.box_linvel),
            box_angvel: v3(&s.box_angvel),
            dir: [v3(&dirs[0].0), v3(&dirs[1].0)],
            dirvel: [v3(&dirs[0].1), v3(&dirs[1].1)],
        };
        let mut scene = scene.clone();
        scene.box_present = true;
        let desc = scene.arm_description()?;
        let bases = scene.mounting.bases(&desc);
        Ok((
            Setup {
                scene,
                desc,
                bases,
                model,
                refs,
            },
            cal,
        ))
    }
}

/// Controller settings for a scenario.
pub fn controller_settings(
    scenario: &Scenario,
    scene: &SceneConfig,
    variant: Variant,
    use_direction_task: bool,
    qp: QpConfig,
    ante_only: bool,
) -> ControllerSettings {
    let t = &scenario.timing;
    let post = crate::control::post::PostSettings {
        friction: scene.friction,
        box_position: scenario.gains.position,
        box_orientation: scenario.gains.orientation,
        ..Default::default()
    };
    ControllerSettings {
        use_direction_task,
        variant,
        qp,
        post,
        pad_side: scene.pad_side,
        dt: t.control_period,
        tau: t.tau,
        ante_tf: t.ante_tf,
        ante_only,
        ..ControllerSettings::default()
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
    /// Box-lift metrics (NaN where not applicable, e.g. without the box).
    #[serde(flatten)]
    pub lift: LiftMetrics,
}

/// Metrics of a box-lift run (issue "full lift"; NaN where not applicable).
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct LiftMetrics {
    pub t_first_impact: f64,
    pub t_full_contact: f64,
    pub intermediate_duration: f64,
    pub impact_events_kuka1: f64,
    pub impact_events_kuka2: f64,
    pub peak_pos_err_ante: f64,
    pub peak_pos_err_post: f64,
    pub peak_ori_err_ante: f64,
    pub peak_ori_err_post: f64,
    pub peak_dir_err_ante: f64,
    pub peak_dir_err_post: f64,
    pub peak_tau: f64,
    pub peak_tau_jump: f64,
    pub peak_contact_force: f64,
    pub final_box_pos_err: f64,
    pub final_box_ori_err: f64,
    pub impact_map_vel_err: f64,
    /// The same for the box's linear velocity only.
    pub impact_map_box_vel_err: f64,
    /// Largest slide of a pad on the box after full contact (m).
    pub max_pad_slip: f64,
    /// Time the controller left the ante mode / entered the post mode.
    pub t_leave_ante: f64,
    pub t_enter_post: f64,
}

impl LiftMetrics {
    fn nan() -> Self {
        let n = f64::NAN;
        LiftMetrics {
            t_first_impact: n,
            t_full_contact: n,
            intermediate_duration: n,
            impact_events_kuka1: n,
            impact_events_kuka2: n,
            peak_pos_err_ante: n,
            peak_pos_err_post: n,
            peak_ori_err_ante: n,
            peak_ori_err_post: n,
            peak_dir_err_ante: n,
            peak_dir_err_post: n,
            peak_tau: n,
            peak_tau_jump: n,
            peak_contact_force: n,
            final_box_pos_err: n,
            final_box_ori_err: n,
            impact_map_vel_err: n,
            impact_map_box_vel_err: n,
            max_pad_slip: n,
            t_leave_ante: n,
            t_enter_post: n,
        }
    }

    /// (name, value) pairs in a fixed order (the sweep's metric columns).
    pub fn pairs(&self) -> [(&'static str, f64); 21] {
        [
            ("t_first_impact", self.t_first_impact),
            ("t_full_contact", self.t_full_contact),
            ("intermediate_duration", self.intermediate_duration),
            ("impact_events_kuka1", self.impact_events_kuka1),
            ("impact_events_kuka2", self.impact_events_kuka2),
            ("peak_pos_err_ante", self.peak_pos_err_ante),
            ("peak_pos_err_post", self.peak_pos_err_post),
            ("peak_ori_err_ante", self.peak_ori_err_ante),
            ("peak_ori_err_post", self.peak_ori_err_post),
            ("peak_dir_err_ante", self.peak_dir_err_ante),
            ("peak_dir_err_post", self.peak_dir_err_post),
            ("peak_tau", self.peak_tau),
            ("peak_tau_jump", self.peak_tau_jump),
            ("peak_contact_force", self.peak_contact_force),
            ("final_box_pos_err", self.final_box_pos_err),
            ("final_box_ori_err", self.final_box_ori_err),
            ("impact_map_vel_err", self.impact_map_vel_err),
            ("impact_map_box_vel_err", self.impact_map_box_vel_err),
            ("max_pad_slip", self.max_pad_slip),
            ("t_leave_ante", self.t_leave_ante),
            ("t_enter_post", self.t_enter_post),
        ]
    }
}

/// Running computation of the lift metrics from the sensor readings and the controller's
/// telemetry (the simulator's internals are not needed).
struct LiftTracker {
    m: LiftMetrics,
    crit: crate::control::detect::ContactCriteria,
    pad_side: f64,
    in_contact: [bool; 2],
    episode_max_points: [usize; 2],
    events: [u32; 2],
    prev_tau: Option<[crate::model::VecJ; 2]>,
    prev_state: Option<SensorReading>,
    impact_pred: Option<crate::model::impact::VecV>,
    slip_ref: Option<[nalgebra::Vector3<f64>; 2]>,
}

fn fmax(a: f64, b: f64) -> f64 {
    if a.is_nan() {
        b
    } else {
        a.max(b)
    }
}

impl LiftTracker {
    fn new(crit: crate::control::detect::ContactCriteria, pad_side: f64) -> Self {
        LiftTracker {
            m: LiftMetrics::nan(),
            crit,
            pad_side,
            in_contact: [false; 2],
            episode_max_points: [0; 2],
            events: [0; 2],
            prev_tau: None,
            prev_state: None,
            impact_pred: None,
            slip_ref: None,
        }
    }

    fn observe(&mut self, s: &SensorReading, cmd: &TorqueCommand, ctrl: &Controller) {
        let model = ctrl.model();
        // contact onsets and new contact points (point → line → surface: separate impacts)
        for a in 0..2 {
            let c = &s.pads[a];
            let now = self.crit.in_contact(c);
            let counted = (0..c.n_points.min(c.points.len()))
                .filter(|&i| c.point_normal_forces[i] > self.crit.point_force_min)
                .count();
            if now && (!self.in_contact[a] || counted > self.episode_max_points[a]) {
                self.events[a] += 1;
                self.episode_max_points[a] = counted;
            }
            self.in_contact[a] = now;
            self.m.peak_contact_force = fmax(self.m.peak_contact_force, c.normal_force);
        }
        self.m.impact_events_kuka1 = self.events[0] as f64;
        self.m.impact_events_kuka2 = self.events[1] as f64;
        let any = self.in_contact[0] || self.in_contact[1];
        if any && self.m.t_first_impact.is_nan() {
            self.m.t_first_impact = s.t;
            // rigid impact map from the state just before the impact
            if let Some(p) = &self.prev_state {
                self.impact_pred = crate::model::impact::impact_map(
                    model,
                    &p.q,
                    &p.dq,
                    &p.box_pose,
                    &p.box_linvel,
                    &p.box_angvel,
                );
            }
        }
        let full = (0..2).all(|a| self.crit.full_contact(&s.pads[a], self.pad_side));
        if full && self.m.t_full_contact.is_nan() && !self.m.t_first_impact.is_nan() {
            self.m.t_full_contact = s.t;
        }
        // impact complete (same criterion as the calibration): compare with the rigid map
        if let (Some(pred), Some(p)) = (self.impact_pred, &self.prev_state) {
            let settled = (s.box_linvel - p.box_linvel).norm() < IMPACT_SETTLED_DV;
            if full && settled && self.m.impact_map_vel_err.is_nan() {
                let mut sim = crate::model::impact::VecV::zeros();
                for a in 0..2 {
                    sim.fixed_rows_mut::<7>(7 * a).copy_from(&s.dq[a]);
                }
                sim.fixed_rows_mut::<3>(14).copy_from(&s.box_linvel);
                sim.fixed_rows_mut::<3>(17).copy_from(&s.box_angvel);
                self.m.impact_map_vel_err = (sim - pred).norm() / pred.norm().max(1e-9);
                let bp = nalgebra::Vector3::new(pred[14], pred[15], pred[16]);
                self.m.impact_map_box_vel_err = (s.box_linvel - bp).norm() / bp.norm().max(1e-9);
            }
        }
        // pad positions in the box frame: slip after full contact
        if !self.m.t_full_contact.is_nan() {
            let inv = s.box_pose.inverse();
            // the controller already evaluated the pads at the measured state this step
            let tm = ctrl.telemetry();
            let rel = [0, 1].map(|a| inv.transform_point(&tm[a].pos));
            match self.slip_ref {
                None => self.slip_ref = Some(rel),
                Some(r0) => {
                    for a in 0..2 {
                        let mut dv = rel[a] - r0[a];
                        dv.y = 0.0; // along the face only (box y is the face normal)
                        self.m.max_pad_slip = fmax(self.m.max_pad_slip, dv.norm());
                    }
                    if self.m.max_pad_slip.is_nan() {
                        self.m.max_pad_slip = 0.0;
                    }
                }
            }
        }
        // task errors before / after the first impact
        let tm = ctrl.telemetry();
        let bt = ctrl.box_telemetry();
        let before = self.m.t_first_impact.is_nan();
        let (pe, oe, de) = if bt.active {
            (bt.pos_err, bt.ori_err, tm[0].dir_err.max(tm[1].dir_err))
        } else {
            (
                tm[0].pos_err.max(tm[1].pos_err),
                tm[0].ori_err.max(tm[1].ori_err),
                tm[0].dir_err.max(tm[1].dir_err),
            )
        };
        if before {
            self.m.peak_pos_err_ante = fmax(self.m.peak_pos_err_ante, pe);
            self.m.peak_ori_err_ante = fmax(self.m.peak_ori_err_ante, oe);
            self.m.peak_dir_err_ante = fmax(self.m.peak_dir_err_ante, de);
        } else {
            self.m.peak_pos_err_post = fmax(self.m.peak_pos_err_post, pe);
            self.m.peak_ori_err_post = fmax(self.m.peak_ori_err_post, oe);
            self.m.peak_dir_err_post = fmax(self.m.peak_dir_err_post, de);
        }
        for a in 0..2 {
            self.m.peak_tau = fmax(self.m.peak_tau, cmd.tau[a].amax());
            if let Some(p) = &self.prev_tau {
                self.m.peak_tau_jump = fmax(self.m.peak_tau_jump, (cmd.tau[a] - p[a]).amax());
            }
        }
        self.prev_tau = Some(cmd.tau);
        self.prev_state = Some(*s);
    }
}

/// A finished run.
#[derive(Clone, Debug)]
pub struct RunResult {
    pub trace: Trace,
    pub summary: Summary,
}

/// Builds the setup and runs.
pub fn run(scenario: &Scenario, opts: &RunOptions) -> Result<RunResult> {
    let setup = if opts.box_present {
        let mut scene = scenario.scene()?;
        scene.box_offset = nalgebra::Vector3::from(opts.box_offset);
        scene.box_yaw = opts.box_yaw;
        Setup::calibrated(scenario, &scene)?.0
    } else {
        Setup::new(scenario, false)?
    };
    run_with(scenario, &setup, opts)
}

/// The closed loop, the one place where plant and controller meet: every control period
/// `s = plant.sense()`; stop if `before(&s)` is false; `cmd = controller.step(&s)`; stop if
/// `after(&s, &cmd, controller)` is false; `plant.step(&cmd)`.
fn drive(
    plant: &mut Plant,
    ctrl: &mut Controller,
    n_steps: usize,
    mut before: impl FnMut(&SensorReading) -> bool,
    mut after: impl FnMut(&SensorReading, &TorqueCommand, &Controller) -> bool,
) {
    for _ in 0..n_steps {
        let s = plant.sense();
        if !before(&s) {
            return;
        }
        let cmd = ctrl.step(&s).command;
        if !after(&s, &cmd, ctrl) {
            return;
        }
        plant.step(&cmd);
    }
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
    plant.set_state(&q0, &[crate::model::VecJ::zeros(); 2]);
    let settings = controller_settings(
        scenario,
        &setup.scene,
        opts.variant,
        opts.use_direction_task,
        opts.qp.clone(),
        false,
    );
    let mut tracker = LiftTracker::new(settings.contact, setup.scene.pad_side);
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
    let mut consecutive_failures = 0;
    let mut max_consecutive_failures = 0;
    let mut iters_max = 0;
    let mut diverged = false;
    let mut check: Option<(f64, [ArmErrors; 2], [[f64; NJ]; 2])> = None;
    let max_tau = [
        setup.model.arms[0].max_torque,
        setup.model.arms[1].max_torque,
    ];
    let limits = [
        (setup.model.arms[0].lower, setup.model.arms[0].upper),
        (setup.model.arms[1].lower, setup.model.arms[1].upper),
    ];
    let mut last: Option<SensorReading> = None;
    let start = Instant::now();
    drive(
        &mut plant,
        &mut ctrl,
        n_steps,
        |s| {
            let finite =
                s.q.iter()
                    .chain(&s.dq)
                    .all(|v| v.iter().all(|x| x.is_finite()))
                    && s.box_pose.p.iter().all(|x| x.is_finite());
            let within = (0..2).all(|a| {
                (0..NJ).all(|j| {
                    s.q[a][j] >= limits[a].0[j] - 0.01 && s.q[a][j] <= limits[a].1[j] + 0.01
                })
            });
            diverged = !finite || !within;
            !diverged
        },
        |s, cmd, ctrl| {
            let rep = ctrl.last_qp();
            if !rep.status.is_ok() {
                failures += 1;
                consecutive_failures += 1;
                max_consecutive_failures = max_consecutive_failures.max(consecutive_failures);
            } else {
                consecutive_failures = 0;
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
            if box_run {
                tracker.observe(s, cmd, ctrl);
            }
            record(&mut trace, s, cmd, ctrl);
            last = Some(*s);
            !ctrl.gave_up()
        },
    );
    let wall = start.elapsed().as_secs_f64();
    let mut sorted = solve_us.clone();
    sorted.sort_by(f64::total_cmp);
    let median = if sorted.is_empty() {
        0.0
    } else {
        sorted[sorted.len() / 2]
    };
    let (_, errors, q_at) = check.unwrap_or((0.0, [ArmErrors::default(); 2], [[0.0; NJ]; 2]));
    let ev = ctrl.events();
    let mut lift = tracker.m.clone();
    lift.t_leave_ante = ev.t_leave_ante.unwrap_or(f64::NAN);
    lift.t_enter_post = ev.t_enter_post.unwrap_or(f64::NAN);
    if ctrl.settings().variant.has_intermediate_mode() {
        lift.intermediate_duration = lift.t_enter_post - lift.t_leave_ante;
    }
    let qp_failed = max_consecutive_failures >= 10 || failures * 20 > solve_us.len().max(1);
    let outcome = if diverged {
        "diverged".to_string()
    } else if qp_failed {
        "qp_failed".to_string()
    } else if !box_run {
        if failures > 0 {
            "qp_failures".to_string()
        } else {
            "ok".to_string()
        }
    } else {
        lift_outcome(&ctrl, &mut lift, last.as_ref(), &tracker, t_end)
    };
    let summary = Summary {
        scenario: scenario.name.clone(),
        config: opts.config.clone(),
        variant: opts.variant.as_str().into(),
        box_present: box_run,
        direction_task: opts.use_direction_task,
        outcome,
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
        lift,
    };
    Ok(RunResult { trace, summary })
}

/// Outcome of a box-lift run (see the README): `lifted`, `slipped`, `dropped`,
/// `no_full_contact`, `off_target` (held, but not within the target tolerances).
fn lift_outcome(
    ctrl: &Controller,
    m: &mut LiftMetrics,
    last: Option<&SensorReading>,
    tr: &LiftTracker,
    t_end: f64,
) -> String {
    let Some(s) = last else {
        return "diverged".into();
    };
    let r = ctrl.references().post_at(t_end);
    m.final_box_pos_err = (s.box_pose.p - r.box_pos.pos).norm();
    m.final_box_ori_err = crate::math::so3::log(&(s.box_pose.r.transpose() * r.box_ori.rot)).norm();
    if ctrl.gave_up() || m.t_full_contact.is_nan() {
        return "no_full_contact".into();
    }
    let full_now = (0..2).all(|a| tr.crit.full_contact(&s.pads[a], tr.pad_side));
    let held = (0..2).all(|a| tr.crit.in_contact(&s.pads[a]));
    if m.final_box_pos_err <= 0.01 && m.final_box_ori_err <= 0.05 && full_now {
        return "lifted".into();
    }
    if m.max_pad_slip > 0.01 {
        return "slipped".into();
    }
    if !held {
        return "dropped".into();
    }
    "off_target".into()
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
    tr.put_mat3(|| "box_rot".into(), &s.box_pose.r);
    tr.put_vec3(|| "box_angvel".into(), &s.box_angvel);
    let bt = ctrl.box_telemetry();
    let nan3 = nalgebra::Vector3::from_element(f64::NAN);
    let (rp, rv, rr, rw) = match (bt.active, bt.ref_pos, bt.ref_ori) {
        (true, Some(p), Some(o)) => (p.pos, p.vel, o.rot, o.angvel),
        _ => (nan3, nan3, nalgebra::Matrix3::from_element(f64::NAN), nan3),
    };
    tr.put_vec3(|| "ref_box_pos".into(), &rp);
    tr.put_vec3(|| "ref_box_vel".into(), &rv);
    tr.put_mat3(|| "ref_box_rot".into(), &rr);
    tr.put_vec3(|| "ref_box_angvel".into(), &rw);
    tr.put_f64(
        || "box_pos_err".into(),
        if bt.active { bt.pos_err } else { f64::NAN },
    );
    tr.put_f64(
        || "box_ori_err".into(),
        if bt.active { bt.ori_err } else { f64::NAN },
    );
    // the active position task's error: pads (norm over both arms) before the post-impact
    // mode, the box after
    let tm = ctrl.telemetry();
    let active = if bt.active {
        bt.pos_err
    } else {
        tm[0].pos_err.hypot(tm[1].pos_err)
    };
    tr.put_f64(|| "task_pos_err".into(), active);
    for (k, name) in ["x", "y", "z"].iter().enumerate() {
        tr.put_f64(
            || format!("qp_box_acc_{name}"),
            if bt.active {
                bt.qp_box_acc[k]
            } else {
                f64::NAN
            },
        );
        tr.put_f64(
            || format!("qp_box_angacc_{name}"),
            if bt.active {
                bt.qp_box_acc[3 + k]
            } else {
                f64::NAN
            },
        );
    }
    for (a, arm) in ARM_NAMES.iter().enumerate() {
        let c = &s.pads[a];
        tr.put_f64(|| format!("{arm}_contact_normal_force"), c.normal_force);
        tr.put_f64(
            || format!("{arm}_contact_tangential_force"),
            c.tangential_force,
        );
        tr.put_u32(|| format!("{arm}_contact_points"), c.n_points as u32);
        tr.put_f64(
            || format!("{arm}_qp_normal_force"),
            if bt.active {
                bt.qp_normal_force[a]
            } else {
                f64::NAN
            },
        );
    }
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
