//! Applying a review file: validate every row, then record every decision in one crash-safe
//! step ([`crate::audit`]).

use crate::audit::{self, Decision, Entry, Outcome, Verdict};
use crate::review_file::{
    Identity, Mark, REQUIRED, from_cell, parse_finger, parse_hand, parse_mark, short,
};
use data_schema::PieceId;
use data_schema::dataset::Dataset;
use data_schema::durable::lock::{ReadLock, WriteLock};
use data_schema::tables::csv_io::{self, Leniency};
use data_schema::tables::fingering::{self, NoteFingering, ReviewPass, ReviewState, Source};
use data_schema::tables::notes;
use data_schema::{DataError, FingeringCode, Hand, Timestamp};
use std::collections::{HashMap, HashSet};
use std::fmt;
use std::path::{Path, PathBuf};

/// Who applies, in which pass, when.
#[derive(Clone, Debug)]
pub struct ApplyOptions {
    /// The reviewer's name.
    pub reviewer: String,
    /// The pass.
    pub pass: ReviewPass,
    /// The time recorded as `reviewed_at`.
    pub at: Timestamp,
}

/// One problem with one row of a review file.
#[derive(Clone, Debug, PartialEq)]
pub struct Problem {
    /// Line in the file, 1-based as editors count (the header is line 1).
    pub line: usize,
    /// The column.
    pub field: String,
    /// What is wrong.
    pub message: String,
}

/// Problems of a review file shown in an error: a wrong file can have thousands (a 50 MB one
/// gave 33 MB of them), and the first ones say what is wrong.
pub const SHOWN_PROBLEMS: usize = 20;

/// Why nothing was applied.
#[derive(Debug)]
pub enum ApplyError {
    /// A file could not be read or written, or the dataset is invalid.
    Data(DataError),
    /// Rows of the review file are invalid (every one listed).
    Rows {
        /// The review file.
        path: PathBuf,
        /// Every problem found.
        problems: Vec<Problem>,
    },
}

impl fmt::Display for ApplyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ApplyError::Data(e) => write!(f, "{e}"),
            ApplyError::Rows { path, problems } => {
                write!(
                    f,
                    "{}: {} problem(s), nothing applied",
                    path.display(),
                    problems.len()
                )?;
                for p in problems.iter().take(SHOWN_PROBLEMS) {
                    write!(f, "\n  line {}, field `{}`: {}", p.line, p.field, p.message)?;
                }
                if problems.len() > SHOWN_PROBLEMS {
                    write!(
                        f,
                        "\n  … and {} more (the first {SHOWN_PROBLEMS} shown: mend those, apply again, and the next come up)",
                        problems.len() - SHOWN_PROBLEMS
                    )?;
                }
                Ok(())
            }
        }
    }
}

impl std::error::Error for ApplyError {}

impl From<DataError> for ApplyError {
    fn from(e: DataError) -> ApplyError {
        ApplyError::Data(e)
    }
}

/// What an application did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct ApplyReport {
    /// Rows read.
    pub rows: usize,
    /// Rows left blank: not reviewed, nothing recorded (the notes stay queued).
    pub not_reviewed: usize,
    /// Proposals kept (`ok`, or the proposed finger written out).
    pub accepted: usize,
    /// Fingers changed.
    pub changed: usize,
    /// Rows marked `?`: recorded with their comments, the notes still queued.
    pub unsure: usize,
    /// Same finger as another reviewer of the pass.
    pub agreed: usize,
    /// A different finger from another reviewer of the pass.
    pub conflicts: usize,
    /// Rows this reviewer had already applied in this pass, with the same finger.
    pub repeated: usize,
    /// Rows whose `onset_s` a spreadsheet of another locale rewrote (`12,5` for 12.5, or
    /// `263554` for 263.554, its point read as a thousands separator), recognised as the
    /// note's own time and read as such.
    pub onsets_of_another_locale: usize,
}

/// A decision on one note: a review file's row, or a key pressed in `annot serve`.
#[derive(Clone, Debug, PartialEq)]
pub struct Decided {
    /// The note.
    pub piece: PieceId,
    /// See `piece`.
    pub note_id: u32,
    /// What the reviewer said.
    pub verdict: Verdict,
    /// Their comment.
    pub comment: Option<String>,
}

/// The rows of a review file as [`read_rows`] finds them.
struct Rows {
    /// The rows with a decision.
    decided: Vec<Decided>,
    /// Rows left blank.
    not_reviewed: usize,
    /// Rows whose `onset_s` another locale rewrote ([`onset_of_another_locale`]).
    onsets_of_another_locale: usize,
}

/// What applying a review file changes: the new fingering table, the audit log's entries for
/// it, and the counts.
struct Plan {
    report: ApplyReport,
    table: Vec<NoteFingering>,
    decisions: Vec<Entry>,
    batch: u64,
}

/// Validates `file` against the dataset, then applies it, holding `lock` throughout. Any
/// invalid row: every problem listed, nothing changed.
pub fn apply(
    dataset: &Dataset,
    lock: &WriteLock,
    file: &Path,
    options: &ApplyOptions,
) -> Result<ApplyReport, ApplyError> {
    let plan = plan_file(dataset, audit::recover(dataset, lock)?, file, options)?;
    commit(dataset, lock, plan)
}

/// One decision recorded by [`decide`]: the log's line, and the note's row as it was before
/// (what an [`undo`] puts back).
#[derive(Clone, Debug, PartialEq)]
pub struct Recorded {
    /// The decision as logged.
    pub decision: Decision,
    /// The row before it.
    pub before: NoteFingering,
}

/// Records `row`, a decision made elsewhere than in a review file (`annot serve`: one at a
/// time, as the keys are pressed), through the same crash-safe step as [`apply`], `source`
/// naming where it came from in the log; `None` where it is the reviewer's standing word
/// already. The note must have a fingering row and the finger be of the note's hand (the
/// caller checks, as [`apply`] checks a file's rows).
pub fn decide(
    dataset: &Dataset,
    lock: &WriteLock,
    row: Decided,
    source: &str,
    options: &ApplyOptions,
) -> Result<Option<Recorded>, ApplyError> {
    let log = audit::recover(dataset, lock)?;
    let table = fingering::read(&dataset.fingering_path())?;
    let before = table
        .iter()
        .find(|r| r.piece_id == row.piece && r.note_id == row.note_id)
        .cloned()
        .ok_or_else(|| {
            DataError::invalid(
                dataset.fingering_path(),
                format!(
                    "note {} of piece {} has no fingering",
                    row.note_id, row.piece
                ),
            )
        })?;
    let rows = Rows {
        decided: vec![row],
        not_reviewed: 0,
        onsets_of_another_locale: 0,
    };
    let plan = plan(dataset, log, table, rows, source, options)?;
    let decision = plan.decisions.iter().find_map(|e| match e {
        Entry::Decision(d) => Some(d.clone()),
        _ => None,
    });
    commit(dataset, lock, plan)?;
    Ok(decision.map(|decision| Recorded { decision, before }))
}

/// Writes `plan`: its decisions to the log as a pending batch, the table, the commit line.
fn commit(dataset: &Dataset, lock: &WriteLock, plan: Plan) -> Result<ApplyReport, ApplyError> {
    if plan.decisions.is_empty() {
        return Ok(plan.report);
    }
    let audit_path = dataset.audit_path();
    lock.committing(|| {
        audit::append(&audit_path, &plan.decisions)?;
        fingering::write(&dataset.fingering_path(), &plan.table)?;
        audit::append(&audit_path, &[Entry::Commit { batch: plan.batch }])
    })?;
    Ok(plan.report)
}

/// What [`apply`] would do with `file` — the same validation, the same counts — writing
/// nothing at all (`annot apply --check`: a reviewer can check a file before handing it in,
/// on a dataset they may not write). The log is read as it stands ([`audit::committed`]).
pub fn check(
    dataset: &Dataset,
    lock: &ReadLock,
    file: &Path,
    options: &ApplyOptions,
) -> Result<ApplyReport, ApplyError> {
    Ok(plan_file(dataset, audit::committed(dataset, lock)?, file, options)?.report)
}

/// What applying the review file `file` over the committed decisions `log` changes: its rows
/// read and validated against the table as it stands, then planned.
fn plan_file(
    dataset: &Dataset,
    log: audit::Log,
    file: &Path,
    options: &ApplyOptions,
) -> Result<Plan, ApplyError> {
    let table = fingering::read(&dataset.fingering_path())?;
    let rows = read_rows(dataset, &table, file)?;
    plan(
        dataset,
        log,
        table,
        rows,
        &file.display().to_string(),
        options,
    )
}

/// What applying `file` over the committed decisions `log` changes.
fn plan(
    dataset: &Dataset,
    log: audit::Log,
    mut table: Vec<NoteFingering>,
    rows: Rows,
    source: &str,
    options: &ApplyOptions,
) -> Result<Plan, ApplyError> {
    let fingering_path = dataset.fingering_path();
    let Rows {
        decided: rows,
        not_reviewed,
        onsets_of_another_locale,
    } = rows;
    let index: HashMap<(PieceId, u32), usize> = table
        .iter()
        .enumerate()
        .map(|(i, r)| ((r.piece_id.clone(), r.note_id), i))
        .collect();
    let standing = audit::standing(&log.decisions);
    let batch = log.next_batch;
    let mut report = ApplyReport {
        rows: rows.len() + not_reviewed,
        not_reviewed,
        onsets_of_another_locale,
        ..ApplyReport::default()
    };
    let mut decisions = Vec::new();
    for row in &rows {
        let i = *index
            .get(&(row.piece.clone(), row.note_id))
            .ok_or_else(|| {
                DataError::invalid(
                    &fingering_path,
                    format!(
                        "note {} of piece {} vanished while applying",
                        row.note_id, row.piece
                    ),
                )
            })?;
        let old = table[i].clone();
        let before = standing
            .get(&(row.piece.clone(), row.note_id, options.pass))
            .map(Vec::as_slice)
            .unwrap_or_default();
        // The same as this reviewer's standing word on the note in this pass: nothing new.
        let mine = before.iter().find(|d| d.reviewer == options.reviewer);
        if mine.is_some_and(|d| d.verdict() == Some(row.verdict)) {
            report.repeated += 1;
            continue;
        }
        // The fingers the pass's other reviewers gave (an unsure decision gives none).
        let others: Vec<FingeringCode> = before
            .iter()
            .filter(|d| d.reviewer != options.reviewer)
            .filter_map(|d| match d.verdict() {
                Some(Verdict::Finger(code)) => Some(code),
                _ => None,
            })
            .collect();
        let (outcome, code) = match row.verdict {
            Verdict::Unsure => (Outcome::Unsure, old.code),
            Verdict::Finger(code) if others.is_empty() && code == old.code => {
                (Outcome::Accepted, code)
            }
            Verdict::Finger(code) if others.is_empty() => (Outcome::Changed, code),
            Verdict::Finger(code) if others.iter().all(|&c| c == code) => (Outcome::Agreed, code),
            Verdict::Finger(code) => (Outcome::Conflict, code),
        };
        match outcome {
            Outcome::Accepted | Outcome::Changed => {
                table[i] = NoteFingering {
                    code,
                    confidence: 1.0,
                    source: Source::Human,
                    review: ReviewState::Reviewed,
                    reviewer: Some(options.reviewer.clone()),
                    pass: Some(options.pass),
                    reviewed_at: Some(options.at.clone()),
                    ..old.clone()
                };
                if outcome == Outcome::Accepted {
                    report.accepted += 1;
                } else {
                    report.changed += 1;
                }
            }
            Outcome::Agreed => report.agreed += 1,
            Outcome::Conflict => {
                table[i].review = ReviewState::Conflict;
                report.conflicts += 1;
            }
            Outcome::Unsure => report.unsure += 1,
            Outcome::Undone => unreachable!("a verdict is never an undo"),
        }
        decisions.push(Entry::Decision(Decision {
            batch,
            piece_id: row.piece.clone(),
            note_id: row.note_id,
            pass: options.pass,
            reviewer: options.reviewer.clone(),
            at: options.at.clone(),
            old_code: old.code,
            old_source: old.source,
            new_code: code,
            outcome,
            comment: row.comment.clone(),
            file: source.to_string(),
            restores: None,
        }));
    }
    Ok(Plan {
        report,
        table,
        decisions,
        batch,
    })
}

/// Takes back `undone`, its reviewer's standing decision on its note (`annot serve`'s undo),
/// through the same crash-safe step as [`apply`]: the note's row as it was before (`before`,
/// which the caller kept when the decision was made) where the decision had changed it, and an
/// [`Outcome::Undone`] line in the log, after which the reviewer's word before that one stands
/// again. Refused, changing nothing, where the decision is no longer the reviewer's standing
/// word or the row has changed since (another reviewer, a later `apply`).
pub fn undo(
    dataset: &Dataset,
    lock: &WriteLock,
    undone: &Decision,
    before: &NoteFingering,
    source: &str,
    at: &Timestamp,
) -> Result<(), ApplyError> {
    let log = audit::recover(dataset, lock)?;
    let path = dataset.fingering_path();
    let refuse = |why: String| ApplyError::Data(DataError::invalid(&path, why));
    let note = (undone.piece_id.clone(), undone.note_id, undone.pass);
    let standing = audit::standing(&log.decisions);
    let mine = standing
        .get(&note)
        .and_then(|words| words.iter().find(|d| d.reviewer == undone.reviewer));
    if mine.copied() != Some(undone) {
        return Err(refuse(format!(
            "note {} of piece {}: that decision is no longer {}'s latest there: nothing undone",
            undone.note_id, undone.piece_id, undone.reviewer
        )));
    }
    let mut table = fingering::read(&path)?;
    let i = table
        .iter()
        .position(|r| r.piece_id == undone.piece_id && r.note_id == undone.note_id)
        .ok_or_else(|| {
            refuse(format!(
                "note {} of piece {} has no fingering",
                undone.note_id, undone.piece_id
            ))
        })?;
    let now = table[i].clone();
    if !audit::reflects(Some(&now), undone) {
        return Err(refuse(format!(
            "note {} of piece {} was changed since: nothing undone",
            undone.note_id, undone.piece_id
        )));
    }
    let restored = match undone.outcome {
        Outcome::Accepted | Outcome::Changed => before.clone(),
        Outcome::Conflict => NoteFingering {
            review: before.review,
            ..now.clone()
        },
        Outcome::Agreed | Outcome::Unsure | Outcome::Undone => now.clone(),
    };
    let batch = log.next_batch;
    let entry = Decision {
        batch,
        piece_id: undone.piece_id.clone(),
        note_id: undone.note_id,
        pass: undone.pass,
        reviewer: undone.reviewer.clone(),
        at: at.clone(),
        old_code: now.code,
        old_source: now.source,
        new_code: restored.code,
        outcome: Outcome::Undone,
        comment: None,
        file: source.to_string(),
        restores: Some(audit::Restored {
            source: restored.source,
            review: restored.review,
        }),
    };
    table[i] = restored;
    commit(
        dataset,
        lock,
        Plan {
            report: ApplyReport::default(),
            table,
            decisions: vec![Entry::Decision(entry)],
            batch,
        },
    )
    .map(|_| ())
}

/// `piece` as the dataset spells it: a spreadsheet reads an id like `001` as the number 1 and
/// saves it as `1`; such an id is mapped back where exactly one of the dataset's pieces has
/// that number.
fn restore_zeros(piece: PieceId, pieces: &HashSet<&PieceId>) -> PieceId {
    let Ok(number) = piece.as_str().parse::<u64>() else {
        return piece;
    };
    if pieces.contains(&piece) {
        return piece;
    }
    let same: Vec<&&PieceId> = pieces
        .iter()
        .filter(|p| p.as_str().bytes().all(|b| b.is_ascii_digit()))
        .filter(|p| p.as_str().parse::<u64>() == Ok(number))
        .collect();
    match same.as_slice() {
        [only] => (**only).clone(),
        _ => piece,
    }
}

/// Reads and validates every row of `file` against the notes and the fingering `table`, blank
/// ones too (a blank row with a changed identity is still a file gone wrong).
fn read_rows(dataset: &Dataset, table: &[NoteFingering], file: &Path) -> Result<Rows, ApplyError> {
    let review = csv_io::read_with(
        file,
        &REQUIRED,
        Leniency {
            extra_columns: true,
            semicolons: true,
            ragged_rows: true,
        },
    )?;
    let has_fingering: HashSet<(&PieceId, u32)> =
        table.iter().map(|r| (&r.piece_id, r.note_id)).collect();
    // Each note's hand where notes.parquet knows it (a track name, the score's staff), and
    // the time and key the review file was written with.
    let known_notes: HashMap<(PieceId, u32), (Option<Hand>, f64, data_schema::Key)> =
        notes::read(&dataset.notes_path())?
            .into_iter()
            .map(|n| ((n.piece_id, n.note_id), (n.hand, n.onset_s, n.key)))
            .collect();
    let mut of_another_locale = 0;
    let mut not_reviewed = 0;
    let pieces: HashSet<&PieceId> = known_notes.keys().map(|(p, _)| p).collect();
    let mut problems = Vec::new();
    let mut rows = Vec::new();
    let mut seen: HashMap<(PieceId, u32), usize> = HashMap::new();
    for (line, record) in &review.records {
        let line = *line;
        let cell = |name: &str| from_cell(review.field(record, name));
        if record.len() < review.width() {
            problems.push(Problem {
                line,
                field: "-".into(),
                message: format!(
                    "the row has {} fields, the header {}: a cell was deleted or the row cut short",
                    record.len(),
                    review.width()
                ),
            });
            continue;
        }
        let mut problem = |field: &str, message: String| {
            problems.push(Problem {
                line,
                field: field.into(),
                message,
            })
        };
        let piece = match PieceId::new(cell("piece_id")) {
            Ok(p) => restore_zeros(p, &pieces),
            Err(e) => {
                problem("piece_id", e);
                continue;
            }
        };
        let Ok(note_id) = cell("note_id").parse::<u32>() else {
            problem(
                "note_id",
                format!("`{}` is not a note number", cell("note_id")),
            );
            continue;
        };
        let Some(&(note_hand, note_onset_s, note_key)) = known_notes.get(&(piece.clone(), note_id))
        else {
            problem(
                "note_id",
                format!("note {note_id} of piece {piece} is not in notes.parquet"),
            );
            continue;
        };
        if !has_fingering.contains(&(&piece, note_id)) {
            problem(
                "note_id",
                format!("note {note_id} of piece {piece} has no fingering to review"),
            );
            continue;
        }
        let proposed = match (
            parse_hand(cell("proposed_hand")),
            parse_finger(cell("proposed_finger")),
        ) {
            (Ok(Some(h)), Ok(Some(f))) => FingeringCode::of(h, f),
            _ => {
                problem("proposed_finger", "the proposed hand and finger were changed or removed: put them back (fill in `hand` and `finger` instead)".into());
                continue;
            }
        };
        let written = cell("onset_s");
        let identity = |onset_s: f64| Identity {
            piece_id: piece.to_string(),
            note_id,
            onset_s,
            pitch: cell("pitch").to_string(),
            proposed,
        };
        let as_written = written.parse::<f64>().ok();
        if as_written.is_none_or(|t| identity(t).checksum() != cell("checksum")) {
            // The note's own time, as the queue wrote it, where another locale's spreadsheet
            // rewrote it and the rest of the row is as it was: read as what it was.
            let mended = onset_of_another_locale(written, note_onset_s)
                .filter(|&t| identity(t).checksum() == cell("checksum"));
            if mended.is_some() {
                of_another_locale += 1;
            } else {
                let (field, message) = identity_changed(
                    written,
                    as_written,
                    note_onset_s,
                    cell("pitch"),
                    &note_key.name(),
                );
                problem(field, message);
                continue;
            }
        }
        let comment = Some(cell("comment").to_string()).filter(|c| !c.trim().is_empty());
        let verdict = match (parse_hand(cell("hand")), parse_mark(cell("finger"))) {
            (Err(m), _) => {
                problem("hand", m);
                continue;
            }
            (_, Err(m)) => {
                problem("finger", m);
                continue;
            }
            (Ok(_), Ok(Mark::Unsure)) => Some(Verdict::Unsure),
            (Ok(None), Ok(Mark::Blank)) if comment.is_some() => {
                problem(
                    "finger",
                    "a comment but no decision: write `?` to record it as unsure (the note \
                     stays queued), or a finger, or `ok` to accept the proposal"
                        .into(),
                );
                continue;
            }
            (Ok(None), Ok(Mark::Blank)) => None,
            (Ok(Some(h)), Ok(Mark::Blank)) => {
                problem(
                    "finger",
                    format!(
                        "the hand says {h} but no finger is given: write the finger, or `ok` \
                         to accept the proposal"
                    ),
                );
                continue;
            }
            (Ok(Some(h)), Ok(Mark::Accept)) if Some(h) != proposed.hand() => {
                problem(
                    "finger",
                    format!(
                        "`ok` accepts the proposal, {}, but the hand column says {h}: give \
                         the finger",
                        short(proposed)
                    ),
                );
                continue;
            }
            (Ok(_), Ok(Mark::Accept)) => Some(Verdict::Finger(proposed)),
            (Ok(Some(h)), Ok(Mark::Finger(Some(named), _))) if h != named => {
                problem(
                    "finger",
                    format!(
                        "`{}` is a finger of the {named} hand, the hand column says {h}: \
                         give one of them",
                        cell("finger")
                    ),
                );
                continue;
            }
            (Ok(h), Ok(Mark::Finger(named, f))) => Some(Verdict::Finger(FingeringCode::of(
                named
                    .or(h)
                    .or(proposed.hand())
                    .expect("proposal has a hand"),
                f,
            ))),
        };
        let code = match verdict {
            Some(Verdict::Finger(code)) => Some(code),
            _ => None,
        };
        if let (Some(note_hand), Some(hand)) = (note_hand, code.and_then(|c| c.hand()))
            && note_hand != hand
        {
            problem(
                "hand",
                format!(
                    "note {note_id} of piece {piece} is the {note_hand} hand's (notes.parquet): \
                     give a finger of that hand, or correct the note's hand there first"
                ),
            );
            continue;
        }
        if let Some(first) = seen.insert((piece.clone(), note_id), line) {
            problem(
                "note_id",
                format!("note {note_id} of piece {piece} is also on line {first}"),
            );
            continue;
        }
        match verdict {
            Some(verdict) => rows.push(Decided {
                piece,
                note_id,
                verdict,
                comment,
            }),
            None => not_reviewed += 1,
        }
    }
    if !problems.is_empty() {
        return Err(ApplyError::Rows {
            path: file.to_path_buf(),
            problems,
        });
    }
    Ok(Rows {
        decided: rows,
        not_reviewed,
        onsets_of_another_locale: of_another_locale,
    })
}

/// `written`, an `onset_s` cell, read as the note's time `onset_s` where a spreadsheet of
/// another locale rewrote it and nothing else: a decimal comma (`12,500`), or the point read as
/// a thousands separator and dropped (`263554` for 263.554, or `263.554` back as `263,554`).
/// `None` where it is not that time in any of these readings.
fn onset_of_another_locale(written: &str, onset_s: f64) -> Option<f64> {
    let same = |t: f64| (t - onset_s).abs() < 0.0005;
    let comma = written.replace(',', ".");
    let digits: String = written.chars().filter(|c| c.is_ascii_digit()).collect();
    let thousandths = (onset_s * 1000.0).round();
    let readings = [
        comma.parse::<f64>().ok().filter(|&t| same(t)),
        digits
            .parse::<f64>()
            .ok()
            .filter(|&n| n == thousandths && !digits.is_empty()),
    ];
    readings.into_iter().flatten().next().map(|_| onset_s)
}

/// Which identity column of a row changed, and how, said as plainly as the file shows it:
/// `written` the row's `onset_s` (`as_written` its number), `pitch` its pitch; `onset_s` and
/// `key_name` what the queue wrote for the note.
fn identity_changed(
    written: &str,
    as_written: Option<f64>,
    onset_s: f64,
    pitch: &str,
    key_name: &str,
) -> (&'static str, String) {
    let queued = format!("{onset_s:.3}");
    if as_written.is_none_or(|t| (t - onset_s).abs() >= 0.0005) {
        let how = if as_written.is_none() {
            "not a time in seconds"
        } else {
            "another time"
        };
        return (
            "onset_s",
            format!(
                "`{written}` ({how}) where the file was written with {queued} for this note: \
                 restore it (a spreadsheet of another locale reads 263.554 as 263554: reimport \
                 the file with `.` as its decimal separator)"
            ),
        );
    }
    if pitch.trim() != key_name {
        return (
            "pitch",
            format!("`{pitch}` where the file was written with {key_name}: restore it"),
        );
    }
    (
        "checksum",
        "the row's piece_id, note_id, proposed_hand or proposed_finger (or its checksum) was \
         changed: restore them from the original file (fill in `hand` and `finger` for a \
         decision)"
            .into(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_time_another_locale_rewrote_is_read_as_the_note_s_own_and_no_other() {
        for written in ["263,554", "263554", "263.554.", "263 554"] {
            assert_eq!(
                onset_of_another_locale(written, 263.554),
                Some(263.554),
                "{written}"
            );
        }
        for written in ["263,555", "26355", "", "x", "264.554"] {
            assert_eq!(onset_of_another_locale(written, 263.554), None, "{written}");
        }
        // A changed time is named with the time the file was written with.
        let (field, message) = identity_changed("264.554", Some(264.554), 263.554, "C4", "C4");
        assert_eq!(field, "onset_s");
        assert!(message.contains("`264.554` (another time)") && message.contains("263.554"));
        let (field, _) = identity_changed("263.554", Some(263.554), 263.554, "D4", "C4");
        assert_eq!(field, "pitch");
    }
}
