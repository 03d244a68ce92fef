//! The controller plug-in (`control::strategies`) behind the registry (`control::registry`):
//! a minimal example controller built through a registry row and run in closed loop, the
//! registry's rows against their pages and colours, and the pieces of `blend-at-impact` and
//! `qp-rs-interim`.

use refspread::control::modes::ante::AnteMode;
use refspread::control::strategies::blend_at_impact::{
    blended_post, BlendAtImpact, BLEND_INTERVAL,
};
use refspread::control::{
    AnteFamily, ControllerEntry, ControllerStrategy, Feedback, SwitchPolicy, Variant, CONTROLLERS,
};
use refspread::outcome::Outcome;
use refspread::scenario::Scenario;
use refspread::sim::{run_controller, run_with, RunOptions, RunResult, Setup};
use refspread::trace::ColumnData;
use std::path::Path;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn scenario() -> Scenario {
    Scenario::load(&root().join("scenarios/thesis.toml")).unwrap()
}

fn opts(config: &str, variant: Variant) -> RunOptions {
    RunOptions {
        config: config.into(),
        variant,
        ..RunOptions::default()
    }
}

/// The minimal example controller of docs/controllers/README.md ("Adding a controller"): an
/// intermediate mode that keeps the ante-impact QP on the measured state with its full PD
/// feedback until full surface contact. Every method of the trait keeps its default.
struct PdInterim;

impl ControllerStrategy for PdInterim {}

/// Its registry row.
static PD_INTERIM: ControllerEntry = ControllerEntry {
    name: "pd-interim",
    summary:
        "Example: intermediate mode with the ante-impact QP's PD feedback on the measured state.",
    source: "docs/controllers/README.md, Adding a controller",
    doc: "docs/controllers/README.md",
    colour: (0, 0, 128),
    switch: SwitchPolicy::ViaIntermediate,
    ante: AnteFamily::Thesis,
    default_set: false,
    build: || Box::new(PdInterim),
};

/// The first column in which two traces differ in rows `rows` (bit for bit; the QP's wall
/// time left out), `None` if none.
fn trace_diff(a: &RunResult, b: &RunResult, rows: std::ops::Range<usize>) -> Option<String> {
    if a.trace.names() != b.trace.names() {
        return Some("the column names".into());
    }
    let names = a.trace.names().iter().filter(|n| *n != "qp_solve_us");
    for name in names {
        let (x, y) = (a.trace.column(name).unwrap(), b.trace.column(name).unwrap());
        let same = match (x, y) {
            (ColumnData::F64(x), ColumnData::F64(y)) => x[rows.clone()]
                .iter()
                .map(|v| v.to_bits())
                .eq(y[rows.clone()].iter().map(|v| v.to_bits())),
            (ColumnData::U32(x), ColumnData::U32(y)) => x[rows.clone()] == y[rows.clone()],
            (ColumnData::Str(x), ColumnData::Str(y)) => x[rows.clone()] == y[rows.clone()],
            _ => false,
        };
        if !same {
            return Some(name.clone());
        }
    }
    None
}

/// Every column of two traces is equal bit for bit (but the QP's wall time), and the metrics.
fn assert_same_run(a: &RunResult, b: &RunResult, what: &str) {
    assert_eq!(a.trace.n_rows(), b.trace.n_rows(), "{what}");
    assert_eq!(trace_diff(a, b, 0..a.trace.n_rows()), None, "{what}");
    assert_eq!(
        format!("{:?}", a.summary.record.metrics),
        format!("{:?}", b.summary.record.metrics),
        "{what}"
    );
}

/// A controller added as a strategy plus a registry row runs the full closed-loop lift through
/// the same path as the registry's own rows (`sim::run_with` is `run_controller` with the
/// variant's row): it passes through its intermediate mode, lifts the box, and its run
/// differs from the thesis variants' after the first impact (its strategy ran).
#[test]
fn an_example_controller_runs_through_the_registry() {
    let sc = scenario();
    let (setup, _) = Setup::calibrated(&sc, &sc.scene().unwrap()).unwrap();
    let example = run_controller(&sc, &setup, &opts("p1", Variant::OpenLoop), &PD_INTERIM).unwrap();
    let m = &example.summary.record.metrics;
    assert_eq!(example.summary.record.outcome, Outcome::Lifted);
    assert!(
        m.t_leave_ante.is_finite() && m.t_enter_post > m.t_leave_ante,
        "{m:?}"
    );
    assert!(m.intermediate_duration > 0.0);
    assert_eq!(m.intermediate_timed_out, 0.0);
    let open_loop = run_with(&sc, &setup, &opts("p1", Variant::OpenLoop)).unwrap();
    // same ante-impact mode: the same first impact; different intermediate mode: other torques
    assert_eq!(
        m.t_first_impact,
        open_loop.summary.record.metrics.t_first_impact
    );
    let n = example.trace.n_rows();
    assert!(trace_diff(&example, &open_loop, 0..n).is_some());
    // a registry row of the table runs the same as through its own row
    let row = run_controller(
        &sc,
        &setup,
        &opts("p1", Variant::OpenLoop),
        Variant::OpenLoop.entry(),
    )
    .unwrap();
    assert_same_run(&row, &open_loop, "open-loop through its row");
}

/// Each row: a unique kebab-case name, an existing page that names it, a line in the table
/// of docs/controllers/README.md with its colour; the colours are distinct, and the rows
/// added after the thesis's five stay clear of the outcome classes' green, orange, red and
/// grey; the default set is the thesis's five.
#[test]
fn registry_rows_have_pages_and_distinct_colours() {
    let readme = std::fs::read_to_string(root().join("docs/controllers/README.md")).unwrap();
    let dist = |a: (u8, u8, u8), b: (u8, u8, u8)| {
        let d = |x: u8, y: u8| (f64::from(x) - f64::from(y)).powi(2);
        (d(a.0, b.0) + d(a.1, b.1) + d(a.2, b.2)).sqrt()
    };
    let outcome_classes = [
        (44, 160, 44),
        (255, 127, 14),
        (214, 39, 40),
        (127, 127, 127),
    ];
    for (i, c) in CONTROLLERS.iter().enumerate() {
        assert!(
            c.name
                .chars()
                .all(|ch| ch.is_ascii_lowercase() || ch == '-'),
            "{}",
            c.name
        );
        let page = std::fs::read_to_string(root().join(c.doc))
            .unwrap_or_else(|e| panic!("{}: {}: {e}", c.name, c.doc));
        assert!(
            page.contains(&format!("`{}`", c.name)),
            "{} not on {}",
            c.name,
            c.doc
        );
        let hex = format!("#{:02x}{:02x}{:02x}", c.colour.0, c.colour.1, c.colour.2);
        let row = readme
            .lines()
            .find(|l| l.starts_with("| ") && l.contains(&format!("`{}`", c.name)))
            .unwrap_or_else(|| panic!("{} not in the README table", c.name));
        assert!(row.contains(&hex), "{}: {hex} not in `{row}`", c.name);
        for d in &CONTROLLERS[..i] {
            assert_ne!(c.name, d.name);
            assert!(dist(c.colour, d.colour) > 60.0, "{} vs {}", c.name, d.name);
        }
        if i >= 5 {
            for o in outcome_classes {
                assert!(
                    dist(c.colour, o) > 60.0,
                    "{} near an outcome colour",
                    c.name
                );
            }
        }
    }
    assert_eq!(Variant::default_set(), Variant::ALL[..5].to_vec());
}

/// The blend of `blend-at-impact`: at t₁ the box position is the pads' ante-reference
/// midpoint and the directions the ante ones; half-way the position is the midpoint of the
/// two; from t₁ + T_b on the sample is the post-impact reference's bit for bit.
#[test]
fn blend_at_impact_blends_from_the_ante_implied_references() {
    let sc = scenario();
    let setup = Setup::new(&sc, true).unwrap();
    let refs = &setup.refs;
    let (t1, tb) = (0.98, BLEND_INTERVAL);
    let ante = |t: f64| [refs.ante_at(0, t), refs.ante_at(1, t)];
    let (r, alpha) = blended_post(refs, t1, t1, tb);
    let a = ante(t1);
    let mid = 0.5 * (a[0].pos.pos + a[1].pos.pos);
    assert_eq!(alpha, 0.0);
    assert!((r.box_pos.pos - mid).norm() < 1e-12);
    for (rd, ad) in r.dir.iter().zip(&a) {
        assert!((rd.dir - ad.dir.dir).norm() < 1e-12);
        assert!(rd.dir.dot(&rd.dirvel).abs() < 1e-12);
    }
    let post = refs.post_at(t1);
    assert_eq!(r.box_pos.vel, post.box_pos.vel);
    assert_eq!(r.box_ori.rot, post.box_ori.rot);
    let th = t1 + 0.5 * tb;
    let (r, alpha) = blended_post(refs, th, t1, tb);
    let (a, post) = (ante(th), refs.post_at(th));
    let mid = 0.5 * (a[0].pos.pos + a[1].pos.pos);
    assert!((alpha - 0.5).abs() < 1e-12);
    assert!((r.box_pos.pos - 0.5 * (mid + post.box_pos.pos)).norm() < 1e-12);
    for ((ad, pd), rd) in a.iter().zip(&post.dir).zip(&r.dir) {
        let (ua, up, u) = (ad.dir.dir, pd.dir, rd.dir);
        let ang = |x: &nalgebra::Vector3<f64>, y: &nalgebra::Vector3<f64>| {
            x.cross(y).norm().atan2(x.dot(y))
        };
        assert!((ang(&ua, &u) - ang(&u, &up)).abs() < 1e-12);
    }
    for t in [t1 + tb, t1 + tb + 0.013, 1.7] {
        let (r, alpha) = blended_post(refs, t, t1, tb);
        let p = refs.post_at(t);
        assert_eq!(alpha, 1.0);
        assert_eq!(format!("{r:?}"), format!("{p:?}"));
    }
}

/// `blend-at-impact` with T_b = 0 is `rs-no-intermediate`, every trace column bit for bit:
/// the post-reference hook of the plug-in adds nothing of its own.
#[test]
fn blend_at_impact_without_a_blend_is_rs_no_intermediate() {
    static NO_BLEND: ControllerEntry = ControllerEntry {
        build: || Box::new(BlendAtImpact { interval: 0.0 }),
        ..*Variant::BlendAtImpact.entry()
    };
    let sc = scenario();
    let (setup, _) = Setup::calibrated(&sc, &sc.scene().unwrap()).unwrap();
    let o = opts("p2", Variant::RsNoIntermediate);
    let a = run_controller(&sc, &setup, &o, &NO_BLEND).unwrap();
    let b = run_with(&sc, &setup, &o).unwrap();
    assert_same_run(&a, &b, "blend-at-impact with T_b = 0");
    // and the blend changes the run
    let c = run_with(&sc, &setup, &opts("p2", Variant::BlendAtImpact)).unwrap();
    assert!(trace_diff(&c, &b, 0..b.trace.n_rows()).is_some());
}

/// `qp-rs-interim`'s feedback: position feedback kept, velocity feedback off (kd = 0), the
/// weights unchanged; `feedforward` drops both.
#[test]
fn position_only_feedback_drops_only_the_velocity_gain() {
    let sc = scenario();
    let setup = Setup::new(&sc, true).unwrap();
    let mut ante = AnteMode::new(&setup.refs, &sc.gains, 1.0, &Default::default());
    for (fb, kp, kd) in [
        (Feedback::Pd, true, true),
        (Feedback::PositionOnly, true, false),
        (Feedback::FeedforwardOnly, false, false),
    ] {
        ante.set_references(&setup.refs, 0.5, fb);
        for a in 0..2 {
            let g = ante.position_gains(a);
            let want = sc.gains.position;
            assert_eq!(g.kp, if kp { want.kp } else { 0.0 }, "{fb:?}");
            assert_eq!(g.kd, if kd { want.kd } else { 0.0 }, "{fb:?}");
            assert_eq!(g.weight, want.weight);
        }
    }
}

/// `qp-rs-interim` and `blend-at-impact` share the thesis's ante-impact mode and its
/// calibration: up to the first impact their traces equal `open-loop`'s bit for bit.
#[test]
fn literature_controllers_share_the_thesis_prefix() {
    let sc = scenario();
    let (setup, _) = Setup::calibrated(&sc, &sc.scene().unwrap()).unwrap();
    let base = run_with(&sc, &setup, &opts("p3", Variant::OpenLoop)).unwrap();
    let t1 = base.summary.record.metrics.t_leave_ante;
    let rows = (t1 / sc.timing.control_period).round() as usize;
    assert!(rows > 500, "{t1}");
    for v in [Variant::QpRsInterim, Variant::BlendAtImpact] {
        let r = run_with(&sc, &setup, &opts("p3", v)).unwrap();
        assert_eq!(r.summary.record.metrics.t_leave_ante, t1, "{v}");
        assert_eq!(trace_diff(&r, &base, 0..rows), None, "{v}");
        assert!(trace_diff(&r, &base, 0..r.trace.n_rows()).is_some(), "{v}");
    }
}
