//! The sweep summaries per variant: outcome counts and box plots of a metric.

use super::canvas::{Built, Content, Figure, LegendEntry, Panel};
use super::catalog::FigureKind;
use super::data::{Frame, Inputs};
use super::palette::{outcome_color, outcome_legend, outcome_rgb, variant_color};
use super::select::order_variants;
use crate::outcome::Outcome;
use plotters::style::RGBColor;

/// The sweep table by variant (thesis order), for the sweep figures.
struct ByVariant<'a> {
    table: &'a Frame,
    /// The `variant` column.
    column: Vec<String>,
    variants: Vec<String>,
    colors: Vec<RGBColor>,
}

impl<'a> ByVariant<'a> {
    fn new(inp: &'a Inputs) -> Result<ByVariant<'a>, String> {
        let table = inp.table.as_ref().ok_or("no runs.parquet")?;
        let column = table
            .str("variant")
            .ok_or("runs.parquet has no `variant` column")?;
        let variants = order_variants(column.clone());
        let colors = variants.iter().map(|v| variant_color(v)).collect();
        Ok(ByVariant {
            table,
            column,
            variants,
            colors,
        })
    }

    /// The finite values of a metric (times `scale`) per variant, with each value's outcome
    /// colour and, per variant, the outcomes of the runs without a value; `None` if there are
    /// no values at all.
    fn metric(&self, metric: &str, scale: f64) -> Option<MetricSamples> {
        let m = self.table.f64(metric)?;
        let outcomes: Vec<Option<Outcome>> = self
            .table
            .str("outcome")
            .map(|v| v.iter().map(|s| s.parse().ok()).collect())
            .unwrap_or_else(|| vec![None; m.len()]);
        let mut out = MetricSamples::default();
        for var in &self.variants {
            let rows: Vec<usize> = (0..m.len()).filter(|&i| &self.column[i] == var).collect();
            let (with, without): (Vec<usize>, Vec<usize>) =
                rows.into_iter().partition(|&i| m[i].is_finite());
            out.values
                .push(with.iter().map(|&i| m[i] * scale).collect());
            out.colors
                .push(with.iter().map(|&i| outcome_rgb(outcomes[i])).collect());
            out.outcomes.extend(with.iter().map(|&i| outcomes[i]));
            out.dropped
                .push(without.iter().map(|&i| outcomes[i]).collect());
        }
        out.values.iter().any(|s| !s.is_empty()).then_some(out)
    }

    /// A box-plot panel of per-variant samples (dots in their outcome colours), leaving out the
    /// variants without any value.
    fn boxes(&self, caption: &str, y_label: &str, s: &MetricSamples) -> Panel {
        let keep: Vec<usize> = (0..self.variants.len())
            .filter(|&i| !s.values[i].is_empty())
            .collect();
        let content = Content::Boxes {
            categories: keep.iter().map(|&i| self.variants[i].clone()).collect(),
            samples: keep.iter().map(|&i| s.values[i].clone()).collect(),
            colors: keep.iter().map(|&i| self.colors[i]).collect(),
            sample_colors: keep.iter().map(|&i| s.colors[i].clone()).collect(),
            ceiling: None,
        };
        Panel::with_content(caption, "variant", y_label, content)
    }

    /// The caption line: the scenarios, the run count, and every run left out (by variant and
    /// outcome); variants without any value named apart (`what_none`).
    fn caption(&self, s: &MetricSamples, metric: &str, what_none: &str) -> String {
        let mut scen = self.table.str("scenario").unwrap_or_default();
        scen.sort();
        scen.dedup();
        let mut parts = vec![format!(
            "{} · {} runs",
            if scen.is_empty() {
                "sweep".to_string()
            } else {
                scen.join(", ")
            },
            self.table.height()
        )];
        let none: Vec<&str> = (0..self.variants.len())
            .filter(|&i| s.values[i].is_empty())
            .map(|i| self.variants[i].as_str())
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
                self.variants[i],
                if d.len() == 1 { "" } else { "s" },
                names.join(", ")
            ));
        }
        parts.join(" · ")
    }
}

/// Per-variant samples of a metric (see [`ByVariant::metric`]).
#[derive(Default)]
struct MetricSamples {
    values: Vec<Vec<f64>>,
    colors: Vec<Vec<RGBColor>>,
    /// Outcomes of the values drawn (for the legend).
    outcomes: Vec<Option<Outcome>>,
    /// Per variant, the outcomes of the runs without a value.
    dropped: Vec<Vec<Option<Outcome>>>,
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
/// layers and legend in [`Outcome::ALL`] order (successes at the bottom).
pub fn sweep_outcomes(inp: &Inputs) -> Built {
    let bv = ByVariant::new(inp)?;
    let raw = bv
        .table
        .str("outcome")
        .ok_or("runs.parquet has no `outcome` column")?;
    let outcomes = parse_outcomes(&raw)?;
    let present: Vec<Outcome> = Outcome::ALL
        .into_iter()
        .filter(|o| outcomes.contains(o))
        .collect();
    let count = |var: &String, o: Outcome| {
        (0..outcomes.len())
            .filter(|&i| &bv.column[i] == var && outcomes[i] == o)
            .count() as f64
    };
    let layers: Vec<(RGBColor, Vec<f64>)> = present
        .iter()
        .map(|&o| {
            (
                outcome_color(o),
                bv.variants.iter().map(|v| count(v, o)).collect(),
            )
        })
        .collect();
    let legend = present
        .iter()
        .map(|&o| LegendEntry::filled(o.as_str(), outcome_color(o)))
        .collect();
    let content = Content::Bars {
        categories: bv.variants.clone(),
        layers,
    };
    let p = Panel::with_content("", "variant", "runs", content);
    let kind = FigureKind::SweepOutcomes;
    let title = format!("{} ({} runs)", kind.title(), bv.table.height());
    let mut scen = bv.table.str("scenario").unwrap_or_default();
    scen.sort();
    scen.dedup();
    let subtitle = format!(
        "{} · stacked in the order of the legend (successes at the bottom)",
        if scen.is_empty() {
            "sweep".to_string()
        } else {
            scen.join(", ")
        }
    );
    Ok(vec![Figure::new(kind.name(), &title, vec![p], (1, 1))
        .legend(legend)
        .subtitle(&subtitle)])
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

/// One metric (times `scale`) per variant as box plots on a log axis, dots in their outcome
/// colours; `peak_tau_jump` with its ceiling (a full swing between the limits).
pub fn sweep_metric(
    inp: &Inputs,
    kind: FigureKind,
    metric: &str,
    y_label: &str,
    scale: f64,
) -> Built {
    let bv = ByVariant::new(inp)?;
    let s = bv
        .metric(metric, scale)
        .ok_or(format!("runs.parquet has no values of `{metric}`"))?;
    let mut p = bv.boxes("", y_label, &s).log_y();
    let mut legend = outcome_legend(&s.outcomes);
    if metric == "peak_tau_jump" {
        let max = crate::model::description::ArmDescription::default_arm()
            .joints
            .iter()
            .map(|j| j.max_torque)
            .fold(0.0, f64::max);
        if let Content::Boxes { ceiling, .. } = &mut p.content {
            *ceiling = Some((2.0 * max * scale, format!("ceiling 2 × {max:.0} N m")));
        }
        legend.push(LegendEntry::dashed(
            "largest possible jump (full swing between the limits)",
            RGBColor(150, 0, 0),
        ));
    }
    let what_none = if metric == "intermediate_duration" {
        "no intermediate mode"
    } else {
        "no values"
    };
    let subtitle = bv.caption(&s, metric, what_none);
    Ok(vec![Figure::of(kind, vec![p], (1, 1))
        .legend(legend)
        .subtitle(&subtitle)])
}
