//! `frontier`: the frontier value of a `[frontier]` sweep per variant against a second axis
//! (top row: median and 10–90 % over the seeds; one panel per value of the remaining axes,
//! never pooled; one figure per scenario file: `frontier.png` for a sweep of one file,
//! `frontier_<scenario>.png` for each of several), and the paired frontier difference variant − baseline
//! (bottom row: median over the seeds' pairs with a seeded bootstrap 95 % interval). Searches
//! whose criterion still holds at the end of the range count at the end (a bound: the caption
//! says how many); those that fail at the start count at the start.

use super::data::{axis_columns, fmt_value, Frame, Inputs};
use super::figure::{Figure, LegendEntry, Marker, Panel, Series};
use crate::sweep::compare::{bootstrap_median_ci, median, quantile};
use plotters::style::RGBColor;
use std::collections::BTreeMap;

/// A variant's colour (its place among the sweep's variants).
pub(super) fn variant_color(_variant: &str, index: usize) -> RGBColor {
    super::figure::palette(index)
}

/// The variants of a runs table in the order they first appear.
pub(super) fn variants_in_order(variant: &[String]) -> Vec<String> {
    let mut v: Vec<String> = Vec::new();
    for n in variant {
        if !v.contains(n) {
            v.push(n.clone());
        }
    }
    v
}

/// Bootstrap resamples of the paired intervals (as `compare`).
const RESAMPLES: usize = 2000;

/// One search row of the table.
struct Search {
    scenario: String,
    /// The panel: the values of the remaining axes (the scenario's name when there are none).
    facet: String,
    x: f64,
    /// The pairing key without the variant (scenario, axes, config, seed index).
    pair: String,
    variant: String,
    value: f64,
    censored: bool,
    /// The end of the range the search reached when it was not bracketed (`high` or `low`).
    end: f64,
}

fn rows(t: &Frame, x_axis: &str, rest: &[String]) -> Result<Vec<Search>, String> {
    let need = |c: &str| t.f64(c).ok_or(format!("runs.parquet has no `{c}` column"));
    let strs = |c: &str| t.str(c).ok_or(format!("runs.parquet has no `{c}` column"));
    let (status, scenario, variant) = (
        strs("frontier_status")?,
        strs("scenario")?,
        strs("variant")?,
    );
    let config = strs("config")?;
    let (value, low, high) = (
        need("frontier_value")?,
        need("frontier_low")?,
        need("frontier_high")?,
    );
    let seek = strs("frontier_seek")?;
    let seed = need("seed_index")?;
    let x = need(x_axis)?;
    let others: Vec<Vec<f64>> = rest.iter().map(|c| need(c)).collect::<Result<_, _>>()?;
    let mut out = Vec::new();
    for i in 0..t.height() {
        let end = if seek[i] == "smallest" {
            low[i]
        } else {
            high[i]
        };
        let (v, censored) = match status[i].as_str() {
            "bracketed" => (value[i], false),
            "holds_at_end" => (value[i], true),
            // the frontier lies before the start of the range
            "fails_at_start" if seek[i] == "smallest" => (high[i], true),
            "fails_at_start" => (low[i], true),
            _ => continue,
        };
        let facet_vals: Vec<String> = rest
            .iter()
            .zip(&others)
            .map(|(c, col)| format!("{} = {}", short(c), fmt_value(col[i])))
            .collect();
        let facet = if facet_vals.is_empty() {
            scenario[i].clone()
        } else {
            facet_vals.join(", ")
        };
        out.push(Search {
            pair: format!(
                "{}|{facet}|{}|{}|{}",
                scenario[i],
                fmt_value(x[i]),
                config[i],
                seed[i]
            ),
            scenario: scenario[i].clone(),
            facet,
            x: x[i],
            variant: variant[i].clone(),
            value: v,
            censored,
            end,
        });
    }
    Ok(out)
}

/// The field name without its section (`perturbations.box_offset_y` → `box_offset_y`).
fn short(path: &str) -> &str {
    path.rsplit('.').next().unwrap_or(path)
}

/// The frontier figures of a frontier sweep, one per scenario file (or why not).
pub fn frontier(inp: &Inputs, x_axis: Option<&str>, baseline: &str) -> Result<Vec<Figure>, String> {
    let t = inp.table.as_ref().ok_or("no runs.parquet")?;
    let axis_name = t
        .str("frontier_axis")
        .and_then(|a| a.into_iter().find(|s| !s.is_empty()))
        .ok_or("no frontier searches (a sweep of a `[frontier]` file is needed)")?;
    let varying: Vec<String> = axis_columns(t)
        .into_iter()
        .filter(|c| {
            t.f64(c).is_some_and(|v| {
                let mut d: Vec<f64> = v.into_iter().filter(|x| x.is_finite()).collect();
                d.sort_by(f64::total_cmp);
                d.dedup();
                d.len() > 1
            })
        })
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
    let variants = variants_in_order(
        &searches
            .iter()
            .map(|s| s.variant.clone())
            .collect::<Vec<_>>(),
    );
    let scenarios = variants_in_order(
        &searches
            .iter()
            .map(|s| s.scenario.clone())
            .collect::<Vec<_>>(),
    );
    let one = scenarios.len() == 1;
    Ok(scenarios
        .iter()
        .map(|sc| {
            let of: Vec<&Search> = searches.iter().filter(|s| s.scenario == *sc).collect();
            let mut f = figure(&of, &variants, &x, &axis_name, baseline);
            if !one {
                f.name = format!("frontier_{sc}");
                f.subtitle = format!("{sc}; {}", f.subtitle);
            }
            f
        })
        .collect())
}

/// The frontier figure of one scenario file's searches.
fn figure(
    searches: &[&Search],
    variants: &[String],
    x: &str,
    axis_name: &str,
    baseline: &str,
) -> Figure {
    let mut facets: Vec<String> = Vec::new();
    for s in searches {
        if !facets.contains(&s.facet) {
            facets.push(s.facet.clone());
        }
    }
    let mut xs: Vec<f64> = searches.iter().map(|s| s.x).collect();
    xs.sort_by(f64::total_cmp);
    xs.dedup();
    let span = xs.last().unwrap() - xs[0];
    let nv = variants.len() as f64;
    // variants side by side around each x
    let shift =
        |k: usize| (k as f64 - (nv - 1.0) / 2.0) * span / (xs.len() as f64 * 4.0 * nv).max(1.0);
    let censored = searches.iter().filter(|s| s.censored).count();
    let variants: Vec<String> = variants
        .iter()
        .filter(|v| searches.iter().any(|s| s.variant == **v))
        .cloned()
        .collect();
    let mut top = Vec::new();
    let mut bottom = Vec::new();
    let has_baseline = variants.iter().any(|v| v == baseline);
    for facet in &facets {
        let in_facet: Vec<&Search> = searches
            .iter()
            .copied()
            .filter(|s| s.facet == *facet)
            .collect();
        let mut series = Vec::new();
        for (k, v) in variants.iter().enumerate() {
            let c = variant_color(v, k);
            let mut med = (Vec::new(), Vec::new());
            for &xv in &xs {
                let mut vals: Vec<f64> = in_facet
                    .iter()
                    .filter(|s| s.x == xv && s.variant == *v)
                    .map(|s| s.value)
                    .collect();
                if vals.is_empty() {
                    continue;
                }
                vals.sort_by(f64::total_cmp);
                let xk = xv + shift(k);
                let (p10, p90) = (quantile(&vals, 0.1).unwrap(), quantile(&vals, 0.9).unwrap());
                series.push(Series::new(vec![xk, xk], vec![p10, p90], c).width(3));
                med.0.push(xk);
                med.1.push(quantile(&vals, 0.5).unwrap());
            }
            series.push(Series::new(med.0.clone(), med.1.clone(), c));
            series.push(Series::points(
                med.0,
                med.1,
                c,
                Marker::ALL[k % Marker::ALL.len()],
            ));
        }
        // the end of the range: a search that reached it is not bracketed (a bound)
        let end = in_facet.iter().map(|s| s.end).fold(f64::NAN, f64::max);
        if end.is_finite() {
            series.push(
                Series::hline(
                    xs[0] - span * 0.05,
                    xs[xs.len() - 1] + span * 0.05,
                    end,
                    RGBColor(120, 120, 120),
                )
                .dashed()
                .width(1),
            );
        }
        top.push(Panel::lines(
            facet,
            short(&x),
            &format!("frontier {}", short(&axis_name)),
            series,
        ));
        if !has_baseline {
            continue;
        }
        let mut diff_series = Vec::new();
        let mut lo_x = f64::INFINITY;
        let mut hi_x = f64::NEG_INFINITY;
        for (k, v) in variants.iter().enumerate().filter(|(_, v)| **v != baseline) {
            let c = variant_color(v, k);
            let mut med = (Vec::new(), Vec::new());
            for &xv in &xs {
                let base: BTreeMap<&str, f64> = in_facet
                    .iter()
                    .filter(|s| s.x == xv && s.variant == baseline)
                    .map(|s| (s.pair.as_str(), s.value))
                    .collect();
                let d: Vec<f64> = in_facet
                    .iter()
                    .filter(|s| s.x == xv && s.variant == *v)
                    .filter_map(|s| Some(s.value - base.get(s.pair.as_str())?))
                    .collect();
                let (Some(m), Some((lo, hi))) =
                    (median(&d), bootstrap_median_ci(&d, RESAMPLES, 29))
                else {
                    continue;
                };
                let xk = xv + shift(k);
                lo_x = lo_x.min(xk);
                hi_x = hi_x.max(xk);
                diff_series.push(Series::new(vec![xk, xk], vec![lo, hi], c).width(3));
                med.0.push(xk);
                med.1.push(m);
            }
            diff_series.push(Series::points(
                med.0,
                med.1,
                c,
                Marker::ALL[k % Marker::ALL.len()],
            ));
        }
        if lo_x.is_finite() {
            diff_series.push(
                Series::hline(lo_x, hi_x, 0.0, RGBColor(90, 90, 90))
                    .dashed()
                    .width(1),
            );
        }
        bottom.push(Panel::lines(
            &format!("difference to {baseline}: {facet}"),
            short(&x),
            &format!("Δ frontier {}", short(&axis_name)),
            diff_series,
        ));
    }
    let n = top.len();
    let rows = if bottom.is_empty() { 1 } else { 2 };
    let mut panels = top;
    panels.extend(bottom);
    let legend = variants
        .iter()
        .enumerate()
        .map(|(k, v)| {
            LegendEntry::marker(v, variant_color(v, k), Marker::ALL[k % Marker::ALL.len()])
        })
        .collect();
    let kind = super::catalog::FigureKind::Frontier;
    Figure::of(kind, panels, (rows, n))
        .legend(legend)
        .subtitle(&format!(
            "median, 10–90 % over seeds; dashed: end of the range ({censored}/{} searches); below: paired, bootstrap 95 %",
            searches.len()
        ))
}
