//! Checked `.npy` IO for little-endian float32 arrays in C order (NumPy format 1.0 on write; 1.0, 2.0 and 3.0 on read).
//!
//! The bytes are written and read by `ndarray-npy`; this module parses and checks the header itself first (magic,
//! version, header length, dtype, order, shape, and the data length against the shape), because the crate's reader
//! allocates whatever a header declares: a corrupt or hostile header would otherwise be an out-of-memory abort,
//! not an error that names the file.

use std::path::Path;

use crate::io::{ArtifactError, write_atomic};

/// The six magic bytes every `.npy` file starts with.
pub const MAGIC: &[u8; 6] = b"\x93NUMPY";
/// The only dtype msnet stores.
pub const DESCR: &str = "<f4";
/// Headers longer than this are rejected before they are parsed (NumPy's own limit is 10 000 bytes).
pub const MAX_HEADER_LEN: usize = 10_000;
/// Arrays of more dimensions than this are rejected.
pub const MAX_DIMS: usize = 8;

/// A float32 array: its shape and its values in C order.
#[derive(Debug, Clone, PartialEq)]
pub struct NpyArray {
    pub shape: Vec<usize>,
    pub data: Vec<f32>,
}

/// Encode an array as `.npy` bytes (NumPy format 1.0, by `ndarray-npy`).
pub fn encode(shape: &[usize], data: &[f32]) -> Vec<u8> {
    use ndarray_npy::WriteNpyExt;
    let view = ndarray::ArrayView::from_shape(ndarray::IxDyn(shape), data)
        .expect("shape does not match the data length");
    let mut bytes = Vec::with_capacity(128 + data.len() * 4);
    view.write_npy(&mut bytes)
        .expect("writing float32 values into memory cannot fail");
    bytes
}

/// Write an array atomically.
pub fn write(path: &Path, shape: &[usize], data: &[f32]) -> Result<(), ArtifactError> {
    write_atomic(path, &encode(shape, data))
}

/// Read a float32 `.npy` file, checking the magic, the dtype, the order, the shape against `expected_shape` (when
/// given) and the data length against the shape, and that every value is finite.
pub fn read(path: &Path, expected_shape: Option<&[usize]>) -> Result<NpyArray, ArtifactError> {
    let bytes = std::fs::read(path).map_err(|source| ArtifactError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    decode(&bytes, expected_shape).map_err(|e| ArtifactError::invalid(path, e.to_string()))
}

/// Why bytes are not the float32 `.npy` array expected. The messages name the value found and the limit.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NpyError {
    #[error("not a .npy file (bad magic)")]
    BadMagic,
    #[error("unsupported .npy format version {0}")]
    Version(u8),
    #[error("header length {0} is larger than the file or than {MAX_HEADER_LEN} bytes")]
    HeaderLength(usize),
    #[error("header is not text")]
    HeaderNotText,
    #[error("header has no '{0}'")]
    MissingKey(&'static str),
    #[error("dtype {0}: expected '{DESCR}' (little-endian float32)")]
    Dtype(String),
    #[error("Fortran-order arrays are not supported")]
    FortranOrder,
    #[error("shape {0} is not a tuple")]
    ShapeNotTuple(String),
    #[error("shape {shape}: {entry} is not a size")]
    ShapeEntry { shape: String, entry: String },
    #[error("shape {0} has more than {MAX_DIMS} dimensions")]
    TooManyDimensions(String),
    #[error("shape {found:?}: expected {expected:?}")]
    ShapeMismatch {
        found: Vec<usize>,
        expected: Vec<usize>,
    },
    #[error("shape overflows")]
    ShapeOverflow,
    #[error(
        "shape {shape:?} needs {count} float32 values but the file holds {bytes} bytes of data"
    )]
    DataLength {
        shape: Vec<usize>,
        count: usize,
        bytes: usize,
    },
    #[error("value {value} at flat index {index} is not finite")]
    NotFinite { value: f32, index: usize },
    #[error("the .npy reader refused the file: {0}")]
    Reader(String),
}

/// Decode `.npy` bytes (see [`read`]).
pub fn decode(bytes: &[u8], expected_shape: Option<&[usize]>) -> Result<NpyArray, NpyError> {
    if bytes.len() < 10 || &bytes[..6] != MAGIC {
        return Err(NpyError::BadMagic);
    }
    let (header_len, header_start) = match bytes[6] {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 if bytes.len() >= 12 => (
            u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
            12,
        ),
        v => return Err(NpyError::Version(v)),
    };
    if header_len > MAX_HEADER_LEN || header_start + header_len > bytes.len() {
        return Err(NpyError::HeaderLength(header_len));
    }
    let header = std::str::from_utf8(&bytes[header_start..header_start + header_len])
        .map_err(|_| NpyError::HeaderNotText)?;
    let descr = dict_value(header, "descr").ok_or(NpyError::MissingKey("descr"))?;
    if descr.trim_matches('\'') != DESCR {
        return Err(NpyError::Dtype(descr.to_string()));
    }
    if dict_value(header, "fortran_order").ok_or(NpyError::MissingKey("fortran_order"))? != "False"
    {
        return Err(NpyError::FortranOrder);
    }
    let shape_text = dict_value(header, "shape").ok_or(NpyError::MissingKey("shape"))?;
    let shape = parse_shape(shape_text)?;
    if let Some(expected) = expected_shape
        && shape != expected
    {
        return Err(NpyError::ShapeMismatch {
            found: shape,
            expected: expected.to_vec(),
        });
    }
    let data_bytes = &bytes[header_start + header_len..];
    let count = shape
        .iter()
        .try_fold(1usize, |acc, &n| acc.checked_mul(n))
        .ok_or(NpyError::ShapeOverflow)?;
    if count.checked_mul(4) != Some(data_bytes.len()) {
        return Err(NpyError::DataLength {
            shape,
            count,
            bytes: data_bytes.len(),
        });
    }
    // Everything a header can claim is checked above, so `ndarray-npy` (which allocates what the header says)
    // only ever reads a file whose data is already known to be there.
    let data = read_checked(bytes)?;
    if let Some(i) = data.iter().position(|v| !v.is_finite()) {
        return Err(NpyError::NotFinite {
            value: data[i],
            index: i,
        });
    }
    Ok(NpyArray { shape, data })
}

/// The values of a `.npy` file whose header, dtype, order, shape and data length [`decode`] has checked, read by
/// `ndarray-npy` in C order.
fn read_checked(bytes: &[u8]) -> Result<Vec<f32>, NpyError> {
    use ndarray_npy::ReadNpyExt;
    let array =
        ndarray::ArrayD::<f32>::read_npy(bytes).map_err(|e| NpyError::Reader(e.to_string()))?;
    let (data, offset) = array.into_raw_vec_and_offset();
    match offset {
        Some(0) | None => Ok(data),
        Some(_) => Err(NpyError::Reader(
            "the array's data does not start at its first element".into(),
        )),
    }
}

/// The text of `'key': value` in a Python dict literal, up to the next top-level comma.
fn dict_value<'a>(header: &'a str, key: &str) -> Option<&'a str> {
    let start = header.find(&format!("'{key}':"))? + key.len() + 3;
    let rest = header[start..].trim_start();
    let mut depth = 0;
    for (i, ch) in rest.char_indices() {
        match ch {
            '(' => depth += 1,
            ')' => {
                depth -= 1;
                if depth == 0 {
                    return Some(&rest[..=i]);
                }
            }
            ',' | '}' if depth == 0 => return Some(rest[..i].trim()),
            _ => {}
        }
    }
    None
}

fn parse_shape(text: &str) -> Result<Vec<usize>, NpyError> {
    let inner = text
        .trim()
        .strip_prefix('(')
        .and_then(|t| t.strip_suffix(')'))
        .ok_or_else(|| NpyError::ShapeNotTuple(text.to_string()))?;
    let shape: Vec<usize> = inner
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| {
            s.parse::<usize>().map_err(|_| NpyError::ShapeEntry {
                shape: text.to_string(),
                entry: s.to_string(),
            })
        })
        .collect::<Result<_, _>>()?;
    if shape.len() > MAX_DIMS {
        return Err(NpyError::TooManyDimensions(text.to_string()));
    }
    Ok(shape)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip() {
        let data: Vec<f32> = (0..24).map(|i| i as f32 * 0.5).collect();
        let bytes = encode(&[2, 3, 4], &data);
        assert_eq!(
            bytes.len() % 64,
            (24 * 4) % 64,
            "data starts on a 64-byte boundary"
        );
        let back = decode(&bytes, Some(&[2, 3, 4])).unwrap();
        assert_eq!(back.data, data);
        assert_eq!(
            decode(&encode(&[5], &[1.0; 5]), None).unwrap().shape,
            vec![5]
        );
    }

    #[test]
    fn rejects_bad_files() {
        let good = encode(&[2, 2], &[1.0, 2.0, 3.0, 4.0]);
        assert!(
            decode(&good[..good.len() - 1], None)
                .unwrap_err()
                .to_string()
                .contains("needs 4 float32")
        );
        assert!(
            decode(&good, Some(&[4]))
                .unwrap_err()
                .to_string()
                .contains("expected [4]")
        );
        assert!(
            decode(b"\x93NUMPX\x01\x00\x00\x00", None)
                .unwrap_err()
                .to_string()
                .contains("magic")
        );
        let mut nan = good.clone();
        let n = nan.len();
        nan[n - 4..].copy_from_slice(&f32::NAN.to_le_bytes());
        assert!(
            decode(&nan, None)
                .unwrap_err()
                .to_string()
                .contains("not finite")
        );
        // Same-length edits of the header text keep the stored header length valid.
        let edit = |from: &str, to: &str| {
            assert_eq!(from.len(), to.len());
            let mut bytes = good.clone();
            let at = bytes
                .windows(from.len())
                .position(|w| w == from.as_bytes())
                .unwrap();
            bytes[at..at + from.len()].copy_from_slice(to.as_bytes());
            bytes
        };
        let huge = edit("(2, 2)}         ", "(99999999999999)");
        assert!(
            decode(&huge, None)
                .unwrap_err()
                .to_string()
                .contains("needs 99999999999999"),
            "a huge claimed shape is refused without allocating"
        );
        assert!(
            decode(&edit("<f4", "<f8"), None)
                .unwrap_err()
                .to_string()
                .contains("dtype")
        );
        assert!(
            decode(&edit("False", "True,"), None)
                .unwrap_err()
                .to_string()
                .contains("Fortran")
        );
    }
}
