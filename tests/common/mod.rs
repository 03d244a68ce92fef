//! Helpers of the integration tests: a scratch folder, the 210-run scenario on the thesis setup,
//! sweep options, file bytes and manifests (`tests/sweep.rs`, `tests/reliability.rs`), and the
//! bit-for-bit comparison of two runs' traces; pages in headless Chromium ([`chromium`]).
#![allow(dead_code)]

pub mod chromium;

use refspread::scenario::ScenarioFile;
use refspread::sweep::{Plan, SweepOptions};
use std::path::{Path, PathBuf};

pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf()
}

/// An empty scratch folder of this test binary and process.
pub fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "refspread-{}-{name}-{}",
        env!("CARGO_CRATE_NAME"),
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A sweep scenario: 2 masses × 7 configs × 3 seeds × 5 variants = 210 runs (7 chunks), with
/// random joint perturbations.
pub fn scenario_text() -> String {
    format!(
        "base = {:?}\nname = \"t\"\nseed = 11\nseeds = 3\n[setup]\nbox_mass = [1.0, 2.0]\n[perturbations]\njoint_uniform_deg = 1.0\n",
        root().join("scenarios/thesis.toml").display().to_string()
    )
}

/// The plan of [`scenario_text`] (written to `dir/t.toml`).
pub fn plan(dir: &Path) -> Plan {
    let p = dir.join("t.toml");
    std::fs::write(&p, scenario_text()).unwrap();
    Plan::new(None, vec![ScenarioFile::load(&p).unwrap()]).unwrap()
}

pub fn opts(out: &Path, threads: usize) -> SweepOptions {
    SweepOptions {
        threads: Some(threads),
        ..SweepOptions::new(out)
    }
}

pub fn bytes(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

pub fn manifest(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap()
}

/// The first column in which two runs' traces differ, bit for bit (the QP's wall time left
/// out); `None` when they are the same.
pub fn trace_diff(a: &refspread::sim::RunResult, b: &refspread::sim::RunResult) -> Option<String> {
    use refspread::trace::ColumnData;
    if a.trace.names() != b.trace.names() || a.trace.n_rows() != b.trace.n_rows() {
        return Some("the column names or the row count".into());
    }
    for name in a.trace.names().iter().filter(|n| *n != "qp_solve_us") {
        let same = match (a.trace.column(name).unwrap(), b.trace.column(name).unwrap()) {
            (ColumnData::F64(x), ColumnData::F64(y)) => x
                .iter()
                .map(|v| v.to_bits())
                .eq(y.iter().map(|v| v.to_bits())),
            (ColumnData::U32(x), ColumnData::U32(y)) => x == y,
            (ColumnData::Str(x), ColumnData::Str(y)) => x == y,
            _ => false,
        };
        if !same {
            return Some(name.clone());
        }
    }
    None
}
