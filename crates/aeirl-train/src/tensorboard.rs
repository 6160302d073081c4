//! TensorBoard event files: every row a run logs (metrics, evaluations, behaviour cloning) also goes
//! into `<run>/tensorboard/events.out.tfevents.*` as scalars at the row's env step, so a run can be
//! watched with `tensorboard --logdir runs`.
//!
//! The format is TensorFlow's: a file of TFRecords (length, masked CRC-32C of the length, the bytes,
//! their masked CRC-32C), each an `Event` protocol buffer: `wall_time` (field 1, double), `step` (2,
//! int64), then `file_version` (3, string) in the first record, a `Summary` (5) of `Value`s (`tag` 1,
//! `simple_value` 2, float) in the others. A resumed run starts a new file with a
//! `SessionLog { status: START }` (field 7) at the step it resumed from, which makes TensorBoard drop
//! the earlier files' events after that step (the part the resumed run redoes).

use anyhow::{Context, Result};
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// An event file shared by the logs of one run.
pub type SharedEvents = Arc<Mutex<EventFile>>;

#[derive(Debug)]
pub struct EventFile {
    path: PathBuf,
    file: File,
}

impl EventFile {
    /// Starts a new event file in `dir`; `resumed_at` is the step a resumed run continues from.
    pub fn create(dir: &Path, resumed_at: Option<u64>) -> Result<Self> {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let now = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap_or_default();
        let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
            .map(|h| h.trim().to_string())
            .unwrap_or_else(|_| "localhost".into());
        // Names sort by creation time, so TensorBoard reads a resumed run's files in order.
        let path = dir.join(format!(
            "events.out.tfevents.{:010}.{host}.{}.{:09}",
            now.as_secs(),
            std::process::id(),
            now.subsec_nanos()
        ));
        let file =
            File::create(&path).with_context(|| format!("cannot write {}", path.display()))?;
        let mut events = Self { path, file };
        let mut first = header(wall_time(), 0);
        string_field(&mut first, 3, "brain.Event:2");
        events.record(&first)?;
        if let Some(step) = resumed_at {
            // At the step after the saved one: TensorBoard keeps events before a START's step.
            let mut start = header(wall_time(), step + 1);
            // SessionLog { status: START = 1 }.
            bytes_field(&mut start, 7, &[0x08, 0x01]);
            events.record(&start)?;
        }
        Ok(events)
    }

    pub fn shared(self) -> SharedEvents {
        Arc::new(Mutex::new(self))
    }

    /// One event of scalars (`tag`, value) at `step`; values are stored as 32-bit floats.
    pub fn scalars<'a>(
        &mut self,
        step: u64,
        values: impl IntoIterator<Item = (&'a str, f64)>,
    ) -> Result<()> {
        let mut summary = Vec::new();
        for (tag, value) in values {
            let mut v = Vec::new();
            string_field(&mut v, 1, tag);
            v.push(0x15); // simple_value: field 2, 32-bit
            v.extend_from_slice(&(value as f32).to_le_bytes());
            bytes_field(&mut summary, 1, &v);
        }
        let mut event = header(wall_time(), step);
        bytes_field(&mut event, 5, &summary);
        self.record(&event)
    }

    /// Writes one TFRecord and flushes it (a killed run loses nothing it logged).
    fn record(&mut self, data: &[u8]) -> Result<()> {
        let len = (data.len() as u64).to_le_bytes();
        let mut out = Vec::with_capacity(data.len() + 16);
        out.extend_from_slice(&len);
        out.extend_from_slice(&masked_crc32c(&len).to_le_bytes());
        out.extend_from_slice(data);
        out.extend_from_slice(&masked_crc32c(data).to_le_bytes());
        self.file
            .write_all(&out)
            .and_then(|()| self.file.flush())
            .with_context(|| format!("cannot write {}", self.path.display()))
    }
}

fn wall_time() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
}

/// An `Event` with its `wall_time` and `step`.
fn header(wall_time: f64, step: u64) -> Vec<u8> {
    let mut e = vec![0x09]; // wall_time: field 1, 64-bit
    e.extend_from_slice(&wall_time.to_le_bytes());
    e.push(0x10); // step: field 2, varint
    varint(&mut e, step);
    e
}

fn varint(out: &mut Vec<u8>, mut x: u64) {
    while x >= 0x80 {
        out.push((x as u8) | 0x80);
        x >>= 7;
    }
    out.push(x as u8);
}

/// A length-delimited field.
fn bytes_field(out: &mut Vec<u8>, field: u64, bytes: &[u8]) {
    varint(out, (field << 3) | 2);
    varint(out, bytes.len() as u64);
    out.extend_from_slice(bytes);
}

fn string_field(out: &mut Vec<u8>, field: u64, s: &str) {
    bytes_field(out, field, s.as_bytes());
}

/// CRC-32C (Castagnoli), as TFRecord checksums it.
fn crc32c(data: &[u8]) -> u32 {
    const TABLE: [u32; 256] = {
        let mut table = [0u32; 256];
        let mut i = 0;
        while i < 256 {
            let mut c = i as u32;
            let mut k = 0;
            while k < 8 {
                c = if c & 1 != 0 {
                    0x82f6_3b78 ^ (c >> 1)
                } else {
                    c >> 1
                };
                k += 1;
            }
            table[i] = c;
            i += 1;
        }
        table
    };
    let mut crc = !0u32;
    for &b in data {
        crc = TABLE[((crc ^ b as u32) & 0xff) as usize] ^ (crc >> 8);
    }
    !crc
}

fn masked_crc32c(data: &[u8]) -> u32 {
    let crc = crc32c(data);
    crc.rotate_right(15).wrapping_add(0xa282_ead8)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc32c_and_varints_match_their_specifications() {
        // The check value of CRC-32C (RFC 3720, B.4).
        assert_eq!(crc32c(b"123456789"), 0xe306_9283);
        assert_eq!(crc32c(&[0u8; 32]), 0x8a91_36aa);
        let mut v = Vec::new();
        varint(&mut v, 300);
        assert_eq!(v, [0xac, 0x02]);
    }

    #[test]
    fn records_frame_their_events() {
        let dir = tempfile::tempdir().unwrap();
        let mut events = EventFile::create(dir.path(), Some(7)).unwrap();
        events.scalars(42, [("a/b", 1.5)]).unwrap();
        let bytes = std::fs::read(&events.path).unwrap();
        // Walk the records: each length and payload checks out, and there are three.
        let (mut at, mut records) = (0, Vec::new());
        while at < bytes.len() {
            let len = u64::from_le_bytes(bytes[at..at + 8].try_into().unwrap()) as usize;
            let len_crc = u32::from_le_bytes(bytes[at + 8..at + 12].try_into().unwrap());
            assert_eq!(len_crc, masked_crc32c(&bytes[at..at + 8]));
            let data = &bytes[at + 12..at + 12 + len];
            let crc = u32::from_le_bytes(bytes[at + 12 + len..at + 16 + len].try_into().unwrap());
            assert_eq!(crc, masked_crc32c(data));
            records.push(data.to_vec());
            at += 16 + len;
        }
        assert_eq!(records.len(), 3);
        assert!(records[0].ends_with(b"brain.Event:2"));
        assert!(
            records[1].ends_with(&[0x3a, 0x02, 0x08, 0x01]),
            "SessionLog START"
        );
        assert_eq!(records[1][9..11], [0x10, 8], "just after step 7");
        assert!(records[2].ends_with(&1.5f32.to_le_bytes()));
    }
}
