//! `refspread validate`, `refspread sweep`, `refspread merge`, `refspread check`.

use crate::scenario::ScenarioFile;
use crate::sweep::{self, synthetic::SyntheticRunner, Plan, Runner, SweepOptions};
use anyhow::{bail, Result};
use clap::{Args, ValueEnum};
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct ValidateArgs {
    /// Scenario files (TOML).
    #[arg(required = true)]
    pub scenarios: Vec<PathBuf>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum RunnerKind {
    /// The closed loop (plant + QP controller).
    Default,
    /// A cheap deterministic stand-in (tests of the sweep machinery).
    Synthetic,
}

#[derive(Args, Debug)]
pub struct SweepArgs {
    /// Scenario files (TOML); their runs are concatenated in this order.
    #[arg(required = true)]
    pub scenarios: Vec<PathBuf>,
    /// Output folder (default: results/<sweep name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Sweep name (default: the folder's name for one folder argument, else the scenario
    /// names joined by `+`).
    #[arg(long)]
    pub name: Option<String>,
    /// Worker threads (default: all cores); each run is single-threaded.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Continue an interrupted sweep in the same folder, skipping finished runs.
    #[arg(long)]
    pub resume: bool,
    /// Write one trace Parquet per run to <out>/traces/.
    #[arg(long)]
    pub traces: bool,
    /// Run only the K-th of N disjoint contiguous slices of the run list (1-based), e.g. 3/8:
    /// parts only, combined with `merge`; N at most the run count.
    #[arg(long, value_parser = parse_shard)]
    pub shard: Option<(usize, usize)>,
    /// Print the run count and write nothing.
    #[arg(long)]
    pub dry_run: bool,
    /// Run every run from its start instead of simulating the variants' common ante-impact
    /// prefix once (the same rows and traces, slower; for A/B measurements).
    #[arg(long)]
    pub no_shared_prefix: bool,
    /// Which runner executes each run.
    #[arg(long, value_enum, default_value = "default", hide = true)]
    pub runner: RunnerKind,
    /// Synthetic runner only: sleep per run (ms).
    #[arg(long, default_value_t = 0, hide = true)]
    pub synthetic_delay_ms: u64,
}

#[derive(Args, Debug)]
pub struct CheckArgs {
    /// Scenario files (TOML) of the regression set, e.g. scenarios/ci.toml — run fresh and
    /// compared; or ONE results folder (holding runs.parquet) compared as it is.
    #[arg(required = true)]
    pub scenarios: Vec<PathBuf>,
    /// Folder of the baseline sweep (its runs.parquet).
    #[arg(long, alias = "against")]
    pub baseline: PathBuf,
    /// Output folder of the fresh sweep (default: results/check/<sweep name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Sweep name (default: the folder's name for one folder argument, else the scenario
    /// names joined by `+`).
    #[arg(long)]
    pub name: Option<String>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Relative tolerance of float columns.
    #[arg(long, default_value_t = 1e-6)]
    pub rtol: f64,
    /// Absolute tolerance of float columns.
    #[arg(long, default_value_t = 1e-9)]
    pub atol: f64,
    /// Make the fresh results the new baseline (copies runs.parquet and manifest.json).
    #[arg(long)]
    pub bless: bool,
    /// Which runner executes each run.
    #[arg(long, value_enum, default_value = "default", hide = true)]
    pub runner: RunnerKind,
}

#[derive(Args, Debug)]
pub struct MergeArgs {
    /// Shard folders (each written by `sweep --shard K/N`).
    #[arg(required = true)]
    pub parts: Vec<PathBuf>,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
}

fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let err = || format!("expected K/N with 1 <= K <= N (e.g. 3/8), got {s:?}");
    let (k, n) = s.split_once('/').ok_or_else(err)?;
    let (k, n): (usize, usize) = (
        k.trim().parse().map_err(|_| err())?,
        n.trim().parse().map_err(|_| err())?,
    );
    if k == 0 || n == 0 || k > n {
        return Err(err());
    }
    Ok((k, n))
}

/// Scenario paths with every directory replaced by the `*.toml` files in it and in its
/// subfolders (sorted by path), so that `refspread sweep scenarios/` runs the whole folder and
/// `refspread sweep studies/` every full-size study.
pub fn expand_paths(paths: &[PathBuf]) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for p in paths {
        if p.is_dir() {
            let mut v = Vec::new();
            toml_files_below(p, &mut v);
            v.sort();
            if v.is_empty() {
                out.push(p.clone()); // reported as unreadable below
            }
            out.extend(v);
        } else {
            out.push(p.clone());
        }
    }
    out
}

/// The `*.toml` files in `dir` and its subfolders.
fn toml_files_below(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    for e in rd.filter_map(|e| e.ok()) {
        let f = e.path();
        if f.is_dir() {
            toml_files_below(&f, out);
        } else if f.extension().is_some_and(|x| x == "toml") {
            out.push(f);
        }
    }
}

/// The default sweep name for a single folder argument: the folder's name
/// (`sweep scenarios/` → `results/scenarios/`).
pub(super) fn folder_name(paths: &[PathBuf]) -> Option<String> {
    match paths {
        [p] if p.is_dir() => p
            .canonicalize()
            .ok()
            .and_then(|c| c.file_name().map(|n| n.to_string_lossy().into_owned())),
        _ => None,
    }
}

/// Load every file; report every invalid one; fail if any is.
pub(super) fn load_all(paths: &[PathBuf]) -> Result<Vec<ScenarioFile>> {
    let mut files = Vec::new();
    let mut bad = 0;
    let all = expand_paths(paths);
    for p in &all {
        match ScenarioFile::load(p) {
            Ok(f) => files.push(f),
            Err(e) => {
                eprintln!("error: {e:#}");
                bad += 1;
            }
        }
    }
    if bad > 0 {
        bail!(
            "{bad} of {} scenario files are invalid; nothing was run or written",
            all.len()
        );
    }
    Ok(files)
}

pub fn validate(args: &ValidateArgs) -> Result<()> {
    let mut bad = 0;
    let all = expand_paths(&args.scenarios);
    for p in &all {
        let f = match ScenarioFile::load(p) {
            Ok(f) => f,
            Err(e) => {
                eprintln!("error: {e:#}");
                bad += 1;
                continue;
            }
        };
        let axes: Vec<String> = f
            .axes
            .iter()
            .map(|a| format!("{} ({} values)", a.path, a.values.len()))
            .collect();
        println!(
            "ok: {} (`{}`: {} axis point{}{}, {} runs)",
            f.origin,
            f.raw.name,
            f.points.len(),
            if f.points.len() == 1 { "" } else { "s" },
            if axes.is_empty() {
                String::new()
            } else {
                format!(" over {}", axes.join(" × "))
            },
            f.run_count()
        );
        if let Some(d) = sweep::frontier::describe(&f) {
            println!("    {d}");
        }
    }
    if bad > 0 {
        bail!("{bad} of {} scenario files are invalid", all.len());
    }
    Ok(())
}

/// The run plan of scenario files (named by `--name`, else their folder) and the output
/// folder (`--out`, else `<root>/<plan name>`).
fn plan_and_out(
    scenarios: &[PathBuf],
    name: &Option<String>,
    out: &Option<PathBuf>,
    root: &str,
) -> Result<(Plan, PathBuf)> {
    let files = load_all(scenarios)?;
    let plan = Plan::new(name.clone().or_else(|| folder_name(scenarios)), files)?;
    let out = out
        .clone()
        .unwrap_or_else(|| PathBuf::from(root).join(&plan.name));
    Ok((plan, out))
}

pub fn sweep(args: &SweepArgs) -> Result<()> {
    let (plan, out) = plan_and_out(&args.scenarios, &args.name, &args.out, "results")?;
    let shard = args
        .shard
        .map(|(k, n)| sweep::shard_runs(plan.len(), k, n).map(|r| (k, n, r)))
        .transpose()?;
    if args.dry_run {
        let chunks = sweep::chunk_count(plan.len());
        println!(
            "sweep `{}`: {} run{} in {chunks} chunk{} → {}{}",
            plan.name,
            plan.len(),
            plural(plan.len()),
            plural(chunks),
            out.display(),
            match &shard {
                Some((k, n, r)) => format!("; shard {k}/{n}: {}", runs_text(r)),
                None => String::new(),
            }
        );
        for d in plan.files.iter().filter_map(sweep::frontier::describe) {
            println!("    {d}");
        }
        return Ok(());
    }
    let runner: Box<dyn Runner> = match args.runner {
        RunnerKind::Default => sweep::default_runner()?,
        RunnerKind::Synthetic => Box::new(SyntheticRunner {
            delay_ms: args.synthetic_delay_ms,
        }),
    };
    // Caught run panics are recorded in runs.parquet: keep them off the terminal.
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        if !sweep::in_run() {
            default_hook(info);
        }
    }));
    let opts = SweepOptions {
        out: out.clone(),
        threads: args.threads,
        resume: args.resume,
        traces: args.traces,
        shard: args.shard,
        progress: true,
        stop_after_chunks: None,
        command_line: std::env::args().collect(),
        share_prefix: !args.no_shared_prefix,
    };
    let s = match sweep::run_sweep(&plan, runner.as_ref(), &opts) {
        Ok(s) => s,
        Err(e) => {
            if let Some(nw) = e.downcast_ref::<sweep::NotWritten>() {
                eprintln!("{}", summary_line(&plan.name, &nw.summary, "incomplete"));
            }
            return Err(e);
        }
    };
    let what = match (&shard, s.status) {
        (_, sweep::SweepStatus::Complete) if plan.has_frontier() => format!(
            "{} and {} written",
            out.join("runs.parquet").display(),
            out.join("frontier.parquet").display()
        ),
        (_, sweep::SweepStatus::Complete) => {
            format!("{} written", out.join("runs.parquet").display())
        }
        (Some((k, n, r)), sweep::SweepStatus::ShardComplete) => format!(
            "shard {k}/{n} complete, {}: its parts are in {}, no tables (combine every shard with `refspread merge`)",
            runs_text(r),
            out.join("parts").display()
        ),
        _ => format!(
            "interrupted: finished parts are in {} (continue with --resume)",
            out.join("parts").display()
        ),
    };
    eprintln!("{}", summary_line(&plan.name, &s, &what));
    if matches!(s.status, sweep::SweepStatus::Complete) {
        eprintln!("the sweep's page: refspread report {}", out.display());
    }
    Ok(())
}

/// `sweep `ci`: 4/4 runs run now (0 skipped): 4 lifted, 0 other outcomes, 0 errors; <what>`,
/// with the traces written again and the outputs not written when there are any.
fn summary_line(name: &str, s: &sweep::SweepSummary, what: &str) -> String {
    let retraced = if s.retraced > 0 {
        format!(", {} trace{} written again", s.retraced, plural(s.retraced))
    } else {
        String::new()
    };
    let failed = match s.not_written.len() {
        0 => String::new(),
        n => format!(", {n} output{} not written", plural(n)),
    };
    format!(
        "sweep `{name}`: {}/{} runs run now ({} skipped{retraced}): {}{failed}; {what}",
        s.ran, s.runs, s.skipped, s.outcomes
    )
}

pub(super) fn plural(n: usize) -> &'static str {
    if n == 1 {
        ""
    } else {
        "s"
    }
}

/// `runs 3–5 (3 runs)` / `run 3 (1 run)`.
fn runs_text(r: &std::ops::Range<usize>) -> String {
    format!("{} ({} run{})", sweep::span(r), r.len(), plural(r.len()))
}

pub fn merge(args: &MergeArgs) -> Result<()> {
    sweep::merge(&args.parts, &args.out)?;
    eprintln!(
        "merged {} folders into {}",
        args.parts.len(),
        args.out.join("runs.parquet").display()
    );
    Ok(())
}

/// Run the regression set and compare it with the baseline; an error (exit code 2) on any
/// difference.
pub fn check(args: &CheckArgs) -> Result<()> {
    // `refspread check <results dir> --against <baseline>`: compare existing results
    if let [dir] = args.scenarios.as_slice() {
        if dir.join("runs.parquet").is_file() && !args.bless {
            let base_runs = args.baseline.join("runs.parquet");
            if !base_runs.is_file() {
                bail!(
                    "{}: no baseline: expected the runs.parquet of an earlier sweep",
                    base_runs.display()
                );
            }
            let tol = sweep::regression::Tolerance {
                rtol: args.rtol,
                atol: args.atol,
            };
            let diffs =
                sweep::regression::compare_runs(&dir.join("runs.parquet"), &base_runs, tol)?;
            return report_check(
                &diffs,
                &format!("the runs of {}", dir.display()),
                &base_runs,
                args,
            );
        }
    }
    let (plan, out) = plan_and_out(&args.scenarios, &args.name, &args.out, "results/check")?;
    let base_runs = args.baseline.join("runs.parquet");
    if !args.bless && !base_runs.is_file() {
        bail!(
            "{}: no baseline: expected the runs.parquet of an earlier sweep (create it with `refspread check ... --bless`)",
            base_runs.display()
        );
    }
    let runner: Box<dyn Runner> = match args.runner {
        RunnerKind::Default => sweep::default_runner()?,
        RunnerKind::Synthetic => Box::new(SyntheticRunner::default()),
    };
    let opts = SweepOptions {
        threads: args.threads,
        progress: true,
        command_line: std::env::args().collect(),
        ..SweepOptions::new(&out)
    };
    sweep::run_sweep(&plan, runner.as_ref(), &opts)?;
    let runs = out.join("runs.parquet");
    if args.bless {
        std::fs::create_dir_all(&args.baseline)?;
        crate::output::write_bytes_atomic(&base_runs, &std::fs::read(&runs)?)?;
        crate::output::write_bytes_atomic(
            &args.baseline.join("manifest.json"),
            &std::fs::read(out.join("manifest.json"))?,
        )?;
        eprintln!("check: {} is the new baseline", base_runs.display());
        return Ok(());
    }
    let tol = sweep::regression::Tolerance {
        rtol: args.rtol,
        atol: args.atol,
    };
    let diffs = sweep::regression::compare_runs(&runs, &base_runs, tol)?;
    report_check(&diffs, &format!("{} runs", plan.len()), &base_runs, args)
}

fn report_check(
    diffs: &[String],
    what: &str,
    base_runs: &std::path::Path,
    args: &CheckArgs,
) -> Result<()> {
    if diffs.is_empty() {
        eprintln!(
            "check: {what} match the baseline {} (rtol {}, atol {})",
            base_runs.display(),
            args.rtol,
            args.atol
        );
        return Ok(());
    }
    for d in diffs.iter().take(50) {
        eprintln!("  {d}");
    }
    if diffs.len() > 50 {
        eprintln!("  … and {} more", diffs.len() - 50);
    }
    bail!(
        "check: {} differences from the baseline {}",
        diffs.len(),
        base_runs.display()
    )
}
