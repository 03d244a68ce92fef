//! The outcome of a run as a pure function of what the run measured ([`RunEnd::outcome`]); the
//! definitions are in the README ("Outcomes and metrics").

use super::metrics::LiftMetrics;
use super::tracker::{LiftEnd, LiftState};
use crate::outcome::Outcome;

/// The lift tolerances of the outcome definitions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LiftTolerances {
    /// Final box position error for `lifted` (m).
    pub box_pos: f64,
    /// Final box orientation error for `lifted` (rad).
    pub box_ori: f64,
    /// Pad slide along the face after full contact beyond which a run `slipped` (m).
    pub slip: f64,
}

impl Default for LiftTolerances {
    fn default() -> Self {
        LiftTolerances {
            box_pos: 0.01,
            box_ori: 0.05,
            slip: 0.01,
        }
    }
}

/// What the driver observed that decides the outcome.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunEnd {
    /// Non-finite state or a joint beyond its limit.
    pub diverged: bool,
    /// The QP failed too often ([`super::drive::QpStats::failed`]).
    pub qp_failed: bool,
    /// Failed solves below that bar.
    pub qp_failures: usize,
    pub lift: LiftState,
}

impl RunEnd {
    /// The outcome of the run (pure).
    pub fn outcome(&self, m: &LiftMetrics, tol: &LiftTolerances) -> Outcome {
        if self.diverged {
            return Outcome::Diverged;
        }
        if self.qp_failed {
            return Outcome::QpFailed;
        }
        match self.lift {
            LiftState::NoBox if self.qp_failures > 0 => Outcome::QpFailures,
            LiftState::NoBox => Outcome::Ok,
            LiftState::NoLastStep => Outcome::Diverged,
            LiftState::Ended(l) => lift_outcome(&l, m, tol),
        }
    }
}

/// The outcome of a box run that ended at a last step.
fn lift_outcome(l: &LiftEnd, m: &LiftMetrics, tol: &LiftTolerances) -> Outcome {
    if l.gave_up || m.t_full_contact.is_nan() {
        Outcome::NoFullContact
    } else if m.final_box_pos_err <= tol.box_pos
        && m.final_box_ori_err <= tol.box_ori
        && l.full_contact
    {
        Outcome::Lifted
    } else if m.max_pad_slip > tol.slip {
        Outcome::Slipped
    } else if !l.held {
        Outcome::Dropped
    } else {
        Outcome::OffTarget
    }
}
