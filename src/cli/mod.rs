//! Command-line interface (the binary is a thin wrapper around this module).

pub mod inspect;
pub mod reference;

use clap::{Parser, Subcommand};

#[derive(Parser, Debug)]
#[command(name = "refspread", version, about = "Test bench for impact-aware dual-arm control with task-based reference spreading")]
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

/// Run the CLI; returns the process exit code.
pub fn main_with(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Inspect { what } => match what {
            InspectWhat::Model { q, dq, json } => inspect::run(&q, &dq, json),
        },
        Command::Reference { scenario, out } => reference::run(&scenario, &out),
    }
}
