//! Getting a folder ready for a sweep: a fresh start clears the outputs of an earlier sweep, a
//! resume checks that the folder holds this sweep (its manifest) and works out what is missing
//! or incomplete — parts and pieces whose files are absent, truncated or short of rows, traces
//! that are not whole Parquet files — so that exactly that is done again; leftover temporary
//! files go.

use super::manifest::{read_manifest, Manifest};
use super::parts::{cells, consolidate, parquet_framed, piece_done, remove_piece, Piece};
use super::SweepOptions;
use anyhow::{bail, Context, Result};
use std::ops::Range;
use std::path::Path;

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

/// Makes the output folder ready: resume checks it holds this sweep, a fresh start clears our
/// own files; leftover temporary files go. Returns the earlier manifest (if any).
pub(super) fn prepare_folder(opts: &SweepOptions, fp: &str) -> Result<Option<Manifest>> {
    let out = &opts.out;
    let previous = read_manifest(out)?;
    let has_parts = std::fs::read_dir(out.join("parts")).is_ok_and(|mut rd| {
        rd.any(|e| e.is_ok_and(|e| !e.file_name().to_string_lossy().starts_with('.')))
    });
    if opts.resume && previous.is_none() && has_parts {
        bail!(
            "{}: has parts but no manifest.json, so nothing tells which sweep they belong to: run without --resume to start over (or use another --out)",
            out.display()
        );
    }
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
    if opts.traces || (opts.resume && previous.as_ref().is_some_and(|m| m.traces)) {
        let t = out.join("traces");
        std::fs::create_dir_all(&t).with_context(|| format!("cannot create {}", t.display()))?;
        clean_tmp(&t);
    }
    Ok(previous)
}

/// The work of one part of this invocation.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Todo {
    /// The part (a whole chunk, or a shard's piece of one).
    pub target: Piece,
    /// Pieces of it finished by earlier invocations, kept; with the cells they tile the target.
    pub kept: Vec<Piece>,
    /// The runs to run, as cells.
    pub cells: Vec<Range<usize>>,
}

/// What an invocation has to do.
#[derive(Debug, Default)]
pub(super) struct Work {
    pub todo: Vec<Todo>,
    /// Finished runs whose trace is missing or incomplete: run again for their trace only.
    pub retrace: Vec<usize>,
    /// Runs finished by earlier invocations (kept).
    pub skipped: usize,
}

/// The work of this invocation over its parts `mine`: all of it on a fresh start; on a resume
/// what the folder lacks. Incomplete part files are removed (they are written again).
pub(super) fn plan_work(
    out: &Path,
    mine: &[Piece],
    total: usize,
    resume: bool,
    traces: bool,
) -> Result<Work> {
    let mut work = Work::default();
    let finished = if resume {
        scan_parts(out, total)?
    } else {
        Vec::new()
    };
    for target in mine {
        let inside: Vec<&Piece> = finished
            .iter()
            .filter(|p| target.runs.start <= p.runs.start && p.runs.end <= target.runs.end)
            .collect();
        let (kept, gaps) = if inside.contains(&target) {
            for p in inside.iter().filter(|p| **p != target) {
                remove_piece(out, p, total); // left over by a kill during the consolidation
            }
            (vec![target.clone()], Vec::new())
        } else {
            choose(out, target, &inside, total)
        };
        for p in &kept {
            work.skipped += p.runs.len();
            if traces {
                work.retrace.extend(
                    p.runs
                        .clone()
                        .filter(|&i| !parquet_framed(&trace_path(out, i))),
                );
            }
        }
        if !gaps.is_empty() {
            work.todo.push(Todo {
                target: target.clone(),
                kept: kept.into_iter().filter(|p| p != target).collect(),
                cells: gaps.iter().flat_map(cells).collect(),
            });
        } else if kept != std::slice::from_ref(target) {
            // every run is in pieces, the kill came before their consolidation
            consolidate(out, target, &kept, total)?;
        }
    }
    Ok(work)
}

/// The trace file of run `i`.
pub(super) fn trace_path(out: &Path, i: usize) -> std::path::PathBuf {
    out.join("traces").join(format!("run-{i:06}.parquet"))
}

/// The finished pieces of `target` to keep (non-overlapping, in run order, earliest and longest
/// first) and the runs between them; pieces that overlap a kept one are removed.
fn choose(
    out: &Path,
    target: &Piece,
    inside: &[&Piece],
    total: usize,
) -> (Vec<Piece>, Vec<Range<usize>>) {
    let mut sorted: Vec<&Piece> = inside.to_vec();
    sorted.sort_by_key(|p| (p.runs.start, std::cmp::Reverse(p.runs.end)));
    let (mut kept, mut gaps) = (Vec::new(), Vec::new());
    let mut pos = target.runs.start;
    for p in sorted {
        if p.runs.start < pos {
            remove_piece(out, p, total);
            continue;
        }
        if p.runs.start > pos {
            gaps.push(pos..p.runs.start);
        }
        kept.push(p.clone());
        pos = p.runs.end;
    }
    if pos < target.runs.end {
        gaps.push(pos..target.runs.end);
    }
    (kept, gaps)
}

/// The complete pieces in `parts/`; the files of incomplete ones (a table missing, truncated,
/// or with the wrong row count) are removed.
fn scan_parts(out: &Path, total: usize) -> Result<Vec<Piece>> {
    let pd = out.join("parts");
    let mut v = Vec::new();
    let mut seen = Vec::new();
    for e in std::fs::read_dir(&pd).with_context(|| format!("cannot read {}", pd.display()))? {
        let name = e?.file_name().to_string_lossy().to_string();
        let p = Piece::parse(&name, "runs", total).or_else(|| Piece::parse(&name, "timing", total));
        if let Some(p) = p.filter(|p| !seen.contains(p)) {
            seen.push(p.clone());
            if piece_done(out, &p, total) {
                v.push(p);
            } else {
                eprintln!(
                    "note: {}: part {} of {} is incomplete: its runs run again",
                    out.display(),
                    p.file_name("runs", total),
                    super::parts::span(&p.runs)
                );
                remove_piece(out, &p, total);
            }
        }
    }
    v.sort_by_key(|p| (p.runs.start, p.runs.end));
    Ok(v)
}
