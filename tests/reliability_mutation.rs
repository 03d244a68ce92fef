//! The standing bad-input campaign: seeded mutations of every shipped scenario file (hostile
//! values, renamed, deleted, duplicated and swapped keys and lines, broken headers, truncations,
//! stray characters). Each mutant is loaded as `refspread validate` loads it: no panic, no hang
//! (10 s), every rejection names the file, a line and a field; of the accepted mutants a seeded
//! sample runs its first run in the closed loop: no panic, and an outcome as the sweep records
//! it (a runner error is the outcome `error`, listed with its message: an accepted file the
//! simulation cannot set up, e.g. an unreachable pad pose).
//!
//! Per CI run: 1000 mutants, the first run of 24 accepted ones (about 10–30 s on a 2-core VM:
//! validation takes milliseconds, a run a fraction of a second to seconds). `bench/mutation-
//! campaign.sh` runs the long campaign through the same test: `REFSPREAD_MUTATIONS` (count),
//! `REFSPREAD_MUTATION_SEED`, `REFSPREAD_MUTATION_RUNS` (accepted mutants run; `all`),
//! `REFSPREAD_MUTATION_SHOW` (rejection messages printed).

use rayon::prelude::*;
use refspread::rng::Rng;
use refspread::scenario::ScenarioFile;
use refspread::sweep::{closed_loop::ClosedLoopRunner, Plan, Runner};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::{Duration, Instant};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn env_usize(name: &str, default: usize) -> usize {
    match std::env::var(name) {
        Ok(v) if v == "all" => usize::MAX,
        Ok(v) => v
            .parse()
            .unwrap_or_else(|_| panic!("{name}={v}: expected a count")),
        Err(_) => default,
    }
}

/// Every shipped scenario file (scenarios/ and studies/: relative path, text), sorted.
fn shipped() -> Vec<(String, String)> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(dir).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|x| x == "toml") {
                out.push(p);
            }
        }
    }
    let mut v = Vec::new();
    walk(&root().join("scenarios"), &mut v);
    walk(&root().join("studies"), &mut v);
    v.sort();
    v.into_iter()
        .map(|p| {
            let rel = p.strip_prefix(root()).unwrap().display().to_string();
            (rel, std::fs::read_to_string(&p).unwrap())
        })
        .collect()
}

/// Values a hostile user might type.
const HOSTILE: &[&str] = &[
    "0",
    "-1",
    "1e9",
    "-1e9",
    "1e-300",
    "nan",
    "inf",
    "-inf",
    "1e309",
    "-0.0",
    "18446744073709551616",
    "0.5",
    "3",
    "\"\"",
    "\"x\"",
    "\"nominal\"",
    "true",
    "[]",
    "[1, 2]",
    "[nan]",
    "[0.1, 0.2, 0.3]",
    "{}",
    "{ x = 1 }",
    "1979-05-27",
    "'''",
];

/// Keys that once existed or nearly exist.
const KEYS: &[&str] = &["contact_skin", "box_mas", "seed", "variants", "base", "tau"];

fn pick<'a, T>(rng: &mut Rng, v: &'a [T]) -> &'a T {
    &v[(rng.next_u64() % v.len() as u64) as usize]
}

fn below(rng: &mut Rng, n: usize) -> usize {
    (rng.next_u64() % n.max(1) as u64) as usize
}

/// Byte ranges of the number literals in `text` (outside comments and strings, roughly).
fn numbers(text: &str) -> Vec<std::ops::Range<usize>> {
    let b = text.as_bytes();
    let mut v = Vec::new();
    let mut i = 0;
    let (mut comment, mut string) = (false, false);
    while i < b.len() {
        let c = b[i];
        match c {
            b'\n' => comment = false,
            b'#' if !string => comment = true,
            b'"' if !comment => string = !string,
            _ => {}
        }
        let starts = (c.is_ascii_digit() || c == b'-')
            && !comment
            && !string
            && (i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_'));
        if starts {
            let mut j = i + 1;
            while j < b.len() && (b[j].is_ascii_alphanumeric() || b"._+-".contains(&b[j])) {
                j += 1;
            }
            if b[i..j].iter().any(u8::is_ascii_digit) {
                v.push(i..j);
            }
            i = j;
            continue;
        }
        i += 1;
    }
    v
}

/// The lines that set a key (`key = …`), by index.
fn key_lines(lines: &[&str]) -> Vec<usize> {
    (0..lines.len())
        .filter(|&i| {
            let t = lines[i].trim_start();
            !t.starts_with('#') && !t.starts_with('[') && t.contains('=')
        })
        .collect()
}

/// One mutation of `text`, described.
fn mutate_once(text: &str, rng: &mut Rng) -> (String, String) {
    let lines: Vec<&str> = text.lines().collect();
    if lines.is_empty() {
        return (text.to_string(), "empty".into());
    }
    let keys = key_lines(&lines);
    let join = |ls: Vec<String>| ls.join("\n") + "\n";
    let owned = || lines.iter().map(|s| s.to_string()).collect::<Vec<String>>();
    match below(rng, 11) {
        0..=2 => {
            let nums = numbers(text);
            if nums.is_empty() {
                return (text.to_string(), "no number".into());
            }
            let r = pick(rng, &nums).clone();
            let old: f64 = text[r.clone()].parse().unwrap_or(1.0);
            let new = match below(rng, 3) {
                0 => format!("{}", -old),
                1 => format!("{:e}", old * [0.0, 10.0, 1e6, 1e-6][below(rng, 4)]),
                _ => pick(rng, HOSTILE).to_string(),
            };
            let desc = format!("number `{}` → `{new}`", &text[r.clone()]);
            (format!("{}{new}{}", &text[..r.start], &text[r.end..]), desc)
        }
        3 => {
            let Some(&i) = keys.get(below(rng, keys.len())) else {
                return (text.to_string(), "no key".into());
            };
            let (k, _) = lines[i].split_once('=').unwrap();
            let new = format!("{k}= {}", pick(rng, HOSTILE));
            let mut ls = owned();
            ls[i] = new.clone();
            (join(ls), format!("line {}: value → `{new}`", i + 1))
        }
        4 => {
            let Some(&i) = keys.get(below(rng, keys.len())) else {
                return (text.to_string(), "no key".into());
            };
            let (k, v) = lines[i].split_once('=').unwrap();
            let key = k.trim();
            let new_key = match below(rng, 4) {
                0 if key.len() > 1 => key[..key.len() - 1].to_string(),
                1 => format!("{key}_x"),
                2 => pick(rng, KEYS).to_string(),
                _ => key.to_uppercase(),
            };
            let mut ls = owned();
            ls[i] = format!("{new_key} ={v}");
            (
                join(ls),
                format!("line {}: key `{key}` → `{new_key}`", i + 1),
            )
        }
        5 => {
            let i = below(rng, lines.len());
            let mut ls = owned();
            ls.remove(i);
            (join(ls), format!("line {} deleted", i + 1))
        }
        6 => {
            let i = below(rng, lines.len());
            let mut ls = owned();
            ls.insert(i, lines[i].to_string());
            (join(ls), format!("line {} duplicated", i + 1))
        }
        7 => {
            let (i, j) = (below(rng, lines.len()), below(rng, lines.len()));
            let mut ls = owned();
            ls.swap(i, j);
            (join(ls), format!("lines {} and {} swapped", i + 1, j + 1))
        }
        8 => {
            let mut at = below(rng, text.len());
            while !text.is_char_boundary(at) {
                at -= 1;
            }
            (text[..at].to_string(), format!("truncated at byte {at}"))
        }
        9 => {
            let mut at = below(rng, text.len());
            while !text.is_char_boundary(at) {
                at -= 1;
            }
            let c = *pick(
                rng,
                &[
                    "[", "]", "{", "}", "=", "\"", "'", ",", "#", "\n", "\\", "x", ".",
                ],
            );
            (
                format!("{}{c}{}", &text[..at], &text[at..]),
                format!("`{}` inserted at byte {at}", c.escape_debug()),
            )
        }
        _ => {
            let heads: Vec<usize> = (0..lines.len())
                .filter(|&i| lines[i].trim_start().starts_with('['))
                .collect();
            let Some(&i) = heads.get(below(rng, heads.len())) else {
                return (text.to_string(), "no header".into());
            };
            let h = lines[i].trim();
            let name = h.trim_matches(|c| c == '[' || c == ']');
            let new = match below(rng, 4) {
                0 => format!("[{name}x]"),
                1 => format!("[{name}.extra]"),
                2 => format!("[[{name}]]"),
                _ => String::new(),
            };
            let mut ls = owned();
            ls[i] = new.clone();
            (join(ls), format!("line {}: header `{h}` → `{new}`", i + 1))
        }
    }
}

/// One to three mutations.
fn mutate(text: &str, rng: &mut Rng) -> (String, String) {
    let mut t = text.to_string();
    let mut d = Vec::new();
    for _ in 0..1 + below(rng, 3) {
        let (n, desc) = mutate_once(&t, rng);
        t = n;
        d.push(desc);
    }
    (t, d.join("; "))
}

/// Whether a rejection names a file with a line (`<file>.toml:<line>:`) and a field.
fn well_formed(msg: &str) -> bool {
    let has_line = msg.match_indices(".toml:").any(|(i, m)| {
        msg[i + m.len()..]
            .chars()
            .next()
            .is_some_and(|c| c.is_ascii_digit())
    });
    has_line && msg.contains("field `")
}

enum Verdict {
    Accepted(Box<ScenarioFile>),
    Rejected(String),
    Panicked(String),
}

/// Loads a mutant as `validate` does, in a thread (a hang is reported after 10 s).
fn load(origin: &str, text: &str) -> Option<(Verdict, Duration)> {
    let (tx, rx) = mpsc::channel();
    let (o, t) = (origin.to_string(), text.to_string());
    std::thread::spawn(move || {
        let start = Instant::now();
        let r = catch_unwind(AssertUnwindSafe(|| ScenarioFile::parse(&t, &o)));
        let v = match r {
            Ok(Ok(f)) => Verdict::Accepted(Box::new(f)),
            Ok(Err(e)) => Verdict::Rejected(format!("{e:#}")),
            Err(p) => Verdict::Panicked(
                p.downcast_ref::<String>()
                    .cloned()
                    .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default(),
            ),
        };
        let _ = tx.send((v, start.elapsed()));
    });
    rx.recv_timeout(Duration::from_secs(10)).ok()
}

#[test]
fn seeded_mutations_of_the_shipped_files_are_rejected_with_file_line_and_field_or_run() {
    let count = env_usize("REFSPREAD_MUTATIONS", 1000);
    let seed = env_usize("REFSPREAD_MUTATION_SEED", 34) as u64;
    let to_run = env_usize("REFSPREAD_MUTATION_RUNS", 24);
    // print the first rejections (to read what a user is told)
    let show = env_usize("REFSPREAD_MUTATION_SHOW", 0);
    let files = shipped();
    assert!(files.len() >= 20, "{} shipped files", files.len());
    // the base files are read relative to the origin's folder
    std::env::set_current_dir(root()).unwrap();
    let mut rng = Rng::new(seed);
    let start = Instant::now();
    let (mut rejected, mut unchanged, mut slowest) = (0, 0, Duration::ZERO);
    let mut accepted: Vec<(String, ScenarioFile)> = Vec::new();
    let mut bad: Vec<String> = Vec::new();
    for k in 0..count {
        let (origin, text) = pick(&mut rng, &files);
        let (mutant, desc) = mutate(text, &mut rng);
        if mutant == *text {
            unchanged += 1;
        }
        let Some((verdict, took)) = load(origin, &mutant) else {
            bad.push(format!(
                "mutant {k} of {origin} ({desc}): no answer after 10 s"
            ));
            continue;
        };
        slowest = slowest.max(took);
        match verdict {
            Verdict::Accepted(f) => accepted.push((format!("{origin} ({desc})"), *f)),
            Verdict::Rejected(m) if well_formed(&m) => {
                rejected += 1;
                if rejected <= show {
                    eprintln!("  rejected ({desc}): {m}");
                }
            }
            Verdict::Rejected(m) => bad.push(format!(
                "mutant {k} of {origin} ({desc}): rejection without file, line and field: {m}"
            )),
            Verdict::Panicked(m) => {
                bad.push(format!("mutant {k} of {origin} ({desc}): panic: {m}"))
            }
        }
    }
    let validated = start.elapsed();
    // the first run of a seeded sample of the accepted mutants
    let runner = ClosedLoopRunner::default();
    let n_run = to_run.min(accepted.len());
    let mut order: Vec<usize> = (0..accepted.len()).collect();
    for i in 0..n_run {
        let j = i + below(&mut rng, order.len() - i);
        order.swap(i, j);
    }
    let mut outcomes: std::collections::BTreeMap<String, usize> = Default::default();
    let run_start = Instant::now();
    let results: Vec<(Duration, Result<String, String>)> = order[..n_run]
        .par_iter()
        .map(|&i| {
            let (what, f) = &accepted[i];
            let t = Instant::now();
            let r = catch_unwind(AssertUnwindSafe(|| {
                let plan = Plan::new(None, vec![f.clone()])?;
                runner.run(&plan.spec(0)?, false)
            }));
            let r = match r {
                Ok(Ok(rec)) => Ok(rec.record.outcome.as_str().to_string()),
                Ok(Err(e)) => {
                    eprintln!("  accepted {what}: its first run ended in `error`: {e:#}");
                    Ok("error".to_string())
                }
                Err(_) => Err(format!("accepted {what}: its first run panicked")),
            };
            (t.elapsed(), r)
        })
        .collect();
    let mut slowest_run = Duration::ZERO;
    for (took, r) in results {
        slowest_run = slowest_run.max(took);
        match r {
            Ok(o) => *outcomes.entry(o).or_default() += 1,
            Err(e) => bad.push(e),
        }
    }
    eprintln!(
        "mutation campaign (seed {seed}): {count} mutants of {} shipped files ({unchanged} unchanged by their mutation): {rejected} rejected with file, line and field, {} accepted; validation {:.1} s (slowest {:.0} ms); first run of {n_run} accepted: {outcomes:?} in {:.1} s (slowest {:.1} s); {} problems",
        files.len(),
        accepted.len(),
        validated.as_secs_f64(),
        slowest.as_secs_f64() * 1e3,
        run_start.elapsed().as_secs_f64(),
        slowest_run.as_secs_f64(),
        bad.len()
    );
    for b in bad.iter().take(40) {
        eprintln!("  {b}");
    }
    assert!(bad.is_empty(), "{} problems (first: {})", bad.len(), bad[0]);
    assert!(
        rejected > count / 4 && accepted.len() > count / 20,
        "{rejected} rejected, {} accepted: the mutations do not exercise both paths",
        accepted.len()
    );
}
