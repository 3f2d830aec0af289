//! A walk over every page header of a Parquet file before polars decodes it.
//!
//! Why: polars-parquet 0.55 takes a page's value count (an `i32` in the file) as a `usize`, so
//! one corrupt header with a negative count makes it reserve exabytes, and a failed allocation
//! aborts the process: no error, nothing naming the file. pyarrow refuses such a page
//! ("negative number of values"); so does this, before polars sees it. Page headers are
//! Thrift compact-protocol structs (`PageHeader` in parquet.thrift); the counts and sizes are
//! read, everything else is skipped by its type.

/// The deepest nesting of Thrift structs and lists taken: real headers nest three deep.
const MAX_DEPTH: usize = 16;

/// Checks the page headers of one column chunk, `chunk` its bytes and `num_values` the count
/// the file's footer gives it: every count and size non-negative, no page count above the
/// chunk's, every page inside the chunk. The error says what is wrong and at which byte of
/// the chunk.
pub(crate) fn check_chunk(chunk: &[u8], num_values: i64) -> Result<(), String> {
    if num_values < 0 {
        return Err(format!("a negative number of values ({num_values})"));
    }
    let mut at = 0;
    while at < chunk.len() {
        let mut reader = Reader {
            bytes: &chunk[at..],
            at: 0,
        };
        let mut compressed = None;
        let mut problem = None;
        reader
            .structure(0, &mut Vec::new(), &mut |path, value| {
                // (name, whether it counts values, which no page has more of than its chunk)
                let (name, counts) = match path {
                    [2] => ("uncompressed_page_size", false),
                    [3] => ("compressed_page_size", false),
                    [5, 1] | [8, 1] => ("num_values", true),
                    // A dictionary may hold entries no value uses: only its sign is checked.
                    [7, 1] => ("num_values", false),
                    [8, 2] => ("num_nulls", true),
                    [8, 3] => ("num_rows", true),
                    [8, 5] => ("definition_levels_byte_length", false),
                    [8, 6] => ("repetition_levels_byte_length", false),
                    _ => return,
                };
                if path == [3] {
                    compressed = Some(value);
                }
                if problem.is_some() {
                    return;
                }
                if value < 0 {
                    problem = Some(format!("a page header's {name} is negative ({value})"));
                } else if counts && value > num_values {
                    problem = Some(format!(
                        "a page header's {name} ({value}) is more than its column chunk's \
                         {num_values} values"
                    ));
                }
            })
            .map_err(|e| format!("a page header at byte {at} does not parse: {e}"))?;
        if let Some(p) = problem {
            return Err(format!("{p}, at byte {at}"));
        }
        let Some(compressed) = compressed else {
            return Err(format!("the page header at byte {at} has no page size"));
        };
        at += reader.at;
        at = at
            .checked_add(compressed as usize)
            .filter(|&next| next <= chunk.len())
            .ok_or_else(|| format!("a page at byte {at} runs past its column chunk"))?;
    }
    Ok(())
}

/// A Thrift compact-protocol reader over one header's bytes.
struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn byte(&mut self) -> Result<u8, &'static str> {
        let b = *self.bytes.get(self.at).ok_or("it ends early")?;
        self.at += 1;
        Ok(b)
    }

    fn skip(&mut self, n: usize) -> Result<(), &'static str> {
        let next = self.at.checked_add(n).ok_or("a length overflows")?;
        if next > self.bytes.len() {
            return Err("it ends early");
        }
        self.at = next;
        Ok(())
    }

    fn varint(&mut self) -> Result<u64, &'static str> {
        let mut value = 0u64;
        for i in 0..10 {
            let b = self.byte()?;
            value |= u64::from(b & 0x7f) << (7 * i);
            if b & 0x80 == 0 {
                return Ok(value);
            }
        }
        Err("a varint is over 10 bytes")
    }

    fn zigzag(&mut self) -> Result<i64, &'static str> {
        let v = self.varint()?;
        Ok((v >> 1) as i64 ^ -((v & 1) as i64))
    }

    /// A struct's fields up to its stop byte; every integer is handed to `visit` with the path
    /// of field ids that leads to it.
    fn structure(
        &mut self,
        depth: usize,
        path: &mut Vec<i16>,
        visit: &mut dyn FnMut(&[i16], i64),
    ) -> Result<(), &'static str> {
        if depth > MAX_DEPTH {
            return Err("it nests too deep");
        }
        let mut last = 0i16;
        loop {
            let header = self.byte()?;
            if header == 0 {
                return Ok(());
            }
            let delta = header >> 4;
            let id = if delta == 0 {
                i16::try_from(self.zigzag()?).map_err(|_| "a field id is out of range")?
            } else {
                last.checked_add(i16::from(delta))
                    .ok_or("a field id is out of range")?
            };
            last = id;
            path.push(id);
            self.value(header & 0x0f, depth, path, visit)?;
            path.pop();
        }
    }

    fn value(
        &mut self,
        kind: u8,
        depth: usize,
        path: &mut Vec<i16>,
        visit: &mut dyn FnMut(&[i16], i64),
    ) -> Result<(), &'static str> {
        match kind {
            1 | 2 => Ok(()), // a boolean field: the value is in the type
            3 => self.skip(1),
            4..=6 => {
                let v = self.zigzag()?;
                visit(path, v);
                Ok(())
            }
            7 => self.skip(8),
            8 => {
                let len = usize::try_from(self.varint()?).map_err(|_| "a length overflows")?;
                self.skip(len)
            }
            9 | 10 => {
                let header = self.byte()?;
                let size = match header >> 4 {
                    15 => self.varint()?,
                    n => u64::from(n),
                };
                for _ in 0..size {
                    self.element(header & 0x0f, depth, path, visit)?;
                }
                Ok(())
            }
            11 => {
                let size = self.varint()?;
                if size == 0 {
                    return Ok(());
                }
                let types = self.byte()?;
                for _ in 0..size {
                    self.element(types >> 4, depth, path, visit)?;
                    self.element(types & 0x0f, depth, path, visit)?;
                }
                Ok(())
            }
            12 => self.structure(depth + 1, path, visit),
            _ => Err("a field has an unknown type"),
        }
    }

    /// One element of a list, set or map: booleans take a byte there.
    fn element(
        &mut self,
        kind: u8,
        depth: usize,
        path: &mut Vec<i16>,
        visit: &mut dyn FnMut(&[i16], i64),
    ) -> Result<(), &'static str> {
        if depth > MAX_DEPTH {
            return Err("it nests too deep");
        }
        match kind {
            1 | 2 => self.skip(1),
            _ => self.value(kind, depth + 1, path, visit),
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::tables::notes;
    use std::path::PathBuf;

    fn fixture(name: &str) -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../tests/fixtures/parquet")
            .join(name)
    }

    #[test]
    fn pyarrow_s_files_pass_and_a_negative_page_count_is_refused_by_name() {
        // Uncompressed V1 pages without a dictionary, and zstd V2 pages with one.
        for name in ["notes_plain_v1.parquet", "notes_zstd_v2.parquet"] {
            let read = notes::read(&fixture(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(read.len(), 6, "{name}");
            assert_eq!(read[5].note_id, 5);
        }
        // Read by polars-parquet 0.55 as a usize, this aborted the process.
        let error = notes::read(&fixture("negative_num_values.parquet"))
            .unwrap_err()
            .to_string();
        for part in [
            "negative_num_values.parquet",
            "column chunk 0",
            "num_values is negative (-1)",
        ] {
            assert!(error.contains(part), "{error}");
        }
    }
}
