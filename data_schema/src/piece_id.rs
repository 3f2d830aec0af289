//! A piece's identifier, checked once where it is read: every table, file name and report
//! names pieces by it. On its own, below the tables and the dataset, which all use it.

use serde::{Deserialize, Serialize};
use std::fmt;

/// A piece's identifier: 1–64 characters of `A-Z a-z 0-9 _ - .`, not starting with a dot, so
/// that it can name the piece's files (`motion/<piece>.parquet`) on every platform. Shared, so
/// that the 300 000 notes of a corpus hold 153 strings, not 300 000.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct PieceId(std::sync::Arc<str>);

impl Serialize for PieceId {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(&self.0)
    }
}

/// Checked as [`PieceId::new`] checks.
impl<'de> Deserialize<'de> for PieceId {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<PieceId, D::Error> {
        let text = <std::borrow::Cow<'de, str>>::deserialize(deserializer)?;
        PieceId::new(&text).map_err(serde::de::Error::custom)
    }
}

impl PieceId {
    /// A checked identifier.
    pub fn new(id: &str) -> Result<PieceId, String> {
        let ok_char = |c: char| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.');
        if id.is_empty() || id.len() > 64 || id.starts_with('.') || !id.chars().all(ok_char) {
            Err(format!(
                "`{id}` is not a piece id (1–64 of A-Z a-z 0-9 _ - ., not starting with a dot)"
            ))
        } else {
            Ok(PieceId(id.into()))
        }
    }

    /// The identifier.
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl fmt::Display for PieceId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn piece_ids_must_be_safe_file_names() {
        assert!(PieceId::new("001").is_ok());
        assert!(PieceId::new("sim-042_v2.1").is_ok());
        for bad in ["", "../etc", "a/b", ".hidden", "a b", "é"] {
            assert!(PieceId::new(bad).is_err(), "{bad:?}");
        }
    }
}
