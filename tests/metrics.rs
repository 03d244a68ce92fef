//! docs/metrics.md is the metric table of `src/sim/metrics.rs`, and runs.parquet's metric
//! columns are its names in order.

use refspread::sim::metrics::{metrics_markdown, METRIC_COUNT};
use refspread::sim::{LiftMetrics, METRIC_NAMES, METRIC_TABLE};

#[test]
fn docs_metrics_page_matches_the_table() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/docs/metrics.md");
    let want = metrics_markdown();
    if std::env::var_os("REFSPREAD_UPDATE_DOCS").is_some() {
        std::fs::write(path, &want).unwrap();
    }
    let have = std::fs::read_to_string(path).unwrap_or_default();
    assert!(
        have == want,
        "docs/metrics.md differs from METRIC_TABLE: regenerate with REFSPREAD_UPDATE_DOCS=1 cargo test --release --test metrics"
    );
}

#[test]
fn the_struct_the_names_and_the_columns_follow_the_table() {
    assert_eq!(METRIC_TABLE.len(), METRIC_COUNT);
    assert_eq!(refspread::sweep::METRICS, METRIC_NAMES);
    let mut m = LiftMetrics::nan();
    for (k, d) in METRIC_TABLE.iter().enumerate() {
        assert!(!d.doc.is_empty() && !d.unit.is_empty(), "{}", d.name);
        *m.get_mut(d.name).unwrap() = k as f64;
    }
    for (k, v) in m.values().iter().enumerate() {
        assert_eq!(*v, k as f64);
    }
    assert!(m.get_mut("no_such_metric").is_none());
}
