//! The controllers' plug-in: what a controller decides beyond the thesis's shell, behind one
//! trait ([`ControllerStrategy`]), one module per controller, one row per controller in the
//! registry ([`crate::control::registry`]).
//!
//! The [`Controller`] is the shell every controller shares: the model and its workspace at the
//! measured state, the references, the settings, the ante-impact, intermediate and
//! post-impact mode states, the mode switching of the row's [`SwitchPolicy`] on the bench's
//! detections, the events, the telemetry and the post-entry torque blend. The strategy adds
//! the command of the ante-impact mode (a row's [`AnteFamily`]: the thesis's by default), the
//! command of the intermediate (interim) mode and the references of the post-impact mode.
//!
//! [`AnteFamily`]: crate::control::AnteFamily
//!
//! [`SwitchPolicy`]: crate::control::SwitchPolicy

pub mod blend_at_impact;
pub mod jump_aware;
pub mod qp_rs_interim;
mod thesis;
pub mod time_invariant_rs;

pub use thesis::{thesis, ThesisStrategy};

use crate::control::modes::StepTiming;
use crate::control::qp::QpReport;
use crate::control::{Controller, Feedback};
use crate::interface::{SensorReading, TorqueCommand};
use crate::trajectory::reference::PostSample;

/// What a controller decides beyond the shell ([`Controller`]). Built once per run by its
/// registry row's `build`.
pub trait ControllerStrategy: Send {
    /// The command of a step in the ante-impact mode, until the shell's switch policy leaves
    /// it. Default: the thesis's ante-impact QP (eq 3.79) on the measured state and the
    /// extended ante-impact reference at the clock's time, with its PD feedback. A strategy that
    /// overrides it belongs to its own [`AnteFamily`] (its registry row says which).
    ///
    /// [`AnteFamily`]: crate::control::AnteFamily
    fn ante_step(
        &mut self,
        ctl: &mut Controller,
        s: &SensorReading,
        timing: &mut StepTiming,
    ) -> (TorqueCommand, QpReport) {
        ctl.ante_on_measured(s, Feedback::Pd, timing)
    }

    /// Whether the strategy keeps no state of its own while the controller is in the
    /// ante-impact mode (its `ante_step` changes nothing in it, as the default's), so that a
    /// new strategy equals one that ran the ante-impact steps: then the runs of the rows of one
    /// [`AnteFamily`] may share their ante-impact prefix and continue each with a new strategy
    /// of its row (`crate::sim::run_variants`). Default: false (no sharing); the strategies
    /// with the default `ante_step` say true.
    ///
    /// [`AnteFamily`]: crate::control::AnteFamily
    fn ante_stateless(&self) -> bool {
        false
    }

    /// The command of a step in the intermediate (interim) mode, from the first detected
    /// impact until the shell's exit (full surface contact on both pads held
    /// `full_contact_steps`, or the timeout); called only for a row with
    /// `SwitchPolicy::ViaIntermediate`. Default: the ante-impact QP (eq 3.79) on the measured
    /// state, with its PD feedback.
    fn intermediate_step(
        &mut self,
        ctl: &mut Controller,
        s: &SensorReading,
        timing: &mut StepTiming,
    ) -> (TorqueCommand, QpReport) {
        ctl.ante_on_measured(s, Feedback::Pd, timing)
    }

    /// The post-impact mode's references at `t` and the force task's normal-force target per
    /// pad (eq 3.81). Default: the calibrated post-impact reference and `post.squeeze`.
    fn post_references(&mut self, ctl: &Controller, t: f64) -> (PostSample, f64) {
        (ctl.references().post_at(t), ctl.settings().post.squeeze)
    }

    /// The post-impact mode's references and normal-force target for the step of reading `s`
    /// (called once per post-impact step, before the QP is built). Default:
    /// [`ControllerStrategy::post_references`] at `s.t`. A strategy whose post-impact
    /// references depend on the sensed state (a phase) overrides this one.
    fn post_step_references(
        &mut self,
        ctl: &mut Controller,
        s: &SensorReading,
    ) -> (PostSample, f64) {
        self.post_references(ctl, s.t)
    }
}
