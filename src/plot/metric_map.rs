//! `metric_map`: any metric of `runs.parquet` (or the lifted rates) over two sweep axes, per
//! variant, and its difference to a baseline variant. `refspread plot <sweep> --metric NAME
//! --stat median|p90|max [--map-x AXIS --map-y AXIS --map-baseline V]`: per (x, y) cell the
//! statistic of the metric over the cell's runs (every other axis and the seeds pooled within
//! the cell), in the metric's unit with a colour bar; the bottom row is variant − baseline of
//! the cell statistics, on a diverging colour bar. `--metric lifted` and `--metric
//! lifted_without_timeout` map the rates (%) of `lifted` and of `lifted` without
//! `timing.intermediate_timeout` (`--stat` does not apply to them).

use super::data::{axis_columns, Frame, Inputs};
use super::figure::{render as render_drawing, Drawing};
use super::Format;
use crate::outcome::Outcome;
use crate::sim::METRIC_TABLE;
use anyhow::{anyhow, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::{Path, PathBuf};

const FONT: &str = "sans-serif";

/// The statistic of a cell.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Stat {
    #[default]
    Median,
    P90,
    Max,
}

impl Stat {
    pub const NAMES: [&'static str; 3] = ["median", "p90", "max"];

    pub fn parse(s: &str) -> Option<Stat> {
        match s {
            "median" => Some(Stat::Median),
            "p90" => Some(Stat::P90),
            "max" => Some(Stat::Max),
            _ => None,
        }
    }

    pub fn as_str(self) -> &'static str {
        Self::NAMES[self as usize]
    }

    /// The statistic of finite values (NaN when none).
    fn of(self, v: &mut [f64]) -> f64 {
        v.sort_by(f64::total_cmp);
        let q = match self {
            Stat::Median => 0.5,
            Stat::P90 => 0.9,
            Stat::Max => 1.0,
        };
        crate::sweep::compare::quantile(v, q).unwrap_or(f64::NAN)
    }
}

/// What a map shows per run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MapValue {
    /// A metric column of `runs.parquet`, with its unit.
    Metric {
        name: &'static str,
        unit: &'static str,
    },
    /// The rate of `lifted` (%).
    Lifted,
    /// The rate of `lifted` without the intermediate timeout (%).
    LiftedWithoutTimeout,
}

impl MapValue {
    /// The names `--metric` accepts besides the metric columns.
    pub const RATES: [&'static str; 2] = ["lifted", "lifted_without_timeout"];

    pub fn parse(name: &str) -> Option<MapValue> {
        match name {
            "lifted" => Some(MapValue::Lifted),
            "lifted_without_timeout" => Some(MapValue::LiftedWithoutTimeout),
            _ => METRIC_TABLE
                .iter()
                .find(|m| m.name == name)
                .map(|m| MapValue::Metric {
                    name: m.name,
                    unit: m.unit,
                }),
        }
    }

    fn is_rate(self) -> bool {
        !matches!(self, MapValue::Metric { .. })
    }

    /// The quantity and unit (`peak_tau_ratio median (1)`, `lifted (%)`).
    fn label(self, stat: Stat) -> String {
        match self {
            MapValue::Metric { name, unit } => format!("{name}, {} ({unit})", stat.as_str()),
            MapValue::Lifted => "lifted (%)".into(),
            MapValue::LiftedWithoutTimeout => "lifted without timeout (%)".into(),
        }
    }
}

/// The map's data: axis values and one grid of cell values per variant.
#[derive(Clone, Debug, PartialEq)]
pub struct MetricMap {
    pub x_axis: String,
    pub y_axis: String,
    pub xs: Vec<f64>,
    pub ys: Vec<f64>,
    pub value: MapValue,
    pub stat: Stat,
    pub variants: Vec<String>,
    /// `cells[variant][iy][ix]` (NaN: no run, or no finite value).
    pub cells: Vec<Vec<Vec<f64>>>,
    /// Runs per cell, same indexing.
    pub runs: Vec<Vec<Vec<usize>>>,
}

fn distinct(v: &[f64]) -> Vec<f64> {
    let mut d: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    d.sort_by(f64::total_cmp);
    d.dedup();
    d
}

/// The cell values of every variant over the (x, y) axes.
pub fn metric_map_data(
    t: &Frame,
    x_axis: &str,
    y_axis: &str,
    value: MapValue,
    stat: Stat,
) -> Result<MetricMap> {
    let col = |c: &str| {
        t.f64(c)
            .ok_or_else(|| anyhow!("runs.parquet has no column `{c}`"))
    };
    let (x, y) = (col(x_axis)?, col(y_axis)?);
    let variant = t
        .str("variant")
        .ok_or_else(|| anyhow!("no `variant` column"))?;
    let outcome = t
        .str("outcome")
        .ok_or_else(|| anyhow!("no `outcome` column"))?;
    let v: Vec<f64> = match value {
        MapValue::Metric { name, .. } => col(name)?,
        MapValue::Lifted | MapValue::LiftedWithoutTimeout => {
            let timed_out = t.f64("intermediate_timed_out");
            (0..t.height())
                .map(|i| {
                    let lifted = outcome[i] == Outcome::Lifted.as_str();
                    let timeout = value == MapValue::LiftedWithoutTimeout
                        && timed_out.as_ref().is_some_and(|c| c[i] == 1.0);
                    f64::from(u8::from(lifted && !timeout))
                })
                .collect()
        }
    };
    let (xs, ys) = (distinct(&x), distinct(&y));
    if xs.len() < 2 || ys.len() < 2 {
        anyhow::bail!(
            "`{x_axis}` × `{y_axis}`: each axis needs two values or more ({} × {})",
            xs.len(),
            ys.len()
        );
    }
    let mut variants: Vec<String> = Vec::new();
    for name in &variant {
        if !variants.contains(name) {
            variants.push(name.clone());
        }
    }
    let (nx, ny, nv) = (xs.len(), ys.len(), variants.len());
    let mut samples = vec![vec![vec![Vec::new(); nx]; ny]; nv];
    let mut runs = vec![vec![vec![0usize; nx]; ny]; nv];
    for i in 0..t.height() {
        let (Some(ix), Some(iy)) = (
            xs.iter().position(|a| *a == x[i]),
            ys.iter().position(|a| *a == y[i]),
        ) else {
            continue;
        };
        let k = variants
            .iter()
            .position(|n| *n == variant[i])
            .expect("seen");
        runs[k][iy][ix] += 1;
        if v[i].is_finite() {
            samples[k][iy][ix].push(v[i]);
        }
    }
    let cells = samples
        .into_iter()
        .map(|g| {
            g.into_iter()
                .map(|row| {
                    row.into_iter()
                        .map(|mut s| {
                            if value.is_rate() {
                                let n = s.len() as f64;
                                100.0 * s.iter().sum::<f64>() / n
                            } else {
                                stat.of(&mut s)
                            }
                        })
                        .collect()
                })
                .collect()
        })
        .collect();
    Ok(MetricMap {
        x_axis: x_axis.into(),
        y_axis: y_axis.into(),
        xs,
        ys,
        value,
        stat,
        variants,
        cells,
        runs,
    })
}

/// A sequential colour (light yellow → dark blue, viridis-like) for t in [0, 1].
fn seq_color(t: f64) -> RGBColor {
    if !t.is_finite() {
        return RGBColor(215, 215, 215);
    }
    const STOPS: [(f64, [f64; 3]); 5] = [
        (0.0, [253.0, 231.0, 37.0]),
        (0.25, [94.0, 201.0, 98.0]),
        (0.5, [33.0, 145.0, 140.0]),
        (0.75, [59.0, 82.0, 139.0]),
        (1.0, [68.0, 1.0, 84.0]),
    ];
    lerp_stops(&STOPS, t)
}

/// A diverging colour (red ← white → blue) for t in [−1, 1].
fn div_color(t: f64) -> RGBColor {
    if !t.is_finite() {
        return RGBColor(215, 215, 215);
    }
    const STOPS: [(f64, [f64; 3]); 3] = [
        (-1.0, [178.0, 24.0, 43.0]),
        (0.0, [247.0, 247.0, 247.0]),
        (1.0, [33.0, 102.0, 172.0]),
    ];
    lerp_stops(&STOPS, t)
}

fn lerp_stops(stops: &[(f64, [f64; 3])], t: f64) -> RGBColor {
    let t = t.clamp(stops[0].0, stops[stops.len() - 1].0);
    let k = stops.windows(2).position(|w| t <= w[1].0).unwrap_or(0);
    let ((a, ca), (b, cb)) = (stops[k], stops[k + 1]);
    let f = if b > a { (t - a) / (b - a) } else { 0.0 };
    let c = |i: usize| (ca[i] + (cb[i] - ca[i]) * f).round() as u8;
    RGBColor(c(0), c(1), c(2))
}

/// A tick or cell label: 3 significant digits.
fn fmt(v: f64) -> String {
    if !v.is_finite() {
        return "–".into();
    }
    let a = v.abs();
    if a != 0.0 && !(1e-3..1e5).contains(&a) {
        format!("{v:.2e}")
    } else {
        let digits = if a >= 100.0 {
            0
        } else if a >= 10.0 {
            1
        } else if a >= 1.0 {
            2
        } else {
            3
        };
        format!("{v:.digits$}")
    }
}

/// A cell's label: rates in whole percent, other values by [`fmt`].
fn cell_text(v: f64, rate: bool) -> String {
    if rate && v.is_finite() {
        format!("{v:.0}")
    } else {
        fmt(v)
    }
}

/// Which way a difference is better: lower is better for errors, jumps, torques and forces,
/// higher for rates.
fn higher_is_better(v: MapValue) -> bool {
    v.is_rate()
}

/// The drawing: value maps per variant (top), differences to the baseline (bottom), and a
/// colour bar for each row.
pub struct MetricMapDrawing {
    pub map: MetricMap,
    pub baseline: Option<usize>,
    /// The runs are a frontier sweep's (each the run at its search's frontier value).
    pub at_frontier: bool,
    name: String,
}

impl MetricMapDrawing {
    pub fn new(map: MetricMap, baseline: Option<&str>) -> MetricMapDrawing {
        let baseline = baseline.and_then(|b| map.variants.iter().position(|v| v == b));
        MetricMapDrawing {
            map,
            baseline,
            at_frontier: false,
            name: "metric_map".into(),
        }
    }

    /// The value range of the top row (rates: 0–100 %).
    fn range(&self) -> (f64, f64) {
        if self.map.value.is_rate() {
            return (0.0, 100.0);
        }
        let all = self.map.cells.iter().flatten().flatten().copied();
        let (lo, hi) = all
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            });
        if !lo.is_finite() {
            (0.0, 1.0)
        } else if hi - lo < 1e-12 {
            (lo - 0.5, hi + 0.5)
        } else {
            (lo, hi)
        }
    }

    fn diff(&self, k: usize, iy: usize, ix: usize) -> f64 {
        let b = self.baseline.expect("a baseline");
        self.map.cells[k][iy][ix] - self.map.cells[b][iy][ix]
    }

    fn diff_range(&self) -> f64 {
        let m = &self.map;
        let mut r: f64 = 0.0;
        for k in 0..m.variants.len() {
            for iy in 0..m.ys.len() {
                for ix in 0..m.xs.len() {
                    let d = self.diff(k, iy, ix);
                    if d.is_finite() {
                        r = r.max(d.abs());
                    }
                }
            }
        }
        if r > 0.0 {
            r
        } else {
            1.0
        }
    }
}

type Pe<DB> = DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>;

fn pe<DB: DrawingBackend>(e: Pe<DB>) -> anyhow::Error {
    anyhow!("drawing: {e:?}")
}

/// One heat-map panel: the cells coloured by `color(ix, iy)` and labelled by `label(ix, iy)`.
fn heat_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    m: &MetricMap,
    color: &dyn Fn(usize, usize) -> RGBColor,
    label: &dyn Fn(usize, usize) -> String,
) -> Result<()> {
    let (nx, ny) = (m.xs.len(), m.ys.len());
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT, 17))
        .margin(8)
        .x_label_area_size(42)
        .y_label_area_size(58)
        .build_cartesian_2d(-0.5..nx as f64 - 0.5, -0.5..ny as f64 - 0.5)
        .map_err(pe::<DB>)?;
    let tick = |vals: &[f64], v: f64| {
        let i = v.round();
        if (v - i).abs() > 1e-6 || i < 0.0 || i as usize >= vals.len() {
            String::new()
        } else {
            super::data::fmt_value(vals[i as usize])
        }
    };
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(nx)
        .y_labels(ny)
        .x_label_formatter(&|v| tick(&m.xs, *v))
        .y_label_formatter(&|v| tick(&m.ys, *v))
        .x_desc(m.x_axis.as_str())
        .y_desc(m.y_axis.as_str())
        .label_style((FONT, 13))
        .axis_desc_style((FONT, 14))
        .draw()
        .map_err(pe::<DB>)?;
    for iy in 0..ny {
        for ix in 0..nx {
            let (x0, y0) = (ix as f64 - 0.5, iy as f64 - 0.5);
            let c = color(ix, iy);
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(x0, y0), (x0 + 1.0, y0 + 1.0)],
                    c.filled(),
                )))
                .map_err(pe::<DB>)?;
            // dark text on light cells, white on dark ones
            let light = 0.299 * c.0 as f64 + 0.587 * c.1 as f64 + 0.114 * c.2 as f64 > 140.0;
            let font = (FONT, 13)
                .into_font()
                .color(if light { &BLACK } else { &WHITE })
                .pos(Pos::new(HPos::Center, VPos::Center));
            chart
                .draw_series(std::iter::once(Text::new(
                    label(ix, iy),
                    (x0 + 0.5, y0 + 0.5),
                    font,
                )))
                .map_err(pe::<DB>)?;
        }
    }
    Ok(())
}

/// A vertical colour bar over [lo, hi] with five labelled ticks and a title.
fn colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    (lo, hi): (f64, f64),
    color: &dyn Fn(f64) -> RGBColor,
) -> Result<()> {
    let (_, h) = area.dim_in_pixel();
    let (x0, x1) = (14, 36);
    let (y0, y1) = (58i32, h as i32 - 46);
    let steps = 120;
    for k in 0..steps {
        let f = k as f64 / steps as f64;
        let ya = y1 - ((y1 - y0) as f64 * f) as i32;
        let yb = y1 - ((y1 - y0) as f64 * (f + 1.0 / steps as f64)) as i32;
        area.draw(&Rectangle::new(
            [(x0, yb), (x1, ya)],
            color(lo + f * (hi - lo)).filled(),
        ))
        .map_err(pe::<DB>)?;
    }
    area.draw(&Rectangle::new([(x0, y0), (x1, y1)], BLACK.stroke_width(1)))
        .map_err(pe::<DB>)?;
    for k in 0..=4 {
        let v = lo + (hi - lo) * k as f64 / 4.0;
        let y = y1 - ((y1 - y0) as f64 * k as f64 / 4.0) as i32;
        area.draw(&PathElement::new(
            vec![(x1, y), (x1 + 4, y)],
            BLACK.stroke_width(1),
        ))
        .map_err(pe::<DB>)?;
        area.draw(&Text::new(
            fmt(v),
            (x1 + 7, y),
            (FONT, 13)
                .into_font()
                .color(&BLACK)
                .pos(Pos::new(HPos::Left, VPos::Center)),
        ))
        .map_err(pe::<DB>)?;
    }
    // the title over the bar, in lines of at most ~18 characters
    let mut lines: Vec<String> = vec![String::new()];
    for w in title.split(' ') {
        let last = lines.last_mut().expect("a line");
        if !last.is_empty() && last.len() + w.len() > 18 {
            lines.push(w.to_string());
        } else {
            if !last.is_empty() {
                last.push(' ');
            }
            last.push_str(w);
        }
    }
    for (i, l) in lines.iter().take(3).enumerate() {
        area.draw(&Text::new(
            l.clone(),
            (4, 6 + 16 * i as i32),
            (FONT, 13).into_font().color(&BLACK),
        ))
        .map_err(pe::<DB>)?;
    }
    Ok(())
}

const PANEL_W: u32 = 330;
const PANEL_H: u32 = 300;
const BAR_W: u32 = 130;

impl Drawing for MetricMapDrawing {
    fn name(&self) -> &str {
        &self.name
    }

    fn size(&self) -> (u32, u32) {
        let rows = if self.baseline.is_some() { 2 } else { 1 };
        (
            PANEL_W * self.map.variants.len().max(1) as u32 + BAR_W,
            60 + PANEL_H * rows,
        )
    }

    fn draw_on<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        let m = &self.map;
        root.fill(&WHITE).map_err(pe::<DB>)?;
        let (w, _) = root.dim_in_pixel();
        let quantity = m.value.label(m.stat);
        let title = format!(
            "{quantity} over {} × {} per variant ({}{})",
            m.x_axis,
            m.y_axis,
            if m.value.is_rate() {
                "the rate of each cell's runs".to_string()
            } else {
                format!("the {} of each cell's runs", m.stat.as_str())
            },
            if self.at_frontier {
                ", each at its search's frontier value"
            } else {
                ""
            }
        );
        // the title shrunk (not below 12 px) until it fits the width
        let mut size = 19;
        while size > 12 {
            let font: TextStyle = (FONT, size).into_font().into();
            match root.estimate_text_size(&title, &font) {
                Ok((tw, _)) if tw + 16 > w => size -= 1,
                _ => break,
            }
        }
        root.draw(&Text::new(
            title,
            (w as i32 / 2, 10),
            (FONT, size)
                .into_font()
                .color(&BLACK)
                .pos(Pos::new(HPos::Center, VPos::Top)),
        ))
        .map_err(pe::<DB>)?;
        let body = root.margin(40, 0, 0, 0);
        let (maps, bars) = body.split_horizontally(w - BAR_W);
        let rows = if self.baseline.is_some() { 2 } else { 1 };
        let map_rows = maps.split_evenly((rows, 1));
        let bar_rows = bars.split_evenly((rows, 1));
        let (lo, hi) = self.range();
        let norm = |v: f64| (v - lo) / (hi - lo);
        let cols = m.variants.len().max(1);
        for (k, area) in map_rows[0].split_evenly((1, cols)).iter().enumerate() {
            let n: usize = m.runs[k].iter().flatten().sum();
            let rate = m.value.is_rate();
            heat_panel(
                area,
                &format!("{} ({n} runs)", m.variants[k]),
                m,
                &|ix, iy| seq_color(norm(m.cells[k][iy][ix])),
                &|ix, iy| cell_text(m.cells[k][iy][ix], rate),
            )?;
        }
        colour_bar(&bar_rows[0], &quantity, (lo, hi), &|v| seq_color(norm(v)))?;
        if let Some(b) = self.baseline {
            let r = self.diff_range();
            let sign = if higher_is_better(m.value) { 1.0 } else { -1.0 };
            for (k, area) in map_rows[1].split_evenly((1, cols)).iter().enumerate() {
                if k == b {
                    continue;
                }
                heat_panel(
                    area,
                    &format!("{} − {}", m.variants[k], m.variants[b]),
                    m,
                    &|ix, iy| div_color(sign * self.diff(k, iy, ix) / r),
                    &|ix, iy| cell_text(self.diff(k, iy, ix), m.value.is_rate()),
                )?;
            }
            let better = if higher_is_better(m.value) {
                "blue: higher"
            } else {
                "blue: lower"
            };
            colour_bar(
                &bar_rows[1],
                &format!("difference to {} ({better})", m.variants[b]),
                (-r, r),
                &|v| div_color(sign * v / r),
            )?;
        }
        Ok(())
    }
}

/// `metric_map` of a sweep's runs: `--metric` (default `peak_tau_ratio`) and `--stat`
/// (default median) on `--map-x`/`--map-y` (default: the first two axes with more than one
/// value).
pub fn from_inputs(
    inp: &Inputs,
    opts: &super::Options,
    out: &Path,
    format: Format,
) -> std::result::Result<Vec<PathBuf>, String> {
    let t = inp
        .table
        .as_ref()
        .ok_or("no runs.parquet (a sweep folder is needed)")?;
    let name = opts.metric.as_deref().unwrap_or("peak_tau_ratio");
    let value = MapValue::parse(name).ok_or_else(|| format!("--metric {name:?}: not a metric"))?;
    let stat = match opts.stat.as_deref() {
        None => Stat::Median,
        Some(s) => Stat::parse(s)
            .ok_or_else(|| format!("--stat {s:?}: expected one of {}", Stat::NAMES.join(", ")))?,
    };
    let varying: Vec<String> = axis_columns(t)
        .into_iter()
        .filter(|c| t.f64(c).is_some_and(|v| distinct(&v).len() > 1))
        .collect();
    let x = opts.map_x.clone().or_else(|| varying.first().cloned());
    let y = opts
        .map_y
        .clone()
        .or_else(|| varying.iter().find(|c| Some(*c) != x.as_ref()).cloned());
    let (Some(x), Some(y)) = (x, y) else {
        return Err(format!(
            "needs two sweep axes with two values or more, the sweep has {}",
            varying.len()
        ));
    };
    let map = metric_map_data(t, &x, &y, value, stat).map_err(|e| format!("{e:#}"))?;
    let baseline = opts.map_baseline.as_deref().unwrap_or("no-rs");
    let mut d = MetricMapDrawing::new(map, Some(baseline));
    d.at_frontier = t.has(crate::sweep::frontier::COLUMNS[0]);
    render_drawing(&d, out, format).map_err(|e| format!("{e:#}"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::polars::prelude::*;

    fn runs() -> Frame {
        // 2 × 2 cells, 2 variants, 2 runs per cell and variant
        let mut x = Vec::new();
        let mut y = Vec::new();
        let mut variant = Vec::new();
        let mut outcome = Vec::new();
        let mut ratio = Vec::new();
        let mut timeout = Vec::new();
        for (ix, xv) in [0.0, 0.02].iter().enumerate() {
            for (iy, yv) in [1.0, 2.0].iter().enumerate() {
                for v in ["open-loop", "no-rs"] {
                    for s in 0..2 {
                        x.push(*xv);
                        y.push(*yv);
                        variant.push(v.to_string());
                        let fail = v == "open-loop" && ix == 1 && iy == 1 && s == 0;
                        outcome.push(if fail { "slipped" } else { "lifted" }.to_string());
                        ratio.push(0.1 * (1 + ix + 2 * iy) as f64 + 0.01 * s as f64);
                        timeout.push(if v == "open-loop" && ix == 1 {
                            1.0
                        } else {
                            0.0
                        });
                    }
                }
            }
        }
        Frame::from_frame(
            DataFrame::new_infer_height(vec![
                Column::new("perturbations.box_offset_y".into(), x),
                Column::new("ante.impact_speed_scale".into(), y),
                Column::new("variant".into(), variant),
                Column::new("outcome".into(), outcome),
                Column::new("peak_tau_ratio".into(), ratio),
                Column::new("intermediate_timed_out".into(), timeout),
            ])
            .unwrap(),
        )
    }

    #[test]
    fn cells_hold_the_statistic_and_the_rates() {
        let t = runs();
        let (x, y) = ("perturbations.box_offset_y", "ante.impact_speed_scale");
        let ratio = MapValue::parse("peak_tau_ratio").unwrap();
        let m = metric_map_data(&t, x, y, ratio, Stat::Max).unwrap();
        assert_eq!(m.variants, ["open-loop", "no-rs"]);
        assert_eq!((m.xs.len(), m.ys.len()), (2, 2));
        assert!((m.cells[0][1][1] - 0.41).abs() < 1e-12);
        let med = metric_map_data(&t, x, y, ratio, Stat::Median).unwrap();
        assert!((med.cells[0][1][1] - 0.405).abs() < 1e-12);
        let l = metric_map_data(&t, x, y, MapValue::Lifted, Stat::Median).unwrap();
        assert_eq!(l.cells[0][1][1], 50.0);
        assert_eq!(l.cells[1][1][1], 100.0);
        let w = metric_map_data(&t, x, y, MapValue::LiftedWithoutTimeout, Stat::Median).unwrap();
        assert_eq!((w.cells[0][0][1], w.cells[0][0][0]), (0.0, 100.0));
        assert!(MapValue::parse("nonsense").is_none());
        assert_eq!(Stat::parse("p90"), Some(Stat::P90));
        assert!(Stat::parse("mean").is_none());
        // renders (PNG) with a baseline row
        let d = MetricMapDrawing::new(m, Some("no-rs"));
        let dir = std::env::temp_dir().join(format!("refspread-metric-map-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let files = render_drawing(&d, &dir, Format::Png).unwrap();
        assert!(std::fs::metadata(&files[0]).unwrap().len() > 5000);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
