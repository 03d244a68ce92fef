//! The controller's modes as states that own their tasks and QP (sec 3.4.1): [`ante`] (also
//! run by the intermediate mode), [`intermediate`] (its reference joint state and the
//! full-contact count) and [`post`].

pub mod ante;
pub mod intermediate;
pub mod post;

use crate::model::{Data, Model, VecJ};

/// Wall time of parts of one controller step (µs): the model updates (M, h, G, Jacobians,
/// J̇q̇; in the open-loop and partial-open-loop intermediate modes the update at the QP's state
/// and the kinematics at the measured one) and the QP assembly.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepTiming {
    pub model_us: f64,
    pub assemble_us: f64,
}

/// `model.update` with its wall time added to `timing.model_us`.
pub(crate) fn timed_update(
    model: &Model,
    data: &mut Data,
    q: &[VecJ; 2],
    dq: &[VecJ; 2],
    timing: &mut StepTiming,
) {
    let start = std::time::Instant::now();
    model.update(data, q, dq);
    timing.model_us += start.elapsed().as_secs_f64() * 1e6;
}

/// `model.update_kinematics` (FK and velocities only) with its wall time added to
/// `timing.model_us`.
pub(crate) fn timed_kinematics(
    model: &Model,
    data: &mut Data,
    q: &[VecJ; 2],
    dq: &[VecJ; 2],
    timing: &mut StepTiming,
) {
    let start = std::time::Instant::now();
    model.update_kinematics(data, q, dq);
    timing.model_us += start.elapsed().as_secs_f64() * 1e6;
}
