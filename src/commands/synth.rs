//! `tipiano synth`: a stage of the synthesis cascade for a split's pieces, scored beside the
//! captured motion.

use super::{CommandResult, parse_choice, parse_split, pieces_bar, print_json};
use crate::output::outln;
use clap::Args;
use data_schema::dataset::Dataset;
use data_schema::tables::fingering::Choice;
use data_schema::tables::splits::Split;
use std::path::PathBuf;
use synth::score::MethodRow;
use synth::{Stage, SynthOptions};

#[derive(Args)]
pub struct SynthArgs {
    /// The dataset folder (with prior.parquet from `tipiano prior build`).
    #[arg(long)]
    dataset: PathBuf,
    /// The cascade stage to run; this version has Stage 1 (statistical fingertips).
    #[arg(long, default_value = "1", value_parser = parse_stage)]
    stage: Stage,
    /// The pieces to synthesize.
    #[arg(long, default_value = "test", value_parser = parse_split)]
    split: Split,
    /// Which fingering drives the fingers: best, truth, rule, human.
    #[arg(long, default_value = "best", value_parser = parse_choice)]
    fingering: Choice,
    /// Folder for <piece>.parquet files (motion layout, fingertip joints only).
    #[arg(long)]
    out: PathBuf,
    /// Print as JSON.
    #[arg(long)]
    json: bool,
}

/// `--stage N`: a stage this version has.
fn parse_stage(text: &str) -> Result<Stage, String> {
    let numbers: Vec<String> = Stage::ALL.iter().map(|s| s.number().to_string()).collect();
    text.parse()
        .ok()
        .and_then(Stage::from_number)
        .ok_or_else(|| format!("`{text}`: this version has stage {}", numbers.join(", ")))
}

pub fn run(args: SynthArgs) -> CommandResult {
    let dataset = Dataset::open(&args.dataset)?;
    let pieces = dataset.pieces(Some(args.split))?;
    let options = SynthOptions {
        stage: args.stage,
        fingering: args.fingering,
        out: args.out,
    };
    let bar = pieces_bar("synthesising", pieces.len());
    let report = synth::run(&dataset, &pieces, &options, || bar.inc(1))?;
    bar.finish_and_clear();
    if args.json {
        return print_json(&report);
    }
    outln!(
        "wrote {} ({} pieces of the {} split)",
        report.out.display(),
        report.pieces,
        args.split
    );
    print_rows(&report.rows, report.pieces, args.split);
    Ok(())
}

/// The rows as the paper's table.
pub fn print_rows(rows: &[MethodRow], pieces: usize, split: Split) {
    outln!();
    outln!(
        "{split} split, {pieces} pieces; frame-level key contact, Disklavier thresholds (−1.19 / +10.38 mm)"
    );
    outln!(
        "{:<18} {:>7} {:>7} {:>7}   {:>14}",
        "method",
        "Prec",
        "Rec",
        "F1",
        "fingertip mm"
    );
    for r in rows {
        outln!(
            "{:<18} {:>7.3} {:>7.3} {:>7.3}   {:>14}",
            r.method,
            r.f1.precision,
            r.f1.recall,
            r.f1.f1,
            r.tip_mm.map_or("–".into(), |v| format!("{v:.1}"))
        );
    }
}
