//! The audit log (`audit.jsonl`): every decision a review made, old → new, appended and never
//! rewritten, and the commit protocol that keeps it and `fingering.parquet` in step.
//!
//! Applying a review file is: append its decisions (fsynced) as a *pending* batch, replace
//! `fingering.parquet` atomically, append a `commit` line. A process killed between those steps
//! leaves a pending batch; [`recover`] (run before anything reads the log) looks at
//! `fingering.parquet` to see whether the replacement happened and appends `commit` or `abort`
//! accordingly. Either way the dataset holds exactly the old or exactly the new state, and the
//! log says which.

use data_schema::PieceId;
use data_schema::dataset::Dataset;
use data_schema::durable::lock::{ReadLock, WriteLock};
use data_schema::input::Cap;
use data_schema::tables::fingering::{self, NoteFingering, ReviewPass, ReviewState, Source};
use data_schema::{DataError, FingeringCode, Location, Timestamp};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap};
use std::io::{BufRead, Write};
use std::path::Path;

/// What a decision did to its note.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Outcome {
    /// The reviewer kept the proposal.
    Accepted,
    /// The reviewer gave another finger.
    Changed,
    /// Another reviewer of the same pass had given the same finger.
    Agreed,
    /// Another reviewer of the same pass had given a different finger: both kept, the note
    /// marked `conflict`.
    Conflict,
    /// The reviewer could not tell (`?`): recorded with its comment, the note left as it was
    /// (still queued), and no finger counted for agreement.
    Unsure,
    /// The reviewer took back their latest decision on the note (`annot serve`'s undo): the
    /// note is as it was before it ([`Decision::restores`]), and their word before that one
    /// stands again.
    Undone,
}

/// What an undo put back into the note's row, beside its code (`new_code`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Restored {
    /// The source the row had again.
    pub source: Source,
    /// Its review state again.
    pub review: ReviewState,
}

/// What a reviewer said of a note: a finger, or that they could not tell.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// This finger (the proposal's, when accepted).
    Finger(FingeringCode),
    /// Unsure.
    Unsure,
}

impl Decision {
    /// What the reviewer said; `None` for an undo, which says nothing of its own.
    pub fn verdict(&self) -> Option<Verdict> {
        match self.outcome {
            Outcome::Unsure => Some(Verdict::Unsure),
            Outcome::Undone => None,
            _ => Some(Verdict::Finger(self.new_code)),
        }
    }
}

/// A note in a review pass.
pub type NoteInPass = (PieceId, u32, ReviewPass);

/// Each reviewer's standing decision on each note in each pass, the reviewers in the order
/// they first decided it: a reviewer's latest decision stands, and an undo takes it back so
/// that the one before stands again (or none).
pub fn standing(decisions: &[Decision]) -> BTreeMap<NoteInPass, Vec<&Decision>> {
    // Per note: each reviewer's decisions, an undo popping the latest.
    type Stacks<'a> = Vec<(&'a str, Vec<&'a Decision>)>;
    let mut stacks: BTreeMap<NoteInPass, Stacks> = BTreeMap::new();
    for d in decisions {
        let list = stacks
            .entry((d.piece_id.clone(), d.note_id, d.pass))
            .or_default();
        let at = match list.iter().position(|(who, _)| *who == d.reviewer) {
            Some(at) => at,
            None => {
                list.push((&d.reviewer, Vec::new()));
                list.len() - 1
            }
        };
        match d.outcome {
            Outcome::Undone => {
                list[at].1.pop();
            }
            _ => list[at].1.push(d),
        }
    }
    stacks
        .into_iter()
        .map(|(note, list)| {
            let words: Vec<&Decision> =
                list.iter().filter_map(|(_, s)| s.last().copied()).collect();
            (note, words)
        })
        .filter(|(_, words)| !words.is_empty())
        .collect()
}

/// One reviewer's decision on one note. Every field is checked when the log is read: a line
/// with an impossible piece id, pass, source, code or time is an error naming its line, never
/// a decision quietly left out.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Decision {
    /// The batch (one applied review file).
    pub batch: u64,
    /// The note.
    pub piece_id: PieceId,
    /// See `piece_id`.
    pub note_id: u32,
    /// The review pass.
    pub pass: ReviewPass,
    /// Who decided.
    pub reviewer: String,
    /// When.
    pub at: Timestamp,
    /// The code before.
    pub old_code: FingeringCode,
    /// Who had set it.
    pub old_source: Source,
    /// The reviewer's code (for an unsure decision, the code as it stays).
    pub new_code: FingeringCode,
    /// What it did.
    pub outcome: Outcome,
    /// The reviewer's comment, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub comment: Option<String>,
    /// The review file it came from (`annot serve` for the app's).
    pub file: String,
    /// For an undo: what the row had again.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub restores: Option<Restored>,
}

/// A line of the log.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum Entry {
    /// A decision of a batch.
    Decision(Decision),
    /// The batch's `fingering.parquet` is in place.
    Commit {
        /// The batch.
        batch: u64,
    },
    /// The batch never reached `fingering.parquet`; its decisions do not count.
    Abort {
        /// The batch.
        batch: u64,
    },
}

/// The largest audit log read ([`data_schema::validate::AUDIT_CAP`]).
const CAP: Cap = data_schema::validate::AUDIT_CAP;

/// Reads the log (empty when absent); a line that is not an entry is an error naming it.
pub fn read(path: &Path) -> Result<Vec<Entry>, DataError> {
    read_lines(path, false)
}

/// [`read`]; with `whole_lines_only`, a last line without its newline (a crash cut it short:
/// nothing it said took effect, [`cut_torn_tail`]) is left out rather than refused.
fn read_lines(path: &Path, whole_lines_only: bool) -> Result<Vec<Entry>, DataError> {
    let file = match std::fs::metadata(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        _ => data_schema::input::open(path, CAP)?,
    };
    let mut entries = Vec::new();
    let mut reader = std::io::BufReader::new(file);
    let mut line = String::new();
    for i in 0.. {
        line.clear();
        let n = reader
            .read_line(&mut line)
            .map_err(|e| DataError::file(path, e))?;
        if n == 0 || (whole_lines_only && !line.ends_with('\n')) {
            break;
        }
        if line.trim().is_empty() {
            continue;
        }
        let entry = serde_json::from_str(&line).map_err(|e| {
            DataError::invalid(path, format!("not an audit entry: {e}")).at(Location::Line(i + 1))
        })?;
        entries.push(entry);
    }
    Ok(entries)
}

/// Appends `entries` and fsyncs.
pub fn append(path: &Path, entries: &[Entry]) -> Result<(), DataError> {
    let io = |e: std::io::Error| DataError::file(path, e);
    let mut file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .map_err(io)?;
    let mut text = String::new();
    for e in entries {
        text.push_str(&serde_json::to_string(e).expect("entries serialise"));
        text.push('\n');
    }
    file.write_all(text.as_bytes()).map_err(io)?;
    file.sync_all().map_err(io)
}

/// The number the next batch gets.
fn next_batch(entries: &[Entry]) -> u64 {
    entries
        .iter()
        .map(|e| match e {
            Entry::Decision(d) => d.batch,
            Entry::Commit { batch } | Entry::Abort { batch } => *batch,
        })
        .max()
        .map_or(1, |b| b + 1)
}

/// Whether `row` shows `d` applied.
pub(crate) fn reflects(row: Option<&NoteFingering>, d: &Decision) -> bool {
    let Some(row) = row else { return false };
    match d.outcome {
        // An unsure decision leaves the table as it was: there is nothing to see.
        Outcome::Unsure => true,
        Outcome::Undone => {
            row.code == d.new_code
                && d.restores
                    == Some(Restored {
                        source: row.source,
                        review: row.review,
                    })
        }
        Outcome::Conflict => row.review == ReviewState::Conflict,
        Outcome::Agreed => row.code == d.new_code,
        Outcome::Accepted | Outcome::Changed => {
            row.source == Source::Human
                && row.code == d.new_code
                && row.reviewer.as_deref() == Some(d.reviewer.as_str())
                && row.pass == Some(d.pass)
                && row.reviewed_at.as_ref() == Some(&d.at)
        }
    }
}

/// Cuts a last line that a crash left half-written (no newline at the end of the file). Such a
/// line can only belong to a batch whose `fingering.parquet` was never replaced (decisions are
/// appended before the table is), so nothing it said ever took effect.
fn cut_torn_tail(path: &Path) -> Result<(), DataError> {
    let bytes = match std::fs::metadata(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        _ => data_schema::input::read(path, CAP)?,
    };
    if bytes.is_empty() || bytes.ends_with(b"\n") {
        return Ok(());
    }
    let keep = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    let file = std::fs::OpenOptions::new()
        .write(true)
        .open(path)
        .map_err(|e| DataError::file(path, e))?;
    file.set_len(keep as u64)
        .and_then(|()| file.sync_all())
        .map_err(|e| DataError::file(path, e))
}

/// The log as recovery leaves it.
#[derive(Clone, Debug, PartialEq)]
pub struct Log {
    /// The committed decisions, in log order.
    pub decisions: Vec<Decision>,
    /// The number the next batch gets.
    pub next_batch: u64,
}

impl Log {
    /// The notes given a finger in `pass` ([`standing`]): a note whose reviewers' standing
    /// word is only "unsure", or was undone, is not decided (it stays in the queue).
    pub fn decided_in(&self, pass: ReviewPass) -> std::collections::HashSet<(PieceId, u32)> {
        standing(&self.decisions)
            .into_iter()
            .filter(|((_, _, p), words)| {
                *p == pass
                    && words
                        .iter()
                        .any(|d| matches!(d.verdict(), Some(Verdict::Finger(_))))
            })
            .map(|((piece, note, _), _)| (piece, note))
            .collect()
    }
}

/// Settles a batch left pending by a killed `apply` (cutting a half-written last line first),
/// then returns the committed decisions. Under the dataset's lock: settling a batch that a
/// running `apply` is still writing would abort it.
pub fn recover(dataset: &Dataset, _lock: &WriteLock) -> Result<Log, DataError> {
    let path = dataset.audit_path();
    cut_torn_tail(&path)?;
    let entries = read(&path)?;
    let (log, settled_now) = settle(dataset, entries)?;
    if let Some(entry) = settled_now {
        append(&path, &[entry])?;
    }
    Ok(log)
}

/// The committed decisions as [`recover`] would leave them, read without writing anything: a
/// batch a killed `apply` left pending is judged by `fingering.parquet` in memory, a torn last
/// line is left out. For readers (`annot status`, `apply --check`, a read-only dataset's
/// `queue`): the readers' lock keeps a committing `apply` out, so a pending batch seen here
/// is a killed one's.
pub fn committed(dataset: &Dataset, _lock: &ReadLock) -> Result<Log, DataError> {
    let entries = read_lines(&dataset.audit_path(), true)?;
    Ok(settle(dataset, entries)?.0)
}

/// The committed decisions of `entries`, and the entry that settles a batch left pending (a
/// killed `apply`'s: `commit` where `fingering.parquet` shows it applied, else `abort`).
fn settle(dataset: &Dataset, entries: Vec<Entry>) -> Result<(Log, Option<Entry>), DataError> {
    let mut settled: HashMap<u64, bool> = HashMap::new();
    for e in &entries {
        match e {
            Entry::Commit { batch } => {
                settled.insert(*batch, true);
            }
            Entry::Abort { batch } => {
                settled.insert(*batch, false);
            }
            Entry::Decision(_) => {}
        }
    }
    let pending: Vec<&Decision> = entries
        .iter()
        .filter_map(|e| match e {
            Entry::Decision(d) if !settled.contains_key(&d.batch) => Some(d),
            _ => None,
        })
        .collect();
    let mut settled_now = None;
    if let Some(first) = pending.first() {
        let batch = first.batch;
        let rows = if dataset.fingering_path().exists() {
            fingering::read(&dataset.fingering_path())?
        } else {
            Vec::new()
        };
        let by_note: HashMap<(PieceId, u32), &NoteFingering> = rows
            .iter()
            .map(|r| ((r.piece_id.clone(), r.note_id), r))
            .collect();
        let applied = pending
            .iter()
            .all(|d| reflects(by_note.get(&(d.piece_id.clone(), d.note_id)).copied(), d));
        settled_now = Some(if applied {
            Entry::Commit { batch }
        } else {
            Entry::Abort { batch }
        });
        settled.insert(batch, applied);
    }
    let next_batch = next_batch(&entries);
    let decisions = entries
        .into_iter()
        .filter_map(|e| match e {
            Entry::Decision(d) if settled.get(&d.batch) == Some(&true) => Some(d),
            _ => None,
        })
        .collect();
    Ok((
        Log {
            decisions,
            next_batch,
        },
        settled_now,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_half_written_last_line_is_cut_and_the_rest_kept() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("audit.jsonl");
        append(&path, &[Entry::Commit { batch: 1 }]).unwrap();
        let whole = std::fs::read(&path).unwrap();
        std::fs::write(
            &path,
            [whole.as_slice(), b"{\"kind\":\"decision\",\"bat"].concat(),
        )
        .unwrap();
        assert!(read(&path).is_err(), "a torn line is not an entry");
        cut_torn_tail(&path).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), whole);
        assert_eq!(read(&path).unwrap(), vec![Entry::Commit { batch: 1 }]);
        // A complete log is left alone.
        cut_torn_tail(&path).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), whole);
    }
}
