//! The frontier search of a `[frontier]` file ([`crate::scenario::Frontier`]): for one
//! (axis point, configuration, seed, variant) the largest (or smallest) value of the searched
//! axis at which the criterion holds, by deterministic bracketing and bisection.
//!
//! The probes lie on a fixed lattice from the end where the criterion should hold
//! (`seek = "largest"`: `low`, `low + tolerance`, `low + 2 tolerance`, …, `high`;
//! `"smallest"`: from `high` down to `low`), so a probe value is a pure function of the file and
//! of the outcomes before it, never of time or thread. The search probes both ends (the range
//! is bracketed when the criterion holds at the first and fails at the last), then bisects the
//! lattice indices until the passing and the failing probe are neighbours: at most
//! `2 + ⌈log₂ K⌉` runs for `K = ⌈(high − low)/tolerance⌉` steps, within the bound
//! `⌈log₂((high − low)/tolerance)⌉ + 3`. The frontier value is the last passing lattice point;
//! its failing neighbour is `tolerance` beyond it (closer where `high` cuts the last step).

use crate::outcome::Outcome;
use crate::scenario::{Criterion, Frontier, Seek};
use crate::sim::LiftMetrics;

/// The probe values of a search, indexed from the end where the criterion should hold.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lattice {
    /// Value at index 0 (`low` for [`Seek::Largest`], `high` for [`Seek::Smallest`]).
    start: f64,
    /// Signed step (± tolerance).
    step: f64,
    /// Value at the last index (the other end of the range).
    end: f64,
    /// Last index K = ⌈(high − low)/tolerance⌉.
    steps: usize,
}

impl Lattice {
    pub fn of(f: &Frontier) -> Lattice {
        // a range that is a whole number of tolerances up to rounding has exactly that many
        let steps = (((f.high - f.low) / f.tolerance) * (1.0 - 1e-12))
            .ceil()
            .max(1.0) as usize;
        match f.seek {
            Seek::Largest => Lattice {
                start: f.low,
                step: f.tolerance,
                end: f.high,
                steps,
            },
            Seek::Smallest => Lattice {
                start: f.high,
                step: -f.tolerance,
                end: f.low,
                steps,
            },
        }
    }

    /// The value at index `k` (`end` from the last index on).
    pub fn value(&self, k: usize) -> f64 {
        if k >= self.steps {
            self.end
        } else {
            self.start + k as f64 * self.step
        }
    }

    /// Last index.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// Most runs a search on this lattice takes: both ends, then ⌈log₂ K⌉ bisections.
    pub fn max_probes(&self) -> usize {
        2 + ceil_log2(self.steps)
    }
}

/// ⌈log₂ n⌉ for n ≥ 1.
fn ceil_log2(n: usize) -> usize {
    (usize::BITS - (n.max(1) - 1).leading_zeros()) as usize
}

/// The bound of the search's cost the bench promises: ⌈log₂((high − low)/tolerance)⌉ + 3 runs.
pub fn cost_bound(f: &Frontier) -> usize {
    ((f.high - f.low) / f.tolerance).log2().ceil().max(0.0) as usize + 3
}

/// How a search ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    /// The criterion holds at the start, fails at the end, and the frontier lies between two
    /// neighbouring probes.
    Bracketed,
    /// Not bracketed: the criterion still holds at the end of the range (the frontier value is
    /// the end, a bound only).
    HoldsAtEnd,
    /// Not bracketed: the criterion fails already at the start (no frontier value).
    FailsAtStart,
}

impl Status {
    /// The name in `frontier.parquet`.
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Bracketed => "bracketed",
            Status::HoldsAtEnd => "holds_at_end",
            Status::FailsAtStart => "fails_at_start",
        }
    }
}

/// One probe: the value, whether the criterion held, and what the run returned.
#[derive(Debug)]
pub struct Probe<T> {
    pub value: f64,
    pub holds: bool,
    pub result: T,
}

/// A finished search.
#[derive(Debug)]
pub struct Search<T> {
    pub status: Status,
    /// The probes in the order they ran.
    pub probes: Vec<Probe<T>>,
    /// The probe at the frontier value (the last lattice point at which the criterion holds;
    /// `None` when it fails at the start).
    pub at_value: Option<usize>,
    /// Its failing neighbour (`None` when the criterion holds at the end).
    pub beyond: Option<usize>,
}

impl<T> Search<T> {
    /// The frontier value (None: the criterion fails at the start).
    pub fn value(&self) -> Option<f64> {
        self.at_value.map(|i| self.probes[i].value)
    }

    /// The failing value next to it (None: holds at the end).
    pub fn beyond_value(&self) -> Option<f64> {
        self.beyond.map(|i| self.probes[i].value)
    }
}

/// Runs the search: `probe(x)` runs the sweep's run with the axis at `x` and says whether the
/// criterion held. An error of a probe ends the search with it.
pub fn search<T, E>(
    lattice: &Lattice,
    mut probe: impl FnMut(f64) -> Result<(bool, T), E>,
) -> Result<Search<T>, E> {
    let mut probes = Vec::with_capacity(lattice.max_probes());
    let mut run = |k: usize, probes: &mut Vec<Probe<T>>| -> Result<bool, E> {
        let value = lattice.value(k);
        let (holds, result) = probe(value)?;
        probes.push(Probe {
            value,
            holds,
            result,
        });
        Ok(holds)
    };
    if !run(0, &mut probes)? {
        return Ok(Search {
            status: Status::FailsAtStart,
            probes,
            at_value: None,
            beyond: Some(0),
        });
    }
    let (mut lo, mut hi) = (0usize, lattice.steps());
    if run(hi, &mut probes)? {
        return Ok(Search {
            status: Status::HoldsAtEnd,
            probes,
            at_value: Some(1),
            beyond: None,
        });
    }
    let (mut lo_probe, mut hi_probe) = (0usize, 1usize);
    while hi - lo > 1 {
        let mid = lo + (hi - lo) / 2;
        if run(mid, &mut probes)? {
            (lo, lo_probe) = (mid, probes.len() - 1);
        } else {
            (hi, hi_probe) = (mid, probes.len() - 1);
        }
    }
    Ok(Search {
        status: Status::Bracketed,
        probes,
        at_value: Some(lo_probe),
        beyond: Some(hi_probe),
    })
}

/// Whether a run's outcome and metrics meet the criterion.
pub fn holds(criterion: Criterion, outcome: Outcome, m: &LiftMetrics) -> bool {
    outcome == Outcome::Lifted
        && match criterion {
            Criterion::Lifted => true,
            // NaN: a variant without an intermediate mode
            Criterion::LiftedWithoutTimeout => m.intermediate_timed_out != 1.0,
            Criterion::LiftedOffLimits => m.saturated_steps == 0.0,
        }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frontier(low: f64, high: f64, tolerance: f64, seek: Seek) -> Frontier {
        Frontier {
            axis: "ante.impact_speed_scale".into(),
            low,
            high,
            tolerance,
            criterion: Criterion::Lifted,
            seek,
        }
    }

    /// The search of a threshold function.
    fn find(f: &Frontier, threshold: f64) -> Search<()> {
        let l = Lattice::of(f);
        search(&l, |x| {
            let holds = match f.seek {
                Seek::Largest => x <= threshold,
                Seek::Smallest => x >= threshold,
            };
            Ok::<_, ()>((holds, ()))
        })
        .unwrap()
    }

    /// Over many ranges, tolerances and thresholds: the value is the last passing lattice point,
    /// its failing neighbour at most one tolerance beyond, and the cost within
    /// ⌈log₂((high − low)/tolerance)⌉ + 3 runs (in fact 2 + ⌈log₂ K⌉).
    #[test]
    fn the_value_is_right_to_its_tolerance_within_the_cost_bound() {
        let mut rng = crate::rng::Rng::new(29);
        for case in 0..4000 {
            let low = rng.uniform() * 2.0;
            let high = low + 0.01 + rng.uniform() * 5.0;
            let tol = (high - low) * 10f64.powf(-0.2 - 3.5 * rng.uniform());
            let seek = if case % 2 == 0 {
                Seek::Largest
            } else {
                Seek::Smallest
            };
            let f = frontier(low, high, tol, seek);
            let threshold = low - 0.5 + rng.uniform() * (high - low + 1.0);
            let s = find(&f, threshold);
            let l = Lattice::of(&f);
            assert!(s.probes.len() <= l.max_probes(), "{f:?}");
            assert!(
                s.probes.len() <= cost_bound(&f),
                "{f:?}: {}",
                s.probes.len()
            );
            let inside = (low..=high).contains(&threshold);
            match s.status {
                Status::Bracketed => {
                    let (v, b) = (s.value().unwrap(), s.beyond_value().unwrap());
                    assert!(s.probes[s.at_value.unwrap()].holds);
                    assert!(!s.probes[s.beyond.unwrap()].holds);
                    assert!((b - v).abs() <= tol * (1.0 + 1e-9), "{f:?} {v} {b}");
                    assert!(inside);
                    // the threshold lies between them
                    assert!(v.min(b) <= threshold + 1e-12 && threshold <= v.max(b) + 1e-12);
                }
                Status::HoldsAtEnd => {
                    assert_eq!(s.probes.len(), 2);
                    let end = if seek == Seek::Largest { high } else { low };
                    assert_eq!(s.value(), Some(end));
                }
                Status::FailsAtStart => {
                    assert_eq!(s.probes.len(), 1);
                    assert_eq!(s.value(), None);
                }
            }
        }
    }

    #[test]
    fn a_whole_number_of_tolerances_gives_that_many_steps() {
        let f = frontier(0.5, 4.0, 0.05, Seek::Largest);
        let l = Lattice::of(&f);
        assert_eq!(l.steps(), 70);
        assert_eq!(l.max_probes(), 9);
        assert_eq!(cost_bound(&f), 10);
        assert_eq!(l.value(0), 0.5);
        assert_eq!(l.value(70), 4.0);
        let f = frontier(0.2, 1.0, 0.02, Seek::Smallest);
        let l = Lattice::of(&f);
        assert_eq!((l.steps(), l.value(0), l.value(40)), (40, 1.0, 0.2));
        assert!((l.value(1) - 0.98).abs() < 1e-15);
    }

    #[test]
    fn the_probes_follow_the_outcomes_only() {
        let f = frontier(0.0, 1.0, 0.125, Seek::Largest);
        let s = find(&f, 0.3);
        let v: Vec<f64> = s.probes.iter().map(|p| p.value).collect();
        assert_eq!(v, [0.0, 1.0, 0.5, 0.25, 0.375]);
        assert_eq!((s.value(), s.beyond_value()), (Some(0.25), Some(0.375)));
    }
}
