//! `refspread compare`: paired comparison of a sweep's variants against a baseline variant.

use crate::control::Variant;
use crate::sweep::compare::{self, CompareOptions};
use anyhow::Result;
use clap::Args;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct CompareArgs {
    /// Results folder of a sweep (its runs.parquet); compare.parquet is written there.
    pub results: PathBuf,
    /// Variant the others are compared with (paired differences: variant − baseline).
    #[arg(long, value_enum, default_value_t = compare::DEFAULT_BASELINE)]
    pub baseline: Variant,
    /// Seed of the bootstrap resampling.
    #[arg(long, default_value_t = compare::DEFAULT_SEED)]
    pub seed: u64,
    /// Bootstrap resamples of the 95 % intervals.
    #[arg(long, default_value_t = compare::DEFAULT_RESAMPLES)]
    pub resamples: usize,
}

pub fn main(args: &CompareArgs) -> Result<()> {
    let opts = CompareOptions {
        baseline: args.baseline,
        seed: args.seed,
        resamples: args.resamples,
    };
    let (c, out) = compare::compare_dir(&args.results, &opts)?;
    print!("{}", c.render());
    eprintln!("compare: {} written", out.display());
    Ok(())
}
