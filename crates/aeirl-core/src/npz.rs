//! Reading and writing NumPy `.npy` arrays inside `.npz` archives (what `numpy.load` reads).
//!
//! Supports the dtypes datasets use: little-endian `f8`, `f4`, `i8`, `i4`, `u1`, `b1` and unicode
//! strings (`U`), C order.

use anyhow::{Context, Result, anyhow, bail, ensure};
use std::collections::BTreeMap;
use std::io::{Read, Seek, Write};
use std::path::Path;

/// An array's elements.
#[derive(Clone, Debug, PartialEq)]
pub enum Data {
    F64(Vec<f64>),
    F32(Vec<f32>),
    I64(Vec<i64>),
    I32(Vec<i32>),
    U8(Vec<u8>),
    Bool(Vec<bool>),
    Str(String),
}

/// A NumPy array: a shape and its elements in C order.
#[derive(Clone, Debug, PartialEq)]
pub struct Array {
    pub shape: Vec<usize>,
    pub data: Data,
}

impl Array {
    pub fn new(shape: Vec<usize>, data: Data) -> Self {
        Self { shape, data }
    }
    pub fn f64(shape: Vec<usize>, v: Vec<f64>) -> Self {
        Self::new(shape, Data::F64(v))
    }
    pub fn f32(shape: Vec<usize>, v: Vec<f32>) -> Self {
        Self::new(shape, Data::F32(v))
    }
    pub fn bool(shape: Vec<usize>, v: Vec<bool>) -> Self {
        Self::new(shape, Data::Bool(v))
    }
    pub fn scalar_i64(v: i64) -> Self {
        Self::new(vec![], Data::I64(vec![v]))
    }
    pub fn string(s: &str) -> Self {
        Self::new(vec![], Data::Str(s.to_string()))
    }

    pub fn dtype(&self) -> &'static str {
        match self.data {
            Data::F64(_) => "float64",
            Data::F32(_) => "float32",
            Data::I64(_) => "int64",
            Data::I32(_) => "int32",
            Data::U8(_) => "uint8",
            Data::Bool(_) => "bool",
            Data::Str(_) => "str",
        }
    }

    /// The elements as f64, from any numeric dtype.
    pub fn to_f64(&self) -> Result<Vec<f64>> {
        Ok(match &self.data {
            Data::F64(v) => v.clone(),
            Data::F32(v) => v.iter().map(|&x| x as f64).collect(),
            Data::I64(v) => v.iter().map(|&x| x as f64).collect(),
            Data::I32(v) => v.iter().map(|&x| x as f64).collect(),
            Data::U8(v) => v.iter().map(|&x| x as f64).collect(),
            Data::Bool(v) => v.iter().map(|&x| x as u8 as f64).collect(),
            Data::Str(_) => bail!("a string array is not numeric"),
        })
    }

    /// The elements as f32, from a floating dtype.
    pub fn to_f32(&self) -> Result<Vec<f32>> {
        Ok(match &self.data {
            Data::F32(v) => v.clone(),
            Data::F64(v) => v.iter().map(|&x| x as f32).collect(),
            _ => bail!("expected a float array, found {}", self.dtype()),
        })
    }

    /// The elements as booleans (from `bool` or any integer dtype, nonzero = true).
    pub fn to_bool(&self) -> Result<Vec<bool>> {
        Ok(match &self.data {
            Data::Bool(v) => v.clone(),
            Data::U8(v) => v.iter().map(|&x| x != 0).collect(),
            Data::I64(v) => v.iter().map(|&x| x != 0).collect(),
            Data::I32(v) => v.iter().map(|&x| x != 0).collect(),
            Data::F32(v) => v.iter().map(|&x| x != 0.0).collect(),
            Data::F64(v) => v.iter().map(|&x| x != 0.0).collect(),
            Data::Str(_) => bail!("a string array is not boolean"),
        })
    }

    pub fn as_str(&self) -> Option<&str> {
        match &self.data {
            Data::Str(s) => Some(s),
            _ => None,
        }
    }

    pub fn len(&self) -> usize {
        match &self.data {
            Data::F64(v) => v.len(),
            Data::F32(v) => v.len(),
            Data::I64(v) => v.len(),
            Data::I32(v) => v.len(),
            Data::U8(v) => v.len(),
            Data::Bool(v) => v.len(),
            Data::Str(_) => 1,
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn descr(&self) -> String {
        match &self.data {
            Data::F64(_) => "<f8".into(),
            Data::F32(_) => "<f4".into(),
            Data::I64(_) => "<i8".into(),
            Data::I32(_) => "<i4".into(),
            Data::U8(_) => "|u1".into(),
            Data::Bool(_) => "|b1".into(),
            Data::Str(s) => format!("<U{}", s.chars().count().max(1)),
        }
    }

    /// The `.npy` encoding (format version 1.0).
    pub fn to_npy(&self) -> Vec<u8> {
        let shape = match self.shape.len() {
            0 => "()".to_string(),
            1 => format!("({},)", self.shape[0]),
            _ => format!(
                "({})",
                self.shape
                    .iter()
                    .map(|d| d.to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        };
        let mut header = format!(
            "{{'descr': '{}', 'fortran_order': False, 'shape': {shape}, }}",
            self.descr()
        );
        // Pad so that the data starts on a 64-byte boundary; the header ends with a newline.
        let unpadded = 10 + header.len() + 1;
        header.push_str(&" ".repeat((64 - unpadded % 64) % 64));
        header.push('\n');
        let mut out = Vec::with_capacity(10 + header.len() + self.len() * 8);
        out.extend_from_slice(b"\x93NUMPY\x01\x00");
        out.extend_from_slice(&(header.len() as u16).to_le_bytes());
        out.extend_from_slice(header.as_bytes());
        match &self.data {
            Data::F64(v) => v
                .iter()
                .for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
            Data::F32(v) => v
                .iter()
                .for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
            Data::I64(v) => v
                .iter()
                .for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
            Data::I32(v) => v
                .iter()
                .for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
            Data::U8(v) => out.extend_from_slice(v),
            Data::Bool(v) => out.extend(v.iter().map(|&b| b as u8)),
            Data::Str(s) => {
                let n = s.chars().count().max(1);
                let mut chars: Vec<u32> = s.chars().map(|c| c as u32).collect();
                chars.resize(n, 0);
                chars
                    .iter()
                    .for_each(|c| out.extend_from_slice(&c.to_le_bytes()));
            }
        }
        out
    }

    /// Decodes a `.npy` file.
    pub fn from_npy(bytes: &[u8]) -> Result<Self> {
        ensure!(
            bytes.len() >= 10 && &bytes[..6] == b"\x93NUMPY",
            "not a .npy array"
        );
        let (header_len, start) = match bytes[6] {
            1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
            2 | 3 => {
                ensure!(bytes.len() >= 12, "truncated .npy header");
                (u32::from_le_bytes(bytes[8..12].try_into()?) as usize, 12)
            }
            v => bail!("unsupported .npy format version {v}"),
        };
        let end = start + header_len;
        ensure!(bytes.len() >= end, "truncated .npy header");
        let header = std::str::from_utf8(&bytes[start..end]).context(".npy header is not text")?;
        let descr = dict_value(header, "descr").ok_or_else(|| anyhow!("no descr in {header}"))?;
        let descr = descr.trim_matches(|c| c == '\'' || c == '"');
        let fortran = dict_value(header, "fortran_order").unwrap_or("False");
        ensure!(
            fortran.trim() == "False",
            "Fortran-ordered arrays are not supported"
        );
        let shape_text =
            dict_value(header, "shape").ok_or_else(|| anyhow!("no shape in {header}"))?;
        let shape: Vec<usize> = shape_text
            .trim_matches(|c| c == '(' || c == ')')
            .split(',')
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .map(|s| {
                s.parse::<usize>()
                    .with_context(|| format!("bad shape {shape_text}"))
            })
            .collect::<Result<_>>()?;
        let count: usize = shape.iter().product();
        let body = &bytes[end..];
        let take = |size: usize| -> Result<&[u8]> {
            let need = count
                .checked_mul(size)
                .ok_or_else(|| anyhow!("array too large"))?;
            ensure!(
                body.len() >= need,
                "array data truncated: {} bytes for shape {shape:?} of {descr}",
                body.len()
            );
            Ok(&body[..need])
        };
        macro_rules! numbers {
            ($t:ty, $n:expr) => {
                take($n)?
                    .chunks_exact($n)
                    .map(|c| <$t>::from_le_bytes(c.try_into().unwrap()))
                    .collect()
            };
        }
        let data = match descr {
            "<f8" | "=f8" => Data::F64(numbers!(f64, 8)),
            "<f4" | "=f4" => Data::F32(numbers!(f32, 4)),
            "<i8" | "=i8" => Data::I64(numbers!(i64, 8)),
            "<i4" | "=i4" => Data::I32(numbers!(i32, 4)),
            "|u1" | "<u1" => Data::U8(take(1)?.to_vec()),
            "|b1" | "<b1" => Data::Bool(take(1)?.iter().map(|&b| b != 0).collect()),
            d if d.starts_with("<U") => {
                ensure!(count == 1, "only scalar strings are supported");
                let n: usize = d[2..].parse().context("bad string dtype")?;
                let raw = take(4 * n)?;
                let s: String = raw
                    .chunks_exact(4)
                    .map(|c| u32::from_le_bytes(c.try_into().unwrap()))
                    .take_while(|&u| u != 0)
                    .map(|u| char::from_u32(u).unwrap_or('\u{fffd}'))
                    .collect();
                Data::Str(s)
            }
            d => bail!("unsupported dtype {d}"),
        };
        Ok(Self { shape, data })
    }
}

/// The raw text of `key`'s value in a NumPy header dict.
fn dict_value<'a>(header: &'a str, key: &str) -> Option<&'a str> {
    let at = header.find(&format!("'{key}'"))? + key.len() + 2;
    let rest = header[at..].trim_start().strip_prefix(':')?.trim_start();
    let end = if rest.starts_with('(') {
        rest.find(')')? + 1
    } else {
        rest.find(',').or_else(|| rest.find('}'))?
    };
    Some(&rest[..end])
}

/// Named arrays, kept in name order.
pub type Arrays = BTreeMap<String, Array>;

/// Writes `arrays` as a compressed `.npz` (like `numpy.savez_compressed`), atomically.
pub fn write_npz(path: &Path, arrays: &Arrays) -> Result<()> {
    let tmp = path.with_extension(format!("npz.tmp{}", std::process::id()));
    let result = (|| -> Result<()> {
        let file = std::fs::File::create(&tmp)
            .with_context(|| format!("cannot create {}", tmp.display()))?;
        write_npz_to(file, arrays)?;
        std::fs::rename(&tmp, path).with_context(|| format!("cannot write {}", path.display()))
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

pub fn write_npz_to<W: Write + Seek>(writer: W, arrays: &Arrays) -> Result<()> {
    let mut zip = zip::ZipWriter::new(writer);
    let options = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        .large_file(true);
    for (name, array) in arrays {
        zip.start_file(format!("{name}.npy"), options)?;
        zip.write_all(&array.to_npy())?;
    }
    zip.finish()?.flush()?;
    Ok(())
}

/// Reads every array of an `.npz` archive.
pub fn read_npz(path: &Path) -> Result<Arrays> {
    let file =
        std::fs::File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    read_npz_from(file)
        .with_context(|| format!("{} is not a readable .npz archive", path.display()))
}

pub fn read_npz_from<R: Read + Seek>(reader: R) -> Result<Arrays> {
    let mut zip = zip::ZipArchive::new(reader)?;
    let mut out = Arrays::new();
    for i in 0..zip.len() {
        let mut entry = zip.by_index(i)?;
        let name = entry.name().to_string();
        let Some(key) = name.strip_suffix(".npy") else {
            continue;
        };
        let mut bytes = Vec::with_capacity(entry.size() as usize);
        entry.read_to_end(&mut bytes)?;
        let array = Array::from_npy(&bytes).with_context(|| format!("array `{key}`"))?;
        out.insert(key.to_string(), array);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn npy_round_trip_every_dtype() {
        let arrays = [
            Array::f64(vec![2, 3], vec![1.0, -2.5, 3.0, f64::MAX, 0.0, 1e-300]),
            Array::f32(vec![3], vec![1.5, -0.0, 7.25]),
            Array::scalar_i64(-42),
            Array::new(vec![2], Data::I32(vec![7, -7])),
            Array::new(vec![4], Data::U8(b"json".to_vec())),
            Array::bool(vec![2, 1], vec![true, false]),
            Array::string("Hopper-v5 ✓"),
        ];
        for a in arrays {
            let bytes = a.to_npy();
            let header_end = 10 + u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
            assert_eq!(header_end % 64, 0, "data aligned to 64 bytes");
            assert_eq!(Array::from_npy(&bytes).unwrap(), a);
        }
    }

    #[test]
    fn npz_round_trip() {
        let mut arrays = Arrays::new();
        arrays.insert("infos/qpos".into(), Array::f64(vec![1, 2], vec![0.5, 1.5]));
        arrays.insert(
            "observations".into(),
            Array::f32(vec![2, 1], vec![1.0, 2.0]),
        );
        let mut buf = std::io::Cursor::new(Vec::new());
        write_npz_to(&mut buf, &arrays).unwrap();
        buf.set_position(0);
        assert_eq!(read_npz_from(buf).unwrap(), arrays);
    }

    #[test]
    fn truncated_data_is_an_error() {
        let bytes = Array::f64(vec![4], vec![1.0; 4]).to_npy();
        let err = Array::from_npy(&bytes[..bytes.len() - 8]).unwrap_err();
        assert!(err.to_string().contains("truncated"), "{err}");
    }
}
