//! The replay buffer on disk, written incrementally: one file per column in the run folder's
//! `replay/`, each sized for the buffer's capacity (sparse until written; push `p` lives in slot
//! `p % capacity`). A checkpoint holds only the rows pushed since the one before (its
//! `replay_tail/`) and how many rows had been pushed ([`Position`]); once it is in place, those rows
//! are copied into the store. So the store never holds rows newer than the newest checkpoint, and a
//! resume reads the store with the checkpoint's tail over it: exactly the rows that checkpoint saw,
//! even if the copy was cut short (a kill, a full disk) half-way through a column.

use crate::replay::{Position, ReplayBuffer};
use aeirl_core::Transitions;
use anyhow::{Context, Result, bail, ensure};
use serde::{Deserialize, Serialize};
use std::os::unix::fs::FileExt;
use std::path::{Path, PathBuf};

/// The store's description, `replay/replay.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct StoreMeta {
    /// The layout's version (2: incremental column files; 1 was a whole buffer in each checkpoint).
    format: u32,
    capacity: usize,
    obs_dim: usize,
    act_dim: usize,
    stored_rewards: bool,
}

/// The checkpoint's copy of the rows pushed since the one before.
pub const TAIL_DIR: &str = "replay_tail";

/// The checkpoint's record of its replay buffer.
pub const POSITION_FILE: &str = "replay_position.json";

const META_FILE: &str = "replay.json";

/// A column: its file, values per row and bytes per value.
struct Column {
    file: &'static str,
    width: usize,
    bytes: usize,
}

pub struct ReplayStore {
    dir: PathBuf,
    meta: StoreMeta,
}

impl ReplayStore {
    fn columns(&self) -> Vec<Column> {
        let m = &self.meta;
        let mut c = vec![
            Column {
                file: "observations.f32",
                width: m.obs_dim,
                bytes: 4,
            },
            Column {
                file: "actions.f32",
                width: m.act_dim,
                bytes: 4,
            },
            Column {
                file: "next_observations.f32",
                width: m.obs_dim,
                bytes: 4,
            },
            Column {
                file: "terminals.u8",
                width: 1,
                bytes: 1,
            },
            Column {
                file: "truncated.u8",
                width: 1,
                bytes: 1,
            },
        ];
        if m.stored_rewards {
            c.push(Column {
                file: "rewards.f32",
                width: 1,
                bytes: 4,
            });
        }
        c
    }

    /// Opens the store in `dir` for `buffer` (making it if there is none yet): its description must
    /// match the buffer's capacity and sizes.
    pub fn for_buffer(dir: &Path, buffer: &ReplayBuffer) -> Result<Self> {
        let (obs_dim, act_dim) = buffer.dims();
        let want = StoreMeta {
            format: 2,
            capacity: buffer.capacity(),
            obs_dim,
            act_dim,
            stored_rewards: buffer.stores_rewards(),
        };
        if dir.join(META_FILE).is_file() {
            let store = Self::open(dir)?;
            ensure!(
                store.meta == want,
                "{} describes a buffer of {:?}, this run's is {want:?}",
                dir.join(META_FILE).display(),
                store.meta
            );
            return Ok(store);
        }
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let store = Self {
            dir: dir.to_path_buf(),
            meta: want,
        };
        for c in store.columns() {
            let path = dir.join(c.file);
            let file = std::fs::File::create(&path)
                .with_context(|| format!("cannot create {}", path.display()))?;
            file.set_len((store.meta.capacity * c.width * c.bytes) as u64)
                .with_context(|| format!("cannot size {}", path.display()))?;
        }
        let meta = dir.join(META_FILE);
        std::fs::write(&meta, serde_json::to_string_pretty(&store.meta)?)
            .with_context(|| format!("cannot write {}", meta.display()))?;
        Ok(store)
    }

    /// The store in `dir`, as its `replay.json` describes it.
    pub fn open(dir: &Path) -> Result<Self> {
        let file = dir.join(META_FILE);
        let text = std::fs::read_to_string(&file).with_context(|| {
            format!(
                "cannot read {}: the run's replay buffer is missing",
                file.display()
            )
        })?;
        let meta: StoreMeta = serde_json::from_str(&text)
            .with_context(|| format!("{} is not a replay buffer's description", file.display()))?;
        ensure!(
            meta.format == 2,
            "{}: replay format {}, expected 2",
            file.display(),
            meta.format
        );
        ensure!(
            meta.capacity >= 1 && meta.obs_dim >= 1 && meta.act_dim >= 1,
            "{}: capacity {}, obs_dim {}, act_dim {} (each must be at least 1)",
            file.display(),
            meta.capacity,
            meta.obs_dim,
            meta.act_dim
        );
        Ok(Self {
            dir: dir.to_path_buf(),
            meta,
        })
    }

    /// Writes the rows `buffer` pushed since its last save into the checkpoint folder `checkpoint`
    /// (`replay_tail/`, in push order) and returns the position to record there. The store's own
    /// files are not touched: [`write`](Self::write) copies the rows in once the checkpoint is in
    /// place, so a store never holds rows of a checkpoint that was not saved, and a resume repairs a
    /// copy that was cut short.
    pub fn write_tail(&self, buffer: &ReplayBuffer, checkpoint: &Path) -> Result<Position> {
        let dir = checkpoint.join(TAIL_DIR);
        std::fs::create_dir_all(&dir)
            .with_context(|| format!("cannot create {}", dir.display()))?;
        for c in self.columns() {
            let bytes: Vec<u8> = buffer
                .unsaved_slots()
                .into_iter()
                .flat_map(|range| column_bytes(buffer.rows(), c.file, range))
                .collect();
            let path = dir.join(c.file);
            std::fs::write(&path, bytes)
                .with_context(|| format!("cannot write {}", path.display()))?;
        }
        Ok(Position {
            tail_from: buffer.saved(),
            ..buffer.position()
        })
    }

    /// Writes the rows `buffer` pushed since its last save into the store and returns its position.
    pub fn write(&self, buffer: &mut ReplayBuffer) -> Result<Position> {
        let rows = buffer.rows();
        for c in self.columns() {
            let path = self.dir.join(c.file);
            let file = std::fs::OpenOptions::new()
                .write(true)
                .open(&path)
                .with_context(|| format!("cannot open {}", path.display()))?;
            for range in buffer.unsaved_slots() {
                let bytes = column_bytes(rows, c.file, range.clone());
                let at = (range.start * c.width * c.bytes) as u64;
                file.write_all_at(&bytes, at)
                    .with_context(|| format!("cannot write {}", path.display()))?;
            }
        }
        buffer.mark_saved();
        Ok(buffer.position())
    }

    /// The buffer as it stood at `pos`, with the rows of the checkpoint folder `checkpoint`'s tail
    /// over the store's (if `pos` has one), checked: the position within the capacity, every file
    /// long enough, every value finite and every flag 0 or 1.
    pub fn read(&self, pos: Position, checkpoint: Option<&Path>) -> Result<ReplayBuffer> {
        let m = &self.meta;
        let expected_len = pos.pushed.min(m.capacity as u64) as usize;
        ensure!(
            pos.len == expected_len,
            "the checkpoint's replay position says {} rows of {} pushed, but a buffer of capacity {} holds {expected_len}",
            pos.len,
            pos.pushed,
            m.capacity
        );
        let n = pos.len;
        let mut rows = Transitions::new(m.obs_dim, m.act_dim);
        for c in self.columns() {
            let path = self.dir.join(c.file);
            let need = (n * c.width * c.bytes) as u64;
            let have = std::fs::metadata(&path)
                .with_context(|| format!("cannot read {}", path.display()))?
                .len();
            ensure!(
                have >= need,
                "{} holds {have} bytes, fewer than the {need} of the {n} rows the checkpoint saved",
                path.display()
            );
            let file = std::fs::File::open(&path)
                .with_context(|| format!("cannot read {}", path.display()))?;
            let mut bytes = vec![0u8; need as usize];
            file.read_exact_at(&mut bytes, 0)
                .with_context(|| format!("cannot read {}", path.display()))?;
            // The checkpoint's own rows over the store's: push p in slot p % capacity.
            let tail_rows = pos.pushed.saturating_sub(pos.tail_from);
            if let (Some(ckpt), true) = (checkpoint, tail_rows > 0) {
                let tail_file = ckpt.join(TAIL_DIR).join(c.file);
                let tail = std::fs::read(&tail_file)
                    .with_context(|| format!("cannot read {}", tail_file.display()))?;
                let row = c.width * c.bytes;
                ensure!(
                    tail.len() as u64 == tail_rows * row as u64,
                    "{} holds {} bytes, not the {tail_rows} rows its checkpoint records",
                    tail_file.display(),
                    tail.len()
                );
                for (k, chunk) in tail.chunks_exact(row).enumerate() {
                    let slot = ((pos.tail_from + k as u64) % m.capacity as u64) as usize;
                    if slot < n {
                        bytes[slot * row..(slot + 1) * row].copy_from_slice(chunk);
                    }
                }
            }
            if c.bytes == 4 {
                let values: Vec<f32> = bytes
                    .chunks_exact(4)
                    .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                    .collect();
                if let Some(i) = values.iter().position(|v| !v.is_finite()) {
                    bail!(
                        "{} holds {} at row {}: the replay buffer is damaged",
                        path.display(),
                        values[i],
                        i / c.width
                    );
                }
                match c.file {
                    "observations.f32" => rows.observations = values,
                    "actions.f32" => rows.actions = values,
                    "next_observations.f32" => rows.next_observations = values,
                    _ => rows.rewards = values,
                }
            } else {
                if let Some(i) = bytes.iter().position(|&b| b > 1) {
                    bail!(
                        "{} holds {} at row {i}, not a flag: the replay buffer is damaged",
                        path.display(),
                        bytes[i]
                    );
                }
                let flags = bytes.into_iter().map(|b| b == 1).collect();
                match c.file {
                    "terminals.u8" => rows.terminated = flags,
                    _ => rows.truncated = flags,
                }
            }
        }
        Ok(ReplayBuffer::from_parts(m.capacity, rows, pos.pushed))
    }
}

/// The little-endian bytes of one column's `slots`.
fn column_bytes(rows: &Transitions, file: &str, slots: std::ops::Range<usize>) -> Vec<u8> {
    let floats = |v: &[f32], width: usize| -> Vec<u8> {
        v[slots.start * width..slots.end * width]
            .iter()
            .flat_map(|x| x.to_le_bytes())
            .collect()
    };
    match file {
        "observations.f32" => floats(&rows.observations, rows.obs_dim),
        "actions.f32" => floats(&rows.actions, rows.act_dim),
        "next_observations.f32" => floats(&rows.next_observations, rows.obs_dim),
        "rewards.f32" => floats(&rows.rewards, 1),
        "terminals.u8" => rows.terminated[slots].iter().map(|&b| b as u8).collect(),
        _ => rows.truncated[slots].iter().map(|&b| b as u8).collect(),
    }
}

/// Reads a checkpoint's replay position.
pub fn read_position(checkpoint: &Path) -> Result<Option<Position>> {
    let file = checkpoint.join(POSITION_FILE);
    if !file.is_file() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(&file)
        .with_context(|| format!("cannot read {}", file.display()))?;
    let pos = serde_json::from_str(&text)
        .with_context(|| format!("{} is not a replay position", file.display()))?;
    Ok(Some(pos))
}

/// Writes a checkpoint's replay position.
pub fn write_position(checkpoint: &Path, pos: Position) -> Result<()> {
    let file = checkpoint.join(POSITION_FILE);
    std::fs::write(&file, serde_json::to_string(&pos)?)
        .with_context(|| format!("cannot write {}", file.display()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::replay::tests::rows;
    use rand::SeedableRng;

    #[test]
    fn the_ring_keeps_the_newest_rows_and_round_trips() {
        let mut buf = ReplayBuffer::new(5, 1, 1);
        buf.push(&rows(0, 3, true)).unwrap();
        buf.push(&rows(3, 4, true)).unwrap();
        assert_eq!(buf.len(), 5);
        // Rows 0 and 1 were overwritten by 5 and 6.
        let mut kept: Vec<f32> = buf.rows().observations.clone();
        kept.sort_by(f32::total_cmp);
        assert_eq!(kept, vec![2.0, 3.0, 4.0, 5.0, 6.0]);
        let mut rng = rand_pcg::Pcg64::seed_from_u64(0);
        let b = buf.sample(50, &mut rng);
        assert!(!b.has_log_probs(), "log-probs are not kept");
        for i in 0..b.len() {
            let x = b.observation(i)[0];
            assert_eq!(
                (b.action(i)[0], b.next_observation(i)[0], b.rewards[i]),
                (-x, x + 0.5, x)
            );
            assert_eq!(b.terminated[i], x as usize % 4 == 3);
            assert_eq!(b.truncated[i], x as usize % 4 == 1);
        }
        assert!(
            buf.push(&rows(7, 1, false)).is_err(),
            "rewards for every row or none"
        );
        let dir = tempfile::tempdir().unwrap();
        let store = ReplayStore::for_buffer(dir.path(), &buf).unwrap();
        assert_eq!(buf.unsaved_slots(), vec![0..5]);
        let pos = store.write(&mut buf).unwrap();
        assert_eq!(
            pos,
            Position {
                pushed: 7,
                len: 5,
                tail_from: 7
            }
        );
        // Only the rows pushed since are written: slots 2 and 3 (pushes 7 and 8), then 4, 0 and 1.
        buf.push(&rows(7, 2, true)).unwrap();
        assert_eq!(buf.unsaved_slots(), vec![2..4]);
        store.write(&mut buf).unwrap();
        buf.push(&rows(9, 3, true)).unwrap();
        assert_eq!(buf.unsaved_slots(), vec![4..5, 0..2]);
        let pos = store.write(&mut buf).unwrap();
        let back = ReplayStore::open(dir.path())
            .unwrap()
            .read(pos, None)
            .unwrap();
        let mut a = rand_pcg::Pcg64::seed_from_u64(1);
        let mut b = rand_pcg::Pcg64::seed_from_u64(1);
        assert_eq!(back.sample(20, &mut a), buf.sample(20, &mut b));
        assert_eq!(back.position(), buf.position());
        // An earlier position reads the rows it held (slots past its length ignored).
        let mut young = ReplayBuffer::new(5, 1, 1);
        young.push(&rows(0, 3, true)).unwrap();
        let dir2 = tempfile::tempdir().unwrap();
        let store2 = ReplayStore::for_buffer(dir2.path(), &young).unwrap();
        let early = store2.write(&mut young).unwrap();
        young.push(&rows(3, 1, true)).unwrap();
        store2.write(&mut young).unwrap();
        assert_eq!(store2.read(early, None).unwrap().len(), 3);
    }

    #[test]
    fn a_resume_reads_the_checkpoints_rows_even_if_their_copy_into_the_store_was_cut_short() {
        let mut buf = ReplayBuffer::new(5, 1, 1);
        buf.push(&rows(0, 7, true)).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let store = ReplayStore::for_buffer(dir.path(), &buf).unwrap();
        store.write(&mut buf).unwrap();
        // Pushes 7-9 overwrite slots 2-4; the checkpoint holds them, the store does not yet.
        buf.push(&rows(7, 3, true)).unwrap();
        let ckpt = tempfile::tempdir().unwrap();
        let pos = store.write_tail(&buf, ckpt.path()).unwrap();
        assert_eq!(
            pos,
            Position {
                pushed: 10,
                len: 5,
                tail_from: 7
            }
        );
        // Half a copy: the new observations in the store, their actions and rewards not.
        let obs = ReplayStore::open(dir.path()).unwrap();
        let mut half = ReplayBuffer::new(5, 1, 1);
        half.push(&rows(0, 10, true)).unwrap();
        std::fs::write(
            dir.path().join("observations.f32"),
            half.rows()
                .observations
                .iter()
                .flat_map(|x| x.to_le_bytes())
                .collect::<Vec<_>>(),
        )
        .unwrap();
        let back = obs.read(pos, Some(ckpt.path())).unwrap();
        assert_eq!(
            back.rows(),
            buf.rows(),
            "the checkpoint's rows, every column"
        );
        // Without the tail, the store alone holds a mix: the failure the tail prevents.
        let mixed = obs
            .read(
                Position {
                    tail_from: 10,
                    ..pos
                },
                None,
            )
            .unwrap();
        assert_ne!(mixed.rows(), buf.rows());
    }

    #[test]
    fn damaged_or_inconsistent_replay_state_is_refused_by_name() {
        let mut buf = ReplayBuffer::new(4, 1, 1);
        buf.push(&rows(0, 3, false)).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let store = ReplayStore::for_buffer(dir.path(), &buf).unwrap();
        let pos = store.write(&mut buf).unwrap();
        let err = |r: Result<ReplayBuffer>| format!("{:#}", r.err().expect("an error"));
        let e = err(store.read(
            Position {
                pushed: 9,
                len: 9,
                tail_from: 9,
            },
            None,
        ));
        assert!(e.contains("capacity 4 holds 4"), "{e}");
        // A NaN written into the observations.
        let file = dir.path().join("observations.f32");
        let mut bytes = std::fs::read(&file).unwrap();
        bytes[4..8].copy_from_slice(&f32::NAN.to_le_bytes());
        std::fs::write(&file, &bytes).unwrap();
        let e = err(store.read(pos, None));
        assert!(
            e.contains("observations.f32 holds NaN at row 1") && e.contains("damaged"),
            "{e}"
        );
        // A file cut short, and a flag that is not one.
        std::fs::write(&file, &bytes[..8]).unwrap();
        assert!(err(store.read(pos, None)).contains("fewer than the 12"));
        let flags = dir.path().join("terminals.u8");
        std::fs::write(&flags, [0u8, 7, 0, 0]).unwrap();
        std::fs::write(&file, vec![0u8; 16]).unwrap();
        assert!(err(store.read(pos, None)).contains("holds 7 at row 1, not a flag"));
        // Another capacity than the run's, and a missing description.
        let other = ReplayBuffer::new(8, 1, 1);
        let e = format!(
            "{:#}",
            ReplayStore::for_buffer(dir.path(), &other).err().unwrap()
        );
        assert!(
            e.contains("capacity: 4") && e.contains("capacity: 8"),
            "{e}"
        );
        std::fs::remove_file(dir.path().join("replay.json")).unwrap();
        let e = format!("{:#}", ReplayStore::open(dir.path()).err().unwrap());
        assert!(e.contains("replay.json") && e.contains("missing"), "{e}");
    }
}
