//! The binary glTF container (glTF 2.0, section 4.4): a 12-byte header, the JSON chunk padded
//! with spaces and the binary chunk padded with zeros, each to 4 bytes.

const MAGIC: &[u8; 4] = b"glTF";
const VERSION: u32 = 2;
const JSON: &[u8; 4] = b"JSON";
const BIN: &[u8; 4] = b"BIN\0";

/// `json` and `bin` as one GLB file.
pub fn container(json: &[u8], bin: &[u8]) -> Vec<u8> {
    let padded = |n: usize| n.div_ceil(4) * 4;
    let (json_len, bin_len) = (padded(json.len()), padded(bin.len()));
    let total = 12 + 8 + json_len + 8 + bin_len;
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&VERSION.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json_len as u32).to_le_bytes());
    out.extend_from_slice(JSON);
    out.extend_from_slice(json);
    out.resize(20 + json_len, b' ');
    out.extend_from_slice(&(bin_len as u32).to_le_bytes());
    out.extend_from_slice(BIN);
    out.extend_from_slice(bin);
    out.resize(total, 0);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chunks_are_padded_to_four_bytes_and_the_length_is_the_file_s() {
        let glb = container(b"{\"a\":1}", &[1, 2, 3, 4, 5]);
        assert_eq!(&glb[0..4], b"glTF");
        assert_eq!(
            u32::from_le_bytes(glb[8..12].try_into().unwrap()) as usize,
            glb.len()
        );
        // JSON: 7 bytes padded with one space to 8.
        assert_eq!(u32::from_le_bytes(glb[12..16].try_into().unwrap()), 8);
        assert_eq!(&glb[20..28], b"{\"a\":1} ");
        // BIN: 5 bytes padded with zeros to 8.
        assert_eq!(u32::from_le_bytes(glb[28..32].try_into().unwrap()), 8);
        assert_eq!(&glb[32..36], b"BIN\0");
        assert_eq!(&glb[36..], &[1, 2, 3, 4, 5, 0, 0, 0]);
    }
}
