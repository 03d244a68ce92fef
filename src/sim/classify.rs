//! The outcome of a run as a pure function of what the run measured
//! ([`Outcome::classify`]); the definitions are in the README ("Outcomes and metrics").

use super::metrics::LiftMetrics;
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

/// How a box-lift run ended, besides its metrics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LiftEnd {
    /// The controller gave up (the intermediate mode timed out).
    pub gave_up: bool,
    /// Both pads in full surface contact at the last step.
    pub full_contact: bool,
    /// Both pads in contact at the last step.
    pub held: bool,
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
    /// `None`: free motion (no box). `Some(None)`: a box run that recorded no step.
    pub lift: Option<Option<LiftEnd>>,
}

impl Outcome {
    /// The outcome of a run (pure).
    pub fn classify(end: &RunEnd, m: &LiftMetrics, tol: &LiftTolerances) -> Outcome {
        if end.diverged {
            return Outcome::Diverged;
        }
        if end.qp_failed {
            return Outcome::QpFailed;
        }
        match end.lift {
            None if end.qp_failures > 0 => Outcome::QpFailures,
            None => Outcome::Ok,
            Some(None) => Outcome::Diverged,
            Some(Some(l)) => Outcome::classify_lift(&l, m, tol),
        }
    }

    fn classify_lift(l: &LiftEnd, m: &LiftMetrics, tol: &LiftTolerances) -> Outcome {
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
}
