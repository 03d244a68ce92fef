//! Sweeps: determinism across thread counts, resume, shards + merge, failing runs as rows,
//! nothing written for a bad file, the Parquet columns (checked from Python too).

use refspread::outcome::{Outcome, OutcomeClass};
use refspread::polars::prelude::*;
use refspread::scenario::ScenarioFile;
use refspread::sim::LiftMetrics;
use refspread::sweep::{self, Plan, QpSummary, RunOutput, RunRecord, RunSpec, Runner, METRICS};
use std::path::{Path, PathBuf};
use std::process::Command;

mod common;
use common::{bytes, manifest, opts, plan, root, scenario_text, tmpdir};

/// Test runner: a deterministic function of the spec; run 17 panics, run 18 errors, configs
/// `p5` give NaN metrics (outcome `diverged`).
struct TestRunner;

impl Runner for TestRunner {
    fn run(&self, spec: &RunSpec, want_trace: bool) -> anyhow::Result<RunOutput> {
        if spec.run_index == 17 {
            panic!("test panic in run 17");
        }
        if spec.run_index == 18 {
            anyhow::bail!("test error in run 18");
        }
        let x = spec.q0[0].sum() * spec.scene.box_mass + (spec.run_seed % 1000) as f64 * 1e-6;
        let mut metrics = LiftMetrics::nan();
        for (k, n) in METRICS.iter().enumerate() {
            *metrics.get_mut(n).unwrap() = x + k as f64;
        }
        let mut outcome = Outcome::Ok;
        if spec.config == "p5" {
            metrics = LiftMetrics::nan();
            outcome = Outcome::Diverged;
        }
        let trace = want_trace.then(|| {
            DataFrame::new_infer_height(vec![
                Column::new("t".into(), vec![0.0, 0.001]),
                Column::new("x".into(), vec![x, x]),
            ])
            .unwrap()
        });
        let qp = QpSummary {
            failures: spec.run_index as u64 % 2,
            iterations_max: 12,
            solve_us_median: 100.0,
            solve_us_max: 300.0,
        };
        Ok(RunOutput {
            record: RunRecord {
                metrics,
                qp,
                ..RunRecord::new(outcome)
            },
            trace,
            frontier: None,
        })
    }
}

/// Sweeps `plan` with `runner` on `threads` threads into `out`: its summary and runs.parquet.
fn sweep_table(
    plan: &Plan,
    runner: &dyn Runner,
    out: &Path,
    threads: usize,
) -> (sweep::SweepSummary, Vec<u8>) {
    let s = sweep::run_sweep(plan, runner, &opts(out, threads)).unwrap();
    (s, bytes(&out.join("runs.parquet")))
}

fn read(p: &Path) -> DataFrame {
    ParquetReader::new(std::fs::File::open(p).unwrap())
        .finish()
        .unwrap()
}

#[test]
fn byte_identical_for_any_thread_count_and_across_invocations() {
    let d = tmpdir("threads");
    let plan = plan(&d);
    assert_eq!(plan.len(), 210);
    let mut outs = Vec::new();
    for (k, t) in [1, 2, 2, 3].into_iter().enumerate() {
        let (s, table) = sweep_table(&plan, &TestRunner, &d.join(format!("out{k}")), t);
        assert_eq!((s.runs, s.ran, s.skipped), (210, 210, 0));
        assert!(s.tables_written);
        outs.push(table);
    }
    for o in &outs[1..] {
        assert!(
            o == &outs[0],
            "runs.parquet differs between thread counts / invocations"
        );
    }
    // the same folder again (fresh start clears it) gives the same bytes
    sweep::run_sweep(&plan, &TestRunner, &opts(&d.join("out0"), 2)).unwrap();
    assert!(bytes(&d.join("out0/runs.parquet")) == outs[0]);
}

#[test]
fn failing_runs_are_rows_and_the_sweep_goes_on() {
    let d = tmpdir("failing");
    let plan = plan(&d);
    let out = d.join("out");
    let mut o = opts(&out, 2);
    o.traces = true;
    let s = sweep::run_sweep(&plan, &TestRunner, &o).unwrap();
    assert_eq!(s.ran, 210);
    let df = read(&out.join("runs.parquet"));
    assert_eq!(df.height(), 210);
    let outcome = df.column("outcome").unwrap().str().unwrap().clone();
    let error = df.column("error").unwrap().str().unwrap().clone();
    assert_eq!(outcome.get(17), Some("panicked"));
    assert!(error.get(17).unwrap().contains("test panic in run 17"));
    assert_eq!(outcome.get(18), Some("error"));
    assert!(error.get(18).unwrap().contains("test error in run 18"));
    assert_eq!(outcome.get(0), Some("ok"));
    assert_eq!(error.get(0), None);
    // NaN metrics are nulls, the other rows have values
    let m = df.column("peak_tau").unwrap().f64().unwrap().clone();
    let cfg = df.column("config").unwrap().str().unwrap().clone();
    for i in 0..210 {
        let nan = cfg.get(i) == Some("p5") || [17, 18].contains(&i);
        assert_eq!(m.get(i).is_none(), nan, "row {i}");
    }
    // the row order is the run list's
    let idx: Vec<u64> = df
        .column("run_index")
        .unwrap()
        .u64()
        .unwrap()
        .into_no_null_iter()
        .collect();
    assert_eq!(idx, (0..210).collect::<Vec<u64>>());
    // traces: one per run that returned one
    let n = std::fs::read_dir(out.join("traces")).unwrap().count();
    assert_eq!(n, 210 - 2);
    assert!(out.join("traces/run-000000.parquet").is_file());
    // timing is keyed like runs
    let t = read(&out.join("timing.parquet"));
    assert_eq!(t.height(), 210);
    for c in [
        "run_index",
        "scenario",
        "setup.box_mass",
        "config",
        "seed_index",
        "seed",
        "variant",
        "wall_ms",
        "qp_solve_us_median",
        "qp_solve_us_max",
    ] {
        assert!(t.column(c).is_ok(), "timing.parquet lacks {c}");
    }
    assert!(
        df.column("wall_ms").is_err(),
        "wall-clock figures must stay out of runs.parquet"
    );
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(m["status"], "complete");
    assert_eq!(m["runs"], 210);
    assert_eq!(
        m["scenarios"][0]["points"][1]["scenario"]["setup"]["box_mass"],
        2.0
    );
}

#[test]
fn resume_after_an_interruption_gives_the_same_table() {
    let d = tmpdir("resume");
    let plan = plan(&d);
    let full = d.join("full");
    sweep::run_sweep(&plan, &TestRunner, &opts(&full, 2)).unwrap();
    let part = d.join("part");
    let mut o = opts(&part, 2);
    o.stop_after_chunks = Some(3);
    let s = sweep::run_sweep(&plan, &TestRunner, &o).unwrap();
    assert!(!s.tables_written);
    assert_eq!(s.ran, 3 * sweep::CHUNK);
    assert!(!part.join("runs.parquet").exists());
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(part.join("manifest.json")).unwrap())
            .unwrap();
    assert_eq!(m["status"], "interrupted");
    // a half-written temp file of the interrupted chunk is ignored
    std::fs::write(part.join("parts/.runs-000003.parquet.tmp-1"), b"junk").unwrap();
    let mut o = opts(&part, 1);
    o.resume = true;
    let s = sweep::run_sweep(&plan, &TestRunner, &o).unwrap();
    assert_eq!(
        (s.skipped, s.ran),
        (3 * sweep::CHUNK, 210 - 3 * sweep::CHUNK)
    );
    assert!(bytes(&part.join("runs.parquet")) == bytes(&full.join("runs.parquet")));
    // resuming a finished sweep runs nothing and keeps the table
    let s = sweep::run_sweep(&plan, &TestRunner, &o).unwrap();
    assert_eq!(s.ran, 0);
    assert!(bytes(&part.join("runs.parquet")) == bytes(&full.join("runs.parquet")));
}

#[test]
fn resume_refuses_another_sweep() {
    let d = tmpdir("refuse");
    let plan1 = plan(&d);
    let out = d.join("out");
    let mut o = opts(&out, 2);
    o.stop_after_chunks = Some(1);
    sweep::run_sweep(&plan1, &TestRunner, &o).unwrap();
    let other = ScenarioFile::parse(
        &scenario_text().replace("seeds = 3", "seeds = 2"),
        &d.join("t.toml").display().to_string(),
    )
    .unwrap();
    let plan2 = Plan::new(None, vec![other]).unwrap();
    let mut o = opts(&out, 2);
    o.resume = true;
    let e = format!(
        "{:#}",
        sweep::run_sweep(&plan2, &TestRunner, &o).unwrap_err()
    );
    assert!(e.contains("holds a different sweep"), "{e}");
}

#[test]
fn shards_and_merge_equal_the_single_sweep() {
    let d = tmpdir("shards");
    let plan = plan(&d);
    let full = d.join("full");
    sweep::run_sweep(&plan, &TestRunner, &opts(&full, 2)).unwrap();
    let mut parts = Vec::new();
    for k in 1..=3 {
        let out = d.join(format!("shard{k}"));
        let mut o = opts(&out, 1 + k % 2);
        o.shard = Some((k, 3));
        let s = sweep::run_sweep(&plan, &TestRunner, &o).unwrap();
        assert!(!s.tables_written);
        assert!(s.runs < 210);
        parts.push(out);
    }
    // an incomplete set of shards is refused, nothing written
    let merged = d.join("merged");
    let e = format!("{:#}", sweep::merge(&parts[..2], &merged).unwrap_err());
    assert!(
        e.contains("70 of 210 runs are in none of the given folders (runs 140–209)")
            && e.contains("shard 3/3 (runs 140–209): none of the given folders holds it"),
        "{e}"
    );
    assert!(!merged.exists());
    sweep::merge(&parts, &merged).unwrap();
    assert!(bytes(&merged.join("runs.parquet")) == bytes(&full.join("runs.parquet")));
    // timing: the same keys and columns
    let (a, b) = (
        read(&merged.join("timing.parquet")),
        read(&full.join("timing.parquet")),
    );
    assert_eq!(a.get_column_names(), b.get_column_names());
    for c in ["run_index", "seed", "variant", "config"] {
        assert!(a.column(c).unwrap().equals(b.column(c).unwrap()));
    }
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(merged.join("manifest.json")).unwrap())
            .unwrap();
    assert_eq!(m["status"], "complete");
    assert_eq!(m["merged_from"].as_array().unwrap().len(), 3);
}

/// Runs every shard of `n` into `d/<tag>-K`, returning the folders.
fn all_shards(plan: &Plan, d: &Path, tag: &str, n: usize) -> Vec<PathBuf> {
    (1..=n)
        .map(|k| {
            let out = d.join(format!("{tag}-{k}"));
            let mut o = opts(&out, 1 + k % 2);
            o.shard = Some((k, n));
            let s = sweep::run_sweep(plan, &TestRunner, &o).unwrap();
            assert_eq!(s.status, sweep::SweepStatus::ShardComplete);
            assert!(!s.tables_written && !out.join("runs.parquet").exists());
            assert_eq!(s.ran, s.runs);
            out
        })
        .collect()
}

#[test]
fn run_level_shards_are_contiguous_balanced_and_merge_byte_identical() {
    let d = tmpdir("run-shards");
    let plan = plan(&d);
    let full = d.join("full");
    sweep::run_sweep(&plan, &TestRunner, &opts(&full, 2)).unwrap();
    let want = bytes(&full.join("runs.parquet"));
    // the ranges tile the run list, in order, sizes within one run of each other
    for n in [1, 2, 3, 7, 13, 64, 209, 210] {
        let r: Vec<_> = (1..=n)
            .map(|k| sweep::shard_runs(210, k, n).unwrap())
            .collect();
        assert_eq!(r[0].start, 0);
        assert_eq!(r[n - 1].end, 210);
        assert!(r.windows(2).all(|w| w[0].end == w[1].start), "{n}: {r:?}");
        let (lo, hi) = (
            r.iter().map(|x| x.len()).min().unwrap(),
            r.iter().map(|x| x.len()).max().unwrap(),
        );
        assert!(lo >= 1 && hi - lo <= 1, "{n}: {lo}..{hi}");
    }
    assert_eq!(sweep::shard_runs(4, 4, 4).unwrap(), 3..4);
    assert_eq!(sweep::shard_runs(4, 3, 3).unwrap(), 2..4);
    // shards that cut chunks (7: 30 runs each), one per run (210), and one shard of all runs
    for n in [1, 7, 13, 210] {
        let parts = all_shards(&plan, &d, &format!("n{n}"), n);
        let merged = d.join(format!("merged-{n}"));
        sweep::merge(&parts, &merged).unwrap();
        assert!(
            bytes(&merged.join("runs.parquet")) == want,
            "{n} shards: merged runs.parquet differs from the single sweep"
        );
        let t = read(&merged.join("timing.parquet"));
        assert_eq!(t.height(), 210);
        assert_eq!(manifest(&merged)["status"], "complete");
    }
    // a shard holding every run is still a shard: parts only, `shard-complete`
    let m = manifest(&d.join("n1-1"));
    assert_eq!(m["status"], "shard-complete");
    assert_eq!(m["shard"]["runs"], serde_json::json!([0, 210]));
    // shard 2 of 7 is runs 30..60: a piece of chunk 0 and most of chunk 1
    let mut names: Vec<String> = std::fs::read_dir(d.join("n7-2/parts"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "runs-000000-000030-000032.parquet",
            "runs-000001-000032-000060.parquet",
            "timing-000000-000030-000032.parquet",
            "timing-000001-000032-000060.parquet"
        ]
    );
    // more shards than runs: an error before anything is written
    let out = d.join("too-many");
    let mut o = opts(&out, 1);
    o.shard = Some((1, 211));
    let e = format!(
        "{:#}",
        sweep::run_sweep(&plan, &TestRunner, &o).unwrap_err()
    );
    assert!(
        e.contains("the sweep has 210 runs: expected N <= 210"),
        "{e}"
    );
    assert!(!out.exists());
}

#[test]
fn an_interrupted_shard_resumes_only_its_unfinished_runs() {
    let d = tmpdir("shard-resume");
    let plan = plan(&d);
    let full = d.join("full");
    sweep::run_sweep(&plan, &TestRunner, &opts(&full, 2)).unwrap();
    let mut parts = all_shards(&plan, &d, "s", 7);
    // shard 2/7 (runs 30..60, two parts) stopped after its first part (2 runs)
    let out = d.join("s-2");
    let mut o = opts(&out, 2);
    o.shard = Some((2, 7));
    o.stop_after_chunks = Some(1);
    let s = sweep::run_sweep(&plan, &TestRunner, &o).unwrap();
    assert_eq!((s.ran, s.status), (2, sweep::SweepStatus::Interrupted));
    assert!(!out.join("parts/runs-000001-000032-000060.parquet").exists());
    assert_eq!(manifest(&out)["status"], "interrupted");
    // the merge refuses, naming the unfinished shard, and writes nothing
    let merged = d.join("merged");
    let e = format!("{:#}", sweep::merge(&parts, &merged).unwrap_err());
    assert!(
        e.contains("28 of 210 runs are in none of the given folders (runs 32–59)")
            && e.contains(&format!(
                "shard 2/7 (runs 30–59) in {} is `interrupted`",
                out.display()
            )),
        "{e}"
    );
    assert!(!merged.exists());
    // another --shard on resume is refused
    let mut o = opts(&out, 1);
    o.resume = true;
    o.shard = Some((2, 6));
    let e = format!(
        "{:#}",
        sweep::run_sweep(&plan, &TestRunner, &o).unwrap_err()
    );
    assert!(
        e.contains("holds shard 2/7 of this sweep, not shard 2/6"),
        "{e}"
    );
    // resume: only the 28 runs of the missing part run again
    o.shard = Some((2, 7));
    let s = sweep::run_sweep(&plan, &TestRunner, &o).unwrap();
    assert_eq!(
        (s.runs, s.skipped, s.ran, s.status),
        (30, 2, 28, sweep::SweepStatus::ShardComplete)
    );
    assert_eq!(s.shard_runs, Some(30..60));
    sweep::merge(&parts, &merged).unwrap();
    assert!(bytes(&merged.join("runs.parquet")) == bytes(&full.join("runs.parquet")));
    // a shard of another sweep, or a missing shard folder: refused, named, nothing written
    let other = d.join("other");
    let plan2 = Plan::new(
        None,
        vec![ScenarioFile::parse(
            &scenario_text().replace("seeds = 3", "seeds = 2"),
            &d.join("t.toml").display().to_string(),
        )
        .unwrap()],
    )
    .unwrap();
    let mut o = opts(&other, 1);
    o.shard = Some((2, 7));
    sweep::run_sweep(&plan2, &TestRunner, &o).unwrap();
    let merged2 = d.join("merged2");
    let mut mixed = parts.clone();
    mixed[1] = other.clone();
    let e = format!("{:#}", sweep::merge(&mixed, &merged2).unwrap_err());
    assert!(
        e.contains(&format!("{}: belongs to another sweep", other.display())),
        "{e}"
    );
    parts[3] = d.join("never-ran");
    let e = format!("{:#}", sweep::merge(&parts, &merged2).unwrap_err());
    assert!(
        e.contains(&format!(
            "{}: no such folder",
            d.join("never-ran").display()
        )),
        "{e}"
    );
    assert!(!merged2.exists());
}

#[test]
fn cli_shard_4_of_4_of_the_ci_file_runs_one_run() {
    let d = tmpdir("cli-shard");
    let ci = root().join("scenarios/ci.toml");
    let o = bin()
        .arg("sweep")
        .arg(&ci)
        .arg("--dry-run")
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&o.stdout).contains("4 runs in 1 chunk"));
    let out = d.join("s4");
    let o = bin()
        .args(["sweep", "--runner", "synthetic", "--shard", "4/4"])
        .arg(&ci)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("1/1 runs run now (0 skipped)")
            && err.contains("shard 4/4 complete, run 3 (1 run)")
            && err.contains("no tables"),
        "{err}"
    );
    assert!(!out.join("runs.parquet").exists());
    let o = bin()
        .args(["sweep", "--runner", "synthetic", "--shard", "1/5"])
        .arg(&ci)
        .arg("--out")
        .arg(d.join("s5"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("the sweep has 4 runs: expected N <= 4"),
        "{err}"
    );
    assert!(!d.join("s5").exists());
}

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_refspread"))
}

#[test]
fn cli_bad_file_writes_nothing() {
    let d = tmpdir("bad");
    let bad = d.join("bad.toml");
    std::fs::write(
        &bad,
        scenario_text().replace("box_mass = [1.0, 2.0]", "box_mass = [1.0, -2.0]"),
    )
    .unwrap();
    let good = d.join("t.toml");
    std::fs::write(&good, scenario_text()).unwrap();
    let out = d.join("out");
    let o = bin()
        .args(["sweep", "--runner", "synthetic"])
        .arg(&good)
        .arg(&bad)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("bad.toml:6:")
            && err.contains("field `setup.box_mass`")
            && err.contains("nothing was run or written"),
        "{err}"
    );
    assert!(
        !out.exists(),
        "a bad file must stop the sweep before anything is written"
    );
    let o = bin().arg("validate").arg(&good).arg(&bad).output().unwrap();
    assert!(!o.status.success());
    let text = String::from_utf8_lossy(&o.stdout).to_string() + &String::from_utf8_lossy(&o.stderr);
    assert!(
        text.contains("1 of 2 scenario files are invalid")
            && text.contains("field `setup.box_mass`"),
        "{text}"
    );
    let o = bin()
        .arg("validate")
        .arg(root().join("scenarios/thesis.toml"))
        .arg(root().join("scenarios/box-mass.toml"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("35 runs") && text.contains("setup.box_mass (6 values)"),
        "{text}"
    );
}

#[test]
fn cli_kill_and_resume_then_python_reads_the_columns() {
    let d = tmpdir("kill");
    let sc = d.join("t.toml");
    std::fs::write(&sc, scenario_text()).unwrap();
    let full = d.join("full");
    let o = bin()
        .args(["sweep", "--runner", "synthetic", "--threads", "2"])
        .arg(&sc)
        .arg("--out")
        .arg(&full)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // a slow sweep killed after its first chunk, then resumed
    let out = d.join("killed");
    let mut child = bin()
        .args([
            "sweep",
            "--runner",
            "synthetic",
            "--synthetic-delay-ms",
            "15",
            "--threads",
            "2",
        ])
        .arg(&sc)
        .arg("--out")
        .arg(&out)
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let t0 = std::time::Instant::now();
    while !out.join("parts/runs-000001.parquet").exists() && t0.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(!out.join("runs.parquet").exists(), "killed too late");
    let o = bin()
        .args([
            "sweep",
            "--runner",
            "synthetic",
            "--resume",
            "--threads",
            "1",
        ])
        .arg(&sc)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let msg = String::from_utf8_lossy(&o.stderr);
    assert!(!msg.contains(" 0 skipped"), "{msg}");
    assert!(bytes(&out.join("runs.parquet")) == bytes(&full.join("runs.parquet")));

    if !Command::new("python3")
        .args(["-c", "import pyarrow"])
        .status()
        .map(|s| s.success())
        .unwrap_or(false)
    {
        eprintln!(
            "SKIPPED: the Python check of runs.parquet and timing.parquet, because python3 \
             with pyarrow is not available (`python3 -c 'import pyarrow'` failed)"
        );
        return;
    }
    let script = format!(
        r#"
import pyarrow.parquet as pq
t = pq.read_table({runs:?})
expected = ["run_index", "scenario", "setup.box_mass", "config", "seed_index", "seed", "run_seed", "variant", "outcome", "error"] + {metrics:?} + ["qp_failures", "qp_max_iterations"]
assert t.column_names == expected, t.column_names
assert t.num_rows == 210
assert str(t.schema.field("run_index").type) == "uint64"
assert str(t.schema.field("peak_tau").type) == "double"
assert t.column("outcome").to_pylist()[0] == "ok"
timing = pq.read_table({timing:?})
assert timing.column_names[-3:] == ["wall_ms", "qp_solve_us_median", "qp_solve_us_max"]
print("python check ok")
"#,
        runs = out.join("runs.parquet").display().to_string(),
        timing = out.join("timing.parquet").display().to_string(),
        metrics = METRICS.to_vec(),
    );
    let o = Command::new("python3")
        .args(["-c", &script])
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "python: {}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// The plan of one scenario file `file` in `dir`: `body` on top of scenarios/thesis.toml.
fn thesis_plan(dir: &Path, file: &str, body: &str) -> Plan {
    let p = dir.join(file);
    let base = root().join("scenarios/thesis.toml").display().to_string();
    std::fs::write(&p, format!("base = {base:?}\n{body}")).unwrap();
    Plan::new(None, vec![ScenarioFile::load(&p).unwrap()]).unwrap()
}

#[test]
fn closed_loop_runner_is_thread_count_independent() {
    let d = tmpdir("closed-loop");
    let plan = thesis_plan(
        &d,
        "cl.toml",
        "name = \"cl\"\nseed = 3\nseeds = 2\nconfigs = [\"nominal\"]\nvariants = [\"no-rs\"]\n[timing]\npost_tf = 1.1\n[perturbations]\njoint_uniform_deg = 0.5\nbox_offset_uniform = [0.0, 0.005, 0.0]\n",
    );
    assert_eq!(plan.len(), 2);
    let runner = sweep::default_runner().unwrap();
    let mut outs = Vec::new();
    for t in [1, 2] {
        let (s, table) = sweep_table(&plan, runner.as_ref(), &d.join(format!("t{t}")), t);
        assert_eq!(s.ran, 2);
        outs.push(table);
    }
    assert!(
        outs[0] == outs[1],
        "closed-loop runs.parquet differs between 1 and 2 threads"
    );
    let df = read(&d.join("t1/runs.parquet"));
    let oc = df.column("outcome").unwrap().str().unwrap().clone();
    for i in 0..oc.len() {
        let o: Outcome = oc.get(i).unwrap().parse().unwrap();
        assert_ne!(o.class(), OutcomeClass::SoftwareFailure, "run {i}: {o}");
    }
    let tau = df.column("peak_tau").unwrap().f64().unwrap().clone();
    assert!((0..tau.len())
        .map(|i| tau.get(i))
        .all(|x| x.is_some_and(|x| x > 0.0)));
    // different seeds, different perturbations, different results
    let e = df
        .column("peak_pos_err_ante")
        .unwrap()
        .f64()
        .unwrap()
        .clone();
    assert_ne!(e.get(0), e.get(1));
}

/// Each setup calibrates once however many threads share its runs: two box masses
/// x 3 seeds on 2 threads run 2 calibrations, not one per run or per thread, and the table
/// equals the 1-thread one.
#[test]
fn each_setup_calibrates_once_on_two_threads() {
    let d = tmpdir("calibrate-once");
    let plan = thesis_plan(
        &d,
        "two-setups.toml",
        "name = \"two-setups\"\nseed = 5\nseeds = 3\nconfigs = [\"nominal\"]\nvariants = [\"no-rs\"]\n[timing]\npost_tf = 1.05\n[setup]\nbox_mass = [1.5, 2.0]\n[perturbations]\nbox_offset_uniform = [0.0, 0.005, 0.0]\n",
    );
    assert_eq!(plan.len(), 6);
    let mut outs = Vec::new();
    for t in [2, 1] {
        let runner = sweep::closed_loop::ClosedLoopRunner::default();
        let (s, table) = sweep_table(&plan, &runner, &d.join(format!("t{t}")), t);
        assert_eq!(s.ran, 6);
        assert_eq!(
            runner.calibrations(),
            2,
            "{t} thread(s): one calibration per setup"
        );
        assert_eq!(runner.cached_setups(), 2);
        outs.push(table);
    }
    assert!(
        outs[0] == outs[1],
        "runs.parquet differs between 2 and 1 threads"
    );
}

#[test]
fn cli_check_against_a_baseline() {
    let d = tmpdir("check");
    let sc = d.join("t.toml");
    std::fs::write(&sc, scenario_text()).unwrap();
    let base = d.join("baseline");
    let run = |extra: &[&str]| {
        bin()
            .args(["check", "--runner", "synthetic", "--threads", "2"])
            .arg(&sc)
            .arg("--baseline")
            .arg(&base)
            .arg("--out")
            .arg(d.join("fresh"))
            .args(extra)
            .output()
            .unwrap()
    };
    let o = run(&[]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("no baseline"));
    let o = run(&["--bless"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(base.join("runs.parquet").is_file());
    let o = run(&[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        o.status.success() && err.contains("210 runs match the baseline"),
        "{err}"
    );
    // a changed scenario is a regression, reported per run and column
    std::fs::write(
        &sc,
        scenario_text().replace("box_mass = [1.0, 2.0]", "box_mass = [1.0, 2.5]"),
    )
    .unwrap();
    let o = run(&[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{err}");
    assert!(
        err.contains("`setup.box_mass` = 2.5e0 (baseline 2e0)")
            && err.contains("differences from the baseline"),
        "{err}"
    );
}

/// `[sensors]`/`[actuators]` faults (the issue's "mild" levels): deterministic for any thread
/// count, they change the runs (the controller sees other readings), and the RS variants still
/// lift the perturbed box in ≥ 80 % of the runs.
#[test]
fn faults_are_deterministic_change_the_run_and_rs_survives_mild_noise() {
    let d = tmpdir("faults");
    let write = |name: &str, faults: &str| {
        let p = d.join(format!("{name}.toml"));
        let text = format!(
            "base = {:?}\nname = \"{name}\"\nseed = 11\nseeds = 5\nvariants = [\"partial-open-loop\", \"open-loop\"]\n{faults}",
            root().join("scenarios/perturbations.toml").display().to_string()
        );
        std::fs::write(&p, text).unwrap();
        p
    };
    let mild = "[sensors]\njoint_position_noise_deg = 0.02\njoint_velocity_noise = 0.005\ndelay_steps = 1\ncontact_force_noise = 0.5\nbox_position_noise = 0.0005\n[actuators]\ntorque_noise = 0.2\n";
    let noisy = write("mild", mild);
    let clean = write("clean", "");
    let runner = sweep::default_runner().unwrap();
    let mut outs = Vec::new();
    for t in [1, 2] {
        let plan = Plan::new(None, vec![ScenarioFile::load(&noisy).unwrap()]).unwrap();
        outs.push(sweep_table(&plan, runner.as_ref(), &d.join(format!("t{t}")), t).1);
    }
    assert!(
        outs[0] == outs[1],
        "runs.parquet with faults differs between 1 and 2 threads"
    );
    let plan = Plan::new(None, vec![ScenarioFile::load(&clean).unwrap()]).unwrap();
    sweep::run_sweep(&plan, runner.as_ref(), &opts(&d.join("clean"), 2)).unwrap();
    let (f, c) = (
        read(&d.join("t1/runs.parquet")),
        read(&d.join("clean/runs.parquet")),
    );
    let col = |df: &DataFrame, name: &str| -> Vec<Option<f64>> {
        let c = df.column(name).unwrap().f64().unwrap().clone();
        (0..c.len()).map(|i| c.get(i)).collect()
    };
    assert_ne!(col(&f, "peak_tau_jump"), col(&c, "peak_tau_jump"));
    // the perturbation draws are the same with and without faults (separate streams)
    assert_eq!(col(&f, "box_offset_y"), col(&c, "box_offset_y"));
    let oc = f.column("outcome").unwrap().str().unwrap().clone();
    let lifted = (0..oc.len())
        .filter(|&i| oc.get(i) == Some("lifted"))
        .count();
    println!("mild faults: {lifted}/{} lifted", oc.len());
    assert!(lifted * 10 >= oc.len() * 8, "{lifted}/{}", oc.len());
}
