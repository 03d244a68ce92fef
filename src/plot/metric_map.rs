//! `metric_map`: any metric of `runs.parquet` (or the lifted rates) over two sweep axes, per
//! variant, and its difference to a baseline variant. `refspread plot <sweep> --metric NAME
//! --stat median|p90|max [--map-x AXIS --map-y AXIS --map-baseline V]`: per (x, y) cell the
//! statistic of the metric over the cell's runs (the other axes and the seeds pooled), with a
//! colour bar; the bottom row is variant − baseline on a diverging colour bar. `--metric
//! lifted` and `lifted_without_timeout` map the rates (%); `--stat` does not apply to them.
//! Drawn with the heat-map panels of [`super::robustness`].

use super::canvas::{render, Drawing, Format};
use super::data::{axis_label, distinct, Frame, Inputs};
use super::robustness::{colour_bar, frame, halves, heat_panel, Axes, Cells, BAR_STRIP};
use super::select::order_variants;
use crate::math::stats::quantile;
use crate::outcome::Outcome;
use crate::sim::METRIC_TABLE;
use anyhow::{anyhow, bail, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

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
        quantile(v, q).unwrap_or(f64::NAN)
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

    /// The quantity and unit (`peak_tau_ratio, median (1)`, `lifted (%)`).
    fn label(self, stat: Stat) -> String {
        match self {
            MapValue::Metric { name, unit } => format!("{name}, {} ({unit})", stat.as_str()),
            MapValue::Lifted => "lifted (%)".into(),
            MapValue::LiftedWithoutTimeout => "lifted without timeout (%)".into(),
        }
    }

    /// The value of every run of the table (rates: 1 or 0).
    fn per_run(self, t: &Frame) -> Result<Vec<f64>> {
        if let MapValue::Metric { name, .. } = self {
            return t
                .f64(name)
                .ok_or_else(|| anyhow!("runs.parquet has no column `{name}`"));
        }
        let outcome = t
            .str("outcome")
            .ok_or_else(|| anyhow!("no `outcome` column"))?;
        let timed_out = t.f64("intermediate_timed_out");
        Ok((0..t.height())
            .map(|i| {
                let lifted = outcome[i] == Outcome::Lifted.as_str();
                let timeout = self == MapValue::LiftedWithoutTimeout
                    && timed_out.as_ref().is_some_and(|c| c[i] == 1.0);
                f64::from(u8::from(lifted && !timeout))
            })
            .collect())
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
    let v = value.per_run(t)?;
    let (xs, ys) = (distinct(&x), distinct(&y));
    if xs.len() < 2 || ys.len() < 2 {
        bail!(
            "`{x_axis}` × `{y_axis}`: each axis needs two values or more ({} × {})",
            xs.len(),
            ys.len()
        );
    }
    let variants = order_variants(variant.clone());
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
    let cell = |mut s: Vec<f64>| {
        if value.is_rate() {
            100.0 * s.iter().sum::<f64>() / s.len() as f64
        } else {
            stat.of(&mut s)
        }
    };
    let cells = samples
        .into_iter()
        .map(|g| {
            g.into_iter()
                .map(|row| row.into_iter().map(cell).collect())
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

/// A sequential colour (light yellow → dark purple, viridis-like) for t in [0, 1].
fn seq_color(t: f64) -> RGBColor {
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
    const STOPS: [(f64, [f64; 3]); 3] = [
        (-1.0, [178.0, 24.0, 43.0]),
        (0.0, [247.0, 247.0, 247.0]),
        (1.0, [33.0, 102.0, 172.0]),
    ];
    lerp_stops(&STOPS, t)
}

/// The colour at `t` between colour stops (light grey for NaN: no value).
fn lerp_stops(stops: &[(f64, [f64; 3])], t: f64) -> RGBColor {
    if !t.is_finite() {
        return RGBColor(215, 215, 215);
    }
    let t = t.clamp(stops[0].0, stops[stops.len() - 1].0);
    let k = stops.windows(2).position(|w| t <= w[1].0).unwrap_or(0);
    let ((a, ca), (b, cb)) = (stops[k], stops[k + 1]);
    let f = if b > a { (t - a) / (b - a) } else { 0.0 };
    let c = |i: usize| (ca[i] + (cb[i] - ca[i]) * f).round() as u8;
    RGBColor(c(0), c(1), c(2))
}

/// A cell or tick label: rates in whole percent, other values to 3 significant digits.
fn fmt(v: f64, rate: bool) -> String {
    let a = v.abs();
    if !v.is_finite() {
        "–".into()
    } else if rate {
        format!("{v:.0}")
    } else if a < 1e-12 {
        "0".into()
    } else if !(1e-3..1e5).contains(&a) {
        format!("{v:.2e}")
    } else {
        let digits = [100.0, 10.0, 1.0].iter().take_while(|&&l| a < l).count();
        format!("{v:.digits$}")
    }
}

/// The drawing: value maps per variant (top), differences to the baseline (bottom), and a
/// colour bar for each row.
pub struct MetricMapDrawing {
    pub map: MetricMap,
    pub baseline: Option<usize>,
    /// The caption line (scenario files, runs, what a cell pools).
    pub caption: String,
    /// The runs are a frontier sweep's (each the run at its search's frontier value).
    pub at_frontier: bool,
}

impl MetricMapDrawing {
    /// The drawing with `baseline`'s differences, if the map has it and another variant.
    pub fn new(map: MetricMap, baseline: Option<&str>) -> MetricMapDrawing {
        let baseline = baseline
            .and_then(|b| map.variants.iter().position(|v| v == b))
            .filter(|_| map.variants.len() > 1);
        MetricMapDrawing {
            map,
            baseline,
            caption: String::new(),
            at_frontier: false,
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

    fn diff(&self, k: usize, ix: usize, iy: usize) -> f64 {
        let b = self.baseline.expect("a baseline");
        self.map.cells[k][iy][ix] - self.map.cells[b][iy][ix]
    }

    /// The largest |difference| (1 when there is none).
    fn diff_range(&self) -> f64 {
        let m = &self.map;
        let mut r: f64 = 0.0;
        for k in 0..m.variants.len() {
            for iy in 0..m.ys.len() {
                for ix in 0..m.xs.len() {
                    let d = self.diff(k, ix, iy);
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

    fn axes(&self) -> Axes<'_> {
        Axes {
            x: &self.map.x_axis,
            y: &self.map.y_axis,
            xs: &self.map.xs,
            ys: &self.map.ys,
        }
    }

    /// The figure title: the quantity, the axes and what a cell holds.
    fn title(&self) -> String {
        let m = &self.map;
        let cell = if m.value.is_rate() {
            "the rate of each cell's runs".to_string()
        } else {
            format!("the {} of each cell's runs", m.stat.as_str())
        };
        let frontier = if self.at_frontier {
            ", each at its search's frontier value"
        } else {
            ""
        };
        let (x, y) = (axis_label(&m.x_axis), axis_label(&m.y_axis));
        format!(
            "{} over {x} × {y} per variant ({cell}{frontier})",
            m.value.label(m.stat)
        )
    }

    /// The top row: one value panel per variant, and its colour bar.
    fn draw_values<DB: DrawingBackend>(
        &self,
        maps: &DrawingArea<DB, Shift>,
        bar: &DrawingArea<DB, Shift>,
    ) -> Result<()> {
        let m = &self.map;
        let (lo, hi) = self.range();
        let rate = m.value.is_rate();
        let norm = move |v: f64| (v - lo) / (hi - lo);
        let areas = maps.split_evenly((1, m.variants.len().max(1)));
        for (k, area) in areas.iter().enumerate().take(m.variants.len()) {
            let n: usize = m.runs[k].iter().flatten().sum();
            let cells = Cells {
                color: &|ix, iy| seq_color(norm(m.cells[k][iy][ix])),
                label: &|ix, iy| fmt(m.cells[k][iy][ix], rate),
                note: &|_, _| String::new(),
                inside: None,
            };
            let title = format!("{} ({n} runs)", m.variants[k]);
            heat_panel(area, &title, &self.axes(), &cells)?;
        }
        let quantity = m.value.label(m.stat);
        colour_bar(bar, &quantity, (lo, hi), &|v| seq_color(norm(v)), &|v| {
            fmt(v, rate)
        })
    }

    /// The bottom row: each other variant minus the baseline, blue where it is better.
    fn draw_differences<DB: DrawingBackend>(
        &self,
        maps: &DrawingArea<DB, Shift>,
        bar: &DrawingArea<DB, Shift>,
        b: usize,
    ) -> Result<()> {
        let m = &self.map;
        let r = self.diff_range();
        let rate = m.value.is_rate();
        // lower is better for errors, jumps, torques and forces, higher for rates
        let sign = if rate { 1.0 } else { -1.0 };
        let others: Vec<usize> = (0..m.variants.len()).filter(|&k| k != b).collect();
        let areas = maps.split_evenly((1, m.variants.len()));
        let signed = |v: f64| {
            let s = fmt(v, rate);
            if v > 0.0 {
                format!("+{s}")
            } else {
                s
            }
        };
        for (&k, area) in others.iter().zip(&areas) {
            let cells = Cells {
                color: &|ix, iy| div_color(sign * self.diff(k, ix, iy) / r),
                label: &|ix, iy| signed(self.diff(k, ix, iy)),
                note: &|_, _| String::new(),
                inside: None,
            };
            let title = format!("{} − {}", m.variants[k], m.variants[b]);
            heat_panel(area, &title, &self.axes(), &cells)?;
        }
        let better = if rate { "higher" } else { "lower" };
        let title = format!("− {} (blue: {better})", m.variants[b]);
        colour_bar(bar, &title, (-r, r), &|v| div_color(sign * v / r), &signed)
    }
}

impl Drawing for MetricMapDrawing {
    fn name(&self) -> &str {
        super::FigureKind::MetricMap.name()
    }

    /// The other figures' 1200 × 800, wider for more than three variants (as robustness_map).
    fn size(&self) -> (u32, u32) {
        (
            (400 * self.map.variants.len() as u32 + BAR_STRIP).max(1200),
            800,
        )
    }

    fn draw_on<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        let (maps, bars) = frame(root, &self.title(), &self.caption)?;
        let (top, bottom) = halves(&maps, self.baseline.is_some());
        let (bar_top, bar_bottom) = halves(&bars, self.baseline.is_some());
        self.draw_values(&top, &bar_top)?;
        if let Some(b) = self.baseline {
            self.draw_differences(&bottom, &bar_bottom, b)?;
        }
        Ok(())
    }
}

/// `metric_map` of a sweep's runs: `--metric` (default `peak_tau_ratio`) and `--stat`
/// (default median) on `--map-x`/`--map-y` (default: the first two axes that vary), the
/// differences to `--map-baseline` (default `no-rs`).
pub fn from_inputs(
    inp: &Inputs,
    opts: &super::Options,
    out: &Path,
    format: Format,
) -> std::result::Result<Vec<PathBuf>, String> {
    let t = inp.table.as_ref().ok_or("needs a sweep's runs.parquet")?;
    let name = opts.metric.as_deref().unwrap_or("peak_tau_ratio");
    let value = MapValue::parse(name).ok_or_else(|| format!("--metric {name:?}: not a metric"))?;
    let stat = match opts.stat.as_deref() {
        None => Stat::Median,
        Some(s) => Stat::parse(s)
            .ok_or_else(|| format!("--stat {s:?}: expected one of {}", Stat::NAMES.join(", ")))?,
    };
    let (x, y) = super::robustness::map_axes(t, opts)?;
    let map = metric_map_data(t, &x, &y, value, stat).map_err(|e| format!("{e:#}"))?;
    let baseline = opts.map_baseline.as_deref().unwrap_or("no-rs");
    let mut d = MetricMapDrawing::new(map, Some(baseline));
    d.caption = super::robustness::pooled_caption(t, &x, &y);
    let axis = t.str(crate::sweep::frontier::COLUMNS[0]);
    d.at_frontier = axis.is_some_and(|a| a.iter().any(|s| !s.is_empty()));
    render(&d, out, format).map_err(|e| format!("{e:#}"))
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
        let files = render(&d, &dir, Format::Png).unwrap();
        assert!(std::fs::metadata(&files[0]).unwrap().len() > 5000);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
