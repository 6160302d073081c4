//! The replay buffer of off-policy learning: a ring of transitions that keeps no learned reward, so
//! every minibatch is scored by the reward model as it is now. Only rewards that cannot be
//! recomputed are stored: the environment's (reinforcement learning) and an episodic model's (scored
//! once, at collection).

use aeirl_core::Transitions;
use anyhow::{Context, Result, ensure};
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Where the buffer stood at a checkpoint: written in the checkpoint folder as
/// [`POSITION_FILE`](crate::replay_store::POSITION_FILE).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Position {
    /// Rows pushed since the run began.
    pub pushed: u64,
    /// Rows held (`min(pushed, capacity)`).
    pub len: usize,
    /// Pushes `tail_from..pushed` are in the checkpoint's own `replay_tail/` (see
    /// [`ReplayStore::write_tail`](crate::replay_store::ReplayStore::write_tail)); the store's files get them only once the checkpoint is in place.
    #[serde(default)]
    pub tail_from: u64,
}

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

    pub fn position(&self) -> Position {
        Position {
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
pub(crate) mod tests {
    use super::*;
    use rand::SeedableRng;

    /// Rows `from..from + n` of a one-dimensional task, every fourth terminated, optionally scored.
    pub(crate) fn rows(from: usize, n: usize, scored: bool) -> Transitions {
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
        // Every draw from the window, and every row of it drawn.
        let draws_exactly = |drawn: Vec<f32>, rows: std::ops::Range<usize>| {
            assert!(
                drawn.iter().all(|&x| rows.contains(&(x as usize))),
                "{drawn:?} outside {rows:?}"
            );
            let distinct: std::collections::BTreeSet<usize> =
                drawn.iter().map(|&x| x as usize).collect();
            assert_eq!(distinct.len(), rows.len(), "{drawn:?}");
        };
        draws_exactly(seen(&buf.sample_recent(2000, 10, &mut rng)), 20..30);
        // 100 pushed into 50 slots: the newest 10 are rows 90-99, wherever they sit in the ring.
        buf.push(&rows(30, 70, false)).unwrap();
        draws_exactly(seen(&buf.sample_recent(2000, 10, &mut rng)), 90..100);
        // 0, or a window past the buffer, is the whole buffer.
        let all = seen(&buf.sample_recent(2000, 0, &mut rng));
        assert!(
            all.iter().any(|&x| x < 60.0) && all.iter().all(|&x| x >= 50.0),
            "{all:?}"
        );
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
