//! The joint torques around the impact, per variant.

use super::canvas::{Built, Figure, LegendEntry, Panel, Series};
use super::catalog::FigureKind;
use super::data::{torque_limits, Inputs, RunData, ARMS, T_LABEL};
use super::markers::{with_impact_markers, ImpactTimes};
use super::palette::{palette, variant_color, BLACK_};
use super::select::impact_group;
use plotters::style::RGBColor;

const LIMIT_RED: RGBColor = RGBColor(150, 0, 0);

pub fn grid_for(n: usize) -> (usize, usize) {
    match n {
        0..=3 => (1, n.max(1)),
        4 => (2, 2),
        _ => (2, n.div_ceil(2)),
    }
}

/// The run group of the impact figures that compare variants: the most perturbed group, with
/// at least two variants, and its first impact.
fn variant_group(inp: &Inputs) -> Result<(Vec<&RunData>, f64), String> {
    let group = impact_group(inp)?;
    if group.len() < 2 {
        return Err(format!(
            "one variant ({}) in the run group {}: the figure compares variants (a sweep of several)",
            group[0].variant,
            group[0].identity()
        ));
    }
    let t1 = group
        .iter()
        .filter_map(|r| r.t_first_impact)
        .min_by(f64::total_cmp)
        .expect("impact group has an impact");
    Ok((group, t1))
}

/// The largest torque change between consecutive steps over the joints of both arms, per
/// step (N m; NaN at the first step).
fn torque_steps(r: &RunData) -> Option<Vec<f64>> {
    let n = r.t()?.len();
    let mut out = vec![f64::NAN; n];
    for (arm, _) in ARMS {
        for j in 0..7 {
            let tau = r.trace().f64(&format!("{arm}_tau_{j}"))?;
            for k in 1..n {
                let d = (tau[k] - tau[k - 1]).abs();
                out[k] = if out[k].is_nan() { d } else { out[k].max(d) };
            }
        }
    }
    Some(out)
}

/// The largest value of `y` with `t` in `[a, b]`.
fn peak_in(t: &[f64], y: &[f64], (a, b): (f64, f64)) -> f64 {
    t.iter()
        .zip(y)
        .filter(|(t, y)| **t >= a && **t <= b && y.is_finite())
        .map(|(_, y)| *y)
        .fold(0.0, f64::max)
}

/// The joint torques (N m) of the variants of the most perturbed run group overlaid over
/// [t₁ − 20 ms, t₁ + 100 ms]: the three joints with the largest torque step in the window, one
/// panel each, and the largest step per control step Δτ = maxⱼ |τₖ − τₖ₋₁| (log axis).
pub fn torque_overlay(inp: &Inputs) -> Built {
    let (group, t1) = variant_group(inp)?;
    let w = (t1 - 0.02, t1 + 0.1);
    let runs: Vec<(&RunData, Vec<f64>)> = group.iter().filter_map(|r| Some((*r, r.t()?))).collect();
    // rank (arm, joint) by the largest step any variant takes in the window
    let mut ranked: Vec<(f64, usize, usize)> = Vec::new();
    for (a, (arm, _)) in ARMS.iter().enumerate() {
        for j in 0..7 {
            let step = runs
                .iter()
                .filter_map(|(r, t)| {
                    let tau = r.trace().f64(&format!("{arm}_tau_{j}"))?;
                    let d: Vec<f64> = (0..tau.len())
                        .map(|k| {
                            if k == 0 {
                                f64::NAN
                            } else {
                                (tau[k] - tau[k - 1]).abs()
                            }
                        })
                        .collect();
                    Some(peak_in(t, &d, w))
                })
                .fold(f64::NAN, f64::max);
            if step.is_finite() {
                ranked.push((step, a, j));
            }
        }
    }
    if ranked.is_empty() {
        return Err("traces have no `<arm>_tau_<j>` columns".into());
    }
    ranked.sort_by(|x, y| y.0.total_cmp(&x.0));
    let marks = ImpactTimes::first_impact(Some(t1));
    let mut panels = Vec::new();
    for &(step, a, j) in ranked.iter().take(3) {
        let (arm, label) = ARMS[a];
        let series = runs
            .iter()
            .filter_map(|(r, t)| {
                let tau = r.trace().f64(&format!("{arm}_tau_{j}"))?;
                Some(Series::new(t.clone(), tau, variant_color(&r.variant)).width(2))
            })
            .collect();
        let caption = format!("{label} joint {}: largest step {step:.1} N m", j + 1);
        let p = Panel::lines(&caption, "", "τ (N m)", series).x_range(w.0, w.1);
        panels.push(with_impact_markers(p, &marks, inp.tau));
    }
    let mut steps = Vec::new();
    let mut peaks = Vec::new();
    for (r, t) in &runs {
        if let Some(d) = torque_steps(r) {
            peaks.push(format!("{} {:.1}", r.variant, peak_in(t, &d, w)));
            steps.push(Series::new(t.clone(), d, variant_color(&r.variant)).width(2));
        }
    }
    let p = Panel::lines(
        "torque step per control step, largest over the joints",
        T_LABEL,
        "Δτ (N m)",
        steps,
    )
    .x_range(w.0, w.1)
    .log_y();
    panels.push(with_impact_markers(p, &marks, inp.tau));
    let mut legend: Vec<LegendEntry> = runs
        .iter()
        .map(|(r, _)| LegendEntry::line(&r.variant, variant_color(&r.variant)))
        .collect();
    legend.extend(
        marks
            .legend_of()
            .into_iter()
            .filter(|e| e.label.starts_with("t₁") || e.label.starts_with("τ")),
    );
    let subtitle = format!(
        "{} · the three joints with the largest torque step in the window · peak Δτ (N m): {}",
        group[0].identity(),
        peaks.join(", ")
    );
    Ok(vec![Figure::of(FigureKind::TorqueOverlay, panels, (2, 2))
        .legend(legend)
        .subtitle(&subtitle)])
}

/// Every joint's torque over [t₁ − 20 ms, t₁ + 100 ms], normalised by its limit, one panel per
/// variant of the most perturbed run group.
pub fn torque_impact(inp: &Inputs) -> Built {
    let (group, t1) = variant_group(inp)?;
    let (a, b) = (t1 - 0.02, t1 + 0.1);
    let limits = torque_limits();
    let mut panels = Vec::new();
    for r in &group {
        let Some(t) = r.t() else { continue };
        let mut series = Vec::new();
        let mut peak: f64 = 0.0;
        for (arm_i, (arm, _)) in ARMS.iter().enumerate() {
            for (j, lim) in limits.iter().enumerate() {
                let Some(tau) = r.trace().f64(&format!("{arm}_tau_{j}")) else {
                    continue;
                };
                let y: Vec<f64> = tau.iter().map(|x| x / lim).collect();
                for (k, &tk) in t.iter().enumerate() {
                    if tk >= a && tk <= b && y[k].is_finite() {
                        peak = peak.max(y[k].abs());
                    }
                }
                let s = Series::new(t.clone(), y, palette(j));
                series.push(if arm_i == 1 { s.dashed() } else { s });
            }
        }
        if series.is_empty() {
            continue;
        }
        series.push(Series::hline(a, b, 1.0, LIMIT_RED).width(3));
        series.push(Series::hline(a, b, -1.0, LIMIT_RED).width(3));
        let outcome = r.outcome.as_deref().unwrap_or("?");
        let caption = format!("{}: {outcome}, peak {peak:.2}", r.variant);
        let p = Panel::lines(&caption, T_LABEL, "τ / τ_max", series)
            .x_range(a, b)
            .y_range(-1.12, 1.12);
        panels.push(with_impact_markers(p, &ImpactTimes::of(r), inp.tau));
    }
    if panels.is_empty() {
        return Err("traces have no `<arm>_tau_<j>` columns".into());
    }
    let mut legend: Vec<LegendEntry> = (0..limits.len())
        .map(|j| LegendEntry::line(&format!("joint {}", j + 1), palette(j)))
        .collect();
    legend.push(LegendEntry::line("KUKA 1", BLACK_));
    legend.push(LegendEntry::dashed("KUKA 2", BLACK_));
    legend.push(LegendEntry::line("limit ±τ_max", LIMIT_RED));
    legend.extend(ImpactTimes::legend());
    if group
        .iter()
        .any(|r| ImpactTimes::of(r).t3_sustained.is_some())
    {
        legend.extend(
            ImpactTimes::of(group[0])
                .legend_of()
                .into_iter()
                .filter(|e| e.label.starts_with("t₃*")),
        );
    }
    let lim: Vec<String> = limits.iter().map(|x| format!("{x:.0}")).collect();
    let subtitle = format!(
        "{} · τ_max = {} N m (URDF)",
        group[0].identity(),
        lim.join("/")
    );
    let n = panels.len();
    Ok(vec![Figure::of(
        FigureKind::TorqueImpact,
        panels,
        grid_for(n),
    )
    .legend(legend)
    .subtitle(&subtitle)])
}
