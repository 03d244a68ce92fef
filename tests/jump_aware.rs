//! `jump-aware-qp` (docs/controllers/jump-aware-qp.md): the bound rows against the prediction,
//! the bounds' hold at every ante-impact step, the bounds made inactive against
//! `rs-no-intermediate`, and how joint-velocity noise comes back through an active bound.

mod common;

use refspread::control::strategies::jump_aware::{JumpAware, JumpStep};
use refspread::control::{ControllerEntry, Variant};
use refspread::scenario::Scenario;
use refspread::sim::{run_controller, RunOptions, RunResult, Setup};
use std::path::Path;
use std::sync::Mutex;

fn scenario() -> Scenario {
    Scenario::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/thesis.toml")).unwrap()
}

fn opts(config: &str, variant: Variant) -> RunOptions {
    RunOptions {
        config: config.into(),
        variant,
        ..RunOptions::default()
    }
}

static STEPS: Mutex<Vec<JumpStep>> = Mutex::new(Vec::new());

fn keep(s: &JumpStep) {
    STEPS.lock().unwrap().push(s.clone());
}

/// `jump-aware-qp` with the probe that keeps every ante-impact step's record.
static PROBED: ControllerEntry = ControllerEntry {
    build: || {
        let mut j = JumpAware::new();
        j.probe = Some(keep);
        Box::new(j)
    },
    ..*Variant::JumpAwareQp.entry()
};

/// Prints what the bounds did in a run (docs/controllers/jump-aware-qp.md, measured results).
fn summarise(what: &str, steps: &[JumpStep], r: &RunResult) {
    use refspread::trace::ColumnData;
    let n = steps.len();
    let active = steps.iter().filter(|s| s.active).count();
    let relaxed = steps.iter().filter(|s| s.relaxed).count();
    let fa = steps.iter().find(|s| s.active);
    let first_active = fa.map_or(f64::NAN, |s| s.t);
    if let Some(s) = fa {
        println!(
            "{what}: first active at {:.3}: torque ratio {:.3}, velocity ratio {:.3}",
            s.t, s.tau_ratio, s.velocity_ratio
        );
    }
    let last = steps.last().unwrap();
    let predicted = last.tau_jump.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let joint = last
        .tau_jump
        .iter()
        .position(|v| v.abs() == predicted)
        .unwrap();
    println!(
        "{what}: the largest predicted |Δτ| on arm {} joint A{}",
        joint / 7 + 1,
        joint % 7 + 1
    );
    let m = &r.summary.record.metrics;
    // the pads' normal speed (box faces ⟂ y) at the last step before the first impact
    let col = |n: &str| match r.trace.column(n).unwrap() {
        ColumnData::F64(x) => x[steps.len() - 1],
        _ => f64::NAN,
    };
    let vn = [col("kuka1_vel_y").abs(), col("kuka2_vel_y").abs()];
    println!(
        "{what}: {n} ante steps, a bound active in {active} (from t = {first_active:.3} s), relaxed {relaxed}; at the last ante step (t = {:.3}) predicted |Δτ| {predicted:.1} N m (ratio to its bound {:.3}), normal speed {:.3}/{:.3} m/s; outcome {}, first impact {:.3} s, spread {:.1} ms, peak tau jump {:.1} N m, final box error {:.2e} m",
        last.t, last.tau_ratio, vn[0], vn[1], r.summary.record.outcome, m.t_first_impact,
        m.impact_spread * 1e3, m.peak_tau_jump, m.final_box_pos_err
    );
}

/// Test 4 of the design: over the nominal run and every appendix-C configuration, at every
/// ante-impact step that was not relaxed the solved q̈ satisfies the bound rows to 1e-9 (in the
/// exact solver's row scale); none is relaxed there.
#[test]
fn the_bounds_hold_at_every_ante_step() {
    let sc = scenario();
    let (setup, _) = Setup::calibrated_for(
        &sc,
        &sc.scene().unwrap(),
        Variant::JumpAwareQp.ante_family(),
    )
    .unwrap();
    for config in sc.config_names() {
        STEPS.lock().unwrap().clear();
        let o = opts(&config, Variant::JumpAwareQp);
        let start = std::time::Instant::now();
        let r = run_controller(&sc, &setup, &o, &PROBED).unwrap();
        let wall = start.elapsed().as_secs_f64();
        // the same run with the thesis's ante-impact QP (its cost per step, against this one's)
        let start = std::time::Instant::now();
        let thesis = Variant::RsNoIntermediate.entry();
        run_controller(&sc, &setup, &o, thesis).unwrap();
        let wall_thesis = start.elapsed().as_secs_f64();
        let steps = STEPS.lock().unwrap().clone();
        summarise(&config, &steps, &r);
        println!(
            "{config}: wall {:.0} ms against rs-no-intermediate's {:.0} ms: {:+.1} µs per ante step",
            wall * 1e3,
            wall_thesis * 1e3,
            (wall - wall_thesis) * 1e6 / steps.len() as f64
        );
        assert!(!steps.is_empty());
        for s in &steps {
            if !s.relaxed {
                assert!(
                    s.violation <= 1e-9,
                    "{config} t = {}: {:e}",
                    s.t,
                    s.violation
                );
            }
        }
        assert_eq!(steps.iter().filter(|s| s.relaxed).count(), 0, "{config}");
    }
}

static INACTIVE_STEPS: Mutex<Vec<JumpStep>> = Mutex::new(Vec::new());

fn keep_inactive(s: &JumpStep) {
    INACTIVE_STEPS.lock().unwrap().push(s.clone());
}

/// Test 3 of the design: with the torque-jump bound made inactive (m = 1e6) and the
/// velocity-jump bound off, the controller equals `rs-no-intermediate` bit for bit on one
/// shared setup (inactive rows never enter the exact solve); so does the ablation m = 3.5.
#[test]
fn inactive_bounds_equal_rs_no_intermediate() {
    static INACTIVE: ControllerEntry = ControllerEntry {
        build: || {
            let mut j = JumpAware::new();
            j.torque_jump_scale = 1e6;
            j.velocity_jump_bound = false;
            j.probe = Some(keep_inactive);
            Box::new(j)
        },
        ..*Variant::JumpAwareQp.entry()
    };
    let sc = scenario();
    let (setup, _) = Setup::calibrated(&sc, &sc.scene().unwrap()).unwrap();
    for config in ["nominal", "p3"] {
        let o = opts(config, Variant::RsNoIntermediate);
        INACTIVE_STEPS.lock().unwrap().clear();
        let a = run_controller(&sc, &setup, &o, &INACTIVE).unwrap();
        let steps = INACTIVE_STEPS.lock().unwrap().clone();
        let last = steps.last().unwrap();
        let peak = steps.iter().map(|s| s.tau_ratio).fold(0.0, f64::max);
        println!(
            "{config}, unbounded (the thesis's approach): predicted |Δτ|/τ_max {:.3} at the last ante step (t = {:.3}), peak {:.3}",
            last.tau_ratio * 1e6,
            last.t,
            peak * 1e6
        );
        let b = run_controller(&sc, &setup, &o, Variant::RsNoIntermediate.entry()).unwrap();
        assert_eq!(a.trace.n_rows(), b.trace.n_rows());
        assert_eq!(common::trace_diff(&a, &b), None, "{config}");
        assert_eq!(
            format!("{:?}", a.summary.record.metrics),
            format!("{:?}", b.summary.record.metrics),
            "{config}"
        );
        // the source's multiplier, m = 3.5, with the velocity bound on: on the thesis's speed
        // neither bound binds (the prediction peaks at 1.6 τ_max), so the run is the same
        let c = run_controller(&sc, &setup, &o, &SOURCE_SCALE).unwrap();
        assert_eq!(common::trace_diff(&c, &b), None, "{config}, m = 3.5");
    }
}

/// The ablation with the source's torque-jump multiplier ([code-u]: 3.5 × the torque limits).
static SOURCE_SCALE: ControllerEntry = ControllerEntry {
    build: || {
        let mut j = JumpAware::new();
        j.torque_jump_scale = 3.5;
        Box::new(j)
    },
    ..*Variant::JumpAwareQp.entry()
};

/// Per run: ante-impact steps, steps with a bound row active, steps relaxed (the bounded QP
/// failed). Each run executes on one thread, so a thread-local tally is the run's.
mod tally {
    use super::JumpStep;
    use std::cell::Cell;
    thread_local! { static T: Cell<[usize; 3]> = const { Cell::new([0; 3]) }; }
    pub fn probe(s: &JumpStep) {
        let mut t = T.get();
        t[0] += 1;
        t[1] += s.active as usize;
        t[2] += s.relaxed as usize;
        T.set(t);
    }
    pub fn take() -> [usize; 3] {
        T.replace([0; 3])
    }
}

static TALLIED: ControllerEntry = ControllerEntry {
    build: || {
        let mut j = JumpAware::new();
        j.probe = Some(tally::probe);
        Box::new(j)
    },
    ..*Variant::JumpAwareQp.entry()
};

static TALLIED_SOURCE_SCALE: ControllerEntry = ControllerEntry {
    build: || {
        let mut j = JumpAware::new();
        j.torque_jump_scale = 3.5;
        j.probe = Some(tally::probe);
        Box::new(j)
    },
    ..*Variant::JumpAwareQp.entry()
};

/// Why joint-velocity noise undoes `jump-aware-qp` (the fault study, 0.2 rad/s): an active bound
/// row holds H_a(ν + Δt q̈) at its limit, so the noise in the measured ν comes back in q̈ with
/// gain 1/Δt (0.2 rad/s → 200 rad/s²) and the torques saturate long before the impact; and
/// the bounded QP turns infeasible at a quarter of the steps, so that the command alternates
/// between the bounded and the unbounded QP. The same runs with m = 3.5 (no bound ever active)
/// lift and never saturate, as `rs-no-intermediate` does. Measured on the study's first 8
/// seeds: m = 1.3 lifts 1 of 8 with 515 saturated steps, 2684 of 8062 ante-impact steps with a
/// bound active, 1868 relaxed; m = 3.5 lifts 7 of 8 (the eighth slips, as with
/// `rs-no-intermediate`), none saturated, no bound active.
#[test]
fn velocity_noise_comes_back_through_an_active_bound() {
    use rayon::prelude::*;
    use refspread::outcome::Outcome;
    use refspread::scenario::ScenarioFile;
    use refspread::sweep::Plan;
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("studies/faults/velocity-noise.toml");
    let plan = Plan::new(None, vec![ScenarioFile::load(&file).unwrap()]).unwrap();
    let specs: Vec<_> = (0..plan.len())
        .map(|i| plan.spec(i).unwrap())
        .filter(|s| {
            s.variant == Variant::JumpAwareQp
                && s.seed_index < 8
                && s.axes == [("sensors.joint_velocity_noise".to_string(), 0.2)]
        })
        .collect();
    assert_eq!(specs.len(), 8);
    let jobs: Vec<_> = specs
        .iter()
        .flat_map(|s| [(s, &TALLIED), (s, &TALLIED_SOURCE_SCALE)])
        .collect();
    let out: Vec<(bool, f64, [usize; 3])> = jobs
        .par_iter()
        .map(|&(s, e)| {
            let (setup, _) = Setup::calibrated_for(&s.resolved, &s.scene, e.ante).unwrap();
            let o = RunOptions {
                config: s.config.clone(),
                q0: Some(s.q0),
                variant: s.variant,
                t_end: Some(s.resolved.timing.post_tf),
                fault_seed: s.seed,
                ..RunOptions::default()
            };
            tally::take();
            let r = run_controller(&s.resolved, &setup, &o, e).unwrap();
            let rec = &r.summary.record;
            (
                rec.outcome == Outcome::Lifted,
                rec.metrics.saturated_steps,
                tally::take(),
            )
        })
        .collect();
    let sum = |m: usize| {
        let rows = out.iter().skip(m).step_by(2);
        let lifted = rows.clone().filter(|r| r.0).count();
        let sat: f64 = rows.clone().map(|r| r.1).sum();
        let t = rows.fold([0; 3], |a, r| [a[0] + r.2[0], a[1] + r.2[1], a[2] + r.2[2]]);
        (lifted, sat, t)
    };
    let (l13, s13, t13) = sum(0);
    let (l35, s35, t35) = sum(1);
    println!(
        "0.2 rad/s, 8 seeds: m = 1.3 lifts {l13}/8, {s13} saturated steps, {} of {} ante steps with a bound active, {} relaxed; m = 3.5 lifts {l35}/8, {s35} saturated, {} active, {} relaxed",
        t13[1], t13[0], t13[2], t35[1], t35[2]
    );
    assert!(s13 > 100.0 && t13[2] > t13[0] / 10 && l13 <= 2, "m = 1.3");
    assert!(
        s35 == 0.0 && t35[1] == 0 && t35[2] == 0 && l35 >= 7,
        "m = 3.5"
    );
}
