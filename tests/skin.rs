//! The skin layer:
//! with a compliant skin the pads keep turning against the box after the impact (thesis Fig
//! 4.9), without it they move with the box (Fig 4.10); the calibration refuses to build a
//! post-impact reference on the infeasible state, and a sweep records that as an outcome.

use refspread::outcome::Outcome;
use refspread::scenario::{Scenario, ScenarioFile};
use refspread::sim::setup::InfeasiblePostState;
use refspread::sim::{run_with, RunOptions, Setup};
use refspread::sweep::{self, Plan, SweepOptions};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The thesis scenario with 10 cm pads (the thesis's Figs 4.9/4.10) and a skin.
fn scenario(skin: f64) -> Scenario {
    let mut sc = Scenario::load(&root().join("scenarios/thesis.toml")).unwrap();
    sc.setup.pad_side = Some(0.10);
    sc.setup.skin_thickness = Some(skin);
    sc
}

#[test]
fn rigid_pads_calibrate_at_a_feasible_state_soon_after_the_impact() {
    use refspread::sim::setup::{FEASIBLE_ANGVEL, FEASIBLE_VEL};
    // the thesis's 20 cm pads: feasible at the completed impact
    let mut thesis = scenario(0.0);
    thesis.setup.pad_side = Some(0.20);
    let (_, cal) = Setup::calibrated(&thesis, &thesis.scene().unwrap()).unwrap();
    println!("0 mm skin, 20 cm pads: {cal:?}");
    assert_eq!(
        cal.t_state, cal.t_complete,
        "the completed impact is feasible"
    );
    // 10 cm pads: within the thesis's 15 ms of the first contact (its t = 1.015 s)
    let sc = scenario(0.0);
    let (_, cal) = Setup::calibrated(&sc, &sc.scene().unwrap()).unwrap();
    println!("0 mm skin, 10 cm pads: {cal:?}");
    assert!(cal.t_state - cal.t_first_contact <= 0.0165, "{cal:?}");
    assert!(cal.t_state >= cal.t_complete);
    assert!(
        cal.relative_angvel <= FEASIBLE_ANGVEL,
        "{}",
        cal.relative_angvel
    );
    assert!(cal.relative_vel <= FEASIBLE_VEL, "{}", cal.relative_vel);
}

#[test]
fn a_2mm_skin_makes_the_post_impact_state_infeasible() {
    let sc = scenario(0.002);
    let err = Setup::calibrated(&sc, &sc.scene().unwrap()).unwrap_err();
    let inf = err
        .downcast_ref::<InfeasiblePostState>()
        .unwrap_or_else(|| panic!("expected InfeasiblePostState, got {err:#}"));
    println!("2 mm skin, 10 cm pads: {inf}");
    assert!(inf.angvel >= 0.05, "{inf:?}");
    assert!(err.to_string().contains("infeasible post-impact state"));
}

/// The contrast of Figs 4.9/4.10 in the run metrics: the plant with and without the skin, the
/// same (rigid-pad) references and controller.
#[test]
fn the_skin_keeps_the_pads_turning_against_the_box() {
    let rigid = scenario(0.0);
    let (base, _) = Setup::calibrated(&rigid, &rigid.scene().unwrap()).unwrap();
    let lift = |skin: f64| {
        let mut setup = base.clone();
        setup.scene.skin_thickness = skin;
        let opts = RunOptions::default(); // nominal, open-loop
        run_with(&rigid, &setup, &opts)
            .unwrap()
            .summary
            .record
            .metrics
    };
    let (none, skin) = (lift(0.0), lift(0.002));
    println!(
        "0 mm: sustained {:.4} late {:.4} max {:.4}; 2 mm: sustained {:.4} late {:.4} max {:.4} rad/s",
        none.post_impact_relative_angvel_sustained,
        none.post_impact_relative_angvel_late,
        none.post_impact_relative_angvel,
        skin.post_impact_relative_angvel_sustained,
        skin.post_impact_relative_angvel_late,
        skin.post_impact_relative_angvel
    );
    // Fig 4.9: ≥ 0.05 rad/s for ≥ 15 ms after the impact
    assert!(skin.post_impact_relative_angvel_sustained >= 0.05);
    // Fig 4.10: within 0.01 rad/s from 15 ms after the impact
    assert!(none.post_impact_relative_angvel_late <= 0.01);
    assert!(none.post_impact_relative_angvel_sustained < 0.01);
}

/// A fresh folder with `skin.toml`: the thesis scenario, 10 cm pads, a 2 mm skin, `head` lines
/// at the top level. Returns (folder, file).
fn skin_file(name: &str, head: &str) -> (PathBuf, PathBuf) {
    let dir = std::env::temp_dir().join(format!("refspread-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("skin.toml");
    let base = root().join("scenarios/thesis.toml");
    let text = format!(
        "base = {base:?}\nname = \"{name}\"\n{head}[setup]\npad_side = 0.10\nskin_thickness = 0.002\n"
    );
    std::fs::write(&p, text).unwrap();
    (dir, p)
}

#[test]
fn a_sweep_records_the_infeasible_state_as_an_outcome() {
    let head = "configs = [\"nominal\"]\nvariants = [\"open-loop\", \"no-rs\"]\n";
    let (dir, p) = skin_file("skin-outcome", head);
    let plan = Plan::new(None, vec![ScenarioFile::load(&p).unwrap()]).unwrap();
    let runner = sweep::default_runner().unwrap();
    let out = dir.join("out");
    let s = sweep::run_sweep(&plan, runner.as_ref(), &SweepOptions::new(&out)).unwrap();
    assert_eq!(s.outcomes.get(Outcome::InfeasiblePostState), 2, "{s:?}");
    assert!(Path::new(&out.join("runs.parquet")).is_file());
    // each row says what the calibration measured
    let t = std::fs::File::open(out.join("runs.parquet")).unwrap();
    use refspread::polars::prelude::{ParquetReader, SerReader};
    let df = ParquetReader::new(t).finish().unwrap();
    let errors = df.column("error").unwrap().str().unwrap().clone();
    for e in errors.iter() {
        let e = e.unwrap_or_default();
        assert!(e.starts_with("infeasible post-impact state"), "{e}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `refspread run` on a skin setup stops with the named error and leaves the calibration (its
/// nominal run's angular velocities, for skin_feasibility), not a run built on it.
#[test]
fn run_reports_the_infeasible_calibration_and_writes_it() {
    let (dir, p) = skin_file("skin-run", "");
    let out = dir.join("out");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_refspread"))
        .args(["run", p.to_str().unwrap(), "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(err.contains("infeasible post-impact state"), "{err}");
    assert!(out.join("calibration.parquet").is_file());
    let json = std::fs::read_to_string(out.join("calibration.json")).unwrap();
    assert!(json.contains("\"feasible\": false"), "{json}");
    assert!(
        !out.join("trace.parquet").exists(),
        "no run on an infeasible state"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Compliant pads with rigid-pad references (`setup.rigid_pad_reference`): the calibration's
/// nominal impact runs on rigid pads, the runs' plant keeps the 2 mm skin, and the lift goes
/// through (where the skin's own calibration is infeasible, above).
#[test]
fn a_rigid_pad_reference_lets_a_skinned_plant_lift() {
    let mut sc = scenario(0.002);
    sc.setup.rigid_pad_reference = Some(true);
    let scene = sc.scene().unwrap();
    assert!(scene.rigid_pad_reference);
    let (setup, cal) = Setup::calibrated(&sc, &scene).unwrap();
    // the reference is the rigid pads' one: the same calibration as without the skin
    let (_, rigid) = Setup::calibrated(&scenario(0.0), &scenario(0.0).scene().unwrap()).unwrap();
    assert_eq!(cal, rigid);
    // the plant runs the skin
    assert_eq!(setup.scene.skin_thickness, 0.002);
    let r = run_with(&sc, &setup, &RunOptions::default()).unwrap();
    let m = &r.summary.record.metrics;
    println!(
        "2 mm skin on rigid-pad references: {} (sustained relative angvel {:.4} rad/s, slip {:.4} m)",
        r.summary.record.outcome, m.post_impact_relative_angvel_sustained, m.max_pad_slip
    );
    assert_eq!(r.summary.record.outcome, Outcome::Lifted);
    // the skin is still there: the pads keep turning against the box after the impact
    assert!(m.post_impact_relative_angvel_sustained >= 0.02, "{m:?}");
}
