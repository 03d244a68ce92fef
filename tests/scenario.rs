//! Scenario files: validation messages (file, field path, expectation), expansion order, seeds.

use refspread::fields::{DefaultValue, FieldSpec, Value};
use refspread::scenario::field_reference;
use refspread::scenario::{Scenario, ScenarioFile};
use refspread::sweep::{rng, Plan};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf()
}

fn thesis() -> String {
    std::fs::read_to_string(root().join("scenarios/thesis.toml")).unwrap()
}

/// thesis.toml with `from` replaced by `to` (which must occur).
fn edit(from: &str, to: &str) -> String {
    let t = thesis();
    assert!(t.contains(from), "thesis.toml has no {from:?}");
    t.replacen(from, to, 1)
}

fn err(origin: &str, text: &str) -> String {
    match ScenarioFile::parse(text, origin) {
        Ok(_) => panic!("{origin} was accepted"),
        Err(e) => format!("{e:#}"),
    }
}

#[track_caller]
fn expect(msg: &str, parts: &[&str]) {
    for p in parts {
        assert!(msg.contains(p), "message {msg:?} lacks {p:?}");
    }
}

#[test]
fn shipped_scenarios_validate() {
    let mut runs = Vec::new();
    for f in ["thesis", "skin", "box-mass", "perturbations", "ci"] {
        let sf = ScenarioFile::load(&root().join(format!("scenarios/{f}.toml")))
            .unwrap_or_else(|e| panic!("{e:#}"));
        runs.push((f, sf.points.len(), sf.run_count()));
    }
    assert_eq!(
        runs,
        vec![
            ("thesis", 1, 35),
            ("skin", 10, 280),
            ("box-mass", 6, 30),
            ("perturbations", 1, 500),
            ("ci", 2, 4)
        ]
    );
    let map = ScenarioFile::load(&root().join("studies/robustness-map.toml")).unwrap();
    assert_eq!((map.points.len(), map.run_count()), (420, 20160));
    // the controllers' comparison: two shipped studies with every controller of the registry
    for (f, points, runs) in [("perturbations", 1, 900), ("impact-timing", 45, 405)] {
        let sf = ScenarioFile::load(&root().join(format!("studies/controllers/{f}.toml")))
            .unwrap_or_else(|e| panic!("{e:#}"));
        assert_eq!((sf.points.len(), sf.run_count()), (points, runs), "{f}");
        assert_eq!(
            sf.points[0].scenario.variants,
            refspread::control::Variant::ALL.to_vec(),
            "{f}"
        );
    }
    let dir = root().join("studies/faults");
    let mut faults: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    faults.sort();
    assert_eq!(faults.len(), 12);
    for f in faults {
        let sf = ScenarioFile::load(&f).unwrap_or_else(|e| panic!("{e:#}"));
        assert_eq!(
            (sf.points.len(), sf.run_count()),
            (4, 512),
            "{}",
            f.display()
        );
    }
    // the transition study: the four steps from the thesis's formulation to the defaults, on
    // perturbations.toml's draws, and the blend-window sweep
    let steps = [
        ("1-thesis", 0.001, false, 0.0),
        ("2-contact-law", 0.02, false, 0.0),
        ("3-timeout", 0.02, true, 0.0),
        ("4-default", 0.02, true, 0.01),
    ];
    let pert = Scenario::load(&root().join("scenarios/perturbations.toml")).unwrap();
    for (f, tc, after, blend) in steps {
        let sf = ScenarioFile::load(&root().join(format!("studies/transition/{f}.toml"))).unwrap();
        assert_eq!((sf.points.len(), sf.run_count()), (1, 500), "{f}");
        let t = &sf.points[0].scenario.timing;
        assert_eq!(
            (t.contact_velocity_tc, t.post_after_timeout, t.post_blend),
            (tc, after, blend),
            "{f}"
        );
        assert_eq!(
            sf.points[0].scenario.perturbations, pert.perturbations,
            "{f}"
        );
    }
    let d = Scenario::load(&root().join("studies/transition/4-default.toml")).unwrap();
    let defaults = (
        refspread::control::settings::CONTACT_VELOCITY_TC,
        refspread::control::settings::POST_AFTER_TIMEOUT,
        refspread::control::settings::POST_BLEND,
    );
    assert_eq!(
        (
            d.timing.contact_velocity_tc,
            d.timing.post_after_timeout,
            d.timing.post_blend
        ),
        defaults
    );
    let w = ScenarioFile::load(&root().join("studies/transition/blend-window.toml")).unwrap();
    assert_eq!((w.points.len(), w.run_count()), (8, 4000));
    let s = Scenario::load(&root().join("scenarios/thesis.toml")).unwrap();
    assert_eq!(s.name, "thesis");
    assert_eq!(s.timing.tau, 1.0);
    assert_eq!(s.gains.direction.weight, 200.0);
    assert_eq!(s.config_names()[0], "nominal");
    let skin = ScenarioFile::load(&root().join("scenarios/skin.toml")).unwrap();
    // axes in field-table order (pad_side, then skin_thickness), the last fastest
    let scene = |i: usize| skin.points[i].scenario.scene().unwrap();
    assert_eq!((scene(1).pad_side, scene(1).skin_thickness), (0.10, 0.0005));
    assert_eq!((scene(8).pad_side, scene(8).skin_thickness), (0.20, 0.002));
    // inherited from the base: the reference conditions
    assert_eq!(skin.points[0].scenario.ante, s.ante);
}

#[test]
fn load_of_a_file_with_axes_points_to_sweep() {
    let e = format!(
        "{:#}",
        Scenario::load(&root().join("scenarios/box-mass.toml")).unwrap_err()
    );
    expect(
        &e,
        &[
            "box-mass.toml",
            "field `setup.box_mass` is a sweep axis (6 values)",
            "refspread sweep",
        ],
    );
}

#[test]
fn unknown_field() {
    let e = err(
        "bad.toml",
        &edit("box_mass = 1.5\n", "box_mass = 1.5\nbox_colour = 3\n"),
    );
    expect(
        &e,
        &[
            "bad.toml:",
            "field `setup.box_colour`",
            "unknown field `box_colour`",
            "expected one of",
        ],
    );
    let line = thesis()
        .lines()
        .position(|l| l.starts_with("box_mass"))
        .unwrap()
        + 2;
    assert!(e.starts_with(&format!("bad.toml:{line}:1:")), "{e}");
}

#[test]
fn unknown_section() {
    let e = err("bad.toml", &format!("{}\n[controller]\nx = 1\n", thesis()));
    expect(
        &e,
        &[
            "bad.toml:",
            "field `controller`",
            "unknown field `controller`",
        ],
    );
}

#[test]
fn wrong_type() {
    let e = err("bad.toml", &edit("box_mass = 1.5", "box_mass = \"heavy\""));
    expect(
        &e,
        &[
            "bad.toml:",
            "field `setup.box_mass`",
            "a number or a non-empty list of numbers",
        ],
    );
}

#[test]
fn wrong_type_in_axis() {
    let e = err(
        "bad.toml",
        &edit("box_mass = 1.5", "box_mass = [1.0, \"x\"]"),
    );
    expect(
        &e,
        &[
            "bad.toml:",
            "field `setup.box_mass",
            "a number (element of a sweep axis)",
        ],
    );
}

#[test]
fn wrong_vector_length() {
    let e = err(
        "bad.toml",
        &edit("p   = { t0 = [0.0, 0.37, 0.63]", "p   = { t0 = [0.0, 0.37]"),
    );
    expect(
        &e,
        &[
            "bad.toml:",
            "field `ante.position.kuka1.p.t0`",
            "expected an array of length 3",
        ],
    );
}

#[test]
fn negative_mass() {
    let e = err("bad.toml", &edit("box_mass = 1.5", "box_mass = -1.5"));
    expect(
        &e,
        &[
            "bad.toml:",
            "field `setup.box_mass`: expected a positive mass (kg) in (0, 100], got -1.5",
        ],
    );
}

#[test]
fn zero_and_negative_period() {
    for p in ["0.0", "-0.001"] {
        let e = err(
            "bad.toml",
            &edit("control_period = 0.001", &format!("control_period = {p}")),
        );
        expect(
            &e,
            &[
                "bad.toml:",
                "field `timing.control_period`: expected a control period (s) in (0, 0.01]",
            ],
        );
    }
}

/// The transition fields: a flag that is
/// not a boolean (nor an axis of them: a flag is not sweepable), a negative blend window, a zero
/// timeout; each names the file, line and field.
#[test]
fn bad_transition_fields() {
    let cases = [
        (
            "post_after_timeout = 3",
            "field `timing.post_after_timeout`: invalid type: integer `3`, expected a boolean",
        ),
        (
            "post_after_timeout = [true, false]",
            "field `timing.post_after_timeout`: invalid type: sequence, expected a boolean",
        ),
        (
            "post_blend = -0.01",
            "field `timing.post_blend`: expected a duration (s) in [0, 1], got -0.01",
        ),
        (
            "intermediate_timeout = 0",
            "field `timing.intermediate_timeout`: expected a duration (s) in (0, 10], got 0",
        ),
    ];
    for (line, want) in cases {
        let e = err(
            "bad.toml",
            &edit(
                "control_period = 0.001",
                &format!("control_period = 0.001\n{line}"),
            ),
        );
        expect(&e, &["bad.toml:18:", want]);
    }
}

#[test]
fn empty_axis() {
    let e = err("bad.toml", &edit("box_mass = 1.5", "box_mass = []"));
    expect(
        &e,
        &["bad.toml:", "field `setup.box_mass`", "empty sweep axis"],
    );
}

#[test]
fn tau_outside_the_reference_span() {
    let e = err("bad.toml", &edit("tau = 1.00 ", "tau = 1.50 "));
    expect(
        &e,
        &[
            "bad.toml:",
            "field `timing.tau`: expected ante_t0 < tau < ante_tf",
            "got 0 / 1.5 / 1.33",
        ],
    );
    // one axis point out of range: the point is named
    let e = err("bad.toml", &edit("tau = 1.00 ", "tau = [0.9, 1.5] "));
    expect(
        &e,
        &[
            "field `timing.tau`",
            "at sweep point 2 of 2: timing.tau = 1.5",
        ],
    );
}

#[test]
fn missing_required_field() {
    let e = err("bad.toml", &edit("tau = 1.00 ", "# tau = 1.00 "));
    expect(&e, &["bad.toml:", "field `timing.tau`: missing"]);
}

#[test]
fn unknown_variant_and_duplicates() {
    let e = err(
        "bad.toml",
        &edit("variants = [\"open-loop\",", "variants = [\"magic\","),
    );
    expect(
        &e,
        &[
            "bad.toml:",
            "field `variants[0]`",
            "expected one of",
            "\"magic\"",
        ],
    );
    let e = err(
        "bad.toml",
        &edit("variants = [\"open-loop\",", "variants = [\"feedforward\","),
    );
    expect(&e, &["field `variants[4]`", "each variant once"]);
}

#[test]
fn unknown_config_name() {
    let e = err(
        "bad.toml",
        &edit("seeds = 1 ", "configs = [\"nominal\", \"p9\"]\nseeds = 1 "),
    );
    expect(
        &e,
        &[
            "bad.toml:",
            "field `configs[1]`",
            "one of [\"nominal\", \"p1\"",
            "got \"p9\"",
        ],
    );
}

#[test]
fn configs_differ_between_arms_or_lack_nominal() {
    let e = err("bad.toml", &edit("p6 = [7.0, 40.0", "p7 = [7.0, 40.0"));
    expect(
        &e,
        &["field `initial_configurations`", "same configurations"],
    );
    let t = thesis().replace("nominal = [", "nom = [");
    let e = err("bad.toml", &t);
    expect(&e, &["field `initial_configurations.kuka1`", "`nominal`"]);
}

#[test]
fn missing_file() {
    let e = format!(
        "{:#}",
        ScenarioFile::load(Path::new("no/such/scenario.toml")).unwrap_err()
    );
    expect(
        &e,
        &["no/such/scenario.toml", "cannot read the scenario file"],
    );
}

#[test]
fn toml_syntax_error_has_line_and_column() {
    let e = err("bad.toml", &edit("ante_t0 = 0.0", "ante_t0 = 0.0 0.1"));
    let line = thesis()
        .lines()
        .position(|l| l.starts_with("ante_t0"))
        .unwrap()
        + 1;
    expect(&e, &[&format!("bad.toml:{line}:"), "TOML syntax error"]);
}

#[test]
fn zero_seeds() {
    let e = err("bad.toml", &edit("seeds = 1 ", "seeds = 0 "));
    expect(
        &e,
        &[
            "bad.toml:",
            "field `seeds`: expected a number of seeds in [1, 1000000], got 0",
        ],
    );
}

#[test]
fn bad_perturbation_bounds() {
    let e = err(
        "bad.toml",
        &format!("{}\n[perturbations]\njoint_uniform_deg = -1.0\n", thesis()),
    );
    expect(&e, &["bad.toml:", "field `perturbations.joint_uniform_deg`: expected a joint perturbation bound (degrees) in [0, 30], got -1"]);
    let e = err(
        "bad.toml",
        &format!(
            "{}\n[perturbations]\nbox_offset_uniform = [0.0, 0.5, 0.0]\n",
            thesis()
        ),
    );
    expect(
        &e,
        &["field `perturbations.box_offset_uniform[1]`", "got 0.5"],
    );
    let e = err(
        "bad.toml",
        &format!(
            "{}\n[perturbations]\njoint_uniform_deg = 1.0\njoint_normal_sigma_deg = 1.0\n",
            thesis()
        ),
    );
    expect(
        &e,
        &["field `perturbations.joint_normal_sigma_deg`", "not both"],
    );
}

#[test]
fn bad_fault_fields() {
    let e = err(
        "bad.toml",
        &format!("{}\n[sensors]\ndelay_steps = 1.5\n", thesis()),
    );
    expect(&e, &["bad.toml:", "field `sensors.delay_steps`", "1.5"]);
    let e = err(
        "bad.toml",
        &format!("{}\n[sensors]\ncontact_dropout = 2.0\n", thesis()),
    );
    expect(
        &e,
        &["field `sensors.contact_dropout`: expected a probability in [0, 1], got 2"],
    );
    let e = err(
        "bad.toml",
        &format!("{}\n[actuators]\ntorque_noise = -0.1\n", thesis()),
    );
    expect(&e, &["field `actuators.torque_noise`", "got -0.1"]);
    let e = err(
        "bad.toml",
        &format!("{}\n[actuators]\ntorque_nois = 0.1\n", thesis()),
    );
    expect(&e, &["bad.toml:", "torque_nois"]);
    let e = err(
        "bad.toml",
        &edit(
            "[ante.position.kuka1]",
            "[ante]\nimpact_speed_scale = 0.0\n[ante.position.kuka1]",
        ),
    );
    expect(
        &e,
        &["field `ante.impact_speed_scale`: expected an impact speed scale in [0.1, 4], got 0"],
    );
}

#[test]
fn pad_side_friction_restitution_iterations_out_of_range() {
    let e = err("bad.toml", &edit("pad_side = 0.20", "pad_side = 2.0"));
    expect(
        &e,
        &["field `setup.pad_side`: expected a pad side (m) in (0.02, 0.6], got 2"],
    );
    let e = err(
        "bad.toml",
        &edit("pad_side = 0.20", "pad_side = 0.20\nfriction = -0.1"),
    );
    expect(&e, &["field `setup.friction`: expected a non-negative friction coefficient in [0, 10], got -0.1"]);
    let e = err(
        "bad.toml",
        &edit("pad_side = 0.20", "pad_side = 0.20\nrestitution = 1.5"),
    );
    expect(&e, &["field `setup.restitution`", "in [0, 1], got 1.5"]);
    let e = err(
        "bad.toml",
        &edit(
            "pad_side = 0.20",
            "pad_side = 0.20\nsolver_iterations = 2.5",
        ),
    );
    expect(
        &e,
        &["field `setup.solver_iterations`: expected an integer in [1, 100], got 2.5"],
    );
    let e = err(
        "bad.toml",
        &edit("pad_side = 0.20", "pad_side = 0.20\nhold_after = -1.0"),
    );
    expect(
        &e,
        &[
            "field `setup.hold_after`",
            "a duration (s) in [0, 10], got -1",
        ],
    );
    for (field, value) in [
        ("free_solver_iterations", "0"),
        ("hold_solver_iterations", "0"),
        ("pgs_iterations", "101"),
    ] {
        let e = err(
            "bad.toml",
            &edit(
                "pad_side = 0.20",
                &format!("pad_side = 0.20\n{field} = {value}"),
            ),
        );
        expect(
            &e,
            &[&format!(
                "field `setup.{field}`: expected an integer in [1, 100], got {value}"
            )],
        );
    }
}

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("refspread-scenario-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn errors_in_a_derived_file_name_that_file() {
    let d = tmpdir("derived");
    let base = root().join("scenarios/thesis.toml");
    let child = d.join("child.toml");
    std::fs::write(
        &child,
        format!(
            "base = {:?}\nname = \"child\"\n\n[setup]\nbox_mass = [1.0, -2.0]\n",
            base.display().to_string()
        ),
    )
    .unwrap();
    let e = format!("{:#}", ScenarioFile::load(&child).unwrap_err());
    expect(
        &e,
        &[
            &format!("{}:5:1: field `setup.box_mass`", child.display()),
            "got -2",
            "sweep point 2 of 2",
        ],
    );
    std::fs::write(&child, "base = \"missing.toml\"\nname = \"child\"\n").unwrap();
    let e = format!("{:#}", ScenarioFile::load(&child).unwrap_err());
    expect(
        &e,
        &[
            "child.toml:1:1: field `base`: cannot read the base scenario file",
            "missing.toml",
        ],
    );
    std::fs::write(
        &child,
        format!(
            "base = {:?}\nname = \"child\"\n[setup]\nbox_massx = 1\n",
            base.display().to_string()
        ),
    )
    .unwrap();
    let e = format!("{:#}", ScenarioFile::load(&child).unwrap_err());
    expect(
        &e,
        &["child.toml:4:1: field `setup.box_massx`: unknown field"],
    );
}

#[test]
fn cartesian_product_count_and_order() {
    let t = edit(
        "box_mass = 1.5",
        "box_mass = [1.0, 2.0, 3.0]\nfriction = [0.5, 0.8]",
    );
    let t = t.replace("seeds = 1 ", "configs = [\"p2\", \"nominal\"]\nseeds = 2 ").replace(
        "variants = [\"open-loop\", \"partial-open-loop\", \"no-rs\", \"rs-no-intermediate\", \"feedforward\"]",
        "variants = [\"feedforward\", \"no-rs\"]",
    );
    let f = ScenarioFile::parse(&t, "prod.toml").unwrap();
    let paths: Vec<&str> = f.axes.iter().map(|a| a.path.as_str()).collect();
    assert_eq!(paths, ["setup.box_mass", "setup.friction"]);
    let pts: Vec<(f64, f64)> = f
        .points
        .iter()
        .map(|p| (p.values[0].1, p.values[1].1))
        .collect();
    assert_eq!(
        pts,
        [
            (1.0, 0.5),
            (1.0, 0.8),
            (2.0, 0.5),
            (2.0, 0.8),
            (3.0, 0.5),
            (3.0, 0.8)
        ]
    );
    assert_eq!(f.points[3].scenario.setup.box_mass, Some(2.0));
    assert_eq!(f.points[3].scenario.setup.friction, Some(0.8));
    assert_eq!(f.run_count(), 6 * 2 * 2 * 2);
    let plan = Plan::new(None, vec![f]).unwrap();
    assert_eq!(plan.len(), 48);
    // order: point, config (as listed), seed index, variant (fastest)
    let order: Vec<(f64, &str, u64, &str)> = (0..6)
        .map(|i| {
            let (_, c, v) = plan.labels(i);
            (
                plan.axis_values(i)[0].unwrap(),
                c,
                plan.key(i).seed_index,
                v.as_str(),
            )
        })
        .collect();
    assert_eq!(
        order,
        [
            (1.0, "p2", 0, "feedforward"),
            (1.0, "p2", 0, "no-rs"),
            (1.0, "p2", 1, "feedforward"),
            (1.0, "p2", 1, "no-rs"),
            (1.0, "nominal", 0, "feedforward"),
            (1.0, "nominal", 0, "no-rs")
        ]
    );
    assert_eq!(plan.axis_values(47), [Some(3.0), Some(0.8)]);
}

#[test]
fn seeds_are_stable_functions_of_scenario_seed_and_index() {
    // fixed mixing function: these values must never change
    assert_eq!(rng::splitmix64(0), 0xe220a8397b1dcdaf);
    assert_eq!(rng::mix(2019, 0), rng::mix(2019, 0));
    let f = ScenarioFile::load(&root().join("scenarios/perturbations.toml")).unwrap();
    let plan = Plan::new(None, vec![f]).unwrap();
    let (s0, r0) = plan.seeds(0);
    assert_eq!(s0, rng::mix(7, 0));
    assert_eq!(r0, rng::mix(rng::mix(7, rng::RUN_DOMAIN), 0));
    let first: Vec<u64> = (0..3).map(|i| plan.seeds(i * 5).0).collect();
    assert_eq!(first, [rng::mix(7, 0), rng::mix(7, 1), rng::mix(7, 2)]);
    // the same draw for every variant of a seed index, different draws across seed indices
    let a = plan.spec(0).unwrap();
    let b = plan.spec(4).unwrap();
    let c = plan.spec(5).unwrap();
    assert_eq!(a.q0, b.q0);
    assert_eq!(a.scene.box_offset, b.scene.box_offset);
    assert_ne!(a.q0, c.q0);
    assert_ne!(a.run_seed, b.run_seed);
    let nominal = a.resolved.initial_q("nominal").unwrap();
    for (q, n) in a.q0.iter().zip(&nominal) {
        for (x, y) in q.iter().zip(n.iter()) {
            let d = (x - y).to_degrees();
            assert!(d.abs() <= 2.0 + 1e-12 && d != 0.0, "{d}");
        }
    }
    assert!(a.scene.box_offset.y.abs() <= 0.02 && a.scene.box_offset.z == 0.0);
    // recorded values (guard against an accidental change of the seeding)
    assert_eq!(s0, 0xb8b4c2977eabce45);
    assert_eq!(r0, 0xa92ddaa8a652a71d);
    assert_eq!(a.q0[0][0], 0.14203377716387156);
    let q = a.q0[0][0];
    println!("seed(0) = {s0:#x}, run_seed(0) = {r0:#x}, q0[0][0] = {q:?}");
}

// --- item 9: values that used to pass validation and fail later -------------------------------

#[test]
fn non_orthonormal_pad_orientation() {
    let line = thesis()
        .lines()
        .position(|l| l.starts_with("kuka1 = [[1.0"))
        .unwrap()
        + 1;
    let e = err(
        "bad.toml",
        &edit(
            "kuka1 = [[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]",
            "kuka1 = [[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.5]]",
        ),
    );
    expect(
        &e,
        &[
            &format!("bad.toml:{line}:1:"),
            "field `ante.orientation.kuka1`: expected a rotation matrix by rows (‖RᵀR − I‖ ≤ 1e-6 and det > 0)",
            "0.5",
        ],
    );
    // orthonormal but a reflection
    let e = err(
        "bad.toml",
        &edit(
            "kuka1 = [[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]",
            "kuka1 = [[-1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]",
        ),
    );
    expect(&e, &["field `ante.orientation.kuka1`", "det = -1"]);
}

#[test]
fn non_orthonormal_box_orientation() {
    let e = err(
        "bad.toml",
        &edit(
            "R_all = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]",
            "R_all = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.001]]",
        ),
    );
    expect(
        &e,
        &[
            "bad.toml:",
            "field `post.box_orientation.R_all`",
            "rotation matrix",
        ],
    );
}

#[test]
fn zero_direction_vectors() {
    let e = err(
        "bad.toml",
        &edit(
            "u = { t0 = [-0.49, 0.79, 0.37]",
            "u = { t0 = [0.0, 0.0, 0.0]",
        ),
    );
    expect(
        &e,
        &[
            "bad.toml:",
            "field `ante.direction.kuka1.u.t0`: expected a non-zero direction vector",
            "got [0.0, 0.0, 0.0]",
        ],
    );
    let e = err(
        "bad.toml",
        &edit(
            "t_state = [0.34, 0.93, -0.15], tf = [0.34, 0.93, -0.15] }",
            "t_state = [0.34, 0.93, -0.15], tf = [0.0, 0.0, 0.0] }",
        ),
    );
    expect(
        &e,
        &[
            "field `post.direction.kuka2.u.tf`",
            "non-zero direction vector",
        ],
    );
}

#[test]
fn non_finite_values_anywhere() {
    for (from, to, field) in [
        (
            "ddp = { tau = [0.0, 0.0, 0.0] }",
            "ddp = { tau = [0.0, nan, 0.0] }",
            "ante.position.kuka1.ddp.tau",
        ),
        ("tau = 1.00 ", "tau = inf ", "timing.tau"),
        (
            "post_state_time = 1.01",
            "post_state_time = nan",
            "timing.post_state_time",
        ),
        ("box_mass = 1.5", "box_mass = nan", "setup.box_mass"),
        ("box_mass = 1.5", "box_mass = [1.5, -inf]", "setup.box_mass"),
        ("weight = 200.0", "weight = inf", "gains.direction.weight"),
        (
            "w = { t0 = [0.0, 0.0, 0.0]",
            "w = { t0 = [0.0, 0.0, -inf]",
            "post.box_orientation.w.t0",
        ),
        (
            "u = { t0 = [-0.49, 0.79, 0.37]",
            "u = { t0 = [-0.49, nan, 0.37]",
            "ante.direction.kuka1.u.t0",
        ),
        (
            "R_all = [[1.0,",
            "R_all = [[nan,",
            "post.box_orientation.R_all",
        ),
        (
            "nominal = [6.68,",
            "nominal = [nan,",
            "initial_configurations.kuka1.nominal[0]",
        ),
    ] {
        let e = err("bad.toml", &edit(from, to));
        expect(&e, &["bad.toml:", &format!("field `{field}`: expected")]);
    }
}

#[test]
fn a_bad_matrix_is_rejected_by_validate_and_sweep_runs_nothing() {
    let d = tmpdir("item9");
    let bad = d.join("bad.toml");
    let text = thesis().replace("R_all = [[1.0, 0.0, 0.0]", "R_all = [[1.0, 0.1, 0.0]");
    std::fs::write(&bad, text).unwrap();
    let bin = env!("CARGO_BIN_EXE_refspread");
    let o = std::process::Command::new(bin)
        .arg("validate")
        .arg(&bad)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "validate accepted it: {stderr}");
    expect(
        &stderr,
        &[
            &bad.display().to_string(),
            "field `post.box_orientation.R_all`",
        ],
    );
    let out = d.join("out");
    let o = std::process::Command::new(bin)
        .args([
            "sweep",
            bad.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(!out.join("runs.parquet").exists());
}

// --- the field table ---------------------------------------------------------------------------

const BEGIN: &str = "<!-- fields:begin";
const END: &str = "<!-- fields:end -->";

/// `scenarios/README.md`'s field reference of the numeric sections is the table's markdown.
/// Regenerate it with `REFSPREAD_UPDATE_DOCS=1 cargo test --release --test scenario readme`.
#[test]
fn readme_field_reference_matches_the_table() {
    let path = root().join("scenarios/README.md");
    let text = std::fs::read_to_string(&path).unwrap();
    let b = text.find(BEGIN).expect("README has a fields:begin marker");
    let b = b + text[b..].find('\n').unwrap() + 1;
    let e = text.find(END).expect("README has a fields:end marker");
    let generated = format!("\n{}", field_reference::markdown());
    if std::env::var_os("REFSPREAD_UPDATE_DOCS").is_some() {
        std::fs::write(&path, format!("{}{generated}{}", &text[..b], &text[e..])).unwrap();
        return;
    }
    assert!(
        text[b..e] == generated,
        "scenarios/README.md's field reference differs from the field tables \
         (src/control/settings.rs, src/control/tasks.rs, src/scenario/sections.rs); regenerate it with \
         REFSPREAD_UPDATE_DOCS=1 cargo test --release --test scenario readme"
    );
}

/// The serde defaults of the numeric sections are the table's defaults.
#[test]
fn omitted_fields_take_the_table_defaults() {
    let s = Scenario::parse(&edit("control_period = 0.001\n", ""), "t.toml").unwrap();
    let sections: [(&str, Vec<(&FieldSpec, Value)>); 4] = [
        ("timing", s.timing.values().collect()),
        ("perturbations", s.perturbations.values().collect()),
        ("sensors", s.sensors.values().collect()),
        ("actuators", s.actuators.values().collect()),
    ];
    let mut checked = 0;
    for (sec, values) in sections {
        for (spec, v) in values {
            match (spec.default, v) {
                (DefaultValue::Value(x), Value::Num(y)) => assert_eq!(x, y, "{sec}.{}", spec.key),
                (DefaultValue::Flag(x), Value::Bool(y)) => assert_eq!(x, y, "{sec}.{}", spec.key),
                (DefaultValue::Value(x), Value::Vec3(y)) => {
                    assert_eq!([x; 3], y, "{sec}.{}", spec.key)
                }
                (DefaultValue::Derived(_), Value::Absent) | (DefaultValue::Required, _) => continue,
                other => panic!("{sec}.{}: {other:?}", spec.key),
            }
            checked += 1;
        }
    }
    // control_period, contact_velocity_tc, intermediate_timeout, post_after_timeout,
    // post_blend, the perturbations but the truncation bound, and the 8 sensor and 4 actuator
    // faults
    assert_eq!(checked, 26);
    // every [setup] field is linked to the scene (its default)
    assert!(refspread::scenario::Setup::<f64>::FIELDS
        .iter()
        .all(|f| f.scene.is_some() && f.default == DefaultValue::Scene));
}

/// A box whose bottom (the platform top) is below the ground passes the field ranges but not
/// `validate`: the error names the field, before any run.
#[test]
fn box_below_the_ground_is_rejected() {
    let e = err(
        "bad.toml",
        &edit("[setup]", "[setup]\nbox_center = [0.0, 0.0, 0.1]"),
    );
    expect(
        &e,
        &["bad.toml", "field `setup.box_center`", "above the ground"],
    );
}
