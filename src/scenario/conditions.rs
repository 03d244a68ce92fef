//! `[ante]` and `[post]`: the reference conditions (tables 4.1, 4.2, 4.4–4.6; eqs 4.1, 4.2),
//! not sweepable (but for the numeric `ante.impact_speed_scale`, [`ANTE_FIELDS`]), and their checks: every vector finite, every direction vector non-zero (it is
//! normalised), every rotation matrix orthonormal with det > 0 (within [`ORTHONORMAL_TOL`]).

use crate::fields::{closed, fe, join, DefaultValue, FieldError, FieldSpec, Kind, MapFn, Value};
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

pub(super) type V3 = [f64; 3];
pub(super) type M3 = [[f64; 3]; 3];

/// Tolerance of the rotation-matrix check: ‖RᵀR − I‖_F ≤ this and det R > 0.
pub const ORTHONORMAL_TOL: f64 = 1e-6;

/// Shortest direction vector accepted (it is normalised).
pub const MIN_DIRECTION_NORM: f64 = 1e-9;

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ThreeKnots {
    pub t0: V3,
    pub tau: V3,
    pub tf: V3,
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct AccAtTau {
    pub tau: V3,
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct AntePosition {
    pub p: ThreeKnots,
    pub dp: ThreeKnots,
    pub ddp: AccAtTau,
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Direction {
    /// Thesis direction values; t0 defines the link-4 body vector, later knots guide the
    /// self-motion choice (the derived values replace them).
    pub u: ThreeKnots,
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PerArm<T> {
    pub kuka1: T,
    pub kuka2: T,
}

impl<T> PerArm<T> {
    /// Both arms with their names.
    pub fn arms(&self) -> [(&'static str, &T); 2] {
        [("kuka1", &self.kuka1), ("kuka2", &self.kuka2)]
    }
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(
    deny_unknown_fields,
    bound(deserialize = "N: Deserialize<'de> + From<f64> + Default")
)]
pub struct Ante<N = f64> {
    pub position: PerArm<AntePosition>,
    /// Constant pad orientation, rows of world_from_pad (eqs 4.1/4.2).
    pub orientation: PerArm<M3>,
    pub direction: PerArm<Direction>,
    /// Scale of the pad velocities at τ and at t_f (1: table 4.1; sweepable).
    #[serde(default = "d_one")]
    pub impact_speed_scale: N,
}

fn d_one<N: From<f64>>() -> N {
    N::from(1.0)
}

/// Largest `ante.impact_speed_scale` (4: the pads hit the box at 1.3 m/s normal, 1.8 m/s in
/// all). Beyond it the rapier impact is not resolved at the default contact substeps: the
/// calibration's feasibility flips with `setup.solver_iterations` from 4.25 on (measured in
/// docs/envelope.md).
pub const MAX_IMPACT_SPEED_SCALE: f64 = 4.0;

/// The numeric fields of `[ante]` (sweepable).
pub const ANTE_FIELDS: &[FieldSpec] = &[FieldSpec::new(
    Kind::Num,
    "–",
    DefaultValue::Value(1.0),
    closed(0.1, MAX_IMPACT_SPEED_SCALE, "an impact speed scale"),
)
.doc("scales the pads' reference velocities at τ and at t_f of the extended ante-impact reference (1: table 4.1), so the impact speed becomes a sweep axis; the post-impact reference is calibrated on the scaled nominal setup. Above 3.1 the nominal approach asks kuka1's joint 2 for more than the LWR's 110°/s (the plant does not limit joint velocities); above 4 the impact is no longer resolved at the default substeps ([docs/envelope.md](../docs/envelope.md#how-fast-the-physics-stays-meaningful))")
.key("impact_speed_scale")];

impl<N> Ante<N> {
    /// Map the numeric fields (paths under `p`) to another number type.
    pub(super) fn map<M>(&self, p: &str, f: MapFn<N, M>) -> Ante<M> {
        Ante {
            position: self.position.clone(),
            orientation: self.orientation.clone(),
            direction: self.direction.clone(),
            impact_speed_scale: f(&join(p, "impact_speed_scale"), &self.impact_speed_scale),
        }
    }
}

impl Ante<f64> {
    /// The numeric fields' specs and values ([`ANTE_FIELDS`] order).
    pub fn values(&self) -> impl Iterator<Item = (&'static FieldSpec, Value)> {
        ANTE_FIELDS
            .iter()
            .zip([Value::Num(self.impact_speed_scale)])
    }
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StateKnots {
    pub t0: V3,
    pub t_state: V3,
    pub tf: V3,
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct AccAtState {
    pub t_state: V3,
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PostBoxPosition {
    pub p: StateKnots,
    /// Velocities; `t_state` is the post-impact state (replaced by the simulated impact later).
    pub dp: StateKnots,
    pub ddp: AccAtState,
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
pub struct PostBoxOrientation {
    /// Box orientation at t0, t_state and tf (rows).
    pub R_all: M3,
    pub w: StateKnots,
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PostDirection {
    pub u: StateKnots,
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Post {
    pub box_position: PostBoxPosition,
    pub box_orientation: PostBoxOrientation,
    pub direction: PerArm<PostDirection>,
}

impl ThreeKnots {
    fn knots(&self) -> [(&'static str, &V3); 3] {
        [("t0", &self.t0), ("tau", &self.tau), ("tf", &self.tf)]
    }
}

impl StateKnots {
    fn knots(&self) -> [(&'static str, &V3); 3] {
        [
            ("t0", &self.t0),
            ("t_state", &self.t_state),
            ("tf", &self.tf),
        ]
    }
}

pub(super) fn v3(a: &V3) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

/// A matrix given by its rows.
pub(super) fn m3(a: &M3) -> Matrix3<f64> {
    Matrix3::new(
        a[0][0], a[0][1], a[0][2], a[1][0], a[1][1], a[1][2], a[2][0], a[2][1], a[2][2],
    )
}

fn finite(path: &str, v: &V3) -> Result<(), FieldError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(fe(path, format!("expected 3 finite numbers, got {v:?}")))
    }
}

fn knots<'a>(
    path: &str,
    knots: [(&'static str, &'a V3); 3],
    each: fn(&str, &V3) -> Result<(), FieldError>,
) -> Result<(), FieldError> {
    knots
        .iter()
        .try_for_each(|(k, v)| each(&format!("{path}.{k}"), v))
}

fn direction(path: &str, v: &V3) -> Result<(), FieldError> {
    finite(path, v)?;
    let n = v3(v).norm();
    if n > MIN_DIRECTION_NORM {
        Ok(())
    } else {
        Err(fe(
            path,
            format!(
                "expected a non-zero direction vector (it is normalised: |u| > {MIN_DIRECTION_NORM:e}), got {v:?}"
            ),
        ))
    }
}

/// A rotation matrix by rows: ‖RᵀR − I‖_F ≤ [`ORTHONORMAL_TOL`] and det R > 0.
fn rotation(path: &str, rows: &M3) -> Result<(), FieldError> {
    let r = m3(rows);
    let err = (r.transpose() * r - Matrix3::identity()).norm();
    let det = r.determinant();
    if err <= ORTHONORMAL_TOL && det > 0.0 {
        Ok(())
    } else {
        Err(fe(
            path,
            format!(
                "expected a rotation matrix by rows (‖RᵀR − I‖ ≤ {ORTHONORMAL_TOL:e} and det > 0), got {rows:?} (‖RᵀR − I‖ = {err:.3e}, det = {det})"
            ),
        ))
    }
}

impl Ante<f64> {
    /// Finite positions, velocities and accelerations, rotation matrices, non-zero directions.
    pub(super) fn check(&self) -> Result<(), FieldError> {
        for (arm, p) in self.position.arms() {
            let at = format!("ante.position.{arm}");
            knots(&format!("{at}.p"), p.p.knots(), finite)?;
            knots(&format!("{at}.dp"), p.dp.knots(), finite)?;
            finite(&format!("{at}.ddp.tau"), &p.ddp.tau)?;
        }
        for (arm, r) in self.orientation.arms() {
            rotation(&format!("ante.orientation.{arm}"), r)?;
        }
        for (arm, d) in self.direction.arms() {
            knots(&format!("ante.direction.{arm}.u"), d.u.knots(), direction)?;
        }
        Ok(())
    }
}

impl Post {
    /// Finite box states, a rotation matrix, non-zero directions.
    pub(super) fn check(&self) -> Result<(), FieldError> {
        let bp = &self.box_position;
        knots("post.box_position.p", bp.p.knots(), finite)?;
        knots("post.box_position.dp", bp.dp.knots(), finite)?;
        finite("post.box_position.ddp.t_state", &bp.ddp.t_state)?;
        rotation("post.box_orientation.R_all", &self.box_orientation.R_all)?;
        knots(
            "post.box_orientation.w",
            self.box_orientation.w.knots(),
            finite,
        )?;
        for (arm, d) in self.direction.arms() {
            knots(&format!("post.direction.{arm}.u"), d.u.knots(), direction)?;
        }
        Ok(())
    }
}
