//! The feasibility of the post-impact state with and without a compliant skin (thesis Figs
//! 4.9, 4.10), from the calibrations `refspread run` writes.

use super::canvas::{Built, Figure, LegendEntry, Panel, Series};
use super::catalog::FigureKind;
use super::data::{Inputs, ARMS, T_LABEL, XYZ};
use super::palette::{palette, BLACK_, GREY, RED};

/// Thesis Figs 4.9/4.10: the pads' and the box's angular velocity in the calibration's nominal
/// run, one column per calibration (pad side, then skin thickness), rows ω_x, ω_y, ω_z and the
/// largest ‖ω_pad − ω_box‖ with the feasibility tolerance.
pub fn skin_feasibility(inp: &Inputs) -> Built {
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
