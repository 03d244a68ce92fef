//! The lift tracker: the observer that computes the metrics of [`super::metrics`] from the
//! sensor readings and the controller's telemetry during a run (the simulator's internals are
//! not needed), and assembles them at its end ([`LiftTracker::finish`]): every metric is set
//! here.

use super::drive::{Flow, Observer};
use super::metrics::{
    fmax, impact_complete, pad_box_motion, pad_box_motion_of, LiftMetrics, PadBoxMotion, PadMotion,
    FEASIBILITY_WINDOW, LATE_WINDOW, PEAKING_LEAD, PEAKING_TAIL, POST_ENTRY_WINDOW, SATURATION,
    SUSTAIN_WINDOW,
};
use crate::control::detect::ContactCriteria;
use crate::control::{Controller, StepOutput, Timing};
use crate::interface::{SensorReading, TorqueCommand};
use crate::model::impact::{generalized_velocity, ImpactSystem, VecV};
use crate::model::{VecJ, NJ};
use nalgebra::Vector3;

/// What the lift tracker needs to know of the run besides the readings.
#[derive(Clone, Copy, Debug)]
pub struct TrackerSettings {
    pub crit: ContactCriteria,
    pub pad_side: f64,
    /// Joint torque limits per arm (N m).
    pub max_tau: [[f64; NJ]; 2],
    /// The controller's timing: the control period Δt, the nominal impact time τ and the
    /// longest intermediate mode (it bounds every variant's post-impact entry, and so the end
    /// of the [`PeakingWindow`]).
    pub timing: Timing,
}

/// How a box-lift run ended at its last step, besides its metrics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LiftEnd {
    /// The controller gave up (the intermediate mode timed out).
    pub gave_up: bool,
    /// Both pads in full surface contact at the last step.
    pub full_contact: bool,
    /// Both pads in contact at the last step.
    pub held: bool,
}

/// The box side of a run's end.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LiftState {
    /// Free motion: no box.
    NoBox,
    /// A box run without a last step to judge: it recorded no step, or it diverged or failed
    /// the QP.
    NoLastStep,
    /// A box run's last step.
    Ended(LiftEnd),
}

/// The perturbation a run got: the box pose offset from the nominal pose and the largest
/// initial joint offset from the named configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Perturbation {
    /// Box position offset (m).
    pub box_offset: Vector3<f64>,
    /// Box yaw offset (deg).
    pub box_yaw_deg: f64,
    /// Largest initial joint-angle offset (deg; NaN when the configuration has no name).
    pub joint_max_deg: f64,
}

/// What the end of a run adds to the metrics.
pub struct RunClose<'a> {
    pub ctrl: &'a Controller,
    /// The last reading the controller acted on, for a run to judge (`None`: it recorded no
    /// step, or it diverged or failed the QP).
    pub last: Option<&'a SensorReading>,
    /// End time of the run (s): the final box error is taken against the reference there.
    pub t_end: f64,
    /// The box run's perturbation (`None`: free motion).
    pub perturbation: Option<Perturbation>,
}

/// The window of the fed-back error metrics, the same for every variant of a pair:
/// [min(t₁, τ) − [`PEAKING_LEAD`], max(t₁, τ) + `intermediate_timeout` + [`PEAKING_TAIL`]],
/// t₁ the plant's first impact (to the end of the run without one). Every variant runs the
/// same ante-impact mode until min(t₁, τ), so the start is the same number for all of them; the
/// end covers every variant's post-impact entry (no-rs at τ, rs-no-intermediate at t₁, the
/// intermediate-mode variants by t₁ + timeout) and 50 ms of its post-impact mode.
#[derive(Clone, Debug, Default)]
pub struct PeakingWindow {
    /// The window's start once known (at t₁ or at τ, whichever comes first).
    start: Option<f64>,
    /// Samples `(t, values)` of the last [`PEAKING_LEAD`] before the start is known.
    pending: std::collections::VecDeque<(f64, [f64; 5])>,
}

/// The values of the fed-back error metrics at one step, in [`PeakingWindow`] order.
fn feedback_sample(ctrl: &Controller) -> [f64; 5] {
    let f = ctrl.feedback_telemetry();
    [
        f.vel_err(),
        f.pos_err(),
        f.accel(),
        f.vel_err_vs_ante_ref,
        f.vel_err_vs_post_ref,
    ]
}

/// The torque-compensated impact map in progress: of the current (last) impact event,
/// propagated to the previous reading, with the model evaluated there.
#[derive(Clone, Default)]
struct ImpactMaps {
    last: Option<VecV>,
    /// The system at the previous reading (each reading's is computed once).
    prev_sys: Option<ImpactSystem>,
    /// The map still runs from the first event (no second event yet): the first event's
    /// map is `last`.
    first_open: bool,
    /// The impact is complete: no more propagation.
    done: bool,
}

/// One impact event's torque-compensated impact map compared with the simulation where the
/// event ends (the reading before the next event starts, or the impact's completion): what
/// `plot`'s `impact_map` draws (the trace's `impact_map_*` columns).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImpactMapEvent {
    /// Index of the control step (trace row) at which the map is compared.
    pub step: usize,
    /// Time of the reading the map starts from (just before the event; s).
    pub t_start: f64,
    /// The map's generalised velocity ν = [q̇₁; q̇₂; v_box; ω_box] at `step`.
    pub predicted: VecV,
    /// ‖ν_sim − ν_map‖_M / ‖ν_sim‖_M at `step`.
    pub energy_err: f64,
}

/// Running computation of the lift metrics from the sensor readings and the controller's
/// telemetry (the simulator's internals are not needed).
#[derive(Clone)]
pub struct LiftTracker {
    pub m: LiftMetrics,
    set: TrackerSettings,
    in_contact: [bool; 2],
    episode_max_points: [usize; 2],
    events: [u32; 2],
    first_contact: [Option<f64>; 2],
    prev_tau: Option<[VecJ; 2]>,
    prev_state: Option<SensorReading>,
    maps: ImpactMaps,
    slip_ref: Option<[Vector3<f64>; 2]>,
    /// The last [`SUSTAIN_WINDOW`] of relative angular velocities after the impact.
    relative_window: std::collections::VecDeque<f64>,
    /// Every impact event's map at its end, in order.
    pub map_events: Vec<ImpactMapEvent>,
    /// Readings seen so far (the index of the current one while it is processed).
    steps: usize,
    /// Time of the reading the current event's map starts from.
    map_start: f64,
    peaking: PeakingWindow,
}

impl LiftTracker {
    pub fn new(set: TrackerSettings) -> Self {
        let mut m = LiftMetrics::nan();
        m.saturated_steps = 0.0;
        LiftTracker {
            m,
            set,
            in_contact: [false; 2],
            episode_max_points: [0; 2],
            events: [0; 2],
            first_contact: [None; 2],
            prev_tau: None,
            prev_state: None,
            maps: ImpactMaps::default(),
            slip_ref: None,
            relative_window: std::collections::VecDeque::new(),
            map_events: Vec::new(),
            steps: 0,
            map_start: f64::NAN,
            peaking: PeakingWindow::default(),
        }
    }

    /// The fed-back errors and the errors against both extended references over the
    /// [`PeakingWindow`] (after [`LiftTracker::impact_times`] of the step).
    fn feedback_errors(&mut self, s: &SensorReading, ctrl: &Controller) {
        let x = feedback_sample(ctrl);
        let t = &self.set.timing;
        let (t1, tau, half) = (self.m.t_first_impact, t.tau, 0.5 * t.control_period);
        let w = &mut self.peaking;
        if w.start.is_none() {
            if t1.is_nan() && s.t < tau - half {
                w.pending.push_back((s.t, x));
                while w
                    .pending
                    .front()
                    .is_some_and(|p| p.0 < s.t - PEAKING_LEAD - half)
                {
                    w.pending.pop_front();
                }
                return;
            }
            // f64::min ignores a NaN t₁ (no impact yet: the start is τ − lead)
            let start = t1.min(tau) - PEAKING_LEAD;
            w.start = Some(start);
            let earlier: Vec<[f64; 5]> = w
                .pending
                .drain(..)
                .filter(|p| p.0 >= start - half)
                .map(|p| p.1)
                .collect();
            for e in earlier {
                self.peak_feedback(&e);
            }
        }
        let end = t1.max(tau) + self.set.timing.intermediate_timeout + PEAKING_TAIL;
        if t1.is_nan() || s.t <= end + half {
            self.peak_feedback(&x);
        }
    }

    fn peak_feedback(&mut self, x: &[f64; 5]) {
        let m = &mut self.m;
        let peaks = [
            &mut m.peak_feedback_vel_err,
            &mut m.peak_feedback_pos_err,
            &mut m.peak_feedback_accel,
            &mut m.peak_vel_err_vs_ante_ref,
            &mut m.peak_vel_err_vs_post_ref,
        ];
        for (p, v) in peaks.into_iter().zip(x) {
            *p = fmax(*p, *v);
        }
    }

    /// Contact onsets and new contact points (point → line → surface: separate impacts).
    /// Returns whether an impact event starts at this reading.
    fn count_events(&mut self, s: &SensorReading) -> bool {
        let crit = self.set.crit;
        let mut event = false;
        for a in 0..2 {
            let c = &s.pads[a];
            let now = crit.in_contact(c);
            let counted = (0..c.n_points.min(c.points.len()))
                .filter(|&i| c.point_normal_forces[i] > crit.point_force_min)
                .count();
            if now && (!self.in_contact[a] || counted > self.episode_max_points[a]) {
                self.events[a] += 1;
                self.episode_max_points[a] = counted;
                event = true;
            }
            if now && self.first_contact[a].is_none() {
                self.first_contact[a] = Some(s.t);
            }
            self.in_contact[a] = now;
            self.m.peak_contact_force = fmax(self.m.peak_contact_force, c.normal_force);
        }
        self.m.impact_events_kuka1 = self.events[0] as f64;
        self.m.impact_events_kuka2 = self.events[1] as f64;
        if let [Some(a), Some(b)] = self.first_contact {
            self.m.impact_spread = (a - b).abs();
        }
        event
    }

    /// First impact and full contact times. Returns whether both pads are in full surface
    /// contact.
    fn impact_times(&mut self, s: &SensorReading) -> bool {
        let any = self.in_contact[0] || self.in_contact[1];
        if any && self.m.t_first_impact.is_nan() {
            self.m.t_first_impact = s.t;
            self.m.impact_time_mismatch = s.t - self.set.timing.tau;
        }
        let crit = &self.set.crit;
        let full = (0..2).all(|a| crit.full_contact(&s.pads[a], self.set.pad_side));
        if full && self.m.t_full_contact.is_nan() && !self.m.t_first_impact.is_nan() {
            self.m.t_full_contact = s.t;
        }
        full
    }

    /// The impact maps: restarted from the previous reading at each event (the first one
    /// kept apart), propagated one step, compared with the simulation when the first event
    /// ends and when the impact is complete (full surface contact, box velocity settled: the
    /// calibration's criterion).
    fn impact_maps(&mut self, s: &SensorReading, ctrl: &Controller, event: bool, complete: bool) {
        let (Some(p), Some(tau)) = (self.prev_state, self.prev_tau) else {
            return;
        };
        let maps = &mut self.maps;
        if maps.done || !(event || maps.last.is_some()) {
            maps.prev_sys = None;
            return;
        }
        let model = ctrl.model();
        let sys_p = maps
            .prev_sys
            .take()
            .unwrap_or_else(|| ImpactSystem::at(model, &p.q, &p.dq, &p.box_pose, &p.box_angvel));
        if event {
            let nu_p = generalized_velocity(&p.dq, &p.box_linvel, &p.box_angvel);
            if let Some(f) = maps.last {
                // a new event ends the previous one at the previous reading
                let err = relative_energy_err(&sys_p, &nu_p, &f);
                self.map_events.push(ImpactMapEvent {
                    step: self.steps.saturating_sub(1),
                    t_start: self.map_start,
                    predicted: f,
                    energy_err: err,
                });
            }
            match maps.last {
                Some(_) if maps.first_open => {
                    self.m.impact_map_first_event_err = self.map_events.last().unwrap().energy_err;
                    maps.first_open = false;
                }
                None => maps.first_open = self.m.impact_map_first_event_err.is_nan(),
                Some(_) => {}
            }
            maps.last = Some(nu_p);
            self.map_start = p.t;
        }
        let sys_s = ImpactSystem::at(model, &s.q, &s.dq, &s.box_pose, &s.box_angvel);
        let (contact, dt) = (self.in_contact, self.set.timing.control_period);
        maps.last = maps.last.and_then(|nu| {
            sys_p
                .free_step(&nu, &tau, dt)
                .and_then(|v| sys_s.project(&v, contact))
        });
        if complete {
            if let Some(l) = maps.last {
                let nu_s = generalized_velocity(&s.dq, &s.box_linvel, &s.box_angvel);
                self.m.impact_map_energy_err = relative_energy_err(&sys_s, &nu_s, &l);
                self.map_events.push(ImpactMapEvent {
                    step: self.steps,
                    t_start: self.map_start,
                    predicted: l,
                    energy_err: self.m.impact_map_energy_err,
                });
                if maps.first_open {
                    self.m.impact_map_first_event_err = self.m.impact_map_energy_err;
                }
                maps.done = true;
            }
        }
        maps.prev_sys = Some(sys_s);
    }

    /// The impact-complete instant and, over the windows after it, the pads' velocities
    /// relative to the box (true state, the controller's model for the pad kinematics).
    fn post_impact_relative(&mut self, s: &SensorReading, ctrl: &Controller, complete: bool) {
        let m = &mut self.m;
        if m.t_impact_complete.is_nan() {
            if !complete {
                return;
            }
            m.t_impact_complete = s.t;
            m.post_impact_relative_angvel = 0.0;
            m.post_impact_relative_vel = 0.0;
            m.post_impact_relative_angvel_sustained = 0.0;
            m.post_impact_relative_angvel_late = 0.0;
        }
        // time since the completion, with half a step of slack for the clock's round-off
        let dt = self.set.timing.control_period;
        let (since, half) = (s.t - m.t_impact_complete, 0.5 * dt);
        if since > LATE_WINDOW + half {
            return;
        }
        let PadBoxMotion {
            angvel: ang,
            vel: lin,
            ..
        } = match ctrl.telemetry_at(&s.q, &s.dq) {
            // the controller evaluated the pads at this very state this step (the same FK)
            Some(tm) => pad_box_motion_of(
                &tm.map(|t| PadMotion {
                    pos: t.pos,
                    vel: t.vel,
                    angvel: t.angvel,
                }),
                s,
            ),
            None => pad_box_motion(ctrl.model(), s),
        };
        if since <= FEASIBILITY_WINDOW + half {
            m.post_impact_relative_angvel = m.post_impact_relative_angvel.max(ang);
            m.post_impact_relative_vel = m.post_impact_relative_vel.max(lin);
        }
        if since >= SUSTAIN_WINDOW - half {
            m.post_impact_relative_angvel_late = m.post_impact_relative_angvel_late.max(ang);
        }
        let n = (SUSTAIN_WINDOW / dt).round().max(1.0) as usize;
        let w = &mut self.relative_window;
        w.push_back(ang);
        if w.len() > n {
            w.pop_front();
        }
        if w.len() == n {
            let low = w.iter().copied().fold(f64::INFINITY, f64::min);
            m.post_impact_relative_angvel_sustained =
                m.post_impact_relative_angvel_sustained.max(low);
        }
    }

    /// Pad positions in the box frame: slip along the face after full contact.
    fn pad_slip(&mut self, s: &SensorReading, ctrl: &Controller) {
        if self.m.t_full_contact.is_nan() {
            return;
        }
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

    /// Task errors before / after the first impact (pad tasks before the post-impact mode,
    /// box tasks in it).
    fn task_errors(&mut self, ctrl: &Controller) {
        let tm = ctrl.telemetry();
        let bt = ctrl.box_telemetry();
        let dir = tm[0].dir_err.max(tm[1].dir_err);
        let (pe, oe, de) = if bt.active {
            (bt.pos_err, bt.ori_err, dir)
        } else {
            (
                tm[0].pos_err.max(tm[1].pos_err),
                tm[0].ori_err.max(tm[1].ori_err),
                dir,
            )
        };
        let m = &mut self.m;
        let (p, o, d) = if m.t_first_impact.is_nan() {
            (
                &mut m.peak_pos_err_ante,
                &mut m.peak_ori_err_ante,
                &mut m.peak_dir_err_ante,
            )
        } else {
            (
                &mut m.peak_pos_err_post,
                &mut m.peak_ori_err_post,
                &mut m.peak_dir_err_post,
            )
        };
        *p = fmax(*p, pe);
        *o = fmax(*o, oe);
        *d = fmax(*d, de);
    }

    /// Peak torque, its ratio to the limit, saturation, and the torque jumps (overall and
    /// after entering the post-impact mode).
    fn torques(&mut self, s: &SensorReading, cmd: &TorqueCommand, ctrl: &Controller) {
        let post_entry = ctrl.events().t_enter_post;
        let in_window = post_entry.is_some_and(|t0| s.t >= t0 && s.t < t0 + POST_ENTRY_WINDOW);
        let mut saturated = false;
        for a in 0..2 {
            self.m.peak_tau = fmax(self.m.peak_tau, cmd.tau[a].amax());
            for (t, l) in cmd.tau[a].iter().zip(&self.set.max_tau[a]) {
                let r = t.abs() / l;
                self.m.peak_tau_ratio = fmax(self.m.peak_tau_ratio, r);
                saturated |= r >= SATURATION;
            }
            if let Some(p) = &self.prev_tau {
                let jump = (cmd.tau[a] - p[a]).amax();
                self.m.peak_tau_jump = fmax(self.m.peak_tau_jump, jump);
                if in_window {
                    self.m.peak_tau_jump_post_entry = fmax(self.m.peak_tau_jump_post_entry, jump);
                }
            }
        }
        self.m.saturated_steps += saturated as u8 as f64;
        self.m.peak_tau_rate = self.m.peak_tau_jump / self.set.timing.control_period;
        self.prev_tau = Some(cmd.tau);
    }

    /// max over steps, arms and joints of |τ| / τ_max (the `peak_tau_ratio` metric; 0 without
    /// steps): also a free-motion run's.
    pub fn torque_ratio(&self) -> f64 {
        self.m.peak_tau_ratio.max(0.0)
    }

    /// The run's metrics and how its lift ended. A box run adds the final box error and the
    /// contact state of its last step (when it has one to judge) and its perturbation; every
    /// run its mode switches. A free-motion run has no lift metrics (NaN) but those.
    pub fn finish(mut self, close: &RunClose) -> (LiftMetrics, LiftState) {
        let state = match (close.perturbation, close.last) {
            (None, _) => {
                self.m = LiftMetrics::nan();
                LiftState::NoBox
            }
            (Some(_), None) => LiftState::NoLastStep,
            (Some(_), Some(last)) => {
                self.final_box_error(last, close.ctrl, close.t_end);
                let (full_contact, held) = self.contact_state(last);
                LiftState::Ended(LiftEnd {
                    gave_up: close.ctrl.gave_up(),
                    full_contact,
                    held,
                })
            }
        };
        self.mode_switches(close.ctrl);
        if let Some(p) = close.perturbation {
            let m = &mut self.m;
            m.box_offset_x = p.box_offset.x;
            m.box_offset_y = p.box_offset.y;
            m.box_yaw_deg = p.box_yaw_deg;
            m.joint_perturbation_max_deg = p.joint_max_deg;
        }
        (self.m, state)
    }

    /// The final box error against the post-impact reference at `t_end`, from the last
    /// reading of the run.
    fn final_box_error(&mut self, last: &SensorReading, ctrl: &Controller, t_end: f64) {
        let r = ctrl.references().post_at(t_end);
        self.m.final_box_pos_err = (last.box_pose.p - r.box_pos.pos).norm();
        self.m.final_box_ori_err =
            crate::math::so3::log(&(last.box_pose.r.transpose() * r.box_ori.rot)).norm();
    }

    /// When the controller left the ante-impact mode and entered the post-impact mode, and
    /// (with an intermediate mode) how long that lasted and whether it timed out.
    fn mode_switches(&mut self, ctrl: &Controller) {
        let (ev, m) = (ctrl.events(), &mut self.m);
        m.t_leave_ante = ev.t_leave_ante.unwrap_or(f64::NAN);
        m.t_enter_post = ev.t_enter_post.unwrap_or(f64::NAN);
        if ctrl.has_intermediate_mode() {
            m.intermediate_duration = m.t_enter_post - m.t_leave_ante;
            if ev.t_leave_ante.is_some() {
                m.intermediate_timed_out = f64::from(u8::from(ev.gave_up || ev.timed_out));
            }
        }
    }

    /// Whether both pads are in full surface contact / in contact in a reading.
    fn contact_state(&self, s: &SensorReading) -> (bool, bool) {
        let crit = &self.set.crit;
        let full = (0..2).all(|a| crit.full_contact(&s.pads[a], self.set.pad_side));
        let held = (0..2).all(|a| crit.in_contact(&s.pads[a]));
        (full, held)
    }
}

/// ‖ν_sim − ν_map‖_M / ‖ν_sim‖_M.
fn relative_energy_err(sys: &ImpactSystem, nu_sim: &VecV, nu_map: &VecV) -> f64 {
    sys.energy_norm(&(nu_sim - nu_map)) / sys.energy_norm(nu_sim).max(1e-12)
}

impl Observer for LiftTracker {
    fn after(&mut self, s: &SensorReading, out: &StepOutput, ctrl: &Controller) -> Flow {
        let cmd = &out.command;
        let event = self.count_events(s);
        let full = self.impact_times(s);
        let prev_vel = self.prev_state.as_ref().map(|p| &p.box_linvel);
        let complete = impact_complete(full, prev_vel, &s.box_linvel);
        self.impact_maps(s, ctrl, event, complete);
        self.post_impact_relative(s, ctrl, complete);
        self.pad_slip(s, ctrl);
        self.task_errors(ctrl);
        self.feedback_errors(s, ctrl);
        self.torques(s, cmd, ctrl);
        self.prev_state = Some(*s);
        self.steps += 1;
        Flow::Continue
    }
}
