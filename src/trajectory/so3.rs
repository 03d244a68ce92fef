//! Orientation trajectories in SO(3) (thesis §3.3.3, eqs 3.43–3.61).

use crate::math::jet::{Jet, JetMat3, JetVec3};
use crate::math::so3;
use crate::trajectory::{
    check_interval, check_mat, check_scalar, check_times, check_vec, local_param, Segment,
    TrajectoryError, MAX_CONTROL_ANGLE,
};
use nalgebra::{Matrix3, Vector3};

/// Inputs whose `|RᵀR − I|` exceeds this are rejected; smaller errors are projected away.
const ROTATION_TOLERANCE: f64 = 1e-6;

/// Conditions on an orientation trajectory (eqs 3.43–3.48).
///
/// Orientations are `ᵂR_D` (desired frame w.r.t. the world frame); angular velocities are
/// world-frame, `ω^ = Ṙ Rᵀ` (eq 3.61). The angular acceleration at `τ` is zero by
/// construction (eq 3.49) and therefore not an input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct So3Conditions {
    /// Initial time `t0`.
    pub t0: f64,
    /// Joining time `τ`.
    pub tau: f64,
    /// Final time `tf`.
    pub tf: f64,
    /// `R(t0)` (eq 3.43).
    pub r0: Matrix3<f64>,
    /// `R(τ)` (eq 3.44).
    pub r_tau: Matrix3<f64>,
    /// `R(tf)` (eq 3.45).
    pub r_f: Matrix3<f64>,
    /// `ω(t0)` (eq 3.46).
    pub w0: Vector3<f64>,
    /// `ω(τ)` (eq 3.47).
    pub w_tau: Vector3<f64>,
    /// `ω(tf)` (eq 3.48).
    pub w_f: Vector3<f64>,
}

/// Orientation, world-frame angular velocity and angular acceleration at one time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct So3Sample {
    /// `R(t)`.
    pub rot: Matrix3<f64>,
    /// `ω(t)` with `ω^ = Ṙ Rᵀ` (eq 3.61).
    pub angvel: Vector3<f64>,
    /// `ω̇(t)` (`ω̇^` is the skew part of `R̈ Rᵀ`).
    pub angacc: Vector3<f64>,
}

/// One degree-4 De Casteljau segment on SO(3) with interpolation
/// `P_i(λ) = C_i exp(λ log(C_iᵀ C_{i+1}))` (eq 3.60).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct So3Segment {
    t_start: f64,
    t_end: f64,
    ctrl: [Matrix3<f64>; 5],
    /// `log(C_iᵀ C_{i+1})`, precomputed for the first recursion level.
    xi: [Vector3<f64>; 4],
}

fn check_rotation(r: &Matrix3<f64>, field: &'static str) -> Result<Matrix3<f64>, TrajectoryError> {
    check_mat(r, field)?;
    let err = so3::orthogonality_error(r);
    let det = r.determinant();
    if err > ROTATION_TOLERANCE || det <= 0.0 {
        return Err(TrajectoryError::NotARotation {
            field,
            orthogonality_error: err,
            det,
        });
    }
    so3::orthonormalize(r).ok_or(TrajectoryError::NonFinite { field })
}

const CONTROL_NAMES: [&str; 5] = ["C1", "C2", "C3", "C4", "C5"];

impl So3Segment {
    /// A segment from its time interval and control points `C1..C5` (rotation matrices;
    /// deviations from orthonormality up to 1e-6 are projected away, larger ones rejected).
    pub fn new(t_start: f64, t_end: f64, ctrl: [Matrix3<f64>; 5]) -> Result<Self, TrajectoryError> {
        check_scalar(t_start, "t_start")?;
        check_scalar(t_end, "t_end")?;
        check_interval(t_start, t_end, "segment")?;
        let mut c = ctrl;
        for (ci, name) in c.iter_mut().zip(CONTROL_NAMES) {
            *ci = check_rotation(ci, name)?;
        }
        let xi = std::array::from_fn(|i| so3::log(&(c[i].transpose() * c[i + 1])));
        Ok(So3Segment {
            t_start,
            t_end,
            ctrl: c,
            xi,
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
    pub fn control_points(&self) -> &[Matrix3<f64>; 5] {
        &self.ctrl
    }

    /// The De Casteljau recursion evaluated on jets: `R`, `Ṙ`, `R̈` exactly.
    pub fn eval_jet(&self, t: f64) -> JetMat3 {
        let (l, dl) = local_param(t, self.t_start, self.t_end);
        let lam = Jet::new(l, dl, 0.0);
        // Level 1: constant control points, precomputed logarithms.
        let mut p: [JetMat3; 4] = std::array::from_fn(|i| {
            let e = so3::exp_jet(&JetVec3::constant(self.xi[i]).scale(lam));
            let c = &self.ctrl[i];
            JetMat3::new(c * e.v, c * e.d1, c * e.d2)
        });
        // Levels 2..4.
        for n in (1..4).rev() {
            for i in 0..n {
                p[i] = so3::interpolate_jet(&p[i], &p[i + 1], lam);
            }
        }
        p[0]
    }

    /// Exact orientation, angular velocity and angular acceleration; `t` is clamped to the
    /// segment.
    pub fn eval(&self, t: f64) -> So3Sample {
        let r = self.eval_jet(t);
        let rt = r.v.transpose();
        So3Sample {
            rot: r.v,
            angvel: so3::vee(&(r.d1 * rt)),
            angacc: so3::vee(&(r.d2 * rt)),
        }
    }
}

/// A C² orientation trajectory made of two degree-4 De Casteljau segments on SO(3) joined at
/// `τ`, with zero angular acceleration at `τ` (eq 3.49).
///
/// Control points (eqs 3.50–3.59, `T1 = τ − t0`, `T2 = tf − τ`):
/// `C1 = R0`, `C2 = exp(¼T1 ω0^) C1`, `C3 = exp(−¼T1 ωτ^) C4`, `C4 = exp(−¼T1 ωτ^) C5`,
/// `C5 = Rτ`; `C1* = Rτ`, `C2* = exp(¼T2 ωτ^) C1*`, `C3* = exp(¼T2 ωτ^) C2*`,
/// `C4* = exp(−¼T2 ωf^) C5*`, `C5* = Rf`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct So3Curve {
    cond: So3Conditions,
    seg: [So3Segment; 2],
}

impl So3Curve {
    /// Builds the curve.
    ///
    /// Fails on `τ ≤ t0`, `tf ≤ τ`, non-finite inputs, matrices that are not rotations (see
    /// [`So3Segment::new`]; accepted ones are orthonormalised and stored so in
    /// [`conditions`](Self::conditions)), or velocities with `¼ T |ω| ≥ π − 1e-6` (the
    /// geodesic between the control points would then no longer reproduce `ω`).
    pub fn new(cond: So3Conditions) -> Result<Self, TrajectoryError> {
        check_times(cond.t0, cond.tau, cond.tf)?;
        let mut cond = cond;
        cond.r0 = check_rotation(&cond.r0, "r0")?;
        cond.r_tau = check_rotation(&cond.r_tau, "r_tau")?;
        cond.r_f = check_rotation(&cond.r_f, "r_f")?;
        check_vec(&cond.w0, "w0")?;
        check_vec(&cond.w_tau, "w_tau")?;
        check_vec(&cond.w_f, "w_f")?;
        let t1 = cond.tau - cond.t0;
        let t2 = cond.tf - cond.tau;
        for (w, dur, field) in [
            (&cond.w0, t1, "w0"),
            (&cond.w_tau, t1, "w_tau"),
            (&cond.w_tau, t2, "w_tau"),
            (&cond.w_f, t2, "w_f"),
        ] {
            let angle = 0.25 * dur * w.norm();
            if angle > MAX_CONTROL_ANGLE {
                return Err(TrajectoryError::VelocityTooLarge { field, angle });
            }
        }

        let c1 = cond.r0;
        let c2 = so3::exp(&(cond.w0 * (0.25 * t1))) * c1;
        let c5 = cond.r_tau;
        let back1 = so3::exp(&(cond.w_tau * (-0.25 * t1)));
        let c4 = back1 * c5;
        let c3 = back1 * c4;

        let s1 = cond.r_tau;
        let fwd2 = so3::exp(&(cond.w_tau * (0.25 * t2)));
        let s2 = fwd2 * s1;
        let s3 = fwd2 * s2;
        let s5 = cond.r_f;
        let s4 = so3::exp(&(cond.w_f * (-0.25 * t2))) * s5;

        Ok(So3Curve {
            cond,
            seg: [
                So3Segment::new(cond.t0, cond.tau, [c1, c2, c3, c4, c5])?,
                So3Segment::new(cond.tau, cond.tf, [s1, s2, s3, s4, s5])?,
            ],
        })
    }

    /// The conditions (with orthonormalised rotations).
    pub fn conditions(&self) -> &So3Conditions {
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
    pub fn segment(&self, which: Segment) -> &So3Segment {
        &self.seg[which.index()]
    }

    /// Control points `C1..C5` (first segment) or `C1*..C5*` (second segment).
    pub fn control_points(&self, which: Segment) -> &[Matrix3<f64>; 5] {
        self.seg[which.index()].control_points()
    }

    /// Exact orientation, angular velocity and angular acceleration at `t`, clamped to
    /// `[t0, tf]`.
    pub fn eval(&self, t: f64) -> So3Sample {
        let t = t.clamp(self.cond.t0, self.cond.tf);
        if t <= self.cond.tau {
            self.seg[0].eval(t)
        } else {
            self.seg[1].eval(t)
        }
    }

    /// Evaluates one segment at `t` (clamped to that segment's interval).
    pub fn eval_segment(&self, which: Segment, t: f64) -> So3Sample {
        self.seg[which.index()].eval(t)
    }
}
