//! The thesis's controllers (Beumer 2019, sec 3.4) and its two baselines: `open-loop`,
//! `partial-open-loop`, `feedforward` (intermediate modes of sec 3.4.3), `no-rs` and
//! `rs-no-intermediate` (no intermediate mode). One strategy, registered five times; they differ
//! in the row's switch policy and in the intermediate mode's state source.

use super::ControllerStrategy;
use crate::control::modes::ante::AnteMode;
use crate::control::modes::{timed_model, StepTiming};
use crate::control::qp::QpReport;
use crate::control::{Controller, Feedback, IntermediateSource, SwitchPolicy, TaskFeedback};
use crate::interface::{SensorReading, TorqueCommand};
use crate::model::{Data, Model};

/// The thesis's intermediate mode on the state its [`IntermediateSource`] names (`None`: the
/// row has no intermediate mode).
#[derive(Clone, Copy, Debug)]
pub struct ThesisStrategy {
    pub source: Option<IntermediateSource>,
}

/// A registry row's constructor: the thesis strategy with `source` (`switch` documents the
/// row's policy; the shell takes it from the row).
pub fn thesis(
    switch: SwitchPolicy,
    source: Option<IntermediateSource>,
) -> Box<dyn ControllerStrategy> {
    debug_assert_eq!(switch == SwitchPolicy::ViaIntermediate, source.is_some());
    Box::new(ThesisStrategy { source })
}

impl ControllerStrategy for ThesisStrategy {
    /// The default `ante_step`: no state before the switch.
    fn ante_stateless(&self) -> bool {
        true
    }

    /// The intermediate mode (sec 3.4.3): the ante-impact QP on the state its
    /// [`IntermediateSource`] names.
    fn intermediate_step(
        &mut self,
        ctl: &mut Controller,
        s: &SensorReading,
        timing: &mut StepTiming,
    ) -> (TorqueCommand, QpReport) {
        let source = self
            .source
            .expect("the intermediate mode runs only for a variant with an intermediate source");
        let Some((q, dq)) = ctl.intermediate.qp_state(source, &s.q) else {
            return ctl.ante_on_measured(s, Feedback::FeedforwardOnly, timing);
        };
        let im = &mut ctl.intermediate;
        timed_model(timing, || ctl.model.update(&mut im.data_ref, &q, &dq));
        ctl.ante.set_references(&ctl.refs, s.t, Feedback::Pd);
        let use_dir = ctl.settings.use_direction_task;
        let out = ctl.ante.solve(&ctl.model, &im.data_ref, use_dir, timing);
        let fed_back = intermediate_feedback(&ctl.model, &ctl.ante, &im.data_ref, source);
        ctl.telemetry.feedback.pads = fed_back;
        im.integrate(&ctl.ante.ddq, ctl.settings.timing.control_period);
        // telemetry shows the measured arm: its pad poses and velocities need the kinematics
        // only (the measured workspace's M, h and G are not read before the next full update)
        ctl.measure_kinematics(s, timing);
        ctl.ante_telemetry();
        out
    }
}

/// What the intermediate mode's pad position tasks fed back (sec 3.4.3): nothing for
/// `open-loop`, whose QP runs on the joint state it integrates itself (no measurement enters);
/// for `partial-open-loop` the errors of the pad pose at the measured q and of its velocity
/// J(q) q̇_ref (the QP's state, `data`). `feedforward` runs the ante-impact QP on the measured
/// state without gains instead.
fn intermediate_feedback(
    model: &Model,
    ante: &AnteMode,
    data: &Data,
    source: IntermediateSource,
) -> [TaskFeedback; 2] {
    if source != IntermediateSource::PartialOpenLoop {
        return [TaskFeedback::NONE; 2];
    }
    [0, 1].map(|a| {
        let arm = &model.arms[a];
        let d = &data.arms[a];
        let p = arm.pad_pose(d).p;
        let v = arm.point_velocity(d, crate::model::PAD_LINK, &p);
        let v = nalgebra::Vector3::new(v[0], v[1], v[2]);
        TaskFeedback::pd(&ante.references(a).pos, &p, &v, &ante.position_gains(a))
    })
}
