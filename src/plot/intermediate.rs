//! Intermediate-mode diagnostics: how often the intermediate mode times out against the
//! perturbation (runs.parquet), and how the pads move against the box when full contact is
//! reached (traces).

use super::canvas::{Built, Figure, LegendEntry, Marker, Panel, Series};
use super::catalog::FigureKind;
use super::data::{axis_label, distinct, Inputs, RunData, ARMS};
use super::palette::{variant_color, variant_markers, TIMEOUT_RING};
use super::select::Study;

/// The Wilson score interval (95 %) of `k` successes in `n` trials: `(lo, hi)`.
pub fn wilson(k: usize, n: usize) -> (f64, f64) {
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let (z, n_f) = (1.96_f64, n as f64);
    let p = k as f64 / n_f;
    let d = 1.0 + z * z / n_f;
    let c = (p + z * z / (2.0 * n_f)) / d;
    let h = z * (p * (1.0 - p) / n_f + z * z / (4.0 * n_f * n_f)).sqrt() / d;
    ((c - h).max(0.0), (c + h).min(1.0))
}

/// A perturbation measure the timeout rate is drawn against: its label and per-row value
/// (NaN where unknown), and the bins `(x, rows…)` of the table.
struct Measure {
    label: String,
    bins: Vec<(f64, Vec<usize>)>,
}

/// The perturbation measures of a study: its axes (each value a bin), else the perturbation
/// each run recorded (|box yaw|, |box offset y|, the largest joint offset; five bins of equal
/// count each), those that vary; at most three axes, two recorded perturbations.
fn measures(st: &Study) -> Vec<Measure> {
    let n = st.table.height();
    if !st.axes.is_empty() {
        return st
            .axes
            .iter()
            .take(3)
            .map(|(c, values)| {
                let x = st.table.f64(c).unwrap_or_else(|| vec![f64::NAN; n]);
                let bins = values
                    .iter()
                    .map(|v| (*v, (0..n).filter(|&i| x[i] == *v).collect()))
                    .collect();
                Measure {
                    label: axis_label(c),
                    bins,
                }
            })
            .collect();
    }
    let mut out = Vec::new();
    for (col, label) in [
        ("box_yaw_deg", "|box yaw| (deg)"),
        ("box_offset_y", "|box offset y| (mm)"),
        (
            "joint_perturbation_max_deg",
            "largest initial joint offset (deg)",
        ),
    ] {
        let Some(x) = st.table.f64(col) else { continue };
        let scale = if col == "box_offset_y" { 1e3 } else { 1.0 };
        let x: Vec<f64> = x.iter().map(|v| v.abs() * scale).collect();
        if distinct(&x).len() < 5 {
            continue;
        }
        let mut rows: Vec<usize> = (0..n).filter(|&i| x[i].is_finite()).collect();
        rows.sort_by(|&a, &b| x[a].total_cmp(&x[b]));
        let bins = (0..5)
            .map(|b| {
                let part: Vec<usize> = rows[b * rows.len() / 5..(b + 1) * rows.len() / 5].to_vec();
                let mid = part.get(part.len() / 2).map_or(f64::NAN, |&i| x[i]);
                (mid, part)
            })
            .filter(|(_, p)| !p.is_empty())
            .collect();
        out.push(Measure {
            label: format!("{label}, bins of equal count"),
            bins,
        });
        if out.len() == 2 {
            break;
        }
    }
    out
}

/// The timeout rate (%) per variant in each bin of a measure, with Wilson 95 % intervals.
fn rate_panel(st: &Study, timed: &[f64], variants: &[String], m: &Measure) -> Panel {
    let mut series = Vec::new();
    for (vi, v) in variants.iter().enumerate() {
        let c = variant_color(v);
        let (mut xs, mut ys, mut ex, mut ey) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        // variants side by side: 1 % of the x span apart
        let span = m.bins.last().map_or(1.0, |b| b.0) - m.bins.first().map_or(0.0, |b| b.0);
        let dx = (vi as f64 - (variants.len() as f64 - 1.0) / 2.0) * 0.01 * span.max(1e-9);
        for (x, rows) in &m.bins {
            let mine: Vec<usize> = rows
                .iter()
                .copied()
                .filter(|&i| &st.variant[i] == v && timed[i].is_finite())
                .collect();
            if mine.is_empty() {
                continue;
            }
            let k = mine.iter().filter(|&&i| timed[i] == 1.0).count();
            let (lo, hi) = wilson(k, mine.len());
            xs.push(x + dx);
            ys.push(100.0 * k as f64 / mine.len() as f64);
            ex.extend([x + dx, x + dx, f64::NAN]);
            ey.extend([100.0 * lo, 100.0 * hi, f64::NAN]);
        }
        series.push(Series::new(xs.clone(), ys.clone(), c).width(2));
        series.push(Series::points(xs, ys, c, Marker::Circle));
        series.push(Series::new(ex, ey, c).width(2));
    }
    Panel::lines(
        "timeout rate, 95 % Wilson intervals",
        &m.label,
        "timed out (%)",
        series,
    )
    .y_range(-3.0, 103.0)
}

/// The pads' largest velocity relative to the box at full contact (t₃): linear ‖v_pad − (v_box
/// + ω_box × r)‖ (mm/s) and angular ‖ω_pad − ω_box‖ (rad/s), from the trace.
fn relative_twist(r: &RunData) -> Option<(f64, f64)> {
    let t3 = r.number("t_full_contact")?;
    let t = r.t()?;
    let k = t.iter().position(|&x| x >= t3 - 1e-9)?;
    let tr = r.trace();
    let at = |name: String| tr.f64(&name).map(|v| v[k]);
    let v3 = |p: &str| -> Option<nalgebra::Vector3<f64>> {
        Some(nalgebra::Vector3::new(
            at(format!("{p}_x"))?,
            at(format!("{p}_y"))?,
            at(format!("{p}_z"))?,
        ))
    };
    let (bp, bv, bw) = (v3("box_pos")?, v3("box_vel")?, v3("box_angvel")?);
    let (mut lin, mut ang) = (0.0_f64, 0.0_f64);
    for (arm, _) in ARMS {
        let (p, v, w) = (
            v3(&format!("{arm}_pos"))?,
            v3(&format!("{arm}_vel"))?,
            v3(&format!("{arm}_angvel"))?,
        );
        lin = lin.max((v - (bv + bw.cross(&(p - bp)))).norm());
        ang = ang.max((w - bw).norm());
    }
    Some((lin * 1e3, ang))
}

/// The relative twist at t₃ of every run with a trace and full contact, against its
/// intermediate duration: `(linear panel, angular panel)`.
fn twist_panels(inp: &Inputs, variants: &[String]) -> Option<(Panel, Panel)> {
    let (mut lin, mut ang) = (Vec::new(), Vec::new());
    for (vi, v) in variants.iter().enumerate() {
        for via in [false, true] {
            let pts: Vec<(f64, f64, f64)> = inp
                .runs
                .iter()
                .filter(|r| &r.variant == v)
                .filter(|r| (r.number("intermediate_timed_out") == Some(1.0)) == via)
                .filter_map(|r| {
                    let d = r.number("intermediate_duration")? * 1e3;
                    let (l, a) = relative_twist(r)?;
                    Some((d, l, a))
                })
                .collect();
            if pts.is_empty() {
                continue;
            }
            let mk = Marker::ALL[vi % Marker::ALL.len()];
            let c = variant_color(v);
            let x: Vec<f64> = pts.iter().map(|p| p.0).collect();
            let s = |y: Vec<f64>| {
                let s = Series::points(x.clone(), y, c, mk);
                if via {
                    s.ringed()
                } else {
                    s
                }
            };
            lin.push(s(pts.iter().map(|p| p.1).collect()));
            ang.push(s(pts.iter().map(|p| p.2).collect()));
        }
    }
    if lin.is_empty() {
        return None;
    }
    let x = "intermediate duration (ms)";
    Some((
        Panel::lines(
            "pads' linear velocity relative to the box at t₃",
            x,
            "max over pads (mm/s)",
            lin,
        )
        .log_y(),
        Panel::lines(
            "pads' angular velocity relative to the box at t₃",
            x,
            "max over pads (rad/s)",
            ang,
        )
        .log_y(),
    ))
}

/// The intermediate mode of the variants that have one: the timeout rate against the
/// perturbation (the sweep's axes, else each run's recorded perturbation), and, with traces,
/// the pad–box relative twist at full contact (t₃) against the intermediate duration.
pub fn intermediate_diagnostics(inp: &Inputs) -> Built {
    let st = Study::of(inp)?;
    let timed = st
        .table
        .f64("intermediate_timed_out")
        .ok_or("runs.parquet has no `intermediate_timed_out` column")?;
    let variants: Vec<String> = st
        .variants
        .iter()
        .filter(|v| (0..timed.len()).any(|i| &st.variant[i] == *v && timed[i].is_finite()))
        .cloned()
        .collect();
    if variants.is_empty() {
        return Err("no variant with an intermediate mode in runs.parquet".into());
    }
    let ms = measures(&st);
    if ms.is_empty() {
        return Err(
            "no perturbation varies (no axis, no spread in the recorded box pose or joint offsets)"
                .into(),
        );
    }
    let mut panels: Vec<Panel> = ms
        .iter()
        .map(|m| rate_panel(&st, &timed, &variants, m))
        .collect();
    let mut parts = vec![format!("{} · {} runs", st.scenarios(), st.table.height())];
    let all: Vec<usize> = (0..timed.len()).collect();
    let n_timed = all.iter().filter(|&&i| timed[i] == 1.0).count();
    parts.push(format!(
        "{n_timed} of the intermediate modes timed out (intermediate_timed_out = 1)"
    ));
    let twist = twist_panels(inp, &variants);
    let rings = twist.is_some();
    match twist {
        Some((l, a)) => {
            panels.push(l);
            panels.push(a);
            parts.push(
                "relative twist: the runs with a trace (true state at t₃, the first full contact)"
                    .into(),
            );
        }
        None => parts.push("no pad–box twist at t₃: it needs traces (sweep --traces)".into()),
    }
    let bins: Vec<String> = ms
        .iter()
        .map(|m| format!("{}: {} bins", m.label, m.bins.len()))
        .collect();
    parts.push(bins.join(", "));
    let mut legend = variant_markers(&variants);
    if rings {
        legend.push(LegendEntry::timeout(
            "ring: the run timed out",
            TIMEOUT_RING,
            false,
        ));
    }
    let n = panels.len();
    // the rate panels in the first row, the twist panels in the second
    let grid = match (n, ms.len()) {
        (n, _) if n <= 3 => (1, n),
        (_, 3) => (2, 3),
        _ => (2, 2),
    };
    Ok(vec![Figure::of(
        FigureKind::IntermediateDiagnostics,
        panels,
        grid,
    )
    .legend(legend)
    .subtitle(&parts.join(" · "))])
}
