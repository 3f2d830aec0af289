//! CSV reading and writing for the small per-piece tables: header checks, line numbers in
//! every error, atomic writes.

use crate::atomic::write_atomic;
use crate::{DataError, ErrorKind, Location};
use std::path::{Path, PathBuf};

/// A CSV file read whole, with its header mapped to column positions.
pub(crate) struct CsvTable {
    path: PathBuf,
    columns: Vec<String>,
    /// Each record with its 1-based line number.
    pub records: Vec<(usize, csv::StringRecord)>,
}

/// Reads `path`, requiring every column of `required` in its header (in any order; extra
/// columns are refused, so that a typo in a header is not silently ignored).
pub(crate) fn read(path: &Path, required: &[&str]) -> Result<CsvTable, DataError> {
    let unreadable = |e: csv::Error| {
        let line = e.position().map(|p| p.line() as usize);
        let err = match e.into_kind() {
            csv::ErrorKind::Io(io) => DataError::file(path, ErrorKind::Io(io)),
            other => DataError::file(path, ErrorKind::Format(format!("{other:?}"))),
        };
        match line {
            Some(line) => err.at(Location::Line(line)),
            None => err,
        }
    };
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_path(path)
        .map_err(unreadable)?;
    let columns: Vec<String> = reader
        .headers()
        .map_err(unreadable)?
        .iter()
        .map(|h| h.trim_start_matches('\u{feff}').trim().to_string())
        .collect();
    for name in required {
        if !columns.iter().any(|c| c == name) {
            return Err(DataError::file(path, ErrorKind::MissingColumn)
                .at(Location::Line(1))
                .in_field(*name));
        }
    }
    if let Some(extra) = columns.iter().find(|c| !required.contains(&c.as_str())) {
        return Err(DataError::invalid(path, "unexpected column")
            .at(Location::Line(1))
            .in_field(extra.clone()));
    }
    let mut records = Vec::new();
    for record in reader.records() {
        let record = record.map_err(unreadable)?;
        let line = record
            .position()
            .map_or(records.len() + 2, |p| p.line() as usize);
        records.push((line, record));
    }
    Ok(CsvTable {
        path: path.to_path_buf(),
        columns,
        records,
    })
}

impl CsvTable {
    /// The trimmed text of column `name` in `record`.
    pub fn field<'r>(&self, record: &'r csv::StringRecord, name: &str) -> &'r str {
        let i = self
            .columns
            .iter()
            .position(|c| c == name)
            .expect("column checked when reading");
        record.get(i).unwrap_or("").trim()
    }

    /// An error at `line`, in column `name`.
    pub fn error(&self, line: usize, name: &str, message: impl Into<String>) -> DataError {
        DataError::invalid(&self.path, message)
            .at(Location::Line(line))
            .in_field(name)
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
