//! The numbers of a report page, per scenario file of a sweep (never pooled across files): the
//! outcome counts per variant with the runs through the intermediate timeout apart, the median
//! and p90 of the key metrics, `compare`'s paired differences to the baseline variant, and the
//! most extreme runs.

use crate::control::Variant;
use crate::outcome::Outcome;
use crate::plot::data::Frame;
use crate::polars::prelude::*;
use crate::sim::METRIC_TABLE;
use crate::sweep::compare::{self, CompareOptions, Comparison};
use anyhow::{anyhow, Result};

/// The metrics the page summarises per variant (median, p90) and compares with the baseline:
/// `compare`'s printed ones ([`compare::KEY_METRICS`]) and these, in this order.
pub const MORE_METRICS: [&str; 5] = [
    "peak_tau_ratio",
    "peak_tau_jump_post_entry",
    "peak_feedback_vel_err",
    "final_box_ori_err",
    "max_pad_slip",
];

/// The metrics whose most extreme runs the page lists (largest first): `(metric, label)`.
pub const EXTREMES: [(&str, &str); 4] = [
    ("peak_tau_ratio", "peak |τ|/τ_max"),
    ("peak_tau_jump", "peak torque jump"),
    ("final_box_pos_err", "final box position error"),
    ("max_pad_slip", "pad slip after full contact"),
];

/// Runs listed per extreme metric.
pub const TOP_RUNS: usize = 3;

/// The key metrics, in page order.
pub fn key_metrics() -> impl Iterator<Item = &'static str> {
    compare::KEY_METRICS.into_iter().chain(MORE_METRICS)
}

/// The unit of a metric in the one metric table (`1` for ratios and counts; "" if unknown).
pub fn unit(metric: &str) -> &'static str {
    METRIC_TABLE
        .iter()
        .find(|m| m.name == metric)
        .map_or("", |m| m.unit)
}

/// A column of the outcome table.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum OutcomeColumn {
    /// The runs of an outcome (for `lifted`: those that did not go through the timeout).
    Outcome(String),
    /// Lifted runs whose intermediate mode timed out (`intermediate_timed_out` = 1) and that
    /// the post-impact mode rescued.
    LiftedViaTimeout,
}

/// Outcome counts of one variant.
#[derive(Clone, Debug, PartialEq)]
pub struct OutcomeRow {
    pub variant: String,
    pub runs: usize,
    /// In [`OutcomeTable::columns`] order.
    pub counts: Vec<usize>,
    /// Runs whose intermediate mode timed out, whatever their outcome.
    pub timed_out: usize,
}

/// Outcome counts per variant.
#[derive(Clone, Debug, PartialEq)]
pub struct OutcomeTable {
    pub columns: Vec<OutcomeColumn>,
    pub rows: Vec<OutcomeRow>,
}

/// Median and p90 of a metric over a variant's runs (finite values only).
#[derive(Clone, Debug, PartialEq)]
pub struct Quantiles {
    pub n: usize,
    pub median: Option<f64>,
    pub p90: Option<f64>,
}

/// One key metric: its quantiles per variant (in [`FileStudy::variants`] order).
#[derive(Clone, Debug, PartialEq)]
pub struct MetricRow {
    pub metric: &'static str,
    pub per_variant: Vec<Quantiles>,
}

/// One of the most extreme runs.
#[derive(Clone, Debug, PartialEq)]
pub struct ExtremeRun {
    pub value: f64,
    pub run_index: u64,
    pub variant: String,
    pub outcome: String,
    pub config: String,
    pub seed_index: u64,
    /// The run's axis values, in [`FileStudy::axes`] order.
    pub axes: Vec<f64>,
}

/// The paired comparison of a file, or why there is none.
#[derive(Clone, Debug, PartialEq)]
pub enum Paired {
    Done(Comparison),
    None(String),
}

/// The numbers of one scenario file of a sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct FileStudy {
    /// The scenario's name (the `scenario` column).
    pub name: String,
    pub runs: usize,
    /// Variants in order of first appearance.
    pub variants: Vec<String>,
    /// The sweep axes of this file with their distinct values (sorted).
    pub axes: Vec<(String, Vec<f64>)>,
    pub configs: Vec<String>,
    pub seeds: usize,
    pub outcomes: OutcomeTable,
    pub metrics: Vec<MetricRow>,
    /// The baseline variant of the paired differences, and why it is not the requested one.
    pub baseline: Option<String>,
    pub baseline_note: Option<String>,
    pub paired: Paired,
    /// `(metric, label, runs)` per [`EXTREMES`] row with any finite value.
    pub extremes: Vec<(&'static str, &'static str, Vec<ExtremeRun>)>,
}

/// Distinct values in order of first appearance.
fn first_seen(values: &[String]) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for v in values {
        if !out.contains(v) {
            out.push(v.clone());
        }
    }
    out
}

/// The scenario files of a runs table, in order of first appearance.
pub fn scenario_names(table: &Frame) -> Result<Vec<String>> {
    let s = table
        .str("scenario")
        .ok_or_else(|| anyhow!("runs table has no `scenario` column"))?;
    Ok(first_seen(&s))
}

/// The rows of one scenario file.
pub fn file_rows(table: &Frame, name: &str) -> Result<Frame> {
    let s = table
        .str("scenario")
        .ok_or_else(|| anyhow!("runs table has no `scenario` column"))?;
    let mask: BooleanChunked = s.iter().map(|x| x == name).collect();
    Ok(Frame::from_frame(table.df().filter(&mask)?))
}

/// Finite values of `v` at `rows`, sorted.
fn sorted_at(v: &[f64], rows: &[usize]) -> Vec<f64> {
    let mut xs: Vec<f64> = rows
        .iter()
        .map(|&i| v[i])
        .filter(|x| x.is_finite())
        .collect();
    xs.sort_by(f64::total_cmp);
    xs
}

/// Outcome counts per variant, columns in [`Outcome::ALL`] order (unknown names after), the
/// lifted runs through the intermediate timeout in a column of their own.
fn outcome_table(
    variant: &[String],
    variants: &[String],
    outcome: &[String],
    timed_out: &[bool],
) -> OutcomeTable {
    let mut names: Vec<String> = Outcome::ALL
        .iter()
        .map(|o| o.as_str().to_string())
        .filter(|o| outcome.contains(o))
        .collect();
    for o in first_seen(outcome) {
        if !names.contains(&o) {
            names.push(o);
        }
    }
    let lifted = Outcome::Lifted.as_str();
    let mut columns = Vec::new();
    for o in names {
        let is_lifted = o == lifted;
        columns.push(OutcomeColumn::Outcome(o));
        // the rescues apart even when there are none: a 0 says they were counted
        if is_lifted {
            columns.push(OutcomeColumn::LiftedViaTimeout);
        }
    }
    let rows = variants
        .iter()
        .map(|v| {
            let mine: Vec<usize> = (0..variant.len()).filter(|&i| &variant[i] == v).collect();
            let counts = columns
                .iter()
                .map(|c| {
                    mine.iter()
                        .filter(|&&i| match c {
                            OutcomeColumn::Outcome(o) => {
                                &outcome[i] == o && !(o == lifted && timed_out[i])
                            }
                            OutcomeColumn::LiftedViaTimeout => outcome[i] == lifted && timed_out[i],
                        })
                        .count()
                })
                .collect();
            OutcomeRow {
                variant: v.clone(),
                runs: mine.len(),
                counts,
                timed_out: mine.iter().filter(|&&i| timed_out[i]).count(),
            }
        })
        .collect();
    OutcomeTable { columns, rows }
}

/// The largest [`TOP_RUNS`] finite values of `v` (ties: the lower run index first).
fn top_rows(v: &[f64], run_index: &[u64]) -> Vec<usize> {
    let mut rows: Vec<usize> = (0..v.len()).filter(|&i| v[i].is_finite()).collect();
    rows.sort_by(|&a, &b| v[b].total_cmp(&v[a]).then(run_index[a].cmp(&run_index[b])));
    rows.truncate(TOP_RUNS);
    rows
}

/// The runs table of one file with only the key metrics among the metric columns: `compare`
/// leaves the others out of its pairing key and draws each metric's bootstrap from a seed of
/// its own, so its numbers for the key metrics are those of the whole table.
fn key_metric_frame(rows: &Frame) -> Result<DataFrame> {
    let keep: Vec<String> = rows
        .names()
        .into_iter()
        .filter(|c| !crate::sweep::METRICS.contains(&c.as_str()) || key_metrics().any(|k| k == c))
        .collect();
    Ok(rows.df().select(keep)?)
}

/// The numbers of one scenario file (`rows`: its rows of the runs table).
pub fn study_file(name: &str, rows: &Frame, opts: &CompareOptions) -> Result<FileStudy> {
    let column = |c: &str| {
        rows.str(c)
            .ok_or_else(|| anyhow!("runs table has no `{c}` column"))
    };
    let variant = column("variant")?;
    let outcome = column("outcome")?;
    let config = column("config")?;
    let u64s = |c: &str| -> Result<Vec<u64>> {
        Ok(rows
            .f64(c)
            .ok_or_else(|| anyhow!("runs table has no `{c}` column"))?
            .into_iter()
            .map(|x| x as u64)
            .collect())
    };
    let run_index = u64s("run_index")?;
    let seed_index = u64s("seed_index")?;
    let timed_out: Vec<bool> = rows
        .f64("intermediate_timed_out")
        .map(|v| v.iter().map(|x| *x == 1.0).collect())
        .unwrap_or_else(|| vec![false; rows.height()]);
    let variants = first_seen(&variant);
    let axes: Vec<(String, Vec<f64>)> = crate::plot::data::axis_columns(rows)
        .into_iter()
        .filter_map(|a| {
            let mut v: Vec<f64> = rows
                .f64(&a)?
                .into_iter()
                .filter(|x| x.is_finite())
                .collect();
            v.sort_by(f64::total_cmp);
            v.dedup();
            (!v.is_empty()).then_some((a, v))
        })
        .collect();
    let axis_values: Vec<Vec<f64>> = axes
        .iter()
        .map(|(a, _)| rows.f64(a).unwrap_or_default())
        .collect();
    let by_variant: Vec<Vec<usize>> = variants
        .iter()
        .map(|v| (0..variant.len()).filter(|&i| &variant[i] == v).collect())
        .collect();
    let metrics = key_metrics()
        .filter_map(|m| {
            let v = rows.f64(m)?;
            let per_variant = by_variant
                .iter()
                .map(|r| {
                    let xs = sorted_at(&v, r);
                    Quantiles {
                        n: xs.len(),
                        median: compare::quantile(&xs, 0.5),
                        p90: compare::quantile(&xs, 0.9),
                    }
                })
                .collect();
            Some(MetricRow {
                metric: m,
                per_variant,
            })
        })
        .collect();
    let (baseline, baseline_note) = if variants.len() < 2 {
        (
            None,
            Some(format!(
                "one variant only ({}): nothing to pair",
                variants.join(", ")
            )),
        )
    } else if variants.iter().any(|v| v == opts.baseline.as_str()) {
        (Some(opts.baseline.to_string()), None)
    } else {
        (
            Some(variants[0].clone()),
            Some(format!(
                "baseline `{}` is not among this file's variants: `{}` (its first) is the baseline here",
                opts.baseline, variants[0]
            )),
        )
    };
    let paired = match &baseline {
        None => Paired::None(baseline_note.clone().unwrap_or_default()),
        Some(b) => match b.parse::<Variant>() {
            Ok(baseline) => {
                let o = CompareOptions {
                    baseline,
                    ..opts.clone()
                };
                match compare::compare_frame(&key_metric_frame(rows)?, &o) {
                    Ok(c) => Paired::Done(c),
                    Err(e) => Paired::None(format!("{e:#}")),
                }
            }
            Err(e) => Paired::None(format!("{e}")),
        },
    };
    let extremes = EXTREMES
        .iter()
        .filter_map(|&(m, label)| {
            let v = rows.f64(m)?;
            let runs: Vec<ExtremeRun> = top_rows(&v, &run_index)
                .into_iter()
                .map(|i| ExtremeRun {
                    value: v[i],
                    run_index: run_index[i],
                    variant: variant[i].clone(),
                    outcome: outcome[i].clone(),
                    config: config[i].clone(),
                    seed_index: seed_index[i],
                    axes: axis_values.iter().map(|a| a[i]).collect(),
                })
                .collect();
            (!runs.is_empty()).then_some((m, label, runs))
        })
        .collect();
    let mut seeds = seed_index.clone();
    seeds.sort();
    seeds.dedup();
    Ok(FileStudy {
        name: name.to_string(),
        runs: rows.height(),
        outcomes: outcome_table(&variant, &variants, &outcome, &timed_out),
        variants,
        axes,
        configs: first_seen(&config),
        seeds: seeds.len(),
        metrics,
        baseline,
        baseline_note,
        paired,
        extremes,
    })
}
