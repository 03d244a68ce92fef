//! `robustness_map`: where each variant stops lifting. From a sweep's `runs.parquet` with two
//! chosen axis columns: per variant, the lifted rate in each (x, y) cell (every other axis and
//! the seeds marginalised), with the 95 %-success boundary drawn between cells, the lifted runs
//! that went through the intermediate timeout counted per cell, and the difference map of each
//! variant against a baseline variant (default `no-rs`); colour bars for both scales.

use super::canvas::{render as render_drawing, Drawing, Format};
use super::data::{axis_columns, axis_label, distinct, Frame};
use crate::outcome::Outcome;
use anyhow::{anyhow, bail, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::{Path, PathBuf};

/// Lifted rate at which the success boundary is drawn.
pub const SUCCESS_LEVEL: f64 = 0.95;

const FONT: &str = "sans-serif";
/// Width of the colour-bar strip at the right (px).
pub(super) const BAR_STRIP: u32 = 150;

/// The lifted counts of one variant on the (x, y) grid.
#[derive(Clone, Debug, PartialEq)]
pub struct RateGrid {
    pub variant: String,
    /// `lifted[iy][ix]`, `runs[iy][ix]`, and the lifted runs that entered the post-impact mode
    /// at the intermediate timeout `timeout[iy][ix]`.
    pub lifted: Vec<Vec<usize>>,
    pub runs: Vec<Vec<usize>>,
    pub timeout: Vec<Vec<usize>>,
}

impl RateGrid {
    /// Lifted rate of a cell (NaN without runs).
    pub fn rate(&self, ix: usize, iy: usize) -> f64 {
        let n = self.runs[iy][ix];
        if n == 0 {
            f64::NAN
        } else {
            self.lifted[iy][ix] as f64 / n as f64
        }
    }

    fn total(v: &[Vec<usize>]) -> usize {
        v.iter().flatten().sum()
    }
}

/// The map's data: axis values and one grid per variant (in the sweep's variant order).
#[derive(Clone, Debug, PartialEq)]
pub struct MapData {
    pub x_axis: String,
    pub y_axis: String,
    pub xs: Vec<f64>,
    pub ys: Vec<f64>,
    pub grids: Vec<RateGrid>,
}

/// The axis columns of a runs table that vary (two or more values).
pub fn varying_axes(runs: &Frame) -> Vec<String> {
    axis_columns(runs)
        .into_iter()
        .filter(|c| runs.f64(c).is_some_and(|v| distinct(&v).len() >= 2))
        .collect()
}

impl MapData {
    /// The grid's axes, as [`heat_panel`] draws them.
    fn axes(&self) -> Axes<'_> {
        Axes {
            x: &self.x_axis,
            y: &self.y_axis,
            xs: &self.xs,
            ys: &self.ys,
        }
    }
}

/// The axes of a heat map: the columns and their values (one cell per pair).
pub(super) struct Axes<'a> {
    pub x: &'a str,
    pub y: &'a str,
    pub xs: &'a [f64],
    pub ys: &'a [f64],
}

/// Counts lifted runs per variant and (x, y) cell; refuses axes the table lacks, a constant
/// axis and axes that never vary together.
pub fn map_data(runs: &Frame, x_axis: &str, y_axis: &str) -> Result<MapData> {
    let axes = axis_columns(runs);
    for a in [x_axis, y_axis] {
        if !axes.iter().any(|c| c == a) {
            bail!(
                "robustness_map: `{a}` is not an axis of this sweep (its axes: {})",
                if axes.is_empty() {
                    "none".to_string()
                } else {
                    axes.join(", ")
                }
            );
        }
    }
    if x_axis == y_axis {
        bail!("robustness_map: the two axes must differ (both `{x_axis}`)");
    }
    let x = runs
        .f64(x_axis)
        .ok_or_else(|| anyhow!("no column {x_axis}"))?;
    let y = runs
        .f64(y_axis)
        .ok_or_else(|| anyhow!("no column {y_axis}"))?;
    let variant = runs
        .str("variant")
        .ok_or_else(|| anyhow!("runs.parquet has no `variant` column"))?;
    let outcome = runs
        .str("outcome")
        .ok_or_else(|| anyhow!("runs.parquet has no `outcome` column"))?;
    // only rows where both axes have a value: axes of different files never co-occur
    let both: Vec<usize> = (0..runs.height())
        .filter(|&i| x[i].is_finite() && y[i].is_finite())
        .collect();
    let (xs, ys) = (
        distinct(&both.iter().map(|&i| x[i]).collect::<Vec<_>>()),
        distinct(&both.iter().map(|&i| y[i]).collect::<Vec<_>>()),
    );
    if both.is_empty() {
        bail!("robustness_map: `{x_axis}` and `{y_axis}` never have values in the same run (axes of different scenario files)");
    }
    for (a, v) in [(x_axis, &xs), (y_axis, &ys)] {
        if v.len() < 2 {
            bail!(
                "robustness_map: `{a}` is constant where both axes have values ({})",
                v.len()
            );
        }
    }
    let n = runs.height();
    let timed = runs
        .f64("intermediate_timed_out")
        .unwrap_or_else(|| vec![f64::NAN; n]);
    let mut order: Vec<String> = Vec::new();
    for v in &variant {
        if !order.contains(v) {
            order.push(v.clone());
        }
    }
    let empty = || vec![vec![0usize; xs.len()]; ys.len()];
    let mut grids: Vec<RateGrid> = order
        .iter()
        .map(|v| RateGrid {
            variant: v.clone(),
            lifted: empty(),
            runs: empty(),
            timeout: empty(),
        })
        .collect();
    for &i in &both {
        let (Some(ix), Some(iy)) = (
            xs.iter().position(|v| *v == x[i]),
            ys.iter().position(|v| *v == y[i]),
        ) else {
            continue;
        };
        let g = order.iter().position(|v| *v == variant[i]).unwrap();
        grids[g].runs[iy][ix] += 1;
        if outcome[i].parse::<Outcome>().ok() == Some(Outcome::Lifted) {
            grids[g].lifted[iy][ix] += 1;
            if timed[i] == 1.0 {
                grids[g].timeout[iy][ix] += 1;
            }
        }
    }
    Ok(MapData {
        x_axis: x_axis.to_string(),
        y_axis: y_axis.to_string(),
        xs,
        ys,
        grids,
    })
}

/// Colour of a lifted rate: white (0) → green (1).
fn rate_color(r: f64) -> RGBColor {
    if !r.is_finite() {
        return RGBColor(220, 220, 220);
    }
    let mix = |a: f64, b: f64| (a + (b - a) * r.clamp(0.0, 1.0)).round() as u8;
    RGBColor(mix(247.0, 0.0), mix(252.0, 109.0), mix(245.0, 44.0))
}

/// Colour of a rate difference in [−1, 1]: red (worse) → white → blue (better).
fn diff_color(d: f64) -> RGBColor {
    if !d.is_finite() {
        return RGBColor(220, 220, 220);
    }
    let t = d.clamp(-1.0, 1.0).abs();
    let mix = |a: f64, b: f64| (a + (b - a) * t).round() as u8;
    if d >= 0.0 {
        RGBColor(mix(255.0, 33.0), mix(255.0, 102.0), mix(255.0, 172.0))
    } else {
        RGBColor(mix(255.0, 178.0), mix(255.0, 24.0), mix(255.0, 43.0))
    }
}

/// The axis value of the cell centred at tick `v` (cells sit at integer positions), or
/// nothing between cells.
fn cell_label(values: &[f64], v: f64) -> String {
    let i = v.round();
    if (v - i).abs() > 1e-6 || i < 0.0 || i as usize >= values.len() {
        return String::new();
    }
    super::canvas::fmt_tick(values[i as usize])
}

/// What a heat-map panel draws per cell: its colour, its label, a second smaller line (the
/// timeouts), and whether it is inside the success region (the boundary is drawn where that
/// changes).
pub(super) struct Cells<'a> {
    pub color: &'a dyn Fn(usize, usize) -> RGBColor,
    pub label: &'a dyn Fn(usize, usize) -> String,
    pub note: &'a dyn Fn(usize, usize) -> String,
    pub inside: Option<&'a dyn Fn(usize, usize) -> bool>,
}

/// One heat-map panel: cells coloured and labelled by `cells`, with the segments between cells
/// where `inside` changes (the success boundary), if given; labels white on dark cells.
pub(super) fn heat_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    m: &Axes,
    cells: &Cells,
) -> Result<()> {
    let pe = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("drawing: {e:?}");
    let (nx, ny) = (m.xs.len(), m.ys.len());
    // the title shrunk (not below 12 px) until it fits the panel
    let aw = area.dim_in_pixel().0;
    let mut size = 20;
    while size > 12 {
        let font: TextStyle = (FONT, size).into_font().into();
        match area.estimate_text_size(title, &font) {
            Ok((tw, _)) if tw + 16 > aw => size -= 1,
            _ => break,
        }
    }
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT, size))
        .margin(10)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(-0.5..nx as f64 - 0.5, -0.5..ny as f64 - 0.5)
        .map_err(pe)?;
    let (xs, ys) = (m.xs, m.ys);
    let (x_desc, y_desc) = (axis_label(m.x), axis_label(m.y));
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(nx)
        .y_labels(ny)
        .x_label_formatter(&|v| cell_label(xs, *v))
        .y_label_formatter(&|v| cell_label(ys, *v))
        .x_desc(x_desc.as_str())
        .y_desc(y_desc.as_str())
        .label_style((FONT, 15))
        .axis_desc_style((FONT, 16))
        .draw()
        .map_err(pe)?;
    for iy in 0..ny {
        for ix in 0..nx {
            let (x0, y0) = (ix as f64 - 0.5, iy as f64 - 0.5);
            let fill = (cells.color)(ix, iy);
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(x0, y0), (x0 + 1.0, y0 + 1.0)],
                    fill.filled(),
                )))
                .map_err(pe)?;
            // dark text on light cells, white on dark ones
            let light =
                0.299 * f64::from(fill.0) + 0.587 * f64::from(fill.1) + 0.114 * f64::from(fill.2)
                    > 110.0;
            let ink = if light { BLACK } else { WHITE };
            let note = (cells.note)(ix, iy);
            let at = |dy: f64| (x0 + 0.5, y0 + 0.5 + dy);
            let dy = if note.is_empty() { 0.0 } else { 0.12 };
            let font = |size: u32| {
                (FONT, size)
                    .into_font()
                    .color(&ink)
                    .pos(Pos::new(HPos::Center, VPos::Center))
            };
            chart
                .draw_series(std::iter::once(Text::new(
                    (cells.label)(ix, iy),
                    at(dy),
                    font(14),
                )))
                .map_err(pe)?;
            if !note.is_empty() {
                chart
                    .draw_series(std::iter::once(Text::new(note, at(-0.18), font(11))))
                    .map_err(pe)?;
            }
        }
    }
    if let Some(inside) = cells.inside {
        let edge = |a: (f64, f64), b: (f64, f64)| {
            PathElement::new(vec![a, b], ShapeStyle::from(&BLACK).stroke_width(4))
        };
        let mut segs = Vec::new();
        for iy in 0..ny {
            for ix in 0..nx {
                let here = inside(ix, iy);
                let (x0, y0) = (ix as f64 - 0.5, iy as f64 - 0.5);
                if ix + 1 < nx && here != inside(ix + 1, iy) {
                    segs.push(edge((x0 + 1.0, y0), (x0 + 1.0, y0 + 1.0)));
                }
                if iy + 1 < ny && here != inside(ix, iy + 1) {
                    segs.push(edge((x0, y0 + 1.0), (x0 + 1.0, y0 + 1.0)));
                }
            }
        }
        chart.draw_series(segs).map_err(pe)?;
    }
    Ok(())
}

/// A vertical colour bar: `color(v)` for v from `lo` (bottom) to `hi` (top), ticks labelled
/// with `label`.
pub(super) fn colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    (lo, hi): (f64, f64),
    color: &dyn Fn(f64) -> RGBColor,
    label: &dyn Fn(f64) -> String,
) -> Result<()> {
    let pe = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("drawing: {e:?}");
    let (_, h) = area.dim_in_pixel();
    let (x0, x1) = (20, 45);
    let (y0, y1) = (40i32, h as i32 - 30);
    let steps = 100;
    for k in 0..steps {
        let f = k as f64 / steps as f64;
        let ya = y1 - ((y1 - y0) as f64 * f) as i32;
        let yb = y1 - ((y1 - y0) as f64 * (f + 1.0 / steps as f64)) as i32;
        area.draw(&Rectangle::new(
            [(x0, yb), (x1, ya)],
            color(lo + f * (hi - lo)).filled(),
        ))
        .map_err(pe)?;
    }
    area.draw(&Rectangle::new([(x0, y0), (x1, y1)], BLACK.stroke_width(1)))
        .map_err(pe)?;
    let font = (FONT, 14).into_font().color(&BLACK);
    for k in 0..=4 {
        let v = lo + (hi - lo) * k as f64 / 4.0;
        let y = y1 - ((y1 - y0) as f64 * k as f64 / 4.0) as i32;
        area.draw(&PathElement::new(
            vec![(x1, y), (x1 + 5, y)],
            BLACK.stroke_width(1),
        ))
        .map_err(pe)?;
        area.draw(&Text::new(
            label(v),
            (x1 + 8, y),
            font.clone().pos(Pos::new(HPos::Left, VPos::Center)),
        ))
        .map_err(pe)?;
    }
    // the title over the bar, on two lines of about 18 characters if it is longer
    let mut lines = vec![String::new()];
    for word in title.split(' ') {
        let room = lines.len() < 2;
        let last = lines.last_mut().expect("a line");
        if !last.is_empty() && last.len() + word.len() > 18 && room {
            lines.push(word.to_string());
        } else {
            if !last.is_empty() {
                last.push(' ');
            }
            last.push_str(word);
        }
    }
    let top = 12 - 8 * (lines.len() as i32 - 1);
    for (i, l) in lines.iter().enumerate() {
        area.draw(&Text::new(
            l.clone(),
            (5, top + 16 * i as i32),
            (FONT, 14).into_font().color(&BLACK),
        ))
        .map_err(pe)?;
    }
    Ok(())
}

/// The top row: one lifted-rate panel per variant, the 95 % boundary and the timeouts per
/// cell.
fn draw_rates<DB: DrawingBackend>(top: &DrawingArea<DB, Shift>, m: &MapData) -> Result<()> {
    let cols = m.grids.len().max(1);
    let top_cells = top.split_evenly((1, cols));
    for (g, area) in m.grids.iter().zip(&top_cells) {
        let (n, l, t) = (
            RateGrid::total(&g.runs),
            RateGrid::total(&g.lifted),
            RateGrid::total(&g.timeout),
        );
        let via = if t > 0 {
            format!(" ({t} via timeout)")
        } else {
            String::new()
        };
        let title = format!("{}: {l}/{n} lifted{via}", g.variant);
        let inside = |ix: usize, iy: usize| g.rate(ix, iy) >= SUCCESS_LEVEL;
        let label = |ix: usize, iy: usize| {
            let r = g.rate(ix, iy);
            if r.is_finite() {
                format!("{:.0}", 100.0 * r)
            } else {
                "–".into()
            }
        };
        let note = |ix: usize, iy: usize| match g.timeout[iy][ix] {
            0 => String::new(),
            k => format!("{k} t/o"),
        };
        let cells = Cells {
            color: &|ix, iy| rate_color(g.rate(ix, iy)),
            label: &label,
            note: &note,
            inside: Some(&inside),
        };
        heat_panel(area, &title, &m.axes(), &cells)?;
    }
    Ok(())
}

/// The bottom row: each variant's lifted rate minus the baseline's, in points.
fn draw_differences<DB: DrawingBackend>(
    bottom: &DrawingArea<DB, Shift>,
    m: &MapData,
    others: &[&RateGrid],
    b: &RateGrid,
) -> Result<()> {
    let cols = m.grids.len().max(1);
    let cells_area = bottom.split_evenly((1, cols));
    for (g, area) in others.iter().zip(&cells_area) {
        let d = |ix: usize, iy: usize| g.rate(ix, iy) - b.rate(ix, iy);
        let label = |ix: usize, iy: usize| {
            let v = d(ix, iy);
            if v.is_finite() {
                format!("{:+.0}", 100.0 * v)
            } else {
                "–".into()
            }
        };
        let cells = Cells {
            color: &|ix, iy| diff_color(d(ix, iy)),
            label: &label,
            note: &|_, _| String::new(),
            inside: None,
        };
        heat_panel(
            area,
            &format!("{} − {} (points)", g.variant, b.variant),
            &m.axes(),
            &cells,
        )?;
    }
    Ok(())
}
/// The frame of a heat-map figure on a white page: the title (shrunk to fit, not below 16 px)
/// and the caption line; the areas below them for the panels and, at the right, the colour
/// bars.
pub(super) fn frame<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    caption: &str,
) -> Result<(DrawingArea<DB, Shift>, DrawingArea<DB, Shift>)> {
    let pe = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("drawing: {e:?}");
    root.fill(&WHITE).map_err(pe)?;
    let w = root.dim_in_pixel().0;
    let mut size = 24;
    while size > 16 {
        let font: TextStyle = (FONT, size).into_font().into();
        match root.estimate_text_size(title, &font) {
            Ok((tw, _)) if tw + 20 > w => size -= 1,
            _ => break,
        }
    }
    let root = root.titled(title, (FONT, size)).map_err(pe)?;
    let (block, root) = root.split_vertically(26);
    block
        .draw(&Text::new(
            caption.to_string(),
            (block.dim_in_pixel().0 as i32 / 2, 2),
            (FONT, 16)
                .into_font()
                .color(&RGBColor(60, 60, 60))
                .pos(Pos::new(HPos::Center, VPos::Top)),
        ))
        .map_err(pe)?;
    let (w, _) = root.dim_in_pixel();
    Ok(root.split_horizontally(w.saturating_sub(BAR_STRIP)))
}

/// An area split into a top and a bottom half, or the whole area and an empty one.
pub(super) fn halves<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    two: bool,
) -> (DrawingArea<DB, Shift>, DrawingArea<DB, Shift>) {
    let (w, h) = area.dim_in_pixel();
    if two {
        area.split_vertically(h / 2)
    } else {
        (area.clone(), area.clone().shrink((0, 0), (w, h)))
    }
}

/// Draws the map on any backend: one rate panel per variant (top row), one difference panel
/// per variant against `baseline` (bottom row), the colour bars at the right.
pub fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    m: &MapData,
    baseline: &str,
    caption: &str,
) -> Result<()> {
    let title = format!(
        "Robustness map: lifted rate per cell (%), black line at {:.0} %",
        100.0 * SUCCESS_LEVEL
    );
    let (root, bars) = frame(root, &title, caption)?;
    let base = m.grids.iter().find(|g| g.variant == baseline);
    let others: Vec<&RateGrid> = m.grids.iter().filter(|g| g.variant != baseline).collect();
    let two_rows = base.is_some() && !others.is_empty();
    let (top, bottom) = halves(&root, two_rows);
    draw_rates(&top, m)?;
    let (bar_top, bar_bottom) = halves(&bars, two_rows);
    colour_bar(&bar_top, "lifted (%)", (0.0, 1.0), &rate_color, &|v| {
        format!("{:.0}", 100.0 * v)
    })?;
    if let (true, Some(b)) = (two_rows, base) {
        draw_differences(&bottom, m, &others, b)?;
        colour_bar(
            &bar_bottom,
            &format!("− {baseline} (points)"),
            (-1.0, 1.0),
            &diff_color,
            &|v| format!("{:+.0}", 100.0 * v),
        )?;
    }
    Ok(())
}

/// The map with its baseline and caption, as a [`Drawing`].
struct MapFigure<'a> {
    m: &'a MapData,
    baseline: &'a str,
    caption: &'a str,
}

impl Drawing for MapFigure<'_> {
    fn name(&self) -> &str {
        "robustness_map"
    }
    /// The other figures' 1200 × 800, wider for more than three variants.
    fn size(&self) -> (u32, u32) {
        ((400 * self.m.grids.len() as u32 + BAR_STRIP).max(1200), 800)
    }
    fn draw_on<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        draw(root, self.m, self.baseline, self.caption)
    }
}

/// Writes `<dir>/robustness_map.png` and/or `.svg`.
pub fn render(
    m: &MapData,
    baseline: &str,
    caption: &str,
    dir: &Path,
    format: Format,
) -> Result<Vec<PathBuf>> {
    render_drawing(
        &MapFigure {
            m,
            baseline,
            caption,
        },
        dir,
        format,
    )
}

/// The axes the user asked for exist in the sweep's runs table (checked before anything is
/// drawn, like `--metric`).
pub fn check_axes(
    inp: &super::data::Inputs,
    opts: &super::Options,
) -> std::result::Result<(), String> {
    let Some(runs) = &inp.table else {
        return Err("robustness_map: --map-x/--map-y need a sweep folder (runs.parquet)".into());
    };
    match (&opts.map_x, &opts.map_y) {
        (Some(x), Some(y)) => map_data(runs, x, y).map(|_| ()).map_err(|e| e.to_string()),
        _ => Err("robustness_map: give both --map-x and --map-y".into()),
    }
}

/// The caption of a map over `x` × `y`: the scenario files, the runs, and what each cell
/// pools (the seeds and the other varying axes).
pub(super) fn pooled_caption(runs: &Frame, x: &str, y: &str) -> String {
    let rest: Vec<String> = varying_axes(runs)
        .into_iter()
        .filter(|a| *a != x && *a != y)
        .map(|s| axis_label(&s))
        .collect();
    let mut scen = runs.str("scenario").unwrap_or_default();
    scen.sort();
    scen.dedup();
    let mut caption = format!(
        "{} · {} runs",
        if scen.is_empty() {
            "sweep".into()
        } else {
            scen.join(", ")
        },
        runs.height()
    );
    caption.push_str(&if rest.is_empty() {
        " · over the seeds".to_string()
    } else {
        format!(" · marginalised over the seeds and {}", rest.join(", "))
    });
    caption
}

/// The map's axes: `--map-x` and `--map-y`, or the first two axis columns that vary.
pub(super) fn map_axes(
    runs: &Frame,
    opts: &super::Options,
) -> std::result::Result<(String, String), String> {
    let axes = varying_axes(runs);
    match (&opts.map_x, &opts.map_y) {
        (Some(x), Some(y)) => Ok((x.clone(), y.clone())),
        (None, None) if axes.len() >= 2 => Ok((axes[0].clone(), axes[1].clone())),
        (None, None) => Err(format!(
            "needs a sweep with two or more axes that vary (this one has {}{})",
            axes.len(),
            if axes.is_empty() {
                String::new()
            } else {
                format!(": {}", axes.join(", "))
            }
        )),
        _ => Err("give both --map-x and --map-y".into()),
    }
}

/// The map of a sweep's runs table over the axes of `opts` (default: the first two axis
/// columns that vary); `Err(reason)` when the inputs cannot give one (the figure is then
/// skipped with that reason, or, for axes the user asked for, the reason names them).
pub fn from_inputs(
    inp: &super::data::Inputs,
    opts: &super::Options,
    out: &Path,
    format: Format,
) -> std::result::Result<Vec<PathBuf>, String> {
    let Some(runs) = &inp.table else {
        return Err("needs a sweep's runs.parquet".into());
    };
    let (x, y) = map_axes(runs, opts)?;
    let m = map_data(runs, &x, &y).map_err(|e| e.to_string())?;
    let mut caption = pooled_caption(runs, &x, &y);
    let t: usize = m.grids.iter().map(|g| RateGrid::total(&g.timeout)).sum();
    if t > 0 {
        caption.push_str(&format!(" · \"n t/o\": lifted after entering the post-impact mode at the intermediate timeout ({t} runs)"));
    }
    let baseline = opts.map_baseline.as_deref().unwrap_or("no-rs");
    render(&m, baseline, &caption, out, format).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::polars::prelude::*;

    /// 2 × 2 cells × 2 variants × 4 seeds with known outcomes.
    fn runs() -> Frame {
        let mut x = Vec::new();
        let mut y = Vec::new();
        let mut v = Vec::new();
        let mut o = Vec::new();
        for (xi, yi) in [(0.0, 1.0), (0.01, 1.0), (0.0, 2.0), (0.01, 2.0)] {
            for var in ["open-loop", "no-rs"] {
                for seed in 0..4 {
                    x.push(xi);
                    y.push(yi);
                    v.push(var);
                    // open-loop lifts everywhere but 1 seed at (0.01, 2); no-rs fails at y = 2
                    let lifted = match var {
                        "open-loop" => !(xi > 0.0 && yi > 1.5 && seed == 0),
                        _ => yi < 1.5,
                    };
                    o.push(if lifted { "lifted" } else { "off_target" });
                }
            }
        }
        let df = DataFrame::new_infer_height(vec![
            Column::new("perturbations.box_offset_y".into(), x),
            Column::new("ante.impact_speed_scale".into(), y),
            Column::new("variant".into(), v),
            Column::new("outcome".into(), o),
        ])
        .unwrap();
        Frame::from_frame(df)
    }

    #[test]
    fn counts_per_cell_and_variant_and_renders_a_non_blank_png() {
        let r = runs();
        assert_eq!(
            axis_columns(&r),
            ["perturbations.box_offset_y", "ante.impact_speed_scale"]
        );
        let m = map_data(&r, "perturbations.box_offset_y", "ante.impact_speed_scale").unwrap();
        assert_eq!(
            (m.xs.clone(), m.ys.clone()),
            (vec![0.0, 0.01], vec![1.0, 2.0])
        );
        let ol = &m.grids[0];
        assert_eq!(ol.variant, "open-loop");
        assert_eq!(ol.rate(1, 1), 0.75);
        assert_eq!(ol.rate(0, 1), 1.0);
        assert_eq!(m.grids[1].rate(0, 1), 0.0);
        assert_eq!(m.grids[1].rate(1, 0), 1.0);
        let e = map_data(&r, "setup.box_mass", "ante.impact_speed_scale").unwrap_err();
        assert!(e.to_string().contains("not an axis"), "{e}");
        let dir = std::env::temp_dir().join(format!("refspread-map-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let files = render(&m, "no-rs", "test", &dir, Format::Both).unwrap();
        assert_eq!(files.len(), 2);
        let img = image::open(&files[0]).unwrap().to_rgb8();
        let distinct: std::collections::HashSet<[u8; 3]> = img.pixels().map(|p| p.0).collect();
        assert!(
            distinct.len() > 20,
            "a blank image: {} colours",
            distinct.len()
        );
        std::fs::remove_dir_all(&dir).ok();
    }
}
