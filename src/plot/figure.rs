//! A small figure description on top of plotters: panels of line series (solid or dashed),
//! vertical markers (τ), shaded bands (controller modes), stacked bars and box plots, a
//! figure-wide legend strip and an optional mode bar, rendered to PNG (bundled font) and SVG.

use super::Format;
use crate::outcome::Outcome;
use anyhow::{anyhow, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::{Path, PathBuf};

/// Image size (px).
pub const WIDTH: u32 = 1200;
pub const HEIGHT: u32 = 800;
/// Font sizes (px).
pub const TITLE_SIZE: u32 = 30;
pub const CAPTION_SIZE: u32 = 25;
pub const LABEL_SIZE: u32 = 24;
const FONT: &str = "sans-serif";

pub const BLACK_: RGBColor = RGBColor(0, 0, 0);
pub const GREY: RGBColor = RGBColor(110, 110, 110);
/// Component colours (x, y, z).
pub const XYZ_COLORS: [RGBColor; 3] = [
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(31, 119, 180),
];
/// Qualitative palette (tab10).
pub const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

pub fn palette(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// Colour of a controller mode.
pub fn mode_color(mode: &str) -> RGBColor {
    match mode {
        "ante" => RGBColor(31, 119, 180),
        "intermediate" => RGBColor(255, 165, 0),
        "post" => RGBColor(44, 160, 44),
        _ => RGBColor(150, 150, 150),
    }
}

/// The colour of an outcome, the same in every figure (README "Outcomes and metrics"):
/// successes ([`crate::outcome::OutcomeClass::Success`]) in greens, task failures in warm and other hues,
/// software failures grey and black (checked by the test below).
pub fn outcome_color(o: Outcome) -> RGBColor {
    match o {
        Outcome::Lifted => RGBColor(44, 160, 44),
        Outcome::Ok => RGBColor(152, 223, 138),
        Outcome::OffTarget => RGBColor(255, 187, 120),
        Outcome::Slipped => RGBColor(255, 127, 14),
        Outcome::Dropped => RGBColor(214, 39, 40),
        Outcome::NoFullContact => RGBColor(148, 103, 189),
        Outcome::InfeasiblePostState => RGBColor(23, 190, 207),
        Outcome::QpFailures => RGBColor(205, 165, 0),
        Outcome::QpFailed => RGBColor(140, 86, 75),
        Outcome::Diverged => RGBColor(227, 119, 194),
        Outcome::Error => RGBColor(127, 127, 127),
        Outcome::Panicked => RGBColor(0, 0, 0),
    }
}

/// Something drawn on any plotters backend, written as `<name>.png` / `.svg` by [`render`].
pub trait Drawing {
    /// File stem.
    fn name(&self) -> &str;
    /// Image size (px).
    fn size(&self) -> (u32, u32) {
        (WIDTH, HEIGHT)
    }
    fn draw_on<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>;
}

impl Drawing for Figure {
    fn name(&self) -> &str {
        &self.name
    }
    fn draw_on<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        self.draw(root)
    }
}

/// Writes `<dir>/<name>.png` and/or `.svg` of a drawing.
pub fn render(d: &impl Drawing, dir: &Path, format: Format) -> Result<Vec<PathBuf>> {
    super::register_fonts();
    let mut out = Vec::new();
    // atomic like every output: the PNG drawn to write_atomic's temporary file (by path: its
    // `.png` extension picks the encoder), the SVG to a string
    if format.png() {
        let p = dir.join(format!("{}.png", d.name()));
        crate::output::write_atomic(&p, |f, tmp| {
            drop(f);
            let root = BitMapBackend::new(tmp, d.size()).into_drawing_area();
            d.draw_on(&root)?;
            root.present().map_err(|e| anyhow!("{}: {e}", p.display()))
        })?;
        out.push(p);
    }
    if format.svg() {
        let p = dir.join(format!("{}.svg", d.name()));
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, d.size()).into_drawing_area();
            d.draw_on(&root)?;
            root.present()
                .map_err(|e| anyhow!("{}: {e}", p.display()))?;
        }
        crate::output::write_bytes_atomic(&p, svg.as_bytes())?;
        out.push(p);
    }
    Ok(out)
}

/// One line (NaN values break it into segments).
#[derive(Clone, Debug)]
pub struct Series {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub color: RGBColor,
    pub dashed: bool,
    pub width: u32,
    /// Draw each point as this marker, without a line.
    pub marker: Option<Marker>,
}

/// A point marker shape.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Marker {
    Circle,
    Square,
    Triangle,
    Diamond,
    Cross,
}

impl Marker {
    /// One shape per index (variants).
    pub const ALL: [Marker; 5] = [
        Marker::Circle,
        Marker::Square,
        Marker::Triangle,
        Marker::Diamond,
        Marker::Cross,
    ];
}

impl Series {
    pub fn new(x: Vec<f64>, y: Vec<f64>, color: RGBColor) -> Series {
        Series {
            x,
            y,
            color,
            dashed: false,
            width: 2,
            marker: None,
        }
    }

    /// Points drawn as markers (a scatter), not joined.
    pub fn points(x: Vec<f64>, y: Vec<f64>, color: RGBColor, marker: Marker) -> Series {
        Series {
            marker: Some(marker),
            ..Series::new(x, y, color)
        }
    }

    /// A horizontal line at `y` over `[x0, x1]`.
    pub fn hline(x0: f64, x1: f64, y: f64, color: RGBColor) -> Series {
        Series::new(vec![x0, x1], vec![y, y], color)
    }

    pub fn dashed(mut self) -> Series {
        self.dashed = true;
        self
    }

    pub fn width(mut self, w: u32) -> Series {
        self.width = w;
        self
    }

    /// Runs of consecutive finite points.
    fn segments(&self) -> Vec<Vec<(f64, f64)>> {
        let mut out = Vec::new();
        let mut cur = Vec::new();
        for (&x, &y) in self.x.iter().zip(&self.y) {
            if x.is_finite() && y.is_finite() {
                cur.push((x, y));
            } else if !cur.is_empty() {
                out.push(std::mem::take(&mut cur));
            }
        }
        if !cur.is_empty() {
            out.push(cur);
        }
        out
    }
}

/// A vertical marker line with an optional label at its top.
#[derive(Clone, Debug)]
pub struct VLine {
    pub x: f64,
    pub label: String,
    pub color: RGBColor,
}

/// A shaded x interval.
#[derive(Clone, Debug)]
pub struct Band {
    pub x0: f64,
    pub x1: f64,
    pub color: RGBColor,
}

/// What a panel shows.
#[derive(Clone, Debug)]
pub enum Content {
    Lines(Vec<Series>),
    /// Stacked bars: one bar per category, one stack layer per `(colour, counts)`.
    Bars {
        categories: Vec<String>,
        layers: Vec<(RGBColor, Vec<f64>)>,
    },
    /// One box (quartiles, 1.5 IQR whiskers, outliers) per category, with the samples jittered.
    Boxes {
        categories: Vec<String>,
        samples: Vec<Vec<f64>>,
        colors: Vec<RGBColor>,
        /// Per-sample dot colours (e.g. by outcome); the box colour if empty.
        sample_colors: Vec<Vec<RGBColor>>,
        /// A horizontal ceiling line `(y, label)` (e.g. the largest possible value).
        ceiling: Option<(f64, String)>,
    },
    /// Per category: the samples as dots (coloured per sample), and a black median marker with
    /// its interval `(median, lo, hi)`; a zero line.
    Intervals {
        categories: Vec<String>,
        samples: Vec<Vec<f64>>,
        sample_colors: Vec<Vec<RGBColor>>,
        /// Samples drawn with a black ring (e.g. the pair's baseline run failed).
        sample_rings: Vec<Vec<bool>>,
        intervals: Vec<Option<(f64, f64, f64)>>,
    },
}

#[derive(Clone, Debug)]
pub struct Panel {
    pub caption: String,
    pub x_label: String,
    pub y_label: String,
    pub content: Content,
    pub vlines: Vec<VLine>,
    pub bands: Vec<Band>,
    pub x_range: Option<(f64, f64)>,
    pub y_range: Option<(f64, f64)>,
    /// Logarithmic y axis (values ≤ 0 are not drawn; `y_range` is in data units).
    pub log_y: bool,
}

impl Panel {
    pub fn lines(caption: &str, x_label: &str, y_label: &str, series: Vec<Series>) -> Panel {
        Panel {
            caption: caption.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            content: Content::Lines(series),
            vlines: Vec::new(),
            bands: Vec::new(),
            x_range: None,
            y_range: None,
            log_y: false,
        }
    }

    pub fn log_y(mut self) -> Panel {
        self.log_y = true;
        self
    }

    pub fn y_range(mut self, a: f64, b: f64) -> Panel {
        self.y_range = Some((a, b));
        self
    }

    pub fn with_content(caption: &str, x_label: &str, y_label: &str, content: Content) -> Panel {
        Panel {
            content,
            ..Panel::lines(caption, x_label, y_label, Vec::new())
        }
    }

    pub fn vline(mut self, x: f64, label: &str, color: RGBColor) -> Panel {
        self.vlines.push(VLine {
            x,
            label: label.into(),
            color,
        });
        self
    }

    pub fn x_range(mut self, a: f64, b: f64) -> Panel {
        self.x_range = Some((a, b));
        self
    }

    fn data_ranges(&self) -> ((f64, f64), (f64, f64)) {
        let mut xr = (f64::INFINITY, f64::NEG_INFINITY);
        let mut yr = (f64::INFINITY, f64::NEG_INFINITY);
        let add = |r: &mut (f64, f64), v: f64| {
            if v.is_finite() {
                r.0 = r.0.min(v);
                r.1 = r.1.max(v);
            }
        };
        match &self.content {
            Content::Lines(series) => {
                let (x0, x1) = self.x_range.unwrap_or((f64::NEG_INFINITY, f64::INFINITY));
                for s in series {
                    // x over the whole series (a log axis hides zeros, not the time span)
                    if let (Some(&a), Some(&b)) = (s.x.first(), s.x.last()) {
                        add(&mut xr, a);
                        add(&mut xr, b);
                    }
                    for (&x, &y) in s.x.iter().zip(&s.y) {
                        if x.is_finite() && y.is_finite() {
                            add(&mut xr, x);
                            if x >= x0 && x <= x1 {
                                add(&mut yr, y);
                            }
                        }
                    }
                }
            }
            Content::Bars { categories, layers } => {
                xr = (-0.5, categories.len().max(1) as f64 - 0.5);
                yr = (0.0, 0.0);
                for i in 0..categories.len() {
                    let total: f64 = layers
                        .iter()
                        .map(|l| l.1.get(i).copied().unwrap_or(0.0))
                        .sum();
                    yr.1 = yr.1.max(total);
                }
                if yr.1 <= 0.0 {
                    yr.1 = 1.0;
                }
                return (xr, (0.0, yr.1 * 1.1));
            }
            Content::Boxes {
                categories,
                samples,
                ceiling,
                ..
            } => {
                xr = (-0.5, categories.len().max(1) as f64 - 0.5);
                for s in samples {
                    for &v in s {
                        add(&mut yr, v);
                    }
                }
                if let Some((c, _)) = ceiling {
                    add(&mut yr, *c);
                }
                let r = pad(yr);
                return (xr, r);
            }
            Content::Intervals {
                categories,
                samples,
                intervals,
                ..
            } => {
                xr = (-0.5, categories.len().max(1) as f64 - 0.5);
                for s in samples {
                    for &v in s {
                        add(&mut yr, v);
                    }
                }
                for (m, lo, hi) in intervals.iter().flatten() {
                    for v in [*m, *lo, *hi] {
                        add(&mut yr, v);
                    }
                }
                add(&mut yr, 0.0);
                return (xr, pad(yr));
            }
        }
        if let Some(r) = self.x_range {
            let i = (r.0.max(xr.0), r.1.min(xr.1));
            xr = if i.1 > i.0 { i } else { r };
        }
        (pad_x(xr), pad(yr))
    }
}

fn pad_x(r: (f64, f64)) -> (f64, f64) {
    if !(r.0.is_finite() && r.1.is_finite()) {
        return (0.0, 1.0);
    }
    if r.1 - r.0 <= 0.0 {
        return (r.0 - 0.5, r.1 + 0.5);
    }
    r
}

fn pad(r: (f64, f64)) -> (f64, f64) {
    if !(r.0.is_finite() && r.1.is_finite()) {
        return (0.0, 1.0);
    }
    let w = r.1 - r.0;
    if w <= 1e-12 * r.0.abs().max(r.1.abs()).max(1e-12) {
        let d = (r.0.abs() * 0.1).max(1e-3);
        return (r.0 - d, r.1 + d);
    }
    (r.0 - 0.06 * w, r.1 + 0.06 * w)
}

fn log10_or_nan(v: f64) -> f64 {
    if v > 0.0 {
        v.log10()
    } else {
        f64::NAN
    }
}

/// The panel with its y values (samples, intervals, ceiling, y range) in log10 units, for a
/// logarithmic axis drawn on a linear chart.
fn to_log(p: &Panel) -> Panel {
    let mut q = p.clone();
    let l = |v: &mut Vec<f64>| v.iter_mut().for_each(|y| *y = log10_or_nan(*y));
    match &mut q.content {
        Content::Lines(series) => series.iter_mut().for_each(|s| l(&mut s.y)),
        Content::Boxes {
            samples, ceiling, ..
        } => {
            samples.iter_mut().for_each(l);
            if let Some((c, _)) = ceiling {
                *c = log10_or_nan(*c);
            }
        }
        Content::Intervals {
            samples, intervals, ..
        } => {
            samples.iter_mut().for_each(l);
            for (m, lo, hi) in intervals.iter_mut().flatten() {
                for v in [m, lo, hi] {
                    *v = log10_or_nan(*v);
                }
            }
        }
        Content::Bars { .. } => {}
    }
    q.y_range = p.y_range.map(|(a, b)| (log10_or_nan(a), log10_or_nan(b)));
    q
}

/// The y range of a logarithmic panel (log10 units) widened to whole decades when it spans
/// more than one, so every decade has a tick.
fn log_range(r: (f64, f64)) -> (f64, f64) {
    // at most six decades below the largest value (exact zeros would stretch the axis)
    let r = (r.0.max(r.1 - 6.0), r.1);
    if r.1 - r.0 > 1.0 {
        (r.0.floor(), r.1.ceil())
    } else {
        // less than a decade: a little room, ticks inside
        let w = (r.1 - r.0).max(0.1);
        (r.0 - 0.06 * w, r.1 + 0.06 * w)
    }
}

/// A legend entry of the figure's legend strip.
#[derive(Clone, Debug)]
pub struct LegendEntry {
    pub label: String,
    pub color: RGBColor,
    pub dashed: bool,
    /// A filled square instead of a line (bars, bands).
    pub filled: bool,
    /// A point marker instead of a line (scatters).
    pub marker: Option<Marker>,
}

impl LegendEntry {
    pub fn line(label: &str, color: RGBColor) -> LegendEntry {
        LegendEntry {
            label: label.into(),
            color,
            dashed: false,
            filled: false,
            marker: None,
        }
    }

    pub fn marker(label: &str, color: RGBColor, marker: Marker) -> LegendEntry {
        LegendEntry {
            marker: Some(marker),
            ..LegendEntry::line(label, color)
        }
    }

    pub fn dashed(label: &str, color: RGBColor) -> LegendEntry {
        LegendEntry {
            dashed: true,
            ..LegendEntry::line(label, color)
        }
    }

    pub fn filled(label: &str, color: RGBColor) -> LegendEntry {
        LegendEntry {
            filled: true,
            ..LegendEntry::line(label, color)
        }
    }
}

/// Mode segments `(t0, t1, mode)` drawn as a bar over the panels (thesis Fig 3.14).
#[derive(Clone, Debug)]
pub struct ModeBar {
    pub segments: Vec<(f64, f64, String)>,
}

/// A whole figure (one file per format).
#[derive(Clone, Debug)]
pub struct Figure {
    /// File stem.
    pub name: String,
    pub title: String,
    pub panels: Vec<Panel>,
    /// (rows, columns).
    pub grid: (usize, usize),
    pub legend: Vec<LegendEntry>,
    pub mode_bar: Option<ModeBar>,
    /// A caption line under the title: the run identity, dropped runs.
    pub subtitle: String,
}

impl Figure {
    pub fn new(name: &str, title: &str, panels: Vec<Panel>, grid: (usize, usize)) -> Figure {
        Figure {
            name: name.into(),
            title: title.into(),
            panels,
            grid,
            legend: Vec::new(),
            mode_bar: None,
            subtitle: String::new(),
        }
    }

    /// Sets the caption line under the title.
    pub fn subtitle(mut self, s: &str) -> Figure {
        self.subtitle = s.into();
        self
    }

    /// A figure of a catalogued kind, named and titled from [`super::catalog::FIGURES`].
    pub fn of(
        kind: super::catalog::FigureKind,
        panels: Vec<Panel>,
        grid: (usize, usize),
    ) -> Figure {
        Figure::new(kind.name(), &kind.title(), panels, grid)
    }

    pub fn legend(mut self, legend: Vec<LegendEntry>) -> Figure {
        self.legend = legend;
        self
    }

    /// Writes `<dir>/<name>.png` and/or `.svg`.
    pub fn render(&self, dir: &Path, format: Format) -> Result<Vec<PathBuf>> {
        render(self, dir, format)
    }

    /// Draws the figure on any plotters backend.
    pub fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        root.fill(&WHITE).map_err(pe)?;
        let (w, h) = root.dim_in_pixel();
        // the title's size, shrunk (not below the label size) until it fits the width
        let mut size = TITLE_SIZE;
        while size > 20 {
            let font: TextStyle = (FONT, size).into_font().into();
            match root.estimate_text_size(&self.title, &font) {
                Ok((tw, _)) if tw + 20 > w => size -= 1,
                _ => break,
            }
        }
        let title_font = (FONT, size).into_font();
        let root_t = root
            .margin(6, 0, 0, 0)
            .titled(&self.title, title_font)
            .map_err(pe)?;
        let root_t = if self.subtitle.is_empty() {
            root_t
        } else {
            // one line if it fits at 20 px, else wrapped at its " · " separators
            let size = LABEL_SIZE - 4;
            let font: TextStyle = (FONT, size).into_font().into();
            let fits = |t: &str| {
                root_t
                    .estimate_text_size(t, &font)
                    .map_or(true, |(tw, _)| tw + 20 <= w)
            };
            let mut lines: Vec<String> = Vec::new();
            for part in self.subtitle.split(" · ") {
                match lines.last_mut() {
                    Some(l) if fits(&format!("{l} · {part}")) => {
                        l.push_str(" · ");
                        l.push_str(part);
                    }
                    _ => lines.push(part.to_string()),
                }
            }
            let line_h = size + 4;
            let (block, rest) = root_t.split_vertically(line_h * lines.len() as u32 + 6);
            let font = (FONT, size).into_font().color(&RGBColor(60, 60, 60));
            for (k, l) in lines.iter().enumerate() {
                block
                    .draw(&Text::new(
                        l.clone(),
                        (w as i32 / 2, 2 + (line_h * k as u32) as i32),
                        font.clone().pos(Pos::new(HPos::Center, VPos::Top)),
                    ))
                    .map_err(pe)?;
            }
            rest
        };
        // legend strip at the bottom
        let legend_rows = self.legend_layout(&root_t, w).len();
        let legend_h = if legend_rows == 0 {
            0
        } else {
            10 + 30 * legend_rows as u32
        };
        let (_, h_t) = root_t.dim_in_pixel();
        let (body, legend_area) = root_t.split_vertically(h_t.saturating_sub(legend_h).max(h / 4));
        let body = match &self.mode_bar {
            Some(bar) => {
                let (top, rest) = body.split_vertically(70);
                let xr = self
                    .panels
                    .first()
                    .map(|p| p.data_ranges().0)
                    .unwrap_or((0.0, 1.0));
                draw_mode_bar(&top, bar, xr)?;
                rest
            }
            None => body,
        };
        let (rows, cols) = self.grid;
        let areas = body.split_evenly((rows.max(1), cols.max(1)));
        for (panel, area) in self.panels.iter().zip(areas.iter()) {
            draw_panel(area, panel)?;
        }
        if legend_h > 0 {
            self.draw_legend(&legend_area, w)?;
        }
        Ok(())
    }

    /// Legend entries laid out in rows: `(row, x offset, entry)`.
    fn legend_layout<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        w: u32,
    ) -> Vec<Vec<(i32, usize)>> {
        let font: TextStyle = (FONT, LABEL_SIZE).into_font().into();
        let mut rows: Vec<Vec<(i32, usize)>> = Vec::new();
        let mut x = 20i32;
        for (i, e) in self.legend.iter().enumerate() {
            let tw = area
                .estimate_text_size(&e.label, &font)
                .map(|s| s.0 as i32)
                .unwrap_or(10 * e.label.len() as i32);
            let item = 40 + tw + 28;
            if rows.is_empty() || (x + item > w as i32 - 20 && x > 20) {
                rows.push(Vec::new());
                x = 20;
            }
            rows.last_mut().unwrap().push((x, i));
            x += item;
        }
        rows
    }

    fn draw_legend<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>, w: u32) -> Result<()> {
        let font = (FONT, LABEL_SIZE).into_font().color(&BLACK);
        let rows = self.legend_layout(area, w);
        for (r, row) in rows.iter().enumerate() {
            // centre the row
            let last = row.last().map(|&(x, i)| {
                let tw = area
                    .estimate_text_size(&self.legend[i].label, &font)
                    .map(|s| s.0 as i32)
                    .unwrap_or(0);
                x + 40 + tw
            });
            let shift = ((w as i32 - last.unwrap_or(0)) / 2 - 20).max(0);
            let y = 8 + 30 * r as i32 + 12;
            for &(x, i) in row {
                let e = &self.legend[i];
                let x = x + shift;
                if let Some(m) = e.marker {
                    draw_marker(area, (x + 15, y), m, e.color)?;
                } else if e.filled {
                    area.draw(&Rectangle::new(
                        [(x, y - 9), (x + 30, y + 9)],
                        e.color.mix(0.7).filled(),
                    ))
                    .map_err(pe)?;
                } else if e.dashed {
                    for k in 0..3 {
                        let x0 = x + k * 12;
                        area.draw(&PathElement::new(
                            vec![(x0, y), (x0 + 7, y)],
                            e.color.stroke_width(3),
                        ))
                        .map_err(pe)?;
                    }
                } else {
                    area.draw(&PathElement::new(
                        vec![(x, y), (x + 30, y)],
                        e.color.stroke_width(3),
                    ))
                    .map_err(pe)?;
                }
                area.draw(&Text::new(
                    e.label.clone(),
                    (x + 40, y),
                    font.clone().pos(Pos::new(HPos::Left, VPos::Center)),
                ))
                .map_err(pe)?;
            }
        }
        Ok(())
    }
}

fn pe<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("plot: {e}")
}

/// Nice-looking tick labels.
pub(super) fn fmt_tick(v: f64) -> String {
    if v.abs() < 1e-12 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e4).contains(&a) {
        return format!("{v:.1e}");
    }
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.to_string()
    }
}

fn draw_mode_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    bar: &ModeBar,
    xr: (f64, f64),
) -> Result<()> {
    let mut chart = ChartBuilder::on(area)
        .margin_left(10)
        .margin_right(20)
        .margin_top(5)
        .y_label_area_size(95)
        .build_cartesian_2d(xr.0..xr.1, 0.0..1.0)
        .map_err(pe)?;
    let font = (FONT, LABEL_SIZE).into_font().color(&BLACK);
    chart
        .draw_series(bar.segments.iter().map(|(a, b, m)| {
            Rectangle::new(
                [(a.max(xr.0), 0.0), (b.min(xr.1), 1.0)],
                mode_color(m).mix(0.45).filled(),
            )
        }))
        .map_err(pe)?;
    chart
        .draw_series(bar.segments.iter().map(|(a, b, _)| {
            Rectangle::new(
                [(a.max(xr.0), 0.0), (b.min(xr.1), 1.0)],
                BLACK.stroke_width(1),
            )
        }))
        .map_err(pe)?;
    let px_per_s = area.dim_in_pixel().0 as f64 / (xr.1 - xr.0).max(1e-9);
    for (a, b, m) in &bar.segments {
        let (a, b) = (a.max(xr.0), b.min(xr.1));
        let tw = area
            .estimate_text_size(m, &font)
            .map(|s| s.0 as f64)
            .unwrap_or(100.0);
        if (b - a) * px_per_s > tw + 8.0 {
            chart
                .draw_series(std::iter::once(Text::new(
                    m.clone(),
                    (0.5 * (a + b), 0.5),
                    font.clone().pos(Pos::new(HPos::Center, VPos::Center)),
                )))
                .map_err(pe)?;
        }
    }
    // axis caption to the left
    area.draw(&Text::new(
        "mode".to_string(),
        (12, area.dim_in_pixel().1 as i32 / 2),
        font.pos(Pos::new(HPos::Left, VPos::Center)),
    ))
    .map_err(pe)?;
    Ok(())
}

fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &Panel) -> Result<()> {
    let logged;
    let linear;
    let p = if p.log_y {
        logged = to_log(p);
        // a log axis only where the values span a decade or more
        let (_, r) = logged.data_ranges();
        let span = logged.y_range.map_or((r.1 - r.0) / 1.12, |(a, b)| b - a);
        if span.is_finite() && span >= 1.0 {
            &logged
        } else {
            linear = Panel {
                log_y: false,
                ..p.clone()
            };
            &linear
        }
    } else {
        p
    };
    let (xr, mut yr) = p.data_ranges();
    if let Some(r) = p
        .y_range
        .filter(|r| r.0.is_finite() && r.1.is_finite() && r.1 > r.0)
    {
        yr = r;
    }
    if p.log_y {
        if p.y_range.is_none() {
            // undo the 6 % padding of `pad`: the decades are the padding on a log axis
            let w = (yr.1 - yr.0) / 1.12;
            yr = (yr.0 + 0.06 * w, yr.1 - 0.06 * w);
        }
        yr = log_range(yr);
    }
    let mut chart = draw_axes(area, p, xr, yr)?;
    for b in &p.bands {
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(b.x0.max(xr.0), yr.0), (b.x1.min(xr.1), yr.1)],
                b.color.mix(0.15).filled(),
            )))
            .map_err(pe)?;
    }
    match &p.content {
        Content::Lines(series) => draw_lines(&mut chart, series, xr, yr)?,
        Content::Bars { categories, layers } => draw_bars(&mut chart, categories.len(), layers)?,
        Content::Boxes {
            samples,
            colors,
            sample_colors,
            ceiling,
            ..
        } => {
            if let Some((c, label)) = ceiling {
                draw_hline(&mut chart, *c, label, xr, RGBColor(150, 0, 0))?;
            }
            for (i, s) in samples.iter().enumerate() {
                draw_box(
                    &mut chart,
                    i as f64,
                    s,
                    colors.get(i).copied().unwrap_or(PALETTE[0]),
                    sample_colors.get(i).map(|v| v.as_slice()).unwrap_or(&[]),
                )?;
            }
        }
        Content::Intervals {
            samples,
            sample_colors,
            sample_rings,
            intervals,
            ..
        } => {
            if p.log_y {
                // no zero on a log axis
            } else {
                draw_hline(&mut chart, 0.0, "", xr, GREY)?;
            }
            for (i, s) in samples.iter().enumerate() {
                let cols = sample_colors.get(i).map(|v| v.as_slice()).unwrap_or(&[]);
                let rings = sample_rings.get(i).map(|v| v.as_slice()).unwrap_or(&[]);
                draw_dots(&mut chart, i as f64, 0.3, s, cols, rings, PALETTE[0])?;
                if let Some(Some(iv)) = intervals.get(i) {
                    draw_interval(&mut chart, i as f64, *iv)?;
                }
            }
        }
    }
    draw_vlines(&mut chart, &p.vlines, xr, yr)
}

/// The panel's chart: caption, axes, tick labels (category names on a categorical x axis) and
/// the grid.
fn draw_axes<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    p: &Panel,
    xr: (f64, f64),
    yr: (f64, f64),
) -> Result<Chart<'a, DB>> {
    let categorical = !matches!(p.content, Content::Lines(_));
    // about one tick label per 90 px of plot width
    let n_x_labels = ((area.dim_in_pixel().0 as f64 - 125.0) / 90.0).clamp(3.0, 10.0) as usize;
    let mut builder = ChartBuilder::on(area);
    builder
        .margin_left(10)
        .margin_right(20)
        .margin_top(5)
        .margin_bottom(5)
        .x_label_area_size(if p.x_label.is_empty() { 35 } else { 60 })
        .y_label_area_size(95);
    if !p.caption.is_empty() {
        // shrunk (not below 16 px) until it fits the panel
        let aw = area.dim_in_pixel().0;
        let mut size = CAPTION_SIZE;
        while size > 16 {
            let font: TextStyle = (FONT, size).into_font().into();
            match area.estimate_text_size(&p.caption, &font) {
                Ok((tw, _)) if tw + 40 > aw => size -= 1,
                _ => break,
            }
        }
        builder.caption(&p.caption, (FONT, size));
    }
    let mut chart = builder
        .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
        .map_err(pe)?;
    let cats: Vec<String> = match &p.content {
        Content::Bars { categories, .. }
        | Content::Boxes { categories, .. }
        | Content::Intervals { categories, .. } => categories.clone(),
        Content::Lines(_) => Vec::new(),
    };
    let xfmt = |v: &f64| -> String {
        if categorical {
            let i = v.round();
            if (v - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < cats.len() {
                cats[i as usize].clone()
            } else {
                String::new()
            }
        } else {
            fmt_tick(*v)
        }
    };
    let log_decades = p.log_y && yr.1 - yr.0 > 1.0;
    let yfmt = |v: &f64| {
        if !p.log_y {
            fmt_tick(*v)
        } else if log_decades && (v - v.round()).abs() > 1e-6 {
            // whole decades only
            String::new()
        } else {
            fmt_tick(10f64.powf(*v))
        }
    };
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(&p.x_label)
        .y_desc(&p.y_label)
        .label_style((FONT, LABEL_SIZE))
        .axis_desc_style((FONT, LABEL_SIZE))
        .x_label_formatter(&xfmt)
        .y_label_formatter(&yfmt)
        .x_labels(if categorical {
            cats.len() + 1
        } else {
            n_x_labels
        })
        .y_labels(if log_decades {
            ((yr.1 - yr.0).round() as usize * 2 + 1).max(6)
        } else {
            6
        })
        .bold_line_style(RGBColor(225, 225, 225))
        .light_line_style(RGBColor(245, 245, 245));
    if categorical {
        mesh.disable_x_mesh();
    }
    mesh.draw().map_err(pe)?;
    Ok(chart)
}

/// Line series (solid or dashed), clipped to the x range and decimated to about 2 px; a
/// single-point segment is drawn as a dot.
fn draw_lines<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    series: &[Series],
    xr: (f64, f64),
    yr: (f64, f64),
) -> Result<()> {
    let (pw, ph) = chart.plotting_area().dim_in_pixel();
    let dx = 2.0 * (xr.1 - xr.0) / pw.max(1) as f64;
    let dy = 2.0 * (yr.1 - yr.0) / ph.max(1) as f64;
    for s in series {
        if let Some(m) = s.marker {
            let area = chart.plotting_area();
            for (&x, &y) in s.x.iter().zip(&s.y) {
                if x.is_finite()
                    && y.is_finite()
                    && x >= xr.0
                    && x <= xr.1
                    && y >= yr.0
                    && y <= yr.1
                {
                    draw_marker(area, (x, y), m, s.color)?;
                }
            }
            continue;
        }
        for seg in s.segments() {
            for seg in clip_y(&clip_x(&seg, xr), yr) {
                let seg = decimate(seg, dx, dy);
                draw_segment(chart, &seg, s)?;
            }
        }
    }
    Ok(())
}

/// Splits a polyline where it leaves the y range, ending and restarting the pieces on the
/// range's edges (plotters does not clip, and a wide line folded back on an edge draws a
/// long miter spike).
fn clip_y(seg: &[(f64, f64)], yr: (f64, f64)) -> Vec<Vec<(f64, f64)>> {
    let inside = |p: (f64, f64)| p.1 >= yr.0 && p.1 <= yr.1;
    let edge = |p: (f64, f64), q: (f64, f64)| {
        // the crossing of p→q with the edge q lies beyond (or p, if q is inside)
        let y = if q.1 > yr.1 || p.1 > yr.1 { yr.1 } else { yr.0 };
        let d = q.1 - p.1;
        let s = if d.abs() < 1e-300 {
            0.0
        } else {
            ((y - p.1) / d).clamp(0.0, 1.0)
        };
        (p.0 + s * (q.0 - p.0), y)
    };
    let mut out = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    for (k, &p) in seg.iter().enumerate() {
        if inside(p) {
            if cur.is_empty() && k > 0 && !inside(seg[k - 1]) {
                cur.push(edge(p, seg[k - 1]));
            }
            cur.push(p);
        } else {
            if let Some(&last) = cur.last() {
                cur.push(edge(last, p));
                out.push(std::mem::take(&mut cur));
            }
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

/// One clipped piece of a series: a line (solid or dashed), or a dot if it is one point.
fn draw_segment<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    seg: &[(f64, f64)],
    s: &Series,
) -> Result<()> {
    let style = s.color.stroke_width(s.width);
    if seg.len() < 2 {
        if let Some(&pt) = seg.first() {
            chart
                .draw_series(std::iter::once(Circle::new(pt, 3, s.color.filled())))
                .map_err(pe)?;
        }
        return Ok(());
    }
    if s.dashed {
        chart
            .draw_series(DashedLineSeries::new(seg.to_vec(), 9, 6, style))
            .map_err(pe)?;
        return Ok(());
    }
    // a wide line folding back (a spike in the data) draws a long miter in the bitmap
    // backend: split it at sharp turns (in pixels), the pieces sharing the vertex
    let px: Vec<(f64, f64)> = seg
        .iter()
        .map(|p| {
            let (x, y) = chart.backend_coord(p);
            (x as f64, y as f64)
        })
        .collect();
    let mut start = 0;
    for k in 1..seg.len().saturating_sub(1) {
        let a = (px[k].0 - px[k - 1].0, px[k].1 - px[k - 1].1);
        let b = (px[k + 1].0 - px[k].0, px[k + 1].1 - px[k].1);
        let (na, nb) = (a.0.hypot(a.1), b.0.hypot(b.1));
        // turning by more than 100° (cos < −0.17)
        if s.width > 1 && na > 0.0 && nb > 0.0 && (a.0 * b.0 + a.1 * b.1) / (na * nb) < -0.17 {
            chart
                .draw_series(LineSeries::new(seg[start..=k].to_vec(), style))
                .map_err(pe)?;
            start = k;
        }
    }
    chart
        .draw_series(LineSeries::new(seg[start..].to_vec(), style))
        .map_err(pe)?;
    Ok(())
}

/// Stacked bars, one per category (layers bottom up), with the total above each.
fn draw_bars<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    n_categories: usize,
    layers: &[(RGBColor, Vec<f64>)],
) -> Result<()> {
    for i in 0..n_categories {
        let mut base = 0.0;
        for (color, counts) in layers {
            let c = counts.get(i).copied().unwrap_or(0.0);
            if c > 0.0 {
                let r = [(i as f64 - 0.32, base), (i as f64 + 0.32, base + c)];
                chart
                    .draw_series(std::iter::once(Rectangle::new(r, color.mix(0.8).filled())))
                    .map_err(pe)?;
                chart
                    .draw_series(std::iter::once(Rectangle::new(r, BLACK.stroke_width(1))))
                    .map_err(pe)?;
            }
            base += c;
        }
        let font = (FONT, LABEL_SIZE).into_font().color(&BLACK);
        chart
            .draw_series(std::iter::once(Text::new(
                fmt_tick(base),
                (i as f64, base),
                font.pos(Pos::new(HPos::Center, VPos::Bottom)),
            )))
            .map_err(pe)?;
    }
    Ok(())
}

/// Dashed vertical markers inside the x range, labels stacked one line apart.
fn draw_vlines<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    vlines: &[VLine],
    xr: (f64, f64),
    yr: (f64, f64),
) -> Result<()> {
    let mut labelled = 0;
    for v in vlines {
        if v.x < xr.0 || v.x > xr.1 {
            continue;
        }
        chart
            .draw_series(DashedLineSeries::new(
                vec![(v.x, yr.0), (v.x, yr.1)],
                6,
                5,
                v.color.stroke_width(2),
            ))
            .map_err(pe)?;
        if !v.label.is_empty() {
            let font = (FONT, LABEL_SIZE).into_font().color(&v.color);
            // successive labels one line lower, so close markers stay legible
            let label = EmptyElement::at((v.x, yr.1))
                + Text::new(
                    v.label.clone(),
                    (1, 1 + 22 * labelled),
                    font.pos(Pos::new(HPos::Left, VPos::Top)),
                );
            chart.plotting_area().draw(&label).map_err(pe)?;
            labelled += 1;
        }
    }
    Ok(())
}

/// Drops points closer than `dx` in x and `dy` in y to the last kept one (about 2 px), so dense
/// 1 kHz traces draw as smooth lines while jumps are kept.
fn decimate(seg: Vec<(f64, f64)>, dx: f64, dy: f64) -> Vec<(f64, f64)> {
    if seg.len() < 3 {
        return seg;
    }
    let mut out = vec![seg[0]];
    for &p in &seg[1..seg.len() - 1] {
        let l = *out.last().unwrap();
        if p.0 - l.0 >= dx || (p.1 - l.1).abs() >= dy {
            out.push(p);
        }
    }
    out.push(seg[seg.len() - 1]);
    out
}

/// Points with x inside the range (plus one neighbour each side, so lines reach the edge).
fn clip_x(seg: &[(f64, f64)], xr: (f64, f64)) -> Vec<(f64, f64)> {
    let inside: Vec<usize> = (0..seg.len())
        .filter(|&i| seg[i].0 >= xr.0 && seg[i].0 <= xr.1)
        .collect();
    let (Some(&a), Some(&b)) = (inside.first(), inside.last()) else {
        return Vec::new();
    };
    // interpolate to the edges instead of drawing outside the plot
    let mut out = Vec::new();
    if a > 0 {
        out.push(lerp_at(seg[a - 1], seg[a], xr.0));
    }
    out.extend_from_slice(&seg[a..=b]);
    if b + 1 < seg.len() {
        out.push(lerp_at(seg[b], seg[b + 1], xr.1));
    }
    out
}

fn lerp_at(p: (f64, f64), q: (f64, f64), x: f64) -> (f64, f64) {
    let d = q.0 - p.0;
    if d.abs() < 1e-15 {
        return (x, p.1);
    }
    let s = ((x - p.0) / d).clamp(0.0, 1.0);
    (x, p.1 + s * (q.1 - p.1))
}

type Chart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

fn draw_box<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    x: f64,
    s: &[f64],
    color: RGBColor,
    sample_colors: &[RGBColor],
) -> Result<()> {
    let mut v: Vec<f64> = s.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return Ok(());
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let [q1, med, q3, lo, hi] = box_stats(&v);
    let w = 0.28;
    chart
        .draw_series(std::iter::once(Rectangle::new(
            [(x - w, q1), (x + w, q3)],
            color.mix(0.3).filled(),
        )))
        .map_err(pe)?;
    chart
        .draw_series(std::iter::once(Rectangle::new(
            [(x - w, q1), (x + w, q3)],
            color.stroke_width(2),
        )))
        .map_err(pe)?;
    let line = |a: (f64, f64), b: (f64, f64), width: u32| {
        PathElement::new(vec![a, b], color.stroke_width(width))
    };
    chart
        .draw_series([
            line((x - w, med), (x + w, med), 4),
            line((x, q3), (x, hi), 2),
            line((x, q1), (x, lo), 2),
            line((x - w / 2.0, hi), (x + w / 2.0, hi), 2),
            line((x - w / 2.0, lo), (x + w / 2.0, lo), 2),
        ])
        .map_err(pe)?;
    draw_samples(chart, x, w, s, color, sample_colors, (lo, hi))
}

/// Quartiles and whisker ends (the most extreme samples within 1.5 IQR of the box) of sorted
/// samples: `[q1, median, q3, lo, hi]`.
fn box_stats(v: &[f64]) -> [f64; 5] {
    let q = |p| crate::math::stats::quantile(v, p).unwrap_or(f64::NAN);
    let (q1, med, q3) = (q(0.25), q(0.5), q(0.75));
    let iqr = q3 - q1;
    let lo = v
        .iter()
        .copied()
        .find(|&x| x >= q1 - 1.5 * iqr)
        .unwrap_or(q1);
    let hi = v
        .iter()
        .rev()
        .copied()
        .find(|&x| x <= q3 + 1.5 * iqr)
        .unwrap_or(q3);
    [q1, med, q3, lo, hi]
}

/// The finite samples as dots, deterministically jittered across the box width `w`; those
/// beyond the whiskers `(lo, hi)` larger and black.
fn draw_samples<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    x: f64,
    w: f64,
    s: &[f64],
    color: RGBColor,
    sample_colors: &[RGBColor],
    (lo, hi): (f64, f64),
) -> Result<()> {
    let n = s.iter().filter(|y| y.is_finite()).count();
    let by_sample = sample_colors.len() == s.len();
    chart
        .draw_series(
            s.iter()
                .copied()
                .enumerate()
                .filter(|(_, y)| y.is_finite())
                .map(|(i, y)| (i, y, if by_sample { sample_colors[i] } else { color }))
                .enumerate()
                .map(|(k, (_, y, c))| {
                    let j = if n > 1 {
                        ((k * 7919) % 97) as f64 / 96.0 - 0.5
                    } else {
                        0.0
                    };
                    let outlier = y < lo || y > hi;
                    let style = if by_sample {
                        c.filled()
                    } else if outlier {
                        BLACK.filled()
                    } else {
                        c.mix(0.8).filled()
                    };
                    let r = if outlier || by_sample { 5 } else { 3 };
                    Circle::new((x + 0.4 * w * j, y), r, style)
                }),
        )
        .map_err(pe)?;
    Ok(())
}

/// A marker centred on a point of the area (pixels of a plain area, data of a chart's).
fn draw_marker<DB: DrawingBackend, CT: plotters::coord::CoordTranslate>(
    area: &DrawingArea<DB, CT>,
    at: CT::From,
    m: Marker,
    color: RGBColor,
) -> Result<()>
where
    CT::From: Clone,
{
    let fill = color.filled();
    let edge = BLACK.mix(0.6).stroke_width(1);
    let r = 7;
    let e = || EmptyElement::at(at.clone());
    match m {
        Marker::Circle => {
            area.draw(&(e() + Circle::new((0, 0), r, fill)))
                .map_err(pe)?;
            area.draw(&(e() + Circle::new((0, 0), r, edge)))
                .map_err(pe)?;
        }
        Marker::Square => {
            let rect = [(-r + 1, -r + 1), (r - 1, r - 1)];
            area.draw(&(e() + Rectangle::new(rect, fill))).map_err(pe)?;
            area.draw(&(e() + Rectangle::new(rect, edge))).map_err(pe)?;
        }
        Marker::Triangle | Marker::Diamond => {
            let pts = if m == Marker::Triangle {
                vec![(0, -r - 1), (r, r - 2), (-r, r - 2)]
            } else {
                vec![(0, -r - 1), (r, 0), (0, r + 1), (-r, 0)]
            };
            area.draw(&(e() + Polygon::new(pts.clone(), fill)))
                .map_err(pe)?;
            let mut closed = pts;
            closed.push(closed[0]);
            area.draw(&(e() + PathElement::new(closed, edge)))
                .map_err(pe)?;
        }
        Marker::Cross => {
            let s = color.stroke_width(4);
            area.draw(&(e() + PathElement::new(vec![(-r, -r), (r, r)], s)))
                .map_err(pe)?;
            area.draw(&(e() + PathElement::new(vec![(-r, r), (r, -r)], s)))
                .map_err(pe)?;
        }
    }
    Ok(())
}

/// A dashed horizontal line across the plot, its label at the right end.
fn draw_hline<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    y: f64,
    label: &str,
    xr: (f64, f64),
    color: RGBColor,
) -> Result<()> {
    if !y.is_finite() {
        return Ok(());
    }
    chart
        .draw_series(DashedLineSeries::new(
            vec![(xr.0, y), (xr.1, y)],
            8,
            5,
            color.stroke_width(2),
        ))
        .map_err(pe)?;
    if !label.is_empty() {
        let font = (FONT, LABEL_SIZE - 4).into_font().color(&color);
        chart
            .draw_series(std::iter::once(Text::new(
                label.to_string(),
                (xr.1, y),
                font.pos(Pos::new(HPos::Right, VPos::Bottom)),
            )))
            .map_err(pe)?;
    }
    Ok(())
}

/// Samples as dots jittered across ±`w` around `x`, one colour per sample (or `color`).
fn draw_dots<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    x: f64,
    w: f64,
    s: &[f64],
    colors: &[RGBColor],
    rings: &[bool],
    color: RGBColor,
) -> Result<()> {
    let n = s.len();
    let at = |k: usize, y: f64| {
        let j = if n > 1 {
            ((k * 7919) % 97) as f64 / 96.0 - 0.5
        } else {
            0.0
        };
        (x + 2.0 * w * j, y)
    };
    let finite = || s.iter().enumerate().filter(|(_, y)| y.is_finite());
    chart
        .draw_series(finite().map(|(k, &y)| {
            let c = colors.get(k).copied().unwrap_or(color);
            Circle::new(at(k, y), 5, c.mix(0.85).filled())
        }))
        .map_err(pe)?;
    chart
        .draw_series(
            finite()
                .filter(|(k, _)| rings.get(*k).copied().unwrap_or(false))
                .map(|(k, &y)| Circle::new(at(k, y), 8, BLACK.stroke_width(2))),
        )
        .map_err(pe)?;
    Ok(())
}

/// A median (black bar) with its interval (black line with caps) at category `x`.
fn draw_interval<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    x: f64,
    (m, lo, hi): (f64, f64, f64),
) -> Result<()> {
    let w = 0.36;
    let line = |a: (f64, f64), b: (f64, f64), width: u32| {
        PathElement::new(vec![a, b], BLACK.stroke_width(width))
    };
    // the median across the dots, the interval right of them (visible however narrow)
    let mut parts = vec![line((x - w, m), (x + w * 0.7, m), 4)];
    if lo.is_finite() && hi.is_finite() {
        let xi = x + w * 1.05;
        parts.push(line((xi, lo), (xi, hi), 4));
        parts.push(line((xi - w * 0.15, lo), (xi + w * 0.15, lo), 3));
        parts.push(line((xi - w * 0.15, hi), (xi + w * 0.15, hi), 3));
        parts.push(line((x + w * 0.7, m), (xi, m), 2));
    }
    chart.draw_series(parts).map_err(pe)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::outcome_color;
    use crate::outcome::{Outcome, OutcomeClass};

    /// Success: green is the largest channel; software failure: grey (r = g = b); task
    /// failure: not green-dominant and not grey; every outcome its own colour.
    #[test]
    fn outcome_colours_follow_the_class() {
        for o in Outcome::ALL {
            let c = outcome_color(o);
            let (r, g, b) = (c.0, c.1, c.2);
            let green = g > r && g > b;
            let grey = r == g && g == b;
            match o.class() {
                OutcomeClass::Success => assert!(green, "{o}"),
                OutcomeClass::SoftwareFailure => assert!(grey, "{o}"),
                OutcomeClass::TaskFailure => assert!(!green && !grey, "{o}"),
            }
            let same = Outcome::ALL
                .iter()
                .filter(|p| outcome_color(**p) == c)
                .count();
            assert_eq!(same, 1, "{o} shares its colour");
        }
    }
}
