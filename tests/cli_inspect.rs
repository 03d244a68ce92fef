//! `refspread inspect model` and `refspread reference` end to end.

use std::process::Command;

const Q: &str = "0.1166,-0.9095,0.0021,-1.3013,-0.0019,-0.9313,0.6383,-0.1166,0.9095,-0.0021,1.3013,0.0019,0.9313,-0.6383";
const DQ: &str = "0.1,0.2,-0.1,0.3,0,0.1,0,0,0,0,0,0,0,0";

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_refspread"))
}

#[test]
fn inspect_model_json_has_documented_keys_and_values() {
    let out = bin()
        .args(["inspect", "model", "--q", Q, "--dq", DQ, "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for arm in ["kuka1", "kuka2"] {
        let a = &v[arm];
        for (k, n) in [
            ("base_position", 3),
            ("base_rotation", 9),
            ("pad_position", 3),
            ("pad_rotation", 9),
            ("jacobian", 42),
            ("jdot_qdot", 6),
            ("mass_matrix", 49),
            ("nonlinear_effects", 7),
            ("gravity", 7),
        ] {
            assert_eq!(
                a[k].as_array().unwrap_or_else(|| panic!("{arm}.{k}")).len(),
                n,
                "{arm}.{k}"
            );
        }
    }
    // kuka2 is at rest: h = G there; kuka1 moves: h != G
    let f = |arm: &str, k: &str| -> Vec<f64> {
        v[arm][k]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    assert_eq!(f("kuka2", "nonlinear_effects"), f("kuka2", "gravity"));
    assert_ne!(f("kuka1", "nonlinear_effects"), f("kuka1", "gravity"));
    // pad near the thesis's initial pose (q is the nominal q0 rounded to 4 decimals)
    let p = f("kuka1", "pad_position");
    assert!(
        (p[1] - 0.37).abs() < 1e-3 && (p[2] - 0.63).abs() < 1e-3,
        "{p:?}"
    );
    // mass matrix symmetric
    let m = f("kuka1", "mass_matrix");
    for r in 0..7 {
        for c in 0..7 {
            assert!((m[r * 7 + c] - m[c * 7 + r]).abs() < 1e-12);
        }
    }
}

#[test]
fn inspect_model_table_and_bad_input() {
    let out = bin()
        .args(["inspect", "model", "--q", Q, "--dq", DQ])
        .output()
        .unwrap();
    assert!(out.status.success());
    let s = String::from_utf8_lossy(&out.stdout);
    assert!(s.contains("== kuka1 ==") && s.contains("mass_matrix"));
    let out = bin()
        .args(["inspect", "model", "--q", "1,2,3", "--dq", DQ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(e.contains("--q") && e.contains("expected 14"), "{e}");
    let out = bin()
        .args([
            "inspect",
            "model",
            "--q",
            Q,
            "--dq",
            "0,0,0,0,0,0,0,0,0,0,0,0,0,x",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--dq: value 14"));
}

#[test]
fn reference_command_writes_parquet() {
    let dir = std::env::temp_dir().join(format!("refspread-ref-{}", std::process::id()));
    let out = bin()
        .args([
            "reference",
            concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/thesis.toml"),
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let f = dir.join("reference.parquet");
    let bytes = std::fs::read(&f).unwrap();
    assert_eq!(&bytes[..4], b"PAR1");
    // columns via polars
    use refspread::polars::prelude::*;
    let df = ParquetReader::new(std::fs::File::open(&f).unwrap())
        .finish()
        .unwrap();
    assert_eq!(df.height(), 1331 + 2001);
    for c in [
        "t",
        "branch",
        "kuka1_pos_x",
        "kuka1_rot_22",
        "kuka2_diracc_z",
        "box_pos_z",
        "box_angacc_x",
    ] {
        assert!(df.column(c).is_ok(), "missing column {c}");
    }
    // a quantity a branch does not have is null
    let bp = df.column("box_pos_z").unwrap();
    assert_eq!(bp.null_count(), 1331);
    let _ = std::fs::remove_dir_all(&dir);
}
