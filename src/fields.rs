//! The field table: one [`FieldSpec`] (type, unit, default, allowed range, doc line) per
//! numeric settings field, and the `section!` macro that declares a settings struct together
//! with its table.
//!
//! A settings struct is generic over its number type: `Timing<Num>` as a scenario file writes
//! it (a number or a sweep axis), `Timing<f64>` resolved. Its owner declares it with `section!`
//! (the controller's in [`crate::control::settings`], the scene's, the perturbations' and the
//! faults' in [`crate::scenario`]), so that the serde schema, the axis list (`map` visits the
//! fields in table order), the range checks ([`FieldSpec::check`]), the `[setup]` →
//! [`SceneConfig`] mapping ([`SceneLink`]) and the field reference of `scenarios/README.md`
//! all come from one list. Rules that relate several fields are checked in
//! `scenario/validate.rs`; their text is the spec's [`Allowed::Rule`] or `note`.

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
    /// The type name in the field reference (`num`, `int`, `vec3`, `bool`).
    pub fn name(self) -> &'static str {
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
    /// A finite number; its relation to other fields (this text) is checked in `scenario/validate.rs`.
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
    /// A further rule (checked in `scenario/validate.rs`) for the README's allowed column.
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

    /// A number field (a sweep axis when a file gives a list).
    pub const fn num(unit: &'static str, default: DefaultValue, allowed: Allowed) -> Self {
        Self::new(Kind::Num, unit, default, allowed)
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
        #[derive(Debug, Clone, serde::Deserialize, serde::Serialize, PartialEq)]
        #[serde(
            deny_unknown_fields,
            bound(deserialize = "N: serde::Deserialize<'de> + From<f64> + Default")
        )]
        pub struct $name<N = f64> {
            $( $(#[$fmeta])* pub $field: $ty, )*
        }

        impl $name<f64> {
            /// The field table of this section, in declaration (= axis) order.
            pub const FIELDS: &'static [$crate::fields::FieldSpec] = &[ $( $spec.key(stringify!($field)) ),* ];

            /// Every field's spec and value, in table order.
            pub fn values(
                &self,
            ) -> impl Iterator<Item = (&'static $crate::fields::FieldSpec, $crate::fields::Value)> {
                Self::FIELDS
                    .iter()
                    .zip([ $( $crate::fields::section!(@value $leaf, self.$field) ),* ])
            }
        }

        impl<N> $name<N> {
            /// Map every numeric field (with its path under `p`) to another number type.
            pub fn map<M>(&self, p: &str, f: $crate::fields::MapFn<N, M>) -> $name<M> {
                $name {
                    $( $field: $crate::fields::section!(@map $leaf, self.$field, $crate::fields::join(p, stringify!($field)), f), )*
                }
            }
        }
    };
    (@map num, $v:expr, $p:expr, $f:ident) => { $f(&$p, &$v) };
    (@map opt, $v:expr, $p:expr, $f:ident) => { $v.as_ref().map(|x| $f(&$p, x)) };
    (@map copy, $v:expr, $p:expr, $f:ident) => { $v.clone() };
    (@value num, $v:expr) => { $crate::fields::Value::Num($v) };
    (@value opt, $v:expr) => { $v.map_or($crate::fields::Value::Absent, $crate::fields::Value::Num) };
    (@value copy, $v:expr) => { $crate::fields::IntoValue::value(&$v) };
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

/// A validation failure: the field path and what was expected (with the value found).
#[derive(Debug, Clone, PartialEq)]
pub struct FieldError {
    pub path: String,
    pub expected: String,
}

/// A [`FieldError`] at `path`.
pub fn fe(path: &str, expected: String) -> FieldError {
    FieldError {
        path: path.to_string(),
        expected,
    }
}

/// `prefix.key` (`key` alone under the empty prefix): a field path.
pub fn join(prefix: &str, key: &str) -> String {
    if prefix.is_empty() {
        key.to_string()
    } else {
        format!("{prefix}.{key}")
    }
}

/// A function of a numeric field (its path and value), mapped over a settings struct.
pub type MapFn<'a, N, M> = &'a mut dyn FnMut(&str, &N) -> M;
