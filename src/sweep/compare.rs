//! Variant comparison of a sweep (`refspread compare <results dir>`): runs that differ only in
//! the controller variant are paired, and every variant is summarised against a baseline
//! variant (default [`DEFAULT_BASELINE`], `open-loop`).
//!
//! **Pairing.** The pairing key of a run is every column of `runs.parquet` except `run_index`,
//! `variant`, `run_seed`, `outcome`, `error`, the metric columns ([`METRICS`]), the QP
//! statistics (`qp_failures`, `qp_max_iterations`) and the timing columns — i.e. `scenario`,
//! the axis columns, `config`, `seed_index` and `seed`. Since the perturbation is drawn from
//! `seed` (common random numbers), a pair is the same perturbed run under two variants. A key
//! that occurs twice for one variant is an error (ambiguous pairing).
//!
//! **Statistics** (per variant; NaN and null values are ignored):
//! - `rate_<outcome>`: fraction of the variant's runs with that outcome, for every outcome
//!   present anywhere in the table (so the rates of a variant sum to 1);
//! - per metric: `n` finite values, `median` and `p95`, both linear-interpolation quantiles
//!   (numpy's default: position `p·(n − 1)` in the sorted values);
//! - per metric: the paired difference `variant − baseline` over the `n_pairs` pairs where both
//!   values are finite: `diff_median` is the median difference, `[diff_lo, diff_hi]` its
//!   bootstrap 95 % percentile interval (B resamples of the pairs with replacement, default
//!   2000; the 2.5 % and 97.5 % linear quantiles of the B resampled medians). Resampling uses
//!   [`super::rng::Rng`] seeded per (variant, metric) by
//!   `mix(mix(seed, fnv1a(variant)), fnv1a(metric))`, so the result does not depend on the
//!   order of the variants or on threads. The baseline is paired with itself: its differences
//!   are 0 (null where it has no finite value).
//!
//! **`compare.parquet`** (long form, one row per variant × statistic; variants in order of
//! first appearance in runs.parquet, then the `rate_<outcome>` rows in sorted outcome order,
//! then the metrics in [`METRICS`] order). Columns: `variant` (str), `metric` (str), `n` (u64),
//! `median`, `p95` (f64), `n_pairs` (u64), `diff_median`, `diff_lo`, `diff_hi` (f64), all
//! nullable. For metric rows the columns are as above (`n`: finite values). For a
//! `rate_<outcome>` row: `n` = runs of the variant, `median` = the rate, `diff_median` = rate −
//! baseline rate (unpaired), `p95`, `n_pairs`, `diff_lo` and `diff_hi` null. The same input
//! gives a byte-identical file.

use super::METRICS;
use crate::control::Variant;
use crate::output::{read_parquet as read, write_frame_atomic};
use crate::polars::prelude::*;
use crate::rng::fnv1a;
use anyhow::{anyhow, bail, Result};
use rayon::prelude::*;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Default baseline variant.
pub const DEFAULT_BASELINE: Variant = Variant::OpenLoop;
/// Default number of bootstrap resamples.
pub const DEFAULT_RESAMPLES: usize = 2000;
/// Default bootstrap seed.
pub const DEFAULT_SEED: u64 = 0;
/// Metrics shown in the printed summary (all are in compare.parquet).
pub const KEY_METRICS: [&str; 4] = [
    "peak_pos_err_post",
    "peak_tau_jump",
    "intermediate_duration",
    "final_box_pos_err",
];

/// Columns never part of the pairing key.
const NOT_KEY: [&str; 10] = [
    "run_index",
    "variant",
    "run_seed",
    "outcome",
    "error",
    "qp_failures",
    "qp_max_iterations",
    "wall_ms",
    "qp_solve_us_median",
    "qp_solve_us_max",
];

/// Options of a comparison.
#[derive(Clone, Debug, PartialEq)]
pub struct CompareOptions {
    pub baseline: Variant,
    pub seed: u64,
    pub resamples: usize,
}

impl Default for CompareOptions {
    fn default() -> Self {
        CompareOptions {
            baseline: DEFAULT_BASELINE,
            seed: DEFAULT_SEED,
            resamples: DEFAULT_RESAMPLES,
        }
    }
}

/// Median paired difference with its bootstrap interval.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Diff {
    pub median: f64,
    pub lo: f64,
    pub hi: f64,
}

/// One metric of one variant.
#[derive(Clone, Debug, PartialEq)]
pub struct MetricStats {
    pub metric: String,
    /// Finite values.
    pub n: usize,
    pub median: Option<f64>,
    pub p95: Option<f64>,
    /// Pairs with both values finite.
    pub n_pairs: usize,
    /// None when there is no pair.
    pub diff: Option<Diff>,
}

/// One variant.
#[derive(Clone, Debug, PartialEq)]
pub struct VariantSummary {
    pub variant: Variant,
    pub runs: usize,
    /// Rate of every outcome of the table (in [`Comparison::outcomes`] order).
    pub rates: Vec<f64>,
    /// In [`METRICS`] order (metrics absent from the table are left out).
    pub metrics: Vec<MetricStats>,
}

/// A whole comparison.
#[derive(Clone, Debug, PartialEq)]
pub struct Comparison {
    pub baseline: Variant,
    /// Pairing key columns.
    pub key_columns: Vec<String>,
    /// Outcome values present in the table, sorted.
    pub outcomes: Vec<String>,
    /// Variants in order of first appearance (the baseline among them).
    pub variants: Vec<VariantSummary>,
}

pub use crate::math::stats::quantile;

/// Median of finite values (reorders `v`; O(n)); None when empty.
fn median_in_place(v: &mut [f64]) -> Option<f64> {
    let n = v.len();
    if n == 0 {
        return None;
    }
    let k = n / 2;
    let (left, mid, _) = v.select_nth_unstable_by(k, f64::total_cmp);
    let m = *mid;
    if n % 2 == 1 {
        Some(m)
    } else {
        let below = left.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Some(0.5 * (below + m))
    }
}

/// Median of finite values; None when empty.
pub fn median(v: &[f64]) -> Option<f64> {
    median_in_place(&mut v.to_vec())
}

/// Bootstrap percentile 95 % interval of the median of `d` (finite values): `resamples`
/// resamples with replacement drawn from `Rng::new(seed)`. None when `d` is empty.
pub fn bootstrap_median_ci(d: &[f64], resamples: usize, seed: u64) -> Option<(f64, f64)> {
    let n = d.len();
    if n == 0 {
        return None;
    }
    let mut rng = super::rng::Rng::new(seed);
    let mut buf = vec![0.0; n];
    let mut meds = Vec::with_capacity(resamples.max(1));
    for _ in 0..resamples.max(1) {
        for x in buf.iter_mut() {
            let i = ((rng.next_u64() as u128 * n as u128) >> 64) as usize;
            *x = d[i];
        }
        meds.push(median_in_place(&mut buf).expect("non-empty"));
    }
    meds.sort_by(f64::total_cmp);
    Some((quantile(&meds, 0.025)?, quantile(&meds, 0.975)?))
}

fn strings(df: &DataFrame, name: &str) -> Result<Vec<Option<String>>> {
    let c = df
        .column(name)
        .map_err(|_| anyhow!("runs table has no `{name}` column"))?
        .cast(&DataType::String)?;
    Ok(c.str()?.iter().map(|s| s.map(str::to_string)).collect())
}

/// Per-row token of a key column (floats by their bits: exact equality).
fn key_tokens(df: &DataFrame, name: &str) -> Result<Vec<String>> {
    let c = df.column(name)?;
    if matches!(c.dtype(), DataType::Float32 | DataType::Float64) {
        let c = c.cast(&DataType::Float64)?;
        Ok(c.f64()?
            .iter()
            .map(|v| v.map_or("null".into(), |x| format!("{:016x}", x.to_bits())))
            .collect())
    } else {
        Ok(strings(df, name)?
            .into_iter()
            .map(|s| s.map_or("null".into(), |s| format!("={s}")))
            .collect())
    }
}

/// The non-null strings of a column ("" for null).
fn string_column(df: &DataFrame, name: &str) -> Result<Vec<String>> {
    Ok(strings(df, name)?
        .into_iter()
        .map(|v| v.unwrap_or_default())
        .collect())
}

/// The `variant` column, by name.
fn variant_column(df: &DataFrame) -> Result<Vec<Variant>> {
    strings(df, "variant")?
        .into_iter()
        .enumerate()
        .map(|(i, v)| {
            let v = v.unwrap_or_default();
            v.parse()
                .map_err(|e| anyhow!("runs table row {i}, column `variant`: {e}"))
        })
        .collect()
}

/// Distinct values in order of first appearance.
fn first_seen(values: &[Variant]) -> Vec<Variant> {
    let mut out: Vec<Variant> = Vec::new();
    for v in values {
        if !out.contains(v) {
            out.push(*v);
        }
    }
    out
}

/// The pairing: key columns (every column but the variant, outcome, error, metrics and QP
/// statistics) and, per row, the baseline row with the same key.
fn pair_rows(
    df: &DataFrame,
    variant: &[Variant],
    baseline: Variant,
) -> Result<(Vec<String>, Vec<Option<usize>>)> {
    let key_columns: Vec<String> = df
        .get_column_names()
        .iter()
        .map(|s| s.to_string())
        .filter(|s| !NOT_KEY.contains(&s.as_str()) && !METRICS.contains(&s.as_str()))
        // a search's results (the frontier columns) are no key
        .filter(|s| !super::frontier::COLUMNS.contains(&s.as_str()))
        .collect();
    let tokens: Vec<Vec<String>> = key_columns
        .iter()
        .map(|c| key_tokens(df, c))
        .collect::<Result<_>>()?;
    let keys: Vec<String> = (0..df.height())
        .map(|i| {
            tokens
                .iter()
                .map(|t| t[i].as_str())
                .collect::<Vec<_>>()
                .join("\u{1f}")
        })
        .collect();
    let mut by_key: HashMap<(Variant, &str), usize> = HashMap::new();
    for i in 0..df.height() {
        if let Some(j) = by_key.insert((variant[i], keys[i].as_str()), i) {
            bail!(
                "runs table rows {j} and {i} (variant `{}`) differ only in columns outside the pairing key ({}): cannot pair them",
                variant[i],
                key_columns.join(", ")
            );
        }
    }
    let partner = (0..df.height())
        .map(|i| by_key.get(&(baseline, keys[i].as_str())).copied())
        .collect();
    Ok((key_columns, partner))
}

/// For each row of a runs table, the row of the `baseline` variant it is paired with (the
/// pairing of [`compare_frame`]; `None` where the baseline has no such run). Used by the
/// `paired_difference` figure.
pub fn baseline_partners(df: &DataFrame, baseline: Variant) -> Result<Vec<Option<usize>>> {
    Ok(pair_rows(df, &variant_column(df)?, baseline)?.1)
}

/// Per metric column, its values (null where missing or not finite).
type MetricValues = Vec<Vec<Option<f64>>>;

/// The metric columns present, with their finite values (others null).
fn metric_columns(df: &DataFrame) -> Result<(Vec<&'static str>, MetricValues)> {
    let names: Vec<&'static str> = METRICS
        .iter()
        .copied()
        .filter(|m| df.column(m).is_ok())
        .collect();
    let values = names
        .iter()
        .map(|m| -> Result<Vec<Option<f64>>> {
            let c = df.column(m)?.cast(&DataType::Float64)?;
            Ok(c.f64()?
                .iter()
                .map(|v| v.filter(|x| x.is_finite()))
                .collect())
        })
        .collect::<Result<_>>()?;
    Ok((names, values))
}

/// Median, p95 and the paired difference to the baseline (bootstrap interval) of one metric
/// over a variant's rows.
fn metric_stats(
    m: &str,
    vals: &[Option<f64>],
    rows: &[usize],
    partner: &[Option<usize>],
    seed: u64,
    resamples: usize,
) -> MetricStats {
    let mut xs: Vec<f64> = rows.iter().filter_map(|&i| vals[i]).collect();
    xs.sort_by(f64::total_cmp);
    let d: Vec<f64> = rows
        .iter()
        .filter_map(|&i| Some(vals[i]? - vals[partner[i]?]?))
        .collect();
    let diff = match (median(&d), bootstrap_median_ci(&d, resamples, seed)) {
        (Some(median), Some((lo, hi))) => Some(Diff { median, lo, hi }),
        _ => None,
    };
    MetricStats {
        metric: m.to_string(),
        n: xs.len(),
        median: quantile(&xs, 0.5),
        p95: quantile(&xs, 0.95),
        n_pairs: d.len(),
        diff,
    }
}

/// Compare the variants of a runs table.
pub fn compare_frame(df: &DataFrame, opts: &CompareOptions) -> Result<Comparison> {
    let height = df.height();
    if height == 0 {
        bail!("runs table is empty: nothing to compare");
    }
    let variant = variant_column(df)?;
    let outcome = string_column(df, "outcome")?;
    let variants = first_seen(&variant);
    if !variants.contains(&opts.baseline) {
        let present: Vec<&str> = variants.iter().map(|v| v.as_str()).collect();
        bail!(
            "baseline variant `{}` is not in the runs table; variants present: {} (choose one with --baseline)",
            opts.baseline,
            present.join(", ")
        );
    }
    let mut outcomes: Vec<String> = outcome.clone();
    outcomes.sort();
    outcomes.dedup();
    let (key_columns, partner) = pair_rows(df, &variant, opts.baseline)?;
    let (metric_names, metric_values) = metric_columns(df)?;
    let mut summaries = Vec::new();
    for v in &variants {
        let rows: Vec<usize> = (0..height).filter(|&i| variant[i] == *v).collect();
        let runs = rows.len();
        let rates = outcomes
            .iter()
            .map(|o| rows.iter().filter(|&&i| &outcome[i] == o).count() as f64 / runs as f64)
            .collect();
        let metrics = metric_names
            .par_iter()
            .zip(metric_values.par_iter())
            .map(|(m, vals)| {
                let seed = super::rng::mix(
                    super::rng::mix(opts.seed, fnv1a(v.as_str().as_bytes())),
                    fnv1a(m.as_bytes()),
                );
                metric_stats(m, vals, &rows, &partner, seed, opts.resamples)
            })
            .collect();
        summaries.push(VariantSummary {
            variant: *v,
            runs,
            rates,
            metrics,
        });
    }
    Ok(Comparison {
        baseline: opts.baseline,
        key_columns,
        outcomes,
        variants: summaries,
    })
}

impl Comparison {
    fn baseline_summary(&self) -> &VariantSummary {
        self.variants
            .iter()
            .find(|v| v.variant == self.baseline)
            .expect("baseline is a variant")
    }

    /// The long-form table of `compare.parquet` (see the module doc).
    pub fn frame(&self) -> Result<DataFrame> {
        let mut variant = Vec::new();
        let mut metric = Vec::new();
        let mut n: Vec<u64> = Vec::new();
        let mut median = Vec::new();
        let mut p95 = Vec::new();
        let mut n_pairs: Vec<Option<u64>> = Vec::new();
        let (mut dm, mut dlo, mut dhi) = (Vec::new(), Vec::new(), Vec::new());
        let base = self.baseline_summary();
        for s in &self.variants {
            for (k, o) in self.outcomes.iter().enumerate() {
                variant.push(s.variant.as_str());
                metric.push(format!("rate_{o}"));
                n.push(s.runs as u64);
                median.push(Some(s.rates[k]));
                p95.push(None);
                n_pairs.push(None);
                dm.push(Some(s.rates[k] - base.rates[k]));
                dlo.push(None);
                dhi.push(None);
            }
            for m in &s.metrics {
                variant.push(s.variant.as_str());
                metric.push(m.metric.clone());
                n.push(m.n as u64);
                median.push(m.median);
                p95.push(m.p95);
                n_pairs.push(Some(m.n_pairs as u64));
                dm.push(m.diff.map(|d| d.median));
                dlo.push(m.diff.map(|d| d.lo));
                dhi.push(m.diff.map(|d| d.hi));
            }
        }
        Ok(DataFrame::new_infer_height(vec![
            Column::new("variant".into(), variant),
            Column::new("metric".into(), metric),
            Column::new("n".into(), n),
            Column::new("median".into(), median),
            Column::new("p95".into(), p95),
            Column::new("n_pairs".into(), n_pairs),
            Column::new("diff_median".into(), dm),
            Column::new("diff_lo".into(), dlo),
            Column::new("diff_hi".into(), dhi),
        ])?)
    }

    /// A readable summary: outcome rates, then the [`KEY_METRICS`] per variant.
    pub fn render(&self) -> String {
        use std::fmt::Write;
        const STRING: &str = "writing to a String cannot fail";
        let mut s = String::new();
        let runs: usize = self.variants.iter().map(|v| v.runs).sum();
        writeln!(
            s,
            "{runs} runs, {} variants; baseline `{}`; pairs share {}",
            self.variants.len(),
            self.baseline,
            self.key_columns.join(", ")
        )
        .expect(STRING);
        let w = self
            .variants
            .iter()
            .map(|v| v.variant.as_str().len())
            .max()
            .unwrap_or(7)
            .max(7);
        write!(s, "\n{:<w$} {:>6}", "variant", "runs").expect(STRING);
        for o in &self.outcomes {
            write!(s, " {:>ow$}", o, ow = o.len().max(8)).expect(STRING);
        }
        s.push('\n');
        for v in &self.variants {
            write!(s, "{:<w$} {:>6}", v.variant, v.runs).expect(STRING);
            for (o, r) in self.outcomes.iter().zip(&v.rates) {
                write!(s, " {:>ow$.3}", r, ow = o.len().max(8)).expect(STRING);
            }
            s.push('\n');
        }
        for km in KEY_METRICS {
            if !self.variants[0].metrics.iter().any(|m| m.metric == km) {
                continue;
            }
            writeln!(
                s,
                "\n{km} (diff: paired variant − {}, median [bootstrap 95 % interval])",
                self.baseline
            )
            .expect(STRING);
            writeln!(
                s,
                "{:<w$} {:>6} {:>10} {:>10} {:>6}  diff",
                "variant", "n", "median", "p95", "pairs"
            )
            .expect(STRING);
            for v in &self.variants {
                let Some(m) = v.metrics.iter().find(|m| m.metric == km) else {
                    continue;
                };
                let diff = m.diff.map_or("-".into(), |d| {
                    format!("{} [{}, {}]", num(d.median), num(d.lo), num(d.hi))
                });
                writeln!(
                    s,
                    "{:<w$} {:>6} {:>10} {:>10} {:>6}  {diff}",
                    v.variant,
                    m.n,
                    m.median.map_or("-".into(), num),
                    m.p95.map_or("-".into(), num),
                    m.n_pairs
                )
                .expect(STRING);
            }
        }
        s
    }
}

/// A number with four significant digits.
pub fn num(x: f64) -> String {
    let a = x.abs();
    if x == 0.0 {
        "0".into()
    } else if (1e-4..1e5).contains(&a) {
        // decimal exponent after rounding to four digits (exact, unlike log10)
        let sci = format!("{a:.3e}");
        let e: i32 = sci[sci.find('e').expect("exponent") + 1..]
            .parse()
            .expect("exponent");
        let decimals = (3 - e).max(0) as usize;
        format!("{x:.decimals$}")
    } else {
        format!("{x:.3e}")
    }
}

/// Compare the variants of `<dir>/runs.parquet` and write `<dir>/compare.parquet`; returns the
/// comparison and the path written.
pub fn compare_dir(dir: &Path, opts: &CompareOptions) -> Result<(Comparison, PathBuf)> {
    let runs = dir.join("runs.parquet");
    if !runs.is_file() {
        bail!(
            "{}: no runs table: expected the results folder of a sweep",
            runs.display()
        );
    }
    let df = read(&runs)?;
    let c = compare_frame(&df, opts).map_err(|e| anyhow!("{}: {e:#}", runs.display()))?;
    let out = dir.join("compare.parquet");
    write_frame_atomic(&mut c.frame()?, &out)?;
    Ok((c, out))
}
