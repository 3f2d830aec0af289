//! `tipiano corpus …`: generate the simulated corpus; run the fingering planner on PIG files.

use super::{CommandResult, pieces_bar, print_json};
use crate::output::outln;
use clap::Subcommand;
use corpus::generate::{CorpusOptions, generate};
use corpus::noise::NoiseModel;
use data_schema::PerHand;
use data_schema::tables::metadata::Period;
use fingering::Agreement;
use fingering::method::{Judged, Method, agreement_with_pig};
use fingering::repair::Repair;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// `--method`: auto, planner or argnn.
pub fn parse_method(text: &str) -> Result<Method, String> {
    Method::parse(text).ok_or_else(|| format!("`{text}` is not auto, planner or argnn"))
}

#[derive(Subcommand)]
pub enum CorpusCommand {
    /// Write a complete simulated dataset: metadata, notes, MIDI, true fingering, true and
    /// captured motion, gesture boundaries and the piano mesh. Same seed, same bytes.
    Generate {
        /// Folder to create (must not exist, or be empty).
        #[arg(long)]
        out: PathBuf,
        /// Number of pieces (the FürElise-sized default is 153, about ten hours).
        #[arg(long, default_value_t = CorpusOptions::default().pieces)]
        pieces: usize,
        /// Number of simulated pianists.
        #[arg(long, default_value_t = CorpusOptions::default().pianists)]
        pianists: usize,
        /// Seed of every random choice.
        #[arg(long, default_value_t = CorpusOptions::default().seed)]
        seed: u64,
        /// Capture noise: `furelise` (calibrated preset), `none` (captured = truth) or a JSON file
        /// (fields: corpus/README.md).
        #[arg(long, default_value_t = CorpusOptions::default().noise_name)]
        noise: String,
        /// Simulate performances of these real MIDI files instead of composing pieces (one piece
        /// per file; hands from `Right Hand` / `Left Hand` tracks or two unnamed tracks that
        /// keep to their registers, else assigned as `corpus hands` measures it).
        #[arg(long, num_args = 1..)]
        midi: Vec<PathBuf>,
        /// The period to record for `--midi` pieces.
        #[arg(long, default_value_t = CorpusOptions::default().midi_period, value_parser = parse_period)]
        period: Period,
        /// Print the summary as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Finger the notes of PIG files from the notes alone and report how often each method
    /// matches their fingering (the general match rate of the PIG literature), per file, hand
    /// and overall.
    Plan {
        /// PIG fingering files (`//Version: PianoFingering_v170101`).
        #[arg(long, required = true, num_args = 1..)]
        pig: Vec<PathBuf>,
        /// The methods, side by side: auto (ArGNN and the planner combined), planner, argnn
        /// (the published networks alone). Give it more than once for several.
        #[arg(long, default_values = ["auto"], value_parser = parse_method, action = clap::ArgAction::Append)]
        method: Vec<Method>,
        /// Where ArGNN's networks come from (default: TIPIANO_MODELS, else the built-in ones).
        #[arg(long)]
        models: Option<PathBuf>,
        /// Which ONNX implementation runs them: tract (built in) or onnxruntime.
        #[arg(long, default_value = onnx::Backend::default().as_str(), value_parser = super::synth::parse_backend)]
        backend: onnx::Backend,
        /// Print as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Take the hands away from files that say who plays what, assign them again as
    /// `corpus generate --midi` does for a one-track file, and report how often the
    /// assignment is the files' (per file and overall).
    Hands {
        /// MIDI files with `Right Hand` / `Left Hand` tracks (or two unnamed tracks that keep
        /// to their registers), or PIG files.
        #[arg(required = true, num_args = 1..)]
        files: Vec<PathBuf>,
        /// Print as JSON.
        #[arg(long)]
        json: bool,
    },
}

pub fn run(command: CorpusCommand) -> CommandResult {
    match command {
        CorpusCommand::Plan {
            pig,
            method,
            models,
            backend,
            json,
        } => {
            let store = onnx::ModelStore::chosen(models);
            let mut results = Vec::new();
            for m in method {
                let mut fingerer = m.fingerer(&store, backend)?;
                let files = agreement_with_pig(&pig, fingerer.as_mut())?;
                results.push((m, plan_report(&files)));
            }
            if json {
                let by_method: std::collections::BTreeMap<&str, &PlanReport> =
                    results.iter().map(|(m, r)| (m.as_str(), r)).collect();
                return print_json(&by_method);
            }
            print_plan(&results);
            Ok(())
        }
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
            if let Some(share) = summary.shift_share_before {
                outln!(
                    "  shifts    {} of the true hands' places, {:.0} % of each done before its first note",
                    summary.shifts,
                    100.0 * share
                );
            }
            outln!(
                "  slowed    {} frames of the true motion to the {} m/s speed limit",
                summary.slowed_frames,
                corpus::performer::SPEED_LIMIT
            );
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

/// `corpus hands --json`.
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

impl Overall {
    fn of(total: &PerHand<Agreement>) -> Overall {
        Overall {
            left: total.left,
            matched: total.both.matched,
            notes: total.both.notes,
            rate: total.both.rate(),
            right: total.right,
        }
    }
}

#[derive(serde::Serialize)]
struct FileAgreement {
    file: String,
    left: Agreement,
    right: Agreement,
    rate: Option<f64>,
}

impl FileAgreement {
    fn of(path: &Path, a: &PerHand<Agreement>) -> FileAgreement {
        FileAgreement {
            file: path.display().to_string(),
            left: a.left,
            right: a.right,
            rate: a.both.rate(),
        }
    }
}

/// Every file's agreement added.
fn total<'a>(each: impl Iterator<Item = &'a PerHand<Agreement>>) -> PerHand<Agreement> {
    let mut total = PerHand::<Agreement>::default();
    for a in each {
        total.left.add(a.left);
        total.right.add(a.right);
        total.both.add(a.both);
    }
    total
}

/// One method's line of `corpus plan --json`: its agreement per file and overall, and what
/// making its fingerings playable changed.
#[derive(serde::Serialize)]
struct PlanReport {
    files: Vec<PlanFile>,
    overall: Overall,
    repair: Repair,
    #[serde(skip)]
    total: PerHand<Agreement>,
}

#[derive(serde::Serialize)]
struct PlanFile {
    #[serde(flatten)]
    agreement: FileAgreement,
    repair: Repair,
}

fn plan_report(files: &[(PathBuf, Judged)]) -> PlanReport {
    let total = total(files.iter().map(|(_, j)| &j.agreement));
    let mut repair = Repair::default();
    for (_, j) in files {
        repair.add(j.repair);
    }
    PlanReport {
        files: files
            .iter()
            .map(|(path, j)| PlanFile {
                agreement: FileAgreement::of(path, &j.agreement),
                repair: j.repair,
            })
            .collect(),
        overall: Overall::of(&total),
        repair,
        total,
    }
}

/// A match rate as the tables print it: `83.9`, `–` without notes.
fn pct(a: &Agreement) -> String {
    a.rate()
        .map_or("–".to_string(), |r| format!("{:.1}", 100.0 * r))
}

/// The methods side by side: per file, each method's left, right and both; then overall, and
/// what each method's repair changed.
fn print_plan(results: &[(Method, PlanReport)]) {
    let Some((_, first)) = results.first() else {
        return;
    };
    let width = first
        .files
        .iter()
        .map(|f| f.agreement.file.len())
        .max()
        .unwrap_or(4)
        .max(7);
    let mut head = format!("{:<width$}  {:>6}", "", "");
    let mut sub = format!("{:<width$}  {:>6}", "file", "notes");
    for (m, _) in results {
        head.push_str(&format!("  {:^20}", format!("{m} (%)")));
        sub.push_str(&format!("  {:>6} {:>6} {:>6}", "left", "right", "both"));
    }
    outln!("{}", head.trim_end());
    outln!("{sub}");
    let row = |name: &str, notes: usize, rates: Vec<&PerHand<Agreement>>| {
        let mut line = format!("{name:<width$}  {notes:>6}");
        for a in rates {
            line.push_str(&format!(
                "  {:>6} {:>6} {:>6}",
                pct(&a.left),
                pct(&a.right),
                pct(&a.both)
            ));
        }
        outln!("{line}");
    };
    for (k, f) in first.files.iter().enumerate() {
        let rates: Vec<PerHand<Agreement>> = results
            .iter()
            .map(|(_, r)| {
                let a = &r.files[k].agreement;
                PerHand {
                    left: a.left,
                    right: a.right,
                    both: Agreement {
                        matched: a.left.matched + a.right.matched,
                        notes: a.left.notes + a.right.notes,
                    },
                }
            })
            .collect();
        row(
            &f.agreement.file,
            rates[0].both.notes,
            rates.iter().collect(),
        );
    }
    row(
        "overall",
        first.total.both.notes,
        results.iter().map(|(_, r)| &r.total).collect(),
    );
    outln!("general match rate against the files' fingering (best published PIG models: 64–68 %)");
    for (m, r) in results {
        let found = r.repair.found.problems();
        let left = r.repair.left.problems();
        outln!(
            "{m}: {found} pairs of notes the hand could not play as fingered; {} notes \
             re-fingered to play them, {left} pairs left as they were (the repair found no \
             playable fingering of them)",
            r.repair.changed
        );
    }
}

fn print_agreement(
    files: &[(PathBuf, PerHand<Agreement>)],
    json: bool,
    says: &str,
) -> CommandResult {
    let rows: Vec<FileAgreement> = files
        .iter()
        .map(|(path, a)| FileAgreement::of(path, a))
        .collect();
    let total = total(files.iter().map(|(_, a)| a));
    if json {
        return print_json(&AgreementReport {
            files: rows,
            overall: Overall::of(&total),
        });
    }
    let width = rows.iter().map(|r| r.file.len()).max().unwrap_or(4).max(7);
    outln!(
        "{:<width$}  {:>7}  {:>6}  {:>6}  {:>6}",
        "file",
        "notes",
        "left %",
        "right %",
        "both %"
    );
    for (r, (_, a)) in rows.iter().zip(files) {
        outln!(
            "{:<width$}  {:>7}  {:>6}  {:>7}  {:>6}",
            r.file,
            a.both.notes,
            pct(&a.left),
            pct(&a.right),
            pct(&a.both)
        );
    }
    outln!(
        "{:<width$}  {:>7}  {:>6}  {:>7}  {:>6}",
        "overall",
        total.both.notes,
        pct(&total.left),
        pct(&total.right),
        pct(&total.both)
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
