//! The error-peaking figures (thesis sec 2.2, Figs 2.3/2.4): the error each variant's QP fed
//! back around early, on-time, late and split impacts, from the run traces
//! ([`error_peaking`]), and its peak against the impact-time mismatch t₁ − τ over a sweep
//! ([`sweep_error_peaking`]). The fed-back error is the controller's (trace columns
//! `feedback_*`, metrics `peak_feedback_*`; docs/metrics.md "The fed-back error").

use super::canvas::{Band, Built, Figure, LegendEntry, Marker, Panel, Series};
use super::catalog::FigureKind;
use super::data::T_LABEL;
use super::data::{Inputs, RunData};
use super::markers::{with_impact_markers, ImpactTimes};
use super::modes::mode_segments;
use super::palette::{mode_color, variant_color, GREY, TIMEOUT_RING};
use super::select::order_variants;

/// The impact cases of [`error_peaking`], in drawing order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Case {
    Early,
    OnTime,
    Late,
    Split,
}

/// Both pads' first impacts at most this far apart count as "together" (s).
const TOGETHER: f64 = 2e-3;
/// A first impact further than this from τ is early or late (s).
const OFF_TAU: f64 = 5e-4;
/// A spread above this is a split impact (s).
const SPLIT: f64 = 5e-3;
/// The figure's time axis: from min(t₁, τ) − this (the metrics' window start) …
const LEAD: f64 = crate::sim::metrics::PEAKING_LEAD;
/// … to this after the last post-impact entry of the group (the metrics' window tail).
const TAIL: f64 = crate::sim::metrics::PEAKING_TAIL;

/// One run group (runs differing only in the variant) with its measured impact timing.
struct Group<'a> {
    runs: Vec<&'a RunData>,
    /// First impact (min over the group's runs) and the pads' impact spread.
    t1: f64,
    spread: f64,
}

impl Group<'_> {
    /// The run whose markers the panels show: an intermediate-mode variant (its t₃ and post
    /// entry are the impact's), else the first.
    fn marker_run(&self) -> &RunData {
        let with_intermediate = ["open-loop", "partial-open-loop", "feedforward"];
        self.runs
            .iter()
            .find(|r| with_intermediate.contains(&r.variant.as_str()))
            .unwrap_or(&self.runs[0])
    }
}

/// The run groups with a first impact, in first-seen order.
fn timed_groups<'a>(runs: &[&'a RunData]) -> Vec<Group<'a>> {
    let mut out: Vec<Group> = Vec::new();
    for r in runs {
        let Some(t1) = r.t_first_impact else { continue };
        let spread = r.number("impact_spread").unwrap_or(0.0);
        match out.iter_mut().find(|g| g.runs[0].group == r.group) {
            Some(g) => {
                g.runs.push(r);
                g.t1 = g.t1.min(t1);
            }
            None => out.push(Group {
                runs: vec![r],
                t1,
                spread,
            }),
        }
    }
    out
}

/// The cases the data hold: the earliest and the latest impact of both pads together (of any
/// groups when none has both pads together), the one closest to τ, and the largest spread;
/// each group once.
fn pick_cases<'g, 'a>(groups: &'g [Group<'a>], tau: f64) -> Vec<(Case, &'g Group<'a>)> {
    let mut together: Vec<&Group> = groups.iter().filter(|g| g.spread <= TOGETHER).collect();
    if together.is_empty() {
        together = groups.iter().collect();
    }
    let by = |f: &dyn Fn(&Group) -> f64| {
        together
            .iter()
            .copied()
            .min_by(|a, b| f(a).total_cmp(&f(b)))
    };
    let mut out: Vec<(Case, &Group)> = Vec::new();
    let early = by(&|g| g.t1 - tau).filter(|g| g.t1 - tau < -OFF_TAU);
    let on = by(&|g| (g.t1 - tau).abs());
    let late = by(&|g| tau - g.t1).filter(|g| g.t1 - tau > OFF_TAU);
    let split = groups
        .iter()
        .filter(|g| g.spread > SPLIT)
        .max_by(|a, b| a.spread.total_cmp(&b.spread));
    for (case, g) in [
        (Case::Early, early),
        (Case::OnTime, on),
        (Case::Late, late),
        (Case::Split, split),
    ] {
        if let Some(g) = g {
            if !out.iter().any(|(_, o)| std::ptr::eq(*o, g)) {
                out.push((case, g));
            }
        }
    }
    out
}

/// The panel caption of a case (`late impact, t₁ − τ = +31 ms`).
fn caption(case: Case, g: &Group, tau: f64) -> String {
    let d = (g.t1 - tau) * 1e3;
    match case {
        Case::Early => format!("early impact, t₁ − τ = {d:.0} ms"),
        Case::Late => format!("late impact, t₁ − τ = +{d:.0} ms"),
        Case::OnTime if d.abs() < 0.5 => "impact at τ".into(),
        Case::OnTime => format!("impact nearest τ, t₁ − τ = {d:+.0} ms"),
        Case::Split => format!(
            "split, t₁ − τ = {d:+.0} ms, t₂ − t₁ = {:.0} ms",
            g.spread * 1e3
        ),
    }
}

/// The intermediate-mode intervals of a group's runs (the union over its variants).
fn intermediate_bands(g: &Group) -> Vec<Band> {
    let mut bands: Vec<Band> = Vec::new();
    for r in &g.runs {
        let (Some(t), Some(mode)) = (r.t(), r.trace().str("mode")) else {
            continue;
        };
        for (a, b, m) in mode_segments(&t, &mode) {
            if m != "intermediate" {
                continue;
            }
            match bands.iter_mut().find(|x| a <= x.x1 && b >= x.x0) {
                Some(x) => {
                    x.x0 = x.x0.min(a);
                    x.x1 = x.x1.max(b);
                }
                None => bands.push(Band {
                    x0: a,
                    x1: b,
                    color: mode_color("intermediate"),
                }),
            }
        }
    }
    bands
}

/// The time axis of a group: from min(t₁, τ) − 20 ms (the metrics' window start) to 50 ms after
/// the last post-impact entry (or the first impact, or τ) of its runs.
fn time_window(g: &Group, tau: f64) -> (f64, f64) {
    let last = g
        .runs
        .iter()
        .filter_map(|r| r.number("t_enter_post"))
        .fold(g.t1.max(tau), f64::max);
    (g.t1.min(tau) - LEAD, last + TAIL)
}

/// A run's configuration and its non-zero axis values (`nominal, box_width_error=0.02`).
fn short_identity(r: &RunData) -> String {
    let mut parts = vec![r.config.clone()];
    for (name, v) in r.axes.iter().filter(|a| a.1 != 0.0) {
        parts.push(format!("{name}={}", super::data::fmt_value(*v)));
    }
    parts.join(", ")
}

/// The fed-back error of each variant (thesis Figs 2.3 / 2.4 from real runs): per impact case
/// (both pads early, at τ, both late, split) the largest velocity and position error the QP's
/// position tasks received, the intermediate mode shaded (no feedback for `open-loop` and
/// `feedforward`), with t₁, t₂, full contact (t₃), the post-impact entry and τ marked.
pub fn error_peaking(inp: &Inputs) -> Built {
    let runs: Vec<&RunData> = inp.runs.iter().filter(|r| r.direction_task).collect();
    if runs.is_empty() {
        return Err("no run traces".into());
    }
    if !runs.iter().any(|r| r.trace().has("feedback_vel_err")) {
        return Err("traces have no `feedback_vel_err` column (written by run/sweep --traces of this version)".into());
    }
    let groups = timed_groups(&runs);
    let cases = pick_cases(&groups, inp.tau);
    if cases.is_empty() {
        return Err("no run with a detected impact".into());
    }
    let variants = order_variants(runs.iter().map(|r| r.variant.clone()).collect());
    // no-rs last: on top
    let mut draw_order: Vec<&String> = variants.iter().filter(|v| *v != "no-rs").collect();
    draw_order.extend(variants.iter().filter(|v| *v == "no-rs"));
    let rows = [
        ("feedback_vel_err", "‖e_vel‖ (m/s)", 1.0),
        ("feedback_pos_err", "‖e_pose‖ (mm)", 1e3),
    ];
    let mut panels = Vec::new();
    let mut idents = Vec::new();
    let mut sustained = false;
    for (row, (column, y_label, scale)) in rows.iter().enumerate() {
        let mut row_panels = Vec::new();
        let mut y_max: f64 = 0.0;
        for (case, g) in &cases {
            let (a, b) = time_window(g, inp.tau);
            let mut series = Vec::new();
            for v in &draw_order {
                let Some(r) = g.runs.iter().find(|r| &r.variant == *v) else {
                    continue;
                };
                let (Some(t), Some(e)) = (r.t(), r.trace().f64(column)) else {
                    continue;
                };
                let e: Vec<f64> = e.iter().map(|x| x * scale).collect();
                for (tk, ek) in t.iter().zip(&e) {
                    if *tk >= a && *tk <= b && ek.is_finite() {
                        y_max = y_max.max(*ek);
                    }
                }
                let w = if v.as_str() == "no-rs" { 3 } else { 2 };
                series.push(Series::new(t, e, variant_color(v)).width(w));
            }
            let caption = if row == 0 {
                caption(*case, g, inp.tau)
            } else {
                String::new()
            };
            let x_label = if row == rows.len() - 1 { T_LABEL } else { "" };
            let mut p = Panel::lines(&caption, x_label, y_label, series).x_range(a, b);
            p.bands = intermediate_bands(g);
            let times = ImpactTimes::of(g.marker_run());
            sustained |= times.t3_sustained.is_some();
            p = with_impact_markers(p, &times, inp.tau);
            if row == 0 {
                let short = caption.split(',').next().unwrap_or(&caption).to_string();
                idents.push(format!("{short}: {}", short_identity(g.runs[0])));
            }
            row_panels.push(p);
        }
        // one linear scale per row, from zero (no feedback is zero)
        for p in &mut row_panels {
            p.y_range = Some((0.0, (y_max * 1.1).max(1e-9)));
        }
        panels.extend(row_panels);
    }
    let mut legend: Vec<LegendEntry> = variants
        .iter()
        .map(|v| LegendEntry::line(v, variant_color(v)))
        .collect();
    legend.push(LegendEntry::filled(
        "intermediate mode (open-loop, feedforward: no feedback)",
        mode_color("intermediate"),
    ));
    // t₃* in the legend when a panel marks it
    let marked = ImpactTimes {
        t3_sustained: sustained.then_some(0.0),
        ..ImpactTimes::first_impact(None)
    };
    legend.extend(marked.legend_of());
    let scenario = &cases[0].1.runs[0].scenario;
    let subtitle = format!(
        "{scenario} · {} · the largest error a position task's PD law received: the pads' on ᵃᾱ before the post-impact mode, the box's on ᵖᾱ in it · t₃ and post of an intermediate-mode variant (no-rs switches at τ, rs-no-intermediate at t₁)",
        idents
            .chunks(2)
            .map(|c| c.join("; "))
            .collect::<Vec<_>>()
            .join(" · ")
    );
    let n = cases.len();
    Ok(vec![Figure::of(FigureKind::ErrorPeaking, panels, (2, n))
        .legend(legend)
        .subtitle(&subtitle)])
}

/// The peak fed-back velocity and position errors of every run against its impact-time
/// mismatch t₁ − τ, one colour and marker per variant (runs.parquet; no traces needed).
pub fn sweep_error_peaking(inp: &Inputs) -> Built {
    let st = super::select::Study::of(inp)?;
    let (table, variant) = (st.table, &st.variant);
    if !table.has("peak_feedback_vel_err") {
        return Err("runs.parquet has no `peak_feedback_vel_err` column".into());
    }
    let x = table
        .f64("impact_time_mismatch")
        .ok_or("runs.parquet has no `impact_time_mismatch` column")?;
    let variants = st.variants.clone();
    let nv = variants.len();
    let span = {
        let f = x.iter().copied().filter(|v| v.is_finite()).map(|v| v * 1e3);
        let (lo, hi) = f.fold((f64::INFINITY, f64::NEG_INFINITY), |r, v| {
            (r.0.min(v), r.1.max(v))
        });
        (lo, hi)
    };
    if !(span.0.is_finite() && span.1.is_finite()) {
        return Err("runs.parquet has no values of impact_time_mismatch".into());
    }
    // variants side by side at one x value: 0.8 % of the span apart
    let width = (span.1 - span.0).max(1.0);
    let offset = |vi: usize| (vi as f64 - (nv as f64 - 1.0) / 2.0) * 0.008 * width;
    let mut panels = Vec::new();
    let mut dropped = 0;
    for (metric, y_label, scale) in [
        ("peak_feedback_vel_err", "peak fed-back ‖e_vel‖ (m/s)", 1.0),
        ("peak_feedback_pos_err", "peak fed-back ‖e_pose‖ (mm)", 1e3),
    ] {
        let Some(y) = table.f64(metric) else { continue };
        let mut series = Vec::new();
        // the runs through the intermediate timeout ringed, drawn last
        for via in [false, true] {
            for (vi, v) in variants.iter().enumerate() {
                let (mut xs, mut ys) = (Vec::new(), Vec::new());
                for i in (0..y.len()).filter(|&i| &variant[i] == v && st.via_timeout[i] == via) {
                    if x[i].is_finite() && y[i].is_finite() {
                        xs.push(x[i] * 1e3 + offset(vi));
                        ys.push(y[i] * scale);
                    } else if metric == "peak_feedback_vel_err" {
                        dropped += 1;
                    }
                }
                if !xs.is_empty() {
                    let m = Marker::ALL[vi % Marker::ALL.len()];
                    let s = Series::points(xs, ys, variant_color(v), m);
                    series.push(if via { s.ringed() } else { s });
                }
            }
        }
        if series.is_empty() {
            continue;
        }
        let pad = ((span.1 - span.0) * 0.05).max(1.5);
        let p = Panel::lines("", "t₁ − τ (ms)", y_label, series)
            .x_range(span.0 - pad, span.1 + pad)
            .vline(0.0, " τ", GREY);
        panels.push(p);
    }
    if panels.is_empty() {
        return Err("runs.parquet has no `peak_feedback_vel_err` column".into());
    }
    let mut legend: Vec<LegendEntry> = variants
        .iter()
        .enumerate()
        .map(|(vi, v)| {
            LegendEntry::marker(v, variant_color(v), Marker::ALL[vi % Marker::ALL.len()])
        })
        .collect();
    if st.via_timeout.iter().any(|v| *v) {
        legend.push(LegendEntry::timeout(
            "ring: post-impact mode entered at the intermediate timeout",
            TIMEOUT_RING,
            false,
        ));
    }
    let scen: Vec<String> = {
        let mut s = table.str("scenario").unwrap_or_default();
        s.sort();
        s.dedup();
        s
    };
    let mut subtitle = format!(
        "{} · {} runs · < 0: the first impact before τ · the largest error any position task fed back in the peaking window",
        scen.join(", "),
        x.len()
    );
    if dropped > 0 {
        subtitle.push_str(&format!(" · {dropped} runs without an impact not shown"));
    }
    let all: Vec<usize> = (0..table.height()).collect();
    if let Some(note) = st.timeout_note(&all) {
        subtitle.push_str(&format!(" · {note}"));
    }
    let n = panels.len();
    Ok(vec![Figure::of(
        FigureKind::SweepErrorPeaking,
        panels,
        (1, n),
    )
    .legend(legend)
    .subtitle(&subtitle)])
}
