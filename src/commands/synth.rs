//! `tipiano synth`: Stage-1 fingertip synthesis, scored beside the captured motion.

use super::{CommandResult, parse_choice, parse_split, pieces_bar, print_json};
use clap::Args;
use data_schema::dataset::Dataset;
use data_schema::tables::fingering::Choice;
use data_schema::tables::metadata::PieceMeta;
use data_schema::tables::splits::Split;
use metrics::contact::Thresholds;
use metrics::evaluate::{self, F1Options, MotionSource, PieceF1};
use metrics::f1::{Level, Match, Prf};
use metrics::pose::Group;
use metrics::report;
use prior::Prior;
use std::path::PathBuf;

#[derive(Args)]
pub struct SynthArgs {
    /// The dataset folder (with prior.parquet from `tipiano prior build`).
    #[arg(long)]
    dataset: PathBuf,
    /// The cascade stage to run; this version has Stage 1 (statistical fingertips).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u8).range(1..=1))]
    stage: u8,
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

pub fn run(args: SynthArgs) -> CommandResult {
    let dataset = Dataset::open(&args.dataset)?;
    let pieces = evaluate::select_pieces(&dataset, Some(args.split))?;
    if pieces.is_empty() {
        return Err(format!("the {} split has no pieces", args.split).into());
    }
    let prior = Prior::read(&dataset.prior_path())?;
    let bar = pieces_bar("stage 1", pieces.len());
    synth::stage1_dataset(&dataset, &pieces, &prior, args.fingering, &args.out, || {
        bar.inc(1)
    })?;
    bar.finish_and_clear();
    let rows = score(
        &dataset,
        &pieces,
        &[
            ("captured motion".into(), MotionSource::Captured),
            ("Stage 1".into(), MotionSource::Dir(args.out.clone())),
        ],
    )?;
    if args.json {
        return print_json(
            &serde_json::json!({ "out": args.out, "pieces": pieces.len(), "rows": rows }),
        );
    }
    println!(
        "wrote {} ({} pieces of the {} split)",
        args.out.display(),
        pieces.len(),
        args.split
    );
    print_rows(&rows, pieces.len(), args.split);
    Ok(())
}

/// One method's row of the paper-style table.
#[derive(Clone, Debug, serde::Serialize)]
pub struct MethodRow {
    /// `captured motion`, `Stage 1`.
    pub method: String,
    /// Key-contact precision / recall / F1 (frame level, Disklavier thresholds).
    pub f1: Prf,
    /// Mean fingertip error against the truth (or the capture where no truth), mm.
    pub tip_mm: Option<f64>,
}

/// Scores each motion on `pieces`: frame-level key-contact F1 with the Disklavier
/// thresholds, and fingertip error.
pub fn score(
    dataset: &Dataset,
    pieces: &[PieceMeta],
    motions: &[(String, MotionSource)],
) -> Result<Vec<MethodRow>, Box<dyn std::error::Error>> {
    let options = F1Options {
        thresholds: Thresholds::DISKLAVIER,
        level: Level::Frame,
        matching: Match::Key,
    };
    motions
        .iter()
        .map(|(label, source)| {
            let scored = evaluate::f1(dataset, pieces, source, options)?;
            let all: Vec<&PieceF1> = scored.iter().collect();
            let summary = report::summarize_f1(&all, Level::Frame);
            let (_, poses) = evaluate::pose(dataset, pieces, source)?;
            let tips = Group::ALL
                .iter()
                .position(|g| *g == Group::Fingertips)
                .expect("listed");
            let tip_mm = report::pool_pose(&poses)[tips][2].map(|s| s.error_mm());
            Ok(MethodRow {
                method: label.clone(),
                f1: summary.both.prf,
                tip_mm,
            })
        })
        .collect()
}

/// The rows as the paper's table.
pub fn print_rows(rows: &[MethodRow], pieces: usize, split: Split) {
    println!();
    println!(
        "{split} split, {pieces} pieces; frame-level key contact, Disklavier thresholds (−1.19 / +10.38 mm)"
    );
    println!(
        "{:<18} {:>7} {:>7} {:>7}   {:>14}",
        "method", "Prec", "Rec", "F1", "fingertip mm"
    );
    for r in rows {
        println!(
            "{:<18} {:>7.3} {:>7.3} {:>7.3}   {:>14}",
            r.method,
            r.f1.precision,
            r.f1.recall,
            r.f1.f1,
            r.tip_mm.map_or("–".into(), |v| format!("{v:.1}"))
        );
    }
}
