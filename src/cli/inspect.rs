//! `refspread inspect model`: the controller model's quantities at a given joint state.

use crate::model::{ArmData, Jac, Model, VecJ, ARM_NAMES, NJ, PAD_LINK};
use crate::scene::SceneConfig;
use anyhow::{bail, Context, Result};
use serde_json::{json, Value};

/// Parse "a,b,c,..." into exactly `n` finite numbers.
pub fn parse_list(flag: &str, s: &str, n: usize) -> Result<Vec<f64>> {
    let vals: Vec<f64> = s
        .split(',')
        .map(|x| x.trim())
        .filter(|x| !x.is_empty())
        .enumerate()
        .map(|(i, x)| {
            x.parse::<f64>()
                .with_context(|| format!("{flag}: value {} (`{x}`) is not a number", i + 1))
        })
        .collect::<Result<_>>()?;
    if vals.len() != n {
        bail!("{flag}: expected {n} comma-separated values (kuka1 joints 1-7, then kuka2 joints 1-7), got {}", vals.len());
    }
    if let Some(i) = vals.iter().position(|v| !v.is_finite()) {
        bail!("{flag}: value {} is not finite", i + 1);
    }
    Ok(vals)
}

fn rows<const R: usize, const C: usize>(m: &nalgebra::SMatrix<f64, R, C>) -> Vec<f64> {
    let mut out = Vec::with_capacity(R * C);
    for r in 0..R {
        for c in 0..C {
            out.push(m[(r, c)]);
        }
    }
    out
}

/// The JSON object of `inspect model --json`.
pub fn inspect_model(model: &Model, q: &[f64], dq: &[f64]) -> Value {
    let mut out = serde_json::Map::new();
    for a in 0..2 {
        let qa = VecJ::from_row_slice(&q[a * NJ..(a + 1) * NJ]);
        let dqa = VecJ::from_row_slice(&dq[a * NJ..(a + 1) * NJ]);
        let arm = &model.arms[a];
        let mut d = ArmData::default();
        arm.update(&mut d, &qa, &dqa);
        let pad = arm.pad_pose(&d);
        let mut j = Jac::zeros();
        arm.point_jacobian(&d, PAD_LINK, &pad.p, &mut j);
        let jd = arm.point_jdot_qdot(&d, PAD_LINK, &pad.p);
        out.insert(
            ARM_NAMES[a].to_string(),
            json!({
                "base_position": arm.base.p.as_slice(),
                "base_rotation": rows(&arm.base.r),
                "pad_position": pad.p.as_slice(),
                "pad_rotation": rows(&pad.r),
                "jacobian": rows(&j),
                "jdot_qdot": jd.as_slice(),
                "mass_matrix": rows(&d.mass_matrix),
                "nonlinear_effects": d.nle.as_slice(),
                "gravity": d.gravity.as_slice(),
            }),
        );
    }
    Value::Object(out)
}

fn fmt_row(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{x:>10.5}"))
        .collect::<Vec<_>>()
        .join(" ")
}

/// Human-readable table of the same quantities.
pub fn inspect_table(v: &Value) -> String {
    let mut s = String::new();
    for name in ARM_NAMES {
        let a = &v[name];
        let get = |k: &str| -> Vec<f64> {
            a[k].as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        };
        s += &format!("== {name} ==\n");
        s += &format!("base_position      {}\n", fmt_row(&get("base_position")));
        let br = get("base_rotation");
        for r in 0..3 {
            s += &format!(
                "{:<19}{}\n",
                if r == 0 { "base_rotation" } else { "" },
                fmt_row(&br[r * 3..r * 3 + 3])
            );
        }
        s += &format!("pad_position       {}\n", fmt_row(&get("pad_position")));
        let pr = get("pad_rotation");
        for r in 0..3 {
            s += &format!(
                "{:<19}{}\n",
                if r == 0 { "pad_rotation" } else { "" },
                fmt_row(&pr[r * 3..r * 3 + 3])
            );
        }
        let j = get("jacobian");
        for r in 0..6 {
            s += &format!(
                "{:<19}{}\n",
                if r == 0 { "jacobian (pad)" } else { "" },
                fmt_row(&j[r * 7..r * 7 + 7])
            );
        }
        s += &format!("jdot_qdot          {}\n", fmt_row(&get("jdot_qdot")));
        let m = get("mass_matrix");
        for r in 0..7 {
            s += &format!(
                "{:<19}{}\n",
                if r == 0 { "mass_matrix" } else { "" },
                fmt_row(&m[r * 7..r * 7 + 7])
            );
        }
        s += &format!(
            "nonlinear_effects  {}\n",
            fmt_row(&get("nonlinear_effects"))
        );
        s += &format!("gravity            {}\n\n", fmt_row(&get("gravity")));
    }
    s
}

pub fn run(q: &str, dq: &str, json_out: bool) -> Result<()> {
    let q = parse_list("--q", q, 2 * NJ)?;
    let dq = parse_list("--dq", dq, 2 * NJ)?;
    let model = SceneConfig::default().model()?;
    let v = inspect_model(&model, &q, &dq);
    if json_out {
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        print!("{}", inspect_table(&v));
    }
    Ok(())
}
