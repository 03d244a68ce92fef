//! The lift metrics: ONE table ([`METRIC_TABLE`]: name, unit, definition) from which the
//! [`LiftMetrics`] struct, the metric columns of `runs.parquet` ([`METRIC_NAMES`], in this
//! order), `compare` and the plots are made; and the [`LiftTracker`] observer that computes
//! them from the sensor readings and the controller's telemetry during a run.
//!
//! Adding a metric is one line in the `metric_table!` invocation below plus the code that
//! computes it.

use super::drive::{Flow, Observer};
use crate::control::detect::ContactCriteria;
use crate::control::Controller;
use crate::interface::{SensorReading, TorqueCommand};
use crate::model::impact::{impact_map, VecV};
use crate::model::VecJ;
use crate::trajectory::reference::References;
use nalgebra::Vector3;
use serde::Serialize;

/// One row of the metric table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MetricDef {
    /// Column name in `runs.parquet` / key in `summary.json`.
    pub name: &'static str,
    /// SI unit (`1` for a ratio or a count).
    pub unit: &'static str,
    /// What it measures.
    pub doc: &'static str,
}

macro_rules! metric_table {
    ($( $(#[doc = $doc:literal])+ $name:ident : $unit:literal, )*) => {
        /// Metrics of a box-lift run (NaN where not applicable: no impact, no box, …). Fields
        /// and order come from [`METRIC_TABLE`].
        #[derive(Clone, Debug, Serialize, PartialEq)]
        pub struct LiftMetrics {
            $( $(#[doc = $doc])+ pub $name: f64, )*
        }

        /// Every metric: name, unit and definition, in column order.
        pub const METRIC_TABLE: &[MetricDef] = &[
            $( MetricDef { name: stringify!($name), unit: $unit, doc: concat!($($doc),+) }, )*
        ];

        impl LiftMetrics {
            /// All metrics NaN (not applicable).
            pub const fn nan() -> Self {
                LiftMetrics { $( $name: f64::NAN, )* }
            }

            /// Values in [`METRIC_TABLE`] order.
            pub fn values(&self) -> [f64; METRIC_COUNT] {
                [ $( self.$name, )* ]
            }

            /// The value of a metric by name.
            pub fn get(&self, name: &str) -> Option<f64> {
                match name {
                    $( stringify!($name) => Some(self.$name), )*
                    _ => None,
                }
            }

            /// Mutable access to a metric by name.
            pub fn get_mut(&mut self, name: &str) -> Option<&mut f64> {
                match name {
                    $( stringify!($name) => Some(&mut self.$name), )*
                    _ => None,
                }
            }
        }
    };
}

metric_table! {
    /// Time of the first impact: a pad's normal force above the contact threshold (s).
    t_first_impact: "s",
    /// First time both pads are in full surface contact after the first impact (s).
    t_full_contact: "s",
    /// Time spent in the intermediate mode, t_enter_post − t_leave_ante (s; variants with an
    /// intermediate mode only).
    intermediate_duration: "s",
    /// Impact events of kuka1: contact onsets plus increases of the number of force-carrying
    /// points (point → line → surface).
    impact_events_kuka1: "1",
    /// Impact events of kuka2 (as for kuka1).
    impact_events_kuka2: "1",
    /// Peak active position-task error before the first impact (pads; m).
    peak_pos_err_ante: "m",
    /// Peak active position-task error from the first impact on (pads in ante/intermediate,
    /// box in post; m).
    peak_pos_err_post: "m",
    /// Peak active orientation-task error before the first impact (rad).
    peak_ori_err_ante: "rad",
    /// Peak active orientation-task error from the first impact on (rad).
    peak_ori_err_post: "rad",
    /// Peak link-4 direction-task error before the first impact (max over arms).
    peak_dir_err_ante: "1",
    /// Peak link-4 direction-task error from the first impact on (max over arms).
    peak_dir_err_post: "1",
    /// Peak commanded joint torque, max over steps, arms and joints of |τ| (N m).
    peak_tau: "N m",
    /// Peak torque change between consecutive control steps, max over joints (N m).
    peak_tau_jump: "N m",
    /// Peak total normal contact force of a pad (N).
    peak_contact_force: "N",
    /// Box position error against the post-impact reference at t_f (m).
    final_box_pos_err: "m",
    /// Box orientation error ‖log(Rᵀ R_ref)‖ against the post-impact reference at t_f (rad).
    final_box_ori_err: "rad",
    /// Relative distance of the simulated generalised velocity, when the impact is complete,
    /// from the model's rigid inelastic impact map ν⁺ = (I − M⁻¹Jᵀ(JM⁻¹Jᵀ)⁻¹J)ν⁻.
    impact_map_vel_err: "1",
    /// The same for the box's linear velocity only.
    impact_map_box_vel_err: "1",
    /// Largest slide of a pad along the box face after full contact (m).
    max_pad_slip: "m",
    /// Time the controller left the ante-impact mode (s).
    t_leave_ante: "s",
    /// Time the controller entered the post-impact mode (s).
    t_enter_post: "s",
}

/// Number of metrics.
pub const METRIC_COUNT: usize = METRIC_TABLE.len();

/// The metric names, in column order.
pub const METRIC_NAMES: [&str; METRIC_COUNT] = {
    let mut names = [""; METRIC_COUNT];
    let mut i = 0;
    while i < METRIC_COUNT {
        names[i] = METRIC_TABLE[i].name;
        i += 1;
    }
    names
};

/// The definition of a metric by name.
pub fn metric_def(name: &str) -> Option<&'static MetricDef> {
    METRIC_TABLE.iter().find(|m| m.name == name)
}

/// Box velocity change per control step below which the impact counts as complete (m/s).
pub const IMPACT_SETTLED_DV: f64 = 2e-3;

/// max that ignores a NaN first argument (a metric not yet set).
pub(crate) fn fmax(a: f64, b: f64) -> f64 {
    if a.is_nan() {
        b
    } else {
        a.max(b)
    }
}

/// Running computation of the lift metrics from the sensor readings and the controller's
/// telemetry (the simulator's internals are not needed).
pub struct LiftTracker {
    pub m: LiftMetrics,
    crit: ContactCriteria,
    pad_side: f64,
    in_contact: [bool; 2],
    episode_max_points: [usize; 2],
    events: [u32; 2],
    prev_tau: Option<[VecJ; 2]>,
    prev_state: Option<SensorReading>,
    impact_pred: Option<VecV>,
    slip_ref: Option<[Vector3<f64>; 2]>,
}

impl LiftTracker {
    pub fn new(crit: ContactCriteria, pad_side: f64) -> Self {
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

    /// Contact onsets and new contact points (point → line → surface: separate impacts).
    fn count_events(&mut self, s: &SensorReading) {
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
    }

    /// First impact and full contact times; the rigid impact map from the state just before
    /// the first impact.
    fn impact_times(&mut self, s: &SensorReading, ctrl: &Controller) -> bool {
        let any = self.in_contact[0] || self.in_contact[1];
        if any && self.m.t_first_impact.is_nan() {
            self.m.t_first_impact = s.t;
            if let Some(p) = &self.prev_state {
                self.impact_pred = impact_map(
                    ctrl.model(),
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
        full
    }

    /// When the impact is complete (same criterion as the calibration): the simulated
    /// velocity against the rigid map.
    fn impact_map_error(&mut self, s: &SensorReading, full: bool) {
        let (Some(pred), Some(p)) = (self.impact_pred, &self.prev_state) else {
            return;
        };
        let settled = (s.box_linvel - p.box_linvel).norm() < IMPACT_SETTLED_DV;
        if full && settled && self.m.impact_map_vel_err.is_nan() {
            let mut sim = VecV::zeros();
            for a in 0..2 {
                sim.fixed_rows_mut::<7>(7 * a).copy_from(&s.dq[a]);
            }
            sim.fixed_rows_mut::<3>(14).copy_from(&s.box_linvel);
            sim.fixed_rows_mut::<3>(17).copy_from(&s.box_angvel);
            self.m.impact_map_vel_err = (sim - pred).norm() / pred.norm().max(1e-9);
            let bp = Vector3::new(pred[14], pred[15], pred[16]);
            self.m.impact_map_box_vel_err = (s.box_linvel - bp).norm() / bp.norm().max(1e-9);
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

    /// Peak torque and torque jump of the command.
    fn torques(&mut self, cmd: &TorqueCommand) {
        for a in 0..2 {
            self.m.peak_tau = fmax(self.m.peak_tau, cmd.tau[a].amax());
            if let Some(p) = &self.prev_tau {
                self.m.peak_tau_jump = fmax(self.m.peak_tau_jump, (cmd.tau[a] - p[a]).amax());
            }
        }
        self.prev_tau = Some(cmd.tau);
    }

    /// The final box error against the post-impact reference at `t_end`, from the last
    /// reading of the run.
    pub fn finish(&mut self, last: &SensorReading, refs: &References, t_end: f64) {
        let r = refs.post_at(t_end);
        self.m.final_box_pos_err = (last.box_pose.p - r.box_pos.pos).norm();
        self.m.final_box_ori_err =
            crate::math::so3::log(&(last.box_pose.r.transpose() * r.box_ori.rot)).norm();
    }

    /// Whether both pads are in full surface contact / in contact in a reading.
    pub fn contact_state(&self, s: &SensorReading) -> (bool, bool) {
        let full = (0..2).all(|a| self.crit.full_contact(&s.pads[a], self.pad_side));
        let held = (0..2).all(|a| self.crit.in_contact(&s.pads[a]));
        (full, held)
    }
}

impl Observer for LiftTracker {
    fn after(&mut self, s: &SensorReading, cmd: &TorqueCommand, ctrl: &Controller) -> Flow {
        self.count_events(s);
        let full = self.impact_times(s, ctrl);
        self.impact_map_error(s, full);
        self.pad_slip(s, ctrl);
        self.task_errors(ctrl);
        self.torques(cmd);
        self.prev_state = Some(*s);
        Flow::Continue
    }
}
