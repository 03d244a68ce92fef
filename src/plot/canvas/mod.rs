//! The drawing library of `refspread plot` on top of plotters: a small figure description
//! (panels of line series, solid or dashed, vertical markers, shaded bands, stacked bars, box
//! plots and intervals, a figure-wide legend strip and an optional mode bar) rendered to PNG
//! (bundled font) and SVG. The figure builders describe; this module draws.
//!
//! - [`layout`]: the figure's title, caption lines, mode bar, panel grid and legend strip;
//! - [`panel`]: one panel: ranges, axes, lines, marker lines and their labels;
//! - [`shapes`]: bars, boxes, dots, intervals and point markers.
//!
//! Text in PNGs uses DejaVu Sans, compiled into the binary from `assets/fonts/` (see
//! `assets/fonts/LICENSE-DejaVu.txt`), so no system font is needed. SVGs name the
//! `sans-serif` family and leave the font to the viewer.

mod layout;
mod panel;
mod shapes;

pub use panel::fmt_tick;

use anyhow::{anyhow, bail, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// A figure, or why it was skipped (printed as a note; a missing input never fails the whole
/// command).
pub type Built = std::result::Result<Vec<Figure>, String>;

/// The bundled font (DejaVu Sans, Bitstream Vera licence).
pub static FONT_BYTES: &[u8] = include_bytes!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/assets/fonts/DejaVuSans.ttf"
));

/// Registers the bundled font as plotters' `sans-serif` family (once).
pub fn register_fonts() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        use plotters::style::FontStyle;
        for style in [
            FontStyle::Normal,
            FontStyle::Bold,
            FontStyle::Italic,
            FontStyle::Oblique,
        ] {
            if plotters::style::register_font("sans-serif", style, FONT_BYTES).is_err() {
                panic!("the bundled font assets/fonts/DejaVuSans.ttf is not a valid font");
            }
        }
    });
}

/// Output formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Png,
    Svg,
    Both,
}

impl Format {
    pub fn parse(s: &str) -> Result<Format> {
        Ok(match s {
            "png" => Format::Png,
            "svg" => Format::Svg,
            "both" => Format::Both,
            _ => bail!("--format {s:?}: expected png, svg or both"),
        })
    }

    pub fn png(self) -> bool {
        matches!(self, Format::Png | Format::Both)
    }

    pub fn svg(self) -> bool {
        matches!(self, Format::Svg | Format::Both)
    }
}

/// Image size (px).
pub const WIDTH: u32 = 1200;
pub const HEIGHT: u32 = 800;
/// Font sizes (px).
pub const TITLE_SIZE: u32 = 30;
pub const CAPTION_SIZE: u32 = 25;
pub const LABEL_SIZE: u32 = 24;
pub(crate) const FONT: &str = "sans-serif";

pub const BLACK_: RGBColor = RGBColor(0, 0, 0);
pub const GREY: RGBColor = RGBColor(110, 110, 110);
/// Component colours (x, y, z).
pub const XYZ_COLORS: [RGBColor; 3] = [
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(31, 119, 180),
];
/// Qualitative palette (tab10), for series that are not variants or outcomes (joints,
/// configurations, pads).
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
    fn size(&self) -> (u32, u32) {
        (WIDTH, self.height)
    }
    fn draw_on<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        self.draw(root)
    }
}

/// Writes `<dir>/<name>.png` and/or `.svg` of a drawing.
pub fn render(d: &impl Drawing, dir: &Path, format: Format) -> Result<Vec<PathBuf>> {
    register_fonts();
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
    /// With `marker`: a black ring around each marker (runs that reached the post-impact mode
    /// through the intermediate timeout).
    pub ring: bool,
}

/// A point marker shape.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Marker {
    Circle,
    Square,
    Triangle,
    Diamond,
    Cross,
    TriangleDown,
    Plus,
    Star,
    TriangleRight,
}

impl Marker {
    /// One shape per index (variants).
    pub const ALL: [Marker; 9] = [
        Marker::Circle,
        Marker::Square,
        Marker::Triangle,
        Marker::Diamond,
        Marker::Cross,
        Marker::TriangleDown,
        Marker::Plus,
        Marker::Star,
        Marker::TriangleRight,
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
            ring: false,
        }
    }

    /// Markers with a black ring around each.
    pub fn ringed(mut self) -> Series {
        self.ring = true;
        self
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

/// One layer of stacked bars: a count per category, filled with `color`, hatched if asked
/// (lifted runs that went through the intermediate timeout).
#[derive(Clone, Debug)]
pub struct BarLayer {
    pub color: RGBColor,
    pub counts: Vec<f64>,
    pub hatched: bool,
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
    /// Stacked bars: one bar per category, one stack layer per [`BarLayer`].
    Bars {
        categories: Vec<String>,
        layers: Vec<BarLayer>,
    },
    /// One box (quartiles, 1.5 IQR whiskers, outliers) per category, with the samples jittered.
    Boxes {
        categories: Vec<String>,
        samples: Vec<Vec<f64>>,
        colors: Vec<RGBColor>,
        /// Per-sample dot colours (e.g. by outcome); the box colour if empty.
        sample_colors: Vec<Vec<RGBColor>>,
        /// Samples drawn with a black ring (runs through the intermediate timeout).
        sample_rings: Vec<Vec<bool>>,
        /// A horizontal ceiling line `(y, label)` (e.g. the largest possible value).
        ceiling: Option<(f64, String)>,
    },
    /// Per category: the samples as dots (coloured per sample), and a black median marker with
    /// its interval `(median, lo, hi)`; a zero line.
    Intervals {
        categories: Vec<String>,
        samples: Vec<Vec<f64>>,
        sample_colors: Vec<Vec<RGBColor>>,
        /// Samples drawn with a black ring (runs through the intermediate timeout).
        sample_rings: Vec<Vec<bool>>,
        /// Samples drawn with a black square (e.g. the pair's baseline run failed).
        sample_squares: Vec<Vec<bool>>,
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
    /// Category names of a line panel's x axis (the points sit at 0, 1, …); empty: numeric.
    pub x_ticks: Vec<String>,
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
            x_ticks: Vec::new(),
        }
    }

    /// A categorical x axis for a line panel: the points at x = 0, 1, … are these categories.
    pub fn x_ticks(mut self, names: Vec<String>) -> Panel {
        self.x_ticks = names;
        self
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
    /// The marker (or filled square) hatched or ringed, as the runs through the intermediate
    /// timeout are drawn.
    pub hatched: bool,
}

impl LegendEntry {
    pub fn line(label: &str, color: RGBColor) -> LegendEntry {
        LegendEntry {
            label: label.into(),
            color,
            dashed: false,
            filled: false,
            marker: None,
            hatched: false,
        }
    }

    /// The entry of the runs through the intermediate timeout: a ringed circle (scatters) or
    /// a hatched square (bars).
    pub fn timeout(label: &str, color: RGBColor, bars: bool) -> LegendEntry {
        LegendEntry {
            hatched: true,
            filled: bars,
            marker: (!bars).then_some(Marker::Circle),
            ..LegendEntry::line(label, color)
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

/// Mode segments `(t0, t1, mode)` drawn as a bar over the panels (thesis Fig 3.14), each in
/// its colour.
#[derive(Clone, Debug)]
pub struct ModeBar {
    pub segments: Vec<(f64, f64, String)>,
    pub colors: Vec<RGBColor>,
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
    /// Image height (px; [`HEIGHT`] unless a figure of many panel rows asks for more).
    pub height: u32,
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
            height: HEIGHT,
        }
    }

    /// A taller image (px), for figures of many panel rows.
    pub fn height(mut self, h: u32) -> Figure {
        self.height = h;
        self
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
}

pub(crate) fn pe<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("plot: {e}")
}

pub(crate) type Chart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;
