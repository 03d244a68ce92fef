//! Bars, boxes, sample dots, medians with intervals, point markers and horizontal lines.

use super::{fmt_tick, pe, Chart, Marker, FONT, LABEL_SIZE};
use crate::sweep::compare::quantile;
use anyhow::Result;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// Stacked bars, one per category (layers bottom up), with the total above each.
pub(super) fn draw_bars<DB: DrawingBackend>(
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

pub(super) fn draw_box<DB: DrawingBackend>(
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

/// The finite samples as dots, deterministically jittered across the box width `w`; those
/// beyond the whiskers `(lo, hi)` larger and black.
pub(super) fn draw_samples<DB: DrawingBackend>(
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

/// Samples as dots jittered across ±`w` around `x`, one colour per sample (or `color`).
pub(super) fn draw_dots<DB: DrawingBackend>(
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
