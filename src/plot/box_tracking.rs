//! The box during the lift: its pose against the post-impact reference the controller tracked
//! (the trace's `ref_box_*` columns), per variant of the most perturbed run group.

use super::canvas::{Built, Figure, LegendEntry, Panel, Series};
use super::catalog::FigureKind;
use super::data::{Inputs, RunData, T_LABEL};
use super::markers::tau_line;
use super::palette::{variant_color, BLACK_};
use super::select::impact_group;

/// A trace column, if it has a finite value.
fn column(r: &RunData, name: &str) -> Option<Vec<f64>> {
    r.trace()
        .f64(name)
        .filter(|v| v.iter().any(|x| x.is_finite()))
}

/// The largest difference between two references where both exist.
fn max_gap(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// One position component: every variant's measured box position (solid, its colour) and the
/// reference (black dashed; each variant's own, thin and in its colour, where the variants'
/// references differ by more than 0.1 mm).
fn position_panel(runs: &[(&RunData, Vec<f64>)], c: &str, caption: &str) -> Option<(Panel, bool)> {
    let mut series = Vec::new();
    let mut refs: Vec<(&RunData, Vec<f64>)> = Vec::new();
    for (r, t) in runs {
        if let Some(y) = column(r, &format!("box_pos_{c}")) {
            series.push(Series::new(t.clone(), y, variant_color(&r.variant)).width(3));
        }
        if let Some(y) = column(r, &format!("ref_box_pos_{c}")) {
            refs.push((r, y));
        }
    }
    if series.is_empty() || refs.is_empty() {
        return None;
    }
    let differ = refs.iter().any(|(_, y)| max_gap(y, &refs[0].1) > 1e-4);
    for (r, y) in &refs {
        let t = runs
            .iter()
            .find(|(q, _)| std::ptr::eq(*q, *r))
            .map(|x| x.1.clone())?;
        let color = if differ {
            variant_color(&r.variant)
        } else {
            BLACK_
        };
        series.push(Series::new(t, y.clone(), color).dashed().width(2));
        if !differ {
            break;
        }
    }
    Some((
        Panel::lines(caption, "", &format!("box {c} (m)"), series),
        differ,
    ))
}

/// An error norm of every variant (log axis, `scale` × the trace column).
fn error_panel(
    runs: &[(&RunData, Vec<f64>)],
    col: &str,
    caption: &str,
    y_label: &str,
    scale: f64,
) -> Option<Panel> {
    let series: Vec<Series> = runs
        .iter()
        .filter_map(|(r, t)| {
            let y = column(r, col)?.iter().map(|x| x * scale).collect();
            Some(Series::new(t.clone(), y, variant_color(&r.variant)).width(2))
        })
        .collect();
    (!series.is_empty()).then(|| Panel::lines(caption, T_LABEL, y_label, series).log_y())
}

/// The box's height and lateral position against the post-impact reference, and its position
/// and orientation errors, from 50 ms before the first impact to the end of the run, one line
/// per variant of the most perturbed run group.
pub fn box_tracking(inp: &Inputs) -> Built {
    let group = impact_group(inp)?;
    let runs: Vec<(&RunData, Vec<f64>)> = group.iter().filter_map(|r| Some((*r, r.t()?))).collect();
    let t1 = group
        .iter()
        .filter_map(|r| r.t_first_impact)
        .fold(f64::INFINITY, f64::min);
    let end = runs
        .iter()
        .filter_map(|(_, t)| t.last().copied())
        .fold(f64::NEG_INFINITY, f64::max);
    if !(t1.is_finite() && end > t1) {
        return Err("no run with an impact and a trace after it".into());
    }
    let w = (t1 - 0.05, end);
    let (Some((pz, dz)), Some((py, dy))) = (
        position_panel(&runs, "z", "box height: the lift"),
        position_panel(&runs, "y", "box y (the face normal)"),
    ) else {
        return Err(
            "traces have no `ref_box_pos_*` values (no run reached the post-impact mode)".into(),
        );
    };
    let mut panels = vec![pz, py];
    panels.extend(error_panel(
        &runs,
        "box_pos_err",
        "box position error ‖p − p_ref‖",
        "error (mm)",
        1e3,
    ));
    panels.extend(error_panel(
        &runs,
        "box_ori_err",
        "box orientation error ‖log(Rᵀ R_ref)‖",
        "error (deg)",
        180.0 / std::f64::consts::PI,
    ));
    let panels: Vec<Panel> = panels
        .into_iter()
        .map(|p| tau_line(p.x_range(w.0, w.1), inp.tau))
        .collect();
    let mut legend: Vec<LegendEntry> = runs
        .iter()
        .map(|(r, _)| {
            LegendEntry::line(
                &format!("{} ({})", r.variant, r.outcome.as_deref().unwrap_or("?")),
                variant_color(&r.variant),
            )
        })
        .collect();
    let refs_note = if dz || dy {
        legend.push(LegendEntry::dashed("each variant's reference", BLACK_));
        "dashed: each variant's calibrated post-impact reference (they differ)"
    } else {
        legend.push(LegendEntry::dashed(
            "post-impact reference (calibrated; the same for every variant)",
            BLACK_,
        ));
        "dashed: the calibrated post-impact reference, the same for every variant"
    };
    let subtitle = format!(
        "{} · {refs_note} · the reference and the errors exist from each variant's entry into the post-impact mode",
        group[0].identity()
    );
    Ok(vec![Figure::of(FigureKind::BoxTracking, panels, (2, 2))
        .legend(legend)
        .subtitle(&subtitle)])
}
