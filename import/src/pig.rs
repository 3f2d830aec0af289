//! The PIG fingering text format (Nakamura et al., Piano Fingering dataset, `PianoFingering_v170101`).
//!
//! One note a line, tab-separated: note id, onset and offset in seconds, spelled pitch (`C4`,
//! `C#5`, `Bb4`, `E##3`), onset and offset velocity, channel (0 = right hand, 1 = left), finger
//! (`1`..`5` right, `-1`..`-5` left, thumb = 1). A finger substitution on a held key is written
//! `4_1` or `-3_-1`: the first finger presses the key, the second takes it over; both are kept.
//! Lines starting with `//` are comments (the first is the version header).

use data_schema::{DataError, Finger, Hand, Key, Location};
use std::path::Path;

/// One note of a PIG file.
#[derive(Clone, Debug, PartialEq)]
pub struct PigNote {
    /// The note id as written (PIG ids are usually numbers, but the format does not promise it).
    pub id: String,
    /// Onset, seconds.
    pub onset_s: f64,
    /// Offset, seconds.
    pub offset_s: f64,
    /// The key.
    pub key: Key,
    /// The pitch as spelled in the file (`Bb4`): kept so an export writes it back unchanged.
    pub spelled: String,
    /// Onset velocity.
    pub onset_velocity: u8,
    /// Offset velocity.
    pub offset_velocity: u8,
    /// The hand (channel 0 = right, 1 = left).
    pub hand: Hand,
    /// The finger that presses the key.
    pub finger: Finger,
    /// The finger that takes the key over while it is held, if the fingering substitutes.
    pub substitute: Option<Finger>,
}

const FIELDS: [&str; 8] = [
    "note_id",
    "onset",
    "offset",
    "pitch",
    "onset_velocity",
    "offset_velocity",
    "channel",
    "finger",
];

fn parse_finger(text: &str, hand: Hand) -> Result<(Finger, Option<Finger>), String> {
    let one = |t: &str| -> Result<Finger, String> {
        let n: i64 = t
            .trim()
            .parse()
            .map_err(|_| format!("`{t}` is not a finger number"))?;
        let expected_sign = if hand == Hand::Right { 1 } else { -1 };
        if n.signum() != expected_sign {
            return Err(format!(
                "finger {n} does not belong to the {} hand (channel {}): use {}1..{}5",
                if hand == Hand::Right { "right" } else { "left" },
                hand_channel(hand),
                if hand == Hand::Right { "" } else { "-" },
                if hand == Hand::Right { "" } else { "-" },
            ));
        }
        Finger::from_number(n.abs()).ok_or_else(|| format!("finger {n} is outside 1..5"))
    };
    match text.split_once('_') {
        None => Ok((one(text)?, None)),
        Some((first, then)) => Ok((one(first)?, Some(one(then)?))),
    }
}

/// The channel of a hand in PIG files.
pub fn hand_channel(hand: Hand) -> u8 {
    match hand {
        Hand::Right => 0,
        Hand::Left => 1,
    }
}

/// The largest PIG file read: 64 MiB (the PIG dataset's longest piece is about 100 KiB).
pub const CAP: data_schema::input::Cap = data_schema::input::Cap::mib(64, "a PIG fingering file");

/// Reads a PIG file; any malformed line is an error naming the file, line and field.
pub fn read(path: &Path) -> Result<Vec<PigNote>, DataError> {
    let text = data_schema::input::read_to_string(path, CAP)?;
    parse(&text, path)
}

/// Parses the text of a PIG file (`path` names it in errors). The file must open with the
/// `//Version: PianoFingering_v…` header (a byte-order mark before it is allowed), and hold at
/// least one note of exactly eight fields.
pub fn parse(text: &str, path: &Path) -> Result<Vec<PigNote>, DataError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let first = text
        .lines()
        .next()
        .unwrap_or_default()
        .trim_end_matches('\r');
    if !first.starts_with(HEADER_PREFIX) {
        let shown: String = first.chars().take(40).collect();
        return Err(DataError::invalid(
            path,
            format!("not a PIG file: the first line is `{shown}`, not the header `{HEADER}`"),
        )
        .at(Location::Line(1)));
    }
    let mut notes = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let number = i + 1;
        let line = line.trim_end_matches('\r');
        if line.trim().is_empty() || line.starts_with("//") {
            continue;
        }
        let bad = |field: usize, message: String| {
            DataError::invalid(path, message)
                .at(Location::Line(number))
                .in_field(FIELDS[field])
        };
        let parts: Vec<&str> = line.split(['\t', ' ']).filter(|p| !p.is_empty()).collect();
        if parts.len() != FIELDS.len() {
            return Err(DataError::invalid(
                path,
                format!(
                    "{} fields, expected {}: {}",
                    parts.len(),
                    FIELDS.len(),
                    FIELDS.join(", ")
                ),
            )
            .at(Location::Line(number)));
        }
        let time = |field: usize| -> Result<f64, DataError> {
            parts[field]
                .parse::<f64>()
                .ok()
                .filter(|t| t.is_finite() && *t >= 0.0)
                .ok_or_else(|| bad(field, format!("`{}` is not a time ≥ 0", parts[field])))
        };
        let (onset_s, offset_s) = (time(1)?, time(2)?);
        if offset_s <= onset_s {
            return Err(bad(
                2,
                format!("offset {offset_s} is not after onset {onset_s}"),
            ));
        }
        let key: Key = parts[3]
            .parse()
            .map_err(|e| bad(3, format!("{e} (a spelled pitch such as C4, C#5, Bb4)")))?;
        let velocity = |field: usize| -> Result<u8, DataError> {
            parts[field]
                .parse::<u8>()
                .ok()
                .filter(|v| *v <= 127)
                .ok_or_else(|| {
                    bad(
                        field,
                        format!("`{}` is not a velocity 0..=127", parts[field]),
                    )
                })
        };
        let (onset_velocity, offset_velocity) = (velocity(4)?, velocity(5)?);
        let hand = match parts[6] {
            "0" => Hand::Right,
            "1" => Hand::Left,
            other => {
                return Err(bad(
                    6,
                    format!("`{other}` is not a channel (0 = right hand, 1 = left)"),
                ));
            }
        };
        let (finger, substitute) = parse_finger(parts[7], hand).map_err(|m| bad(7, m))?;
        notes.push(PigNote {
            id: parts[0].to_string(),
            onset_s,
            offset_s,
            key,
            spelled: parts[3].to_string(),
            onset_velocity,
            offset_velocity,
            hand,
            finger,
            substitute,
        });
    }
    if notes.is_empty() {
        return Err(DataError::invalid(path, "a PIG file without a note"));
    }
    Ok(notes)
}

/// The PIG line of `n`: `id onset offset pitch onset_vel offset_vel channel finger`.
pub fn line(n: &PigNote) -> String {
    let sign = if n.hand == Hand::Right { "" } else { "-" };
    let finger = match n.substitute {
        None => format!("{sign}{}", n.finger.number()),
        Some(s) => format!("{sign}{}_{sign}{}", n.finger.number(), s.number()),
    };
    format!(
        "{}\t{:.6}\t{:.6}\t{}\t{}\t{}\t{}\t{finger}",
        n.id,
        n.onset_s,
        n.offset_s,
        n.spelled,
        n.onset_velocity,
        n.offset_velocity,
        hand_channel(n.hand)
    )
}

/// The header line of a PIG file.
pub const HEADER: &str = "//Version: PianoFingering_v170101";

/// What every PIG header starts with, whichever version follows.
const HEADER_PREFIX: &str = "//Version: PianoFingering_v";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn substitutions_are_kept_and_bad_lines_are_named() {
        let path = Path::new("x.txt");
        let text = "//Version: PianoFingering_v170101\n0\t0.0\t0.5\tC4\t64\t80\t0\t4_1\n1\t0.0\t0.5\tC3\t64\t80\t1\t-3_-1\n";
        let notes = parse(text, path).unwrap();
        assert_eq!(
            (notes[0].finger, notes[0].substitute),
            (Finger::Ring, Some(Finger::Thumb))
        );
        assert_eq!(
            (notes[1].hand, notes[1].finger, notes[1].substitute),
            (Hand::Left, Finger::Middle, Some(Finger::Thumb))
        );
        let pig = |notes: &str| format!("{HEADER}\n{notes}");
        let e = parse(&pig("0\t0.0\t0.5\tC4\t64\t80\t0\t7\n"), path)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("x.txt")
                && e.contains("line 2")
                && e.contains("finger")
                && e.contains("outside 1..5"),
            "{e}"
        );
        let e = parse(&pig("0\t0.0\t0.5\tC4\t64\t80\t1\t2\n"), path)
            .unwrap_err()
            .to_string();
        assert!(e.contains("left hand"), "{e}");
        let e = parse(&pig("0\t0.5\t0.2\tC4\t64\t80\t0\t2\n"), path)
            .unwrap_err()
            .to_string();
        assert!(e.contains("offset") && e.contains("line 2"), "{e}");
        let e = parse(&pig("0\t0.0\t0.5\tC4\n"), path)
            .unwrap_err()
            .to_string();
        assert!(e.contains("4 fields, expected 8"), "{e}");
    }

    #[test]
    fn only_a_pig_file_is_read_as_one() {
        let path = Path::new("x.txt");
        let note = "0\t0.0\t0.5\tC4\t64\t80\t0\t1\n";
        // A byte-order mark before the header, as some editors save.
        let notes = parse(&format!("\u{feff}{HEADER}\n{note}"), path).unwrap();
        assert_eq!(notes.len(), 1);
        for (text, words) in [
            (String::new(), "not a PIG file"),
            (note.to_string(), "not the header"),
            ("noteID,onset,offset\n".to_string(), "not the header"),
            (format!("{HEADER}\n"), "without a note"),
            (
                format!("{HEADER}\n0\t0.0\t0.5\tC4\t64\t80\t0\t1\t9\n"),
                "9 fields, expected 8",
            ),
        ] {
            let e = parse(&text, path).unwrap_err().to_string();
            assert!(e.contains(words), "{text:?}: {e}");
        }
    }
}
