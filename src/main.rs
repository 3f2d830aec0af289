//! `tipiano`: the command-line program. It parses arguments, calls one library function per
//! command and prints the result; everything reusable lives in the library crates.
//!
//! Exit codes: 0 success, 1 an error (bad input, a file that cannot be read or written),
//! 2 a usage error (clap's own).

mod commands;
mod output;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Piano hand-motion data: fingering-annotated motion-capture datasets and hand-motion
/// synthesis from MIDI.
#[derive(Parser)]
#[command(
    name = "tipiano",
    version,
    long_version = long_version(),
    after_help = "Examples:\n  tipiano demo                            the whole loop on the simulated corpus\n  tipiano corpus generate --out sim --pieces 10   a small simulated corpus\n  tipiano annot extract --dataset sim     propose every note's finger\n  tipiano annot queue --dataset sim --out r1.csv --max 200\n                                          a review file for a pianist\n  tipiano annot apply r1.csv --dataset sim --reviewer NAME\n  tipiano split --dataset sim && tipiano prior build --dataset sim\n  tipiano synth --dataset sim --stage 1 --out stage1/\n  tipiano metrics f1 --dataset D --split test --thresholds disklavier\n                                          key-contact precision / recall / F1\n  tipiano dataset check data/furelise     validate every table of a dataset"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// The piano keyboard: key meshes and key geometry.
    #[command(subcommand)]
    Piano(commands::piano::PianoCommand),
    /// Datasets: validate one, or show the on-disk contract.
    #[command(subcommand)]
    Dataset(commands::dataset::DatasetCommand),
    /// The simulated corpus: generate it; run its fingering planner on PIG files.
    #[command(subcommand)]
    Corpus(commands::corpus::CorpusCommand),
    /// Real data into the dataset layout: MIDI performances, PIG fingering files.
    #[command(subcommand)]
    Import(commands::import::ImportCommand),
    /// Datasets out to other formats: PIG fingering files, glTF scenes.
    #[command(subcommand)]
    Export(commands::import::ExportCommand),
    /// Fingering annotation: extraction, review queues, applying reviews, gesture boundaries.
    #[command(subcommand)]
    Annot(commands::annot::AnnotCommand),
    /// Train / val / test splits stratified by difficulty (primary) and period (secondary).
    Split(commands::split::SplitArgs),
    /// The fingertip position prior: build it from the training split, show it.
    #[command(subcommand)]
    Prior(commands::prior::PriorCommand),
    /// Hand-motion synthesis, the paper's cascade: Stage 1 (statistical fingertips through
    /// the prior) to Stage 4 (whole 21-joint hands), for a dataset's split or a MIDI file.
    Synth(commands::synth::SynthArgs),
    /// The paper's loop on the simulated corpus: generate, extract, split, prior, the whole
    /// cascade (Stages 1–4) on test pieces, and the paper's table of every stage.
    Demo(commands::demo::DemoArgs),
    /// Scores: key-contact F1 against the piano mesh, pose errors, statistics.
    #[command(subcommand)]
    Metrics(commands::metrics::MetricsCommand),
    /// One piece as a self-contained web page: keys lit as they sound, both hands, play,
    /// scrub, speed, fingering over the fingertips, two motions side by side or overlaid.
    View(commands::view::ViewArgs),
}

/// `tipiano --version`: the version, and the built-in networks by the SHA-256 of their ONNX
/// files (what a dataset's provenance records of them).
fn long_version() -> &'static str {
    static TEXT: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    TEXT.get_or_init(|| {
        let mut text = format!(
            "{}\nbuilt-in models (SHA-256 of the ONNX files):",
            env!("CARGO_PKG_VERSION")
        );
        for (name, hash) in onnx::store::shipped_hashes() {
            text.push_str(&format!("\n  {name:<12} {hash}"));
        }
        text
    })
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if let Err(e) = data_schema::durable::signals::clean_up_on_signals() {
        // Not fatal: without it a signal's leftovers are swept by the next run instead.
        eprintln!(
            "warning: cannot watch for signals ({e}); an interrupted run may leave temporary files until the next"
        );
    }
    let result = match cli.command {
        Command::Piano(command) => commands::piano::run(command),
        Command::Dataset(command) => commands::dataset::run(command),
        Command::Corpus(command) => commands::corpus::run(command),
        Command::Import(command) => commands::import::run(command),
        Command::Export(command) => commands::import::export(command),
        Command::Annot(command) => commands::annot::run(command),
        Command::Split(args) => commands::split::run(args),
        Command::Prior(command) => commands::prior::run(command),
        Command::Synth(args) => commands::synth::run(args),
        Command::Demo(args) => commands::demo::run(args),
        Command::Metrics(command) => commands::metrics::run(command),
        Command::View(args) => commands::view::run(args),
    };
    let printed = output::finish();
    match result {
        Ok(()) => match printed {
            Ok(()) => ExitCode::SUCCESS,
            Err(message) => {
                say(&format!("error: {message}"));
                ExitCode::from(1)
            }
        },
        Err(error) => {
            say(&format!("error: {error}"));
            let mut source = error.source();
            while let Some(cause) = source {
                say(&format!("  caused by: {cause}"));
                source = cause.source();
            }
            if let Some(hint) = commands::hint(error.as_ref()) {
                say(&format!("  hint: {hint}"));
            }
            ExitCode::from(1)
        }
    }
}

/// A line on standard error; a closed or full stderr loses it (there is nowhere left to say
/// so) rather than panicking.
fn say(line: &str) {
    use std::io::Write;
    let _ = writeln!(std::io::stderr(), "{line}");
}
