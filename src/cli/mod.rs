//! Command-line interface (the binary is a thin wrapper around this module).

pub mod compare;
pub mod inspect;
pub mod plot;
pub mod reference;
pub mod replay;
pub mod report;
pub mod run;
pub mod slurm;
pub mod sweep;

use clap::{Parser, Subcommand};

#[derive(Parser, Debug)]
#[command(
    name = "refspread",
    version,
    about = "Test bench for impact-aware dual-arm control with task-based reference spreading"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Inspect the controller's model.
    Inspect {
        #[command(subcommand)]
        what: InspectWhat,
    },
    /// Write the extended ante/post references of a scenario, sampled at 1 kHz, to <out>/reference.parquet.
    Reference {
        /// Scenario file (TOML).
        scenario: std::path::PathBuf,
        /// Output directory.
        #[arg(long)]
        out: std::path::PathBuf,
    },
    /// One closed-loop run (the full lift with the box; free motion with --no-box): <out>/trace.parquet (columns: docs/trace.md) and <out>/summary.json.
    Run(run::RunArgs),
    /// Check scenario files or folders of them (syntax, fields, ranges, every sweep point)
    /// without running.
    Validate(sweep::ValidateArgs),
    /// Run scenario files' (or folders') run lists (axis points × configurations × seeds ×
    /// variants) in parallel: <out>/runs.parquet, timing.parquet, manifest.json (and
    /// traces/ with --traces).
    Sweep(sweep::SweepArgs),
    /// Combine shard folders (`sweep --shard K/N`) into the tables of a single sweep.
    Merge(sweep::MergeArgs),
    /// A sweep on a Slurm cluster: <out>/sweep.sbatch (a job array, one shard per task) and
    /// <out>/merge.sbatch (the merge into <out>), submitted with --submit.
    Slurm(slurm::SlurmArgs),
    /// Regression check: run scenario files (e.g. scenarios/ci.toml) and compare runs.parquet
    /// with a baseline within tolerances.
    Check(sweep::CheckArgs),
    /// Paper figures (PNG/SVG) from a results, run or reference folder: <out> (default
    /// <input>/figures).
    Plot(plot::PlotArgs),
    /// Paired comparison of a sweep's variants against a baseline variant (outcome rates,
    /// metric medians/p95, median differences with bootstrap 95 % intervals):
    /// <results>/compare.parquet.
    Compare(compare::CompareArgs),
    /// A 3D replay of a run (a run folder, or a sweep run with --run) as one self-contained
    /// HTML page, optionally with a second run as a translucent ghost.
    Replay(replay::ReplayArgs),
    /// One self-contained HTML page of a sweep: per scenario file the outcomes, key metrics,
    /// paired differences, figures and most extreme runs (default <sweep dir>/report.html).
    Report(report::ReportArgs),
}

#[derive(Subcommand, Debug)]
pub enum InspectWhat {
    /// Kinematics and dynamics of both arms at a joint state.
    Model {
        /// 14 comma-separated joint angles (rad): kuka1 joints 1–7, then kuka2 joints 1–7.
        #[arg(long, allow_hyphen_values = true)]
        q: String,
        /// 14 comma-separated joint velocities (rad/s), same order.
        #[arg(long, allow_hyphen_values = true)]
        dq: String,
        /// Print a JSON object instead of a table.
        #[arg(long)]
        json: bool,
    },
}

/// Runs one command; an error is printed by the binary, which then exits with code 2.
pub fn main_with(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Inspect { what } => match what {
            InspectWhat::Model { q, dq, json } => inspect::run(&q, &dq, json),
        },
        Command::Reference { scenario, out } => reference::run(&scenario, &out),
        Command::Run(args) => run::main(&args),
        Command::Validate(args) => sweep::validate(&args),
        Command::Sweep(args) => sweep::sweep(&args),
        Command::Merge(args) => sweep::merge(&args),
        Command::Slurm(args) => slurm::main(&args),
        Command::Check(args) => sweep::check(&args),
        Command::Plot(args) => plot::main(&args),
        Command::Compare(args) => compare::main(&args),
        Command::Replay(args) => replay::main(&args),
        Command::Report(args) => report::main(&args),
    }
}
