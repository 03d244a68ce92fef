//! The rows of `runs.parquet` and `timing.parquet` and their fixed schema.

use super::{Plan, RunRecord, METRICS};
use crate::polars::prelude::*;
use anyhow::Result;

/// Columns identifying a run (first columns of both tables; axis columns follow `scenario`).
pub const KEY_COLUMNS: [&str; 7] = [
    "run_index",
    "scenario",
    "config",
    "seed_index",
    "seed",
    "run_seed",
    "variant",
];
/// Columns of `timing.parquet` after the keys (wall-clock figures: never in runs.parquet).
pub const TIMING_COLUMNS: [&str; 3] = ["wall_ms", "qp_solve_us_median", "qp_solve_us_max"];

/// One finished run, ready for the tables: its record (its `note` is the `error` column) and
/// the wall time the sweep measured around it.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    pub run_index: usize,
    pub record: RunRecord,
    pub wall_ms: f64,
    /// The search of a `[frontier]` item (its columns: [`super::frontier::columns`]).
    pub frontier: Option<super::frontier::FrontierRecord>,
}

fn keys(plan: &Plan, rows: &[Row]) -> Vec<Column> {
    let idx: Vec<usize> = rows.iter().map(|r| r.run_index).collect();
    let mut scen = Vec::new();
    let mut conf = Vec::new();
    let mut var = Vec::new();
    let mut seed_index = Vec::new();
    let mut seed = Vec::new();
    let mut run_seed = Vec::new();
    for &i in &idx {
        let (s, c, v) = plan.labels(i);
        scen.push(s.to_string());
        conf.push(c.to_string());
        var.push(v.to_string());
        seed_index.push(plan.key(i).seed_index);
        let (a, b) = plan.seeds(i);
        seed.push(a);
        run_seed.push(b);
    }
    let mut cols = vec![
        Column::new(
            "run_index".into(),
            idx.iter().map(|&i| i as u64).collect::<Vec<u64>>(),
        ),
        Column::new("scenario".into(), scen),
    ];
    let axes: Vec<Vec<Option<f64>>> = idx.iter().map(|&i| plan.axis_values(i)).collect();
    for (k, name) in plan.axis_columns.iter().enumerate() {
        cols.push(Column::new(
            name.as_str().into(),
            axes.iter().map(|a| a[k]).collect::<Vec<Option<f64>>>(),
        ));
    }
    cols.push(Column::new("config".into(), conf));
    cols.push(Column::new("seed_index".into(), seed_index));
    cols.push(Column::new("seed".into(), seed));
    cols.push(Column::new("run_seed".into(), run_seed));
    cols.push(Column::new("variant".into(), var));
    cols
}

/// The `runs.parquet` rows of a batch.
pub fn runs_frame(plan: &Plan, rows: &[Row]) -> Result<DataFrame> {
    let mut cols = keys(plan, rows);
    cols.push(Column::new(
        "outcome".into(),
        rows.iter()
            .map(|r| r.record.outcome.as_str())
            .collect::<Vec<&str>>(),
    ));
    cols.push(Column::new(
        "error".into(),
        rows.iter()
            .map(|r| r.record.note.clone())
            .collect::<Vec<Option<String>>>(),
    ));
    let metrics: Vec<_> = rows.iter().map(|r| r.record.metrics.values()).collect();
    for (m, name) in METRICS.iter().enumerate() {
        cols.push(Column::new(
            (*name).into(),
            metrics
                .iter()
                .map(|v| opt(v[m]))
                .collect::<Vec<Option<f64>>>(),
        ));
    }
    cols.push(Column::new(
        "qp_failures".into(),
        rows.iter()
            .map(|r| r.record.qp.failures)
            .collect::<Vec<u64>>(),
    ));
    cols.push(Column::new(
        "qp_max_iterations".into(),
        rows.iter()
            .map(|r| r.record.qp.iterations_max)
            .collect::<Vec<u64>>(),
    ));
    if plan.has_frontier() {
        cols.extend(super::frontier::columns(plan, rows)?);
    }
    Ok(DataFrame::new_infer_height(cols)?)
}

/// NaN (not applicable, not measured) as null.
fn opt(x: f64) -> Option<f64> {
    if x.is_nan() {
        None
    } else {
        Some(x)
    }
}

/// The `timing.parquet` rows of a batch.
pub fn timing_frame(plan: &Plan, rows: &[Row]) -> Result<DataFrame> {
    let mut cols = keys(plan, rows);
    cols.push(Column::new(
        "wall_ms".into(),
        rows.iter().map(|r| r.wall_ms).collect::<Vec<f64>>(),
    ));
    cols.push(Column::new(
        "qp_solve_us_median".into(),
        rows.iter()
            .map(|r| opt(r.record.qp.solve_us_median))
            .collect::<Vec<Option<f64>>>(),
    ));
    cols.push(Column::new(
        "qp_solve_us_max".into(),
        rows.iter()
            .map(|r| opt(r.record.qp.solve_us_max))
            .collect::<Vec<Option<f64>>>(),
    ));
    Ok(DataFrame::new_infer_height(cols)?)
}
