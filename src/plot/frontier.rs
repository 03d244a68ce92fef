//! `frontier`: the frontier value of a `[frontier]` sweep per variant against a second axis
//! (top row: median and 10–90 % over the seeds, one panel per value of the remaining axes,
//! never pooled) and the paired difference variant − baseline (bottom row: median over the
//! seeds' pairs, seeded bootstrap 95 %). One figure per scenario file (its folder, see
//! [`super::files`]). Searches whose criterion still holds at the end of the range count at
//! the end, those that fail at the start at the start (bounds: the caption counts them).

use super::canvas::{Built, Figure, Panel, Series};
use super::catalog::FigureKind;
use super::data::{axis_columns, axis_label, axis_short, distinct, fmt_value, Frame, Inputs};
use super::palette::{variant_color, variant_marker, variant_markers, GREY};
use super::select::order_variants;
use crate::math::stats::quantile;
use crate::sweep::compare::{bootstrap_median_ci, median};
use std::collections::BTreeMap;

/// Bootstrap resamples of the paired intervals (as `compare`).
const RESAMPLES: usize = 2000;

/// One finished search of the runs table.
struct Search {
    /// The panel: the values of the remaining axes (the scenario's name when there are none).
    facet: String,
    x: f64,
    /// The pairing key without the variant (scenario, axes, config, seed index).
    pair: String,
    variant: String,
    value: f64,
    censored: bool,
    /// The end of the range the search went towards (`high` or `low`).
    end: f64,
}

/// The value of a search and whether it is a bound, from its status (None: not finished).
fn value_of(
    status: &str,
    smallest: bool,
    (value, low, high): (f64, f64, f64),
) -> Option<(f64, bool)> {
    match status {
        "bracketed" => Some((value, false)),
        "holds_at_end" => Some((value, true)),
        // the frontier lies before the start of the range
        "fails_at_start" if smallest => Some((high, true)),
        "fails_at_start" => Some((low, true)),
        _ => None,
    }
}

/// The finished searches of the table, over `x_axis`, faceted by the `rest` axes.
fn rows(t: &Frame, x_axis: &str, rest: &[String]) -> Result<Vec<Search>, String> {
    let need = |c: &str| t.f64(c).ok_or(format!("runs.parquet has no `{c}` column"));
    let strs = |c: &str| t.str(c).ok_or(format!("runs.parquet has no `{c}` column"));
    let (status, scenario, variant) = (
        strs("frontier_status")?,
        strs("scenario")?,
        strs("variant")?,
    );
    let (config, seek) = (strs("config")?, strs("frontier_seek")?);
    let (value, low, high) = (
        need("frontier_value")?,
        need("frontier_low")?,
        need("frontier_high")?,
    );
    let (seed, x) = (need("seed_index")?, need(x_axis)?);
    let others: Vec<Vec<f64>> = rest.iter().map(|c| need(c)).collect::<Result<_, _>>()?;
    let mut out = Vec::new();
    for i in 0..t.height() {
        let smallest = seek[i] == "smallest";
        let Some((v, censored)) = value_of(&status[i], smallest, (value[i], low[i], high[i]))
        else {
            continue;
        };
        let facet_vals: Vec<String> = rest
            .iter()
            .zip(&others)
            .map(|(c, col)| format!("{} = {}", axis_short(c), fmt_value(col[i])))
            .collect();
        let facet = if facet_vals.is_empty() {
            scenario[i].clone()
        } else {
            facet_vals.join(", ")
        };
        let xi = fmt_value(x[i]);
        out.push(Search {
            pair: format!("{}|{facet}|{xi}|{}|{}", scenario[i], config[i], seed[i]),
            facet,
            x: x[i],
            variant: variant[i].clone(),
            value: v,
            censored,
            end: if smallest { low[i] } else { high[i] },
        });
    }
    Ok(out)
}

/// The frontier figure of a frontier sweep's searches (or why not).
pub fn frontier(inp: &Inputs, x_axis: Option<&str>, baseline: &str) -> Built {
    let t = inp.table.as_ref().ok_or("no runs.parquet")?;
    let axis_name = t
        .str("frontier_axis")
        .and_then(|a| a.into_iter().find(|s| !s.is_empty()))
        .ok_or("no frontier searches (a sweep of a `[frontier]` file is needed)")?;
    // the search's own axis (if the table holds it: the frontier values) is not a facet
    let varying: Vec<String> = axis_columns(t)
        .into_iter()
        .filter(|c| *c != axis_name && t.f64(c).is_some_and(|v| distinct(&v).len() > 1))
        .collect();
    let x = match x_axis {
        Some(a) => a.to_string(),
        None => varying
            .first()
            .cloned()
            .ok_or("the searches vary no second axis (needs a sweep axis besides the search)")?,
    };
    let rest: Vec<String> = varying.iter().filter(|c| **c != x).cloned().collect();
    let searches = rows(t, &x, &rest)?;
    if searches.is_empty() {
        return Err("no finished searches".into());
    }
    Ok(vec![figure(&searches, &x, &axis_name, baseline)])
}

/// Where each variant's points sit around an x value (side by side, not overlapping).
struct Dodge {
    span: f64,
    n_x: usize,
    n_v: usize,
}

impl Dodge {
    fn at(&self, x: f64, k: usize) -> f64 {
        let nv = self.n_v as f64;
        x + (k as f64 - (nv - 1.0) / 2.0) * self.span / (self.n_x as f64 * 4.0 * nv).max(1.0)
    }
}

/// The top panel of one facet: median and 10–90 % per variant and x, the end of the range.
fn value_panel(
    of: &[&Search],
    variants: &[String],
    xs: &[f64],
    d: &Dodge,
    labels: (&str, &str),
    facet: &str,
) -> Panel {
    let mut series = Vec::new();
    for (k, v) in variants.iter().enumerate() {
        let c = variant_color(v);
        let (mut mx, mut my) = (Vec::new(), Vec::new());
        for &xv in xs {
            let mut vals: Vec<f64> = of
                .iter()
                .filter(|s| s.x == xv && s.variant == *v)
                .map(|s| s.value)
                .collect();
            vals.sort_by(f64::total_cmp);
            let (Some(p10), Some(p50), Some(p90)) = (
                quantile(&vals, 0.1),
                quantile(&vals, 0.5),
                quantile(&vals, 0.9),
            ) else {
                continue;
            };
            let xk = d.at(xv, k);
            series.push(Series::new(vec![xk, xk], vec![p10, p90], c).width(3));
            mx.push(xk);
            my.push(p50);
        }
        series.push(Series::new(mx.clone(), my.clone(), c));
        series.push(Series::points(mx, my, c, variant_marker(v)));
    }
    // the end of the range: a search that reached it is not bracketed (a bound)
    let end = of.iter().map(|s| s.end).fold(f64::NAN, f64::max);
    if end.is_finite() {
        let (a, b) = (xs[0] - d.span * 0.05, xs[xs.len() - 1] + d.span * 0.05);
        series.push(Series::hline(a, b, end, GREY).dashed().width(1));
    }
    Panel::lines(facet, labels.0, &format!("frontier {}", labels.1), series)
}

/// The bottom panel of one facet: the paired differences to the baseline per variant and x.
fn diff_panel(
    of: &[&Search],
    variants: &[String],
    xs: &[f64],
    d: &Dodge,
    labels: (&str, &str),
    facet: &str,
    baseline: &str,
) -> Panel {
    let mut series = Vec::new();
    let mut drawn = false;
    for (k, v) in variants.iter().enumerate().filter(|(_, v)| *v != baseline) {
        let c = variant_color(v);
        let (mut mx, mut my) = (Vec::new(), Vec::new());
        for &xv in xs {
            let base: BTreeMap<&str, f64> = of
                .iter()
                .filter(|s| s.x == xv && s.variant == baseline)
                .map(|s| (s.pair.as_str(), s.value))
                .collect();
            let diffs: Vec<f64> = of
                .iter()
                .filter(|s| s.x == xv && s.variant == *v)
                .filter_map(|s| Some(s.value - base.get(s.pair.as_str())?))
                .collect();
            let (Some(m), Some((lo, hi))) =
                (median(&diffs), bootstrap_median_ci(&diffs, RESAMPLES, 29))
            else {
                continue;
            };
            let xk = d.at(xv, k);
            drawn = true;
            series.push(Series::new(vec![xk, xk], vec![lo, hi], c).width(3));
            mx.push(xk);
            my.push(m);
        }
        series.push(Series::points(mx, my, c, variant_marker(v)));
    }
    if drawn {
        // the zero line over the top row's x extent (the panels line up)
        let (a, b) = (xs[0] - d.span * 0.05, xs[xs.len() - 1] + d.span * 0.05);
        series.push(Series::hline(a, b, 0.0, GREY).dashed().width(1));
    }
    let caption = format!("difference to {baseline}: {facet}");
    Panel::lines(
        &caption,
        labels.0,
        &format!("Δ frontier {}", labels.1),
        series,
    )
}

/// The frontier figure of one scenario file's searches.
fn figure(searches: &[Search], x: &str, axis_name: &str, baseline: &str) -> Figure {
    let mut facets: Vec<&str> = Vec::new();
    for s in searches {
        if !facets.contains(&s.facet.as_str()) {
            facets.push(&s.facet);
        }
    }
    let xs = distinct(&searches.iter().map(|s| s.x).collect::<Vec<_>>());
    let variants = order_variants(searches.iter().map(|s| s.variant.clone()).collect());
    let d = Dodge {
        span: xs[xs.len() - 1] - xs[0],
        n_x: xs.len(),
        n_v: variants.len(),
    };
    let (x_label, y_label) = (axis_label(x), axis_label(axis_name));
    let labels = (x_label.as_str(), y_label.as_str());
    let has_baseline = variants.len() > 1 && variants.iter().any(|v| v == baseline);
    let (mut top, mut bottom) = (Vec::new(), Vec::new());
    for facet in &facets {
        let of: Vec<&Search> = searches.iter().filter(|s| s.facet == *facet).collect();
        top.push(value_panel(&of, &variants, &xs, &d, labels, facet));
        if has_baseline {
            bottom.push(diff_panel(&of, &variants, &xs, &d, labels, facet, baseline));
        }
    }
    let censored = searches.iter().filter(|s| s.censored).count();
    let (n, rows) = (top.len(), if bottom.is_empty() { 1 } else { 2 });
    let mut panels = top;
    panels.extend(bottom);
    let below = if has_baseline {
        "; below: paired, bootstrap 95 %"
    } else {
        ""
    };
    Figure::of(FigureKind::Frontier, panels, (rows, n))
        .legend(variant_markers(&variants))
        .subtitle(&format!(
            "median, 10–90 % over seeds; dashed: end of the range ({censored}/{} searches unbracketed: bounds){below}",
            searches.len()
        ))
}
