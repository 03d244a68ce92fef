//! Running a sweep: fixed batches ("chunks") of the run list run in parallel, each written as a
//! part file atomically (`parts/runs-<chunk>.parquet`, `parts/timing-<chunk>.parquet`); the
//! final tables concatenate the parts in chunk order, one Parquet row group per
//! [`ROW_GROUP_CHUNKS`] chunks. Chunk
//! boundaries never depend on the thread count, so the tables are byte-identical for any
//! thread count, after a resume, and after a shard merge.
//!
//! A shard (`--shard K/N`) takes a contiguous range of runs ([`shard_runs`]); where its range
//! cuts a chunk, it writes that chunk's [`Piece`] (`parts/runs-<chunk>-<first>-<end>.parquet`),
//! and the merge concatenates a chunk's pieces in its row group.

use super::progress::Progress;
use super::table::{runs_frame, timing_frame, Row};
use super::{Plan, RunRecord, Runner, METRICS};
use crate::outcome::{Outcome, OutcomeCounts};
use crate::output::{write_atomic, write_bytes_atomic, write_frame_atomic};
use crate::polars::prelude::*;
use anyhow::{anyhow, bail, Context, Result};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use std::cell::Cell;
use std::collections::HashMap;
use std::ops::Range;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::time::{Instant, SystemTime, UNIX_EPOCH};

/// Runs per chunk (one part file each). Changing it changes the bytes of runs.parquet (not its
/// content).
pub const CHUNK: usize = 32;
/// Chunks per row group of the final tables (4 096 runs). polars' Parquet writer keeps every
/// column chunk's page specifications until the footer (≈ 2.4 kB per column and row group), so
/// one row group per 32-run chunk made the assembly of the 10 080-run robustness map grow the
/// resident size from 86 to 137 MB (≈ 5 kB per run); per 4 096 runs that is ≈ 40 B per run.
pub const ROW_GROUP_CHUNKS: usize = 128;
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
    /// Run only shard `k` of `n` (1-based): the contiguous runs [`shard_runs`]`(runs, k, n)`.
    /// A shard writes parts only (never the tables), even if it holds every run.
    pub shard: Option<(usize, usize)>,
    /// Show progress on stderr.
    pub progress: bool,
    /// Test hook: stop (as if interrupted) after this many parts (chunks or pieces) were
    /// written.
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
    /// The runs of the shard (None: not a shard).
    pub shard_runs: Option<Range<usize>>,
    /// The status written to manifest.json.
    pub status: SweepStatus,
}

thread_local! {
    static IN_RUN: Cell<bool> = const { Cell::new(false) };
}

/// Whether the current thread is inside a run (for a panic hook that keeps caught run panics
/// quiet).
pub fn in_run() -> bool {
    IN_RUN.with(|c| c.get())
}

/// The runs of one chunk that one part file holds: the whole chunk, or (in a shard whose range
/// cuts the chunk) a piece of it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Piece {
    pub chunk: usize,
    pub runs: Range<usize>,
}

impl Piece {
    /// The whole chunk `c` of a run list of `total` runs.
    pub fn whole(c: usize, total: usize) -> Piece {
        Piece {
            chunk: c,
            runs: chunk_runs(c, total),
        }
    }

    /// Part file name: `<table>-<chunk>.parquet` for a whole chunk (as before shards were
    /// run-level), `<table>-<chunk>-<first run>-<end run, exclusive>.parquet` for a piece.
    fn file_name(&self, table: &str, total: usize) -> String {
        if self.runs == chunk_runs(self.chunk, total) {
            format!("{table}-{:06}.parquet", self.chunk)
        } else {
            format!(
                "{table}-{:06}-{:06}-{:06}.parquet",
                self.chunk, self.runs.start, self.runs.end
            )
        }
    }

    /// The piece a part file name stands for (None: not a part file of a `total`-run sweep).
    fn parse(name: &str, table: &str, total: usize) -> Option<Piece> {
        let stem = name.strip_prefix(table)?.strip_prefix('-')?;
        let stem = stem.strip_suffix(".parquet")?;
        let nums: Vec<usize> = stem
            .split('-')
            .map(|x| x.parse().ok())
            .collect::<Option<_>>()?;
        let p = match nums[..] {
            [c] => Piece::whole(c, total),
            [c, a, b] => Piece {
                chunk: c,
                runs: a..b,
            },
            _ => return None,
        };
        let whole = chunk_runs(p.chunk, total);
        (p.chunk < chunk_count(total)
            && p.runs.start < p.runs.end
            && whole.start <= p.runs.start
            && p.runs.end <= whole.end)
            .then_some(p)
    }
}

fn part(dir: &Path, table: &str, piece: &Piece, total: usize) -> PathBuf {
    dir.join("parts").join(piece.file_name(table, total))
}

/// A part is done when both its tables are written (timing first, then runs).
fn piece_done(dir: &Path, piece: &Piece, total: usize) -> bool {
    part(dir, "runs", piece, total).is_file() && part(dir, "timing", piece, total).is_file()
}

/// Number of chunks of a run list.
pub fn chunk_count(runs: usize) -> usize {
    runs.div_ceil(CHUNK)
}

/// The runs of chunk `c` of a `total`-run list.
fn chunk_runs(c: usize, total: usize) -> Range<usize> {
    (c * CHUNK).min(total)..((c + 1) * CHUNK).min(total)
}

/// The runs of shard `k` of `n` (1-based) of a `total`-run list: the contiguous range
/// `⌊(k−1)·total/n⌋ .. ⌊k·total/n⌋`, so shard sizes differ by at most one run. `n` may not
/// exceed `total` (every shard has at least one run).
pub fn shard_runs(total: usize, k: usize, n: usize) -> Result<Range<usize>> {
    if n == 0 || k == 0 || k > n {
        bail!("--shard {k}/{n}: expected K/N with 1 <= K <= N");
    }
    if n > total {
        bail!(
            "--shard {k}/{n}: the sweep has {total} run{}: expected N <= {total} (every shard at least one run)",
            if total == 1 { "" } else { "s" }
        );
    }
    let at = |i: usize| (i as u128 * total as u128 / n as u128) as usize;
    Ok(at(k - 1)..at(k))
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
    /// Its runs `[first, end)` (absent in folders written before shards were run-level).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub runs: Option<(usize, usize)>,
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
        super::frontier::run_item(runner, &spec, traces.is_some())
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
        frontier: None,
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
    row.error = rec.note;
    row.qp_failures = rec.qp_failures;
    row.qp_max_iterations = rec.qp_max_iterations;
    row.qp_solve_us_median = rec.qp_solve_us_median;
    row.qp_solve_us_max = rec.qp_solve_us_max;
    row.metrics = rec.metrics.values().map(|x| (!x.is_nan()).then_some(x));
    row.frontier = rec.frontier;
    if let (Some(dir), Some(mut t)) = (traces, rec.trace) {
        let p = dir.join(format!("run-{i:06}.parquet"));
        if let Err(e) = write_frame_atomic(&mut t, &p) {
            row.error = Some(format!("trace not written: {e:#}"));
        }
    }
    row
}

fn write_part(path: &Path, mut df: DataFrame) -> Result<()> {
    write_atomic(path, |f, tmp| {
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

/// The parts of one chunk, in run order, each with the folder it is in.
type ChunkSource = Vec<(PathBuf, Piece)>;

/// Concatenate the parts (chunk `c` from the pieces `sources[c]`, which tile it) into
/// `<out>/<table>.parquet`, one row group per [`ROW_GROUP_CHUNKS`] chunks, streaming (one row
/// group in memory at a time).
fn assemble(table: &str, sources: &[ChunkSource], total: usize, out: &Path) -> Result<()> {
    let path = out.join(format!("{table}.parquet"));
    write_atomic(&path, |f, tmp| {
        let mut writer: Option<crate::polars::io::parquet::write::BatchedWriter<std::fs::File>> =
            None;
        let mut f = Some(f);
        for group in sources.chunks(ROW_GROUP_CHUNKS) {
            let mut df: Option<DataFrame> = None;
            for (dir, p) in group.iter().flatten() {
                let d = read_part(&part(dir, table, p, total))?;
                match df.as_mut() {
                    None => df = Some(d),
                    Some(acc) => {
                        acc.vstack_mut(&d).map_err(|e| {
                            anyhow!("{}: {e}", part(dir, table, p, total).display())
                        })?;
                    }
                }
            }
            let mut df = df.ok_or_else(|| anyhow!("a chunk without parts"))?;
            df.rechunk_mut();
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
    for f in ["runs.parquet", "timing.parquet", "frontier.parquet"] {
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

/// The parts of this invocation: every chunk, or the chunks and pieces of `--shard k/n`'s runs.
fn my_pieces(total: usize, shard: Option<(usize, usize)>) -> Result<Vec<Piece>> {
    let runs = match shard {
        Some((k, n)) => shard_runs(total, k, n)?,
        None => 0..total,
    };
    if runs.is_empty() {
        return Ok(Vec::new());
    }
    Ok((runs.start / CHUNK..runs.end.div_ceil(CHUNK))
        .map(|c| {
            let whole = chunk_runs(c, total);
            Piece {
                chunk: c,
                runs: whole.start.max(runs.start)..whole.end.min(runs.end),
            }
        })
        .collect())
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
        if let Some(m) = previous.as_ref() {
            let before = m.shard.map(|s| (s.index, s.count));
            if before != opts.shard {
                let says = |s: Option<(usize, usize)>| match s {
                    Some((k, n)) => format!("shard {k}/{n}"),
                    None => "the whole sweep".into(),
                };
                bail!(
                    "{}: holds {} of this sweep, not {}: expected the same --shard as before; use another --out or run without --resume",
                    out.display(),
                    says(before),
                    says(opts.shard)
                );
            }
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
            shard: opts.shard.map(|(index, count)| ShardInfo {
                index,
                count,
                runs: shard_runs(plan.len(), index, count)
                    .ok()
                    .map(|r| (r.start, r.end)),
            }),
            axis_columns: plan.axis_columns.clone(),
            metrics: METRICS.iter().map(|m| m.to_string()).collect(),
            traces: opts.traces,
            scenarios: scenarios_json(plan),
            merged_from: None,
        }
    }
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

/// Runs the parts `todo` in parallel windows, writing each part as its window ends.
fn execute_chunks(
    plan: &Plan,
    runner: &dyn Runner,
    opts: &SweepOptions,
    todo: &[Piece],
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
        let idx: Vec<usize> = w.iter().flat_map(|p| p.runs.clone()).collect();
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
        for p in w {
            let rs = &rows[off..off + p.runs.len()];
            off += rs.len();
            done.ran += rs.len();
            rs.iter().for_each(|r| done.outcomes.add(r.outcome));
            let total = plan.len();
            write_part(&part(out, "timing", p, total), timing_frame(plan, rs)?)?;
            write_part(&part(out, "runs", p, total), runs_frame(plan, rs)?)?;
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
    let nruns = plan.len();
    let mine = my_pieces(nruns, opts.shard)?;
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

    let todo: Vec<Piece> = mine
        .iter()
        .filter(|p| !(opts.resume && piece_done(out, p, nruns)))
        .cloned()
        .collect();
    let total: usize = mine.iter().map(|p| p.runs.len()).sum();
    let skipped = total - todo.iter().map(|p| p.runs.len()).sum::<usize>();
    let progress = Progress::new(
        opts.progress,
        &format!("sweep {}", plan.name),
        total,
        skipped,
    );
    let done = execute_chunks(plan, runner, opts, &todo, threads, &progress)?;
    progress.finish();
    let mine_done = !done.interrupted && mine.iter().all(|p| piece_done(out, p, nruns));
    // A shard never writes the tables, even one that holds every run: `merge` does.
    let tables = opts.shard.is_none() && mine_done;
    manifest.status = if tables {
        let sources: Vec<ChunkSource> = mine
            .iter()
            .map(|p| vec![(out.clone(), p.clone())])
            .collect();
        assemble("runs", &sources, nruns, out)?;
        assemble("timing", &sources, nruns, out)?;
        super::frontier::write_table(out)?;
        SweepStatus::Complete
    } else if mine_done {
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
        tables_written: tables,
        shard_runs: opts
            .shard
            .map(|(k, n)| shard_runs(nruns, k, n))
            .transpose()?,
        status: manifest.status,
    })
}

/// The manifests of shard folders, checked to belong to one sweep.
fn shard_manifests(parts: &[PathBuf]) -> Result<Vec<Manifest>> {
    if parts.is_empty() {
        bail!("merge: expected at least one shard folder");
    }
    let mut manifests: Vec<Manifest> = Vec::new();
    for p in parts {
        if !p.is_dir() {
            bail!(
                "merge: {}: no such folder: expected a shard folder written by `sweep --shard K/N` (did its task run?); nothing was written",
                p.display()
            );
        }
        let m = read_manifest(p)?.ok_or_else(|| {
            anyhow!(
                "merge: {}: no manifest.json: expected a sweep or shard folder; nothing was written",
                p.display()
            )
        })?;
        if let Some(first) = manifests.first().filter(|f| f.fingerprint != m.fingerprint) {
            bail!(
                "merge: {}: belongs to another sweep (fingerprint {} ≠ {} of {}): expected shards of one sweep; nothing was written",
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

/// The finished parts of a folder, by chunk.
fn finished_pieces(dir: &Path, total: usize) -> Result<Vec<Piece>> {
    let pd = dir.join("parts");
    let mut v = Vec::new();
    if !pd.is_dir() {
        return Ok(v);
    }
    for e in std::fs::read_dir(&pd).with_context(|| format!("cannot read {}", pd.display()))? {
        let name = e?.file_name().to_string_lossy().to_string();
        if let Some(p) = Piece::parse(&name, "runs", total) {
            if piece_done(dir, &p, total) {
                v.push(p);
            }
        }
    }
    v.sort_by_key(|p| (p.runs.start, p.runs.end));
    Ok(v)
}

/// Pieces (with their folder) that tile `want` exactly, in run order, if any do.
fn tile(want: &Range<usize>, have: &[(usize, Piece)]) -> Option<Vec<(usize, Piece)>> {
    // from[pos]: the piece that reaches `pos` from an earlier reachable position
    let mut from: HashMap<usize, Option<&(usize, Piece)>> = HashMap::new();
    from.insert(want.start, None);
    for pos in want.clone() {
        if !from.contains_key(&pos) {
            continue;
        }
        for h in have.iter().filter(|h| h.1.runs.start == pos) {
            from.entry(h.1.runs.end).or_insert(Some(h));
        }
    }
    let mut pos = want.end;
    let mut out = Vec::new();
    while pos != want.start {
        let h = (*from.get(&pos)?)?;
        out.push(h.clone());
        pos = h.1.runs.start;
    }
    out.reverse();
    Some(out)
}

/// `run 3` / `runs 3–5` (end exclusive), for messages.
pub fn span(r: &Range<usize>) -> String {
    match r.len() {
        0 => "no runs".into(),
        1 => format!("run {}", r.start),
        _ => format!("runs {}–{}", r.start, r.end - 1),
    }
}

/// `a–b` ranges of a sorted run list, for messages.
fn ranges_text(runs: &[usize]) -> String {
    let mut parts: Vec<String> = Vec::new();
    let mut i = 0;
    while i < runs.len() && parts.len() < 8 {
        let mut j = i;
        while j + 1 < runs.len() && runs[j + 1] == runs[j] + 1 {
            j += 1;
        }
        parts.push(if i == j {
            runs[i].to_string()
        } else {
            format!("{}–{}", runs[i], runs[j])
        });
        i = j + 1;
    }
    if i < runs.len() {
        parts.push("…".into());
    }
    parts.join(", ")
}

/// Which shards should have held the `missing` runs, with their folders' state, for the
/// merge's error.
fn missing_shards(parts: &[PathBuf], manifests: &[Manifest], missing: &[usize]) -> Vec<String> {
    let total = manifests[0].runs;
    let counts: Vec<Option<usize>> = manifests.iter().map(|m| m.shard.map(|s| s.count)).collect();
    let Some(Some(n)) = counts.first().copied() else {
        return Vec::new();
    };
    if counts.iter().any(|c| *c != Some(n))
        || manifests
            .iter()
            .any(|m| m.shard.is_some_and(|s| s.runs.is_none()))
    {
        return Vec::new();
    }
    let mut notes = Vec::new();
    for k in 1..=n {
        let Ok(r) = shard_runs(total, k, n) else {
            continue;
        };
        if !missing.iter().any(|i| r.contains(i)) {
            continue;
        }
        let given = manifests
            .iter()
            .position(|m| m.shard.is_some_and(|s| s.index == k));
        notes.push(match given {
            Some(g) => format!(
                "shard {k}/{n} ({}) in {} is `{}`: resume it (its command with --resume)",
                span(&r),
                parts[g].display(),
                serde_json::to_value(manifests[g].status)
                    .ok()
                    .and_then(|v| v.as_str().map(String::from))
                    .unwrap_or_default()
            ),
            None => format!(
                "shard {k}/{n} ({}): none of the given folders holds it",
                span(&r)
            ),
        });
    }
    notes
}

/// For every chunk the finished pieces (and their folders) that make it up.
fn chunk_sources(parts: &[PathBuf], manifests: &[Manifest]) -> Result<Vec<ChunkSource>> {
    let total = manifests[0].runs;
    let nchunks = chunk_count(total);
    let mut by_chunk: HashMap<usize, Vec<(usize, Piece)>> = HashMap::new();
    for (f, p) in parts.iter().enumerate() {
        for piece in finished_pieces(p, total)? {
            by_chunk.entry(piece.chunk).or_default().push((f, piece));
        }
    }
    let mut sources = Vec::with_capacity(nchunks);
    let mut missing = Vec::new();
    let mut untiled = Vec::new();
    for c in 0..nchunks {
        let want = chunk_runs(c, total);
        let have = by_chunk.remove(&c).unwrap_or_default();
        match tile(&want, &have) {
            Some(t) => sources.push(t.into_iter().map(|(f, p)| (parts[f].clone(), p)).collect()),
            None => {
                let before = missing.len();
                missing.extend(want.filter(|i| !have.iter().any(|h| h.1.runs.contains(i))));
                if missing.len() == before {
                    untiled.push(c);
                }
            }
        }
    }
    if !missing.is_empty() {
        let notes = missing_shards(parts, manifests, &missing);
        bail!(
            "merge: {} of {total} runs are in none of the given folders ({} {}): expected every shard, finished{}; nothing was written",
            missing.len(),
            if missing.len() == 1 { "run" } else { "runs" },
            ranges_text(&missing),
            if notes.is_empty() {
                String::new()
            } else {
                format!(" — {}", notes.join("; "))
            }
        );
    }
    if !untiled.is_empty() {
        bail!(
            "merge: the parts of chunk{} {} overlap without fitting together: expected shards of one --shard count; nothing was written",
            if untiled.len() == 1 { "" } else { "s" },
            ranges_text(&untiled)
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
                let tmp = dst.join(format!(".{}.tmp-merge", n.to_string_lossy()));
                std::fs::copy(e.path(), &tmp)
                    .with_context(|| format!("cannot copy {}", e.path().display()))?;
                std::fs::rename(&tmp, dst.join(&n))
                    .with_context(|| format!("cannot move {}", tmp.display()))?;
            }
        }
    }
    Ok(())
}

/// Combine the parts of shard folders into the tables a single-machine sweep writes.
/// Nothing is written unless the parts belong to one sweep and cover every run.
pub fn merge(parts: &[PathBuf], out: &Path) -> Result<()> {
    let manifests = shard_manifests(parts)?;
    let sources = chunk_sources(parts, &manifests)?;
    let total = manifests[0].runs;
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    assemble("runs", &sources, total, out)?;
    assemble("timing", &sources, total, out)?;
    super::frontier::write_table(out)?;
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
