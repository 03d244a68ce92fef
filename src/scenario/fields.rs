//! The scenario field table: one [`FieldSpec`] (type, unit, default, allowed range, doc line)
//! per field of the numeric sections `[timing]`, `[setup]`, `[gains]` and `[perturbations]`.
//!
//! The `section!` macro declares a section's struct and its table from one list, so the
//! serde schema, the axis list ([`ScenarioT::map`](super::ScenarioT::map) visits the fields in
//! table order), the range checks ([`FieldSpec::check`]), the `[setup]` → [`SceneConfig`]
//! mapping ([`SceneLink`]) and the field reference of `scenarios/README.md` ([`markdown`]) all
//! come from it. Rules that relate several fields are checked in `check.rs`; their text is the
//! spec's [`Allowed::Rule`] or `note`.

use super::check::{fe, FieldError};
use crate::scene::SceneConfig;

/// The type of a field as a file writes it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// A number or a list of numbers (a sweep axis).
    Num,
    /// An integer-valued number (or a list: a sweep axis).
    Int,
    /// An array of 3 numbers (not sweepable).
    Vec3,
    /// `true` or `false`.
    Bool,
}

impl Kind {
    fn name(self) -> &'static str {
        match self {
            Kind::Num => "num",
            Kind::Int => "int",
            Kind::Vec3 => "vec3",
            Kind::Bool => "bool",
        }
    }
}

/// The values a field accepts (a vec3: each element).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Allowed {
    /// `lo < x ≤ hi` (`lo_open`) or `lo ≤ x ≤ hi`; `what` names the quantity in errors.
    Range {
        lo: f64,
        hi: f64,
        lo_open: bool,
        what: &'static str,
    },
    /// An integer in `[lo, hi]`.
    Int { lo: f64, hi: f64 },
    /// A finite number; its relation to other fields (this text) is checked in `check.rs`.
    Rule(&'static str),
    /// Anything of the type (`bool`).
    Any,
}

/// A closed range `[lo, hi]` named `what` in errors.
pub const fn closed(lo: f64, hi: f64, what: &'static str) -> Allowed {
    Allowed::Range {
        lo,
        hi,
        lo_open: false,
        what,
    }
}

/// A half-open range `(lo, hi]` named `what` in errors.
pub const fn open(lo: f64, hi: f64, what: &'static str) -> Allowed {
    Allowed::Range {
        lo,
        hi,
        lo_open: true,
        what,
    }
}

/// The default of a field that a file may omit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DefaultValue {
    /// The field must be given.
    Required,
    /// This number (the serde default; a test checks that they agree).
    Value(f64),
    /// This flag (the serde default of a `bool` field; checked like `Value`).
    Flag(bool),
    /// From [`SceneConfig::default`] through the field's [`SceneLink`].
    Scene,
    /// Derived from other fields (the text says how).
    Derived(&'static str),
}

/// A field value of a resolved section, for checks and the scene mapping.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Value {
    Num(f64),
    Vec3([f64; 3]),
    Bool(bool),
    /// An optional field that is not given.
    Absent,
}

/// How a `[setup]` field reads and sets its [`SceneConfig`] field.
#[derive(Clone, Copy, Debug)]
pub struct SceneLink {
    pub get: fn(&SceneConfig) -> Value,
    pub set: fn(&mut SceneConfig, Value),
}

/// One field of a section.
#[derive(Clone, Copy, Debug)]
pub struct FieldSpec {
    /// Field name inside its section (`box_mass`); set by `section!`.
    pub key: &'static str,
    pub kind: Kind,
    /// Unit for the README (`–`: dimensionless).
    pub unit: &'static str,
    pub default: DefaultValue,
    pub allowed: Allowed,
    /// A further rule (checked in `check.rs`) for the README's allowed column.
    pub note: &'static str,
    /// One-line meaning.
    pub doc: &'static str,
    /// `[setup]` only: the scene field it sets.
    pub scene: Option<SceneLink>,
}

impl FieldSpec {
    /// A spec; `key` is filled in by `section!`.
    pub const fn new(
        kind: Kind,
        unit: &'static str,
        default: DefaultValue,
        allowed: Allowed,
    ) -> Self {
        FieldSpec {
            key: "",
            kind,
            unit,
            default,
            allowed,
            note: "",
            doc: "",
            scene: None,
        }
    }

    pub const fn doc(mut self, doc: &'static str) -> Self {
        self.doc = doc;
        self
    }

    pub const fn note(mut self, note: &'static str) -> Self {
        self.note = note;
        self
    }

    pub const fn scene(mut self, link: SceneLink) -> Self {
        self.scene = Some(link);
        self
    }

    pub const fn key(mut self, key: &'static str) -> Self {
        self.key = key;
        self
    }

    /// Check a value of this field at `path` (a vec3 element by element, `path[i]`).
    pub fn check(&self, path: &str, v: Value) -> Result<(), FieldError> {
        match v {
            Value::Num(x) => self.check_num(path, x),
            Value::Vec3(a) => a
                .iter()
                .enumerate()
                .try_for_each(|(i, x)| self.check_num(&format!("{path}[{i}]"), *x)),
            Value::Bool(_) | Value::Absent => Ok(()),
        }
    }

    fn check_num(&self, path: &str, x: f64) -> Result<(), FieldError> {
        match self.allowed {
            Allowed::Range {
                lo,
                hi,
                lo_open,
                what,
            } => range(path, x, lo, hi, lo_open, what),
            Allowed::Int { lo, hi } if !(x.fract() == 0.0 && (lo..=hi).contains(&x)) => Err(fe(
                path,
                format!("expected an integer in [{lo}, {hi}], got {x}"),
            )),
            Allowed::Rule(_) if !x.is_finite() => {
                Err(fe(path, format!("expected a finite number, got {x}")))
            }
            _ => Ok(()),
        }
    }
}

/// `x` finite and in `(lo, hi]` (`lo_open`) or `[lo, hi]`, else the error names `what`.
pub fn range(
    path: &str,
    x: f64,
    lo: f64,
    hi: f64,
    lo_open: bool,
    what: &str,
) -> Result<(), FieldError> {
    let ok_lo = if lo_open { x > lo } else { x >= lo };
    if x.is_finite() && ok_lo && x <= hi {
        Ok(())
    } else {
        let l = if lo_open { "(" } else { "[" };
        Err(fe(
            path,
            format!("expected {what} in {l}{lo}, {hi}], got {x}"),
        ))
    }
}

/// Declares a section struct (generic over the number type `N`: `Num` in a file, `f64`
/// resolved) and its field table. Each field: attributes (serde defaults), `name: Type =>
/// leaf, spec;` where `leaf` says how the field maps between number types: `num` (`N`), `opt`
/// (`Option<N>`) or `copy` (a vector or flag, not sweepable). The struct gets
/// `FIELDS` (table order = declaration order = axis order; the fields' documentation), `map`
/// and `values`.
macro_rules! section {
    (
        $(#[$smeta:meta])*
        pub struct $name:ident {
            $(
                $(#[$fmeta:meta])*
                $field:ident : $ty:ty => $leaf:ident, $spec:expr;
            )*
        }
    ) => {
        $(#[$smeta])*
        #[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
        #[serde(
            deny_unknown_fields,
            bound(deserialize = "N: Deserialize<'de> + From<f64> + Default")
        )]
        pub struct $name<N = f64> {
            $( $(#[$fmeta])* pub $field: $ty, )*
        }

        impl $name<f64> {
            /// The field table of this section, in declaration (= axis) order.
            pub const FIELDS: &'static [FieldSpec] = &[ $( $spec.key(stringify!($field)) ),* ];

            /// Every field's spec and value, in table order.
            pub fn values(&self) -> impl Iterator<Item = (&'static FieldSpec, Value)> {
                Self::FIELDS
                    .iter()
                    .zip([ $( section!(@value $leaf, self.$field) ),* ])
            }
        }

        impl<N> $name<N> {
            /// Map every numeric field (with its path under `p`) to another number type.
            pub(super) fn map<M>(&self, p: &str, f: super::F<N, M>) -> $name<M> {
                $name {
                    $( $field: section!(@map $leaf, self.$field, join(p, stringify!($field)), f), )*
                }
            }
        }
    };
    (@map num, $v:expr, $p:expr, $f:ident) => { $f(&$p, &$v) };
    (@map opt, $v:expr, $p:expr, $f:ident) => { $v.as_ref().map(|x| $f(&$p, x)) };
    (@map copy, $v:expr, $p:expr, $f:ident) => { $v.clone() };
    (@value num, $v:expr) => { Value::Num($v) };
    (@value opt, $v:expr) => { $v.map_or(Value::Absent, Value::Num) };
    (@value copy, $v:expr) => { $crate::scenario::fields::IntoValue::value(&$v) };
}
pub(crate) use section;

/// The [`Value`] of a `copy` field.
pub trait IntoValue {
    fn value(&self) -> Value;
}

impl IntoValue for [f64; 3] {
    fn value(&self) -> Value {
        Value::Vec3(*self)
    }
}

impl<T: IntoValue> IntoValue for Option<T> {
    fn value(&self) -> Value {
        self.as_ref().map_or(Value::Absent, T::value)
    }
}

impl IntoValue for bool {
    fn value(&self) -> Value {
        Value::Bool(*self)
    }
}

/// One numeric section of a scenario file.
#[derive(Clone, Copy, Debug)]
pub struct Section {
    /// Path prefix of its fields (`setup`; `gains.<task>` for the gains).
    pub path: &'static str,
    /// Heading of its README table.
    pub title: &'static str,
    /// Text under the heading.
    pub intro: &'static str,
    pub fields: &'static [FieldSpec],
}

/// A number for the README: `−` for minus, powers of ten from 10⁴ on as `10ⁿ`.
fn num(x: f64) -> String {
    const SUP: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let e = x.abs().log10();
    if x < 0.0 {
        format!("−{}", num(-x))
    } else if e >= 4.0 && e.fract() == 0.0 {
        let digits: String = (e as u32)
            .to_string()
            .bytes()
            .map(|d| SUP[(d - b'0') as usize])
            .collect();
        format!("10{digits}")
    } else {
        format!("{x}")
    }
}

fn show(v: Value) -> String {
    match v {
        Value::Num(x) => num(x),
        Value::Vec3(a) => format!("[{}, {}, {}]", num(a[0]), num(a[1]), num(a[2])),
        Value::Bool(b) => b.to_string(),
        Value::Absent => "none".into(),
    }
}

fn default_text(s: &FieldSpec) -> String {
    match s.default {
        DefaultValue::Required => "required".into(),
        DefaultValue::Value(x) if s.kind == Kind::Vec3 => show(Value::Vec3([x; 3])),
        DefaultValue::Value(x) => num(x),
        DefaultValue::Flag(b) => b.to_string(),
        DefaultValue::Derived(t) => t.into(),
        DefaultValue::Scene => match s.scene {
            Some(l) => show((l.get)(&SceneConfig::default())),
            None => "–".into(),
        },
    }
}

fn allowed_text(s: &FieldSpec) -> String {
    let each = if s.kind == Kind::Vec3 { "each " } else { "" };
    let base = match s.allowed {
        Allowed::Range {
            lo, hi, lo_open, ..
        } => format!(
            "{each}{}{}, {}]",
            if lo_open { "(" } else { "[" },
            num(lo),
            num(hi)
        ),
        Allowed::Int { lo, hi } => format!("integer in [{}, {}]", num(lo), num(hi)),
        Allowed::Rule(t) => t.into(),
        Allowed::Any => "–".into(),
    };
    match s.note {
        "" => base,
        n => format!("{base}; {n}"),
    }
}

/// The markdown field reference of the numeric sections (the part of `scenarios/README.md`
/// between the `fields:begin` and `fields:end` markers).
pub fn markdown() -> String {
    let mut out = String::new();
    for sec in super::SECTIONS {
        out += &format!("### {}\n\n", sec.title);
        if !sec.intro.is_empty() {
            out += &format!("{}\n\n", sec.intro);
        }
        out += "| field | type | meaning | unit | default | allowed |\n";
        out += "|---|---|---|---|---|---|\n";
        for s in sec.fields {
            out += &format!(
                "| `{}` | {} | {} | {} | {} | {} |\n",
                s.key,
                s.kind.name(),
                s.doc,
                s.unit,
                default_text(s),
                allowed_text(s)
            );
        }
        out += "\n";
    }
    out
}
