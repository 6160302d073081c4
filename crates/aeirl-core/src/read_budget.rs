//! How much a dataset file may make its reader allocate. A file's declared shapes and byte counts
//! are claims: before any buffer is made, each is bounded by what the file's size can hold (times the
//! largest expansion its compression can reach) and by a ceiling, so a 100 KB file that claims a
//! billion elements is an error naming the array, not gigabytes of memory or an abort.

use anyhow::{Context, Result, ensure};
use std::path::Path;

/// The environment variable that sets the ceiling, in bytes, on any one array a dataset reader
/// decodes.
pub const CEILING_VAR: &str = "AEIRL_DATASET_MAX_BYTES";

/// The default ceiling: 16 GiB for one array.
pub const DEFAULT_CEILING: u64 = 16 << 30;

/// The largest expansion deflate (zip, HDF5's gzip filter) can reach: 258 bytes from 2 bits, about
/// 1032 to 1.
pub const DEFLATE_MAX_RATIO: u64 = 1032;

/// The bound on what one file's arrays may take.
#[derive(Clone, Debug)]
pub struct ReadBudget {
    /// The file, for the messages.
    pub file: String,
    /// Its size in bytes.
    pub file_bytes: u64,
    /// The ceiling on one array's bytes.
    pub ceiling: u64,
}

impl ReadBudget {
    /// The budget of the file at `path` (its size; the ceiling from [`CEILING_VAR`]).
    pub fn for_file(path: &Path) -> Result<Self> {
        let meta =
            std::fs::metadata(path).with_context(|| format!("cannot open {}", path.display()))?;
        Ok(Self::new(
            path.display().to_string(),
            meta.len(),
            ceiling()?,
        ))
    }

    /// The budget of `file` (a name for the messages) of `file_bytes` bytes, with `ceiling` bytes on
    /// one array.
    pub fn new(file: String, file_bytes: u64, ceiling: u64) -> Self {
        Self {
            file,
            file_bytes,
            ceiling,
        }
    }

    /// The element count of `shape`, or an error if the product overflows.
    pub fn elements(what: &str, shape: &[u64]) -> Result<u64> {
        shape
            .iter()
            .try_fold(1u64, |n, &d| n.checked_mul(d))
            .with_context(|| format!("`{what}` declares shape {shape:?}, whose size overflows"))
    }

    /// Checks that `what`, an array of `shape` with `element_bytes` per element, fits: within what
    /// `stored_bytes` of the file can expand to (`compressed`: by deflate's largest ratio, else one to
    /// one) and within the ceiling. Returns its element count.
    pub fn check(
        &self,
        what: &str,
        shape: &[u64],
        element_bytes: u64,
        stored_bytes: u64,
        compressed: bool,
    ) -> Result<u64> {
        let n = Self::elements(what, shape)?;
        let bytes = n.checked_mul(element_bytes).with_context(|| {
            format!("`{what}` declares shape {shape:?} of {element_bytes}-byte elements, whose size overflows")
        })?;
        self.check_bytes(what, bytes, stored_bytes, compressed)
            .with_context(|| format!("`{what}` declares shape {shape:?}"))?;
        Ok(n)
    }

    /// Checks that `bytes` of `what`, decoded from `stored_bytes` of the file, fit.
    pub fn check_bytes(
        &self,
        what: &str,
        bytes: u64,
        stored_bytes: u64,
        compressed: bool,
    ) -> Result<()> {
        let stored = stored_bytes.min(self.file_bytes);
        let room = if compressed {
            stored
                .saturating_mul(DEFLATE_MAX_RATIO)
                .saturating_add(1024)
        } else {
            stored
        };
        ensure!(
            bytes <= room,
            "`{what}` claims {bytes} bytes but {} ({} bytes{}) cannot hold them",
            self.file,
            self.file_bytes,
            if compressed {
                ", compressed at most 1032 to 1"
            } else {
                ""
            }
        );
        ensure!(
            bytes <= self.ceiling,
            "`{what}` claims {bytes} bytes, above the ceiling of {} bytes on one array (set {CEILING_VAR} to raise it)",
            self.ceiling
        );
        Ok(())
    }
}

/// The ceiling on one array's bytes: [`CEILING_VAR`] if set, else [`DEFAULT_CEILING`].
pub fn ceiling() -> Result<u64> {
    match std::env::var(CEILING_VAR) {
        Ok(v) => v
            .trim()
            .parse::<u64>()
            .ok()
            .filter(|&c| c > 0)
            .with_context(|| {
                format!("{CEILING_VAR} must be a positive number of bytes, not `{v}`")
            }),
        Err(_) => Ok(DEFAULT_CEILING),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn claims_beyond_the_file_or_the_ceiling_are_refused() {
        let b = ReadBudget::new("f.npz".into(), 1000, 1 << 20);
        assert_eq!(b.check("x", &[10, 10], 8, 800, false).unwrap(), 100);
        let e = format!("{:#}", b.check("x", &[10, 11], 8, 800, false).unwrap_err());
        assert!(
            e.contains("`x` claims 880 bytes but f.npz (1000 bytes) cannot hold them"),
            "{e}"
        );
        // Compressed: up to 1032 times what is stored, but never past the ceiling.
        assert!(b.check("x", &[100_000], 8, 800, true).is_ok());
        let e = format!(
            "{:#}",
            b.check("x", &[1_000_000], 8, 1000, true).unwrap_err()
        );
        assert!(e.contains("cannot hold"), "{e}");
        let b = ReadBudget::new("f.npz".into(), 1 << 30, 1 << 20);
        let e = format!(
            "{:#}",
            b.check("x", &[1 << 20], 4, 1 << 30, false).unwrap_err()
        );
        assert!(
            e.contains("above the ceiling") && e.contains(CEILING_VAR),
            "{e}"
        );
        let e = format!(
            "{:#}",
            b.check("x", &[1 << 63, 4], 4, 10, false).unwrap_err()
        );
        assert!(e.contains("overflows"), "{e}");
    }
}
