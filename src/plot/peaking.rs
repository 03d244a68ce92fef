//! Error peaking (thesis Figs 2.3, 2.4): the pad errors against the active references, no-rs
//! against the reference-spreading variants.

use super::canvas::{Built, Figure, LegendEntry, Panel, Series};
use super::catalog::FigureKind;
use super::data::{Inputs, RunData, ARMS, T_LABEL, XYZ};
use super::markers::{with_impact_markers, ImpactTimes};
use super::palette::{variant_color, GREY, RED};
use super::select::order_variants;

/// Norm over both pads of their tracking errors against the active pad references:
/// position `<arm>_pos_err` (m), or velocity ‖v − v_ref‖ from `<arm>_vel_*` and
/// `ref_<arm>_vel_*` (m/s); NaN in the intermediate mode, where no reference is tracked
/// (thesis §2.2: the error is not defined there).
fn pad_error_norm(r: &RunData, velocity: bool) -> Option<Vec<f64>> {
    let tr = r.trace();
    let mut sq: Option<Vec<f64>> = None;
    for (arm, _) in ARMS {
        let e: Vec<f64> = if velocity {
            let mut acc: Option<Vec<f64>> = None;
            for c in XYZ {
                let v = tr.f64(&format!("{arm}_vel_{c}"))?;
                let rv = tr.f64(&format!("ref_{arm}_vel_{c}"))?;
                let d: Vec<f64> = v.iter().zip(&rv).map(|(a, b)| (a - b) * (a - b)).collect();
                acc = Some(match acc {
                    None => d,
                    Some(x) => x.iter().zip(&d).map(|(a, b)| a + b).collect(),
                });
            }
            acc?
        } else {
            tr.f64(&format!("{arm}_pos_err"))?
                .iter()
                .map(|x| x * x)
                .collect()
        };
        sq = Some(match sq {
            None => e,
            Some(x) => x.iter().zip(&e).map(|(a, b)| a + b).collect(),
        });
    }
    let mut out: Vec<f64> = sq?.iter().map(|x| x.sqrt()).collect();
    if let Some(mode) = tr.str("mode") {
        for (o, m) in out.iter_mut().zip(&mode) {
            if m == "intermediate" {
                *o = f64::NAN;
            }
        }
    }
    Some(out)
}

/// The run groups the error-peaking figure compares: the earliest first impact, the one
/// closest to τ and the latest, each once, labelled by the measured timing (`early impact,
/// t₁ − τ = −41 ms`, `impact at τ`, `late impact, …`), in time order.
fn peaking_groups(runs: &[&RunData], tau: f64) -> Vec<(String, String, Option<f64>)> {
    let mut groups: Vec<(String, Option<f64>, String)> = Vec::new();
    for r in runs {
        match groups.iter_mut().find(|g| g.0 == r.group) {
            Some(g) => {
                if let Some(t) = r.t_first_impact {
                    g.1 = Some(g.1.map_or(t, |x: f64| x.min(t)));
                }
            }
            None => groups.push((r.group.clone(), r.t_first_impact, r.identity())),
        }
    }
    let timed: Vec<&(String, Option<f64>, String)> =
        groups.iter().filter(|g| g.1.is_some()).collect();
    let key = |g: &&(String, Option<f64>, String)| g.1.unwrap_or(0.0);
    let (Some(early), Some(late), Some(on)) = (
        timed.iter().min_by(|a, b| key(a).total_cmp(&key(b))),
        timed.iter().max_by(|a, b| key(a).total_cmp(&key(b))),
        timed
            .iter()
            .min_by(|a, b| (key(a) - tau).abs().total_cmp(&(key(b) - tau).abs())),
    ) else {
        return vec![("no impact detected".into(), groups[0].0.clone(), None)];
    };
    // one panel per timing: an early or late group only when it is more than 0.5 ms off τ
    let off = |g: &(String, Option<f64>, String)| (g.1.unwrap_or(tau) - tau).abs() > 5e-4;
    let mut chosen: Vec<&(String, Option<f64>, String)> = Vec::new();
    for g in [*early, *on, *late] {
        let timing_shown = !std::ptr::eq(g, *on) && !off(g);
        if !timing_shown && !chosen.iter().any(|c| c.0 == g.0) {
            chosen.push(g);
        }
    }
    chosen.sort_by(|a, b| key(a).total_cmp(&key(b)));
    chosen
        .iter()
        .map(|g| {
            let t1 = g.1.expect("timed");
            let d = (t1 - tau) * 1e3;
            let what = if d < -0.5 {
                format!("early impact, t₁ − τ = {d:.0} ms")
            } else if d > 0.5 {
                format!("late impact, t₁ − τ = +{d:.0} ms")
            } else {
                "impact at τ".to_string()
            };
            (what, g.0.clone(), Some(t1))
        })
        .collect()
}

/// Pad position and velocity errors against the active references for `no-rs` (drawn last,
/// on top) and the reference-spreading variants, on the run groups with the earliest impact,
/// the impact closest to τ and the latest impact (Figs 2.3 / 2.4); shared log axes per row.
pub fn error_peaking(inp: &Inputs) -> Built {
    let runs: Vec<&RunData> = inp.runs.iter().filter(|r| r.direction_task).collect();
    if runs.is_empty() {
        return Err("no run traces".into());
    }
    let chosen = peaking_groups(&runs, inp.tau);
    let variants = order_variants(runs.iter().map(|r| r.variant.clone()).collect());
    // no-rs last: on top
    let mut draw_order: Vec<&String> = variants.iter().filter(|v| *v != "no-rs").collect();
    draw_order.extend(variants.iter().filter(|v| *v == "no-rs"));
    let rows = [
        (false, "‖e_p‖ pads (mm)", 1e3),
        (true, "‖e_v‖ pads (m/s)", 1.0),
    ];
    let mut panels = Vec::new();
    let mut drawn = 0;
    let mut idents = Vec::new();
    for (row, (velocity, y_label, scale)) in rows.iter().enumerate() {
        let mut row_panels = Vec::new();
        let mut y_max: f64 = 0.0;
        let mut y_min = f64::INFINITY;
        for (what, group, t1) in &chosen {
            let window = t1.map(|t| ((t.min(inp.tau) - 0.05).max(0.0), t.max(inp.tau) + 0.15));
            let mut series = Vec::new();
            for v in &draw_order {
                let Some(r) = runs.iter().find(|r| &r.group == group && &r.variant == *v) else {
                    continue;
                };
                let (Some(t), Some(e)) = (r.t(), pad_error_norm(r, *velocity)) else {
                    continue;
                };
                let e: Vec<f64> = e.iter().map(|x| x * scale).collect();
                if let Some((a, b)) = window {
                    for (tk, ek) in t.iter().zip(&e) {
                        if *tk >= a && *tk <= b && ek.is_finite() && *ek > 0.0 {
                            y_max = y_max.max(*ek);
                            y_min = y_min.min(*ek);
                        }
                    }
                }
                let w = if v.as_str() == "no-rs" { 3 } else { 2 };
                series.push(Series::new(t, e, variant_color(v)).width(w));
            }
            drawn += series.len();
            let caption = if row == 0 {
                what.clone()
            } else {
                String::new()
            };
            let x_label = if row == rows.len() - 1 { T_LABEL } else { "" };
            let mut p = Panel::lines(&caption, x_label, y_label, series).log_y();
            if let Some((a, b)) = window {
                p = p.x_range(a, b);
            }
            if let Some(r) = runs.iter().find(|r| &r.group == group) {
                p = with_impact_markers(p, &ImpactTimes::first_impact(*t1), inp.tau);
                if row == 0 {
                    let short = what.split(',').next().unwrap_or(what);
                    idents.push(format!("{short}: {}", r.identity().replace(" · ", ", ")));
                }
            }
            row_panels.push(p);
        }
        // one scale per row (at most four decades below the largest error)
        if y_max > 0.0 {
            let lo = y_min.max(y_max * 1e-4);
            for p in &mut row_panels {
                p.y_range = Some((lo, y_max * 1.5));
            }
        }
        panels.extend(row_panels);
    }
    if drawn == 0 {
        return Err("traces have no `<arm>_pos_err` / `<arm>_vel_*` columns".into());
    }
    let mut legend: Vec<LegendEntry> = variants
        .iter()
        .map(|v| LegendEntry::line(v, variant_color(v)))
        .collect();
    legend.push(LegendEntry::dashed("t₁ first impact", RED));
    legend.push(LegendEntry::dashed("τ", GREY));
    let subtitle = format!(
        "{} · pads against their active references; intermediate mode not drawn (no reference tracked)",
        idents.join(" · ")
    );
    let n = chosen.len();
    Ok(vec![Figure::of(FigureKind::ErrorPeaking, panels, (2, n))
        .legend(legend)
        .subtitle(&subtitle)])
}
