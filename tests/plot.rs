//! `refspread plot`: every figure kind renders from a small sweep folder (the real extended
//! references, plus schema-correct synthetic traces and runs table with impacts and mode
//! switches, which the closed loop does not produce yet), and each file is a valid, non-blank
//! image. A second test plots a short real closed-loop run.

use refspread::outcome::Outcome;
use refspread::output::Table;
use refspread::plot::palette::outcome_color;
use refspread::plot::{plot_dir_report, Format, FIGURES};
use std::path::{Path, PathBuf};

const ARMS: [&str; 2] = ["kuka1", "kuka2"];
const XYZ: [&str; 3] = ["x", "y", "z"];

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("refspread-plot-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn thesis_scenario() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/thesis.toml")
}

/// A trace with the columns of `refspread run` (src/cli/run.rs): the arms converge from an
/// offset `c` to a reference, hit the box at `t1` (velocity jump), an intermediate mode until
/// `t1 + 0.02`, then post. The `no-rs` variant's error peaks between `t1` and τ.
fn synthetic_trace(c: f64, t1: f64, variant: &str, tau: f64) -> Table {
    let n = 1300;
    let t: Vec<f64> = (0..n).map(|k| k as f64 * 1e-3).collect();
    let t3 = t1 + 0.02;
    let mode: Vec<String> = t
        .iter()
        .map(|&s| {
            if s < t1 {
                "ante"
            } else if s < t3 {
                "intermediate"
            } else {
                "post"
            }
        })
        .map(String::from)
        .collect();
    let decay = |s: f64| c * (-8.0 * s).exp();
    let mut tb = Table::new();
    tb.f64("t", t.clone()).str("mode", mode);
    for (a, arm) in ARMS.iter().enumerate() {
        let sign = if a == 0 { 1.0 } else { -1.0 };
        for j in 0..7 {
            let q = t
                .iter()
                .map(|&s| 0.1 * j as f64 + sign * 0.3 * s + decay(s) * (1.0 + 0.1 * j as f64))
                .collect();
            tb.f64(&format!("{arm}_q_{j}"), q);
            tb.f64(&format!("{arm}_dq_{j}"), vec![0.3 * sign; n]);
            tb.f64(
                &format!("{arm}_tau_{j}"),
                t.iter().map(|&s| 10.0 * (s * 3.0).sin()).collect(),
            );
        }
        for (k, x) in XYZ.iter().enumerate() {
            let r = |s: f64| 0.3 * (k as f64 + 1.0) * sign * (1.0 - s) + 0.05 * s * s;
            let pos: Vec<f64> = t
                .iter()
                .map(|&s| r(s) + decay(s) * (k as f64 - 1.0))
                .collect();
            let vel: Vec<f64> = t
                .iter()
                .map(|&s| if s < t1 { -0.3 * sign } else { 0.1 * k as f64 })
                .collect();
            let angvel: Vec<f64> = t
                .iter()
                .map(|&s| if s < t1 { 0.0 } else { 0.02 * sign })
                .collect();
            let dir: Vec<f64> = t
                .iter()
                .map(|&s| 0.5 * (s + k as f64).cos() + decay(s) * 0.2)
                .collect();
            let dirvel: Vec<f64> = t
                .iter()
                .map(|&s| if s < t1 { 0.2 * sign } else { -0.05 })
                .collect();
            tb.f64(&format!("{arm}_pos_{x}"), pos);
            tb.f64(&format!("{arm}_vel_{x}"), vel);
            tb.f64(&format!("{arm}_angvel_{x}"), angvel);
            tb.f64(&format!("{arm}_dir_{x}"), dir);
            tb.f64(&format!("{arm}_dirvel_{x}"), dirvel);
            tb.f64(
                &format!("ref_{arm}_pos_{x}"),
                t.iter().map(|&s| r(s)).collect(),
            );
            tb.f64(
                &format!("ref_{arm}_dir_{x}"),
                t.iter().map(|&s| 0.5 * (s + k as f64).cos()).collect(),
            );
        }
        let err = |s: f64| {
            let base = decay(s).abs() + 1e-4;
            let peaking = variant == "no-rs" && s >= t1.min(tau) && s < t1.max(tau);
            base + if peaking { 0.05 } else { 0.0 }
        };
        tb.f64(
            &format!("{arm}_pos_err"),
            t.iter().map(|&s| err(s)).collect(),
        );
        tb.f64(
            &format!("{arm}_ori_err"),
            t.iter().map(|&s| 0.5 * err(s)).collect(),
        );
        tb.f64(
            &format!("{arm}_dir_err"),
            t.iter().map(|&s| 2.0 * err(s)).collect(),
        );
    }
    for x in XYZ {
        tb.f64(&format!("box_pos_{x}"), vec![0.0; n]);
        tb.f64(
            &format!("box_vel_{x}"),
            t.iter().map(|&s| if s < t1 { 0.0 } else { 0.1 }).collect(),
        );
    }
    // contacts: kuka1 touches at t1 (one point, then a line), kuka2 5 ms later, both in surface
    // contact from t3; the QP's normal force in post
    for (a, arm) in ARMS.iter().enumerate() {
        let on = t1 + 0.005 * a as f64;
        let points: Vec<i64> = t
            .iter()
            .map(|&s| {
                if s < on {
                    0
                } else if s < t3 {
                    1 + ((s - on) / 0.008) as i64 % 2
                } else {
                    4
                }
            })
            .collect();
        let normal: Vec<f64> = t
            .iter()
            .map(|&s| {
                if s < on {
                    0.0
                } else if s < t3 {
                    400.0 * (-(s - on) / 0.004).exp() + 5.0
                } else {
                    30.0
                }
            })
            .collect();
        let tangential = normal.iter().map(|f| 0.2 * f).collect();
        let planned = t
            .iter()
            .map(|&s| if s < t3 { f64::NAN } else { 30.0 })
            .collect();
        tb.f64(&format!("{arm}_contact_normal_force"), normal)
            .f64(&format!("{arm}_contact_tangential_force"), tangential)
            .i64(&format!("{arm}_contact_points"), points)
            .f64(&format!("{arm}_qp_normal_force"), planned);
    }
    // the box's post-impact reference and errors (NaN before the post-impact mode)
    let post = |v: f64| -> Vec<f64> {
        t.iter()
            .map(|&s| if s < t3 { f64::NAN } else { v + 0.2 * (s - t3) })
            .collect()
    };
    for x in XYZ {
        tb.f64(&format!("ref_box_pos_{x}"), post(0.0));
        tb.f64(&format!("box_angvel_{x}"), vec![0.0; n]);
    }
    tb.f64("box_pos_err", post(0.001))
        .f64("box_ori_err", post(0.002));
    for arm in ARMS {
        tb.f64(
            &format!("{arm}_force_target"),
            post(30.0).iter().map(|x| x.signum() * 30.0).collect(),
        );
    }
    // two impact events' maps, compared at t1 + 5 ms and at t3
    let rows = [
        ((t1 + 0.005) * 1e3).round() as usize,
        (t3 * 1e3).round() as usize,
    ];
    let at = |v: [f64; 2]| -> Vec<f64> {
        (0..n)
            .map(|k| rows.iter().position(|&r| r == k).map_or(f64::NAN, |i| v[i]))
            .collect()
    };
    tb.i64(
        "impact_map_event",
        (0..n)
            .map(|k| {
                rows.iter()
                    .position(|&r| r == k)
                    .map_or(0, |i| i as i64 + 1)
            })
            .collect(),
    );
    tb.f64("impact_map_t_start", at([t1 - 0.001, t1 + 0.005]))
        .f64("impact_map_energy_err", at([0.2, 0.01]));
    for arm in ARMS {
        for j in 0..7 {
            tb.f64(&format!("impact_map_{arm}_dq_{j}"), at([0.25, 0.31]));
        }
    }
    for q in ["vel", "angvel"] {
        for x in XYZ {
            tb.f64(&format!("impact_map_box_{q}_{x}"), at([0.08, 0.11]));
        }
    }
    tb.i64("qp_status", vec![0; n])
        .i64("qp_iterations", vec![9; n])
        .f64("qp_solve_us", vec![150.0; n]);
    // the fed-back error (error_peaking): no-rs's peaks on [min(t1, τ), max(t1, τ)], an
    // intermediate mode feeds back nothing
    let fed_back = |s: f64| match variant {
        "no-rs" if s >= t1.min(tau) && s < t1.max(tau) => 0.3,
        "no-rs" => 0.01,
        _ if s >= t1 && s < t3 => 0.0,
        _ => 0.01,
    };
    tb.f64("feedback_vel_err", t.iter().map(|&s| fed_back(s)).collect())
        .f64(
            "feedback_pos_err",
            t.iter().map(|&s| 0.02 * fed_back(s)).collect(),
        );
    tb
}

/// Outcome of run `i` of the small sweep: mostly lifted, some task failures, one error.
fn small_sweep_outcome(i: i64) -> &'static str {
    match i {
        7 => "slipped",
        8 | 9 => "off_target",
        10 => "error",
        _ => "lifted",
    }
}

/// A small sweep folder: runs.parquet (the schema of src/sweep/table.rs), traces/, a
/// manifest with τ, the real reference.parquet, and a run folder without the direction task.
fn small_sweep(dir: &Path) {
    refspread::cli::reference::run(&thesis_scenario(), dir).unwrap();
    let tau = 1.0;
    let configs = [("nominal", 0.0, 0.985), ("p1", 0.3, 1.03)];
    let variants = ["open-loop", "no-rs", "feedforward"];
    let mut cols: Vec<Vec<Option<f64>>> = vec![Vec::new(); refspread::sweep::METRICS.len()];
    let (mut idx, mut scen, mut conf, mut var, mut out, mut mass) =
        (vec![], vec![], vec![], vec![], vec![], vec![]);
    let mut speed = vec![];
    let mut i = 0i64;
    for (seed, m) in [(0u64, 1.5), (1, 3.0)] {
        for (config, c, t1) in configs {
            for (v, variant) in variants.iter().enumerate() {
                let t1 = t1 + 0.004 * seed as f64;
                if seed == 0 {
                    synthetic_trace(c, t1, variant, tau)
                        .write_parquet(&dir.join(format!("traces/run-{i:06}.parquet")))
                        .unwrap();
                }
                idx.push(i);
                scen.push("thesis".to_string());
                conf.push(config.to_string());
                var.push(variant.to_string());
                mass.push(Some(m));
                // a second axis (robustness_map): the impact speed per configuration
                speed.push(Some(if config == "nominal" { 1.0 } else { 1.5 }));
                out.push(small_sweep_outcome(i).to_string());
                for (k, name) in refspread::sweep::METRICS.iter().enumerate() {
                    let x = (i as f64 + 1.0) * (k as f64 + 1.0) * 1e-3 * (1.0 + v as f64);
                    cols[k].push(Some(match *name {
                        "t_first_impact" => t1,
                        "intermediate_duration" => 0.02 + 0.001 * (i % 5) as f64,
                        "peak_tau_jump" => 5.0 + 3.0 * v as f64 + (i % 4) as f64,
                        "impact_time_mismatch" => t1 - tau,
                        "impact_spread" => 0.005,
                        "t_full_contact" | "t_enter_post" => t1 + 0.02,
                        _ => x,
                    }));
                }
                i += 1;
            }
        }
    }
    let n = idx.len();
    let mut t = Table::new();
    t.i64("run_index", idx.clone())
        .str("scenario", scen)
        .opt_f64("setup.box_mass", mass)
        .opt_f64("ante.impact_speed_scale", speed)
        .str("config", conf);
    t.i64("seed_index", (0..n as i64).map(|k| k / 6).collect());
    t.i64("seed", vec![1; n])
        .i64("run_seed", vec![2; n])
        .str("variant", var)
        .str("outcome", out);
    t.str("error", vec![String::new(); n]);
    for (k, name) in refspread::sweep::METRICS.iter().enumerate() {
        t.opt_f64(name, cols[k].clone());
    }
    t.i64("qp_failures", vec![0; n])
        .i64("qp_max_iterations", vec![10; n]);
    t.write_parquet(&dir.join("runs.parquet")).unwrap();
    std::fs::write(
        dir.join("manifest.json"),
        r#"{"format": "refspread-sweep/1", "scenarios": [{"points": [{"scenario": {"timing": {"tau": 1.0, "post_state_time": 1.01}}}]}]}"#,
    )
    .unwrap();
    // two run folders (refspread run --no-direction-task) next to the sweep tables
    for (config, c) in [("p1", 0.3), ("p2", -0.2)] {
        let nodir = dir.join(format!("{config}-no-direction"));
        synthetic_trace(c, 1.2, "open-loop", tau)
            .write_parquet(&nodir.join("trace.parquet"))
            .unwrap();
        let summary = format!(
            r#"{{"config": "{config}", "variant": "open-loop", "direction_task": false, "outcome": "ok"}}"#
        );
        std::fs::write(nodir.join("summary.json"), summary).unwrap();
    }
    // two calibrations (refspread run writes them): rigid pads and a skin (skin_feasibility)
    for (name, skin) in [("cal-0mm", 0.0), ("cal-2mm", 0.002)] {
        let d = dir.join(name);
        let mut tr = refspread::trace::Trace::default();
        for k in 0..120 {
            let t = 0.95 + k as f64 * 1e-3;
            let ring = if t > 1.0 {
                (-(t - 1.0) / 0.005).exp()
            } else {
                0.0
            };
            let drift = if skin > 0.0 && t > 1.0 { 0.1 } else { 0.0 };
            tr.begin_row();
            tr.put_f64(|| "t".into(), t);
            for (a, sign) in [(1, 1.0), (2, -1.0)] {
                let w = nalgebra::Vector3::new(sign * (ring + drift), 0.5 * ring, -sign * drift);
                tr.put_vec3(|| format!("kuka{a}_angvel"), &w);
            }
            tr.put_vec3(
                || "box_angvel".into(),
                &nalgebra::Vector3::new(0.02, 0.0, 0.01),
            );
            tr.put_f64(|| "relative_angvel".into(), ring + drift);
            tr.put_f64(|| "relative_vel".into(), 0.1 * (ring + drift));
            tr.put_u32(|| "impact_complete".into(), u32::from(t >= 1.015));
            tr.end_row();
        }
        tr.write_parquet(&d.join("calibration.parquet")).unwrap();
        let json = format!(
            r#"{{"setup": {{"pad_side": 0.1, "skin_thickness": {skin}}}, "tolerances": {{"relative_angvel": 0.02}}, "feasible": {}}}"#,
            skin == 0.0
        );
        std::fs::write(d.join("calibration.json"), json).unwrap();
    }
}

/// PNG: signature, decodes, 1200×800, not one colour, and more than a sprinkle of ink.
fn check_png(p: &Path) {
    let bytes = std::fs::read(p).unwrap();
    assert_eq!(
        &bytes[..8],
        b"\x89PNG\r\n\x1a\n",
        "{}: not a PNG",
        p.display()
    );
    let img = image::load_from_memory_with_format(&bytes, image::ImageFormat::Png)
        .unwrap_or_else(|e| panic!("{}: {e}", p.display()))
        .to_rgb8();
    let (w, h) = img.dimensions();
    assert!(w >= 1200 && h >= 800, "{}: {w}×{h}", p.display());
    let first = *img.get_pixel(0, 0);
    let differing = img.pixels().filter(|px| **px != first).count();
    assert!(
        differing > 5_000,
        "{}: nearly blank ({differing} pixels differ)",
        p.display()
    );
    // coloured (non-grey) pixels: data were drawn, not only axes and text
    let coloured = img
        .pixels()
        .filter(|px| {
            let [r, g, b] = px.0;
            r.max(g).max(b) - r.min(g).min(b) > 60
        })
        .count();
    assert!(
        coloured > 500,
        "{}: no coloured data ({coloured} px)",
        p.display()
    );
}

/// SVG: XML-ish text with an <svg> root, text and drawn paths/lines.
fn check_svg(p: &Path) {
    let s = std::fs::read_to_string(p).unwrap();
    assert!(
        s.contains("<svg") && s.trim_end().ends_with("</svg>"),
        "{}: not an SVG",
        p.display()
    );
    assert!(s.contains("<text"), "{}: no text", p.display());
    assert!(
        s.contains("<polyline") || s.contains("<path") || s.contains("<rect"),
        "{}: nothing drawn",
        p.display()
    );
    assert_eq!(s.matches("<svg").count(), 1, "{}", p.display());
}

#[test]
fn every_figure_renders_from_a_small_sweep() {
    let t0 = std::time::Instant::now();
    let dir = scratch("sweep");
    small_sweep(&dir);
    let out = dir.join("figures");
    let r = plot_dir_report(&dir, &out, Format::Both).unwrap();
    // one scenario file: the comparison across files has nothing to compare; a plain sweep has
    // no frontier searches (see plots_the_envelope_figures_of_real_sweeps)
    let not_drawn = |n: &str| n == "transition" || n == "frontier";
    let skipped: Vec<&str> = r.skipped.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(
        skipped,
        ["frontier", "transition"],
        "skipped: {:?}",
        r.skipped
    );
    assert!(r.notes.is_empty(), "notes: {:?}", r.notes);
    let drawn = FIGURES.iter().filter(|f| !not_drawn(f.name));
    for f in drawn.clone() {
        for ext in ["png", "svg"] {
            let p = out.join(format!("{}.{ext}", f.name));
            assert!(r.files.contains(&p), "{} not written", p.display());
        }
    }
    let n_drawn = drawn.count();
    assert_eq!(r.files.len(), 2 * n_drawn);
    for f in &r.files {
        match f.extension().and_then(|e| e.to_str()) {
            Some("png") => check_png(f),
            Some("svg") => check_svg(f),
            _ => panic!("unexpected file {}", f.display()),
        }
    }
    // PNG only / SVG only
    let png = plot_dir_report(&dir, &dir.join("png"), Format::Png).unwrap();
    assert!(
        png.files.iter().all(|f| f.extension().unwrap() == "png") && png.files.len() == n_drawn
    );
    let svg = plot_dir_report(&dir, &dir.join("svg"), Format::Svg).unwrap();
    assert!(
        svg.files.iter().all(|f| f.extension().unwrap() == "svg") && svg.files.len() == n_drawn
    );
    check_outcome_colours(&out.join("sweep_outcomes.png"));
    eprintln!("plot test: {:.1} s", t0.elapsed().as_secs_f64());
    // REFSPREAD_PLOT_KEEP=1 keeps the folder to look at the figures
    if std::env::var_os("REFSPREAD_PLOT_KEEP").is_some() {
        eprintln!("figures kept in {}", out.display());
    } else {
        let _ = std::fs::remove_dir_all(&dir);
    }
}

/// The envelope figures from real closed-loop sweeps: a frontier search of the impact speed
/// (two variants, the box on its nominal pose and 3 cm off: `frontier`, and `metric_map` at
/// the frontier values) and a plain sweep over the impact speed and the box offset
/// (`input_peaks_vs_speed`, `metric_map` of the lifted rate and of a metric's p90); a sweep of
/// two frontier files draws one `frontier` in each file's folder.
#[test]
fn plots_the_envelope_figures_of_real_sweeps() {
    let dir = scratch("envelope");
    let bin = env!("CARGO_BIN_EXE_refspread");
    let head = format!(
        "base = {:?}\nconfigs = [\"nominal\"]\nvariants = [\"open-loop\", \"no-rs\"]\n",
        thesis_scenario().display().to_string()
    );
    let search = "[perturbations]\nbox_offset_y = [0.0, 0.03]\n[setup]\nbox_mass = [1.5, 3.0]\n[frontier]\naxis = \"ante.impact_speed_scale\"\nlow = 0.5\nhigh = 4.0\ntolerance = 0.5\ncriterion = \"lifted\"\n";
    let speeds =
        "[perturbations]\nbox_offset_y = [0.0, 0.03]\n[ante]\nimpact_speed_scale = [1.0, 2.5]\n";
    let search2 = search.replace("[1.5, 3.0]", "3.0");
    let toml = |name: &str, body: &str| {
        let p = dir.join(format!("{name}.toml"));
        std::fs::write(&p, format!("{head}name = \"{name}\"\n{body}")).unwrap();
        p
    };
    let sweep = |files: &[PathBuf], out: &str| {
        let o = std::process::Command::new(bin)
            .arg("sweep")
            .args(files)
            .args(["--threads", "2", "--out"])
            .arg(dir.join(out))
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    let (a, b, c) = (
        toml("search", search),
        toml("search2", &search2),
        toml("speeds", speeds),
    );
    sweep(std::slice::from_ref(&a), "search");
    sweep(&[c], "speeds");
    sweep(&[a, b], "both");
    let plot = |name: &str, tag: &str, args: &[&str]| {
        let figs = dir.join(format!("{name}-{tag}"));
        let o = std::process::Command::new(bin)
            .arg("plot")
            .arg(dir.join(name))
            .args(["--out", figs.to_str().unwrap()])
            .args(args)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        figs
    };
    let axes = [
        "--map-x",
        "perturbations.box_offset_y",
        "--map-y",
        "setup.box_mass",
    ];
    let f = plot("search", "figures", &axes);
    for n in ["frontier", "metric_map"] {
        check_png(&f.join(format!("{n}.png")));
        check_svg(&f.join(format!("{n}.svg")));
    }
    // two frontier files: one figure in each file's folder, none across them
    let f = plot("both", "figures", &axes);
    assert!(!f.join("frontier.png").exists());
    for n in ["search", "search2"] {
        check_png(&f.join(n).join("frontier.png"));
    }
    let f = plot("speeds", "rates", &["--metric", "lifted_without_timeout"]);
    check_png(&f.join("input_peaks_vs_speed.png"));
    check_png(&f.join("metric_map.png"));
    let g = plot(
        "speeds",
        "p90",
        &["--metric", "peak_tau_jump", "--stat", "p90"],
    );
    check_png(&g.join("metric_map.png"));
    // the statistic changes the picture
    assert_ne!(
        std::fs::read(f.join("metric_map.png")).unwrap(),
        std::fs::read(g.join("metric_map.png")).unwrap()
    );
    // an unknown statistic is refused, naming the option and the choices
    let o = std::process::Command::new(bin)
        .arg("plot")
        .arg(dir.join("speeds"))
        .args(["--stat", "mean", "--out"])
        .arg(dir.join("bad"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("--stat \"mean\"") && err.contains("median, p90, max"),
        "{err}"
    );
    assert!(!dir.join("bad").exists(), "figures were written");
    if std::env::var_os("REFSPREAD_PLOT_KEEP").is_some() {
        eprintln!("figures kept in {}", dir.display());
    } else {
        let _ = std::fs::remove_dir_all(&dir);
    }
}

/// The outcome bars use the fixed outcome colours: `lifted` green and the largest;
/// the other outcomes of the table present; outcomes not in it absent.
fn check_outcome_colours(p: &Path) {
    let img = image::open(p).unwrap().to_rgb8();
    // bars are drawn at 80 % opacity over white
    let count = |o: Outcome| {
        let c = outcome_color(o);
        let want = [c.0, c.1, c.2].map(|x| 0.8 * x as f64 + 0.2 * 255.0);
        img.pixels()
            .filter(|px| (0..3).all(|k| (px.0[k] as f64 - want[k]).abs() <= 3.0))
            .count()
    };
    let lifted = count(Outcome::Lifted);
    for o in [Outcome::Slipped, Outcome::OffTarget, Outcome::Error] {
        assert!(count(o) > 100, "{}: no {o} bars", p.display());
        assert!(lifted > count(o), "{}: lifted {lifted} px", p.display());
    }
    for o in [
        Outcome::Ok,
        Outcome::Dropped,
        Outcome::NoFullContact,
        Outcome::Diverged,
    ] {
        assert!(count(o) < 50, "{}: {o} drawn but absent", p.display());
    }
}

/// An outcome name that is not an [`Outcome`] skips the outcome figure, naming row and value.
#[test]
fn an_unknown_outcome_skips_the_outcome_figure() {
    let dir = scratch("unknown-outcome");
    let mut t = Table::new();
    t.str("variant", vec!["open-loop".into(), "no-rs".into()])
        .str("outcome", vec!["lifted".into(), "levitated".into()])
        .f64("peak_tau_jump", vec![1.0, 2.0]);
    t.write_parquet(&dir.join("runs.parquet")).unwrap();
    let r = plot_dir_report(&dir, &dir.join("f"), Format::Png).unwrap();
    let why = &r
        .skipped
        .iter()
        .find(|(n, _)| n == "sweep_outcomes")
        .unwrap()
        .1;
    assert!(
        why.contains("row 1") && why.contains("`levitated`") && why.contains("lifted"),
        "{why}"
    );
    assert!(r.files.contains(&dir.join("f/sweep_peak_tau_jump.png")));
    let _ = std::fs::remove_dir_all(&dir);
}

/// docs/figures.md holds the table of `refspread::plot::FIGURES` (file, thesis figure, caption).
#[test]
fn docs_list_every_figure() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/figures.md");
    let doc = std::fs::read_to_string(&path).unwrap();
    let table = refspread::plot::catalog::markdown_table();
    assert!(
        doc.contains(&table),
        "{}: expected this table (from src/plot/catalog.rs):\n{table}",
        path.display()
    );
}

#[test]
fn missing_inputs_skip_figures_with_a_reason() {
    let dir = scratch("partial");
    // only a reference: the reference figures, every other figure skipped with a reason
    refspread::cli::reference::run(&thesis_scenario(), &dir).unwrap();
    let r = plot_dir_report(&dir, &dir.join("f"), Format::Png).unwrap();
    assert_eq!(r.files.len(), 5, "{:?}", r.files);
    assert_eq!(r.skipped.len(), FIGURES.len() - 5);
    assert!(r.skipped.iter().all(|(_, why)| !why.is_empty()));
    // a trace lacking most columns: figures that need them are skipped, not failed
    let run = dir.join("thin");
    let mut t = Table::new();
    t.f64("t", (0..100).map(|k| k as f64 * 1e-3).collect())
        .f64("kuka1_q_0", vec![0.1; 100]);
    t.write_parquet(&run.join("trace.parquet")).unwrap();
    let r = plot_dir_report(&run, &run.join("f"), Format::Png).unwrap();
    assert!(r.files.is_empty(), "{:?}", r.files);
    assert!(r.skipped.iter().any(|(n, _)| n == "joints"));
    // nothing at all: an error
    let empty = scratch("empty");
    assert!(plot_dir_report(&empty, &empty.join("f"), Format::Png).is_err());
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(&empty);
}

#[test]
fn plots_a_real_closed_loop_run() {
    let dir = scratch("real");
    let sc = refspread::scenario::Scenario::load(&thesis_scenario()).unwrap();
    for config in ["p1", "p2"] {
        let opts = refspread::sim::RunOptions {
            config: config.into(),
            t_end: Some(0.05),
            ..refspread::sim::RunOptions::default()
        };
        let res = refspread::sim::run(&sc, refspread::sim::BoxPlacement::Absent, &opts).unwrap();
        refspread::cli::run::write_outputs(&dir.join(config), &res).unwrap();
        if config == "p1" {
            // one configuration: the convergence figures are skipped, naming why
            let r = plot_dir_report(&dir, &dir.join("f1"), Format::Png).unwrap();
            let why = &r.skipped.iter().find(|(n, _)| n == "joints").unwrap().1;
            assert!(why.contains("one initial configuration (p1)"), "{why}");
        }
    }
    let r = plot_dir_report(&dir, &dir.join("f"), Format::Png).unwrap();
    for name in [
        "tracking_position",
        "tracking_orientation",
        "tracking_direction",
        "joints",
        "mode_bar",
    ] {
        let p = dir.join("f").join(format!("{name}.png"));
        assert!(
            r.files.contains(&p),
            "{name} not drawn: skipped {:?}",
            r.skipped
        );
        check_png(&p);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The impact figures from a real sweep with traces (`scenarios/ci.toml`: 2 box masses × 2
/// variants, perturbed joints): `refspread sweep --traces`, then `refspread plot`; the impact
/// figures (torques, overlay, contact forces, box tracking, impact map, intermediate
/// diagnostics) and every figure a sweep without reference.parquet allows are drawn and decode
/// as non-blank images; the degenerate ones are skipped with the reason.
#[test]
fn plots_the_impact_figures_of_a_real_sweep() {
    let dir = scratch("real-sweep");
    let bin = env!("CARGO_BIN_EXE_refspread");
    let ci = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/ci.toml");
    let sweep = dir.join("ci");
    let o = std::process::Command::new(bin)
        .args(["sweep", ci.to_str().unwrap(), "--traces", "--threads", "1"])
        .arg("--out")
        .arg(&sweep)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r = plot_dir_report(&sweep, &dir.join("f"), Format::Both).unwrap();
    for name in [
        "torque_impact",
        "contact_forces",
        "paired_difference",
        "error_peaking",
        "mode_bar",
        "impact_angular_velocity",
        "sweep_peak_tau_jump",
        "torque_overlay",
        "box_tracking",
        "impact_map",
        "intermediate_diagnostics",
    ] {
        for ext in ["png", "svg"] {
            let p = dir.join("f").join(format!("{name}.{ext}"));
            assert!(r.files.contains(&p), "{name} not drawn: {:?}", r.skipped);
        }
        check_png(&dir.join("f").join(format!("{name}.png")));
        check_svg(&dir.join("f").join(format!("{name}.svg")));
    }
    // without reference.parquet only the reference figures (and the convergence figures:
    // ci.toml has one configuration; D.2: no run without the direction task; the robustness
    // map: ci.toml has one axis; the skin figure: a sweep has no calibration files; the
    // transition: one scenario file; the envelope figures: no search, no speed axis) are
    // skipped
    let skipped: Vec<&str> = r.skipped.iter().map(|(n, _)| n.as_str()).collect();
    assert!(
        skipped.iter().all(|n| n.starts_with("ref_")
            || n.starts_with("tracking_")
            || n.starts_with("joints")
            || *n == "robustness_map"
            || *n == "metric_map"
            || *n == "frontier"
            || *n == "input_peaks_vs_speed"
            || *n == "skin_feasibility"
            || *n == "transition"
            || *n == "outcome_vs_mismatch"),
        "{:?}",
        r.skipped
    );
    let why = |name: &str| &r.skipped.iter().find(|(n, _)| n == name).unwrap().1;
    assert!(why("tracking_position").contains("one initial configuration (nominal)"));
    assert!(
        why("robustness_map").contains("1: setup.box_mass"),
        "{}",
        why("robustness_map")
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `plot --metric` takes a metric of runs.parquet and refuses anything else, naming the choices.
#[test]
fn an_unknown_metric_is_refused() {
    let dir = scratch("metric");
    let mut t = Table::new();
    t.str("variant", vec!["open-loop".into()])
        .str("outcome", vec!["lifted".into()])
        .f64("peak_tau_jump", vec![1.0]);
    t.write_parquet(&dir.join("runs.parquet")).unwrap();
    let opts = refspread::plot::Options {
        metric: Some("levitation".into()),
        ..Default::default()
    };
    let e = refspread::plot::plot_dir_report_with(&dir, &dir.join("f"), Format::Png, &opts)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("levitation") && e.contains("peak_tau_ratio"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `plot --stat` takes median, p90 or max and refuses anything else, naming the choices.
#[test]
fn an_unknown_stat_is_refused() {
    let dir = scratch("stat");
    let mut t = Table::new();
    t.str("variant", vec!["open-loop".into()])
        .str("outcome", vec!["lifted".into()])
        .f64("peak_tau_jump", vec![1.0]);
    t.write_parquet(&dir.join("runs.parquet")).unwrap();
    let opts = refspread::plot::Options {
        stat: Some("mean".into()),
        ..Default::default()
    };
    let out = dir.join("f");
    let e = refspread::plot::plot_dir_report_with(&dir, &out, Format::Png, &opts)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("--stat \"mean\"") && e.contains("median, p90, max"),
        "{e}"
    );
    assert!(!out.exists(), "figures were written");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A robustness-map axis the sweep does not have is refused before anything is drawn.
#[test]
fn an_unknown_map_axis_is_refused_and_nothing_is_drawn() {
    let dir = scratch("map-axis");
    let mut t = Table::new();
    t.str("variant", vec!["open-loop".into()])
        .str("outcome", vec!["lifted".into()])
        .f64("setup.box_mass", vec![1.0])
        .f64("perturbations.box_offset_y", vec![0.0]);
    t.write_parquet(&dir.join("runs.parquet")).unwrap();
    let opts = refspread::plot::Options {
        map_x: Some("setup.box_mas".into()),
        map_y: Some("perturbations.box_offset_y".into()),
        ..Default::default()
    };
    let out = dir.join("f");
    let e = refspread::plot::plot_dir_report_with(&dir, &out, Format::Png, &opts)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("setup.box_mas") && e.contains("setup.box_mass"),
        "{e}"
    );
    assert!(!out.exists(), "figures were written");
}

/// A sweep of several scenario files: one figure folder per file, never a figure across
/// them but the transition, which compares files that differ only in the transition settings
/// (the thesis's formulation against the bench's, here on ci.toml's runs with five seeds).
#[test]
fn a_sweep_of_several_files_plots_one_folder_per_file_and_the_transition() {
    let dir = scratch("files");
    let ci = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/ci.toml");
    let file = |name: &str, timing: &str| {
        let p = dir.join(format!("{name}.toml"));
        let text = format!(
            "base = {:?}\nname = \"{name}\"\nseeds = 5\n[setup]\nbox_mass = 1.5\n[timing]\n{timing}\n",
            ci.to_str().unwrap()
        );
        std::fs::write(&p, text).unwrap();
        p
    };
    let thesis = file(
        "tr-thesis",
        "contact_velocity_tc = 0.001\npost_after_timeout = false\npost_blend = 0.0",
    );
    let bench = file("tr-bench", "");
    let bin = env!("CARGO_BIN_EXE_refspread");
    let sweep = dir.join("sweep");
    let o = std::process::Command::new(bin)
        .arg("sweep")
        .args([&thesis, &bench])
        .args(["--traces", "--threads", "2", "--out"])
        .arg(&sweep)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = dir.join("f");
    let r = plot_dir_report(&sweep, &out, Format::Png).unwrap();
    let tr = out.join("transition.png");
    assert!(
        r.files.contains(&tr),
        "transition not drawn: {:?}",
        r.skipped
    );
    check_png(&tr);
    // nothing else at the top: every other figure is in a file's folder
    for f in &r.files {
        let parent = f.parent().unwrap();
        assert!(
            parent == out || parent == out.join("tr-thesis") || parent == out.join("tr-bench"),
            "{}",
            f.display()
        );
        assert!(
            parent != out || f == &tr,
            "{} drawn across the files",
            f.display()
        );
    }
    for name in ["tr-thesis", "tr-bench"] {
        for fig in [
            "sweep_outcomes",
            "torque_overlay",
            "intermediate_diagnostics",
        ] {
            let p = out.join(name).join(format!("{fig}.png"));
            assert!(
                r.files.contains(&p),
                "{} not drawn: {:?}",
                p.display(),
                r.skipped
            );
        }
    }
    check_png(&out.join("tr-bench/intermediate_diagnostics.png"));
    let _ = std::fs::remove_dir_all(&dir);
}
