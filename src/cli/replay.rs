//! `refspread replay <run dir> [--compare <run dir>] [--scenario FILE] --out replay.html` and
//! `refspread replay <sweep dir> --run <run_index> [--compare-variant V] --out replay.html`:
//! a 3D replay of a run as one self-contained HTML page (see [`crate::replay`]).

use crate::control::Variant;
use crate::replay::{
    default_scenario_dirs, load_run_dir, load_sweep_run, sweep_pair, write_page, RunSource,
};
use anyhow::{bail, Result};
use std::path::PathBuf;

/// Arguments of `refspread replay`.
#[derive(clap::Args, Debug, Clone)]
pub struct ReplayArgs {
    /// A run folder (trace.parquet, summary.json) or, with --run, a sweep folder recorded with
    /// --traces.
    pub input: PathBuf,
    /// Run index in the sweep folder.
    #[arg(long)]
    pub run: Option<usize>,
    /// A second run folder, drawn as a translucent ghost.
    #[arg(long)]
    pub compare: Option<PathBuf>,
    /// With --run: the ghost is the paired run (same point, configuration and seed) of this
    /// variant.
    #[arg(long, value_enum)]
    pub compare_variant: Option<Variant>,
    /// Scenario file of a run folder (default: the file under scenarios/ named in its
    /// summary.json).
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Output HTML file.
    #[arg(long, default_value = "replay.html")]
    pub out: PathBuf,
}

pub fn main(args: &ReplayArgs) -> Result<()> {
    let dirs = default_scenario_dirs();
    let main: RunSource = match args.run {
        Some(r) => load_sweep_run(&args.input, r)?,
        None => {
            if args.compare_variant.is_some() {
                bail!("--compare-variant needs a sweep folder and --run <run_index>");
            }
            load_run_dir(&args.input, args.scenario.as_deref(), &dirs)?
        }
    };
    let ghost = match (&args.compare, &args.compare_variant, args.run) {
        (Some(_), Some(_), _) => bail!("give either --compare or --compare-variant, not both"),
        (Some(dir), None, _) => Some(if dir.join("manifest.json").is_file() {
            bail!(
                "--compare {}: a sweep folder; use --compare-variant V with --run",
                dir.display()
            )
        } else {
            load_run_dir(dir, args.scenario.as_deref(), &dirs)?
        }),
        (None, Some(v), Some(r)) => Some(load_sweep_run(
            &args.input,
            sweep_pair(&args.input, r, *v)?,
        )?),
        _ => None,
    };
    let bytes = write_page(&args.out, &main, ghost.as_ref())?;
    println!(
        "{}: {} ({:.2} MB){}",
        args.out.display(),
        main.label,
        bytes as f64 / 1e6,
        ghost
            .as_ref()
            .map(|g| format!(", ghost {}", g.label))
            .unwrap_or_default()
    );
    Ok(())
}
