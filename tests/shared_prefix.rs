//! Shared prefixes (`sim::run_variants`, `Runner::run_group`, the sweep's `share_prefix`): the
//! variants of one (point, configuration, seed) simulated once up to the first reading at which
//! one of them leaves the ante-impact mode, then forked, give every variant's run to the bit
//! (its full trace but the QP's wall time, its record), whatever the impact time and with
//! faulty or noisy sensors; a sweep's tables and traces are the same with and without it, also
//! through shards.

mod common;

use common::{bytes, root, tmpdir};
use refspread::control::{AnteFamily, ControllerEntry, Variant, CONTROLLERS};
use refspread::polars::prelude::*;
use refspread::scenario::{Scenario, ScenarioFile};
use refspread::sim::{run_controller, run_variants, RunOptions, Setup};
use refspread::sweep::{self, Plan, SweepOptions};
use std::path::Path;

/// One lift case: the thesis setup calibrated at the nominal box pose, this run's box pose
/// offset (m, along y) and sensor faults, every registry row of the thesis's family.
fn case(offset_y: f64, faults: impl Fn(&mut Scenario), what: &str) {
    let mut sc = Scenario::load(&root().join("scenarios/thesis.toml")).unwrap();
    faults(&mut sc);
    let nominal = sc.scene().unwrap();
    let (mut setup, _) = Setup::calibrated_for(&sc, &nominal, AnteFamily::Thesis).unwrap();
    setup.scene.box_offset.y += offset_y;
    let entries: Vec<&ControllerEntry> = CONTROLLERS
        .iter()
        .filter(|e| e.ante == AnteFamily::Thesis)
        .collect();
    let opts: Vec<RunOptions> = Variant::ALL
        .into_iter()
        .filter(|v| v.ante_family() == AnteFamily::Thesis)
        .map(|variant| RunOptions {
            variant,
            t_end: Some(sc.timing.post_tf),
            fault_seed: 7,
            ..RunOptions::default()
        })
        .collect();
    let shared = run_variants(&sc, &setup, &opts, &entries, |r| r).unwrap();
    assert_eq!(shared.len(), entries.len());
    let mut leave = Vec::new();
    for ((o, e), s) in opts.iter().zip(&entries).zip(&shared) {
        let alone = run_controller(&sc, &setup, o, e).unwrap();
        let who = format!("{what}, {}", o.variant);
        assert_eq!(common::trace_diff(&alone, s), None, "{who}: trace");
        let (a, b) = (&alone.summary.record, &s.summary.record);
        assert_eq!(a.outcome, b.outcome, "{who}");
        assert_eq!(a.note, b.note, "{who}");
        // the QP's failures and iterations (its solve times are wall-clock)
        assert_eq!(a.qp.failures, b.qp.failures, "{who}");
        assert_eq!(a.qp.iterations_max, b.qp.iterations_max, "{who}");
        assert_eq!(
            format!("{:?}", a.metrics),
            format!("{:?}", b.metrics),
            "{who}: metrics"
        );
        assert_eq!(s.summary.variant, o.variant, "{who}");
        leave.push(alone.summary.record.metrics.t_leave_ante);
    }
    // the variants did part ways: someone left the ante-impact mode
    assert!(leave.iter().any(|t| t.is_finite()), "{what}: {leave:?}");
}

#[test]
fn nominal_lift() {
    case(0.0, |_| {}, "nominal");
}

/// The box 1 cm closer / farther along y: an earlier / later first impact than the nominal τ
/// (where `no-rs` switches), so the prefix ends at the impact or at τ.
#[test]
fn early_and_late_impacts() {
    case(0.01, |_| {}, "box +1 cm");
    case(-0.01, |_| {}, "box -1 cm");
}

/// A delayed sensor with contact dropouts (the controller acts on other readings than the
/// observers see), and encoder and velocity noise (the fault streams run through the fork).
#[test]
fn faulty_and_noisy_sensors() {
    case(
        0.0,
        |sc| {
            sc.sensors.delay_steps = 2.0;
            sc.sensors.contact_dropout = 0.2;
        },
        "delay 2 steps, contact dropout 0.2",
    );
    case(
        0.005,
        |sc| {
            sc.sensors.joint_position_noise_deg = 0.1;
            sc.sensors.joint_velocity_noise = 0.02;
        },
        "encoder and velocity noise",
    );
}

/// A 5-variant perturbed scenario with noise: 3 seeds × 5 variants = 15 runs in 4-run cells.
fn plan(dir: &Path) -> Plan {
    let p = dir.join("s.toml");
    let text = format!(
        "base = {:?}\nname = \"s\"\nseed = 5\nseeds = 3\nconfigs = [\"nominal\"]\n\
         variants = [\"open-loop\", \"partial-open-loop\", \"no-rs\", \"rs-no-intermediate\", \"feedforward\"]\n\
         [perturbations]\njoint_uniform_deg = 2.0\nbox_offset_uniform = [0.01, 0.02, 0.0]\n\
         [sensors]\njoint_position_noise_deg = 0.02\n",
        root().join("scenarios/thesis.toml").display().to_string()
    );
    std::fs::write(&p, text).unwrap();
    Plan::new(None, vec![ScenarioFile::load(&p).unwrap()]).unwrap()
}

fn sweep_into(plan: &Plan, out: &Path, share: bool, shard: Option<(usize, usize)>) {
    let runner = sweep::default_runner().unwrap();
    let o = SweepOptions {
        threads: Some(2),
        traces: true,
        shard,
        share_prefix: share,
        ..SweepOptions::new(out)
    };
    sweep::run_sweep(plan, runner.as_ref(), &o).unwrap();
}

/// A trace file without its wall-clock column.
fn trace_frame(p: &Path) -> DataFrame {
    let f = std::fs::File::open(p).unwrap();
    ParquetReader::new(f)
        .finish()
        .unwrap()
        .drop("qp_solve_us")
        .unwrap()
}

/// The first column in which two frames differ (floats bit for bit), `None` if none.
fn frame_diff(a: &DataFrame, b: &DataFrame) -> Option<String> {
    if a.get_column_names() != b.get_column_names() || a.height() != b.height() {
        return Some("the column names or the row count".into());
    }
    for name in a.get_column_names() {
        let (x, y) = (a.column(name).unwrap(), b.column(name).unwrap());
        let same = match (x.f64(), y.f64()) {
            (Ok(x), Ok(y)) => {
                let bits = |c: &Float64Chunked| -> Vec<Option<u64>> {
                    c.downcast_iter()
                        .flat_map(|a| a.iter().map(|v| v.map(|f| f.to_bits())))
                        .collect()
                };
                bits(x) == bits(y)
            }
            _ => x.equals_missing(y),
        };
        if !same {
            return Some(name.to_string());
        }
    }
    None
}

/// The same sweep with and without shared prefixes: runs.parquet byte for byte, every trace
/// frame equal; and two shards with sharing, merged, give the same runs.parquet (a shard
/// boundary inside a seed's variants: runs 0–7 and 8–14).
#[test]
fn sweep_tables_and_traces_do_not_depend_on_sharing() {
    let dir = tmpdir("shared-sweep");
    let plan = plan(&dir);
    assert_eq!(plan.len(), 15);
    let (on, off) = (dir.join("on"), dir.join("off"));
    sweep_into(&plan, &on, true, None);
    sweep_into(&plan, &off, false, None);
    assert_eq!(
        bytes(&on.join("runs.parquet")),
        bytes(&off.join("runs.parquet"))
    );
    for i in 0..plan.len() {
        let name = format!("traces/run-{i:06}.parquet");
        let (a, b) = (trace_frame(&on.join(&name)), trace_frame(&off.join(&name)));
        assert_eq!(frame_diff(&a, &b), None, "trace of run {i}");
    }
    let shards: Vec<_> = (1..=2).map(|k| dir.join(format!("shard{k}"))).collect();
    for (k, d) in shards.iter().enumerate() {
        sweep_into(&plan, d, true, Some((k + 1, 2)));
    }
    let merged = dir.join("merged");
    sweep::merge(&shards, &merged).unwrap();
    assert_eq!(
        bytes(&merged.join("runs.parquet")),
        bytes(&off.join("runs.parquet"))
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `refspread sweep --no-shared-prefix`: the flag is accepted and gives the default's
/// `runs.parquet`, byte for byte (3 variants of one seed, which share their prefix by default).
#[test]
fn the_cli_flag_turns_sharing_off_with_the_same_rows() {
    let d = tmpdir("cli-flag");
    let p = d.join("c.toml");
    std::fs::write(
        &p,
        format!(
            "base = {:?}\nname = \"c\"\nseeds = 1\nconfigs = [\"nominal\"]\n\
             variants = [\"open-loop\", \"no-rs\", \"rs-no-intermediate\"]\n",
            root().join("scenarios/thesis.toml").display().to_string()
        ),
    )
    .unwrap();
    let run = |out: &str, flag: bool| {
        let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_refspread"));
        c.arg("sweep").arg(&p).arg("--out").arg(d.join(out));
        if flag {
            c.arg("--no-shared-prefix");
        }
        let o = c.output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        bytes(&d.join(out).join("runs.parquet"))
    };
    let (shared, alone) = (run("shared", false), run("alone", true));
    assert!(!shared.is_empty());
    assert_eq!(shared, alone);
}
