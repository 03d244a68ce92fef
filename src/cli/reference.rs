//! `refspread reference <scenario.toml> --out <dir>`: the extended references sampled at 1 kHz
//! (`reference.parquet`), and `reference.json`: the scenario's name, timing and the direction
//! values its file states, which the derived reference may depart from.

use crate::model::ARM_NAMES;
use crate::output::Table;
use crate::scenario::Scenario;
use crate::trajectory::reference::{self, References};
use anyhow::Result;
use nalgebra::{Matrix3, Vector3};
use std::path::Path;

/// Columns of one branch under construction (nulls where the branch lacks the quantity).
struct Cols {
    names: Vec<String>,
    data: Vec<Vec<Option<f64>>>,
}

impl Cols {
    fn new() -> Self {
        let mut names = Vec::new();
        for arm in ARM_NAMES {
            for (q, comps) in [
                ("pos", XYZ),
                ("vel", XYZ),
                ("acc", XYZ),
                ("rot", ROT),
                ("angvel", XYZ),
                ("angacc", XYZ),
                ("dir", XYZ),
                ("dirvel", XYZ),
                ("diracc", XYZ),
            ] {
                for c in comps {
                    names.push(format!("{arm}_{q}_{c}"));
                }
            }
        }
        for (q, comps) in [
            ("pos", XYZ),
            ("vel", XYZ),
            ("acc", XYZ),
            ("rot", ROT),
            ("angvel", XYZ),
            ("angacc", XYZ),
        ] {
            for c in comps {
                names.push(format!("box_{q}_{c}"));
            }
        }
        let n = names.len();
        Cols {
            names,
            data: vec![Vec::new(); n],
        }
    }

    fn push_row(&mut self, row: &[(String, f64)]) {
        for (i, name) in self.names.iter().enumerate() {
            let v = row.iter().find(|(n, _)| n == name).map(|(_, v)| *v);
            self.data[i].push(v);
        }
    }
}

const XYZ: &[&str] = &["x", "y", "z"];
const ROT: &[&str] = &["00", "01", "02", "10", "11", "12", "20", "21", "22"];

fn vec3(row: &mut Vec<(String, f64)>, prefix: &str, v: &Vector3<f64>) {
    for (c, x) in XYZ.iter().zip(v.iter()) {
        row.push((format!("{prefix}_{c}"), *x));
    }
}

fn mat3(row: &mut Vec<(String, f64)>, prefix: &str, m: &Matrix3<f64>) {
    for (k, c) in ROT.iter().enumerate() {
        row.push((format!("{prefix}_{c}"), m[(k / 3, k % 3)]));
    }
}

/// Build the reference table: one row per time sample and branch.
pub fn reference_table(r: &References, ante_t: (f64, f64), post_t: (f64, f64), dt: f64) -> Table {
    let mut t_col = Vec::new();
    let mut branch = Vec::new();
    let mut cols = Cols::new();
    let samples = |t0: f64, tf: f64| {
        let n = ((tf - t0) / dt).round() as usize;
        (0..=n).map(move |k| t0 + k as f64 * dt)
    };
    for t in samples(ante_t.0, ante_t.1) {
        let mut row = Vec::new();
        for (a, arm) in ARM_NAMES.iter().enumerate() {
            let s = r.ante_at(a, t);
            vec3(&mut row, &format!("{arm}_pos"), &s.pos.pos);
            vec3(&mut row, &format!("{arm}_vel"), &s.pos.vel);
            vec3(&mut row, &format!("{arm}_acc"), &s.pos.acc);
            mat3(&mut row, &format!("{arm}_rot"), &s.ori.rot);
            vec3(&mut row, &format!("{arm}_angvel"), &s.ori.angvel);
            vec3(&mut row, &format!("{arm}_angacc"), &s.ori.angacc);
            vec3(&mut row, &format!("{arm}_dir"), &s.dir.dir);
            vec3(&mut row, &format!("{arm}_dirvel"), &s.dir.dirvel);
            vec3(&mut row, &format!("{arm}_diracc"), &s.dir.diracc);
        }
        cols.push_row(&row);
        t_col.push(t);
        branch.push("ante".to_string());
    }
    for t in samples(post_t.0, post_t.1) {
        let mut row = Vec::new();
        let s = r.post_at(t);
        for (a, arm) in ARM_NAMES.iter().enumerate() {
            vec3(&mut row, &format!("{arm}_dir"), &s.dir[a].dir);
            vec3(&mut row, &format!("{arm}_dirvel"), &s.dir[a].dirvel);
            vec3(&mut row, &format!("{arm}_diracc"), &s.dir[a].diracc);
        }
        vec3(&mut row, "box_pos", &s.box_pos.pos);
        vec3(&mut row, "box_vel", &s.box_pos.vel);
        vec3(&mut row, "box_acc", &s.box_pos.acc);
        mat3(&mut row, "box_rot", &s.box_ori.rot);
        vec3(&mut row, "box_angvel", &s.box_ori.angvel);
        vec3(&mut row, "box_angacc", &s.box_ori.angacc);
        cols.push_row(&row);
        t_col.push(t);
        branch.push("post".to_string());
    }
    let mut table = Table::new();
    table.f64("t", t_col).str("branch", branch);
    for (name, data) in cols.names.iter().zip(cols.data) {
        table.opt_f64(name, data);
    }
    table
}

/// `reference.json`: the scenario, its timing, and per arm the direction values the scenario
/// file states (the thesis's table 4.2 / 4.6 values) at the knots, next to the derived ones'
/// distance to them: what the figures print where the reference departs from the table.
fn reference_about(
    sc: &Scenario,
    ante: &reference::AnteSpec,
    post: &reference::PostSpec,
    refs: &References,
) -> serde_json::Value {
    let v = |x: &Vector3<f64>| [x.x, x.y, x.z];
    let mut dirs = serde_json::Map::new();
    for (a, arm) in ARM_NAMES.iter().enumerate() {
        let (d, p, g) = (
            &ante.dir_thesis[a],
            &post.dir_thesis[a],
            refs.knot_dir_gap[a],
        );
        dirs.insert(
            arm.to_string(),
            serde_json::json!({
                "ante": { "t0": v(&d.t0), "tau": v(&d.tau), "tf": v(&d.tf) },
                "post": { "t0": v(&p.t0), "t_state": v(&p.tau), "tf": v(&p.tf) },
                "derived_gap": { "ante_tau": g[0], "ante_tf": g[1], "post_t0": g[2], "post_tf": g[3] },
            }),
        );
    }
    let t = &sc.timing;
    serde_json::json!({
        "scenario": sc.name,
        "timing": {
            "tau": t.tau, "ante_t0": t.ante_t0, "ante_tf": t.ante_tf,
            "post_t0": t.post_t0, "post_state_time": t.post_state_time, "post_tf": t.post_tf,
        },
        "stated_direction": dirs,
    })
}

pub fn run(scenario: &Path, out: &Path) -> Result<()> {
    let sc = Scenario::load(scenario)?;
    let scene = sc.scene()?;
    let model = scene.model()?;
    let (ante, post) = (sc.ante_spec()?, sc.post_spec(&scene));
    let refs = reference::build(&model, &ante, &post)?;
    let t = &sc.timing;
    let table = reference_table(&refs, (t.ante_t0, t.ante_tf), (t.post_t0, t.post_tf), 1e-3);
    let path = out.join("reference.parquet");
    table.write_parquet(&path)?;
    eprintln!("wrote {}", path.display());
    let about = reference_about(&sc, &ante, &post, &refs);
    crate::trace::write_json(&out.join("reference.json"), &about)?;
    for (a, name) in ARM_NAMES.iter().enumerate() {
        eprintln!(
            "{}: derived direction conditions differ from the thesis's by {:.3} (ante tau), {:.3} (ante tf), {:.3} (post t0), {:.3} (post tf)",
            name, refs.knot_dir_gap[a][0], refs.knot_dir_gap[a][1], refs.knot_dir_gap[a][2], refs.knot_dir_gap[a][3]
        );
    }
    Ok(())
}
