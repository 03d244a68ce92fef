//! Error peaking measured like for like (thesis sec 2.2, Figs 2.3/2.4): the error each variant's
//! QP fed back around an early and a late impact of both pads, made by a box wider or narrower
//! than the references plan (`perturbations.box_width_error`), and the metrics' window.

use rayon::prelude::*;
use refspread::control::Variant;
use refspread::outcome::Outcome;
use refspread::scenario::{Scenario, ScenarioFile};
use refspread::sim::metrics::{PEAKING_LEAD, PEAKING_TAIL};
use refspread::sim::{run_with, RunOptions, RunResult, Setup};
use refspread::trace::{ColumnData, Trace};
use std::path::Path;

fn scenario() -> Scenario {
    Scenario::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/thesis.toml"
    )))
    .unwrap()
}

fn f64s<'a>(tr: &'a Trace, name: &str) -> &'a [f64] {
    match tr.column(name) {
        Some(ColumnData::F64(v)) => v,
        _ => panic!("trace has no f64 column {name}"),
    }
}

/// Box 2 cm wider (both pads 30 ms early) and 2 cm narrower (31 ms late) than planned: `no-rs`
/// feeds back the error of the state against the reference of the other mode, as large as the
/// jump (Fig 2.3: the pads pushed back by the box against ᵃv̄ until τ when early; the box at
/// rest against ᵖv̄ from τ when late); the reference-spreading variants feed back a small one
/// (Fig 2.4: nothing in the open-loop and feedforward intermediate modes, then the box against
/// ᵖv̄ from full contact).
#[test]
fn no_rs_feeds_back_the_jump_and_reference_spreading_a_small_error_early_and_late() {
    let sc = scenario();
    let (setup, _) = Setup::calibrated(&sc, &sc.scene().unwrap()).unwrap();
    let variants = [
        Variant::NoRs,
        Variant::OpenLoop,
        Variant::PartialOpenLoop,
        Variant::Feedforward,
    ];
    let jobs: Vec<(f64, Variant)> = [0.02, -0.02]
        .into_iter()
        .flat_map(|w| variants.map(|v| (w, v)))
        .collect();
    let out: Vec<(f64, Variant, RunResult)> = jobs
        .par_iter()
        .map(|&(w, v)| {
            let mut s = setup.clone();
            s.scene.box_width_error = w;
            let opts = RunOptions {
                variant: v,
                ..RunOptions::default()
            };
            (w, v, run_with(&sc, &s, &opts).unwrap())
        })
        .collect();
    let get = |w: f64, v: Variant| &out.iter().find(|o| o.0 == w && o.1 == v).unwrap().2;
    let tau = sc.timing.tau;
    for (w, case) in [(0.02, "early"), (-0.02, "late")] {
        let n = &get(w, Variant::NoRs).summary.record.metrics;
        let mismatch = n.impact_time_mismatch;
        // the width error moves both faces: both pads early (wider) or late (narrower), together
        let expected_sign = if w > 0.0 { -1.0 } else { 1.0 };
        assert!(
            mismatch * expected_sign > 0.02,
            "{case}: t1 - tau = {mismatch}"
        );
        assert!(n.impact_spread < 2e-3, "{case}: spread {}", n.impact_spread);
        // what the classical law feeds back on the other mode's reference: the jump
        let jump = if w > 0.0 {
            n.peak_vel_err_vs_ante_ref
        } else {
            n.peak_vel_err_vs_post_ref
        };
        println!(
            "{case} (t1 - tau = {:+.0} ms): jump {jump:.3} m/s, no-rs fed back {:.3} m/s, {:.1} mm, {:.2} m/s²",
            mismatch * 1e3,
            n.peak_feedback_vel_err,
            n.peak_feedback_pos_err * 1e3,
            n.peak_feedback_accel
        );
        assert!(jump > 0.2, "{case}: jump {jump}");
        assert!(
            n.peak_feedback_vel_err >= 0.9 * jump,
            "{case}: no-rs fed back {} of a jump of {jump}",
            n.peak_feedback_vel_err
        );
        for v in &variants[1..] {
            let r = get(w, *v);
            let m = &r.summary.record.metrics;
            println!(
                "  {v}: fed back {:.3} m/s ({:.2} of no-rs), {:.1} mm, {:.2} m/s²; intermediate {:.0} ms",
                m.peak_feedback_vel_err,
                m.peak_feedback_vel_err / n.peak_feedback_vel_err,
                m.peak_feedback_pos_err * 1e3,
                m.peak_feedback_accel,
                m.intermediate_duration * 1e3
            );
            assert_eq!(r.summary.record.outcome, Outcome::Lifted, "{case} {v}");
            assert_eq!(m.t_first_impact, n.t_first_impact, "{case} {v}: same t1");
            assert!(
                m.peak_feedback_vel_err < jump / 3.0,
                "{case} {v}: fed back {} of a jump of {jump}",
                m.peak_feedback_vel_err
            );
            assert!(m.peak_feedback_accel < n.peak_feedback_accel, "{case} {v}");
            // the intermediate mode: no error fed back without measured feedback
            let tr = &r.trace;
            let modes = tr.str_column("mode").unwrap();
            let fb = f64s(tr, "feedback_vel_err");
            let inter: Vec<f64> = (0..fb.len())
                .filter(|&k| modes[k] == "intermediate")
                .map(|k| fb[k])
                .collect();
            assert!(!inter.is_empty(), "{case} {v}: an intermediate mode");
            match v {
                Variant::OpenLoop | Variant::Feedforward => {
                    assert!(inter.iter().all(|x| *x == 0.0), "{case} {v}: {inter:?}")
                }
                _ => assert!(inter.iter().all(|x| *x > 0.0), "{case} {v}: {inter:?}"),
            }
        }
        // no-rs between its switch at τ and the late impact: the box at rest against ᵖv̄
        if w < 0.0 {
            let tr = &get(w, Variant::NoRs).trace;
            let (t, fb) = (f64s(tr, "t"), f64s(tr, "feedback_vel_err"));
            let box_ref = setup.refs.post_at(tau).box_pos.vel.norm();
            let t1 = n.t_first_impact;
            for k in (0..t.len()).filter(|&k| t[k] > tau + 1e-6 && t[k] < t1 - 1e-6) {
                let rel = (fb[k] - box_ref).abs() / box_ref;
                assert!(rel < 0.01, "t = {}: {} vs ᵖv̄ {box_ref}", t[k], fb[k]);
            }
        }
    }
}

/// The five metrics are the maxima of the trace's per-step values over the window
/// [min(t₁, τ) − 20 ms, max(t₁, τ) + intermediate_timeout + 50 ms]; a value just outside does
/// not count.
#[test]
fn the_fed_back_error_metrics_are_the_trace_maxima_over_the_peaking_window() {
    let sc = scenario();
    let (setup, _) = Setup::calibrated(&sc, &sc.scene().unwrap()).unwrap();
    for (w, v) in [(0.02, Variant::NoRs), (-0.01, Variant::PartialOpenLoop)] {
        let mut s = setup.clone();
        s.scene.box_width_error = w;
        let opts = RunOptions {
            variant: v,
            ..RunOptions::default()
        };
        let r = run_with(&sc, &s, &opts).unwrap();
        let m = &r.summary.record.metrics;
        let (tau, t1) = (sc.timing.tau, m.t_first_impact);
        let (a, b) = (
            t1.min(tau) - PEAKING_LEAD,
            t1.max(tau) + sc.timing.intermediate_timeout + PEAKING_TAIL,
        );
        let t = f64s(&r.trace, "t");
        let half = 0.5 * sc.timing.control_period;
        let inside: Vec<usize> = (0..t.len())
            .filter(|&k| t[k] >= a - half && t[k] <= b + half)
            .collect();
        assert_eq!(inside.len(), ((b - a) / 1e-3).round() as usize + 1);
        for (metric, column) in [
            (m.peak_feedback_vel_err, "feedback_vel_err"),
            (m.peak_feedback_pos_err, "feedback_pos_err"),
            (m.peak_feedback_accel, "feedback_accel"),
            (m.peak_vel_err_vs_ante_ref, "vel_err_vs_ante_ref"),
            (m.peak_vel_err_vs_post_ref, "vel_err_vs_post_ref"),
        ] {
            let col = f64s(&r.trace, column);
            let want = inside.iter().map(|&k| col[k]).fold(f64::NAN, f64::max);
            assert_eq!(metric, want, "{v} width {w}: {column}");
        }
    }
}

/// `perturbations.box_width_error`: validated (range, and a box that keeps a positive width),
/// sweepable, and a perturbation of the plant's box only: the calibration and the controller's
/// model stay the nominal setup's.
#[test]
fn box_width_error_is_validated_sweepable_and_moves_the_plant_box_only() {
    let thesis = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/thesis.toml"
    ))
    .unwrap();
    let err = |extra: &str| match ScenarioFile::parse(&format!("{thesis}{extra}"), "bad.toml") {
        Ok(_) => panic!("{extra} was accepted"),
        Err(e) => format!("{e:#}"),
    };
    let e = err("\n[perturbations]\nbox_width_error = 0.5\n");
    assert!(
        e.contains("bad.toml:")
            && e.contains("field `perturbations.box_width_error`")
            && e.contains("expected a box width error (m) in [-0.1, 0.1], got 0.5"),
        "{e}"
    );
    let small = thesis.replacen(
        "pad_side = 0.20",
        "pad_side = 0.20\nbox_size = [0.25, 0.05, 0.25]",
        1,
    );
    let e = match ScenarioFile::parse(
        &format!("{small}\n[perturbations]\nbox_width_error = -0.06\n"),
        "bad.toml",
    ) {
        Ok(_) => panic!("a box of width -1 cm was accepted"),
        Err(e) => format!("{e:#}"),
    };
    assert!(
        e.contains("field `perturbations.box_width_error`")
            && e.contains("box_size[1] + box_width_error > 0"),
        "{e}"
    );
    let f = ScenarioFile::parse(
        &format!("{thesis}\n[perturbations]\nbox_width_error = [-0.01, 0.0, 0.01]\n"),
        "axis.toml",
    )
    .unwrap();
    assert_eq!(f.points.len(), 3);
    let sc = scenario();
    let mut scene = sc.scene().unwrap();
    let (nominal, cal) = Setup::calibrated(&sc, &scene).unwrap();
    scene.box_width_error = -0.02;
    let (narrow, cal_narrow) = Setup::calibrated(&sc, &scene).unwrap();
    assert_eq!(cal, cal_narrow, "the calibration is the nominal setup's");
    // the controller's model keeps the nominal box (its inertia; the contacts come from the
    // sensed pad poses when a pad joins the contact set)
    let (bn, bm) = (&narrow.model.box_body, &nominal.model.box_body);
    assert_eq!(
        (bn.size, bn.inertia, bn.mass),
        (bm.size, bm.inertia, bm.mass)
    );
    assert_eq!(
        narrow.scene.plant_box_size().y,
        nominal.scene.box_size.y - 0.02
    );
}

/// The two figures from a real sweep with traces (box 2 cm wider, as planned, 2 cm narrower ×
/// no-rs and open-loop): `error_peaking` draws the early, on-time and late cases (the fed-back
/// error of both variants, the intermediate mode shaded), `sweep_error_peaking` both variants'
/// peaks against t₁ − τ on both sides of τ; both decode as non-blank PNGs.
#[test]
fn draws_the_error_peaking_figures_of_a_real_sweep() {
    use refspread::plot::{data, peaking, Format};
    let dir = std::env::temp_dir().join(format!("refspread-peaking-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let thesis = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/thesis.toml");
    let file = dir.join("width.toml");
    std::fs::write(
        &file,
        format!(
            "base = {:?}\nname = \"width\"\nconfigs = [\"nominal\"]\nvariants = [\"no-rs\", \"open-loop\"]\n\n[perturbations]\nbox_width_error = [0.02, 0.0, -0.02]\n",
            thesis.to_str().unwrap()
        ),
    )
    .unwrap();
    let sweep = dir.join("sweep");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_refspread"))
        .args([
            "sweep",
            file.to_str().unwrap(),
            "--traces",
            "--threads",
            "1",
        ])
        .arg("--out")
        .arg(&sweep)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let inp = data::discover(&sweep).unwrap();
    let figs = peaking::error_peaking(&inp).unwrap();
    let captions: Vec<&str> = figs[0].panels[..3]
        .iter()
        .map(|p| p.caption.as_str())
        .collect();
    assert_eq!(figs[0].panels.len(), 6, "{captions:?}");
    assert!(
        captions[0].starts_with("early impact, t₁ − τ = -30 ms"),
        "{captions:?}"
    );
    assert_eq!(captions[1], "impact at τ");
    assert!(
        captions[2].starts_with("late impact, t₁ − τ = +31 ms"),
        "{captions:?}"
    );
    // both variants drawn in every panel, the intermediate mode shaded where it happened
    for p in &figs[0].panels {
        match &p.content {
            refspread::plot::canvas::Content::Lines(s) => assert_eq!(s.len(), 2),
            _ => panic!("lines expected"),
        }
    }
    assert!(figs[0].panels[..3].iter().all(|p| !p.bands.is_empty()));
    let sweep_fig = peaking::sweep_error_peaking(&inp).unwrap();
    assert_eq!(sweep_fig[0].panels.len(), 2);
    let out = dir.join("f");
    for f in figs.iter().chain(&sweep_fig) {
        for p in f.render(&out, Format::Png).unwrap() {
            let img = image::open(&p).unwrap().to_rgb8();
            assert_eq!(img.dimensions(), (1200, 800), "{}", p.display());
            let first = *img.get_pixel(0, 0);
            assert!(img.pixels().filter(|px| **px != first).count() > 5_000);
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
