//! Which runs a figure draws: the variants in the thesis's order, one run per initial
//! configuration, the run groups that differ only in the variant, the most perturbed group,
//! and the caption line that names the runs drawn.

use super::data::{distinct, outcomes, Frame, Inputs, RunData};
use crate::control::Variant;
use crate::outcome::Outcome;

/// The variant the ante-impact figures use (the variants only differ after an impact).
pub fn preferred_variant<'a>(runs: &[&'a RunData]) -> Option<&'a str> {
    runs.iter()
        .find(|r| r.variant == "open-loop")
        .or_else(|| runs.first())
        .map(|r| r.variant.as_str())
}

/// One run per configuration (first-seen order), of the preferred variant, lowest seed.
pub fn one_per_config(inp: &Inputs, direction_task: bool) -> Vec<&RunData> {
    let cand: Vec<&RunData> = inp
        .runs
        .iter()
        .filter(|r| r.direction_task == direction_task)
        .collect();
    let Some(v) = preferred_variant(&cand) else {
        return Vec::new();
    };
    // lowest seed, then the axis point closest to the nominal one (fewest non-zero axes)
    let key = |r: &RunData| {
        let off = r.axes.iter().filter(|(_, x)| *x != 0.0).count();
        (r.seed_index, off)
    };
    let mut out: Vec<&RunData> = Vec::new();
    for r in cand.iter().filter(|r| r.variant == v) {
        match out.iter_mut().find(|o| o.config == r.config) {
            Some(o) => {
                if key(r) < key(o) {
                    *o = r;
                }
            }
            None => out.push(r),
        }
    }
    out
}

/// The caption line naming the runs a figure draws: one run's identity and variant, or what
/// the runs share (scenario, variant, seed, axis values) and their configurations.
pub fn runs_caption(runs: &[&RunData]) -> String {
    match runs {
        [] => String::new(),
        [r] => r.identity_with_variant(),
        _ => {
            let mut shared: Vec<String> = Vec::new();
            let first = runs[0];
            let same = |f: &dyn Fn(&RunData) -> String| runs.iter().all(|r| f(r) == f(first));
            if !first.scenario.is_empty() && same(&|r| r.scenario.clone()) {
                shared.push(first.scenario.clone());
            }
            if same(&|r| r.variant.clone()) {
                shared.push(first.variant.clone());
            }
            if first.numbers.contains_key("seed_index") && same(&|r| r.seed_index.to_string()) {
                shared.push(format!("seed {}", first.seed_index));
            }
            let axes = |r: &RunData| {
                r.axes
                    .iter()
                    .map(|(n, v)| format!("{n}={}", super::data::fmt_value(*v)))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            if same(&axes) {
                if !axes(first).is_empty() {
                    shared.push(axes(first));
                }
            } else {
                shared.push("axis values differ".into());
            }
            let configs: Vec<&str> = runs.iter().map(|r| r.config.as_str()).collect();
            shared.push(format!("configurations {}", configs.join(", ")));
            shared.join(" · ")
        }
    }
}

/// The run the impact figures use: one with an impact if any, preferring the nominal
/// configuration and the preferred variant.
pub fn impact_run(inp: &Inputs) -> Option<&RunData> {
    let runs: Vec<&RunData> = inp.runs.iter().filter(|r| r.direction_task).collect();
    let with_impact: Vec<&RunData> = runs
        .iter()
        .copied()
        .filter(|r| r.t_first_impact.is_some())
        .collect();
    let pool = if with_impact.is_empty() {
        runs
    } else {
        with_impact
    };
    let v = preferred_variant(&pool)?;
    pool.iter()
        .copied()
        .filter(|r| r.variant == v)
        .min_by_key(|r| (r.config != "nominal", r.seed_index))
}

/// Variants in the thesis's order, then any others.
pub fn order_variants(mut vs: Vec<String>) -> Vec<String> {
    vs.sort();
    vs.dedup();
    let known = Variant::ALL.map(|v| v.as_str());
    vs.sort_by_key(|v| known.iter().position(|k| k == v).unwrap_or(known.len()));
    vs
}

/// Runs with the direction task grouped by identity (runs differing only in the variant), in
/// first-seen order, each group's members in the thesis's variant order.
pub fn groups(inp: &Inputs) -> Vec<Vec<&RunData>> {
    let mut out: Vec<Vec<&RunData>> = Vec::new();
    for r in inp.runs.iter().filter(|r| r.direction_task) {
        match out.iter_mut().find(|g| g[0].group == r.group) {
            Some(g) => g.push(r),
            None => out.push(vec![r]),
        }
    }
    for g in &mut out {
        let order = order_variants(g.iter().map(|r| r.variant.clone()).collect());
        g.sort_by_key(|r| order.iter().position(|v| v == &r.variant));
    }
    out
}

/// The group the impact figures show: the one whose first impact is furthest from τ (the
/// most perturbed impact; the first such group on a tie), among groups with an impact.
pub fn impact_group(inp: &Inputs) -> Result<Vec<&RunData>, String> {
    let gs = groups(inp);
    if gs.is_empty() {
        return Err("no run traces".into());
    }
    let t1 = |g: &Vec<&RunData>| {
        g.iter()
            .filter_map(|r| r.t_first_impact)
            .min_by(f64::total_cmp)
    };
    let mut best: Option<(f64, Vec<&RunData>)> = None;
    for g in gs {
        let Some(t) = t1(&g) else { continue };
        let d = (t - inp.tau).abs();
        if best.as_ref().is_none_or(|b| d > b.0 + 1e-9) {
            best = Some((d, g));
        }
    }
    best.map(|b| b.1)
        .ok_or_else(|| "no run with an impact (t_first_impact)".into())
}

/// The most axis values a one-axis study is faceted by (one panel each); more are pooled.
pub const MAX_FACETS: usize = 8;

/// A sweep's runs table read for the per-variant figures: the variants in the thesis's order,
/// each row's variant, outcome and whether it reached the post-impact mode only through the
/// intermediate timeout, and the axes that vary in it.
pub struct Study<'a> {
    pub table: &'a Frame,
    /// The `variant` column.
    pub variant: Vec<String>,
    /// The variants, in the thesis's order.
    pub variants: Vec<String>,
    pub outcomes: Vec<Option<Outcome>>,
    /// The run's intermediate mode timed out and the controller entered the post-impact mode
    /// there (`intermediate_timed_out` = 1 with a `t_enter_post`).
    pub via_timeout: Vec<bool>,
    /// The axis columns with at least two values, with their distinct values.
    pub axes: Vec<(String, Vec<f64>)>,
}

impl<'a> Study<'a> {
    pub fn of(inp: &'a Inputs) -> Result<Study<'a>, String> {
        let table = inp.table.as_ref().ok_or("no runs.parquet")?;
        let variant = table
            .str("variant")
            .ok_or("runs.parquet has no `variant` column")?;
        let variants = order_variants(variant.clone());
        let n = table.height();
        let timed = table
            .f64("intermediate_timed_out")
            .unwrap_or_else(|| vec![f64::NAN; n]);
        let post = table
            .f64("t_enter_post")
            .unwrap_or_else(|| vec![f64::NAN; n]);
        let via_timeout = (0..n)
            .map(|i| timed[i] == 1.0 && post[i].is_finite())
            .collect();
        let axes = super::data::axis_columns(table)
            .into_iter()
            .filter_map(|c| {
                let d = distinct(&table.f64(&c)?);
                (d.len() >= 2).then_some((c, d))
            })
            .collect();
        Ok(Study {
            table,
            outcomes: outcomes(table),
            variant,
            variants,
            via_timeout,
            axes,
        })
    }

    /// The axis a one-axis study is faceted by (with its values), if it has one axis with at
    /// most [`MAX_FACETS`] values.
    pub fn facet(&self) -> Option<&(String, Vec<f64>)> {
        match self.axes.as_slice() {
            [a] if a.1.len() <= MAX_FACETS => Some(a),
            _ => None,
        }
    }

    /// The row groups of the panels: one per facet value (`(caption, rows)`), or all rows.
    pub fn panels(&self) -> Vec<(String, Vec<usize>)> {
        let all: Vec<usize> = (0..self.table.height()).collect();
        let Some((col, values)) = self.facet() else {
            return vec![(String::new(), all)];
        };
        let x = self.table.f64(col).unwrap_or_default();
        values
            .iter()
            .map(|v| {
                let rows = all.iter().copied().filter(|&i| x[i] == *v).collect();
                let short = super::data::axis_short(col);
                let unit = super::data::axis_unit(col).map_or(String::new(), |u| format!(" {u}"));
                (
                    format!("{short} = {}{unit}", super::data::fmt_value(*v)),
                    rows,
                )
            })
            .collect()
    }

    /// The scenario names of the table (sorted, `sweep` if none).
    pub fn scenarios(&self) -> String {
        let mut s = self.table.str("scenario").unwrap_or_default();
        s.sort();
        s.dedup();
        s.retain(|x| !x.is_empty());
        if s.is_empty() {
            "sweep".into()
        } else {
            s.join(", ")
        }
    }

    /// The caption part that says how the axes enter: faceted by the one axis, or pooled over
    /// the axes (each with its number of values); empty without axes.
    pub fn axes_note(&self) -> String {
        if let Some((c, v)) = self.facet() {
            return format!(
                "one panel per {} ({} values)",
                super::data::axis_label(c),
                v.len()
            );
        }
        self.pooled_note()
    }

    /// The caption part naming the axes a figure pools over (each with its number of
    /// values); empty without axes.
    pub fn pooled_note(&self) -> String {
        if self.axes.is_empty() {
            return String::new();
        }
        let list: Vec<String> = self
            .axes
            .iter()
            .map(|(c, v)| format!("{} ({} values)", super::data::axis_label(c), v.len()))
            .collect();
        format!("pooled over {}", list.join(", "))
    }

    /// How many runs reached the post-impact mode through the intermediate timeout, and how
    /// many of those were lifted: the caption's count.
    pub fn timeout_note(&self, rows: &[usize]) -> Option<String> {
        let via: Vec<usize> = rows
            .iter()
            .copied()
            .filter(|&i| self.via_timeout[i])
            .collect();
        if via.is_empty() {
            return None;
        }
        let lifted = via
            .iter()
            .filter(|&&i| self.outcomes[i] == Some(Outcome::Lifted))
            .count();
        let n = via.len();
        Some(format!(
            "{n} run{} entered the post-impact mode at the intermediate timeout (not at full contact), {lifted} of them lifted",
            if n == 1 { "" } else { "s" }
        ))
    }

    /// Whether an outcome is a failure (drawn on top of the successes).
    pub fn failed(&self, i: usize) -> bool {
        self.outcomes[i].is_none_or(|o| o.class() != crate::outcome::OutcomeClass::Success)
    }
}
