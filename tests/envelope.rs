//! The axes that reach failure: a weaker arm (`setup.torque_limit_scale`, plant and controller
//! alike) and the impact speed's bound (`ante.impact_speed_scale` up to 4).

use refspread::model::description::ArmDescription;
use refspread::outcome::Outcome;
use refspread::scenario::Scenario;
use refspread::sim::{run_with, RunOptions, Setup};

fn scenario() -> Scenario {
    Scenario::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/thesis.toml"
    )))
    .unwrap()
}

/// The limits of the model (the controller's QP) are the LWR's times the scale, and so are
/// those the run measures its torque ratio against; the nominal lift needs about 48 N m on
/// joint 2 (27 % of 176 N m): with 30 % of the limits it still lifts at 92 % of them, with 20 %
/// it saturates and the box slips.
#[test]
fn a_weaker_arm_saturates_and_fails_where_the_lwr_lifts() {
    let lwr = ArmDescription::default_arm();
    let lift = |scale: f64| {
        let mut sc = scenario();
        sc.setup.torque_limit_scale = Some(scale);
        let scene = sc.scene().unwrap();
        let (setup, _) = Setup::calibrated(&sc, &scene).unwrap();
        for (a, arm) in setup.model.arms.iter().enumerate() {
            for (j, joint) in lwr.joints.iter().enumerate() {
                assert_eq!(
                    arm.max_torque[j],
                    joint.max_torque * scale,
                    "arm {a} joint {j}"
                );
            }
        }
        let r = run_with(&sc, &setup, &RunOptions::default()).unwrap();
        let s = &r.summary;
        println!(
            "torque limits x{scale}: {} (peak |tau|/tau_max {:.3}, saturated steps {})",
            s.record.outcome, s.record.metrics.peak_tau_ratio, s.record.metrics.saturated_steps
        );
        // the commands stay within the scaled limits (ratio against them)
        assert!(s.max_torque_ratio <= 1.0 + 1e-9, "{}", s.max_torque_ratio);
        s.clone()
    };
    let full = lift(1.0);
    assert_eq!(full.record.outcome, Outcome::Lifted);
    let weak = lift(0.3);
    assert_eq!(weak.record.outcome, Outcome::Lifted);
    // the same torques against 30 % of the limits
    assert!(
        (weak.record.metrics.peak_tau_ratio - full.record.metrics.peak_tau_ratio / 0.3).abs()
            < 0.02
    );
    let weakest = lift(0.2);
    assert_ne!(weakest.record.outcome, Outcome::Lifted);
    assert!(weakest.record.metrics.saturated_steps > 0.0);
}

/// The bound of the impact speed axis: 4 is accepted, beyond it is refused with the field.
#[test]
fn the_impact_speed_scale_stops_at_four() {
    let base = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/thesis.toml"
    ))
    .unwrap();
    let with = |s: f64| {
        let text = base.replace(
            "[ante.position.kuka1]",
            &format!("[ante]\nimpact_speed_scale = {s}\n[ante.position.kuka1]"),
        );
        Scenario::parse(&text, "speed.toml")
    };
    assert!(with(4.0).is_ok());
    let e = format!("{:#}", with(4.5).unwrap_err());
    assert!(
        e.contains("speed.toml")
            && e.contains("field `ante.impact_speed_scale`")
            && e.contains("[0.1, 4]"),
        "{e}"
    );
}
