//! `tipiano corpus …`: generate the simulated corpus; run the fingering planner on PIG files.

use super::{CommandResult, print_json};
use clap::Subcommand;
use corpus::generate::{CorpusOptions, generate};
use corpus::noise::NoiseModel;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;
use std::time::Instant;

#[derive(Subcommand)]
pub enum CorpusCommand {
    /// Write a complete simulated dataset: metadata, notes, MIDI, true fingering, true and
    /// captured motion, gesture boundaries and the piano mesh. Same seed, same bytes.
    Generate {
        /// Folder to create (must not exist, or be empty).
        #[arg(long)]
        out: PathBuf,
        /// Number of pieces (the FürElise-sized default is 153, about ten hours).
        #[arg(long, default_value_t = 153)]
        pieces: usize,
        /// Number of simulated pianists.
        #[arg(long, default_value_t = 15)]
        pianists: usize,
        /// Seed of every random choice.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Capture noise: `furelise` (calibrated preset), `none` (captured = truth) or a JSON file
        /// (fields: corpus/README.md).
        #[arg(long, default_value = "furelise")]
        noise: String,
        /// Print the summary as JSON.
        #[arg(long)]
        json: bool,
    },
}

pub fn run(command: CorpusCommand) -> CommandResult {
    match command {
        CorpusCommand::Generate {
            out,
            pieces,
            pianists,
            seed,
            noise,
            json,
        } => {
            let model: Option<NoiseModel> = NoiseModel::load(&noise)?;
            let options = CorpusOptions {
                pieces,
                pianists,
                seed,
                noise: model,
                noise_name: noise,
            };
            let bar = ProgressBar::new(pieces as u64);
            bar.set_style(
                ProgressStyle::with_template(
                    "{prefix} [{bar:30}] {pos}/{len} pieces, {elapsed} (eta {eta})",
                )
                .expect("a valid template")
                .progress_chars("=> "),
            );
            bar.set_prefix("generating");
            let started = Instant::now();
            let summary = generate(&out, &options, &|| bar.inc(1))?;
            bar.finish_and_clear();
            let seconds = started.elapsed().as_secs_f64();
            if json {
                return print_json(
                    &serde_json::json!({ "out": out, "summary": summary, "seconds": seconds }),
                );
            }
            println!("wrote {} in {seconds:.1} s", out.display());
            println!("  pieces    {}", summary.pieces);
            println!("  hours     {:.2}", summary.hours);
            println!("  notes     {}", summary.notes);
            println!("  frames    {} per hand", summary.frames);
            println!("  gestures  {}", summary.gestures);
            Ok(())
        }
    }
}
