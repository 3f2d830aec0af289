//! Just enough of Python's pickle format to read FürElise's `motion.pkl` without Python: dicts,
//! lists, tuples, numbers, strings and bytes, and numpy arrays (both ways numpy pickles them:
//! `_reconstruct` + `__setstate__`, and protocol-5 `_frombuffer`). Protocols 2–5 are read;
//! anything else — another class, an out-of-band buffer — is a clear error, never a guess.
//! Nothing is ever executed: globals are only names.
//!
//! A release's `motion.pkl` can be 700 MB, nearly all of it MANO vertices nobody here needs:
//! [`open`] reads the file as a stream and leaves every payload of [`LAZY_FROM`] bytes or more
//! where it is ([`Value::Stored`]), reading one only when it is decoded as an array
//! ([`Pickle::ndarray`]). So memory holds the joints, never the vertices.

use std::cell::RefCell;
use std::collections::HashMap;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};
use std::rc::Rc;

/// Payloads (bytes, or the text protocol 2 spells bytes in) this long or longer are left in the
/// file by [`open`]. A ten-minute capture's joints are 9–18 MB per hand, its vertices 340–670
/// MB: 1 MiB leaves every array in the file until it is asked for, and keeps every key,
/// name and number in memory.
pub const LAZY_FROM: u64 = 1 << 20;

/// The largest pickle opened: 64 GiB, room for a six-hour FürElise capture with its vertices
/// (a ten-minute one is 659 MB). Memory never holds more than the joints: payloads from
/// [`LAZY_FROM`] bytes on stay in the file until asked for.
pub const CAP: data_schema::input::Cap =
    data_schema::input::Cap::mib(64 << 10, "a pickle file (motion.pkl)");

/// A decoded value.
#[derive(Clone, Debug)]
pub enum Value {
    /// `None`.
    None,
    /// `True` / `False`.
    Bool(bool),
    /// An integer that fits 64 bits.
    Int(i64),
    /// A float.
    Float(f64),
    /// A `str`.
    Str(String),
    /// `bytes` or `bytearray`.
    Bytes(Vec<u8>),
    /// A `bytes` payload (or a `str` that spells bytes) left in the file (see [`LAZY_FROM`]).
    Stored(Stored),
    /// A tuple.
    Tuple(Vec<Value>),
    /// A list (shared: the memo may refer to it while it is filled).
    List(Rc<RefCell<Vec<Value>>>),
    /// A dict, in insertion order.
    Dict(Rc<RefCell<Vec<(Value, Value)>>>),
    /// A global name `module.name`, never imported.
    Global(String, String),
    /// An object built by calling a global with arguments, with the state given to it later.
    Object(Rc<RefCell<Object>>),
}

/// Where a payload left in the file lies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Stored {
    /// Byte offset of the payload in the file.
    pub offset: u64,
    /// Its length in bytes.
    pub len: u64,
    /// Whether it is UTF-8 text whose characters are the bytes (`_codecs.encode(text,
    /// 'latin1')`, as protocol 2 writes bytes), rather than the bytes themselves.
    pub latin1_text: bool,
}

/// `callable(*args)` and the state `BUILD` gave it.
#[derive(Clone, Debug)]
pub struct Object {
    /// The global called.
    pub class: (String, String),
    /// Its arguments.
    pub args: Vec<Value>,
    /// `__setstate__` argument, if any.
    pub state: Option<Value>,
}

/// A numpy array of floats, converted to f64, C order.
#[derive(Clone, Debug, PartialEq)]
pub struct NdArray {
    /// Dimensions.
    pub shape: Vec<usize>,
    /// Elements in C (row-major) order.
    pub data: Vec<f64>,
}

impl Value {
    /// The value under `key` of a dict with string keys.
    pub fn get(&self, key: &str) -> Option<Value> {
        match self {
            Value::Dict(d) => d
                .borrow()
                .iter()
                .find(|(k, _)| matches!(k, Value::Str(s) if s == key))
                .map(|(_, v)| v.clone()),
            _ => None,
        }
    }

    /// The string keys of a dict.
    pub fn keys(&self) -> Vec<String> {
        match self {
            Value::Dict(d) => d
                .borrow()
                .iter()
                .filter_map(|(k, _)| {
                    if let Value::Str(s) = k {
                        Some(s.clone())
                    } else {
                        None
                    }
                })
                .collect(),
            _ => Vec::new(),
        }
    }

    /// A numpy float or integer array, if this is one whose data is in memory (see
    /// [`Pickle::ndarray`] for one read by [`open`]).
    pub fn ndarray(&self) -> Result<NdArray, String> {
        self.ndarray_with(&|_| Err("its data was left in the file".to_string()))
    }

    /// The array, reading a payload left in the file through `fetch`.
    fn ndarray_with(
        &self,
        fetch: &dyn Fn(&Stored) -> Result<Vec<u8>, String>,
    ) -> Result<NdArray, String> {
        let Value::Object(o) = self else {
            return Err("not a numpy array".into());
        };
        let o = o.borrow();
        let class = (o.class.0.as_str(), o.class.1.as_str());
        match class {
            ("numpy.core.multiarray" | "numpy._core.multiarray", "_reconstruct") => {
                let state = o.state.as_ref().ok_or("a numpy array without its state")?;
                let Value::Tuple(parts) = state else {
                    return Err("unexpected numpy array state".into());
                };
                // (version, shape, dtype, is_fortran, data)
                let [_, shape, dtype, fortran, data] = parts.as_slice() else {
                    return Err("unexpected numpy array state".into());
                };
                let Value::Bool(fortran) = fortran else {
                    return Err("unexpected numpy array order".into());
                };
                decode_array(shape, dtype, *fortran, data, fetch)
            }
            ("numpy.core.numeric" | "numpy._core.numeric", "_frombuffer") => {
                let [data, dtype, shape, order] = o.args.as_slice() else {
                    return Err("unexpected _frombuffer arguments".into());
                };
                let fortran = matches!(order, Value::Str(s) if s == "F");
                decode_array(shape, dtype, fortran, data, fetch)
            }
            _ => Err(format!(
                "a {}.{} object, not a numpy array",
                o.class.0, o.class.1
            )),
        }
    }
}

fn decode_array(
    shape: &Value,
    dtype: &Value,
    fortran: bool,
    data: &Value,
    fetch: &dyn Fn(&Stored) -> Result<Vec<u8>, String>,
) -> Result<NdArray, String> {
    let Value::Tuple(dims) = shape else {
        return Err("numpy shape is not a tuple".into());
    };
    let shape: Vec<usize> = dims
        .iter()
        .map(|d| match d {
            Value::Int(n) if *n >= 0 => Ok(*n as usize),
            _ => Err("numpy shape holds a non-size".to_string()),
        })
        .collect::<Result<_, _>>()?;
    let (kind, size, little) = dtype_of(dtype)?;
    let count = shape
        .iter()
        .try_fold(1usize, |n, &d| n.checked_mul(d))
        .ok_or("numpy shape too large")?;
    let fetched;
    let bytes: &[u8] = match data {
        Value::Bytes(bytes) => bytes,
        Value::Stored(stored) => {
            if count.checked_mul(size) != Some(stored.len as usize) && !stored.latin1_text {
                return Err(format!(
                    "numpy data holds {} bytes, the shape {shape:?} needs {}",
                    stored.len,
                    count.saturating_mul(size)
                ));
            }
            fetched = fetch(stored)?;
            &fetched
        }
        _ => return Err("numpy data is not bytes".into()),
    };
    if bytes.len() != count * size {
        return Err(format!(
            "numpy data holds {} bytes, the shape {shape:?} needs {}",
            bytes.len(),
            count * size
        ));
    }
    let read = |chunk: &[u8]| -> f64 {
        let mut b = [0u8; 8];
        b[..size].copy_from_slice(chunk);
        if !little {
            b[..size].reverse();
        }
        match (kind, size) {
            ('f', 4) => f32::from_le_bytes(b[..4].try_into().unwrap()) as f64,
            ('f', 8) => f64::from_le_bytes(b),
            ('i', 4) => i32::from_le_bytes(b[..4].try_into().unwrap()) as f64,
            ('i', 8) => i64::from_le_bytes(b) as f64,
            _ => unreachable!("checked in dtype_of"),
        }
    };
    let flat: Vec<f64> = bytes.chunks_exact(size).map(read).collect();
    let data = if fortran && shape.len() > 1 {
        fortran_to_c(&flat, &shape)
    } else {
        flat
    };
    Ok(NdArray { shape, data })
}

/// (kind, bytes, little-endian) of a numpy dtype object: f4, f8, i4, i8.
fn dtype_of(dtype: &Value) -> Result<(char, usize, bool), String> {
    let Value::Object(o) = dtype else {
        return Err("numpy dtype is not a dtype object".into());
    };
    let o = o.borrow();
    let Some(Value::Str(descr)) = o.args.first() else {
        return Err("numpy dtype without a type code".into());
    };
    let little = match &o.state {
        Some(Value::Tuple(s)) => !matches!(s.get(1), Some(Value::Str(e)) if e == ">"),
        _ => true,
    };
    let (kind, size) = match descr.as_str() {
        "f4" => ('f', 4),
        "f8" => ('f', 8),
        "i4" => ('i', 4),
        "i8" => ('i', 8),
        other => {
            return Err(format!(
                "numpy dtype `{other}` is not one Tipiano reads (f4, f8, i4, i8)"
            ));
        }
    };
    Ok((kind, size, little))
}

fn fortran_to_c(data: &[f64], shape: &[usize]) -> Vec<f64> {
    let n = data.len();
    let mut out = vec![0.0; n];
    let mut index = vec![0usize; shape.len()];
    for value in data {
        // `index` walks Fortran order (first dimension fastest); place at its C offset.
        let mut c = 0;
        for (d, &i) in index.iter().enumerate() {
            c = c * shape[d] + i;
        }
        out[c] = *value;
        for (d, i) in index.iter_mut().enumerate() {
            *i += 1;
            if *i < shape[d] {
                break;
            }
            *i = 0;
        }
    }
    out
}

/// A pickle read from a file by [`open`]: its values, and the file its large payloads were
/// left in.
#[derive(Debug)]
pub struct Pickle {
    /// The top-level value.
    pub root: Value,
    path: PathBuf,
}

impl Pickle {
    /// `value` as a numpy array, reading its data from the file if it was left there.
    pub fn ndarray(&self, value: &Value) -> Result<NdArray, String> {
        value.ndarray_with(&|stored| self.read(stored))
    }

    fn read(&self, stored: &Stored) -> Result<Vec<u8>, String> {
        let io = |e: std::io::Error| format!("re-reading byte {}: {e}", stored.offset);
        let mut file = std::fs::File::open(&self.path).map_err(io)?;
        file.seek(SeekFrom::Start(stored.offset)).map_err(io)?;
        let mut bytes = vec![0u8; stored.len as usize];
        file.read_exact(&mut bytes).map_err(io)?;
        if !stored.latin1_text {
            return Ok(bytes);
        }
        let text = String::from_utf8(bytes)
            .map_err(|_| format!("byte {}: a string that is not UTF-8", stored.offset))?;
        latin1_bytes(&text, stored.offset)
    }
}

/// The bytes a `_codecs.encode(text, 'latin1')` call makes.
fn latin1_bytes(text: &str, at: u64) -> Result<Vec<u8>, String> {
    text.chars()
        .map(|c| u8::try_from(u32::from(c)).ok())
        .collect::<Option<Vec<u8>>>()
        .ok_or(format!(
            "byte {at}: latin-1 text with a character above U+00FF"
        ))
}

/// Reads the pickle file `path` as a stream, leaving payloads of [`LAZY_FROM`] bytes or more in
/// the file. Errors say what was found and at which byte.
pub fn open(path: &Path) -> Result<Pickle, String> {
    open_lazy_from(path, LAZY_FROM)
}

/// [`open`] with another threshold (tests use a small one on small files).
fn open_lazy_from(path: &Path, lazy_from: u64) -> Result<Pickle, String> {
    let file = std::fs::File::open(path).map_err(|e| e.to_string())?;
    let len = file.metadata().map_err(|e| e.to_string())?.len();
    let mut r = Reader {
        inner: BufReader::with_capacity(1 << 16, file),
        pos: 0,
        len,
        lazy_from,
    };
    Ok(Pickle {
        root: parse(&mut r)?,
        path: path.to_path_buf(),
    })
}

/// Decodes a pickle held in memory. Errors say what was found and at which byte.
pub fn load(bytes: &[u8]) -> Result<Value, String> {
    let mut r = Reader {
        inner: std::io::Cursor::new(bytes),
        pos: 0,
        len: bytes.len() as u64,
        lazy_from: u64::MAX,
    };
    parse(&mut r)
}

fn parse<R: Read + Seek>(r: &mut Reader<R>) -> Result<Value, String> {
    let mut stack: Vec<Value> = Vec::new();
    let mut marks: Vec<usize> = Vec::new();
    let mut memo: HashMap<u32, Value> = HashMap::new();
    loop {
        let at = r.pos;
        let op = r.u8()?;
        let pop = |stack: &mut Vec<Value>| {
            stack
                .pop()
                .ok_or(format!("byte {at}: the pickle's stack is empty"))
        };
        let since_mark =
            |stack: &mut Vec<Value>, marks: &mut Vec<usize>| -> Result<Vec<Value>, String> {
                let m = marks.pop().ok_or(format!("byte {at}: no mark"))?;
                if m > stack.len() {
                    return Err(format!("byte {at}: the stack fell below its mark"));
                }
                Ok(stack.split_off(m))
            };
        match op {
            0x80 => {
                let proto = r.u8()?;
                if !(2..=5).contains(&proto) {
                    return Err(format!("pickle protocol {proto}; Tipiano reads 2 to 5"));
                }
            }
            0x95 => {
                r.array::<8>()?;
            }
            b'.' => return pop(&mut stack),
            b'(' => marks.push(stack.len()),
            b'}' => stack.push(Value::Dict(Rc::new(RefCell::new(Vec::new())))),
            b']' => stack.push(Value::List(Rc::new(RefCell::new(Vec::new())))),
            b')' => stack.push(Value::Tuple(Vec::new())),
            b't' => {
                let items = since_mark(&mut stack, &mut marks)?;
                stack.push(Value::Tuple(items));
            }
            0x85..=0x87 => {
                let n = (op - 0x84) as usize;
                if stack.len() < n {
                    return Err(format!("byte {at}: tuple of {n} from a shorter stack"));
                }
                let items = stack.split_off(stack.len() - n);
                stack.push(Value::Tuple(items));
            }
            b'l' => {
                let items = since_mark(&mut stack, &mut marks)?;
                stack.push(Value::List(Rc::new(RefCell::new(items))));
            }
            b'd' => {
                let items = since_mark(&mut stack, &mut marks)?;
                stack.push(Value::Dict(Rc::new(RefCell::new(pairs(items, at)?))));
            }
            b'a' => {
                let v = pop(&mut stack)?;
                match stack.last() {
                    Some(Value::List(l)) => l.borrow_mut().push(v),
                    _ => return Err(format!("byte {at}: append to a non-list")),
                }
            }
            b'e' => {
                let items = since_mark(&mut stack, &mut marks)?;
                match stack.last() {
                    Some(Value::List(l)) => l.borrow_mut().extend(items),
                    _ => return Err(format!("byte {at}: append to a non-list")),
                }
            }
            b's' => {
                let v = pop(&mut stack)?;
                let k = pop(&mut stack)?;
                match stack.last() {
                    Some(Value::Dict(d)) => d.borrow_mut().push((k, v)),
                    _ => return Err(format!("byte {at}: setitem on a non-dict")),
                }
            }
            b'u' => {
                let items = since_mark(&mut stack, &mut marks)?;
                match stack.last() {
                    Some(Value::Dict(d)) => d.borrow_mut().extend(pairs(items, at)?),
                    _ => return Err(format!("byte {at}: setitems on a non-dict")),
                }
            }
            b'N' => stack.push(Value::None),
            0x88 => stack.push(Value::Bool(true)),
            0x89 => stack.push(Value::Bool(false)),
            b'J' => stack.push(Value::Int(i32::from_le_bytes(r.array()?) as i64)),
            b'K' => stack.push(Value::Int(r.u8()? as i64)),
            b'M' => stack.push(Value::Int(u16::from_le_bytes(r.array()?) as i64)),
            0x8a => {
                let n = r.u8()? as usize;
                if n > 8 {
                    return Err(format!("byte {at}: an integer wider than 64 bits"));
                }
                let b = r.take(n as u64)?;
                let mut full = if b.last().is_some_and(|x| x & 0x80 != 0) {
                    [0xFF; 8]
                } else {
                    [0; 8]
                };
                full[..n].copy_from_slice(&b);
                stack.push(Value::Int(i64::from_le_bytes(full)));
            }
            b'G' => stack.push(Value::Float(f64::from_be_bytes(r.array()?))),
            0x8c => {
                let n = u64::from(r.u8()?);
                stack.push(Value::Str(r.text(n)?));
            }
            b'X' => {
                let n = u64::from(u32::from_le_bytes(r.array()?));
                stack.push(r.text_or_stored(n)?);
            }
            0x8d => {
                let n = u64::from_le_bytes(r.array()?);
                stack.push(r.text_or_stored(n)?);
            }
            b'C' | b'U' => {
                let n = u64::from(r.u8()?);
                stack.push(r.bytes_or_stored(n)?);
            }
            b'B' | b'T' => {
                let n = u64::from(u32::from_le_bytes(r.array()?));
                stack.push(r.bytes_or_stored(n)?);
            }
            0x8e | 0x96 => {
                let n = u64::from_le_bytes(r.array()?);
                stack.push(r.bytes_or_stored(n)?);
            }
            b'c' => {
                let module = r.line()?;
                let name = r.line()?;
                stack.push(Value::Global(module, name));
            }
            0x93 => {
                let name = pop(&mut stack)?;
                let module = pop(&mut stack)?;
                match (module, name) {
                    (Value::Str(m), Value::Str(n)) => stack.push(Value::Global(m, n)),
                    _ => return Err(format!("byte {at}: a global named by non-strings")),
                }
            }
            b'R' | 0x81 => {
                let args = pop(&mut stack)?;
                let callable = pop(&mut stack)?;
                let (Value::Global(m, n), Value::Tuple(args)) = (callable, args) else {
                    return Err(format!(
                        "byte {at}: a call of something that is not a global"
                    ));
                };
                // Python 2 compatible pickles spell bytes as _codecs.encode(text, 'latin1').
                if (m.as_str(), n.as_str()) == ("_codecs", "encode") {
                    match args.as_slice() {
                        [Value::Str(text), ..] => stack.push(Value::Bytes(latin1_bytes(text, at)?)),
                        // Left in the file as text: decoded when read.
                        [
                            stored @ Value::Stored(Stored {
                                latin1_text: true, ..
                            }),
                            ..,
                        ] => stack.push(stored.clone()),
                        _ => return Err(format!("byte {at}: _codecs.encode of a non-string")),
                    }
                    continue;
                }
                stack.push(Value::Object(Rc::new(RefCell::new(Object {
                    class: (m, n),
                    args,
                    state: None,
                }))));
            }
            b'b' => {
                let state = pop(&mut stack)?;
                match stack.last() {
                    Some(Value::Object(o)) => o.borrow_mut().state = Some(state),
                    _ => return Err(format!("byte {at}: build on a non-object")),
                }
            }
            0x94 => {
                let v = stack
                    .last()
                    .ok_or(format!("byte {at}: memoize on an empty stack"))?
                    .clone();
                memo.insert(memo.len() as u32, v);
            }
            b'q' => {
                let i = r.u8()? as u32;
                memo.insert(
                    i,
                    stack
                        .last()
                        .ok_or(format!("byte {at}: put on an empty stack"))?
                        .clone(),
                );
            }
            b'r' => {
                let i = u32::from_le_bytes(r.array()?);
                memo.insert(
                    i,
                    stack
                        .last()
                        .ok_or(format!("byte {at}: put on an empty stack"))?
                        .clone(),
                );
            }
            b'h' => {
                let i = r.u8()? as u32;
                stack.push(
                    memo.get(&i)
                        .ok_or(format!("byte {at}: memo {i} was never stored"))?
                        .clone(),
                );
            }
            b'j' => {
                let i = u32::from_le_bytes(r.array()?);
                stack.push(
                    memo.get(&i)
                        .ok_or(format!("byte {at}: memo {i} was never stored"))?
                        .clone(),
                );
            }
            0x97 | 0x98 => {
                return Err(format!(
                    "byte {at}: an out-of-band buffer (pickle protocol 5 with buffer_callback)"
                ));
            }
            other => {
                return Err(format!(
                    "byte {at}: pickle opcode 0x{other:02x} is not one Tipiano reads"
                ));
            }
        }
    }
}

fn pairs(items: Vec<Value>, at: u64) -> Result<Vec<(Value, Value)>, String> {
    if !items.len().is_multiple_of(2) {
        return Err(format!("byte {at}: a dict with an odd number of items"));
    }
    let mut it = items.into_iter();
    let mut out = Vec::new();
    while let (Some(k), Some(v)) = (it.next(), it.next()) {
        out.push((k, v));
    }
    Ok(out)
}

/// A pickle being read, from memory or from a file.
struct Reader<R> {
    inner: R,
    /// Bytes read so far.
    pos: u64,
    /// Bytes in all.
    len: u64,
    /// Payloads this long or longer are left where they are.
    lazy_from: u64,
}

impl<R: Read + Seek> Reader<R> {
    /// The next `n` bytes; a length beyond the end is an error before anything is allocated.
    fn take(&mut self, n: u64) -> Result<Vec<u8>, String> {
        self.check(n)?;
        let mut out = vec![0u8; n as usize];
        self.inner
            .read_exact(&mut out)
            .map_err(|e| format!("byte {}: {e}", self.pos))?;
        self.pos += n;
        Ok(out)
    }

    fn check(&self, n: u64) -> Result<(), String> {
        match self.pos.checked_add(n) {
            Some(end) if end <= self.len => Ok(()),
            _ => Err(format!("the pickle ends early (byte {})", self.pos)),
        }
    }

    /// Steps over `n` bytes, returning where they lie.
    fn skip(&mut self, n: u64, latin1_text: bool) -> Result<Value, String> {
        self.check(n)?;
        let offset = self.pos;
        let step = i64::try_from(n).map_err(|_| "a payload too large".to_string())?;
        self.inner
            .seek(SeekFrom::Current(step))
            .map_err(|e| format!("byte {offset}: {e}"))?;
        self.pos += n;
        Ok(Value::Stored(Stored {
            offset,
            len: n,
            latin1_text,
        }))
    }

    fn bytes_or_stored(&mut self, n: u64) -> Result<Value, String> {
        if n >= self.lazy_from {
            self.skip(n, false)
        } else {
            Ok(Value::Bytes(self.take(n)?))
        }
    }

    fn text_or_stored(&mut self, n: u64) -> Result<Value, String> {
        if n >= self.lazy_from {
            self.skip(n, true)
        } else {
            Ok(Value::Str(self.text(n)?))
        }
    }

    fn u8(&mut self) -> Result<u8, String> {
        Ok(self.take(1)?[0])
    }

    fn array<const N: usize>(&mut self) -> Result<[u8; N], String> {
        Ok(self.take(N as u64)?.try_into().expect("took N bytes"))
    }

    fn text(&mut self, n: u64) -> Result<String, String> {
        let at = self.pos;
        String::from_utf8(self.take(n)?)
            .map_err(|_| format!("byte {at}: a string that is not UTF-8"))
    }

    /// A line ending in `\n` (the newline dropped), as the text opcodes of a global hold.
    fn line(&mut self) -> Result<String, String> {
        let at = self.pos;
        let mut line = Vec::new();
        loop {
            if self.pos >= self.len {
                return Err("the pickle ends inside a global name".into());
            }
            match self.u8()? {
                b'\n' => break,
                b => line.push(b),
            }
            if line.len() > 1024 {
                return Err(format!("byte {at}: a global name longer than 1024 bytes"));
            }
        }
        String::from_utf8(line).map_err(|_| format!("byte {at}: a string that is not UTF-8"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_is_read_as_a_stream_leaving_large_payloads_in_it() {
        // Piece 000 is pickled with protocol 2 (arrays as latin-1 text), 001 with protocol 4
        // (arrays as bytes); their joints and vertices are 1.4–50 kB, over a 1 kB threshold.
        for (piece, verts, frames) in [("000", "verts", 100), ("001", "vertices", 90)] {
            let path = Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../tests/fixtures/furelise/release/dataset")
                .join(piece)
                .join("motion.pkl");
            let eager = load(&std::fs::read(&path).unwrap()).unwrap();
            let lazy = open_lazy_from(&path, 1024).unwrap();
            let right = lazy.root.get("right").unwrap();
            let Some(Value::Object(vertices)) = right.get(verts) else {
                panic!("{piece}: {:?}", right.keys())
            };
            let state = vertices.borrow().state.clone();
            let stored = format!("{state:?}");
            assert!(
                stored.contains("Stored"),
                "{piece}: vertices were read: {stored}"
            );
            let joints = right.get("joints").unwrap();
            assert!(
                joints.ndarray().is_err(),
                "its data is in the file, not in memory"
            );
            let expected = eager.get("right").unwrap().get("joints").unwrap();
            let read = lazy.ndarray(&joints).unwrap();
            assert_eq!(read.shape, vec![frames, 21, 3]);
            assert_eq!(read, expected.ndarray().unwrap());
        }
    }

    #[test]
    fn fortran_order_becomes_c_order() {
        // A 2 × 3 array [[0, 1, 2], [3, 4, 5]] stored column by column.
        assert_eq!(
            fortran_to_c(&[0.0, 3.0, 1.0, 4.0, 2.0, 5.0], &[2, 3]),
            vec![0.0, 1.0, 2.0, 3.0, 4.0, 5.0]
        );
    }

    #[test]
    fn plain_values_and_refusals() {
        // pickle.dumps({'a': [1, 2.5, 'x'], 'b': (True, None)}, protocol=2)
        let bytes = b"\x80\x02}q\x00(X\x01\x00\x00\x00aq\x01]q\x02(K\x01G@\x04\x00\x00\x00\x00\x00\x00X\x01\x00\x00\x00xq\x03eX\x01\x00\x00\x00bq\x04\x88N\x86q\x05u.";
        let v = load(bytes).unwrap();
        assert_eq!(v.keys(), vec!["a", "b"]);
        let Some(Value::List(a)) = v.get("a") else {
            panic!("{v:?}")
        };
        assert!(
            matches!(a.borrow().as_slice(), [Value::Int(1), Value::Float(f), Value::Str(s)] if *f == 2.5 && s == "x")
        );
        assert!(
            matches!(v.get("b"), Some(Value::Tuple(t)) if matches!(t.as_slice(), [Value::Bool(true), Value::None]))
        );
        assert!(load(b"\x80\x01N.").unwrap_err().contains("protocol 1"));
        // Found by fuzzing (bench/fuzz_bench.sh): a SETITEM that pops values pushed before
        // the mark, so that the stack falls below it; a TUPLE then split it there and panicked.
        let e = load(b"\x80\x02}}(Nst.").unwrap_err();
        assert!(e.contains("below its mark"), "{e}");
        assert!(load(&bytes[..20]).unwrap_err().contains("ends early"));
        assert!(v.get("a").unwrap().ndarray().is_err());
    }
}
