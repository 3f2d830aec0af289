//! `tipiano annot …`: fingering extraction, review queues, applying reviews, review status,
//! gesture boundaries and the per-frame fingering matrix.

use super::{CommandResult, parse_choice, parse_pass, pieces_bar, print_json};
use crate::output::{figure, outln};
use annot::accuracy::{self, Accuracy};
use annot::apply::{self, ApplyOptions};
use annot::boundaries::{self, BoundaryReport};
use annot::extract::{self, ExtractOptions, ExtractReport};
use annot::queue::{self, QueueOptions};
use annot::review_file::short;
use annot::status;
use clap::{Args, Subcommand};
use data_schema::PieceId;
use data_schema::Timestamp;
use data_schema::dataset::{Dataset, MotionSource};
use data_schema::durable::lock::{Access, ReadLock, WriteLock};
use data_schema::tables::fingering::{Choice, ReviewPass};
use std::path::PathBuf;

/// Which notes a review queue holds: `annot queue`'s and `annot serve`'s, one set of options.
#[derive(Args)]
pub struct Selection {
    /// The review pass (a queue file leaves out the notes already decided in it).
    #[arg(long, default_value = "r1", value_parser = parse_pass)]
    pass: ReviewPass,
    /// At most this many notes.
    #[arg(long)]
    max: Option<usize>,
    /// Notes proposed with confidence below this.
    #[arg(long, default_value_t = 0.9)]
    below: f64,
    /// Only these pieces.
    #[arg(long, num_args = 1.., value_parser = super::parse_piece)]
    pieces: Vec<PieceId>,
}

impl Selection {
    /// The queue's options, `views` beside them.
    fn options(self, views: bool) -> QueueOptions {
        QueueOptions {
            pass: self.pass,
            below: self.below,
            max: self.max,
            pieces: self.pieces,
            views,
        }
    }
}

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
        /// Motion to extract from: captured, truth (to check the rules), synthesized, or a folder.
        #[arg(long, default_value = "captured", value_parser = super::parse_motion)]
        motion: MotionSource,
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
        #[command(flatten)]
        selection: Selection,
        /// Also a viewer page per queued piece among the pictures (as `tipiano view` writes
        /// it: the captured motion, fingers numbered by the proposals) and `index.html` there,
        /// linking each queued note to its page a second before its onset.
        #[arg(long)]
        view: bool,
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
        #[arg(long, value_parser = Timestamp::parse)]
        at: Option<Timestamp>,
        /// Validate the file and say what applying it would do, changing nothing.
        #[arg(long)]
        check: bool,
        /// Print as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Review the queue in a local web app, one key per decision (1–5, Enter, ?, ←/→, z):
    /// each decision written at once through the same crash-safe step as `apply`.
    Serve {
        /// The dataset folder.
        #[arg(long)]
        dataset: PathBuf,
        /// Who reviews.
        #[arg(long)]
        reviewer: String,
        #[command(flatten)]
        selection: Selection,
        /// The port on 127.0.0.1 (0: any free one).
        #[arg(long, default_value_t = 8080)]
        port: u16,
        /// Listen on this address instead (IP:PORT), e.g. to review from another machine of
        /// a network you trust: the app has no passwords.
        #[arg(long)]
        listen: Option<std::net::SocketAddr>,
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
        } => {
            let dataset = Dataset::open(&dataset)?;
            let pieces = dataset.pieces(None)?;
            let options = ExtractOptions { motion };
            let lock = WriteLock::acquire(&dataset, "tipiano annot extract")?;
            let bar = pieces_bar("extracting", pieces.len());
            let report = extract::run(&dataset, &lock, &pieces, &options, || bar.inc(1))?;
            bar.finish_and_clear();
            if json {
                return print_json(&report);
            }
            print_extract(&report);
            super::say_piano(dataset.root(), report.piano);
            Ok(())
        }
        AnnotCommand::Queue {
            dataset,
            out,
            selection,
            view,
        } => {
            let dataset = Dataset::open(&dataset)?;
            let options = selection.options(view);
            let access = Access::acquire(&dataset, "tipiano annot queue")?;
            let report = queue::queue(&dataset, &access, &options, &out)?;
            outln!(
                "wrote {} notes to {} (pictures in {})",
                report.notes,
                report.file.display(),
                report.pictures.display()
            );
            if !report.marked_queued {
                outln!(
                    "  {} cannot be written by this user: its notes are not marked queued \
                     (`annot status` will not count them); apply the review where it can be",
                    dataset.root().display()
                );
            }
            if let Some(views) = report.views {
                outln!(
                    "  {} viewer pages, {:.1} MB in all (largest {:.1} MB): open {}",
                    views.pages,
                    views.bytes as f64 / 1e6,
                    views.largest_bytes as f64 / 1e6,
                    report.pictures.join(annot::views::INDEX).display()
                );
            }
            Ok(())
        }
        AnnotCommand::Apply {
            file,
            dataset,
            reviewer,
            pass,
            at,
            check,
            json,
        } => {
            let dataset = Dataset::open(&dataset)?;
            let reviewer = reviewer.trim().to_string();
            if reviewer.is_empty() {
                return Err("--reviewer: give the reviewer's name".into());
            }
            let options = ApplyOptions {
                reviewer,
                pass,
                at: at.unwrap_or_else(Timestamp::now),
            };
            let report = if check {
                apply::check(&dataset, &ReadLock::acquire(&dataset)?, &file, &options)?
            } else {
                let lock = WriteLock::acquire(&dataset, "tipiano annot apply")?;
                apply::apply(&dataset, &lock, &file, &options)?
            };
            if json {
                return print_json(&report);
            }
            outln!(
                "{} {}: {} rows — {} accepted, {} changed, {} unsure, {} not reviewed, {} agreed with another reviewer, {} conflicts, {} already applied{}",
                if check { "checked" } else { "applied" },
                file.display(),
                report.rows,
                report.accepted,
                report.changed,
                report.unsure,
                report.not_reviewed,
                report.agreed,
                report.conflicts,
                report.repeated,
                if check {
                    " (would be; nothing applied)"
                } else {
                    ""
                }
            );
            if report.not_reviewed > 0 {
                outln!(
                    "  {} rows left blank: nothing recorded for them, their notes still queued \
                     (write a finger, `ok` to accept, or `?` if unsure)",
                    report.not_reviewed
                );
            }
            if report.onsets_of_another_locale > 0 {
                outln!(
                    "  {} rows' onset_s as a spreadsheet of another locale rewrote them (a \
                     decimal comma, or the point dropped as a thousands separator): each the \
                     note's own time, read as such",
                    report.onsets_of_another_locale
                );
            }
            Ok(())
        }
        AnnotCommand::Serve {
            dataset,
            reviewer,
            selection,
            port,
            listen,
        } => {
            let dataset = Dataset::open(&dataset)?;
            let reviewer = reviewer.trim().to_string();
            if reviewer.is_empty() {
                return Err("--reviewer: give the reviewer's name".into());
            }
            let queue = selection.options(false);
            let pass = queue.pass;
            let root = dataset.root().display().to_string();
            let options = annot::serve::ServeOptions {
                reviewer: reviewer.clone(),
                queue,
                listen: listen.unwrap_or_else(|| {
                    std::net::SocketAddr::from((std::net::Ipv4Addr::LOCALHOST, port))
                }),
            };
            let server = annot::serve::Server::bind(dataset, options)?;
            outln!(
                "reviewing {} queued notes of {root} (pass {}) as {reviewer}: open {}",
                server.queued(),
                pass.as_str(),
                server.url()
            );
            outln!(
                "  every decision is on disk when the page shows it; Ctrl-C stops (nothing is lost)"
            );
            server.run()?;
            Ok(())
        }
        AnnotCommand::Status { dataset, json } => {
            let dataset = Dataset::open(&dataset)?;
            let status = status::of_dataset(&dataset, &ReadLock::acquire(&dataset)?)?;
            if json {
                return print_json(&status);
            }
            print_status(&status);
            Ok(())
        }
        AnnotCommand::Boundaries { dataset, json } => {
            let dataset = Dataset::open(&dataset)?;
            let pieces = dataset.pieces(None)?;
            let lock = WriteLock::acquire(&dataset, "tipiano annot boundaries")?;
            let bar = pieces_bar("boundaries", pieces.len());
            let report = boundaries::run(&dataset, &lock, &pieces, || bar.inc(1))?;
            bar.finish_and_clear();
            if json {
                return print_json(&report);
            }
            print_boundaries(&report);
            Ok(())
        }
        AnnotCommand::Frames { dataset, source } => {
            let dataset = Dataset::open(&dataset)?;
            let pieces = dataset.pieces(None)?;
            let bar = pieces_bar("frames", pieces.len());
            let fingered = annot::frames::write_all(&dataset, &pieces, source, || bar.inc(1))?;
            bar.finish_and_clear();
            outln!(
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

fn print_extract(report: &ExtractReport) {
    outln!(
        "wrote {} in {:.1} s: {} proposals, {} reviewed notes kept as they were",
        report.wrote.display(),
        report.seconds,
        report.merge.proposed,
        report.merge.kept_human
    );
    match &report.scores {
        Some(a) => print_accuracy(a),
        None => outln!("no ground truth in this dataset: accuracy not scored"),
    }
}

fn print_status(s: &status::Status) {
    outln!(
        "{:<24} {:>7} {:>9} {:>7} {:>6} {:>6} {:>6} {:>7} {:>9}",
        "piece",
        "notes",
        "automatic",
        "queued",
        "R1",
        "R2",
        "R3",
        "unsure",
        "conflicts"
    );
    let line = |name: &str, c: &status::Counts| {
        outln!(
            "{name:<24} {:>7} {:>9} {:>7} {:>6} {:>6} {:>6} {:>7} {:>9}",
            c.notes,
            c.automatic,
            c.queued,
            c.reviewed.r1,
            c.reviewed.r2,
            c.reviewed.r3,
            c.unsure.total(),
            c.conflicts
        )
    };
    for (piece, c) in &s.pieces {
        line(piece, c);
    }
    line("total", &s.total);
    match s.kappa {
        Some(k) => outln!(
            "\nCohen's kappa over {} doubly reviewed notes: {k:.3}",
            s.doubly_reviewed
        ),
        None => outln!("\nno doubly reviewed notes: kappa undefined"),
    }
    for c in &s.conflicts {
        let who: Vec<String> = c
            .decisions
            .iter()
            .map(|(r, code)| format!("{r}: {}", short(*code)))
            .collect();
        outln!(
            "conflict {} note {} ({}): {}",
            c.piece_id,
            c.note_id,
            c.pass.as_str(),
            who.join(", ")
        );
    }
    if !s.comments.is_empty() {
        outln!("\ncomments ({}):", s.comments.len());
    }
    for c in s.comments.iter().take(SHOWN_COMMENTS) {
        let said = match c.outcome {
            annot::audit::Outcome::Unsure => "unsure".to_string(),
            _ => short(c.code),
        };
        outln!(
            "  {} note {} ({}) {}, {said}: {}",
            c.piece_id,
            c.note_id,
            c.pass.as_str(),
            c.reviewer,
            c.comment
        );
    }
    if s.comments.len() > SHOWN_COMMENTS {
        outln!(
            "  … and {} more (--json lists them all)",
            s.comments.len() - SHOWN_COMMENTS
        );
    }
}

/// Comments `annot status` prints (`--json` has them all).
const SHOWN_COMMENTS: usize = 30;

fn print_boundaries(report: &BoundaryReport) {
    outln!(
        "wrote {}: {} detected gestures, {} reviewed ones kept",
        report.wrote.display(),
        report.gestures,
        report.kept_human
    );
    let Some(hands) = &report.per_hand else {
        return;
    };
    outln!(
        "boundary events within ±{} frames of the truth:",
        boundaries::TOLERANCE_FRAMES
    );
    let show = |v: Option<f64>| figure(v, 3);
    for (name, t) in [
        ("placed", hands.both.placed),
        ("lifted", hands.both.lifted),
        ("both", hands.both.all()),
    ] {
        let (p, r, f) = t.prf();
        outln!(
            "  {name:<7} P {}  R {}  F1 {}  ({} detected, {} true)",
            show(p),
            show(r),
            show(f),
            t.detected,
            t.truth
        );
    }
    for (hand, events) in [("left", hands.left), ("right", hands.right)] {
        outln!(
            "  {hand:<7} F1 placed {}, lifted {}",
            show(events.placed.prf().2),
            show(events.lifted.prf().2)
        );
    }
}

fn percent(c: &accuracy::Count) -> String {
    c.fraction()
        .map_or("–".into(), |f| format!("{:.1} %", 100.0 * f))
}

fn print_accuracy(a: &Accuracy) {
    outln!();
    outln!("accuracy against ground truth ({} notes)", a.overall.notes);
    outln!("  overall     {:>8}", percent(&a.overall));
    outln!("  left hand   {:>8}", percent(&a.left));
    outln!("  right hand  {:>8}", percent(&a.right));
    outln!("  hand only   {:>8}", percent(&a.hand));
    outln!();
    outln!("  difficulty   notes   accuracy");
    for (level, c) in &a.by_difficulty {
        outln!("  {level:>10} {:>7} {:>10}", c.notes, percent(c));
    }
    outln!();
    outln!("  reliability: confidence      notes   mean conf.   accuracy");
    for b in &a.reliability {
        outln!(
            "               [{:.2}, {:.2}{} {:>7} {:>12} {:>10}",
            b.low,
            b.high,
            if b.high >= 1.0 { "]" } else { ")" },
            b.count.notes,
            figure(b.mean_confidence, 3),
            percent(&b.count)
        );
    }
    if let Some(f) = a.errors_in_top_decile {
        outln!();
        outln!(
            "  the 10 % least confident proposals hold {:.1} % of the errors",
            100.0 * f
        );
    }
}
