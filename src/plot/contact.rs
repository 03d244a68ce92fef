//! The contact forces per pad around the impact.

use super::canvas::{Built, Figure, LegendEntry, Panel, Series};
use super::catalog::FigureKind;
use super::data::{Inputs, RunData, ARMS, T_LABEL};
use super::markers::{with_impact_markers, ImpactTimes};
use super::palette::{palette, BLACK_};
use super::select::impact_group;
use crate::outcome::Outcome;
use plotters::style::RGBColor;

const TARGET_TEAL: RGBColor = RGBColor(120, 200, 210);

/// The variant the contact figure shows from a group: the first success in the thesis's order,
/// else the first.
fn contact_run<'a>(group: &[&'a RunData]) -> &'a RunData {
    group
        .iter()
        .copied()
        .find(|r| {
            r.outcome
                .as_deref()
                .and_then(|o| o.parse::<Outcome>().ok())
                .is_some_and(|o| o.class() == crate::outcome::OutcomeClass::Success)
        })
        .unwrap_or(group[0])
}

/// Per pad: measured normal and tangential force, the QP's planned normal force and the force
/// task's target (log axis), and the number of force-carrying points.
pub fn contact_forces(inp: &Inputs) -> Built {
    let group = impact_group(inp)?;
    let run = contact_run(&group);
    let t = run.t().ok_or("trace without `t`")?;
    let times = ImpactTimes::of(run);
    let t1 = times.t1.ok_or("run without an impact")?;
    let end = [times.t3, times.post]
        .into_iter()
        .flatten()
        .fold(t1, f64::max);
    let (a, b) = (t1 - 0.02, end + 0.1);
    // the force task's target, as the controller recorded it (post-impact mode only)
    let target = |arm: &str| run.trace().f64(&format!("{arm}_force_target"));
    let squeeze = ARMS
        .iter()
        .filter_map(|(arm, _)| target(arm)?.into_iter().find(|x| x.is_finite()))
        .next();
    let mut force_panels = Vec::new();
    let mut point_panels = Vec::new();
    let mut f_max: f64 = 1.0;
    for (arm, label) in ARMS {
        let tr = run.trace();
        let Some(fn_) = tr.f64(&format!("{arm}_contact_normal_force")) else {
            continue;
        };
        let ft = tr.f64(&format!("{arm}_contact_tangential_force"));
        let fq = tr.f64(&format!("{arm}_qp_normal_force"));
        let np = tr.f64(&format!("{arm}_contact_points"));
        for (k, &tk) in t.iter().enumerate() {
            if tk >= a && tk <= b && fn_[k].is_finite() {
                f_max = f_max.max(fn_[k]);
            }
        }
        // the force task acts in the post-impact mode only (NaN before)
        let mut series = Vec::new();
        if let Some(y) = target(arm) {
            series.push(Series::new(t.clone(), y, TARGET_TEAL).width(6));
        }
        series.push(Series::new(t.clone(), fn_, palette(0)).width(2));
        if let Some(ft) = ft {
            series.push(Series::new(t.clone(), ft, palette(1)));
        }
        if let Some(fq) = fq {
            series.push(Series::new(t.clone(), fq, BLACK_).dashed().width(3));
        }
        let p = Panel::lines(&format!("{label}: forces"), "", "force (N)", series)
            .x_range(a, b)
            .log_y();
        force_panels.push(with_impact_markers(p, &times, inp.tau));
        if let Some(np) = np {
            let p = Panel::lines(
                &format!("{label}: force-carrying points"),
                T_LABEL,
                "points",
                vec![Series::new(t.clone(), np, palette(4)).width(3)],
            )
            .x_range(a, b)
            .y_range(-0.3, 4.6);
            point_panels.push(with_impact_markers(p, &times, inp.tau));
        }
    }
    if force_panels.is_empty() {
        return Err("traces have no `<arm>_contact_normal_force` columns".into());
    }
    // one force scale for both pads, from 0.1 N (zero force: no contact, not drawn)
    let top = 10f64.powf(f_max.log10().ceil());
    let force_panels: Vec<Panel> = force_panels
        .into_iter()
        .map(|p| p.y_range(0.1, top))
        .collect();
    let cols = force_panels.len();
    let rows = if point_panels.len() == cols { 2 } else { 1 };
    let mut panels = force_panels;
    if rows == 2 {
        panels.extend(point_panels);
    }
    let mut legend = vec![
        LegendEntry::line("measured normal", palette(0)),
        LegendEntry::line("measured tangential", palette(1)),
        LegendEntry::dashed("QP planned normal", BLACK_),
        LegendEntry::line(
            &match squeeze {
                Some(f) => format!("force-task target {f:.0} N (post-impact mode)"),
                None => "force-task target (not in this trace)".into(),
            },
            TARGET_TEAL,
        ),
        LegendEntry::line("points (1 point, 2 line, ≥3 surface)", palette(4)),
    ];
    legend.extend(times.legend_of());
    let subtitle = format!(
        "{} · {} · log force axis from 0.1 N (zero force: no contact)",
        run.identity_with_variant(),
        run.outcome.as_deref().unwrap_or("?")
    );
    Ok(vec![Figure::of(
        FigureKind::ContactForces,
        panels,
        (rows, cols),
    )
    .legend(legend)
    .subtitle(&subtitle)])
}
