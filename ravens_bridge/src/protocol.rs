//! The framed wire format between the bridge and `python -m ravens_sim worker` (documented in
//! `ravens_sim/worker.py`): `u32` little-endian header length, a UTF-8 JSON header, then the raw
//! little-endian payloads of the arrays the header's `"arrays"` list describes.

use serde::Deserialize;
use std::io::{self, Read, Write};

/// Largest header accepted (the info dict of the biggest scene is a few tens of kB).
const MAX_HEADER: u32 = 64 << 20;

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
    let mut arrays = Vec::with_capacity(specs.len());
    for spec in specs {
        let n: usize = spec.shape.iter().product::<usize>() * spec.dtype.size();
        let mut bytes = vec![0u8; n];
        input.read_exact(&mut bytes).map_err(ReadError::Io)?;
        arrays.push(Array { spec, bytes });
    }
    Ok(Frame { header, arrays })
}
