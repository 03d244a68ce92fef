//! `refspread run <scenario.toml> [--config NAME] [--variant V] [--no-box]
//! [--no-direction-task] [--t-end T] [--box-offset-y M] [--box-yaw-deg D] --out <dir>`: one
//! closed-loop run, written as `<dir>/trace.parquet` and `<dir>/summary.json`.
//!
//! With the box, the run is the full lift: the ante-impact mode until the first impact, the
//! intermediate mode of the `--variant` until full surface contact, then the post-impact mode
//! to `--t-end` (default: the end of the post-impact reference, `timing.post_tf`); the
//! post-impact reference is the calibrated one (see [`crate::sim::Setup::calibrated`]).
//! Without the box (`--no-box`), the arms track the extended ante-impact reference in free
//! motion (default end `timing.ante_tf`). The `--variant`s (`open-loop` (default),
//! `partial-open-loop`, `no-rs`, `rs-no-intermediate`, `feedforward`) differ from the first
//! impact on; the variant is recorded in the summary.
//!
//! With the box, `<dir>/calibration.parquet` and `<dir>/calibration.json` hold the setup's
//! calibration: its nominal run's pad and box angular velocities around the impact (thesis Figs
//! 4.9/4.10; `refspread plot` draws `skin_feasibility` from them), the feasibility tolerances,
//! and the calibrated impact, or why the post-impact state was infeasible (then the run stops with that error, the two
//! calibration files written).
//!
//! The trace has one row per control step; its columns (joint states and torques, the task
//! quantities and their active references, the box, contacts, errors and QP statistics) are
//! documented in `docs/trace.md`, which tests/trace.rs checks against a real run.

use crate::control::Variant;
use crate::scenario::Scenario;
use crate::sim::{run_with, RunOptions, Setup};
use crate::trace::write_json;
use anyhow::{bail, Result};
use std::path::Path;

/// Arguments of `refspread run`.
#[derive(clap::Args, Debug, Clone)]
pub struct RunArgs {
    /// Scenario file (TOML).
    pub scenario: std::path::PathBuf,
    /// Named initial configuration (`nominal`, `p1`, …).
    #[arg(long, default_value = "nominal")]
    pub config: String,
    /// Controller variant (they differ in how the impact is handled).
    #[arg(long, value_enum, default_value_t = Variant::OpenLoop)]
    pub variant: Variant,
    /// Remove the box and its platform (free motion).
    #[arg(long)]
    pub no_box: bool,
    /// Disable the link-4 direction task (thesis Fig D.2).
    #[arg(long)]
    pub no_direction_task: bool,
    /// End time (s); default: the end of the post-impact reference (with the box) or of the
    /// extended ante-impact reference (without).
    #[arg(long)]
    pub t_end: Option<f64>,
    /// Shift the box along world y (m) — one pad hits early, the other late.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub box_offset_y: f64,
    /// Yaw the box about world z (degrees) — edge contact first.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub box_yaw_deg: f64,
    /// Seed of the scenario's `[sensors]`/`[actuators]` fault noise.
    #[arg(long, default_value_t = 0)]
    pub fault_seed: u64,
    /// Output directory.
    #[arg(long)]
    pub out: std::path::PathBuf,
}

pub fn main(args: &RunArgs) -> Result<()> {
    let scenario = Scenario::load(&args.scenario)?;
    let variant = args.variant;
    // validate the configuration name before the (slower) setup
    scenario.initial_q(&args.config)?;
    if let Some(t) = args.t_end {
        if !(t > 0.0 && t.is_finite()) {
            bail!("--t-end: expected a positive time in s, got {t}");
        }
    }
    let opts = RunOptions {
        config: args.config.clone(),
        variant,
        use_direction_task: !args.no_direction_task,
        t_end: args.t_end,
        fault_seed: args.fault_seed,
        ..RunOptions::default()
    };
    let setup = if args.no_box {
        Setup::new(&scenario, false)?
    } else {
        let mut scene = scenario.scene()?;
        scene.box_offset = nalgebra::Vector3::new(0.0, args.box_offset_y, 0.0);
        scene.box_yaw = args.box_yaw_deg.to_radians();
        calibrate(&scenario, &scene, variant.ante_family(), &args.out)?
    };
    let r = run_with(&scenario, &setup, &opts)?;
    write_outputs(&args.out, &r)?;
    let s = &r.summary;
    println!(
        "{}: config {} variant {} box {} direction task {}: {} steps, outcome {}, errors at {} s: \
         kuka1 {:.3e} m / {:.3e} rad / {:.3e}, kuka2 {:.3e} m / {:.3e} rad / {:.3e}, max |tau|/limit {:.3}, \
         QP median {:.0} us max {:.0} us, wall {:.3} s",
        args.out.display(),
        s.config,
        s.variant,
        s.box_present,
        s.direction_task,
        s.n_steps,
        s.record.outcome,
        s.t_check,
        s.errors_at_check[0].pos_m,
        s.errors_at_check[0].ori_rad,
        s.errors_at_check[0].dir,
        s.errors_at_check[1].pos_m,
        s.errors_at_check[1].ori_rad,
        s.errors_at_check[1].dir,
        s.max_torque_ratio,
        s.record.qp.solve_us_median,
        s.record.qp.solve_us_max,
        s.wall_time_s
    );
    Ok(())
}

/// The calibrated setup; writes `<dir>/calibration.parquet` and `<dir>/calibration.json` (also
/// when the calibration fails: then its error).
fn calibrate(
    scenario: &Scenario,
    scene: &crate::scene::SceneConfig,
    family: crate::control::AnteFamily,
    dir: &Path,
) -> Result<Setup> {
    let (trace, res) = Setup::calibrated_traced_for(scenario, scene, family);
    std::fs::create_dir_all(dir)?;
    if trace.n_rows() > 0 {
        trace.write_parquet(&dir.join("calibration.parquet"))?;
    }
    let about = serde_json::json!({
        "scenario": scenario.name,
        "pad_side": scene.pad_side,
        "skin_thickness": scene.skin_thickness,
        "tau": scenario.timing.tau,
    });
    // what a feasible post-impact state is (the figures draw these lines)
    let tolerances = serde_json::json!({
        "relative_angvel": crate::sim::setup::FEASIBLE_ANGVEL,
        "relative_vel": crate::sim::setup::FEASIBLE_VEL,
        "window": crate::sim::metrics::FEASIBILITY_WINDOW,
        "search": crate::sim::setup::FEASIBLE_SEARCH,
    });
    let (json, out) = match res {
        Ok((setup, cal)) => (
            serde_json::json!({ "setup": about, "tolerances": tolerances, "feasible": true, "calibration": cal }),
            Ok(setup),
        ),
        Err(e) => (
            serde_json::json!({ "setup": about, "tolerances": tolerances, "feasible": false, "error": format!("{e:#}") }),
            Err(e),
        ),
    };
    write_json(&dir.join("calibration.json"), &json)?;
    out
}

/// Writes `<dir>/trace.parquet` and `<dir>/summary.json`.
pub fn write_outputs(dir: &Path, r: &crate::sim::RunResult) -> Result<()> {
    std::fs::create_dir_all(dir)?;
    r.trace.write_parquet(&dir.join("trace.parquet"))?;
    write_json(&dir.join("summary.json"), &r.summary)
}
