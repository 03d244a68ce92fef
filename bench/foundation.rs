//! Foundation benchmarks: one plant step (both arms + box resting on the platform) and one
//! controller-model update (M, h, pad and link-4 Jacobians, J̇q̇ for both arms).
//! Run: `cargo bench --bench foundation`. Prints medians over many calls.

use refspread::interface::TorqueCommand;
use refspread::model::{Data, Jac, VecJ, LINK4, PAD_LINK};
use refspread::plant::Plant;
use refspread::scene::SceneConfig;
use std::hint::black_box;
use std::time::Instant;

fn median_us(mut samples: Vec<f64>) -> (f64, f64) {
    samples.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let med = samples[samples.len() / 2];
    let p99 = samples[(samples.len() as f64 * 0.99) as usize];
    (med, p99)
}

/// Time `f` in batches of `batch` calls; returns per-call µs samples.
fn time_batches(n_batches: usize, batch: usize, mut f: impl FnMut()) -> Vec<f64> {
    let mut out = Vec::with_capacity(n_batches);
    for _ in 0..n_batches {
        let t = Instant::now();
        for _ in 0..batch {
            f();
        }
        out.push(t.elapsed().as_secs_f64() * 1e6 / batch as f64);
    }
    out
}

fn bench_plant(iterations: usize) {
    let scene = SceneConfig {
        solver_iterations: iterations,
        free_solver_iterations: iterations,
        ..SceneConfig::default()
    };
    let desc = scene.arm_description().unwrap();
    let bases = scene.mounting.bases(&desc);
    let model = scene.model().unwrap();
    let mut plant = Plant::new(&desc, &scene, bases).unwrap();
    let q0 = [
        VecJ::from(scene.mounting.q0[0]),
        VecJ::from(scene.mounting.q0[1]),
    ];
    plant.set_state(&q0, &[VecJ::zeros(); 2]);
    let mut data = model.data();
    let mut cmd = TorqueCommand::default();
    // hold the arms with gravity compensation from the model
    let samples = time_batches(200, 10, || {
        let s = plant.sense();
        model.update(&mut data, &s.q, &s.dq);
        for a in 0..2 {
            cmd.tau[a] = data.arms[a].gravity;
        }
        plant.step(black_box(&cmd));
    });
    let (med, p99) = median_us(samples);
    println!("plant step (2 arms + box on platform, {iterations} solver iteration(s)), incl. sense: median {med:.1} µs, p99 {p99:.1} µs");
}

fn bench_model() {
    let scene = SceneConfig::default();
    let model = scene.model().unwrap();
    let mut data: Data = model.data();
    let q = [
        VecJ::from(scene.mounting.q0[0]),
        VecJ::from(scene.mounting.q0[1]),
    ];
    let dq = [VecJ::from_element(0.3), VecJ::from_element(-0.2)];
    let mut jac = Jac::zeros();
    let samples = time_batches(500, 100, || {
        model.update(&mut data, black_box(&q), black_box(&dq));
        for a in 0..2 {
            let arm = &model.arms[a];
            let d = &data.arms[a];
            let pad = arm.pad_pose(d);
            arm.point_jacobian(d, PAD_LINK, &pad.p, &mut jac);
            black_box(&jac);
            black_box(arm.point_jdot_qdot(d, PAD_LINK, &pad.p));
            let p4 = d.o_m[LINK4].p;
            arm.point_jacobian(d, LINK4, &p4, &mut jac);
            black_box(&jac);
            black_box(arm.point_jdot_qdot(d, LINK4, &p4));
        }
    });
    let (med, p99) = median_us(samples);
    println!("model update (both arms: FK, M, h, G, pad + link-4 Jacobians and J̇q̇): median {med:.2} µs, p99 {p99:.2} µs");
}

fn main() {
    // `cargo bench` passes --bench; ignore arguments.
    bench_model();
    bench_plant(4);
    bench_plant(1);
}
