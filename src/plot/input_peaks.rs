//! `input_peaks_vs_speed`: what a faster impact costs in control input, per variant: the peak
//! |τ|/τ_max, the peak torque jump and the peak pad contact force against
//! `ante.impact_speed_scale` (median over the runs at each speed, 10–90 % bar), one row per
//! value of the other varying axes (never pooled; one figure per scenario file). The peak
//! contact force of a rigid impact is not converged in the substeps (docs/envelope.md): the
//! caption says so.

use super::canvas::{Built, Figure, Panel, Series, HEIGHT};
use super::catalog::FigureKind;
use super::data::{axis_columns, axis_label, axis_short, distinct, fmt_value, Frame, Inputs};
use super::palette::{variant_color, variant_marker, variant_markers};
use super::select::order_variants;
use crate::math::stats::quantile;

/// The speed axis.
pub const SPEED: &str = "ante.impact_speed_scale";

/// The three panels of a row: column, axis label, scale.
const PEAKS: [(&str, &str, f64); 3] = [
    ("peak_tau_ratio", "peak |τ|/τ_max (–)", 1.0),
    ("peak_tau_jump", "peak torque jump (N·m)", 1.0),
    ("peak_contact_force", "peak contact force (kN)", 1e-3),
];

/// Most rows (facets) drawn.
const MAX_ROWS: usize = 6;

/// Each row's facet: the values of the varying axes other than the speed (the scenario's name
/// when there are none).
fn facets(t: &Frame, scenario: &[String]) -> Vec<String> {
    let others: Vec<(String, Vec<f64>)> = axis_columns(t)
        .into_iter()
        .filter(|c| c != SPEED)
        .filter_map(|c| {
            let v = t.f64(&c)?;
            (distinct(&v).len() > 1).then_some((c, v))
        })
        .collect();
    (0..t.height())
        .map(|i| {
            if others.is_empty() {
                return scenario[i].clone();
            }
            let vals: Vec<String> = others
                .iter()
                .map(|(c, v)| format!("{} = {}", axis_short(c), fmt_value(v[i])))
                .collect();
            vals.join(", ")
        })
        .collect()
}

/// One panel: a peak per variant against the speed, the rows of `facet` only.
fn peak_panel(
    t: &Frame,
    (col, label, scale): (&str, &str, f64),
    rows: &[usize],
    variants: &[String],
) -> Result<Panel, String> {
    let y = t
        .f64(col)
        .ok_or(format!("runs.parquet has no `{col}` column"))?;
    let speed = t.f64(SPEED).expect("checked");
    let variant = t.str("variant").expect("checked");
    let speeds = distinct(&rows.iter().map(|&i| speed[i]).collect::<Vec<_>>());
    let nv = variants.len() as f64;
    let span = speeds.last().map_or(0.0, |l| l - speeds[0]);
    let shift =
        |k: usize| (k as f64 - (nv - 1.0) / 2.0) * span / (speeds.len() as f64 * 4.0 * nv).max(1.0);
    let mut series = Vec::new();
    for (k, v) in variants.iter().enumerate() {
        let c = variant_color(v);
        let (mut mx, mut my) = (Vec::new(), Vec::new());
        for &s in &speeds {
            let mut vals: Vec<f64> = rows
                .iter()
                .filter(|&&i| variant[i] == *v && speed[i] == s)
                .map(|&i| y[i] * scale)
                .filter(|x| x.is_finite())
                .collect();
            vals.sort_by(f64::total_cmp);
            let (Some(p10), Some(p50), Some(p90)) = (
                quantile(&vals, 0.1),
                quantile(&vals, 0.5),
                quantile(&vals, 0.9),
            ) else {
                continue;
            };
            let xk = s + shift(k);
            if p90 > p10 {
                series.push(Series::new(vec![xk, xk], vec![p10, p90], c).width(3));
            }
            mx.push(xk);
            my.push(p50);
        }
        series.push(Series::new(mx.clone(), my.clone(), c));
        series.push(Series::points(mx, my, c, variant_marker(v)));
    }
    Ok(Panel::lines("", &axis_label(SPEED), label, series))
}

/// The figure of a sweep over the impact speed (or why not).
pub fn input_peaks_vs_speed(inp: &Inputs) -> Built {
    let t = inp.table.as_ref().ok_or("no runs.parquet")?;
    let speed = t.f64(SPEED).ok_or(format!(
        "no `{SPEED}` axis (a sweep over the impact speed is needed)"
    ))?;
    let n_speeds = distinct(&speed).len();
    if n_speeds < 2 {
        return Err(format!(
            "`{SPEED}` takes {n_speeds} value(s): needs two or more"
        ));
    }
    let variant = t
        .str("variant")
        .ok_or("runs.parquet has no `variant` column")?;
    let scenario = t
        .str("scenario")
        .ok_or("runs.parquet has no `scenario` column")?;
    let facet = facets(t, &scenario);
    let mut names: Vec<&str> = Vec::new();
    for f in &facet {
        if !names.contains(&f.as_str()) {
            names.push(f);
        }
    }
    if names.len() > MAX_ROWS {
        return Err(format!(
            "{} combinations of the other axes: at most {MAX_ROWS} rows (plot a sweep with fewer axes)",
            names.len()
        ));
    }
    let variants = order_variants(variant);
    let mut panels = Vec::new();
    for name in &names {
        let rows: Vec<usize> = (0..t.height()).filter(|&i| facet[i] == *name).collect();
        for peak in PEAKS {
            let mut p = peak_panel(t, peak, &rows, &variants)?;
            p.caption = name.to_string();
            if peak.0 == "peak_tau_ratio" {
                p = p.y_range(0.0, 1.05);
            }
            panels.push(p);
        }
    }
    let height = HEIGHT.max(120 + 330 * names.len() as u32);
    Ok(vec![Figure::of(FigureKind::InputPeaksVsSpeed, panels, (names.len(), PEAKS.len()))
        .height(height)
        .legend(variant_markers(&variants))
        .subtitle("median over the runs at each speed, bar 10–90 %; the rigid impact's peak force is not converged in the substeps")])
}
