//! A scenario file: reading (with its bases), the sweep axes and their Cartesian product, and
//! the validation of every point with file, line, field path and sweep point in the message.

use super::source::Document;
use super::{Frontier, Num, RawScenario, Scenario};
use anyhow::{anyhow, bail, Result};
use serde::Serialize;
use std::path::Path;

/// A sweep axis: a numeric field given as a list.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Axis {
    /// Field path, e.g. `setup.box_mass`.
    pub path: String,
    pub values: Vec<f64>,
}

/// One point of the Cartesian product of a file's axes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Point {
    /// Index of the point (the last axis varies fastest).
    pub index: usize,
    /// The axis values of this point, in axis order.
    pub values: Vec<(String, f64)>,
    pub scenario: Scenario,
}

/// A scenario file: the raw scenario, its axes and their expansion, all validated.
#[derive(Debug, Clone)]
pub struct ScenarioFile {
    /// The path (or origin) it was read from.
    pub origin: String,
    pub raw: RawScenario,
    /// Axes in field order (the order of the field table, [`super::SECTIONS`]).
    pub axes: Vec<Axis>,
    pub points: Vec<Point>,
}

/// Upper bound of the number of axis points of one file.
pub const MAX_POINTS: usize = 1_000_000;

/// The numeric fields given as lists, in field order.
fn axes_of(raw: &RawScenario) -> Vec<Axis> {
    let mut axes = Vec::new();
    raw.map(&mut |path, n: &Num| {
        if let Num::List(v) = n {
            axes.push(Axis {
                path: path.to_string(),
                values: v.clone(),
            });
        }
    });
    axes
}

/// The axis values of point `index` (odometer: the last axis varies fastest).
fn point_values(axes: &[Axis], index: usize) -> Vec<(String, f64)> {
    let mut rem = index;
    let mut values = vec![(String::new(), 0.0); axes.len()];
    for (k, a) in axes.iter().enumerate().rev() {
        values[k] = (a.path.clone(), a.values[rem % a.values.len()]);
        rem /= a.values.len();
    }
    values
}

/// The raw scenario with every axis at its value of this point.
fn resolve(raw: &RawScenario, values: &[(String, f64)]) -> Scenario {
    raw.map(&mut |path, n: &Num| match n {
        Num::One(x) => *x,
        Num::List(_) => values
            .iter()
            .find(|(p, _)| p == path)
            .map(|v| v.1)
            .unwrap_or(f64::NAN),
    })
}

/// A `[frontier]` file with its searched field set to `low` (also where the file omits it, as
/// an optional field), so that every probe can set it ([`Frontier::at_value`]). An unknown or
/// swept axis is left for [`check_frontier`] to refuse.
fn with_search_start(raw: RawScenario, doc: &Document) -> Result<RawScenario> {
    let Some(f) = raw.frontier.as_ref().filter(|f| f.check().is_ok()) else {
        return Ok(raw);
    };
    let mut table: toml::Table = toml::from_str(&doc.text).map_err(|e| doc.de_error(&e))?;
    let (sections, key) = f
        .axis
        .rsplit_once('.')
        .expect("a checked axis has a section");
    let mut t = &mut table;
    for s in sections.split('.') {
        t = match t
            .entry(s)
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
        {
            toml::Value::Table(inner) => inner,
            _ => return Ok(raw),
        };
    }
    if t.get(key).is_some_and(toml::Value::is_array) {
        return Ok(raw);
    }
    t.insert(key.to_string(), toml::Value::Float(f.low));
    toml::Value::Table(table)
        .try_into()
        .map_err(|e: toml::de::Error| anyhow!("{}: {}", doc.where_is("frontier.axis"), e.message()))
}

/// The `[frontier]` section against the field table and every point of the file (both ends of
/// its range checked as the axis's value there); errors name the file, line and field.
fn check_frontier(f: &Frontier, axes: &[Axis], points: &[Point], doc: &Document) -> Result<()> {
    let located = |e: super::FieldError| {
        anyhow!(
            "{} field `{}`: {}",
            doc.where_is(&e.path),
            e.path,
            e.expected
        )
    };
    f.check().map_err(located)?;
    if axes.iter().any(|a| a.path == f.axis) {
        bail!(
            "{} field `frontier.axis`: expected a field the file does not sweep, got `{}` (a sweep axis of this file: give it one value)",
            doc.where_is("frontier.axis"),
            f.axis
        );
    }
    for p in points {
        f.check_ends(&p.scenario).map_err(located)?;
    }
    Ok(())
}

impl ScenarioFile {
    /// Read, expand and validate a scenario file.
    pub fn load(path: &Path) -> Result<ScenarioFile> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| anyhow!("{origin}: cannot read the scenario file: {e}"))?;
        Self::parse(&text, &origin)
    }

    /// Parse, expand and validate scenario text; `origin` names it in errors (and, when it is a
    /// path, locates `base` files relative to it).
    pub fn parse(text: &str, origin: &str) -> Result<ScenarioFile> {
        let dir = Path::new(origin)
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_default();
        let doc = Document::new(origin, text, &dir)?;
        let raw: RawScenario = toml::from_str(&doc.text).map_err(|e| doc.de_error(&e))?;
        let raw = with_search_start(raw, &doc)?;
        let axes = axes_of(&raw);
        let count = axes
            .iter()
            .try_fold(1usize, |acc, a| acc.checked_mul(a.values.len()));
        let count = match count {
            Some(n) if n <= MAX_POINTS => n,
            _ => bail!("{origin}: the sweep axes expand into more than {MAX_POINTS} points: expected fewer axis values"),
        };
        let mut points = Vec::with_capacity(count);
        for index in 0..count {
            let values = point_values(&axes, index);
            let scenario = resolve(&raw, &values);
            if let Err(e) = scenario.check() {
                let point = if axes.is_empty() {
                    String::new()
                } else {
                    let v: Vec<String> = values.iter().map(|(p, x)| format!("{p} = {x}")).collect();
                    format!(
                        " (at sweep point {} of {count}: {})",
                        index + 1,
                        v.join(", ")
                    )
                };
                let at = doc.where_is(&e.path);
                bail!("{at} field `{}`: {}{point}", e.path, e.expected);
            }
            points.push(Point {
                index,
                values,
                scenario,
            });
        }
        if let Some(f) = &raw.frontier {
            check_frontier(f, &axes, &points, &doc)?;
        }
        Ok(ScenarioFile {
            origin: origin.to_string(),
            raw,
            axes,
            points,
        })
    }

    /// Number of runs of this file (points × configurations × seeds × variants).
    pub fn run_count(&self) -> usize {
        let s = &self.points[0].scenario;
        self.points.len() * s.run_configs().len() * s.seeds as usize * s.variants.len()
    }
}
