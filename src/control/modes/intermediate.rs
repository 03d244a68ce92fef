//! The intermediate mode (sec 3.4.3), from the first detected impact until full surface contact
//! on both pads: the ante-impact QP on a reference joint state integrated from its own q̈
//! (`open-loop`), on the measured q with that reference q̇ (`partial-open-loop`), or on the
//! measured state without feedback (`feedforward`, eq 3.80).

use crate::control::registry::IntermediateSource;
use crate::model::{Data, Model, VecJ};

/// The intermediate mode's own state.
#[derive(Clone)]
pub struct IntermediateMode {
    /// Workspace at the reference joint state.
    pub data_ref: Data,
    /// Reference joint state (integrated from the QP's own q̈).
    q_ref: [VecJ; 2],
    dq_ref: [VecJ; 2],
    /// Consecutive steps with full surface contact on both pads.
    full_count: u32,
}

impl IntermediateMode {
    pub fn new(model: &Model) -> IntermediateMode {
        IntermediateMode {
            data_ref: model.data(),
            q_ref: [VecJ::zeros(); 2],
            dq_ref: [VecJ::zeros(); 2],
            full_count: 0,
        }
    }

    /// Enters the mode from the joint state before the impact.
    pub fn enter(&mut self, q: [VecJ; 2], dq: [VecJ; 2]) {
        self.q_ref = q;
        self.dq_ref = dq;
        self.full_count = 0;
    }

    /// Counts a step with (`full`) or without full surface contact; true once it held
    /// `needed` consecutive steps.
    pub fn full_contact_held(&mut self, full: bool, needed: u32) -> bool {
        self.full_count = if full { self.full_count + 1 } else { 0 };
        self.full_count >= needed
    }

    /// The joint state the QP runs on (`measured_q` for `partial-open-loop`); `None` for
    /// `feedforward` (the measured state).
    pub fn qp_state(
        &self,
        source: IntermediateSource,
        measured_q: &[VecJ; 2],
    ) -> Option<([VecJ; 2], [VecJ; 2])> {
        match source {
            IntermediateSource::OpenLoop => Some((self.q_ref, self.dq_ref)),
            IntermediateSource::PartialOpenLoop => Some((*measured_q, self.dq_ref)),
            IntermediateSource::Feedforward => None,
        }
    }

    /// Integrates the reference joint state from the QP's q̈ (semi-implicit Euler).
    pub fn integrate(&mut self, ddq: &[VecJ; 2], dt: f64) {
        for ((q, dq), dd) in self.q_ref.iter_mut().zip(&mut self.dq_ref).zip(ddq) {
            *dq += dd * dt;
            *q += *dq * dt;
        }
    }
}
