//! Bars, boxes, sample dots, medians with intervals, point markers and horizontal lines.

use super::{fmt_tick, pe, BarLayer, Chart, Marker, FONT, LABEL_SIZE};
use crate::math::stats::quantile;
use anyhow::Result;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// Stacked bars, one per category (layers bottom up), with the total above each.
pub(super) fn draw_bars<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    n_categories: usize,
    layers: &[BarLayer],
) -> Result<()> {
    for i in 0..n_categories {
        let mut base = 0.0;
        for layer in layers {
            let c = layer.counts.get(i).copied().unwrap_or(0.0);
            if c > 0.0 {
                let r = [(i as f64 - 0.32, base), (i as f64 + 0.32, base + c)];
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        r,
                        layer.color.mix(0.8).filled(),
                    )))
                    .map_err(pe)?;
                if layer.hatched {
                    hatch(chart, r)?;
                }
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

pub(super) fn draw_box<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    x: f64,
    s: &[f64],
    color: RGBColor,
    sample_colors: &[RGBColor],
    rings: &[bool],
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
    draw_samples(chart, x, w, s, color, sample_colors, rings, (lo, hi))
}

/// Quartiles and whisker ends (the most extreme samples within 1.5 IQR of the box) of sorted
/// samples: `[q1, median, q3, lo, hi]`.
fn box_stats(v: &[f64]) -> [f64; 5] {
    let q = |p: f64| quantile(v, p).unwrap_or(f64::NAN);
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

/// The jitter offset of the k-th sample of n (deterministic), in [−0.5, 0.5].
fn jitter(k: usize, n: usize) -> f64 {
    if n > 1 {
        ((k * 7919) % 97) as f64 / 96.0 - 0.5
    } else {
        0.0
    }
}

/// The finite samples as dots, deterministically jittered across the box width `w`; with
/// per-sample colours those, else those beyond the whiskers `(lo, hi)` larger and black; a
/// black ring around the samples `rings` marks.
#[allow(clippy::too_many_arguments)]
pub(super) fn draw_samples<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    x: f64,
    w: f64,
    s: &[f64],
    color: RGBColor,
    sample_colors: &[RGBColor],
    rings: &[bool],
    (lo, hi): (f64, f64),
) -> Result<()> {
    let n = s.iter().filter(|y| y.is_finite()).count();
    let by_sample = sample_colors.len() == s.len();
    let finite: Vec<(usize, f64)> = s
        .iter()
        .copied()
        .enumerate()
        .filter(|(_, y)| y.is_finite())
        .collect();
    let at = |k: usize, y: f64| (x + 0.4 * w * jitter(k, n), y);
    chart
        .draw_series(finite.iter().enumerate().map(|(k, &(i, y))| {
            let c = if by_sample { sample_colors[i] } else { color };
            let outlier = y < lo || y > hi;
            let style = if by_sample {
                c.filled()
            } else if outlier {
                BLACK.filled()
            } else {
                c.mix(0.8).filled()
            };
            let r = if outlier || by_sample { 5 } else { 3 };
            Circle::new(at(k, y), r, style)
        }))
        .map_err(pe)?;
    chart
        .draw_series(
            finite
                .iter()
                .enumerate()
                .filter(|(_, &(i, _))| rings.get(i).copied().unwrap_or(false))
                .map(|(k, &(_, y))| Circle::new(at(k, y), 8, BLACK.stroke_width(2))),
        )
        .map_err(pe)?;
    Ok(())
}

/// Diagonal black hatching over a data rectangle (about every 10 px).
fn hatch<DB: DrawingBackend>(chart: &mut Chart<'_, DB>, r: [(f64, f64); 2]) -> Result<()> {
    let (p0, p1) = (chart.backend_coord(&r[0]), chart.backend_coord(&r[1]));
    let (x0, x1) = (p0.0.min(p1.0), p0.0.max(p1.0));
    let (y0, y1) = (p0.1.min(p1.1), p0.1.max(p1.1));
    let area = chart.plotting_area();
    let base = area.get_base_pixel();
    let style = BLACK.mix(0.7).stroke_width(2);
    // lines x − y = k, clipped to the rectangle: y in [max(y0, x0 − k), min(y1, x1 − k)]
    let mut k = x0 - y1 + 5;
    while k < x1 - y0 {
        let (ya, yb) = (y0.max(x0 - k), y1.min(x1 - k));
        if ya >= yb {
            k += 10;
            continue;
        }
        let seg = vec![
            (ya + k - base.0, ya - base.1),
            (yb + k - base.0, yb - base.1),
        ];
        area.strip_coord_spec()
            .draw(&PathElement::new(seg, style))
            .map_err(pe)?;
        k += 10;
    }
    Ok(())
}

/// A marker centred on a point of the area (pixels of a plain area, data of a chart's).
pub(super) fn draw_marker<DB: DrawingBackend, CT: plotters::coord::CoordTranslate>(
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
        Marker::Triangle
        | Marker::Diamond
        | Marker::TriangleDown
        | Marker::TriangleRight
        | Marker::Star => {
            let pts = match m {
                Marker::Triangle => vec![(0, -r - 1), (r, r - 2), (-r, r - 2)],
                Marker::TriangleDown => vec![(0, r + 1), (r, -r + 2), (-r, -r + 2)],
                Marker::TriangleRight => vec![(r + 1, 0), (-r + 2, -r), (-r + 2, r)],
                Marker::Star => star_points(r + 2),
                _ => vec![(0, -r - 1), (r, 0), (0, r + 1), (-r, 0)],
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
        Marker::Plus => {
            let s = color.stroke_width(4);
            area.draw(&(e() + PathElement::new(vec![(-r, 0), (r, 0)], s)))
                .map_err(pe)?;
            area.draw(&(e() + PathElement::new(vec![(0, -r), (0, r)], s)))
                .map_err(pe)?;
        }
    }
    Ok(())
}

/// A five-pointed star's corners (outer radius `r`, inner 0.45 r), first point up, in pixels.
fn star_points(r: i32) -> Vec<(i32, i32)> {
    (0..10)
        .map(|k| {
            let rad = if k % 2 == 0 {
                r as f64
            } else {
                0.45 * r as f64
            };
            let a = std::f64::consts::PI * (k as f64 / 5.0 - 0.5);
            (
                (rad * a.cos()).round() as i32,
                (rad * a.sin()).round() as i32,
            )
        })
        .collect()
}

/// A dashed horizontal line across the plot, its label at the right end.
pub(super) fn draw_hline<DB: DrawingBackend>(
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

/// Samples as dots jittered across ±`w` around `x`, one colour per sample (or `color`), with a
/// black ring around those `rings` marks and a black square around those `squares` marks.
#[allow(clippy::too_many_arguments)]
pub(super) fn draw_dots<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    x: f64,
    w: f64,
    s: &[f64],
    colors: &[RGBColor],
    rings: &[bool],
    squares: &[bool],
    color: RGBColor,
) -> Result<()> {
    let n = s.len();
    let at = |k: usize, y: f64| (x + 2.0 * w * jitter(k, n), y);
    let finite = || s.iter().enumerate().filter(|(_, y)| y.is_finite());
    chart
        .draw_series(finite().map(|(k, &y)| {
            let c = colors.get(k).copied().unwrap_or(color);
            Circle::new(at(k, y), 5, c.mix(0.85).filled())
        }))
        .map_err(pe)?;
    let marked = |m: &[bool], k: usize| m.get(k).copied().unwrap_or(false);
    chart
        .draw_series(
            finite()
                .filter(|(k, _)| marked(rings, *k))
                .map(|(k, &y)| Circle::new(at(k, y), 8, BLACK.stroke_width(2))),
        )
        .map_err(pe)?;
    let area = chart.plotting_area();
    for (k, &y) in finite().filter(|(k, _)| marked(squares, *k)) {
        let sq =
            EmptyElement::at(at(k, y)) + Rectangle::new([(-9, -9), (9, 9)], BLACK.stroke_width(2));
        area.draw(&sq).map_err(pe)?;
    }
    Ok(())
}

/// A median (black bar) with its interval (black line with caps) at category `x`.
pub(super) fn draw_interval<DB: DrawingBackend>(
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
