//! The impact-map validation: each impact event's torque-compensated rigid impact map (the
//! trace's `impact_map_*` columns) against the simulated velocities where the event ends.

use super::canvas::{Built, Figure, LegendEntry, Marker, Panel, Series};
use super::catalog::FigureKind;
use super::data::{Inputs, RunData, ARMS, XYZ};
use super::palette::{palette, variant_color, GREY, XYZ_COLORS};
use super::select::impact_group;

/// The literature's simulation-versus-experiment error of the impact map in the kinetic-energy
/// norm (van Steen et al., IEEE T-RO 2024), drawn for scale.
const LITERATURE_ERR: f64 = 0.031;

/// The trace rows where an event's map is compared (`impact_map_event` > 0).
fn event_rows(r: &RunData) -> Option<Vec<usize>> {
    let ev = r.trace().f64("impact_map_event")?;
    let rows: Vec<usize> = (0..ev.len()).filter(|&k| ev[k] > 0.5).collect();
    (!rows.is_empty()).then_some(rows)
}

/// Predicted (map) against simulated values at the event rows: `(simulated, predicted)`.
fn pairs(r: &RunData, rows: &[usize], sim: &str, map: &str) -> Option<(Vec<f64>, Vec<f64>)> {
    let (s, m) = (r.trace().f64(sim)?, r.trace().f64(map)?);
    Some((
        rows.iter().map(|&k| s[k]).collect(),
        rows.iter().map(|&k| m[k]).collect(),
    ))
}

/// The identity line over the range of the points.
fn identity(series: &[Series]) -> Series {
    let v = series
        .iter()
        .flat_map(|s| s.x.iter().chain(&s.y))
        .copied()
        .filter(|x| x.is_finite());
    let (lo, hi) = v.fold((f64::INFINITY, f64::NEG_INFINITY), |r, x| {
        (r.0.min(x), r.1.max(x))
    });
    let pad = 0.05 * (hi - lo).max(1e-6);
    Series::new(vec![lo - pad, hi + pad], vec![lo - pad, hi + pad], GREY).dashed()
}

/// A parity panel: each `(simulated column, map column, colour, marker)` as points, the
/// identity line behind them.
fn parity(
    r: &RunData,
    rows: &[usize],
    cols: &[(String, String, plotters::style::RGBColor, Marker)],
    caption: &str,
    unit: &str,
) -> Option<Panel> {
    let mut series: Vec<Series> = cols
        .iter()
        .filter_map(|(s, m, c, mk)| {
            let (x, y) = pairs(r, rows, s, m)?;
            Some(Series::points(x, y, *c, *mk))
        })
        .collect();
    if series.is_empty() {
        return None;
    }
    series.insert(0, identity(&series));
    let p = Panel::lines(
        caption,
        &format!("simulated ({unit})"),
        &format!("impact map ({unit})"),
        series,
    );
    Some(p)
}

/// Every variant's relative error per event in the kinetic-energy norm (log axis) against the
/// event's end after `t1`, with the literature's figure for scale.
fn error_panel(with: &[(&RunData, Vec<usize>)], t1: f64) -> Panel {
    let mut errs = Vec::new();
    let mut x_max: f64 = 1.0;
    for (r, rows) in with {
        let (Some(t), Some(e)) = (r.t(), r.trace().f64("impact_map_energy_err")) else {
            continue;
        };
        let x: Vec<f64> = rows.iter().map(|&k| (t[k] - t1) * 1e3).collect();
        x_max = x.iter().copied().fold(x_max, f64::max);
        let y: Vec<f64> = rows.iter().map(|&k| e[k] * 100.0).collect();
        let c = variant_color(&r.variant);
        errs.push(Series::new(x.clone(), y.clone(), c).width(1));
        errs.push(Series::points(x, y, c, Marker::Circle));
    }
    errs.insert(
        0,
        Series::hline(-5.0, x_max + 5.0, LITERATURE_ERR * 100.0, GREY).dashed(),
    );
    Panel::lines(
        "error per event, ‖ν_sim − ν_map‖_M / ‖ν_sim‖_M",
        "event end − t₁ (ms)",
        "error (%)",
        errs,
    )
    .log_y()
}

/// Per event of the most perturbed run group: the box's and the joints' velocities the map
/// predicts against the simulated ones where the event ends (one run), and every variant's
/// relative error per event in the kinetic-energy norm.
pub fn impact_map(inp: &Inputs) -> Built {
    let group = impact_group(inp)?;
    let with: Vec<(&RunData, Vec<usize>)> = group
        .iter()
        .filter_map(|r| Some((*r, event_rows(r)?)))
        .collect();
    let Some((run, rows)) = with.first() else {
        return Err("traces have no `impact_map_*` columns with an event (no impact, or a trace from before they were recorded)".into());
    };
    let box_cols: Vec<_> = XYZ
        .iter()
        .enumerate()
        .flat_map(|(k, c)| {
            [
                (
                    format!("box_vel_{c}"),
                    format!("impact_map_box_vel_{c}"),
                    XYZ_COLORS[k],
                    Marker::Circle,
                ),
                (
                    format!("box_angvel_{c}"),
                    format!("impact_map_box_angvel_{c}"),
                    XYZ_COLORS[k],
                    Marker::Triangle,
                ),
            ]
        })
        .collect();
    let joint_cols: Vec<_> = ARMS
        .iter()
        .enumerate()
        .flat_map(|(a, (arm, _))| {
            (0..7).map(move |j| {
                let mk = if a == 0 {
                    Marker::Circle
                } else {
                    Marker::Square
                };
                (
                    format!("{arm}_dq_{j}"),
                    format!("impact_map_{arm}_dq_{j}"),
                    palette(j),
                    mk,
                )
            })
        })
        .collect();
    let mut panels = Vec::new();
    panels.extend(parity(
        run,
        rows,
        &box_cols,
        "box twist: ● v (m/s), ▲ ω (rad/s)",
        "m/s, rad/s",
    ));
    panels.extend(parity(
        run,
        rows,
        &joint_cols,
        "joint velocities: ● KUKA 1, ■ KUKA 2",
        "rad/s",
    ));
    if panels.is_empty() {
        return Err("traces lack the simulated or the map velocities".into());
    }
    panels.push(error_panel(&with, run.t_first_impact.unwrap_or(inp.tau)));
    let mut legend = vec![
        LegendEntry::marker("x", XYZ_COLORS[0], Marker::Circle),
        LegendEntry::marker("y", XYZ_COLORS[1], Marker::Circle),
        LegendEntry::marker("z", XYZ_COLORS[2], Marker::Circle),
        LegendEntry::dashed("identity (map = simulation)", GREY),
    ];
    legend.extend(
        with.iter()
            .map(|(r, _)| LegendEntry::line(&r.variant, variant_color(&r.variant))),
    );
    legend.push(LegendEntry::dashed(
        "3.1 %: simulation vs experiment (van Steen et al. 2024)",
        GREY,
    ));
    let last = run
        .number("impact_map_energy_err")
        .map_or(String::new(), |e| {
            format!(" · last event {:.2} %", e * 100.0)
        });
    let subtitle = format!(
        "{} · {} events{last} · each event's map starts from the state just before the event and is compared where it ends (the next event's start, or the impact's completion) · joints coloured 1–7 as in torque_impact",
        run.identity_with_variant(),
        rows.len()
    );
    let n = panels.len();
    Ok(vec![Figure::of(FigureKind::ImpactMap, panels, (1, n))
        .legend(legend)
        .subtitle(&subtitle)])
}
