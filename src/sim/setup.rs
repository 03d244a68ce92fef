//! What runs share: the scene, the controller's model and the references ([`Setup`]); the
//! impact calibration of the post-impact reference (sec 3.3.1, 4.2); the mapping from a
//! scenario to the controller's settings.

use super::drive::{drive, Flow, Observer};
use super::faults::Faults;
use super::metrics::{impact_complete, pad_box_motion, FEASIBILITY_WINDOW};
use super::RunOptions;
use crate::control::detect::ContactCriteria;
use crate::control::{AnteFamily, Controller, ControllerSettings};
use crate::interface::SensorReading;
use crate::model::{ArmDescription, Model, Pose, VecJ, LINK4};
use crate::plant::Plant;
use crate::scenario::Scenario;
use crate::scene::SceneConfig;
use crate::trace::Trace;
use crate::trajectory::reference::{build, PostSpec, References};
use anyhow::{Context, Result};
use nalgebra::Vector3;
use serde::Serialize;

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

/// The measured impact of a setup's nominal case (sec 4.2): when it happened, when it was
/// complete, and the post-impact task state read there.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct ImpactCalibration {
    pub t_first_contact: f64,
    /// First step after which both pads are in full surface contact and the box velocity
    /// changes by less than [`super::IMPACT_SETTLED_DV`] per step.
    pub t_complete: f64,
    /// The instant the post-impact state was read: the first at or after `t_complete` from
    /// which the pads move with the box over the feasibility window (= `t_complete` for rigid
    /// pads).
    pub t_state: f64,
    /// Largest relative angular (rad/s) and linear (m/s) velocity of the pads over the
    /// feasibility window from `t_state`.
    pub relative_angvel: f64,
    pub relative_vel: f64,
    pub box_pos: [f64; 3],
    pub box_vel: [f64; 3],
    pub box_angvel: [f64; 3],
    pub dir: [[f64; 3]; 2],
    pub dirvel: [[f64; 3]; 2],
}

/// Tolerances of a feasible post-impact state (sec 4.2): contact constraints hold the pads'
/// surfaces on the box's, so after the impact the pads must move with the box. The largest
/// ‖ω_pad − ω_box‖ (rad/s) over the feasibility window: rigid pads stay below 0.005 rad/s in
/// the thesis setup, a 2 mm skin keeps 0.05–0.2 rad/s for tens of ms (Fig 4.9).
pub const FEASIBLE_ANGVEL: f64 = 0.02;
/// The same for the pad centre's velocity relative to the box point there (m/s; rigid pads:
/// ≤ 0.001 m/s).
pub const FEASIBLE_VEL: f64 = 0.01;
/// How long after the impact's completion the calibration looks for a feasible instant (s).
/// The thesis took its post-impact state 15 ms after the impact, once the angular velocities
/// agreed (t = 1.015 s, Fig 4.10); a state that is still infeasible this late is refused.
pub const FEASIBLE_SEARCH: f64 = 0.05;

/// The calibration's nominal impact produced no feasible post-impact state: the pads still
/// move against the box ([`FEASIBLE_ANGVEL`], [`FEASIBLE_VEL`]) over the [`FEASIBILITY_WINDOW`]
/// at every instant up to [`FEASIBLE_SEARCH`] after the impact's completion, so no post-impact
/// reference with contact constraints can pass through it (thesis sec 4.2, Fig 4.9). A sweep
/// records it as the outcome `infeasible_post_state`.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error(
    "infeasible post-impact state: the nominal impact was complete at t = {t_complete:.3} s, but up to {search_ms:.0} ms later the pads still turn against the box by up to {angvel:.3} rad/s and slide by {vel:.4} m/s within {window_ms:.0} ms (feasible: ≤ {tol_ang} rad/s and ≤ {tol_vel} m/s); no post-impact reference is built on it (a compliant skin, `setup.skin_thickness`, does this: thesis sec 4.2)"
)]
pub struct InfeasiblePostState {
    pub t_complete: f64,
    /// The smallest window maxima found over the search (rad/s, m/s).
    pub angvel: f64,
    pub vel: f64,
    pub search_ms: f64,
    pub window_ms: f64,
    pub tol_ang: f64,
    pub tol_vel: f64,
}

/// The calibration's nominal run never completed an impact with full surface contact on both
/// pads (an arm too weak to reach the box, an approach too fast to settle): no post-impact
/// reference exists. A sweep records it as the outcome `no_full_contact` without a run.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error(
    "the nominal run of scenario `{scenario}` did not complete an impact with full surface contact on both pads before t = {t_end} s"
)]
pub struct NoNominalImpact {
    pub scenario: String,
    pub t_end: f64,
}

/// Which controller modes a run may use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ModeScope {
    /// Ante-impact mode only, whatever the contacts do (the calibration's nominal run, as the
    /// thesis did).
    AnteOnly,
    /// The variant's mode switches.
    AllModes,
}

/// How far the references' sample cache reaches: the longest run of the scenario.
fn sample_horizon(scenario: &Scenario) -> f64 {
    scenario.timing.ante_tf.max(scenario.timing.post_tf)
}

/// `(x, y, z)` as an array.
fn v3(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

impl Setup {
    /// The setup with the post-impact reference from the scenario file's post-impact state
    /// (for free-motion runs, where no impact happens).
    pub fn new(scenario: &Scenario, box_present: bool) -> Result<Setup> {
        let mut scene = scenario.scene()?;
        scene.box_present = box_present;
        let model = scene.model()?;
        let refs = build(&model, &scenario.ante_spec()?, &scenario.post_spec(&scene))
            .context("building the reference trajectories")?
            .with_sample_table(scene.dt, sample_horizon(scenario));
        Setup::assemble(scene, model, refs)
    }

    fn assemble(scene: SceneConfig, model: Model, refs: References) -> Result<Setup> {
        let desc = scene.arm_description()?;
        let bases = scene.mounting.bases(&desc);
        Ok(Setup {
            scene,
            desc,
            bases,
            model,
            refs,
        })
    }

    /// The setup of a box-lift scenario with the post-impact reference made compatible with
    /// this simulator's impact (sec 3.3.1, 4.2): simulate the nominal configuration tracking
    /// the extended ante-impact reference into the impact, detect the impact's completion,
    /// read the post-impact task state there and build the post-impact reference through it.
    /// The nominal run is the thesis's ante-impact mode ([`AnteFamily::Thesis`]).
    pub fn calibrated(
        scenario: &Scenario,
        scene: &SceneConfig,
    ) -> Result<(Setup, ImpactCalibration)> {
        Self::calibrated_for(scenario, scene, AnteFamily::Thesis)
    }

    /// [`Setup::calibrated`] for the controllers of an ante-impact family: the nominal run
    /// runs that family's ante-impact mode, so the post-impact reference passes through the
    /// state *its* impact produces.
    pub fn calibrated_for(
        scenario: &Scenario,
        scene: &SceneConfig,
        family: AnteFamily,
    ) -> Result<(Setup, ImpactCalibration)> {
        Self::calibrated_traced_for(scenario, scene, family).1
    }

    /// [`Setup::calibrated`] with the trace of its nominal run around the impact (columns `t`,
    /// `kuka{1,2}_angvel_{x,y,z}`, `box_angvel_{x,y,z}`, `relative_angvel`, `relative_vel`,
    /// `impact_complete`; thesis Figs 4.9/4.10), also when the calibration fails.
    pub fn calibrated_traced(
        scenario: &Scenario,
        scene: &SceneConfig,
    ) -> (Trace, Result<(Setup, ImpactCalibration)>) {
        Self::calibrated_traced_for(scenario, scene, AnteFamily::Thesis)
    }

    /// [`Setup::calibrated_traced`] for the controllers of an ante-impact family.
    pub fn calibrated_traced_for(
        scenario: &Scenario,
        scene: &SceneConfig,
        family: AnteFamily,
    ) -> (Trace, Result<(Setup, ImpactCalibration)>) {
        let mut trace = Trace::default();
        let r = Self::calibrate_into(scenario, scene, family, &mut trace);
        (trace, r)
    }

    fn calibrate_into(
        scenario: &Scenario,
        scene: &SceneConfig,
        family: AnteFamily,
        trace: &mut Trace,
    ) -> Result<(Setup, ImpactCalibration)> {
        let nominal = calibration_scene(scene);
        let model = nominal.model()?;
        let post_spec = scenario.post_spec(&nominal);
        let refs = build(&model, &scenario.ante_spec()?, &post_spec)
            .context("building the reference trajectories")?;
        let NominalImpact {
            t_first_contact: t1,
            t_complete,
            state,
        } = simulate_nominal_impact(scenario, &nominal, &model, &refs, family, trace)?;
        let s = state.reading;
        let dirs = link4_directions(&model, &refs, &s);
        let spec = post_spec_through(post_spec, &s, dirs);
        let refs = build(&model, &scenario.ante_spec()?, &spec)
            .context("building the post-impact reference through the measured impact state")?
            .with_sample_table(nominal.dt, sample_horizon(scenario));
        let cal = ImpactCalibration {
            t_first_contact: t1,
            t_complete,
            t_state: s.t,
            relative_angvel: state.angvel,
            relative_vel: state.vel,
            box_pos: v3(&s.box_pose.p),
            box_vel: v3(&s.box_linvel),
            box_angvel: v3(&s.box_angvel),
            dir: [v3(&dirs[0].0), v3(&dirs[1].0)],
            dirvel: [v3(&dirs[0].1), v3(&dirs[1].1)],
        };
        let mut scene = scene.clone();
        scene.box_present = true;
        Ok((Setup::assemble(scene, model, refs)?, cal))
    }
}

/// The scene with the box present at its nominal pose and width.
pub fn nominal_scene(scene: &SceneConfig) -> SceneConfig {
    let mut nominal = scene.clone();
    nominal.box_offset = Vector3::zeros();
    nominal.box_yaw = 0.0;
    nominal.box_width_error = 0.0;
    nominal.box_present = true;
    nominal
}

/// The scene the calibration's nominal impact runs in: [`nominal_scene`], on rigid pads when
/// the scene asks for a rigid-pad reference (`rigid_pad_reference`: the runs' plant keeps its
/// skin, the post-impact reference is the rigid pads' one).
pub fn calibration_scene(scene: &SceneConfig) -> SceneConfig {
    let mut nominal = nominal_scene(scene);
    if nominal.rigid_pad_reference {
        nominal.skin_thickness = 0.0;
    }
    nominal
}

/// Watches the nominal run for the first contact and the completed impact (both pads in full
/// surface contact, box velocity settled), then records the pads' motion relative to the box
/// for the feasibility search.
struct ImpactCompletion<'m> {
    crit: ContactCriteria,
    pad_side: f64,
    model: &'m Model,
    first: Option<f64>,
    prev_v: Option<Vector3<f64>>,
    /// Readings from the completion on, with the relative (angular, linear) velocities.
    after: Vec<Relative>,
    /// From `trace_from` on: the pads' and the box's angular velocity (Figs 4.9/4.10).
    trace_from: f64,
    trace: Trace,
}

impl ImpactCompletion<'_> {
    /// Whether the impact completes at this reading (first contact noted on the way).
    fn completes(&mut self, s: &SensorReading) -> bool {
        let crit = &self.crit;
        if self.first.is_none() && (crit.in_contact(&s.pads[0]) || crit.in_contact(&s.pads[1])) {
            self.first = Some(s.t);
        }
        self.first.is_some() && {
            let full = (0..2).all(|a| crit.full_contact(&s.pads[a], self.pad_side));
            impact_complete(full, self.prev_v.as_ref(), &s.box_linvel)
        }
    }

    /// The pads' motion relative to the box at `s`, appended to the trace.
    fn record(&mut self, s: &SensorReading, complete: bool) -> (f64, f64) {
        let m = pad_box_motion(self.model, s);
        let tr = &mut self.trace;
        tr.begin_row();
        tr.put_f64(|| "t".into(), s.t);
        for (a, w) in m.pad_angvel.iter().enumerate() {
            tr.put_vec3(|| format!("kuka{}_angvel", a + 1), w);
        }
        tr.put_vec3(|| "box_angvel".into(), &s.box_angvel);
        tr.put_f64(|| "relative_angvel".into(), m.angvel);
        tr.put_f64(|| "relative_vel".into(), m.vel);
        tr.put_u32(|| "impact_complete".into(), u32::from(complete));
        tr.end_row();
        (m.angvel, m.vel)
    }
}

impl Observer for ImpactCompletion<'_> {
    fn before(&mut self, s: &SensorReading) -> Flow {
        let complete = !self.after.is_empty() || self.completes(s);
        self.prev_v = Some(s.box_linvel);
        if !complete {
            if s.t >= self.trace_from {
                self.record(s, false);
            }
            return Flow::Continue;
        }
        let (angvel, vel) = self.record(s, true);
        self.after.push(Relative {
            reading: *s,
            angvel,
            vel,
        });
        let end = self.after[0].reading.t + FEASIBLE_SEARCH + FEASIBILITY_WINDOW;
        if s.t > end - 0.5e-6 {
            Flow::Stop
        } else {
            Flow::Continue
        }
    }
}

/// A reading after the impact's completion and the pads' motion relative to the box there,
/// max over both pads (or, from [`first_feasible`], over its feasibility window).
#[derive(Clone, Copy)]
struct Relative {
    reading: SensorReading,
    /// ‖ω_pad − ω_box‖ (rad/s).
    angvel: f64,
    /// ‖v_pad − (v_box + ω_box × r)‖ (m/s).
    vel: f64,
}

/// The first reading at which the post-impact state is feasible: the pads' relative
/// velocities stay within the tolerances over the feasibility window from it. Returns the
/// reading with its window maxima, or the infeasibility (with the best window found).
fn first_feasible(
    after: &[Relative],
    dt: f64,
) -> std::result::Result<Relative, InfeasiblePostState> {
    let t0 = after[0].reading.t;
    let mut best = (f64::INFINITY, f64::INFINITY);
    for (i, start) in after.iter().enumerate() {
        let t = start.reading.t;
        if t > t0 + FEASIBLE_SEARCH + 0.5 * dt {
            break;
        }
        let window = after[i..]
            .iter()
            .take_while(|r| r.reading.t <= t + FEASIBILITY_WINDOW + 0.5 * dt);
        let (angvel, vel, last) = window.fold((0.0f64, 0.0f64, t), |(a, l, _), r| {
            (a.max(r.angvel), l.max(r.vel), r.reading.t)
        });
        // the window is whole (the run went on long enough after `t`)
        if last < t + FEASIBILITY_WINDOW - 0.5 * dt {
            continue;
        }
        if angvel <= FEASIBLE_ANGVEL && vel <= FEASIBLE_VEL {
            return Ok(Relative {
                reading: start.reading,
                angvel,
                vel,
            });
        }
        if angvel < best.0 {
            best = (angvel, vel);
        }
    }
    Err(InfeasiblePostState {
        t_complete: t0,
        angvel: best.0,
        vel: best.1,
        search_ms: FEASIBLE_SEARCH * 1e3,
        window_ms: FEASIBILITY_WINDOW * 1e3,
        tol_ang: FEASIBLE_ANGVEL,
        tol_vel: FEASIBLE_VEL,
    })
}

/// What the calibration's nominal run measured.
struct NominalImpact {
    t_first_contact: f64,
    t_complete: f64,
    /// The feasible post-impact reading and its window maxima.
    state: Relative,
}

/// The nominal configuration tracking the extended ante-impact reference into the box (ante
/// mode only); `trace` gets the pads' and the box's angular velocity from 50 ms before τ.
fn simulate_nominal_impact(
    scenario: &Scenario,
    nominal: &SceneConfig,
    model: &Model,
    refs: &References,
    family: AnteFamily,
    trace: &mut Trace,
) -> Result<NominalImpact> {
    let desc = nominal.arm_description()?;
    let mut plant = Plant::new(&desc, nominal, nominal.mounting.bases(&desc))?;
    plant.set_state(&scenario.initial_q("nominal")?, &[VecJ::zeros(); 2]);
    let settings = controller_settings(
        scenario,
        nominal,
        &RunOptions::default(),
        ModeScope::AnteOnly,
    );
    let mut watch = ImpactCompletion {
        crit: settings.contact,
        pad_side: nominal.pad_side,
        model,
        first: None,
        prev_v: None,
        after: Vec::new(),
        trace_from: scenario.timing.tau - 0.05,
        trace: Trace::with_capacity(200),
    };
    let mut ctrl = Controller::with_entry(model.clone(), refs.clone(), settings, family.entry());
    let n = (scenario.timing.ante_tf / scenario.timing.control_period).round() as usize;
    // the nominal run that calibrates the post-impact reference: a perfect boundary
    drive(
        &mut plant,
        &mut ctrl,
        n,
        &mut Faults::none(),
        &mut [&mut watch],
    );
    *trace = std::mem::take(&mut watch.trace);
    match (watch.first, watch.after.first()) {
        (Some(t_first_contact), Some(done)) => Ok(NominalImpact {
            t_first_contact,
            t_complete: done.reading.t,
            state: first_feasible(&watch.after, scenario.timing.control_period)?,
        }),
        _ => Err(NoNominalImpact {
            scenario: scenario.name.clone(),
            t_end: scenario.timing.ante_tf,
        }
        .into()),
    }
}

/// The link-4 directions u and velocities u̇ of both arms at a reading (eq 3.20).
fn link4_directions(
    model: &Model,
    refs: &References,
    s: &SensorReading,
) -> [(Vector3<f64>, Vector3<f64>); 2] {
    let mut d = model.data();
    model.update(&mut d, &s.q, &s.dq);
    [0, 1].map(|a| {
        let u = d.arms[a].o_m[LINK4].r * refs.u_body[a];
        (u, d.arms[a].omega[LINK4].cross(&u))
    })
}

/// The post-impact reference conditions moved to pass through the measured state at `s.t`.
fn post_spec_through(
    mut spec: PostSpec,
    s: &SensorReading,
    dirs: [(Vector3<f64>, Vector3<f64>); 2],
) -> PostSpec {
    spec.t_state = s.t;
    spec.state.box_pos = s.box_pose.p;
    spec.state.box_vel = s.box_linvel;
    spec.state.box_rot = s.box_pose.r;
    spec.state.box_angvel = s.box_angvel;
    spec.state.dir = Some(dirs);
    spec
}

/// Controller settings for a scenario and run options.
pub fn controller_settings(
    scenario: &Scenario,
    scene: &SceneConfig,
    opts: &RunOptions,
    scope: ModeScope,
) -> ControllerSettings {
    ControllerSettings {
        use_direction_task: opts.use_direction_task,
        qp: opts.qp.clone(),
        ante_only: scope == ModeScope::AnteOnly,
        ..ControllerSettings::new(
            opts.variant,
            scenario.timing,
            scenario.gains.clone(),
            scene.pad_side,
            scene.friction,
        )
    }
}
