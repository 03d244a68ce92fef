//! The extended references of the scenario file (thesis Figs 4.3, 4.5, 4.15, 4.17, 4.19), with
//! the calibrated post-impact reference a run tracked.

use super::canvas::{Built, Figure, LegendEntry, Panel, Series};
use super::catalog::FigureKind;
use super::data::{pick, Frame, Inputs, RunData, ARMS, T_LABEL, XYZ};
use super::markers::tau_line;
use super::palette::{GREY, XYZ_COLORS};
use super::select::impact_run;
use plotters::style::RGBColor;

/// Rows of one reference branch: (indices, t).
fn branch_rows(r: &Frame, branch: &str) -> Option<(Vec<usize>, Vec<f64>)> {
    let t = r.f64("t")?;
    let b = r.str("branch")?;
    let idx: Vec<usize> = (0..t.len()).filter(|&i| b[i] == branch).collect();
    if idx.is_empty() {
        return None;
    }
    let t = pick(&t, &idx);
    Some((idx, t))
}

/// Solid and dashed (extension) parts of one component; the split point is in both.
fn split_series(
    t: &[f64],
    y: &[f64],
    color: RGBColor,
    solid: impl Fn(f64) -> bool,
    dt: f64,
) -> [Series; 2] {
    let main: Vec<f64> = t
        .iter()
        .zip(y)
        .map(|(&t, &y)| if solid(t) { y } else { f64::NAN })
        .collect();
    let ext: Vec<f64> = t
        .iter()
        .zip(y)
        .map(|(&t, &y)| {
            if !solid(t) || !solid(t + dt) || !solid(t - dt) {
                y
            } else {
                f64::NAN
            }
        })
        .collect();
    [
        Series::new(t.to_vec(), main, color).width(3),
        Series::new(t.to_vec(), ext, color).width(3).dashed(),
    ]
}

fn xyz_legend(symbol: &str) -> Vec<LegendEntry> {
    let mut l: Vec<LegendEntry> = (0..3)
        .map(|k| LegendEntry::line(&format!("{symbol}_{}", XYZ[k]), XYZ_COLORS[k]))
        .collect();
    l.push(LegendEntry::dashed("extension", GREY));
    l
}

/// Panels of x/y/z components of `<prefix>_<quantity>_*` of one reference branch.
pub fn reference_figure(
    inp: &Inputs,
    kind: FigureKind,
    branch: &str,
    prefixes: &[(&str, &str)],
    quantity: &str,
    y_label: &str,
    symbol: &str,
) -> Built {
    let r = inp.reference.as_ref().ok_or("no reference.parquet")?;
    let (idx, t) =
        branch_rows(r, branch).ok_or(format!("reference.parquet has no `{branch}` rows"))?;
    let dt = if t.len() > 1 {
        (t[1] - t[0]).abs()
    } else {
        1e-3
    };
    let (tau, tp) = (inp.tau, inp.t_post_state);
    let tracked = impact_run(inp);
    let mut drew_tracked = false;
    let mut panels = Vec::new();
    for (prefix, label) in prefixes {
        let mut series = Vec::new();
        for (k, c) in XYZ.iter().enumerate() {
            let col = format!("{prefix}_{quantity}_{c}");
            let Some(y) = r.f64(&col) else { continue };
            let y = pick(&y, &idx);
            if !y.iter().any(|v| v.is_finite()) {
                continue;
            }
            let parts = if branch == "ante" {
                split_series(&t, &y, XYZ_COLORS[k], |s| s <= tau + 1e-9, dt)
            } else {
                split_series(&t, &y, XYZ_COLORS[k], |s| s >= tp - 1e-9, dt)
            };
            series.extend(parts);
        }
        if series.is_empty() {
            continue;
        }
        if branch == "post" {
            if let Some(run) = tracked {
                for (k, c) in XYZ.iter().enumerate() {
                    let col = format!("ref_{prefix}_{quantity}_{c}");
                    if let Some((t, y)) = tracked_post(run, &col) {
                        series.push(Series::new(t, y, TRACKED[k]).width(2));
                        drew_tracked = true;
                    }
                }
            }
        }
        let mut p = Panel::lines(label, T_LABEL, y_label, series);
        p = tau_line(p, tau);
        if branch == "post" {
            p = p.vline(tp, "", RGBColor(150, 0, 150));
        }
        panels.push(p);
    }
    if panels.is_empty() {
        return Err(format!(
            "reference.parquet has no `{quantity}` columns in the `{branch}` branch"
        ));
    }
    let n = panels.len();
    let mut legend = xyz_legend(symbol);
    let mut subtitle = String::new();
    if branch == "post" {
        legend.push(LegendEntry::dashed(
            &format!("planned post-impact state, t = {tp:.2} s"),
            RGBColor(150, 0, 150),
        ));
        subtitle = "thick: planned from the scenario file (reference.parquet)".into();
        let shown = tracked.filter(|_| drew_tracked);
        if shown.is_some() {
            legend.push(LegendEntry::line("tracked (calibrated) x/y/z", TRACKED[0]));
        }
        subtitle.push_str(&tracked_note(shown));
    }
    if quantity == "dir" {
        let mut parts: Vec<String> = vec![subtitle.clone()];
        parts.retain(|p| !p.is_empty());
        parts.extend(departures(inp, r, branch));
        subtitle = parts.join(" · ");
    }
    Ok(vec![Figure::of(kind, panels, (1, n))
        .legend(legend)
        .subtitle(&subtitle)])
}

/// The reference's link-4 direction of an arm at the sample nearest `t` of a branch.
fn direction_at(r: &Frame, branch: &str, arm: &str, t: f64) -> Option<[f64; 3]> {
    let (idx, ts) = branch_rows(r, branch)?;
    let k = (0..ts.len()).min_by(|&a, &b| (ts[a] - t).abs().total_cmp(&(ts[b] - t).abs()))?;
    let mut u = [0.0; 3];
    for (i, c) in XYZ.iter().enumerate() {
        u[i] = r.f64(&format!("{arm}_dir_{c}"))?[idx[k]];
    }
    Some(u)
}

fn stated(v: &serde_json::Value) -> Option<[f64; 3]> {
    let a = v.as_array()?;
    let u = [
        a.first()?.as_f64()?,
        a.get(1)?.as_f64()?,
        a.get(2)?.as_f64()?,
    ];
    let n = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
    (n > 1e-9).then(|| u.map(|x| x / n))
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>().sqrt()
}

fn show(u: [f64; 3]) -> String {
    format!("({:.2}, {:.2}, {:.2})", u[0], u[1], u[2])
}

/// Where the drawn direction reference departs from the values the scenario file states (the
/// thesis's tables 4.2 and 4.6, `reference.json`) by more than 0.02: one caption line per
/// departure. The bench derives the direction conditions away from t0 from the kinematics (the
/// table's values are not reachable by this arm model; they only pick the self-motion
/// configuration).
fn departures(inp: &Inputs, r: &Frame, branch: &str) -> Vec<String> {
    let Some(about) = &inp.reference_about else {
        return vec!["the directions the scenario file states are not in this folder (reference.json): departures from the thesis's table not checked".into()];
    };
    let timing = |k: &str| about.get("timing")?.get(k)?.as_f64();
    let mut out = Vec::new();
    for (arm, label) in ARMS {
        let Some(s) = about
            .get("stated_direction")
            .and_then(|d| d.get(arm))
            .and_then(|d| d.get(branch))
        else {
            continue;
        };
        let knots: &[(&str, &str, &str)] = if branch == "ante" {
            &[("tau", "tau", "τ"), ("tf", "ante_tf", "t_f")]
        } else {
            &[
                ("t_state", "post_state_time", "t_state"),
                ("tf", "post_tf", "t_f"),
            ]
        };
        let mut derived = Vec::new();
        let mut gaps = Vec::new();
        for (key, time, name) in knots {
            let (Some(want), Some(t)) = (s.get(*key).and_then(stated), timing(time)) else {
                continue;
            };
            let Some(got) = direction_at(r, branch, arm, t) else {
                continue;
            };
            derived.push((name, got, want));
            if dist(got, want) > 0.02 {
                gaps.push(format!("u({name}) {} against {}", show(got), show(want)));
            }
        }
        if !gaps.is_empty() {
            out.push(format!(
                "departs from the thesis: {label} {}",
                gaps.join(", ")
            ));
        }
        // the thesis holds the post-impact direction from t_state on; the bench's moves
        if let [(_, a, wa), (_, b, wb)] = derived.as_slice() {
            if branch == "post" && dist(*wa, *wb) < 1e-9 && dist(*a, *b) > 0.02 {
                out.push(format!(
                    "departs from the thesis: {label} u moves after t_state from {} to {}, the thesis holds it",
                    show(*a),
                    show(*b)
                ));
            }
        }
    }
    if !out.is_empty() {
        out.push(format!(
            "drawn: derived from the kinematics; against: the scenario file's (thesis table {}), not reachable by this arm model",
            if branch == "ante" { "4.2" } else { "4.6" }
        ));
    }
    out
}

/// Darker x/y/z colours for the tracked (calibrated) reference over the planned one.
const TRACKED: [RGBColor; 3] = [
    RGBColor(120, 0, 0),
    RGBColor(0, 90, 0),
    RGBColor(0, 50, 120),
];

/// A trace column where the run is in the post-impact mode (NaN elsewhere), if it has values.
fn tracked_post(run: &RunData, col: &str) -> Option<(Vec<f64>, Vec<f64>)> {
    let t = run.t()?;
    let mut y = run.trace().f64(col)?;
    if let Some(mode) = run.trace().str("mode") {
        for (v, m) in y.iter_mut().zip(&mode) {
            if m != "post" {
                *v = f64::NAN;
            }
        }
    }
    y.iter().any(|v| v.is_finite()).then_some((t, y))
}

/// Roll, pitch, yaw (rad) of a row-major rotation matrix, R = Rz(yaw) Ry(pitch) Rx(roll).
fn rpy(r: &[f64; 9]) -> [f64; 3] {
    let pitch = (-r[6]).clamp(-1.0, 1.0).asin();
    let roll = r[7].atan2(r[8]);
    let yaw = r[3].atan2(r[0]);
    [roll, pitch, yaw]
}

pub fn box_rpy_figure(inp: &Inputs) -> Built {
    let r = inp.reference.as_ref().ok_or("no reference.parquet")?;
    let (idx, t) = branch_rows(r, "post").ok_or("reference.parquet has no `post` rows")?;
    let mut m = Vec::new();
    for ij in ["00", "01", "02", "10", "11", "12", "20", "21", "22"] {
        let c = r
            .f64(&format!("box_rot_{ij}"))
            .ok_or("reference.parquet has no box_rot_* columns")?;
        m.push(pick(&c, &idx));
    }
    let rows: Vec<[f64; 3]> = (0..t.len())
        .map(|i| rpy(&std::array::from_fn(|k| m[k][i])))
        .collect();
    let ang: [Vec<f64>; 3] =
        std::array::from_fn(|k| rows.iter().map(|a| a[k].to_degrees()).collect());
    let dt = if t.len() > 1 { t[1] - t[0] } else { 1e-3 };
    let tp = inp.t_post_state;
    let mut series = Vec::new();
    for (k, a) in ang.iter().enumerate() {
        series.extend(split_series(&t, a, XYZ_COLORS[k], |s| s >= tp - 1e-9, dt));
    }
    // the calibrated reference a run tracked (ref_box_rot_* in the post-impact mode)
    let tracked = impact_run(inp).and_then(|run| {
        let cols: Vec<(Vec<f64>, Vec<f64>)> =
            ["00", "01", "02", "10", "11", "12", "20", "21", "22"]
                .iter()
                .map(|ij| tracked_post(run, &format!("ref_box_rot_{ij}")))
                .collect::<Option<_>>()?;
        let tt = cols[0].0.clone();
        let ang: Vec<[f64; 3]> = (0..tt.len())
            .map(|i| rpy(&std::array::from_fn(|k| cols[k].1[i])))
            .collect();
        Some((run, tt, ang))
    });
    let mut subtitle = "thick: planned from the scenario file (reference.parquet)".to_string();
    if let Some((_, tt, ang)) = &tracked {
        for k in 0..3 {
            let y: Vec<f64> = ang.iter().map(|a| a[k].to_degrees()).collect();
            series.push(Series::new(tt.clone(), y, TRACKED[k]).width(2));
        }
    }
    subtitle.push_str(&tracked_note(tracked.as_ref().map(|t| t.0)));
    let p = tau_line(Panel::lines("box", T_LABEL, "angle (deg)", series), inp.tau).vline(
        tp,
        "",
        RGBColor(150, 0, 150),
    );
    let mut legend = vec![
        LegendEntry::line("roll ψ (about x)", XYZ_COLORS[0]),
        LegendEntry::line("pitch θ (about y)", XYZ_COLORS[1]),
        LegendEntry::line("yaw φ (about z)", XYZ_COLORS[2]),
        LegendEntry::dashed("extension", GREY),
        LegendEntry::dashed(
            &format!("planned post-impact state, t = {tp:.2} s"),
            RGBColor(150, 0, 150),
        ),
    ];
    if tracked.is_some() {
        legend.push(LegendEntry::line("tracked (calibrated)", TRACKED[0]));
    }
    Ok(vec![Figure::of(
        FigureKind::RefPostBoxOrientation,
        vec![p],
        (1, 1),
    )
    .legend(legend)
    .subtitle(&subtitle)])
}

/// The subtitle part that says which calibrated reference (a run's `ref_*` columns) is drawn.
fn tracked_note(run: Option<&RunData>) -> String {
    match run {
        Some(run) => format!(
            " · thin: the calibrated reference the controller tracked in {}",
            run.identity_with_variant().replace(" · ", ", ")
        ),
        None => " · the controller tracks a calibrated one (a run's trace, ref_* columns: not in this folder)".into(),
    }
}
