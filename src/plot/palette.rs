//! The colours of `refspread plot`, in one place: outcomes (fixed, by class), controller
//! variants (fixed, by name, disjoint from the outcome palette), modes and components.

use super::canvas::LegendEntry;
use super::canvas::Marker;
use crate::outcome::Outcome;
use plotters::style::RGBColor;

pub use super::canvas::{palette, BLACK_, GREY, PALETTE, XYZ_COLORS};

pub const RED: RGBColor = RGBColor(214, 39, 40);

/// The colours of the planned controllers of `docs/controllers/` that are not rows of the
/// controller registry yet (move each into its row of `src/control/registry.rs` when it is
/// added). The registry's rows carry the colours of the others.
pub const PLANNED_COLORS: [(&str, RGBColor); 0] = [];

/// The colour of a controller neither in the registry nor planned (dark grey; the legend
/// names it).
pub const UNKNOWN_VARIANT: RGBColor = RGBColor(70, 70, 70);

/// Every controller's colour by name, the same in every figure whatever the sweep holds: the
/// registry's (`Variant::colour`, [`crate::control::registry::CONTROLLERS`]) and the
/// [`PLANNED_COLORS`]. Dark, saturated hues kept apart from every [`outcome_color`] (CIELAB
/// ΔE ≥ 25) and from each other (ΔE ≥ 20), checked by the test below, so a variant's box or
/// line never reads as an outcome.
pub fn variant_colors() -> Vec<(&'static str, RGBColor)> {
    let registry = crate::control::Variant::ALL.map(|v| {
        let (r, g, b) = v.colour();
        (v.as_str(), RGBColor(r, g, b))
    });
    registry.into_iter().chain(PLANNED_COLORS).collect()
}

/// The fixed colour of a controller by name ([`variant_colors`]).
pub fn variant_color(variant: &str) -> RGBColor {
    match crate::control::Variant::parse(variant) {
        Some(v) => {
            let (r, g, b) = v.colour();
            RGBColor(r, g, b)
        }
        None => PLANNED_COLORS
            .iter()
            .find(|(n, _)| *n == variant)
            .map_or(UNKNOWN_VARIANT, |(_, c)| *c),
    }
}

/// Every controller's marker shape by name, the same in every figure like its colour: the
/// registry's row order over [`Marker::ALL`] (seven shapes for seven rows), then the planned
/// controllers', then a circle.
pub fn variant_marker(variant: &str) -> Marker {
    let i = variant_colors()
        .iter()
        .position(|(n, _)| *n == variant)
        .unwrap_or(0);
    Marker::ALL[i % Marker::ALL.len()]
}

/// Legend entries of the variants: each its colour and marker shape (as the scatters draw
/// them).
pub fn variant_markers(variants: &[String]) -> Vec<LegendEntry> {
    variants
        .iter()
        .map(|v| LegendEntry::marker(v, variant_color(v), variant_marker(v)))
        .collect()
}

/// The ring drawn around the markers of runs that reached the post-impact mode only through
/// the intermediate timeout (`intermediate_timed_out` = 1), in every outcome chart.
pub const TIMEOUT_RING: RGBColor = RGBColor(0, 0, 0);

/// Colour of a controller mode.
pub fn mode_color(mode: &str) -> RGBColor {
    match mode {
        "ante" => RGBColor(31, 119, 180),
        "intermediate" => RGBColor(255, 165, 0),
        "post" => RGBColor(44, 160, 44),
        _ => RGBColor(150, 150, 150),
    }
}

/// The colour of an outcome, the same in every figure (README "Outcomes and metrics"):
/// successes ([`crate::outcome::OutcomeClass::Success`]) in greens, task failures in warm and other hues,
/// software failures grey and black (checked by the test below).
pub fn outcome_color(o: Outcome) -> RGBColor {
    match o {
        Outcome::Lifted => RGBColor(44, 160, 44),
        Outcome::Ok => RGBColor(152, 223, 138),
        Outcome::OffTarget => RGBColor(255, 187, 120),
        Outcome::Slipped => RGBColor(255, 127, 14),
        Outcome::Dropped => RGBColor(214, 39, 40),
        Outcome::NoFullContact => RGBColor(148, 103, 189),
        Outcome::InfeasiblePostState => RGBColor(23, 190, 207),
        Outcome::QpFailures => RGBColor(205, 165, 0),
        Outcome::QpFailed => RGBColor(140, 86, 75),
        Outcome::Diverged => RGBColor(227, 119, 194),
        Outcome::Error => RGBColor(127, 127, 127),
        Outcome::Panicked => RGBColor(0, 0, 0),
    }
}

/// The colour of an outcome, grey when unknown.
pub fn outcome_rgb(o: Option<Outcome>) -> RGBColor {
    o.map(outcome_color).unwrap_or(GREY)
}

/// Legend entries of the outcomes present (in [`Outcome::ALL`] order).
pub fn outcome_legend(present: &[Option<Outcome>]) -> Vec<LegendEntry> {
    Outcome::ALL
        .into_iter()
        .filter(|o| present.contains(&Some(*o)))
        .map(|o| LegendEntry::filled(o.as_str(), outcome_color(o)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::{outcome_color, variant_color, variant_colors, PLANNED_COLORS, UNKNOWN_VARIANT};
    use crate::control::Variant;
    use crate::outcome::{Outcome, OutcomeClass};
    use plotters::style::RGBColor;

    /// CIELAB (D65) of an sRGB colour.
    fn lab(c: RGBColor) -> [f64; 3] {
        let lin = |u: u8| {
            let u = f64::from(u) / 255.0;
            if u > 0.04045 {
                ((u + 0.055) / 1.055).powf(2.4)
            } else {
                u / 12.92
            }
        };
        let (r, g, b) = (lin(c.0), lin(c.1), lin(c.2));
        let x = (0.4124 * r + 0.3576 * g + 0.1805 * b) / 0.95047;
        let y = 0.2126 * r + 0.7152 * g + 0.0722 * b;
        let z = (0.0193 * r + 0.1192 * g + 0.9505 * b) / 1.08883;
        let f = |t: f64| {
            if t > 0.008856 {
                t.cbrt()
            } else {
                7.787 * t + 16.0 / 116.0
            }
        };
        let (fx, fy, fz) = (f(x), f(y), f(z));
        [116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)]
    }

    fn delta_e(a: RGBColor, b: RGBColor) -> f64 {
        let (a, b) = (lab(a), lab(b));
        (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>().sqrt()
    }

    /// The controllers' colours (the registry's and the planned ones) stay apart from the
    /// outcome colours (ΔE ≥ 25) and from each other (ΔE ≥ 20); every name has its own.
    #[test]
    fn variant_colours_are_fixed_and_disjoint_from_the_outcomes() {
        let all = variant_colors();
        assert_eq!(all.len(), Variant::ALL.len() + PLANNED_COLORS.len());
        for (i, (n, c)) in all.iter().enumerate() {
            assert_eq!(variant_color(n), *c, "{n}");
            for o in Outcome::ALL {
                let d = delta_e(*c, outcome_color(o));
                assert!(d >= 25.0, "{n} vs outcome {o}: ΔE {d:.1}");
            }
            for (m, e) in &all[i + 1..] {
                assert_ne!(n, m, "{n} twice");
                let d = delta_e(*c, *e);
                assert!(d >= 20.0, "{n} vs {m}: ΔE {d:.1}");
            }
        }
        assert_eq!(variant_color("not-a-controller"), UNKNOWN_VARIANT);
    }

    /// Success: green is the largest channel; software failure: grey (r = g = b); task
    /// failure: not green-dominant and not grey; every outcome its own colour.
    #[test]
    fn outcome_colours_follow_the_class() {
        for o in Outcome::ALL {
            let c = outcome_color(o);
            let (r, g, b) = (c.0, c.1, c.2);
            let green = g > r && g > b;
            let grey = r == g && g == b;
            match o.class() {
                OutcomeClass::Success => assert!(green, "{o}"),
                OutcomeClass::SoftwareFailure => assert!(grey, "{o}"),
                OutcomeClass::TaskFailure => assert!(!green && !grey, "{o}"),
            }
            let same = Outcome::ALL
                .iter()
                .filter(|p| outcome_color(**p) == c)
                .count();
            assert_eq!(same, 1, "{o} shares its colour");
        }
    }
}
