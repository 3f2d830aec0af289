//! Just enough of Python's pickle format to read FürElise's `motion.pkl` without Python: dicts,
//! lists, tuples, numbers, strings and bytes, and numpy arrays (both ways numpy pickles them:
//! `_reconstruct` + `__setstate__`, and protocol-5 `_frombuffer`). Protocols 2–5 are read;
//! anything else — another class, an out-of-band buffer — is a clear error, never a guess.
//! Nothing is ever executed: globals are only names.

use std::cell::RefCell;
use std::collections::HashMap;
use std::rc::Rc;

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

    /// A numpy float or integer array, if this is one.
    pub fn ndarray(&self) -> Result<NdArray, String> {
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
                decode_array(shape, dtype, *fortran, data)
            }
            ("numpy.core.numeric" | "numpy._core.numeric", "_frombuffer") => {
                let [data, dtype, shape, order] = o.args.as_slice() else {
                    return Err("unexpected _frombuffer arguments".into());
                };
                let fortran = matches!(order, Value::Str(s) if s == "F");
                decode_array(shape, dtype, fortran, data)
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
    let Value::Bytes(bytes) = data else {
        return Err("numpy data is not bytes".into());
    };
    let count: usize = shape.iter().product();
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

/// Decodes a pickle. Errors say what was found and at which byte.
pub fn load(bytes: &[u8]) -> Result<Value, String> {
    let mut r = Reader { bytes, pos: 0 };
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
                r.take(8)?;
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
                let b = r.take(n)?;
                if n > 8 {
                    return Err(format!("byte {at}: an integer wider than 64 bits"));
                }
                let mut full = if b.last().is_some_and(|x| x & 0x80 != 0) {
                    [0xFF; 8]
                } else {
                    [0; 8]
                };
                full[..n].copy_from_slice(b);
                stack.push(Value::Int(i64::from_le_bytes(full)));
            }
            b'G' => stack.push(Value::Float(f64::from_be_bytes(r.array()?))),
            0x8c => {
                let n = r.u8()? as usize;
                stack.push(Value::Str(r.text(n)?));
            }
            b'X' => {
                let n = u32::from_le_bytes(r.array()?) as usize;
                stack.push(Value::Str(r.text(n)?));
            }
            0x8d => {
                let n = u64::from_le_bytes(r.array()?) as usize;
                stack.push(Value::Str(r.text(n)?));
            }
            b'C' | b'U' => {
                let n = r.u8()? as usize;
                stack.push(Value::Bytes(r.take(n)?.to_vec()));
            }
            b'B' | b'T' => {
                let n = u32::from_le_bytes(r.array()?) as usize;
                stack.push(Value::Bytes(r.take(n)?.to_vec()));
            }
            0x8e | 0x96 => {
                let n = u64::from_le_bytes(r.array()?) as usize;
                stack.push(Value::Bytes(r.take(n)?.to_vec()));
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
                        [Value::Str(text), ..] => {
                            stack.push(Value::Bytes(text.chars().map(|c| c as u32 as u8).collect()))
                        }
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

fn pairs(items: Vec<Value>, at: usize) -> Result<Vec<(Value, Value)>, String> {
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

struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        let end = self
            .pos
            .checked_add(n)
            .filter(|&e| e <= self.bytes.len())
            .ok_or(format!("the pickle ends early (byte {})", self.pos))?;
        let out = &self.bytes[self.pos..end];
        self.pos = end;
        Ok(out)
    }
    fn u8(&mut self) -> Result<u8, String> {
        Ok(self.take(1)?[0])
    }
    fn array<const N: usize>(&mut self) -> Result<[u8; N], String> {
        Ok(self.take(N)?.try_into().expect("took N bytes"))
    }
    fn text(&mut self, n: usize) -> Result<String, String> {
        let at = self.pos;
        String::from_utf8(self.take(n)?.to_vec())
            .map_err(|_| format!("byte {at}: a string that is not UTF-8"))
    }
    fn line(&mut self) -> Result<String, String> {
        let rest = &self.bytes[self.pos..];
        let n = rest
            .iter()
            .position(|&b| b == b'\n')
            .ok_or("the pickle ends inside a global name")?;
        let s = self.text(n)?;
        self.pos += 1;
        Ok(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
        assert!(load(&bytes[..20]).unwrap_err().contains("ends early"));
        assert!(v.get("a").unwrap().ndarray().is_err());
    }
}
