//! One panel: its data ranges (linear or logarithmic), axes and grid, line series clipped to
//! the ranges, and the vertical marker lines with their labels.

use super::shapes::{draw_bars, draw_box, draw_dots, draw_hline, draw_interval, draw_marker};
use super::{pe, Chart, Content, Panel, Series, VLine, CAPTION_SIZE, FONT, LABEL_SIZE};
use super::{GREY, PALETTE};
use anyhow::Result;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

impl Panel {
    pub(super) fn data_ranges(&self) -> ((f64, f64), (f64, f64)) {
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
                        .map(|l| l.counts.get(i).copied().unwrap_or(0.0))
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
        if !self.x_ticks.is_empty() {
            xr = (-0.5, self.x_ticks.len() as f64 - 0.5);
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

/// Nice-looking tick labels.
pub fn fmt_tick(v: f64) -> String {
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

pub(super) fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &Panel,
) -> Result<()> {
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
    let (xr, yr) = panel_ranges(p);
    let body = draw_caption(area, &p.caption)?;
    let area = &body;
    let labels = label_rows(area, p, xr);
    let rows = labels.iter().map(|l| l.1 + 1).max().unwrap_or(0);
    let mut chart = draw_axes(area, p, xr, yr, MARKER_ROW * rows as u32)?;
    for b in &p.bands {
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(b.x0.max(xr.0), yr.0), (b.x1.min(xr.1), yr.1)],
                b.color.mix(0.15).filled(),
            )))
            .map_err(pe)?;
    }
    draw_content(&mut chart, p, xr, yr)?;
    draw_vlines(area, &mut chart, &p.vlines, &labels, xr, yr)
}

/// The panel's caption centred at its top, shrunk (not below 16 px) until it fits; the area
/// below it.
fn draw_caption<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    caption: &str,
) -> Result<DrawingArea<DB, Shift>> {
    if caption.is_empty() {
        return Ok(area.clone());
    }
    let aw = area.dim_in_pixel().0;
    let mut size = CAPTION_SIZE;
    while size > 16 {
        let font: TextStyle = (FONT, size).into_font().into();
        match area.estimate_text_size(caption, &font) {
            Ok((tw, _)) if tw + 40 > aw => size -= 1,
            _ => break,
        }
    }
    let (top, rest) = area.split_vertically(size + 10);
    let font = (FONT, size).into_font().color(&BLACK);
    top.draw(&Text::new(
        caption.to_string(),
        (aw as i32 / 2, 4),
        font.pos(Pos::new(HPos::Center, VPos::Top)),
    ))
    .map_err(pe)?;
    Ok(rest)
}

/// The x and y ranges a panel is drawn over (y in log10 units on a log axis).
fn panel_ranges(p: &Panel) -> ((f64, f64), (f64, f64)) {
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
    (xr, yr)
}

/// What the panel holds, drawn on its chart.
fn draw_content<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    p: &Panel,
    xr: (f64, f64),
    yr: (f64, f64),
) -> Result<()> {
    let row = |v: &Vec<Vec<bool>>, i: usize| v.get(i).cloned().unwrap_or_default();
    match &p.content {
        Content::Lines(series) => draw_lines(chart, series, xr, yr)?,
        Content::Bars { categories, layers } => draw_bars(chart, categories.len(), layers)?,
        Content::Boxes {
            samples,
            colors,
            sample_colors,
            sample_rings,
            ceiling,
            ..
        } => {
            if let Some((c, label)) = ceiling {
                draw_hline(chart, *c, label, xr, RGBColor(150, 0, 0))?;
            }
            for (i, s) in samples.iter().enumerate() {
                let color = colors.get(i).copied().unwrap_or(PALETTE[0]);
                let dots = sample_colors.get(i).map(|v| v.as_slice()).unwrap_or(&[]);
                draw_box(chart, i as f64, s, color, dots, &row(sample_rings, i))?;
            }
        }
        Content::Intervals {
            samples,
            sample_colors,
            sample_rings,
            sample_squares,
            intervals,
            ..
        } => {
            if !p.log_y {
                draw_hline(chart, 0.0, "", xr, GREY)?;
            }
            for (i, s) in samples.iter().enumerate() {
                let cols = sample_colors.get(i).map(|v| v.as_slice()).unwrap_or(&[]);
                let (rings, squares) = (row(sample_rings, i), row(sample_squares, i));
                draw_dots(chart, i as f64, 0.3, s, cols, &rings, &squares, PALETTE[0])?;
                if let Some(Some(iv)) = intervals.get(i) {
                    draw_interval(chart, i as f64, *iv)?;
                }
            }
        }
    }
    Ok(())
}

/// Height of one row of marker labels above the plot (px).
const MARKER_ROW: u32 = 22;
/// Left margin plus y label area of a panel's chart (px), as [`draw_axes`] builds it.
const PLOT_LEFT: i32 = 10 + 95;
/// Right margin of a panel's chart (px).
const PLOT_RIGHT: i32 = 20;

/// The labelled marker lines inside the x range with the row (from 0, nearest the plot) of
/// their label in the strip above the plot: each label centred on its line, in the first row
/// where it does not overlap a label already placed (at most three rows).
fn label_rows<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &Panel,
    xr: (f64, f64),
) -> Vec<(usize, usize)> {
    let font: TextStyle = (FONT, LABEL_SIZE - 2).into_font().into();
    let width = area.dim_in_pixel().0 as i32 - PLOT_LEFT - PLOT_RIGHT;
    let mut placed: Vec<Vec<(i32, i32)>> = vec![Vec::new(); 3];
    let mut out = Vec::new();
    for (i, v) in p.vlines.iter().enumerate() {
        if v.label.is_empty() || v.x < xr.0 || v.x > xr.1 {
            continue;
        }
        let px = PLOT_LEFT + ((v.x - xr.0) / (xr.1 - xr.0) * width as f64) as i32;
        let tw = area
            .estimate_text_size(&v.label, &font)
            .map_or(30, |(w, _)| w as i32);
        let span = (px - tw / 2 - 4, px + tw / 2 + 4);
        let row = (0..3)
            .find(|&r| placed[r].iter().all(|&(a, b)| span.1 < a || span.0 > b))
            .unwrap_or(2);
        placed[row].push(span);
        out.push((i, row));
    }
    out
}

/// The panel's chart: caption, axes, tick labels (category names on a categorical x axis) and
/// the grid.
fn draw_axes<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    p: &Panel,
    xr: (f64, f64),
    yr: (f64, f64),
    label_strip: u32,
) -> Result<Chart<'a, DB>> {
    let categorical = !matches!(p.content, Content::Lines(_)) || !p.x_ticks.is_empty();
    // about one tick label per 90 px of plot width, at least four
    let n_x_labels = ((area.dim_in_pixel().0 as f64 - 125.0) / 90.0).clamp(4.0, 10.0) as usize;
    let cats: Vec<String> = match &p.content {
        Content::Bars { categories, .. }
        | Content::Boxes { categories, .. }
        | Content::Intervals { categories, .. } => categories.clone(),
        Content::Lines(_) => p.x_ticks.clone(),
    };
    // category names wider than their share of the plot: drawn by hand, smaller, on up to
    // three staggered lines (category i on line i mod lines)
    let lines = if categorical {
        let font: TextStyle = (FONT, LABEL_SIZE).into_font().into();
        let width: i32 = cats
            .iter()
            .map(|c| {
                area.estimate_text_size(c, &font)
                    .map_or(0, |s| s.0 as i32 + 12)
            })
            .sum();
        let plot = (area.dim_in_pixel().0 as i32 - PLOT_LEFT - PLOT_RIGHT).max(1);
        (width as f64 / plot as f64).ceil().clamp(1.0, 3.0) as i32
    } else {
        1
    };
    let staggered = lines > 1;
    let label_area = if p.x_label.is_empty() { 35 } else { 60 } + 22 * (lines as u32 - 1);
    let mut builder = ChartBuilder::on(area);
    builder
        .margin_left(PLOT_LEFT - 95)
        .margin_right(PLOT_RIGHT)
        .margin_top(5 + label_strip)
        .margin_bottom(5)
        .x_label_area_size(label_area)
        .y_label_area_size(95);
    let mut chart = builder
        .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
        .map_err(pe)?;
    let xfmt = |v: &f64| -> String {
        if staggered {
            String::new()
        } else if categorical {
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
    if staggered {
        let base = area.get_base_pixel();
        let font = (FONT, LABEL_SIZE - 6).into_font().color(&BLACK);
        for (i, c) in cats.iter().enumerate() {
            let (x, y) = chart.backend_coord(&(i as f64, yr.0));
            let at = (x - base.0, y - base.1 + 6 + 22 * (i as i32 % lines));
            area.draw(&Text::new(
                c.clone(),
                at,
                font.clone().pos(Pos::new(HPos::Center, VPos::Top)),
            ))
            .map_err(pe)?;
        }
    }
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
                    if s.ring {
                        let ring = EmptyElement::at((x, y))
                            + Circle::new((0, 0), 11, BLACK.stroke_width(2));
                        area.draw(&ring).map_err(pe)?;
                    }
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

/// Dashed vertical markers inside the x range, their labels in the strip above the plot at
/// the rows [`label_rows`] chose, each joined to its line by a short tick.
fn draw_vlines<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    chart: &mut Chart<'_, DB>,
    vlines: &[VLine],
    labels: &[(usize, usize)],
    xr: (f64, f64),
    yr: (f64, f64),
) -> Result<()> {
    for v in vlines.iter().filter(|v| v.x >= xr.0 && v.x <= xr.1) {
        chart
            .draw_series(DashedLineSeries::new(
                vec![(v.x, yr.0), (v.x, yr.1)],
                6,
                5,
                v.color.stroke_width(2),
            ))
            .map_err(pe)?;
    }
    let base = area.get_base_pixel();
    for &(i, row) in labels {
        let v = &vlines[i];
        let (px, top) = chart.backend_coord(&(v.x, yr.1));
        let (px, top) = (px - base.0, top - base.1);
        let y = top - 4 - (MARKER_ROW as i32) * row as i32;
        let font = (FONT, LABEL_SIZE - 2).into_font().color(&v.color);
        area.draw(&Text::new(
            v.label.trim().to_string(),
            (px, y),
            font.pos(Pos::new(HPos::Center, VPos::Bottom)),
        ))
        .map_err(pe)?;
        area.draw(&PathElement::new(
            vec![(px, y), (px, top)],
            v.color.stroke_width(1),
        ))
        .map_err(pe)?;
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
