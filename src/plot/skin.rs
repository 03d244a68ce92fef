//! The feasibility of the post-impact state with and without a compliant skin (thesis Figs
//! 4.9, 4.10), from the calibrations `refspread run` writes.

use super::canvas::{Built, Content, Figure, LegendEntry, Panel, Series};
use super::catalog::FigureKind;
use super::data::{Inputs, ARMS, T_LABEL, XYZ};
use super::palette::{palette, BLACK_, GREY, RED};

/// Thesis Figs 4.9/4.10: the pads' and the box's angular velocity in the calibration's nominal
/// run, one column per calibration (pad side, then skin thickness), rows ω_x, ω_y, ω_z and the
/// largest ‖ω_pad − ω_box‖ with the feasibility tolerance.
pub fn skin_feasibility(inp: &Inputs) -> Built {
    if inp.calibrations.is_empty() {
        return Err("no calibration.parquet (`refspread run` with the box writes one)".into());
    }
    let mut skins: Vec<f64> = inp.calibrations.iter().map(|c| c.skin_thickness).collect();
    skins.sort_by(f64::total_cmp);
    skins.dedup();
    if skins.len() < 2 {
        let labels: Vec<&str> = inp.calibrations.iter().map(|c| c.label.as_str()).collect();
        return Err(format!(
            "calibrations of one skin thickness only ({}): the figure compares a skin against none (`refspread run` scenarios/skin-figure/0mm.toml and 2mm.toml into one folder)",
            labels.join("; ")
        ));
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
                let mut series = vec![Series::new(t.clone(), y, RED)];
                if let Some(tol) = c.tolerance_angvel {
                    let end = t.last().copied().unwrap_or(b).min(b);
                    series.push(Series::hline(a, end, tol, GREY).dashed());
                }
                Panel::lines(
                    &format!("max ‖ω_pad − ω_box‖ · {}", c.label),
                    x_label,
                    "rad/s",
                    series,
                )
                .log_y()
            };
            p = p.x_range(a, b);
            if let Some(tc) = complete {
                p = p.vline(tc, " complete", GREY);
            }
            panels.push(p);
        }
    }
    share_rows(&mut panels, cals.len(), (a, b));
    let legend = vec![
        LegendEntry::line("KUKA 1 pad (end-effector frame)", palette(0)),
        LegendEntry::line("KUKA 2 pad", palette(1)),
        LegendEntry::line("box", BLACK_),
        LegendEntry::line("max ‖ω_pad − ω_box‖", RED),
        LegendEntry::dashed("feasibility tolerance", GREY),
    ];
    let n = cals.len();
    Ok(vec![Figure::of(FigureKind::SkinFeasibility, panels, (4, n))
        .height(1200)
        .legend(legend)
        .subtitle(
            "the calibration's nominal run (ante-impact mode into the box, as the thesis's Vortex runs) · \
             grey line: the impact complete · one y scale per row, the relative angular velocity on a log axis",
        )])
}

/// One y range per row of `cols` panels (over the values inside the x window), so the columns
/// compare by eye and no curve is clipped.
fn share_rows(panels: &mut [Panel], cols: usize, (a, b): (f64, f64)) {
    for row in panels.chunks_mut(cols.max(1)) {
        let mut r = (f64::INFINITY, f64::NEG_INFINITY);
        for p in row.iter() {
            let Content::Lines(series) = &p.content else {
                continue;
            };
            for s in series {
                for (x, y) in s.x.iter().zip(&s.y) {
                    if *x >= a && *x <= b && y.is_finite() && (!p.log_y || *y > 0.0) {
                        r = (r.0.min(*y), r.1.max(*y));
                    }
                }
            }
        }
        if r.0 < r.1 {
            let w = r.1 - r.0;
            for p in row.iter_mut() {
                p.y_range = Some(if p.log_y {
                    (r.0.max(r.1 * 1e-4) / 1.5, r.1 * 1.5)
                } else {
                    (r.0 - 0.06 * w, r.1 + 0.06 * w)
                });
            }
        }
    }
}
