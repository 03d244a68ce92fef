//! Per-step run traces: columns filled row by row without per-step allocation, written as
//! `<dir>/trace.parquet` (one row per control step), plus `<dir>/summary.json`. Files are
//! written atomically ([`crate::output`]).
//!
//! Columns are declared by the first row: [`Trace::begin_row`] then one `put_*` call per
//! column, in the same order every row. The name closures run only for the first row.
//! The columns of a run's trace are documented in `docs/trace.md` (tests/trace.rs checks
//! that page against the trace of a real run).

use crate::output::{write_bytes_atomic, write_frame_atomic, Table};
use crate::polars::prelude::DataFrame;
use anyhow::{bail, Result};
use serde::Serialize;
use std::path::Path;

/// Values of one column.
#[derive(Clone, Debug, PartialEq)]
pub enum ColumnData {
    F64(Vec<f64>),
    U32(Vec<u32>),
    Str(Vec<&'static str>),
}

impl ColumnData {
    pub fn len(&self) -> usize {
        match self {
            ColumnData::F64(v) => v.len(),
            ColumnData::U32(v) => v.len(),
            ColumnData::Str(v) => v.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A columnar trace.
#[derive(Clone, Debug, Default)]
pub struct Trace {
    names: Vec<String>,
    cols: Vec<ColumnData>,
    capacity: usize,
    cursor: usize,
    rows: usize,
}

impl Trace {
    /// An empty trace expecting about `rows` rows (each column reserves that capacity).
    pub fn with_capacity(rows: usize) -> Trace {
        Trace {
            capacity: rows,
            ..Trace::default()
        }
    }

    pub fn begin_row(&mut self) {
        self.cursor = 0;
    }

    /// Finishes the row (checks that every column got a value).
    pub fn end_row(&mut self) {
        debug_assert_eq!(
            self.cursor,
            self.cols.len(),
            "every trace row must fill every column"
        );
        self.rows += 1;
    }

    fn slot(
        &mut self,
        name: impl FnOnce() -> String,
        make: impl FnOnce(usize) -> ColumnData,
    ) -> &mut ColumnData {
        if self.rows == 0 {
            self.names.push(name());
            self.cols.push(make(self.capacity));
        }
        let i = self.cursor;
        self.cursor += 1;
        &mut self.cols[i]
    }

    pub fn put_f64(&mut self, name: impl FnOnce() -> String, v: f64) {
        if let ColumnData::F64(c) = self.slot(name, |n| ColumnData::F64(Vec::with_capacity(n))) {
            c.push(v);
        }
    }

    pub fn put_u32(&mut self, name: impl FnOnce() -> String, v: u32) {
        if let ColumnData::U32(c) = self.slot(name, |n| ColumnData::U32(Vec::with_capacity(n))) {
            c.push(v);
        }
    }

    pub fn put_str(&mut self, name: impl FnOnce() -> String, v: &'static str) {
        if let ColumnData::Str(c) = self.slot(name, |n| ColumnData::Str(Vec::with_capacity(n))) {
            c.push(v);
        }
    }

    /// Three columns `<prefix>_x|y|z`.
    pub fn put_vec3(&mut self, prefix: impl Fn() -> String, v: &nalgebra::Vector3<f64>) {
        for (k, axis) in ["x", "y", "z"].iter().enumerate() {
            self.put_f64(|| format!("{}_{axis}", prefix()), v[k]);
        }
    }

    /// Nine columns `<prefix>_00`..`<prefix>_22` (row-major).
    pub fn put_mat3(&mut self, prefix: impl Fn() -> String, m: &nalgebra::Matrix3<f64>) {
        for i in 0..3 {
            for j in 0..3 {
                self.put_f64(|| format!("{}_{i}{j}", prefix()), m[(i, j)]);
            }
        }
    }

    /// Appends a whole column after the last row (one value per row): for quantities known
    /// only once the run has ended, such as the impact maps of its impact events.
    pub fn push_column(&mut self, name: &str, values: ColumnData) -> Result<()> {
        if values.len() != self.rows {
            bail!(
                "trace column `{name}` has {} values for {} rows",
                values.len(),
                self.rows
            );
        }
        self.names.push(name.to_string());
        self.cols.push(values);
        Ok(())
    }

    pub fn n_rows(&self) -> usize {
        self.rows
    }

    pub fn names(&self) -> &[String] {
        &self.names
    }

    pub fn column(&self, name: &str) -> Option<&ColumnData> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| &self.cols[i])
    }

    pub fn str_column(&self, name: &str) -> Option<&[&'static str]> {
        match self.column(name) {
            Some(ColumnData::Str(v)) => Some(v),
            _ => None,
        }
    }

    /// The trace as a polars frame (u32 columns as i64, names in declaration order): the one
    /// conversion `trace.parquet` and the sweep's `traces/` both use.
    pub fn to_frame(&self) -> Result<DataFrame> {
        let mut t = Table::new();
        for (name, col) in self.names.iter().zip(&self.cols) {
            if col.len() != self.rows {
                bail!(
                    "trace column `{name}` has {} values for {} rows",
                    col.len(),
                    self.rows
                );
            }
            match col {
                ColumnData::F64(v) => t.f64(name, v.clone()),
                ColumnData::U32(v) => t.i64(name, v.iter().map(|&x| i64::from(x)).collect()),
                ColumnData::Str(v) => t.str(name, v.iter().map(|s| s.to_string()).collect()),
            };
        }
        t.into_frame()
    }

    /// Writes `path` (Parquet) atomically.
    pub fn write_parquet(&self, path: &Path) -> Result<()> {
        write_frame_atomic(&mut self.to_frame()?, path)
    }
}

/// Writes `value` as pretty JSON to `path` atomically.
pub fn write_json(path: &Path, value: &impl Serialize) -> Result<()> {
    let mut s = serde_json::to_string_pretty(value)?;
    s.push('\n');
    write_bytes_atomic(path, s.as_bytes())
}
