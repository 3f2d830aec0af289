//! The names of an ONNX graph's inputs and outputs, read from the file's protobuf before ort
//! sees it: ort-tract 0.5 makes a C string of each with `unwrap`, so a name holding a NUL byte
//! aborts the process ([`crate::preflight`]). Only what that needs is read —
//! `ModelProto.graph` (field 7) → `GraphProto.input` (11) and `.output` (12) →
//! `ValueInfoProto.name` (1) — in protobuf's wire format; bytes that do not walk as protobuf
//! are left to ort, which refuses them with its own message.

/// The first graph input or output name holding a NUL byte, as `("input" | "output", name)`;
/// `None` when there is none, or when the bytes are not a protobuf message this can walk.
///
/// The walk keeps nothing but the field it stands on, so it costs no memory whatever the file
/// holds (a file padded with 1.5 GB of zeros once made a list of 3.2 GB here), and a field
/// numbered 0, which protobuf never writes (a run of zero bytes), ends it at once.
pub fn name_with_nul(model: &[u8]) -> Option<(&'static str, String)> {
    for field in Fields(model) {
        let (7, Some(graph)) = field? else {
            continue;
        };
        for field in Fields(graph) {
            let (number, value_info) = field?;
            let kind = match number {
                11 => "input",
                12 => "output",
                _ => continue,
            };
            for field in Fields(value_info?) {
                if let (1, Some(name)) = field?
                    && name.contains(&0)
                {
                    return Some((
                        kind,
                        String::from_utf8_lossy(name).escape_debug().to_string(),
                    ));
                }
            }
        }
    }
    None
}

/// One field of a protobuf message: its number, and its bytes where it is length-delimited
/// (wire type 2), `None` for a scalar.
type Field<'a> = (u64, Option<&'a [u8]>);

/// The fields of one protobuf message in order; an item `None` (and then nothing more) for
/// bytes that are not a message (a truncated value, a group, an unknown wire type, field 0).
struct Fields<'a>(&'a [u8]);

impl<'a> Iterator for Fields<'a> {
    type Item = Option<Field<'a>>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.0.is_empty() {
            return None;
        }
        let field = field(&mut self.0);
        if field.is_none() {
            self.0 = &[];
        }
        Some(field)
    }
}

/// The field at the front of `bytes`, which it then leaves behind.
fn field<'a>(bytes: &mut &'a [u8]) -> Option<Field<'a>> {
    let key = varint(bytes)?;
    if key >> 3 == 0 {
        return None;
    }
    let value = match key & 7 {
        0 => {
            varint(bytes)?;
            None
        }
        1 => {
            *bytes = bytes.get(8..)?;
            None
        }
        2 => {
            let len = usize::try_from(varint(bytes)?).ok()?;
            let (value, rest) = (bytes.get(..len)?, bytes.get(len..)?);
            *bytes = rest;
            Some(value)
        }
        5 => {
            *bytes = bytes.get(4..)?;
            None
        }
        _ => return None,
    };
    Some((key >> 3, value))
}

/// A base-128 varint off the front of `bytes` (at most 10 bytes).
fn varint(bytes: &mut &[u8]) -> Option<u64> {
    let mut value = 0u64;
    for i in 0..10 {
        let byte = *bytes.get(i)?;
        value |= u64::from(byte & 0x7f) << (7 * i);
        if byte & 0x80 == 0 {
            *bytes = &bytes[i + 1..];
            return Some(value);
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A length-delimited field: key, length, bytes.
    fn field(number: u8, bytes: &[u8]) -> Vec<u8> {
        let mut out = vec![number << 3 | 2, bytes.len() as u8];
        out.extend_from_slice(bytes);
        out
    }

    fn model(inputs: &[&[u8]], outputs: &[&[u8]]) -> Vec<u8> {
        let mut graph = field(2, b"main"); // GraphProto.name
        for name in inputs {
            graph.extend(field(11, &field(1, name)));
        }
        for name in outputs {
            graph.extend(field(12, &field(1, name)));
        }
        // ir_version (field 1, varint 8) before the graph, as exporters write it.
        let mut model = vec![1 << 3, 8];
        model.extend(field(7, &graph));
        model
    }

    #[test]
    fn a_nul_in_an_input_or_output_name_is_found() {
        assert_eq!(
            name_with_nul(&model(&[b"tips", b"fingering"], &[b"residual"])),
            None
        );
        assert_eq!(
            name_with_nul(&model(&[b"tips", b"fin\0gering"], &[b"residual"])),
            Some(("input", "fin\\0gering".to_string()))
        );
        assert_eq!(
            name_with_nul(&model(&[b"tips"], &[b"resi\0dual"])),
            Some(("output", "resi\\0dual".to_string()))
        );
    }

    #[test]
    fn bytes_that_are_not_protobuf_are_left_to_ort() {
        let good = model(&[b"ti\0ps"], &[]);
        // Cut short anywhere, it holds no whole graph: no verdict, and no panic.
        for cut in 0..good.len() - 1 {
            assert_eq!(name_with_nul(&good[..cut]), None, "cut at {cut}");
        }
        assert_eq!(name_with_nul(&[0x0b, 0x00]), None); // a group: not ONNX
        assert_eq!(name_with_nul(&[0xff; 12]), None); // a varint over 10 bytes
    }

    #[test]
    fn a_model_padded_with_zeros_is_walked_in_no_memory() {
        // 1.5 GB of trailing zeros once took 3.2 GB here; 64 MB of them must now end the
        // walk at its first zero byte (field 0), found or not.
        let mut padded = model(&[b"ti\0ps"], &[]);
        padded.resize(padded.len() + (64 << 20), 0);
        assert_eq!(
            name_with_nul(&padded),
            Some(("input", "ti\\0ps".to_string()))
        );
        let mut clean = model(&[b"tips"], &[]);
        clean.resize(clean.len() + (64 << 20), 0);
        assert_eq!(name_with_nul(&clean), None);
    }
}
