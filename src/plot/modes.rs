//! The controller modes over a run (thesis Fig 3.14).

use super::canvas::{Band, Built, Figure, LegendEntry, ModeBar, Panel, Series};
use super::catalog::FigureKind;
use super::data::{Inputs, RunData, ARMS, T_LABEL};
use super::markers::{with_impact_markers, ImpactTimes};
use super::palette::{mode_color, BLACK_, RED};
use crate::outcome::Outcome;
use plotters::style::RGBColor;

/// Mode segments from a trace.
pub(crate) fn mode_segments(t: &[f64], mode: &[String]) -> Vec<(f64, f64, String)> {
    let mut out: Vec<(f64, f64, String)> = Vec::new();
    for (i, m) in mode.iter().enumerate() {
        let t1 = t.get(i + 1).copied().unwrap_or(t[i]);
        match out.last_mut() {
            Some(last) if &last.2 == m => last.1 = t1,
            _ => out.push((t[i], t1, m.clone())),
        }
    }
    out
}

/// The run the mode bar shows: the longest intermediate mode (`intermediate_duration`, else
/// from the trace's `mode`), preferring a successful run; else the first run.
fn mode_bar_run<'a>(cand: &[&'a RunData]) -> &'a RunData {
    let dur = |r: &RunData| {
        r.number("intermediate_duration").or_else(|| {
            let t = r.t()?;
            let m = r.trace().str("mode")?;
            let n = m.iter().filter(|x| *x == "intermediate").count();
            (n > 0).then(|| n as f64 * (t.get(1).copied().unwrap_or(1e-3) - t[0]))
        })
    };
    let ok = |r: &RunData| {
        r.outcome
            .as_deref()
            .and_then(|o| o.parse::<Outcome>().ok())
            .is_some_and(|o| o.class() == crate::outcome::OutcomeClass::Success)
    };
    cand.iter()
        .copied()
        .filter_map(|r| Some((r, dur(r)?)))
        .max_by(|a, b| {
            (ok(a.0), a.1)
                .partial_cmp(&(ok(b.0), b.1))
                .unwrap_or(std::cmp::Ordering::Equal)
        })
        .map(|x| x.0)
        .unwrap_or(cand[0])
}

/// The mode bar of Fig 3.14: a run with an intermediate mode, both arms' pad height against
/// the active references over the whole run, and a zoom around the impact of the pads'
/// velocity along the face normal (where the task state jumps at t₁, t₂, t₃).
pub fn mode_bar(inp: &Inputs) -> Built {
    let cand: Vec<&RunData> = inp.runs.iter().filter(|r| r.direction_task).collect();
    if cand.is_empty() {
        return Err("no run traces".into());
    }
    let run = mode_bar_run(&cand);
    let t = run.t().ok_or("trace without `t`")?;
    let mode = run.trace().str("mode").ok_or("trace without `mode`")?;
    let segments = mode_segments(&t, &mode);
    let times = ImpactTimes::of(run);
    let arm_colors = [RED, RGBColor(120, 60, 170)];
    let ref_colors = [BLACK_, RGBColor(120, 120, 120)];
    let bands: Vec<Band> = segments
        .iter()
        .map(|(a, b, m)| Band {
            x0: *a,
            x1: *b,
            color: mode_color(m),
        })
        .collect();
    let mut legend = Vec::new();
    let mut panels = Vec::new();
    for (quantity, c, caption, y_label) in [
        ("pos", "z", "pad height over the run", "p_z (m)"),
        (
            "vel",
            "y",
            "zoom: pad velocity along the face normal",
            "v_y (m/s)",
        ),
    ] {
        let mut series = Vec::new();
        for (a, (arm, label)) in ARMS.iter().enumerate() {
            let tr = run.trace();
            if let Some(r) = tr.f64(&format!("ref_{arm}_{quantity}_{c}")) {
                series.push(Series::new(t.clone(), r, ref_colors[a]).dashed().width(2));
                if quantity == "pos" {
                    legend.push(LegendEntry::dashed(
                        &format!("active reference {label}"),
                        ref_colors[a],
                    ));
                }
            }
            if let Some(y) = tr.f64(&format!("{arm}_{quantity}_{c}")) {
                series.push(Series::new(t.clone(), y, arm_colors[a]).width(3));
                if quantity == "pos" {
                    legend.push(LegendEntry::line(label, arm_colors[a]));
                }
            }
        }
        if series.is_empty() {
            continue;
        }
        let mut p = Panel::lines(caption, T_LABEL, y_label, series);
        p.bands = bands.clone();
        if quantity == "vel" {
            let t1 = times.t1.unwrap_or(inp.tau).min(inp.tau);
            let end = [times.t3, times.post, Some(inp.tau)]
                .into_iter()
                .flatten()
                .fold(t1, f64::max);
            p = p.x_range(t1 - 0.03, end + 0.03);
        }
        panels.push(with_impact_markers(p, &times, inp.tau));
    }
    if panels.is_empty() {
        return Err("trace without `<arm>_pos_*`".into());
    }
    for m in ["ante", "intermediate", "post"] {
        legend.push(LegendEntry::filled(m, mode_color(m)));
    }
    legend.extend(times.legend_of());
    let n = panels.len();
    let dur = run
        .number("intermediate_duration")
        .map(|d| format!(" · intermediate mode {:.0} ms", d * 1e3))
        .unwrap_or_default();
    let timed_out = if run.number("intermediate_timed_out") == Some(1.0) {
        " · it timed out: the post-impact mode entered at timing.intermediate_timeout, before full contact"
    } else {
        ""
    };
    let subtitle = format!("{}{dur}{timed_out}", run.identity_with_variant());
    let mut fig = Figure::of(FigureKind::ModeBar, panels, (n, 1))
        .legend(legend)
        .subtitle(&subtitle);
    let colors = segments.iter().map(|(_, _, m)| mode_color(m)).collect();
    fig.mode_bar = Some(ModeBar { segments, colors });
    Ok(vec![fig])
}
