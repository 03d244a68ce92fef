//! The reference-spreading variants of the study (thesis sec 3.4, 4.x) and the two axes they
//! differ on: when the controller leaves the ante-impact mode for the post-impact one
//! ([`SwitchPolicy`]) and, with an intermediate mode, which joint state its QP runs on
//! ([`IntermediateSource`]).

use std::fmt;
use std::str::FromStr;

/// Reference-spreading variants compared in the study. They differ only from the first impact
/// on (the intermediate and post-impact modes, sec 3.4.3–3.4.4).
#[derive(
    Clone,
    Copy,
    Debug,
    PartialEq,
    Eq,
    Hash,
    Default,
    serde::Serialize,
    serde::Deserialize,
    clap::ValueEnum,
)]
#[serde(rename_all = "kebab-case")]
pub enum Variant {
    /// Intermediate mode: the ante-impact QP on a reference joint state integrated from its own
    /// q̈ (sec 3.4.3, open loop).
    #[default]
    OpenLoop,
    /// Intermediate mode: the ante-impact QP on the measured q with the reference q̇.
    PartialOpenLoop,
    /// No reference spreading: references and QP switch from ante to post at the nominal τ,
    /// whatever the contacts do.
    NoRs,
    /// Reference spreading without an intermediate mode: straight to post at the first impact.
    RsNoIntermediate,
    /// Intermediate mode: the ante-impact QP on the measured state without the feedback terms
    /// (eq 3.80).
    Feedforward,
}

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

impl Variant {
    pub const ALL: [Variant; 5] = [
        Variant::OpenLoop,
        Variant::PartialOpenLoop,
        Variant::NoRs,
        Variant::RsNoIntermediate,
        Variant::Feedforward,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            Variant::OpenLoop => "open-loop",
            Variant::PartialOpenLoop => "partial-open-loop",
            Variant::NoRs => "no-rs",
            Variant::RsNoIntermediate => "rs-no-intermediate",
            Variant::Feedforward => "feedforward",
        }
    }

    pub fn parse(s: &str) -> Option<Variant> {
        Variant::ALL.into_iter().find(|v| v.as_str() == s)
    }

    pub fn switch_policy(self) -> SwitchPolicy {
        match self {
            Variant::NoRs => SwitchPolicy::AtNominalTau,
            Variant::RsNoIntermediate => SwitchPolicy::AtFirstImpact,
            Variant::OpenLoop | Variant::PartialOpenLoop | Variant::Feedforward => {
                SwitchPolicy::ViaIntermediate
            }
        }
    }

    /// The intermediate mode's state source (`None`: the variant has no intermediate mode).
    pub fn intermediate_source(self) -> Option<IntermediateSource> {
        match self {
            Variant::OpenLoop => Some(IntermediateSource::OpenLoop),
            Variant::PartialOpenLoop => Some(IntermediateSource::PartialOpenLoop),
            Variant::Feedforward => Some(IntermediateSource::Feedforward),
            Variant::NoRs | Variant::RsNoIntermediate => None,
        }
    }

    pub fn has_intermediate_mode(self) -> bool {
        self.switch_policy() == SwitchPolicy::ViaIntermediate
    }
}

impl fmt::Display for Variant {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A name that is not one of [`Variant::ALL`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UnknownVariant(pub String);

impl fmt::Display for UnknownVariant {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let names: Vec<_> = Variant::ALL.iter().map(|v| v.as_str()).collect();
        write!(
            f,
            "unknown variant `{}`: expected one of {}",
            self.0,
            names.join(", ")
        )
    }
}

impl std::error::Error for UnknownVariant {}

impl FromStr for Variant {
    type Err = UnknownVariant;
    fn from_str(s: &str) -> Result<Variant, UnknownVariant> {
        Variant::parse(s).ok_or_else(|| UnknownVariant(s.to_string()))
    }
}
