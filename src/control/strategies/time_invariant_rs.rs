//! `time-invariant-rs`: time-invariant reference spreading (van Steen, van de Wouw, Saccon,
//! arXiv 2206.04852, arXiv 2411.09870; docs/controllers/time-invariant-rs.md).
//!
//! The references are indexed by phases, states of the controller, instead of the clock:
//! - ante-impact mode: every task of arm a (pad position, orientation, link-4 direction) takes
//!   its extended ante-impact reference at the arm's phase s_a on its pad-position curve,
//!   ṡ_a = clamp(1 + k_φ ċ_a(s_a)ᵀ(p_a − c_a(s_a))/(‖ċ_a(s_a)‖² + v_min²), 0, 1)
//!   ([`Phase`]), with the thesis's PD laws (eqs 3.8, 3.15/A.13, 3.20);
//! - interim mode (first detected impact t₁ until full surface contact on both pads, or the
//!   timeout): the phases run with the clock from their value at the impact,
//!   σ_a = s_a(t₁⁻) + (t − t₁), position feedback only (`Feedback::PositionOnly`);
//! - post-impact mode: the box tasks and the link-4 directions take the calibrated post-impact
//!   reference at the box phase s_b, initialised at the closest point of the sensed box
//!   position on the post-impact box-position curve and run by the same rate law on the sensed
//!   box position; pads outside I_C keep their ante-impact reference at σ_a.

use super::ControllerStrategy;
use crate::control::modes::StepTiming;
use crate::control::qp::QpReport;
use crate::control::{Controller, Feedback};
use crate::interface::{SensorReading, TorqueCommand};
use crate::trajectory::reference::PostSample;
use crate::trajectory::Phase;

/// The phase rate gain k_φ = k_p/k_d (s⁻¹) of the run's pad-position task (table 4.3's gains
/// give 200/28.3 = 7.07 s⁻¹): a phase lags its reference by the position error over the
/// task's velocity response. Infinite for k_d = 0 (the phase then waits for any lag).
pub fn phase_rate_gain(gains: &crate::control::tasks::TaskGains) -> f64 {
    if gains.kd > 0.0 {
        gains.kp / gains.kd
    } else {
        f64::INFINITY
    }
}
/// The rate law's velocity floor v_min (m/s).
pub const V_MIN: f64 = 0.05;

/// How the arms' phases evolve in the ante-impact mode.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PhaseLaw {
    /// The rate law of [`Phase::step`]: a virtual time that waits for a pad that lags (the
    /// controller's).
    #[default]
    VirtualTime,
    /// The closest point of the pad's measured position on its path ([`Phase::closest`]), a
    /// purely state-dependent phase (an ablation).
    ClosestPoint,
}

/// The controller's state: the arms' phases, the impact time and phases the interim signal
/// runs from, and the box phase.
#[derive(Clone, Debug)]
pub struct TimeInvariantRs {
    /// k_φ (s⁻¹); `None`: [`phase_rate_gain`] of the run's position-task gains.
    pub phase_rate_gain: Option<f64>,
    /// v_min (m/s).
    pub v_min: f64,
    /// How the arms' phases evolve in the ante-impact mode.
    pub phase_law: PhaseLaw,
    /// The arms' phases on their ante-impact pad-position curves (built at the first step).
    arms: Option<[Phase; 2]>,
    /// The first detected impact t₁ and the arms' phases then, s_a(t₁⁻).
    impact: Option<(f64, [f64; 2])>,
    /// The box phase on the post-impact box-position curve (from the post-impact entry).
    box_phase: Option<Phase>,
}

impl Default for TimeInvariantRs {
    fn default() -> Self {
        TimeInvariantRs {
            phase_rate_gain: None,
            v_min: V_MIN,
            phase_law: PhaseLaw::VirtualTime,
            arms: None,
            impact: None,
            box_phase: None,
        }
    }
}

/// The registry row's constructor.
pub fn build() -> Box<dyn ControllerStrategy> {
    Box::new(TimeInvariantRs::default())
}

impl TimeInvariantRs {
    /// The controller with the ante-impact phases evolving by `law` (the rest at its
    /// defaults).
    pub fn with_phase_law(law: PhaseLaw) -> TimeInvariantRs {
        TimeInvariantRs {
            phase_law: law,
            ..TimeInvariantRs::default()
        }
    }

    /// The arms' phases (s_a of the ante-impact mode; σ_a from the first impact on).
    pub fn phases(&self) -> Option<[f64; 2]> {
        self.arms.map(|p| p.map(|x| x.s()))
    }

    /// The box phase (post-impact mode).
    pub fn box_phase(&self) -> Option<f64> {
        self.box_phase.map(|p| p.s())
    }

    /// k_φ: the set one, else k_p/k_d of the run's position task (the arms' pad positions and,
    /// after the impact, the box position).
    fn rate_gain(&self, ctl: &Controller) -> f64 {
        self.phase_rate_gain
            .unwrap_or_else(|| phase_rate_gain(&ctl.settings().gains.position))
    }

    fn arms(&mut self, ctl: &Controller) -> &mut [Phase; 2] {
        let (k, v) = (self.rate_gain(ctl), self.v_min);
        let refs = ctl.references();
        self.arms
            .get_or_insert_with(|| [0, 1].map(|a| Phase::new(refs.ante[a].pos, k, v)))
    }

    /// The interim signal's times σ_a = s_a(t₁⁻) + (t − t₁), from the first call on (t₁: the
    /// first call's t).
    fn interim_times(&mut self, ctl: &Controller, t: f64) -> [f64; 2] {
        let s1 = match self.impact {
            Some((_, s1)) => s1,
            None => {
                let s1 = self.arms(ctl).map(|p| p.s());
                self.impact = Some((t, s1));
                s1
            }
        };
        let t1 = self.impact.map_or(t, |(t1, _)| t1);
        let arms = self.arms(ctl);
        for a in 0..2 {
            arms[a].set(s1[a] + (t - t1));
        }
        arms.map(|p| p.s())
    }
}

impl ControllerStrategy for TimeInvariantRs {
    /// The ante-impact QP (eq 3.79) on the measured state, each arm's references at its phase;
    /// then the phases advance on the measured pad positions.
    fn ante_step(
        &mut self,
        ctl: &mut Controller,
        s: &SensorReading,
        timing: &mut StepTiming,
    ) -> (TorqueCommand, QpReport) {
        let times = self.arms(ctl).map(|p| p.s());
        let out = ctl.ante_on_measured_at(s, times, Feedback::Pd, timing);
        let dt = ctl.settings().timing.control_period;
        let pads = [0, 1].map(|a| ctl.telemetry()[a].pos);
        let law = self.phase_law;
        let arms = self.arms(ctl);
        for (phase, pad) in arms.iter_mut().zip(&pads) {
            match law {
                PhaseLaw::VirtualTime => {
                    phase.step(pad, dt);
                }
                PhaseLaw::ClosestPoint => {
                    let s = phase.closest(pad, dt);
                    phase.set(s);
                }
            }
        }
        out
    }

    /// The interim mode: the ante-impact QP on the measured state with position feedback only,
    /// each arm's references at σ_a = s_a(t₁⁻) + (t − t₁).
    fn intermediate_step(
        &mut self,
        ctl: &mut Controller,
        s: &SensorReading,
        timing: &mut StepTiming,
    ) -> (TorqueCommand, QpReport) {
        let times = self.interim_times(ctl, s.t);
        ctl.ante_on_measured_at(s, times, Feedback::PositionOnly, timing)
    }

    /// The calibrated post-impact reference at the box phase; the pads outside I_C at σ_a.
    fn post_step_references(
        &mut self,
        ctl: &mut Controller,
        s: &SensorReading,
    ) -> (PostSample, f64) {
        let times = self.interim_times(ctl, s.t);
        ctl.post.set_pad_reference_times(Some(times));
        let dt = ctl.settings().timing.control_period;
        let (k, v) = (self.rate_gain(ctl), self.v_min);
        let refs = ctl.references();
        let phase = self.box_phase.get_or_insert_with(|| {
            let mut p = Phase::new(refs.post_box_pos, k, v);
            p.set(p.closest(&s.box_pose.p, dt));
            p
        });
        let r = refs.post_at(phase.s());
        phase.step(&s.box_pose.p, dt);
        (r, ctl.settings().post.squeeze)
    }
}
