//! `refspread report`: the page of a real two-file sweep is one self-contained file whose
//! numbers are `refspread compare`'s for each file alone (file by file, never pooled), whose p90
//! and extreme runs are those of runs.parquet, whose replay commands work, and which, when a
//! `chromium` binary is on PATH, opens in headless Chromium without a script error, with its
//! tables, and with a screenshot that decodes and is not blank (skipped, saying why, without
//! one). The bad inputs name the folder and write nothing.

mod common;

use common::chromium;
use refspread::plot::data::Frame;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_refspread")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("refspread-report-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn cli(args: &[&str]) -> Output {
    Command::new(bin()).args(args).output().unwrap()
}

fn ok(o: &Output) -> String {
    assert!(
        o.status.success(),
        "failed: {}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The page must open offline: no address, no external resource, only `data:` sources.
fn assert_self_contained(html: &str) {
    assert!(
        !html.contains("http://"),
        "the page names an http:// address"
    );
    assert!(
        !html.contains("https://"),
        "the page names an https:// address"
    );
    assert!(!html.contains("@import"), "the page imports a style sheet");
    assert!(!html.contains("<link"), "the page links a resource");
    assert!(!html.contains("url(") || !html.contains("url(http"));
    for (i, _) in html.match_indices("src=\"") {
        assert!(
            html[i + 5..].starts_with("data:image/"),
            "a source that is not a data: URI: {}",
            &html[i..(i + 60).min(html.len())]
        );
    }
    assert!(html.contains("window.onerror"));
}

/// The attributes of every `<td …>` of the tables of class `class` in the section of
/// `scenario`, with the `data-metric` of their row: `(row metric, attributes)`.
fn cells(html: &str, scenario: &str, class: &str) -> Vec<(String, HashMap<String, String>)> {
    let section = html
        .split("<section class=\"file\" id=")
        .find(|sec| sec.contains(&format!("data-scenario=\"{scenario}\">")))
        .unwrap_or_else(|| panic!("no section of `{scenario}`"));
    let open = format!("<table class=\"{class}\" data-scenario=\"{scenario}\"");
    let a = section
        .find(&open)
        .unwrap_or_else(|| panic!("no {class} table for `{scenario}`"));
    let table = &section[a..a + section[a..].find("</table>").unwrap()];
    let mut out = Vec::new();
    for row in table.split("<tr").skip(1) {
        let metric = attrs(row).remove("data-metric").unwrap_or_default();
        for td in row.split("<td").skip(1) {
            out.push((metric.clone(), attrs(td)));
        }
    }
    out
}

/// `key="value"` pairs of a tag's text up to its `>`.
fn attrs(tag: &str) -> HashMap<String, String> {
    let head = &tag[..tag.find('>').unwrap_or(tag.len())];
    let mut m = HashMap::new();
    let mut rest = head;
    while let Some(eq) = rest.find("=\"") {
        let key = rest[..eq].rsplit(' ').next().unwrap().to_string();
        let after = &rest[eq + 2..];
        let end = after.find('"').unwrap();
        m.insert(key, after[..end].to_string());
        rest = &after[end + 1..];
    }
    m
}

/// compare.parquet as `(variant, metric) → (column → value)`.
fn compare_table(path: &Path) -> HashMap<(String, String), HashMap<&'static str, f64>> {
    let f = Frame::read(path).unwrap();
    let variant = f.str("variant").unwrap();
    let metric = f.str("metric").unwrap();
    let cols = [
        "n",
        "median",
        "p95",
        "n_pairs",
        "diff_median",
        "diff_lo",
        "diff_hi",
    ];
    let vals: Vec<Vec<f64>> = cols.iter().map(|c| f.f64(c).unwrap()).collect();
    let mut m = HashMap::new();
    for i in 0..f.height() {
        let row = cols.iter().zip(&vals).map(|(c, v)| (*c, v[i])).collect();
        m.insert((variant[i].clone(), metric[i].clone()), row);
    }
    m
}

/// numpy's default (linear) quantile of the finite values.
fn np_quantile(v: &[f64], p: f64) -> Option<f64> {
    let mut x: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if x.is_empty() {
        return None;
    }
    x.sort_by(f64::total_cmp);
    let h = p * (x.len() - 1) as f64;
    let (lo, hi) = (h.floor() as usize, h.ceil() as usize);
    Some(x[lo] + (h - lo as f64) * (x[hi] - x[lo]))
}

/// Every number of the `scenario` section equals `compare`'s over that file alone
/// (`compare_dir`: a sweep of the file alone, compared with `baseline`), and its p90 and
/// extremes are those of the file's runs.
fn section_equals_compare(html: &str, scenario: &str, alone: &Path, baseline: &str) {
    ok(&cli(&["compare", s(alone), "--baseline", baseline]));
    let cmp = compare_table(&alone.join("compare.parquet"));
    let runs = Frame::read(&alone.join("runs.parquet")).unwrap();
    let variant = runs.str("variant").unwrap();
    let mut checked = 0;
    let value = |a: &HashMap<String, String>| a.get("data-v").map(|v| v.parse::<f64>().unwrap());
    let exact = |what: &str, page: Option<f64>, want: f64| match page {
        Some(p) => assert_eq!(
            p.to_bits(),
            want.to_bits(),
            "{what}: page {p}, compare {want}"
        ),
        None => assert!(
            want.is_nan(),
            "{what}: the page has no value, compare {want}"
        ),
    };
    for (metric, a) in cells(html, scenario, "paired") {
        let v = a["data-variant"].clone();
        let row = &cmp[&(v.clone(), metric.clone())];
        let k = a["data-k"].as_str();
        let what = format!("{scenario} {v} {metric} {k}");
        exact(&what, value(&a), row[k]);
        checked += 1;
    }
    for (metric, a) in cells(html, scenario, "metrics") {
        let v = a["data-variant"].clone();
        let k = a["data-k"].as_str();
        let what = format!("{scenario} {v} {metric} {k}");
        match k {
            "n" | "median" => exact(&what, value(&a), cmp[&(v.clone(), metric.clone())][k]),
            "p90" => {
                let col = runs.f64(&metric).unwrap();
                let mine: Vec<f64> = (0..col.len())
                    .filter(|&i| variant[i] == v)
                    .map(|i| col[i])
                    .collect();
                let want = np_quantile(&mine, 0.9).unwrap_or(f64::NAN);
                match value(&a) {
                    Some(p) => assert!(
                        (p - want).abs() <= 1e-12 * want.abs().max(1e-12),
                        "{what}: page {p}, runs.parquet {want}"
                    ),
                    None => assert!(want.is_nan(), "{what}"),
                }
            }
            _ => panic!("unexpected cell {k}"),
        }
        checked += 1;
    }
    for (_, a) in cells(html, scenario, "outcomes") {
        let v = match a.get("data-variant") {
            Some(v) => v.clone(),
            None => continue,
        };
        if a["data-k"] == "rate_lifted" {
            exact(
                &format!("{scenario} {v} rate_lifted"),
                value(&a),
                cmp[&(v.clone(), "rate_lifted".into())]["median"],
            );
            checked += 1;
        }
    }
    assert!(checked > 20, "{scenario}: only {checked} numbers checked");
    // the largest peak |tau|/tau_max of the file
    let ratio = runs.f64("peak_tau_ratio").unwrap();
    let top = ratio
        .iter()
        .copied()
        .filter(|x| x.is_finite())
        .fold(f64::NEG_INFINITY, f64::max);
    let ex = cells(html, scenario, "extremes");
    let first = ex
        .iter()
        .find(|(m, a)| {
            m == "peak_tau_ratio" && a.get("data-k").map(String::as_str) == Some("value")
        })
        .expect("an extreme run of peak_tau_ratio");
    assert_eq!(value(&first.1).unwrap(), top);
}

#[test]
fn report_of_a_two_file_sweep_equals_compare_file_by_file_and_opens_in_chromium() {
    let d = tmp("two");
    let two = d.join("two");
    let err = ok(&cli(&[
        "sweep",
        "scenarios/ci.toml",
        "scenarios/thesis.toml",
        "--traces",
        "--out",
        s(&two),
    ]));
    // `sweep` ends with the command of the page
    assert!(
        err.contains(&format!("refspread report {}", two.display())),
        "sweep does not print the report command: {err}"
    );
    let ci = d.join("ci");
    ok(&cli(&["sweep", "scenarios/ci.toml", "--out", s(&ci)]));
    let thesis = d.join("thesis");
    ok(&cli(&[
        "sweep",
        "scenarios/thesis.toml",
        "--out",
        s(&thesis),
    ]));

    let o = cli(&["report", s(&two)]);
    ok(&o);
    let page = two.join("report.html");
    let html = std::fs::read_to_string(&page).unwrap();
    println!("report page of 39 runs with traces: {} bytes", html.len());
    assert_self_contained(&html);
    assert!(html.len() < 20_000_000);
    // one section per file, in run order
    let a = html.find("data-scenario=\"ci\">").expect("the ci section");
    let b = html
        .find("data-scenario=\"thesis\">")
        .expect("the thesis section");
    assert!(a < b);
    section_equals_compare(&html, "ci", &ci, "no-rs");
    section_equals_compare(&html, "thesis", &thesis, "open-loop");
    // ci has no open-loop: its baseline is its first variant, and the page says so
    assert!(html.contains("baseline `open-loop` is not among this file's variants"));
    // the outcome counts add up to the runs of each variant
    for (_, a) in cells(&html, "thesis", "outcomes") {
        if a.get("data-k").map(String::as_str) == Some("runs") {
            assert_eq!(a["data-v"], "7");
        }
    }
    assert!(html.contains("<figure class=\"fig\""), "no figure embedded");
    // figures drawn over both files' runs together are said to pool them; otherwise each
    // file's figures sit in its own section
    if html.contains("Figures of all the files together") {
        assert!(html.contains("they pool the files' runs"));
        assert!(!html.contains("no number or figure pools files"));
    } else {
        assert!(html.contains("no number or figure pools files"));
        for name in ["ci", "thesis"] {
            let sec = html
                .split("<section class=\"file\" id=")
                .find(|sec| sec.contains(&format!("data-scenario=\"{name}\">")))
                .unwrap();
            assert!(sec.contains("<figure class=\"fig\""), "no figure of {name}");
        }
    }
    // the replay command of the first extreme run works as printed
    let i = html.find("refspread replay ").unwrap();
    let cmd = &html[i..i + html[i..].find('<').unwrap()];
    let words: Vec<&str> = cmd.split_whitespace().skip(1).collect();
    let replay = d.join(words.last().unwrap());
    let mut args = words.clone();
    *args.last_mut().unwrap() = s(&replay);
    ok(&cli(&args));
    assert!(replay.is_file());
    // the same input gives the same page
    let again = d.join("again.html");
    ok(&cli(&["report", s(&two), "--out", s(&again)]));
    assert!(
        std::fs::read(&again).unwrap() == html.as_bytes(),
        "two reports of one sweep differ"
    );
    // a size limit: figures left out, and named, to keep within it
    let small = d.join("small.html");
    ok(&cli(&[
        "report",
        s(&two),
        "--out",
        s(&small),
        "--max-mb",
        "1",
    ]));
    let small = std::fs::read_to_string(&small).unwrap();
    assert!(
        small.len() <= 1_000_000,
        "{} bytes over the 1 MB limit",
        small.len()
    );
    assert!(small.contains("Left out to keep the page within 1 MB"));
    assert!(
        small.contains("<figure class=\"fig\""),
        "no figure left within 1 MB"
    );
    browser_check(&page, &d);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn bad_inputs_name_the_folder_and_write_nothing() {
    let d = tmp("bad");
    let out = d.join("r.html");
    let empty = d.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let o = cli(&["report", s(&empty), "--out", s(&out)]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains(s(&empty)) && err.contains("runs.parquet"),
        "{err}"
    );
    assert!(!out.exists());
    // a shard's folder: parts only
    std::fs::create_dir_all(empty.join("parts")).unwrap();
    let o = cli(&["report", s(&empty), "--out", s(&out)]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("merge"));
    assert!(!out.exists());
    // a baseline that is no variant: the page says so and keeps going with the file's first
    let sw = d.join("sweep");
    ok(&cli(&[
        "sweep",
        "scenarios/ci.toml",
        "--runner",
        "synthetic",
        "--out",
        s(&sw),
    ]));
    let o = cli(&[
        "report",
        s(&sw),
        "--out",
        s(&out),
        "--baseline",
        "feedforward",
        "--no-figures",
    ]);
    ok(&o);
    let html = std::fs::read_to_string(&out).unwrap();
    assert!(html.contains("data-baseline=\"feedforward\""));
    assert!(!html.contains("<figure"));
    // no trace recorded: the page says what replay needs
    assert!(html.contains("recorded without <code>--traces</code>"));
    // a size limit that is no size is refused, and nothing is written
    let gone = d.join("none.html");
    for bad in ["0", "-1", "nan", "inf", "lots"] {
        let o = cli(&[
            "report",
            s(&sw),
            "--out",
            s(&gone),
            &format!("--max-mb={bad}"),
        ]);
        assert!(!o.status.success(), "--max-mb={bad} accepted");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("--max-mb"), "--max-mb={bad}: {err}");
        assert!(!gone.exists(), "--max-mb={bad} wrote a page");
    }
    // a limit the tables alone pass: the page is written, and the user told
    let o = cli(&["report", s(&sw), "--out", s(&gone), "--max-mb", "0.001"]);
    let err = ok(&o);
    assert!(
        err.contains("over the 0.001 MB limit"),
        "no warning of the passed limit: {err}"
    );
    assert!(gone.is_file());
    let _ = std::fs::remove_dir_all(&d);
}

/// The page in headless Chromium: a screenshot that decodes and is not blank, and a DOM with
/// the page's ready marker, its tables and figures, and no error marker.
fn browser_check(page: &Path, dir: &Path) {
    let shown = match chromium::open(&chromium::file_url(page, ""), (1280, 2000), dir) {
        Ok(s) => s,
        Err(why) => {
            println!("SKIPPED the browser check: {why}");
            return;
        }
    };
    let img = &shown.shot;
    let mut colours = std::collections::HashSet::new();
    let mut ink = 0usize;
    for p in img.pixels() {
        let [r, g, b] = p.0;
        colours.insert((r >> 3, g >> 3, b >> 3));
        if (r as u32 + g as u32 + b as u32) < 300 {
            ink += 1;
        }
    }
    println!(
        "screenshot: {} colour bins, {ink} dark pixels",
        colours.len()
    );
    assert!(colours.len() > 20, "the screenshot looks blank");
    assert!(ink > 5000, "the screenshot shows no text");

    let text = match shown.dom {
        Ok(t) => t,
        Err(why) => {
            println!("SKIPPED the DOM check: {why}");
            return;
        }
    };
    assert!(
        !text.contains("REPORT-ERROR"),
        "the page logged a script error: {}",
        text.lines()
            .find(|l| l.contains("REPORT-ERROR"))
            .unwrap_or("")
    );
    assert!(
        text.contains("data-report=\"ready\""),
        "the page script did not finish"
    );
    for class in ["outcomes", "metrics", "paired", "extremes"] {
        assert!(
            text.contains(&format!("<table class=\"{class}\"")),
            "the DOM has no {class} table"
        );
    }
    let figures = text
        .split("data-figures=\"")
        .nth(1)
        .and_then(|t| t[..t.find('"')?].parse::<usize>().ok())
        .expect("the figure count");
    assert!(figures > 0, "no figure in the DOM");
}
