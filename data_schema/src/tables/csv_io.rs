//! CSV reading and writing: header checks, line numbers in every error, atomic writes. The
//! dataset's own tables are read strictly ([`read`]); files that pass through people's
//! spreadsheets (review files) with the [`Leniency`] a spreadsheet needs ([`read_with`]).

use crate::durable::atomic::write_atomic;
use crate::{DataError, ErrorKind, Location};
use std::path::{Path, PathBuf};

/// A CSV file read whole, with its header mapped to column positions.
pub struct CsvTable {
    path: PathBuf,
    columns: Vec<String>,
    /// Fields were separated by `;` (a spreadsheet of a locale that writes decimal commas).
    semicolons: bool,
    /// Each record with its 1-based line number.
    pub records: Vec<(usize, csv::StringRecord)>,
}

/// What a reader accepts beyond a strict file: each is what a spreadsheet does to a CSV file
/// a person edits.
#[derive(Clone, Copy, Debug, Default)]
pub struct Leniency {
    /// Columns besides the required ones are read past (a reviewer added one), not refused.
    pub extra_columns: bool,
    /// A header with semicolons and no commas means `;` separates fields (a spreadsheet set
    /// to a European locale saves that way).
    pub semicolons: bool,
    /// Rows may have fewer or more fields than the header; a missing field reads as empty.
    pub ragged_rows: bool,
}

/// The largest CSV file read: 256 MiB (a review file of 100 000 notes is about 20 MiB).
pub const CAP: crate::input::Cap = crate::input::Cap::mib(256, "a CSV file");

/// Reads `path`, requiring every column of `required` in its header (in any order; extra
/// columns are refused, so that a typo in a header is not silently ignored).
pub fn read(path: &Path, required: &[&str]) -> Result<CsvTable, DataError> {
    read_with(path, required, Leniency::default())
}

/// Reads `path` as [`read`] does, accepting what `leniency` allows. A header that lacks
/// required columns is one error naming all of them.
pub fn read_with(
    path: &Path,
    required: &[&str],
    leniency: Leniency,
) -> Result<CsvTable, DataError> {
    // Read once, whole (within the cap): the CSV reader parses it, and the lines are counted
    // here, since the reader's own line count is one short after CRLF line ends.
    let bytes = crate::input::read(path, CAP)?;
    let line_starts = line_starts(&bytes);
    let line_of = |p: &csv::Position| line_at(&bytes, &line_starts, p.byte() as usize);
    let unreadable = |e: csv::Error| {
        let line = e.position().map(line_of);
        let err = match e.into_kind() {
            csv::ErrorKind::Io(io) => DataError::file(path, ErrorKind::Io(io)),
            other => DataError::file(path, ErrorKind::Format(format!("{other:?}"))),
        };
        match line {
            Some(line) => err.at(Location::Line(line)),
            None => err,
        }
    };
    let mut delimiter = b',';
    if leniency.semicolons {
        // The header line alone tells.
        let header = &bytes[..line_starts.get(1).copied().unwrap_or(bytes.len())];
        if !header.contains(&b',') && header.contains(&b';') {
            delimiter = b';';
        }
    }
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .delimiter(delimiter)
        .flexible(leniency.ragged_rows)
        .from_reader(bytes.as_slice());
    let columns: Vec<String> = reader
        .headers()
        .map_err(unreadable)?
        .iter()
        .map(|h| h.trim_start_matches('\u{feff}').trim().to_string())
        .collect();
    let missing: Vec<&str> = required
        .iter()
        .copied()
        .filter(|name| !columns.iter().any(|c| c == name))
        .collect();
    if let Some(first) = missing.first() {
        return Err(DataError::invalid(
            path,
            format!("the header lacks column(s) {}", missing.join(", ")),
        )
        .at(Location::Line(1))
        .in_field(*first));
    }
    if !leniency.extra_columns
        && let Some(extra) = columns.iter().find(|c| !required.contains(&c.as_str()))
    {
        return Err(DataError::invalid(path, "unexpected column")
            .at(Location::Line(1))
            .in_field(extra.clone()));
    }
    let mut records = Vec::new();
    for record in reader.records() {
        let record = record.map_err(unreadable)?;
        let line = record.position().map_or(records.len() + 2, line_of);
        records.push((line, record));
    }
    Ok(CsvTable {
        path: path.to_path_buf(),
        columns,
        semicolons: delimiter == b';',
        records,
    })
}

/// The line (from 1) of the record the CSV reader says starts at `byte`: the reader puts a
/// record's start at the line end before it when that is CRLF (at its LF), and skips blank
/// lines, so the record's first byte is past them.
fn line_at(bytes: &[u8], line_starts: &[usize], byte: usize) -> usize {
    let mut at = byte;
    while matches!(bytes.get(at), Some(b'\r' | b'\n')) {
        at += 1;
    }
    line_starts.partition_point(|&start| start <= at)
}

/// Where each line of `bytes` starts (the first at 0): a line ends at LF, CRLF or CR alone.
fn line_starts(bytes: &[u8]) -> Vec<usize> {
    let mut starts = vec![0];
    for (i, &b) in bytes.iter().enumerate() {
        let ends = b == b'\n' || (b == b'\r' && bytes.get(i + 1) != Some(&b'\n'));
        if ends && i + 1 < bytes.len() {
            starts.push(i + 1);
        }
    }
    starts
}

impl CsvTable {
    /// The number of columns of the header.
    pub fn width(&self) -> usize {
        self.columns.len()
    }

    /// The trimmed text of column `name` in `record`: empty where the header has no such
    /// (optional) column or a ragged row stops short of it.
    pub fn field<'r>(&self, record: &'r csv::StringRecord, name: &str) -> &'r str {
        self.columns
            .iter()
            .position(|c| c == name)
            .and_then(|i| record.get(i))
            .unwrap_or("")
            .trim()
    }

    /// An error at `line`, in column `name`.
    pub fn error(&self, line: usize, name: &str, message: impl Into<String>) -> DataError {
        DataError::invalid(&self.path, message)
            .at(Location::Line(line))
            .in_field(name)
    }

    /// Column `name` of `record` as a number; in a `;`-separated file (a spreadsheet of a
    /// locale that writes `0,5`), a decimal comma is read as the point it stands for.
    pub fn decimal(
        &self,
        line: usize,
        record: &csv::StringRecord,
        name: &str,
        what: &str,
    ) -> Result<f64, DataError> {
        let text = self.field(record, name);
        let point = if self.semicolons && !text.contains('.') {
            text.replacen(',', ".", 1)
        } else {
            text.to_string()
        };
        point
            .parse()
            .map_err(|_| self.error(line, name, format!("`{text}` is not {what}")))
    }

    /// Column `name` of `record` parsed as `T`, or an error naming the line and the field.
    pub fn parse<T: std::str::FromStr>(
        &self,
        line: usize,
        record: &csv::StringRecord,
        name: &str,
        what: &str,
    ) -> Result<T, DataError> {
        let text = self.field(record, name);
        text.parse()
            .map_err(|_| self.error(line, name, format!("`{text}` is not {what}")))
    }
}

/// Writes a CSV file atomically: `header`, then `rows`, RFC 4180 quoting.
pub(crate) fn write(
    path: &Path,
    header: &[&str],
    rows: impl IntoIterator<Item = Vec<String>>,
) -> Result<(), DataError> {
    write_atomic(path, |w| {
        let mut writer = csv::Writer::from_writer(w);
        writer.write_record(header)?;
        for row in rows {
            writer.write_record(&row)?;
        }
        writer.flush()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The line each record starts on, as a spreadsheet program shows it, whatever ends the
    /// lines: LF (most tools), CRLF (Excel, Python's `csv`), CR alone (old Mac exports).
    #[test]
    fn records_are_numbered_by_their_line_for_any_line_ending() {
        let dir = tempfile::tempdir().unwrap();
        for (name, end) in [("lf", "\n"), ("crlf", "\r\n"), ("cr", "\r")] {
            let path = dir.path().join(format!("{name}.csv"));
            let text = ["a,b", "1,2", "3,4", "5,6"].join(end) + end;
            std::fs::write(&path, text).unwrap();
            let table = read(&path, &["a", "b"]).unwrap();
            let lines: Vec<usize> = table.records.iter().map(|(line, _)| *line).collect();
            assert_eq!(lines, [2, 3, 4], "{name}");
            // A row the reader refuses (a field count that differs) is named by its line.
            let ragged = ["a,b", "1,2", "3,4,5"].join(end) + end;
            std::fs::write(&path, ragged).unwrap();
            let Err(e) = read(&path, &["a", "b"]) else {
                panic!("{name}: a ragged row read");
            };
            let e = e.to_string();
            assert!(e.contains("line 3"), "{name}: {e}");
        }
    }
}
