//! `[frontier]`: a frontier search instead of a plain sweep along one numeric field (the axis):
//! for each (axis point of the other axes, configuration, seed, variant) the sweep finds the
//! largest (or smallest) axis value in `[low, high]` at which a criterion still holds, to
//! `tolerance` ([`crate::sweep::frontier`] runs it). Checked like every field: an unknown or
//! non-numeric axis, `low ≥ high`, `tolerance ≤ 0`, an unknown criterion, or an end of the range
//! the axis's own field refuses are errors that name the file, the line and the field.

use super::{Scenario, SECTIONS};
use crate::fields::{fe, join, FieldError};
use crate::fields::{FieldSpec, Kind};
use serde::{Deserialize, Serialize};

/// What a probe must achieve to count as surviving.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Criterion {
    /// The run's outcome is `lifted`.
    Lifted,
    /// `lifted`, and the intermediate mode ended at full surface contact, not through
    /// `timing.intermediate_timeout` (variants without an intermediate mode never time out).
    LiftedWithoutTimeout,
    /// `lifted`, and no joint torque ever reached its limit: no saturated step (|τ| ≥ 0.99 of
    /// τ_max, the `saturated_steps` metric).
    LiftedOffLimits,
}

impl Criterion {
    pub const ALL: [Criterion; 3] = [
        Criterion::Lifted,
        Criterion::LiftedWithoutTimeout,
        Criterion::LiftedOffLimits,
    ];

    /// The name in files and tables (`lifted-without-timeout`).
    pub fn as_str(self) -> &'static str {
        match self {
            Criterion::Lifted => "lifted",
            Criterion::LiftedWithoutTimeout => "lifted-without-timeout",
            Criterion::LiftedOffLimits => "lifted-off-limits",
        }
    }
}

/// Which end of the range the criterion is expected to hold at.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Seek {
    /// Holds at `low`, fails towards `high` (impact speed, box mass, offsets): the largest value
    /// at which it holds.
    #[default]
    Largest,
    /// Holds at `high`, fails towards `low` (`setup.torque_limit_scale`, friction): the
    /// smallest value at which it holds.
    Smallest,
}

impl Seek {
    pub fn as_str(self) -> &'static str {
        match self {
            Seek::Largest => "largest",
            Seek::Smallest => "smallest",
        }
    }
}

/// Largest number of lattice steps `(high − low)/tolerance` of a search (2²⁰: 20 bisection
/// probes).
pub const MAX_STEPS: f64 = 1_048_576.0;

/// The `[frontier]` section.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Frontier {
    /// Field path of the searched axis (`ante.impact_speed_scale`): any sweepable numeric
    /// field of the field table.
    pub axis: String,
    pub low: f64,
    pub high: f64,
    /// The search stops when the bracket is this narrow (in the axis's unit).
    pub tolerance: f64,
    pub criterion: Criterion,
    #[serde(default)]
    pub seek: Seek,
}

/// The spec of a numeric-section field path (`setup.box_mass`, `gains.position.kp`).
pub fn field_spec(path: &str) -> Option<&'static FieldSpec> {
    let (section, key) = path.rsplit_once('.')?;
    SECTIONS.iter().find_map(|s| {
        let matches = match s.path.strip_suffix(".<task>") {
            Some(p) => section
                .strip_prefix(p)
                .and_then(|t| t.strip_prefix('.'))
                .is_some_and(|t| ["position", "orientation", "direction"].contains(&t)),
            None => s.path == section,
        };
        if matches {
            s.fields.iter().find(|f| f.key == key)
        } else {
            None
        }
    })
}

fn at(key: &str) -> String {
    join("frontier", key)
}

impl Frontier {
    /// The checks that need no scenario: the axis is a known numeric field, the range and the
    /// tolerance make sense (an integer axis needs integer ends and tolerance).
    pub fn check(&self) -> Result<(), FieldError> {
        let spec = field_spec(&self.axis).ok_or_else(|| {
            fe(
                &at("axis"),
                format!(
                    "expected the path of a sweepable numeric field (`ante.impact_speed_scale`, `setup.box_mass`, `perturbations.box_offset_y`, … of scenarios/README.md), got {:?}",
                    self.axis
                ),
            )
        })?;
        if !matches!(spec.kind, Kind::Num | Kind::Int) {
            return Err(fe(
                &at("axis"),
                format!(
                    "expected a scalar numeric field, got `{}` (a {} field: not sweepable)",
                    self.axis,
                    match spec.kind {
                        Kind::Vec3 => "vec3",
                        Kind::Bool => "bool",
                        Kind::Num | Kind::Int => "numeric",
                    }
                ),
            ));
        }
        for (key, v) in [
            ("low", self.low),
            ("high", self.high),
            ("tolerance", self.tolerance),
        ] {
            if !v.is_finite() {
                return Err(fe(&at(key), format!("expected a finite number, got {v}")));
            }
        }
        if self.low >= self.high {
            return Err(fe(
                &at("high"),
                format!(
                    "expected high > low = {}, got {} (the range of the search)",
                    self.low, self.high
                ),
            ));
        }
        if self.tolerance <= 0.0 {
            return Err(fe(
                &at("tolerance"),
                format!(
                    "expected a positive tolerance (the bracket's width at the end), got {}",
                    self.tolerance
                ),
            ));
        }
        if (self.high - self.low) / self.tolerance > MAX_STEPS {
            return Err(fe(
                &at("tolerance"),
                format!(
                    "expected at most {MAX_STEPS} steps of the tolerance between low and high, got (high − low)/tolerance = {}",
                    (self.high - self.low) / self.tolerance
                ),
            ));
        }
        if spec.kind == Kind::Int {
            for (key, v) in [("low", self.low), ("tolerance", self.tolerance)] {
                if v.fract() != 0.0 {
                    return Err(fe(
                        &at(key),
                        format!(
                            "expected an integer (`{}` is an integer field), got {v}",
                            self.axis
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// The scenario with the axis at `x`.
    pub fn at_value(&self, sc: &Scenario, x: f64) -> Scenario {
        let axis = self.axis.as_str();
        sc.map(&mut |path, v: &f64| if path == axis { x } else { *v })
    }

    /// Both ends of the range are values the axis's field accepts in this scenario (every probe
    /// lies between them). The error names `frontier.low` or `frontier.high`.
    pub fn check_ends(&self, sc: &Scenario) -> Result<(), FieldError> {
        for (key, x) in [("low", self.low), ("high", self.high)] {
            self.at_value(sc, x).check().map_err(|e| {
                fe(
                    &at(key),
                    format!(
                        "the search reaches `{}` = {x}, where field `{}`: {}",
                        self.axis, e.path, e.expected
                    ),
                )
            })?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frontier(axis: &str, low: f64, high: f64, tolerance: f64) -> Frontier {
        Frontier {
            axis: axis.into(),
            low,
            high,
            tolerance,
            criterion: Criterion::Lifted,
            seek: Seek::Largest,
        }
    }

    #[test]
    fn every_numeric_field_is_an_axis_and_nothing_else() {
        for s in SECTIONS {
            for f in s.fields {
                let path = format!("{}.{}", s.path.replace("<task>", "orientation"), f.key);
                assert_eq!(field_spec(&path).map(|g| g.key), Some(f.key), "{path}");
            }
        }
        assert!(field_spec("setup.box_colour").is_none());
        assert!(field_spec("gains.elbow.kp").is_none());
        assert!(field_spec("box_mass").is_none());
        assert!(frontier("ante.impact_speed_scale", 0.5, 4.0, 0.02)
            .check()
            .is_ok());
        let e = frontier("setup.box_size", 0.1, 0.3, 0.01)
            .check()
            .unwrap_err();
        assert_eq!(e.path, "frontier.axis");
        assert!(e.expected.contains("vec3"), "{e:?}");
        let e = frontier("setup.box_present", 0.0, 1.0, 1.0)
            .check()
            .unwrap_err();
        assert!(e.expected.contains("bool"), "{e:?}");
    }

    #[test]
    fn the_range_and_the_tolerance_are_checked() {
        let e = frontier("setup.box_mass", 2.0, 2.0, 0.1)
            .check()
            .unwrap_err();
        assert_eq!(e.path, "frontier.high");
        let e = frontier("setup.box_mass", 1.0, 2.0, 0.0)
            .check()
            .unwrap_err();
        assert_eq!(e.path, "frontier.tolerance");
        let e = frontier("setup.box_mass", 1.0, 2.0, -0.1)
            .check()
            .unwrap_err();
        assert_eq!(e.path, "frontier.tolerance");
        let e = frontier("setup.box_mass", 1.0, 2.0, 1e-9)
            .check()
            .unwrap_err();
        assert!(e.expected.contains("steps"), "{e:?}");
        let e = frontier("setup.solver_iterations", 1.0, 16.0, 0.5)
            .check()
            .unwrap_err();
        assert_eq!(e.path, "frontier.tolerance");
        assert!(frontier("setup.solver_iterations", 1.0, 16.0, 1.0)
            .check()
            .is_ok());
    }
}
