//! Paired differences of the variants to a baseline variant, with `compare`'s bootstrap
//! intervals.

use super::canvas::{Built, Content, Figure, LegendEntry, Panel};
use super::catalog::FigureKind;
use super::data::Inputs;
use super::palette::{outcome_legend, outcome_rgb, BLACK_, TIMEOUT_RING};
use super::select::Study;
use crate::outcome::Outcome;
use crate::sweep::compare::{self, CompareOptions, Comparison};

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

/// What the panels of the figure drew (for the legend and the caption).
#[derive(Default)]
struct Drawn {
    outcomes: Vec<Option<Outcome>>,
    pairs: usize,
    /// Pairs with a run through the intermediate timeout, with a failed baseline run.
    timeouts: usize,
    baseline_failed: usize,
}

/// The pairing of a study: the baseline variant, the others, and each row's baseline partner.
struct Pairing<'a> {
    st: Study<'a>,
    baseline: String,
    others: Vec<String>,
    partner: Vec<Option<usize>>,
    cmp: Comparison,
}

/// One panel: per variant, its runs minus their baseline pair (dots by the run's outcome,
/// failures on top, ringed where either run of the pair went through the timeout, squared where
/// the baseline run failed) and `compare`'s median with its bootstrap interval.
fn metric_panel(
    pr: &Pairing,
    m: &str,
    label: &str,
    unit: &str,
    scale: f64,
    d: &mut Drawn,
) -> Option<Panel> {
    let st = &pr.st;
    let vals = st.table.f64(m)?;
    let (mut samples, mut colors, mut rings, mut squares, mut intervals) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut dropped = 0;
    for v in &pr.others {
        let mut rows: Vec<(usize, usize)> = Vec::new();
        for i in (0..vals.len()).filter(|&i| &st.variant[i] == v) {
            match pr.partner[i].filter(|&j| (vals[i] - vals[j]).is_finite()) {
                Some(j) => rows.push((i, j)),
                None => dropped += 1,
            }
        }
        rows.sort_by_key(|&(i, _)| st.failed(i));
        samples.push(
            rows.iter()
                .map(|&(i, j)| (vals[i] - vals[j]) * scale)
                .collect::<Vec<_>>(),
        );
        colors.push(
            rows.iter()
                .map(|&(i, _)| outcome_rgb(st.outcomes[i]))
                .collect(),
        );
        let ring: Vec<bool> = rows
            .iter()
            .map(|&(i, j)| st.via_timeout[i] || st.via_timeout[j])
            .collect();
        let square: Vec<bool> = rows.iter().map(|&(_, j)| st.failed(j)).collect();
        d.timeouts = d.timeouts.max(ring.iter().filter(|r| **r).count());
        d.baseline_failed = d.baseline_failed.max(square.iter().filter(|r| **r).count());
        d.pairs = d.pairs.max(rows.len());
        d.outcomes.extend(rows.iter().map(|&(i, _)| st.outcomes[i]));
        rings.push(ring);
        squares.push(square);
        let diff = pr
            .cmp
            .variants
            .iter()
            .find(|x| x.variant.as_str() == v)
            .and_then(|x| x.metrics.iter().find(|s| s.metric == m))
            .and_then(|s| s.diff);
        intervals.push(diff.map(|d| (d.median * scale, d.lo * scale, d.hi * scale)));
    }
    if samples.iter().all(|s| s.is_empty()) {
        return None;
    }
    let caption = if dropped > 0 {
        format!("{label} ({dropped} runs without a pair or a value not shown)")
    } else {
        label.to_string()
    };
    let content = Content::Intervals {
        categories: pr.others.clone(),
        samples,
        sample_colors: colors,
        sample_rings: rings,
        sample_squares: squares,
        intervals,
    };
    Some(Panel::with_content(
        &caption,
        "",
        &format!("Δ ({unit})"),
        content,
    ))
}

/// Per run pair (same scenario, axis point, configuration and seed), the difference of a
/// metric between each variant and the baseline variant, with `compare`'s median and bootstrap
/// 95 % interval; dots coloured by the variant run's outcome.
pub fn paired_difference(inp: &Inputs) -> Built {
    let st = Study::of(inp)?;
    let baseline = if st
        .variants
        .iter()
        .any(|v| v == compare::DEFAULT_BASELINE.as_str())
    {
        compare::DEFAULT_BASELINE.to_string()
    } else {
        st.variants
            .first()
            .cloned()
            .ok_or("runs.parquet is empty")?
    };
    let others: Vec<String> = st
        .variants
        .iter()
        .filter(|v| **v != baseline)
        .cloned()
        .collect();
    if others.is_empty() {
        return Err(format!("only one variant ({baseline}): nothing to pair"));
    }
    let opts = CompareOptions {
        baseline: baseline.parse().map_err(|e| format!("{e}"))?,
        ..CompareOptions::default()
    };
    let cmp = compare::compare_frame(st.table.df(), &opts).map_err(|e| format!("{e:#}"))?;
    let partner =
        compare::baseline_partners(st.table.df(), opts.baseline).map_err(|e| format!("{e:#}"))?;
    let pr = Pairing {
        st,
        baseline,
        others,
        partner,
        cmp,
    };
    let mut d = Drawn::default();
    let panels: Vec<Panel> = PAIRED_METRICS
        .iter()
        .filter_map(|(m, label, unit, scale)| metric_panel(&pr, m, label, unit, *scale, &mut d))
        .collect();
    if panels.is_empty() {
        return Err("runs.parquet has no values of the paired metrics".into());
    }
    let baseline = &pr.baseline;
    let mut legend = vec![LegendEntry::line(
        "median difference and bootstrap 95 % interval (compare)",
        BLACK_,
    )];
    legend.extend(outcome_legend(&d.outcomes));
    let mut parts = vec![
        pr.st.scenarios(),
        format!("each dot: one run minus its `{baseline}` pair (same seed, configuration and axis point), coloured by the run's outcome"),
        format!("up to {} pairs", d.pairs),
    ];
    if d.timeouts > 0 {
        legend.push(LegendEntry::timeout(
            "ring: either run entered the post-impact mode at the intermediate timeout",
            TIMEOUT_RING,
            false,
        ));
        parts.push(format!(
            "up to {} ringed pairs per variant with a run through the intermediate timeout",
            d.timeouts
        ));
    }
    if d.baseline_failed > 0 {
        legend.push(LegendEntry::marker(
            &format!("square: the `{baseline}` run failed"),
            BLACK_,
            super::canvas::Marker::Square,
        ));
    }
    let axes = pr.st.pooled_note();
    if !axes.is_empty() {
        parts.push(axes);
    }
    let n = panels.len();
    let kind = FigureKind::PairedDifference;
    let title = format!("{}: variant − {baseline}", kind.title());
    Ok(vec![Figure::new(kind.name(), &title, panels, (n, 1))
        .legend(legend)
        .subtitle(&parts.join(" · "))])
}
