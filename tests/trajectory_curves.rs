//! Tests of the De Casteljau trajectories on R³, SO(3) and S² (thesis §3.3, Appendix B) and
//! of the underlying SO(3)/S²/jet maths.
//!
//! Conditions come from `shared/thesis-data.toml` (Tables 4.1, 4.2, eq 4.1) and from a small
//! deterministic PRNG. Checked: boundary conditions (1e-9), C² continuity at τ (1e-9),
//! staying on the manifold (1e-12), exact derivatives against central differences (1e-6),
//! eq 3.61 for the angular velocity, and edge cases.

use nalgebra::{Matrix3, Vector3};
use refspread::math::jet::{Jet, JetMat3, JetVec3};
use refspread::math::{s2, so3};
use refspread::trajectory::{
    R3Conditions, R3Curve, S2Conditions, S2Curve, Segment, So3Conditions, So3Curve, TrajectoryError,
};
use std::f64::consts::PI;
use std::ops::{Add, Mul, Sub};

// ---------------------------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------------------------

/// SplitMix64: small deterministic PRNG.
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        let u = (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * u
    }
    fn vec(&mut self, lo: f64, hi: f64) -> Vector3<f64> {
        Vector3::new(
            self.uniform(lo, hi),
            self.uniform(lo, hi),
            self.uniform(lo, hi),
        )
    }
    fn unit(&mut self) -> Vector3<f64> {
        loop {
            let v = self.vec(-1.0, 1.0);
            let n = v.norm();
            if n > 0.1 && n <= 1.0 {
                return v / n;
            }
        }
    }
    /// Random rotation with angle uniform in [0, max_angle).
    fn rotation(&mut self, max_angle: f64) -> Matrix3<f64> {
        let axis = self.unit();
        so3::exp(&(axis * self.uniform(0.0, max_angle)))
    }
    /// Random tangent vector at `u` with norm below `max`.
    fn tangent(&mut self, u: &Vector3<f64>, max: f64) -> Vector3<f64> {
        let v = s2::project_tangent(u, &self.unit());
        v.normalize() * self.uniform(0.0, max)
    }
}

fn err<T>(a: &T, b: &T) -> f64
where
    T: Copy + Sub<Output = T> + Norm,
{
    (*a - *b).norm_of()
}

trait Norm {
    fn norm_of(&self) -> f64;
}
impl Norm for Vector3<f64> {
    fn norm_of(&self) -> f64 {
        self.norm()
    }
}
impl Norm for Matrix3<f64> {
    fn norm_of(&self) -> f64 {
        self.norm()
    }
}

#[track_caller]
fn assert_close<T>(a: &T, b: &T, tol: f64, what: &str)
where
    T: Copy + Sub<Output = T> + Norm + std::fmt::Debug,
{
    let e = err(a, b);
    assert!(
        e <= tol,
        "{what}: error {e:e} > {tol:e}\n  got      {a:?}\n  expected {b:?}"
    );
}

/// Tolerance for derivative checks: absolute 1e-6, relative for large magnitudes.
#[track_caller]
fn assert_deriv<T>(exact: &T, numeric: &T, what: &str)
where
    T: Copy + Sub<Output = T> + Norm + std::fmt::Debug,
{
    let tol = 1e-6 * exact.norm_of().max(1.0);
    assert_close(exact, numeric, tol, what);
}

const H1: f64 = 1e-3;
const H2: f64 = 1e-3;

/// Five-point central difference, first derivative (error O(h⁴)).
fn cd1_raw<T, F>(f: &F, t: f64, h: f64) -> T
where
    F: Fn(f64) -> T,
    T: Copy + Add<Output = T> + Sub<Output = T> + Mul<f64, Output = T>,
{
    ((f(t + h) - f(t - h)) * 8.0 - (f(t + 2.0 * h) - f(t - 2.0 * h))) * (1.0 / (12.0 * h))
}

/// Five-point central difference, second derivative (error O(h⁴)).
fn cd2_raw<T, F>(f: &F, t: f64, h: f64) -> T
where
    F: Fn(f64) -> T,
    T: Copy + Add<Output = T> + Sub<Output = T> + Mul<f64, Output = T>,
{
    ((f(t + h) + f(t - h)) * 16.0 - (f(t + 2.0 * h) + f(t - 2.0 * h)) - f(t) * 30.0)
        * (1.0 / (12.0 * h * h))
}

/// Central difference of the first derivative: five-point stencils at h and h/2 combined by
/// one Richardson step (error O(h⁶)), so strongly curved curves are also checked tightly.
fn cd1<T, F>(f: F, t: f64, h: f64) -> T
where
    F: Fn(f64) -> T,
    T: Copy + Add<Output = T> + Sub<Output = T> + Mul<f64, Output = T>,
{
    let a = cd1_raw(&f, t, h);
    let b = cd1_raw(&f, t, 0.5 * h);
    b + (b - a) * (1.0 / 15.0)
}

/// Central difference of the second derivative (as [`cd1`]).
fn cd2<T, F>(f: F, t: f64, h: f64) -> T
where
    F: Fn(f64) -> T,
    T: Copy + Add<Output = T> + Sub<Output = T> + Mul<f64, Output = T>,
{
    let a = cd2_raw(&f, t, h);
    let b = cd2_raw(&f, t, 0.5 * h);
    b + (b - a) * (1.0 / 15.0)
}

/// Interior sample times of [a, b], at least `margin` away from both ends.
fn interior_times(a: f64, b: f64, margin: f64) -> Vec<f64> {
    let lambdas = [
        0.0, 0.03, 0.1, 0.2, 0.3, 0.37, 0.5, 0.61, 0.7, 0.8, 0.9, 0.97, 1.0,
    ];
    lambdas
        .iter()
        .map(|l| (a + l * (b - a)).clamp(a + margin, b - margin))
        .collect()
}

fn dense_times(t0: f64, tf: f64, n: usize) -> impl Iterator<Item = f64> {
    (0..=n).map(move |i| t0 + (tf - t0) * i as f64 / n as f64)
}

// ---------------------------------------------------------------------------------------------
// Thesis data (shared/thesis-data.toml)
// ---------------------------------------------------------------------------------------------

fn v3(x: f64, y: f64, z: f64) -> Vector3<f64> {
    Vector3::new(x, y, z)
}

/// Table 4.1, ante-impact position of kuka1 (`sign = 1`) or kuka2 (`sign = -1`).
fn thesis_r3(sign: f64) -> R3Conditions {
    R3Conditions {
        t0: 0.0,
        tau: 1.0,
        tf: 1.33,
        p0: v3(0.0, 0.37 * sign, 0.63),
        p_tau: v3(0.0, 0.15 * sign, 0.80),
        p_f: v3(0.0, 0.04 * sign, 0.90),
        v0: Vector3::zeros(),
        v_tau: v3(0.0, -0.33 * sign, 0.30),
        v_f: v3(0.0, -0.33 * sign, 0.30),
        a_tau: Vector3::zeros(),
    }
}

/// Table 4.2, ante-impact direction of kuka1 (`sign = 1`) or kuka2 (`sign = -1`; x and z
/// components flipped).
fn thesis_s2(sign: f64) -> S2Conditions {
    S2Conditions {
        t0: 0.0,
        tau: 1.0,
        tf: 1.33,
        u0: v3(-0.49 * sign, 0.79, 0.37 * sign),
        u_tau: v3(-0.34 * sign, 0.93, 0.15 * sign),
        u_f: v3(-0.18 * sign, 0.98, 0.02 * sign),
        du0: Vector3::zeros(),
        du_tau: v3(0.47 * sign, 0.23, -0.37 * sign),
        du_f: v3(0.47 * sign, 0.23, -0.37 * sign),
    }
}

/// Eq 4.1 / 4.2: the constant ante-impact pad orientations (rows of W_R_B).
fn thesis_pad_rotation(kuka: usize) -> Matrix3<f64> {
    if kuka == 1 {
        Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0)
    } else {
        Matrix3::new(-1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0)
    }
}

fn random_times(rng: &mut Rng) -> (f64, f64, f64) {
    let t0 = rng.uniform(-1.0, 1.0);
    let tau = t0 + rng.uniform(0.3, 2.0);
    let tf = tau + rng.uniform(0.3, 2.0);
    (t0, tau, tf)
}

// ---------------------------------------------------------------------------------------------
// Generic curve checks
// ---------------------------------------------------------------------------------------------

fn check_r3(c: &R3Conditions) {
    let curve = R3Curve::new(*c).expect("valid R3 conditions");
    let tol = 1e-9;
    let s0 = curve.eval(c.t0);
    let st = curve.eval(c.tau);
    let sf = curve.eval(c.tf);
    assert_close(&s0.pos, &c.p0, tol, "p(t0)");
    assert_close(&st.pos, &c.p_tau, tol, "p(tau)");
    assert_close(&sf.pos, &c.p_f, tol, "p(tf)");
    assert_close(&s0.vel, &c.v0, tol, "v(t0)");
    assert_close(&st.vel, &c.v_tau, tol, "v(tau)");
    assert_close(&sf.vel, &c.v_f, tol, "v(tf)");
    assert_close(&st.acc, &c.a_tau, tol, "a(tau)");

    // C² at tau: both segments evaluated at tau.
    let a = curve.eval_segment(Segment::First, c.tau);
    let b = curve.eval_segment(Segment::Second, c.tau);
    assert_close(&a.pos, &b.pos, tol, "C0 at tau");
    assert_close(&a.vel, &b.vel, tol, "C1 at tau");
    assert_close(&a.acc, &b.acc, tol, "C2 at tau");
    assert_close(&b.acc, &c.a_tau, tol, "a(tau), second segment");

    let margin = 2.5 * H1.max(H2);
    for (which, lo, hi) in [
        (Segment::First, c.t0, c.tau),
        (Segment::Second, c.tau, c.tf),
    ] {
        for t in interior_times(lo, hi, margin) {
            let s = curve.eval_segment(which, t);
            let pos = |t: f64| curve.eval_segment(which, t).pos;
            assert_deriv(
                &s.vel,
                &cd1(pos, t, H1),
                "R3 velocity vs central difference",
            );
            assert_deriv(
                &s.acc,
                &cd2(pos, t, H2),
                "R3 acceleration vs central difference",
            );
        }
    }
}

fn check_so3(c: &So3Conditions) {
    let curve = So3Curve::new(*c).expect("valid SO(3) conditions");
    let tol = 1e-9;
    let s0 = curve.eval(c.t0);
    let st = curve.eval(c.tau);
    let sf = curve.eval(c.tf);
    assert_close(&s0.rot, &c.r0, tol, "R(t0)");
    assert_close(&st.rot, &c.r_tau, tol, "R(tau)");
    assert_close(&sf.rot, &c.r_f, tol, "R(tf)");
    assert_close(&s0.angvel, &c.w0, tol, "w(t0)");
    assert_close(&st.angvel, &c.w_tau, tol, "w(tau)");
    assert_close(&sf.angvel, &c.w_f, tol, "w(tf)");
    assert_close(&st.angacc, &Vector3::zeros(), tol, "dw(tau) = 0 (eq 3.49)");

    let a = curve.eval_segment(Segment::First, c.tau);
    let b = curve.eval_segment(Segment::Second, c.tau);
    assert_close(&a.rot, &b.rot, tol, "C0 at tau");
    assert_close(&a.angvel, &b.angvel, tol, "C1 at tau");
    assert_close(&a.angacc, &b.angacc, tol, "C2 at tau");

    for t in dense_times(c.t0, c.tf, 2000) {
        let r = curve.eval(t).rot;
        let e = so3::orthogonality_error(&r);
        assert!(e <= 1e-12, "R^T R - I = {e:e} at t = {t}");
        let d = (r.determinant() - 1.0).abs();
        assert!(d <= 1e-12, "det R - 1 = {d:e} at t = {t}");
    }

    let margin = 2.5 * H1.max(H2);
    for (which, lo, hi) in [
        (Segment::First, c.t0, c.tau),
        (Segment::Second, c.tau, c.tf),
    ] {
        for t in interior_times(lo, hi, margin) {
            let s = curve.eval_segment(which, t);
            let rot = |t: f64| curve.eval_segment(which, t).rot;
            let w = so3::hat(&s.angvel);
            let dw = so3::hat(&s.angacc);
            let rdot = w * s.rot;
            let rddot = (dw + w * w) * s.rot;
            let tol = 1e-6;
            let chk = |exact: &Matrix3<f64>, num: &Matrix3<f64>, what: &str| {
                let e = err(exact, num);
                let tol = tol * exact.norm().max(1.0);
                assert!(e <= tol, "{what} at t = {t}: error {e:e} > {tol:e}");
            };
            chk(&rdot, &cd1(rot, t, H1), "dR/dt vs central difference");
            chk(&rddot, &cd2(rot, t, H2), "d2R/dt2 vs central difference");
            // Eq 3.61 with a plain two-point central difference of R.
            let h = 1e-6;
            let w_cd = so3::vee(&((rot(t + h) - rot(t - h)) * (0.5 / h) * s.rot.transpose()));
            let e = err(&s.angvel, &w_cd);
            assert!(
                e <= 1e-6 * s.angvel.norm().max(1.0),
                "eq 3.61 at t = {t}: {e:e}"
            );
            let angvel = |t: f64| curve.eval_segment(which, t).angvel;
            let e = err(&s.angacc, &cd1(angvel, t, H1));
            assert!(
                e <= 1e-6 * s.angacc.norm().max(1.0),
                "dw/dt vs central difference of w at t = {t}: {e:e}"
            );
        }
    }
}

fn check_s2(c: &S2Conditions) {
    let curve = S2Curve::new(*c).expect("valid S2 conditions");
    let n = *curve.conditions(); // normalised / projected
    let tol = 1e-9;
    // The stored conditions are the inputs, normalised and projected.
    assert_close(&n.u0, &c.u0.normalize(), 1e-15, "normalised u0");
    assert!(n.u0.dot(&n.du0).abs() < 1e-15 && n.u_f.dot(&n.du_f).abs() < 1e-15);
    assert!(n.u_tau.dot(&n.du_tau).abs() < 1e-15);

    let s0 = curve.eval(n.t0);
    let st = curve.eval(n.tau);
    let sf = curve.eval(n.tf);
    assert_close(&s0.dir, &n.u0, tol, "u(t0)");
    assert_close(&st.dir, &n.u_tau, tol, "u(tau)");
    assert_close(&sf.dir, &n.u_f, tol, "u(tf)");
    assert_close(&s0.dirvel, &n.du0, tol, "du(t0)");
    assert_close(&st.dirvel, &n.du_tau, tol, "du(tau)");
    assert_close(&sf.dirvel, &n.du_f, tol, "du(tf)");
    // Zero angular acceleration of the vector at tau: u x u'' = 0, u'' = -|u'|² u.
    let centripetal = -n.u_tau * n.du_tau.norm_squared();
    assert_close(&st.diracc, &centripetal, tol, "ddu(tau) = -|du|^2 u");
    assert_close(
        &st.dir.cross(&st.diracc),
        &Vector3::zeros(),
        tol,
        "u x ddu at tau",
    );

    let a = curve.eval_segment(Segment::First, n.tau);
    let b = curve.eval_segment(Segment::Second, n.tau);
    assert_close(&a.dir, &b.dir, tol, "C0 at tau");
    assert_close(&a.dirvel, &b.dirvel, tol, "C1 at tau");
    assert_close(&a.diracc, &b.diracc, tol, "C2 at tau");

    for t in dense_times(n.t0, n.tf, 2000) {
        let s = curve.eval(t);
        let e = (s.dir.norm() - 1.0).abs();
        assert!(e <= 1e-12, "|u| - 1 = {e:e} at t = {t}");
        assert!(s.dir.dot(&s.dirvel).abs() <= 1e-9, "u . du != 0 at t = {t}");
        let e = (s.dir.dot(&s.diracc) + s.dirvel.norm_squared()).abs();
        assert!(e <= 1e-9, "u . ddu != -|du|^2 at t = {t}");
        assert!(s
            .dirvel
            .iter()
            .chain(s.diracc.iter())
            .all(|x| x.is_finite()));
    }

    let margin = 2.5 * H1.max(H2);
    for (which, lo, hi) in [
        (Segment::First, n.t0, n.tau),
        (Segment::Second, n.tau, n.tf),
    ] {
        for t in interior_times(lo, hi, margin) {
            let s = curve.eval_segment(which, t);
            let dir = |t: f64| curve.eval_segment(which, t).dir;
            assert_deriv(
                &s.dirvel,
                &cd1(dir, t, H1),
                "S2 velocity vs central difference",
            );
            assert_deriv(
                &s.diracc,
                &cd2(dir, t, H2),
                "S2 acceleration vs central difference",
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------
// math::so3 / math::s2 / math::jet
// ---------------------------------------------------------------------------------------------

#[test]
fn so3_hat_vee_exp_log_roundtrip() {
    let mut rng = Rng(1);
    for _ in 0..2000 {
        let w = rng.unit() * rng.uniform(0.0, PI - 1e-3);
        let k = so3::hat(&w);
        assert_close(&so3::vee(&k), &w, 0.0, "vee(hat(w))");
        let x = rng.vec(-1.0, 1.0);
        assert_close(&(k * x), &w.cross(&x), 1e-15, "hat(w) x = w cross x");
        let r = so3::exp(&w);
        assert!(so3::orthogonality_error(&r) < 1e-14);
        assert!((r.determinant() - 1.0).abs() < 1e-14);
        assert_close(&so3::log(&r), &w, 1e-11, "log(exp(w))");
        assert_close(&so3::exp(&so3::log(&r)), &r, 1e-13, "exp(log(R))");
    }
}

#[test]
fn so3_log_small_angles() {
    let mut rng = Rng(2);
    assert_eq!(so3::log(&Matrix3::identity()), Vector3::zeros());
    assert_eq!(so3::exp(&Vector3::zeros()), Matrix3::identity());
    for th in [1e-14, 1e-10, 1e-7, 1e-4, 1e-2, 0.0999, 0.1, 0.1001, 0.3] {
        for _ in 0..50 {
            let w = rng.unit() * th;
            let r = so3::exp(&w);
            // Compare with an independent evaluation of the Rodrigues formula.
            let k = so3::hat(&w.normalize());
            let r_ref = Matrix3::identity() + k * th.sin() + k * k * (1.0 - th.cos());
            assert_close(&r, &r_ref, 1e-15, "exp small angle");
            let l = so3::log(&r);
            assert!(
                (l - w).norm() <= 1e-15 + 1e-13 * th,
                "log small angle {th}: {:e}",
                (l - w).norm()
            );
        }
    }
}

#[test]
fn so3_log_near_pi() {
    let mut rng = Rng(3);
    for eps in [1e-1, 1e-3, 1e-6, 1e-9] {
        for _ in 0..200 {
            let w = rng.unit() * (PI - eps);
            let r = so3::exp(&w);
            let l = so3::log(&r);
            // Sign must follow the skew part: the same vector, not its antipode.
            assert!(
                (l - w).norm() < 1e-7,
                "log near pi (eps {eps}): {:e}",
                (l - w).norm()
            );
            assert_close(&so3::exp(&l), &r, 1e-13, "exp(log(R)) near pi");
        }
    }
    // Exactly pi: any of the two antipodal vectors is correct.
    for _ in 0..200 {
        let n = rng.unit();
        let r = Matrix3::identity() * -1.0 + n * n.transpose() * 2.0;
        let l = so3::log(&r);
        assert!((l.norm() - PI).abs() < 1e-12);
        assert!((l - n * PI).norm().min((l + n * PI).norm()) < 1e-7);
        assert_close(&so3::exp(&l), &r, 1e-13, "exp(log(R)) at pi");
    }
    // Axis-aligned rotations by pi.
    for i in 0..3 {
        let mut n = Vector3::zeros();
        n[i] = 1.0;
        let r = so3::exp(&(n * PI));
        assert!((so3::log(&r).abs() - n * PI).norm() < 1e-12);
    }
}

#[test]
fn so3_orthonormalize_and_interpolate() {
    let mut rng = Rng(4);
    for _ in 0..100 {
        let r = rng.rotation(PI);
        let noisy = r + Matrix3::from_fn(|_, _| rng.uniform(-1e-7, 1e-7));
        let p = so3::orthonormalize(&noisy).unwrap();
        assert!(so3::orthogonality_error(&p) < 1e-14);
        assert!((p.determinant() - 1.0).abs() < 1e-14);
        assert_close(&p, &r, 1e-6, "orthonormalize close to original");
        // Geodesic interpolation hits its end points and the midpoint.
        let b = rng.rotation(2.5);
        assert_close(&so3::interpolate(&r, &b, 0.0), &r, 1e-14, "interp(0)");
        assert_close(&so3::interpolate(&r, &b, 1.0), &b, 1e-12, "interp(1)");
        let half = so3::interpolate(&r, &b, 0.5);
        let a1 = so3::angle(&(r.transpose() * half));
        let a2 = so3::angle(&(half.transpose() * b));
        assert!((a1 - a2).abs() < 1e-12);
    }
    let refl = Matrix3::from_diagonal(&v3(1.0, 1.0, -1.0));
    let p = so3::orthonormalize(&refl).unwrap();
    assert!((p.determinant() - 1.0).abs() < 1e-14);
    let nan = Matrix3::from_element(f64::NAN);
    assert!(so3::orthonormalize(&nan).is_none());
}

#[test]
fn jet_scalar_functions_match_central_differences() {
    // f(t) = atan2(sin(t)*sqrt(2+t), cos(3t) + 2) / (1 + t^2) + acos(0.3 t) * asin(0.2 t)
    let jf = |t: Jet| {
        let y = t.sin() * (t + 2.0).sqrt();
        let x = (t * 3.0).cos() + 2.0;
        y.atan2(x) / (1.0 + t * t) + (t * 0.3).acos() * (t * 0.2).asin() - 1.0 / (t + 3.0)
            + t.poly(&[1.0, -2.0, 0.5, 0.25])
    };
    let f = |t: f64| jf(Jet::constant(t)).v;
    for t in [-1.3, -0.4, 0.0, 0.2, 0.9, 1.7] {
        let j = jf(Jet::variable(t));
        assert!((j.v - f(t)).abs() < 1e-15);
        let n1 =
            ((f(t + H1) - f(t - H1)) * 8.0 - (f(t + 2.0 * H1) - f(t - 2.0 * H1))) / (12.0 * H1);
        let n2 =
            ((f(t + H2) + f(t - H2)) * 16.0 - (f(t + 2.0 * H2) + f(t - 2.0 * H2)) - 30.0 * f(t))
                / (12.0 * H2 * H2);
        assert!((j.d1 - n1).abs() < 1e-8, "d1 at {t}: {} vs {}", j.d1, n1);
        assert!((j.d2 - n2).abs() < 1e-6, "d2 at {t}: {} vs {}", j.d2, n2);
    }
}

/// A smooth vector curve w(t) = a + b t + c t² as a jet.
fn quad_vec(a: Vector3<f64>, b: Vector3<f64>, c: Vector3<f64>, t: f64) -> JetVec3 {
    JetVec3::new(a + b * t + c * (t * t), b + c * (2.0 * t), c * 2.0)
}

#[test]
fn so3_exp_log_jets_match_central_differences() {
    let mut rng = Rng(5);
    // Curves through the origin (t = 0), small, moderate and near-pi rotation vectors.
    let mut cases: Vec<(Vector3<f64>, Vector3<f64>, Vector3<f64>)> = Vec::new();
    for _ in 0..20 {
        cases.push((Vector3::zeros(), rng.vec(-1.0, 1.0), rng.vec(-1.0, 1.0)));
        cases.push((rng.unit() * 0.05, rng.vec(-0.3, 0.3), rng.vec(-0.3, 0.3)));
        cases.push((rng.unit() * 0.1, rng.vec(-1.0, 1.0), rng.vec(-1.0, 1.0)));
        cases.push((rng.unit() * 1.5, rng.vec(-1.0, 1.0), rng.vec(-1.0, 1.0)));
        // cos θ < 0 (middle branch) and cos θ < -1/2 (symmetric-part branch of the log).
        cases.push((rng.unit() * 2.0, rng.vec(-1.0, 1.0), rng.vec(-1.0, 1.0)));
        cases.push((rng.unit() * 2.2, rng.vec(-1.0, 1.0), rng.vec(-1.0, 1.0)));
        let n = rng.unit();
        cases.push((n * 3.0, rng.tangent(&n, 0.5), rng.vec(-0.2, 0.2)));
        cases.push((n * 3.1, rng.vec(-0.1, 0.1), rng.vec(-0.1, 0.1)));
    }
    for (a, b, c) in cases {
        for t in [-0.02, 0.0, 0.013] {
            let w = quad_vec(a, b, c, t);
            let e = so3::exp_jet(&w);
            let rf = |t: f64| so3::exp(&quad_vec(a, b, c, t).v);
            assert_close(&e.v, &rf(t), 1e-14, "exp_jet value");
            assert_deriv(&e.d1, &cd1(rf, t, H1), "exp_jet d1");
            assert_deriv(&e.d2, &cd2(rf, t, H2), "exp_jet d2");

            // log along the rotation curve R(t) = exp(w(t)) recovers w(t) (|w| < pi).
            let l = so3::log_jet(&e);
            let lf = |t: f64| so3::log(&rf(t));
            assert_close(&l.v, &lf(t), 1e-9, "log_jet value");
            assert_close(&l.v, &w.v, 1e-9, "log_jet(exp_jet(w)) value");
            let tol = 1e-9;
            assert_close(&l.d1, &w.d1, tol, "log_jet(exp_jet(w)) d1");
            assert_close(&l.d2, &w.d2, tol, "log_jet(exp_jet(w)) d2");
            assert_deriv(&l.d1, &cd1(lf, t, H1), "log_jet d1");
            assert_deriv(&l.d2, &cd2(lf, t, H2), "log_jet d2");
        }
    }
    // Exactly zero with zero derivatives: everything stays finite and exact.
    let z = so3::log_jet(&JetMat3::identity());
    assert_eq!(z, JetVec3::constant(Vector3::zeros()));
    let e = so3::exp_jet(&JetVec3::constant(Vector3::zeros()));
    assert_eq!(e, JetMat3::identity());
}

#[test]
fn s2_slerp_jet_matches_central_differences() {
    let mut rng = Rng(6);
    for k in 0..200 {
        // Two unit-vector curves a(t) = exp(t wa) a0, b(t) = exp(t wb) b0.
        let a0 = rng.unit();
        let b0 = match k % 4 {
            0 => a0, // coincide at t = 0 (parallel branch)
            1 => so3::exp(&(rng.unit() * 1e-3)) * a0,
            2 => so3::exp(&(rng.unit() * 0.1)) * a0,
            _ => rng.unit(),
        };
        let wa = rng.vec(-1.0, 1.0);
        let wb = rng.vec(-1.0, 1.0);
        let lam0 = rng.uniform(0.0, 1.0);
        let dl = rng.uniform(0.5, 3.0);
        let vec_jet = |u0: Vector3<f64>, w: Vector3<f64>, t: f64| {
            let r = so3::exp_jet(&quad_vec(Vector3::zeros(), w, Vector3::zeros(), t));
            r.mul_vec(&JetVec3::constant(u0))
        };
        let f = |t: f64| {
            let a = so3::exp(&(wa * t)) * a0;
            let b = so3::exp(&(wb * t)) * b0;
            s2::slerp(&a, &b, lam0 + dl * t)
        };
        for t in [0.0, 0.004] {
            let a = vec_jet(a0, wa, t);
            let b = vec_jet(b0, wb, t);
            let p = s2::slerp_jet(&a, &b, Jet::new(lam0 + dl * t, dl, 0.0));
            assert_close(&p.v, &f(t), 1e-14, "slerp_jet value");
            assert!((p.v.norm() - 1.0).abs() < 1e-14);
            assert_deriv(&p.d1, &cd1(f, t, H1), "slerp_jet d1");
            assert_deriv(&p.d2, &cd2(f, t, H2), "slerp_jet d2");
        }
    }
    // Slerp end points, midpoint and the degenerate branches of eq 3.78.
    let a = v3(1.0, 0.0, 0.0);
    let b = v3(0.0, 1.0, 0.0);
    assert_close(&s2::slerp(&a, &b, 0.0), &a, 1e-15, "slerp(0)");
    assert_close(&s2::slerp(&a, &b, 1.0), &b, 1e-15, "slerp(1)");
    let m = v3(1.0, 1.0, 0.0).normalize();
    assert_close(&s2::slerp(&a, &b, 0.5), &m, 1e-15, "slerp(0.5)");
    assert_close(&s2::slerp(&a, &a, 0.3), &a, 1e-15, "slerp parallel");
    assert_close(
        &s2::slerp(&a, &(-a), 0.3),
        &a,
        0.0,
        "slerp antipodal -> C_i",
    );
    assert!((s2::angle(&a, &b) - PI / 2.0).abs() < 1e-15);
}

// ---------------------------------------------------------------------------------------------
// R³ curves
// ---------------------------------------------------------------------------------------------

#[test]
fn r3_thesis_table_4_1() {
    check_r3(&thesis_r3(1.0));
    check_r3(&thesis_r3(-1.0));
    // Box position of tables 4.4-4.6 with an arbitrary velocity at tau.
    check_r3(&R3Conditions {
        t0: 0.0,
        tau: 1.01,
        tf: 2.0,
        p0: v3(0.0, 0.0, 0.70),
        p_tau: v3(0.0, 0.0, 0.80),
        p_f: v3(0.0, 0.0, 1.00),
        v0: Vector3::zeros(),
        v_tau: v3(0.13, 0.0, 0.18),
        v_f: Vector3::zeros(),
        a_tau: Vector3::zeros(),
    });
}

#[test]
fn r3_control_points_follow_thesis_formulas() {
    let c = thesis_r3(1.0);
    let curve = R3Curve::new(c).unwrap();
    let (t1, t2) = (c.tau - c.t0, c.tf - c.tau);
    let p = curve.control_points(Segment::First);
    let q = curve.control_points(Segment::Second);
    let tol = 1e-15;
    assert_close(&p[0], &c.p0, tol, "C1 (3.32)");
    assert_close(&p[1], &(c.p0 + c.v0 * t1 / 4.0), tol, "C2 (3.36)");
    assert_close(&p[3], &(c.p_tau - c.v_tau * t1 / 4.0), tol, "C4 (3.37)");
    assert_close(&p[4], &c.p_tau, tol, "C5 (3.33)");
    assert_close(
        &p[2],
        &(c.a_tau * t1 * t1 / 12.0 - p[4] + p[3] * 2.0),
        tol,
        "C3 (3.40)",
    );
    assert_close(&q[0], &c.p_tau, tol, "C1* (3.34)");
    assert_close(&q[1], &(c.p_tau + c.v_tau * t2 / 4.0), tol, "C2* (3.38)");
    assert_close(&q[3], &(c.p_f - c.v_f * t2 / 4.0), tol, "C4* (3.39)");
    assert_close(&q[4], &c.p_f, tol, "C5* (3.35)");
    assert_close(
        &q[2],
        &(c.a_tau * t2 * t2 / 12.0 - q[0] + q[1] * 2.0),
        tol,
        "C3* (3.41)",
    );
    assert_eq!((curve.t0(), curve.tau(), curve.tf()), (0.0, 1.0, 1.33));
    assert_eq!(curve.conditions(), &c);
    assert_eq!(curve.segment(Segment::Second).t_start(), 1.0);
    assert_eq!(curve.segment(Segment::Second).t_end(), 1.33);
}

#[test]
fn r3_random_conditions() {
    let mut rng = Rng(7);
    for _ in 0..300 {
        let (t0, tau, tf) = random_times(&mut rng);
        check_r3(&R3Conditions {
            t0,
            tau,
            tf,
            p0: rng.vec(-1.0, 1.0),
            p_tau: rng.vec(-1.0, 1.0),
            p_f: rng.vec(-1.0, 1.0),
            v0: rng.vec(-1.0, 1.0),
            v_tau: rng.vec(-1.0, 1.0),
            v_f: rng.vec(-1.0, 1.0),
            a_tau: rng.vec(-2.0, 2.0),
        });
    }
}

// ---------------------------------------------------------------------------------------------
// SO(3) curves
// ---------------------------------------------------------------------------------------------

#[test]
fn so3_constant_orientation_eq_4_1() {
    for r in [
        thesis_pad_rotation(1),
        thesis_pad_rotation(2),
        Matrix3::identity(),
    ] {
        let c = So3Conditions {
            t0: 0.0,
            tau: 1.0,
            tf: 1.33,
            r0: r,
            r_tau: r,
            r_f: r,
            w0: Vector3::zeros(),
            w_tau: Vector3::zeros(),
            w_f: Vector3::zeros(),
        };
        check_so3(&c);
        let curve = So3Curve::new(c).unwrap();
        for t in dense_times(-0.5, 2.0, 500) {
            let s = curve.eval(t);
            assert_close(&s.rot, &r, 1e-15, "constant orientation");
            assert_close(&s.angvel, &Vector3::zeros(), 1e-15, "zero angular velocity");
            assert_close(
                &s.angacc,
                &Vector3::zeros(),
                1e-15,
                "zero angular acceleration",
            );
        }
    }
}

#[test]
fn so3_nontrivial_conditions() {
    let rx = |a: f64| so3::exp(&v3(a, 0.0, 0.0));
    let ry = |a: f64| so3::exp(&v3(0.0, a, 0.0));
    let rz = |a: f64| so3::exp(&v3(0.0, 0.0, a));
    let r1 = thesis_pad_rotation(1);
    // Pad orientation of kuka1 tilting towards the box, with a post-impact-like extension.
    let c = So3Conditions {
        t0: 0.0,
        tau: 1.0,
        tf: 1.33,
        r0: rz(0.4) * rx(-0.3) * r1,
        r_tau: r1,
        r_f: ry(0.2) * r1,
        w0: v3(0.0, 0.0, 0.0),
        w_tau: v3(0.1, 0.5, -0.2),
        w_f: v3(0.0, 0.6, 0.0),
    };
    check_so3(&c);
    // Large rotations and velocities, unequal segment lengths.
    let c = So3Conditions {
        t0: -0.5,
        tau: 0.2,
        tf: 2.2,
        r0: rz(2.0) * ry(-1.0),
        r_tau: rx(1.2) * rz(-2.5),
        r_f: ry(2.8),
        w0: v3(1.0, -2.0, 0.5),
        w_tau: v3(-1.5, 0.3, 2.0),
        w_f: v3(0.2, 0.2, -3.0),
    };
    check_so3(&c);
    // Control points recovered from the thesis formulas (3.50)-(3.59).
    let curve = So3Curve::new(c).unwrap();
    let (t1, t2) = (c.tau - c.t0, c.tf - c.tau);
    let p = curve.control_points(Segment::First);
    let q = curve.control_points(Segment::Second);
    let e = |w: Vector3<f64>, k: f64| so3::exp(&(w * k));
    let tol = 1e-14;
    assert_close(&p[0], &c.r0, tol, "C1 (3.50)");
    assert_close(&p[1], &(e(c.w0, t1 / 4.0) * c.r0), tol, "C2 (3.54)");
    assert_close(&p[3], &(e(c.w_tau, -t1 / 4.0) * c.r_tau), tol, "C4 (3.55)");
    assert_close(&p[2], &(e(c.w_tau, -t1 / 4.0) * p[3]), tol, "C3 (3.58)");
    assert_close(&p[4], &c.r_tau, tol, "C5 (3.51)");
    assert_close(&q[0], &c.r_tau, tol, "C1* (3.52)");
    assert_close(&q[1], &(e(c.w_tau, t2 / 4.0) * c.r_tau), tol, "C2* (3.56)");
    assert_close(&q[2], &(e(c.w_tau, t2 / 4.0) * q[1]), tol, "C3* (3.59)");
    assert_close(&q[3], &(e(c.w_f, -t2 / 4.0) * c.r_f), tol, "C4* (3.57)");
    assert_close(&q[4], &c.r_f, tol, "C5* (3.53)");
}

#[test]
fn so3_random_conditions() {
    let mut rng = Rng(8);
    for _ in 0..100 {
        let (t0, tau, tf) = random_times(&mut rng);
        check_so3(&So3Conditions {
            t0,
            tau,
            tf,
            r0: rng.rotation(PI),
            r_tau: rng.rotation(PI),
            r_f: rng.rotation(PI),
            w0: rng.unit() * rng.uniform(0.0, 2.0),
            w_tau: rng.unit() * rng.uniform(0.0, 2.0),
            w_f: rng.unit() * rng.uniform(0.0, 2.0),
        });
    }
}

#[test]
fn so3_rotations_near_pi_between_control_points() {
    let mut rng = Rng(9);
    for eps in [0.3, 1e-2, 1e-4, 1e-6] {
        for k in 0..10 {
            let r0 = rng.rotation(PI);
            let axis = rng.unit();
            // R_tau is rotated by (pi - eps) from R0; with small velocities C2 -> C3 is the
            // (almost) half-turn, so the logarithm runs in its near-pi branch.
            let r_tau = so3::exp(&(axis * (PI - eps))) * r0;
            let small = if k % 2 == 0 { 0.0 } else { 1e-3 };
            let c = So3Conditions {
                t0: 0.0,
                tau: 1.0,
                tf: 1.5,
                r0,
                r_tau,
                r_f: rng.rotation(PI) * r_tau,
                w0: rng.unit() * small,
                w_tau: rng.unit() * small,
                w_f: Vector3::zeros(),
            };
            let curve = So3Curve::new(c).unwrap();
            let p = curve.control_points(Segment::First);
            let ang = so3::angle(&(p[1].transpose() * p[2]));
            assert!(ang > 2.0 * PI / 3.0, "near-pi branch exercised ({ang})");
            check_so3(&c);
        }
    }
    // Control points exactly a half-turn apart (zero velocities): still a valid curve.
    let r0 = Matrix3::identity();
    let r_tau = so3::exp(&v3(0.0, 0.0, PI));
    let c = So3Conditions {
        t0: 0.0,
        tau: 1.0,
        tf: 2.0,
        r0,
        r_tau,
        r_f: r_tau,
        w0: Vector3::zeros(),
        w_tau: Vector3::zeros(),
        w_f: Vector3::zeros(),
    };
    check_so3(&c);
}

// ---------------------------------------------------------------------------------------------
// S² curves
// ---------------------------------------------------------------------------------------------

#[test]
fn s2_thesis_table_4_2() {
    check_s2(&thesis_s2(1.0));
    check_s2(&thesis_s2(-1.0));
    // The table's velocities are only approximately tangent; they are projected.
    let c = thesis_s2(1.0);
    let curve = S2Curve::new(c).unwrap();
    let n = curve.conditions();
    assert!(c.u_tau.normalize().dot(&c.du_tau).abs() > 1e-4);
    assert!(n.u_tau.dot(&n.du_tau).abs() < 1e-15);
    assert!((n.du_tau - c.du_tau).norm() < 2e-3);
}

#[test]
fn s2_thesis_post_impact_directions() {
    // Tables 4.4-4.6 style: zero velocities, u(tau) = u(tf) -> a constant second segment
    // (all control points parallel, second branch of eq 3.78).
    for sign in [1.0, -1.0] {
        let c = S2Conditions {
            t0: 0.0,
            tau: 1.01,
            tf: 2.0,
            u0: v3(-0.11 * sign, 0.98, 0.18 * sign),
            u_tau: v3(-0.34 * sign, 0.93, 0.15 * sign),
            u_f: v3(-0.34 * sign, 0.93, 0.15 * sign),
            du0: Vector3::zeros(),
            du_tau: Vector3::zeros(),
            du_f: Vector3::zeros(),
        };
        check_s2(&c);
        let curve = S2Curve::new(c).unwrap();
        let u = curve.conditions().u_f;
        for t in dense_times(1.01, 2.0, 100) {
            let s = curve.eval(t);
            assert_close(&s.dir, &u, 1e-15, "constant second segment");
            assert_close(&s.dirvel, &Vector3::zeros(), 1e-15, "zero velocity");
            assert_close(&s.diracc, &Vector3::zeros(), 1e-15, "zero acceleration");
        }
    }
}

#[test]
fn s2_random_conditions() {
    let mut rng = Rng(10);
    for _ in 0..150 {
        let (t0, tau, tf) = random_times(&mut rng);
        let u0 = rng.unit();
        let u_tau = rng.unit();
        let u_f = rng.unit();
        check_s2(&S2Conditions {
            t0,
            tau,
            tf,
            u0,
            u_tau,
            u_f,
            du0: rng.tangent(&u0, 1.5),
            du_tau: rng.tangent(&u_tau, 1.5),
            du_f: rng.tangent(&u_f, 1.5),
        });
    }
    // Un-normalised inputs with non-tangent velocities are accepted (normalised/projected).
    for _ in 0..50 {
        let (t0, tau, tf) = random_times(&mut rng);
        check_s2(&S2Conditions {
            t0,
            tau,
            tf,
            u0: rng.vec(-3.0, 3.0),
            u_tau: rng.vec(-3.0, 3.0),
            u_f: rng.vec(-3.0, 3.0),
            du0: rng.vec(-0.8, 0.8),
            du_tau: rng.vec(-0.8, 0.8),
            du_f: rng.vec(-0.8, 0.8),
        });
    }
}

#[test]
fn s2_parallel_control_points() {
    let u = v3(-0.49, 0.79, 0.37).normalize();
    // All conditions equal, zero velocities: every control point equal -> constant curve.
    let c = S2Conditions {
        t0: 0.0,
        tau: 1.0,
        tf: 1.33,
        u0: u,
        u_tau: u,
        u_f: u,
        du0: Vector3::zeros(),
        du_tau: Vector3::zeros(),
        du_f: Vector3::zeros(),
    };
    check_s2(&c);
    let curve = S2Curve::new(c).unwrap();
    for t in dense_times(0.0, 1.33, 500) {
        let s = curve.eval(t);
        assert_close(&s.dir, &u, 1e-15, "constant curve");
        assert_eq!(s.dirvel, Vector3::zeros());
        assert_eq!(s.diracc, Vector3::zeros());
    }
    // u0 = u_tau with zero initial velocity but motion at tau: C1 = C2 only.
    let mut rng = Rng(11);
    for _ in 0..30 {
        let u = rng.unit();
        let (t0, tau, tf) = random_times(&mut rng);
        check_s2(&S2Conditions {
            t0,
            tau,
            tf,
            u0: u,
            u_tau: u,
            u_f: rng.unit(),
            du0: Vector3::zeros(),
            du_tau: rng.tangent(&u, 1.0),
            du_f: Vector3::zeros(),
        });
        // Nearly parallel control points (tiny velocities): series branch of the slerp.
        check_s2(&S2Conditions {
            t0,
            tau,
            tf,
            u0: u,
            u_tau: so3::exp(&(rng.unit() * 1e-4)) * u,
            u_f: u,
            du0: rng.tangent(&u, 1e-4),
            du_tau: rng.tangent(&u, 1e-4),
            du_f: rng.tangent(&u, 1e-4),
        });
    }
}

// ---------------------------------------------------------------------------------------------
// Errors, clamping, accessors
// ---------------------------------------------------------------------------------------------

#[test]
fn invalid_inputs_are_rejected() {
    let r3 = thesis_r3(1.0);
    for (t0, tau, tf) in [
        (0.0, 0.0, 1.0),
        (0.0, -0.1, 1.0),
        (0.0, 1.0, 1.0),
        (0.0, 1.0, 0.5),
    ] {
        let e = R3Curve::new(R3Conditions { t0, tau, tf, ..r3 }).unwrap_err();
        assert!(
            matches!(e, TrajectoryError::DegenerateSegment { .. }),
            "{e}"
        );
        assert!(e.to_string().contains("degenerate segment"), "{e}");
        let so3c = So3Conditions {
            t0,
            tau,
            tf,
            r0: Matrix3::identity(),
            r_tau: Matrix3::identity(),
            r_f: Matrix3::identity(),
            w0: Vector3::zeros(),
            w_tau: Vector3::zeros(),
            w_f: Vector3::zeros(),
        };
        assert!(matches!(
            So3Curve::new(so3c),
            Err(TrajectoryError::DegenerateSegment { .. })
        ));
        let s2c = S2Conditions {
            t0,
            tau,
            tf,
            ..thesis_s2(1.0)
        };
        assert!(matches!(
            S2Curve::new(s2c),
            Err(TrajectoryError::DegenerateSegment { .. })
        ));
    }
    let e = R3Curve::new(R3Conditions {
        tau: f64::NAN,
        ..r3
    })
    .unwrap_err();
    assert_eq!(e, TrajectoryError::NonFinite { field: "tau" });
    let e = R3Curve::new(R3Conditions {
        v_tau: v3(0.0, f64::INFINITY, 0.0),
        ..r3
    })
    .unwrap_err();
    assert_eq!(e, TrajectoryError::NonFinite { field: "v_tau" });
    assert!(e.to_string().contains("v_tau"));

    let s2c = thesis_s2(1.0);
    let e = S2Curve::new(S2Conditions {
        u_f: Vector3::zeros(),
        ..s2c
    })
    .unwrap_err();
    assert_eq!(e, TrajectoryError::ZeroDirection { field: "u_f" });
    let e = S2Curve::new(S2Conditions {
        du0: v3(f64::NAN, 0.0, 0.0),
        ..s2c
    })
    .unwrap_err();
    assert_eq!(e, TrajectoryError::NonFinite { field: "du0" });
    let e = S2Curve::new(S2Conditions {
        du_f: s2::project_tangent(&s2c.u_f.normalize(), &v3(50.0, 0.0, 0.0)),
        ..s2c
    })
    .unwrap_err();
    assert!(
        matches!(e, TrajectoryError::VelocityTooLarge { field: "du_f", .. }),
        "{e}"
    );

    let so3c = So3Conditions {
        t0: 0.0,
        tau: 1.0,
        tf: 1.33,
        r0: thesis_pad_rotation(1),
        r_tau: thesis_pad_rotation(1),
        r_f: thesis_pad_rotation(1),
        w0: Vector3::zeros(),
        w_tau: Vector3::zeros(),
        w_f: Vector3::zeros(),
    };
    let e = So3Curve::new(So3Conditions {
        r_tau: Matrix3::from_diagonal(&v3(1.0, 1.0, -1.0)),
        ..so3c
    })
    .unwrap_err();
    assert!(
        matches!(e, TrajectoryError::NotARotation { field: "r_tau", .. }),
        "{e}"
    );
    let e = So3Curve::new(So3Conditions {
        r0: Matrix3::identity() * 1.01,
        ..so3c
    })
    .unwrap_err();
    assert!(
        matches!(e, TrajectoryError::NotARotation { field: "r0", .. }),
        "{e}"
    );
    let e = So3Curve::new(So3Conditions {
        w0: v3(0.0, 13.0, 0.0),
        ..so3c
    })
    .unwrap_err();
    assert!(
        matches!(e, TrajectoryError::VelocityTooLarge { field: "w0", .. }),
        "{e}"
    );
    // Slightly non-orthonormal input is accepted and orthonormalised.
    let noisy = thesis_pad_rotation(1) + Matrix3::from_element(1e-9);
    let curve = So3Curve::new(So3Conditions { r0: noisy, ..so3c }).unwrap();
    assert!(so3::orthogonality_error(&curve.conditions().r0) < 1e-14);
}

#[test]
fn eval_clamps_to_domain() {
    let r3 = R3Curve::new(thesis_r3(1.0)).unwrap();
    assert_eq!(r3.eval(-5.0), r3.eval(0.0));
    assert_eq!(r3.eval(7.0), r3.eval(1.33));
    let s2c = S2Curve::new(thesis_s2(1.0)).unwrap();
    assert_eq!(s2c.eval(-1.0), s2c.eval(0.0));
    assert_eq!(s2c.eval(3.0), s2c.eval(1.33));
    let rz = so3::exp(&v3(0.0, 0.0, 0.5));
    let so3c = So3Curve::new(So3Conditions {
        t0: 0.0,
        tau: 1.0,
        tf: 1.33,
        r0: Matrix3::identity(),
        r_tau: rz,
        r_f: rz * rz,
        w0: Vector3::zeros(),
        w_tau: v3(0.0, 0.0, 0.6),
        w_f: v3(0.0, 0.3, 0.0),
    })
    .unwrap();
    assert_eq!(so3c.eval(-1.0), so3c.eval(0.0));
    assert_eq!(so3c.eval(2.0), so3c.eval(1.33));
    // Segment evaluation clamps to the segment.
    assert_eq!(
        so3c.eval_segment(Segment::First, 1.2),
        so3c.eval_segment(Segment::First, 1.0)
    );
    assert_eq!(
        so3c.eval_segment(Segment::Second, 0.2),
        so3c.eval_segment(Segment::Second, 1.0)
    );
    assert_eq!((so3c.t0(), so3c.tau(), so3c.tf()), (0.0, 1.0, 1.33));
}
