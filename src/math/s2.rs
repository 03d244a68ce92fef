//! The unit sphere S²: normalisation, tangent-plane projection and spherical linear
//! interpolation (the geodesic of eq 3.78), in `f64` and [`jet`](crate::math::jet) versions.
//!
//! The slerp is written as `P(λ) = f₀ a + f₁ b` with `f₁ = sin(λθ)/sin θ`,
//! `f₀ = sin((1−λ)θ)/sin θ`, which equals `exp(λ θ (a×b)^/|a×b|) a` of eq 3.78. For small θ
//! (including θ = 0, the "parallel" branch of eq 3.78 where `P = a`) both factors are evaluated
//! as series in θ², and θ² itself as a series in `x = ½|b − a|² = 1 − cos θ`, which are smooth
//! functions of the inputs — so derivatives stay exact and finite through θ = 0.

use crate::math::jet::{Jet, JetVec3};
use crate::math::so3::{horner, SINC};
use nalgebra::Vector3;

/// Below this `x = 1 − cos θ` (θ < ~0.1) the slerp factors are evaluated by series.
const SLERP_SERIES_X: f64 = 5e-3;
/// `|a × b|` below which antipodal points are treated as the degenerate branch of eq 3.78.
const ANTIPODAL_EPS: f64 = 1e-12;
const SERIES_TERMS: usize = 10;

/// Coefficients of `θ² = acos(1 − x)² = Σ_{n≥1} 2 (2x)ⁿ / (n² C(2n, n))` in x (index = power).
const fn theta2_coeffs() -> [f64; SERIES_TERMS + 1] {
    let mut c = [0.0; SERIES_TERMS + 1];
    let mut n = 1;
    let mut f = 2.0;
    while n <= SERIES_TERMS {
        c[n] = f;
        f *= (n * n) as f64 / (((n + 1) * (2 * n + 1)) as f64);
        n += 1;
    }
    c
}
const THETA2: [f64; SERIES_TERMS + 1] = theta2_coeffs();

/// `v / |v|`, or `None` if `|v|` is zero, tiny (< 1e-12) or not finite.
pub fn normalize(v: &Vector3<f64>) -> Option<Vector3<f64>> {
    let n = v.norm();
    if n.is_finite() && n > 1e-12 {
        Some(v / n)
    } else {
        None
    }
}

/// Projection of `v` onto the tangent plane of S² at the unit vector `u`: `v − (u·v) u`.
#[inline]
pub fn project_tangent(u: &Vector3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
    v - u * u.dot(v)
}

/// Great-circle angle between two unit vectors, accurate for all angles.
#[inline]
pub fn angle(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    a.cross(b).norm().atan2(a.dot(b))
}

/// Spherical linear interpolation between unit vectors `a` and `b` (eq 3.78).
///
/// For antipodal `a`, `b` (|a × b| < 1e-12 with a·b < 0) the geodesic is undefined and `a` is
/// returned, as in the second branch of eq 3.78.
pub fn slerp(a: &Vector3<f64>, b: &Vector3<f64>, lambda: f64) -> Vector3<f64> {
    let c = a.dot(b);
    let x = 0.5 * (b - a).norm_squared();
    let mu = 1.0 - lambda;
    let (f0, f1) = if c > 0.0 && x < SLERP_SERIES_X {
        let th2 = horner(&THETA2, x);
        let s = horner(&SINC, th2);
        (
            mu * horner(&SINC, mu * mu * th2) / s,
            lambda * horner(&SINC, lambda * lambda * th2) / s,
        )
    } else {
        let sn = a.cross(b).norm();
        if sn < ANTIPODAL_EPS {
            return *a;
        }
        let th = sn.atan2(c);
        ((mu * th).sin() / sn, (lambda * th).sin() / sn)
    };
    a * f0 + b * f1
}

/// [`slerp`] on vector jets, with exact first and second derivatives.
pub fn slerp_jet(a: &JetVec3, b: &JetVec3, lambda: Jet) -> JetVec3 {
    let c = a.dot(b);
    let d = *b - *a;
    let x = d.norm_squared() * 0.5;
    let mu = 1.0 - lambda;
    let (f0, f1) = if c.v > 0.0 && x.v < SLERP_SERIES_X {
        let th2 = x.poly(&THETA2);
        let s = th2.poly(&SINC);
        (
            mu * (mu * mu * th2).poly(&SINC) / s,
            lambda * (lambda * lambda * th2).poly(&SINC) / s,
        )
    } else {
        let sn2 = a.cross(b).norm_squared();
        if sn2.v < ANTIPODAL_EPS * ANTIPODAL_EPS {
            return *a;
        }
        let sn = sn2.sqrt();
        let th = sn.atan2(c);
        ((mu * th).sin() / sn, (lambda * th).sin() / sn)
    };
    a.scale(f0) + b.scale(f1)
}
