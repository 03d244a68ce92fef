//! Running a sweep: fixed batches ("chunks") of the run list run in parallel, each written as a
//! part file atomically (`parts/runs-<chunk>.parquet`, `parts/timing-<chunk>.parquet`); the
//! final tables concatenate the parts in chunk order, one Parquet row group per chunk. Chunk
//! boundaries never depend on the thread count, so the tables are byte-identical for any
//! thread count, after a resume, and after a shard merge.

use super::progress::Progress;
use super::table::{runs_frame, timing_frame, Row};
use super::{Plan, RunRecord, Runner, METRICS};
use crate::outcome::{Outcome, OutcomeCounts};
use crate::output::{write_atomic, write_bytes_atomic, write_frame_atomic};
use anyhow::{anyhow, bail, Context, Result};
use polars::prelude::*;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use std::cell::Cell;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::time::{Instant, SystemTime, UNIX_EPOCH};

/// Runs per chunk (one part file and one row group each). Changing it changes the bytes of
/// runs.parquet (not its content).
pub const CHUNK: usize = 32;
/// Sweep folder format (in manifest.json and the fingerprint).
pub const FORMAT: &str = "refspread-sweep/1";

/// How to run a sweep.
#[derive(Clone, Debug)]
pub struct SweepOptions {
    /// Output folder.
    pub out: PathBuf,
    /// Worker threads (None: all cores).
    pub threads: Option<usize>,
    /// Skip the chunks an earlier (interrupted) invocation finished.
    pub resume: bool,
    /// Write one trace Parquet per run.
    pub traces: bool,
    /// Run only shard `k` of `n` (1-based): the chunks `c` with `c % n == k - 1`.
    pub shard: Option<(usize, usize)>,
    /// Show progress on stderr.
    pub progress: bool,
    /// Test hook: stop (as if interrupted) after this many chunks were written.
    pub stop_after_chunks: Option<usize>,
    /// The command line, for the manifest.
    pub command_line: Vec<String>,
}

impl SweepOptions {
    pub fn new(out: impl Into<PathBuf>) -> Self {
        SweepOptions {
            out: out.into(),
            threads: None,
            resume: false,
            traces: false,
            shard: None,
            progress: false,
            stop_after_chunks: None,
            command_line: Vec::new(),
        }
    }
}

/// What a sweep invocation did.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepSummary {
    /// Runs of this invocation's slice (all runs, or the shard's).
    pub runs: usize,
    /// Runs executed now.
    pub ran: usize,
    /// Runs skipped (finished by an earlier invocation).
    pub skipped: usize,
    /// Outcomes of the runs executed now.
    pub outcomes: OutcomeCounts,
    /// Whether runs.parquet and timing.parquet were written (false for a shard or an
    /// interrupted invocation).
    pub tables_written: bool,
}

thread_local! {
    static IN_RUN: Cell<bool> = const { Cell::new(false) };
}

/// Whether the current thread is inside a run (for a panic hook that keeps caught run panics
/// quiet).
pub fn in_run() -> bool {
    IN_RUN.with(|c| c.get())
}

fn part(dir: &Path, table: &str, chunk: usize) -> PathBuf {
    dir.join("parts")
        .join(format!("{table}-{chunk:06}.parquet"))
}

fn chunk_done(dir: &Path, chunk: usize) -> bool {
    part(dir, "runs", chunk).is_file() && part(dir, "timing", chunk).is_file()
}

/// Number of chunks of a run list.
pub fn chunk_count(runs: usize) -> usize {
    runs.div_ceil(CHUNK)
}

fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// The resolved scenarios of a plan (for the manifest and the fingerprint).
fn scenarios_json(plan: &Plan) -> Value {
    Value::Array(
        plan.files
            .iter()
            .enumerate()
            .map(|(f, file)| {
                json!({
                    "name": file.raw.name,
                    "file": file.origin,
                    "axes": file.axes,
                    "configs": plan.configs[f],
                    "runs": file.run_count(),
                    "points": file.points,
                })
            })
            .collect(),
    )
}

/// A fingerprint of the run list (resolved scenarios, order, format; not file paths): resume
/// and merge refuse parts of another sweep.
pub fn fingerprint(plan: &Plan) -> String {
    let mut s = scenarios_json(plan);
    if let Value::Array(a) = &mut s {
        for f in a.iter_mut() {
            f.as_object_mut().map(|o| o.remove("file"));
        }
    }
    let v = json!({ "format": FORMAT, "chunk": CHUNK, "runs": plan.len(), "axis_columns": plan.axis_columns, "scenarios": s });
    format!("{:016x}", fnv1a(v.to_string().as_bytes()))
}

/// UTC time as RFC 3339.
pub fn now_utc() -> String {
    let d = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap_or_default();
    let secs = d.as_secs() as i64;
    let (days, rem) = (secs.div_euclid(86400), secs.rem_euclid(86400));
    // civil from days (H. Hinnant)
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + (month <= 2) as i64;
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

/// Git revision of the source tree this binary was built from (`unknown` without git), with
/// `-dirty` when tracked files differ from it.
pub fn git_revision() -> String {
    let dir = env!("CARGO_MANIFEST_DIR");
    let rev = std::process::Command::new("git")
        .args(["-C", dir, "rev-parse", "HEAD"])
        .output();
    match rev {
        Ok(o) if o.status.success() => {
            let mut r = String::from_utf8_lossy(&o.stdout).trim().to_string();
            let clean = std::process::Command::new("git")
                .args(["-C", dir, "diff", "--quiet", "HEAD"])
                .status()
                .map(|s| s.success())
                .unwrap_or(true);
            if !clean {
                r.push_str("-dirty");
            }
            r
        }
        _ => "unknown".into(),
    }
}

/// Where a sweep folder stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SweepStatus {
    Running,
    /// Every run of the sweep is in runs.parquet.
    Complete,
    /// This shard's chunks are done; `merge` combines the shards.
    ShardComplete,
    Interrupted,
}

/// Which shard of a sweep a folder holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ShardInfo {
    pub index: usize,
    pub count: usize,
}

/// One shard folder a merged sweep came from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MergedFrom {
    pub folder: String,
    pub shard: Option<ShardInfo>,
    pub threads: Option<usize>,
    pub git_revision: String,
    pub start_time: String,
    pub end_time: Option<String>,
}

/// `manifest.json` of a sweep folder.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub format: String,
    pub sweep: String,
    pub status: SweepStatus,
    pub crate_version: String,
    pub git_revision: String,
    /// Worker threads (None for a merged sweep).
    pub threads: Option<usize>,
    pub start_time: String,
    pub end_time: Option<String>,
    pub command_line: Vec<String>,
    /// [`fingerprint`] of the run list: resume and merge refuse another sweep's parts.
    pub fingerprint: String,
    pub runs: usize,
    pub chunk_size: usize,
    pub chunks: usize,
    pub shard: Option<ShardInfo>,
    pub axis_columns: Vec<String>,
    pub metrics: Vec<String>,
    pub traces: bool,
    /// The resolved scenarios: file, axes, configurations, run count and every point.
    pub scenarios: Value,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub merged_from: Option<Vec<MergedFrom>>,
}

/// The manifest of a folder, if it has one.
pub fn read_manifest(dir: &Path) -> Result<Option<Manifest>> {
    let p = dir.join("manifest.json");
    if !p.is_file() {
        return Ok(None);
    }
    let text =
        std::fs::read_to_string(&p).with_context(|| format!("cannot read {}", p.display()))?;
    Ok(Some(serde_json::from_str(&text).with_context(|| {
        format!("{}: not a sweep manifest", p.display())
    })?))
}

fn write_manifest(dir: &Path, m: &Manifest) -> Result<()> {
    let text = serde_json::to_string_pretty(m)? + "\n";
    write_bytes_atomic(&dir.join("manifest.json"), text.as_bytes())
}

fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        s.to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "panic with a non-string payload".into()
    }
}

/// Run one spec, catching errors and panics; write its trace if asked.
fn execute(plan: &Plan, runner: &dyn Runner, i: usize, traces: Option<&Path>) -> Row {
    let start = Instant::now();
    IN_RUN.with(|c| c.set(true));
    let res = catch_unwind(AssertUnwindSafe(|| {
        let spec = plan.spec(i)?;
        runner.run(&spec, traces.is_some())
    }));
    IN_RUN.with(|c| c.set(false));
    let wall_ms = start.elapsed().as_secs_f64() * 1e3;
    let mut row = Row {
        run_index: i,
        outcome: Outcome::Error,
        error: None,
        metrics: [None; METRICS.len()],
        qp_failures: 0,
        qp_max_iterations: 0,
        wall_ms,
        qp_solve_us_median: f64::NAN,
        qp_solve_us_max: f64::NAN,
    };
    let rec: RunRecord = match res {
        Ok(Ok(r)) => r,
        Ok(Err(e)) => {
            row.error = Some(format!("{e:#}"));
            return row;
        }
        Err(p) => {
            row.outcome = Outcome::Panicked;
            row.error = Some(panic_message(p.as_ref()));
            return row;
        }
    };
    row.outcome = rec.outcome;
    row.qp_failures = rec.qp_failures;
    row.qp_max_iterations = rec.qp_max_iterations;
    row.qp_solve_us_median = rec.qp_solve_us_median;
    row.qp_solve_us_max = rec.qp_solve_us_max;
    row.metrics = rec.metrics.values().map(|x| (!x.is_nan()).then_some(x));
    if let (Some(dir), Some(mut t)) = (traces, rec.trace) {
        let p = dir.join(format!("run-{i:06}.parquet"));
        if let Err(e) = write_frame_atomic(&mut t, &p) {
            row.error = Some(format!("trace not written: {e:#}"));
        }
    }
    row
}

fn write_part(dir: &Path, table: &str, chunk: usize, mut df: DataFrame) -> Result<()> {
    write_atomic(&part(dir, table, chunk), |f, tmp| {
        parquet_writer(f)
            .finish(&mut df)
            .map_err(|e| anyhow!("cannot write {}: {e}", tmp.display()))?;
        Ok(())
    })
}

fn parquet_writer<W: std::io::Write>(w: W) -> ParquetWriter<W> {
    ParquetWriter::new(w)
        .with_compression(ParquetCompression::Zstd(None))
        .set_parallel(false)
}

fn read_part(p: &Path) -> Result<DataFrame> {
    let f = std::fs::File::open(p).with_context(|| format!("cannot open {}", p.display()))?;
    let mut df = ParquetReader::new(f)
        .finish()
        .map_err(|e| anyhow!("cannot read {}: {e}", p.display()))?;
    df.rechunk_mut();
    Ok(df)
}

/// Concatenate the parts (chunk `c` from `sources[c]`) into `<out>/<table>.parquet`, one row
/// group per chunk, streaming (one chunk in memory at a time).
fn assemble(table: &str, sources: &[PathBuf], out: &Path) -> Result<()> {
    let path = out.join(format!("{table}.parquet"));
    write_atomic(&path, |f, tmp| {
        let mut writer: Option<polars::io::parquet::write::BatchedWriter<std::fs::File>> = None;
        let mut f = Some(f);
        for (c, dir) in sources.iter().enumerate() {
            let df = read_part(&part(dir, table, c))?;
            if writer.is_none() {
                let w = parquet_writer(f.take().expect("file"))
                    .batched(df.schema())
                    .map_err(|e| anyhow!("{}: {e}", tmp.display()))?;
                writer = Some(w);
            }
            writer
                .as_mut()
                .expect("writer")
                .write_batch(&df)
                .map_err(|e| anyhow!("{}: {e}", tmp.display()))?;
        }
        match writer {
            Some(w) => {
                w.finish().map_err(|e| anyhow!("{}: {e}", tmp.display()))?;
                Ok(())
            }
            None => bail!("no parts to assemble into {}", path.display()),
        }
    })
}

/// Removes an earlier sweep's parts, traces and tables from a folder (a fresh start).
fn clear_outputs(out: &Path) -> Result<()> {
    for d in ["parts", "traces"] {
        let p = out.join(d);
        if p.exists() {
            std::fs::remove_dir_all(&p).with_context(|| format!("cannot clear {}", p.display()))?;
        }
    }
    for f in ["runs.parquet", "timing.parquet"] {
        let _ = std::fs::remove_file(out.join(f));
    }
    Ok(())
}

fn clean_tmp(dir: &Path) {
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            let n = e.file_name().to_string_lossy().to_string();
            if n.starts_with('.') && n.contains(".tmp-") {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

/// The chunks of this invocation: all, or those of `--shard k/n`.
fn my_chunks(nchunks: usize, shard: Option<(usize, usize)>) -> Result<Vec<usize>> {
    Ok(match shard {
        Some((k, n)) if n == 0 || k == 0 || k > n => {
            bail!("--shard {k}/{n}: expected K/N with 1 <= K <= N")
        }
        Some((k, n)) => (0..nchunks).filter(|c| c % n == k - 1).collect(),
        None => (0..nchunks).collect(),
    })
}

/// Makes the output folder ready: resume checks it holds this sweep, a fresh start clears our
/// own files; leftover temporary files go. Returns the earlier manifest (if any).
fn prepare_folder(opts: &SweepOptions, fp: &str) -> Result<Option<Manifest>> {
    let out = &opts.out;
    let previous = read_manifest(out)?;
    if opts.resume {
        if let Some(m) = previous.as_ref().filter(|m| m.fingerprint != fp) {
            bail!(
                "{}: holds a different sweep (fingerprint {} ≠ {fp}): expected the same scenario files; use another --out or run without --resume",
                out.display(),
                m.fingerprint
            );
        }
    } else if previous.is_some() || out.join("parts").exists() {
        clear_outputs(out)?;
    }
    std::fs::create_dir_all(out.join("parts"))
        .with_context(|| format!("cannot create {}", out.display()))?;
    clean_tmp(out);
    clean_tmp(&out.join("parts"));
    if opts.traces {
        let t = out.join("traces");
        std::fs::create_dir_all(&t).with_context(|| format!("cannot create {}", t.display()))?;
        clean_tmp(&t);
    }
    Ok(previous)
}

impl Manifest {
    /// The manifest of a sweep that starts now (or resumes, keeping its start time).
    fn start(
        plan: &Plan,
        opts: &SweepOptions,
        threads: usize,
        fingerprint: String,
        previous: Option<Manifest>,
    ) -> Self {
        let start_time = previous
            .filter(|_| opts.resume)
            .map(|m| m.start_time)
            .unwrap_or_else(now_utc);
        Manifest {
            format: FORMAT.into(),
            sweep: plan.name.clone(),
            status: SweepStatus::Running,
            crate_version: env!("CARGO_PKG_VERSION").into(),
            git_revision: git_revision(),
            threads: Some(threads),
            start_time,
            end_time: None,
            command_line: opts.command_line.clone(),
            fingerprint,
            runs: plan.len(),
            chunk_size: CHUNK,
            chunks: chunk_count(plan.len()),
            shard: opts.shard.map(|(index, count)| ShardInfo { index, count }),
            axis_columns: plan.axis_columns.clone(),
            metrics: METRICS.iter().map(|m| m.to_string()).collect(),
            traces: opts.traces,
            scenarios: scenarios_json(plan),
            merged_from: None,
        }
    }
}

/// The runs of chunk `c`.
fn run_range(plan: &Plan, c: usize) -> std::ops::Range<usize> {
    c * CHUNK..((c + 1) * CHUNK).min(plan.len())
}

/// What the windows of an invocation did.
#[derive(Default)]
struct Executed {
    ran: usize,
    outcomes: OutcomeCounts,
    interrupted: bool,
}

/// Hands the heap's free pages back to the operating system (glibc's `malloc_trim`; a no-op
/// elsewhere). The workers' allocator arenas otherwise keep the pages a window's runs freed
/// when a long-lived allocation (a setup calibrated mid-sweep) sits above them, and the
/// resident size creeps up with the run count although the live heap does not (heaptrack on
/// the robustness map: the live heap is flat between setups).
fn release_free_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        extern "C" {
            fn malloc_trim(pad: usize) -> i32;
        }
        // SAFETY: malloc_trim only returns unused pages of the allocator's own arenas.
        unsafe {
            malloc_trim(0);
        }
    }
}

/// Runs the chunks `todo` in parallel windows, writing each chunk's parts as its window ends.
fn execute_chunks(
    plan: &Plan,
    runner: &dyn Runner,
    opts: &SweepOptions,
    todo: &[usize],
    threads: usize,
    progress: &Progress,
) -> Result<Executed> {
    let out = &opts.out;
    let traces = opts.traces.then(|| out.join("traces"));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("cannot start the worker threads")?;
    // Chunks per parallel window: the workers meet at the end of each window (its parts are
    // written then), so a window of one chunk left a thread idle until the slowest of its 32
    // runs finished, four times in a 116-run sweep. About 64 runs per thread per window keeps
    // that tail small; an interruption loses at most the window in progress (it resumes).
    let window = (64 * threads).div_ceil(CHUNK).max(1);
    let mut done = Executed::default();
    let mut written = 0;
    for w in todo.chunks(window) {
        let idx: Vec<usize> = w.iter().flat_map(|&c| run_range(plan, c)).collect();
        let rows: Vec<Row> = pool.install(|| {
            idx.par_iter()
                .map(|&i| {
                    let r = execute(plan, runner, i, traces.as_deref());
                    progress.tick(r.outcome);
                    r
                })
                .collect()
        });
        let mut off = 0;
        for &c in w {
            let rs = &rows[off..off + run_range(plan, c).len()];
            off += rs.len();
            done.ran += rs.len();
            rs.iter().for_each(|r| done.outcomes.add(r.outcome));
            write_part(out, "timing", c, timing_frame(plan, rs)?)?;
            write_part(out, "runs", c, runs_frame(plan, rs)?)?;
            written += 1;
            if opts.stop_after_chunks.is_some_and(|k| written >= k) {
                done.interrupted = true;
                return Ok(done);
            }
        }
        drop(rows);
        release_free_memory();
    }
    Ok(done)
}

/// Run a sweep (or one shard of it) into `opts.out`.
pub fn run_sweep(plan: &Plan, runner: &dyn Runner, opts: &SweepOptions) -> Result<SweepSummary> {
    let out = &opts.out;
    let nchunks = chunk_count(plan.len());
    let mine = my_chunks(nchunks, opts.shard)?;
    let threads = opts
        .threads
        .unwrap_or_else(|| {
            std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(1)
        })
        .max(1);
    let fp = fingerprint(plan);
    let previous = prepare_folder(opts, &fp)?;
    let mut manifest = Manifest::start(plan, opts, threads, fp, previous);
    write_manifest(out, &manifest)?;

    let todo: Vec<usize> = mine
        .iter()
        .copied()
        .filter(|&c| !(opts.resume && chunk_done(out, c)))
        .collect();
    let total: usize = mine.iter().map(|&c| run_range(plan, c).len()).sum();
    let skipped = total
        - todo
            .iter()
            .map(|&c| run_range(plan, c).len())
            .sum::<usize>();
    let progress = Progress::new(
        opts.progress,
        &format!("sweep {}", plan.name),
        total,
        skipped,
    );
    let done = execute_chunks(plan, runner, opts, &todo, threads, &progress)?;
    progress.finish();
    let all_done = (0..nchunks).all(|c| chunk_done(out, c));
    let mine_done = mine.iter().all(|&c| chunk_done(out, c));
    manifest.status = if all_done {
        let sources = vec![out.clone(); nchunks];
        assemble("runs", &sources, out)?;
        assemble("timing", &sources, out)?;
        SweepStatus::Complete
    } else if mine_done && !done.interrupted {
        SweepStatus::ShardComplete
    } else {
        SweepStatus::Interrupted
    };
    manifest.end_time = Some(now_utc());
    write_manifest(out, &manifest)?;
    Ok(SweepSummary {
        runs: total,
        ran: done.ran,
        skipped,
        outcomes: done.outcomes,
        tables_written: all_done,
    })
}

/// The manifests of shard folders, checked to belong to one sweep.
fn shard_manifests(parts: &[PathBuf]) -> Result<Vec<Manifest>> {
    if parts.is_empty() {
        bail!("merge: expected at least one shard folder");
    }
    let mut manifests: Vec<Manifest> = Vec::new();
    for p in parts {
        let m = read_manifest(p)?.ok_or_else(|| {
            anyhow!(
                "{}: no manifest.json: expected a sweep or shard folder",
                p.display()
            )
        })?;
        if let Some(first) = manifests.first().filter(|f| f.fingerprint != m.fingerprint) {
            bail!(
                "{}: belongs to another sweep (fingerprint {} ≠ {} of {}): expected shards of one sweep",
                p.display(),
                m.fingerprint,
                first.fingerprint,
                parts[0].display()
            );
        }
        manifests.push(m);
    }
    Ok(manifests)
}

/// For every chunk the folder that has it finished.
fn chunk_sources(parts: &[PathBuf], nchunks: usize) -> Result<Vec<PathBuf>> {
    let mut sources = Vec::with_capacity(nchunks);
    let mut missing = Vec::new();
    for c in 0..nchunks {
        match parts.iter().find(|p| chunk_done(p, c)) {
            Some(p) => sources.push(p.clone()),
            None => missing.push(c),
        }
    }
    if !missing.is_empty() {
        let show: Vec<String> = missing.iter().take(10).map(|c| c.to_string()).collect();
        bail!(
            "merge: {} of {nchunks} chunks are in none of the given folders (chunks {}{}): expected every shard, finished (resume unfinished shards with --resume)",
            missing.len(),
            show.join(", "),
            if missing.len() > 10 { ", …" } else { "" }
        );
    }
    Ok(sources)
}

/// Copies the shards' traces into `out/traces` (the first copy of a run wins).
fn copy_traces(parts: &[PathBuf], out: &Path) -> Result<()> {
    for p in parts {
        let t = p.join("traces");
        if !t.is_dir() || p == out {
            continue;
        }
        let dst = out.join("traces");
        std::fs::create_dir_all(&dst)?;
        for e in std::fs::read_dir(&t)?.flatten() {
            let n = e.file_name();
            if !n.to_string_lossy().starts_with('.') && !dst.join(&n).exists() {
                std::fs::copy(e.path(), dst.join(&n))
                    .with_context(|| format!("cannot copy {}", e.path().display()))?;
            }
        }
    }
    Ok(())
}

/// Combine the parts of shard folders into the tables a single-machine sweep writes.
/// Nothing is written unless the parts belong to one sweep and cover every chunk.
pub fn merge(parts: &[PathBuf], out: &Path) -> Result<()> {
    let manifests = shard_manifests(parts)?;
    let sources = chunk_sources(parts, manifests[0].chunks)?;
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    assemble("runs", &sources, out)?;
    assemble("timing", &sources, out)?;
    copy_traces(parts, out)?;
    let mut m = manifests[0].clone();
    m.status = SweepStatus::Complete;
    m.shard = None;
    m.merged_from = Some(
        parts
            .iter()
            .zip(&manifests)
            .map(|(p, mm)| MergedFrom {
                folder: p.display().to_string(),
                shard: mm.shard,
                threads: mm.threads,
                git_revision: mm.git_revision.clone(),
                start_time: mm.start_time.clone(),
                end_time: mm.end_time.clone(),
            })
            .collect(),
    );
    m.threads = None;
    m.end_time = Some(now_utc());
    write_manifest(out, &m)
}
