//! The scenario files a folder's outputs come from, and the split of its inputs into one part
//! per file (`plot` draws one folder per file).

use super::data::{Inputs, RunData};

/// The scenario files a folder's inputs come from, in first-seen order: the runs table's
/// `scenario` column, the runs, the calibrations and the reference (names as the outputs
/// record them; unnamed inputs count as none).
pub fn scenario_names(inp: &Inputs) -> Vec<String> {
    let mut names: Vec<String> = Vec::new();
    let mut add = |n: &str| {
        if !n.is_empty() && !names.iter().any(|x| x == n) {
            names.push(n.to_string());
        }
    };
    if let Some(t) = &inp.table {
        for n in t.str("scenario").unwrap_or_default() {
            add(&n);
        }
    }
    for r in &inp.runs {
        add(&r.scenario);
    }
    for c in &inp.calibrations {
        add(&c.scenario);
    }
    if let Some(n) = reference_scenario(inp) {
        add(&n);
    }
    names
}

fn reference_scenario(inp: &Inputs) -> Option<String> {
    inp.reference.as_ref()?;
    let v = inp.reference_about.as_ref()?.get("scenario")?.as_str()?;
    Some(v.to_string())
}

/// The resolved points of one scenario file in a manifest.
pub fn manifest_points<'a>(
    manifest: &'a serde_json::Value,
    scenario: &str,
) -> Option<&'a Vec<serde_json::Value>> {
    manifest
        .get("scenarios")?
        .as_array()?
        .iter()
        .find(|s| s.get("name").and_then(|n| n.as_str()) == Some(scenario))?
        .get("points")?
        .as_array()
}

/// A timing field of a resolved scenario point (`timing.tau`, …).
pub fn point_timing<'a>(
    point: &'a serde_json::Value,
    field: &str,
) -> Option<&'a serde_json::Value> {
    point.get("scenario")?.get("timing")?.get(field)
}

/// A folder's inputs split by scenario file: `(everything but the runs, one part per file)`,
/// each part with its file's rows of the runs table, its runs, calibrations and reference and
/// its own τ; no parts when the inputs come from one file (or do not say).
pub fn split_by_scenario(mut inp: Inputs) -> (Inputs, Vec<(String, Inputs)>) {
    let names = scenario_names(&inp);
    if names.len() <= 1 {
        inp.scenario = names.into_iter().next();
        return (inp, Vec::new());
    }
    let ref_scenario = reference_scenario(&inp);
    let mut runs = std::mem::take(&mut inp.runs);
    let column = inp.table.as_ref().and_then(|t| t.str("scenario"));
    let mut parts = Vec::new();
    for name in names {
        let table = match (&inp.table, &column) {
            (Some(t), Some(c)) if c.contains(&name) => {
                let keep: Vec<bool> = c.iter().map(|x| *x == name).collect();
                Some(t.filter_rows(&keep))
            }
            _ => None,
        };
        let (mine, rest): (Vec<RunData>, Vec<RunData>) =
            runs.into_iter().partition(|r| r.scenario == name);
        runs = rest;
        let timing = |field: &str| {
            let points = manifest_points(inp.manifest.as_ref()?, &name)?;
            point_timing(points.first()?, field)?.as_f64()
        };
        let own_reference = ref_scenario.as_deref() == Some(name.as_str());
        let tau = timing("tau").unwrap_or(inp.tau);
        parts.push((
            name.clone(),
            Inputs {
                reference: own_reference.then(|| inp.reference.clone()).flatten(),
                runs: mine,
                table,
                tau,
                t_post_state: timing("post_state_time").unwrap_or(tau + 0.01),
                notes: Vec::new(),
                metric: inp.metric.clone(),
                calibrations: Vec::new(),
                scenario: Some(name),
                manifest: inp.manifest.clone(),
                reference_about: own_reference.then(|| inp.reference_about.clone()).flatten(),
            },
        ));
    }
    // runs without a scenario name stay with the whole folder
    inp.runs = runs;
    (inp, parts)
}
