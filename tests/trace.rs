//! docs/trace.md is the one list of the trace columns: a short real run's trace has exactly the
//! columns it documents, in its order, with its types; and the trace's one conversion to a
//! frame (`Trace::to_frame`, used by `trace.parquet` and the sweep's `traces/`) keeps them.

use refspread::trace::ColumnData;
use std::path::Path;

/// Values of a placeholder (docs/trace.md "Placeholders").
fn values(placeholder: &str) -> Vec<String> {
    match placeholder {
        "arm" => vec!["kuka1".into(), "kuka2".into()],
        "j" => (0..7).map(|j| j.to_string()).collect(),
        "c" => ["x", "y", "z"].map(String::from).to_vec(),
        "ij" => (0..9).map(|k| format!("{}{}", k / 3, k % 3)).collect(),
        _ => panic!("docs/trace.md: unknown placeholder {{{placeholder}}}"),
    }
}

/// Every name a pattern stands for (the first placeholder left in it runs slowest).
fn expand(pattern: &str) -> Vec<String> {
    let Some(open) = pattern.find('{') else {
        return vec![pattern.to_string()];
    };
    let close = open + pattern[open..].find('}').expect("unclosed placeholder");
    let name = &pattern[open + 1..close];
    values(name)
        .iter()
        .flat_map(|v| expand(&pattern.replacen(&format!("{{{name}}}"), v, 1)))
        .collect()
}

/// The documented columns, in order, with their types: each section's rows, repeated per value
/// of its "for each `{x}`" placeholder.
fn documented() -> Vec<(String, String)> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/trace.md");
    let text = std::fs::read_to_string(&path).unwrap();
    // (the section's "for each" placeholder, its rows (pattern, type))
    type Section = (Option<String>, Vec<(String, String)>);
    let mut sections: Vec<Section> = Vec::new();
    for line in text.lines() {
        if let Some(h) = line.strip_prefix("## ") {
            let var = h
                .split_once("for each `{")
                .map(|(_, r)| r.split('}').next().unwrap().to_string());
            sections.push((var, Vec::new()));
        } else if let Some(row) = line.strip_prefix("| `") {
            let (pattern, rest) = row.split_once('`').unwrap();
            let ty = rest.split('|').nth(1).unwrap().trim().to_string();
            let s = sections
                .last_mut()
                .expect("a table before the first section");
            s.1.push((pattern.to_string(), ty));
        }
    }
    let mut out = Vec::new();
    for (var, rows) in sections {
        let reps: Vec<Option<String>> = match &var {
            Some(v) => values(v).into_iter().map(Some).collect(),
            None => vec![None],
        };
        for rep in &reps {
            for (pattern, ty) in &rows {
                let p = match (&var, rep) {
                    (Some(v), Some(x)) => pattern.replace(&format!("{{{v}}}"), x),
                    _ => pattern.clone(),
                };
                out.extend(expand(&p).into_iter().map(|n| (n, ty.clone())));
            }
        }
    }
    out
}

#[test]
fn docs_trace_md_lists_every_trace_column_in_order() {
    let sc = refspread::scenario::Scenario::load(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/thesis.toml"),
    )
    .unwrap();
    let opts = refspread::sim::RunOptions {
        t_end: Some(0.01),
        ..refspread::sim::RunOptions::default()
    };
    let r = refspread::sim::run(&sc, refspread::sim::BoxPlacement::Absent, &opts).unwrap();
    let actual: Vec<(String, String)> = r
        .trace
        .names()
        .iter()
        .map(|n| {
            let ty = match r.trace.column(n).unwrap() {
                ColumnData::F64(_) => "f64",
                ColumnData::U32(_) => "u32",
                ColumnData::Str(_) => "str",
            };
            (n.clone(), ty.to_string())
        })
        .collect();
    let doc = documented();
    for (k, (a, d)) in actual.iter().zip(&doc).enumerate() {
        assert_eq!(
            a, d,
            "column {k}: the trace has {a:?}, docs/trace.md says {d:?}"
        );
    }
    assert_eq!(
        actual.len(),
        doc.len(),
        "the trace has {} columns, docs/trace.md documents {}",
        actual.len(),
        doc.len()
    );
    // the frame keeps names and order; u32 becomes Int64
    let df = r.trace.to_frame().unwrap();
    let names: Vec<String> = df
        .get_column_names()
        .iter()
        .map(|s| s.to_string())
        .collect();
    assert_eq!(names, r.trace.names());
    assert_eq!(df.height(), r.trace.n_rows());
    let points = df.column("kuka1_contact_points").unwrap();
    assert_eq!(points.dtype(), &refspread::polars::prelude::DataType::Int64);
}
