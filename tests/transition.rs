//! The transition into the post-impact mode:
//! the intermediate mode's timeout that enters the post-impact mode instead of giving up
//! (`timing.post_after_timeout`), and the torque blend of the post-impact mode
//! (`timing.post_blend`), each against the thesis's formulation on the runs that show them.

use refspread::control::{blended, Variant};
use refspread::interface::TorqueCommand;
use refspread::model::VecJ;
use refspread::outcome::Outcome;
use refspread::scenario::{Scenario, ScenarioFile};
use refspread::sim::RunRecord;
use refspread::sim::{run_with, RunOptions, Setup};
use refspread::sweep::{self, Plan};
use std::path::PathBuf;

/// A scenario file in a fresh temp folder: `perturbations.toml` (its 100 seeds' draws) with
/// the extra lines `extra`.
fn perturbed_file(name: &str, extra: &str) -> (PathBuf, PathBuf) {
    let dir = std::env::temp_dir().join(format!(
        "refspread-transition-{name}-{}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let base = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/perturbations.toml");
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, format!("base = {base:?}\nname = \"{name}\"\n{extra}")).unwrap();
    (dir, p)
}

/// Run `index` of a scenario file's run list (the sweep's own run, seeds and all).
fn sweep_run(p: &std::path::Path, index: usize) -> RunRecord {
    let plan = Plan::new(None, vec![ScenarioFile::load(p).unwrap()]).unwrap();
    let runner = sweep::default_runner().unwrap();
    runner
        .run(&plan.spec(index).unwrap(), false)
        .unwrap()
        .record
}

/// `perturbations.toml` seed 15 under open-loop: the first impact comes ~50 ms early and the
/// open-loop command (the ante-impact QP on the free-motion reference state) carries no squeeze,
/// so the pads stay in point/line contact. The thesis's intermediate mode waits for full
/// contact and the run gives up at the 0.2 s timeout (`no_full_contact`); with
/// `post_after_timeout` (the default) the controller enters the post-impact mode at the timeout
/// with the pads in contact, whose contact constraints complete the contact, and the box is
/// lifted off the torque limits.
#[test]
fn an_intermediate_mode_that_times_out_enters_the_post_impact_mode() {
    let head = "variants = [\"open-loop\"]\nseeds = 16\n";
    let (dir, default) = perturbed_file("timeout-default", head);
    let (_, thesis) = perturbed_file(
        "timeout-thesis",
        &format!("{head}[timing]\npost_after_timeout = false\n"),
    );
    let (d, t) = rayon::join(|| sweep_run(&default, 15), || sweep_run(&thesis, 15));
    let (md, mt) = (&d.metrics, &t.metrics);
    println!(
        "seed 15 open-loop: thesis {} after {:.3} s; default {} (post at {:.3} s, full contact at {:.3} s, peak |tau|/limit {:.2}, jump {:.1} N m)",
        t.outcome, mt.intermediate_duration, d.outcome, md.t_enter_post, md.t_full_contact,
        md.peak_tau_ratio, md.peak_tau_jump
    );
    assert_eq!(t.outcome, Outcome::NoFullContact);
    assert_eq!(mt.intermediate_timed_out, 1.0);
    assert!(mt.t_enter_post.is_nan(), "the thesis run never enters post");
    assert_eq!(d.outcome, Outcome::Lifted);
    assert_eq!(md.intermediate_timed_out, 1.0);
    // it left at the timeout (0.2 s after the first impact, one control step to see it)
    let timeout = md.t_enter_post - md.t_leave_ante;
    assert!((timeout - 0.201).abs() < 1e-9, "{timeout}");
    // the post-impact mode completed the contact
    assert!(md.t_full_contact > md.t_enter_post);
    assert!(md.peak_tau_ratio <= 0.95);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The blend's formula at its ends and midway, per joint.
#[test]
fn the_blend_goes_from_the_last_command_to_the_qp_command() {
    let from = TorqueCommand {
        tau: [VecJ::from_element(-3.0), VecJ::from_element(10.0)],
    };
    let mut to = TorqueCommand::default();
    to.tau[0][2] = 5.0;
    to.tau[1][6] = -6.0;
    for (alpha, a0, a1) in [(0.0, -3.0, 10.0), (1.0, 5.0, -6.0), (0.25, -1.0, 6.0)] {
        let b = blended(&from, &to, alpha);
        assert!((b.tau[0][2] - a0).abs() < 1e-12, "{alpha}: {}", b.tau[0][2]);
        assert!((b.tau[1][6] - a1).abs() < 1e-12, "{alpha}: {}", b.tau[1][6]);
        // joints where both commands agree stay there
        assert!((b.tau[0][0] - (-3.0 + 3.0 * alpha)).abs() < 1e-12);
    }
}

/// The nominal open-loop lift: the blend spreads the one-step switch into the post-impact QP's
/// command (its pad forces appear) over the window; a window of one control step is no blend
/// at all (α = 1 at the entry step), bit for bit the same run as `post_blend = 0`.
#[test]
fn the_torque_blend_spreads_the_switch_and_one_step_is_no_blend() {
    let sc = Scenario::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/thesis.toml"
    )))
    .unwrap();
    let (setup, _) = Setup::calibrated(&sc, &sc.scene().unwrap()).unwrap();
    let windows = [0.0, sc.timing.control_period, 0.01];
    let runs: Vec<_> = {
        use rayon::prelude::*;
        windows
            .par_iter()
            .map(|&w| {
                let mut s = sc.clone();
                s.timing.post_blend = w;
                let opts = RunOptions {
                    variant: Variant::OpenLoop,
                    ..RunOptions::default()
                };
                run_with(&s, &setup, &opts).unwrap().summary
            })
            .collect()
    };
    for (w, s) in windows.iter().zip(&runs) {
        println!(
            "post_blend {w} s: {}, jump after post entry {:.2} N m, peak jump {:.2} N m",
            s.record.outcome,
            s.record.metrics.peak_tau_jump_post_entry,
            s.record.metrics.peak_tau_jump
        );
        assert_eq!(s.record.outcome, Outcome::Lifted);
    }
    assert_eq!(
        runs[0].record.metrics.values().map(f64::to_bits),
        runs[1].record.metrics.values().map(f64::to_bits),
        "a one-step window must be no blend"
    );
    let (at_once, blended) = (&runs[0].record.metrics, &runs[2].record.metrics);
    assert!(at_once.peak_tau_jump_post_entry > 10.0);
    assert!(
        blended.peak_tau_jump_post_entry < 0.3 * at_once.peak_tau_jump_post_entry,
        "{} vs {}",
        blended.peak_tau_jump_post_entry,
        at_once.peak_tau_jump_post_entry
    );
}
