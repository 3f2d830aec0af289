//! The review file: one CSV row per queued note, as a pianist sees it in a spreadsheet.
//!
//! Columns are fixed and in this order ([`COLUMNS`]). The identity columns (piece, note, time,
//! pitch, proposal) are what the reviewer decides about; a checksum over their *values*
//! (numbers re-formatted, so a spreadsheet that writes `12.5` for `12.500` still matches)
//! catches a row that was edited or shifted by mistake. Reviewers fill in `hand`, `finger`
//! and `comment`; everything else is for reading.
//!
//! A decision is explicit ([`parse_mark`]): a finger (`3`, `R3`) gives that finger, `ok`
//! accepts the proposal, `?` says "unsure" (recorded, the note stays queued), and a blank
//! finger cell means the row was not reviewed: nothing is recorded for it, so a file reviewed
//! halfway records only the half that was.

use data_schema::{Finger, FingeringCode, Hand};

/// The columns of a review file, in order.
pub const COLUMNS: [&str; 19] = [
    "priority",
    "piece_id",
    "note_id",
    "onset_s",
    "time",
    "pitch",
    "key",
    "proposed_hand",
    "proposed_finger",
    "runner_up",
    "confidence",
    "reason",
    "prev_finger",
    "next_finger",
    "picture",
    "hand",
    "finger",
    "comment",
    "checksum",
];

/// The columns a file must keep for `apply` to read it (others may be dropped or added).
pub const REQUIRED: [&str; 9] = [
    "piece_id",
    "note_id",
    "onset_s",
    "pitch",
    "proposed_hand",
    "proposed_finger",
    "hand",
    "finger",
    "checksum",
];

/// What identifies a row: the note and what was proposed for it.
#[derive(Clone, Debug, PartialEq)]
pub struct Identity {
    /// Piece.
    pub piece_id: String,
    /// Note.
    pub note_id: u32,
    /// Onset, seconds.
    pub onset_s: f64,
    /// Pitch name, e.g. `C#4`.
    pub pitch: String,
    /// The proposal shown.
    pub proposed: FingeringCode,
}

impl Identity {
    /// FNV-1a (64 bit) over the normalised identity values, as `x` and 16 hex digits (the
    /// letter keeps spreadsheets from reading e.g. `0001234e5…` as a number). Not a security
    /// measure: it catches accidents (an edited proposal, a row pasted into the wrong place).
    pub fn checksum(&self) -> String {
        let (hand, finger) = self.proposed.assignment().expect("a proposal is a finger");
        let text = format!(
            "{}\u{1f}{}\u{1f}{:.3}\u{1f}{}\u{1f}{}\u{1f}{}",
            self.piece_id.trim(),
            self.note_id,
            self.onset_s,
            self.pitch.trim(),
            hand.letter(),
            finger.number()
        );
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for b in text.bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
        format!("x{h:016x}")
    }
}

/// What a spreadsheet runs as a formula when a cell starts with it.
const FORMULA_STARTS: [char; 4] = ['=', '+', '-', '@'];

/// A cell as written into a review file: one a spreadsheet would run as a formula (it starts
/// with `=`, `+`, `-` or `@`, like a piece id `-x`) gets a leading `'`, which spreadsheets read
/// as "this is text" ([`from_cell`] takes it off again).
pub fn to_cell(text: String) -> String {
    if text.starts_with(FORMULA_STARTS) {
        format!("'{text}")
    } else {
        text
    }
}

/// A review file's cell as it was before [`to_cell`] (a `'` before a formula start is dropped).
pub fn from_cell(cell: &str) -> &str {
    match cell.strip_prefix('\'') {
        Some(rest) if rest.starts_with(FORMULA_STARTS) => rest,
        _ => cell,
    }
}

/// `R3`, `L1`: hand letter and finger number of a code.
pub fn short(code: FingeringCode) -> String {
    match code.assignment() {
        Some((hand, finger)) => format!("{}{}", hand.letter(), finger.number()),
        None => String::new(),
    }
}

/// A confidence as stored, readable: three decimals down to 0.001, below that three
/// significant digits (`7.47e-20`), so that the least confident notes of a queue (the ones it
/// lists first) do not all read `0.000`.
pub fn confidence(c: f32) -> String {
    if c >= 0.001 || c == 0.0 {
        format!("{c:.3}")
    } else {
        format!("{c:.2e}")
    }
}

/// `m:ss.mmm` for a time in seconds.
pub fn clock(seconds: f64) -> String {
    let ms = (seconds * 1000.0).round().max(0.0) as u64;
    format!("{}:{:02}.{:03}", ms / 60_000, (ms / 1000) % 60, ms % 1000)
}

/// Parses a hand cell: `L`/`R` (any case, also `left`/`right`); `None` when blank.
pub fn parse_hand(cell: &str) -> Result<Option<Hand>, String> {
    let cell = cell.trim();
    if cell.is_empty() {
        return Ok(None);
    }
    Hand::parse(cell)
        .map(Some)
        .ok_or_else(|| format!("`{cell}` is not a hand: write L or R"))
}

/// Parses a finger cell: 1..=5 (a spreadsheet's `3.0` too); `None` when blank.
pub fn parse_finger(cell: &str) -> Result<Option<Finger>, String> {
    let cell = cell.trim();
    if cell.is_empty() {
        return Ok(None);
    }
    let number = cell
        .strip_suffix(".0")
        .unwrap_or(cell)
        .parse::<i64>()
        .map_err(|_| format!("`{cell}` is not a finger: write 1 (thumb) to 5 (pinky)"))?;
    Finger::from_number(number)
        .map(Some)
        .ok_or_else(|| format!("{number} is not a finger: write 1 (thumb) to 5 (pinky)"))
}

/// Parses the `finger` cell of a decision: a finger alone (`3`) or with its hand in the
/// notation the file's own `runner_up`, `prev_finger` and `next_finger` columns use (`R3`,
/// `l1`); `None` when blank.
pub fn parse_hand_finger(cell: &str) -> Result<Option<(Option<Hand>, Finger)>, String> {
    let cell = cell.trim();
    let (hand, number) = match cell.chars().next() {
        Some(c @ ('L' | 'l' | 'R' | 'r')) => (
            Some(if c.eq_ignore_ascii_case(&'L') {
                Hand::Left
            } else {
                Hand::Right
            }),
            &cell[1..],
        ),
        _ => (None, cell),
    };
    if hand.is_some() && number.trim().is_empty() {
        return Err(format!(
            "`{cell}` is not a finger: write 1 (thumb) to 5 (pinky), or R3, L1"
        ));
    }
    Ok(parse_finger(number)?.map(|finger| (hand, finger)))
}

/// What a reviewer wrote in a row's `finger` cell.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mark {
    /// Blank: the row was not reviewed.
    Blank,
    /// `ok`: the proposal is right.
    Accept,
    /// `?`: the reviewer cannot tell.
    Unsure,
    /// A finger, with its hand where the cell names one (`R3`).
    Finger(Option<Hand>, Finger),
}

/// Parses the `finger` cell of a row: `ok` (any case), `?`, blank, or a finger in either
/// notation ([`parse_hand_finger`]).
pub fn parse_mark(cell: &str) -> Result<Mark, String> {
    let cell = cell.trim();
    if cell.is_empty() {
        return Ok(Mark::Blank);
    }
    if cell.eq_ignore_ascii_case("ok") {
        return Ok(Mark::Accept);
    }
    if cell == "?" {
        return Ok(Mark::Unsure);
    }
    match parse_hand_finger(cell) {
        Ok(Some((hand, finger))) => Ok(Mark::Finger(hand, finger)),
        Ok(None) => Ok(Mark::Blank),
        Err(e) => Err(format!(
            "{e}; or `ok` to accept the proposal, `?` if unsure, blank if not reviewed"
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_a_spreadsheet_would_run_stay_text_and_come_back() {
        for text in ["=1+1", "+44", "-x", "@SUM(A1)"] {
            let cell = to_cell(text.to_string());
            assert_eq!(cell, format!("'{text}"));
            assert_eq!(from_cell(&cell), text);
        }
        for text in ["sim-001", "C#4", "0.250", "'quoted", ""] {
            assert_eq!(to_cell(text.to_string()), text);
            assert_eq!(from_cell(text), text);
        }
    }

    #[test]
    fn checksum_survives_a_spreadsheet_reformatting_numbers() {
        let a = Identity {
            piece_id: "p1".into(),
            note_id: 7,
            onset_s: 12.5,
            pitch: "C#4".into(),
            proposed: FingeringCode::new(8).unwrap(),
        };
        let b = Identity {
            onset_s: "12.500".parse().unwrap(),
            ..a.clone()
        };
        assert_eq!(a.checksum(), b.checksum());
        let edited = Identity {
            proposed: FingeringCode::new(7).unwrap(),
            ..a.clone()
        };
        assert_ne!(a.checksum(), edited.checksum());
    }

    #[test]
    fn cells_parse_as_pianists_and_spreadsheets_write_them() {
        assert_eq!(parse_finger(" 3 "), Ok(Some(Finger::Middle)));
        assert_eq!(parse_finger("3.0"), Ok(Some(Finger::Middle)));
        assert_eq!(parse_finger(""), Ok(None));
        assert!(parse_finger("6").unwrap_err().contains("6 is not a finger"));
        // The decision's finger in either notation.
        assert_eq!(parse_hand_finger("3"), Ok(Some((None, Finger::Middle))));
        assert_eq!(
            parse_hand_finger(" R3 "),
            Ok(Some((Some(Hand::Right), Finger::Middle)))
        );
        assert_eq!(
            parse_hand_finger("l1"),
            Ok(Some((Some(Hand::Left), Finger::Thumb)))
        );
        assert_eq!(parse_hand_finger(""), Ok(None));
        assert!(parse_hand_finger("R").is_err());
        assert!(
            parse_hand_finger("R6")
                .unwrap_err()
                .contains("6 is not a finger")
        );
        assert!(parse_hand_finger("X3").is_err());
        assert_eq!(parse_hand("r"), Ok(Some(Hand::Right)));
        // Decisions are explicit: blank is no decision.
        assert_eq!(parse_mark(" "), Ok(Mark::Blank));
        assert_eq!(parse_mark("OK"), Ok(Mark::Accept));
        assert_eq!(parse_mark(" ? "), Ok(Mark::Unsure));
        assert_eq!(
            parse_mark("L2"),
            Ok(Mark::Finger(Some(Hand::Left), Finger::Index))
        );
        assert_eq!(parse_mark("4"), Ok(Mark::Finger(None, Finger::Ring)));
        for wrong in ["11", "yes", "??", "R"] {
            assert!(
                parse_mark(wrong).unwrap_err().contains("`ok` to accept"),
                "{wrong}"
            );
        }
        assert!(parse_hand("X").is_err());
        assert_eq!(clock(83.0456), "1:23.046");
        assert_eq!(confidence(0.9512), "0.951");
        assert_eq!(confidence(7.467_376e-20), "7.47e-20");
        assert_eq!(confidence(0.0), "0.000");
        assert_eq!(
            "7.47e-20".parse::<f32>(),
            Ok(7.47e-20),
            "a spreadsheet reads it back"
        );
    }
}
