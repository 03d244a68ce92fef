//! `refspread merge`: the parts of shard folders combined into exactly the tables a
//! single-machine sweep writes. A chunk cut by shards is tiled by their pieces, concatenated in
//! its row group; nothing is written unless the folders hold one sweep and cover every run.

use super::lock::FolderLock;
use super::manifest::{read_manifest, write_manifest, Manifest, MergedFrom, SweepStatus};
use super::parts::{
    assemble, chunk_count, chunk_runs, finished_pieces, parquet_framed, shard_runs, span,
    ChunkSource, Piece,
};
use crate::host::now_utc;
use anyhow::{anyhow, bail, Context, Result};
use std::collections::HashMap;
use std::ops::Range;
use std::path::{Path, PathBuf};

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

/// Locks each folder once (a folder given twice, or the output among the shards, is locked
/// once).
fn lock_folders(dirs: &[PathBuf], command: &str) -> Result<Vec<FolderLock>> {
    let mut seen: Vec<PathBuf> = Vec::new();
    let mut locks = Vec::new();
    for d in dirs {
        let c = d.canonicalize().unwrap_or_else(|_| d.clone());
        if !seen.contains(&c) {
            locks.push(FolderLock::acquire(d, command)?);
            seen.push(c);
        }
    }
    Ok(locks)
}

/// Removes another sweep's tables and traces from the output folder of a merge.
fn clear_merged(out: &Path) -> Result<()> {
    let t = out.join("traces");
    if t.exists() {
        std::fs::remove_dir_all(&t).with_context(|| format!("cannot clear {}", t.display()))?;
    }
    for f in ["runs.parquet", "timing.parquet", "frontier.parquet"] {
        let _ = std::fs::remove_file(out.join(f));
    }
    Ok(())
}

/// Copies the shards' traces into `out/traces` (the first copy of a run wins; an incomplete
/// copy is replaced).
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
            if !n.to_string_lossy().starts_with('.') && !parquet_framed(&dst.join(&n)) {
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
/// The shard folders and the output folder hold their locks while it runs (no sweep may write
/// into them meanwhile); killed, it is run again and writes the same.
pub fn merge(parts: &[PathBuf], out: &Path) -> Result<()> {
    let manifests = shard_manifests(parts)?;
    let command = format!("refspread merge → {}", out.display());
    let mut locks = lock_folders(parts, &command)?;
    let sources = chunk_sources(parts, &manifests)?;
    let total = manifests[0].runs;
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    locks.extend(lock_folders(&[out.to_path_buf()], &command)?);
    let mut m = manifests[0].clone();
    if read_manifest(out)
        .ok()
        .flatten()
        .is_some_and(|o| o.fingerprint != m.fingerprint)
    {
        clear_merged(out)?;
    }
    m.status = SweepStatus::Running;
    m.shard = None;
    m.end_time = None;
    write_manifest(out, &m)?;
    assemble("runs", &sources, total, out)?;
    assemble("timing", &sources, total, out)?;
    super::frontier::write_table(out)?;
    copy_traces(parts, out)?;
    m.status = SweepStatus::Complete;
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
