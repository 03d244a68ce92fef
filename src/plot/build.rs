//! The dispatch from a figure kind of [`super::catalog::FIGURES`] to its builder.

use super::canvas::{Built, Format};
use super::catalog::FigureKind;
use super::data::{Inputs, ARMS};
use super::Options;
use super::{
    box_tracking, contact, frontier, impact_map, input_peaks, intermediate, metric_map, mismatch,
    modes, paired, peaking, reference, robustness, skin, summary, torques, tracking, transition,
    velocity,
};
use std::path::{Path, PathBuf};

/// Whether a kind is drawn at its own layout (the heat maps), not as a panel figure.
pub fn draws_itself(kind: FigureKind) -> bool {
    matches!(kind, FigureKind::RobustnessMap | FigureKind::MetricMap)
}

/// Draws a kind of [`draws_itself`] into `out` (or says why it cannot).
pub fn draw_itself(
    kind: FigureKind,
    inp: &Inputs,
    opts: &Options,
    out: &Path,
    format: Format,
) -> Result<Vec<PathBuf>, String> {
    match kind {
        FigureKind::RobustnessMap => robustness::from_inputs(inp, opts, out, format),
        FigureKind::MetricMap => metric_map::from_inputs(inp, opts, out, format),
        _ => Err(format!(
            "{} is a panel figure (plot::build::build)",
            kind.name()
        )),
    }
}

/// Draws one figure kind from the inputs (or says why it cannot).
pub fn build(kind: FigureKind, inp: &Inputs, opts: &Options) -> Built {
    use FigureKind as K;
    const BOX: [(&str, &str); 1] = [("box", "box")];
    const DIR_LABEL: &str = "direction component (-)";
    match kind {
        K::RefAntePosition => {
            reference::reference_figure(inp, kind, "ante", &ARMS, "pos", "position (m)", "p")
        }
        K::RefAnteDirection => {
            reference::reference_figure(inp, kind, "ante", &ARMS, "dir", DIR_LABEL, "u")
        }
        K::RefPostBoxPosition => {
            reference::reference_figure(inp, kind, "post", &BOX, "pos", "position (m)", "p")
        }
        K::RefPostBoxOrientation => reference::box_rpy_figure(inp),
        K::RefPostDirection => {
            reference::reference_figure(inp, kind, "post", &ARMS, "dir", DIR_LABEL, "u")
        }
        K::TrackingPosition => tracking::tracking_xyz(inp, kind, "pos", "m", "p"),
        K::TrackingOrientation => {
            tracking::tracking_error(inp, kind, "ori_err", "orientation error (rad)")
        }
        K::TrackingDirection => tracking::tracking_xyz(inp, kind, "dir", "-", "u"),
        K::Joints => tracking::joints_figure(inp, true),
        K::JointsNoDirection => tracking::joints_figure(inp, false),
        K::ImpactLinearVelocity => velocity::impact_velocity(inp, kind, &velocity::IMPACT_LINEAR),
        K::ImpactAngularVelocity => velocity::impact_velocity(inp, kind, &velocity::IMPACT_ANGULAR),
        K::ImpactDirectionVelocity => {
            velocity::impact_velocity(inp, kind, &velocity::IMPACT_DIRECTION)
        }
        K::ErrorPeaking => peaking::error_peaking(inp),
        K::SweepErrorPeaking => peaking::sweep_error_peaking(inp),
        K::ModeBar => modes::mode_bar(inp),
        K::SweepOutcomes => summary::sweep_outcomes(inp),
        K::SweepPeakPosErr => summary::sweep_peak_pos_err(inp),
        K::SweepIntermediateDuration => {
            let y_label = "intermediate duration (ms)";
            summary::sweep_metric(inp, kind, "intermediate_duration", y_label, 1e3)
        }
        K::SweepPeakTauJump => {
            summary::sweep_metric(inp, kind, "peak_tau_jump", "peak torque jump (N·m)", 1.0)
        }
        K::TorqueImpact => torques::torque_impact(inp),
        K::TorqueOverlay => torques::torque_overlay(inp),
        K::ContactForces => contact::contact_forces(inp),
        K::BoxTracking => box_tracking::box_tracking(inp),
        K::ImpactMap => impact_map::impact_map(inp),
        K::IntermediateDiagnostics => intermediate::intermediate_diagnostics(inp),
        K::PairedDifference => paired::paired_difference(inp),
        K::OutcomeVsMismatch => mismatch::outcome_vs_mismatch(inp),
        K::RobustnessMap | K::MetricMap => {
            Err("drawn at its own layout (build::draw_itself)".into())
        }
        K::Frontier => {
            let baseline = opts.map_baseline.as_deref().unwrap_or("no-rs");
            frontier::frontier(inp, opts.map_x.as_deref(), baseline)
        }
        K::InputPeaksVsSpeed => input_peaks::input_peaks_vs_speed(inp),
        K::SkinFeasibility => skin::skin_feasibility(inp),
        K::Transition => transition::transition(inp),
    }
}
