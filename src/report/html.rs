//! The report page's HTML: the template (`page.html`: style, the error marker and a few lines
//! of script, all inline) filled with one section per scenario file.
//!
//! Every number cell carries its exact value (`data-v`, Rust's shortest round-trip form) and
//! what it is (`data-k`, with `data-variant` / `data-metric`), so that tests and scripts can read
//! the page's numbers back without parsing the rounded text.

use super::figures::{Embedded, Figures};
use super::study::{unit, ExtremeRun, FileStudy, OutcomeColumn, Paired};
use super::Sweep;
use crate::plot::data::fmt_value;
use crate::replay::html_escape as esc;
use crate::sweep::compare::{num, Comparison};
use std::fmt::Write;

/// `fmt::Write` into a `String` never fails; a failure would be a bug, not lost output.
const STRING: &str = "writing to a String cannot fail";

/// The page template.
const PAGE: &str = include_str!("page.html");

/// A unit as the page prints it (none for ratios and counts).
fn unit_text(metric: &str) -> String {
    match unit(metric) {
        "" | "1" => String::new(),
        u => format!(" ({u})"),
    }
}

/// A number cell: the value to four significant digits, the exact value in `data-v`.
fn cell(k: &str, x: Option<f64>, extra: &str) -> String {
    match x {
        Some(v) => format!(
            "<td class=\"n\" data-k=\"{k}\"{extra} data-v=\"{v:?}\">{}</td>",
            num(v)
        ),
        None => format!("<td class=\"n na\" data-k=\"{k}\"{extra}>–</td>"),
    }
}

/// A count with its share of `of` runs.
fn count_cell(k: &str, n: usize, of: usize) -> String {
    let share = if of == 0 {
        String::new()
    } else {
        format!(
            " <span class=\"pc\">{:.1} %</span>",
            100.0 * n as f64 / of as f64
        )
    };
    let zero = if n == 0 { " zero" } else { "" };
    format!("<td class=\"n{zero}\" data-k=\"{k}\" data-v=\"{n}\">{n}{share}</td>")
}

fn outcome_header(c: &OutcomeColumn) -> String {
    match c {
        OutcomeColumn::Outcome(o) if o == "lifted" => {
            "lifted<br><small>at full contact</small>".into()
        }
        OutcomeColumn::Outcome(o) => esc(o),
        OutcomeColumn::LiftedViaTimeout => {
            "lifted<br><small>rescued after the intermediate timeout</small>".into()
        }
    }
}

fn outcome_key(c: &OutcomeColumn) -> String {
    match c {
        OutcomeColumn::Outcome(o) => esc(o),
        OutcomeColumn::LiftedViaTimeout => "lifted_via_timeout".into(),
    }
}

fn outcomes(s: &mut String, f: &FileStudy) {
    let cmp = match &f.paired {
        Paired::Done(c) => Some(c),
        Paired::None(_) => None,
    };
    let lifted_rate = |c: &Comparison, v: &str| -> Option<(f64, f64)> {
        let k = c.outcomes.iter().position(|o| o == "lifted")?;
        let base = c.variants.iter().find(|x| x.variant == c.baseline)?;
        let me = c.variants.iter().find(|x| x.variant.as_str() == v)?;
        Some((me.rates[k], me.rates[k] - base.rates[k]))
    };
    write!(
        s,
        "<h3>Outcomes</h3>\n<div class=\"scroll\"><table class=\"outcomes\" data-scenario=\"{}\"><thead><tr><th>variant</th><th>runs</th>",
        esc(&f.name)
    ).expect(STRING);
    for c in &f.outcomes.columns {
        write!(s, "<th>{}</th>", outcome_header(c)).expect(STRING);
    }
    s.push_str("<th>intermediate timeouts<br><small>any outcome</small></th>");
    if let Some(c) = cmp {
        write!(
            s,
            "<th>lifted rate</th><th>lifted rate<br><small>− {}</small></th>",
            esc(c.baseline.as_str())
        )
        .expect(STRING);
    }
    s.push_str("</tr></thead><tbody>\n");
    for r in &f.outcomes.rows {
        write!(
            s,
            "<tr data-variant=\"{v}\"><th>{v}</th><td class=\"n\" data-k=\"runs\" data-v=\"{}\">{}</td>",
            r.runs,
            r.runs,
            v = esc(&r.variant)
        ).expect(STRING);
        for (c, n) in f.outcomes.columns.iter().zip(&r.counts) {
            s.push_str(&count_cell(&outcome_key(c), *n, r.runs));
        }
        s.push_str(&count_cell("timed_out", r.timed_out, r.runs));
        if let Some(c) = cmp {
            let (rate, diff) = lifted_rate(c, &r.variant).unzip();
            s.push_str(&cell("rate_lifted", rate, ""));
            s.push_str(&cell("rate_lifted_diff", diff, ""));
        }
        s.push_str("</tr>\n");
    }
    s.push_str("</tbody></table></div>\n");
}

fn quantiles(s: &mut String, f: &FileStudy) {
    if f.metrics.is_empty() {
        return;
    }
    write!(
        s,
        "<h3>Key metrics: median and p90 per variant</h3>\n<div class=\"scroll\"><table class=\"metrics\" data-scenario=\"{}\"><thead><tr><th rowspan=\"2\">metric</th>",
        esc(&f.name)
    ).expect(STRING);
    for v in &f.variants {
        write!(s, "<th colspan=\"3\">{}</th>", esc(v)).expect(STRING);
    }
    s.push_str("</tr><tr>");
    for _ in &f.variants {
        s.push_str("<th>n</th><th>median</th><th>p90</th>");
    }
    s.push_str("</tr></thead><tbody>\n");
    for m in &f.metrics {
        write!(
            s,
            "<tr data-metric=\"{0}\"><th><code>{0}</code>{1}</th>",
            m.metric,
            unit_text(m.metric)
        )
        .expect(STRING);
        for (v, q) in f.variants.iter().zip(&m.per_variant) {
            let at = format!(" data-variant=\"{}\"", esc(v));
            write!(
                s,
                "<td class=\"n\" data-k=\"n\"{at} data-v=\"{}\">{}</td>",
                q.n, q.n
            )
            .expect(STRING);
            s.push_str(&cell("median", q.median, &at));
            s.push_str(&cell("p90", q.p90, &at));
        }
        s.push_str("</tr>\n");
    }
    s.push_str("</tbody></table></div>\n");
}

fn paired(s: &mut String, f: &FileStudy, c: &Comparison) {
    let others: Vec<_> = c
        .variants
        .iter()
        .filter(|v| v.variant != c.baseline)
        .collect();
    write!(
        s,
        "<h3>Paired differences to <code>{b}</code></h3>\n<p class=\"note\">Median of variant − {b} over the runs that differ only in the variant (same point, configuration and seed), with its bootstrap 95 % interval; bold where the interval excludes 0.</p>\n<div class=\"scroll\"><table class=\"paired\" data-scenario=\"{n}\" data-baseline=\"{b}\"><thead><tr><th>metric</th>",
        b = esc(c.baseline.as_str()),
        n = esc(&f.name)
    ).expect(STRING);
    for v in &others {
        write!(
            s,
            "<th colspan=\"4\">{} − {}</th>",
            esc(v.variant.as_str()),
            esc(c.baseline.as_str())
        )
        .expect(STRING);
    }
    s.push_str("</tr></thead><tbody>\n");
    for m in &f.metrics {
        write!(
            s,
            "<tr data-metric=\"{0}\"><th><code>{0}</code>{1}</th>",
            m.metric,
            unit_text(m.metric)
        )
        .expect(STRING);
        for v in &others {
            let at = format!(" data-variant=\"{}\"", esc(v.variant.as_str()));
            let st = v.metrics.iter().find(|x| x.metric == m.metric);
            let d = st.and_then(|x| x.diff);
            let strong = d.is_some_and(|d| d.lo > 0.0 || d.hi < 0.0);
            let mut median = cell("diff_median", d.map(|d| d.median), &at);
            if strong {
                median = median.replacen("class=\"n\"", "class=\"n strong\"", 1);
            }
            s.push_str(&median);
            s.push_str(&cell("diff_lo", d.map(|d| d.lo), &at).replacen(
                "class=\"n",
                "class=\"n lo",
                1,
            ));
            s.push_str(&cell("diff_hi", d.map(|d| d.hi), &at).replacen(
                "class=\"n",
                "class=\"n hi",
                1,
            ));
            let pairs = st.map_or(0, |x| x.n_pairs);
            write!(
                s,
                "<td class=\"n pairs\" data-k=\"n_pairs\"{at} data-v=\"{pairs}\">{pairs} pairs</td>"
            )
            .expect(STRING);
        }
        s.push_str("</tr>\n");
    }
    s.push_str("</tbody></table></div>\n");
}

fn extreme_row(s: &mut String, sw: &Sweep, rank: usize, r: &ExtremeRun, metric: &str) {
    let cmd = format!(
        "refspread replay {} --run {} --out run-{}.html",
        sw.dir_arg, r.run_index, r.run_index
    );
    let trace = if sw.has_trace(r.run_index) {
        ""
    } else {
        " <span class=\"warn\">(no trace)</span>"
    };
    write!(
        s,
        "<tr data-metric=\"{metric}\" data-run=\"{}\"><td>{rank}</td>{}<td class=\"n\">{}</td><td>{}</td><td>{}</td><td>{}</td><td class=\"n\">{}</td>",
        r.run_index,
        cell("value", Some(r.value), ""),
        r.run_index,
        esc(&r.variant),
        esc(&r.outcome),
        esc(&r.config),
        r.seed_index
    ).expect(STRING);
    for x in &r.axes {
        write!(s, "<td class=\"n\">{}</td>", fmt_value(*x)).expect(STRING);
    }
    writeln!(
        s,
        "<td class=\"cmd\"><code class=\"cmd\">{}</code>{trace}</td></tr>",
        esc(&cmd)
    )
    .expect(STRING);
}

fn extremes(s: &mut String, sw: &Sweep, f: &FileStudy) {
    if f.extremes.is_empty() {
        return;
    }
    write!(
        s,
        "<h3>Most extreme runs</h3>\n<p class=\"note\">The {} largest values of each metric over all the file's runs. {}</p>\n<div class=\"scroll\"><table class=\"extremes\" data-scenario=\"{}\"><thead><tr><th>#</th><th>value</th><th>run</th><th>variant</th><th>outcome</th><th>configuration</th><th>seed</th>",
        super::study::TOP_RUNS,
        sw.trace_note(),
        esc(&f.name)
    ).expect(STRING);
    for (a, _) in &f.axes {
        write!(s, "<th><code>{}</code></th>", esc(a)).expect(STRING);
    }
    s.push_str("<th>see it</th></tr></thead>\n");
    for (metric, label, runs) in &f.extremes {
        writeln!(
            s,
            "<tbody><tr class=\"group\"><th colspan=\"{}\">{label} — <code>{metric}</code>{}</th></tr>",
            8 + f.axes.len(),
            unit_text(metric)
        ).expect(STRING);
        for (k, r) in runs.iter().enumerate() {
            extreme_row(s, sw, k + 1, r, metric);
        }
        s.push_str("</tbody>\n");
    }
    s.push_str("</table></div>\n");
}

fn figure_list(s: &mut String, sw: &Sweep, figs: &[Embedded]) {
    if figs.is_empty() {
        return;
    }
    s.push_str("<h3>Figures</h3>\n<div class=\"figs\">\n");
    for e in figs.iter().filter(|e| e.kept) {
        writeln!(
            s,
            "<figure class=\"fig\" data-figure=\"{stem}\" data-format=\"{}\">{}<figcaption>{} <span class=\"stem\">{stem}</span></figcaption></figure>",
            e.format,
            e.html,
            esc(&e.caption),
            stem = esc(&e.stem)
        ).expect(STRING);
    }
    s.push_str("</div>\n");
    let out: Vec<String> = figs
        .iter()
        .filter(|e| !e.kept)
        .map(|e| {
            format!(
                "<code>{}</code> ({:.1} MB)",
                esc(&e.stem),
                e.html.len() as f64 / 1e6
            )
        })
        .collect();
    if !out.is_empty() {
        writeln!(
            s,
            "<p class=\"note warn\">Left out to keep the page within {:.0} MB: {} (<code>refspread plot {}</code> draws every figure).</p>",
            sw.max_bytes as f64 / 1e6,
            out.join(", "),
            esc(&sw.dir_arg)
        ).expect(STRING);
    }
}

/// The `(name, reason)` of the figures `plot` did not draw, as a folded list.
fn skipped_list(s: &mut String, skipped: &[&(String, String)]) {
    if skipped.is_empty() {
        return;
    }
    write!(
        s,
        "<details class=\"skipped\"><summary>{} figure kinds not drawn for these runs</summary><ul>",
        skipped.len()
    ).expect(STRING);
    for (name, why) in skipped {
        write!(s, "<li><code>{}</code>: {}</li>", esc(name), esc(why)).expect(STRING);
    }
    s.push_str("</ul></details>\n");
}

fn describe(f: &FileStudy) -> String {
    let mut parts = vec![format!(
        "{} variant{} ({})",
        f.variants.len(),
        if f.variants.len() == 1 { "" } else { "s" },
        f.variants.join(", ")
    )];
    for (a, v) in &f.axes {
        let vals: Vec<String> = v.iter().map(|x| fmt_value(*x)).collect();
        let shown = if vals.len() > 8 {
            format!(
                "{} … {}",
                vals[..3].join(", "),
                vals[vals.len() - 2..].join(", ")
            )
        } else {
            vals.join(", ")
        };
        parts.push(format!(
            "<code>{}</code> ({} values: {shown})",
            esc(a),
            v.len()
        ));
    }
    parts.push(format!(
        "{} configuration{} ({})",
        f.configs.len(),
        if f.configs.len() == 1 { "" } else { "s" },
        esc(&f.configs.join(", "))
    ));
    parts.push(format!(
        "{} seed{}",
        f.seeds,
        if f.seeds == 1 { "" } else { "s" }
    ));
    format!("{} runs: {}", f.runs, parts.join(" × "))
}

fn section(s: &mut String, sw: &Sweep, f: &FileStudy, figs: &Figures, n: usize) {
    let file = sw
        .file_of(&f.name)
        .map(|p| format!(" <span class=\"path\">{}</span>", esc(p)))
        .unwrap_or_default();
    write!(
        s,
        "<section class=\"file\" id=\"file-{n}\" data-scenario=\"{name}\">\n<h2>{name}{file}</h2>\n<p class=\"meta\">{}</p>\n",
        describe(f),
        name = esc(&f.name)
    ).expect(STRING);
    if let Some(note) = &f.baseline_note {
        writeln!(s, "<p class=\"note warn\">{}</p>", esc(note)).expect(STRING);
    }
    outcomes(s, f);
    quantiles(s, f);
    if let Paired::Done(c) = &f.paired {
        paired(s, f, c);
    } else if let Paired::None(why) = &f.paired {
        writeln!(
            s,
            "<p class=\"note\">No paired differences: {}</p>",
            esc(why)
        )
        .expect(STRING);
    }
    extremes(s, sw, f);
    let mine = figs
        .by_file
        .get(&f.name)
        .map(Vec::as_slice)
        .unwrap_or_default();
    figure_list(s, sw, mine);
    let folder = format!("{}/", f.name);
    let skipped: Vec<_> = figs
        .skipped
        .iter()
        .filter(|(n, _)| n.starts_with(&folder) || (sw.files.len() == 1 && !n.contains('/')))
        .collect();
    skipped_list(s, &skipped);
    s.push_str("</section>\n");
}

fn header(s: &mut String, sw: &Sweep, studies: &[FileStudy], figs: &Figures) {
    writeln!(s, "<h1>Sweep <code>{}</code></h1>", esc(&sw.name)).expect(STRING);
    let total: usize = studies.iter().map(|f| f.runs).sum();
    write!(s, "<table class=\"about\"><tbody>").expect(STRING);
    let mut row = |k: &str, v: String| {
        write!(s, "<tr><th>{k}</th><td>{v}</td></tr>").expect(STRING);
    };
    row(
        "runs",
        format!(
            "{total} in {} scenario file{} (each file has its own section: no number{} pools files)",
            studies.len(),
            if studies.len() == 1 { "" } else { "s" },
            if figs.pooled { "" } else { " or figure" }
        ),
    );
    row("folder", format!("<code>{}</code>", esc(&sw.dir_arg)));
    for (k, v) in &sw.about {
        row(k, v.clone());
    }
    row(
        "statistics",
        format!(
            "quantiles interpolate linearly between order statistics (numpy's default); paired differences are <code>refspread compare</code>'s, over each file's runs alone: baseline <code>{}</code> unless a file lacks it, {} bootstrap resamples, seed {}",
            esc(sw.opts.baseline.as_str()),
            sw.opts.resamples,
            sw.opts.seed
        ),
    );
    s.push_str("</tbody></table></div>\n");
    if !sw.warnings.is_empty() {
        for w in &sw.warnings {
            writeln!(s, "<p class=\"note warn\">{}</p>", esc(w)).expect(STRING);
        }
    }
    s.push_str("<nav><table class=\"toc\"><thead><tr><th>scenario file</th><th>runs</th><th>variants</th><th>lifted</th></tr></thead><tbody>\n");
    for (n, f) in studies.iter().enumerate() {
        let lifted: usize = f
            .outcomes
            .rows
            .iter()
            .map(|r| {
                f.outcomes
                    .columns
                    .iter()
                    .zip(&r.counts)
                    .filter(|(c, _)| {
                        matches!(c, OutcomeColumn::LiftedViaTimeout)
                            || *c == &OutcomeColumn::Outcome("lifted".into())
                    })
                    .map(|(_, k)| k)
                    .sum::<usize>()
            })
            .sum();
        writeln!(
            s,
            "<tr><td><a href=\"#file-{n}\">{}</a></td><td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{:.1} %</td></tr>",
            esc(&f.name),
            f.runs,
            f.variants.len(),
            100.0 * lifted as f64 / f.runs.max(1) as f64
        ).expect(STRING);
    }
    s.push_str("</tbody></table></nav>\n");
}

/// The whole page.
pub fn page(sw: &Sweep, studies: &[FileStudy], figs: &Figures) -> String {
    let mut s = String::new();
    header(&mut s, sw, studies, figs);
    for (n, f) in studies.iter().enumerate() {
        section(&mut s, sw, f, figs, n);
    }
    if !figs.across.is_empty() {
        if figs.pooled {
            writeln!(
                s,
                "<section class=\"file\" id=\"across\">\n<h2>Figures of all the files together</h2>\n<p class=\"meta warn\"><code>refspread plot</code> drew these figures over the runs of all {} files together: unlike the tables above, they pool the files' runs.</p>",
                sw.files.len()
            ).expect(STRING);
        } else {
            s.push_str("<section class=\"file\" id=\"across\">\n<h2>Across the scenario files</h2>\n<p class=\"meta\">Figures that compare the files by design.</p>\n");
        }
        figure_list(&mut s, sw, &figs.across);
        s.push_str("</section>\n");
    }
    let general: Vec<_> = figs
        .skipped
        .iter()
        .filter(|(n, _)| !n.contains('/') && sw.files.len() > 1)
        .collect();
    if !general.is_empty() || !figs.notes.is_empty() {
        s.push_str("<section class=\"file\" id=\"notes\"><h2>Notes</h2>\n");
        skipped_list(&mut s, &general);
        for n in &figs.notes {
            writeln!(s, "<p class=\"note\">{}</p>", esc(n)).expect(STRING);
        }
        s.push_str("</section>\n");
    }
    PAGE.replace("{{TITLE}}", &esc(&format!("refspread report: {}", sw.name)))
        .replace("{{BODY}}", &s)
}
