//! `input_peaks_vs_speed`: what a faster impact costs in control input, per variant: the peak
//! |τ|/τ_max, the peak torque jump and the peak pad contact force against
//! `ante.impact_speed_scale` (median over the runs at each speed, 10–90 % bar), one row per
//! scenario file and value of the other varying axes (never pooled). The peak contact force of
//! a rigid impact is not converged in the substeps (docs/envelope.md): the caption says so.

use super::data::{axis_columns, fmt_value, Inputs};
use super::figure::{Figure, LegendEntry, Marker, Panel, Series};
use super::frontier::{variant_color, variants_in_order};
use crate::sweep::compare::quantile;

/// The speed axis.
pub const SPEED: &str = "ante.impact_speed_scale";

/// The three panels: column, axis label, scale.
const PEAKS: [(&str, &str, f64); 3] = [
    ("peak_tau_ratio", "peak |τ|/τ_max (–)", 1.0),
    ("peak_tau_jump", "peak torque jump (N·m)", 1.0),
    ("peak_contact_force", "peak contact force (kN)", 1e-3),
];

/// Most rows (facets) drawn.
const MAX_ROWS: usize = 6;

pub fn input_peaks_vs_speed(inp: &Inputs) -> Result<Vec<Figure>, String> {
    let t = inp.table.as_ref().ok_or("no runs.parquet")?;
    let speed = t.f64(SPEED).ok_or(format!(
        "no `{SPEED}` axis (a sweep over the impact speed is needed)"
    ))?;
    let mut speeds: Vec<f64> = speed.iter().copied().filter(|x| x.is_finite()).collect();
    speeds.sort_by(f64::total_cmp);
    speeds.dedup();
    if speeds.len() < 2 {
        return Err(format!(
            "`{SPEED}` takes {} value(s): needs two or more",
            speeds.len()
        ));
    }
    let variant = t.str("variant").ok_or("no `variant` column")?;
    let scenario = t.str("scenario").ok_or("no `scenario` column")?;
    let others: Vec<(String, Vec<f64>)> = axis_columns(t)
        .into_iter()
        .filter(|c| c != SPEED)
        .filter_map(|c| {
            let v = t.f64(&c)?;
            let mut d: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
            d.sort_by(f64::total_cmp);
            d.dedup();
            (d.len() > 1).then_some((c, v))
        })
        .collect();
    let facet: Vec<String> = (0..t.height())
        .map(|i| {
            std::iter::once(scenario[i].clone())
                .chain(others.iter().map(|(c, v)| {
                    format!(
                        "{} = {}",
                        c.rsplit('.').next().unwrap_or(c),
                        fmt_value(v[i])
                    )
                }))
                .collect::<Vec<_>>()
                .join(", ")
        })
        .collect();
    let mut facets: Vec<String> = Vec::new();
    for f in &facet {
        if !facets.contains(f) {
            facets.push(f.clone());
        }
    }
    if facets.len() > MAX_ROWS {
        return Err(format!(
            "{} combinations of scenario and other axes: at most {MAX_ROWS} rows (plot a sweep with fewer axes)",
            facets.len()
        ));
    }
    let variants = variants_in_order(&variant);
    let nv = variants.len() as f64;
    let span = speeds.last().unwrap() - speeds[0];
    let shift = |k: usize| (k as f64 - (nv - 1.0) / 2.0) * span / (speeds.len() as f64 * 4.0 * nv);
    let mut panels = Vec::new();
    for f in &facets {
        for (col, label, scale) in PEAKS {
            let y = t.f64(col).ok_or(format!("no `{col}` column"))?;
            let mut series = Vec::new();
            for (k, v) in variants.iter().enumerate() {
                let c = variant_color(v, k);
                let mut med = (Vec::new(), Vec::new());
                for &s in &speeds {
                    let mut vals: Vec<f64> = (0..t.height())
                        .filter(|&i| facet[i] == *f && variant[i] == *v && speed[i] == s)
                        .map(|i| y[i] * scale)
                        .filter(|x| x.is_finite())
                        .collect();
                    if vals.is_empty() {
                        continue;
                    }
                    vals.sort_by(f64::total_cmp);
                    let xk = s + shift(k);
                    let (p10, p90) = (quantile(&vals, 0.1).unwrap(), quantile(&vals, 0.9).unwrap());
                    if p90 > p10 {
                        series.push(Series::new(vec![xk, xk], vec![p10, p90], c).width(3));
                    }
                    med.0.push(xk);
                    med.1.push(quantile(&vals, 0.5).unwrap());
                }
                series.push(Series::new(med.0.clone(), med.1.clone(), c));
                series.push(Series::points(
                    med.0,
                    med.1,
                    c,
                    Marker::ALL[k % Marker::ALL.len()],
                ));
            }
            let mut p = Panel::lines(f, SPEED, label, series);
            if col == "peak_tau_ratio" {
                p = p.y_range(0.0, 1.05);
            }
            panels.push(p);
        }
    }
    let legend = variants
        .iter()
        .enumerate()
        .map(|(k, v)| {
            LegendEntry::marker(v, variant_color(v, k), Marker::ALL[k % Marker::ALL.len()])
        })
        .collect();
    let kind = super::catalog::FigureKind::InputPeaksVsSpeed;
    Ok(vec![Figure::of(kind, panels, (facets.len(), PEAKS.len()))
        .legend(legend)
        .subtitle("median over the runs at each speed, bar 10–90 %; the rigid impact's peak force is not converged in the substeps")])
}
