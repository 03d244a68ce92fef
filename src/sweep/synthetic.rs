//! A synthetic runner: a cheap deterministic function of the run spec with plausible metric
//! values, used to exercise the sweep machinery (tests, `refspread sweep --runner synthetic`)
//! while the closed-loop runner is not plugged in. Configurations named `panic`, `error` and
//! `nan` make it panic, return an error and return non-finite metrics (outcome `diverged`).

use super::{RunRecord, RunSpec, Runner, METRICS};
use anyhow::{bail, Result};
use polars::prelude::*;

#[derive(Clone, Debug, Default)]
pub struct SyntheticRunner {
    /// Sleep per run (ms), to make interruptions testable.
    pub delay_ms: u64,
}

impl Runner for SyntheticRunner {
    fn run(&self, spec: &RunSpec, want_trace: bool) -> Result<RunRecord> {
        match spec.config.as_str() {
            "panic" => panic!("synthetic panic in run {}", spec.run_index),
            "error" => bail!("synthetic error in run {}", spec.run_index),
            _ => {}
        }
        if self.delay_ms > 0 {
            std::thread::sleep(std::time::Duration::from_millis(self.delay_ms));
        }
        let s = &spec.resolved;
        let nominal = s.initial_q("nominal")?;
        let dq: f64 = (0..2).map(|a| (spec.q0[a] - nominal[a]).norm()).sum();
        let v = crate::control::Variant::ALL
            .iter()
            .position(|x| x.as_str() == spec.variant)
            .unwrap_or(0) as f64;
        let mut rng = super::rng::Rng::new(spec.run_seed);
        let noise = 1e-3 * rng.uniform();
        let sc = &spec.scene;
        let t1 = s.timing.tau + sc.box_offset.y.abs() / 0.33 - sc.contact_skin / 0.33 + noise;
        let gap = (sc.box_offset.y.abs() + sc.box_yaw.abs() * 0.15) / 0.33;
        let mut m: Vec<(&'static str, f64)> = METRICS.iter().map(|n| (*n, f64::NAN)).collect();
        let mut set = |name: &str, x: f64| {
            if let Some(e) = m.iter_mut().find(|e| e.0 == name) {
                e.1 = x;
            }
        };
        set("t_first_impact", t1);
        set("t_full_contact", t1 + gap);
        set("intermediate_duration", gap);
        set("impact_events_kuka1", 1.0);
        set("impact_events_kuka2", 1.0 + (gap > 0.0) as u8 as f64);
        set("peak_pos_err_ante", 0.002 + 0.1 * dq);
        set("peak_pos_err_post", 0.01 * (1.0 + v) * sc.box_mass);
        set("peak_tau", 20.0 + 5.0 * sc.box_mass + 10.0 * v);
        set("peak_contact_force", 30.0 * sc.box_mass * (1.0 + gap));
        set("final_box_pos_err", 0.001 * (1.0 + v) + dq * 1e-2);
        if s.variants.len() > 1 && spec.variant == "open-loop" {
            set("impact_map_vel_err", 0.05 + dq);
        }
        let outcome = if spec.config == "nan" {
            for e in m.iter_mut() {
                e.1 = f64::NAN;
            }
            "diverged"
        } else {
            "ok"
        };
        let trace = if want_trace {
            let t: Vec<f64> = (0..10)
                .map(|k| k as f64 * s.timing.control_period)
                .collect();
            let q: Vec<f64> = t.iter().map(|x| spec.q0[0][0] + x).collect();
            Some(DataFrame::new_infer_height(vec![
                Column::new("t".into(), t),
                Column::new("kuka1_q1".into(), q),
            ])?)
        } else {
            None
        };
        Ok(RunRecord {
            outcome: outcome.into(),
            metrics: m,
            qp_failures: (spec.run_index % 3 == 2) as u64,
            qp_max_iterations: 10 + (spec.run_index % 7) as u64,
            qp_solve_us_median: 250.0,
            qp_solve_us_max: 900.0,
            trace,
            ..RunRecord::default()
        })
    }
}
