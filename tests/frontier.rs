//! The frontier search of `[frontier]` files: right to its tolerance against the plain sweep,
//! within its cost bound, deterministic across thread counts, shards and resume (one search is
//! one item of the run plan), and bad sections refused with file, line and field before anything
//! runs.

use refspread::outcome::Outcome;
use refspread::polars::prelude::*;
use refspread::scenario::{Criterion, ScenarioFile};
use refspread::sweep::synthetic::SyntheticRunner;
use refspread::sweep::{self, frontier, Plan, SweepOptions};
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf()
}

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("refspread-frontier-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn base() -> String {
    format!(
        "{:?}",
        root().join("scenarios/thesis.toml").display().to_string()
    )
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn plan(files: &[&Path]) -> Plan {
    Plan::new(
        None,
        files
            .iter()
            .map(|p| ScenarioFile::load(p).unwrap())
            .collect(),
    )
    .unwrap()
}

fn read(p: &Path) -> DataFrame {
    let f = std::fs::File::open(p).unwrap();
    ParquetReader::new(f).finish().unwrap()
}

fn strs(df: &DataFrame, c: &str) -> Vec<Option<String>> {
    df.column(c)
        .unwrap()
        .str()
        .unwrap()
        .iter()
        .map(|s| s.map(str::to_string))
        .collect()
}

fn nums(df: &DataFrame, c: &str) -> Vec<Option<f64>> {
    df.column(c)
        .unwrap()
        .cast(&DataType::Float64)
        .unwrap()
        .f64()
        .unwrap()
        .iter()
        .collect()
}

/// A synthetic frontier study: 3 masses × 2 offsets (axes) × 4 seeds × 3 variants = 72
/// searches of the impact speed (3 chunks of 32 items), random joint perturbations.
fn synthetic_file(dir: &Path) -> PathBuf {
    let text = format!(
        "base = {}\nname = \"fs\"\nseed = 5\nseeds = 4\nconfigs = [\"nominal\"]\nvariants = [\"open-loop\", \"feedforward\", \"no-rs\"]\n\
         [setup]\nbox_mass = [1.0, 1.5, 2.5]\n[perturbations]\nbox_offset_y = [0.0, 0.02]\njoint_uniform_deg = 0.5\n\
         [frontier]\naxis = \"ante.impact_speed_scale\"\nlow = 0.5\nhigh = 4.0\ntolerance = 0.05\ncriterion = \"lifted\"\n",
        base()
    );
    write(dir, "fs.toml", &text)
}

fn sweep_into(plan: &Plan, out: &Path, threads: usize, shard: Option<(usize, usize)>) {
    let o = SweepOptions {
        threads: Some(threads),
        shard,
        ..SweepOptions::new(out)
    };
    sweep::run_sweep(plan, &SyntheticRunner::default(), &o).unwrap();
}

fn bytes(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// 1 vs 2 threads, and three shards merged, give the same frontier.parquet byte for byte; every
/// search is bracketed or says why not, and costs at most ⌈log₂((high − low)/tol)⌉ + 3 runs.
#[test]
fn frontier_table_is_byte_identical_for_threads_and_shards() {
    let d = tmpdir("determinism");
    let p = synthetic_file(&d);
    let plan = plan(&[&p]);
    assert_eq!(plan.len(), 72);
    sweep_into(&plan, &d.join("t1"), 1, None);
    sweep_into(&plan, &d.join("t2"), 2, None);
    let one = bytes(&d.join("t1/frontier.parquet"));
    assert_eq!(one, bytes(&d.join("t2/frontier.parquet")), "1 vs 2 threads");
    let shards: Vec<PathBuf> = (1..=3)
        .map(|k| {
            let out = d.join(format!("s{k}"));
            sweep_into(&plan, &out, 2, Some((k, 3)));
            assert!(
                !out.join("frontier.parquet").exists(),
                "a shard writes parts only"
            );
            out
        })
        .collect();
    sweep::merge(&shards, &d.join("merged")).unwrap();
    assert_eq!(
        one,
        bytes(&d.join("merged/frontier.parquet")),
        "3 shards merged"
    );
    let df = read(&d.join("t1/frontier.parquet"));
    assert_eq!(df.height(), 72);
    let status = strs(&df, "frontier_status");
    let probes = nums(&df, "frontier_probes");
    let bound = nums(&df, "frontier_cost_bound");
    assert!(
        bound.iter().all(|b| *b == Some(10.0)),
        "⌈log₂(3.5/0.05)⌉ + 3 = 10"
    );
    for i in 0..72 {
        assert!(probes[i].unwrap() <= bound[i].unwrap(), "row {i}");
    }
    // the synthetic capacity is crossed inside the range for some searches, not for others
    for s in ["bracketed", "holds_at_end"] {
        assert!(
            status.iter().any(|x| x.as_deref() == Some(s)),
            "{s}: {status:?}"
        );
    }
    // the rows of runs.parquet are the runs at the frontier values
    let runs = read(&d.join("t1/runs.parquet"));
    assert_eq!(runs.height(), 72);
    assert_eq!(strs(&runs, "outcome"), strs(&df, "outcome"));
    let _ = std::fs::remove_dir_all(&d);
}

/// A plan mixing a plain file and a frontier file: the plain runs keep their rows (frontier
/// columns null) and frontier.parquet holds the searches only; a resumed sweep writes the same.
#[test]
fn plain_files_and_searches_share_a_sweep_and_resume() {
    let d = tmpdir("mixed");
    let p = synthetic_file(&d);
    let plain = write(
        &d,
        "plain.toml",
        &format!(
            "base = {}\nname = \"pl\"\nconfigs = [\"nominal\"]\n[setup]\nbox_mass = [1.0, 2.0]\n",
            base()
        ),
    );
    let plan = plan(&[&plain, &p]);
    assert_eq!(plan.len(), 10 + 72);
    sweep_into(&plan, &d.join("a"), 2, None);
    let runs = read(&d.join("a/runs.parquet"));
    let axis = strs(&runs, "frontier_axis");
    assert!(axis[..10].iter().all(Option::is_none));
    assert!(axis[10..]
        .iter()
        .all(|a| a.as_deref() == Some("ante.impact_speed_scale")));
    assert_eq!(read(&d.join("a/frontier.parquet")).height(), 72);
    // interrupted after one chunk, then resumed: the same tables
    let mut o = SweepOptions {
        threads: Some(2),
        stop_after_chunks: Some(1),
        ..SweepOptions::new(d.join("b"))
    };
    sweep::run_sweep(&plan, &SyntheticRunner::default(), &o).unwrap();
    assert!(!d.join("b/frontier.parquet").exists());
    o.stop_after_chunks = None;
    o.resume = true;
    sweep::run_sweep(&plan, &SyntheticRunner::default(), &o).unwrap();
    for t in ["runs.parquet", "frontier.parquet"] {
        assert_eq!(
            bytes(&d.join("a").join(t)),
            bytes(&d.join("b").join(t)),
            "{t}"
        );
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// Whether a plain run's outcome and metrics meet the criterion (the same rule as the search).
fn passes(criterion: Criterion, df: &DataFrame, i: usize) -> bool {
    let outcome = Outcome::parse(strs(df, "outcome")[i].as_deref().unwrap()).unwrap();
    let timed_out = nums(df, "intermediate_timed_out")[i].unwrap_or(f64::NAN);
    let saturated = nums(df, "saturated_steps")[i].unwrap_or(f64::NAN);
    outcome == Outcome::Lifted
        && match criterion {
            Criterion::Lifted => true,
            Criterion::LiftedWithoutTimeout => timed_out != 1.0,
            Criterion::LiftedOffLimits => saturated == 0.0,
        }
}

/// The frontier files of the plain-sweep check: (file stem, its sections besides the search,
/// the `[frontier]` section).
const SEARCHES: [(&str, &str, &str, &str); 2] = [
    (
        "speed",
        "[\"open-loop\", \"feedforward\"]",
        "[perturbations]\nbox_offset_y = 0.03\n",
        "axis = \"ante.impact_speed_scale\"\nlow = 0.5\nhigh = 4.0\ntolerance = 0.1\ncriterion = \"lifted\"\n",
    ),
    (
        "weak",
        "[\"no-rs\", \"open-loop\"]",
        "",
        "axis = \"setup.torque_limit_scale\"\nlow = 0.1\nhigh = 1.0\ntolerance = 0.05\ncriterion = \"lifted\"\nseek = \"smallest\"\n",
    ),
];

fn search_text(name: &str, variants: &str, sections: &str) -> String {
    format!(
        "base = {}\nname = \"{name}\"\nconfigs = [\"nominal\"]\nvariants = {variants}\n{sections}",
        base()
    )
}

/// Real closed-loop searches: the impact speed with the box 3 cm off (one pad early) for
/// `open-loop` and `feedforward`, and the weakest arm (`setup.torque_limit_scale`, seek the
/// smallest) for `no-rs` and `open-loop`. For every bracketed search a plain sweep with the axis
/// at the frontier value passes the criterion and at the failing neighbour (within one
/// tolerance) fails it; the search's row is that plain run.
#[test]
fn a_frontier_value_is_right_to_its_tolerance_by_the_plain_sweep() {
    let d = tmpdir("plain");
    let files: Vec<PathBuf> = SEARCHES
        .iter()
        .map(|(name, variants, sections, search)| {
            let text = search_text(name, variants, sections) + "[frontier]\n" + search;
            write(&d, &format!("{name}.toml"), &text)
        })
        .collect();
    let plan = plan(&files.iter().map(PathBuf::as_path).collect::<Vec<_>>());
    let runner = sweep::default_runner().unwrap();
    let out = d.join("out");
    let o = SweepOptions {
        threads: Some(2),
        ..SweepOptions::new(&out)
    };
    sweep::run_sweep(&plan, runner.as_ref(), &o).unwrap();
    let fr = read(&out.join("frontier.parquet"));
    let rows = read(&out.join("runs.parquet"));
    let status = strs(&fr, "frontier_status");
    let (value, beyond) = (nums(&fr, "frontier_value"), nums(&fr, "frontier_beyond"));
    let (axis, scen) = (strs(&fr, "frontier_axis"), strs(&fr, "scenario"));
    let variants = strs(&fr, "variant");
    let tol = nums(&fr, "frontier_tolerance");
    let (probes, bound) = (
        nums(&fr, "frontier_probes"),
        nums(&fr, "frontier_cost_bound"),
    );
    let mut checked = 0;
    for i in 0..fr.height() {
        assert!(probes[i].unwrap() <= bound[i].unwrap());
        if status[i].as_deref() != Some("bracketed") {
            continue;
        }
        let (v, b) = (value[i].unwrap(), beyond[i].unwrap());
        println!(
            "{:?} {:?}: frontier {v} (fails at {b}), {} probes",
            scen[i],
            variants[i],
            probes[i].unwrap()
        );
        assert!((b - v).abs() <= tol[i].unwrap() * (1.0 + 1e-9));
        // the plain sweep of this search's file and variant with the axis at v and at b
        let (name, _, sections, _) = SEARCHES
            .iter()
            .find(|s| Some(s.0) == scen[i].as_deref())
            .unwrap();
        let a = axis[i].clone().unwrap();
        let (section, key) = a.split_once('.').unwrap();
        let variant = format!("[{:?}]", variants[i].clone().unwrap());
        let text = search_text(name, &variant, sections)
            + &format!("[{section}]\n{key} = [{v:?}, {b:?}]\n");
        let p = write(&d, &format!("plain-{i}.toml"), &text);
        let pp = Plan::new(
            Some(format!("plain-{i}")),
            vec![ScenarioFile::load(&p).unwrap()],
        )
        .unwrap();
        let po = d.join(format!("plain-{i}"));
        let o = SweepOptions {
            threads: Some(2),
            ..SweepOptions::new(&po)
        };
        sweep::run_sweep(&pp, runner.as_ref(), &o).unwrap();
        let runs = read(&po.join("runs.parquet"));
        assert_eq!(nums(&runs, &a), [Some(v), Some(b)]);
        assert!(
            passes(Criterion::Lifted, &runs, 0),
            "search {i}: the plain run at {a} = {v} fails"
        );
        assert!(
            !passes(Criterion::Lifted, &runs, 1),
            "search {i}: the plain run at {a} = {b} passes"
        );
        // the search's row is the plain run at the value, metric for metric
        for m in ["peak_tau_ratio", "max_pad_slip", "final_box_pos_err"] {
            assert_eq!(nums(&rows, m)[i], nums(&runs, m)[0], "search {i}: {m}");
        }
        checked += 1;
    }
    assert!(
        checked >= 3,
        "{checked} bracketed searches checked: {status:?}"
    );
    let _ = std::fs::remove_dir_all(&d);
}

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_refspread"))
}

/// Bad `[frontier]` sections: refused by `sweep` with file, line and field, exit code non-zero,
/// nothing written.
#[test]
fn bad_frontier_sections_are_refused_with_file_line_and_field() {
    let d = tmpdir("bad");
    let good = "axis = \"ante.impact_speed_scale\"\nlow = 0.5\nhigh = 4.0\ntolerance = 0.05\ncriterion = \"lifted\"\n";
    let cases: [(&str, &str, &str, &str); 7] = [
        (
            "axis = \"ante.impact_speed_scale\"",
            "axis = \"setup.box_colour\"",
            "frontier.axis",
            "sweepable numeric field",
        ),
        (
            "axis = \"ante.impact_speed_scale\"",
            "axis = \"setup.box_size\"",
            "frontier.axis",
            "vec3",
        ),
        (
            "low = 0.5",
            "low = 4.0",
            "frontier.high",
            "expected high > low",
        ),
        (
            "tolerance = 0.05",
            "tolerance = 0.0",
            "frontier.tolerance",
            "positive tolerance",
        ),
        (
            "tolerance = 0.05",
            "tolerance = -1.0",
            "frontier.tolerance",
            "positive tolerance",
        ),
        (
            "criterion = \"lifted\"",
            "criterion = \"survived\"",
            "frontier.criterion",
            "lifted-without-timeout",
        ),
        (
            "high = 4.0",
            "high = 6.0",
            "frontier.high",
            "impact speed scale in [0.1, 4]",
        ),
    ];
    for (k, (from, to, field, expect)) in cases.iter().enumerate() {
        let text = format!(
            "base = {}\nname = \"bad\"\nconfigs = [\"nominal\"]\n[frontier]\n{}",
            base(),
            good.replace(from, to)
        );
        let p = write(&d, &format!("bad{k}.toml"), &text);
        let out = d.join(format!("out{k}"));
        let o = bin()
            .args(["sweep", p.to_str().unwrap(), "--out", out.to_str().unwrap()])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "case {k}: {err}");
        let line = text
            .lines()
            .position(|l| {
                l.starts_with(
                    field
                        .trim_start_matches("frontier.")
                        .split('.')
                        .next()
                        .unwrap(),
                )
            })
            .unwrap()
            + 1;
        let at = format!("bad{k}.toml:{line}:");
        assert!(
            err.contains(&at) && err.contains(&format!("field `{field}`")) && err.contains(expect),
            "case {k}: expected {at} field `{field}` … {expect}, got: {err}"
        );
        assert!(!out.exists(), "case {k}: nothing is written");
    }
    // the axis may not also be a sweep axis of the file
    let text = format!(
        "base = {}\nname = \"bad\"\n[ante]\nimpact_speed_scale = [1.0, 2.0]\n[frontier]\n{good}",
        base()
    );
    let p = write(&d, "twice.toml", &text);
    let e = format!("{:#}", ScenarioFile::load(&p).unwrap_err());
    assert!(
        e.contains("field `frontier.axis`") && e.contains("a sweep axis of this file"),
        "{e}"
    );
    // `run` takes no search
    let p = write(
        &d,
        "run.toml",
        &format!("base = {}\nname = \"r\"\n[frontier]\n{good}", base()),
    );
    let e = format!("{:#}", refspread::scenario::Scenario::load(&p).unwrap_err());
    assert!(
        e.contains("`[frontier]`") && e.contains("refspread sweep"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&d);
}

/// The search's own rule for the criteria.
#[test]
fn the_criteria_read_the_outcome_timeout_and_saturation() {
    let mut m = refspread::sim::LiftMetrics::nan();
    m.saturated_steps = 0.0;
    assert!(frontier::holds(
        Criterion::LiftedWithoutTimeout,
        Outcome::Lifted,
        &m
    ));
    assert!(frontier::holds(
        Criterion::LiftedOffLimits,
        Outcome::Lifted,
        &m
    ));
    assert!(!frontier::holds(Criterion::Lifted, Outcome::Slipped, &m));
    m.intermediate_timed_out = 1.0;
    m.saturated_steps = 3.0;
    assert!(frontier::holds(Criterion::Lifted, Outcome::Lifted, &m));
    assert!(!frontier::holds(
        Criterion::LiftedWithoutTimeout,
        Outcome::Lifted,
        &m
    ));
    assert!(!frontier::holds(
        Criterion::LiftedOffLimits,
        Outcome::Lifted,
        &m
    ));
}
