//! The field reference of `scenarios/README.md` (the part between the `fields:begin` and
//! `fields:end` markers), generated from the field tables of [`super::SECTIONS`].

use crate::fields::{Allowed, DefaultValue, FieldSpec, Kind, Value};
use crate::scene::SceneConfig;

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
