//! The joint torques around the impact, per variant.

use super::canvas::{Built, Figure, LegendEntry, Panel, Series};
use super::catalog::FigureKind;
use super::data::{torque_limits, Inputs, ARMS, T_LABEL};
use super::markers::{with_impact_markers, ImpactTimes};
use super::palette::{palette, BLACK_};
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

/// Every joint's torque over [t₁ − 20 ms, t₁ + 100 ms], normalised by its limit, one panel per
/// variant of the most perturbed run group.
pub fn torque_impact(inp: &Inputs) -> Built {
    let group = impact_group(inp)?;
    let t1 = group
        .iter()
        .filter_map(|r| r.t_first_impact)
        .min_by(f64::total_cmp)
        .expect("impact group has an impact");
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
