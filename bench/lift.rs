//! Whole-run benchmark of the full closed-loop lift: for the nominal thesis setup
//! and each reference-spreading variant, the wall time of one 2.0 s run and its split into
//! plant (step + sense), controller (model update, references, QP assembly, telemetry) and QP
//! solve, with the QP solve time median / p99 per mode. Medians over repeated runs.
//! Run: `cargo bench --bench lift`.

use refspread::control::qp::QpStatus;
use refspread::control::{Controller, Mode, Variant};
use refspread::plant::Plant;
use refspread::scenario::Scenario;
use refspread::sim::{controller_settings, ModeScope, RunOptions, Setup};
use std::time::Instant;

fn pct(v: &mut [f64], p: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * p).round() as usize]
}

fn main() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/thesis.toml");
    let sc = Scenario::load(std::path::Path::new(path)).unwrap();
    let (setup, _) = Setup::calibrated(&sc, &sc.scene().unwrap()).unwrap();
    let q0 = sc.initial_q("nominal").unwrap();
    let dt = sc.timing.control_period;
    let n = (sc.timing.post_tf / dt).round() as usize;
    println!("nominal thesis setup, {n} steps of {dt} s, box shifted +1 cm along y (an intermediate mode happens)");
    for variant in [
        Variant::OpenLoop,
        Variant::PartialOpenLoop,
        Variant::Feedforward,
    ] {
        let mut walls = Vec::new();
        let (mut plant_t, mut ctrl_t, mut solve_t) = (Vec::new(), Vec::new(), Vec::new());
        let (mut model_t, mut assemble_t) = (Vec::new(), Vec::new());
        // plant step time per step in the contact phase (4 substeps), the held grasp (2) and
        // free flight (1)
        let (mut step_contact, mut step_hold, mut step_free) = (Vec::new(), Vec::new(), Vec::new());
        let mut per_mode: [Vec<f64>; 3] = [Vec::new(), Vec::new(), Vec::new()];
        // steps solved by the exact fast path, per mode
        let mut exact = [0usize; 3];
        for _rep in 0..5 {
            let mut s2 = setup.clone();
            s2.scene.box_offset.y = 0.01;
            let opts = RunOptions {
                variant,
                ..RunOptions::default()
            };
            let st = controller_settings(&sc, &s2.scene, &opts, ModeScope::AllModes);
            let mut ctrl = Controller::new(s2.model.clone(), s2.refs.clone(), st);
            let mut plant = Plant::new(&s2.desc, &s2.scene, s2.bases).unwrap();
            plant.set_state(&q0, &[refspread::model::VecJ::zeros(); 2]);
            let (mut tp, mut tc, mut ts) = (0.0, 0.0, 0.0);
            let (mut tm, mut ta) = (0.0, 0.0);
            let start = Instant::now();
            for _ in 0..n {
                let t0 = Instant::now();
                let s = plant.sense();
                let t1 = Instant::now();
                let out = ctrl.step(&s);
                let t2 = Instant::now();
                let before = plant.step_counts();
                plant.step(&out.command);
                let t3 = Instant::now();
                let us = (t3 - t2).as_secs_f64() * 1e6;
                let after = plant.step_counts();
                if after.contact > before.contact {
                    step_contact.push(us);
                } else if after.hold > before.hold {
                    step_hold.push(us);
                } else {
                    step_free.push(us);
                }
                let solve = out.qp.solve_us;
                let parts = out.timing;
                tm += parts.model_us * 1e-6;
                ta += parts.assemble_us * 1e-6;
                tp += (t1 - t0 + (t3 - t2)).as_secs_f64();
                tc += (t2 - t1).as_secs_f64() - solve * 1e-6;
                ts += solve * 1e-6;
                let m = match out.mode {
                    Mode::Ante => 0,
                    Mode::Intermediate => 1,
                    Mode::Post => 2,
                };
                per_mode[m].push(solve);
                if out.qp.status == QpStatus::SolvedExact {
                    exact[m] += 1;
                }
            }
            walls.push(start.elapsed().as_secs_f64() * 1e3);
            plant_t.push(tp * 1e3);
            ctrl_t.push(tc * 1e3);
            solve_t.push(ts * 1e3);
            model_t.push(tm * 1e3);
            assemble_t.push(ta * 1e3);
        }
        println!(
            "{:<18} run {:6.1} ms (median of 5) = plant {:5.1} ms + controller {:5.1} ms + QP solve {:5.1} ms",
            variant.as_str(),
            pct(&mut walls, 0.5),
            pct(&mut plant_t, 0.5),
            pct(&mut ctrl_t, 0.5),
            pct(&mut solve_t, 0.5)
        );
        println!(
            "    of the controller: model update {:5.1} ms, QP assembly {:5.1} ms (the rest: references, post-impact frame, telemetry, mode logic)",
            pct(&mut model_t, 0.5),
            pct(&mut assemble_t, 0.5)
        );
        println!(
            "    plant step median: contact phase {:5.1} µs ({} steps), held grasp {:5.1} µs ({} steps), free flight {:5.1} µs ({} steps)",
            pct(&mut step_contact, 0.5),
            step_contact.len() / 5,
            pct(&mut step_hold, 0.5),
            step_hold.len() / 5,
            pct(&mut step_free, 0.5),
            step_free.len() / 5
        );
        for ((name, v), ex) in ["ante", "intermediate", "post"]
            .iter()
            .zip(per_mode.iter_mut())
            .zip(exact)
        {
            println!(
                "    QP solve, {name:<12}: median {:7.1} µs, p99 {:7.1} µs over {} steps ({:.1} % exact fast path)",
                pct(v, 0.5),
                pct(v, 0.99),
                v.len(),
                100.0 * ex as f64 / v.len().max(1) as f64
            );
        }
    }
}
