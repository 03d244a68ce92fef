//! Position trajectories in R³ (thesis §3.3.2, eqs 3.25–3.42, Appendix B).

use crate::trajectory::{
    check_interval, check_scalar, check_times, check_vec, local_param, Segment, TrajectoryError,
};
use nalgebra::Vector3;

/// Conditions on a position trajectory (eqs 3.25–3.31), all in the world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct R3Conditions {
    /// Initial time `t0`.
    pub t0: f64,
    /// (Intended impact) time `τ` joining the two segments.
    pub tau: f64,
    /// Final time `tf`.
    pub tf: f64,
    /// `p(t0)` (eq 3.25).
    pub p0: Vector3<f64>,
    /// `p(τ)` (eq 3.26).
    pub p_tau: Vector3<f64>,
    /// `p(tf)` (eq 3.27).
    pub p_f: Vector3<f64>,
    /// `ṗ(t0)` (eq 3.28).
    pub v0: Vector3<f64>,
    /// `ṗ(τ)` (eq 3.29).
    pub v_tau: Vector3<f64>,
    /// `ṗ(tf)` (eq 3.30).
    pub v_f: Vector3<f64>,
    /// `p̈(τ)` (eq 3.31).
    pub a_tau: Vector3<f64>,
}

/// Position, velocity and acceleration at one time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct R3Sample {
    /// `p(t)`.
    pub pos: Vector3<f64>,
    /// `ṗ(t)`.
    pub vel: Vector3<f64>,
    /// `p̈(t)`.
    pub acc: Vector3<f64>,
}

/// One degree-4 Bézier segment on `[t_start, t_end]` (eq 3.42 / Bernstein form B.3–B.5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct R3Segment {
    t_start: f64,
    t_end: f64,
    ctrl: [Vector3<f64>; 5],
}

impl R3Segment {
    /// A segment from its time interval and control points `C1..C5`.
    pub fn new(t_start: f64, t_end: f64, ctrl: [Vector3<f64>; 5]) -> Result<Self, TrajectoryError> {
        check_scalar(t_start, "t_start")?;
        check_scalar(t_end, "t_end")?;
        check_interval(t_start, t_end, "segment")?;
        for c in &ctrl {
            check_vec(c, "control point")?;
        }
        Ok(R3Segment {
            t_start,
            t_end,
            ctrl,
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

    /// Exact position, velocity and acceleration (eqs B.3–B.5); `t` is clamped to the segment.
    pub fn eval(&self, t: f64) -> R3Sample {
        let (l, dl) = local_param(t, self.t_start, self.t_end);
        let m = 1.0 - l;
        let c = &self.ctrl;
        let pos = c[0] * (m * m * m * m)
            + c[1] * (4.0 * l * m * m * m)
            + c[2] * (6.0 * l * l * m * m)
            + c[3] * (4.0 * l * l * l * m)
            + c[4] * (l * l * l * l);
        let d = [c[1] - c[0], c[2] - c[1], c[3] - c[2], c[4] - c[3]];
        let vel = (d[0] * (m * m * m)
            + d[1] * (3.0 * l * m * m)
            + d[2] * (3.0 * l * l * m)
            + d[3] * (l * l * l))
            * (4.0 * dl);
        let dd = [d[1] - d[0], d[2] - d[1], d[3] - d[2]];
        let acc = (dd[0] * (m * m) + dd[1] * (2.0 * l * m) + dd[2] * (l * l)) * (12.0 * dl * dl);
        R3Sample { pos, vel, acc }
    }
}

/// A C² position trajectory made of two degree-4 De Casteljau segments joined at `τ`.
///
/// Control points (eqs 3.32–3.41, with `T1 = τ − t0`, `T2 = tf − τ`):
/// `C1 = p0`, `C2 = C1 + ¼ T1 v0`, `C4 = C5 − ¼ T1 vτ`, `C5 = pτ`,
/// `C3 = (1/12) T1² aτ − C5 + 2 C4`;
/// `C1* = pτ`, `C2* = C1* + ¼ T2 vτ`, `C4* = C5* − ¼ T2 vf`, `C5* = pf`,
/// `C3* = (1/12) T2² aτ − C1* + 2 C2*`.
/// Each velocity control point uses its own segment's duration (Appendix B's generic (B.8)
/// writes `τ − t0` for a segment on `[t0, tf]`; the segment's own duration is what (B.7) needs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct R3Curve {
    cond: R3Conditions,
    seg: [R3Segment; 2],
}

impl R3Curve {
    /// Builds the curve; fails on `τ ≤ t0`, `tf ≤ τ` or non-finite inputs.
    pub fn new(cond: R3Conditions) -> Result<Self, TrajectoryError> {
        check_times(cond.t0, cond.tau, cond.tf)?;
        for (v, name) in [
            (&cond.p0, "p0"),
            (&cond.p_tau, "p_tau"),
            (&cond.p_f, "p_f"),
            (&cond.v0, "v0"),
            (&cond.v_tau, "v_tau"),
            (&cond.v_f, "v_f"),
            (&cond.a_tau, "a_tau"),
        ] {
            check_vec(v, name)?;
        }
        let t1 = cond.tau - cond.t0;
        let t2 = cond.tf - cond.tau;

        let c1 = cond.p0;
        let c2 = c1 + cond.v0 * (0.25 * t1);
        let c5 = cond.p_tau;
        let c4 = c5 - cond.v_tau * (0.25 * t1);
        let c3 = cond.a_tau * (t1 * t1 / 12.0) - c5 + c4 * 2.0;

        let s1 = cond.p_tau;
        let s2 = s1 + cond.v_tau * (0.25 * t2);
        let s5 = cond.p_f;
        let s4 = s5 - cond.v_f * (0.25 * t2);
        let s3 = cond.a_tau * (t2 * t2 / 12.0) - s1 + s2 * 2.0;

        Ok(R3Curve {
            cond,
            seg: [
                R3Segment::new(cond.t0, cond.tau, [c1, c2, c3, c4, c5])?,
                R3Segment::new(cond.tau, cond.tf, [s1, s2, s3, s4, s5])?,
            ],
        })
    }

    /// The conditions the curve was built from.
    pub fn conditions(&self) -> &R3Conditions {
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
    pub fn segment(&self, which: Segment) -> &R3Segment {
        &self.seg[which.index()]
    }

    /// Control points `C1..C5` (first segment) or `C1*..C5*` (second segment).
    pub fn control_points(&self, which: Segment) -> &[Vector3<f64>; 5] {
        self.seg[which.index()].control_points()
    }

    /// Exact position, velocity and acceleration at `t`, clamped to `[t0, tf]`.
    pub fn eval(&self, t: f64) -> R3Sample {
        let t = t.clamp(self.cond.t0, self.cond.tf);
        if t <= self.cond.tau {
            self.seg[0].eval(t)
        } else {
            self.seg[1].eval(t)
        }
    }

    /// Evaluates one segment at `t` (clamped to that segment's interval).
    pub fn eval_segment(&self, which: Segment, t: f64) -> R3Sample {
        self.seg[which.index()].eval(t)
    }
}
