//! Outcomes and a metric against the impact timing.

use super::canvas::{Built, Figure, LegendEntry, Marker, Panel, Series};
use super::catalog::FigureKind;
use super::data::{outcomes, torque_limits, Inputs};
use super::palette::{outcome_legend, outcome_rgb};
use super::select::order_variants;
use crate::outcome::Outcome;
use plotters::style::RGBColor;

/// Outcome (colour) and a metric (`plot --metric`, default the peak torque jump; log axis)
/// against the impact-time mismatch t₁ − τ and the pad-to-pad impact spread, one marker shape
/// per variant.
pub fn outcome_vs_mismatch(inp: &Inputs) -> Built {
    let table = inp.table.as_ref().ok_or("no runs.parquet")?;
    let variant = table
        .str("variant")
        .ok_or("runs.parquet has no `variant` column")?;
    let variants = order_variants(variant.clone());
    let metric = inp.metric.as_deref().unwrap_or("peak_tau_jump");
    let def = crate::sim::metrics::METRIC_TABLE
        .iter()
        .find(|d| d.name == metric);
    let unit = def.map_or("", |d| d.unit);
    let label = if unit == "1" || unit.is_empty() {
        metric.to_string()
    } else {
        format!("{metric} ({unit})")
    };
    let label = label.as_str();
    let y = table
        .f64(metric)
        .ok_or(format!("runs.parquet has no `{metric}` column"))?;
    let outc = outcomes(table);
    let nv = variants.len();
    let mut panels = Vec::new();
    let mut notes = Vec::new();
    for (col, caption, x_label) in [
        (
            "impact_time_mismatch",
            "against the impact-time mismatch",
            "t₁ − τ (ms)",
        ),
        (
            "impact_spread",
            "against the impact spread",
            "pad-to-pad impact spread (ms)",
        ),
    ] {
        let Some(x) = table.f64(col) else { continue };
        // variants side by side at one x value: 1 % of the data's span apart (at least 1 ms
        // of span, so equal values are not spread into a fake range)
        let span = {
            let f = x.iter().copied().filter(|v| v.is_finite()).map(|v| v * 1e3);
            let (lo, hi) = f.fold((f64::INFINITY, f64::NEG_INFINITY), |r, v| {
                (r.0.min(v), r.1.max(v))
            });
            (hi - lo).max(1.0)
        };
        let offset = |vi: usize| (vi as f64 - (nv as f64 - 1.0) / 2.0) * 0.01 * span;
        let mut series = Vec::new();
        let mut dropped = 0;
        let mut x_range = (f64::INFINITY, f64::NEG_INFINITY);
        for (vi, v) in variants.iter().enumerate() {
            for o in Outcome::ALL.into_iter().map(Some).chain([None]) {
                let rows: Vec<usize> = (0..y.len())
                    .filter(|&i| &variant[i] == v && outc[i] == o)
                    .collect();
                let mut xs = Vec::new();
                let mut ys = Vec::new();
                for i in rows {
                    if x[i].is_finite() && y[i].is_finite() && y[i] > 0.0 {
                        xs.push(x[i] * 1e3 + offset(vi));
                        ys.push(y[i]);
                        x_range = (x_range.0.min(x[i] * 1e3), x_range.1.max(x[i] * 1e3));
                    } else {
                        dropped += 1;
                    }
                }
                if !xs.is_empty() {
                    let m = Marker::ALL[vi % Marker::ALL.len()];
                    series.push(Series::points(xs, ys, outcome_rgb(o), m));
                }
            }
        }
        if series.is_empty() {
            continue;
        }
        if dropped > 0 {
            notes.push(format!(
                "{dropped} runs without a value of `{col}` or `{metric}` not shown"
            ));
        }
        let pad = ((x_range.1 - x_range.0) * 0.06).max(1.5);
        let (a, b) = (x_range.0 - pad, x_range.1 + pad);
        // the largest possible jump: a full swing between the limits of the strongest joint
        if metric == "peak_tau_jump" {
            let ceiling = 2.0 * torque_limits().iter().copied().fold(0.0, f64::max);
            series.insert(
                0,
                Series::hline(a, b, ceiling, RGBColor(150, 0, 0)).dashed(),
            );
        }
        // a ratio to the torque limits: the limit
        if metric == "peak_tau_ratio" {
            series.insert(0, Series::hline(a, b, 1.0, RGBColor(150, 0, 0)).dashed());
        }
        let p = Panel::lines(caption, x_label, label, series)
            .x_range(a, b)
            .log_y();
        panels.push(p);
    }
    if panels.is_empty() {
        return Err("runs.parquet has no values of impact_time_mismatch / impact_spread".into());
    }
    let mut legend: Vec<LegendEntry> = variants
        .iter()
        .enumerate()
        .map(|(vi, v)| LegendEntry::marker(v, RGBColor(150, 150, 150), Marker::ALL[vi % 5]))
        .collect();
    legend.extend(outcome_legend(&outc));
    let ceiling = 2.0 * torque_limits().iter().copied().fold(0.0, f64::max);
    if metric == "peak_tau_jump" {
        legend.push(LegendEntry::dashed(
            &format!("largest possible jump {ceiling:.0} N m"),
            RGBColor(150, 0, 0),
        ));
    } else if metric == "peak_tau_ratio" {
        legend.push(LegendEntry::dashed("torque limit", RGBColor(150, 0, 0)));
    }
    let scen: Vec<String> = {
        let mut s = table.str("scenario").unwrap_or_default();
        s.sort();
        s.dedup();
        s
    };
    notes.dedup();
    let mut subtitle = format!(
        "{} · {} runs · colour: outcome, shape: variant (side by side, 1 % of the axis apart)",
        if scen.is_empty() {
            "sweep".to_string()
        } else {
            scen.join(", ")
        },
        table.height()
    );
    if let Some(n) = notes.first() {
        subtitle.push_str(&format!(" · {n}"));
    }
    let n = panels.len();
    let kind = FigureKind::OutcomeVsMismatch;
    let title = format!("Outcome and {metric} against the impact-time mismatch and spread");
    Ok(vec![Figure::new(kind.name(), &title, panels, (1, n))
        .legend(legend)
        .subtitle(&subtitle)])
}
