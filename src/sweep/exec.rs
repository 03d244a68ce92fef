//! Running a sweep: the work of the invocation ([`super::resume::plan_work`]: cells of
//! [`super::parts::CELL`] runs of the parts still to do, finished runs whose trace is missing) is taken in run
//! order by the workers of a rayon pool. Each run catches its errors and panics into a row; a
//! worker flushes its cell as a piece when it ends (or after [`super::parts::FLUSH_AFTER`]),
//! and the worker that writes the last piece of a part consolidates the part. A failed write
//! stops the sweep with everything written kept, and is an error ([`NotWritten`]); the tables
//! are assembled once every part (and trace) is done.

use super::lock::FolderLock;
use super::manifest::{fingerprint, write_manifest, Manifest, SweepStatus};
use super::parts::{
    assemble, consolidate, my_pieces, part, piece_done, shard_runs, write_part, ChunkSource, Piece,
    FLUSH_AFTER,
};
use super::progress::Progress;
use super::resume::{plan_work, prepare_folder, trace_path, Todo, Work};
use super::table::{runs_frame, timing_frame, Row};
use super::{Plan, RunRecord, Runner};
use crate::host::{now_utc, release_free_memory};
use crate::outcome::{Outcome, OutcomeCounts};
use crate::output::write_frame_unsynced;
use anyhow::{anyhow, Context, Result};
use std::cell::Cell;
use std::ops::Range;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// How to run a sweep.
#[derive(Clone, Debug)]
pub struct SweepOptions {
    /// Output folder.
    pub out: PathBuf,
    /// Worker threads (None: all cores).
    pub threads: Option<usize>,
    /// Keep what an earlier (interrupted) invocation finished: do only what is missing or
    /// incomplete (runs, traces, tables).
    pub resume: bool,
    /// Write one trace Parquet per run (a resume of a sweep with traces writes them too).
    pub traces: bool,
    /// Run only shard `k` of `n` (1-based): the contiguous runs [`shard_runs`]`(runs, k, n)`.
    /// A shard writes parts only (never the tables), even if it holds every run.
    pub shard: Option<(usize, usize)>,
    /// Show progress on stderr.
    pub progress: bool,
    /// Test hook: run only the first this many parts still to do (chunks or shard pieces), as
    /// if killed right after their last piece was written.
    pub stop_after_chunks: Option<usize>,
    /// The command line, for the manifest.
    pub command_line: Vec<String>,
    /// Let the runs of one [`Plan::prefix_key`] that meet in a worker's job share their
    /// simulated prefix ([`Runner::run_group`]; the same rows and traces either way). Default:
    /// on (`refspread sweep --no-shared-prefix` turns it off).
    pub share_prefix: bool,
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
            share_prefix: true,
        }
    }
}

/// What a sweep invocation did.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepSummary {
    /// Runs of this invocation's slice (all runs, or the shard's).
    pub runs: usize,
    /// Runs executed now and written.
    pub ran: usize,
    /// Runs skipped (finished by an earlier invocation).
    pub skipped: usize,
    /// Finished runs executed again for their missing trace.
    pub retraced: usize,
    /// Outcomes of the runs executed now and written.
    pub outcomes: OutcomeCounts,
    /// Whether runs.parquet and timing.parquet were written (false for a shard or an
    /// interrupted invocation).
    pub tables_written: bool,
    /// The runs of the shard (None: not a shard).
    pub shard_runs: Option<Range<usize>>,
    /// The status written to manifest.json.
    pub status: SweepStatus,
    /// The outputs that could not be written (empty unless the status is `incomplete`).
    pub not_written: Vec<WriteFailure>,
}

/// An output that could not be written, and why.
#[derive(Clone, Debug, PartialEq)]
pub struct WriteFailure {
    pub path: PathBuf,
    pub error: String,
}

/// The error of a sweep that could not write some of its outputs: everything written is kept,
/// the manifest says `incomplete`, and `--resume` writes the rest.
#[derive(Debug)]
pub struct NotWritten {
    pub summary: SweepSummary,
    pub out: PathBuf,
}

impl std::fmt::Display for NotWritten {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let w = &self.summary.not_written;
        let named: Vec<String> = w
            .iter()
            .take(3)
            .map(|x| {
                let p = x.path.strip_prefix(&self.out).unwrap_or(&x.path);
                format!("{}: {}", p.display(), x.error)
            })
            .collect();
        write!(
            f,
            "{}: {} output{} not written — {}{}; the sweep stopped, everything written is kept: fix the cause (e.g. free space) and run the same command with --resume",
            self.out.display(),
            w.len(),
            if w.len() == 1 { "" } else { "s" },
            named.join("; "),
            if w.len() > 3 {
                format!("; and {} more", w.len() - 3)
            } else {
                String::new()
            }
        )
    }
}

impl std::error::Error for NotWritten {}

thread_local! {
    static IN_RUN: Cell<bool> = const { Cell::new(false) };
}

/// Whether the current thread is inside a run (for a panic hook that keeps caught run panics
/// quiet).
pub fn in_run() -> bool {
    IN_RUN.with(|c| c.get())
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

/// Run one spec, catching errors and panics; with `traces` (the sweep folder) write its trace
/// (a failed trace write is returned; the row is the run's all the same).
fn execute(
    plan: &Plan,
    runner: &dyn Runner,
    i: usize,
    traces: Option<&Path>,
) -> (Row, Option<WriteFailure>) {
    let start = Instant::now();
    IN_RUN.with(|c| c.set(true));
    let res = catch_unwind(AssertUnwindSafe(|| {
        let spec = plan.spec(i)?;
        super::frontier::run_item(runner, &spec, traces.is_some())
    }));
    IN_RUN.with(|c| c.set(false));
    let wall_ms = start.elapsed().as_secs_f64() * 1e3;
    let out = match res {
        Ok(Ok(out)) => out,
        Ok(Err(e)) => RunRecord::noted(Outcome::Error, format!("{e:#}")).into(),
        Err(p) => RunRecord::noted(Outcome::Panicked, panic_message(p.as_ref())).into(),
    };
    let row = Row {
        run_index: i,
        record: out.record,
        wall_ms,
        frontier: out.frontier,
    };
    let failed = write_trace(traces, i, out.trace);
    (row, failed)
}

/// Writes run `i`'s trace into the sweep folder `traces` (if both are there); the failure.
fn write_trace(
    traces: Option<&Path>,
    i: usize,
    trace: Option<crate::polars::prelude::DataFrame>,
) -> Option<WriteFailure> {
    let (Some(dir), Some(mut t)) = (traces, trace) else {
        return None;
    };
    let p = trace_path(dir, i);
    write_frame_unsynced(&mut t, &p)
        .err()
        .map(|e| WriteFailure {
            path: p,
            error: format!("{:#}", e.root_cause()),
        })
}

/// Runs the specs of `runs` (one [`Plan::prefix_key`]) as a group ([`Runner::run_group`]),
/// catching errors and panics; the group's wall time is split over its rows in proportion to
/// the runs' own. If the group fails as a whole (a spec cannot be resolved, a panic), its runs
/// are executed one by one instead, each as [`execute`] would alone.
fn execute_group(
    plan: &Plan,
    runner: &dyn Runner,
    runs: &[usize],
    traces: Option<&Path>,
) -> Vec<(Row, Option<WriteFailure>)> {
    let alone = || {
        runs.iter()
            .map(|&i| execute(plan, runner, i, traces))
            .collect()
    };
    if runs.len() < 2 {
        return alone();
    }
    let start = Instant::now();
    IN_RUN.with(|c| c.set(true));
    let res = catch_unwind(AssertUnwindSafe(|| -> Result<Vec<super::GroupRun>> {
        let specs = runs
            .iter()
            .map(|&i| plan.spec(i))
            .collect::<Result<Vec<_>>>()?;
        Ok(runner.run_group(&specs, traces.is_some()))
    }));
    IN_RUN.with(|c| c.set(false));
    let wall_ms = start.elapsed().as_secs_f64() * 1e3;
    let outs = match res {
        Ok(Ok(outs)) if outs.len() == runs.len() => outs,
        _ => return alone(),
    };
    let total: f64 = outs.iter().map(|g| g.wall_s).sum();
    let n = outs.len() as f64;
    runs.iter()
        .zip(outs)
        .map(|(&i, g)| {
            let share = if total > 0.0 {
                g.wall_s / total
            } else {
                1.0 / n
            };
            let out = match g.out {
                Ok(out) => out,
                Err(e) => RunRecord::noted(Outcome::Error, format!("{e:#}")).into(),
            };
            let row = Row {
                run_index: i,
                record: out.record,
                wall_ms: wall_ms * share,
                frontier: out.frontier,
            };
            (row, write_trace(traces, i, out.trace))
        })
        .collect()
}

/// One job of a worker.
enum Job {
    /// Consecutive cells, each of part `todo[t]` (one cell, or several whose runs meet in a
    /// [`Plan::prefix_key`] group).
    Cells(Vec<(usize, Range<usize>)>),
    /// A finished run, again for its trace.
    Trace(usize),
}

/// What a sweep's workers run, and where they write.
#[derive(Clone, Copy)]
struct Ctx<'a> {
    plan: &'a Plan,
    runner: &'a dyn Runner,
    out: &'a Path,
    /// Write traces (into `out`/traces).
    traces: bool,
    lock: Option<&'a FolderLock>,
    progress: &'a Progress,
    /// Runs of one prefix key in a job run as a group.
    share_prefix: bool,
}

/// What the workers share.
struct Workers<'a> {
    ctx: Ctx<'a>,
    todo: &'a [Todo],
    jobs: Vec<Job>,
    next: AtomicUsize,
    /// Per part: the cells not yet written, and the pieces written now.
    left: Vec<AtomicUsize>,
    written: Vec<Mutex<Vec<Piece>>>,
    /// No new job starts (a write failed, or the lock was lost).
    stop: AtomicBool,
    failures: Mutex<Vec<WriteFailure>>,
    ran: AtomicUsize,
    retraced: AtomicUsize,
    outcomes: Mutex<OutcomeCounts>,
    consolidated: AtomicUsize,
    threads: usize,
}

impl Workers<'_> {
    fn fail(&self, path: PathBuf, e: &anyhow::Error) {
        self.stop.store(true, Ordering::Relaxed);
        self.ctx.progress.not_written();
        let error = format!("{:#}", e.root_cause());
        let mut f = self.failures.lock().unwrap_or_else(|e| e.into_inner());
        f.push(WriteFailure { path, error });
    }

    fn stopped(&self) -> bool {
        self.stop.load(Ordering::Relaxed) || self.ctx.lock.is_some_and(|l| l.lost())
    }

    /// Takes jobs in order until none is left or the sweep stops.
    fn work(&self) {
        while !self.stopped() {
            let j = self.next.fetch_add(1, Ordering::Relaxed);
            match self.jobs.get(j) {
                None => return,
                Some(Job::Trace(i)) => self.retrace(*i),
                Some(Job::Cells(cells)) => self.cells(cells),
            }
        }
    }

    fn trace_dir(&self) -> Option<&Path> {
        self.ctx.traces.then_some(self.ctx.out)
    }

    fn retrace(&self, i: usize) {
        let (row, failed) = execute(self.ctx.plan, self.ctx.runner, i, self.trace_dir());
        self.ctx.progress.tick(row.record.outcome);
        match failed {
            Some(f) => self.fail(f.path, &anyhow!(f.error)),
            None => {
                self.retraced.fetch_add(1, Ordering::Relaxed);
            }
        }
    }

    /// Runs a job's cells in order, the runs of one [`Plan::prefix_key`] in the job as one group
    /// ([`execute_group`]; without `share_prefix`, every run alone).
    fn cells(&self, cells: &[(usize, Range<usize>)]) {
        let plan = self.ctx.plan;
        let runs: Vec<usize> = cells.iter().flat_map(|(_, r)| r.clone()).collect();
        let keys: Vec<Option<super::PrefixKey>> = runs
            .iter()
            .map(|&i| self.ctx.share_prefix.then(|| plan.prefix_key(i)).flatten())
            .collect();
        let mut ready: std::collections::BTreeMap<usize, (Row, Option<WriteFailure>)> =
            Default::default();
        let mut next = |i: usize| -> (Row, Option<WriteFailure>) {
            if let Some(r) = ready.remove(&i) {
                return r;
            }
            let at = runs.iter().position(|&j| j == i).expect("a run of the job");
            let group: Vec<usize> = match keys[at] {
                None => vec![i],
                Some(k) => runs[at..]
                    .iter()
                    .zip(&keys[at..])
                    .filter(|(_, kj)| **kj == Some(k))
                    .map(|(&j, _)| j)
                    .collect(),
            };
            let mut rows = execute_group(plan, self.ctx.runner, &group, self.trace_dir());
            let first = rows.remove(0);
            for (j, r) in group[1..].iter().zip(rows) {
                ready.insert(*j, r);
            }
            first
        };
        for (n, (t, r)) in cells.iter().enumerate() {
            if n > 0 && self.stopped() {
                return;
            }
            if !self.cell(*t, r.clone(), &mut next) {
                return;
            }
        }
    }

    /// Runs a cell of part `todo[t]` (each run's row from `run`), flushing its rows as pieces;
    /// the last piece of the part consolidates it. False: the sweep stopped in it.
    fn cell(
        &self,
        t: usize,
        runs: Range<usize>,
        run: &mut dyn FnMut(usize) -> (Row, Option<WriteFailure>),
    ) -> bool {
        let target = &self.todo[t].target;
        let mut rows: Vec<Row> = Vec::with_capacity(runs.len());
        let mut began = Instant::now();
        for i in runs.clone() {
            let (row, failed) = run(i);
            self.ctx.progress.tick(row.record.outcome);
            rows.push(row);
            if let Some(f) = failed {
                self.fail(f.path, &anyhow!(f.error));
            }
            let last = i + 1 == runs.end;
            if last || began.elapsed() >= FLUSH_AFTER || self.stopped() {
                let first = rows[0].run_index;
                let piece = Piece {
                    chunk: target.chunk,
                    runs: first..i + 1,
                };
                if !self.flush(t, &piece, &rows) {
                    return false;
                }
                rows.clear();
                began = Instant::now();
                if self.stopped() && !last {
                    return false;
                }
            }
        }
        if self.left[t].fetch_sub(1, Ordering::AcqRel) == 1 {
            self.consolidate(t);
        }
        true
    }

    /// Writes a piece (timing first: the runs part marks it done); false when it failed.
    fn flush(&self, t: usize, piece: &Piece, rows: &[Row]) -> bool {
        let Ctx { plan, out, .. } = self.ctx;
        if self.ctx.lock.is_some_and(|l| l.lost()) {
            return false;
        }
        let total = plan.len();
        for (table, frame) in [
            ("timing", timing_frame(plan, rows)),
            ("runs", runs_frame(plan, rows)),
        ] {
            let path = part(out, table, piece, total);
            if let Err(e) = frame.and_then(|df| write_part(&path, df)) {
                self.fail(path, &e);
                return false;
            }
        }
        self.ran.fetch_add(rows.len(), Ordering::Relaxed);
        let mut o = self.outcomes.lock().unwrap_or_else(|e| e.into_inner());
        rows.iter().for_each(|r| o.add(r.record.outcome));
        drop(o);
        let mut w = self.written[t].lock().unwrap_or_else(|e| e.into_inner());
        w.push(piece.clone());
        true
    }

    fn consolidate(&self, t: usize) {
        let todo = &self.todo[t];
        let mut pieces = todo.kept.clone();
        pieces.extend(
            self.written[t]
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .drain(..),
        );
        pieces.sort_by_key(|p| p.runs.start);
        let (out, total) = (self.ctx.out, self.ctx.plan.len());
        if let Err(e) = consolidate(out, &todo.target, &pieces, total) {
            self.fail(part(out, "runs", &todo.target, total), &e);
            return;
        }
        let n = self.consolidated.fetch_add(1, Ordering::Relaxed) + 1;
        // the allocator's arenas keep freed pages otherwise (about every 64 runs per thread)
        if n % (2 * self.threads) == 0 {
            release_free_memory();
        }
    }
}

/// The jobs of `work`: the trace re-runs, then every cell in run order; with `stop_after`, only
/// the cells of the first that many parts. With `share` (the prefix sharing), a cell whose
/// first run starts where the previous cell ended, with a run of the same initial state
/// ([`super::PrefixKey::same_start`]), joins that cell's job, so that the variants of one
/// point, configuration and seed meet in one job (cells, parts and shards are unchanged: a
/// shard's or an invocation's work never holds another's runs).
fn jobs(plan: &Plan, work: &Work, stop_after: Option<usize>, share: bool) -> (Vec<Job>, bool) {
    let mut jobs: Vec<Job> = work.retrace.iter().map(|&i| Job::Trace(i)).collect();
    let n = stop_after.unwrap_or(usize::MAX).min(work.todo.len());
    for (t, todo) in work.todo.iter().enumerate().take(n) {
        for c in &todo.cells {
            if let Some(Job::Cells(cells)) = jobs.last_mut() {
                let end = cells.last().map_or(usize::MAX, |(_, r)| r.end);
                let joins = share
                    && end == c.start
                    && c.start > 0
                    && match (plan.prefix_key(c.start - 1), plan.prefix_key(c.start)) {
                        (Some(a), Some(b)) => a.same_start(&b),
                        _ => false,
                    };
                if joins {
                    cells.push((t, c.clone()));
                    continue;
                }
            }
            jobs.push(Job::Cells(vec![(t, c.clone())]));
        }
    }
    (jobs, n < work.todo.len())
}

/// What the workers did.
struct Executed {
    ran: usize,
    retraced: usize,
    outcomes: OutcomeCounts,
    failures: Vec<WriteFailure>,
    lock_lost: bool,
}

/// Runs `jobs` (of `work`) on `threads` workers.
fn execute_work(ctx: Ctx, work: &Work, jobs: Vec<Job>, threads: usize) -> Result<Executed> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("cannot start the worker threads")?;
    let mut left: Vec<AtomicUsize> = work.todo.iter().map(|_| AtomicUsize::new(0)).collect();
    for j in &jobs {
        if let Job::Cells(cells) = j {
            for (t, _) in cells {
                *left[*t].get_mut() += 1;
            }
        }
    }
    let w = Workers {
        ctx,
        todo: &work.todo,
        jobs,
        next: AtomicUsize::new(0),
        left,
        written: work.todo.iter().map(|_| Mutex::new(Vec::new())).collect(),
        stop: AtomicBool::new(false),
        failures: Mutex::new(Vec::new()),
        ran: AtomicUsize::new(0),
        retraced: AtomicUsize::new(0),
        outcomes: Mutex::new(OutcomeCounts::default()),
        consolidated: AtomicUsize::new(0),
        threads,
    };
    pool.scope(|s| {
        for _ in 0..threads {
            s.spawn(|_| w.work());
        }
    });
    let lock_lost = ctx.lock.is_some_and(|l| l.lost());
    Ok(Executed {
        ran: w.ran.into_inner(),
        retraced: w.retraced.into_inner(),
        outcomes: w.outcomes.into_inner().unwrap_or_else(|e| e.into_inner()),
        failures: w.failures.into_inner().unwrap_or_else(|e| e.into_inner()),
        lock_lost,
    })
}

/// Assembles `runs.parquet` and `timing.parquet` from the parts `mine` (and `frontier.parquet`
/// from runs.parquet); a failure is recorded in `failures` (false).
fn assemble_tables(
    out: &Path,
    mine: &[Piece],
    nruns: usize,
    failures: &mut Vec<WriteFailure>,
) -> bool {
    let sources: Vec<ChunkSource> = mine
        .iter()
        .map(|p| vec![(out.to_path_buf(), p.clone())])
        .collect();
    for t in ["runs", "timing"] {
        if let Err(e) = assemble(t, &sources, nruns, out) {
            failures.push(WriteFailure {
                path: out.join(format!("{t}.parquet")),
                error: format!("{:#}", e.root_cause()),
            });
            return false;
        }
    }
    if let Err(e) = super::frontier::write_table(out) {
        failures.push(WriteFailure {
            path: out.join("frontier.parquet"),
            error: format!("{:#}", e.root_cause()),
        });
        return false;
    }
    true
}

/// The number of worker threads of `opts`.
fn thread_count(opts: &SweepOptions) -> usize {
    opts.threads
        .unwrap_or_else(|| {
            std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(1)
        })
        .max(1)
}

/// Run a sweep (or one shard of it) into `opts.out`, holding the folder's lock throughout. An
/// output that could not be written makes it a [`NotWritten`] error (after the manifest says
/// `incomplete`).
pub fn run_sweep(plan: &Plan, runner: &dyn Runner, opts: &SweepOptions) -> Result<SweepSummary> {
    let out = &opts.out;
    let nruns = plan.len();
    let mine = my_pieces(nruns, opts.shard)?;
    let threads = thread_count(opts);
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let command = if opts.command_line.is_empty() {
        format!("sweep `{}`", plan.name)
    } else {
        opts.command_line.join(" ")
    };
    let lock = FolderLock::acquire(out, &command)?;
    let fp = fingerprint(plan);
    let previous = prepare_folder(opts, &fp)?;
    let traces = opts.traces || (opts.resume && previous.as_ref().is_some_and(|m| m.traces));
    let mut manifest = Manifest::start(plan, opts, threads, fp, previous);
    manifest.traces = traces;
    write_manifest(out, &manifest)?;

    let work = plan_work(out, &mine, nruns, opts.resume, traces)?;
    let total: usize = mine.iter().map(|p| p.runs.len()).sum();
    // runs kept whose trace is missing count as done once it is written
    let progress = Progress::new(
        opts.progress,
        &format!("sweep {}", plan.name),
        total,
        work.skipped - work.retrace.len(),
    );
    let (jobs, cut) = jobs(plan, &work, opts.stop_after_chunks, opts.share_prefix);
    let ctx = Ctx {
        plan,
        runner,
        out,
        traces,
        lock: Some(&lock),
        progress: &progress,
        share_prefix: opts.share_prefix,
    };
    let done = execute_work(ctx, &work, jobs, threads)?;
    progress.finish();
    if done.lock_lost {
        anyhow::bail!(
            "{}: the lock of the results folder was removed or taken over by another writer while this sweep ran; it stopped writing (its manifest is the new writer's)",
            out.display()
        );
    }
    let mut failures = done.failures;
    let mine_done = !cut && failures.is_empty() && mine.iter().all(|p| piece_done(out, p, nruns));
    if !cut && failures.is_empty() && !mine_done {
        // every job ran and every write succeeded: a part must not be missing
        let missing: Vec<String> = mine
            .iter()
            .filter(|p| !piece_done(out, p, nruns))
            .map(|p| p.file_name("runs", nruns))
            .collect();
        anyhow::bail!(
            "{}: the sweep ran every run but parts {} are not complete (a bug; nothing is lost: run it again with --resume)",
            out.display(),
            missing.join(", ")
        );
    }
    // A shard never writes the tables, even one that holds every run: `merge` does.
    let tables =
        opts.shard.is_none() && mine_done && assemble_tables(out, &mine, nruns, &mut failures);
    manifest.status = if !failures.is_empty() {
        SweepStatus::Incomplete
    } else if tables {
        SweepStatus::Complete
    } else if mine_done {
        SweepStatus::ShardComplete
    } else {
        SweepStatus::Interrupted
    };
    manifest.not_written = failures
        .iter()
        .map(|f| {
            f.path
                .strip_prefix(out)
                .unwrap_or(&f.path)
                .display()
                .to_string()
        })
        .collect();
    manifest.end_time = Some(now_utc());
    let summary = SweepSummary {
        runs: total,
        ran: done.ran,
        skipped: work.skipped,
        retraced: done.retraced,
        outcomes: done.outcomes,
        tables_written: tables,
        shard_runs: opts
            .shard
            .map(|(k, n)| shard_runs(nruns, k, n))
            .transpose()?,
        status: manifest.status,
        not_written: failures,
    };
    let wrote = write_manifest(out, &manifest);
    if !summary.not_written.is_empty() {
        return Err(NotWritten {
            summary,
            out: out.clone(),
        }
        .into());
    }
    wrote?;
    Ok(summary)
}
