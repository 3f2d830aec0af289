//! Parquet reading and writing for the tables: schema metadata, atomic writes, and typed column
//! access that turns every surprise into a [`DataError`] naming file, row and column.

use crate::durable::atomic::write_atomic;
use crate::{DataError, ErrorKind, Location, SCHEMA_VERSION};
use polars::prelude::*;
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

/// Key-value metadata key naming the table a file holds (`notes`, `fingering`, `motion`, …).
pub(crate) const TABLE_KEY: &str = "tipiano.table";
/// Key-value metadata key under which Arrow writers store their own schema.
const ARROW_SCHEMA_KEY: &str = "ARROW:schema";
/// Key-value metadata key holding [`SCHEMA_VERSION`].
pub(crate) const VERSION_KEY: &str = "tipiano.schema_version";

/// Writes `df` to `path` atomically, tagged with the table name and schema version.
pub(crate) fn write_table(path: &Path, table: &str, df: DataFrame) -> Result<(), DataError> {
    write_table_with(path, table, df, ParquetCompression::default())
}

/// [`write_table`] with the pages compressed by `compression`.
pub(crate) fn write_table_with(
    path: &Path,
    table: &str,
    mut df: DataFrame,
    compression: ParquetCompression,
) -> Result<(), DataError> {
    let metadata = KeyValueMetadata::from_static(vec![
        (TABLE_KEY.to_string(), table.to_string()),
        (VERSION_KEY.to_string(), SCHEMA_VERSION.to_string()),
    ]);
    write_atomic(path, |w| {
        ParquetWriter::new(w)
            .with_compression(compression)
            .with_key_value_metadata(Some(metadata))
            .finish(&mut df)
            .map(|_| ())
            .map_err(std::io::Error::other)
    })
}

/// Writes the frames `batches` yields to `path` atomically, one row group each, tagged with
/// the table name and schema version; returns the rows written. For tables too big to hold
/// twice in memory (a file of training windows): each batch is dropped once it is written.
/// The first batch sets the schema; an error from `batches` stops the write and leaves no file.
/// `extra` adds key-value metadata (`tipiano.target`, say).
pub fn write_batches(
    path: &Path,
    table: &str,
    extra: &[(&str, String)],
    batches: impl Iterator<Item = Result<DataFrame, DataError>>,
) -> Result<usize, DataError> {
    let mut pairs = vec![
        (TABLE_KEY.to_string(), table.to_string()),
        (VERSION_KEY.to_string(), SCHEMA_VERSION.to_string()),
    ];
    pairs.extend(extra.iter().map(|(k, v)| (k.to_string(), v.clone())));
    let metadata = KeyValueMetadata::from_static(pairs);
    let mut failed: Option<DataError> = None;
    let mut rows = 0;
    let written = write_atomic(path, |w| {
        let mut writer = None;
        for batch in batches {
            let df = match batch {
                Ok(df) => df,
                Err(e) => {
                    failed = Some(e);
                    return Err(std::io::Error::other("a batch failed"));
                }
            };
            if writer.is_none() {
                writer = Some(
                    ParquetWriter::new(&mut *w)
                        .with_compression(ParquetCompression::Zstd(None))
                        .with_key_value_metadata(Some(metadata.clone()))
                        .batched(df.schema())
                        .map_err(std::io::Error::other)?,
                );
            }
            let writer = writer.as_mut().expect("set above");
            writer.write_batch(&df).map_err(std::io::Error::other)?;
            rows += df.height();
        }
        match writer {
            Some(writer) => writer.finish().map(|_| ()).map_err(std::io::Error::other),
            None => Err(std::io::Error::other("nothing to write")),
        }
    });
    match (written, failed) {
        (_, Some(e)) => Err(e),
        (Err(e), None) => Err(e),
        (Ok(()), None) => Ok(rows),
    }
}

/// Builds a frame from columns of equal length; only our own writers call it.
pub(crate) fn frame(height: usize, columns: Vec<Column>) -> DataFrame {
    DataFrame::new(height, columns).expect("writer columns have equal lengths and distinct names")
}

/// A table read from a Parquet file, with typed, checked access to its columns.
pub(crate) struct Table {
    pub path: PathBuf,
    pub df: DataFrame,
    /// Columns left undecoded because the file's own statistics vouch for them
    /// ([`read_table_columns`]): float columns without a missing or non-finite value.
    pub vouched: Vec<String>,
}

/// Reads the Parquet file at `path`, which must hold `table`. A file without Tipiano metadata
/// (rewritten by pandas, say) is accepted and checked column by column; one that says it is a
/// different table or schema version is refused.
pub(crate) fn read_table(path: &Path, table: &str) -> Result<Table, DataError> {
    read_table_columns(path, table, &|_| true)
}

/// [`read_table`], decoding only the columns whose names `keep` accepts — a reader that needs
/// 15 of 65 columns should not pay for decoding the other 50 — and those others whose values
/// the file's statistics cannot vouch for ([`vouched_by_statistics`]), so that every reader
/// checks every column as [`read_table`] does.
pub(crate) fn read_table_columns(
    path: &Path,
    table: &str,
    keep: &dyn Fn(&str) -> bool,
) -> Result<Table, DataError> {
    let file = crate::input::open(path, CAP)?;
    let length = file.metadata().map_err(|e| DataError::file(path, e))?.len();
    let pages = file.try_clone().map_err(|e| DataError::file(path, e))?;
    crate::panics::catching(|| decode(path, file, pages, length, table, keep)).map_err(|panic| {
        DataError::file(
            path,
            ErrorKind::Format(format!("the Parquet decoder failed on it ({panic})")),
        )
    })?
}

/// [`read_table`] of a file held in memory (a prior built into the program); `path` names it
/// in errors.
pub(crate) fn read_table_bytes(path: &Path, bytes: &[u8], table: &str) -> Result<Table, DataError> {
    let (reader, pages) = (std::io::Cursor::new(bytes), std::io::Cursor::new(bytes));
    let length = bytes.len() as u64;
    crate::panics::catching(|| decode(path, reader, pages, length, table, &|_| true)).map_err(
        |panic| {
            DataError::file(
                path,
                ErrorKind::Format(format!("the Parquet decoder failed on it ({panic})")),
            )
        },
    )?
}

/// The largest Parquet table read: 2 GiB. A four-hour piece's motion (both hands, 63 joints'
/// coordinates, float32, uncompressed) is about 220 MB; the notes of 10 000 hours of music a
/// few hundred MB.
pub const CAP: crate::input::Cap = crate::input::Cap::mib(2048, "a Parquet table");

/// [`read_table_columns`] on `file` (`length` bytes), whose page headers are read through
/// `pages` (a second handle on the same bytes).
fn decode(
    path: &Path,
    file: impl polars::io::mmap::MmapBytesReader,
    mut pages: impl Read + Seek,
    length: u64,
    table: &str,
    keep: &dyn Fn(&str) -> bool,
) -> Result<Table, DataError> {
    let unreadable = |e: PolarsError| DataError::file(path, ErrorKind::Format(e.to_string()));
    let corrupt = |e: String| DataError::file(path, ErrorKind::Format(e));
    let mut reader = ParquetReader::new(file);
    let metadata = reader.get_metadata().map_err(unreadable)?.clone();
    // Columns are read by their Parquet types, not by the Arrow schema a writer may have
    // stored beside them: pandas stores a categorical column as an Arrow dictionary of
    // strings (which polars without its categorical type refuses), though in Parquet it is
    // plain strings, as every table's string columns are.
    if let Some(pairs) = metadata.key_value_metadata.as_ref()
        && pairs.iter().any(|pair| pair.key == ARROW_SCHEMA_KEY)
    {
        let mut plain = (*metadata).clone();
        if let Some(pairs) = plain.key_value_metadata.as_mut() {
            pairs.retain(|pair| pair.key != ARROW_SCHEMA_KEY);
        }
        reader.set_metadata(std::sync::Arc::new(plain));
    }
    let value = |key: &str| {
        metadata
            .key_value_metadata()
            .as_ref()
            .and_then(|kv| kv.iter().find(|e| e.key == key))
            .and_then(|e| e.value.clone())
    };
    if let Some(found) = value(TABLE_KEY)
        && found != table
    {
        return Err(DataError::invalid(
            path,
            format!("holds the `{found}` table, expected `{table}`"),
        ));
    }
    if let Some(found) = value(VERSION_KEY)
        && found != SCHEMA_VERSION.to_string()
    {
        return Err(DataError::invalid(
            path,
            format!(
                "written with schema version {found}; this Tipiano reads version {SCHEMA_VERSION}"
            ),
        ));
    }
    let schema = reader.schema().map_err(unreadable)?;
    let names: Vec<String> = schema.iter_names().map(|n| n.to_string()).collect();
    let (vouched, kept): (Vec<String>, Vec<String>) = names
        .iter()
        .cloned()
        .partition(|n| !keep(n) && vouched_by_statistics(&metadata, n));
    // The page headers of the columns to decode, checked before polars reads them: a corrupt
    // one would abort the process in it (crate::parquet_pages).
    let mut chunk = Vec::new();
    for (index, column) in metadata
        .row_groups
        .iter()
        .flat_map(|group| group.parquet_columns())
        .filter(|c| {
            c.descriptor()
                .path_in_schema
                .first()
                .is_some_and(|n| kept.iter().any(|k| k == n.as_str()))
        })
        .enumerate()
    {
        let range = column.byte_range();
        if range.start > range.end || range.end > length {
            return Err(corrupt(format!(
                "column chunk {index}: bytes {}..{} lie outside the file ({length} bytes)",
                range.start, range.end
            )));
        }
        chunk.resize((range.end - range.start) as usize, 0);
        pages
            .seek(SeekFrom::Start(range.start))
            .and_then(|_| pages.read_exact(&mut chunk))
            .map_err(|e| DataError::file(path, e))?;
        crate::parquet_pages::check_chunk(&chunk, column.num_values())
            .map_err(|e| corrupt(format!("column chunk {index}: {e}")))?;
    }
    if kept.len() < names.len() {
        reader = reader.with_columns(Some(kept));
    }
    // Decoded on the calling thread, not fanned out over polars' pool: commands already read
    // one piece per core (`parallel::map_pieces`), and handing each file's columns to a second
    // pool only left those threads waiting on it (`metrics f1` on the full corpus: median 1.00
    // s decoding here against 1.23 s through the pool, 11 runs each, interleaved).
    let df = reader
        .read_parallel(ParallelStrategy::None)
        .finish()
        .map_err(unreadable)?;
    whole_columns(&df, metadata.num_rows).map_err(corrupt)?;
    Ok(Table {
        path: path.to_path_buf(),
        df,
        vouched,
    })
}

/// That `df` and every decoded column of it hold the file's `rows` values. A corrupt file can
/// decode into a column shorter than the table, which polars checks only in a debug build: the fuzz
/// targets, built for release, found six such files in 2 × 10⁴ inputs, and every reader
/// indexes its columns up to the table's height.
fn whole_columns(df: &DataFrame, rows: usize) -> Result<(), String> {
    if df.height() != rows {
        return Err(format!(
            "it decodes to {} rows, but the file has {rows}",
            df.height()
        ));
    }
    match df.columns().iter().find(|c| c.len() != rows) {
        Some(short) => Err(format!(
            "column `{}` decodes to {} values, but the file has {rows} rows",
            short.name(),
            short.len()
        )),
        None => Ok(()),
    }
}

/// Whether the statistics of the file vouch that column `name` is a float column without a
/// missing or non-finite value (every value finite as f32), so that it need not be decoded to
/// be checked. Only a file written by Polars is taken at its word: Polars carries a NaN into
/// a column's min / max, while other writers (pyarrow, arrow-rs) leave NaN out of them as the
/// Parquet format asks, so their statistics cannot show one. Every row group must have the
/// statistics.
fn vouched_by_statistics(metadata: &FileMetadata, name: &str) -> bool {
    let by_polars = metadata
        .created_by
        .as_deref()
        .is_some_and(|c| c.starts_with("Polars"));
    if !by_polars || metadata.row_groups.is_empty() {
        return false;
    }
    let finite = |v: Option<f64>| v.is_some_and(|v| (v as f32).is_finite());
    metadata.row_groups.iter().all(|group| {
        let mut chunks = group.parquet_columns().iter().filter(|c| {
            c.descriptor()
                .path_in_schema
                .first()
                .is_some_and(|n| n.as_str() == name)
        });
        let (Some(chunk), None) = (chunks.next(), chunks.next()) else {
            return false;
        };
        let Some(Ok(stats)) = chunk.statistics(&metadata.footer_buf) else {
            return false;
        };
        let (nulls, min, max) = if let Some(f) = stats.as_float() {
            (
                f.null_count,
                f.min_value.map(f64::from),
                f.max_value.map(f64::from),
            )
        } else if let Some(d) = stats.as_double() {
            (d.null_count, d.min_value, d.max_value)
        } else {
            return false;
        };
        nulls == Some(0) && finite(min) && finite(max)
    })
}

impl Table {
    pub fn height(&self) -> usize {
        self.df.height()
    }

    /// Whether the file has column `name` (decoded or vouched for).
    pub fn has(&self, name: &str) -> bool {
        self.df.column(name).is_ok() || self.vouched.iter().any(|v| v == name)
    }

    /// Every column of the file, decoded or vouched for.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.df
            .get_column_names()
            .into_iter()
            .map(|n| n.as_str())
            .chain(self.vouched.iter().map(String::as_str))
    }

    fn column(&self, name: &str) -> Result<&Column, DataError> {
        self.df
            .column(name)
            .map_err(|_| DataError::file(&self.path, ErrorKind::MissingColumn).in_field(name))
    }

    fn wrong_type(&self, name: &str, expected: &str, found: &DataType) -> DataError {
        DataError::file(
            &self.path,
            ErrorKind::WrongType {
                expected: expected.into(),
                found: found.to_string(),
            },
        )
        .in_field(name)
    }

    /// An error at `row` of column `name`.
    pub fn error(&self, row: usize, name: &str, message: impl Into<String>) -> DataError {
        DataError::invalid(&self.path, message)
            .at(Location::Row(row))
            .in_field(name)
    }

    fn cast(
        &self,
        name: &str,
        to: &DataType,
        expected: &str,
        accept: fn(&DataType) -> bool,
    ) -> Result<Series, DataError> {
        let column = self.column(name)?;
        if !accept(column.dtype()) {
            return Err(self.wrong_type(name, expected, column.dtype()));
        }
        column
            .as_materialized_series()
            .cast(to)
            .map_err(|e| self.error(0, name, e.to_string()))
    }

    /// Any integer column, widened to i64.
    pub fn ints(&self, name: &str) -> Result<Vec<Option<i64>>, DataError> {
        let series = self.cast(name, &DataType::Int64, "an integer column", |t| {
            t.is_integer()
        })?;
        Ok(series.i64().expect("cast to i64").iter().collect())
    }

    /// A float column with no nulls and only finite values, as f32.
    pub fn finite_f32s(&self, name: &str) -> Result<Vec<f32>, DataError> {
        let values =
            self.required_values::<Float32Type>(name, "a float column", DataType::is_float)?;
        match values.iter().position(|v| !v.is_finite()) {
            None => Ok(values),
            Some(row) => {
                Err(self.error(row, name, format!("{} is not a finite number", values[row])))
            }
        }
    }

    /// Checks column `name` as [`Table::finite_f32s`] would — a float column, no nulls, every
    /// value finite as f32 — without copying it (or, if the statistics vouched for it, without
    /// decoding it): a reader that uses some joints of a motion file still refuses the file
    /// that [`Table::finite_f32s`] would refuse for another.
    pub fn check_finite_f32s(&self, name: &str) -> Result<(), DataError> {
        if self.vouched.iter().any(|v| v == name) {
            return Ok(());
        }
        let column = self.column(name)?;
        if !column.dtype().is_float() {
            return Err(self.wrong_type(name, "a float column", column.dtype()));
        }
        let series = column.as_materialized_series();
        if series.null_count() > 0 {
            let row = series.is_null().iter().position(|n| n == Some(true));
            return Err(self.error(row.unwrap_or(0), name, "missing value"));
        }
        let first_bad = match series.dtype() {
            DataType::Float32 => first_not_finite(series.f32().expect("f32"), |v| v),
            DataType::Float64 => first_not_finite(series.f64().expect("f64"), |v| v as f32),
            _ => return self.finite_f32s(name).map(|_| ()),
        };
        match first_bad {
            None => Ok(()),
            Some((row, value)) => {
                Err(self.error(row, name, format!("{value} is not a finite number")))
            }
        }
    }

    /// An integer column with no nulls, widened to i64.
    pub fn required_ints(&self, name: &str) -> Result<Vec<i64>, DataError> {
        self.required_values::<Int64Type>(name, "an integer column", DataType::is_integer)
    }

    /// A float column with no nulls, widened to f64.
    pub fn required_floats(&self, name: &str) -> Result<Vec<f64>, DataError> {
        self.required_values::<Float64Type>(name, "a float column", DataType::is_float)
    }

    /// Column `name` of a type `accept` allows, cast to `T`, refusing a missing value. Values
    /// are copied chunk by chunk as plain slices (a motion file holds millions); the row-by-row
    /// walk only runs to find and name a missing one.
    fn required_values<T: PolarsNumericType>(
        &self,
        name: &str,
        expected: &str,
        accept: fn(&DataType) -> bool,
    ) -> Result<Vec<T::Native>, DataError> {
        let series = self.cast(name, &T::get_static_dtype(), expected, accept)?;
        let values: &ChunkedArray<T> = series.unpack::<T>().expect("cast to T");
        if values.null_count() > 0 {
            let row = values.iter().position(|v| v.is_none()).unwrap_or(0);
            return Err(self.error(row, name, "missing value"));
        }
        let mut out = Vec::with_capacity(values.len());
        for chunk in values.downcast_iter() {
            out.extend_from_slice(chunk.values().as_slice());
        }
        Ok(out)
    }

    /// Column `name`, which must be a string column.
    fn string_column(&self, name: &str) -> Result<&StringChunked, DataError> {
        let column = self.column(name)?;
        column
            .as_materialized_series()
            .str()
            .map_err(|_| self.wrong_type(name, "a string column", column.dtype()))
    }

    /// A string column.
    pub fn strings(&self, name: &str) -> Result<Vec<Option<String>>, DataError> {
        let strings = self.string_column(name)?;
        Ok(strings.iter().map(|s| s.map(str::to_string)).collect())
    }

    /// A string column parsed row by row without copying the strings; nulls and values `parse`
    /// refuses are errors naming the row.
    pub fn parse_strings<T>(
        &self,
        name: &str,
        mut parse: impl FnMut(&str) -> Result<T, String>,
    ) -> Result<Vec<T>, DataError> {
        let strings = self.string_column(name)?;
        strings
            .iter()
            .enumerate()
            .map(|(row, s)| match s {
                None => Err(self.error(row, name, "missing value")),
                Some(s) => parse(s).map_err(|m| self.error(row, name, m)),
            })
            .collect()
    }

    /// A nullable string column parsed row by row without copying the strings: `None` for a
    /// null, else what `parse` makes of the text (its error names the row).
    pub fn parse_nullable_strings<T>(
        &self,
        name: &str,
        mut parse: impl FnMut(&str) -> Result<T, String>,
    ) -> Result<Vec<Option<T>>, DataError> {
        let strings = self.string_column(name)?;
        strings
            .iter()
            .enumerate()
            .map(|(row, s)| {
                s.map(|s| parse(s).map_err(|m| self.error(row, name, m)))
                    .transpose()
            })
            .collect()
    }

    /// Piece ids of column `name`, parsed once per run of equal values (tables hold a piece's
    /// rows together) and shared.
    pub fn piece_ids(&self, name: &str) -> Result<Vec<crate::PieceId>, DataError> {
        let mut last: Option<crate::PieceId> = None;
        self.parse_strings(name, |s| match &last {
            Some(id) if id.as_str() == s => Ok(id.clone()),
            _ => {
                let id = crate::PieceId::new(s)?;
                last = Some(id.clone());
                Ok(id)
            }
        })
    }

    /// `values` with nulls refused.
    pub fn required<T>(&self, name: &str, values: Vec<Option<T>>) -> Result<Vec<T>, DataError> {
        values
            .into_iter()
            .enumerate()
            .map(|(row, v)| v.ok_or_else(|| self.error(row, name, "missing value")))
            .collect()
    }
}

/// The first value of `values` (no nulls) that is not finite once converted by `as_f32`, with
/// its row.
fn first_not_finite<T: PolarsNumericType>(
    values: &ChunkedArray<T>,
    as_f32: impl Fn(T::Native) -> f32,
) -> Option<(usize, f32)> {
    let mut row = 0;
    for chunk in values.downcast_iter() {
        let slice = chunk.values().as_slice();
        if let Some(i) = slice.iter().position(|&v| !as_f32(v).is_finite()) {
            return Some((row + i, as_f32(slice[i])));
        }
        row += slice.len();
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_table_decoded_shorter_than_its_file_is_refused() {
        let df = DataFrame::new_infer_height(vec![
            Column::new("note_id".into(), [1i64, 2, 3]),
            Column::new("code".into(), [6i64, 7, 8]),
        ])
        .unwrap();
        assert_eq!(whole_columns(&df, 3), Ok(()));
        // What a release build of polars decoded from a mutated fingering table: fewer rows
        // than the footer counts. (A column shorter than its frame cannot be built here: a
        // debug build of polars refuses it, which is why only a release build met one.)
        assert_eq!(
            whole_columns(&df, 4),
            Err("it decodes to 3 rows, but the file has 4".to_string())
        );
    }
}
