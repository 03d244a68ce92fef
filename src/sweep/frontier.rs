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

use super::{RunOutput, RunSpec, Runner};
use crate::outcome::Outcome;
use crate::polars::prelude::*;
use crate::scenario::{Criterion, Frontier, Seek};
use crate::sim::LiftMetrics;
use anyhow::{anyhow, Context, Result};
use std::path::{Path, PathBuf};
use std::sync::Arc;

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
    /// A probe's run returned an error or panicked (the row's `error` says which): no result.
    Failed,
}

impl Status {
    /// The name in `frontier.parquet`.
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Bracketed => "bracketed",
            Status::HoldsAtEnd => "holds_at_end",
            Status::FailsAtStart => "fails_at_start",
            Status::Failed => "failed",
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

/// A probe as `frontier.parquet` lists it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProbeRow {
    pub value: f64,
    pub outcome: Outcome,
    pub holds: bool,
}

/// What the run one step beyond the frontier did: how the controller failed first.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Beyond {
    pub value: f64,
    pub outcome: Outcome,
    /// Its `peak_tau_ratio`, `saturated_steps`, `intermediate_timed_out` and `max_pad_slip`
    /// (NaN where they do not apply).
    pub peak_tau_ratio: f64,
    pub saturated_steps: f64,
    pub intermediate_timed_out: f64,
    pub max_pad_slip: f64,
}

/// The search columns of one row (the row's run is the probe at the frontier value, or at the
/// start of the range when the criterion fails there).
#[derive(Clone, Debug, PartialEq)]
pub struct FrontierRecord {
    pub status: Status,
    /// The frontier value (None: fails at the start).
    pub value: Option<f64>,
    /// The failing probe next to it (None: holds at the end).
    pub beyond: Option<Beyond>,
    /// Every probe in the order it ran.
    pub probes: Vec<ProbeRow>,
}

/// The run of `spec` with the searched axis at `x`: its scenario, initial configuration and
/// scene resolved again (the random draws come from the same seed, so this is the run a plain
/// sweep with the axis at `x` makes).
pub fn probe_spec(f: &Frontier, spec: &RunSpec, x: f64) -> Result<RunSpec> {
    let resolved = Arc::new(f.at_value(&spec.resolved, x));
    let (q0, scene) = super::perturbed(&resolved, &spec.config, spec.seed)?;
    let mut axes = spec.axes.clone();
    axes.push((f.axis.clone(), x));
    Ok(RunSpec {
        axes,
        resolved,
        q0,
        scene,
        ..spec.clone()
    })
}

/// Runs one item of the plan: the plain run, or the frontier search of a `[frontier]` file
/// (one item of the run plan is one whole search: its probes run one after the other on the
/// worker that took the item, so chunks, shards, resume and merge treat a search like a run).
/// With `want_trace` the row's trace is the trace of the probe at the frontier value.
pub fn run_item(runner: &dyn Runner, spec: &RunSpec, want_trace: bool) -> Result<RunOutput> {
    let Some(f) = spec.resolved.frontier.clone() else {
        return runner.run(spec, want_trace);
    };
    let lattice = Lattice::of(&f);
    let s = search(&lattice, |x| -> Result<(bool, RunOutput)> {
        let out = runner.run(&probe_spec(&f, spec, x)?, want_trace)?;
        Ok((
            holds(f.criterion, out.record.outcome, &out.record.metrics),
            out,
        ))
    })?;
    let probes = s
        .probes
        .iter()
        .map(|p| ProbeRow {
            value: p.value,
            outcome: p.result.record.outcome,
            holds: p.holds,
        })
        .collect();
    let beyond = s.beyond.map(|i| {
        let (p, m) = (&s.probes[i], &s.probes[i].result.record.metrics);
        Beyond {
            value: p.value,
            outcome: p.result.record.outcome,
            peak_tau_ratio: m.peak_tau_ratio,
            saturated_steps: m.saturated_steps,
            intermediate_timed_out: m.intermediate_timed_out,
            max_pad_slip: m.max_pad_slip,
        }
    });
    let value = s.value();
    let row_probe = s.at_value.unwrap_or(0);
    let mut rec = s
        .probes
        .into_iter()
        .nth(row_probe)
        .map(|p| p.result)
        .expect("a search runs at least one probe");
    rec.frontier = Some(FrontierRecord {
        status: s.status,
        value,
        beyond,
        probes,
    });
    Ok(rec)
}

/// `<out>/frontier.parquet` from `<out>/runs.parquet`: one row per search (the rows of the
/// `[frontier]` files), its key and axis columns, `outcome`, `error` and the frontier columns.
/// A projection of runs.parquet, so it is as deterministic (thread count, shards, resume,
/// merge). Without searches no file is written (and an older one is removed). Returns the path
/// written.
pub fn write_table(out: &Path) -> Result<Option<PathBuf>> {
    let runs = out.join("runs.parquet");
    let path = out.join("frontier.parquet");
    let open =
        || std::fs::File::open(&runs).with_context(|| format!("cannot open {}", runs.display()));
    let schema = ParquetReader::new(open()?)
        .schema()
        .map_err(|e| anyhow!("cannot read {}: {e}", runs.display()))?;
    if schema.get(COLUMNS[0]).is_none() {
        if path.exists() {
            std::fs::remove_file(&path)
                .with_context(|| format!("cannot remove {}", path.display()))?;
        }
        return Ok(None);
    }
    let names: Vec<&str> = schema.iter_names().map(|n| n.as_str()).collect();
    let metrics_from = names
        .iter()
        .position(|n| *n == "outcome")
        .unwrap_or(names.len());
    let keep: Vec<String> = names[..metrics_from]
        .iter()
        .chain(["outcome", "error"].iter())
        .chain(COLUMNS.iter())
        .map(|n| n.to_string())
        .collect();
    let df = ParquetReader::new(open()?)
        .with_columns(Some(keep))
        .finish()
        .map_err(|e| anyhow!("cannot read {}: {e}", runs.display()))?;
    let searches = df.column(COLUMNS[0])?.is_not_null();
    let mut df = df.filter(&searches)?;
    crate::output::write_frame_atomic(&mut df, &path)?;
    Ok(Some(path))
}

/// What a `[frontier]` file's items are, for `validate` and `sweep --dry-run`: `n` searches of
/// the axis, at most so many runs each and in all (None for a plain file).
pub fn describe(file: &crate::scenario::ScenarioFile) -> Option<String> {
    let f = file.raw.frontier.as_ref()?;
    let n = file.run_count();
    let each = Lattice::of(f).max_probes();
    Some(format!(
        "{n} frontier search{} of `{}` over [{}, {}] to {} ({}: at most {each} runs each, {} in all)",
        if n == 1 { "" } else { "es" },
        f.axis,
        f.low,
        f.high,
        f.tolerance,
        f.criterion.as_str(),
        n * each
    ))
}

/// What fails first one step beyond the frontier: the outcome there, or, for a run that still
/// lifted but broke a stricter criterion, `intermediate_timeout` or `saturation`.
pub fn fails_first(criterion: Criterion, b: &Beyond) -> &'static str {
    match (b.outcome, criterion) {
        (Outcome::Lifted, Criterion::LiftedWithoutTimeout) => "intermediate_timeout",
        (Outcome::Lifted, Criterion::LiftedOffLimits) => "saturation",
        (o, _) => o.as_str(),
    }
}

/// The frontier columns of `runs.parquet` and `frontier.parquet`, in order (null in the rows of
/// plain files and of searches that failed).
pub const COLUMNS: [&str; 21] = [
    "frontier_axis",
    "frontier_criterion",
    "frontier_seek",
    "frontier_low",
    "frontier_high",
    "frontier_tolerance",
    "frontier_status",
    "frontier_value",
    "frontier_beyond",
    "frontier_outcome_at_value",
    "frontier_outcome_beyond",
    "frontier_fails_first",
    "frontier_beyond_saturated",
    "frontier_beyond_peak_tau_ratio",
    "frontier_beyond_intermediate_timed_out",
    "frontier_beyond_max_pad_slip",
    "frontier_probes",
    "frontier_cost_bound",
    "frontier_probe_values",
    "frontier_probe_outcomes",
    "frontier_probe_holds",
];

fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// The frontier columns of a batch of rows ([`COLUMNS`]).
pub fn columns(plan: &super::Plan, rows: &[super::table::Row]) -> Result<Vec<Column>> {
    let spec = |r: &super::table::Row| plan.files[plan.key(r.run_index).file].raw.frontier.as_ref();
    // a search that ended in an error has its file's columns and the status `failed`
    let failed = FrontierRecord {
        status: Status::Failed,
        value: None,
        beyond: None,
        probes: Vec::new(),
    };
    fn record<'a>(
        r: &'a super::table::Row,
        spec: Option<&Frontier>,
        failed: &'a FrontierRecord,
    ) -> Option<&'a FrontierRecord> {
        spec?;
        Some(r.frontier.as_ref().unwrap_or(failed))
    }
    let text = |f: &dyn Fn(&Frontier, &FrontierRecord) -> Option<String>| -> Vec<Option<String>> {
        rows.iter()
            .map(|r| f(spec(r)?, record(r, spec(r), &failed)?))
            .collect()
    };
    let num = |f: &dyn Fn(&Frontier, &FrontierRecord) -> Option<f64>| -> Vec<Option<f64>> {
        rows.iter()
            .map(|r| f(spec(r)?, record(r, spec(r), &failed)?))
            .collect()
    };
    let list = |f: &dyn Fn(&[ProbeRow]) -> Series| -> ListChunked {
        rows.iter()
            .map(|r| Some(f(&r.frontier.as_ref()?.probes)))
            .collect()
    };
    // typed also when no row of the batch has a search (a batch of a plain file), so that the
    // parts of one sweep share one schema
    let named = |name: &str, l: ListChunked, inner: DataType| -> Result<Column> {
        Ok(l.with_name(name.into())
            .into_series()
            .cast(&DataType::List(Box::new(inner)))?
            .into_column())
    };
    let c = &COLUMNS;
    Ok(vec![
        Column::new(c[0].into(), text(&|f, _| Some(f.axis.clone()))),
        Column::new(c[1].into(), text(&|f, _| Some(f.criterion.as_str().into()))),
        Column::new(c[2].into(), text(&|f, _| Some(f.seek.as_str().into()))),
        Column::new(c[3].into(), num(&|f, _| Some(f.low))),
        Column::new(c[4].into(), num(&|f, _| Some(f.high))),
        Column::new(c[5].into(), num(&|f, _| Some(f.tolerance))),
        Column::new(c[6].into(), text(&|_, r| Some(r.status.as_str().into()))),
        Column::new(c[7].into(), num(&|_, r| r.value)),
        Column::new(c[8].into(), num(&|_, r| r.beyond.map(|b| b.value))),
        Column::new(
            c[9].into(),
            text(&|_, r| {
                r.value?;
                r.probes
                    .iter()
                    .find(|p| Some(p.value) == r.value)
                    .map(|p| p.outcome.as_str().into())
            }),
        ),
        Column::new(
            c[10].into(),
            text(&|_, r| Some(r.beyond?.outcome.as_str().into())),
        ),
        Column::new(
            c[11].into(),
            text(&|f, r| Some(fails_first(f.criterion, r.beyond.as_ref()?).into())),
        ),
        Column::new(
            c[12].into(),
            rows.iter()
                .map(|r| Some(r.frontier.as_ref()?.beyond?.saturated_steps > 0.0))
                .collect::<Vec<Option<bool>>>(),
        ),
        Column::new(c[13].into(), num(&|_, r| finite(r.beyond?.peak_tau_ratio))),
        Column::new(
            c[14].into(),
            num(&|_, r| finite(r.beyond?.intermediate_timed_out)),
        ),
        Column::new(c[15].into(), num(&|_, r| finite(r.beyond?.max_pad_slip))),
        Column::new(
            c[16].into(),
            rows.iter()
                .map(|r| Some(r.frontier.as_ref()?.probes.len() as u64))
                .collect::<Vec<Option<u64>>>(),
        ),
        Column::new(
            c[17].into(),
            rows.iter()
                .map(|r| Some(cost_bound(spec(r)?) as u64))
                .collect::<Vec<Option<u64>>>(),
        ),
        named(
            c[18],
            list(&|p| Series::new("".into(), p.iter().map(|p| p.value).collect::<Vec<f64>>())),
            DataType::Float64,
        )?,
        named(
            c[19],
            list(&|p| {
                Series::new(
                    "".into(),
                    p.iter().map(|p| p.outcome.as_str()).collect::<Vec<&str>>(),
                )
            }),
            DataType::String,
        )?,
        named(
            c[20],
            list(&|p| Series::new("".into(), p.iter().map(|p| p.holds).collect::<Vec<bool>>())),
            DataType::Boolean,
        )?,
    ])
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
