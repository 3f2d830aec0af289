//! The one error type of every reader and writer: it names the file, the place in it and the
//! field, so that a user can open the file and fix it.

use std::fmt;
use std::path::{Path, PathBuf};

/// Where in a file a problem is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Location {
    /// A data row of a Parquet table, counted from 0 as polars and pandas number them.
    Row(usize),
    /// A line of a text file (CSV, OBJ, PIG, JSON), counted from 1 as editors number them.
    Line(usize),
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Location::Row(row) => write!(f, "row {row} (0-based)"),
            Location::Line(line) => write!(f, "line {line}"),
        }
    }
}

/// What went wrong.
#[derive(Debug, thiserror::Error)]
pub enum ErrorKind {
    /// The file could not be read or written. Displayed as the I/O error's own message and
    /// not returned as a `source()` (see [`DataError`]'s `Error` impl).
    #[error("{0}")]
    Io(std::io::Error),
    /// The file is not a readable Parquet / CSV / JSON / OBJ file at all.
    #[error("unreadable: {0}")]
    Format(String),
    /// A required column is missing.
    #[error("missing column")]
    MissingColumn,
    /// A column has the wrong type.
    #[error("expected {expected}, found {found}")]
    WrongType {
        /// The type the contract asks for.
        expected: String,
        /// The type in the file.
        found: String,
    },
    /// A value breaks the contract (out of range, duplicate, inconsistent with another table).
    #[error("{0}")]
    Invalid(String),
    /// The dataset cannot be written by this user (its mode, a read-only mount); the
    /// message says which command wanted to, and what still works.
    #[error("{0}")]
    ReadOnly(String),
    /// A table that an earlier step writes is not there yet. The message says what is
    /// missing; `what` lets a caller (the command line) say which step makes it.
    #[error("{message}")]
    Missing {
        /// The table.
        what: Missing,
        /// What is missing, in words.
        message: String,
    },
}

/// The tables an earlier step of the workflow writes, which a later step may find missing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Missing {
    /// `splits.csv`: the dataset has not been split into train / val / test.
    Splits,
    /// `fingering.parquet`, or the fingering asked for within it.
    Fingering,
    /// `prior.parquet`: no position prior has been built.
    Prior,
}

/// A choice of the caller's that decides an error: replacing what exists, going on despite a
/// check. The library's message says what is wrong and that it must be asked for; the command
/// line names the flag that asks ([`DataError::setting`]), so no library names a flag.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Setting {
    /// Replacing an output that exists.
    Force,
    /// Scoring pieces the networks were trained or validated on.
    AllowLeakage,
    /// The stage of the cascade to run.
    Stage,
    /// The pieces of a release to import.
    Pieces,
    /// Importing motion the plausibility check against the key meshes refuses.
    SkipPlausibility,
    /// Which of a dataset's motions a command reads.
    Motion,
}

/// A problem with one file of a dataset, with enough context to find and fix it.
#[derive(Debug)]
pub struct DataError {
    /// The file.
    pub path: PathBuf,
    /// The row or line, when the problem is in one.
    pub location: Option<Location>,
    /// The column or field, when the problem is in one.
    pub field: Option<String>,
    /// What went wrong.
    pub kind: ErrorKind,
    /// The caller's choice that would change the outcome, where one would.
    pub setting: Option<Setting>,
}

impl DataError {
    /// A problem with the file as a whole.
    pub fn file(path: impl AsRef<Path>, kind: impl Into<ErrorKind>) -> DataError {
        DataError {
            path: path.as_ref().to_path_buf(),
            location: None,
            field: None,
            kind: kind.into(),
            setting: None,
        }
    }

    /// An invalid value in a file, with a free-text explanation.
    pub fn invalid(path: impl AsRef<Path>, message: impl Into<String>) -> DataError {
        DataError::file(path, ErrorKind::Invalid(message.into()))
    }

    /// A table that an earlier step writes is missing (see [`ErrorKind::Missing`]).
    pub fn missing(path: impl AsRef<Path>, what: Missing, message: impl Into<String>) -> DataError {
        DataError::file(
            path,
            ErrorKind::Missing {
                what,
                message: message.into(),
            },
        )
    }

    /// Which earlier step's table is missing, when that is the problem.
    pub fn missing_table(&self) -> Option<Missing> {
        match self.kind {
            ErrorKind::Missing { what, .. } => Some(what),
            _ => None,
        }
    }

    /// The same error, placed at a row or line.
    pub fn at(mut self, location: Location) -> DataError {
        self.location = Some(location);
        self
    }

    /// The same error, placed in a column or field.
    pub fn in_field(mut self, field: impl Into<String>) -> DataError {
        self.field = Some(field.into());
        self
    }

    /// The same error, decided by the caller's `setting`.
    pub fn decided_by(mut self, setting: Setting) -> DataError {
        self.setting = Some(setting);
        self
    }

    /// The caller's choice that would change the outcome, where one would.
    pub fn setting(&self) -> Option<Setting> {
        self.setting
    }
}

impl fmt::Display for DataError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.path.display())?;
        if let Some(location) = self.location {
            write!(f, ", {location}")?;
        }
        if let Some(field) = &self.field {
            write!(f, ", field `{field}`")?;
        }
        write!(f, ": {}", self.kind)
    }
}

/// A leaf of an error chain: its message already ends with the I/O error behind it (`… : No
/// such file or directory (os error 2)`), so it returns no `source()` — an error chain
/// printed cause by cause shows that reason once, not twice.
impl std::error::Error for DataError {}

impl From<std::io::Error> for ErrorKind {
    fn from(error: std::io::Error) -> ErrorKind {
        ErrorKind::Io(error)
    }
}

impl From<String> for ErrorKind {
    fn from(message: String) -> ErrorKind {
        ErrorKind::Invalid(message)
    }
}

impl From<&str> for ErrorKind {
    fn from(message: &str) -> ErrorKind {
        ErrorKind::Invalid(message.to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn message_names_file_place_and_field() {
        let e = DataError::invalid("d/notes.parquet", "pitch 120 is outside 21..=108")
            .at(Location::Row(11))
            .in_field("pitch");
        assert_eq!(
            e.to_string(),
            "d/notes.parquet, row 11 (0-based), field `pitch`: pitch 120 is outside 21..=108"
        );
        let e = DataError::file("r.csv", ErrorKind::MissingColumn)
            .in_field("finger")
            .at(Location::Line(1));
        assert_eq!(
            e.to_string(),
            "r.csv, line 1, field `finger`: missing column"
        );
    }
}
