//! Regression check: a fresh `runs.parquet` against a baseline one. Keys, outcomes and integer
//! columns must be equal; float columns (axes, metrics) equal within `atol + rtol·|baseline|`
//! (nulls must match).

use crate::output::read_parquet as read;
use crate::polars::prelude::*;
use anyhow::Result;
use std::path::Path;

/// Tolerances of the float columns.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerance {
    pub rtol: f64,
    pub atol: f64,
}

impl Default for Tolerance {
    fn default() -> Self {
        Tolerance {
            rtol: 1e-6,
            atol: 1e-9,
        }
    }
}

fn label(df: &DataFrame, i: usize) -> String {
    let s = |c: &str| {
        df.column(c)
            .ok()
            .and_then(|c| c.get(i).ok())
            .map(|v| v.to_string().trim_matches('"').to_string())
            .unwrap_or_default()
    };
    format!(
        "run {} ({}, {}, seed {}, {})",
        s("run_index"),
        s("scenario"),
        s("config"),
        s("seed_index"),
        s("variant")
    )
}

/// Differences between `current` and `baseline` runs tables (empty: no regression).
pub fn compare_runs(current: &Path, baseline: &Path, tol: Tolerance) -> Result<Vec<String>> {
    let (a, b) = (read(current)?, read(baseline)?);
    let mut diffs = Vec::new();
    let (na, nb) = (a.get_column_names(), b.get_column_names());
    if na != nb {
        let names = |v: &[&PlSmallStr]| {
            v.iter()
                .map(|s| s.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        };
        diffs.push(format!(
            "columns differ: [{}] vs baseline [{}]",
            names(&na),
            names(&nb)
        ));
        return Ok(diffs);
    }
    if a.height() != b.height() {
        diffs.push(format!(
            "{} runs vs {} in the baseline",
            a.height(),
            b.height()
        ));
        return Ok(diffs);
    }
    for name in na {
        let (ca, cb) = (a.column(name)?, b.column(name)?);
        if ca.dtype() != cb.dtype() {
            diffs.push(format!(
                "column `{name}`: type {} vs {} in the baseline",
                ca.dtype(),
                cb.dtype()
            ));
            continue;
        }
        if let (Ok(fa), Ok(fb)) = (ca.f64(), cb.f64()) {
            for i in 0..a.height() {
                match (fa.get(i), fb.get(i)) {
                    (None, None) => {}
                    (Some(x), Some(y))
                        if x == y || (x - y).abs() <= tol.atol + tol.rtol * y.abs() => {}
                    (x, y) => diffs.push(format!(
                        "{}: `{name}` = {} (baseline {})",
                        label(&b, i),
                        x.map_or("null".into(), |v| format!("{v:e}")),
                        y.map_or("null".into(), |v| format!("{v:e}"))
                    )),
                }
            }
        } else {
            for i in 0..a.height() {
                let (x, y) = (ca.get(i)?, cb.get(i)?);
                if x != y {
                    diffs.push(format!("{}: `{name}` = {x} (baseline {y})", label(&b, i)));
                }
            }
        }
    }
    Ok(diffs)
}
