//! Velocities around the impact (thesis Figs 4.11–4.13, 4.16, 4.18, 4.20) with the reference
//! the controller tracked.

use super::canvas::{Built, Figure, LegendEntry, Panel, Series};
use super::catalog::FigureKind;
use super::data::{Inputs, RunData, ARMS, T_LABEL, XYZ};
use super::markers::{with_impact_markers, ImpactTimes};
use super::palette::{palette, BLACK_};
use super::select::impact_run;
use plotters::style::RGBColor;

const DARK_BLUE: RGBColor = RGBColor(0, 0, 139);

const DARK_ORANGE: RGBColor = RGBColor(166, 86, 0);

/// The tracked box reference in the impact figures (not red: t₁ is red).
const REF_TEAL: RGBColor = RGBColor(0, 150, 150);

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
pub struct ImpactSpec<'a> {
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

pub const IMPACT_LINEAR: ImpactSpec = ImpactSpec {
    quantity: "vel",
    box_quantity: Some("vel"),
    refs: &[("box_vel", REF_TEAL, BOX_REF)],
    unit: "m/s",
    symbol: "v",
};

pub const IMPACT_ANGULAR: ImpactSpec = ImpactSpec {
    quantity: "angvel",
    box_quantity: Some("angvel"),
    refs: &[("box_angvel", REF_TEAL, BOX_REF)],
    unit: "rad/s",
    symbol: "ω",
};

pub const IMPACT_DIRECTION: ImpactSpec = ImpactSpec {
    quantity: "dirvel",
    box_quantity: None,
    refs: &[
        ("kuka1_dirvel", DARK_BLUE, "active reference KUKA 1"),
        ("kuka2_dirvel", DARK_ORANGE, "active reference KUKA 2"),
    ],
    unit: "1/s",
    symbol: "du/dt",
};

/// Velocities around the impact with the post-impact reference overlaid.
pub fn impact_velocity(inp: &Inputs, kind: FigureKind, spec: &ImpactSpec) -> Built {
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
    legend.extend(ImpactTimes::of(run).legend_of());
    let n = panels.len();
    let mut subtitle = run.identity_with_variant();
    if drawn.refs.iter().all(|d| !d) {
        subtitle.push_str(" · the trace has no active-reference columns: no reference drawn");
    }
    Ok(vec![Figure::of(kind, panels, (n, 1))
        .height(1000)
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
    Some(with_impact_markers(p, &ImpactTimes::of(run), inp.tau))
}
