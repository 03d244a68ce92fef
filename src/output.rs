//! The bench's files: Parquet tables and bytes written atomically (temp file in the same
//! directory, then rename), and the one Parquet reader.

use crate::polars::prelude::*;
use anyhow::{Context, Result};
use std::path::Path;

/// A column-oriented table under construction.
#[derive(Default)]
pub struct Table {
    columns: Vec<Column>,
}

impl Table {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn f64(&mut self, name: &str, values: Vec<f64>) -> &mut Self {
        self.columns.push(Column::new(name.into(), values));
        self
    }

    /// A float column with nulls (`None`).
    pub fn opt_f64(&mut self, name: &str, values: Vec<Option<f64>>) -> &mut Self {
        self.columns.push(Column::new(name.into(), values));
        self
    }

    pub fn i64(&mut self, name: &str, values: Vec<i64>) -> &mut Self {
        self.columns.push(Column::new(name.into(), values));
        self
    }

    pub fn str(&mut self, name: &str, values: Vec<String>) -> &mut Self {
        self.columns.push(Column::new(name.into(), values));
        self
    }

    pub fn into_frame(self) -> Result<DataFrame> {
        Ok(DataFrame::new_infer_height(self.columns)?)
    }

    /// Write to `path` atomically.
    pub fn write_parquet(self, path: &Path) -> Result<()> {
        let mut df = self.into_frame()?;
        write_frame_atomic(&mut df, path)
    }
}

/// The temporary file next to `path` used by the atomic writes (its directory is created):
/// `.<name>.tmp-<pid>.<ext>`, keeping `path`'s extension for writers that choose their format
/// by it (the PNG encoder).
fn temp_path(path: &Path) -> Result<std::path::PathBuf> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| format!(".{e}"))
        .unwrap_or_default();
    Ok(dir.join(format!(
        ".{}.tmp-{}{ext}",
        path.file_name().and_then(|s| s.to_str()).unwrap_or("out"),
        std::process::id()
    )))
}

/// Writes `path` atomically and durably: `write` fills a temporary file next to it
/// ([`temp_path`]; given both as an open file and by path), which is flushed to the disk
/// (`fsync`) and then renamed into place; on an error `path` is untouched and the temporary file
/// removed. Every file the bench writes goes through here or [`write_atomic_unsynced`].
pub fn write_atomic(
    path: &Path,
    write: impl FnOnce(std::fs::File, &Path) -> Result<()>,
) -> Result<()> {
    write_atomic_with(path, true, write)
}

/// [`write_atomic`] without the `fsync`, for the sweep's many per-run files (pieces, parts,
/// traces): a crash of the process cannot leave them torn (the rename is atomic), and after a
/// crash of the machine a resume checks that each one is whole and writes the others again.
pub fn write_atomic_unsynced(
    path: &Path,
    write: impl FnOnce(std::fs::File, &Path) -> Result<()>,
) -> Result<()> {
    write_atomic_with(path, false, write)
}

fn write_atomic_with(
    path: &Path,
    durable: bool,
    write: impl FnOnce(std::fs::File, &Path) -> Result<()>,
) -> Result<()> {
    let tmp = temp_path(path)?;
    let f =
        std::fs::File::create(&tmp).with_context(|| format!("cannot create {}", tmp.display()))?;
    let done = write(f, &tmp)
        .and_then(|()| {
            if durable {
                std::fs::File::open(&tmp)
                    .and_then(|f| f.sync_all())
                    .with_context(|| format!("cannot write {}", tmp.display()))?;
            }
            Ok(())
        })
        .and_then(|()| {
            std::fs::rename(&tmp, path)
                .with_context(|| format!("cannot move {} to {}", tmp.display(), path.display()))
        });
    if done.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    done
}

/// Writes Parquet into `f` through a buffer (polars' writer makes many small writes: a
/// 60-column part took 23 ms unbuffered, 4 ms buffered), flushed with its errors reported.
pub fn parquet_into(
    f: std::fs::File,
    tmp: &Path,
    write: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> Result<()>,
) -> Result<()> {
    let mut buf = std::io::BufWriter::new(f);
    write(&mut buf).with_context(|| format!("cannot write {}", tmp.display()))?;
    buf.into_inner()
        .map_err(|e| anyhow::anyhow!("cannot write {}: {}", tmp.display(), e.error()))?;
    Ok(())
}

/// Write a frame to `path` (uncompressed Parquet) atomically and durably.
pub fn write_frame_atomic(df: &mut DataFrame, path: &Path) -> Result<()> {
    write_atomic(path, |f, tmp| frame_into(df, f, tmp))
}

/// Write a frame to `path` (uncompressed Parquet) atomically, unsynced (a run's trace; see
/// [`write_atomic_unsynced`]).
pub fn write_frame_unsynced(df: &mut DataFrame, path: &Path) -> Result<()> {
    write_atomic_unsynced(path, |f, tmp| frame_into(df, f, tmp))
}

fn frame_into(df: &mut DataFrame, f: std::fs::File, tmp: &Path) -> Result<()> {
    parquet_into(f, tmp, |w| {
        ParquetWriter::new(w)
            .with_compression(ParquetCompression::Uncompressed)
            .finish(df)?;
        Ok(())
    })
}

/// Write bytes to `path` atomically.
pub fn write_bytes_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic(path, |mut f, tmp| {
        use std::io::Write;
        f.write_all(bytes)
            .with_context(|| format!("cannot write {}", tmp.display()))
    })
}

/// Read a Parquet table (the one reader of the bench: sweep parts and tables, comparisons,
/// regression checks, figures).
pub fn read_parquet(path: &Path) -> Result<DataFrame> {
    let f = std::fs::File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    ParquetReader::new(f)
        .finish()
        .map_err(|e| anyhow::anyhow!("cannot read {}: {e}", path.display()))
}
