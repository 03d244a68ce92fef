//! The sweep summaries per variant: outcome counts and box plots of a metric, one panel per
//! axis value for a study with one axis; the runs through the intermediate timeout hatched
//! (bars) or ringed (dots), failures drawn over the successes.

use super::canvas::{BarLayer, Built, Content, Figure, LegendEntry, Panel};
use super::catalog::FigureKind;
use super::data::{torque_limits, Inputs};
use super::palette::{outcome_color, outcome_legend, outcome_rgb, variant_color, TIMEOUT_RING};
use super::select::Study;
use crate::outcome::Outcome;

/// The panel grid of `n` facets.
pub fn facet_grid(n: usize) -> (usize, usize) {
    match n {
        0..=3 => (1, n.max(1)),
        4 => (2, 2),
        _ => (2, n.div_ceil(2)),
    }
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
/// layers and legend in [`Outcome::ALL`] order (successes at the bottom); lifted runs through
/// the intermediate timeout a hatched layer of their own above the other lifted runs.
pub fn sweep_outcomes(inp: &Inputs) -> Built {
    let st = Study::of(inp)?;
    let raw = st
        .table
        .str("outcome")
        .ok_or("runs.parquet has no `outcome` column")?;
    let outcomes = parse_outcomes(&raw)?;
    let present: Vec<Outcome> = Outcome::ALL
        .into_iter()
        .filter(|o| outcomes.contains(o))
        .collect();
    let any_timeout = (0..outcomes.len()).any(|i| st.via_timeout[i]);
    let mut panels = Vec::new();
    for (caption, rows) in st.panels() {
        let count = |var: &String, o: Outcome, via: Option<bool>| {
            rows.iter()
                .filter(|&&i| &st.variant[i] == var && outcomes[i] == o)
                .filter(|&&i| via.is_none_or(|v| st.via_timeout[i] == v))
                .count() as f64
        };
        let mut layers = Vec::new();
        for &o in &present {
            let split = o == Outcome::Lifted && any_timeout;
            let layer = |via: Option<bool>, hatched| BarLayer {
                color: outcome_color(o),
                counts: st.variants.iter().map(|v| count(v, o, via)).collect(),
                hatched,
            };
            if split {
                layers.push(layer(Some(false), false));
                layers.push(layer(Some(true), true));
            } else {
                layers.push(layer(None, false));
            }
        }
        let content = Content::Bars {
            categories: st.variants.clone(),
            layers,
        };
        panels.push(Panel::with_content(&caption, "variant", "runs", content));
    }
    let mut legend: Vec<LegendEntry> = present
        .iter()
        .map(|&o| LegendEntry::filled(o.as_str(), outcome_color(o)))
        .collect();
    if any_timeout {
        legend.push(LegendEntry::timeout(
            "lifted, post-impact mode entered at the intermediate timeout",
            outcome_color(Outcome::Lifted),
            true,
        ));
    }
    let kind = FigureKind::SweepOutcomes;
    let title = format!("{} ({} runs)", kind.title(), st.table.height());
    let all: Vec<usize> = (0..outcomes.len()).collect();
    let mut parts = vec![st.scenarios()];
    parts.extend(non_empty(st.axes_note()));
    parts.extend(st.timeout_note(&all));
    parts.push("stacked in the order of the legend (successes at the bottom)".into());
    let n = panels.len();
    Ok(vec![Figure::new(
        kind.name(),
        &title,
        panels,
        facet_grid(n),
    )
    .legend(legend)
    .subtitle(&parts.join(" · "))])
}

fn non_empty(s: String) -> Option<String> {
    (!s.is_empty()).then_some(s)
}

/// Peak post-impact position error per variant (log axis; the ante-impact peak is the
/// starting error, not drawn).
pub fn sweep_peak_pos_err(inp: &Inputs) -> Built {
    sweep_metric(
        inp,
        FigureKind::SweepPeakPosErr,
        "peak_pos_err_post",
        "peak post-impact position error (mm)",
        1e3,
    )
}

/// The finite values of a metric (times `scale`) of some rows, per variant: values, dot colours
/// (outcomes), rings (timeouts), failures last (drawn on top); and per variant the outcomes of
/// the rows without a value.
struct Samples {
    values: Vec<Vec<f64>>,
    colors: Vec<Vec<plotters::style::RGBColor>>,
    rings: Vec<Vec<bool>>,
    dropped: Vec<Vec<Option<Outcome>>>,
}

fn samples(st: &Study, m: &[f64], scale: f64, rows: &[usize]) -> Samples {
    let mut out = Samples {
        values: Vec::new(),
        colors: Vec::new(),
        rings: Vec::new(),
        dropped: Vec::new(),
    };
    for var in &st.variants {
        let (mut with, without): (Vec<usize>, Vec<usize>) = rows
            .iter()
            .copied()
            .filter(|&i| &st.variant[i] == var)
            .partition(|&i| m[i].is_finite());
        with.sort_by_key(|&i| st.failed(i));
        out.values
            .push(with.iter().map(|&i| m[i] * scale).collect());
        out.colors
            .push(with.iter().map(|&i| outcome_rgb(st.outcomes[i])).collect());
        out.rings
            .push(with.iter().map(|&i| st.via_timeout[i]).collect());
        out.dropped
            .push(without.iter().map(|&i| st.outcomes[i]).collect());
    }
    out
}

/// A box-plot panel of per-variant samples (boxes in the variant's colour, dots in their
/// outcome colours), leaving out the variants without any value.
fn boxes(st: &Study, caption: &str, y_label: &str, s: &Samples) -> Panel {
    let keep: Vec<usize> = (0..st.variants.len())
        .filter(|&i| !s.values[i].is_empty())
        .collect();
    let content = Content::Boxes {
        categories: keep.iter().map(|&i| st.variants[i].clone()).collect(),
        samples: keep.iter().map(|&i| s.values[i].clone()).collect(),
        colors: keep
            .iter()
            .map(|&i| variant_color(&st.variants[i]))
            .collect(),
        sample_colors: keep.iter().map(|&i| s.colors[i].clone()).collect(),
        sample_rings: keep.iter().map(|&i| s.rings[i].clone()).collect(),
        ceiling: None,
    };
    Panel::with_content(caption, "variant", y_label, content)
}

/// The caption parts naming the runs left out of a panel (by variant and outcome) and the
/// variants without any value (`what_none`).
fn dropped_note(st: &Study, s: &Samples, metric: &str, what_none: &str) -> Vec<String> {
    let mut parts = Vec::new();
    let none: Vec<&str> = (0..st.variants.len())
        .filter(|&i| s.values[i].is_empty())
        .map(|i| st.variants[i].as_str())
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
            st.variants[i],
            if d.len() == 1 { "" } else { "s" },
            names.join(", ")
        ));
    }
    parts
}

/// One metric (times `scale`) per variant as box plots on a log axis, dots in their outcome
/// colours, the runs through the intermediate timeout ringed; one panel per axis value of a
/// one-axis study; `peak_tau_jump` with its ceiling (a full swing between the limits).
pub fn sweep_metric(
    inp: &Inputs,
    kind: FigureKind,
    metric: &str,
    y_label: &str,
    scale: f64,
) -> Built {
    let st = Study::of(inp)?;
    if st.variants.len() < 2 && st.facet().is_none() {
        return Err(format!(
            "one variant ({}) and no axis to facet by: a per-variant comparison needs two",
            st.variants.join(", ")
        ));
    }
    let m = st
        .table
        .f64(metric)
        .filter(|v| v.iter().any(|x| x.is_finite()))
        .ok_or(format!("runs.parquet has no values of `{metric}`"))?;
    let what_none = if metric == "intermediate_duration" {
        "no intermediate mode"
    } else {
        "no values"
    };
    let ceiling = (metric == "peak_tau_jump").then(|| {
        let max = torque_limits().into_iter().fold(0.0, f64::max);
        (2.0 * max * scale, format!("ceiling 2 × {max:.0} N m"))
    });
    let mut panels = Vec::new();
    let mut notes = Vec::new();
    let mut drawn = Vec::new();
    let mut rings = false;
    for (caption, rows) in st.panels() {
        let s = samples(&st, &m, scale, &rows);
        if s.values.iter().all(|v| v.is_empty()) {
            notes.push(format!("{caption}: no values"));
            continue;
        }
        drawn.extend(
            rows.iter()
                .filter(|&&i| m[i].is_finite())
                .map(|&i| st.outcomes[i]),
        );
        rings |= s.rings.iter().flatten().any(|r| *r);
        for n in dropped_note(&st, &s, metric, what_none) {
            notes.push(if caption.is_empty() {
                n
            } else {
                format!("{caption}: {n}")
            });
        }
        let mut p = boxes(&st, &caption, y_label, &s).log_y();
        if let Content::Boxes { ceiling: c, .. } = &mut p.content {
            *c = ceiling.clone();
        }
        panels.push(p);
    }
    share_y(&mut panels);
    let mut legend = outcome_legend(&drawn);
    if rings {
        legend.push(LegendEntry::timeout(
            "ring: post-impact mode entered at the intermediate timeout",
            TIMEOUT_RING,
            false,
        ));
    }
    if ceiling.is_some() {
        legend.push(LegendEntry::dashed(
            "largest possible jump (full swing between the limits)",
            plotters::style::RGBColor(150, 0, 0),
        ));
    }
    let all: Vec<usize> = (0..st.table.height()).collect();
    let mut parts = vec![format!("{} · {} runs", st.scenarios(), st.table.height())];
    parts.extend(non_empty(st.axes_note()));
    parts.extend(st.timeout_note(&all));
    parts.extend(notes);
    let n = panels.len();
    Ok(vec![Figure::of(kind, panels, facet_grid(n))
        .legend(legend)
        .subtitle(&parts.join(" · "))])
}

/// One y range for the box panels of a figure (positive values only on a log axis), so facets
/// compare by eye.
pub fn share_y(panels: &mut [Panel]) {
    if panels.len() < 2 {
        return;
    }
    let mut r = (f64::INFINITY, f64::NEG_INFINITY);
    for p in panels.iter() {
        let Content::Boxes {
            samples, ceiling, ..
        } = &p.content
        else {
            continue;
        };
        let vals = samples
            .iter()
            .flatten()
            .copied()
            .chain(ceiling.iter().map(|c| c.0));
        for v in vals.filter(|v| v.is_finite() && (!p.log_y || *v > 0.0)) {
            r = (r.0.min(v), r.1.max(v));
        }
    }
    if r.0 < r.1 {
        let w = r.1 - r.0;
        for p in panels.iter_mut() {
            p.y_range = Some(if p.log_y {
                (r.0 / 1.3, r.1 * 1.3)
            } else {
                (r.0 - 0.06 * w, r.1 + 0.06 * w)
            });
        }
    }
}
