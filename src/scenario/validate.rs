//! Validation of a resolved scenario (one sweep point): the top-level fields, every field of the
//! numeric sections against its [`FieldSpec`], the rules that relate
//! several fields, the reference conditions and the initial configurations. Each failure names
//! the field path and what was expected (with the value found); [`super::ScenarioFile`] adds
//! the file, line and sweep point.

use super::Scenario;
use crate::fields::{fe, join, range, FieldError, FieldSpec, Value};

/// A name of letters, digits, `-`, `_` or `.` (not starting with `.`).
fn name_ok(s: &str) -> bool {
    !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.')
        && !s.starts_with('.')
}

/// Every field of a section against its spec.
fn check_section(
    prefix: &str,
    values: impl Iterator<Item = (&'static FieldSpec, Value)>,
) -> Result<(), FieldError> {
    values
        .into_iter()
        .try_for_each(|(spec, v)| spec.check(&join(prefix, spec.key), v))
}

/// Each element of a list once.
fn once<T: PartialEq + std::fmt::Display>(
    path: &str,
    list: &[T],
    what: &str,
) -> Result<(), FieldError> {
    for (i, n) in list.iter().enumerate() {
        if list[..i].contains(n) {
            return Err(fe(
                &format!("{path}[{i}]"),
                format!("expected each {what} once, got {:?} twice", n.to_string()),
            ));
        }
    }
    Ok(())
}

impl Scenario {
    /// Check every value of a resolved scenario; the error names the field and the expectation.
    pub fn check(&self) -> Result<(), FieldError> {
        self.check_top()?;
        check_section("timing", self.timing.values())?;
        check_section("setup", self.setup.values())?;
        for (task, g) in self.gains.tasks() {
            check_section(&join("gains", task), g.values())?;
        }
        check_section("perturbations", self.perturbations.values())?;
        check_section("sensors", self.sensors.values())?;
        check_section("actuators", self.actuators.values())?;
        check_section("ante", self.ante.values())?;
        self.check_timing_rules()?;
        self.check_setup_rules()?;
        self.check_perturbation_rules()?;
        self.ante.check()?;
        self.post.check()?;
        self.check_initial_configurations()?;
        self.check_configs()
    }

    fn check_top(&self) -> Result<(), FieldError> {
        if !name_ok(&self.name) {
            return Err(fe("name", format!("expected a non-empty name of letters, digits, `-`, `_` or `.` (it names the output folder), got {:?}", self.name)));
        }
        if self.seeds == 0 || self.seeds > 1_000_000 {
            return Err(fe(
                "seeds",
                format!(
                    "expected a number of seeds in [1, 1000000], got {}",
                    self.seeds
                ),
            ));
        }
        if self.variants.is_empty() {
            return Err(fe(
                "variants",
                "expected a non-empty list of controller variants".into(),
            ));
        }
        // the names themselves are checked when the file is read (`Variant`'s Deserialize)
        once("variants", &self.variants, "variant")
    }

    /// The reference spans: τ inside the ante-impact span, the post-impact state inside the
    /// post-impact span and after τ.
    fn check_timing_rules(&self) -> Result<(), FieldError> {
        let t = &self.timing;
        if !(t.ante_t0 < t.tau && t.tau < t.ante_tf) {
            return Err(fe("timing.tau", format!("expected ante_t0 < tau < ante_tf (tau inside the ante-impact reference span), got {} / {} / {}", t.ante_t0, t.tau, t.ante_tf)));
        }
        if !(t.post_t0 < t.post_state_time && t.post_state_time < t.post_tf) {
            return Err(fe(
                "timing.post_state_time",
                format!(
                    "expected post_t0 < post_state_time < post_tf, got {} / {} / {}",
                    t.post_t0, t.post_state_time, t.post_tf
                ),
            ));
        }
        if t.post_state_time < t.tau {
            return Err(fe("timing.post_state_time", format!("expected post_state_time >= tau (the post-impact state follows the impact), got {} < {}", t.post_state_time, t.tau)));
        }
        Ok(())
    }

    /// One joint distribution; a truncation bound only with the normal one.
    /// The box rests on the platform, whose top must be above the ground (the plant's
    /// precondition, checked here so that `validate` names the field).
    fn check_setup_rules(&self) -> Result<(), FieldError> {
        let d = crate::scene::SceneConfig::default();
        let cz = self.setup.box_center.map_or(d.box_center.z, |c| c[2]);
        let sz = self.setup.box_size.map_or(d.box_size.z, |s| s[2]);
        if cz - 0.5 * sz <= 0.0 {
            return Err(fe("setup.box_center", format!("expected the box bottom (platform top) box_center.z − box_size.z/2 above the ground z = 0, got {cz} − {sz}/2")));
        }
        Ok(())
    }

    fn check_perturbation_rules(&self) -> Result<(), FieldError> {
        let p = &self.perturbations;
        if p.joint_normal_bound_deg.is_some() && p.joint_normal_sigma_deg == 0.0 {
            return Err(fe(
                "perturbations.joint_normal_bound_deg",
                "expected joint_normal_sigma_deg > 0 with a truncation bound".into(),
            ));
        }
        if p.joint_uniform_deg > 0.0 && p.joint_normal_sigma_deg > 0.0 {
            return Err(fe("perturbations.joint_normal_sigma_deg", "expected one joint distribution: joint_uniform_deg or joint_normal_sigma_deg, not both".into()));
        }
        let width = self
            .setup
            .box_size
            .map_or(crate::scene::SceneConfig::default().box_size.y, |s| s[1]);
        if width + p.box_width_error <= 0.0 {
            return Err(fe("perturbations.box_width_error", format!("expected the perturbed box width setup.box_size[1] + box_width_error > 0, got {width} + {}", p.box_width_error)));
        }
        Ok(())
    }

    /// `nominal` present, valid names, joint angles in range, the same names for both arms.
    fn check_initial_configurations(&self) -> Result<(), FieldError> {
        let ic = &self.initial_configurations;
        for (arm, map) in ic.arms() {
            if !map.contains_key("nominal") {
                return Err(fe(
                    &format!("initial_configurations.{arm}"),
                    "expected a `nominal` configuration".into(),
                ));
            }
            for (name, q) in map {
                let at = format!("initial_configurations.{arm}.{name}");
                if !name_ok(name) {
                    return Err(fe(
                        &at,
                        "expected a name of letters, digits, `-`, `_` or `.`".into(),
                    ));
                }
                for (j, x) in q.iter().enumerate() {
                    let what = "a joint angle (degrees)";
                    range(&format!("{at}[{j}]"), *x, -360.0, 360.0, false, what)?;
                }
            }
        }
        let k1: Vec<_> = ic.kuka1.keys().collect();
        let k2: Vec<_> = ic.kuka2.keys().collect();
        if k1 != k2 {
            return Err(fe("initial_configurations", format!("expected kuka1 and kuka2 to name the same configurations, got {k1:?} vs {k2:?}")));
        }
        Ok(())
    }

    /// `configs`, if given: a non-empty list of known configuration names, each once.
    fn check_configs(&self) -> Result<(), FieldError> {
        let Some(c) = &self.configs else {
            return Ok(());
        };
        if c.is_empty() {
            return Err(fe(
                "configs",
                "expected a non-empty list of configuration names (omit it to run all)".into(),
            ));
        }
        for (i, n) in c.iter().enumerate() {
            if !self.initial_configurations.kuka1.contains_key(n) {
                return Err(fe(
                    &format!("configs[{i}]"),
                    format!(
                        "expected the name of an initial configuration, one of {:?}, got {n:?}",
                        self.config_names()
                    ),
                ));
            }
        }
        once("configs", c, "configuration")
    }
}
