//! Outcomes and a metric against the impact timing.

use super::canvas::{Built, Figure, LegendEntry, Marker, Panel, Series};
use super::catalog::FigureKind;
use super::data::{torque_limits, Inputs};
use super::palette::{outcome_legend, outcome_rgb, TIMEOUT_RING};
use super::select::Study;
use crate::outcome::Outcome;
use plotters::style::RGBColor;

const LIMIT_RED: RGBColor = RGBColor(150, 0, 0);

/// The axis label of a metric: its name and unit (from the metric table, the schema of
/// runs.parquet's metric columns).
pub fn metric_label(metric: &str) -> String {
    let unit = crate::sim::metrics::METRIC_TABLE
        .iter()
        .find(|d| d.name == metric)
        .map_or("", |d| d.unit);
    if unit == "1" || unit.is_empty() {
        metric.to_string()
    } else {
        format!("{metric} ({unit})")
    }
}

/// One scatter panel of the metric `y` against `x` (ms): one marker shape per variant, one
/// colour per outcome, successes drawn first and failures over them, the runs through the
/// intermediate timeout ringed; `None` without points. Counts the runs left out in `dropped`.
fn scatter(
    st: &Study,
    x: &[f64],
    y: &[f64],
    metric: &str,
    dropped: &mut usize,
) -> Option<(Vec<Series>, (f64, f64))> {
    let nv = st.variants.len();
    // variants side by side at one x value: 1 % of the data's span apart (at least 1 ms of
    // span, so equal values are not spread into a fake range)
    let f = x.iter().copied().filter(|v| v.is_finite()).map(|v| v * 1e3);
    let (lo, hi) = f.fold((f64::INFINITY, f64::NEG_INFINITY), |r, v| {
        (r.0.min(v), r.1.max(v))
    });
    let span = (hi - lo).max(1.0);
    let offset = |vi: usize| (vi as f64 - (nv as f64 - 1.0) / 2.0) * 0.01 * span;
    let mut series = Vec::new();
    let mut x_range = (f64::INFINITY, f64::NEG_INFINITY);
    // successes first, then failures, then unknown outcomes: failures on top
    let mut order: Vec<Option<Outcome>> = Outcome::ALL.into_iter().map(Some).collect();
    order.sort_by_key(|o| o.is_some_and(|o| o.class() != crate::outcome::OutcomeClass::Success));
    order.push(None);
    for o in order {
        for via in [false, true] {
            for (vi, v) in st.variants.iter().enumerate() {
                let rows = (0..y.len()).filter(|&i| {
                    &st.variant[i] == v && st.outcomes[i] == o && st.via_timeout[i] == via
                });
                let (mut xs, mut ys) = (Vec::new(), Vec::new());
                for i in rows {
                    if x[i].is_finite()
                        && y[i].is_finite()
                        && (y[i] > 0.0 || metric_is_signed(metric))
                    {
                        xs.push(x[i] * 1e3 + offset(vi));
                        ys.push(y[i]);
                        x_range = (x_range.0.min(x[i] * 1e3), x_range.1.max(x[i] * 1e3));
                    } else {
                        *dropped += 1;
                    }
                }
                if !xs.is_empty() {
                    let s =
                        Series::points(xs, ys, outcome_rgb(o), Marker::ALL[vi % Marker::ALL.len()]);
                    series.push(if via { s.ringed() } else { s });
                }
            }
        }
    }
    (!series.is_empty()).then_some((series, x_range))
}

/// Metrics that take negative values (drawn on a linear axis).
fn metric_is_signed(metric: &str) -> bool {
    matches!(
        metric,
        "impact_time_mismatch" | "box_offset_x" | "box_offset_y" | "box_yaw_deg"
    )
}

/// Outcome (colour) and a metric (`plot --metric`, default the peak torque jump; log axis)
/// against the impact-time mismatch t₁ − τ and the pad-to-pad impact spread, one marker shape
/// per variant.
pub fn outcome_vs_mismatch(inp: &Inputs) -> Built {
    let st = Study::of(inp)?;
    let metric = inp.metric.as_deref().unwrap_or("peak_tau_jump");
    let label = metric_label(metric);
    let y = st
        .table
        .f64(metric)
        .ok_or(format!("runs.parquet has no `{metric}` column"))?;
    let ceiling = 2.0 * torque_limits().into_iter().fold(0.0, f64::max);
    let mut panels = Vec::new();
    let mut notes = Vec::new();
    let mut constant = Vec::new();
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
        let Some(x) = st.table.f64(col) else { continue };
        let mut dropped = 0;
        let Some((mut series, xr)) = scatter(&st, &x, &y, metric, &mut dropped) else {
            continue;
        };
        if xr.1 - xr.0 < 0.5 {
            constant.push(format!("`{col}` within {:.1} ms", xr.1 - xr.0));
            continue;
        }
        if dropped > 0 {
            notes.push(format!(
                "{dropped} runs without a value of `{col}` or `{metric}` not shown"
            ));
        }
        let pad = ((xr.1 - xr.0) * 0.06).max(1.5);
        let (a, b) = (xr.0 - pad, xr.1 + pad);
        // the largest possible jump: a full swing between the limits of the strongest joint;
        // a ratio to the torque limits: the limit
        match metric {
            "peak_tau_jump" => series.insert(0, Series::hline(a, b, ceiling, LIMIT_RED).dashed()),
            "peak_tau_ratio" => series.insert(0, Series::hline(a, b, 1.0, LIMIT_RED).dashed()),
            _ => {}
        }
        let p = Panel::lines(caption, x_label, &label, series).x_range(a, b);
        panels.push(if metric_is_signed(metric) {
            p
        } else {
            p.log_y()
        });
    }
    if panels.is_empty() {
        return Err(if constant.is_empty() {
            "runs.parquet has no values of impact_time_mismatch / impact_spread".into()
        } else {
            format!(
                "a constant axis: {} (every impact at the same time)",
                constant.join(", ")
            )
        });
    }
    let mut legend: Vec<LegendEntry> = st
        .variants
        .iter()
        .enumerate()
        .map(|(vi, v)| LegendEntry::marker(v, RGBColor(150, 150, 150), Marker::ALL[vi % 5]))
        .collect();
    legend.extend(outcome_legend(&st.outcomes));
    if st.via_timeout.iter().any(|v| *v) {
        legend.push(LegendEntry::timeout(
            "ring: post-impact mode entered at the intermediate timeout",
            TIMEOUT_RING,
            false,
        ));
    }
    match metric {
        "peak_tau_jump" => legend.push(LegendEntry::dashed(
            &format!("largest possible jump {ceiling:.0} N m"),
            LIMIT_RED,
        )),
        "peak_tau_ratio" => legend.push(LegendEntry::dashed("torque limit", LIMIT_RED)),
        _ => {}
    }
    let all: Vec<usize> = (0..st.table.height()).collect();
    let mut parts = vec![
        format!("{} · {} runs", st.scenarios(), st.table.height()),
        "colour: outcome, shape: variant (side by side, 1 % of the axis apart), failures drawn over successes".into(),
    ];
    parts.extend(st.timeout_note(&all));
    parts.extend(notes.into_iter().take(1));
    parts.extend(
        constant
            .into_iter()
            .map(|c| format!("not drawn: a constant axis, {c}")),
    );
    let n = panels.len();
    let kind = FigureKind::OutcomeVsMismatch;
    let title = format!("Outcome and {metric} against the impact-time mismatch and spread");
    Ok(vec![Figure::new(kind.name(), &title, panels, (1, n))
        .legend(legend)
        .subtitle(&parts.join(" · "))])
}
