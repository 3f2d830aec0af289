//! `tipiano demo`: the paper's loop end to end on the embedded simulated corpus — generate,
//! extract fingering, split, build the prior, run the whole cascade with the shipped networks
//! on a few test pieces, and score every stage beside the captured motion. Every number
//! printed is computed here.
//!
//! Each step is the one library call its own command makes (`corpus generate`, `annot
//! extract`, `split`, `prior build`, `synth`), so the demo runs exactly what a user would type.

use super::synth::print_report;
use super::{CommandResult, pieces_bar};
use crate::output::outln;
use annot::extract::{self, ExtractOptions};
use clap::Args;
use corpus::generate::{CorpusOptions, generate};
use data_schema::dataset::Dataset;
use data_schema::durable::lock::WriteLock;
use data_schema::tables::splits::Split;
use prior::build::{BuildOptions, build_into, training_pieces};
use split::SplitOptions;
use std::path::PathBuf;
use std::time::Instant;
use synth::{Stage, SynthOptions};

/// Test pieces the demo runs the whole cascade on: the first of the split, the same on every
/// machine, few enough for the demo to stay within three minutes on two cores.
const CASCADE_PIECES: usize = 2;

#[derive(Args)]
pub struct DemoArgs {
    /// Folder to write everything into (must not exist yet).
    #[arg(long, default_value = "tipiano-demo")]
    out: PathBuf,
    /// Pieces to generate (the full corpus has 153).
    #[arg(long, default_value_t = CorpusOptions::default().pieces)]
    pieces: usize,
    /// Seed of the corpus and the split.
    #[arg(long, default_value_t = CorpusOptions::default().seed)]
    seed: u64,
}

pub fn run(args: DemoArgs) -> CommandResult {
    if args.out.exists() {
        return Err(format!(
            "{} already exists: remove it or give another --out (the demo never overwrites)",
            args.out.display()
        )
        .into());
    }
    // 96/28/27 of 4 pieces is 2/1/1; of 3 it leaves the test split empty.
    if args.pieces < 4 {
        return Err("--pieces: the demo needs at least 4 pieces (a test split of one)".into());
    }
    let started = Instant::now();
    let step = |n: usize, what: &str| outln!("[{n}/6] {what}");

    step(1, "generating the simulated corpus");
    let options = CorpusOptions {
        pieces: args.pieces,
        seed: args.seed,
        ..CorpusOptions::default()
    };
    let bar = pieces_bar("generating", args.pieces);
    let summary = generate(&args.out, &options, &|| bar.inc(1))?;
    bar.finish_and_clear();
    outln!(
        "      {} pieces, {:.2} h, {} notes, {} frames per hand",
        summary.pieces,
        summary.hours,
        summary.notes,
        summary.frames
    );
    let dataset = Dataset::open(&args.out)?;

    step(2, "extracting fingering from the captured motion");
    let pieces = dataset.pieces(None)?;
    let lock = WriteLock::acquire(&dataset, "tipiano demo")?;
    let bar = pieces_bar("extracting", pieces.len());
    let extracted = extract::run(&dataset, &lock, &pieces, &ExtractOptions::default(), || {
        bar.inc(1)
    })?;
    bar.finish_and_clear();
    drop(lock);
    let accuracy = extracted
        .scores
        .as_ref()
        .ok_or("the simulated corpus has no true fingering to score against")?;
    outln!(
        "      accuracy against the truth {:.1} % ({} notes); the 10 % least confident hold {:.1} % of the errors",
        100.0 * accuracy.overall.fraction().unwrap_or(0.0),
        accuracy.overall.notes,
        100.0 * accuracy.errors_in_top_decile.unwrap_or(0.0)
    );

    step(3, "splitting by difficulty and period");
    let split = split::split_dataset(
        &dataset,
        &SplitOptions {
            seed: args.seed,
            ..SplitOptions::default()
        },
    )?
    .split;
    outln!(
        "      train {} / val {} / test {}{}",
        split.counts[0],
        split.counts[1],
        split.counts[2],
        if split.gaps.is_empty() {
            ", every difficulty level and period in every split".to_string()
        } else {
            format!(", {} stratum gaps (see `tipiano split`)", split.gaps.len())
        }
    );

    step(4, "building the position prior from the training split");
    let train = training_pieces(&dataset, false)?;
    let bar = pieces_bar("prior", train.len());
    let built = build_into(&dataset, &train, &BuildOptions::default(), || bar.inc(1))?;
    bar.finish_and_clear();
    super::prior::print_summary(&built.prior.summary(None));

    // The shipped networks were trained on the default corpus: its test pieces are new to them.
    // Another corpus reuses the same piece names for other music, which the networks' record
    // of what they saw cannot tell apart, so it gets Stage 1 only.
    let shipped = CorpusOptions::default();
    let default_corpus = args.pieces == shipped.pieces && args.seed == shipped.seed;
    let test = dataset.pieces(Some(Split::Test))?;
    let test_pieces = test.len();
    let (stage, pieces) = if default_corpus {
        step(
            5,
            &format!(
                "synthesizing the whole cascade (Stages 1–4) for {CASCADE_PIECES} test pieces"
            ),
        );
        (Stage::Four, test[..CASCADE_PIECES.min(test.len())].to_vec())
    } else {
        step(
            5,
            "synthesizing Stage-1 fingertips for the test split (the shipped networks know only the default corpus)",
        );
        (Stage::One, test)
    };
    let motion_dir = args.out.join(format!("stage{}", stage.number()));
    let bar = pieces_bar("synthesis", pieces.len());
    let synthesised = synth::run(
        &dataset,
        &pieces,
        &SynthOptions {
            stage,
            ..SynthOptions::writing_to(motion_dir.clone())
        },
        || bar.inc(1),
    )?;
    bar.finish_and_clear();

    step(6, "scoring");
    print_report(&synthesised, Split::Test);
    if default_corpus {
        outln!();
        outln!(
            "these are {} of the {} test pieces; the whole test split: tipiano synth --dataset {} \
             --stage 4 --out synth-stage4",
            pieces.len(),
            test_pieces,
            args.out.display()
        );
    }
    outln!();
    outln!("done in {:.0} s. Written:", started.elapsed().as_secs_f64());
    for (what, path) in [
        ("dataset", args.out.clone()),
        ("fingering (rule)", dataset.fingering_path()),
        ("splits", dataset.splits_path()),
        ("prior", dataset.prior_path()),
        (&format!("Stage-{} motion", stage.number()), motion_dir),
    ] {
        outln!("  {what:<18} {}", path.display());
    }
    Ok(())
}
