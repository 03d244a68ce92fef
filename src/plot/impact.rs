//! The impact figures researchers look for first: the joint torques around the impact per
//! variant (`torque_impact`), the contact forces (`contact_forces`), paired differences to a
//! baseline variant with `compare`'s bootstrap intervals (`paired_difference`), and outcomes
//! against the impact timing (`outcome_vs_mismatch`).

use super::catalog::FigureKind;
use super::data::{Frame, Inputs, RunData};
use super::figure::{
    outcome_color, palette, Content, Figure, LegendEntry, Marker, Panel, Series, BLACK_, GREY,
};
use super::figures::{order_variants, Built, T_LABEL};
use crate::outcome::Outcome;
use crate::sweep::compare::{self, CompareOptions};
use plotters::style::RGBColor;

const ARMS: [(&str, &str); 2] = [("kuka1", "KUKA 1"), ("kuka2", "KUKA 2")];
const LIMIT_RED: RGBColor = RGBColor(150, 0, 0);
const T1_RED: RGBColor = RGBColor(214, 39, 40);
const T2_ORANGE: RGBColor = RGBColor(200, 110, 0);
const T3_PURPLE: RGBColor = RGBColor(130, 40, 160);
const POST_GREEN: RGBColor = RGBColor(30, 120, 30);
const TARGET_TEAL: RGBColor = RGBColor(120, 200, 210);

/// The impact instants of a run: t₁ the first impact (first contact of either pad), t₂ the
/// other pad's first contact (t₁ + `impact_spread`, when it is later), t₃ full surface contact
/// on both pads (`t_full_contact`), and the controller's entry into the post-impact mode.
pub struct ImpactTimes {
    pub t1: Option<f64>,
    pub t2: Option<f64>,
    pub t3: Option<f64>,
    pub post: Option<f64>,
}

impl ImpactTimes {
    pub fn of(r: &RunData) -> ImpactTimes {
        let t1 = r.t_first_impact;
        let t2 = match (t1, r.number("impact_spread")) {
            (Some(t), Some(s)) if s > 5e-4 => Some(t + s),
            _ => None,
        };
        ImpactTimes {
            t1,
            t2,
            t3: r.number("t_full_contact"),
            post: r.number("t_enter_post"),
        }
    }

    /// The markers `(t, label, colour)` with τ; markers within 0.5 ms share one line and a
    /// joined label (`t₃, post`).
    pub fn markers(&self, tau: f64) -> Vec<(f64, String, RGBColor)> {
        let mut m: Vec<(f64, String, RGBColor)> = Vec::new();
        let all = [
            (self.t1, "t₁", T1_RED),
            (self.t2, "t₂", T2_ORANGE),
            (self.t3, "t₃", T3_PURPLE),
            (self.post, "post", POST_GREEN),
            (Some(tau), "τ", GREY),
        ];
        for (t, label, color) in all {
            let Some(t) = t else { continue };
            match m.iter_mut().find(|x| (x.0 - t).abs() < 5e-4) {
                Some(x) => x.1.push_str(&format!(", {label}")),
                None => m.push((t, label.to_string(), color)),
            }
        }
        m
    }

    /// The legend entries of [`ImpactTimes::markers`].
    pub fn legend() -> Vec<LegendEntry> {
        vec![
            LegendEntry::dashed("t₁ first impact", T1_RED),
            LegendEntry::dashed("t₂ other pad's first impact", T2_ORANGE),
            LegendEntry::dashed("t₃ full contact", T3_PURPLE),
            LegendEntry::dashed("post-impact mode entered", POST_GREEN),
            LegendEntry::dashed("τ nominal impact", GREY),
        ]
    }
}

/// Adds the impact markers of a run to a panel.
pub fn with_impact_markers(mut p: Panel, times: &ImpactTimes, tau: f64) -> Panel {
    for (t, label, color) in times.markers(tau) {
        p = p.vline(t, &format!(" {label}"), color);
    }
    p
}

/// Runs with the direction task grouped by identity (runs differing only in the variant), in
/// first-seen order, each group's members in the thesis's variant order.
fn groups(inp: &Inputs) -> Vec<Vec<&RunData>> {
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
fn impact_group(inp: &Inputs) -> Result<Vec<&RunData>, String> {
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

/// The joint torque limits τ_max of the arm model (URDF effort), per joint.
fn torque_limits() -> Vec<f64> {
    crate::model::description::ArmDescription::default_arm()
        .joints
        .iter()
        .map(|j| j.max_torque)
        .collect()
}

fn grid_for(n: usize) -> (usize, usize) {
    match n {
        0..=3 => (1, n.max(1)),
        4 => (2, 2),
        _ => (2, n.div_ceil(2)),
    }
}

/// Every joint's torque over [t₁ − 20 ms, t₁ + 100 ms], normalised by its limit, one panel per
/// variant of the most perturbed run group.
pub fn torque_impact(inp: &Inputs) -> Built {
    let group = impact_group(inp)?;
    let t1 = group
        .iter()
        .filter_map(|r| r.t_first_impact)
        .min_by(f64::total_cmp)
        .expect("impact group has an impact");
    let (a, b) = (t1 - 0.02, t1 + 0.1);
    let limits = torque_limits();
    let mut panels = Vec::new();
    for r in &group {
        let Some(t) = r.t() else { continue };
        let mut series = Vec::new();
        let mut peak: f64 = 0.0;
        for (arm_i, (arm, _)) in ARMS.iter().enumerate() {
            for (j, lim) in limits.iter().enumerate() {
                let Some(tau) = r.trace().f64(&format!("{arm}_tau_{j}")) else {
                    continue;
                };
                let y: Vec<f64> = tau.iter().map(|x| x / lim).collect();
                for (k, &tk) in t.iter().enumerate() {
                    if tk >= a && tk <= b && y[k].is_finite() {
                        peak = peak.max(y[k].abs());
                    }
                }
                let s = Series::new(t.clone(), y, palette(j));
                series.push(if arm_i == 1 { s.dashed() } else { s });
            }
        }
        if series.is_empty() {
            continue;
        }
        series.push(Series::hline(a, b, 1.0, LIMIT_RED).width(3));
        series.push(Series::hline(a, b, -1.0, LIMIT_RED).width(3));
        let outcome = r.outcome.as_deref().unwrap_or("?");
        let caption = format!("{}: {outcome}, peak {peak:.2}", r.variant);
        let p = Panel::lines(&caption, T_LABEL, "τ / τ_max", series)
            .x_range(a, b)
            .y_range(-1.12, 1.12);
        panels.push(with_impact_markers(p, &ImpactTimes::of(r), inp.tau));
    }
    if panels.is_empty() {
        return Err("traces have no `<arm>_tau_<j>` columns".into());
    }
    let mut legend: Vec<LegendEntry> = (0..limits.len())
        .map(|j| LegendEntry::line(&format!("joint {}", j + 1), palette(j)))
        .collect();
    legend.push(LegendEntry::line("KUKA 1", BLACK_));
    legend.push(LegendEntry::dashed("KUKA 2", BLACK_));
    legend.push(LegendEntry::line("limit ±τ_max", LIMIT_RED));
    legend.extend(ImpactTimes::legend());
    let lim: Vec<String> = limits.iter().map(|x| format!("{x:.0}")).collect();
    let subtitle = format!(
        "{} · τ_max = {} N m (URDF)",
        group[0].identity(),
        lim.join("/")
    );
    let n = panels.len();
    Ok(vec![Figure::of(
        FigureKind::TorqueImpact,
        panels,
        grid_for(n),
    )
    .legend(legend)
    .subtitle(&subtitle)])
}

/// The variant the contact figure shows from a group: the first success in the thesis's order,
/// else the first.
fn contact_run<'a>(group: &[&'a RunData]) -> &'a RunData {
    group
        .iter()
        .copied()
        .find(|r| {
            r.outcome
                .as_deref()
                .and_then(|o| o.parse::<Outcome>().ok())
                .is_some_and(|o| o.class() == crate::outcome::OutcomeClass::Success)
        })
        .unwrap_or(group[0])
}

/// Per pad: measured normal and tangential force, the QP's planned normal force and the force
/// task's target (log axis), and the number of force-carrying points.
pub fn contact_forces(inp: &Inputs) -> Built {
    let group = impact_group(inp)?;
    let run = contact_run(&group);
    let t = run.t().ok_or("trace without `t`")?;
    let times = ImpactTimes::of(run);
    let t1 = times.t1.ok_or("run without an impact")?;
    let end = [times.t3, times.post]
        .into_iter()
        .flatten()
        .fold(t1, f64::max);
    let (a, b) = (t1 - 0.02, end + 0.1);
    let squeeze = crate::control::PostSettings::default().squeeze;
    let mut force_panels = Vec::new();
    let mut point_panels = Vec::new();
    let mut f_max: f64 = 1.0;
    for (arm, label) in ARMS {
        let tr = run.trace();
        let Some(fn_) = tr.f64(&format!("{arm}_contact_normal_force")) else {
            continue;
        };
        let ft = tr.f64(&format!("{arm}_contact_tangential_force"));
        let fq = tr.f64(&format!("{arm}_qp_normal_force"));
        let np = tr.f64(&format!("{arm}_contact_points"));
        for (k, &tk) in t.iter().enumerate() {
            if tk >= a && tk <= b && fn_[k].is_finite() {
                f_max = f_max.max(fn_[k]);
            }
        }
        // the force task acts in the post-impact mode only
        let from = times.post.unwrap_or(a).max(a);
        let mut series = vec![Series::hline(from, b, squeeze, TARGET_TEAL).width(6)];
        series.push(Series::new(t.clone(), fn_, palette(0)).width(2));
        if let Some(ft) = ft {
            series.push(Series::new(t.clone(), ft, palette(1)));
        }
        if let Some(fq) = fq {
            series.push(Series::new(t.clone(), fq, BLACK_).dashed().width(3));
        }
        let p = Panel::lines(&format!("{label}: forces"), "", "force (N)", series)
            .x_range(a, b)
            .log_y();
        force_panels.push(with_impact_markers(p, &times, inp.tau));
        if let Some(np) = np {
            let p = Panel::lines(
                &format!("{label}: force-carrying points"),
                T_LABEL,
                "points",
                vec![Series::new(t.clone(), np, palette(4)).width(3)],
            )
            .x_range(a, b)
            .y_range(-0.3, 4.6);
            point_panels.push(with_impact_markers(p, &times, inp.tau));
        }
    }
    if force_panels.is_empty() {
        return Err("traces have no `<arm>_contact_normal_force` columns".into());
    }
    // one force scale for both pads, from 0.1 N (zero force: no contact, not drawn)
    let top = 10f64.powf(f_max.log10().ceil());
    let force_panels: Vec<Panel> = force_panels
        .into_iter()
        .map(|p| p.y_range(0.1, top))
        .collect();
    let cols = force_panels.len();
    let rows = if point_panels.len() == cols { 2 } else { 1 };
    let mut panels = force_panels;
    if rows == 2 {
        panels.extend(point_panels);
    }
    let mut legend = vec![
        LegendEntry::line("measured normal", palette(0)),
        LegendEntry::line("measured tangential", palette(1)),
        LegendEntry::dashed("QP planned normal", BLACK_),
        LegendEntry::line(
            &format!("force-task target {squeeze:.0} N (post-impact mode)"),
            TARGET_TEAL,
        ),
        LegendEntry::line("points (1 point, 2 line, ≥3 surface)", palette(4)),
    ];
    legend.extend(ImpactTimes::legend());
    let subtitle = format!(
        "{} · {} · log force axis from 0.1 N (zero force: no contact)",
        run.identity_with_variant(),
        run.outcome.as_deref().unwrap_or("?")
    );
    Ok(vec![Figure::of(
        FigureKind::ContactForces,
        panels,
        (rows, cols),
    )
    .legend(legend)
    .subtitle(&subtitle)])
}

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

/// The typed outcome column (None where a name is unknown).
fn outcomes(table: &Frame) -> Vec<Option<Outcome>> {
    table
        .str("outcome")
        .map(|v| v.iter().map(|s| s.parse().ok()).collect())
        .unwrap_or_else(|| vec![None; table.height()])
}

fn outcome_rgb(o: Option<Outcome>) -> RGBColor {
    o.map(outcome_color).unwrap_or(GREY)
}

/// Outcome legend entries for the outcomes present.
fn outcome_legend(present: &[Option<Outcome>]) -> Vec<LegendEntry> {
    Outcome::ALL
        .into_iter()
        .filter(|o| present.contains(&Some(*o)))
        .map(|o| LegendEntry::filled(o.as_str(), outcome_color(o)))
        .collect()
}

/// Per run pair (same scenario, axis point, configuration and seed), the difference of a
/// metric between each variant and the baseline variant, with `compare`'s median and bootstrap
/// 95 % interval; dots coloured by the variant run's outcome.
pub fn paired_difference(inp: &Inputs) -> Built {
    let table = inp.table.as_ref().ok_or("no runs.parquet")?;
    let variant = table
        .str("variant")
        .ok_or("runs.parquet has no `variant` column")?;
    let variants = order_variants(variant.clone());
    let baseline = if variants
        .iter()
        .any(|v| v == compare::DEFAULT_BASELINE.as_str())
    {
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
        baseline: baseline.parse().map_err(|e| format!("{e}"))?,
        ..CompareOptions::default()
    };
    let cmp = compare::compare_frame(table.df(), &opts).map_err(|e| format!("{e:#}"))?;
    let partner =
        compare::baseline_partners(table.df(), opts.baseline).map_err(|e| format!("{e:#}"))?;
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
                .find(|x| x.variant.as_str() == v)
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

/// Outcome (colour) and a metric (`plot --metric`, default the peak torque jump; log axis)
/// against the impact-time mismatch t₁ − τ and the pad-to-pad impact spread, one marker shape
/// per variant.
pub fn outcome_vs_mismatch(inp: &Inputs) -> Built {
    let table = inp.table.as_ref().ok_or("no runs.parquet")?;
    let variant = table
        .str("variant")
        .ok_or("runs.parquet has no `variant` column")?;
    let variants = order_variants(variant.clone());
    let metric = inp.metric.as_deref().unwrap_or("peak_tau_jump");
    let def = crate::sim::metrics::METRIC_TABLE
        .iter()
        .find(|d| d.name == metric);
    let unit = def.map_or("", |d| d.unit);
    let label = if unit == "1" || unit.is_empty() {
        metric.to_string()
    } else {
        format!("{metric} ({unit})")
    };
    let label = label.as_str();
    let y = table
        .f64(metric)
        .ok_or(format!("runs.parquet has no `{metric}` column"))?;
    let outc = outcomes(table);
    let nv = variants.len();
    let mut panels = Vec::new();
    let mut notes = Vec::new();
    for (col, caption, x_label) in [
        (
            "impact_time_mismatch",
            "against the impact-time mismatch",
            "t₁ − τ (ms)",
        ),
        (
            "impact_spread",
            "against the impact spread",
            "pad-to-pad impact spread (ms)",
        ),
    ] {
        let Some(x) = table.f64(col) else { continue };
        // variants side by side at one x value: 1 % of the data's span apart (at least 1 ms
        // of span, so equal values are not spread into a fake range)
        let span = {
            let f = x.iter().copied().filter(|v| v.is_finite()).map(|v| v * 1e3);
            let (lo, hi) = f.fold((f64::INFINITY, f64::NEG_INFINITY), |r, v| {
                (r.0.min(v), r.1.max(v))
            });
            (hi - lo).max(1.0)
        };
        let offset = |vi: usize| (vi as f64 - (nv as f64 - 1.0) / 2.0) * 0.01 * span;
        let mut series = Vec::new();
        let mut dropped = 0;
        let mut x_range = (f64::INFINITY, f64::NEG_INFINITY);
        for (vi, v) in variants.iter().enumerate() {
            for o in Outcome::ALL.into_iter().map(Some).chain([None]) {
                let rows: Vec<usize> = (0..y.len())
                    .filter(|&i| &variant[i] == v && outc[i] == o)
                    .collect();
                let mut xs = Vec::new();
                let mut ys = Vec::new();
                for i in rows {
                    if x[i].is_finite() && y[i].is_finite() && y[i] > 0.0 {
                        xs.push(x[i] * 1e3 + offset(vi));
                        ys.push(y[i]);
                        x_range = (x_range.0.min(x[i] * 1e3), x_range.1.max(x[i] * 1e3));
                    } else {
                        dropped += 1;
                    }
                }
                if !xs.is_empty() {
                    let m = Marker::ALL[vi % Marker::ALL.len()];
                    series.push(Series::points(xs, ys, outcome_rgb(o), m));
                }
            }
        }
        if series.is_empty() {
            continue;
        }
        if dropped > 0 {
            notes.push(format!(
                "{dropped} runs without a value of `{col}` or `{metric}` not shown"
            ));
        }
        let pad = ((x_range.1 - x_range.0) * 0.06).max(1.5);
        let (a, b) = (x_range.0 - pad, x_range.1 + pad);
        // the largest possible jump: a full swing between the limits of the strongest joint
        if metric == "peak_tau_jump" {
            let ceiling = 2.0 * torque_limits().iter().copied().fold(0.0, f64::max);
            series.insert(
                0,
                Series::hline(a, b, ceiling, RGBColor(150, 0, 0)).dashed(),
            );
        }
        // a ratio to the torque limits: the limit
        if metric == "peak_tau_ratio" {
            series.insert(0, Series::hline(a, b, 1.0, RGBColor(150, 0, 0)).dashed());
        }
        let p = Panel::lines(caption, x_label, label, series)
            .x_range(a, b)
            .log_y();
        panels.push(p);
    }
    if panels.is_empty() {
        return Err("runs.parquet has no values of impact_time_mismatch / impact_spread".into());
    }
    let mut legend: Vec<LegendEntry> = variants
        .iter()
        .enumerate()
        .map(|(vi, v)| LegendEntry::marker(v, RGBColor(150, 150, 150), Marker::ALL[vi % 5]))
        .collect();
    legend.extend(outcome_legend(&outc));
    let ceiling = 2.0 * torque_limits().iter().copied().fold(0.0, f64::max);
    if metric == "peak_tau_jump" {
        legend.push(LegendEntry::dashed(
            &format!("largest possible jump {ceiling:.0} N m"),
            RGBColor(150, 0, 0),
        ));
    } else if metric == "peak_tau_ratio" {
        legend.push(LegendEntry::dashed("torque limit", RGBColor(150, 0, 0)));
    }
    let scen: Vec<String> = {
        let mut s = table.str("scenario").unwrap_or_default();
        s.sort();
        s.dedup();
        s
    };
    notes.dedup();
    let mut subtitle = format!(
        "{} · {} runs · colour: outcome, shape: variant (side by side, 1 % of the axis apart)",
        if scen.is_empty() {
            "sweep".to_string()
        } else {
            scen.join(", ")
        },
        table.height()
    );
    if let Some(n) = notes.first() {
        subtitle.push_str(&format!(" · {n}"));
    }
    let n = panels.len();
    let kind = FigureKind::OutcomeVsMismatch;
    let title = format!("Outcome and {metric} against the impact-time mismatch and spread");
    Ok(vec![Figure::new(kind.name(), &title, panels, (1, n))
        .legend(legend)
        .subtitle(&subtitle)])
}
