//! The controller registry: ONE table of the bench's controllers ([`CONTROLLERS`]), from which
//! the [`Variant`] type, its names (scenario files, `--variant`, the `variant` column of the
//! tables), the validation messages, the help texts, `compare` and `replay` take the list. A
//! row gives the name, a one-line description, the source it follows, a fixed plot colour and
//! the two axes the controllers differ on ([`SwitchPolicy`], [`IntermediateSource`]).
//!
//! A new controller is a new row of the `controllers!` invocation below (the macro declares the
//! enum variant from it).

use std::fmt;
use std::str::FromStr;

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
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ControllerEntry {
    pub variant: Variant,
    /// The name in files, on the command line and in the tables (kebab-case).
    pub name: &'static str,
    /// One line: what the controller does from the first impact on.
    pub summary: &'static str,
    /// The source it follows (thesis section and equation, or the paper).
    pub source: &'static str,
    /// Its colour in every figure (sRGB).
    pub colour: (u8, u8, u8),
    pub switch: SwitchPolicy,
    /// `None`: the controller has no intermediate mode.
    pub intermediate: Option<IntermediateSource>,
}

/// Declares [`Variant`] (one variant per row, in row order) and [`CONTROLLERS`].
macro_rules! controllers {
    ($( $v:ident {
        name: $name:literal,
        summary: $summary:literal,
        source: $source:literal,
        colour: $colour:expr,
        switch: $switch:expr,
        intermediate: $inter:expr $(,)?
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
                variant: Variant::$v,
                name: $name,
                summary: $summary,
                source: $source,
                colour: $colour,
                switch: $switch,
                intermediate: $inter,
            }, )*
        ];
    };
}

controllers! {
    OpenLoop {
        name: "open-loop",
        summary: "Reference spreading; intermediate mode: the ante-impact QP on a reference joint state integrated from its own q̈ (open loop), from the state just before the impact.",
        source: "Beumer 2019, sec 3.4.3, Fig 3.17",
        colour: (31, 119, 180),
        switch: SwitchPolicy::ViaIntermediate,
        intermediate: Some(IntermediateSource::OpenLoop),
    }
    PartialOpenLoop {
        name: "partial-open-loop",
        summary: "Reference spreading; intermediate mode: the ante-impact QP on the measured q with the integrated reference q̇.",
        source: "Beumer 2019, sec 3.4.3, Fig 3.18",
        colour: (255, 127, 14),
        switch: SwitchPolicy::ViaIntermediate,
        intermediate: Some(IntermediateSource::PartialOpenLoop),
    }
    NoRs {
        name: "no-rs",
        summary: "No reference spreading: references and QP switch from ante to post at the nominal τ, whatever the contacts do.",
        source: "Beumer 2019, eq 2.19 and Fig 2.3 (classical tracking with one switch at τ)",
        colour: (255, 0, 0),
        switch: SwitchPolicy::AtNominalTau,
        intermediate: None,
    }
    RsNoIntermediate {
        name: "rs-no-intermediate",
        summary: "Reference spreading without an intermediate mode: straight to post at the first detected impact.",
        source: "Beumer 2019, eq 2.22, sec 2.2.1 (reference spreading for a single impact)",
        colour: (44, 160, 44),
        switch: SwitchPolicy::AtFirstImpact,
        intermediate: None,
    }
    Feedforward {
        name: "feedforward",
        summary: "Reference spreading; intermediate mode: the ante-impact QP on the measured state without the tasks' feedback terms.",
        source: "Beumer 2019, sec 3.4.3, eq 3.80",
        colour: (148, 103, 189),
        switch: SwitchPolicy::ViaIntermediate,
        intermediate: Some(IntermediateSource::Feedforward),
    }
}

/// The rows are in declaration order: `Variant as usize` indexes [`CONTROLLERS`].
const _: () = {
    let mut i = 0;
    while i < CONTROLLERS.len() {
        assert!(CONTROLLERS[i].variant as usize == i);
        i += 1;
    }
};

impl Variant {
    /// Every variant, in [`CONTROLLERS`] order.
    pub const ALL: [Variant; CONTROLLERS.len()] = {
        let mut all = [Variant::OpenLoop; CONTROLLERS.len()];
        let mut i = 0;
        while i < all.len() {
            all[i] = CONTROLLERS[i].variant;
            i += 1;
        }
        all
    };

    /// Its row of the registry.
    pub const fn entry(self) -> &'static ControllerEntry {
        &CONTROLLERS[self as usize]
    }

    /// The name in files, on the command line and in the tables.
    pub const fn as_str(self) -> &'static str {
        self.entry().name
    }

    pub fn parse(s: &str) -> Option<Variant> {
        CONTROLLERS.iter().find(|c| c.name == s).map(|c| c.variant)
    }

    /// Its colour in every figure (sRGB).
    pub const fn colour(self) -> (u8, u8, u8) {
        self.entry().colour
    }

    pub const fn switch_policy(self) -> SwitchPolicy {
        self.entry().switch
    }

    /// The intermediate mode's state source (`None`: the variant has no intermediate mode).
    pub const fn intermediate_source(self) -> Option<IntermediateSource> {
        self.entry().intermediate
    }

    pub fn has_intermediate_mode(self) -> bool {
        self.switch_policy() == SwitchPolicy::ViaIntermediate
    }

    /// The names, comma-separated (for messages).
    pub fn names() -> String {
        Variant::ALL.map(Variant::as_str).join(", ")
    }
}

impl Default for Variant {
    /// The first row (`open-loop`, the thesis's default).
    fn default() -> Self {
        CONTROLLERS[0].variant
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
