//! `qp-rs-interim`: QP-based reference spreading with an interim mode (van Steen et al., ACC
//! 2022, arXiv 2111.05211; IEEE T-RO 2024, arXiv 2305.08643; docs/controllers/qp-rs-interim.md).
//! From the first detected impact until full surface contact on both pads (or the timeout),
//! the ante-impact QP (thesis eq 3.79) runs on the measured state and the extended ante-impact
//! reference with the tasks' position feedback and no velocity feedback:
//! ÿ* = ÿ_ref(t) + k_p (y_ref(t) − y) ([ACC22] abstract: "velocity feedback is disabled").

use super::ControllerStrategy;
use crate::control::modes::StepTiming;
use crate::control::qp::QpReport;
use crate::control::{Controller, Feedback};
use crate::interface::{SensorReading, TorqueCommand};

/// The interim mode's command law (no state: the shell holds the full-contact count and the
/// entry time).
#[derive(Clone, Copy, Debug, Default)]
pub struct QpRsInterim;

/// The registry row's constructor.
pub fn build() -> Box<dyn ControllerStrategy> {
    Box::new(QpRsInterim)
}

impl ControllerStrategy for QpRsInterim {
    /// The default `ante_step`: no state before the switch.
    fn ante_stateless(&self) -> bool {
        true
    }

    fn intermediate_step(
        &mut self,
        ctl: &mut Controller,
        s: &SensorReading,
        timing: &mut StepTiming,
    ) -> (TorqueCommand, QpReport) {
        ctl.ante_on_measured(s, Feedback::PositionOnly, timing)
    }
}
