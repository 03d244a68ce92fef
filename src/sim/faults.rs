//! Faults of a real robot on the plant/controller boundary (scenario sections `[sensors]` and
//! `[actuators]`): encoder noise, quantisation and delay, contact-report noise and dropouts and
//! motion-capture noise on the plant → controller path; torque delay, bias, noise and rate limit
//! on the controller → plant path. They act only on what crosses the boundary: the plant
//! simulates the true state with the torques it receives, the controller's model stays exact,
//! and the run's observers (metrics, trace, outcome) see the true state.
//!
//! Random numbers: one xoshiro stream per fault, seeded from `mix(mix(seed, FAULT_DOMAIN), k)`
//! with `seed` the run's fault seed (a sweep passes the perturbation seed, so the variants of a
//! seed index see the same noise: common random numbers) and `k` the fault's [`Stream`]. Every
//! active stream draws the same count per step whatever the state, so enabling one fault never
//! changes another's draws, and results do not depend on the thread count.

use crate::interface::{PadContact, SensorReading, TorqueCommand};
use crate::math::so3;
use crate::model::{VecJ, NJ};
use crate::rng::{mix, Rng};
use crate::scenario::{Actuators, Sensors};
use nalgebra::Vector3;
use std::borrow::Cow;
use std::collections::VecDeque;

/// Domain constant of the fault streams.
pub const FAULT_DOMAIN: u64 = 0x6661_756c_745f_7273; // "fault_rs"

/// The random stream of each fault (its index `k` in the seed).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u64)]
pub enum Stream {
    JointPosition = 1,
    JointVelocity = 2,
    ContactForce = 3,
    ContactDropout = 4,
    BoxPosition = 5,
    BoxOrientation = 6,
    TorqueNoise = 7,
    TorqueBias = 8,
}

fn stream(seed: u64, s: Stream) -> Rng {
    Rng::new(mix(mix(seed, FAULT_DOMAIN), s as u64))
}

/// The per-step noise streams, one per fault (the torque bias is drawn once, in
/// [`Faults::new`]).
#[derive(Clone)]
struct Streams {
    joint_position: Rng,
    joint_velocity: Rng,
    contact_force: Rng,
    contact_dropout: Rng,
    box_position: Rng,
    box_orientation: Rng,
    torque_noise: Rng,
}

impl Streams {
    fn new(seed: u64) -> Streams {
        Streams {
            joint_position: stream(seed, Stream::JointPosition),
            joint_velocity: stream(seed, Stream::JointVelocity),
            contact_force: stream(seed, Stream::ContactForce),
            contact_dropout: stream(seed, Stream::ContactDropout),
            box_position: stream(seed, Stream::BoxPosition),
            box_orientation: stream(seed, Stream::BoxOrientation),
            torque_noise: stream(seed, Stream::TorqueNoise),
        }
    }
}

/// The fault channel of one run: the state of both paths (delay lines, streams, bias, the last
/// applied torque).
#[derive(Clone)]
pub struct Faults {
    sensors: Sensors,
    actuators: Actuators,
    /// Joint torque limits (motor saturation of the applied torque).
    max_tau: [[f64; NJ]; 2],
    dt: f64,
    streams: Streams,
    readings: VecDeque<SensorReading>,
    commands: VecDeque<TorqueCommand>,
    bias: [VecJ; 2],
    last_applied: Option<[VecJ; 2]>,
    sensing: bool,
    actuating: bool,
}

impl Faults {
    /// A perfect boundary: readings and commands pass unchanged (no torque limit).
    pub fn none() -> Faults {
        Faults::new(
            &Sensors::default(),
            &Actuators::default(),
            [[f64::INFINITY; NJ]; 2],
            1e-3,
            0,
        )
    }

    pub fn new(
        sensors: &Sensors,
        actuators: &Actuators,
        max_tau: [[f64; NJ]; 2],
        dt: f64,
        seed: u64,
    ) -> Faults {
        let mut bias_rng = stream(seed, Stream::TorqueBias);
        let f = actuators.torque_bias_fraction;
        let bias =
            [0, 1].map(|a| VecJ::from_fn(|j, _| f * max_tau[a][j] * bias_rng.symmetric(1.0)));
        Faults {
            sensors: sensors.clone(),
            actuators: actuators.clone(),
            max_tau,
            dt,
            streams: Streams::new(seed),
            readings: VecDeque::new(),
            commands: VecDeque::new(),
            bias,
            last_applied: None,
            sensing: sensors.any(),
            actuating: actuators.any(),
        }
    }

    /// Whether any fault is set (false: [`Faults::sense`] is the identity, and so is
    /// [`Faults::actuate`] for commands within the torque limits).
    pub fn active(&self) -> bool {
        self.sensing || self.actuating
    }

    /// What the controller reads at this step, from the true reading (borrowed unchanged
    /// without sensor faults: no copy per step).
    pub fn sense<'a>(&mut self, truth: &'a SensorReading) -> Cow<'a, SensorReading> {
        if !self.sensing {
            return Cow::Borrowed(truth);
        }
        let s = &self.sensors;
        let mut r = delayed(&mut self.readings, *truth, s.delay_steps as usize);
        r.t = truth.t;
        let st = &mut self.streams;
        let res = s.joint_resolution_deg.to_radians();
        for a in 0..2 {
            for j in 0..NJ {
                if s.joint_position_noise_deg > 0.0 {
                    r.q[a][j] +=
                        s.joint_position_noise_deg.to_radians() * st.joint_position.normal();
                }
                if res > 0.0 {
                    r.q[a][j] = res * (r.q[a][j] / res).round();
                }
                if s.joint_velocity_noise > 0.0 {
                    r.dq[a][j] += s.joint_velocity_noise * st.joint_velocity.normal();
                }
            }
        }
        for pad in &mut r.pads {
            if s.contact_dropout > 0.0 && st.contact_dropout.uniform() < s.contact_dropout {
                *pad = PadContact::default();
            }
            if s.contact_force_noise > 0.0 {
                noisy_contact(pad, s.contact_force_noise, &mut st.contact_force);
            }
        }
        if s.box_position_noise > 0.0 {
            r.box_pose.p += s.box_position_noise * normal3(&mut st.box_position);
        }
        if s.box_orientation_noise_deg > 0.0 {
            let w = s.box_orientation_noise_deg.to_radians() * normal3(&mut st.box_orientation);
            r.box_pose.r = so3::exp(&w) * r.box_pose.r;
        }
        Cow::Owned(r)
    }

    /// What the plant receives at this step, from the controller's command: without actuator
    /// faults the command saturated at the joint torque limits (the motors'; a command within
    /// them passes unchanged).
    pub fn actuate(&mut self, cmd: &TorqueCommand) -> TorqueCommand {
        if !self.actuating {
            let mut out = *cmd;
            for (tau, max) in out.tau.iter_mut().zip(&self.max_tau) {
                for (t, m) in tau.iter_mut().zip(max) {
                    *t = t.clamp(-m, *m);
                }
            }
            return out;
        }
        let act = &self.actuators;
        let mut out = delayed(&mut self.commands, *cmd, act.torque_delay_steps as usize);
        let step = act.torque_rate_limit * self.dt;
        let noise = &mut self.streams.torque_noise;
        for a in 0..2 {
            for j in 0..NJ {
                let mut tau = out.tau[a][j] + self.bias[a][j];
                if act.torque_noise > 0.0 {
                    tau += act.torque_noise * noise.normal();
                }
                if let (true, Some(last)) = (step > 0.0, &self.last_applied) {
                    let l = last[a][j];
                    tau = tau.clamp(l - step, l + step);
                }
                let m = self.max_tau[a][j];
                out.tau[a][j] = tau.clamp(-m, m);
            }
        }
        self.last_applied = Some(out.tau);
        out
    }
}

/// Pushes `now` into a delay line of `delay` steps and returns the value `delay` steps old (the
/// oldest one while the line fills).
fn delayed<T: Copy>(line: &mut VecDeque<T>, now: T, delay: usize) -> T {
    line.push_back(now);
    while line.len() > delay + 1 {
        line.pop_front();
    }
    line[0]
}

fn normal3(rng: &mut Rng) -> Vector3<f64> {
    let x = rng.normal();
    let y = rng.normal();
    let z = rng.normal();
    Vector3::new(x, y, z)
}

/// Noise of σ on a pad's reported normal and tangential force magnitudes (kept ≥ 0) and on its
/// world force; the points' normal forces scale with the normal force. Always 5 draws.
fn noisy_contact(pad: &mut PadContact, sigma: f64, rng: &mut Rng) {
    let dn = sigma * rng.normal();
    let dt = sigma * rng.normal();
    let dw = sigma * normal3(rng);
    let n0 = pad.normal_force;
    let n1 = (n0 + dn).max(0.0);
    if n0 > 0.0 {
        let k = n1 / n0;
        for f in pad.point_normal_forces.iter_mut() {
            *f *= k;
        }
    }
    pad.normal_force = n1;
    pad.tangential_force = (pad.tangential_force + dt).max(0.0);
    pad.force_world += dw;
}

#[cfg(test)]
mod tests {
    use super::*;

    const LIM: [[f64; NJ]; 2] = [[176.0, 176.0, 100.0, 100.0, 100.0, 38.0, 38.0]; 2];

    fn reading(k: usize) -> SensorReading {
        let mut r = SensorReading {
            t: k as f64 * 1e-3,
            ..SensorReading::default()
        };
        for a in 0..2 {
            r.q[a] = VecJ::from_element(0.1 * k as f64 + a as f64);
            r.dq[a] = VecJ::from_element(-0.01 * k as f64);
            r.pads[a].normal_force = 20.0;
            r.pads[a].n_points = 2;
            r.pads[a].point_normal_forces[0] = 12.0;
            r.pads[a].point_normal_forces[1] = 8.0;
        }
        r
    }

    fn command(k: usize) -> TorqueCommand {
        let mut c = TorqueCommand::default();
        for a in 0..2 {
            c.tau[a] = VecJ::from_element(k as f64);
        }
        c
    }

    #[test]
    fn a_perfect_boundary_passes_readings_and_commands_unchanged() {
        let mut f = Faults::none();
        assert!(!f.active());
        for k in 0..5 {
            let r = reading(k);
            let s = f.sense(&r);
            assert_eq!((s.t, s.q, s.dq), (r.t, r.q, r.dq));
            assert_eq!(f.actuate(&command(k)).tau, command(k).tau);
        }
    }

    /// Without actuator faults the plant still gets the command saturated at the motors'
    /// limits (a weakened arm, `setup.torque_limit_scale`, is weak on the plant side too).
    #[test]
    fn the_motors_saturate_without_actuator_faults() {
        let max = [[10.0; NJ], [5.0; NJ]];
        let mut f = Faults::new(&Sensors::default(), &Actuators::default(), max, 1e-3, 0);
        assert!(!f.active());
        let within = command(3);
        assert_eq!(f.actuate(&within).tau, within.tau);
        let beyond = TorqueCommand {
            tau: [VecJ::from_element(-40.0), VecJ::from_element(7.0)],
        };
        let out = f.actuate(&beyond);
        assert_eq!(out.tau[0], VecJ::from_element(-10.0));
        assert_eq!(out.tau[1], VecJ::from_element(5.0));
    }

    #[test]
    fn delays_give_the_value_that_many_steps_old_with_the_current_clock() {
        let sensors = Sensors {
            delay_steps: 3.0,
            ..Sensors::default()
        };
        let act = Actuators {
            torque_delay_steps: 2.0,
            ..Actuators::default()
        };
        let mut f = Faults::new(&sensors, &act, LIM, 1e-3, 7);
        for k in 0..10 {
            let s = f.sense(&reading(k)).into_owned();
            assert_eq!(s.t, reading(k).t);
            assert_eq!(s.q, reading(k.saturating_sub(3)).q);
            assert_eq!(f.actuate(&command(k)).tau, command(k.saturating_sub(2)).tau);
        }
    }

    #[test]
    fn quantisation_dropout_and_contact_noise() {
        let sensors = Sensors {
            joint_resolution_deg: 0.01,
            contact_dropout: 1.0,
            ..Sensors::default()
        };
        let mut f = Faults::new(&sensors, &Actuators::default(), LIM, 1e-3, 1);
        let s = f.sense(&reading(3)).into_owned();
        let res = 0.01f64.to_radians();
        for a in 0..2 {
            for j in 0..NJ {
                let steps = s.q[a][j] / res;
                assert!((steps - steps.round()).abs() < 1e-9);
                assert!((s.q[a][j] - reading(3).q[a][j]).abs() <= 0.5 * res + 1e-12);
            }
            assert_eq!(s.pads[a].n_points, 0, "a lost report shows no contact");
        }
        let sensors = Sensors {
            contact_force_noise: 2.0,
            ..Sensors::default()
        };
        let mut f = Faults::new(&sensors, &Actuators::default(), LIM, 1e-3, 1);
        let s = f.sense(&reading(3)).into_owned();
        for p in &s.pads {
            assert!(p.normal_force >= 0.0 && p.normal_force != 20.0);
            // the points keep their share of the (noisy) normal force
            let sum = p.point_normal_forces[0] + p.point_normal_forces[1];
            assert!((sum - p.normal_force).abs() < 1e-12);
        }
    }

    /// Each fault has its own stream: enabling another fault leaves a fault's draws unchanged,
    /// and the same seed gives the same draws.
    #[test]
    fn streams_are_independent_per_fault_and_seeded() {
        let joints = Sensors {
            joint_position_noise_deg: 0.1,
            ..Sensors::default()
        };
        let both = Sensors {
            contact_force_noise: 1.0,
            box_position_noise: 0.001,
            ..joints.clone()
        };
        let noisy = Actuators {
            torque_noise: 1.0,
            ..Actuators::default()
        };
        let mut a = Faults::new(&joints, &Actuators::default(), LIM, 1e-3, 42);
        let mut b = Faults::new(&both, &noisy, LIM, 1e-3, 42);
        let mut c = Faults::new(&joints, &Actuators::default(), LIM, 1e-3, 43);
        let mut differs = false;
        for k in 0..20 {
            let r = reading(k);
            let (sa, sb, sc) = (a.sense(&r), b.sense(&r), c.sense(&r));
            b.actuate(&command(k));
            assert_eq!(sa.q, sb.q, "step {k}");
            differs |= sa.q != sc.q;
        }
        assert!(differs, "another seed, other draws");
    }

    #[test]
    fn bias_rate_limit_and_saturation_act_on_the_applied_torque() {
        let act = Actuators {
            torque_bias_fraction: 0.1,
            torque_rate_limit: 1000.0,
            ..Actuators::default()
        };
        let mut f = Faults::new(&Sensors::default(), &act, LIM, 1e-3, 5);
        let first = f.actuate(&command(0)).tau;
        for a in 0..2 {
            for j in 0..NJ {
                assert!(first[a][j].abs() <= 0.1 * LIM[a][j] && first[a][j] != 0.0);
            }
        }
        // a step of 500 N m: the applied torque moves 1 N m per step, then saturates
        let mut big = TorqueCommand::default();
        big.tau[0] = VecJ::from_element(500.0);
        let mut last = first;
        for _ in 0..300 {
            let now = f.actuate(&big).tau;
            for j in 0..NJ {
                assert!((now[0][j] - last[0][j]).abs() <= 1.0 + 1e-12);
                assert!(now[0][j] <= LIM[0][j]);
            }
            last = now;
        }
        assert_eq!(last[0][6], 38.0);
    }
}
