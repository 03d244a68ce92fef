//! `refspread replay`: a 3D replay of a run as one self-contained HTML page.
//!
//! The page (`page.html`, hand-written canvas-2D with a 3D orbit projection, no library, no
//! network) gets the frame data as one compact JSON object. The link poses are recomputed here
//! with the project's model ([`crate::model::ArmModel::forward_kinematics`] of the run's
//! scenario scene) from the recorded joint angles; the box pose, the contact totals, the mode
//! and the torques come from the trace. Nothing is stored twice: the page holds the joint
//! origins, pad corners and box pose per kept frame, not the joint angles.
//!
//! Frames are decimated far from the impact (one every [`STRIDE`] steps) and kept at every
//! step in [t₁ − 20 ms, t₁ + 100 ms], and wherever the mode or a pad's contact-point count
//! changes. The trace records per-pad contact totals only (normal force sum, tangential force
//! magnitude, point count); the page's contact points are reconstructed geometrically (the
//! corners of the pad–face overlap nearest the box face, as many as the recorded count) and the
//! tangential arrow's direction is estimated (opposite the box's slip on the pad, or, when it
//! sticks, along the tangential part of m (a − g) of the box).

use crate::control::Mode;
use crate::model::{ArmData, ArmModel, Model, Pose, VecJ, ARM_NAMES, NJ};
use crate::plot::data::Frame;
use crate::scenario::Scenario;
use crate::scene::SceneConfig;
use anyhow::{bail, Context, Result};
use nalgebra::{Matrix3, Vector3};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

pub mod source;

pub use source::{load_run_dir, load_sweep_run, sweep_pair, RunSource};

/// Decimation stride (control steps) far from the impact.
pub const STRIDE: usize = 5;
/// Every frame is kept in [t₁ − BEFORE, t₁ + AFTER] (s).
pub const KEEP_BEFORE: f64 = 0.020;
pub const KEEP_AFTER: f64 = 0.100;
/// Page size limit for a 2 s run (bytes).
pub const MAX_PAGE_BYTES: usize = 15 * 1024 * 1024;

/// Positions are stored in units of 0.1 mm, forces in 0.1 N, ratios in 1e-3.
const POS_SCALE: f64 = 1e4;
const FORCE_SCALE: f64 = 10.0;
const RATIO_SCALE: f64 = 1e3;

const PAGE: &str = include_str!("page.html");

/// Time markers of a run (NaN where they do not exist).
#[derive(Clone, Copy, Debug)]
pub struct Markers {
    pub t_first_impact: f64,
    pub tau: f64,
    pub t_full_contact: f64,
    pub t_enter_post: f64,
}

fn q(x: f64, scale: f64) -> Value {
    if x.is_finite() {
        Value::from((x * scale).round() as i64)
    } else {
        Value::Null
    }
}

fn col(tr: &Frame, name: &str, path: &Path) -> Result<Vec<f64>> {
    tr.f64(name)
        .with_context(|| format!("{}: trace column `{name}` missing", path.display()))
}

fn vec3_cols(tr: &Frame, prefix: &str, path: &Path) -> Result<[Vec<f64>; 3]> {
    Ok([
        col(tr, &format!("{prefix}_x"), path)?,
        col(tr, &format!("{prefix}_y"), path)?,
        col(tr, &format!("{prefix}_z"), path)?,
    ])
}

fn v3_at(c: &[Vec<f64>; 3], k: usize) -> Vector3<f64> {
    Vector3::new(c[0][k], c[1][k], c[2][k])
}

/// The contact points on pad `pad` (world) against the box: the corners of the overlap of
/// the pad square and the box face it faces, the `n` nearest the face first.
fn contact_points(
    pad: &Pose,
    side: f64,
    box_pose: &Pose,
    size: &Vector3<f64>,
    n: usize,
) -> Vec<Vector3<f64>> {
    if n == 0 {
        return Vec::new();
    }
    let h = 0.5 * side;
    let normal = pad.r.column(2).into_owned();
    // the box face most opposed to the pad's outward normal
    let mut best = (f64::INFINITY, 0usize, 1.0f64);
    for axis in 0..3 {
        for sign in [-1.0, 1.0] {
            let d = box_pose.r.column(axis).dot(&normal) * sign;
            if d < best.0 {
                best = (d, axis, sign);
            }
        }
    }
    let (_, axis, sign) = best;
    let fnorm: Vector3<f64> = box_pose.r.column(axis) * sign;
    let half = 0.5 * size;
    let face_c = box_pose.p + fnorm * half[axis];
    // pad square in pad 2D coordinates, clipped by the face rectangle projected on the pad plane
    let ex = pad.r.column(0).into_owned();
    let ey = pad.r.column(1).into_owned();
    let to2 = |p: &Vector3<f64>| {
        let d = p - pad.p;
        [d.dot(&ex), d.dot(&ey)]
    };
    let others: Vec<usize> = (0..3).filter(|a| *a != axis).collect();
    let mut rect = Vec::new();
    for (s1, s2) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
        let p = face_c
            + box_pose.r.column(others[0]) * (s1 * half[others[0]])
            + box_pose.r.column(others[1]) * (s2 * half[others[1]]);
        rect.push(to2(&p));
    }
    let mut poly = vec![[-h, -h], [h, -h], [h, h], [-h, h]];
    // orientation of the projected rectangle (clip keeps the inside)
    let area: f64 = (0..4)
        .map(|i| {
            let (a, b) = (rect[i], rect[(i + 1) % 4]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum();
    if area.abs() > 1e-12 {
        let o = area.signum();
        for i in 0..4 {
            let (a, b) = (rect[i], rect[(i + 1) % 4]);
            let side_of =
                |p: [f64; 2]| o * ((b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]));
            let mut out = Vec::new();
            for k in 0..poly.len() {
                let (p, r) = (poly[k], poly[(k + 1) % poly.len()]);
                let (sp, sr) = (side_of(p), side_of(r));
                if sp >= 0.0 {
                    out.push(p);
                }
                if (sp >= 0.0) != (sr >= 0.0) {
                    let t = sp / (sp - sr);
                    out.push([p[0] + t * (r[0] - p[0]), p[1] + t * (r[1] - p[1])]);
                }
            }
            poly = out;
            if poly.is_empty() {
                break;
            }
        }
    }
    if poly.is_empty() {
        poly = vec![[-h, -h], [h, -h], [h, h], [-h, h]];
    }
    let mut pts: Vec<(f64, Vector3<f64>)> = poly
        .iter()
        .map(|c| {
            let p = pad.p + ex * c[0] + ey * c[1];
            ((p - face_c).dot(&fnorm), p)
        })
        .collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    if n == 1 && pts.len() > 1 {
        // a single point: the nearest corner
        return vec![pts[0].1];
    }
    pts.into_iter().take(n.min(4)).map(|x| x.1).collect()
}

/// One arm's columns of a trace.
struct ArmCols {
    q: Vec<Vec<f64>>,
    tau: Vec<Vec<f64>>,
    pos: [Vec<f64>; 3],
    vel: [Vec<f64>; 3],
    angvel: [Vec<f64>; 3],
    fnorm: Vec<f64>,
    ftan: Vec<f64>,
    npts: Vec<f64>,
}

impl ArmCols {
    fn read(tr: &Frame, arm: &str, path: &Path) -> Result<ArmCols> {
        let mut q = Vec::new();
        let mut tau = Vec::new();
        for j in 0..NJ {
            q.push(col(tr, &format!("{arm}_q_{j}"), path)?);
            tau.push(col(tr, &format!("{arm}_tau_{j}"), path)?);
        }
        Ok(ArmCols {
            q,
            tau,
            pos: vec3_cols(tr, &format!("{arm}_pos"), path)?,
            vel: vec3_cols(tr, &format!("{arm}_vel"), path)?,
            angvel: vec3_cols(tr, &format!("{arm}_angvel"), path)?,
            fnorm: col(tr, &format!("{arm}_contact_normal_force"), path)?,
            ftan: col(tr, &format!("{arm}_contact_tangential_force"), path)?,
            npts: col(tr, &format!("{arm}_contact_points"), path)?,
        })
    }

    /// The joint angles at row `k`.
    fn q_at(&self, k: usize) -> VecJ {
        VecJ::from_fn(|j, _| self.q[j][k])
    }
}

/// The trace columns the page is made of.
struct TraceCols {
    t: Vec<f64>,
    mode: Vec<Mode>,
    box_p: [Vec<f64>; 3],
    box_v: [Vec<f64>; 3],
    box_w: [Vec<f64>; 3],
    /// `box_rot_{i}{j}`, row-major.
    box_r: Vec<Vec<f64>>,
    arms: Vec<ArmCols>,
}

impl TraceCols {
    fn read(path: &Path) -> Result<TraceCols> {
        let tr = Frame::read(path)?;
        if tr.height() == 0 {
            bail!("{}: the trace has no rows", path.display());
        }
        let mode = tr
            .str("mode")
            .with_context(|| format!("{}: trace column `mode` missing", path.display()))?
            .iter()
            .map(|m| m.parse::<Mode>())
            .collect::<Result<_, _>>()
            .with_context(|| format!("{}: trace column `mode`", path.display()))?;
        let mut box_r = Vec::new();
        for i in 0..3 {
            for j in 0..3 {
                box_r.push(col(&tr, &format!("box_rot_{i}{j}"), path)?);
            }
        }
        Ok(TraceCols {
            t: col(&tr, "t", path)?,
            mode,
            box_p: vec3_cols(&tr, "box_pos", path)?,
            box_v: vec3_cols(&tr, "box_vel", path)?,
            box_w: vec3_cols(&tr, "box_angvel", path)?,
            box_r,
            arms: ARM_NAMES
                .iter()
                .map(|arm| ArmCols::read(&tr, arm, path))
                .collect::<Result<_>>()?,
        })
    }

    fn len(&self) -> usize {
        self.t.len()
    }

    fn box_pose(&self, k: usize) -> Pose {
        let r = Matrix3::from_fn(|i, j| self.box_r[3 * i + j][k]);
        Pose::new(r, v3_at(&self.box_p, k))
    }

    /// The box acceleration at row `k` (central difference on the full-rate trace).
    fn box_acc(&self, k: usize) -> Vector3<f64> {
        let (k0, k1) = (k.saturating_sub(1), (k + 1).min(self.len() - 1));
        let t = &self.t;
        if k1 > k0 && t[k1] > t[k0] {
            (v3_at(&self.box_v, k1) - v3_at(&self.box_v, k0)) / (t[k1] - t[k0])
        } else {
            Vector3::zeros()
        }
    }

    /// The rows kept: every [`STRIDE`]th, the first and the last, where the mode or a pad's
    /// contact-point count changes, and where `keep_all`.
    fn kept(&self, keep_all: &dyn Fn(f64) -> bool) -> Vec<usize> {
        let n = self.len();
        (0..n)
            .filter(|&k| {
                let changed = k == 0
                    || k + 1 == n
                    || self.mode[k] != self.mode[k - 1]
                    || self.arms.iter().any(|a| a.npts[k] != a.npts[k - 1]);
                changed || k % STRIDE == 0 || keep_all(self.t[k])
            })
            .collect()
    }
}

/// The scenario must reproduce the recorded pad positions (same mounting and pad).
fn check_pads(src: &RunSource, model: &Model, cols: &TraceCols) -> Result<()> {
    let mut d = ArmData::default();
    for (a, am) in model.arms.iter().enumerate() {
        am.forward_kinematics(&mut d, &cols.arms[a].q_at(0));
        let err = (am.pad_pose(&d).p - v3_at(&cols.arms[a].pos, 0)).norm();
        if err.is_nan() || err > 1e-6 {
            bail!(
                "{}: the model of scenario `{}` does not reproduce the recorded pad position of {} \
                 ({err:.3e} m off): pass --scenario with the file the run was made with",
                src.label,
                src.identity.scenario,
                ARM_NAMES[a]
            );
        }
    }
    Ok(())
}

/// The box's part of frame row `k`: position and rotation.
fn push_box(row: &mut Vec<Value>, bp: &Pose) {
    for c in 0..3 {
        row.push(q(bp.p[c], POS_SCALE));
    }
    for i in 0..3 {
        for j in 0..3 {
            row.push(q(bp.r[(i, j)], POS_SCALE));
        }
    }
}

/// What an arm's part of a frame row is computed from besides its columns.
struct ArmFrame<'a> {
    scene: &'a SceneConfig,
    cols: &'a TraceCols,
    k: usize,
    box_pose: Pose,
    box_acc: Vector3<f64>,
}

impl ArmFrame<'_> {
    /// Arm `a`'s part of the frame row: joint origins, pad centre and half axes, contact
    /// totals, the torque ratio, the contact points and the tangential force direction.
    fn push(&self, row: &mut Vec<Value>, am: &ArmModel, a: usize, d: &mut ArmData) {
        let (ac, k, bp) = (&self.cols.arms[a], self.k, &self.box_pose);
        let side = self.scene.pad_side;
        am.forward_kinematics(d, &ac.q_at(k));
        for j in 0..NJ {
            for c in 0..3 {
                row.push(q(d.o_m[j].p[c], POS_SCALE));
            }
        }
        let pad = am.pad_pose(d);
        for c in 0..3 {
            row.push(q(pad.p[c], POS_SCALE));
        }
        for axis in 0..2 {
            for c in 0..3 {
                row.push(q(pad.r[(c, axis)] * 0.5 * side, POS_SCALE));
            }
        }
        let ratio = (0..NJ)
            .map(|j| (ac.tau[j][k] / am.max_torque[j]).abs())
            .fold(0.0f64, f64::max);
        let npts = if ac.npts[k].is_finite() {
            ac.npts[k].max(0.0) as usize
        } else {
            0
        };
        row.push(q(ac.fnorm[k], FORCE_SCALE));
        row.push(q(ac.ftan[k], FORCE_SCALE));
        row.push(Value::from(npts));
        row.push(q(ratio, RATIO_SCALE));
        let pts = if self.scene.box_present {
            contact_points(&pad, side, bp, &self.scene.plant_box_size(), npts)
        } else {
            Vec::new()
        };
        for s in 0..4 {
            let p = pts.get(s).copied().unwrap_or(pad.p);
            for c in 0..3 {
                row.push(q(p[c], POS_SCALE));
            }
        }
        let dir = self.tangential_direction(ac, &pad, &pts);
        for c in 0..3 {
            row.push(q(dir[c], RATIO_SCALE));
        }
    }

    /// The tangential direction of the pad's force on the box (estimated): opposite the box's
    /// slip on the pad, or, when it sticks, along the tangential part of m (a − g).
    fn tangential_direction(&self, ac: &ArmCols, pad: &Pose, pts: &[Vector3<f64>]) -> Vector3<f64> {
        let (k, bp, cols) = (self.k, &self.box_pose, self.cols);
        let normal = pad.r.column(2).into_owned();
        let tang = |v: Vector3<f64>| v - normal * normal.dot(&v);
        let centre = if pts.is_empty() {
            pad.p
        } else {
            pts.iter().sum::<Vector3<f64>>() / pts.len() as f64
        };
        let v_box = v3_at(&cols.box_v, k) + v3_at(&cols.box_w, k).cross(&(centre - bp.p));
        let v_pad = v3_at(&ac.vel, k) + v3_at(&ac.angvel, k).cross(&(centre - pad.p));
        let slip = tang(v_box - v_pad);
        let dir = if slip.norm() > 2e-3 {
            -slip
        } else {
            tang((self.box_acc - self.scene.gravity()) * self.scene.box_mass)
        };
        if dir.norm() > 1e-9 {
            dir.normalize()
        } else {
            Vector3::zeros()
        }
    }
}

/// The page's static scene: bases, torque limits, box, platform and pads.
fn static_scene(model: &Model, scene: &SceneConfig, steps: usize, frames: usize) -> Value {
    json!({
        "bases": model.arms.iter().map(|a: &ArmModel| [a.base.p.x, a.base.p.y, a.base.p.z]).collect::<Vec<_>>(),
        "max_torque": model.arms.iter().map(|a| a.max_torque.to_vec()).collect::<Vec<_>>(),
        "box_size": scene.plant_box_size().as_slice(),
        "box_present": scene.box_present,
        "box_mass": scene.box_mass,
        "platform": {
            "centre": [scene.box_center.x, scene.box_center.y],
            "size": scene.platform_size_xy,
            "top": scene.platform_top(),
        },
        "pad_side": scene.pad_side,
        "steps": steps,
        "frames": frames,
    })
}

/// The frame data of one run: `{ "t": [...µs], "mode": [...], "f": [[ints], ...] }`, the
/// layout of a frame row in [`layout`] (the mode as its [`Mode::index`]).
pub fn frames(src: &RunSource, keep_all: &dyn Fn(f64) -> bool) -> Result<(Value, Value)> {
    let cols = TraceCols::read(&src.trace_path)?;
    let scene = &src.scene;
    let model = scene
        .model()
        .map_err(|e| anyhow::anyhow!("scene of {}: {e}", src.label))?;
    check_pads(src, &model, &cols)?;
    let keep = cols.kept(keep_all);
    let mut d = ArmData::default();
    let mut ts = Vec::new();
    let mut modes = Vec::new();
    let mut rows = Vec::new();
    for &k in &keep {
        ts.push(Value::from((cols.t[k] * 1e6).round() as i64));
        modes.push(Value::from(cols.mode[k].index()));
        let arm = ArmFrame {
            scene,
            cols: &cols,
            k,
            box_pose: cols.box_pose(k),
            box_acc: cols.box_acc(k),
        };
        let mut row: Vec<Value> = Vec::with_capacity(120);
        push_box(&mut row, &arm.box_pose);
        for (a, am) in model.arms.iter().enumerate() {
            arm.push(&mut row, am, a, &mut d);
        }
        rows.push(Value::Array(row));
    }
    let data = json!({ "t": ts, "mode": modes, "f": rows });
    Ok((data, static_scene(&model, scene, cols.len(), keep.len())))
}

/// The layout of a frame row (documented in the page too).
pub fn layout() -> Value {
    json!({
        "box": "pos[3] rot[9] (row-major world_from_box); pos 0.1 mm, rot 1e-4",
        "arm": "joint origins 7x[3], pad centre[3], pad half x axis[3], half y axis[3] (0.1 mm), \
                normal force, tangential force (0.1 N), contact points, max|tau|/limit (1e-3), \
                4 contact points x[3] (0.1 mm), tangential direction[3] (1e-3)",
        "stride": 12 + 2 * (NJ * 3 + 9 + 4 + 12 + 3),
        "arm_offset": [12, 12 + NJ * 3 + 9 + 4 + 12 + 3],
        "pos_scale": POS_SCALE,
        "force_scale": FORCE_SCALE,
        "ratio_scale": RATIO_SCALE,
    })
}

fn nan_null(x: f64) -> Value {
    if x.is_finite() {
        json!(x)
    } else {
        Value::Null
    }
}

/// One run's JSON for the page: identity, markers, scene and frames.
pub fn run_json(src: &RunSource, markers_of_main: Option<&Markers>) -> Result<Value> {
    let m = markers_of_main.unwrap_or(&src.markers);
    let t1 = m.t_first_impact;
    let keep =
        move |t: f64| t1.is_finite() && t >= t1 - KEEP_BEFORE - 1e-9 && t <= t1 + KEEP_AFTER + 1e-9;
    let (data, scene) = frames(src, &keep)?;
    let mk = &src.markers;
    Ok(json!({
        "identity": src.identity.to_json(),
        "markers": {
            "t1": nan_null(mk.t_first_impact),
            "tau": nan_null(mk.tau),
            "full": nan_null(mk.t_full_contact),
            "post": nan_null(mk.t_enter_post),
        },
        "scene": scene,
        "frames": data,
    }))
}

/// The page for a run (and an optional ghost run).
pub fn page(main: &RunSource, ghost: Option<&RunSource>) -> Result<String> {
    let mut data = json!({
        "format": "refspread-replay/1",
        "layout": layout(),
        "main": run_json(main, None)?,
        "ghost": Value::Null,
    });
    if let Some(g) = ghost {
        // the ghost keeps every frame around the main run's impact too
        data["ghost"] = run_json(g, Some(&main.markers))?;
    }
    let text = serde_json::to_string(&data)?.replace("</", "<\\/");
    let title = html_escape(&main.identity.title());
    let page = PAGE.replace("{{TITLE}}", &title).replace("{{DATA}}", &text);
    Ok(page)
}

/// Text made safe inside HTML text and attribute values.
pub fn html_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Writes the page to `out` (atomically) after every input has been read.
pub fn write_page(out: &Path, main: &RunSource, ghost: Option<&RunSource>) -> Result<usize> {
    let html = page(main, ghost)?;
    crate::output::write_bytes_atomic(out, html.as_bytes())?;
    Ok(html.len())
}

/// Where the scenario file of a single run is searched when `--scenario` is not given:
/// `scenarios/` of the current folder, then that of the repository the binary was built from.
pub fn default_scenario_dirs() -> Vec<PathBuf> {
    let mut v = vec![PathBuf::from("scenarios")];
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    if repo.canonicalize().ok() != Path::new("scenarios").canonicalize().ok() {
        v.push(repo);
    }
    v
}

/// The scenario of a single run: the given file, or the file under `dirs` whose `name` is
/// `name` (single-point files only).
pub fn find_scenario(name: &str, given: Option<&Path>, dirs: &[PathBuf]) -> Result<Scenario> {
    if let Some(p) = given {
        return Scenario::load(p);
    }
    for dir in dirs {
        if let Some(s) = find_in(name, dir) {
            return Ok(s);
        }
    }
    bail!(
        "scenario `{name}` of the run not found as a single-run file under {}: pass --scenario <file>",
        dirs.iter()
            .map(|d| d.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    )
}

fn find_in(name: &str, dir: &Path) -> Option<Scenario> {
    let mut stack: Vec<PathBuf> = vec![dir.to_path_buf()];
    let mut files = Vec::new();
    while let Some(d) = stack.pop() {
        let Ok(rd) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "toml") {
                files.push(p);
            }
        }
    }
    files.sort();
    for p in files {
        let Ok(text) = std::fs::read_to_string(&p) else {
            continue;
        };
        // cheap pre-filter before the full (base-resolving) load
        if !text.contains(name) {
            continue;
        }
        if let Ok(s) = Scenario::load(&p) {
            if s.name == name {
                return Some(s);
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::spatial::axis_angle;

    /// A box at the origin (0.25 × 0.30 × 0.25 m) and a 0.2 m pad facing its +y face.
    fn setup(tilt: f64) -> (Pose, Pose, Vector3<f64>) {
        let size = Vector3::new(0.25, 0.30, 0.25);
        let box_pose = Pose::new(Matrix3::identity(), Vector3::zeros());
        // pad z (outward normal) along −y, into the box; tilted about the pad's x axis
        let r = Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0)
            * axis_angle(&Vector3::x(), tilt);
        let pad = Pose::new(r, Vector3::new(0.0, 0.15, 0.0));
        (pad, box_pose, size)
    }

    #[test]
    fn flush_pad_gives_its_four_corners_and_a_tilted_pad_its_near_edge() {
        let (pad, b, size) = setup(0.0);
        let pts = contact_points(&pad, 0.2, &b, &size, 4);
        assert_eq!(pts.len(), 4);
        for p in &pts {
            assert!((p.y - 0.15).abs() < 1e-12);
            assert!((p.x.abs() - 0.1).abs() < 1e-12 && (p.z.abs() - 0.1).abs() < 1e-12);
        }
        // tilted by 0.1 rad about pad x: one edge (constant z) is nearer the face
        let (pad, b, size) = setup(0.1);
        let pts = contact_points(&pad, 0.2, &b, &size, 2);
        assert_eq!(pts.len(), 2);
        assert!((pts[0].z - pts[1].z).abs() < 1e-12, "{pts:?}");
        assert!((pts[0].x + pts[1].x).abs() < 1e-12);
        assert_eq!(contact_points(&pad, 0.2, &b, &size, 0).len(), 0);
        assert_eq!(contact_points(&pad, 0.2, &b, &size, 1).len(), 1);
    }

    #[test]
    fn a_pad_overhanging_the_face_is_clipped_to_it() {
        let (mut pad, b, size) = setup(0.0);
        pad.p.x = 0.1; // pad spans x in [0, 0.2]; the face ends at 0.125
        let pts = contact_points(&pad, 0.2, &b, &size, 4);
        assert_eq!(pts.len(), 4);
        assert!(
            pts.iter().all(|p| p.x <= 0.125 + 1e-12 && p.x >= -1e-12),
            "{pts:?}"
        );
    }
}
