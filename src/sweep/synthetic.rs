//! A synthetic runner: a cheap deterministic function of the run spec with plausible metric
//! values, used to exercise the sweep machinery (tests, `refspread sweep --runner synthetic`)
//! while the closed-loop runner is not plugged in. Configurations named `panic`, `error` and
//! `nan` make it panic, return an error and return non-finite metrics (outcome `diverged`). In a
//! `[frontier]` file a run is `lifted` while impact speed scale × box mass × (1 + 20 |box
//! offset y|) stays below a capacity of the variant and seed, else `slipped`.

use super::{RunOutput, RunSpec, Runner};
use crate::control::Variant;
use crate::outcome::Outcome;
use crate::polars::prelude::*;
use crate::sim::{LiftMetrics, QpSummary, RunRecord};
use anyhow::{bail, Result};

#[derive(Clone, Debug, Default)]
pub struct SyntheticRunner {
    /// Sleep per run (ms), to make interruptions testable.
    pub delay_ms: u64,
}

impl Runner for SyntheticRunner {
    fn run(&self, spec: &RunSpec, want_trace: bool) -> Result<RunOutput> {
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
        let v = Variant::ALL
            .iter()
            .position(|x| *x == spec.variant)
            .unwrap_or(0) as f64;
        let mut rng = super::rng::Rng::new(spec.run_seed);
        let noise = 1e-3 * rng.uniform();
        let sc = &spec.scene;
        let t1 = s.timing.tau + sc.box_offset.y.abs() / 0.33 - sc.contact_margin / 0.33 + noise;
        let gap = (sc.box_offset.y.abs() + sc.box_yaw.abs() * 0.15) / 0.33;
        let mut m = LiftMetrics::nan();
        m.t_first_impact = t1;
        m.t_full_contact = t1 + gap;
        m.intermediate_duration = gap;
        m.impact_events_kuka1 = 1.0;
        m.impact_events_kuka2 = 1.0 + (gap > 0.0) as u8 as f64;
        m.peak_pos_err_ante = 0.002 + 0.1 * dq;
        m.peak_pos_err_post = 0.01 * (1.0 + v) * sc.box_mass;
        m.peak_tau = 20.0 + 5.0 * sc.box_mass + 10.0 * v;
        m.peak_contact_force = 30.0 * sc.box_mass * (1.0 + gap);
        m.final_box_pos_err = 0.001 * (1.0 + v) + dq * 1e-2;
        if s.variants.len() > 1 && spec.variant == Variant::OpenLoop {
            m.impact_map_energy_err = 0.05 + dq;
        }
        let mut outcome = if spec.config == "nan" {
            m = LiftMetrics::nan();
            Outcome::Diverged
        } else {
            Outcome::Ok
        };
        if s.frontier.is_some() && outcome == Outcome::Ok {
            // a frontier file: a box lift that holds while a load (speed × mass × offset) stays
            // below a capacity of the variant and the seed
            let load =
                s.ante.impact_speed_scale * sc.box_mass * (1.0 + 20.0 * sc.box_offset.y.abs());
            let capacity = 3.0 + 0.25 * v + (spec.seed % 1000) as f64 * 1e-3;
            m.peak_tau_ratio = (load / capacity).min(1.0);
            m.saturated_steps = f64::from(u8::from(load > 0.9 * capacity));
            m.intermediate_timed_out = f64::from(u8::from(load > 0.8 * capacity));
            outcome = if load <= capacity {
                Outcome::Lifted
            } else {
                Outcome::Slipped
            };
        }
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
        let qp = QpSummary {
            failures: (spec.run_index % 3 == 2) as u64,
            iterations_max: 10 + (spec.run_index % 7) as u64,
            solve_us_median: 250.0,
            solve_us_max: 900.0,
        };
        Ok(RunOutput {
            record: RunRecord {
                metrics: m,
                qp,
                ..RunRecord::new(outcome)
            },
            trace,
            frontier: None,
        })
    }
}
