//! `tipiano corpus …`: generate the simulated corpus; run the fingering planner on PIG files.

use super::{CommandResult, pieces_bar, print_json};
use crate::output::outln;
use clap::Subcommand;
use corpus::generate::{CorpusOptions, generate};
use corpus::noise::NoiseModel;
use data_schema::PerHand;
use data_schema::tables::metadata::Period;
use fingering::Agreement;
use fingering::planner::agreement_with_pig;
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
        /// Simulate performances of these real MIDI files instead of composing pieces (one piece
        /// per file; hands from `Right Hand` / `Left Hand` tracks, else assigned as `corpus
        /// hands` measures it).
        #[arg(long, num_args = 1..)]
        midi: Vec<PathBuf>,
        /// The period to record for `--midi` pieces.
        #[arg(long, default_value = "Classical", value_parser = parse_period)]
        period: Period,
        /// Print the summary as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Run the fingering planner on the notes of PIG files and report how often it matches
    /// their fingering (the general match rate of the PIG literature), per file and overall.
    Plan {
        /// PIG fingering files (`//Version: PianoFingering_v170101`).
        #[arg(long, required = true, num_args = 1..)]
        pig: Vec<PathBuf>,
        /// Print as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Take the hands away from files that say who plays what, assign them again as
    /// `corpus generate --midi` does for a one-track file, and report how often the
    /// assignment is the files' (per file and overall).
    Hands {
        /// MIDI files with `Right Hand` / `Left Hand` tracks, or PIG files.
        #[arg(required = true, num_args = 1..)]
        files: Vec<PathBuf>,
        /// Print as JSON.
        #[arg(long)]
        json: bool,
    },
}

pub fn run(command: CorpusCommand) -> CommandResult {
    match command {
        CorpusCommand::Plan { pig, json } => print_agreement(
            &agreement_with_pig(&pig)?,
            json,
            "general match rate against the files' fingering (best published PIG models: 64–68 %)",
        ),
        CorpusCommand::Hands { files, json } => print_agreement(
            &fingering::hands::agreement_with_files(&files)?,
            json,
            "share of the notes assigned the hand the file gives them",
        ),
        CorpusCommand::Generate {
            midi,
            period,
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
                midi: midi.clone(),
                midi_period: period,
            };
            let total = if midi.is_empty() { pieces } else { midi.len() };
            let bar = pieces_bar("generating", total);
            let started = Instant::now();
            let summary = generate(&out, &options, &|| bar.inc(1))?;
            bar.finish_and_clear();
            let seconds = started.elapsed().as_secs_f64();
            if json {
                return print_json(&Generated {
                    out: &out,
                    seconds,
                    summary,
                });
            }
            outln!("wrote {} in {seconds:.1} s", out.display());
            outln!("  pieces    {}", summary.pieces);
            outln!("  hours     {:.2}", summary.hours);
            outln!("  notes     {}", summary.notes);
            outln!("  frames    {} per hand", summary.frames);
            outln!("  gestures  {}", summary.gestures);
            let s = summary.skipped;
            if s.left_out() + s.unreleased > 0 {
                outln!(
                    "  skipped   {} MIDI notes ({} outside the 88 keys, {} of zero length); {} never released, ended at the file's end",
                    s.left_out(),
                    s.outside_keyboard,
                    s.zero_length,
                    s.unreleased
                );
            }
            Ok(())
        }
    }
}

/// `corpus generate --json`.
#[derive(serde::Serialize)]
struct Generated<'a> {
    out: &'a std::path::Path,
    seconds: f64,
    summary: corpus::generate::Summary,
}

/// `corpus plan --json`, `corpus hands --json`.
#[derive(serde::Serialize)]
struct AgreementReport {
    files: Vec<FileAgreement>,
    overall: Overall,
}

/// Every file together.
#[derive(serde::Serialize)]
struct Overall {
    left: Agreement,
    matched: usize,
    notes: usize,
    rate: Option<f64>,
    right: Agreement,
}

#[derive(serde::Serialize)]
struct FileAgreement {
    file: String,
    left: Agreement,
    right: Agreement,
    rate: Option<f64>,
}

/// Each file's agreement and all of them together, as a table or JSON; `says` what the
/// rate is.
fn print_agreement(
    files: &[(PathBuf, PerHand<Agreement>)],
    json: bool,
    says: &str,
) -> CommandResult {
    let rows: Vec<FileAgreement> = files
        .iter()
        .map(|(path, a)| FileAgreement {
            file: path.display().to_string(),
            left: a.left,
            right: a.right,
            rate: a.both.rate(),
        })
        .collect();
    let mut total = PerHand::<Agreement>::default();
    for (_, a) in files {
        total.left.add(a.left);
        total.right.add(a.right);
        total.both.add(a.both);
    }
    let overall = total.both;
    if json {
        return print_json(&AgreementReport {
            files: rows,
            overall: Overall {
                left: total.left,
                matched: overall.matched,
                notes: overall.notes,
                rate: overall.rate(),
                right: total.right,
            },
        });
    }
    let pct = |a: &Agreement| {
        a.rate()
            .map_or("–".to_string(), |r| format!("{:.1} %", 100.0 * r))
    };
    let width = rows.iter().map(|r| r.file.len()).max().unwrap_or(4).max(7);
    outln!(
        "{:<width$}  {:>7}  {:>8}  {:>8}  {:>8}",
        "file",
        "notes",
        "left",
        "right",
        "both"
    );
    for (r, (_, a)) in rows.iter().zip(files) {
        outln!(
            "{:<width$}  {:>7}  {:>8}  {:>8}  {:>8}",
            r.file,
            a.both.notes,
            pct(&a.left),
            pct(&a.right),
            pct(&a.both)
        );
    }
    outln!(
        "{:<width$}  {:>7}  {:>8}  {:>8}  {:>8}",
        "overall",
        overall.notes,
        pct(&total.left),
        pct(&total.right),
        pct(&overall)
    );
    outln!("{says}");
    Ok(())
}

/// A period name as `metadata.csv` spells it.
pub fn parse_period(text: &str) -> Result<Period, String> {
    Period::ALL
        .iter()
        .copied()
        .find(|p| p.to_string().eq_ignore_ascii_case(text))
        .ok_or_else(|| {
            format!(
                "`{text}`: expected one of {}",
                Period::ALL.map(|p| p.to_string()).join(", ")
            )
        })
}
