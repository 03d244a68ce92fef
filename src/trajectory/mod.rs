//! Reference trajectory generation with the De Casteljau algorithm (thesis §2.6 and §3.3).
//!
//! Each curve consists of two degree-4 De Casteljau segments, on `[t0, τ]` and `[τ, tf]`,
//! whose control points are chosen so that the curve meets conditions at `t0`, `τ` and `tf`
//! and is C² at `τ`:
//! - [`r3`]: positions in R³ (eqs 3.25–3.42, Appendix B);
//! - [`so3`]: orientations in SO(3) (eqs 3.43–3.61);
//! - [`s2`]: unit direction vectors on S² (eqs 3.62–3.78).
//!
//! Within a segment `λ = (t − t_start)/(t_end − t_start)`; all derivatives are with respect to
//! `t` and are exact (R³: Bernstein form; SO(3)/S²: the recursion evaluated on
//! [`jets`](crate::math::jet)). Evaluation never allocates. `eval(t)` clamps `t` to
//! `[t0, tf]`; at `t = τ` the first segment is used (both agree there to rounding error).

pub mod phase;
pub mod r3;
pub mod reference;
pub mod s2;
pub mod so3;

pub use phase::Phase;
pub use r3::{R3Conditions, R3Curve, R3Sample, R3Segment};
pub use s2::{S2Conditions, S2Curve, S2Sample, S2Segment};
pub use so3::{So3Conditions, So3Curve, So3Sample, So3Segment};

use nalgebra::{Matrix3, Vector3};

/// Errors from constructing a trajectory.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrajectoryError {
    /// A segment with zero or negative duration (or non-finite times).
    #[error("degenerate segment {segment}: need start < end, got start = {start}, end = {end}")]
    DegenerateSegment {
        /// Which segment (`"[t0, tau]"`, `"[tau, tf]"` or `"segment"`).
        segment: &'static str,
        /// Start time.
        start: f64,
        /// End time.
        end: f64,
    },
    /// An input contains NaN or an infinity.
    #[error("non-finite input: {field}")]
    NonFinite {
        /// The offending input.
        field: &'static str,
    },
    /// A direction input is (numerically) the zero vector.
    #[error("{field} is (numerically) zero and cannot be normalised to a unit direction")]
    ZeroDirection {
        /// The offending input.
        field: &'static str,
    },
    /// An orientation input is not (close to) a rotation matrix.
    #[error(
        "{field} is not a rotation matrix (|R^T R - I| = {orthogonality_error:e}, det = {det})"
    )]
    NotARotation {
        /// The offending input.
        field: &'static str,
        /// Frobenius norm of `RᵀR − I`.
        orthogonality_error: f64,
        /// Determinant.
        det: f64,
    },
    /// A velocity so large that consecutive control points are (nearly) π apart, so the
    /// geodesic interpolation could no longer reproduce the velocity condition.
    #[error(
        "{field}: the rotation between consecutive control points, (duration/4)*|velocity| = \
         {angle} rad, must be below pi; reduce the velocity or the segment duration"
    )]
    VelocityTooLarge {
        /// The offending input.
        field: &'static str,
        /// `¼ (segment duration) |velocity|`.
        angle: f64,
    },
}

/// One of the two De Casteljau segments of a curve.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Segment {
    /// The segment on `[t0, τ]` (control points `C_i`).
    First,
    /// The segment on `[τ, tf]` (control points `C_i*`).
    Second,
}

impl Segment {
    #[inline]
    pub(crate) fn index(self) -> usize {
        match self {
            Segment::First => 0,
            Segment::Second => 1,
        }
    }
}

/// Largest admissible rotation between consecutive control points.
pub(crate) const MAX_CONTROL_ANGLE: f64 = std::f64::consts::PI - 1e-6;

/// Checks `t0 < tau < tf` (all finite).
pub(crate) fn check_times(t0: f64, tau: f64, tf: f64) -> Result<(), TrajectoryError> {
    check_scalar(t0, "t0")?;
    check_scalar(tau, "tau")?;
    check_scalar(tf, "tf")?;
    check_interval(t0, tau, "[t0, tau]")?;
    check_interval(tau, tf, "[tau, tf]")
}

pub(crate) fn check_interval(
    start: f64,
    end: f64,
    segment: &'static str,
) -> Result<(), TrajectoryError> {
    // Written positively so that NaN times are rejected too.
    if start < end && (end - start).is_finite() {
        Ok(())
    } else {
        Err(TrajectoryError::DegenerateSegment {
            segment,
            start,
            end,
        })
    }
}

pub(crate) fn check_scalar(x: f64, field: &'static str) -> Result<(), TrajectoryError> {
    if x.is_finite() {
        Ok(())
    } else {
        Err(TrajectoryError::NonFinite { field })
    }
}

pub(crate) fn check_vec(v: &Vector3<f64>, field: &'static str) -> Result<(), TrajectoryError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(TrajectoryError::NonFinite { field })
    }
}

pub(crate) fn check_mat(m: &Matrix3<f64>, field: &'static str) -> Result<(), TrajectoryError> {
    if m.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(TrajectoryError::NonFinite { field })
    }
}

/// `λ` and its time derivative for `t` clamped to `[start, end]`.
#[inline]
pub(crate) fn local_param(t: f64, start: f64, end: f64) -> (f64, f64) {
    let dur = end - start;
    let tc = t.clamp(start, end);
    (((tc - start) / dur).clamp(0.0, 1.0), 1.0 / dur)
}
