//! Parquet tables written atomically (temp file in the same directory, then rename).

use anyhow::{Context, Result};
use polars::prelude::*;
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

/// The temporary file next to `path` used by the atomic writes (its directory is created).
fn temp_path(path: &Path) -> Result<std::path::PathBuf> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    Ok(dir.join(format!(
        ".{}.tmp-{}",
        path.file_name().and_then(|s| s.to_str()).unwrap_or("out"),
        std::process::id()
    )))
}

/// Write a frame to `path` through a temporary file and a rename.
pub fn write_frame_atomic(df: &mut DataFrame, path: &Path) -> Result<()> {
    let tmp = temp_path(path)?;
    {
        let f = std::fs::File::create(&tmp)
            .with_context(|| format!("cannot create {}", tmp.display()))?;
        ParquetWriter::new(f)
            .with_compression(ParquetCompression::Uncompressed)
            .finish(df)
            .map_err(|e| anyhow::anyhow!("cannot write {}: {e}", tmp.display()))?;
    }
    std::fs::rename(&tmp, path)
        .with_context(|| format!("cannot move {} to {}", tmp.display(), path.display()))?;
    Ok(())
}

/// Write bytes to `path` atomically.
pub fn write_bytes_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = temp_path(path)?;
    std::fs::write(&tmp, bytes).with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, path)
        .with_context(|| format!("cannot move {} to {}", tmp.display(), path.display()))?;
    Ok(())
}
