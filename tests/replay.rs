//! `refspread replay`: a real run → one self-contained HTML page (size, no fetch), the bad
//! inputs, a sweep run with a ghost, and, when a `chromium` binary is on PATH, the page opened
//! in headless Chromium at `#t=1.0` (screenshot decodes and shows the scene, no script error).
//! Without a usable Chromium the browser check prints why it skipped and passes.

mod common;

use common::chromium;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_refspread")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("refspread-replay-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn cli(args: &[&str]) -> Output {
    Command::new(bin()).args(args).output().unwrap()
}

fn ok(o: &Output) {
    assert!(
        o.status.success(),
        "failed: {}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The page must open offline: no network fetch, no external resource.
fn assert_self_contained(html: &str) {
    assert!(
        !html.contains("http://"),
        "the page names an http:// address"
    );
    assert!(
        !html.contains("https://"),
        "the page names an https:// address"
    );
    assert!(!html.contains("src="), "the page has a src= attribute");
    assert!(!html.contains("@import"), "the page imports a style sheet");
    assert!(html.contains("window.onerror"));
}

#[test]
fn replay_of_a_two_second_run_is_one_small_self_contained_page_and_opens_in_chromium() {
    let d = tmp("run");
    let run = d.join("run");
    ok(&cli(&["run", "scenarios/thesis.toml", "--out", s(&run)]));
    let page = d.join("replay.html");
    let o = cli(&["replay", s(&run), "--out", s(&page)]);
    ok(&o);
    let html = std::fs::read_to_string(&page).unwrap();
    let size = html.len();
    println!("replay page of a 2 s run: {size} bytes");
    assert!(size <= 15 * 1024 * 1024, "page too large: {size} bytes");
    assert!(size > 10_000, "page suspiciously small: {size} bytes");
    assert_self_contained(&html);
    assert!(html.contains("\"scenario\":\"thesis\""));
    pads_match_the_trace(&html, &run.join("trace.parquet"));
    browser_check(&page, &d);

    // with a ghost: the same run folder compared with itself
    let page2 = d.join("ghost.html");
    ok(&cli(&[
        "replay",
        s(&run),
        "--compare",
        s(&run),
        "--out",
        s(&page2),
    ]));
    let html2 = std::fs::read_to_string(&page2).unwrap();
    assert_self_contained(&html2);
    assert!(html2.len() > size);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn bad_inputs_name_the_folder_and_the_flag_and_write_nothing() {
    let d = tmp("bad");
    let empty = d.join("empty-run");
    std::fs::create_dir_all(&empty).unwrap();
    let out = d.join("x.html");
    let o = cli(&["replay", s(&empty), "--out", s(&out)]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains(s(&empty)),
        "error does not name the folder: {err}"
    );
    assert!(
        err.contains("--traces"),
        "error does not name --traces: {err}"
    );
    assert!(!out.exists());

    // a sweep with traces: a run with its paired variant as the ghost
    let sw = d.join("sweep");
    ok(&cli(&[
        "sweep",
        "scenarios/ci.toml",
        "--traces",
        "--threads",
        "1",
        "--out",
        s(&sw),
    ]));
    let page = d.join("sweep.html");
    let o = cli(&[
        "replay",
        s(&sw),
        "--run",
        "0",
        "--compare-variant",
        "feedforward",
        "--out",
        s(&page),
    ]);
    ok(&o);
    let html = std::fs::read_to_string(&page).unwrap();
    assert_self_contained(&html);
    assert!(html.contains("\"variant\":\"no-rs\""));
    assert!(html.contains("\"variant\":\"feedforward\""));

    // a sweep folder without --run
    let o = cli(&["replay", s(&sw), "--out", s(&out)]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--run"));

    // a sweep run without its trace (as if recorded without --traces)
    std::fs::remove_file(sw.join("traces").join("run-000001.parquet")).unwrap();
    let o = cli(&["replay", s(&sw), "--run", "1", "--out", s(&out)]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains(s(&sw)),
        "error does not name the folder: {err}"
    );
    assert!(
        err.contains("--traces"),
        "error does not name --traces: {err}"
    );
    assert!(!out.exists());
    let _ = std::fs::remove_dir_all(&d);
}

/// The page's frame data: the embedded JSON object.
fn page_data(html: &str) -> serde_json::Value {
    let start_tag = "<script id=\"replay-data\" type=\"application/json\">";
    let a = html.find(start_tag).expect("data script") + start_tag.len();
    let b = a + html[a..].find("</script>").expect("end of the data script");
    serde_json::from_str(&html[a..b]).expect("the frame data is JSON")
}

/// The pad centres the page holds (recomputed by the model's FK from the recorded q) are the
/// recorded pad positions, to the 0.1 mm quantisation; every step near the impact is kept.
fn pads_match_the_trace(html: &str, trace: &Path) {
    let data = page_data(html);
    let layout = &data["layout"];
    let scale = layout["pos_scale"].as_f64().unwrap();
    let run = &data["main"];
    let ts: Vec<f64> = run["frames"]["t"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap() * 1e-6)
        .collect();
    let rows = run["frames"]["f"].as_array().unwrap();
    assert_eq!(ts.len(), rows.len());
    let tr = refspread::plot::data::Frame::read(trace).unwrap();
    let t = tr.f64("t").unwrap();
    assert!(rows.len() < t.len() / 2, "frames are not decimated");
    let t1 = run["markers"]["t1"].as_f64().unwrap();
    let near = t
        .iter()
        .filter(|x| **x >= t1 - 0.020 + 1e-9 && **x <= t1 + 0.100 - 1e-9)
        .count();
    let kept = ts
        .iter()
        .filter(|x| **x >= t1 - 0.020 + 1e-9 && **x <= t1 + 0.100 - 1e-9)
        .count();
    assert_eq!(kept, near, "a step near the impact was dropped");
    for (a, arm) in ["kuka1", "kuka2"].iter().enumerate() {
        let off = layout["arm_offset"][a].as_u64().unwrap() as usize + 21;
        let cols: Vec<Vec<f64>> = ["x", "y", "z"]
            .iter()
            .map(|c| tr.f64(&format!("{arm}_pos_{c}")).unwrap())
            .collect();
        let mut worst: f64 = 0.0;
        for (row, tt) in rows.iter().zip(&ts) {
            let k = t.iter().position(|x| (x - tt).abs() < 5e-7).unwrap();
            for c in 0..3 {
                let v = row[off + c].as_f64().unwrap() / scale;
                worst = worst.max((v - cols[c][k]).abs());
            }
        }
        assert!(
            worst <= 0.6 / scale,
            "{arm}: pad centre {worst} m off the trace"
        );
    }
}

/// The page in headless Chromium at `#t=1.0`: a screenshot that decodes and shows the scene,
/// and a DOM with the page's ready marker, the jumped-to time and no error marker.
fn browser_check(page: &Path, dir: &Path) {
    let shown = match chromium::open(&chromium::file_url(page, "#t=1.0"), (1200, 800), dir) {
        Ok(s) => s,
        Err(why) => {
            println!("SKIPPED the browser check: {why}");
            return;
        }
    };
    let img = &shown.shot;
    let mut warm = 0usize;
    let mut colours = std::collections::HashSet::new();
    for p in img.pixels() {
        let [r, g, b] = p.0;
        colours.insert((r >> 3, g >> 3, b >> 3));
        // the box and the kuka1 arm: warm, saturated pixels
        if r as i32 > g as i32 + 30 && g as i32 > b as i32 + 20 {
            warm += 1;
        }
    }
    println!(
        "screenshot: {} colour bins, {warm} warm pixels",
        colours.len()
    );
    assert!(colours.len() > 50, "the screenshot looks blank");
    assert!(
        warm > 2000,
        "the screenshot does not show the box and the arm"
    );

    let text = match shown.dom {
        Ok(t) => t,
        Err(why) => {
            println!("SKIPPED the DOM check: {why}");
            return;
        }
    };
    assert!(
        !text.contains("REPLAY-ERROR"),
        "the page logged a script error: {}",
        text.lines()
            .find(|l| l.contains("REPLAY-ERROR"))
            .unwrap_or("")
    );
    assert!(
        text.contains("data-replay=\"ready\""),
        "the page script did not finish"
    );
    assert!(
        text.contains("data-t=\"1.0000\""),
        "the page did not jump to #t=1.0"
    );
}
