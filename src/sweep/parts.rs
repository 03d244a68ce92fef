//! The parts of a sweep folder: the run list cut into fixed chunks, a shard's pieces of them,
//! the part files (`parts/runs-<chunk>.parquet`, `parts/timing-<chunk>.parquet`; a piece
//! `parts/runs-<chunk>-<first>-<end>.parquet`) and their assembly into the final tables, one
//! Parquet row group per [`ROW_GROUP_CHUNKS`] chunks. Chunk boundaries never depend on the
//! thread count, so the tables are byte-identical for any thread count, after a resume, and
//! after a shard merge.
//!
//! While a chunk runs, its runs are flushed in small pieces — [`CELL`] runs, or fewer when
//! [`FLUSH_AFTER`] has passed — named like a shard's pieces; when the last of them is written
//! they are [`consolidate`]d into the chunk's part. A kill therefore loses at most the pieces in
//! flight, a few runs per thread; the parts' content, hence the tables, do not depend on it.

use crate::output::{parquet_into, read_parquet, write_atomic, write_atomic_unsynced};
use crate::polars::prelude::*;
use anyhow::{anyhow, bail, Context, Result};
use std::ops::Range;
use std::path::{Path, PathBuf};

/// Runs per chunk (one part file each). Changing it changes the bytes of runs.parquet (not its
/// content).
pub const CHUNK: usize = 32;
/// Chunks per row group of the final tables (4 096 runs). polars' Parquet writer keeps every
/// column chunk's page specifications until the footer (≈ 2.4 kB per column and row group), so
/// one row group per 32-run chunk made the assembly of the 10 080-run robustness map grow the
/// resident size from 86 to 137 MB (≈ 5 kB per run); per 4 096 runs that is ≈ 40 B per run.
pub const ROW_GROUP_CHUNKS: usize = 128;
/// Runs per flushed piece while a chunk runs, on a grid of run indices (`[4k, 4k + 4)`).
pub const CELL: usize = 4;
/// A worker also flushes the runs of its piece it has finished once this long has passed since
/// the piece began (slow runs).
pub const FLUSH_AFTER: std::time::Duration = std::time::Duration::from_secs(10);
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
    pub(super) fn file_name(&self, table: &str, total: usize) -> String {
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
    pub(super) fn parse(name: &str, table: &str, total: usize) -> Option<Piece> {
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

pub(super) fn part(dir: &Path, table: &str, piece: &Piece, total: usize) -> PathBuf {
    dir.join("parts").join(piece.file_name(table, total))
}

/// A part is done when both its tables are written (timing first, then runs).
pub(super) fn piece_done(dir: &Path, piece: &Piece, total: usize) -> bool {
    ["timing", "runs"]
        .iter()
        .all(|t| parquet_rows(&part(dir, t, piece, total)) == Some(piece.runs.len()))
}

/// The row count of a Parquet file (its footer); None: missing, truncated or not Parquet.
pub(super) fn parquet_rows(p: &Path) -> Option<usize> {
    let f = std::fs::File::open(p).ok()?;
    ParquetReader::new(f).num_rows().ok()
}

/// Whether `p` is a whole Parquet file by its framing (`PAR1` at both ends), without reading
/// its footer: the check of a trace.
pub fn parquet_framed(p: &Path) -> bool {
    use std::io::{Read, Seek, SeekFrom};
    let mut head = [0u8; 4];
    let mut tail = [0u8; 4];
    let Ok(mut f) = std::fs::File::open(p) else {
        return false;
    };
    f.metadata().is_ok_and(|m| m.len() >= 12)
        && f.read_exact(&mut head).is_ok()
        && f.seek(SeekFrom::End(-4)).is_ok()
        && f.read_exact(&mut tail).is_ok()
        && &head == b"PAR1"
        && &tail == b"PAR1"
}

/// Number of chunks of a run list.
pub fn chunk_count(runs: usize) -> usize {
    runs.div_ceil(CHUNK)
}

/// The runs of chunk `c` of a `total`-run list.
pub(super) fn chunk_runs(c: usize, total: usize) -> Range<usize> {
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

pub(super) fn write_part(path: &Path, mut df: DataFrame) -> Result<()> {
    write_atomic_unsynced(path, |f, tmp| {
        parquet_into(f, tmp, |w| {
            Ok(parquet_writer(w).finish(&mut df).map(|_| ())?)
        })
    })
}

fn parquet_writer<W: std::io::Write>(w: W) -> ParquetWriter<W> {
    ParquetWriter::new(w)
        .with_compression(ParquetCompression::Zstd(None))
        .set_parallel(false)
}

fn read_part(p: &Path) -> Result<DataFrame> {
    let mut df = read_parquet(p)?;
    df.rechunk_mut();
    Ok(df)
}

/// The part files `paths` read and stacked in order, as one contiguous frame.
fn stacked(paths: impl Iterator<Item = PathBuf>) -> Result<DataFrame> {
    let mut df: Option<DataFrame> = None;
    for p in paths {
        let d = read_part(&p)?;
        match df.as_mut() {
            None => df = Some(d),
            Some(acc) => {
                acc.vstack_mut(&d)
                    .map_err(|e| anyhow!("{}: {e}", p.display()))?;
            }
        }
    }
    let mut df = df.ok_or_else(|| anyhow!("no parts to stack"))?;
    df.rechunk_mut();
    Ok(df)
}

/// The parts of one chunk, in run order, each with the folder it is in.
pub(super) type ChunkSource = Vec<(PathBuf, Piece)>;

/// Concatenate the parts (chunk `c` from the pieces `sources[c]`, which tile it) into
/// `<out>/<table>.parquet`, one row group per [`ROW_GROUP_CHUNKS`] chunks, streaming (one row
/// group in memory at a time).
pub(super) fn assemble(
    table: &str,
    sources: &[ChunkSource],
    total: usize,
    out: &Path,
) -> Result<()> {
    let path = out.join(format!("{table}.parquet"));
    write_atomic(&path, |f, tmp| {
        parquet_into(f, tmp, |w| batches(table, sources, total, w))
    })
}

/// The row groups of [`assemble`], written into `w`.
fn batches(
    table: &str,
    sources: &[ChunkSource],
    total: usize,
    w: &mut std::io::BufWriter<std::fs::File>,
) -> Result<()> {
    let mut writer = None;
    let mut sink = Some(w);
    for group in sources.chunks(ROW_GROUP_CHUNKS) {
        let df = stacked(
            group
                .iter()
                .flatten()
                .map(|(dir, p)| part(dir, table, p, total)),
        )?;
        if writer.is_none() {
            writer = Some(parquet_writer(sink.take().expect("sink")).batched(df.schema())?);
        }
        writer.as_mut().expect("writer").write_batch(&df)?;
    }
    match writer {
        Some(w) => {
            w.finish()?;
            Ok(())
        }
        None => bail!("no parts to assemble"),
    }
}

/// The parts of this invocation: every chunk, or the chunks and pieces of `--shard k/n`'s runs.
pub(super) fn my_pieces(total: usize, shard: Option<(usize, usize)>) -> Result<Vec<Piece>> {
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

/// The cells (runs `[k·CELL, (k+1)·CELL)`) that cover `runs`, each cut to it.
pub(super) fn cells(runs: &Range<usize>) -> Vec<Range<usize>> {
    let mut v = Vec::new();
    let mut a = runs.start;
    while a < runs.end {
        let b = ((a / CELL + 1) * CELL).min(runs.end);
        v.push(a..b);
        a = b;
    }
    v
}

/// Rewrites the pieces that tile `target` (in run order) as its part, then removes them: the
/// part holds the same rows as they do, so the tables do not depend on how a chunk was flushed.
pub(super) fn consolidate(
    dir: &Path,
    target: &Piece,
    pieces: &[Piece],
    total: usize,
) -> Result<()> {
    if pieces == std::slice::from_ref(target) {
        return Ok(());
    }
    for table in ["timing", "runs"] {
        let df = stacked(pieces.iter().map(|p| part(dir, table, p, total)))?;
        write_part(&part(dir, table, target, total), df)?;
    }
    for p in pieces.iter().filter(|p| *p != target) {
        remove_piece(dir, p, total);
    }
    Ok(())
}

/// Removes the part files of a piece (runs first: it marks the piece done).
pub(super) fn remove_piece(dir: &Path, p: &Piece, total: usize) {
    for table in ["runs", "timing"] {
        let _ = std::fs::remove_file(part(dir, table, p, total));
    }
}

/// The finished parts of a folder, by chunk.
pub(super) fn finished_pieces(dir: &Path, total: usize) -> Result<Vec<Piece>> {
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

/// `run 3` / `runs 3–5` (end exclusive), for messages.
pub fn span(r: &Range<usize>) -> String {
    match r.len() {
        0 => "no runs".into(),
        1 => format!("run {}", r.start),
        _ => format!("runs {}–{}", r.start, r.end - 1),
    }
}
