//! The ante-impact task-based QP controller in closed loop with the plant (box absent), the
//! QP on small problems, and the plant/controller separation.

use nalgebra::{DMatrixViewMut, DVectorViewMut};
use refspread::control::qp::{Qp, QpConfig, QpDims, QpStatus};
use refspread::control::tasks::{
    Constraint, ConstraintKind, Task, TaskContext, TorqueLimits, VarLayout,
};
use refspread::model::{VecJ, NJ};
use refspread::outcome::Outcome;
use refspread::scenario::Scenario;
use refspread::scene::SceneConfig;
use refspread::sim::{run_with, RunOptions, RunResult, Setup};
use std::path::{Path, PathBuf};

fn scenario() -> Scenario {
    Scenario::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/thesis.toml")).unwrap()
}

/// The `open-loop` controller's settings for the scenario's timing and gains and the setup's
/// pads.
fn settings(sc: &Scenario, setup: &Setup) -> refspread::control::ControllerSettings {
    refspread::control::ControllerSettings::new(
        refspread::control::Variant::OpenLoop,
        sc.timing,
        sc.gains.clone(),
        setup.scene.pad_side,
        setup.scene.friction,
    )
}

/// Runs every configuration with and without the direction task, two threads.
fn run_all(sc: &Scenario, setup: &Setup) -> Vec<(String, bool, RunResult)> {
    let mut jobs = Vec::new();
    for dir in [true, false] {
        for c in sc.config_names() {
            jobs.push((c, dir));
        }
    }
    let (a, b) = jobs.split_at(jobs.len() / 2);
    let work = |part: &[(String, bool)]| {
        part.iter()
            .map(|(c, dir)| {
                let opts = RunOptions {
                    config: c.clone(),
                    use_direction_task: *dir,
                    ..RunOptions::default()
                };
                (c.clone(), *dir, run_with(sc, setup, &opts).unwrap())
            })
            .collect::<Vec<_>>()
    };
    std::thread::scope(|s| {
        let h = s.spawn(|| work(a));
        let mut out = work(b);
        let mut first = h.join().unwrap();
        first.append(&mut out);
        first
    })
}

/// Largest joint difference (deg) between any two runs at t_check.
fn joint_spread_deg(runs: &[&RunResult]) -> f64 {
    let mut m: f64 = 0.0;
    for x in runs {
        for y in runs {
            for a in 0..2 {
                for j in 0..NJ {
                    m = m.max((x.summary.q_at_check[a][j] - y.summary.q_at_check[a][j]).abs());
                }
            }
        }
    }
    m.to_degrees()
}

#[test]
fn closed_loop_tracks_and_joint_states_converge_only_with_the_direction_task() {
    let sc = scenario();
    let setup = Setup::new(&sc, false).unwrap();
    let runs = run_all(&sc, &setup);
    assert_eq!(runs.len(), 14);
    println!("config dir | kuka1 pos mm, ori rad, dir | kuka2 pos mm, ori rad, dir | tau ratio | qp med/max us | wall s");
    for (c, dir, r) in &runs {
        let s = &r.summary;
        let e = &s.errors_at_check;
        println!(
            "{c:8} {dir:5} | {:.3} {:.2e} {:.2e} | {:.3} {:.2e} {:.2e} | {:.6} | {:.0}/{:.0} | {:.3}",
            e[0].pos_m * 1e3,
            e[0].ori_rad,
            e[0].dir,
            e[1].pos_m * 1e3,
            e[1].ori_rad,
            e[1].dir,
            s.max_torque_ratio,
            s.record.qp.solve_us_median,
            s.record.qp.solve_us_max,
            s.wall_time_s
        );
    }
    for (c, dir, r) in &runs {
        let s = &r.summary;
        assert_eq!(s.n_steps, 1330, "{c}");
        assert_eq!(s.record.qp.failures, 0, "{c} dir {dir}: QP failed");
        let almost = r
            .trace
            .str_column("qp_status")
            .unwrap()
            .iter()
            .filter(|x| **x == "almost_solved")
            .count();
        if almost > 0 {
            println!("{c} dir {dir}: {almost} steps with reduced-accuracy status");
        }
        assert_eq!(s.record.outcome, Outcome::Ok);
        assert!(
            s.max_torque_ratio <= 1.0 + 1e-6,
            "{c} dir {dir}: torque ratio {}",
            s.max_torque_ratio
        );
        assert!((s.t_check - 0.9).abs() < 1e-12);
        if *dir {
            for (a, e) in s.errors_at_check.iter().enumerate() {
                assert!(e.pos_m <= 1e-3, "{c} arm {a}: pos error {}", e.pos_m);
                assert!(e.ori_rad <= 0.01, "{c} arm {a}: ori error {}", e.ori_rad);
                assert!(e.dir <= 0.01, "{c} arm {a}: dir error {}", e.dir);
            }
        }
    }
    let with: Vec<_> = runs.iter().filter(|r| r.1).map(|r| &r.2).collect();
    let without: Vec<_> = runs.iter().filter(|r| !r.1).map(|r| &r.2).collect();
    let (sw, so) = (joint_spread_deg(&with), joint_spread_deg(&without));
    println!("joint spread at 0.9 s: with direction task {sw:.4} deg, without {so:.2} deg");
    assert!(sw <= 0.5, "spread with the direction task {sw} deg");
    assert!(so > 0.5, "spread without the direction task {so} deg");
}

#[test]
fn run_writes_trace_and_summary() {
    let sc = scenario();
    let setup = Setup::new(&sc, false).unwrap();
    let opts = RunOptions {
        t_end: Some(0.2),
        ..RunOptions::default()
    };
    let r = run_with(&sc, &setup, &opts).unwrap();
    assert_eq!(r.trace.n_rows(), 200);
    assert!(r
        .trace
        .str_column("mode")
        .unwrap()
        .iter()
        .all(|m| *m == "ante"));
    let dir: PathBuf =
        std::env::temp_dir().join(format!("refspread-control-{}", std::process::id()));
    refspread::cli::run::write_outputs(&dir, &r).unwrap();
    let f = std::fs::File::open(dir.join("trace.parquet")).unwrap();
    use refspread::polars::prelude::SerReader;
    let df = refspread::polars::prelude::ParquetReader::new(f)
        .finish()
        .unwrap();
    assert_eq!(df.height(), 200);
    for name in [
        "t",
        "mode",
        "kuka1_q_0",
        "kuka2_dq_6",
        "kuka1_tau_3",
        "kuka1_pos_x",
        "kuka2_vel_z",
        "kuka1_rot_00",
        "kuka1_rot_22",
        "kuka2_angvel_y",
        "kuka1_dir_x",
        "kuka2_dirvel_z",
        "box_pos_x",
        "box_vel_z",
        "ref_kuka1_pos_x",
        "ref_kuka1_acc_z",
        "ref_kuka2_rot_12",
        "ref_kuka1_angvel_x",
        "ref_kuka1_dir_y",
        "ref_kuka2_dirvel_x",
        "ref_kuka1_diracc_z",
        "kuka1_pos_err",
        "kuka2_ori_err",
        "kuka2_dir_err",
        "qp_status",
        "qp_iterations",
        "qp_solve_us",
    ] {
        assert!(df.column(name).is_ok(), "missing column {name}");
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["config"], "nominal");
    assert_eq!(summary["variant"], "open-loop");
    assert!(summary["qp_solve_us_median"].as_f64().unwrap() > 0.0);
    // no temporary files left behind
    let leftovers = std::fs::read_dir(&dir).unwrap().filter(|e| {
        e.as_ref()
            .unwrap()
            .file_name()
            .to_string_lossy()
            .starts_with('.')
    });
    assert_eq!(leftovers.count(), 0);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A task `½ w ‖x[cols] − target‖²` (H = I on its columns, η = −target).
struct Pull {
    cols: std::ops::Range<usize>,
    target: Vec<f64>,
    w: f64,
}

impl Task for Pull {
    fn dim(&self) -> usize {
        self.cols.len()
    }
    fn weight(&self) -> f64 {
        self.w
    }
    fn fill(
        &self,
        _: &TaskContext,
        h: &mut DMatrixViewMut<'_, f64>,
        eta: &mut DVectorViewMut<'_, f64>,
    ) {
        for (k, c) in self.cols.clone().enumerate() {
            h[(k, c)] = 1.0;
            eta[k] = -self.target[k];
        }
    }
    fn columns(&self, _: &VarLayout) -> std::ops::Range<usize> {
        self.cols.clone()
    }
}

/// `Σ coeffs·x (=|≤) rhs`.
struct Linear {
    kind: ConstraintKind,
    coeffs: Vec<f64>,
    rhs: f64,
}

impl Constraint for Linear {
    fn kind(&self) -> ConstraintKind {
        self.kind
    }
    fn dim(&self) -> usize {
        1
    }
    fn fill(
        &self,
        _: &TaskContext,
        a: &mut DMatrixViewMut<'_, f64>,
        b: &mut DVectorViewMut<'_, f64>,
    ) {
        for (c, v) in self.coeffs.iter().enumerate() {
            a[(0, c)] = *v;
        }
        b[0] = self.rhs;
    }
}

#[test]
fn qp_solves_a_tiny_problem_with_a_known_solution() {
    let model = SceneConfig::default().model().unwrap();
    let data = model.data();
    let layout = VarLayout {
        n: 3,
        arm_ddq: [0, 0],
    };
    let ctx = TaskContext {
        model: &model,
        data: &data,
        layout: &layout,
    };
    let cfg = QpConfig {
        regularisation: 0.0,
        ..QpConfig::default()
    };
    // min ½‖x − (1, 2, 3)‖²  s.t.  x0 + x1 ≤ 2,  x0 − x2 = 0. With x2 = x0:
    // min ½(x0 − 1)² + ½(x1 − 2)² + ½(x0 − 3)², the bound is active (unconstrained x0 = x1 = 2),
    // KKT: 2 x0 − 4 + μ = 0, x1 − 2 + μ = 0, x0 + x1 = 2 ⇒ μ = 4/3, x = (4/3, 2/3, 4/3).
    let task = Pull {
        cols: 0..3,
        target: vec![1.0, 2.0, 3.0],
        w: 1.0,
    };
    let ineq = Linear {
        kind: ConstraintKind::Inequality,
        coeffs: vec![1.0, 1.0, 0.0],
        rhs: 2.0,
    };
    let eq = Linear {
        kind: ConstraintKind::Equality,
        coeffs: vec![1.0, 0.0, -1.0],
        rhs: 0.0,
    };
    for fast_path in [false, true] {
        let mut qp = Qp::new(
            layout,
            QpDims::of(&[&task], &[&ineq, &eq]),
            QpConfig {
                fast_path,
                ..cfg.clone()
            },
        );
        for _ in 0..3 {
            // solved repeatedly: the first call sets the solver up, later ones update its data
            qp.assemble(&ctx, &[&task], &[&ineq, &eq]);
            let rep = qp.solve();
            assert!(rep.status.is_ok(), "{:?}", rep.status);
            // the exact path holds the bound active (its multiplier μ = 4/3 > 0)
            assert_eq!(rep.status == QpStatus::SolvedExact, fast_path);
            if fast_path {
                assert_eq!(rep.active_constraints, 1);
            }
            let x = qp.solution();
            let tol = if fast_path { 1e-12 } else { 1e-6 };
            for (k, want) in [4.0 / 3.0, 2.0 / 3.0, 4.0 / 3.0].iter().enumerate() {
                assert!((x[k] - want).abs() < tol, "x = {x:?}");
            }
        }
    }
    // unconstrained in x2 only when the equality is dropped: x = (0.5, 1.5, 3)
    let mut qp2 = Qp::new(
        layout,
        QpDims::of(&[&task], &[&ineq]),
        QpConfig {
            regularisation: 0.0,
            ..QpConfig::default()
        },
    );
    qp2.assemble(&ctx, &[&task], &[&ineq]);
    assert!(qp2.solve().status.is_ok());
    let x = qp2.solution();
    assert!(
        (x[0] - 0.5).abs() < 1e-6 && (x[1] - 1.5).abs() < 1e-6 && (x[2] - 3.0).abs() < 1e-6,
        "{x:?}"
    );
    // a failure is a status, not a panic: an infeasible pair of inequalities
    let lo = Linear {
        kind: ConstraintKind::Inequality,
        coeffs: vec![-1.0, 0.0, 0.0],
        rhs: -5.0,
    }; // x0 ≥ 5
    let hi = Linear {
        kind: ConstraintKind::Inequality,
        coeffs: vec![1.0, 0.0, 0.0],
        rhs: 1.0,
    }; // x0 ≤ 1
    let mut qp3 = Qp::new(
        layout,
        QpDims::of(&[&task], &[&lo, &hi]),
        QpConfig::default(),
    );
    qp3.assemble(&ctx, &[&task], &[&lo, &hi]);
    let rep = qp3.solve();
    assert!(!rep.status.is_ok(), "{:?}", rep.status);
    println!("infeasible QP status: {}", rep.status.as_str());
}

#[test]
fn torque_bound_becomes_active_for_a_huge_demanded_acceleration() {
    let sc = scenario();
    let model = sc.scene().unwrap().model().unwrap();
    let mut data = model.data();
    let q0 = sc.initial_q("nominal").unwrap();
    model.update(&mut data, &q0, &[VecJ::zeros(); 2]);
    let layout = VarLayout::joints_only();
    let ctx = TaskContext {
        model: &model,
        data: &data,
        layout: &layout,
    };
    // demand 1e4 rad/s² on every joint of both arms
    let task = Pull {
        cols: 0..14,
        target: vec![1e4; 14],
        w: 1.0,
    };
    let lims = [
        TorqueLimits { arm: 0, scale: 1.0 },
        TorqueLimits { arm: 1, scale: 1.0 },
    ];
    // Clarabel and the exact active-set path agree
    let dims = QpDims::of(&[&task], &[&lims[0], &lims[1]]);
    let want = QpDims {
        n_eq: 0,
        n_in: 4 * NJ,
        max_task_dim: 14,
    };
    assert_eq!(dims, want, "the QP is sized from the declared dimensions");
    let mut ipm = Qp::new(
        layout,
        dims,
        QpConfig {
            fast_path: false,
            ..QpConfig::default()
        },
    );
    ipm.assemble(&ctx, &[&task], &[&lims[0], &lims[1]]);
    assert_eq!(ipm.solve().status, QpStatus::Solved);
    let mut qp = Qp::new(layout, dims, QpConfig::default());
    qp.assemble(&ctx, &[&task], &[&lims[0], &lims[1]]);
    let rep = qp.solve();
    assert!(rep.status.is_ok(), "{:?}", rep.status);
    println!(
        "huge demand: {} with {} active torque bounds",
        rep.status.as_str(),
        rep.active_constraints
    );
    let x = qp.solution();
    let d = (x - ipm.solution()).amax() / ipm.solution().amax();
    assert!(d < 1e-6, "fast path vs Clarabel: relative difference {d}");
    for a in 0..2 {
        let ddq = VecJ::from_fn(|j, _| x[7 * a + j]);
        let tau = data.arms[a].mass_matrix * ddq + data.arms[a].nle;
        let mut max_ratio: f64 = 0.0;
        for j in 0..NJ {
            let r = tau[j].abs() / model.arms[a].max_torque[j];
            assert!(r <= 1.0 + 1e-6, "arm {a} joint {j}: ratio {r}");
            max_ratio = max_ratio.max(r);
        }
        assert!(
            max_ratio > 1.0 - 1e-6,
            "arm {a}: no torque bound active (max ratio {max_ratio})"
        );
        assert!(
            ddq.amax() < 1e4 * 0.99,
            "the demanded acceleration must be cut"
        );
    }
    // without the bounds the demand is met
    let mut free = Qp::new(
        layout,
        QpDims::of(&[&task], &[]),
        QpConfig {
            regularisation: 0.0,
            ..QpConfig::default()
        },
    );
    free.assemble(&ctx, &[&task], &[]);
    assert!(free.solve().status.is_ok());
    assert!((free.solution()[3] - 1e4).abs() < 1e-3);
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else {
            out.push(p);
        }
    }
}

/// The controller and its model never use the simulator. Under src/control the text
/// `rapier` appears nowhere; under src/model it appears in no code line (description.rs
/// mentions the plant's engine in its module documentation).
#[test]
fn controller_and_model_do_not_mention_the_engine() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    for (sub, strict) in [("control", true), ("model", false)] {
        let mut files = Vec::new();
        rust_files(&root.join(sub), &mut files);
        assert!(!files.is_empty());
        for f in files {
            let text = std::fs::read_to_string(&f).unwrap();
            for (i, line) in text.lines().enumerate() {
                let code = if strict {
                    line
                } else {
                    line.split("//").next().unwrap_or("")
                };
                assert!(
                    !code.to_lowercase().contains("rapier"),
                    "{}:{}: {line}",
                    f.display(),
                    i + 1
                );
            }
        }
    }
}

#[test]
fn a_failed_solve_is_recorded_and_falls_back_to_gravity_compensation() {
    use refspread::control::{Controller, ControllerSettings, Mode};
    use refspread::interface::SensorReading;
    let sc = scenario();
    let setup = Setup::new(&sc, false).unwrap();
    // one interior-point iteration cannot converge
    let settings = ControllerSettings {
        qp: QpConfig {
            max_iter: 1,
            // Clarabel on every step (the exact fast path would solve this step)
            fast_path: false,
            ..QpConfig::default()
        },
        ..settings(&sc, &setup)
    };
    let mut ctrl = Controller::new(setup.model.clone(), setup.refs.clone(), settings);
    let q = sc.initial_q("p1").unwrap();
    let s = SensorReading {
        q,
        ..SensorReading::default()
    };
    let out = ctrl.step(&s);
    let cmd = out.command;
    assert_eq!(out.mode, Mode::Ante);
    assert_eq!(out.qp.status, QpStatus::MaxIterations);
    assert_eq!(out.qp.iterations, 1);
    let mut d = setup.model.data();
    setup.model.update(&mut d, &q, &[VecJ::zeros(); 2]);
    for a in 0..2 {
        assert!((cmd.tau[a] - d.arms[a].gravity).amax() < 1e-12);
    }
}

mod alloc_count {
    use std::alloc::{GlobalAlloc, Layout, System};
    use std::cell::Cell;

    thread_local! {
        pub static COUNT: Cell<usize> = const { Cell::new(0) };
    }

    pub struct Counting;

    unsafe impl GlobalAlloc for Counting {
        unsafe fn alloc(&self, l: Layout) -> *mut u8 {
            let _ = COUNT.try_with(|c| c.set(c.get() + 1));
            unsafe { System.alloc(l) }
        }
        unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
            unsafe { System.dealloc(p, l) }
        }
        unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
            let _ = COUNT.try_with(|c| c.set(c.get() + 1));
            unsafe { System.realloc(p, l, n) }
        }
    }

    pub fn count() -> usize {
        COUNT.with(|c| c.get())
    }
}

#[global_allocator]
static ALLOC: alloc_count::Counting = alloc_count::Counting;

/// After the first step (which sets the solver up) a control step allocates nothing except
/// the one allocation inside Clarabel's `solve`.
#[test]
fn controller_step_does_not_allocate_after_setup() {
    use refspread::control::Controller;
    use refspread::interface::SensorReading;
    let sc = scenario();
    let setup = Setup::new(&sc, false).unwrap();
    let mut ctrl = Controller::new(
        setup.model.clone(),
        setup.refs.clone(),
        settings(&sc, &setup),
    );
    let q = sc.initial_q("p2").unwrap();
    let mut s = SensorReading {
        q,
        ..SensorReading::default()
    };
    ctrl.step(&s);
    let before = alloc_count::count();
    for k in 1..=100 {
        s.t = k as f64 * 1e-3;
        assert!(ctrl.step(&s).qp.status.is_ok());
    }
    let n = alloc_count::count() - before;
    println!("heap allocations in 100 controller steps: {n}");
    // split: assembly vs solve, on the QP alone
    let model = &setup.model;
    let mut d = model.data();
    model.update(&mut d, &q, &[VecJ::zeros(); 2]);
    let layout = VarLayout::joints_only();
    let ctx = TaskContext {
        model,
        data: &d,
        layout: &layout,
    };
    let task = Pull {
        cols: 0..14,
        target: vec![1.0; 14],
        w: 1.0,
    };
    let lims = [
        TorqueLimits { arm: 0, scale: 1.0 },
        TorqueLimits { arm: 1, scale: 1.0 },
    ];
    let dims = QpDims::of(&[&task], &[&lims[0], &lims[1]]);
    let mut qp = Qp::new(layout, dims, QpConfig::default());
    qp.assemble(&ctx, &[&task], &[&lims[0], &lims[1]]);
    qp.solve();
    let c0 = alloc_count::count();
    qp.assemble(&ctx, &[&task], &[&lims[0], &lims[1]]);
    let c1 = alloc_count::count();
    qp.solve();
    let c2 = alloc_count::count();
    println!("assemble: {} allocations, solve: {}", c1 - c0, c2 - c1);
    assert_eq!(c1 - c0, 0);
    // Clarabel's `solve` resets its internal timer tree (a HashMap of sub-timers) at every
    // call and re-creates one nested map: one allocation per solve that the data-update API
    // cannot avoid. Everything else in a control step is allocation-free.
    assert!(c2 - c1 <= 1);
    assert!(n <= 100, "{n} allocations in 100 steps");
}

/// With zero gains and zero reference acceleration, `H q̈ + η` of each task is the actual
/// second derivative of its quantity (checked by finite differences along
/// q(t) = q + q̇ t + ½ q̈ t²).
#[test]
fn task_rows_match_finite_differences() {
    use refspread::control::tasks::{DirectionTask, OrientationTask, PositionTask};
    use refspread::control::TaskGains;
    use refspread::model::{LINK4, PAD_LINK};
    use refspread::trajectory::{R3Sample, S2Sample, So3Sample};
    let sc = scenario();
    let setup = Setup::new(&sc, false).unwrap();
    let model = &setup.model;
    let q = sc.initial_q("p4").unwrap();
    let dq = [
        VecJ::from_fn(|j, _| 0.3 - 0.1 * j as f64),
        VecJ::from_fn(|j, _| -0.2 + 0.07 * j as f64),
    ];
    let ddq = [
        VecJ::from_fn(|j, _| 0.5 + 0.2 * j as f64),
        VecJ::from_fn(|j, _| -1.0 + 0.3 * j as f64),
    ];
    let zero = TaskGains {
        kp: 0.0,
        kd: 0.0,
        weight: 1.0,
    };
    let z = nalgebra::Vector3::zeros();
    let layout = VarLayout::joints_only();
    let chi = nalgebra::DVector::from_iterator(14, ddq[0].iter().chain(ddq[1].iter()).copied());
    let at = |t: f64| {
        let qs = [0, 1].map(|a| q[a] + dq[a] * t + ddq[a] * (0.5 * t * t));
        let dqs = [0, 1].map(|a| dq[a] + ddq[a] * t);
        let mut d = model.data();
        model.update(&mut d, &qs, &dqs);
        d
    };
    let d0 = at(0.0);
    let ctx = TaskContext {
        model,
        data: &d0,
        layout: &layout,
    };
    let h = 1e-4;
    let (dm, dp) = (at(-h), at(h));
    for a in 0..2 {
        let arm = &model.arms[a];
        let eval = |t: &dyn Task| {
            let mut hm = nalgebra::DMatrix::zeros(3, 14);
            let mut eta = nalgebra::DVector::zeros(3);
            t.fill(&ctx, &mut hm.rows_mut(0, 3), &mut eta.rows_mut(0, 3));
            &hm * &chi + eta
        };
        let pos = PositionTask {
            arm: a,
            gains: zero,
            reference: R3Sample {
                pos: z,
                vel: z,
                acc: z,
            },
        };
        let ori = OrientationTask {
            arm: a,
            gains: zero,
            reference: So3Sample {
                rot: nalgebra::Matrix3::identity(),
                angvel: z,
                angacc: z,
            },
        };
        let u_body = setup.refs.u_body[a];
        let dir = DirectionTask {
            arm: a,
            gains: zero,
            u_body,
            reference: S2Sample {
                dir: z,
                dirvel: z,
                diracc: z,
            },
        };
        let p = |d: &refspread::model::Data| arm.pad_pose(&d.arms[a]).p;
        let fd_pos = (p(&dp) - p(&d0) * 2.0 + p(&dm)) / (h * h);
        let w = |d: &refspread::model::Data| d.arms[a].omega[PAD_LINK];
        let fd_ori = (w(&dp) - w(&dm)) / (2.0 * h);
        let u = |d: &refspread::model::Data| d.arms[a].o_m[LINK4].r * u_body;
        let fd_dir = (u(&dp) - u(&d0) * 2.0 + u(&dm)) / (h * h);
        // a task's H χ + η is (actual acceleration − target); the target is 0 here
        let (ep, eo, ed) = (eval(&pos), eval(&ori), eval(&dir));
        for k in 0..3 {
            assert!(
                (ep[k] - fd_pos[k]).abs() < 1e-4,
                "arm {a} pos {k}: {} vs {}",
                ep[k],
                fd_pos[k]
            );
            assert!(
                (eo[k] - fd_ori[k]).abs() < 1e-6,
                "arm {a} ori {k}: {} vs {}",
                eo[k],
                fd_ori[k]
            );
            assert!(
                (ed[k] - fd_dir[k]).abs() < 1e-4,
                "arm {a} dir {k}: {} vs {}",
                ed[k],
                fd_dir[k]
            );
        }
    }
}

/// The variants' names are the same for `as_str`, `Display`, `FromStr`, serde and clap, and
/// each variant maps to its switch policy.
#[test]
fn variant_names_and_axes() {
    use clap::ValueEnum;
    use refspread::control::{SwitchPolicy as Sw, Variant};
    for v in Variant::ALL {
        assert_eq!(v.to_string(), v.as_str());
        assert_eq!(v.as_str().parse::<Variant>(), Ok(v));
        let json = serde_json::to_string(&v).unwrap();
        assert_eq!(json, format!("\"{}\"", v.as_str()));
        assert_eq!(serde_json::from_str::<Variant>(&json).unwrap(), v);
        assert_eq!(v.to_possible_value().unwrap().get_name(), v.as_str());
        assert_eq!(
            v.has_intermediate_mode(),
            v.switch_policy() == Sw::ViaIntermediate
        );
    }
    let axes = [
        (Variant::OpenLoop, Sw::ViaIntermediate),
        (Variant::PartialOpenLoop, Sw::ViaIntermediate),
        (Variant::NoRs, Sw::AtNominalTau),
        (Variant::RsNoIntermediate, Sw::AtFirstImpact),
        (Variant::Feedforward, Sw::ViaIntermediate),
        (Variant::QpRsInterim, Sw::ViaIntermediate),
        (Variant::BlendAtImpact, Sw::AtFirstImpact),
        (Variant::JumpAwareQp, Sw::AtFirstImpact),
        (Variant::TimeInvariantRs, Sw::ViaIntermediate),
    ];
    assert_eq!(axes.len(), Variant::ALL.len());
    for (v, sw) in axes {
        assert_eq!(v.switch_policy(), sw, "{v}");
    }
    let err = "open_loop".parse::<Variant>().unwrap_err().to_string();
    assert!(
        err.contains("`open_loop`")
            && err.contains("open-loop, partial-open-loop")
            && err.contains("qp-rs-interim, blend-at-impact"),
        "{err}"
    );
}

/// The faults of `[sensors]`/`[actuators]` live on the plant/controller boundary
/// (`src/sim/faults.rs`, applied in `sim::drive`): neither the plant, the controller nor the
/// model knows of them.
#[test]
fn faults_live_only_on_the_boundary() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    for sub in ["control", "model", "plant"] {
        let mut files = Vec::new();
        rust_files(&root.join(sub), &mut files);
        for f in files {
            let text = std::fs::read_to_string(&f).unwrap();
            for word in ["sim::faults", "Faults", "Sensors", "Actuators"] {
                assert!(!text.contains(word), "{} mentions `{word}`", f.display());
            }
        }
    }
}
