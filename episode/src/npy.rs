//! A minimal reader and writer of `.npy` arrays (format 1.0 written; 1.x–3.x read; C order,
//! little endian; the dtypes `|u1`, `<f4`, `<f8`, `<i8`), enough for the episode files.

const MAGIC: &[u8] = b"\x93NUMPY";

/// Element data of an array.
#[derive(Debug, Clone, PartialEq)]
pub enum Data {
    /// `|u1`: bytes.
    U1(Vec<u8>),
    /// `<f4`: little-endian `f32`.
    F4(Vec<f32>),
    /// `<f8`: little-endian `f64`.
    F8(Vec<f64>),
    /// `<i8`: little-endian `i64`.
    I8(Vec<i64>),
}

impl Data {
    fn descr(&self) -> &'static str {
        match self {
            Data::U1(_) => "|u1",
            Data::F4(_) => "<f4",
            Data::F8(_) => "<f8",
            Data::I8(_) => "<i8",
        }
    }
}

/// An n-dimensional array.
#[derive(Debug, Clone, PartialEq)]
pub struct Array {
    /// Shape, C order.
    pub shape: Vec<usize>,
    /// Elements.
    pub data: Data,
}

impl Array {
    /// An array of `shape` holding `data`.
    pub fn new(shape: Vec<usize>, data: Data) -> Self {
        Self { shape, data }
    }

    /// `self` if its shape is `shape`, else an error naming both.
    pub fn expect(self, shape: &[usize]) -> Result<Self, String> {
        if self.shape != shape {
            return Err(format!("shape {:?}, expected {shape:?}", self.shape));
        }
        Ok(self)
    }

    fn dtype_error(&self, want: &str) -> String {
        format!("dtype {}, expected {want}", self.data.descr())
    }

    /// The elements as bytes, or an error naming the dtype.
    pub fn into_u1(self) -> Result<Vec<u8>, String> {
        match self.data {
            Data::U1(v) => Ok(v),
            _ => Err(self.dtype_error("|u1")),
        }
    }

    /// The elements as `f32` values, or an error naming the dtype.
    pub fn into_f4(self) -> Result<Vec<f32>, String> {
        match self.data {
            Data::F4(v) => Ok(v),
            _ => Err(self.dtype_error("<f4")),
        }
    }

    /// The elements as `f64` values, or an error naming the dtype.
    pub fn into_f8(self) -> Result<Vec<f64>, String> {
        match self.data {
            Data::F8(v) => Ok(v),
            _ => Err(self.dtype_error("<f8")),
        }
    }
}

/// The `.npy` bytes of an array.
pub fn encode(array: &Array) -> Vec<u8> {
    let shape = match array.shape.len() {
        1 => format!("({},)", array.shape[0]),
        _ => {
            let dims: Vec<String> = array.shape.iter().map(usize::to_string).collect();
            format!("({})", dims.join(", "))
        }
    };
    let mut header = format!(
        "{{'descr': '{}', 'fortran_order': False, 'shape': {shape}, }}",
        array.data.descr()
    );
    // magic (6) + version (2) + length (2) + header + '\n' is a multiple of 64
    let unpadded = MAGIC.len() + 4 + header.len() + 1;
    header.push_str(&" ".repeat(unpadded.next_multiple_of(64) - unpadded));
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len() + data_len(&array.data));
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&[1, 0]);
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    match &array.data {
        Data::U1(v) => out.extend_from_slice(v),
        Data::F4(v) => v.iter().for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
        Data::F8(v) => v.iter().for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
        Data::I8(v) => v.iter().for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
    }
    out
}

fn data_len(data: &Data) -> usize {
    match data {
        Data::U1(v) => v.len(),
        Data::F4(v) => v.len() * 4,
        Data::F8(v) => v.len() * 8,
        Data::I8(v) => v.len() * 8,
    }
}

/// The value following `'key':` in a header dictionary.
fn field<'a>(header: &'a str, key: &str) -> Result<&'a str, String> {
    let pattern = format!("'{key}':");
    let start = header.find(&pattern).ok_or_else(|| format!("header lacks '{key}'"))?;
    Ok(header[start + pattern.len()..].trim_start())
}

/// Parses `.npy` bytes (format 1.x, 2.x or 3.x; C order; the four dtypes above).
pub fn decode(bytes: &[u8]) -> Result<Array, String> {
    if bytes.len() < 10 || &bytes[..6] != MAGIC {
        return Err("not an npy array (bad magic)".into());
    }
    let (header_len, offset): (usize, usize) = match bytes[6] {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 if bytes.len() >= 12 => {
            (u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize, 12)
        }
        v => return Err(format!("unsupported npy version {v}")),
    };
    let end =
        offset.checked_add(header_len).filter(|&e| e <= bytes.len()).ok_or("truncated header")?;
    let header = std::str::from_utf8(&bytes[offset..end]).map_err(|_| "header not UTF-8")?;

    let descr = field(header, "descr")?;
    let descr = descr
        .strip_prefix('\'')
        .and_then(|d| d.get(..3))
        .ok_or_else(|| format!("malformed descr in {header:?}"))?;
    let fortran = field(header, "fortran_order")?;
    if !fortran.starts_with("False") {
        return Err("Fortran-order arrays are not supported".into());
    }
    let shape = field(header, "shape")?;
    let shape = shape
        .strip_prefix('(')
        .and_then(|s| s.split_once(')'))
        .map(|(inner, _)| inner)
        .ok_or_else(|| format!("malformed shape in {header:?}"))?;
    let shape = shape
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| s.parse::<usize>().map_err(|_| format!("bad dimension {s:?}")))
        .collect::<Result<Vec<_>, _>>()?;

    let count = shape.iter().try_fold(1usize, |a, &d| a.checked_mul(d)).ok_or("shape overflows")?;
    let item = match descr {
        "|u1" | "<u1" => 1,
        "<f4" => 4,
        "<f8" | "<i8" => 8,
        other => return Err(format!("unsupported dtype {other:?}")),
    };
    let body = &bytes[end..];
    let want = count.checked_mul(item).ok_or("shape overflows")?;
    if body.len() != want {
        return Err(format!(
            "{} data bytes for shape {shape:?} of {descr}, expected {want}",
            body.len()
        ));
    }
    let data = match descr {
        "<f4" => Data::F4(
            body.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().unwrap())).collect(),
        ),
        "<f8" => Data::F8(
            body.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap())).collect(),
        ),
        "<i8" => Data::I8(
            body.chunks_exact(8).map(|c| i64::from_le_bytes(c.try_into().unwrap())).collect(),
        ),
        _ => Data::U1(body.to_vec()),
    };
    Ok(Array { shape, data })
}
