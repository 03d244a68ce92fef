//! `refspread slurm`: a sweep as a Slurm job array (one shard per task) plus a dependent merge.

use super::sweep::{folder_name, load_all, plural};
use crate::output::write_bytes_atomic;
use crate::sweep::{self, Plan};
use anyhow::{anyhow, bail, Context, Result};
use clap::Args;
use std::path::{Path, PathBuf};
use std::process::Command;

#[derive(Args, Debug)]
pub struct SlurmArgs {
    /// Scenario files (TOML) or folders of them, as for `sweep`.
    #[arg(required = true)]
    pub scenarios: Vec<PathBuf>,
    /// Array tasks (shards): 1 ≤ N ≤ the run count; task K runs the contiguous shard K/N.
    #[arg(long)]
    pub tasks: usize,
    /// Folder of the scripts, the shards (<out>/shards/K-of-N), the logs and the merged tables.
    #[arg(long)]
    pub out: PathBuf,
    /// Worker threads (and Slurm CPUs) per task.
    #[arg(long, default_value_t = 1)]
    pub threads_per_task: usize,
    /// Slurm partition (`#SBATCH --partition`).
    #[arg(long)]
    pub partition: Option<String>,
    /// Time limit of each task and of the merge (`#SBATCH --time`), HH:MM:SS or D-HH:MM:SS.
    #[arg(long)]
    pub time: Option<String>,
    /// An extra `#SBATCH` line for both scripts (repeatable), e.g. `--account=abc` or
    /// `#SBATCH --qos=long`.
    #[arg(long = "sbatch-extra", value_name = "LINE", allow_hyphen_values = true)]
    pub sbatch_extra: Vec<String>,
    /// Sweep name (default as for `sweep`).
    #[arg(long)]
    pub name: Option<String>,
    /// Write one trace Parquet per run (merged into <out>/traces/).
    #[arg(long)]
    pub traces: bool,
    /// Submit both scripts with `sbatch` (the merge after every task succeeded).
    #[arg(long)]
    pub submit: bool,
}

/// A word for a POSIX shell, single-quoted.
fn sh(s: &str) -> String {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "/._-+=:,@%".contains(c))
    {
        return s.to_string();
    }
    format!("'{}'", s.replace('\'', "'\\''"))
}

fn path_text(p: &Path) -> Result<String> {
    p.to_str()
        .map(String::from)
        .ok_or_else(|| anyhow!("{}: expected a UTF-8 path", p.display()))
}

/// `HH:MM:SS` or `D-HH:MM:SS` (minutes and seconds below 60).
fn check_time(t: &str) -> Result<()> {
    let err = || anyhow!("--time {t:?}: expected HH:MM:SS (e.g. 04:00:00) or D-HH:MM:SS");
    let hms = match t.split_once('-') {
        Some((d, rest)) => {
            if d.is_empty() || !d.chars().all(|c| c.is_ascii_digit()) {
                return Err(err());
            }
            rest
        }
        None => t,
    };
    let f: Vec<&str> = hms.split(':').collect();
    let ok = f.len() == 3
        && f.iter()
            .all(|x| !x.is_empty() && x.len() <= 3 && x.chars().all(|c| c.is_ascii_digit()))
        && f[1].len() == 2
        && f[2].len() == 2
        && f[1].parse::<u32>().is_ok_and(|m| m < 60)
        && f[2].parse::<u32>().is_ok_and(|s| s < 60);
    if ok {
        Ok(())
    } else {
        Err(err())
    }
}

/// `--sbatch-extra` as an `#SBATCH` line.
fn extra_line(l: &str) -> Result<String> {
    let l = l.trim();
    if l.contains('\n') || l.contains('\r') {
        bail!("--sbatch-extra {l:?}: expected one line");
    }
    if let Some(rest) = l.strip_prefix("#SBATCH") {
        if rest.trim_start().starts_with('-') {
            return Ok(format!("#SBATCH {}", rest.trim_start()));
        }
    } else if l.starts_with('-') {
        return Ok(format!("#SBATCH {l}"));
    }
    bail!("--sbatch-extra {l:?}: expected an sbatch option such as `--account=abc` or `#SBATCH --account=abc`")
}

/// A job name Slurm takes without quoting.
fn job_name(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "._+-".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// `sbatch` on PATH, if any.
fn find_on_path(prog: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|d| d.join(prog))
        .find(|p| p.is_file())
}

/// `sbatch --parsable [extra] script`: the job id.
fn sbatch(sbatch: &Path, extra: &[String], script: &Path) -> Result<String> {
    let o = Command::new(sbatch)
        .arg("--parsable")
        .args(extra)
        .arg(script)
        .output()
        .with_context(|| format!("cannot run {}", sbatch.display()))?;
    let stdout = String::from_utf8_lossy(&o.stdout);
    if !o.status.success() {
        bail!(
            "sbatch {} failed ({}): {}",
            script.display(),
            o.status,
            String::from_utf8_lossy(&o.stderr).trim()
        );
    }
    let id = stdout
        .trim()
        .split(';')
        .next()
        .unwrap_or("")
        .trim()
        .to_string();
    if id.is_empty() || !id.chars().all(|c| c.is_ascii_digit()) {
        bail!(
            "sbatch {}: expected a job id from --parsable, got {:?}",
            script.display(),
            stdout.trim()
        );
    }
    Ok(id)
}

/// The checks of the arguments that need no scenario: the `#SBATCH` lines of `--sbatch-extra`.
fn check_args(args: &SlurmArgs) -> Result<Vec<String>> {
    if args.tasks == 0 {
        bail!("--tasks 0: expected at least one task");
    }
    if args.threads_per_task == 0 {
        bail!("--threads-per-task 0: expected at least one thread");
    }
    if let Some(t) = &args.time {
        check_time(t)?;
    }
    if let Some(p) = &args.partition {
        if p.is_empty() || p.chars().any(|c| c.is_whitespace()) {
            bail!("--partition {p:?}: expected a partition name");
        }
    }
    args.sbatch_extra.iter().map(|l| extra_line(l)).collect()
}

/// The shard folders of `<out>` that hold this sweep already (their tasks resume them); an
/// error when one holds another sweep.
fn resumable_shards(out: &Path, n: usize, plan: &Plan) -> Result<usize> {
    let fp = sweep::fingerprint(plan);
    let mut resumable = 0;
    for k in 1..=n {
        let dir = shard_dir(out, k, n);
        if let Some(m) = sweep::read_manifest(&dir)? {
            if m.fingerprint != fp {
                bail!(
                    "{}: holds another sweep (fingerprint {} ≠ {fp}): expected this sweep's shard; use another --out or remove that folder; nothing was written",
                    dir.display(),
                    m.fingerprint
                );
            }
            resumable += 1;
        }
    }
    Ok(resumable)
}

fn shard_dir(out: &Path, k: usize, n: usize) -> PathBuf {
    out.join("shards").join(format!("{k}-of-{n}"))
}

/// What both scripts are written from.
struct Job<'a> {
    args: &'a SlurmArgs,
    plan: &'a Plan,
    /// Array tasks and runs.
    n: usize,
    runs: usize,
    /// The binary, the scenario files and the output folder (absolute, UTF-8).
    exe: String,
    scenarios: Vec<String>,
    out: String,
    logs: String,
    /// `refspread-<sweep name>`.
    name: String,
    /// The `#SBATCH` lines both scripts share (shebang, chdir, partition, extra lines).
    header: Vec<String>,
    written_by: String,
}

impl Job<'_> {
    /// A script's first lines: the shared header with the `Written by` line and `about` after
    /// the shebang.
    fn head(&self, about: &str) -> Vec<String> {
        let mut s = self.header.clone();
        s.insert(1, self.written_by.clone());
        s.insert(2, about.to_string());
        s
    }

    /// `#SBATCH --time`, when given.
    fn time_line(&self) -> Option<String> {
        self.args
            .time
            .as_ref()
            .map(|t| format!("#SBATCH --time={t}"))
    }

    /// `sweep.sbatch`: the job array, task K running shard K/N with --resume.
    fn sweep_script(&self) -> String {
        let (args, n) = (self.args, self.n);
        let mut sweep_cmd = vec![sh(&self.exe), "sweep".into()];
        sweep_cmd.extend(self.scenarios.iter().map(|s| sh(s)));
        sweep_cmd.extend([
            "--name".into(),
            sh(&self.plan.name),
            "--shard".into(),
            "\"${K}/${N}\"".into(),
            "--threads".into(),
            args.threads_per_task.to_string(),
            "--resume".into(),
        ]);
        if args.traces {
            sweep_cmd.push("--traces".into());
        }
        sweep_cmd.extend([
            "--out".into(),
            format!("{}/shards/\"${{K}}-of-${{N}}\"", sh(&self.out)),
        ]);
        let mut s = self.head(
            "# Task K runs shard K/N (contiguous runs); --resume: a requeued task skips its finished parts.",
        );
        s.extend([
            format!("#SBATCH --job-name={}", self.name),
            format!("#SBATCH --array=1-{n}"),
            "#SBATCH --ntasks=1".into(),
            format!("#SBATCH --cpus-per-task={}", args.threads_per_task),
            "#SBATCH --requeue".into(),
            "#SBATCH --open-mode=append".into(),
            format!(
                "#SBATCH --output={}",
                sh(&format!("{}/sweep-%A_%a.out", self.logs))
            ),
        ]);
        s.extend(self.time_line());
        s.extend([
            String::new(),
            "set -euo pipefail".into(),
            "K=\"${SLURM_ARRAY_TASK_ID:?expected to run as a Slurm array task (sbatch sweep.sbatch)}\"".into(),
            format!("N={n}"),
            "echo \"refspread: task ${K}/${N}, attempt $((${SLURM_RESTART_COUNT:-0} + 1)), on $(hostname) at $(date -u +%FT%TZ)\"".into(),
            format!("exec {}", sweep_cmd.join(" ")),
            String::new(),
        ]);
        s.join("\n")
    }

    /// `merge.sbatch`: the merge of the N shards into `<out>`.
    fn merge_script(&self) -> String {
        let n = self.n;
        let mut merge_cmd = vec![sh(&self.exe), "merge".into()];
        merge_cmd.extend((1..=n).map(|k| format!("{}/shards/{k}-of-{n}", sh(&self.out))));
        merge_cmd.extend(["--out".into(), sh(&self.out)]);
        let mut m = self.head(
            "# Submitted with --dependency=afterok:<the array job>: merges the shards into the tables of a single sweep.",
        );
        m.extend([
            format!("#SBATCH --job-name={}-merge", self.name),
            "#SBATCH --ntasks=1".into(),
            "#SBATCH --cpus-per-task=1".into(),
            format!(
                "#SBATCH --output={}",
                sh(&format!("{}/merge-%j.out", self.logs))
            ),
        ]);
        m.extend(self.time_line());
        m.extend([
            String::new(),
            "set -euo pipefail".into(),
            format!("exec {}", merge_cmd.join(" ")),
            String::new(),
        ]);
        m.join("\n")
    }
}

/// Resolves the paths and the shared script header; creates `<out>/logs`.
fn job<'a>(args: &'a SlurmArgs, plan: &'a Plan, extra: &[String]) -> Result<Job<'a>> {
    let (n, runs) = (args.tasks, plan.len());
    let scenarios: Vec<String> = args
        .scenarios
        .iter()
        .map(|p| {
            p.canonicalize()
                .with_context(|| format!("{}: cannot resolve", p.display()))
                .and_then(|c| path_text(&c))
        })
        .collect::<Result<_>>()?;
    let exe = std::env::current_exe()
        .and_then(|e| e.canonicalize())
        .context("cannot find the path of this refspread binary")?;
    let exe = path_text(&exe)?;
    std::fs::create_dir_all(args.out.join("logs"))
        .with_context(|| format!("cannot create {}", args.out.join("logs").display()))?;
    let out = args
        .out
        .canonicalize()
        .with_context(|| format!("cannot resolve {}", args.out.display()))?;
    let out_s = path_text(&out)?;
    let logs = path_text(&out.join("logs"))?;
    let mut header = vec![
        "#!/bin/bash".to_string(),
        String::new(),
        format!("#SBATCH --chdir={}", sh(&out_s)),
    ];
    if let Some(p) = &args.partition {
        header.push(format!("#SBATCH --partition={p}"));
    }
    header.extend(extra.iter().cloned());
    let written_by = format!(
        "# Written by `refspread slurm` ({} {}) for the sweep `{}`: {runs} run{} in {n} shard{}.",
        env!("CARGO_PKG_NAME"),
        env!("CARGO_PKG_VERSION"),
        plan.name,
        plural(runs),
        plural(n)
    );
    Ok(Job {
        args,
        plan,
        n,
        runs,
        exe,
        scenarios,
        out: out_s,
        logs,
        name: format!("refspread-{}", job_name(&plan.name)),
        header,
        written_by,
    })
}

/// What was written, and where the shards go.
fn print_plan(job: &Job, out: &Path, sweep_path: &Path, merge_path: &Path, resumable: usize) {
    let (n, runs) = (job.n, job.runs);
    let (lo, hi) = (runs / n, runs.div_ceil(n));
    println!(
        "slurm: sweep `{}`: {runs} run{} in {n} task{} of {}, {} thread{} each",
        job.plan.name,
        plural(runs),
        plural(n),
        if lo == hi {
            format!("{lo} run{}", plural(lo))
        } else {
            format!("{lo}–{hi} runs")
        },
        job.args.threads_per_task,
        plural(job.args.threads_per_task),
    );
    println!(
        "  {}: job array 1-{n}, task K → {}/shards/K-of-{n}",
        sweep_path.display(),
        out.display()
    );
    println!(
        "  {}: merges the {n} shard{} into {}/runs.parquet",
        merge_path.display(),
        plural(n),
        out.display()
    );
    if resumable > 0 {
        println!(
            "  {resumable} of the {n} shard folders exist already (this sweep): their tasks resume them"
        );
    }
}

/// Submits the array and the dependent merge, and says how to watch them.
fn submit(n: usize, out: &Path, sweep_path: &Path, merge_path: &Path) -> Result<()> {
    let Some(sb) = find_on_path("sbatch") else {
        bail!(
            "--submit: `sbatch` is not on PATH (no Slurm client on this machine): nothing was submitted; the scripts are in {}: submit them from a machine of the cluster with `jid=$(sbatch --parsable {}) && sbatch --dependency=afterok:${{jid%%;*}} {}`",
            out.display(),
            sweep_path.display(),
            merge_path.display()
        );
    };
    let array = sbatch(&sb, &[], sweep_path)?;
    let merge = sbatch(&sb, &[format!("--dependency=afterok:{array}")], merge_path).map_err(|e| {
        anyhow!("{e:#}; the array job {array} is submitted, the merge is not: submit it with `sbatch --dependency=afterok:{array} {}`", merge_path.display())
    })?;
    println!(
        "submitted: array job {array} ({n} task{}), merge job {merge} (starts when every task succeeded)",
        plural(n)
    );
    println!("watch:  squeue -j {array},{merge}");
    println!("after:  sacct -j {array},{merge} --format=JobID,JobName,State,Elapsed,ExitCode   (needs Slurm accounting)");
    println!("logs:   {}/", out.join("logs").display());
    println!("result: {}", out.join("runs.parquet").display());
    println!(
        "a failed task K: `sbatch --array=K {}` (it resumes), then `sbatch --dependency=afterok:<its job id> {}`",
        sweep_path.display(),
        merge_path.display()
    );
    Ok(())
}

pub fn main(args: &SlurmArgs) -> Result<()> {
    // Everything is checked before anything is written.
    let extra = check_args(args)?;
    let files = load_all(&args.scenarios)?;
    let plan = Plan::new(
        args.name.clone().or_else(|| folder_name(&args.scenarios)),
        files,
    )?;
    let (n, runs) = (args.tasks, plan.len());
    if n > runs {
        bail!(
            "--tasks {n}: the sweep `{}` has {runs} run{}: expected at most {runs} tasks (one run each at least); nothing was written",
            plan.name,
            plural(runs)
        );
    }
    let resumable = resumable_shards(&args.out, n, &plan)?;
    let job = job(args, &plan, &extra)?;
    let out = PathBuf::from(&job.out);
    let sweep_path = out.join("sweep.sbatch");
    let merge_path = out.join("merge.sbatch");
    write_bytes_atomic(&sweep_path, job.sweep_script().as_bytes())?;
    write_bytes_atomic(&merge_path, job.merge_script().as_bytes())?;
    print_plan(&job, &out, &sweep_path, &merge_path, resumable);
    if !args.submit {
        println!("submit: jid=$(sbatch --parsable {}) && sbatch --dependency=afterok:${{jid%%;*}} {}   (or add --submit)",
            sh(&path_text(&sweep_path)?), sh(&path_text(&merge_path)?));
        return Ok(());
    }
    submit(n, &out, &sweep_path, &merge_path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_limits() {
        for ok in ["04:00:00", "1-00:00:00", "100:30:00", "00:00:59"] {
            assert!(check_time(ok).is_ok(), "{ok}");
        }
        for bad in [
            "4h",
            "04:00",
            "04:60:00",
            "1-04:00",
            "-04:00:00",
            "a:00:00",
            "",
        ] {
            assert!(check_time(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn extra_lines_and_quoting() {
        assert_eq!(
            extra_line("--account=abc").unwrap(),
            "#SBATCH --account=abc"
        );
        assert_eq!(
            extra_line("#SBATCH   --qos=long").unwrap(),
            "#SBATCH --qos=long"
        );
        assert!(extra_line("account=abc").is_err());
        assert!(extra_line("--a\n--b").is_err());
        assert_eq!(sh("/a/b-c.toml"), "/a/b-c.toml");
        assert_eq!(sh("/a b/it's"), "'/a b/it'\\''s'");
    }
}
