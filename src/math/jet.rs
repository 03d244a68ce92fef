//! Second-order forward-mode differentiation ("jets").
//!
//! A [`Jet`] carries a value together with its first and second derivative with respect to
//! one scalar parameter (time, for the trajectories): it is the truncated second-order Taylor
//! expansion `f(t + s) ≈ v + d1 s + ½ d2 s²`. Arithmetic on jets applies the product, quotient
//! and chain rules exactly, so evaluating an algorithm on jets yields the exact value, first
//! and second derivative of its result (up to floating-point rounding) — no finite differences.
//!
//! [`JetVec3`] and [`JetMat3`] are the vector/matrix counterparts, stored as three fixed-size
//! nalgebra values (value, first and second derivative), so everything lives on the stack.

use nalgebra::{Matrix3, Vector3};
use std::ops::{Add, Div, Mul, Neg, Sub};

/// A scalar with exact first and second derivative with respect to one parameter.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Jet {
    /// Value `f`.
    pub v: f64,
    /// First derivative `f'`.
    pub d1: f64,
    /// Second derivative `f''`.
    pub d2: f64,
}

impl Jet {
    /// A jet from its value and derivatives.
    #[inline]
    pub const fn new(v: f64, d1: f64, d2: f64) -> Self {
        Jet { v, d1, d2 }
    }

    /// A constant (zero derivatives).
    #[inline]
    pub const fn constant(v: f64) -> Self {
        Jet {
            v,
            d1: 0.0,
            d2: 0.0,
        }
    }

    /// The independent variable itself at value `v` (`d1 = 1`, `d2 = 0`).
    #[inline]
    pub const fn variable(v: f64) -> Self {
        Jet {
            v,
            d1: 1.0,
            d2: 0.0,
        }
    }

    /// Applies a scalar function given its value `f0`, first derivative `f1` and second
    /// derivative `f2` at `self.v` (chain rule).
    #[inline]
    pub fn chain(self, f0: f64, f1: f64, f2: f64) -> Self {
        Jet {
            v: f0,
            d1: f1 * self.d1,
            d2: f1 * self.d2 + f2 * self.d1 * self.d1,
        }
    }

    /// Scales value and derivatives by a constant.
    #[inline]
    pub fn scale(self, k: f64) -> Self {
        Jet {
            v: self.v * k,
            d1: self.d1 * k,
            d2: self.d2 * k,
        }
    }

    /// `1 / self`.
    #[inline]
    pub fn recip(self) -> Self {
        let r = 1.0 / self.v;
        self.chain(r, -r * r, 2.0 * r * r * r)
    }

    /// `self²`.
    #[inline]
    pub fn square(self) -> Self {
        self * self
    }

    /// Square root. Derivatives are infinite at `v = 0`; callers must stay away from 0.
    #[inline]
    pub fn sqrt(self) -> Self {
        let s = self.v.sqrt();
        let f1 = 0.5 / s;
        self.chain(s, f1, -0.5 * f1 / self.v)
    }

    /// Sine.
    #[inline]
    pub fn sin(self) -> Self {
        let (s, c) = self.v.sin_cos();
        self.chain(s, c, -s)
    }

    /// Cosine.
    #[inline]
    pub fn cos(self) -> Self {
        let (s, c) = self.v.sin_cos();
        self.chain(c, -s, -c)
    }

    /// Arc cosine (derivatives infinite at ±1).
    #[inline]
    pub fn acos(self) -> Self {
        let q = 1.0 - self.v * self.v;
        let r = 1.0 / q.sqrt();
        self.chain(self.v.acos(), -r, -self.v * r / q)
    }

    /// Arc sine (derivatives infinite at ±1).
    #[inline]
    pub fn asin(self) -> Self {
        let q = 1.0 - self.v * self.v;
        let r = 1.0 / q.sqrt();
        self.chain(self.v.asin(), r, self.v * r / q)
    }

    /// Four-quadrant arc tangent `atan2(self, x)` (`self` is the `y` argument).
    #[inline]
    pub fn atan2(self, x: Jet) -> Self {
        let y = self;
        let den = x.v * x.v + y.v * y.v;
        let num = x.v * y.d1 - y.v * x.d1;
        let num_d = x.v * y.d2 - y.v * x.d2;
        let den_d = 2.0 * (x.v * x.d1 + y.v * y.d1);
        Jet {
            v: y.v.atan2(x.v),
            d1: num / den,
            d2: (num_d * den - num * den_d) / (den * den),
        }
    }

    /// Evaluates the polynomial `Σ coeffs[k] self^k` (Horner scheme).
    #[inline]
    pub fn poly(self, coeffs: &[f64]) -> Self {
        let mut acc = Jet::constant(0.0);
        for &c in coeffs.iter().rev() {
            acc = acc * self + c;
        }
        acc
    }
}

impl From<f64> for Jet {
    #[inline]
    fn from(v: f64) -> Self {
        Jet::constant(v)
    }
}

impl Add for Jet {
    type Output = Jet;
    #[inline]
    fn add(self, o: Jet) -> Jet {
        Jet::new(self.v + o.v, self.d1 + o.d1, self.d2 + o.d2)
    }
}

impl Sub for Jet {
    type Output = Jet;
    #[inline]
    fn sub(self, o: Jet) -> Jet {
        Jet::new(self.v - o.v, self.d1 - o.d1, self.d2 - o.d2)
    }
}

impl Mul for Jet {
    type Output = Jet;
    #[inline]
    fn mul(self, o: Jet) -> Jet {
        Jet::new(
            self.v * o.v,
            self.d1 * o.v + self.v * o.d1,
            self.d2 * o.v + 2.0 * self.d1 * o.d1 + self.v * o.d2,
        )
    }
}

impl Div for Jet {
    type Output = Jet;
    #[inline]
    fn div(self, o: Jet) -> Jet {
        let q = self.v / o.v;
        let q1 = (self.d1 - q * o.d1) / o.v;
        let q2 = (self.d2 - 2.0 * q1 * o.d1 - q * o.d2) / o.v;
        Jet::new(q, q1, q2)
    }
}

impl Neg for Jet {
    type Output = Jet;
    #[inline]
    fn neg(self) -> Jet {
        Jet::new(-self.v, -self.d1, -self.d2)
    }
}

impl Add<f64> for Jet {
    type Output = Jet;
    #[inline]
    fn add(self, o: f64) -> Jet {
        Jet::new(self.v + o, self.d1, self.d2)
    }
}

impl Sub<f64> for Jet {
    type Output = Jet;
    #[inline]
    fn sub(self, o: f64) -> Jet {
        Jet::new(self.v - o, self.d1, self.d2)
    }
}

impl Mul<f64> for Jet {
    type Output = Jet;
    #[inline]
    fn mul(self, o: f64) -> Jet {
        self.scale(o)
    }
}

impl Div<f64> for Jet {
    type Output = Jet;
    #[inline]
    fn div(self, o: f64) -> Jet {
        self.scale(1.0 / o)
    }
}

impl Add<Jet> for f64 {
    type Output = Jet;
    #[inline]
    fn add(self, o: Jet) -> Jet {
        o + self
    }
}

impl Sub<Jet> for f64 {
    type Output = Jet;
    #[inline]
    fn sub(self, o: Jet) -> Jet {
        Jet::new(self - o.v, -o.d1, -o.d2)
    }
}

impl Mul<Jet> for f64 {
    type Output = Jet;
    #[inline]
    fn mul(self, o: Jet) -> Jet {
        o.scale(self)
    }
}

impl Div<Jet> for f64 {
    type Output = Jet;
    #[inline]
    fn div(self, o: Jet) -> Jet {
        o.recip().scale(self)
    }
}

/// A 3-vector with exact first and second derivative.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JetVec3 {
    /// Value.
    pub v: Vector3<f64>,
    /// First derivative.
    pub d1: Vector3<f64>,
    /// Second derivative.
    pub d2: Vector3<f64>,
}

impl JetVec3 {
    /// A vector jet from its value and derivatives.
    #[inline]
    pub const fn new(v: Vector3<f64>, d1: Vector3<f64>, d2: Vector3<f64>) -> Self {
        JetVec3 { v, d1, d2 }
    }

    /// A constant vector.
    #[inline]
    pub fn constant(v: Vector3<f64>) -> Self {
        JetVec3::new(v, Vector3::zeros(), Vector3::zeros())
    }

    /// Builds a vector jet from three scalar jets.
    #[inline]
    pub fn from_jets(x: Jet, y: Jet, z: Jet) -> Self {
        JetVec3::new(
            Vector3::new(x.v, y.v, z.v),
            Vector3::new(x.d1, y.d1, z.d1),
            Vector3::new(x.d2, y.d2, z.d2),
        )
    }

    /// Component `i` as a scalar jet.
    #[inline]
    pub fn component(&self, i: usize) -> Jet {
        Jet::new(self.v[i], self.d1[i], self.d2[i])
    }

    /// Dot product.
    #[inline]
    pub fn dot(&self, o: &JetVec3) -> Jet {
        Jet::new(
            self.v.dot(&o.v),
            self.d1.dot(&o.v) + self.v.dot(&o.d1),
            self.d2.dot(&o.v) + 2.0 * self.d1.dot(&o.d1) + self.v.dot(&o.d2),
        )
    }

    /// Cross product.
    #[inline]
    pub fn cross(&self, o: &JetVec3) -> JetVec3 {
        JetVec3::new(
            self.v.cross(&o.v),
            self.d1.cross(&o.v) + self.v.cross(&o.d1),
            self.d2.cross(&o.v) + 2.0 * self.d1.cross(&o.d1) + self.v.cross(&o.d2),
        )
    }

    /// Squared Euclidean norm.
    #[inline]
    pub fn norm_squared(&self) -> Jet {
        self.dot(self)
    }

    /// Multiplication by a scalar jet.
    #[inline]
    pub fn scale(&self, s: Jet) -> JetVec3 {
        JetVec3::new(
            self.v * s.v,
            self.d1 * s.v + self.v * s.d1,
            self.d2 * s.v + 2.0 * s.d1 * self.d1 + self.v * s.d2,
        )
    }
}

impl Add for JetVec3 {
    type Output = JetVec3;
    #[inline]
    fn add(self, o: JetVec3) -> JetVec3 {
        JetVec3::new(self.v + o.v, self.d1 + o.d1, self.d2 + o.d2)
    }
}

impl Sub for JetVec3 {
    type Output = JetVec3;
    #[inline]
    fn sub(self, o: JetVec3) -> JetVec3 {
        JetVec3::new(self.v - o.v, self.d1 - o.d1, self.d2 - o.d2)
    }
}

impl Neg for JetVec3 {
    type Output = JetVec3;
    #[inline]
    fn neg(self) -> JetVec3 {
        JetVec3::new(-self.v, -self.d1, -self.d2)
    }
}

impl Mul<Jet> for JetVec3 {
    type Output = JetVec3;
    #[inline]
    fn mul(self, s: Jet) -> JetVec3 {
        self.scale(s)
    }
}

impl Mul<f64> for JetVec3 {
    type Output = JetVec3;
    #[inline]
    fn mul(self, s: f64) -> JetVec3 {
        JetVec3::new(self.v * s, self.d1 * s, self.d2 * s)
    }
}

/// A 3×3 matrix with exact first and second derivative.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JetMat3 {
    /// Value.
    pub v: Matrix3<f64>,
    /// First derivative.
    pub d1: Matrix3<f64>,
    /// Second derivative.
    pub d2: Matrix3<f64>,
}

impl JetMat3 {
    /// A matrix jet from its value and derivatives.
    #[inline]
    pub const fn new(v: Matrix3<f64>, d1: Matrix3<f64>, d2: Matrix3<f64>) -> Self {
        JetMat3 { v, d1, d2 }
    }

    /// A constant matrix.
    #[inline]
    pub fn constant(v: Matrix3<f64>) -> Self {
        JetMat3::new(v, Matrix3::zeros(), Matrix3::zeros())
    }

    /// The constant identity matrix.
    #[inline]
    pub fn identity() -> Self {
        JetMat3::constant(Matrix3::identity())
    }

    /// Entry `(i, j)` as a scalar jet.
    #[inline]
    pub fn entry(&self, i: usize, j: usize) -> Jet {
        Jet::new(self.v[(i, j)], self.d1[(i, j)], self.d2[(i, j)])
    }

    /// Transpose.
    #[inline]
    pub fn transpose(&self) -> JetMat3 {
        JetMat3::new(self.v.transpose(), self.d1.transpose(), self.d2.transpose())
    }

    /// Trace.
    #[inline]
    pub fn trace(&self) -> Jet {
        Jet::new(self.v.trace(), self.d1.trace(), self.d2.trace())
    }

    /// Multiplication by a scalar jet.
    #[inline]
    pub fn scale(&self, s: Jet) -> JetMat3 {
        JetMat3::new(
            self.v * s.v,
            self.d1 * s.v + self.v * s.d1,
            self.d2 * s.v + self.d1 * (2.0 * s.d1) + self.v * s.d2,
        )
    }

    /// Matrix–vector product.
    #[inline]
    pub fn mul_vec(&self, x: &JetVec3) -> JetVec3 {
        JetVec3::new(
            self.v * x.v,
            self.d1 * x.v + self.v * x.d1,
            self.d2 * x.v + self.d1 * x.d1 * 2.0 + self.v * x.d2,
        )
    }
}

impl Add for JetMat3 {
    type Output = JetMat3;
    #[inline]
    fn add(self, o: JetMat3) -> JetMat3 {
        JetMat3::new(self.v + o.v, self.d1 + o.d1, self.d2 + o.d2)
    }
}

impl Sub for JetMat3 {
    type Output = JetMat3;
    #[inline]
    fn sub(self, o: JetMat3) -> JetMat3 {
        JetMat3::new(self.v - o.v, self.d1 - o.d1, self.d2 - o.d2)
    }
}

impl Mul for JetMat3 {
    type Output = JetMat3;
    #[inline]
    fn mul(self, o: JetMat3) -> JetMat3 {
        JetMat3::new(
            self.v * o.v,
            self.d1 * o.v + self.v * o.d1,
            self.d2 * o.v + self.d1 * o.d1 * 2.0 + self.v * o.d2,
        )
    }
}

impl Mul<JetVec3> for JetMat3 {
    type Output = JetVec3;
    #[inline]
    fn mul(self, x: JetVec3) -> JetVec3 {
        self.mul_vec(&x)
    }
}

impl Mul<Jet> for JetMat3 {
    type Output = JetMat3;
    #[inline]
    fn mul(self, s: Jet) -> JetMat3 {
        self.scale(s)
    }
}
