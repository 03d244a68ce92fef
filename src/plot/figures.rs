//! One builder per figure kind. Each returns the figures it can draw from the inputs, or the
//! reason it cannot (printed as a note; a missing input never fails the whole command).

use super::data::{pick, Frame, Inputs, RunData};
use super::figure::{
    mode_color, palette, Band, Content, Figure, LegendEntry, ModeBar, Panel, Series, BLACK_, GREY,
    XYZ_COLORS,
};
use plotters::style::RGBColor;

/// A figure, or why it was skipped.
pub type Built = Result<Vec<Figure>, String>;

const XYZ: [&str; 3] = ["x", "y", "z"];
const ARMS: [(&str, &str); 2] = [("kuka1", "KUKA 1"), ("kuka2", "KUKA 2")];
const T_LABEL: &str = "t (s)";
const DARK_BLUE: RGBColor = RGBColor(0, 0, 139);
const DARK_ORANGE: RGBColor = RGBColor(166, 86, 0);
const RED: RGBColor = RGBColor(214, 39, 40);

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
#[allow(clippy::too_many_arguments)]
fn reference_figure(
    inp: &Inputs,
    branch: &str,
    prefixes: &[(&str, &str)],
    quantity: &str,
    name: &str,
    title: &str,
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
    if branch == "post" {
        legend.push(LegendEntry::dashed(
            &format!("post-impact state, t = {tp:.2} s"),
            RGBColor(150, 0, 150),
        ));
    }
    Ok(vec![Figure::new(name, title, panels, (1, n)).legend(legend)])
}

pub fn reference_figures(inp: &Inputs) -> Vec<(&'static str, Built)> {
    let arms: Vec<(&str, &str)> = ARMS.to_vec();
    vec![
        (
            "ref_ante_position",
            reference_figure(
                inp,
                "ante",
                &arms,
                "pos",
                "ref_ante_position",
                "Extended ante-impact reference: end-effector position (Fig 4.3)",
                "position (m)",
                "p",
            ),
        ),
        (
            "ref_ante_direction",
            reference_figure(
                inp,
                "ante",
                &arms,
                "dir",
                "ref_ante_direction",
                "Extended ante-impact reference: link-4 direction (Fig 4.5)",
                "direction component (-)",
                "u",
            ),
        ),
        (
            "ref_post_box_position",
            reference_figure(
                inp,
                "post",
                &[("box", "box")],
                "pos",
                "ref_post_box_position",
                "Extended post-impact reference: box position (Fig 4.15)",
                "position (m)",
                "p",
            ),
        ),
        ("ref_post_box_orientation", box_rpy_figure(inp)),
        (
            "ref_post_direction",
            reference_figure(
                inp,
                "post",
                &arms,
                "dir",
                "ref_post_direction",
                "Extended post-impact reference: link-4 direction (Fig 4.19)",
                "direction component (-)",
                "u",
            ),
        ),
    ]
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
    let p = tau_line(Panel::lines("box", T_LABEL, "angle (deg)", series), inp.tau).vline(
        tp,
        "",
        RGBColor(150, 0, 150),
    );
    let legend = vec![
        LegendEntry::line("roll ψ (about x)", XYZ_COLORS[0]),
        LegendEntry::line("pitch θ (about y)", XYZ_COLORS[1]),
        LegendEntry::line("yaw φ (about z)", XYZ_COLORS[2]),
        LegendEntry::dashed("extension", GREY),
        LegendEntry::dashed(
            &format!("post-impact state, t = {tp:.2} s"),
            RGBColor(150, 0, 150),
        ),
    ];
    Ok(vec![Figure::new(
        "ref_post_box_orientation",
        "Extended post-impact reference: box orientation (Fig 4.17)",
        vec![p],
        (1, 1),
    )
    .legend(legend)])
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
    let mut out: Vec<&RunData> = Vec::new();
    for r in cand.iter().filter(|r| r.variant == v) {
        match out.iter_mut().find(|o| o.config == r.config) {
            Some(o) => {
                if r.seed_index < o.seed_index {
                    *o = r;
                }
            }
            None => out.push(r),
        }
    }
    out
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
fn tracking_xyz(
    inp: &Inputs,
    quantity: &str,
    name: &str,
    title: &str,
    unit: &str,
    symbol: &str,
) -> Built {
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
    Ok(vec![
        Figure::new(name, title, panels, (3, 2)).legend(config_legend(&runs, true))
    ])
}

/// Per-configuration error norms `<arm>_<err>` (Fig 4.7 shows orientation tracking).
fn tracking_error(inp: &Inputs, err: &str, name: &str, title: &str, y_label: &str) -> Built {
    let runs = one_per_config(inp, true);
    if runs.is_empty() {
        return Err("no run traces".into());
    }
    let mut panels = Vec::new();
    for (arm, label) in ARMS {
        let col = format!("{arm}_{err}");
        let series: Vec<Series> = runs
            .iter()
            .enumerate()
            .filter_map(|(i, r)| Some(Series::new(r.t()?, r.trace().f64(&col)?, palette(i))))
            .collect();
        if !series.is_empty() {
            panels.push(tau_line(
                Panel::lines(label, T_LABEL, y_label, series),
                inp.tau,
            ));
        }
    }
    if panels.is_empty() {
        return Err(format!("traces have no `<arm>_{err}` columns"));
    }
    let n = panels.len();
    Ok(vec![
        Figure::new(name, title, panels, (1, n)).legend(config_legend(&runs, false))
    ])
}

pub fn tracking_figures(inp: &Inputs) -> Vec<(&'static str, Built)> {
    vec![
        (
            "tracking_position",
            tracking_xyz(
                inp,
                "pos",
                "tracking_position",
                "Position tracking from the initial configurations (Fig 4.6)",
                "m",
                "p",
            ),
        ),
        (
            "tracking_orientation",
            tracking_error(
                inp,
                "ori_err",
                "tracking_orientation",
                "Orientation tracking error from the initial configurations (Fig 4.7)",
                "orientation error (rad)",
            ),
        ),
        (
            "tracking_direction",
            tracking_xyz(
                inp,
                "dir",
                "tracking_direction",
                "Direction tracking from the initial configurations (Fig 4.8)",
                "-",
                "u",
            ),
        ),
        ("joints", joints_figure(inp, true)),
        ("joints_no_direction", joints_figure(inp, false)),
    ]
}

/// Joint positions of KUKA 1, one line per configuration (Fig D.1; D.2 without the direction
/// task).
fn joints_figure(inp: &Inputs, direction_task: bool) -> Built {
    let runs = one_per_config(inp, direction_task);
    if runs.is_empty() {
        return Err(if direction_task {
            "no run traces".into()
        } else {
            "no runs without the direction task (`refspread run --no-direction-task`)".into()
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
        panels.push(tau_line(
            Panel::lines(
                &format!("joint {}", j + 1),
                x_label,
                &format!("q{} (deg)", j + 1),
                series,
            ),
            inp.tau,
        ));
    }
    let (name, title) = if direction_task {
        (
            "joints",
            "KUKA 1 joint positions from the initial configurations (Fig D.1)",
        )
    } else {
        (
            "joints_no_direction",
            "KUKA 1 joint positions without the direction task (Fig D.2)",
        )
    };
    Ok(vec![
        Figure::new(name, title, panels, (2, 4)).legend(config_legend(&runs, false))
    ])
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

/// Post-impact reference samples of a reference column (from reference.parquet).
fn post_reference(inp: &Inputs, col: &str) -> Option<(Vec<f64>, Vec<f64>)> {
    let r = inp.reference.as_ref()?;
    let (idx, t) = branch_rows(r, "post")?;
    let y = pick(&r.f64(col)?, &idx);
    y.iter().any(|v| v.is_finite()).then_some((t, y))
}

/// Velocities around the impact with the post-impact reference overlaid.
#[allow(clippy::too_many_arguments)]
fn impact_velocity(
    inp: &Inputs,
    quantity: &str,
    box_quantity: Option<&str>,
    ref_columns: &[(String, RGBColor, String)],
    name: &str,
    title: &str,
    unit: &str,
    symbol: &str,
) -> Built {
    let run = impact_run(inp).ok_or("no run traces")?;
    let t = run.t().ok_or("trace without `t`")?;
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
    let mut panels = Vec::new();
    let mut legend = vec![
        LegendEntry::line("KUKA 1", palette(0)),
        LegendEntry::line("KUKA 2", palette(1)),
    ];
    let mut have_box = false;
    let mut have_ref = vec![false; ref_columns.len()];
    for (k, c) in XYZ.iter().enumerate() {
        let mut series = Vec::new();
        for (i, (arm, _)) in ARMS.iter().enumerate() {
            if let Some(y) = run.trace().f64(&format!("{arm}_{quantity}_{c}")) {
                series.push(Series::new(t.clone(), y, palette(i)));
            }
        }
        if let Some(bq) = box_quantity {
            if let Some(y) = run
                .trace()
                .f64(&format!("box_{bq}_{c}"))
                .filter(|y| y.iter().any(|v| v.is_finite()))
            {
                series.push(Series::new(t.clone(), y, BLACK_));
                have_box = true;
            }
        }
        for (n, (col, color, _)) in ref_columns.iter().enumerate() {
            if let Some((tr, yr)) = post_reference(inp, &format!("{col}_{c}")) {
                series.push(Series::new(tr, yr, *color).dashed().width(3));
                have_ref[n] = true;
            }
        }
        if series.is_empty() {
            continue;
        }
        let x_label = if k == 2 { T_LABEL } else { "" };
        let p = Panel::lines(
            &format!("{symbol}_{}", XYZ[k]),
            x_label,
            &format!("{symbol}_{} ({unit})", XYZ[k]),
            series,
        )
        .x_range(a, b);
        let p = tau_line(p, inp.tau).vline(inp.t_post_state, "", RGBColor(150, 0, 150));
        let p = match run.t_first_impact {
            Some(t1) if (t1 - inp.tau).abs() > 1e-4 => p.vline(t1, " t₁", RED),
            _ => p,
        };
        panels.push(p);
    }
    if panels.is_empty() {
        return Err(format!("traces have no `<arm>_{quantity}_*` columns"));
    }
    if have_box {
        legend.push(LegendEntry::line("box", BLACK_));
    }
    for (n, (_, color, label)) in ref_columns.iter().enumerate() {
        if have_ref[n] {
            legend.push(LegendEntry::dashed(label, *color));
        }
    }
    legend.push(LegendEntry::dashed(
        &format!("t = {:.2} s", inp.t_post_state),
        RGBColor(150, 0, 150),
    ));
    let n = panels.len();
    let title = format!("{title} — {} / {}", run.config, run.variant);
    Ok(vec![
        Figure::new(name, &title, panels, (n, 1)).legend(legend)
    ])
}

pub fn impact_figures(inp: &Inputs) -> Vec<(&'static str, Built)> {
    vec![
        (
            "impact_linear_velocity",
            impact_velocity(
                inp,
                "vel",
                Some("vel"),
                &[("box_vel".into(), RED, "post-impact reference (box)".into())],
                "impact_linear_velocity",
                "Linear velocity around the impact (Figs 4.11, 4.16)",
                "m/s",
                "v",
            ),
        ),
        (
            "impact_angular_velocity",
            impact_velocity(
                inp,
                "angvel",
                Some("angvel"),
                &[(
                    "box_angvel".into(),
                    RED,
                    "post-impact reference (box)".into(),
                )],
                "impact_angular_velocity",
                "Angular velocity around the impact (Figs 4.12, 4.18)",
                "rad/s",
                "ω",
            ),
        ),
        (
            "impact_direction_velocity",
            impact_velocity(
                inp,
                "dirvel",
                None,
                &[
                    (
                        "kuka1_dirvel".into(),
                        DARK_BLUE,
                        "post-impact reference KUKA 1".into(),
                    ),
                    (
                        "kuka2_dirvel".into(),
                        DARK_ORANGE,
                        "post-impact reference KUKA 2".into(),
                    ),
                ],
                "impact_direction_velocity",
                "Direction-vector velocity around the impact (Figs 4.13, 4.20)",
                "1/s",
                "du/dt",
            ),
        ),
    ]
}

/// Variant colour: `no-rs` red, the others from the palette (skipping red).
fn variant_color(variants: &[String], v: &str) -> RGBColor {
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
fn order_variants(mut vs: Vec<String>) -> Vec<String> {
    vs.sort();
    vs.dedup();
    let known = crate::control::Variant::ALL.map(crate::control::Variant::as_str);
    vs.sort_by_key(|v| known.iter().position(|k| k == v).unwrap_or(known.len()));
    vs
}

/// Norm of the active position-task error: the driver's `task_pos_err` column (pads against
/// the ante-impact reference before the post-impact mode, the box against the post-impact
/// reference after), else the pads' errors of both arms.
fn task_error_norm(r: &RunData) -> Option<Vec<f64>> {
    if let Some(v) = r.trace().f64("task_pos_err") {
        return Some(v);
    }
    let a = r.trace().f64("kuka1_pos_err")?;
    let b = r
        .trace()
        .f64("kuka2_pos_err")
        .unwrap_or_else(|| vec![0.0; a.len()]);
    Some(
        a.iter()
            .zip(&b)
            .map(|(x, y)| (x * x + y * y).sqrt())
            .collect(),
    )
}

/// Task-error norm for `no-rs` against the reference-spreading variants, on the run groups with
/// the earliest and the latest first impact (Figs 2.3 / 2.4).
pub fn error_peaking(inp: &Inputs) -> Built {
    let runs: Vec<&RunData> = inp.runs.iter().filter(|r| r.direction_task).collect();
    if runs.is_empty() {
        return Err("no run traces".into());
    }
    // groups of runs differing only in the variant, with their impact time
    let mut groups: Vec<(String, Option<f64>)> = Vec::new();
    for r in &runs {
        match groups.iter_mut().find(|g| g.0 == r.group) {
            Some(g) => {
                if let Some(t) = r.t_first_impact {
                    g.1 = Some(g.1.map_or(t, |x: f64| x.min(t)));
                }
            }
            None => groups.push((r.group.clone(), r.t_first_impact)),
        }
    }
    let timed: Vec<&(String, Option<f64>)> = groups.iter().filter(|g| g.1.is_some()).collect();
    let chosen: Vec<(String, String, Option<f64>)> = if timed.is_empty() {
        vec![("no impact detected".into(), groups[0].0.clone(), None)]
    } else {
        let early = timed
            .iter()
            .min_by(|a, b| a.1.unwrap().total_cmp(&b.1.unwrap()))
            .unwrap();
        let late = timed
            .iter()
            .max_by(|a, b| a.1.unwrap().total_cmp(&b.1.unwrap()))
            .unwrap();
        if late.0 == early.0 || late.1.unwrap() - early.1.unwrap() < 5e-4 {
            vec![("impact".to_string(), early.0.clone(), early.1)]
        } else {
            vec![
                ("early impact".to_string(), early.0.clone(), early.1),
                ("late impact".to_string(), late.0.clone(), late.1),
            ]
        }
    };
    let variants = order_variants(runs.iter().map(|r| r.variant.clone()).collect());
    let mut panels = Vec::new();
    let mut drawn = 0;
    for (what, group, t1) in &chosen {
        let mut series = Vec::new();
        for v in &variants {
            if let Some(r) = runs.iter().find(|r| &r.group == group && &r.variant == v) {
                if let (Some(t), Some(e)) = (r.t(), task_error_norm(r)) {
                    let e: Vec<f64> = e.iter().map(|x| x * 1e3).collect();
                    let w = if v == "no-rs" { 3 } else { 2 };
                    series.push(Series::new(t, e, variant_color(&variants, v)).width(w));
                }
            }
        }
        drawn += series.len();
        let config = runs
            .iter()
            .find(|r| &r.group == group)
            .map(|r| r.label.as_str())
            .unwrap_or("");
        // long run labels (many sweep axes) would overlap the neighbouring panel's caption
        let config = if chosen.len() > 1 && config.chars().count() > 24 {
            ""
        } else {
            config
        };
        let caption = match (t1, config.is_empty()) {
            (Some(t), false) => format!("{what}: {config}, t₁ = {t:.3} s"),
            (Some(t), true) => format!("{what}, t₁ = {t:.3} s"),
            (None, _) => format!("{what}: {config}"),
        };
        let mut p = tau_line(
            Panel::lines(&caption, T_LABEL, "‖e_p‖ (mm)", series),
            inp.tau,
        );
        if let Some(t) = t1 {
            p = p.vline(*t, " t₁", RED);
            p = p.x_range((t - 0.25).max(0.0), t + 0.35);
        }
        panels.push(p);
    }
    if drawn == 0 {
        return Err("traces have no `kuka1_pos_err` column".into());
    }
    let legend = variants
        .iter()
        .map(|v| LegendEntry::line(v, variant_color(&variants, v)))
        .collect();
    let n = panels.len();
    Ok(vec![Figure::new(
        "error_peaking",
        "Error peaking: position-error norm, no-rs vs reference spreading (Figs 2.3, 2.4)",
        panels,
        (1, n),
    )
    .legend(legend)])
}

/// Mode segments from a trace.
fn mode_segments(t: &[f64], mode: &[String]) -> Vec<(f64, f64, String)> {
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

/// The mode bar of Fig 3.14 over a task trajectory and its reference.
pub fn mode_bar(inp: &Inputs) -> Built {
    let cand: Vec<&RunData> = inp.runs.iter().filter(|r| r.direction_task).collect();
    if cand.is_empty() {
        return Err("no run traces".into());
    }
    // the latest impact, a reference-spreading variant
    let run = cand
        .iter()
        .copied()
        .filter(|r| r.variant != "no-rs")
        .max_by(|a, b| {
            let ka = (a.t_first_impact.is_some(), a.t_first_impact.unwrap_or(0.0));
            let kb = (b.t_first_impact.is_some(), b.t_first_impact.unwrap_or(0.0));
            ka.0.cmp(&kb.0).then(ka.1.total_cmp(&kb.1))
        })
        .unwrap_or(cand[0]);
    let t = run.t().ok_or("trace without `t`")?;
    let mode = run.trace().str("mode").ok_or("trace without `mode`")?;
    // the kuka1 position component that moves most
    let mut best: Option<(f64, &str, Vec<f64>)> = None;
    for c in XYZ {
        if let Some(y) = run.trace().f64(&format!("kuka1_pos_{c}")) {
            let f: Vec<f64> = y.iter().copied().filter(|v| v.is_finite()).collect();
            let range = f.iter().copied().fold(f64::NEG_INFINITY, f64::max)
                - f.iter().copied().fold(f64::INFINITY, f64::min);
            if best.as_ref().is_none_or(|b| range > b.0) {
                best = Some((range, c, y));
            }
        }
    }
    let (_, c, y) = best.ok_or("trace without `kuka1_pos_*`")?;
    let segments = mode_segments(&t, &mode);
    let mut series = vec![Series::new(t.clone(), y, RED).width(3)];
    let mut legend = vec![LegendEntry::line(&format!("KUKA 1 p_{c}"), RED)];
    if let Some(r) = run.trace().f64(&format!("ref_kuka1_pos_{c}")) {
        series.insert(0, Series::new(t.clone(), r, palette(0)).width(3));
        legend.insert(0, LegendEntry::line("active reference", palette(0)));
    }
    let mut p = tau_line(
        Panel::lines("", T_LABEL, &format!("p_{c} (m)"), series),
        inp.tau,
    );
    p.bands = segments
        .iter()
        .map(|(a, b, m)| Band {
            x0: *a,
            x1: *b,
            color: mode_color(m),
        })
        .collect();
    if let Some(t1) = run.t_first_impact {
        p = p.vline(t1, " t₁", RED);
    }
    for m in ["ante", "intermediate", "post"] {
        legend.push(LegendEntry::filled(m, mode_color(m)));
    }
    let mut fig = Figure::new(
        "mode_bar",
        &format!(
            "Controller modes over a task trajectory (Fig 3.14) — {} / {}",
            run.config, run.variant
        ),
        vec![p],
        (1, 1),
    )
    .legend(legend);
    fig.mode_bar = Some(ModeBar { segments });
    Ok(vec![fig])
}

/// Sweep outcome counts and metric distributions per variant.
pub fn sweep_figures(inp: &Inputs) -> Vec<(&'static str, Built)> {
    let Some(table) = inp.table.as_ref() else {
        let e: Built = Err("no runs.parquet".into());
        return [
            "sweep_outcomes",
            "sweep_peak_pos_err",
            "sweep_intermediate_duration",
            "sweep_peak_tau_jump",
        ]
        .into_iter()
        .map(|n| (n, e.clone()))
        .collect();
    };
    let variants_col = table.str("variant");
    let variants = order_variants(variants_col.clone().unwrap_or_default());
    let per_variant = |metric: &str, scale: f64| -> Option<Vec<Vec<f64>>> {
        let v = variants_col.as_ref()?;
        let m = table.f64(metric)?;
        let out: Vec<Vec<f64>> = variants
            .iter()
            .map(|var| {
                (0..m.len())
                    .filter(|&i| &v[i] == var && m[i].is_finite())
                    .map(|i| m[i] * scale)
                    .collect()
            })
            .collect();
        out.iter().any(|s| !s.is_empty()).then_some(out)
    };
    let colors: Vec<RGBColor> = variants
        .iter()
        .map(|v| variant_color(&variants, v))
        .collect();
    let boxes = |caption: &str, y_label: &str, samples: Vec<Vec<f64>>| {
        Panel::with_content(
            caption,
            "variant",
            y_label,
            Content::Boxes {
                categories: variants.clone(),
                samples,
                colors: colors.clone(),
            },
        )
    };
    let n_runs = table.height();
    let mut out = Vec::new();
    // outcomes
    let outcomes = (|| -> Built {
        let v = variants_col
            .as_ref()
            .ok_or("runs.parquet has no `variant` column")?;
        let o = table
            .str("outcome")
            .ok_or("runs.parquet has no `outcome` column")?;
        let mut kinds: Vec<String> = o.clone();
        kinds.sort();
        kinds.dedup();
        kinds.sort_by_key(|k| k != "ok");
        let layers: Vec<(RGBColor, Vec<f64>)> = kinds
            .iter()
            .enumerate()
            .map(|(k, kind)| {
                let color = if kind == "ok" {
                    RGBColor(44, 160, 44)
                } else {
                    palette([3, 1, 4, 5, 7, 6][(k + 5) % 6])
                };
                let counts = variants
                    .iter()
                    .map(|var| {
                        (0..o.len())
                            .filter(|&i| &v[i] == var && &o[i] == kind)
                            .count() as f64
                    })
                    .collect();
                (color, counts)
            })
            .collect();
        let legend = kinds
            .iter()
            .zip(&layers)
            .map(|(k, l)| LegendEntry::filled(k, l.0))
            .collect();
        let p = Panel::with_content(
            "",
            "variant",
            "runs",
            Content::Bars {
                categories: variants.clone(),
                layers,
            },
        );
        Ok(vec![Figure::new(
            "sweep_outcomes",
            &format!("Sweep outcomes per variant ({n_runs} runs)"),
            vec![p],
            (1, 1),
        )
        .legend(legend)])
    })();
    out.push(("sweep_outcomes", outcomes));
    // peak position error, ante and post
    let peak = (|| -> Built {
        let mut panels = Vec::new();
        for (m, caption) in [
            ("peak_pos_err_ante", "ante-impact"),
            ("peak_pos_err_post", "post-impact"),
        ] {
            if let Some(s) = per_variant(m, 1e3) {
                panels.push(boxes(caption, "peak position error (mm)", s));
            }
        }
        if panels.is_empty() {
            return Err("runs.parquet has no values of peak_pos_err_ante/post".into());
        }
        let n = panels.len();
        Ok(vec![Figure::new(
            "sweep_peak_pos_err",
            "Peak position-task error per variant",
            panels,
            (1, n),
        )])
    })();
    out.push(("sweep_peak_pos_err", peak));
    for (name, metric, title, y_label, scale) in [
        (
            "sweep_intermediate_duration",
            "intermediate_duration",
            "Duration of the intermediate mode per variant",
            "intermediate duration (ms)",
            1e3,
        ),
        (
            "sweep_peak_tau_jump",
            "peak_tau_jump",
            "Peak joint-torque jump per variant",
            "peak torque jump (N·m)",
            1.0,
        ),
    ] {
        let b: Built = match per_variant(metric, scale) {
            Some(s) => Ok(vec![Figure::new(
                name,
                title,
                vec![boxes("", y_label, s)],
                (1, 1),
            )]),
            None => Err(format!("runs.parquet has no values of `{metric}`")),
        };
        out.push((name, b));
    }
    out
}
