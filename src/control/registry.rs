//! The controller registry: ONE table of the bench's controllers ([`CONTROLLERS`]), from which
//! the [`Variant`] type, its names (scenario files, `--variant`, the `variant` column of the
//! tables), the validation messages, the help texts, `compare` and `replay` take the list. A
//! row gives the name, a one-line description, the source it follows, its documentation page,
//! a fixed plot colour, when it leaves the ante-impact mode ([`SwitchPolicy`]) and the
//! constructor of its [`ControllerStrategy`] (what it does from the first impact on).
//!
//! A new controller is one module implementing [`ControllerStrategy`] (in
//! [`crate::control::strategies`]) and a new row of the `controllers!` invocation below (the
//! macro declares the enum variant from it); docs/controllers/README.md, "Adding a controller".

use std::fmt;
use std::str::FromStr;

use crate::control::strategies::{self, ControllerStrategy};

/// When the controller leaves the ante-impact mode, and where to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SwitchPolicy {
    /// Straight to the post-impact mode at the nominal impact time τ (no reference spreading).
    AtNominalTau,
    /// Straight to the post-impact mode at the first detected impact.
    AtFirstImpact,
    /// To the intermediate mode at the first detected impact, then to the post-impact mode at
    /// full surface contact (sec 3.4.3).
    ViaIntermediate,
}

/// The controller's ante-impact mode: what it commands before it leaves the ante-impact mode.
/// Controllers of one family command the same torques from the same readings until they leave
/// it, so they share the calibration of the post-impact reference (the nominal impact runs the
/// family's ante-impact mode) and a run's ante-impact prefix.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum AnteFamily {
    /// The thesis's ante-impact QP (eq 3.79) on the extended ante-impact reference at the
    /// clock's time (sec 3.4.2).
    Thesis,
    /// The ante-impact QP with the jump bounds of `jump-aware-qp` (Wang & Kheddar, IJRR 2023).
    JumpAware,
    /// The thesis's ante-impact QP with each arm's references at its phase, a controller state
    /// that follows the pad instead of the clock (`time-invariant-rs`).
    TimeInvariant,
}

impl AnteFamily {
    /// The family's first row of [`CONTROLLERS`]: the controller its calibration runs (the
    /// ante-impact mode only).
    pub fn entry(self) -> &'static ControllerEntry {
        CONTROLLERS
            .iter()
            .find(|e| e.ante == self)
            .expect("every ante-impact family has a row in the registry")
    }
}

/// The joint state the intermediate mode's ante-impact QP runs on (sec 3.4.3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum IntermediateSource {
    /// A reference joint state integrated from the QP's own q̈ (open loop).
    OpenLoop,
    /// The measured q with the integrated reference q̇.
    PartialOpenLoop,
    /// The measured state, without the tasks' feedback terms (eq 3.80).
    Feedforward,
}

/// One row of the registry.
#[derive(Clone, Copy, Debug)]
pub struct ControllerEntry {
    /// The name in files, on the command line and in the tables (kebab-case).
    pub name: &'static str,
    /// One line: what the controller does from the first impact on.
    pub summary: &'static str,
    /// The source it follows (thesis section and equation, or the paper).
    pub source: &'static str,
    /// Its page, relative to the repository root (`docs/controllers/<name>.md`; the thesis's
    /// variants and the baselines: the table of `docs/controllers/README.md`).
    pub doc: &'static str,
    /// Its colour in every figure (sRGB): dark and saturated, apart from the outcome colours
    /// and from the other controllers' (checked by `plot::palette`'s tests).
    pub colour: (u8, u8, u8),
    /// When it leaves the ante-impact mode, and where to.
    pub switch: SwitchPolicy,
    /// Its ante-impact mode (rows of one family share calibrations and ante-impact prefixes).
    pub ante: AnteFamily,
    /// In a scenario's default `variants` (a file without `variants` runs these).
    pub default_set: bool,
    /// Builds its strategy (one per run).
    pub build: fn() -> Box<dyn ControllerStrategy>,
}

/// Declares [`Variant`] (one variant per row, in row order) and [`CONTROLLERS`].
macro_rules! controllers {
    ($( $v:ident {
        name: $name:literal,
        summary: $summary:literal,
        source: $source:literal,
        doc: $doc:literal,
        colour: $colour:expr,
        switch: $switch:expr,
        ante: $ante:expr,
        default_set: $ds:literal,
        build: $build:expr $(,)?
    } )*) => {
        /// The controllers of the study (the rows of [`CONTROLLERS`]). They differ only from
        /// the first impact on (the intermediate and post-impact modes, sec 3.4.3–3.4.4).
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub enum Variant {
            $( #[doc = $summary] $v, )*
        }

        /// Every controller, in the order the study lists them (figures, default run lists).
        pub const CONTROLLERS: &[ControllerEntry] = &[
            $( ControllerEntry {
                name: $name,
                summary: $summary,
                source: $source,
                doc: $doc,
                colour: $colour,
                switch: $switch,
                ante: $ante,
                default_set: $ds,
                build: $build,
            }, )*
        ];

        impl Variant {
            /// Every variant, in [`CONTROLLERS`] order.
            pub const ALL: [Variant; CONTROLLERS.len()] = [$( Variant::$v, )*];
        }
    };
}

controllers! {
    OpenLoop {
        name: "open-loop",
        summary: "Reference spreading; intermediate mode: the ante-impact QP on a reference joint state integrated from its own q̈ (open loop), from the state just before the impact.",
        source: "Beumer 2019, sec 3.4.3, Fig 3.17",
        doc: "docs/controllers/README.md",
        colour: (31, 119, 180),
        switch: SwitchPolicy::ViaIntermediate,
        ante: AnteFamily::Thesis,
        default_set: true,
        build: || strategies::thesis(SwitchPolicy::ViaIntermediate, Some(IntermediateSource::OpenLoop)),
    }
    PartialOpenLoop {
        name: "partial-open-loop",
        summary: "Reference spreading; intermediate mode: the ante-impact QP on the measured q with the integrated reference q̇.",
        source: "Beumer 2019, sec 3.4.3, Fig 3.18",
        doc: "docs/controllers/README.md",
        colour: (0, 63, 125),
        switch: SwitchPolicy::ViaIntermediate,
        ante: AnteFamily::Thesis,
        default_set: true,
        build: || strategies::thesis(SwitchPolicy::ViaIntermediate, Some(IntermediateSource::PartialOpenLoop)),
    }
    NoRs {
        name: "no-rs",
        summary: "No reference spreading: references and QP switch from ante to post at the nominal τ, whatever the contacts do.",
        source: "Beumer 2019, eq 2.19 and Fig 2.3 (classical tracking with one switch at τ)",
        doc: "docs/controllers/README.md",
        colour: (165, 0, 75),
        switch: SwitchPolicy::AtNominalTau,
        ante: AnteFamily::Thesis,
        default_set: true,
        build: || strategies::thesis(SwitchPolicy::AtNominalTau, None),
    }
    RsNoIntermediate {
        name: "rs-no-intermediate",
        summary: "Reference spreading without an intermediate mode: straight to post at the first detected impact.",
        source: "Beumer 2019, eq 2.22, sec 2.2.1 (reference spreading for a single impact)",
        doc: "docs/controllers/README.md",
        colour: (128, 128, 0),
        switch: SwitchPolicy::AtFirstImpact,
        ante: AnteFamily::Thesis,
        default_set: true,
        build: || strategies::thesis(SwitchPolicy::AtFirstImpact, None),
    }
    Feedforward {
        name: "feedforward",
        summary: "Reference spreading; intermediate mode: the ante-impact QP on the measured state without the tasks' feedback terms.",
        source: "Beumer 2019, sec 3.4.3, eq 3.80",
        doc: "docs/controllers/README.md",
        colour: (0, 128, 128),
        switch: SwitchPolicy::ViaIntermediate,
        ante: AnteFamily::Thesis,
        default_set: true,
        build: || strategies::thesis(SwitchPolicy::ViaIntermediate, Some(IntermediateSource::Feedforward)),
    }
    QpRsInterim {
        name: "qp-rs-interim",
        summary: "QP-based reference spreading; interim mode: the ante-impact QP on the measured state with the tasks' position feedback and no velocity feedback, until full surface contact.",
        source: "van Steen et al., ACC 2022 (arXiv 2111.05211); IEEE T-RO 2024 (arXiv 2305.08643)",
        doc: "docs/controllers/qp-rs-interim.md",
        colour: (0, 0, 240),
        switch: SwitchPolicy::ViaIntermediate,
        ante: AnteFamily::Thesis,
        default_set: false,
        build: strategies::qp_rs_interim::build,
    }
    BlendAtImpact {
        name: "blend-at-impact",
        summary: "Reference spreading without an interim mode: the post-impact QP at the first detected impact, its box, direction and squeeze references blended from the ante-impact ones over 0.1 s.",
        source: "IHMC ihmc-open-robotics-software, package referenceSpreading (ReferenceSpreader.blendImpactTrajectory)",
        doc: "docs/controllers/blend-at-impact.md",
        colour: (120, 0, 180),
        switch: SwitchPolicy::AtFirstImpact,
        ante: AnteFamily::Thesis,
        default_set: false,
        build: strategies::blend_at_impact::build,
    }
    JumpAwareQp {
        name: "jump-aware-qp",
        summary: "Impact-aware QP: the ante-impact QP bounds the joint-velocity and impulsive-torque jumps of an impact predicted at the next step (rigid two-pad map); post-impact QP at the first detected impact.",
        source: "Wang, Dehio, Tanguy, Kheddar, IJRR 2023 (arXiv 2006.01987); mc_impact_constraints",
        doc: "docs/controllers/jump-aware-qp.md",
        colour: (0, 90, 240),
        switch: SwitchPolicy::AtFirstImpact,
        ante: AnteFamily::JumpAware,
        default_set: false,
        build: strategies::jump_aware::build,
    }
    TimeInvariantRs {
        name: "time-invariant-rs",
        summary: "Time-invariant reference spreading: references indexed by phases that follow the pads and the box instead of the clock; interim mode: position feedback on the ante-impact reference run on from each arm's phase at the impact, until full surface contact.",
        source: "van Steen, van de Wouw, Saccon, arXiv 2206.04852; arXiv 2411.09870",
        doc: "docs/controllers/time-invariant-rs.md",
        colour: (240, 0, 240),
        switch: SwitchPolicy::ViaIntermediate,
        ante: AnteFamily::TimeInvariant,
        default_set: false,
        build: strategies::time_invariant_rs::build,
    }
}

/// The rows are in declaration order: `Variant as usize` indexes [`CONTROLLERS`].
const _: () = {
    let mut i = 0;
    while i < CONTROLLERS.len() {
        assert!(Variant::ALL[i] as usize == i);
        i += 1;
    }
};

impl Variant {
    /// Its row of the registry.
    pub const fn entry(self) -> &'static ControllerEntry {
        &CONTROLLERS[self as usize]
    }

    /// The name in files, on the command line and in the tables.
    pub const fn as_str(self) -> &'static str {
        self.entry().name
    }

    pub fn parse(s: &str) -> Option<Variant> {
        Variant::ALL.into_iter().find(|v| v.as_str() == s)
    }

    /// Its colour in every figure (sRGB).
    pub const fn colour(self) -> (u8, u8, u8) {
        self.entry().colour
    }

    pub const fn switch_policy(self) -> SwitchPolicy {
        self.entry().switch
    }

    pub fn has_intermediate_mode(self) -> bool {
        self.switch_policy() == SwitchPolicy::ViaIntermediate
    }

    /// Its ante-impact mode's family.
    pub const fn ante_family(self) -> AnteFamily {
        self.entry().ante
    }

    /// The variants a scenario without `variants` runs (the rows with `default_set`, in
    /// [`CONTROLLERS`] order).
    pub fn default_set() -> Vec<Variant> {
        Variant::ALL
            .into_iter()
            .filter(|v| v.entry().default_set)
            .collect()
    }

    /// The names, comma-separated (for messages).
    pub fn names() -> String {
        Variant::ALL.map(Variant::as_str).join(", ")
    }
}

impl Default for Variant {
    /// The first row (`open-loop`, the thesis's default).
    fn default() -> Self {
        Variant::ALL[0]
    }
}

impl fmt::Display for Variant {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.pad(self.as_str())
    }
}

/// A name that is not one of [`Variant::ALL`].
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown variant `{0}`: expected one of {names}", names = Variant::names())]
pub struct UnknownVariant(pub String);

impl FromStr for Variant {
    type Err = UnknownVariant;
    fn from_str(s: &str) -> Result<Variant, UnknownVariant> {
        Variant::parse(s).ok_or_else(|| UnknownVariant(s.to_string()))
    }
}

impl serde::Serialize for Variant {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.as_str())
    }
}

impl<'de> serde::Deserialize<'de> for Variant {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Variant, D::Error> {
        /// A visitor, so that a file format places the error at the name (a TOML file: the
        /// element of `variants`).
        struct Name;
        impl serde::de::Visitor<'_> for Name {
            type Value = Variant;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                write!(f, "a controller variant, one of {}", Variant::names())
            }
            fn visit_str<E: serde::de::Error>(self, s: &str) -> Result<Variant, E> {
                Variant::parse(s).ok_or_else(|| {
                    let names = Variant::ALL.map(Variant::as_str);
                    E::custom(format!("expected one of {names:?}, got {s:?}"))
                })
            }
        }
        d.deserialize_str(Name)
    }
}

impl clap::ValueEnum for Variant {
    fn value_variants<'a>() -> &'a [Self] {
        &Variant::ALL
    }

    fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
        Some(clap::builder::PossibleValue::new(self.as_str()).help(self.entry().summary))
    }
}
