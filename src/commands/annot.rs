//! `tipiano annot …`: fingering extraction, review queues, applying reviews, review status,
//! gesture boundaries and the per-frame fingering matrix.

use super::{CommandResult, parse_choice, parse_pass, pieces_bar, print_json};
use annot::accuracy::{self, Accuracy};
use annot::apply::{self, ApplyOptions};
use annot::extract::{self, ExtractOptions};
use annot::queue::{self, QueueOptions};
use annot::review_file::short;
use annot::{audit, boundaries, status};
use clap::Subcommand;
use data_schema::FingeringCode;
use data_schema::dataset::{Dataset, PieceId};
use data_schema::lock::WriteLock;
use data_schema::tables::fingering::{self, Choice, ReviewPass};
use metrics::evaluate::{MotionSource, select_pieces};
use std::collections::HashSet;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Subcommand)]
pub enum AnnotCommand {
    /// Propose the finger of every note from the captured fingertips and the key meshes.
    ///
    /// Writes fingering.parquet with source = rule, a confidence, the runner-up and a reason
    /// code per note; notes a reviewer decided are never touched. Where the dataset has ground
    /// truth (simulated corpora), prints accuracy per hand and difficulty and a reliability
    /// table.
    Extract {
        /// The dataset folder.
        #[arg(long)]
        dataset: PathBuf,
        /// Motion to extract from: captured, truth (to check the rules), or a folder.
        #[arg(long, default_value = "captured")]
        motion: String,
        /// Print as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Write a review queue: the doubtful notes, most likely wrong first, as a CSV file for a
    /// spreadsheet, with a picture per note in FILE_pictures/ beside it. Never replaces an
    /// existing file.
    Queue {
        /// The dataset folder.
        #[arg(long)]
        dataset: PathBuf,
        /// The review file to write.
        #[arg(long)]
        out: PathBuf,
        /// The pass: notes already decided in it are left out.
        #[arg(long, default_value = "r1", value_parser = parse_pass)]
        pass: ReviewPass,
        /// At most this many notes.
        #[arg(long)]
        max: Option<usize>,
        /// Notes proposed with confidence below this.
        #[arg(long, default_value_t = 0.9)]
        below: f64,
        /// Only these pieces.
        #[arg(long, num_args = 1..)]
        pieces: Vec<String>,
    },
    /// Apply a reviewed queue file: every row is validated first (nothing is applied if any
    /// row is wrong); decisions are recorded as source = human and in the audit log.
    Apply {
        /// The reviewed CSV file.
        file: PathBuf,
        /// The dataset folder.
        #[arg(long)]
        dataset: PathBuf,
        /// Who reviewed.
        #[arg(long)]
        reviewer: String,
        /// The review pass.
        #[arg(long, default_value = "r1", value_parser = parse_pass)]
        pass: ReviewPass,
        /// The review time to record, ISO 8601 UTC (2026-12-13T09:30:00Z); default now.
        #[arg(long, value_parser = parse_at)]
        at: Option<String>,
        /// Print as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Review progress per piece and in total: automatic, queued, reviewed per pass,
    /// conflicts, and Cohen's kappa between reviewers.
    Status {
        /// The dataset folder.
        #[arg(long)]
        dataset: PathBuf,
        /// Print as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Detect gesture boundaries (hand placed on / lifted from the keys) from the captured
    /// motion into boundaries.parquet; scored against the truth where the dataset has it.
    Boundaries {
        /// The dataset folder.
        #[arg(long)]
        dataset: PathBuf,
        /// Print as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Write the per-frame fingering matrix F (T x 88, codes 0..10) of every piece to
    /// frames/<piece>.parquet.
    Frames {
        /// The dataset folder.
        #[arg(long)]
        dataset: PathBuf,
        /// Which fingering: best (human where reviewed, else rule), human, rule, truth.
        #[arg(long, default_value = "best", value_parser = parse_choice)]
        source: Choice,
    },
}

pub fn run(command: AnnotCommand) -> CommandResult {
    match command {
        AnnotCommand::Extract {
            dataset,
            motion,
            json,
        } => extract_command(&dataset, &motion, json),
        AnnotCommand::Queue {
            dataset,
            out,
            pass,
            max,
            below,
            pieces,
        } => {
            let dataset = Dataset::open(&dataset)?;
            let pieces = pieces
                .iter()
                .map(|p| PieceId::new(p).map_err(|e| format!("--pieces {p}: {e}")))
                .collect::<Result<Vec<_>, _>>()?;
            let options = QueueOptions {
                pass,
                below,
                max,
                pieces,
            };
            let lock = WriteLock::acquire(&dataset, "tipiano annot queue")?;
            let decided: HashSet<(PieceId, u32)> = audit::recover(&dataset, &lock)?
                .decisions
                .into_iter()
                .filter(|d| d.pass == pass.as_str())
                .filter_map(|d| PieceId::new(&d.piece_id).ok().map(|p| (p, d.note_id)))
                .collect();
            let queue = queue::select(&dataset, &options, &decided)?;
            let metas = select_pieces(&dataset, None)?;
            queue::write(&dataset, &lock, &metas, &queue, &out)?;
            println!(
                "wrote {} notes to {} (pictures in {})",
                queue.notes.len(),
                out.display(),
                queue::pictures_dir(&out).display()
            );
            Ok(())
        }
        AnnotCommand::Apply {
            file,
            dataset,
            reviewer,
            pass,
            at,
            json,
        } => {
            let dataset = Dataset::open(&dataset)?;
            let reviewer = reviewer.trim().to_string();
            if reviewer.is_empty() {
                return Err("--reviewer: give the reviewer's name".into());
            }
            let at = match at {
                Some(at) => at,
                None => now_utc(),
            };
            let options = ApplyOptions { reviewer, pass, at };
            let lock = WriteLock::acquire(&dataset, "tipiano annot apply")?;
            let report = apply::apply(&dataset, &lock, &file, &options)?;
            if json {
                return print_json(&report);
            }
            println!(
                "applied {}: {} rows — {} accepted, {} changed, {} agreed with another reviewer, {} conflicts, {} already applied",
                file.display(),
                report.rows,
                report.accepted,
                report.changed,
                report.agreed,
                report.conflicts,
                report.repeated
            );
            Ok(())
        }
        AnnotCommand::Status { dataset, json } => {
            let dataset = Dataset::open(&dataset)?;
            let lock = WriteLock::acquire(&dataset, "tipiano annot status")?;
            let decisions = audit::recover(&dataset, &lock)?.decisions;
            let path = dataset.fingering_path();
            if !path.exists() {
                return Err(format!(
                    "{}: no fingering yet: run `tipiano annot extract`",
                    path.display()
                )
                .into());
            }
            let s = status::status(&fingering::read(&path)?, &decisions);
            if json {
                return print_json(&s);
            }
            println!(
                "{:<24} {:>7} {:>9} {:>7} {:>6} {:>6} {:>6} {:>9}",
                "piece", "notes", "automatic", "queued", "R1", "R2", "R3", "conflicts"
            );
            let line = |name: &str, c: &status::Counts| {
                println!(
                    "{name:<24} {:>7} {:>9} {:>7} {:>6} {:>6} {:>6} {:>9}",
                    c.notes,
                    c.automatic,
                    c.queued,
                    c.reviewed[0],
                    c.reviewed[1],
                    c.reviewed[2],
                    c.conflicts
                )
            };
            for (piece, c) in &s.pieces {
                line(piece, c);
            }
            line("total", &s.total);
            match s.kappa {
                Some(k) => println!(
                    "\nCohen's kappa over {} doubly reviewed notes: {k:.3}",
                    s.doubly_reviewed
                ),
                None => println!("\nno doubly reviewed notes: kappa undefined"),
            }
            for c in &s.conflicts {
                let who: Vec<String> = c
                    .decisions
                    .iter()
                    .map(|(r, code)| {
                        format!(
                            "{r}: {}",
                            FingeringCode::new(i64::from(*code))
                                .map(short)
                                .unwrap_or_default()
                        )
                    })
                    .collect();
                println!(
                    "conflict {} note {} ({}): {}",
                    c.piece_id,
                    c.note_id,
                    c.pass,
                    who.join(", ")
                );
            }
            Ok(())
        }
        AnnotCommand::Boundaries { dataset, json } => {
            let dataset = Dataset::open(&dataset)?;
            let pieces = select_pieces(&dataset, None)?;
            let bar = pieces_bar("boundaries", pieces.len());
            let detected = boundaries::detect_dataset(&dataset, &pieces, || bar.inc(1))?;
            bar.finish_and_clear();
            let truth_path = dataset.truth_boundaries_path();
            let scores = if truth_path.exists() {
                let truth = data_schema::tables::boundaries::read(&truth_path)?;
                Some(boundaries::score(&detected, &truth, dataset.info().fps))
            } else {
                None
            };
            let n = detected.len();
            let lock = WriteLock::acquire(&dataset, "tipiano annot boundaries")?;
            let kept = boundaries::merge(&dataset, &lock, detected)?;
            if json {
                return print_json(&serde_json::json!({
                    "gestures": n, "kept_human": kept, "placed": scores.map(|s| s[0]), "lifted": scores.map(|s| s[1]),
                    "f1": scores.map(|s| { let mut all = s[0]; all.add(s[1]); all.prf().2 }),
                }));
            }
            println!(
                "wrote {}: {n} detected gestures, {kept} reviewed ones kept",
                dataset.boundaries_path().display()
            );
            if let Some(s) = scores {
                let mut all = s[0];
                all.add(s[1]);
                println!(
                    "boundary events within ±{} frames of the truth:",
                    boundaries::TOLERANCE_FRAMES
                );
                for (name, t) in [("placed", s[0]), ("lifted", s[1]), ("both", all)] {
                    let (p, r, f) = t.prf();
                    let show = |v: Option<f64>| v.map_or("–".into(), |v| format!("{v:.3}"));
                    println!(
                        "  {name:<7} P {}  R {}  F1 {}  ({} detected, {} true)",
                        show(p),
                        show(r),
                        show(f),
                        t.detected,
                        t.truth
                    );
                }
            }
            Ok(())
        }
        AnnotCommand::Frames { dataset, source } => {
            let dataset = Dataset::open(&dataset)?;
            let pieces = select_pieces(&dataset, None)?;
            let bar = pieces_bar("frames", pieces.len());
            let fingered = annot::frames::write_all(&dataset, &pieces, source, || bar.inc(1))?;
            bar.finish_and_clear();
            println!(
                "wrote {} ({} pieces, {fingered} notes with a `{}` fingering)",
                dataset
                    .root()
                    .join(data_schema::dataset::files::FRAMES_DIR)
                    .display(),
                pieces.len(),
                source.as_str()
            );
            Ok(())
        }
    }
}

/// Accepts `YYYY-MM-DDTHH:MM:SSZ` with plausible fields, as `reviewed_at` stores it.
fn parse_at(text: &str) -> Result<String, String> {
    let b = text.as_bytes();
    let digits = |r: std::ops::Range<usize>| -> Option<u32> {
        let part = text.get(r)?;
        part.bytes()
            .all(|c| c.is_ascii_digit())
            .then(|| part.parse().ok())?
    };
    let shape = b.len() == 20
        && b[4] == b'-'
        && b[7] == b'-'
        && b[10] == b'T'
        && b[13] == b':'
        && b[16] == b':'
        && b[19] == b'Z';
    let ok = shape
        && digits(0..4).is_some()
        && digits(5..7).is_some_and(|m| (1..=12).contains(&m))
        && digits(8..10).is_some_and(|d| (1..=31).contains(&d))
        && digits(11..13).is_some_and(|h| h < 24)
        && digits(14..16).is_some_and(|m| m < 60)
        && digits(17..19).is_some_and(|s| s < 61);
    if ok {
        Ok(text.to_string())
    } else {
        Err(format!(
            "`{text}` is not an ISO 8601 UTC time like 2026-12-13T09:30:00Z"
        ))
    }
}

/// The current time as ISO 8601 UTC to the second (days-from-civil, Howard Hinnant's
/// algorithm, so no date library is needed for one timestamp).
fn now_utc() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs() as i64);
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        (rem / 60) % 60,
        rem % 60
    )
}

fn extract_command(root: &std::path::Path, motion: &str, json: bool) -> CommandResult {
    let dataset = Dataset::open(root)?;
    let pieces = select_pieces(&dataset, None)?;
    let options = ExtractOptions {
        motion: MotionSource::parse(motion),
    };
    let bar = pieces_bar("extracting", pieces.len());
    let started = Instant::now();
    let proposals = extract::extract(&dataset, &pieces, &options, || bar.inc(1))?;
    let lock = WriteLock::acquire(&dataset, "tipiano annot extract")?;
    let merged = extract::merge(&dataset, &lock, &proposals)?;
    bar.finish_and_clear();
    let seconds = started.elapsed().as_secs_f64();
    let truth = fingering::chosen(&dataset, Choice::Truth)?;
    let scored = (!truth.is_empty()).then(|| accuracy::score(&proposals, &truth, &pieces));
    if json {
        return print_json(&serde_json::json!({
            "accuracy": scored.as_ref().and_then(|a| a.overall.fraction()),
            "scores": scored,
            "merge": merged,
            "seconds": seconds,
            "wrote": dataset.fingering_path(),
        }));
    }
    println!(
        "wrote {} in {seconds:.1} s: {} proposals, {} reviewed notes kept as they were",
        dataset.fingering_path().display(),
        merged.proposed,
        merged.kept_human
    );
    match &scored {
        Some(a) => print_accuracy(a),
        None => println!("no ground truth in this dataset: accuracy not scored"),
    }
    Ok(())
}

fn percent(c: &accuracy::Count) -> String {
    c.fraction()
        .map_or("–".into(), |f| format!("{:.1} %", 100.0 * f))
}

fn print_accuracy(a: &Accuracy) {
    println!();
    println!("accuracy against ground truth ({} notes)", a.overall.notes);
    println!("  overall     {:>8}", percent(&a.overall));
    println!("  left hand   {:>8}", percent(&a.left));
    println!("  right hand  {:>8}", percent(&a.right));
    println!("  hand only   {:>8}", percent(&a.hand));
    println!();
    println!("  difficulty   notes   accuracy");
    for (level, c) in &a.by_difficulty {
        println!("  {level:>10} {:>7} {:>10}", c.notes, percent(c));
    }
    println!();
    println!("  reliability: confidence      notes   mean conf.   accuracy");
    for b in &a.reliability {
        println!(
            "               [{:.2}, {:.2}{} {:>7} {:>12} {:>10}",
            b.low,
            b.high,
            if b.high >= 1.0 { "]" } else { ")" },
            b.count.notes,
            b.mean_confidence.map_or("–".into(), |m| format!("{m:.3}")),
            percent(&b.count)
        );
    }
    if let Some(f) = a.errors_in_top_decile {
        println!();
        println!(
            "  the 10 % least confident proposals hold {:.1} % of the errors",
            100.0 * f
        );
    }
}
