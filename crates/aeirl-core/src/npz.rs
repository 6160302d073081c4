//! Reading and writing NumPy `.npy` arrays inside `.npz` archives (what `numpy.load` reads).
//!
//! The `.npy` codec is the `npyz` crate's; the archive is a zip (deflated on write, as
//! `numpy.savez_compressed`; stored or deflated on read). Elements are kept as the dtypes datasets use
//! (`f8`, `f4`, `i8`, `i4`, `u1`, `b1`, scalar unicode strings); narrower integers are widened.

use crate::read_budget::ReadBudget;
use anyhow::{Context, Result, anyhow, bail, ensure};
use std::collections::BTreeMap;
use std::io::{Read, Seek, Write};
use std::path::Path;

/// An array's elements.
#[derive(Clone, Debug, PartialEq)]
pub enum Data {
    /// `float64` (`f8`).
    F64(Vec<f64>),
    /// `float32` (`f4`).
    F32(Vec<f32>),
    /// `int64` (`i8`; `uint32` is read into it).
    I64(Vec<i64>),
    /// `int32` (`i4`; `int16`, `int8` and `uint16` are read into it).
    I32(Vec<i32>),
    /// `uint8` (`u1`).
    U8(Vec<u8>),
    /// `bool` (`b1`).
    Bool(Vec<bool>),
    /// A scalar unicode string (`<U{n}`).
    Str(String),
}

/// A NumPy array: a shape and its elements in C order.
#[derive(Clone, Debug, PartialEq)]
pub struct Array {
    /// The dimensions (empty for a scalar).
    pub shape: Vec<usize>,
    /// The elements, in C order.
    pub data: Data,
}

impl Array {
    /// An array of `shape` holding `data` (not checked against each other).
    pub fn new(shape: Vec<usize>, data: Data) -> Self {
        Self { shape, data }
    }
    /// A float64 array of `shape`.
    pub fn f64(shape: Vec<usize>, v: Vec<f64>) -> Self {
        Self::new(shape, Data::F64(v))
    }
    /// A float32 array of `shape`.
    pub fn f32(shape: Vec<usize>, v: Vec<f32>) -> Self {
        Self::new(shape, Data::F32(v))
    }
    /// A boolean array of `shape`.
    pub fn bool(shape: Vec<usize>, v: Vec<bool>) -> Self {
        Self::new(shape, Data::Bool(v))
    }
    /// A scalar (shape `()`) int64.
    pub fn scalar_i64(v: i64) -> Self {
        Self::new(vec![], Data::I64(vec![v]))
    }
    /// A scalar (shape `()`) string.
    pub fn string(s: &str) -> Self {
        Self::new(vec![], Data::Str(s.to_string()))
    }

    /// numpy's name of the element type, e.g. `float64` (`str` for a string).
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

    /// The elements as f32, from a numeric dtype (a float64 beyond float32's range becomes infinite).
    pub fn to_f32(&self) -> Result<Vec<f32>> {
        Ok(match &self.data {
            Data::F32(v) => v.clone(),
            Data::F64(v) => v.iter().map(|&x| x as f32).collect(),
            Data::I64(v) => v.iter().map(|&x| x as f32).collect(),
            Data::I32(v) => v.iter().map(|&x| x as f32).collect(),
            Data::U8(v) => v.iter().map(|&x| x as f32).collect(),
            _ => bail!("expected a numeric array, found {}", self.dtype()),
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

    /// The string of a string array (`None` for any other dtype).
    pub fn as_str(&self) -> Option<&str> {
        match &self.data {
            Data::Str(s) => Some(s),
            _ => None,
        }
    }

    /// The number of elements (1 for a string).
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

    /// Whether it has no elements.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The `.npy` encoding, written by `npyz` (C order, little-endian as numpy writes it).
    pub fn to_npy(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(128 + self.len() * 8);
        let shape: Vec<u64> = self.shape.iter().map(|&d| d as u64).collect();
        let written = match &self.data {
            Data::F64(v) => write_npy(&mut out, &shape, v),
            Data::F32(v) => write_npy(&mut out, &shape, v),
            Data::I64(v) => write_npy(&mut out, &shape, v),
            Data::I32(v) => write_npy(&mut out, &shape, v),
            Data::U8(v) => write_npy(&mut out, &shape, v),
            Data::Bool(v) => write_npy(&mut out, &shape, v),
            Data::Str(s) => write_string(&mut out, s),
        };
        // Writing into memory fails only on a dtype/shape mismatch, which the types rule out.
        written.expect("an in-memory .npy write cannot fail");
        out
    }

    /// Decodes a `.npy` file of any numeric, boolean or scalar-string dtype, either byte order,
    /// C or Fortran order (read through `npyz`; the elements come back in C order).
    pub fn from_npy(bytes: &[u8]) -> Result<Self> {
        // The declared shape's size is checked before the header reaches `npyz`, whose own
        // arithmetic on it assumes it does not overflow.
        let header = header_shape(bytes).transpose()?;
        if let Some((_, shape)) = &header {
            ReadBudget::elements("array", shape)?;
        }
        let file = npyz::NpyFile::new(bytes).context("not a readable .npy array")?;
        let declared = file.shape().to_vec();
        let descr_text = file.dtype().descr();
        let item = match file.dtype() {
            npyz::DType::Plain(ty) => match ty.type_char() {
                npyz::TypeChar::UnicodeStr => ty.size_field() * 4,
                _ => ty.size_field(),
            },
            _ => 1,
        };
        // The data's size, as the header declares it, must fit in the bytes there are before any
        // buffer is made for it (a shape can claim more elements than memory holds).
        let n = ReadBudget::elements("array", &declared)?;
        let need = n
            .checked_mul(item.max(1))
            .with_context(|| format!("shape {declared:?} of {descr_text} overflows"))?;
        let data_bytes = bytes.len() - header.map_or(0, |(len, _)| len.min(bytes.len()));
        ensure!(
            need <= data_bytes as u64,
            "shape {declared:?} of {descr_text} needs {need} bytes but the array holds {data_bytes}"
        );
        ensure!(
            usize::try_from(n).is_ok(),
            "shape {declared:?} is too large for this machine"
        );
        let shape: Vec<usize> = declared.iter().map(|&d| d as usize).collect();
        let fortran = file.order() == npyz::Order::Fortran;
        let npyz::DType::Plain(ty) = file.dtype() else {
            bail!(
                "structured arrays are not supported (dtype {})",
                file.dtype().descr()
            );
        };
        let descr = ty.to_string();
        let truncated = |e: std::io::Error| {
            anyhow!("array data truncated or unreadable for shape {shape:?} of {descr}: {e}")
        };
        use npyz::TypeChar as T;
        let data = match (ty.type_char(), ty.size_field()) {
            (T::Float, 8) => Data::F64(file.into_vec().map_err(truncated)?),
            (T::Float, 4) => Data::F32(file.into_vec().map_err(truncated)?),
            (T::Int, 8) => Data::I64(file.into_vec().map_err(truncated)?),
            (T::Int, 4) => Data::I32(file.into_vec().map_err(truncated)?),
            (T::Int, 2) => Data::I32(widen::<i16, _>(file.into_vec().map_err(truncated)?)),
            (T::Int, 1) => Data::I32(widen::<i8, _>(file.into_vec().map_err(truncated)?)),
            (T::Uint, 1) => Data::U8(file.into_vec().map_err(truncated)?),
            (T::Uint, 2) => Data::I32(widen::<u16, _>(file.into_vec().map_err(truncated)?)),
            (T::Uint, 4) => Data::I64(widen::<u32, _>(file.into_vec().map_err(truncated)?)),
            (T::Bool, _) => Data::Bool(file.into_vec().map_err(truncated)?),
            (T::UnicodeStr, _) => {
                ensure!(
                    shape.iter().product::<usize>() == 1,
                    "only scalar strings are supported"
                );
                let mut strings: Vec<String> = file.into_vec().map_err(truncated)?;
                Data::Str(strings.pop().unwrap_or_default())
            }
            _ => bail!("unsupported dtype {descr}"),
        };
        let data = if fortran && shape.len() > 1 {
            data.fortran_to_c(&shape)
        } else {
            data
        };
        Ok(Self { shape, data })
    }
}

impl Data {
    /// The same elements reordered from Fortran (first index fastest) to C order.
    fn fortran_to_c(self, shape: &[usize]) -> Self {
        fn reorder<T: Clone>(v: Vec<T>, shape: &[usize]) -> Vec<T> {
            let mut index = vec![0usize; shape.len()];
            let mut out = Vec::with_capacity(v.len());
            for _ in 0..v.len() {
                let (mut at, mut stride) = (0, 1);
                for (i, n) in index.iter().zip(shape) {
                    at += i * stride;
                    stride *= n;
                }
                out.push(v[at].clone());
                // Advance the C-order index: the last axis fastest.
                for (i, n) in index.iter_mut().zip(shape).rev() {
                    *i += 1;
                    if *i < *n {
                        break;
                    }
                    *i = 0;
                }
            }
            out
        }
        match self {
            Data::F64(v) => Data::F64(reorder(v, shape)),
            Data::F32(v) => Data::F32(reorder(v, shape)),
            Data::I64(v) => Data::I64(reorder(v, shape)),
            Data::I32(v) => Data::I32(reorder(v, shape)),
            Data::U8(v) => Data::U8(reorder(v, shape)),
            Data::Bool(v) => Data::Bool(reorder(v, shape)),
            Data::Str(s) => Data::Str(s),
        }
    }
}

/// The length of an `.npy` header and the shape it declares (`'shape': (a, b)`), if the header is
/// readable enough to find it; an error if a dimension is not a number that fits in 64 bits.
fn header_shape(bytes: &[u8]) -> Option<Result<(usize, Vec<u64>)>> {
    let (start, len) = match bytes.get(6)? {
        1 => (
            10,
            u16::from_le_bytes([*bytes.get(8)?, *bytes.get(9)?]) as usize,
        ),
        _ => (
            12,
            u32::from_le_bytes(bytes.get(8..12)?.try_into().ok()?) as usize,
        ),
    };
    if start + len > bytes.len() {
        return Some(Err(anyhow!(
            "the header claims {len} bytes but the array holds {}",
            bytes.len()
        )));
    }
    let header = String::from_utf8_lossy(&bytes[start..start + len]);
    let key = header
        .find("'shape'")
        .or_else(|| header.find("\"shape\""))?;
    let after = &header[key + 7..];
    let tuple = &after[after.find('(')? + 1..];
    let tuple = &tuple[..tuple.find(')')?];
    Some(
        tuple
            .split(',')
            .map(str::trim)
            .filter(|d| !d.is_empty())
            .map(|d| {
                d.trim_end_matches('L')
                    .parse::<u64>()
                    .map_err(|_| anyhow!("the header declares a dimension `{d}`, not a size"))
            })
            .collect::<Result<Vec<u64>>>()
            .map(|shape| (start + len, shape)),
    )
}

/// Integers of a narrower dtype, widened losslessly.
fn widen<N, W: From<N>>(v: Vec<N>) -> Vec<W> {
    v.into_iter().map(W::from).collect()
}

fn write_npy<T: npyz::AutoSerialize>(
    out: &mut Vec<u8>,
    shape: &[u64],
    v: &[T],
) -> std::io::Result<()> {
    use npyz::WriterBuilder;
    let mut writer = npyz::WriteOptions::new()
        .default_dtype()
        .shape(shape)
        .writer(out)
        .begin_nd()?;
    writer.extend(v)?;
    writer.finish()
}

/// A scalar unicode string (`<U{n}`, n code points, at least 1 as numpy writes an empty one).
fn write_string(out: &mut Vec<u8>, s: &str) -> std::io::Result<()> {
    use npyz::WriterBuilder;
    let n = s.chars().count().max(1);
    let dtype = npyz::DType::Plain(format!("<U{n}").parse().expect("a valid unicode dtype"));
    let mut writer = npyz::WriteOptions::<str>::new()
        .dtype(dtype)
        .shape(&[])
        .writer(out)
        .begin_nd()?;
    writer.push(s)?;
    writer.finish()
}

/// Named arrays, kept in name order.
pub type Arrays = BTreeMap<String, Array>;

/// Writes `arrays` as a compressed `.npz` (like `numpy.savez_compressed`), atomically.
pub fn write_npz(path: &Path, arrays: &Arrays) -> Result<()> {
    let tmp = path.with_extension(format!("npz.tmp{}", std::process::id()));
    let result = (|| -> Result<()> {
        let file = std::fs::File::create(&tmp)
            .with_context(|| format!("cannot create {}", tmp.display()))?;
        write_npz_to(file, arrays).with_context(|| format!("cannot write {}", tmp.display()))?;
        std::fs::rename(&tmp, path).with_context(|| format!("cannot write {}", path.display()))
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Writes `arrays` as an `.npz` archive into `writer`, each a deflated `<name>.npy` member.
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
    read_npz_keys(path, |_| true)
}

/// Reads the arrays of an `.npz` archive whose names `wanted` accepts; the others are not decoded.
/// Every size the archive declares is bounded by the file's size (see [`ReadBudget`]) before it is
/// read.
pub fn read_npz_keys(path: &Path, wanted: impl Fn(&str) -> bool) -> Result<Arrays> {
    let budget = ReadBudget::for_file(path)?;
    let file =
        std::fs::File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    read_npz_from_with(file, &budget, wanted)
        .with_context(|| format!("{} is not a readable .npz archive", path.display()))
}

/// Reads every array of an `.npz` archive from `reader`; every declared size is bounded by the
/// reader's length and the [`ceiling`](crate::read_budget::ceiling) before it is read.
pub fn read_npz_from<R: Read + Seek>(mut reader: R) -> Result<Arrays> {
    let len = reader.seek(std::io::SeekFrom::End(0))?;
    reader.rewind()?;
    let budget = ReadBudget::new("the archive".into(), len, crate::read_budget::ceiling()?);
    read_npz_from_with(reader, &budget, |_| true)
}

fn read_npz_from_with<R: Read + Seek>(
    reader: R,
    budget: &ReadBudget,
    wanted: impl Fn(&str) -> bool,
) -> Result<Arrays> {
    let mut zip = zip::ZipArchive::new(reader)?;
    let mut out = Arrays::new();
    for i in 0..zip.len() {
        let entry = zip.by_index_raw(i)?;
        let name = entry.name().to_string();
        let Some(key) = name.strip_suffix(".npy") else {
            continue;
        };
        if !wanted(key) {
            continue;
        }
        let compressed = match entry.compression() {
            zip::CompressionMethod::Stored => false,
            zip::CompressionMethod::Deflated => true,
            other => bail!("array `{key}` is compressed with {other:?}, not stored or deflated"),
        };
        let (size, stored) = (entry.size(), entry.compressed_size());
        budget
            .check_bytes(key, size, stored, compressed)
            .with_context(|| format!("array `{key}`"))?;
        drop(entry);
        let entry = zip.by_index(i)?;
        // Never trust the declared size further than the bound just checked: read at most one
        // byte more, so that a member longer than it claims is an error too.
        let mut bytes = Vec::with_capacity(size.min(1 << 26) as usize);
        entry.take(size + 1).read_to_end(&mut bytes)?;
        ensure!(
            bytes.len() as u64 == size,
            "array `{key}` holds {} bytes but its archive entry declares {size}",
            bytes.len()
        );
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
            assert_eq!(header_end % 16, 0, "data aligned as numpy requires");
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
        assert!(
            err.to_string()
                .contains("needs 32 bytes but the array holds 24"),
            "{err}"
        );
    }
}
