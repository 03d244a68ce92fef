//! `refspread compare`: pairing, outcome rates, quantiles, bootstrap intervals, the
//! compare.parquet columns, determinism and a missing baseline.

use refspread::polars::prelude::*;
use refspread::sweep::compare::{bootstrap_median_ci, median, quantile};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const THESIS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/thesis.toml");

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("refspread-compare-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_refspread"))
}

/// 2 masses × 3 configurations (`nan`: the synthetic runner's diverged runs) × 4 seeds ×
/// 3 variants = 72 runs of the synthetic runner in `<d>/out`.
fn sweep(d: &Path) -> PathBuf {
    let nominal_1 = "[6.68, -52.11, 0.12, -74.56, -0.11, -53.36, 36.57]";
    let nominal_2 = "[-6.68, 52.11, -0.12, 74.56, 0.11, 53.36, -36.57]";
    let text = format!(
        "base = {THESIS:?}\nname = \"cmp\"\nseed = 7\nseeds = 4\n\
         configs = [\"nominal\", \"p1\", \"nan\"]\n\
         variants = [\"open-loop\", \"no-rs\", \"feedforward\"]\n\
         [setup]\nbox_mass = [1.0, 2.0]\n\
         [perturbations]\njoint_uniform_deg = 1.0\nbox_offset_uniform = [0.0, 0.005, 0.0]\n\
         [initial_configurations.kuka1]\nnan = {nominal_1}\n\
         [initial_configurations.kuka2]\nnan = {nominal_2}\n"
    );
    let f = d.join("cmp.toml");
    std::fs::write(&f, text).unwrap();
    let out = d.join("out");
    let o = bin()
        .args(["sweep", "--runner", "synthetic", "--threads", "2"])
        .arg(&f)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    out
}

fn compare(dir: &Path, extra: &[&str]) -> Output {
    bin().arg("compare").arg(dir).args(extra).output().unwrap()
}

fn read(p: &Path) -> DataFrame {
    ParquetReader::new(std::fs::File::open(p).unwrap())
        .finish()
        .unwrap()
}

/// The row of `variant`, `metric` as (n, median, p95, n_pairs, diff_median, diff_lo, diff_hi).
type Stats = (
    u64,
    Option<f64>,
    Option<f64>,
    Option<u64>,
    Option<f64>,
    Option<f64>,
    Option<f64>,
);

fn row(df: &DataFrame, variant: &str, metric: &str) -> Stats {
    let v = df.column("variant").unwrap().str().unwrap();
    let m = df.column("metric").unwrap().str().unwrap();
    let i = (0..df.height())
        .find(|&i| v.get(i) == Some(variant) && m.get(i) == Some(metric))
        .unwrap_or_else(|| panic!("no row {variant} {metric}"));
    let f = |c: &str| df.column(c).unwrap().f64().unwrap().get(i);
    let u = |c: &str| df.column(c).unwrap().u64().unwrap().get(i);
    (
        u("n").unwrap(),
        f("median"),
        f("p95"),
        u("n_pairs"),
        f("diff_median"),
        f("diff_lo"),
        f("diff_hi"),
    )
}

#[test]
fn compare_end_to_end() {
    let d = tmpdir("e2e");
    let out = sweep(&d);
    let o = compare(&out, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    for s in [
        "baseline `open-loop`",
        "scenario, setup.box_mass, config, seed_index, seed",
        "peak_pos_err_post",
        "final_box_pos_err",
        "diverged",
    ] {
        assert!(text.contains(s), "{s:?} not in\n{text}");
    }
    let path = out.join("compare.parquet");
    let df = read(&path);
    let names: Vec<String> = df
        .get_column_names()
        .iter()
        .map(|s| s.to_string())
        .collect();
    assert_eq!(
        names,
        [
            "variant",
            "metric",
            "n",
            "median",
            "p95",
            "n_pairs",
            "diff_median",
            "diff_lo",
            "diff_hi"
        ]
    );
    // 3 variants × (2 outcomes + 21 metrics)
    assert_eq!(df.height(), 3 * (2 + refspread::sweep::METRICS.len()));

    // rates: 1/3 diverged (config `nan`), summing to 1 per variant
    for v in ["open-loop", "no-rs", "feedforward"] {
        let ok = row(&df, v, "rate_ok");
        let div = row(&df, v, "rate_diverged");
        assert_eq!(ok.0, 24);
        assert!((ok.1.unwrap() + div.1.unwrap() - 1.0).abs() < 1e-12);
        assert!((div.1.unwrap() - 1.0 / 3.0).abs() < 1e-12);
        assert_eq!(ok.4, Some(0.0));
        assert_eq!((ok.2, ok.3, ok.5, ok.6), (None, None, None, None));
    }

    // the baseline: zero differences (null where it has no values)
    for m in refspread::sweep::METRICS {
        let r = row(&df, "open-loop", m);
        if r.0 == 0 {
            assert_eq!((r.1, r.3, r.4, r.5, r.6), (None, Some(0), None, None, None));
        } else {
            assert_eq!(r.3, Some(r.0));
            assert_eq!((r.4, r.5, r.6), (Some(0.0), Some(0.0), Some(0.0)), "{m}");
        }
    }

    // synthetic peak_tau = 20 + 5·mass + 10·(variant index): constant paired differences
    let r = row(&df, "no-rs", "peak_tau");
    assert_eq!((r.0, r.3), (16, Some(16)));
    assert_eq!((r.4, r.5, r.6), (Some(20.0), Some(20.0), Some(20.0)));
    let r = row(&df, "feedforward", "peak_tau");
    assert_eq!((r.4, r.5, r.6), (Some(40.0), Some(40.0), Some(40.0)));
    // peak_tau of open-loop: 25 (mass 1) ×8, 30 (mass 2) ×8
    let r = row(&df, "open-loop", "peak_tau");
    assert_eq!(r.1, Some(27.5));
    assert!((r.2.unwrap() - 30.0).abs() < 1e-12);
    // peak_pos_err_post = 0.01·(1 + v)·mass: differences 0.02 (×8) and 0.04 (×8) for no-rs
    let pos = row(&df, "no-rs", "peak_pos_err_post");
    assert!((pos.4.unwrap() - 0.03).abs() < 1e-12);
    let (lo, hi) = (pos.5.unwrap(), pos.6.unwrap());
    assert!((0.02 - 1e-12..=0.04 + 1e-12).contains(&lo) && lo <= hi && hi <= 0.04 + 1e-12);
    // impact_map_energy_err only exists for open-loop: nothing to pair
    let r = row(&df, "no-rs", "impact_map_energy_err");
    assert_eq!((r.0, r.1, r.3, r.4), (0, None, Some(0), None));

    // deterministic: byte-identical on a second run
    let first = std::fs::read(&path).unwrap();
    let o2 = compare(&out, &[]);
    assert!(o2.status.success());
    assert_eq!(first, std::fs::read(&path).unwrap());
    assert_eq!(o.stdout, o2.stdout);
    // another seed changes the intervals (not the medians)
    let o3 = compare(&out, &["--seed", "5"]);
    assert!(o3.status.success());
    let df3 = read(&path);
    let r3 = row(&df3, "no-rs", "peak_pos_err_post");
    assert_eq!(r3.4, pos.4);

    // another baseline
    let o = compare(&out, &["--baseline", "no-rs"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let df = read(&path);
    let r = row(&df, "open-loop", "peak_tau");
    assert_eq!((r.4, r.5, r.6), (Some(-20.0), Some(-20.0), Some(-20.0)));
    let r = row(&df, "no-rs", "peak_tau");
    assert_eq!(r.4, Some(0.0));
}

#[test]
fn unknown_baseline_is_an_error() {
    let d = tmpdir("unknown");
    let out = sweep(&d);
    let o = compare(&out, &["--baseline", "rs-no-intermediate"]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("baseline variant `rs-no-intermediate`")
            && err.contains("variants present: open-loop, no-rs, feedforward"),
        "{err}"
    );
    assert!(!out.join("compare.parquet").exists());
    // no results folder
    let o = compare(&d.join("nothing"), &[]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("no runs table"));
}

#[test]
fn bootstrap_of_constant_differences_collapses() {
    let d = vec![0.25; 37];
    assert_eq!(bootstrap_median_ci(&d, 2000, 1), Some((0.25, 0.25)));
    assert_eq!(bootstrap_median_ci(&[], 2000, 1), None);
    assert_eq!(bootstrap_median_ci(&[-3.0], 10, 9), Some((-3.0, -3.0)));
}

#[test]
fn bootstrap_is_seeded_and_brackets_the_median() {
    // 100 well-spread values in [0, 100) (golden-ratio sequence)
    let d: Vec<f64> = (0..100)
        .map(|i| (i as f64 * 0.618_034).fract() * 100.0)
        .collect();
    let a = bootstrap_median_ci(&d, 2000, 42).unwrap();
    assert_eq!(a, bootstrap_median_ci(&d, 2000, 42).unwrap());
    assert_ne!(a, bootstrap_median_ci(&d, 2000, 43).unwrap());
    let m = median(&d).unwrap();
    assert!((m - 50.0).abs() < 2.0, "{m}");
    // median of 100 uniform values: standard error ≈ 5 ⇒ interval ≈ 50 ± 10
    assert!(a.0 < m && m < a.1 && a.0 > 30.0 && a.1 < 70.0, "{a:?}");
}

#[test]
fn quantiles_interpolate_linearly() {
    let v = [1.0, 2.0, 3.0, 4.0];
    assert_eq!(quantile(&v, 0.5), Some(2.5));
    assert_eq!(quantile(&v, 0.0), Some(1.0));
    assert_eq!(quantile(&v, 1.0), Some(4.0));
    assert!((quantile(&v, 0.95).unwrap() - 3.85).abs() < 1e-12);
    assert_eq!(quantile(&[], 0.5), None);
    assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), Some(2.5));
    assert_eq!(median(&[5.0, 1.0, 3.0]), Some(3.0));
}
