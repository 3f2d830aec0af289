//! `fingering.parquet`: which finger played each note, who said so, and its review state.

use super::{ColumnSpec, check_unique_notes, col};
use crate::PieceId;
use crate::parquet_io::{Table, frame, read_table, write_table};
use crate::{DataError, FingeringCode, Timestamp};
use polars::prelude::*;
use std::path::Path;

/// Table name stored in the file's metadata.
pub const TABLE: &str = "fingering";

/// The columns of `fingering.parquet`.
pub const COLUMNS: [ColumnSpec; 11] = [
    col("piece_id", "utf8", false, "piece"),
    col("note_id", "uint32", false, "note (see notes.parquet)"),
    col(
        "code",
        "uint8",
        false,
        "fingering code: 0 none, 1-5 left thumb..pinky, 6-10 right thumb..pinky",
    ),
    col(
        "confidence",
        "float32",
        false,
        "how sure the source is, 0..=1 (1 for truth and human)",
    ),
    col(
        "source",
        "utf8",
        false,
        "truth | rule | model | auto | human",
    ),
    col(
        "review",
        "utf8",
        false,
        "unreviewed | queued | reviewed | conflict",
    ),
    col(
        "runner_up",
        "uint8",
        true,
        "second-best code of an automatic source",
    ),
    col(
        "reason",
        "utf8",
        true,
        "why an automatic source was unsure, e.g. two-tips-close",
    ),
    col(
        "reviewer",
        "utf8",
        true,
        "who reviewed the note (source = human)",
    ),
    col(
        "pass",
        "utf8",
        true,
        "review pass r1 | r2 | r3 (source = human)",
    ),
    col(
        "reviewed_at",
        "utf8",
        true,
        "when, ISO 8601 UTC, e.g. 2026-12-12T09:30:00Z (source = human)",
    ),
];

macro_rules! text_enum {
    ($(#[$doc:meta])* $name:ident { $($(#[$vdoc:meta])* $variant:ident = $text:literal),+ $(,)? }) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
        pub enum $name { $($(#[$vdoc])* $variant),+ }

        impl $name {
            /// Every value.
            pub const ALL: &'static [$name] = &[$($name::$variant),+];

            /// The text stored in the table.
            pub fn as_str(self) -> &'static str {
                match self { $($name::$variant => $text),+ }
            }

            /// Parses the stored text.
            pub fn parse(text: &str) -> Option<$name> {
                match text { $($text => Some($name::$variant),)+ _ => None }
            }
        }

        /// As its stored text.
        impl serde::Serialize for $name {
            fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
                serializer.serialize_str(self.as_str())
            }
        }

        /// From its stored text; anything else is an error naming the values allowed.
        impl<'de> serde::Deserialize<'de> for $name {
            fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<$name, D::Error> {
                let text = <std::borrow::Cow<'de, str>>::deserialize(deserializer)?;
                $name::parse(&text).ok_or_else(|| {
                    let allowed: Vec<&str> = $name::ALL.iter().map(|v| v.as_str()).collect();
                    serde::de::Error::custom(format!(
                        "`{text}` is not one of {}",
                        allowed.join(", ")
                    ))
                })
            }
        }
    };
}

text_enum! {
    /// Who decided a note's finger.
    Source { /// Known by construction (simulated corpora, expert PIG files).
        Truth = "truth", /// The rule-based extractor.
        Rule = "rule", /// A learned model.
        Model = "model", /// The fingering planner on the notes alone (`synth --midi`, nobody's
        /// annotation).
        Auto = "auto", /// A pianist, through a review file.
        Human = "human" }
}

impl Source {
    /// Whether a program proposed the finger (the extractor, a model, the planner): what a
    /// reviewer may overrule, ranked below a review and above the truth by [`Choice::Best`].
    pub fn is_automatic(self) -> bool {
        matches!(self, Source::Rule | Source::Model | Source::Auto)
    }
}

text_enum! {
    /// Where a note stands in review.
    ReviewState { /// Not sent to review.
        Unreviewed = "unreviewed", /// In a review queue, waiting for a pianist.
        Queued = "queued", /// Decided by a pianist.
        Reviewed = "reviewed", /// Reviewers disagree in a pass.
        Conflict = "conflict" }
}

text_enum! {
    /// The review passes of the paper's annotation tool.
    ReviewPass { /// First pass.
        R1 = "r1", /// Second pass.
        R2 = "r2", /// Third pass.
        R3 = "r3" }
}

/// The fingering of one note.
#[derive(Clone, Debug, PartialEq)]
pub struct NoteFingering {
    /// The piece.
    pub piece_id: PieceId,
    /// The note.
    pub note_id: u32,
    /// The chosen finger.
    pub code: FingeringCode,
    /// 0..=1.
    pub confidence: f32,
    /// Who chose it.
    pub source: Source,
    /// Review state.
    pub review: ReviewState,
    /// Second choice of an automatic source.
    pub runner_up: Option<FingeringCode>,
    /// Why an automatic source was unsure.
    pub reason: Option<String>,
    /// The reviewer, for `source = human`.
    pub reviewer: Option<String>,
    /// The pass, for `source = human`.
    pub pass: Option<ReviewPass>,
    /// When, for `source = human`.
    pub reviewed_at: Option<Timestamp>,
}

impl NoteFingering {
    /// A fingering known by construction (`source = truth`: a simulated corpus, an expert
    /// file), certain, unreviewed, with no automatic-source or review fields.
    pub fn truth(piece_id: PieceId, note_id: u32, code: FingeringCode) -> NoteFingering {
        NoteFingering {
            piece_id,
            note_id,
            code,
            confidence: 1.0,
            source: Source::Truth,
            review: ReviewState::Unreviewed,
            runner_up: None,
            reason: None,
            reviewer: None,
            pass: None,
            reviewed_at: None,
        }
    }
}

/// Writes `rows` to `path` atomically.
pub fn write(path: &Path, rows: &[NoteFingering]) -> Result<(), DataError> {
    let c = |i: usize| COLUMNS[i].name.into();
    let df = frame(
        rows.len(),
        vec![
            Column::new(
                c(0),
                rows.iter().map(|r| r.piece_id.as_str()).collect::<Vec<_>>(),
            ),
            Column::new(c(1), rows.iter().map(|r| r.note_id).collect::<Vec<_>>()),
            Column::new(c(2), rows.iter().map(|r| r.code.get()).collect::<Vec<_>>()),
            Column::new(c(3), rows.iter().map(|r| r.confidence).collect::<Vec<_>>()),
            Column::new(
                c(4),
                rows.iter().map(|r| r.source.as_str()).collect::<Vec<_>>(),
            ),
            Column::new(
                c(5),
                rows.iter().map(|r| r.review.as_str()).collect::<Vec<_>>(),
            ),
            Column::new(
                c(6),
                rows.iter()
                    .map(|r| r.runner_up.map(FingeringCode::get))
                    .collect::<Vec<_>>(),
            ),
            Column::new(
                c(7),
                rows.iter().map(|r| r.reason.as_deref()).collect::<Vec<_>>(),
            ),
            Column::new(
                c(8),
                rows.iter()
                    .map(|r| r.reviewer.as_deref())
                    .collect::<Vec<_>>(),
            ),
            Column::new(
                c(9),
                rows.iter()
                    .map(|r| r.pass.map(ReviewPass::as_str))
                    .collect::<Vec<_>>(),
            ),
            Column::new(
                c(10),
                rows.iter()
                    .map(|r| r.reviewed_at.as_ref().map(Timestamp::as_str))
                    .collect::<Vec<_>>(),
            ),
        ],
    );
    write_table(path, TABLE, df)
}

/// Reads and validates `path`: codes 0..=10, confidence in 0..=1, known sources, states and
/// passes, human rows carrying reviewer, pass and time, unique `(piece_id, note_id)`.
pub fn read(path: &Path) -> Result<Vec<NoteFingering>, DataError> {
    let t = read_table(path, TABLE)?;
    let core = read_core(&t)?;
    let rest = read_rest(&t, &core)?;
    let reasons = t.strings("reason")?;
    let reviewers = t.strings("reviewer")?;
    let rows = core
        .into_iter()
        .zip(rest)
        .zip(reasons.into_iter().zip(reviewers))
        .map(|((c, r), (reason, reviewer))| NoteFingering {
            piece_id: c.piece_id,
            note_id: c.note_id,
            code: c.code,
            confidence: r.confidence,
            source: c.source,
            review: c.review,
            runner_up: r.runner_up,
            reason,
            reviewer,
            pass: r.pass,
            reviewed_at: r.reviewed_at,
        })
        .collect();
    Ok(rows)
}

/// One row's columns beyond the core, checked.
struct RestRow {
    confidence: f32,
    runner_up: Option<FingeringCode>,
    pass: Option<ReviewPass>,
    reviewed_at: Option<Timestamp>,
}

/// The columns beyond [`read_core`]'s, each value checked — confidence in 0..=1, a runner-up
/// that is a code, a known pass, an ISO time, and a human row saying who reviewed it, in which
/// pass and when — without copying the free-text `reason`, so that a reader wanting only the
/// core rows validates the whole table at little cost.
fn read_rest(t: &Table, core: &[CoreRow]) -> Result<Vec<RestRow>, DataError> {
    let confidences = t.required_floats("confidence")?;
    let runner_ups = t.ints("runner_up")?;
    let reviewers = t.parse_nullable_strings("reviewer", |_| Ok(()))?;
    let passes = t.parse_nullable_strings("pass", |p| {
        ReviewPass::parse(p).ok_or_else(|| format!("`{p}` is not r1, r2 or r3"))
    })?;
    let mut times = t.parse_nullable_strings("reviewed_at", Timestamp::parse)?;
    let code_at = |row: usize, field: &str, v: i64| {
        FingeringCode::new(v)
            .ok_or_else(|| t.error(row, field, format!("{v} is not a fingering code 0..=10")))
    };
    let mut rows = Vec::with_capacity(core.len());
    for (row, c) in core.iter().enumerate() {
        let confidence = confidences[row];
        if !(0.0..=1.0).contains(&confidence) {
            return Err(t.error(row, "confidence", format!("{confidence} is outside 0..=1")));
        }
        let runner_up = runner_ups[row]
            .map(|v| code_at(row, "runner_up", v))
            .transpose()?;
        let (pass, reviewed_at) = (passes[row], times[row].take());
        if c.source == Source::Human {
            for (field, missing) in [
                ("reviewer", reviewers[row].is_none()),
                ("pass", pass.is_none()),
                ("reviewed_at", reviewed_at.is_none()),
            ] {
                if missing {
                    return Err(t.error(
                        row,
                        field,
                        "a human fingering must say who reviewed it, in which pass and when",
                    ));
                }
            }
        }
        rows.push(RestRow {
            confidence: confidence as f32,
            runner_up,
            pass,
            reviewed_at,
        });
    }
    Ok(rows)
}

/// The columns every consumer of a fingering needs.
struct CoreRow {
    piece_id: PieceId,
    note_id: u32,
    code: FingeringCode,
    source: Source,
    review: ReviewState,
}

/// `a, b or c`: the values an error names, from the enumeration itself.
fn one_of<T: Copy>(values: &[T], name: fn(T) -> &'static str) -> String {
    let names: Vec<&str> = values.iter().map(|&v| name(v)).collect();
    match names.as_slice() {
        [] => String::new(),
        [only] => (*only).to_string(),
        [rest @ .., last] => format!("{} or {last}", rest.join(", ")),
    }
}

/// The columns of [`CoreRow`], validated: note ids, codes 0..=10, known sources and states,
/// unique `(piece_id, note_id)`.
fn read_core(t: &Table) -> Result<Vec<CoreRow>, DataError> {
    let pieces = t.piece_ids("piece_id")?;
    let ids = t.required_ints("note_id")?;
    let codes = t.required_ints("code")?;
    let sources = t.parse_strings("source", |s| {
        Source::parse(s)
            .ok_or_else(|| format!("`{s}` is not {}", one_of(Source::ALL, Source::as_str)))
    })?;
    let reviews = t.parse_strings("review", |s| {
        ReviewState::parse(s).ok_or_else(|| {
            format!(
                "`{s}` is not {}",
                one_of(ReviewState::ALL, ReviewState::as_str)
            )
        })
    })?;
    let rows = (0..t.height())
        .map(|row| {
            let note_id = u32::try_from(ids[row])
                .map_err(|_| t.error(row, "note_id", format!("{} is not a note id", ids[row])))?;
            let code = FingeringCode::new(codes[row]).ok_or_else(|| {
                t.error(
                    row,
                    "code",
                    format!("{} is not a fingering code 0..=10", codes[row]),
                )
            })?;
            Ok(CoreRow {
                piece_id: pieces[row].clone(),
                note_id,
                code,
                source: sources[row],
                review: reviews[row],
            })
        })
        .collect::<Result<Vec<_>, DataError>>()?;
    check_unique_notes(
        rows.iter().map(|r| (r.piece_id.clone(), r.note_id)),
        |row, m| t.error(row, "note_id", m),
    )?;
    Ok(rows)
}

/// The rows [`chosen`] needs, from the whole table validated as [`read`] validates it: one
/// validation for every reader, so that a consumer never accepts a table `dataset check`
/// refuses for a column the consumer does not use.
fn read_choice_rows(path: &Path) -> Result<Vec<CoreRow>, DataError> {
    let t = read_table(path, TABLE)?;
    let core = read_core(&t)?;
    read_rest(&t, &core)?;
    Ok(core)
}

text_enum! {
    /// Which fingering a consumer (prior, per-frame matrix, key-finger metrics) reads.
    Choice { /// What annotation settled on: a reviewer's finger where a note was reviewed, else
        /// the automatic proposal, else the dataset's truth (a corpus nobody has annotated yet).
        Best = "best", /// Reviewed notes only.
        Human = "human", /// The rule-based extractor's proposals only.
        Rule = "rule", /// Ground truth only: `truth_fingering.parquet`, or the truth rows of
        /// `fingering.parquet` (expert files imported from PIG).
        Truth = "truth" }
}

/// Fingers by piece and note: what [`chosen`] returns.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Fingerings {
    by_piece: std::collections::HashMap<PieceId, std::collections::HashMap<u32, FingeringCode>>,
}

impl Fingerings {
    /// The finger of `note` of `piece`, if known.
    pub fn get(&self, piece: &PieceId, note: u32) -> Option<FingeringCode> {
        self.by_piece.get(piece)?.get(&note).copied()
    }

    /// The fingers of one piece by note, if it has any.
    pub fn piece(&self, piece: &PieceId) -> Option<&std::collections::HashMap<u32, FingeringCode>> {
        self.by_piece.get(piece)
    }

    /// Notes with a finger.
    pub fn len(&self) -> usize {
        self.by_piece.values().map(|m| m.len()).sum()
    }

    /// Whether no note has a finger.
    pub fn is_empty(&self) -> bool {
        self.by_piece.values().all(|m| m.is_empty())
    }
}

/// [`chosen`], refusing a dataset in which `choice` speaks for no note at all (`truth` of a
/// captured dataset, `human` before any review) with a [`crate::Missing::Fingering`] error:
/// for every reader that would otherwise go on with no finger anywhere.
pub fn required(
    dataset: &crate::dataset::Dataset,
    choice: Choice,
) -> Result<Fingerings, DataError> {
    let codes = chosen(dataset, choice)?;
    if codes.is_empty() {
        return Err(DataError::missing(
            dataset.fingering_path(),
            crate::Missing::Fingering,
            format!("no `{}` fingering in this dataset", choice.as_str()),
        ));
    }
    Ok(codes)
}

/// `(piece, note)` → finger, as `choice` reads the dataset's fingering tables. Notes no row
/// speaks for are absent; conflicting human rows count as not reviewed (their reviewers have
/// not agreed yet).
pub fn chosen(dataset: &crate::dataset::Dataset, choice: Choice) -> Result<Fingerings, DataError> {
    let read_if = |path: &Path| -> Result<Vec<CoreRow>, DataError> {
        if path.exists() {
            read_choice_rows(path)
        } else {
            Ok(Vec::new())
        }
    };
    let annotated = read_if(&dataset.fingering_path())?;
    let rank = |r: &CoreRow| -> Option<u8> {
        let reviewed = r.source == Source::Human && r.review == ReviewState::Reviewed;
        let automatic = r.source.is_automatic();
        match choice {
            Choice::Human => reviewed.then_some(0),
            Choice::Rule => (r.source == Source::Rule).then_some(0),
            Choice::Truth => (r.source == Source::Truth).then_some(0),
            Choice::Best if reviewed => Some(0),
            Choice::Best if automatic => Some(1),
            Choice::Best if r.source == Source::Truth => Some(2),
            Choice::Best => None,
        }
    };
    type Ranked = std::collections::HashMap<u32, (u8, FingeringCode)>;
    let mut best: std::collections::HashMap<PieceId, Ranked> = std::collections::HashMap::new();
    // Tables keep a piece's rows together: look the piece up once per run of its rows.
    let mut offer_all = |rows: &[CoreRow], rank: &dyn Fn(&CoreRow) -> Option<u8>| {
        for run in rows.chunk_by(|a, b| a.piece_id == b.piece_id) {
            let notes = best.entry(run[0].piece_id.clone()).or_default();
            for r in run {
                let Some(k) = rank(r) else { continue };
                let slot = notes.entry(r.note_id).or_insert((k, r.code));
                if k < slot.0 {
                    *slot = (k, r.code);
                }
            }
        }
    };
    offer_all(&annotated, &rank);
    if matches!(choice, Choice::Best | Choice::Truth) {
        offer_all(&read_if(&dataset.truth_fingering_path())?, &|_| Some(3));
    }
    Ok(Fingerings {
        by_piece: best
            .into_iter()
            .map(|(piece, notes)| (piece, notes.into_iter().map(|(n, (_, c))| (n, c)).collect()))
            .filter(
                |(_, notes): &(PieceId, std::collections::HashMap<u32, FingeringCode>)| {
                    !notes.is_empty()
                },
            )
            .collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `dataset schema` prints these meanings: they list the values the code writes, `auto`
    /// among them (it once said `truth | rule | model | human`).
    #[test]
    fn the_schema_and_the_errors_name_the_code_s_own_values() {
        let meaning = |name: &str| COLUMNS.iter().find(|c| c.name == name).unwrap().meaning;
        let listed = |names: Vec<&str>| names.join(" | ");
        assert_eq!(
            meaning("source"),
            listed(Source::ALL.iter().map(|s| s.as_str()).collect())
        );
        assert_eq!(
            meaning("review"),
            listed(ReviewState::ALL.iter().map(|s| s.as_str()).collect())
        );
        assert_eq!(
            one_of(Source::ALL, Source::as_str),
            "truth, rule, model, auto or human"
        );
    }
}
