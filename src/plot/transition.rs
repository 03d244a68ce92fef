//! The transition into the post-impact mode: the scenario files of a sweep that differ only in
//! the transition settings (`timing.contact_velocity_tc`, `post_after_timeout`, `post_blend`;
//! `studies/transition/`), each on the same runs, side by side per variant: the thesis's
//! formulation (T_v = Δt, no timeout into the post-impact mode, no blend) against the bench's.

use super::canvas::{Built, Figure, LegendEntry, Marker, Panel, Series};
use super::catalog::FigureKind;
use super::data::{Frame, Inputs};
use super::files::manifest_points;
use super::palette::{variant_color, variant_markers, GREY};
use super::select::{order_variants, Study};
use crate::outcome::Outcome;
use serde_json::Value;

/// The transition settings of the scenario files (`timing.<field>`).
const SETTINGS: [&str; 3] = ["contact_velocity_tc", "post_after_timeout", "post_blend"];

/// A value per file with an optional interval: `(value, lo, hi)`, `None` without runs.
type PerFile = Vec<Option<(f64, f64, f64)>>;
/// A statistic of some rows of the table (`None` without rows).
type Stat<'a> = dyn Fn(&[usize]) -> Option<(f64, f64, f64)> + 'a;

/// One scenario file of the comparison: its name, its settings and its rows.
struct File {
    name: String,
    /// `T_v 1 ms, waits for full contact, no blend`.
    settings: String,
    thesis: bool,
    rows: Vec<usize>,
}

/// A resolved scenario point without its name and transition settings (what must be equal for
/// the files to be the same runs).
fn rest_of(point: &Value) -> Value {
    let mut s = point.get("scenario").cloned().unwrap_or(Value::Null);
    if let Some(m) = s.as_object_mut() {
        m.remove("name");
        if let Some(t) = m.get_mut("timing").and_then(|t| t.as_object_mut()) {
            for k in SETTINGS {
                t.remove(k);
            }
        }
    }
    s
}

/// The first path at which two JSON values differ (`setup.box_mass`).
fn first_difference(a: &Value, b: &Value, path: &str) -> Option<String> {
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            let keys: std::collections::BTreeSet<&String> = x.keys().chain(y.keys()).collect();
            keys.into_iter().find_map(|k| {
                let p = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                first_difference(
                    x.get(k).unwrap_or(&Value::Null),
                    y.get(k).unwrap_or(&Value::Null),
                    &p,
                )
            })
        }
        _ if a == b => None,
        _ => Some(if path.is_empty() {
            "(the scenario)".into()
        } else {
            path.to_string()
        }),
    }
}

/// The settings of a file's point as a caption (`T_v 1 ms, waits for full contact, no blend`)
/// and whether they are the thesis's formulation.
fn describe(point: &Value) -> Option<(String, bool)> {
    let t = point.get("scenario")?.get("timing")?;
    let num = |k: &str| t.get(k).and_then(|x| x.as_f64());
    let (tc, dt, blend) = (
        num("contact_velocity_tc")?,
        num("control_period")?,
        num("post_blend")?,
    );
    let timeout = t.get("post_after_timeout")?.as_bool()?;
    let ms = |x: f64| super::data::fmt_value(x * 1e3);
    let text = format!(
        "T_v {} ms, {}, {}",
        ms(tc),
        if timeout {
            "timeout into post"
        } else {
            "waits for full contact"
        },
        if blend > 0.0 {
            format!("blend {} ms", ms(blend))
        } else {
            "no blend".into()
        }
    );
    Some((text, (tc - dt).abs() < 1e-12 && !timeout && blend == 0.0))
}

const NEEDS: &str = "needs a sweep of two or more scenario files without axes that differ only in the transition settings (timing.contact_velocity_tc, post_after_timeout, post_blend), e.g. `sweep studies/transition/`";

/// The files of the comparison, thesis's formulation first; `Err` with the reason when the
/// sweep is not one.
fn files(inp: &Inputs, table: &Frame) -> Result<Vec<File>, String> {
    let scen = table
        .str("scenario")
        .ok_or("runs.parquet has no `scenario` column")?;
    let mut names: Vec<String> = Vec::new();
    for s in &scen {
        if !names.contains(s) {
            names.push(s.clone());
        }
    }
    if names.len() < 2 {
        return Err(format!("one scenario file: {NEEDS}"));
    }
    let manifest = inp
        .manifest
        .as_ref()
        .ok_or("no manifest.json (a sweep folder)")?;
    let mut out = Vec::new();
    let mut first: Option<(String, Value)> = None;
    for name in names {
        let points = manifest_points(manifest, &name)
            .ok_or(format!("manifest.json has no points of `{name}`"))?;
        if points.len() != 1 {
            // a file with axes is a study of its own (e.g. the blend window)
            continue;
        }
        let rest = rest_of(&points[0]);
        if let Some((n0, r0)) = &first {
            if let Some(d) = first_difference(r0, &rest, "") {
                return Err(format!(
                    "`{n0}` and `{name}` differ in `{d}`, not only in the transition settings"
                ));
            }
        } else {
            first = Some((name.clone(), rest));
        }
        let (settings, thesis) =
            describe(&points[0]).ok_or(format!("manifest.json: `{name}` has no timing"))?;
        let rows = (0..scen.len()).filter(|&i| scen[i] == name).collect();
        out.push(File {
            name,
            settings,
            thesis,
            rows,
        });
    }
    if out.len() < 2 {
        return Err(NEEDS.into());
    }
    if !out.iter().any(|f| f.thesis) {
        return Err("none of the files has the thesis's transition (contact_velocity_tc = control_period, post_after_timeout = false, post_blend = 0)".into());
    }
    let n0 = out[0].rows.len();
    if let Some(f) = out.iter().find(|f| f.rows.len() != n0) {
        return Err(format!(
            "`{}` has {} runs, `{}` {}: not the same runs",
            f.name,
            f.rows.len(),
            out[0].name,
            n0
        ));
    }
    out.sort_by_key(|f| !f.thesis);
    Ok(out)
}

/// The short names of the files: their names without the prefix they share.
fn short_names(files: &[File]) -> Vec<String> {
    let first = &files[0].name;
    let common = first
        .char_indices()
        .map(|(i, _)| i)
        .chain([first.len()])
        .take_while(|&i| files.iter().all(|f| f.name.starts_with(&first[..i])))
        .last()
        .unwrap_or(0);
    let cut = first[..common].rfind('-').map_or(0, |i| i + 1);
    files.iter().map(|f| f.name[cut..].to_string()).collect()
}

/// Per variant, a value per file (`None`: no runs) drawn as a line over the files, side by
/// side, with an optional interval per file.
fn per_file_lines(variants: &[String], values: &[PerFile], ringed: bool) -> Vec<Series> {
    let nv = variants.len() as f64;
    let mut series = Vec::new();
    for (vi, v) in variants.iter().enumerate() {
        let dx = (vi as f64 - (nv - 1.0) / 2.0) * 0.08;
        let c = variant_color(v);
        let pts: Vec<(f64, (f64, f64, f64))> = values[vi]
            .iter()
            .enumerate()
            .filter_map(|(k, x)| Some((k as f64 + dx, (*x)?)))
            .collect();
        let xs: Vec<f64> = pts.iter().map(|p| p.0).collect();
        let ys: Vec<f64> = pts.iter().map(|p| p.1 .0).collect();
        series.push(Series::new(xs.clone(), ys.clone(), c).width(2));
        let s = Series::points(xs, ys, c, Marker::ALL[vi % Marker::ALL.len()]);
        series.push(if ringed { s.ringed() } else { s });
        let (mut ex, mut ey) = (Vec::new(), Vec::new());
        for (x, (_, lo, hi)) in &pts {
            if lo.is_finite() && hi.is_finite() {
                ex.extend([*x, *x, f64::NAN]);
                ey.extend([*lo, *hi, f64::NAN]);
            }
        }
        series.push(Series::new(ex, ey, c).width(2));
    }
    series
}

/// The median and the 10th and 90th percentiles of a metric over rows (× `scale`).
fn spread(m: &[f64], rows: &[usize], scale: f64) -> Option<(f64, f64, f64)> {
    let mut v: Vec<f64> = rows
        .iter()
        .map(|&i| m[i] * scale)
        .filter(|x| x.is_finite())
        .collect();
    v.sort_by(f64::total_cmp);
    let q = |p: f64| crate::math::stats::quantile(&v, p);
    Some((q(0.5)?, q(0.1)?, q(0.9)?))
}

/// Per variant and file: the lifted share (and the share lifted through the intermediate
/// timeout), and the median with the 10–90 % range of the peak torque jump and of the peak
/// post-impact position error.
pub fn transition(inp: &Inputs) -> Built {
    let st = Study::of(inp)?;
    let files = files(inp, st.table)?;
    let names = short_names(&files);
    let variants = order_variants(st.variant.clone());
    let rows_of = |f: &File, v: &str| -> Vec<usize> {
        f.rows
            .iter()
            .copied()
            .filter(|&i| st.variant[i] == v)
            .collect()
    };
    let share = |rows: &[usize], pick: &dyn Fn(usize) -> bool| -> Option<(f64, f64, f64)> {
        (!rows.is_empty()).then(|| {
            (
                100.0 * rows.iter().filter(|&&i| pick(i)).count() as f64 / rows.len() as f64,
                f64::NAN,
                f64::NAN,
            )
        })
    };
    let lifted = |i: usize| st.outcomes[i] == Some(Outcome::Lifted);
    let via = |i: usize| lifted(i) && st.via_timeout[i];
    let table = |f: &Stat| -> Vec<PerFile> {
        variants
            .iter()
            .map(|v| files.iter().map(|fl| f(&rows_of(fl, v))).collect())
            .collect()
    };
    let mut rate = per_file_lines(&variants, &table(&|r| share(r, &lifted)), false);
    let mut timeouts = table(&|r| share(r, &via));
    // only the variants that lift through the timeout in some file
    for row in timeouts.iter_mut() {
        if !row.iter().flatten().any(|x| x.0 > 0.0) {
            row.iter_mut().for_each(|x| *x = None);
        }
    }
    if timeouts.iter().flatten().any(|x| x.is_some()) {
        rate.extend(
            per_file_lines(&variants, &timeouts, true)
                .into_iter()
                .map(|s| s.dashed()),
        );
    }
    let mut panels = vec![Panel::lines("runs lifted", "", "lifted (%)", rate)
        .y_range(-3.0, 103.0)
        .x_ticks(names.clone())];
    for (col, caption, y_label, scale) in [
        (
            "peak_tau_jump",
            "peak torque jump: median, 10–90 %",
            "N m",
            1.0,
        ),
        (
            "peak_pos_err_post",
            "peak post-impact error: median, 10–90 %",
            "mm",
            1e3,
        ),
    ] {
        let Some(m) = st.table.f64(col) else { continue };
        let series = per_file_lines(&variants, &table(&|r| spread(&m, r, scale)), false);
        panels.push(
            Panel::lines(caption, "", y_label, series)
                .log_y()
                .x_ticks(names.clone()),
        );
    }
    let mut legend = variant_markers(&variants);
    legend.push(LegendEntry::timeout(
        "ringed, dashed: lifted after entering the post-impact mode at the intermediate timeout",
        GREY,
        false,
    ));
    let mut parts: Vec<String> = files
        .iter()
        .zip(&names)
        .map(|(f, n)| format!("{n}: {}", f.settings))
        .collect();
    parts.push(format!(
        "the same {} runs per file (one scenario but the transition settings)",
        files[0].rows.len()
    ));
    let n = panels.len();
    Ok(vec![Figure::of(FigureKind::Transition, panels, (1, n))
        .legend(legend)
        .subtitle(&parts.join(" · "))])
}
