//! The rotation group SO(3): hat/vee, exponential and logarithm maps, geodesic interpolation.
//!
//! Every map exists in a plain `f64` version and in a [`jet`](crate::math::jet) version that
//! also propagates exact first and second derivatives. Small-angle branches use Taylor series
//! in a smooth even quantity (θ² or sin²θ) so that value *and derivatives* stay exact and finite
//! down to (and at) θ = 0. The logarithm switches to the symmetric-part method near θ = π.

use crate::math::jet::{Jet, JetMat3, JetVec3};
use nalgebra::{Matrix3, Vector3};
use std::f64::consts::PI;

/// Below this θ² the exponential uses its Taylor series (θ < 0.1).
const EXP_SERIES_THETA2: f64 = 1e-2;
/// Below this sin²θ (and for cos θ > 0) the logarithm uses its Taylor series (θ < ~0.1).
const LOG_SERIES_SIN2: f64 = 1e-2;
/// Below this cos θ (θ > 2π/3) the logarithm uses the symmetric-part method.
const LOG_NEAR_PI_COS: f64 = -0.5;
/// |sin θ| below which the skew part is considered negligible for the sign choice near π.
const LOG_SIGN_EPS: f64 = 1e-12;
/// Number of Taylor terms (every series here converges like (θ²)^k / ≥ 4^k).
const SERIES_TERMS: usize = 10;

/// The skew-symmetric matrix `w^` with `w^ x = w × x`.
#[inline]
pub fn hat(w: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -w.z, w.y, w.z, 0.0, -w.x, -w.y, w.x, 0.0)
}

/// The inverse of [`hat`]; for a matrix that is not exactly skew-symmetric it returns the vee
/// of its skew-symmetric part `½(M − Mᵀ)`.
#[inline]
pub fn vee(m: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(
        0.5 * (m[(2, 1)] - m[(1, 2)]),
        0.5 * (m[(0, 2)] - m[(2, 0)]),
        0.5 * (m[(1, 0)] - m[(0, 1)]),
    )
}

/// Coefficients of `sin θ/θ = Σ (−θ²)^k/(2k+1)!` as a polynomial in θ².
const fn sinc_coeffs() -> [f64; SERIES_TERMS] {
    let mut c = [0.0; SERIES_TERMS];
    let mut k = 0;
    let mut f = 1.0; // 1/(2k+1)!
    while k < SERIES_TERMS {
        c[k] = if k % 2 == 0 { f } else { -f };
        f /= ((2 * k + 2) * (2 * k + 3)) as f64;
        k += 1;
    }
    c
}

/// Coefficients of `(1 − cos θ)/θ² = Σ (−θ²)^k/(2k+2)!` as a polynomial in θ².
const fn cosc_coeffs() -> [f64; SERIES_TERMS] {
    let mut c = [0.0; SERIES_TERMS];
    let mut k = 0;
    let mut f = 0.5; // 1/(2k+2)!
    while k < SERIES_TERMS {
        c[k] = if k % 2 == 0 { f } else { -f };
        f /= ((2 * k + 3) * (2 * k + 4)) as f64;
        k += 1;
    }
    c
}

/// Coefficients of `asin(z)/z = Σ C(2n,n) z^{2n} / (4ⁿ (2n+1))` as a polynomial in z².
const fn asinc_coeffs() -> [f64; SERIES_TERMS] {
    let mut c = [0.0; SERIES_TERMS];
    let mut n = 0;
    let mut f = 1.0;
    while n < SERIES_TERMS {
        c[n] = f;
        let a = (2 * n + 1) as f64;
        f *= a * a / (((2 * n + 2) * (2 * n + 3)) as f64);
        n += 1;
    }
    c
}

/// Taylor coefficients of `sin θ / θ` in θ².
pub(crate) const SINC: [f64; SERIES_TERMS] = sinc_coeffs();
/// Taylor coefficients of `(1 − cos θ) / θ²` in θ².
pub(crate) const COSC: [f64; SERIES_TERMS] = cosc_coeffs();
/// Taylor coefficients of `asin(z) / z` in z².
pub(crate) const ASINC: [f64; SERIES_TERMS] = asinc_coeffs();

/// Horner evaluation of `Σ c[k] x^k`.
#[inline]
pub(crate) fn horner(c: &[f64], x: f64) -> f64 {
    c.iter().rev().fold(0.0, |acc, &ck| acc * x + ck)
}

/// Exponential map `exp(w^)` (Rodrigues' formula, Taylor series for θ = |w| < 0.1).
pub fn exp(w: &Vector3<f64>) -> Matrix3<f64> {
    let th2 = w.norm_squared();
    let (a, b) = if th2 < EXP_SERIES_THETA2 {
        (horner(&SINC, th2), horner(&COSC, th2))
    } else {
        let th = th2.sqrt();
        let s = (0.5 * th).sin();
        (th.sin() / th, 2.0 * s * s / th2)
    };
    let k = hat(w);
    Matrix3::identity() + k * a + k * k * b
}

/// Logarithm map: the rotation vector `w` (|w| ≤ π) with `exp(w^) = R`.
///
/// Near θ = 0 a Taylor series of θ/sin θ in sin²θ is used; near θ = π (cos θ < −½) the axis is
/// taken from the symmetric part `½(R + Rᵀ) = cos θ I + (1 − cos θ) n nᵀ` via its largest
/// diagonal entry, with the sign of `n` chosen to agree with the skew part `sin θ n` whenever
/// that is not negligible (|sin θ| > 1e-12); at (numerically) exactly π the sign with the
/// largest-magnitude component of `n` positive is returned. `R` is assumed to be a rotation.
pub fn log(r: &Matrix3<f64>) -> Vector3<f64> {
    let c = (0.5 * (r.trace() - 1.0)).clamp(-1.0, 1.0);
    let v = vee(r); // sin θ n
    let s2 = v.norm_squared();
    if c > 0.0 && s2 < LOG_SERIES_SIN2 {
        v * horner(&ASINC, s2)
    } else if c > LOG_NEAR_PI_COS {
        let s = s2.sqrt();
        v * (s.atan2(c) / s)
    } else {
        let mut n = axis_from_symmetric(r, c);
        let mut y = n.dot(&v);
        if y < -LOG_SIGN_EPS {
            n = -n;
            y = -y;
        }
        // θ = π − atan2(y, −c) equals atan2(y, c) for y ≥ 0 and stays continuous through y = 0.
        n * (PI - y.atan2(-c))
    }
}

/// Unit rotation axis from the symmetric part of `R` (valid when 1 − cos θ is not small).
fn axis_from_symmetric(r: &Matrix3<f64>, c: f64) -> Vector3<f64> {
    let sym = (r + r.transpose()) * 0.5;
    let m = (sym - Matrix3::identity() * c) / (1.0 - c); // ≈ n nᵀ
    let k = largest_diagonal(&m);
    let nk = m[(k, k)].max(0.0).sqrt();
    let mut n = Vector3::new(m[(0, k)], m[(1, k)], m[(2, k)]) / nk;
    n[k] = nk;
    n.normalize()
}

#[inline]
fn largest_diagonal(m: &Matrix3<f64>) -> usize {
    let mut k = 0;
    for i in 1..3 {
        if m[(i, i)] > m[(k, k)] {
            k = i;
        }
    }
    k
}

/// Rotation angle θ ∈ [0, π] of `R`.
pub fn angle(r: &Matrix3<f64>) -> f64 {
    log(r).norm()
}

/// Geodesic interpolation `A exp(λ log(Aᵀ B))` (eq 3.60).
pub fn interpolate(a: &Matrix3<f64>, b: &Matrix3<f64>, lambda: f64) -> Matrix3<f64> {
    a * exp(&(log(&(a.transpose() * b)) * lambda))
}

/// The rotation matrix nearest to `m` in the Frobenius norm (polar decomposition via SVD,
/// with the determinant forced to +1). Returns `None` if `m` contains non-finite entries.
pub fn orthonormalize(m: &Matrix3<f64>) -> Option<Matrix3<f64>> {
    if !m.iter().all(|x| x.is_finite()) {
        return None;
    }
    let svd = m.svd(true, true);
    let u = svd.u?;
    let v_t = svd.v_t?;
    let mut r = u * v_t;
    if r.determinant() < 0.0 {
        let mut d = Matrix3::identity();
        d[(2, 2)] = -1.0; // singular values are sorted: flip the smallest
        r = u * d * v_t;
    }
    Some(r)
}

/// Frobenius norm of `RᵀR − I`: how far `r` is from being orthogonal.
pub fn orthogonality_error(r: &Matrix3<f64>) -> f64 {
    (r.transpose() * r - Matrix3::identity()).norm()
}

// ---------------------------------------------------------------------------------------------
// Jet versions
// ---------------------------------------------------------------------------------------------

/// [`hat`] on a vector jet.
#[inline]
pub fn hat_jet(w: &JetVec3) -> JetMat3 {
    JetMat3::new(hat(&w.v), hat(&w.d1), hat(&w.d2))
}

/// [`vee`] (of the skew-symmetric part) on a matrix jet.
#[inline]
pub fn vee_jet(m: &JetMat3) -> JetVec3 {
    JetVec3::new(vee(&m.v), vee(&m.d1), vee(&m.d2))
}

/// [`exp`] with exact first and second derivatives.
pub fn exp_jet(w: &JetVec3) -> JetMat3 {
    let th2 = w.norm_squared();
    let (a, b) = if th2.v < EXP_SERIES_THETA2 {
        (th2.poly(&SINC), th2.poly(&COSC))
    } else {
        let th = th2.sqrt();
        let s = (th * 0.5).sin();
        (th.sin() / th, (s * s * 2.0) / th2)
    };
    let k = hat_jet(w);
    JetMat3::identity() + k.scale(a) + (k * k).scale(b)
}

/// [`log`] with exact first and second derivatives (same branches as [`log`]).
///
/// Exactly at θ = π the logarithm is not differentiable; arbitrarily close to it the result
/// is exact but increasingly ill-conditioned.
pub fn log_jet(r: &JetMat3) -> JetVec3 {
    let c = (r.trace() - 1.0) * 0.5;
    let v = vee_jet(r);
    let s2 = v.norm_squared();
    if c.v > 0.0 && s2.v < LOG_SERIES_SIN2 {
        v.scale(s2.poly(&ASINC))
    } else if c.v > LOG_NEAR_PI_COS {
        let s = s2.sqrt();
        v.scale(s.atan2(c) / s)
    } else {
        // Symmetric part: (½(R + Rᵀ) − c I) / (1 − c) = n nᵀ.
        let one_minus_c = 1.0 - c;
        let m = |i: usize, j: usize| {
            let sij = (r.entry(i, j) + r.entry(j, i)) * 0.5;
            let sij = if i == j { sij - c } else { sij };
            sij / one_minus_c
        };
        let mut k = 0;
        let mut best = m(0, 0).v;
        for i in 1..3 {
            let mi = m(i, i).v;
            if mi > best {
                best = mi;
                k = i;
            }
        }
        let nk = m(k, k).sqrt();
        let comp = |i: usize| if i == k { nk } else { m(i, k) / nk };
        let mut n = JetVec3::from_jets(comp(0), comp(1), comp(2));
        let mut y = n.dot(&v);
        if y.v < -LOG_SIGN_EPS {
            n = -n;
            y = -y;
        }
        let th = (-y.atan2(-c)) + PI;
        n.scale(th)
    }
}

/// [`interpolate`] on matrix jets: `A exp(λ log(Aᵀ B))` with exact derivatives.
#[inline]
pub fn interpolate_jet(a: &JetMat3, b: &JetMat3, lambda: Jet) -> JetMat3 {
    let xi = log_jet(&(a.transpose() * *b));
    *a * exp_jet(&xi.scale(lambda))
}
