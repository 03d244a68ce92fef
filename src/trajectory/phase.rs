//! A phase on a position curve: a virtual time that is a controller state and evolves with the
//! body that follows the curve instead of with the clock (time-invariant reference spreading,
//! docs/controllers/time-invariant-rs.md).
//!
//! For a curve c(σ) on [σ₀, σ₁] and the measured point x of the body that follows it,
//!
//!   ṡ = φ(x, s) = clamp(1 + k_φ ċ(s)ᵀ (x − c(s)) / (‖ċ(s)‖² + v_min²), 0, 1),
//!
//! integrated with the control period, s_{k+1} = min(σ₁, s_k + Δt φ(x_k, s_k)). The fraction
//! is the body's lead along the curve in curve time (negative: it lags): on the curve the
//! phase runs like the clock, a body that lags slows it down to a halt, and it never runs
//! ahead of the clock. Every function is a pure function of (x, s, Δt): deterministic.

use super::{R3Curve, R3Sample};
use nalgebra::Vector3;

/// A phase s on a position curve, with its rate law's gain and velocity floor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Phase {
    curve: R3Curve,
    s: f64,
    /// k_φ (s⁻¹).
    gain: f64,
    /// v_min (m/s): keeps the rate defined where the curve is at rest.
    v_min: f64,
}

impl Phase {
    /// A phase on `curve` at its start σ₀, with rate gain `gain` (k_φ, s⁻¹) and velocity floor
    /// `v_min` (m/s).
    pub fn new(curve: R3Curve, gain: f64, v_min: f64) -> Phase {
        Phase {
            s: curve.t0(),
            curve,
            gain,
            v_min,
        }
    }

    /// The phase s.
    pub fn s(&self) -> f64 {
        self.s
    }

    /// Sets the phase (clamped to [σ₀, σ₁]).
    pub fn set(&mut self, s: f64) {
        self.s = s.clamp(self.curve.t0(), self.curve.tf());
    }

    /// The curve's sample at the phase.
    pub fn sample(&self) -> R3Sample {
        self.curve.eval(self.s)
    }

    /// The body's lead along the curve at the phase, in curve time:
    /// ċ(s)ᵀ (x − c(s)) / (‖ċ(s)‖² + v_min²) (s; negative: it lags).
    pub fn lead(&self, x: &Vector3<f64>) -> f64 {
        let c = self.curve.eval(self.s);
        c.vel.dot(&(x - c.pos)) / (c.vel.norm_squared() + self.v_min * self.v_min)
    }

    /// The rate φ(x, s) ∈ [0, 1]; with an infinite gain (k_d = 0) 1 where the body leads or is
    /// on its phase, 0 where it lags.
    pub fn rate(&self, x: &Vector3<f64>) -> f64 {
        let lead = self.lead(x);
        let push = if lead == 0.0 { 0.0 } else { self.gain * lead };
        (1.0 + push).clamp(0.0, 1.0)
    }

    /// Advances the phase by Δt φ(x, s) (to at most σ₁); returns the new phase.
    pub fn step(&mut self, x: &Vector3<f64>, dt: f64) -> f64 {
        let r = self.rate(x);
        self.s = (self.s + dt * r).min(self.curve.tf());
        self.s
    }

    /// Advances the phase by Δt (rate 1, to at most σ₁); returns the new phase.
    pub fn run(&mut self, dt: f64) -> f64 {
        self.s = (self.s + dt).min(self.curve.tf());
        self.s
    }

    /// The closest point of the curve to x, as its curve time: the best of a grid over
    /// [σ₀, σ₁] in steps of at most `h`, refined by Newton's method on
    /// g(σ) = (c(σ) − x)ᵀ ċ(σ) = 0 within the grid cells either side.
    pub fn closest(&self, x: &Vector3<f64>, h: f64) -> f64 {
        let (t0, tf) = (self.curve.t0(), self.curve.tf());
        let n = ((tf - t0) / h).ceil().max(1.0) as usize;
        let grid = |k: usize| t0 + (tf - t0) * (k as f64 / n as f64);
        let d2 = |s: f64| (self.curve.eval(s).pos - x).norm_squared();
        let mut best = (0, d2(t0));
        for k in 1..=n {
            let d = d2(grid(k));
            if d < best.1 {
                best = (k, d);
            }
        }
        let lo = grid(best.0.saturating_sub(1));
        let hi = grid((best.0 + 1).min(n));
        let mut s = grid(best.0);
        for _ in 0..50 {
            let c = self.curve.eval(s);
            let e = c.pos - x;
            let g = e.dot(&c.vel);
            let dg = c.vel.norm_squared() + e.dot(&c.acc);
            if dg.is_nan() || dg <= 0.0 {
                break;
            }
            let next = (s - g / dg).clamp(lo, hi);
            let done = (next - s).abs() <= 1e-15 * (1.0 + s.abs());
            s = next;
            if done {
                break;
            }
        }
        // the refinement must not end farther than the grid's best
        if d2(s) <= best.1 {
            s
        } else {
            grid(best.0)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Phase;
    use crate::trajectory::{R3Conditions, R3Curve};
    use nalgebra::Vector3;

    const K: f64 = 200.0 / 28.3;
    const DT: f64 = 0.001;

    /// A curve like the ante-impact pad references: from rest at t = 0 to the impact velocity
    /// at τ = 1 s, on at that velocity to t_f = 1.33 s.
    fn pad_curve() -> R3Curve {
        let v = Vector3::new(0.0, -0.33, 0.30);
        R3Curve::new(R3Conditions {
            t0: 0.0,
            tau: 1.0,
            tf: 1.33,
            p0: Vector3::new(0.6, 0.45, 0.55),
            p_tau: Vector3::new(0.45, 0.2, 0.8),
            p_f: Vector3::new(0.45, 0.2, 0.8) + v * 0.33,
            v0: Vector3::zeros(),
            v_tau: v,
            v_f: v,
            a_tau: Vector3::zeros(),
        })
        .unwrap()
    }

    /// A straight line through p0 along d, at varying speed.
    fn straight(p0: Vector3<f64>, d: Vector3<f64>) -> R3Curve {
        R3Curve::new(R3Conditions {
            t0: 0.0,
            tau: 0.5,
            tf: 1.2,
            p0,
            p_tau: p0 + d * 0.3,
            p_f: p0 + d * 1.0,
            v0: d * 0.2,
            v_tau: d * 1.1,
            v_f: d * 0.9,
            a_tau: d * 0.4,
        })
        .unwrap()
    }

    #[test]
    fn on_its_reference_the_phase_runs_like_the_clock() {
        let curve = pad_curve();
        let mut p = Phase::new(curve, K, 0.05);
        let mut t = 0.0;
        for _ in 0..1330 {
            let x = curve.eval(p.s()).pos;
            assert!((p.rate(&x) - 1.0).abs() < 1e-12, "s {}", p.s());
            let s = p.s();
            p.step(&x, DT);
            t += DT;
            assert!((p.s() - (s + DT).min(1.33)).abs() < 1e-12);
        }
        assert!((p.s() - 1.33).abs() < 1e-12 && t > 1.32);
        // clamped at σ₁
        p.step(&curve.eval(1.33).pos, DT);
        assert_eq!(p.s(), 1.33);
    }

    #[test]
    fn a_body_held_back_halts_the_phase_and_the_rate_never_exceeds_one() {
        let curve = pad_curve();
        let mut p = Phase::new(curve, K, 0.05);
        let held = curve.eval(0.3).pos;
        for _ in 0..2000 {
            p.step(&held, DT);
        }
        // halted once the lag reaches 1/k_φ in curve time (to within one step's advance)
        let lag = -p.lead(&held);
        assert!(p.rate(&held) == 0.0 || lag > 1.0 / K - 1e-3, "lag {lag}");
        assert!((lag - 1.0 / K).abs() < 0.02, "lag {lag}");
        let s_halt = p.s();
        for _ in 0..1000 {
            p.step(&held, DT);
        }
        assert!(p.s() - s_halt < 1e-3, "{} {}", p.s(), s_halt);
        assert!(p.s() < 0.6);
        // a body ahead of its reference, or anywhere, never makes the phase run faster
        for s in [0.0, 0.2, 0.5, 0.9, 1.0, 1.2] {
            let mut q = Phase::new(curve, K, 0.05);
            q.set(s);
            for x in [
                curve.eval((s + 0.1).min(1.33)).pos,
                curve.eval(1.33).pos + Vector3::new(0.0, -0.5, 0.5),
                Vector3::new(3.0, -2.0, 1.0),
                held,
            ] {
                let r = q.rate(&x);
                assert!((0.0..=1.0).contains(&r), "{r}");
            }
        }
    }

    #[test]
    fn an_infinite_gain_runs_on_the_reference_and_stops_at_any_lag() {
        let curve = pad_curve();
        let mut p = Phase::new(curve, f64::INFINITY, 0.05);
        p.set(0.5);
        // on the reference the lead is zero to round-off; exactly on it the rate is 1, not NaN
        let on = curve.eval(0.5).pos;
        let lead = p.lead(&on);
        assert!(lead.abs() < 1e-12, "{lead}");
        let r = p.rate(&on);
        assert!(r == 1.0 || (lead < 0.0 && r == 0.0), "{r}");
        assert_eq!(p.rate(&curve.eval(0.4).pos), 0.0);
        assert_eq!(p.rate(&curve.eval(0.6).pos), 1.0);
        // a lead of exactly zero: the body off the curve, square to its velocity
        let c = curve.eval(0.5);
        let n = c.vel.cross(&Vector3::z());
        let side = c.pos + n * (0.01 / n.norm());
        if p.lead(&side) == 0.0 {
            assert_eq!(p.rate(&side), 1.0);
        }
        assert!(!p.rate(&side).is_nan());
    }

    #[test]
    fn closest_returns_the_curve_time_of_a_point_on_the_curve_and_projects_on_a_line() {
        let curve = pad_curve();
        let p = Phase::new(curve, K, 0.05);
        // σ₀ excluded: the curve is at rest there (any σ near it is as close)
        for k in 1..=133 {
            let sigma = k as f64 * 0.01;
            let got = p.closest(&curve.eval(sigma).pos, DT);
            assert!((got - sigma).abs() < 1e-9, "σ {sigma}: {got}");
        }
        let p0 = Vector3::new(0.1, -0.2, 0.7);
        let d = Vector3::new(0.3, -0.5, 0.2).normalize();
        let line = straight(p0, d);
        let p = Phase::new(line, K, 0.05);
        let n = d.cross(&Vector3::z()).normalize();
        for k in 1..12 {
            let sigma = k as f64 * 0.1;
            let x = line.eval(sigma).pos + n * 0.05;
            let got = p.closest(&x, DT);
            assert!((got - sigma).abs() < 1e-12, "σ {sigma}: {got}");
        }
    }
}
