//! Paired differences of the variants to a baseline variant, with `compare`'s bootstrap
//! intervals.

use super::canvas::{Built, Content, Figure, LegendEntry, Panel};
use super::catalog::FigureKind;
use super::data::{outcomes, Inputs};
use super::palette::{outcome_legend, outcome_rgb, BLACK_};
use super::select::order_variants;
use crate::outcome::Outcome;
use crate::sweep::compare::{self, CompareOptions};
use plotters::style::RGBColor;

/// The metrics of `paired_difference`: (column, label, unit, scale).
const PAIRED_METRICS: [(&str, &str, &str, f64); 3] = [
    ("peak_tau_jump", "peak torque jump", "N m", 1.0),
    (
        "peak_pos_err_post",
        "peak post-impact position error",
        "mm",
        1e3,
    ),
    ("final_box_pos_err", "final box position error", "mm", 1e3),
];

/// Per run pair (same scenario, axis point, configuration and seed), the difference of a
/// metric between each variant and the baseline variant, with `compare`'s median and bootstrap
/// 95 % interval; dots coloured by the variant run's outcome.
pub fn paired_difference(inp: &Inputs) -> Built {
    let table = inp.table.as_ref().ok_or("no runs.parquet")?;
    let variant = table
        .str("variant")
        .ok_or("runs.parquet has no `variant` column")?;
    let variants = order_variants(variant.clone());
    let baseline = if variants.iter().any(|v| v == compare::DEFAULT_BASELINE) {
        compare::DEFAULT_BASELINE.to_string()
    } else {
        variants.first().cloned().ok_or("runs.parquet is empty")?
    };
    let others: Vec<String> = variants
        .iter()
        .filter(|v| **v != baseline)
        .cloned()
        .collect();
    if others.is_empty() {
        return Err(format!("only one variant ({baseline}): nothing to pair"));
    }
    let opts = CompareOptions {
        baseline: baseline.clone(),
        ..CompareOptions::default()
    };
    let cmp = compare::compare_frame(table.df(), &opts).map_err(|e| format!("{e:#}"))?;
    let partner =
        compare::baseline_partners(table.df(), &baseline).map_err(|e| format!("{e:#}"))?;
    let outc = outcomes(table);
    let success =
        |o: Option<Outcome>| o.is_some_and(|o| o.class() == crate::outcome::OutcomeClass::Success);
    let mut panels = Vec::new();
    let mut n_pairs = 0;
    let mut drawn: Vec<Option<Outcome>> = Vec::new();
    let mut any_ring = false;
    for (m, label, unit, scale) in PAIRED_METRICS {
        let Some(vals) = table.f64(m) else { continue };
        let mut samples = Vec::new();
        let mut colors = Vec::new();
        let mut intervals = Vec::new();
        let mut rings = Vec::new();
        let mut dropped = 0;
        for v in &others {
            let mut s = Vec::new();
            let mut c = Vec::new();
            let mut ring = Vec::new();
            for i in (0..vals.len()).filter(|&i| &variant[i] == v) {
                let d = partner[i]
                    .map(|j| vals[i] - vals[j])
                    .filter(|d| d.is_finite());
                match d {
                    Some(d) => {
                        s.push(d * scale);
                        c.push(outcome_rgb(outc[i]));
                        drawn.push(outc[i]);
                        let failed = partner[i].is_some_and(|j| !success(outc[j]));
                        any_ring |= failed;
                        ring.push(failed);
                    }
                    None => dropped += 1,
                }
            }
            n_pairs = n_pairs.max(s.len());
            samples.push(s);
            colors.push(c);
            rings.push(ring);
            let diff = cmp
                .variants
                .iter()
                .find(|x| &x.variant == v)
                .and_then(|x| x.metrics.iter().find(|s| s.metric == m))
                .and_then(|s| s.diff);
            intervals.push(diff.map(|d| (d.median * scale, d.lo * scale, d.hi * scale)));
        }
        if samples.iter().all(|s| s.is_empty()) {
            continue;
        }
        let caption = if dropped > 0 {
            format!("{label} ({dropped} runs without a pair or a value not shown)")
        } else {
            label.to_string()
        };
        let content = Content::Intervals {
            categories: others.clone(),
            samples,
            sample_colors: colors,
            sample_rings: rings,
            intervals,
        };
        let x_label = "";
        panels.push(Panel::with_content(
            &caption,
            x_label,
            &format!("Δ ({unit})"),
            content,
        ));
    }
    if panels.is_empty() {
        return Err("runs.parquet has no values of the paired metrics".into());
    }
    let mut legend = vec![LegendEntry::line(
        "median difference and bootstrap 95 % interval (compare)",
        BLACK_,
    )];
    legend.extend(outcome_legend(&drawn));
    if any_ring {
        legend.push(LegendEntry::line(
            &format!("ring: the `{baseline}` run of the pair failed"),
            RGBColor(60, 60, 60),
        ));
    }
    let scen: Vec<String> = {
        let mut s = table.str("scenario").unwrap_or_default();
        s.sort();
        s.dedup();
        s
    };
    let subtitle = format!(
        "{} · each dot: one run minus its `{baseline}` pair (same seed, configuration and axis point), coloured by the run's outcome · up to {n_pairs} pairs",
        if scen.is_empty() { "sweep".to_string() } else { scen.join(", ") },
    );
    let n = panels.len();
    let kind = FigureKind::PairedDifference;
    let title = format!("{}: variant − {baseline}", kind.title());
    Ok(vec![Figure::new(kind.name(), &title, panels, (n, 1))
        .legend(legend)
        .subtitle(&subtitle)])
}
