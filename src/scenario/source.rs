//! Reading scenario files: TOML syntax checks with line/column, `base = "..."` inheritance
//! (deep merge), and mapping byte spans to field paths and field paths back to file locations.

use crate::fields::join;
use anyhow::{anyhow, bail, Result};
use std::ops::Range;
use std::path::{Path, PathBuf};
use toml::de::{DeTable, DeValue};

/// One file of a scenario (the file itself, then its bases).
#[derive(Debug, Clone)]
pub struct Source {
    pub origin: String,
    pub text: String,
}

/// The merged document of a scenario file and its bases.
#[derive(Debug, Clone)]
pub struct Document {
    /// The file first, then its bases (nearest first).
    pub sources: Vec<Source>,
    /// The merged TOML text that is deserialized (the file's own text when it has no base).
    pub text: String,
}

const MAX_BASE_DEPTH: usize = 8;

/// 1-based line and column of a byte offset.
pub fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let col = before
        .rsplit('\n')
        .next()
        .map(|s| s.chars().count())
        .unwrap_or(0)
        + 1;
    (line, col)
}

fn syntax_check(origin: &str, text: &str) -> Result<()> {
    if let Err(e) = DeTable::parse(text) {
        let at = e.span().map(|s| s.start).unwrap_or(text.len());
        let (l, c) = line_col(text, at);
        let msg = e.message().trim().to_string();
        let field = field_near(text, at);
        return Err(anyhow!(
            "{origin}:{l}:{c}: field `{field}`: TOML syntax error: {msg}"
        ));
    }
    Ok(())
}

/// The field a syntax error at byte `at` is in, read from the lines up to it (the text does not
/// parse): the key of its line under the last table header, else that header, else the last key
/// before it; `(top level)` before any.
fn field_near(text: &str, at: usize) -> String {
    let bare = |c: char| c.is_ascii_alphanumeric() || "_-.\"' ".contains(c);
    let key_of = |line: &str| {
        let (k, _) = line.split_once('=')?;
        let k = k.trim();
        (!k.is_empty() && k.chars().all(bare)).then(|| k.replace(['"', '\'', ' '], ""))
    };
    let (mut header, mut last) = (String::new(), None);
    let line_no = text[..at.min(text.len())].matches('\n').count();
    for (i, line) in text.lines().enumerate() {
        let t = line.trim();
        let here = if let Some(h) = t.strip_prefix('[') {
            let h = h.trim_start_matches('[');
            let name = h.split(']').next().unwrap_or("").trim();
            if !name.is_empty() && name.chars().all(bare) {
                header = name.replace(['"', '\'', ' '], "");
            }
            Some(header.clone())
        } else {
            key_of(t).map(|k| join(&header, &k))
        };
        if i == line_no {
            if let Some(f) = here.or(last).filter(|f: &String| !f.is_empty()) {
                return f;
            }
            break;
        }
        if here.is_some() && !t.starts_with('[') {
            last = here;
        }
    }
    if header.is_empty() {
        "(top level)".into()
    } else {
        header
    }
}

/// A value error of `text` (from its span) with file, line, column and field.
fn value_error(origin: &str, text: &str, e: &toml::de::Error) -> anyhow::Error {
    let msg = e.message().trim();
    match e.span() {
        Some(s) => {
            let (l, c) = line_col(text, s.start);
            let field = path_at(text, &s).unwrap_or_else(|| field_near(text, s.start));
            anyhow!("{origin}:{l}:{c}: field `{field}`: {msg}")
        }
        None => anyhow!("{origin}:1:1: field `(top level)`: {msg}"),
    }
}

fn merge(base: &mut toml::Table, over: toml::Table) {
    for (k, v) in over {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

fn load_table(
    origin: &str,
    text: &str,
    dir: &Path,
    depth: usize,
    sources: &mut Vec<Source>,
) -> Result<toml::Table> {
    syntax_check(origin, text)?;
    sources.push(Source {
        origin: origin.to_string(),
        text: text.to_string(),
    });
    let mut table: toml::Table = toml::from_str(text).map_err(|e| value_error(origin, text, &e))?;
    let Some(base) = table.remove("base") else {
        return Ok(table);
    };
    let loc = locate_in(text, "base")
        .map(|(l, c)| format!("{l}:{c}:"))
        .unwrap_or_default();
    let toml::Value::String(rel) = base else {
        bail!("{origin}:{loc} field `base`: expected the path of a base scenario file (a string)");
    };
    if depth >= MAX_BASE_DEPTH {
        bail!("{origin}:{loc} field `base`: expected at most {MAX_BASE_DEPTH} levels of base files (a cycle?)");
    }
    let path: PathBuf = dir.join(&rel);
    let btext = std::fs::read_to_string(&path).map_err(|e| {
        anyhow!(
            "{origin}:{loc} field `base`: cannot read the base scenario file {}: {e}",
            path.display()
        )
    })?;
    let bdir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let mut merged = load_table(
        &path.display().to_string(),
        &btext,
        &bdir,
        depth + 1,
        sources,
    )?;
    merge(&mut merged, table);
    Ok(merged)
}

impl Document {
    /// Read `text` (from `origin`; bases are resolved relative to `dir`).
    pub fn new(origin: &str, text: &str, dir: &Path) -> Result<Document> {
        let mut sources = Vec::new();
        let table = load_table(origin, text, dir, 0, &mut sources)?;
        let text = if sources.len() == 1 {
            text.to_string()
        } else {
            toml::to_string(&table)
                .map_err(|e| anyhow!("{origin}: cannot merge with its base: {e}"))?
        };
        Ok(Document { sources, text })
    }

    /// The file name to report for a field, with its line and column where it is defined.
    pub fn where_is(&self, path: &str) -> String {
        for s in &self.sources {
            if let Some((l, c)) = locate_in(&s.text, path) {
                return format!("{}:{l}:{c}:", s.origin);
            }
        }
        // not written anywhere (a required field left out): the top of the file
        format!("{}:1:1:", self.sources[0].origin)
    }

    /// Turn a deserialization error of `self.text` into a message naming the file, the field
    /// path and what was expected.
    pub fn de_error(&self, e: &toml::de::Error) -> anyhow::Error {
        let msg = e.message().trim().to_string();
        let path = e
            .span()
            .and_then(|s| path_at(&self.text, &s))
            .unwrap_or_default();
        if let Some(missing) = msg
            .strip_prefix("missing field `")
            .and_then(|m| m.split('`').next())
        {
            // where the field belongs: its table's header, or the top of the file
            let at = if path.is_empty() {
                format!("{}:1:1:", self.sources[0].origin)
            } else {
                self.where_is(&path)
            };
            let full = join(&path, missing);
            return anyhow!("{at} field `{full}`: missing (a required field)");
        }
        if path.is_empty() {
            return value_error(&self.sources[0].origin, &self.text, e);
        }
        if let Some(renamed) = super::renamed::message(&path, &msg) {
            let at = self.where_is(&path);
            return anyhow!("{at} field `{path}`: {renamed}");
        }
        // Exact location when the file has no base, else where the field is defined.
        let at = if self.sources.len() == 1 {
            e.span().map(|s| {
                let (l, c) = line_col(&self.text, s.start);
                format!("{}:{l}:{c}:", self.sources[0].origin)
            })
        } else {
            None
        };
        let at = at.unwrap_or_else(|| self.where_is(&path));
        anyhow!("{at} field `{path}`: {msg}")
    }
}

fn contains(outer: &Range<usize>, inner: &Range<usize>) -> bool {
    outer.start <= inner.start && inner.end <= outer.end && outer != &(0..0)
}

fn walk_value(v: &DeValue, span: &Range<usize>, prefix: &str) -> Option<String> {
    match v {
        DeValue::Table(t) => walk_table(t, span, prefix),
        DeValue::Array(a) => {
            for (i, e) in a.iter().enumerate() {
                let p = format!("{prefix}[{i}]");
                if let Some(found) = walk_value(e.get_ref(), span, &p) {
                    return Some(found);
                }
                if contains(&e.span(), span) {
                    return Some(p);
                }
            }
            None
        }
        _ => None,
    }
}

fn walk_table(t: &DeTable, span: &Range<usize>, prefix: &str) -> Option<String> {
    for (k, v) in t.iter() {
        let p = join(prefix, k.get_ref());
        if let Some(found) = walk_value(v.get_ref(), span, &p) {
            return Some(found);
        }
        if contains(&k.span(), span) || contains(&v.span(), span) {
            return Some(p);
        }
    }
    None
}

/// The field path (`setup.box_mass`, `initial_configurations.kuka1.p1[3]`) at a byte span.
pub fn path_at(text: &str, span: &Range<usize>) -> Option<String> {
    let doc = DeTable::parse(text).ok()?;
    walk_table(doc.get_ref(), span, "")
}

/// Line and column where a field path is defined in `text`.
pub fn locate_in(text: &str, path: &str) -> Option<(usize, usize)> {
    let doc = DeTable::parse(text).ok()?;
    let mut table = doc.get_ref();
    let parts: Vec<&str> = path.split('.').collect();
    for (i, part) in parts.iter().enumerate() {
        let (key, index) = match part.find('[') {
            Some(b) => (
                &part[..b],
                part[b + 1..].trim_end_matches(']').parse::<usize>().ok(),
            ),
            None => (*part, None),
        };
        let (k, v) = table.iter().find(|(k, _)| k.get_ref() == key)?;
        let last = i + 1 == parts.len();
        let mut value = v;
        if let Some(ix) = index {
            value = value.get_ref().as_array()?.get(ix)?;
        }
        if last {
            // the key (or the array element) that defines the field
            let span = if index.is_some() && value.span() != (0..0) {
                value.span()
            } else {
                k.span()
            };
            return Some(line_col(text, span.start));
        }
        table = value.get_ref().as_table()?;
    }
    None
}
