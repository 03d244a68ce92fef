//! How a run ended: one typed [`Outcome`] for the driver, the sweep tables, `compare` and the
//! plots (written to Parquet and JSON as its snake_case name, e.g. `lifted`).
//!
//! Outcomes fall in three [`OutcomeClass`]es: the run succeeded at its task, the controller
//! failed at it (a scientific result, e.g. `slipped`), or the software failed (`error`,
//! `panicked`: no result at all). Progress lines, summaries and figure colours use the class.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// The outcome of one run (README "Outcomes and metrics").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Box lift: at t_f the box is within 1 cm and 0.05 rad of its target and both pads are
    /// in full surface contact.
    Lifted,
    /// Box lift: a pad slid > 1 cm along the box face after full contact.
    Slipped,
    /// Box lift: a pad lost contact.
    Dropped,
    /// Box lift: held, but outside the lift tolerances.
    OffTarget,
    /// Box lift: full surface contact on both pads was never reached (the intermediate mode
    /// gave up; or the setup's calibration never completed its nominal impact, and the run was
    /// not simulated).
    NoFullContact,
    /// Box lift: the setup's calibration found no feasible post-impact state (the pads keep
    /// turning against the box after the nominal impact, thesis sec 4.2 / Fig 4.9), so no
    /// post-impact reference exists and the run was not simulated.
    InfeasiblePostState,
    /// ≥ 10 consecutive failed QP solves, or > 5 % of all.
    QpFailed,
    /// Non-finite state, or a joint beyond its limit.
    Diverged,
    /// Free motion (no box): every QP solve succeeded.
    Ok,
    /// Free motion: some steps fell back after a failed QP solve (below the `qp_failed` bar).
    QpFailures,
    /// Sweep only: the runner returned an error.
    Error,
    /// Sweep only: the runner panicked.
    Panicked,
}

/// What an outcome says about the run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum OutcomeClass {
    /// The task was done (`lifted`, or `ok` for free motion).
    Success,
    /// The run completed and the controller failed at the task: a scientific outcome.
    TaskFailure,
    /// The software failed: no result (`error`, `panicked`).
    SoftwareFailure,
}

impl Outcome {
    /// Every outcome, in the order figures and tables list them (success first).
    pub const ALL: [Outcome; 12] = [
        Outcome::Lifted,
        Outcome::Ok,
        Outcome::OffTarget,
        Outcome::Slipped,
        Outcome::Dropped,
        Outcome::NoFullContact,
        Outcome::InfeasiblePostState,
        Outcome::QpFailures,
        Outcome::QpFailed,
        Outcome::Diverged,
        Outcome::Error,
        Outcome::Panicked,
    ];

    /// The name in the tables (`lifted`, `off_target`, …).
    pub fn as_str(self) -> &'static str {
        match self {
            Outcome::Lifted => "lifted",
            Outcome::Slipped => "slipped",
            Outcome::Dropped => "dropped",
            Outcome::OffTarget => "off_target",
            Outcome::NoFullContact => "no_full_contact",
            Outcome::InfeasiblePostState => "infeasible_post_state",
            Outcome::QpFailed => "qp_failed",
            Outcome::Diverged => "diverged",
            Outcome::Ok => "ok",
            Outcome::QpFailures => "qp_failures",
            Outcome::Error => "error",
            Outcome::Panicked => "panicked",
        }
    }

    /// Position in [`Outcome::ALL`].
    pub fn index(self) -> usize {
        Outcome::ALL.iter().position(|o| *o == self).unwrap_or(0)
    }

    pub fn parse(s: &str) -> Option<Outcome> {
        Outcome::ALL.into_iter().find(|o| o.as_str() == s)
    }

    pub fn class(self) -> OutcomeClass {
        match self {
            Outcome::Lifted | Outcome::Ok => OutcomeClass::Success,
            Outcome::Error | Outcome::Panicked => OutcomeClass::SoftwareFailure,
            _ => OutcomeClass::TaskFailure,
        }
    }

    pub fn is_success(self) -> bool {
        self.class() == OutcomeClass::Success
    }
}

impl fmt::Display for Outcome {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// An outcome name that is not one of [`Outcome::ALL`].
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown outcome `{0}`: expected one of {names}", names = Outcome::ALL.map(Outcome::as_str).join(", "))]
pub struct UnknownOutcome(pub String);

impl FromStr for Outcome {
    type Err = UnknownOutcome;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Outcome::parse(s).ok_or_else(|| UnknownOutcome(s.to_string()))
    }
}

/// How many runs ended in each outcome.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct OutcomeCounts(pub [usize; Outcome::ALL.len()]);

impl OutcomeCounts {
    pub fn add(&mut self, o: Outcome) {
        self.0[o.index()] += 1;
    }

    pub fn get(&self, o: Outcome) -> usize {
        self.0[o.index()]
    }

    /// Runs counted in a class.
    pub fn class(&self, c: OutcomeClass) -> usize {
        Outcome::ALL
            .iter()
            .zip(&self.0)
            .filter(|(o, _)| o.class() == c)
            .map(|(_, n)| n)
            .sum()
    }

    pub fn total(&self) -> usize {
        self.0.iter().sum()
    }
}

impl FromIterator<Outcome> for OutcomeCounts {
    fn from_iter<I: IntoIterator<Item = Outcome>>(it: I) -> Self {
        let mut c = OutcomeCounts::default();
        for o in it {
            c.add(o);
        }
        c
    }
}

/// `471 lifted, 213 other outcomes, 0 errors`: the successes by name, the controller's task
/// failures together, and the software failures (`error`, `panicked`) that left no result.
impl fmt::Display for OutcomeCounts {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let successes: Vec<String> = Outcome::ALL
            .iter()
            .filter(|o| o.is_success() && (self.get(**o) > 0 || **o == Outcome::Lifted))
            .map(|o| format!("{} {o}", self.get(*o)))
            .collect();
        write!(
            f,
            "{}, {} other outcomes, {} errors",
            successes.join(", "),
            self.class(OutcomeClass::TaskFailure),
            self.class(OutcomeClass::SoftwareFailure)
        )
    }
}
