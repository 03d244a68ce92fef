//! The figures of a report page: `refspread plot`'s own output for the sweep folder (one
//! folder of figures per scenario file, plus the figures drawn across files), each embedded in
//! the smaller of its two formats — inline SVG, or the PNG as a `data:` URI.

use crate::plot::{self, Format, FIGURES};
use anyhow::{Context, Result};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One embedded figure.
#[derive(Clone, Debug)]
pub struct Embedded {
    /// File stem (`sweep_outcomes`, `robustness_map_no-rs`, …).
    pub stem: String,
    /// The catalog's caption (with the thesis figure, where it reproduces one).
    pub caption: String,
    /// `svg` or `png`.
    pub format: &'static str,
    /// The HTML that shows it (an `<svg>` element or an `<img>`).
    pub html: String,
    /// Whether the page embeds it (false: left out to keep the page within its size limit).
    pub kept: bool,
}

/// The figures of a sweep, by where they belong.
#[derive(Debug, Default)]
pub struct Figures {
    /// Per scenario file (its name).
    pub by_file: BTreeMap<String, Vec<Embedded>>,
    /// Drawn across the scenario files.
    pub across: Vec<Embedded>,
    /// Figures `plot` did not draw: `(name, reason)`.
    pub skipped: Vec<(String, String)>,
    pub notes: Vec<String>,
    /// `plot` drew no folder per file for a sweep of several files: the figures across the
    /// files then pool the files' runs (not only those that compare the files by design).
    pub pooled: bool,
}

/// A folder removed when dropped.
struct TempDir(PathBuf);

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// The folder `plot` draws a scenario file's figures into (its name, anything but letters,
/// digits, `-`, `_` and `.` replaced).
fn folder_name(scenario: &str) -> String {
    scenario
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "-_.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Standard base64 (RFC 4648, with padding).
pub fn base64(bytes: &[u8]) -> String {
    const ABC: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let n = (c[0] as u32) << 16
            | (*c.get(1).unwrap_or(&0) as u32) << 8
            | *c.get(2).unwrap_or(&0) as u32;
        for k in 0..4 {
            if k <= c.len() {
                out.push(ABC[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// The catalog row of a file stem: the longest figure name it starts with.
fn caption(stem: &str) -> String {
    FIGURES
        .iter()
        .filter(|s| stem == s.name || stem.starts_with(&format!("{}_", s.name)))
        .max_by_key(|s| s.name.len())
        .map_or_else(
            || stem.to_string(),
            |s| {
                if s.thesis.is_empty() {
                    s.caption.to_string()
                } else {
                    format!("{} ({})", s.caption, s.thesis)
                }
            },
        )
}

/// An SVG made fit to sit inline in the page: without its XML namespace (implied in HTML) and
/// with its ids prefixed by `prefix`, so that figures cannot take each other's.
fn inline_svg(svg: &str, prefix: &str) -> String {
    let svg = svg.trim_start_matches(|c: char| c != '<').replacen(
        " xmlns=\"http://www.w3.org/2000/svg\"",
        "",
        1,
    );
    let svg = match svg.find("<svg") {
        Some(i) => &svg[i..],
        None => &svg,
    };
    if svg.contains("id=\"") {
        svg.replace("id=\"", &format!("id=\"{prefix}"))
            .replace("url(#", &format!("url(#{prefix}"))
            .replace("href=\"#", &format!("href=\"#{prefix}"))
    } else {
        svg.to_string()
    }
}

/// One figure from its `.svg` and `.png` files (either may be missing): the smaller of the
/// inline SVG and the PNG's `data:` URI, chosen by the files' sizes before either is read (a
/// scatter of many thousand runs makes SVGs of hundreds of MB).
fn embed(stem: &str, svg: Option<&Path>, png: Option<&Path>, id: usize) -> Result<Embedded> {
    let size = |p: Option<&Path>| p.and_then(|p| std::fs::metadata(p).ok()).map(|m| m.len());
    let as_png = match (size(svg), size(png)) {
        (Some(s), Some(p)) => p.div_ceil(3) * 4 < s,
        (s, _) => s.is_none(),
    };
    let (format, html) = match (svg, png) {
        (_, Some(p)) if as_png => {
            let b = std::fs::read(p).with_context(|| format!("cannot read {}", p.display()))?;
            let alt = crate::replay::html_escape(&caption(stem));
            let img = format!(
                "<img alt=\"{alt}\" src=\"data:image/png;base64,{}\">",
                base64(&b)
            );
            ("png", img)
        }
        (Some(p), _) => {
            let text = std::fs::read_to_string(p)
                .with_context(|| format!("cannot read {}", p.display()))?;
            ("svg", inline_svg(&text, &format!("f{id}-")))
        }
        _ => anyhow::bail!("figure {stem}: neither an SVG nor a PNG file"),
    };
    Ok(Embedded {
        stem: stem.to_string(),
        caption: caption(stem),
        format,
        html,
        kept: true,
    })
}

/// The files `plot` drew under `root`, keyed by (folder below `root`, catalog row, stem), so
/// that they come in catalog order per folder: `[svg, png]` per figure.
fn collect(
    drawn: &[PathBuf],
    root: &Path,
) -> BTreeMap<(String, usize, String), [Option<PathBuf>; 2]> {
    let order = |stem: &str| {
        FIGURES
            .iter()
            .enumerate()
            .filter(|(_, s)| stem == s.name || stem.starts_with(&format!("{}_", s.name)))
            .max_by_key(|(_, s)| s.name.len())
            .map_or(FIGURES.len(), |(i, _)| i)
    };
    let mut by: BTreeMap<(String, usize, String), [Option<PathBuf>; 2]> = BTreeMap::new();
    for f in drawn {
        let (Some(stem), Some(ext)) = (f.file_stem(), f.extension()) else {
            continue;
        };
        let stem = stem.to_string_lossy().into_owned();
        let folder = f
            .parent()
            .and_then(|p| p.strip_prefix(root).ok())
            .map(|p| p.to_string_lossy().into_owned())
            .unwrap_or_default();
        let slot = match ext.to_str() {
            Some("svg") => 0,
            Some("png") => 1,
            _ => continue,
        };
        let k = order(&stem);
        by.entry((folder, k, stem)).or_default()[slot] = Some(f.clone());
    }
    by
}

impl Figures {
    /// Keeps the figures, in page order (file by file, then those across files), whose
    /// embedded size still fits in `budget` bytes, leaving out those that do not.
    pub fn fit(&mut self, page_order: &[String], mut budget: usize) {
        let mut keep = |v: &mut Vec<Embedded>| {
            for e in v {
                e.kept = e.html.len() <= budget;
                if e.kept {
                    budget -= e.html.len();
                }
            }
        };
        for name in page_order {
            if let Some(v) = self.by_file.get_mut(name) {
                keep(v);
            }
        }
        keep(&mut self.across);
    }

    /// Figures embedded.
    pub fn kept(&self) -> usize {
        self.by_file
            .values()
            .chain(std::iter::once(&self.across))
            .flatten()
            .filter(|e| e.kept)
            .count()
    }
}

/// The scenario file a figure drawn into `folder` (below `plot`'s output folder) belongs to:
/// the file whose folder it is, or the only file of a one-file sweep for the top folder; `None`
/// for a figure drawn across the files.
fn owner(folder: &str, scenarios: &[String]) -> Option<String> {
    match (folder, scenarios) {
        ("", [only]) => Some(only.clone()),
        ("", _) => None,
        (f, _) => scenarios.iter().find(|s| folder_name(s) == f).cloned(),
    }
}

/// Draws the figures of the sweep folder `dir` with `refspread plot` into a temporary folder
/// beside `out` and embeds them; `scenarios` are the sweep's scenario files in page order.
pub fn draw(dir: &Path, out: &Path, scenarios: &[String]) -> Result<Figures> {
    let parent = out
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let tmp = TempDir(parent.join(format!(".report-figures-{}", std::process::id())));
    let _ = std::fs::remove_dir_all(&tmp.0);
    let r = plot::plot_dir_report_with(dir, &tmp.0, Format::Both, &plot::Options::default())?;
    let mut figs = Figures {
        skipped: r.skipped,
        notes: r.notes,
        ..Figures::default()
    };
    for (id, ((folder, _, stem), [svg, png])) in collect(&r.files, &tmp.0).into_iter().enumerate() {
        let e = embed(&stem, svg.as_deref(), png.as_deref(), id)?;
        match owner(&folder, scenarios) {
            Some(name) => figs.by_file.entry(name).or_default().push(e),
            None => figs.across.push(e),
        }
    }
    figs.pooled = scenarios.len() > 1 && figs.by_file.is_empty() && !figs.across.is_empty();
    Ok(figs)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_is_rfc_4648() {
        for (raw, enc) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(raw.as_bytes()), enc);
        }
        assert_eq!(base64(&[0xff, 0xfe, 0x00]), "//4A");
    }

    #[test]
    fn figures_go_to_their_file_in_catalog_order() {
        let root = Path::new("/o");
        let scen = vec!["impact-timing".to_string(), "my file".to_string()];
        let drawn: Vec<PathBuf> = [
            "/o/impact-timing/sweep_outcomes.svg",
            "/o/impact-timing/ref_ante_position.png",
            "/o/impact-timing/sweep_outcomes.png",
            "/o/my_file/paired_difference.svg",
            "/o/skin_feasibility.png",
            "/o/notes.txt",
        ]
        .iter()
        .map(PathBuf::from)
        .collect();
        let c = collect(&drawn, root);
        let keys: Vec<(String, String)> =
            c.keys().map(|(f, _, s)| (f.clone(), s.clone())).collect();
        assert_eq!(
            keys,
            [
                ("", "skin_feasibility"),
                ("impact-timing", "ref_ante_position"),
                ("impact-timing", "sweep_outcomes"),
                ("my_file", "paired_difference"),
            ]
            .map(|(a, b)| (a.to_string(), b.to_string()))
        );
        let both = &c[&("impact-timing".into(), 0, "ref_ante_position".into())];
        assert!(both[0].is_none() && both[1].is_some());
        assert_eq!(
            owner("impact-timing", &scen).as_deref(),
            Some("impact-timing")
        );
        assert_eq!(owner("my_file", &scen).as_deref(), Some("my file"));
        assert_eq!(owner("", &scen), None);
        assert_eq!(owner("", &scen[..1]).as_deref(), Some("impact-timing"));
        assert_eq!(caption("robustness_map_no-rs"), caption("robustness_map"));
    }

    #[test]
    fn inline_svgs_lose_the_namespace_and_keep_their_ids_apart() {
        let svg = "<?xml version=\"1.0\"?>\n<svg width=\"10\" xmlns=\"http://www.w3.org/2000/svg\"><defs><pattern id=\"h\"/></defs><rect fill=\"url(#h)\"/><use href=\"#h\"/></svg>";
        let s = inline_svg(svg, "f3-");
        assert!(s.starts_with("<svg width"));
        assert!(!s.contains("http"));
        assert!(
            s.contains("id=\"f3-h\"") && s.contains("url(#f3-h)") && s.contains("href=\"#f3-h\"")
        );
    }
}
