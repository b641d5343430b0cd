//! The framed wire format between the bridge and `python -m ravens_sim worker` (documented in
//! `ravens_sim/worker.py`): `u32` little-endian header length, a UTF-8 JSON header, then the raw
//! little-endian payloads of the arrays the header's `"arrays"` list describes.

use serde::Deserialize;
use std::io::{self, Read, Write};

/// Largest header accepted (the info dict of the biggest scene is a few tens of kB).
const MAX_HEADER: u32 = 64 << 20;
/// Upper bound on one frame's arrays together (a real step frame holds three 480×640 colour and
/// depth images, about 6 MB; raw-image frames a few times that): a header asking for more is
/// refused before anything is allocated.
const MAX_PAYLOAD: usize = 512 << 20;

/// Element type of an array payload.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Dtype {
    /// `uint8`.
    U8,
    /// Little-endian `float32`.
    F32,
    /// Little-endian `float64`.
    F64,
}

impl Dtype {
    /// Bytes per element.
    pub fn size(self) -> usize {
        match self {
            Dtype::U8 => 1,
            Dtype::F32 => 4,
            Dtype::F64 => 8,
        }
    }
}

/// One payload's description in a header.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
pub struct ArraySpec {
    /// Name (`color`, `depth`).
    pub name: String,
    /// Element type.
    pub dtype: Dtype,
    /// Shape, C order.
    pub shape: Vec<usize>,
}

/// A received array.
#[derive(Debug, Clone, PartialEq)]
pub struct Array {
    /// Its description.
    pub spec: ArraySpec,
    /// Raw little-endian bytes.
    pub bytes: Vec<u8>,
}

impl Array {
    /// The payload as `f32` values; `None` if it is not `f32`.
    pub fn to_f32(&self) -> Option<Vec<f32>> {
        (self.spec.dtype == Dtype::F32).then(|| {
            self.bytes
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .collect()
        })
    }
}

/// A received frame: the JSON header and its arrays.
#[derive(Debug, Clone)]
pub struct Frame {
    /// The header without its `"arrays"` entry.
    pub header: serde_json::Map<String, serde_json::Value>,
    /// The arrays, in order.
    pub arrays: Vec<Array>,
}

impl Frame {
    /// Removes and returns the array called `name`.
    pub fn take_array(&mut self, name: &str) -> Option<Array> {
        let index = self.arrays.iter().position(|a| a.spec.name == name)?;
        Some(self.arrays.swap_remove(index))
    }
}

/// Writes a request frame (requests carry no arrays).
pub fn write_request(out: &mut impl Write, header: &serde_json::Value) -> io::Result<()> {
    let body = serde_json::to_vec(header).map_err(io::Error::other)?;
    let len = u32::try_from(body.len()).map_err(io::Error::other)?;
    out.write_all(&len.to_le_bytes())?;
    out.write_all(&body)?;
    out.flush()
}

/// What went wrong reading a frame.
#[derive(Debug)]
pub enum ReadError {
    /// The stream ended or failed: the peer is gone.
    Io(io::Error),
    /// The bytes do not form a valid frame.
    Malformed(String),
}

/// Reads one reply frame with its arrays.
pub fn read_frame(input: &mut impl Read) -> Result<Frame, ReadError> {
    let mut len = [0u8; 4];
    input.read_exact(&mut len).map_err(ReadError::Io)?;
    let len = u32::from_le_bytes(len);
    if len > MAX_HEADER {
        return Err(ReadError::Malformed(format!("header of {len} bytes")));
    }
    let mut body = vec![0u8; len as usize];
    input.read_exact(&mut body).map_err(ReadError::Io)?;
    let value: serde_json::Value = serde_json::from_slice(&body)
        .map_err(|e| ReadError::Malformed(format!("header is not JSON: {e}")))?;
    let serde_json::Value::Object(mut header) = value else {
        return Err(ReadError::Malformed("header is not a JSON object".into()));
    };
    let specs: Vec<ArraySpec> = match header.remove("arrays") {
        Some(v) => serde_json::from_value(v)
            .map_err(|e| ReadError::Malformed(format!("bad \"arrays\" list: {e}")))?,
        None => Vec::new(),
    };
    let mut sizes = Vec::with_capacity(specs.len());
    let mut total = 0usize;
    for spec in &specs {
        let n = spec
            .shape
            .iter()
            .try_fold(spec.dtype.size(), |acc, &d| acc.checked_mul(d))
            .filter(|n| *n <= MAX_PAYLOAD)
            .ok_or_else(|| {
                ReadError::Malformed(format!(
                    "array {:?} of shape {:?} is too large",
                    spec.name, spec.shape
                ))
            })?;
        total = total.saturating_add(n);
        if total > MAX_PAYLOAD {
            return Err(ReadError::Malformed(format!(
                "the frame's arrays need more than {MAX_PAYLOAD} bytes"
            )));
        }
        sizes.push(n);
    }
    let mut arrays = Vec::with_capacity(specs.len());
    for (spec, n) in specs.into_iter().zip(sizes) {
        let mut bytes = vec![0u8; n];
        input.read_exact(&mut bytes).map_err(ReadError::Io)?;
        arrays.push(Array { spec, bytes });
    }
    Ok(Frame { header, arrays })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(header: &[u8], payload: &[u8]) -> Vec<u8> {
        let mut out = (header.len() as u32).to_le_bytes().to_vec();
        out.extend_from_slice(header);
        out.extend_from_slice(payload);
        out
    }

    fn malformed(bytes: &[u8]) -> String {
        match read_frame(&mut &bytes[..]) {
            Err(ReadError::Malformed(m)) => m,
            other => panic!("expected a malformed-frame error, got {other:?}"),
        }
    }

    #[test]
    fn a_length_prefix_far_above_any_real_header_is_refused_before_reading_it() {
        let m = malformed(&u32::MAX.to_le_bytes());
        assert!(m.contains("header of 4294967295 bytes"), "{m}");
    }

    #[test]
    fn a_header_that_is_not_a_json_object_is_refused() {
        assert!(malformed(&frame(b"{not json", b"")).contains("not JSON"));
        assert!(malformed(&frame(b"[1, 2]", b"")).contains("not a JSON object"));
        let m = malformed(&frame(br#"{"ok": true, "arrays": [{"name": "x"}]}"#, b""));
        assert!(m.contains("bad \"arrays\" list"), "{m}");
    }

    #[test]
    fn arrays_larger_than_any_frame_are_refused_before_allocation() {
        // 2^62 elements of 8 bytes overflow usize; 2^40 bytes exceed the bound.
        let huge = br#"{"ok": true, "arrays": [{"name": "d", "dtype": "f64", "shape": [4611686018427387904, 4]}]}"#;
        assert!(malformed(&frame(huge, b"")).contains("too large"));
        let big = br#"{"ok": true, "arrays": [{"name": "c", "dtype": "u8", "shape": [1048576, 1048576]}]}"#;
        assert!(malformed(&frame(big, b"")).contains("too large"));
        let many = br#"{"ok": true, "arrays": [{"name": "a", "dtype": "u8", "shape": [400000000]}, {"name": "b", "dtype": "u8", "shape": [400000000]}]}"#;
        assert!(malformed(&frame(many, b"")).contains("more than"));
    }

    #[test]
    fn a_payload_shorter_than_its_header_says_is_an_io_error_not_a_short_array() {
        let header = br#"{"ok": true, "arrays": [{"name": "c", "dtype": "u8", "shape": [2, 3]}]}"#;
        match read_frame(&mut &frame(header, &[1, 2, 3])[..]) {
            Err(ReadError::Io(e)) => assert_eq!(e.kind(), io::ErrorKind::UnexpectedEof),
            other => panic!("expected end of input, got {other:?}"),
        }
        let ok = read_frame(&mut &frame(header, &[1, 2, 3, 4, 5, 6])[..]).unwrap();
        assert_eq!(ok.arrays[0].bytes, [1, 2, 3, 4, 5, 6]);
    }
}
