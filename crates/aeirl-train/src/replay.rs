//! The replay buffer of off-policy learning: a ring of transitions that keeps no learned reward, so
//! every minibatch is scored by the reward model as it is now. Only rewards that cannot be
//! recomputed are stored: the environment's (reinforcement learning) and an episodic model's (scored
//! once, at collection).

use aeirl_core::Transitions;
use anyhow::{Context, Result, ensure};
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::path::Path;

pub struct ReplayBuffer {
    capacity: usize,
    rows: Transitions,
    /// Rows pushed since the run began: push `p` lives in slot `p % capacity`.
    pushed: u64,
    /// `pushed` when the buffer was last written to its store.
    saved: u64,
}

/// What `save` wrote beside the arrays (the whole-buffer layout of checkpoints before the
/// incremental store, [`crate::replay_store`]; still read to resume such runs).
#[derive(Serialize, Deserialize)]
struct Meta {
    capacity: usize,
    obs_dim: usize,
    act_dim: usize,
    len: usize,
    next: usize,
    stored_rewards: bool,
}

/// The float columns of a saved buffer, in order: observations, actions, next observations, rewards.
const FLOATS: [&str; 4] = [
    "replay_observations.f32",
    "replay_actions.f32",
    "replay_next_observations.f32",
    "replay_rewards.f32",
];

impl ReplayBuffer {
    pub fn new(capacity: usize, obs_dim: usize, act_dim: usize) -> Self {
        Self {
            capacity: capacity.max(1),
            rows: Transitions::new(obs_dim, act_dim),
            pushed: 0,
            saved: 0,
        }
    }

    /// A buffer holding `rows` after `pushed` pushes, all of them saved.
    pub fn from_parts(capacity: usize, rows: Transitions, pushed: u64) -> Self {
        Self {
            capacity,
            rows,
            pushed,
            saved: pushed,
        }
    }

    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Observation and action sizes.
    pub fn dims(&self) -> (usize, usize) {
        (self.rows.obs_dim, self.rows.act_dim)
    }

    pub fn stores_rewards(&self) -> bool {
        self.rows.has_rewards()
    }

    /// The rows, by slot.
    pub fn rows(&self) -> &Transitions {
        &self.rows
    }

    pub fn position(&self) -> crate::replay_store::Position {
        crate::replay_store::Position {
            pushed: self.pushed,
            len: self.len(),
            tail_from: self.pushed,
        }
    }

    /// The slots pushed since the last save, as ranges.
    // A list of ranges (one or two), not the slots of one range.
    #[allow(clippy::single_range_in_vec_init)]
    pub fn unsaved_slots(&self) -> Vec<std::ops::Range<usize>> {
        let cap = self.capacity as u64;
        let new = self.pushed - self.saved;
        if new == 0 {
            return vec![];
        }
        if new >= cap {
            return vec![0..self.len()];
        }
        let (start, end) = ((self.saved % cap) as usize, (self.pushed % cap) as usize);
        if start < end {
            vec![start..end]
        } else {
            vec![start..self.capacity, 0..end]
                .into_iter()
                .filter(|r| !r.is_empty())
                .collect()
        }
    }

    /// `pushed` when the buffer was last saved.
    pub fn saved(&self) -> u64 {
        self.saved
    }

    pub fn mark_saved(&mut self) {
        self.saved = self.pushed;
    }

    /// Counts every row held as unsaved (for a buffer moved into a new store).
    pub fn mark_unsaved(&mut self) {
        self.saved = self.pushed.saturating_sub(self.len() as u64);
    }

    pub fn len(&self) -> usize {
        self.rows.len()
    }

    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// Adds `rows` (scored if this buffer stores rewards; every push must agree), overwriting the
    /// oldest rows once full. Log-probs and absorbing flags are not kept.
    pub fn push(&mut self, rows: &Transitions) -> Result<()> {
        ensure!(
            (rows.obs_dim, rows.act_dim) == (self.rows.obs_dim, self.rows.act_dim),
            "replay rows of other dimensions"
        );
        ensure!(
            self.is_empty() || rows.has_rewards() == self.rows.has_rewards(),
            "a replay buffer stores rewards for every row or for none"
        );
        for i in 0..rows.len() {
            let row = aeirl_core::Transition {
                log_prob: None,
                absorbing: None,
                demonstration: None,
                ..rows.row(i)
            };
            if self.len() < self.capacity {
                self.rows.push(row);
            } else {
                self.rows
                    .set((self.pushed % self.capacity as u64) as usize, row);
            }
            self.pushed += 1;
        }
        Ok(())
    }

    /// `n` rows drawn uniformly (with replacement), with their stored rewards if any.
    pub fn sample(&self, n: usize, rng: &mut impl Rng) -> Transitions {
        let rows: Vec<usize> = (0..n).map(|_| rng.random_range(0..self.len())).collect();
        self.rows.select(rows)
    }

    /// `n` rows drawn uniformly (with replacement) from the newest `window` pushed (all rows when
    /// `window` is 0 or at least the buffer's length), with their stored rewards if any.
    pub fn sample_recent(&self, n: usize, window: usize, rng: &mut impl Rng) -> Transitions {
        let len = self.len();
        if window == 0 || window >= len {
            return self.sample(n, rng);
        }
        // The newest row is slot (pushed - 1) mod capacity (before the ring fills, pushed = len).
        let newest = self.pushed - 1;
        let rows: Vec<usize> = (0..n)
            .map(|_| {
                ((newest - rng.random_range(0..window) as u64) % self.capacity as u64) as usize
            })
            .collect();
        self.rows.select(rows)
    }

    /// Reads a whole buffer a checkpoint of the earlier layout holds (`replay.json` and its arrays),
    /// checked: a capacity of at least one row, positions within it, arrays of the lengths it says,
    /// values finite.
    pub fn load_whole(dir: &Path) -> Result<Self> {
        let file = dir.join("replay.json");
        let meta: Meta = serde_json::from_str(
            &std::fs::read_to_string(&file)
                .with_context(|| format!("cannot read {}", file.display()))?,
        )
        .with_context(|| format!("{} is not a replay buffer's", file.display()))?;
        let (n, o, a) = (meta.len, meta.obs_dim, meta.act_dim);
        ensure!(
            meta.capacity >= 1,
            "{}: capacity {}, not a buffer",
            file.display(),
            meta.capacity
        );
        ensure!(
            n <= meta.capacity
                && meta.next < meta.capacity
                && (n == meta.capacity || meta.next == 0),
            "{}: {n} rows and next slot {} do not fit a buffer of capacity {}",
            file.display(),
            meta.next,
            meta.capacity
        );
        let floats = |name: &str, len: usize| -> Result<Vec<f32>> {
            let bytes = std::fs::read(dir.join(name))
                .with_context(|| format!("cannot read {name} in {}", dir.display()))?;
            ensure!(
                bytes.len() == 4 * len,
                "{name}: {} bytes, not {}",
                bytes.len(),
                4 * len
            );
            let values: Vec<f32> = bytes
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect();
            if let Some(i) = values.iter().position(|v| !v.is_finite()) {
                anyhow::bail!(
                    "{name} in {} holds {} (value {i}): the replay buffer is damaged",
                    dir.display(),
                    values[i]
                );
            }
            Ok(values)
        };
        let flags = |name: &str| -> Result<Vec<bool>> {
            let flags: Vec<bool> = std::fs::read(dir.join(name))
                .with_context(|| format!("cannot read {name} in {}", dir.display()))?
                .into_iter()
                .map(|b| b != 0)
                .collect();
            ensure!(flags.len() == n, "{name}: {} rows, not {n}", flags.len());
            Ok(flags)
        };
        let rewards = if meta.stored_rewards { n } else { 0 };
        let rows = Transitions {
            obs_dim: o,
            act_dim: a,
            observations: floats(FLOATS[0], n * o)?,
            actions: floats(FLOATS[1], n * a)?,
            next_observations: floats(FLOATS[2], n * o)?,
            rewards: floats(FLOATS[3], rewards)?,
            terminated: flags("replay_terminals.u8")?,
            truncated: flags("replay_truncated.u8")?,
            ..Transitions::default()
        };
        let pushed = if n < meta.capacity {
            n as u64
        } else {
            (meta.capacity + meta.next) as u64
        };
        Ok(Self::from_parts(meta.capacity, rows, pushed))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::replay_store::{Position, ReplayStore};
    use rand::SeedableRng;

    fn rows(from: usize, n: usize, scored: bool) -> Transitions {
        let mut b = Transitions::new(1, 1);
        for i in from..from + n {
            let x = i as f32;
            b.push(aeirl_core::Transition {
                observation: &[x],
                action: &[-x],
                next_observation: &[x + 0.5],
                reward: scored.then_some(x),
                terminated: i % 4 == 3,
                truncated: i % 4 == 1,
                log_prob: Some(-1.0),
                absorbing: None,
                demonstration: None,
            });
        }
        b
    }

    #[test]
    fn a_recent_window_draws_only_the_newest_rows_before_and_after_the_ring_wraps() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(1);
        let mut buf = ReplayBuffer::new(50, 1, 1);
        buf.push(&rows(0, 30, false)).unwrap();
        let seen =
            |b: &Transitions| -> Vec<f32> { (0..b.len()).map(|i| b.observation(i)[0]).collect() };
        let before = seen(&buf.sample_recent(2000, 10, &mut rng));
        assert!(
            before.iter().all(|&x| (20.0..30.0).contains(&x)),
            "{before:?}"
        );
        assert_eq!(
            before
                .iter()
                .map(|&x| x as usize)
                .collect::<std::collections::BTreeSet<_>>()
                .len(),
            10
        );
        // 100 pushed into 50 slots: the newest 10 are rows 90-99, wherever they sit in the ring.
        buf.push(&rows(30, 70, false)).unwrap();
        let after = seen(&buf.sample_recent(2000, 10, &mut rng));
        assert!(
            after.iter().all(|&x| (90.0..100.0).contains(&x)),
            "{after:?}"
        );
        assert_eq!(
            after
                .iter()
                .map(|&x| x as usize)
                .collect::<std::collections::BTreeSet<_>>()
                .len(),
            10
        );
        // 0, or a window past the buffer, is the whole buffer.
        let all = seen(&buf.sample_recent(2000, 0, &mut rng));
        assert!(
            all.iter().any(|&x| x < 60.0) && all.iter().all(|&x| x >= 50.0),
            "{all:?}"
        );
    }

    #[test]
    fn the_ring_keeps_the_newest_rows_and_round_trips() {
        let mut buf = ReplayBuffer::new(5, 1, 1);
        buf.push(&rows(0, 3, true)).unwrap();
        buf.push(&rows(3, 4, true)).unwrap();
        assert_eq!(buf.len(), 5);
        // Rows 0 and 1 were overwritten by 5 and 6.
        let mut kept: Vec<f32> = buf.rows.observations.clone();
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

    /// Writes a buffer in the earlier whole-buffer layout.
    fn write_whole(dir: &Path, meta: &str, n: usize) {
        std::fs::write(dir.join("replay.json"), meta).unwrap();
        for name in FLOATS {
            let len = if name.contains("rewards") { 0 } else { n };
            std::fs::write(dir.join(name), vec![0u8; 4 * len]).unwrap();
        }
        for name in ["replay_terminals.u8", "replay_truncated.u8"] {
            std::fs::write(dir.join(name), vec![0u8; n]).unwrap();
        }
    }

    #[test]
    fn whole_buffers_of_the_earlier_layout_are_read_and_checked() {
        let dir = tempfile::tempdir().unwrap();
        let meta = |cap: usize, len: usize, next: usize| {
            format!(
                r#"{{"capacity":{cap},"obs_dim":1,"act_dim":1,"len":{len},"next":{next},"stored_rewards":false}}"#
            )
        };
        write_whole(dir.path(), &meta(4, 4, 1), 4);
        let b = ReplayBuffer::load_whole(dir.path()).unwrap();
        assert_eq!(
            b.position(),
            Position {
                pushed: 5,
                len: 4,
                tail_from: 5
            }
        );
        for (m, what) in [
            (meta(0, 0, 0), "capacity 0"),
            (meta(4, 4, 4), "do not fit"),
            (meta(4, 3, 2), "do not fit"),
            (meta(4, 6, 0), "do not fit"),
        ] {
            write_whole(dir.path(), &m, 4);
            let e = format!("{:#}", ReplayBuffer::load_whole(dir.path()).err().unwrap());
            assert!(e.contains(what), "{m}: {e}");
        }
    }
}
