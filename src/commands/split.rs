//! `tipiano split`: train / val / test, stratified by difficulty and period.

use super::{CommandResult, print_json};
use crate::output::outln;
use clap::Args;
use data_schema::dataset::Dataset;
use data_schema::tables::splits::Split;
use split::{Ratios, SplitOptions, SplitResult};
use std::path::PathBuf;

#[derive(Args)]
pub struct SplitArgs {
    /// The dataset folder.
    #[arg(long)]
    dataset: PathBuf,
    /// Seed of the order within each stratum.
    #[arg(long, default_value_t = SplitOptions::default().seed)]
    seed: u64,
    /// TRAIN/VAL/TEST: counts (used as proportions when they do not add up to the number of
    /// pieces: 96/28/27 gives 97/29/27 on 153) or fractions such as 0.63/0.18/0.18.
    #[arg(long, default_value_t = SplitOptions::default().ratios, value_parser = Ratios::parse)]
    ratios: Ratios,
    /// `pianist`: keep each pianist's pieces in one split.
    #[arg(long, value_parser = ["pianist"])]
    group_by: Option<String>,
    /// Replace an existing splits.csv.
    #[arg(long)]
    force: bool,
    /// Print as JSON.
    #[arg(long)]
    json: bool,
}

pub fn run(args: SplitArgs) -> CommandResult {
    let dataset = Dataset::open(&args.dataset)?;
    let path = dataset.splits_path();
    if path.exists() && !args.force {
        return Err(format!(
            "{} already exists: models trained on it would no longer match (use --force to replace it)",
            path.display()
        )
        .into());
    }
    let options = SplitOptions {
        ratios: args.ratios,
        seed: args.seed,
        group_by_pianist: args.group_by.is_some(),
    };
    let report = split::split_dataset(&dataset, &options)?;
    if args.json {
        return print_json(&report);
    }
    outln!("wrote {}", report.wrote.display());
    print_tables(&report.split);
    Ok(())
}

/// Split × difficulty and split × period, then what could not be covered.
pub fn print_tables(result: &SplitResult) {
    let header = |name: &str| {
        outln!(
            "{name:<14} {:>6} {:>6} {:>6}",
            Split::Train,
            Split::Val,
            Split::Test
        );
    };
    let row =
        |name: String, c: &[usize; 3]| outln!("{name:<14} {:>6} {:>6} {:>6}", c[0], c[1], c[2]);
    header("difficulty");
    for (level, c) in &result.by_difficulty {
        row(level.to_string(), c);
    }
    outln!();
    header("period");
    for (period, c) in &result.by_period {
        row(period.clone(), c);
    }
    row("total".into(), &result.counts);
    outln!();
    if result.gaps.is_empty() {
        outln!("every split holds every difficulty level and every period of the data");
    }
    for g in &result.gaps {
        outln!("{} lacks {}: {}", g.split, g.stratum, g.why);
    }
}
