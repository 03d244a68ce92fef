//! The figure kinds of `refspread plot`: one table (file stem, thesis figure, caption) that the
//! builders, the drawing order, the tests and `docs/figures.md` all read.

/// One figure kind (the file stem is [`FigureKind::name`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FigureKind {
    RefAntePosition,
    RefAnteDirection,
    RefPostBoxPosition,
    RefPostBoxOrientation,
    RefPostDirection,
    TrackingPosition,
    TrackingOrientation,
    TrackingDirection,
    Joints,
    JointsNoDirection,
    ImpactLinearVelocity,
    ImpactAngularVelocity,
    ImpactDirectionVelocity,
    ErrorPeaking,
    SweepErrorPeaking,
    ModeBar,
    SweepOutcomes,
    SweepPeakPosErr,
    SweepIntermediateDuration,
    SweepPeakTauJump,
    TorqueImpact,
    TorqueOverlay,
    ContactForces,
    BoxTracking,
    ImpactMap,
    IntermediateDiagnostics,
    PairedDifference,
    OutcomeVsMismatch,
    RobustnessMap,
    MetricMap,
    Frontier,
    InputPeaksVsSpeed,
    SkinFeasibility,
    Transition,
}

/// A row of [`FIGURES`].
#[derive(Clone, Copy, Debug)]
pub struct FigureSpec {
    pub kind: FigureKind,
    /// File stem (`<name>.png`, `<name>.svg`).
    pub name: &'static str,
    /// The thesis figures it reproduces (`Fig 4.3`), empty for the sweep summaries.
    pub thesis: &'static str,
    /// What it shows (the figure title without the thesis reference).
    pub caption: &'static str,
    /// Drawn across the scenario files of a folder (a comparison of files by design), not
    /// once per file.
    pub across_files: bool,
}

const fn spec(
    kind: FigureKind,
    name: &'static str,
    thesis: &'static str,
    caption: &'static str,
) -> FigureSpec {
    FigureSpec {
        kind,
        name,
        thesis,
        caption,
        across_files: false,
    }
}

/// The row of a figure drawn across the scenario files of a folder.
const fn across(s: FigureSpec) -> FigureSpec {
    FigureSpec {
        across_files: true,
        ..s
    }
}

/// Every figure kind, in drawing order (the row of a kind is `kind as usize`).
#[rustfmt::skip]
pub const FIGURES: [FigureSpec; 34] = {
    use FigureKind::*;
    [
        spec(RefAntePosition, "ref_ante_position", "Fig 4.3", "Extended ante-impact reference: end-effector position"),
        spec(RefAnteDirection, "ref_ante_direction", "Fig 4.5", "Extended ante-impact reference: link-4 direction"),
        spec(RefPostBoxPosition, "ref_post_box_position", "Fig 4.15", "Extended post-impact reference: box position"),
        spec(RefPostBoxOrientation, "ref_post_box_orientation", "Fig 4.17", "Extended post-impact reference: box orientation"),
        spec(RefPostDirection, "ref_post_direction", "Fig 4.19", "Extended post-impact reference: link-4 direction"),
        spec(TrackingPosition, "tracking_position", "Fig 4.6", "Position tracking from the initial configurations"),
        spec(TrackingOrientation, "tracking_orientation", "Fig 4.7", "Orientation tracking error from the initial configurations"),
        spec(TrackingDirection, "tracking_direction", "Fig 4.8", "Direction tracking from the initial configurations"),
        spec(Joints, "joints", "Fig D.1", "KUKA 1 joint positions from the initial configurations"),
        spec(JointsNoDirection, "joints_no_direction", "Fig D.2", "KUKA 1 joint positions without the direction task"),
        spec(ImpactLinearVelocity, "impact_linear_velocity", "Figs 4.11, 4.16", "Linear velocity around the impact"),
        spec(ImpactAngularVelocity, "impact_angular_velocity", "Figs 4.12, 4.18", "Angular velocity around the impact"),
        spec(ImpactDirectionVelocity, "impact_direction_velocity", "Figs 4.13, 4.20", "Direction-vector velocity around the impact"),
        spec(ErrorPeaking, "error_peaking", "Figs 2.3, 2.4", "Error peaking: the error each variant feeds back around early, on-time, late and split impacts"),
        spec(SweepErrorPeaking, "sweep_error_peaking", "", "Peak fed-back error per variant against the impact-time mismatch t₁ − τ"),
        spec(ModeBar, "mode_bar", "Fig 3.14", "Controller modes over a task trajectory"),
        spec(SweepOutcomes, "sweep_outcomes", "", "Sweep outcomes per variant"),
        spec(SweepPeakPosErr, "sweep_peak_pos_err", "", "Peak post-impact position-task error per variant"),
        spec(SweepIntermediateDuration, "sweep_intermediate_duration", "", "Duration of the intermediate mode per variant"),
        spec(SweepPeakTauJump, "sweep_peak_tau_jump", "", "Peak joint-torque jump per variant"),
        spec(TorqueImpact, "torque_impact", "", "Joint torques around the impact, normalised by their limits, per variant"),
        spec(TorqueOverlay, "torque_overlay", "", "The variants' joint torques around the first impact (N m) and their step per control step"),
        spec(ContactForces, "contact_forces", "", "Contact forces per pad: measured normal and tangential, force-carrying points, QP-planned normal force"),
        spec(BoxTracking, "box_tracking", "", "Box pose against its post-impact reference during the lift, per variant"),
        spec(ImpactMap, "impact_map", "", "Impact-map validation: the rigid impact map's velocities against the simulated ones after each impact event"),
        spec(IntermediateDiagnostics, "intermediate_diagnostics", "", "Intermediate mode: timeout rate against the perturbation, pad–box relative twist at full contact"),
        spec(PairedDifference, "paired_difference", "", "Paired differences to the baseline variant with bootstrap 95 % intervals"),
        spec(OutcomeVsMismatch, "outcome_vs_mismatch", "", "Outcome and a metric (`--metric`, default peak_tau_jump) against the impact-time mismatch and spread"),
        spec(RobustnessMap, "robustness_map", "", "Lifted rate over two sweep axes (`--map-x`, `--map-y`) per variant with the 95 % boundary, and the difference to `--map-baseline`"),
        spec(MetricMap, "metric_map", "", "A metric's median, p90 or max (`--metric`, `--stat`), or the lifted rates, over two sweep axes per variant, and the difference to `--map-baseline`"),
        spec(Frontier, "frontier", "", "Frontier value per variant against a second axis, and its paired difference to the baseline"),
        spec(InputPeaksVsSpeed, "input_peaks_vs_speed", "", "Peak torque ratio, torque jump and contact force against the impact speed per variant"),
        across(spec(SkinFeasibility, "skin_feasibility", "Figs 4.9, 4.10", "Pads' and box's angular velocity around the impact in the calibration's nominal run, with and without skin")),
        across(spec(Transition, "transition", "", "The transition into the post-impact mode: the thesis's formulation against the bench's, per variant, on the same runs")),
    ]
};

impl FigureKind {
    /// Its row of [`FIGURES`].
    pub fn spec(self) -> &'static FigureSpec {
        &FIGURES[self as usize]
    }

    /// Whether it is drawn across the scenario files of a folder ([`FigureSpec::across_files`]).
    pub fn across_files(self) -> bool {
        self.spec().across_files
    }

    /// The file stem.
    pub fn name(self) -> &'static str {
        self.spec().name
    }

    /// The figure title: the caption and, if any, the thesis figure (`… (Fig 4.3)`).
    pub fn title(self) -> String {
        let s = self.spec();
        if s.thesis.is_empty() {
            s.caption.to_string()
        } else {
            format!("{} ({})", s.caption, s.thesis)
        }
    }

    /// The kind with this file stem.
    pub fn from_name(name: &str) -> Option<FigureKind> {
        FIGURES.iter().find(|s| s.name == name).map(|s| s.kind)
    }
}

/// The Markdown table of [`FIGURES`] that `docs/figures.md` holds (checked by tests/plot.rs).
pub fn markdown_table() -> String {
    let mut s = String::from("| file | thesis | shows |\n|---|---|---|\n");
    for f in &FIGURES {
        let thesis = if f.thesis.is_empty() { "—" } else { f.thesis };
        s.push_str(&format!("| `{}` | {thesis} | {} |\n", f.name, f.caption));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_are_in_kind_order_with_unique_names() {
        for (i, f) in FIGURES.iter().enumerate() {
            assert_eq!(f.kind as usize, i, "{}", f.name);
            assert_eq!(FigureKind::from_name(f.name), Some(f.kind));
        }
    }
}
