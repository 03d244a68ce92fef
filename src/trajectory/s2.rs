//! Direction (unit vector) trajectories on S² (thesis §3.3.4, eqs 3.62–3.78).

use crate::math::jet::{Jet, JetVec3};
use crate::math::{s2, so3};
use crate::trajectory::{
    check_interval, check_scalar, check_times, check_vec, local_param, Segment, TrajectoryError,
    MAX_CONTROL_ANGLE,
};
use nalgebra::Vector3;

/// Conditions on a direction trajectory (eqs 3.62–3.67), all in the world frame.
///
/// [`S2Curve::new`] normalises `u0`, `u_tau`, `u_f` and projects each velocity onto the
/// tangent plane of its direction (`u̇ ← u̇ − (u·u̇) u`, so that `u·u̇ = 0`); the curve meets
/// these normalised/projected conditions, available from [`S2Curve::conditions`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct S2Conditions {
    /// Initial time `t0`.
    pub t0: f64,
    /// Joining time `τ`.
    pub tau: f64,
    /// Final time `tf`.
    pub tf: f64,
    /// `u(t0)` (eq 3.62).
    pub u0: Vector3<f64>,
    /// `u(τ)` (eq 3.63).
    pub u_tau: Vector3<f64>,
    /// `u(tf)` (eq 3.64).
    pub u_f: Vector3<f64>,
    /// `u̇(t0)` (eq 3.65).
    pub du0: Vector3<f64>,
    /// `u̇(τ)` (eq 3.66).
    pub du_tau: Vector3<f64>,
    /// `u̇(tf)` (eq 3.67).
    pub du_f: Vector3<f64>,
}

/// Direction, velocity and acceleration at one time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct S2Sample {
    /// `u(t)`, a unit vector.
    pub dir: Vector3<f64>,
    /// `u̇(t)` (orthogonal to `u`).
    pub dirvel: Vector3<f64>,
    /// `ü(t)`.
    pub diracc: Vector3<f64>,
}

/// One degree-4 De Casteljau segment on S² with the slerp interpolation of eq 3.78.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct S2Segment {
    t_start: f64,
    t_end: f64,
    ctrl: [Vector3<f64>; 5],
}

const CONTROL_NAMES: [&str; 5] = ["C1", "C2", "C3", "C4", "C5"];

fn unit(u: &Vector3<f64>, field: &'static str) -> Result<Vector3<f64>, TrajectoryError> {
    check_vec(u, field)?;
    s2::normalize(u).ok_or(TrajectoryError::ZeroDirection { field })
}

impl S2Segment {
    /// A segment from its time interval and control points `C1..C5` (normalised here).
    pub fn new(t_start: f64, t_end: f64, ctrl: [Vector3<f64>; 5]) -> Result<Self, TrajectoryError> {
        check_scalar(t_start, "t_start")?;
        check_scalar(t_end, "t_end")?;
        check_interval(t_start, t_end, "segment")?;
        let mut c = ctrl;
        for (ci, name) in c.iter_mut().zip(CONTROL_NAMES) {
            *ci = unit(ci, name)?;
        }
        Ok(S2Segment {
            t_start,
            t_end,
            ctrl: c,
        })
    }

    /// Start time of the segment (λ = 0).
    pub fn t_start(&self) -> f64 {
        self.t_start
    }

    /// End time of the segment (λ = 1).
    pub fn t_end(&self) -> f64 {
        self.t_end
    }

    /// Control points `C1..C5`.
    pub fn control_points(&self) -> &[Vector3<f64>; 5] {
        &self.ctrl
    }

    /// The De Casteljau recursion evaluated on jets: `u`, `u̇`, `ü` exactly.
    pub fn eval_jet(&self, t: f64) -> JetVec3 {
        let (l, dl) = local_param(t, self.t_start, self.t_end);
        let lam = Jet::new(l, dl, 0.0);
        let mut p: [JetVec3; 5] = std::array::from_fn(|i| JetVec3::constant(self.ctrl[i]));
        for n in (1..5).rev() {
            for i in 0..n {
                p[i] = s2::slerp_jet(&p[i], &p[i + 1], lam);
            }
        }
        p[0]
    }

    /// Exact direction, velocity and acceleration; `t` is clamped to the segment.
    pub fn eval(&self, t: f64) -> S2Sample {
        let u = self.eval_jet(t);
        S2Sample {
            dir: u.v,
            dirvel: u.d1,
            diracc: u.d2,
        }
    }
}

/// A C² direction trajectory made of two degree-4 De Casteljau segments on S² joined at `τ`.
/// Near `τ` the curve follows the great circle of `u̇τ` at constant speed, i.e. the angular
/// acceleration `u × ü` of the vector is zero at `τ` and `ü(τ) = −|u̇τ|² uτ`.
///
/// Control points (eqs 3.68–3.77, `T1 = τ − t0`, `T2 = tf − τ`):
/// `C1 = u0`, `C2 = exp(¼T1 (C1×u̇0)^) C1`, `C3 = exp(−¼T1 (C5×u̇τ)^) C4`,
/// `C4 = exp(−¼T1 (C5×u̇τ)^) C5`, `C5 = uτ`; `C1* = uτ`, `C2* = exp(¼T2 (C1*×u̇τ)^) C1*`,
/// `C3* = exp(¼T2 (C1*×u̇τ)^) C2*`, `C4* = exp(−¼T2 (C5*×u̇f)^) C5*`, `C5* = uf`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct S2Curve {
    cond: S2Conditions,
    seg: [S2Segment; 2],
}

impl S2Curve {
    /// Builds the curve (see [`S2Conditions`] for the normalisation of the inputs).
    ///
    /// Fails on `τ ≤ t0`, `tf ≤ τ`, non-finite inputs, zero direction vectors, or velocities
    /// with `¼ T |u̇| ≥ π − 1e-6`.
    pub fn new(cond: S2Conditions) -> Result<Self, TrajectoryError> {
        check_times(cond.t0, cond.tau, cond.tf)?;
        let mut cond = cond;
        cond.u0 = unit(&cond.u0, "u0")?;
        cond.u_tau = unit(&cond.u_tau, "u_tau")?;
        cond.u_f = unit(&cond.u_f, "u_f")?;
        check_vec(&cond.du0, "du0")?;
        check_vec(&cond.du_tau, "du_tau")?;
        check_vec(&cond.du_f, "du_f")?;
        cond.du0 = s2::project_tangent(&cond.u0, &cond.du0);
        cond.du_tau = s2::project_tangent(&cond.u_tau, &cond.du_tau);
        cond.du_f = s2::project_tangent(&cond.u_f, &cond.du_f);
        let t1 = cond.tau - cond.t0;
        let t2 = cond.tf - cond.tau;
        for (du, dur, field) in [
            (&cond.du0, t1, "du0"),
            (&cond.du_tau, t1, "du_tau"),
            (&cond.du_tau, t2, "du_tau"),
            (&cond.du_f, t2, "du_f"),
        ] {
            let angle = 0.25 * dur * du.norm();
            if angle > MAX_CONTROL_ANGLE {
                return Err(TrajectoryError::VelocityTooLarge { field, angle });
            }
        }
        // Rotation of `u` along its velocity `du` by the angle `k |du|` (eqs 3.72–3.77).
        let rot = |u: &Vector3<f64>, du: &Vector3<f64>, k: f64| {
            (so3::exp(&(u.cross(du) * k)) * u).normalize()
        };

        let c1 = cond.u0;
        let c2 = rot(&c1, &cond.du0, 0.25 * t1);
        let c5 = cond.u_tau;
        let c4 = rot(&c5, &cond.du_tau, -0.25 * t1);
        let c3 = rot(&c5, &cond.du_tau, -0.5 * t1);

        let s1 = cond.u_tau;
        let s2 = rot(&s1, &cond.du_tau, 0.25 * t2);
        let s3 = rot(&s1, &cond.du_tau, 0.5 * t2);
        let s5 = cond.u_f;
        let s4 = rot(&s5, &cond.du_f, -0.25 * t2);

        Ok(S2Curve {
            cond,
            seg: [
                S2Segment::new(cond.t0, cond.tau, [c1, c2, c3, c4, c5])?,
                S2Segment::new(cond.tau, cond.tf, [s1, s2, s3, s4, s5])?,
            ],
        })
    }

    /// The (normalised/projected) conditions the curve satisfies.
    pub fn conditions(&self) -> &S2Conditions {
        &self.cond
    }

    /// Initial time.
    pub fn t0(&self) -> f64 {
        self.cond.t0
    }

    /// Joining time `τ`.
    pub fn tau(&self) -> f64 {
        self.cond.tau
    }

    /// Final time.
    pub fn tf(&self) -> f64 {
        self.cond.tf
    }

    /// One of the two segments.
    pub fn segment(&self, which: Segment) -> &S2Segment {
        &self.seg[which.index()]
    }

    /// Control points `C1..C5` (first segment) or `C1*..C5*` (second segment).
    pub fn control_points(&self, which: Segment) -> &[Vector3<f64>; 5] {
        self.seg[which.index()].control_points()
    }

    /// Exact direction, velocity and acceleration at `t`, clamped to `[t0, tf]`.
    pub fn eval(&self, t: f64) -> S2Sample {
        let t = t.clamp(self.cond.t0, self.cond.tf);
        if t <= self.cond.tau {
            self.seg[0].eval(t)
        } else {
            self.seg[1].eval(t)
        }
    }

    /// Evaluates one segment at `t` (clamped to that segment's interval).
    pub fn eval_segment(&self, which: Segment, t: f64) -> S2Sample {
        self.seg[which.index()].eval(t)
    }
}
