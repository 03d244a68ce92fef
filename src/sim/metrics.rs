//! The lift metrics: ONE table ([`METRIC_TABLE`]: name, unit, definition) from which the
//! [`LiftMetrics`] struct, the metric columns of `runs.parquet` ([`METRIC_NAMES`], in this
//! order), `compare` and the plots are made; the constants of their definitions (windows,
//! thresholds) and the measurements they share with the impact calibration. The
//! [`super::tracker::LiftTracker`] computes them during a run.
//!
//! Adding a metric is one line in the `metric_table!` invocation below plus the code that
//! computes it (in the tracker).

use crate::interface::SensorReading;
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
    /// 1 when the intermediate mode reached `timing.intermediate_timeout` without full surface
    /// contact (the run then gave up, or entered the post-impact mode with
    /// `timing.post_after_timeout`), 0 when it ended at full contact (variants with an
    /// intermediate mode only).
    intermediate_timed_out: "1",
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
    /// Peak velocity error the controller fed back, ‖v_ref − v‖ as its QP received it, max over
    /// the position tasks (both pads' before the post-impact mode; the box's, and a pad's
    /// outside the contact set, in it) and over the peaking window (see below); 0 where a
    /// variant feeds no error back (the `open-loop` and `feedforward` intermediate modes; m/s).
    peak_feedback_vel_err: "m/s",
    /// The same for the position error ‖p_ref − p‖ (m).
    peak_feedback_pos_err: "m",
    /// Peak feedback part of the commanded task acceleration, ‖K_p e_pose + K_d e_vel‖ of
    /// the same position tasks (eq 2.24; m/s²).
    peak_feedback_accel: "m/s²",
    /// Peak over the peaking window of the measured pads' velocity against the extended
    /// ante-impact reference, max over both pads of ‖ᵃv̄_ref(t) − v_pad‖, whatever the mode
    /// (what a scheme that keeps ᵃv̄ would feed back; m/s).
    peak_vel_err_vs_ante_ref: "m/s",
    /// The same for the measured box velocity against the extended post-impact reference,
    /// ‖ᵖv̄_ref(t) − v_box‖ (what a scheme on ᵖv̄ would feed back; m/s).
    peak_vel_err_vs_post_ref: "m/s",
    /// Peak commanded joint torque, max over steps, arms and joints of |τ| (N m).
    peak_tau: "N m",
    /// Peak torque relative to the joint's limit: max over steps, arms and joints of
    /// |τ|/τ_max (1 = at the limit).
    peak_tau_ratio: "1",
    /// Control steps in which any joint's torque is ≥ 0.99 of its limit (saturated).
    saturated_steps: "1",
    /// Peak torque change between consecutive control steps, max over joints,
    /// max_k ‖τ_k − τ_{k−1}‖_∞ (N m).
    peak_tau_jump: "N m",
    /// The same within 20 ms after entering the post-impact mode (from the entry step's
    /// jump on; N m).
    peak_tau_jump_post_entry: "N m",
    /// Peak torque rate, peak_tau_jump / Δt (N m/s).
    peak_tau_rate: "N m/s",
    /// Peak total normal contact force of a pad (N).
    peak_contact_force: "N",
    /// Box position error against the post-impact reference at t_f (m).
    final_box_pos_err: "m",
    /// Box orientation error ‖log(Rᵀ R_ref)‖ against the post-impact reference at t_f (rad).
    final_box_ori_err: "rad",
    /// Relative error of the torque-compensated rigid impact map of the last impact event
    /// against the simulation at the instant the impact is complete, in the kinetic-energy
    /// norm: ‖ν_sim − ν_map‖_M / ‖ν_sim‖_M, with ν_map propagated from the state before the
    /// event by ν_{k+1} = P_{k+1}(ν_k + M⁻¹(τ_k − h_k)Δt), P = I − M⁻¹Jᵀ(JM⁻¹Jᵀ)⁻¹J over
    /// the pads in contact (van Steen et al., IEEE T-RO 2024).
    impact_map_energy_err: "1",
    /// The same for the first impact event: its map against the simulation just before the
    /// next event starts (or at completion for a single event).
    impact_map_first_event_err: "1",
    /// Impact-time mismatch t_first_impact − τ (s; < 0: early).
    impact_time_mismatch: "s",
    /// Time between the first contacts of the two pads (s; 0: simultaneous).
    impact_spread: "s",
    /// The instant the impact is complete: both pads in full surface contact and the box
    /// velocity settled (the criterion of the post-impact reference's calibration; s).
    t_impact_complete: "s",
    /// Feasibility of the post-impact state for contact constraints (thesis sec 4.2, Figs
    /// 4.9/4.10): max over both pads and the 20 ms after `t_impact_complete` of the pad's angular
    /// velocity relative to the box's, ‖ω_pad − ω_box‖ (rad/s; 0 for a pad that moves with the box).
    post_impact_relative_angvel: "rad/s",
    /// The same for the linear velocity of the pad centre relative to the box point there,
    /// ‖v_pad − (v_box + ω_box × r)‖ (m/s).
    post_impact_relative_vel: "m/s",
    /// The relative angular velocity the pads keep for [`SUSTAIN_WINDOW`] (15 ms) within the
    /// [`LATE_WINDOW`] (100 ms) after `t_impact_complete`: the largest level that
    /// max_pads ‖ω_pad − ω_box‖ stays at or above for 15 consecutive ms (rad/s; Fig 4.9's 2 mm
    /// skin: the pads keep turning against the box).
    post_impact_relative_angvel_sustained: "rad/s",
    /// max_pads ‖ω_pad − ω_box‖ from 15 ms to 100 ms after `t_impact_complete` (rad/s; Fig
    /// 4.10 without skin: the surfaces agree a short while after the impact).
    post_impact_relative_angvel_late: "rad/s",
    /// Largest slide of a pad along the box face after full contact (m).
    max_pad_slip: "m",
    /// Time the controller left the ante-impact mode (s).
    t_leave_ante: "s",
    /// Time the controller entered the post-impact mode (s).
    t_enter_post: "s",
    /// The run's box position offset from the nominal pose along x (m).
    box_offset_x: "m",
    /// The run's box position offset along y, the face normal (m).
    box_offset_y: "m",
    /// The run's box yaw from the nominal pose (deg).
    box_yaw_deg: "deg",
    /// The run's largest initial joint-angle offset from its named configuration (deg).
    joint_perturbation_max_deg: "deg",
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

/// Window after the impact-complete instant over which the post-impact state's feasibility is
/// measured (s).
pub const FEASIBILITY_WINDOW: f64 = 0.02;
/// How long the relative angular velocity must last for
/// `post_impact_relative_angvel_sustained` (s).
pub const SUSTAIN_WINDOW: f64 = 0.015;
/// The window after the impact-complete instant of the sustained and late relative angular
/// velocities (s).
pub const LATE_WINDOW: f64 = 0.1;

/// The pads' motion relative to the box at a reading (true state; the controller's model for
/// the pad kinematics, i.e. the rigid pad frame on the flange).
#[derive(Clone, Copy, Debug)]
pub struct PadBoxMotion {
    /// Angular velocity of each pad (world, rad/s).
    pub pad_angvel: [Vector3<f64>; 2],
    /// max over both pads of ‖ω_pad − ω_box‖ (rad/s).
    pub angvel: f64,
    /// max over both pads of ‖v_pad − (v_box + ω_box × r)‖ at the pad centre (m/s).
    pub vel: f64,
}

/// [`PadBoxMotion`] at a reading.
pub fn pad_box_motion(model: &crate::model::Model, s: &SensorReading) -> PadBoxMotion {
    let pads = [0, 1].map(|a| {
        let arm = &model.arms[a];
        let mut d = crate::model::ArmData::default();
        arm.forward_kinematics(&mut d, &s.q[a]);
        arm.forward_velocity(&mut d, &s.dq[a]);
        let pad = arm.pad_pose(&d);
        let v = arm.point_velocity(&d, crate::model::PAD_LINK, &pad.p);
        PadMotion {
            pos: pad.p,
            vel: Vector3::new(v[0], v[1], v[2]),
            angvel: Vector3::new(v[3], v[4], v[5]),
        }
    });
    pad_box_motion_of(&pads, s)
}

/// A pad centre's position, velocity and the pad's angular velocity (world).
#[derive(Clone, Copy, Debug)]
pub struct PadMotion {
    pub pos: Vector3<f64>,
    pub vel: Vector3<f64>,
    pub angvel: Vector3<f64>,
}

/// [`PadBoxMotion`] of the pads' motion `pads` against the box of the reading `s`.
pub fn pad_box_motion_of(pads: &[PadMotion; 2], s: &SensorReading) -> PadBoxMotion {
    let mut out = PadBoxMotion {
        pad_angvel: [Vector3::zeros(); 2],
        angvel: 0.0,
        vel: 0.0,
    };
    for (a, p) in pads.iter().enumerate() {
        let v_box = s.box_linvel + s.box_angvel.cross(&(p.pos - s.box_pose.p));
        out.pad_angvel[a] = p.angvel;
        out.angvel = out.angvel.max((p.angvel - s.box_angvel).norm());
        out.vel = out.vel.max((p.vel - v_box).norm());
    }
    out
}

/// Box velocity change per control step below which the impact counts as complete (m/s).
pub const IMPACT_SETTLED_DV: f64 = 2e-3;

/// The impact is complete (sec 4.2): both pads in full surface contact and the box velocity
/// changed by less than [`IMPACT_SETTLED_DV`] since the previous reading. The calibration and
/// the impact-map metrics use this one criterion.
pub fn impact_complete(
    full: bool,
    prev_box_vel: Option<&Vector3<f64>>,
    box_vel: &Vector3<f64>,
) -> bool {
    full && prev_box_vel.is_some_and(|v| (box_vel - v).norm() < IMPACT_SETTLED_DV)
}

/// max that ignores a NaN first argument (a metric not yet set).
pub(crate) fn fmax(a: f64, b: f64) -> f64 {
    if a.is_nan() {
        b
    } else {
        a.max(b)
    }
}

/// How far before min(t₁, τ) the peaking window starts (s).
pub const PEAKING_LEAD: f64 = 0.02;
/// How far after the latest possible post-impact entry, max(t₁, τ) + `intermediate_timeout`,
/// the peaking window ends (s).
pub const PEAKING_TAIL: f64 = 0.05;

/// Torques at or above this fraction of the limit count as saturated.
pub const SATURATION: f64 = 0.99;
/// Window after entering the post-impact mode for `peak_tau_jump_post_entry` (s).
pub const POST_ENTRY_WINDOW: f64 = 0.02;

/// The metric table as Markdown (docs/metrics.md; a test keeps the page equal to it).
pub fn metrics_markdown() -> String {
    let mut s = String::from(
        "# Run metrics\n\n\
         Columns of `runs.parquet` (after the keys and `outcome`, `error`) and keys of a run's\n\
         `summary.json`, in this order; null (NaN in JSON) where a metric does not apply. Generated\n\
         from `METRIC_TABLE` in `src/sim/metrics.rs` (regenerate with\n\
         `REFSPREAD_UPDATE_DOCS=1 cargo test --release --test metrics`).\n\n\
         | metric | unit | definition |\n|---|---|---|\n",
    );
    for m in METRIC_TABLE {
        let doc = m.doc.split_whitespace().collect::<Vec<_>>().join(" ");
        s.push_str(&format!(
            "| `{}` | {} | {} |\n",
            m.name,
            m.unit,
            doc.replace('|', "\\|")
        ));
    }
    s.push_str(FEEDBACK_SECTION);
    s
}

/// The definitions behind the fed-back error metrics (docs/metrics.md, after the table).
const FEEDBACK_SECTION: &str = "
## The fed-back error (`peak_feedback_*`, `peak_vel_err_vs_*`)

Classical tracking, u = μ(t) − K(x − α(t)) (thesis eq 2.19), feeds back the error of the state
against a reference that jumps at τ; when the state jumps at t₁ ≠ τ the two sit in different
modes on [t₁, τ] and the error peaks (Fig 2.3). Reference spreading (eq 2.22) feeds back the
error against the extended reference of the state's own mode (Fig 2.4), and no error at all
in the intermediate unspecified mode (eq 2.23). In the task-space QP the fed-back error is what
each task's PD law receives, e_pose = p_ref − p and e_vel = v_ref − v, and its feedback is the
part K_p e_pose + K_d e_vel of the commanded task acceleration (the error function of eq 2.24).
Van Steen et al. (arXiv 2411.06319) judge impact-aware controllers by this net feedback signal;
the bench follows the criterion as it is cited (that paper's exact definition was not at hand
to check).

The metrics read what each controller's position tasks really received (the controller's
`FeedbackTelemetry`): before the post-impact mode both pads' tasks on the extended ante-impact
reference, in it the box position task on the extended post-impact reference and the task of a
pad still outside the contact set; each task's own error norm, the largest of them. In the
intermediate mode `open-loop` runs its QP on the joint state it integrates itself, so no
measured quantity enters its feedback, and `feedforward` has no PD terms (eq 3.80): both feed
back zero, which is the point of reference spreading rather than a gap in the data.
`partial-open-loop` runs its QP on the measured q with the integrated q̇_ref: it feeds back the
pad position error at the measured q and the velocity error of J(q) q̇_ref. A task whose gain is
zero feeds back nothing (its error counts zero). Faults on the sensor path are in the errors:
they are what the controller received. `peak_feedback_accel` is the translational part only
(m/s²; the orientation tasks' rad/s² are not mixed in).

`peak_vel_err_vs_ante_ref` and `peak_vel_err_vs_post_ref` put the same measured state against
both extended references in every mode and every variant: the pads against ᵃv̄ and the box
against ᵖv̄, so a reader sees what the other scheme would have fed back (`no-rs` feeds back the
first until τ and the second after it; the reference-spreading variants the first until t₁, the
second from full contact).

**The peaking window** is the same for every variant of a pair: from min(t₁, τ) − 20 ms to
max(t₁, τ) + `timing.intermediate_timeout` + 50 ms, t₁ the plant's first impact (to the end of
the run when no impact happens). Every variant runs the same ante-impact mode until min(t₁, τ),
so the start is the same number for all of them, and an early impact is seen from 20 ms before
it. The end bounds every variant's post-impact entry (`no-rs` at τ, `rs-no-intermediate` at t₁,
the intermediate-mode variants at full contact or by the timeout) and gives each 50 ms of its
post-impact mode, so no variant's switch falls outside the window of its pair. A window built
from each run's own post-impact entry (as `peak_tau_jump_post_entry` is) would measure the
variants over different stretches of the same impact. For a late impact `no-rs` tracks the pads'
ante-impact references in its post-impact QP from τ on, so its t₁, and with it the window's
end, can differ from its pair's by a few steps; the start cannot.
";
