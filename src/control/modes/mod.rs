//! The controller's modes as states that own their tasks and QP (sec 3.4.1): [`ante`] (also
//! run by the intermediate mode), [`intermediate`] (its reference joint state and the
//! full-contact count) and [`post`].

pub mod ante;
pub mod intermediate;
pub mod post;

/// Wall time of parts of one controller step (µs): the model updates (M, h, G, Jacobians,
/// J̇q̇; in the open-loop and partial-open-loop intermediate modes the update at the QP's state
/// and the kinematics at the measured one) and the QP assembly.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepTiming {
    pub model_us: f64,
    pub assemble_us: f64,
}

/// Runs `update` (a model update: `Model::update` or `Model::update_kinematics`) with its wall
/// time added to `timing.model_us`.
pub(crate) fn timed_model(timing: &mut StepTiming, update: impl FnOnce()) {
    let start = std::time::Instant::now();
    update();
    timing.model_us += start.elapsed().as_secs_f64() * 1e6;
}
