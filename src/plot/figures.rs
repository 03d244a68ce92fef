//! One builder per figure kind. Each returns the figures it can draw from the inputs, or the
//! reason it cannot (printed as a note; a missing input never fails the whole command).

use super::catalog::FigureKind;
use super::data::{pick, Frame, Inputs, RunData};
use super::figure::{
    mode_color, outcome_color, palette, Band, Content, Figure, LegendEntry, ModeBar, Panel, Series,
    BLACK_, GREY, XYZ_COLORS,
};
use crate::control::Variant;
use crate::outcome::Outcome;
use plotters::style::RGBColor;

/// A figure, or why it was skipped.
pub type Built = Result<Vec<Figure>, String>;

const XYZ: [&str; 3] = ["x", "y", "z"];
const ARMS: [(&str, &str); 2] = [("kuka1", "KUKA 1"), ("kuka2", "KUKA 2")];
pub(crate) const T_LABEL: &str = "t (s)";
const DARK_BLUE: RGBColor = RGBColor(0, 0, 139);
const DARK_ORANGE: RGBColor = RGBColor(166, 86, 0);
const RED: RGBColor = RGBColor(214, 39, 40);
/// The tracked box reference in the impact figures (not red: t₁ is red).
const REF_TEAL: RGBColor = RGBColor(0, 150, 150);

/// Draws one figure kind from the inputs (or says why it cannot).
pub fn build(kind: FigureKind, inp: &Inputs) -> Built {
    use FigureKind as K;
    const BOX: [(&str, &str); 1] = [("box", "box")];
    const DIR_LABEL: &str = "direction component (-)";
    match kind {
        K::RefAntePosition => {
            reference_figure(inp, kind, "ante", &ARMS, "pos", "position (m)", "p")
        }
        K::RefAnteDirection => reference_figure(inp, kind, "ante", &ARMS, "dir", DIR_LABEL, "u"),
        K::RefPostBoxPosition => {
            reference_figure(inp, kind, "post", &BOX, "pos", "position (m)", "p")
        }
        K::RefPostBoxOrientation => box_rpy_figure(inp),
        K::RefPostDirection => reference_figure(inp, kind, "post", &ARMS, "dir", DIR_LABEL, "u"),
        K::TrackingPosition => tracking_xyz(inp, kind, "pos", "m", "p"),
        K::TrackingOrientation => tracking_error(inp, kind, "ori_err", "orientation error (rad)"),
        K::TrackingDirection => tracking_xyz(inp, kind, "dir", "-", "u"),
        K::Joints => joints_figure(inp, true),
        K::JointsNoDirection => joints_figure(inp, false),
        K::ImpactLinearVelocity => impact_velocity(inp, kind, &IMPACT_LINEAR),
        K::ImpactAngularVelocity => impact_velocity(inp, kind, &IMPACT_ANGULAR),
        K::ImpactDirectionVelocity => impact_velocity(inp, kind, &IMPACT_DIRECTION),
        K::ErrorPeaking => super::peaking::error_peaking(inp),
        K::SweepErrorPeaking => super::peaking::sweep_error_peaking(inp),
        K::ModeBar => mode_bar(inp),
        K::SweepOutcomes => sweep_outcomes(inp),
        K::SweepPeakPosErr => sweep_peak_pos_err(inp),
        K::SweepIntermediateDuration => {
            let y_label = "intermediate duration (ms)";
            sweep_metric(inp, kind, "intermediate_duration", y_label, 1e3)
        }
        K::SweepPeakTauJump => {
            sweep_metric(inp, kind, "peak_tau_jump", "peak torque jump (N·m)", 1.0)
        }
        K::TorqueImpact => super::impact::torque_impact(inp),
        K::ContactForces => super::impact::contact_forces(inp),
        K::PairedDifference => super::impact::paired_difference(inp),
        K::OutcomeVsMismatch => super::impact::outcome_vs_mismatch(inp),
        K::RobustnessMap => Err("drawn by plot::robustness (not a panel figure)".into()),
        K::SkinFeasibility => skin_feasibility(inp),
        K::InputPeaksVsSpeed => super::input_peaks::input_peaks_vs_speed(inp),
        K::MetricMap | K::Frontier => Err("drawn by plot::metric_map and plot::frontier".into()),
    }
}

fn tau_line(p: Panel, tau: f64) -> Panel {
    p.vline(tau, " τ", GREY)
}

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
fn reference_figure(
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
    Ok(vec![Figure::of(kind, panels, (1, n))
        .legend(legend)
        .subtitle(&subtitle)])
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

fn box_rpy_figure(inp: &Inputs) -> Built {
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

/// The variant the ante-impact figures use (the variants only differ after an impact).
fn preferred_variant<'a>(runs: &[&'a RunData]) -> Option<&'a str> {
    runs.iter()
        .find(|r| r.variant == "open-loop")
        .or_else(|| runs.first())
        .map(|r| r.variant.as_str())
}

/// One run per configuration (first-seen order), of the preferred variant, lowest seed.
fn one_per_config(inp: &Inputs, direction_task: bool) -> Vec<&RunData> {
    let cand: Vec<&RunData> = inp
        .runs
        .iter()
        .filter(|r| r.direction_task == direction_task)
        .collect();
    let Some(v) = preferred_variant(&cand) else {
        return Vec::new();
    };
    // lowest seed, then the axis point closest to the nominal one (fewest non-zero axes)
    let key = |r: &RunData| {
        let off = r.axes.iter().filter(|(_, x)| *x != 0.0).count();
        (r.seed_index, off)
    };
    let mut out: Vec<&RunData> = Vec::new();
    for r in cand.iter().filter(|r| r.variant == v) {
        match out.iter_mut().find(|o| o.config == r.config) {
            Some(o) => {
                if key(r) < key(o) {
                    *o = r;
                }
            }
            None => out.push(r),
        }
    }
    out
}

/// The caption line naming the runs a figure draws: one run's identity and variant, or what
/// the runs share (scenario, variant, seed, axis values) and their configurations.
pub(crate) fn runs_caption(runs: &[&RunData]) -> String {
    match runs {
        [] => String::new(),
        [r] => r.identity_with_variant(),
        _ => {
            let mut shared: Vec<String> = Vec::new();
            let first = runs[0];
            let same = |f: &dyn Fn(&RunData) -> String| runs.iter().all(|r| f(r) == f(first));
            if !first.scenario.is_empty() && same(&|r| r.scenario.clone()) {
                shared.push(first.scenario.clone());
            }
            if same(&|r| r.variant.clone()) {
                shared.push(first.variant.clone());
            }
            if first.numbers.contains_key("seed_index") && same(&|r| r.seed_index.to_string()) {
                shared.push(format!("seed {}", first.seed_index));
            }
            let axes = |r: &RunData| {
                r.axes
                    .iter()
                    .map(|(n, v)| format!("{n}={}", super::data::fmt_value(*v)))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            if same(&axes) {
                if !axes(first).is_empty() {
                    shared.push(axes(first));
                }
            } else {
                shared.push("axis values differ".into());
            }
            let configs: Vec<&str> = runs.iter().map(|r| r.config.as_str()).collect();
            shared.push(format!("configurations {}", configs.join(", ")));
            shared.join(" · ")
        }
    }
}

fn config_legend(runs: &[&RunData], reference: bool) -> Vec<LegendEntry> {
    let mut l: Vec<LegendEntry> = runs
        .iter()
        .enumerate()
        .map(|(i, r)| LegendEntry::line(&r.config, palette(i)))
        .collect();
    if reference {
        l.push(LegendEntry::dashed("reference", BLACK_));
    }
    l
}

/// Per-configuration tracking of x/y/z components of `<arm>_<quantity>_*` (Figs 4.6, 4.8).
fn tracking_xyz(inp: &Inputs, kind: FigureKind, quantity: &str, unit: &str, symbol: &str) -> Built {
    let runs = one_per_config(inp, true);
    if runs.is_empty() {
        return Err("no run traces".into());
    }
    let mut panels = Vec::new();
    let mut any = false;
    for (k, c) in XYZ.iter().enumerate() {
        for (arm, label) in ARMS {
            let col = format!("{arm}_{quantity}_{c}");
            let mut series = Vec::new();
            for (i, r) in runs.iter().enumerate() {
                if let (Some(t), Some(y)) = (r.t(), r.trace().f64(&col)) {
                    series.push(Series::new(t, y, palette(i)));
                }
            }
            let reference = runs
                .iter()
                .find_map(|r| Some((r.t()?, r.trace().f64(&format!("ref_{col}"))?)));
            if let Some((t, y)) = reference {
                series.push(Series::new(t, y, BLACK_).dashed());
            }
            any |= !series.is_empty();
            let x_label = if k == 2 { T_LABEL } else { "" };
            panels.push(tau_line(
                Panel::lines(
                    &format!("{label}: {symbol}_{c}"),
                    x_label,
                    &format!("{symbol}_{c} ({unit})"),
                    series,
                ),
                inp.tau,
            ));
        }
    }
    if !any {
        return Err(format!("traces have no `<arm>_{quantity}_*` columns"));
    }
    Ok(vec![Figure::of(kind, panels, (3, 2))
        .legend(config_legend(&runs, true))
        .subtitle(&runs_caption(&runs))])
}

/// Per-configuration error norms `<arm>_<err>` (Fig 4.7 shows orientation tracking).
fn tracking_error(inp: &Inputs, kind: FigureKind, err: &str, y_label: &str) -> Built {
    let runs = one_per_config(inp, true);
    if runs.is_empty() {
        return Err("no run traces".into());
    }
    let mut panels = Vec::new();
    for (arm, label) in ARMS {
        let col = format!("{arm}_{err}");
        // the first runs widest, so no line hides another; a log axis: the errors span decades
        let n = runs.len();
        let series: Vec<Series> = runs
            .iter()
            .enumerate()
            .filter_map(|(i, r)| {
                let w = (2 + n - 1 - i).min(6) as u32;
                Some(Series::new(r.t()?, r.trace().f64(&col)?, palette(i)).width(w))
            })
            .collect();
        if !series.is_empty() {
            panels.push(tau_line(
                Panel::lines(label, T_LABEL, y_label, series).log_y(),
                inp.tau,
            ));
        }
    }
    if panels.is_empty() {
        return Err(format!("traces have no `<arm>_{err}` columns"));
    }
    let n = panels.len();
    Ok(vec![Figure::of(kind, panels, (1, n))
        .legend(config_legend(&runs, false))
        .subtitle(&runs_caption(&runs))])
}

/// Joint positions of KUKA 1, one line per configuration (Fig D.1; D.2 without the direction
/// task).
fn joints_figure(inp: &Inputs, direction_task: bool) -> Built {
    let runs = one_per_config(inp, direction_task);
    if runs.is_empty() {
        return Err(if direction_task {
            "no run traces".into()
        } else {
            "no runs without the direction task (`refspread run --no-direction-task`, or `sweep scenarios/direction-task.toml --traces`)".into()
        });
    }
    let mut panels = Vec::new();
    for j in 0..7 {
        let col = format!("kuka1_q_{j}");
        let series: Vec<Series> = runs
            .iter()
            .enumerate()
            .filter_map(|(i, r)| {
                let q: Vec<f64> = r
                    .trace()
                    .f64(&col)?
                    .iter()
                    .map(|x| x.to_degrees())
                    .collect();
                Some(Series::new(r.t()?, q, palette(i)))
            })
            .collect();
        if series.is_empty() {
            return Err(format!("traces have no `{col}` column"));
        }
        let x_label = if j >= 3 { T_LABEL } else { "" };
        // D.1 and D.2 over the same span: the ante-impact phase, where the joints converge
        panels.push(
            Panel::lines(
                &format!("joint {}", j + 1),
                x_label,
                &format!("q{} (deg)", j + 1),
                series,
            )
            .x_range(0.0, inp.tau),
        );
    }
    let kind = if direction_task {
        FigureKind::Joints
    } else {
        FigureKind::JointsNoDirection
    };
    Ok(vec![Figure::of(kind, panels, (2, 4))
        .legend(config_legend(&runs, false))
        .subtitle(&format!(
            "{} · t from 0 to τ (D.1 and D.2 alike)",
            runs_caption(&runs)
        ))])
}

/// The run the impact figures use: one with an impact if any, preferring the nominal
/// configuration and the preferred variant.
fn impact_run(inp: &Inputs) -> Option<&RunData> {
    let runs: Vec<&RunData> = inp.runs.iter().filter(|r| r.direction_task).collect();
    let with_impact: Vec<&RunData> = runs
        .iter()
        .copied()
        .filter(|r| r.t_first_impact.is_some())
        .collect();
    let pool = if with_impact.is_empty() {
        runs
    } else {
        with_impact
    };
    let v = preferred_variant(&pool)?;
    pool.iter()
        .copied()
        .filter(|r| r.variant == v)
        .min_by_key(|r| (r.config != "nominal", r.seed_index))
}

/// The time window of the impact figures: 50 ms before to 100 ms after the first impact (τ if
/// none), within the trace.
fn impact_window(inp: &Inputs, run: &RunData, t: &[f64]) -> Result<(f64, f64), String> {
    let (t_min, t_max) = (
        t.first().copied().unwrap_or(0.0),
        t.last().copied().unwrap_or(0.0),
    );
    let centre = run.t_first_impact.unwrap_or(inp.tau);
    let (a, b) = ((centre - 0.05).max(t_min), (centre + 0.1).min(t_max));
    if b <= a {
        return Err(format!(
            "trace of {} ends before the impact window",
            run.config
        ));
    }
    Ok((a, b))
}

/// What an impact-velocity figure draws: `<arm>_<quantity>_*`, `box_<box quantity>_*`, and the
/// post-impact reference columns `(column prefix, colour, legend)` from reference.parquet.
struct ImpactSpec<'a> {
    quantity: &'a str,
    box_quantity: Option<&'a str>,
    refs: &'a [(&'a str, RGBColor, &'a str)],
    unit: &'a str,
    symbol: &'a str,
}

/// Which optional series an impact figure drew (for its legend).
struct Drawn {
    box_: bool,
    refs: Vec<bool>,
}

const BOX_REF: &str = "box reference as tracked (calibrated post-impact)";
const IMPACT_LINEAR: ImpactSpec = ImpactSpec {
    quantity: "vel",
    box_quantity: Some("vel"),
    refs: &[("box_vel", REF_TEAL, BOX_REF)],
    unit: "m/s",
    symbol: "v",
};
const IMPACT_ANGULAR: ImpactSpec = ImpactSpec {
    quantity: "angvel",
    box_quantity: Some("angvel"),
    refs: &[("box_angvel", REF_TEAL, BOX_REF)],
    unit: "rad/s",
    symbol: "ω",
};
const IMPACT_DIRECTION: ImpactSpec = ImpactSpec {
    quantity: "dirvel",
    box_quantity: None,
    refs: &[
        ("kuka1_dirvel", DARK_BLUE, "active reference KUKA 1"),
        ("kuka2_dirvel", DARK_ORANGE, "active reference KUKA 2"),
    ],
    unit: "1/s",
    symbol: "du/dt",
};

/// Thesis Figs 4.9/4.10: the pads' and the box's angular velocity in the calibration's nominal
/// run, one column per calibration (pad side, then skin thickness), rows ω_x, ω_y, ω_z and the
/// largest ‖ω_pad − ω_box‖ with the feasibility tolerance.
fn skin_feasibility(inp: &Inputs) -> Built {
    use crate::sim::setup::FEASIBLE_ANGVEL;
    if inp.calibrations.is_empty() {
        return Err("no calibration.parquet (`refspread run` with the box writes one)".into());
    }
    let mut cals: Vec<_> = inp.calibrations.iter().collect();
    cals.sort_by(|a, b| {
        (a.pad_side, a.skin_thickness)
            .partial_cmp(&(b.pad_side, b.skin_thickness))
            .unwrap_or(std::cmp::Ordering::Equal)
            .then_with(|| a.label.cmp(&b.label))
    });
    let (a, b) = (inp.tau - 0.01, inp.tau + 0.1);
    let mut panels = Vec::new();
    // rows: ω_x, ω_y, ω_z, then the relative angular velocity (None)
    let rows = XYZ.iter().map(Some).chain(std::iter::once(None));
    for (row, axis) in rows.enumerate() {
        for c in &cals {
            let t = c.frame.f64("t").ok_or("calibration.parquet without `t`")?;
            let complete = c
                .frame
                .f64("impact_complete")
                .and_then(|v| v.iter().position(|x| *x > 0.5).map(|i| t[i]));
            let x_label = if row == 3 { T_LABEL } else { "" };
            let mut p = if let Some(axis) = axis {
                let mut series = Vec::new();
                for (i, (arm, _)) in ARMS.iter().enumerate() {
                    if let Some(y) = c.frame.f64(&format!("{arm}_angvel_{axis}")) {
                        series.push(Series::new(t.clone(), y, palette(i)));
                    }
                }
                if let Some(y) = c.frame.f64(&format!("box_angvel_{axis}")) {
                    series.push(Series::new(t.clone(), y, BLACK_));
                }
                Panel::lines(
                    &format!("ω_{axis} · {}", c.label),
                    x_label,
                    &format!("ω_{axis} (rad/s)"),
                    series,
                )
            } else {
                let y = c
                    .frame
                    .f64("relative_angvel")
                    .ok_or("calibration.parquet without `relative_angvel`")?;
                let series = vec![
                    Series::new(t.clone(), y, RED),
                    Series::hline(a, b, FEASIBLE_ANGVEL, GREY).dashed(),
                ];
                Panel::lines(
                    &format!("max ‖ω_pad − ω_box‖ · {}", c.label),
                    x_label,
                    "rad/s",
                    series,
                )
                .y_range(0.0, 0.3)
            };
            p = p.x_range(a, b);
            if let Some(tc) = complete {
                p = p.vline(tc, " complete", GREY);
            }
            panels.push(p);
        }
    }
    let legend = vec![
        LegendEntry::line("KUKA 1 pad (end-effector frame)", palette(0)),
        LegendEntry::line("KUKA 2 pad", palette(1)),
        LegendEntry::line("box", BLACK_),
        LegendEntry::line("max ‖ω_pad − ω_box‖", RED),
        LegendEntry::dashed("feasibility tolerance", GREY),
    ];
    let n = cals.len();
    Ok(vec![Figure::of(FigureKind::SkinFeasibility, panels, (4, n))
        .legend(legend)
        .subtitle(
            "the calibration's nominal run (ante-impact mode into the box, as the thesis's Vortex runs); \
             grey line: the impact complete",
        )])
}

/// Velocities around the impact with the post-impact reference overlaid.
fn impact_velocity(inp: &Inputs, kind: FigureKind, spec: &ImpactSpec) -> Built {
    let run = impact_run(inp).ok_or("no run traces")?;
    let t = run.t().ok_or("trace without `t`")?;
    let window = impact_window(inp, run, &t)?;
    let mut drawn = Drawn {
        box_: false,
        refs: vec![false; spec.refs.len()],
    };
    let panels: Vec<Panel> = (0..3)
        .filter_map(|k| impact_panel(inp, run, &t, k, spec, window, &mut drawn))
        .collect();
    if panels.is_empty() {
        return Err(format!(
            "traces have no `<arm>_{}_*` columns",
            spec.quantity
        ));
    }
    let mut legend = vec![
        LegendEntry::line("KUKA 1", palette(0)),
        LegendEntry::line("KUKA 2", palette(1)),
    ];
    if drawn.box_ {
        legend.push(LegendEntry::line("box", BLACK_));
    }
    for (n, (_, color, label)) in spec.refs.iter().enumerate() {
        if drawn.refs[n] {
            legend.push(LegendEntry::dashed(label, *color));
        }
    }
    legend.extend(super::impact::ImpactTimes::legend());
    let n = panels.len();
    let mut subtitle = run.identity_with_variant();
    if drawn.refs.iter().all(|d| !d) {
        subtitle.push_str(" · the trace has no active-reference columns: no reference drawn");
    }
    Ok(vec![Figure::of(kind, panels, (n, 1))
        .legend(legend)
        .subtitle(&subtitle)])
}

/// The panel of axis `k` (x, y, z) of an impact figure, if it has any series.
fn impact_panel(
    inp: &Inputs,
    run: &RunData,
    t: &[f64],
    k: usize,
    spec: &ImpactSpec,
    (a, b): (f64, f64),
    drawn: &mut Drawn,
) -> Option<Panel> {
    let c = XYZ[k];
    let mut series = Vec::new();
    for (i, (arm, _)) in ARMS.iter().enumerate() {
        if let Some(y) = run.trace().f64(&format!("{arm}_{}_{c}", spec.quantity)) {
            series.push(Series::new(t.to_vec(), y, palette(i)));
        }
    }
    if let Some(bq) = spec.box_quantity {
        if let Some(y) = run
            .trace()
            .f64(&format!("box_{bq}_{c}"))
            .filter(|y| y.iter().any(|v| v.is_finite()))
        {
            series.push(Series::new(t.to_vec(), y, BLACK_));
            drawn.box_ = true;
        }
    }
    // the reference the controller tracked (the trace's `ref_*` columns: after the
    // calibration, NaN where inactive), not the one planned from the scenario file
    for (n, (col, color, _)) in spec.refs.iter().enumerate() {
        if let Some(yr) = run
            .trace()
            .f64(&format!("ref_{col}_{c}"))
            .filter(|y| y.iter().any(|v| v.is_finite()))
        {
            series.push(Series::new(t.to_vec(), yr, *color).dashed().width(3));
            drawn.refs[n] = true;
        }
    }
    if series.is_empty() {
        return None;
    }
    let x_label = if k == 2 { T_LABEL } else { "" };
    let (symbol, unit) = (spec.symbol, spec.unit);
    let p = Panel::lines(
        &format!("{symbol}_{c}"),
        x_label,
        &format!("{symbol}_{c} ({unit})"),
        series,
    )
    .x_range(a, b);
    Some(super::impact::with_impact_markers(
        p,
        &super::impact::ImpactTimes::of(run),
        inp.tau,
    ))
}

/// Variant colour: `no-rs` red, the others from the palette (skipping red).
pub(crate) fn variant_color(variants: &[String], v: &str) -> RGBColor {
    if v == "no-rs" {
        return RED;
    }
    let i = variants
        .iter()
        .filter(|x| x.as_str() != "no-rs")
        .position(|x| x == v)
        .unwrap_or(0);
    const P: [usize; 8] = [0, 1, 2, 4, 5, 6, 8, 9];
    palette(P[i % P.len()])
}

/// Variants in the thesis's order, then any others.
pub(crate) fn order_variants(mut vs: Vec<String>) -> Vec<String> {
    vs.sort();
    vs.dedup();
    let known = Variant::ALL.map(|v| v.as_str());
    vs.sort_by_key(|v| known.iter().position(|k| k == v).unwrap_or(known.len()));
    vs
}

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
    let times = super::impact::ImpactTimes::of(run);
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
        panels.push(super::impact::with_impact_markers(p, &times, inp.tau));
    }
    if panels.is_empty() {
        return Err("trace without `<arm>_pos_*`".into());
    }
    for m in ["ante", "intermediate", "post"] {
        legend.push(LegendEntry::filled(m, mode_color(m)));
    }
    legend.extend(super::impact::ImpactTimes::legend());
    let n = panels.len();
    let dur = run
        .number("intermediate_duration")
        .map(|d| format!(" · intermediate mode {:.0} ms", d * 1e3))
        .unwrap_or_default();
    let subtitle = format!("{}{dur}", run.identity_with_variant());
    let mut fig = Figure::of(FigureKind::ModeBar, panels, (n, 1))
        .legend(legend)
        .subtitle(&subtitle);
    fig.mode_bar = Some(ModeBar { segments });
    Ok(vec![fig])
}

/// The sweep table by variant (thesis order), for the sweep figures.
struct ByVariant<'a> {
    table: &'a Frame,
    /// The `variant` column.
    column: Vec<String>,
    variants: Vec<String>,
    colors: Vec<RGBColor>,
}

impl<'a> ByVariant<'a> {
    fn new(inp: &'a Inputs) -> Result<ByVariant<'a>, String> {
        let table = inp.table.as_ref().ok_or("no runs.parquet")?;
        let column = table
            .str("variant")
            .ok_or("runs.parquet has no `variant` column")?;
        let variants = order_variants(column.clone());
        let colors = variants
            .iter()
            .map(|v| variant_color(&variants, v))
            .collect();
        Ok(ByVariant {
            table,
            column,
            variants,
            colors,
        })
    }

    /// The finite values of a metric (times `scale`) per variant, with each value's outcome
    /// colour and, per variant, the outcomes of the runs without a value; `None` if there are
    /// no values at all.
    fn metric(&self, metric: &str, scale: f64) -> Option<MetricSamples> {
        let m = self.table.f64(metric)?;
        let outcomes: Vec<Option<Outcome>> = self
            .table
            .str("outcome")
            .map(|v| v.iter().map(|s| s.parse().ok()).collect())
            .unwrap_or_else(|| vec![None; m.len()]);
        let mut out = MetricSamples::default();
        for var in &self.variants {
            let rows: Vec<usize> = (0..m.len()).filter(|&i| &self.column[i] == var).collect();
            let (with, without): (Vec<usize>, Vec<usize>) =
                rows.into_iter().partition(|&i| m[i].is_finite());
            out.values
                .push(with.iter().map(|&i| m[i] * scale).collect());
            out.colors
                .push(with.iter().map(|&i| outcome_rgb(outcomes[i])).collect());
            out.outcomes.extend(with.iter().map(|&i| outcomes[i]));
            out.dropped
                .push(without.iter().map(|&i| outcomes[i]).collect());
        }
        out.values.iter().any(|s| !s.is_empty()).then_some(out)
    }

    /// A box-plot panel of per-variant samples (dots in their outcome colours), leaving out the
    /// variants without any value.
    fn boxes(&self, caption: &str, y_label: &str, s: &MetricSamples) -> Panel {
        let keep: Vec<usize> = (0..self.variants.len())
            .filter(|&i| !s.values[i].is_empty())
            .collect();
        let content = Content::Boxes {
            categories: keep.iter().map(|&i| self.variants[i].clone()).collect(),
            samples: keep.iter().map(|&i| s.values[i].clone()).collect(),
            colors: keep.iter().map(|&i| self.colors[i]).collect(),
            sample_colors: keep.iter().map(|&i| s.colors[i].clone()).collect(),
            ceiling: None,
        };
        Panel::with_content(caption, "variant", y_label, content)
    }

    /// The caption line: the scenarios, the run count, and every run left out (by variant and
    /// outcome); variants without any value named apart (`what_none`).
    fn caption(&self, s: &MetricSamples, metric: &str, what_none: &str) -> String {
        let mut scen = self.table.str("scenario").unwrap_or_default();
        scen.sort();
        scen.dedup();
        let mut parts = vec![format!(
            "{} · {} runs",
            if scen.is_empty() {
                "sweep".to_string()
            } else {
                scen.join(", ")
            },
            self.table.height()
        )];
        let none: Vec<&str> = (0..self.variants.len())
            .filter(|&i| s.values[i].is_empty())
            .map(|i| self.variants[i].as_str())
            .collect();
        if !none.is_empty() {
            parts.push(format!("{what_none}: {}", none.join(", ")));
        }
        for (i, d) in s.dropped.iter().enumerate() {
            if d.is_empty() || s.values[i].is_empty() {
                continue;
            }
            let mut names: Vec<&str> = d.iter().map(|o| o.map_or("?", |o| o.as_str())).collect();
            names.sort();
            names.dedup();
            parts.push(format!(
                "{} {} run{} without `{metric}` not shown ({})",
                d.len(),
                self.variants[i],
                if d.len() == 1 { "" } else { "s" },
                names.join(", ")
            ));
        }
        parts.join(" · ")
    }
}

/// Per-variant samples of a metric (see [`ByVariant::metric`]).
#[derive(Default)]
struct MetricSamples {
    values: Vec<Vec<f64>>,
    colors: Vec<Vec<RGBColor>>,
    /// Outcomes of the values drawn (for the legend).
    outcomes: Vec<Option<Outcome>>,
    /// Per variant, the outcomes of the runs without a value.
    dropped: Vec<Vec<Option<Outcome>>>,
}

fn outcome_rgb(o: Option<Outcome>) -> RGBColor {
    o.map(outcome_color).unwrap_or(GREY)
}

/// Legend entries of the outcomes present (in [`Outcome::ALL`] order).
fn outcome_entries(present: &[Option<Outcome>]) -> Vec<LegendEntry> {
    Outcome::ALL
        .into_iter()
        .filter(|o| present.contains(&Some(*o)))
        .map(|o| LegendEntry::filled(o.as_str(), outcome_color(o)))
        .collect()
}

/// The `outcome` column of runs.parquet, typed; an unknown name skips the figure with the row.
fn parse_outcomes(raw: &[String]) -> Result<Vec<Outcome>, String> {
    raw.iter()
        .enumerate()
        .map(|(i, s)| {
            s.parse::<Outcome>()
                .map_err(|e| format!("runs.parquet row {i}, column `outcome`: {e}"))
        })
        .collect()
}

/// Stacked outcome counts per variant: one fixed colour per outcome ([`outcome_color`]), the
/// layers and legend in [`Outcome::ALL`] order (successes at the bottom).
fn sweep_outcomes(inp: &Inputs) -> Built {
    let bv = ByVariant::new(inp)?;
    let raw = bv
        .table
        .str("outcome")
        .ok_or("runs.parquet has no `outcome` column")?;
    let outcomes = parse_outcomes(&raw)?;
    let present: Vec<Outcome> = Outcome::ALL
        .into_iter()
        .filter(|o| outcomes.contains(o))
        .collect();
    let count = |var: &String, o: Outcome| {
        (0..outcomes.len())
            .filter(|&i| &bv.column[i] == var && outcomes[i] == o)
            .count() as f64
    };
    let layers: Vec<(RGBColor, Vec<f64>)> = present
        .iter()
        .map(|&o| {
            (
                outcome_color(o),
                bv.variants.iter().map(|v| count(v, o)).collect(),
            )
        })
        .collect();
    let legend = present
        .iter()
        .map(|&o| LegendEntry::filled(o.as_str(), outcome_color(o)))
        .collect();
    let content = Content::Bars {
        categories: bv.variants.clone(),
        layers,
    };
    let p = Panel::with_content("", "variant", "runs", content);
    let kind = FigureKind::SweepOutcomes;
    let title = format!("{} ({} runs)", kind.title(), bv.table.height());
    let mut scen = bv.table.str("scenario").unwrap_or_default();
    scen.sort();
    scen.dedup();
    let subtitle = format!(
        "{} · stacked in the order of the legend (successes at the bottom)",
        if scen.is_empty() {
            "sweep".to_string()
        } else {
            scen.join(", ")
        }
    );
    Ok(vec![Figure::new(kind.name(), &title, vec![p], (1, 1))
        .legend(legend)
        .subtitle(&subtitle)])
}

/// Peak post-impact position error per variant (log axis; the ante-impact peak is the
/// starting error, not drawn).
fn sweep_peak_pos_err(inp: &Inputs) -> Built {
    sweep_metric(
        inp,
        FigureKind::SweepPeakPosErr,
        "peak_pos_err_post",
        "peak post-impact position error (mm)",
        1e3,
    )
}

/// One metric (times `scale`) per variant as box plots on a log axis, dots in their outcome
/// colours; `peak_tau_jump` with its ceiling (a full swing between the limits).
fn sweep_metric(inp: &Inputs, kind: FigureKind, metric: &str, y_label: &str, scale: f64) -> Built {
    let bv = ByVariant::new(inp)?;
    let s = bv
        .metric(metric, scale)
        .ok_or(format!("runs.parquet has no values of `{metric}`"))?;
    let mut p = bv.boxes("", y_label, &s).log_y();
    let mut legend = outcome_entries(&s.outcomes);
    if metric == "peak_tau_jump" {
        let max = crate::model::description::ArmDescription::default_arm()
            .joints
            .iter()
            .map(|j| j.max_torque)
            .fold(0.0, f64::max);
        if let Content::Boxes { ceiling, .. } = &mut p.content {
            *ceiling = Some((2.0 * max * scale, format!("ceiling 2 × {max:.0} N m")));
        }
        legend.push(LegendEntry::dashed(
            "largest possible jump (full swing between the limits)",
            RGBColor(150, 0, 0),
        ));
    }
    let what_none = if metric == "intermediate_duration" {
        "no intermediate mode"
    } else {
        "no values"
    };
    let subtitle = bv.caption(&s, metric, what_none);
    Ok(vec![Figure::of(kind, vec![p], (1, 1))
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
