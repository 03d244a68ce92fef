//! Convergence from the initial configurations: task tracking (thesis Figs 4.6–4.8) and the
//! KUKA 1 joint positions with and without the direction task (Figs D.1, D.2).

use super::canvas::{Built, Figure, LegendEntry, Panel, Series};
use super::catalog::FigureKind;
use super::data::{Inputs, RunData, ARMS, T_LABEL, XYZ};
use super::markers::tau_line;
use super::palette::{palette, BLACK_};
use super::select::{one_per_config, runs_caption};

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

/// One run per initial configuration for a convergence figure (Figs 4.6–4.8, D.1, D.2): at
/// least two configurations, else why not.
fn convergence_runs(inp: &Inputs, direction_task: bool) -> Result<Vec<&RunData>, String> {
    let runs = one_per_config(inp, direction_task);
    match runs.as_slice() {
        [] if direction_task => Err("no run traces".into()),
        [] => Err("no runs without the direction task (`refspread run --no-direction-task`, or `sweep scenarios/direction-task.toml --traces`)".into()),
        [r] => Err(format!(
            "one initial configuration ({}): the figure shows the convergence from several (`sweep scenarios/thesis.toml --traces`, or run folders of several `--config`)",
            r.config
        )),
        _ => Ok(runs),
    }
}

/// Per-configuration tracking of x/y/z components of `<arm>_<quantity>_*` (Figs 4.6, 4.8).
pub fn tracking_xyz(
    inp: &Inputs,
    kind: FigureKind,
    quantity: &str,
    unit: &str,
    symbol: &str,
) -> Built {
    let runs = convergence_runs(inp, true)?;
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
pub fn tracking_error(inp: &Inputs, kind: FigureKind, err: &str, y_label: &str) -> Built {
    let runs = convergence_runs(inp, true)?;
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
pub fn joints_figure(inp: &Inputs, direction_task: bool) -> Built {
    let runs = convergence_runs(inp, direction_task)?;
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
