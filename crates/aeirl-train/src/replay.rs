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
    /// Where the next row goes once the ring is full.
    next: usize,
}

/// What `save` writes beside the arrays.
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
            next: 0,
        }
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
                ..rows.row(i)
            };
            if self.len() < self.capacity {
                self.rows.push(row);
            } else {
                self.rows.set(self.next, row);
                self.next = (self.next + 1) % self.capacity;
            }
        }
        Ok(())
    }

    /// `n` rows drawn uniformly (with replacement), with their stored rewards if any.
    pub fn sample(&self, n: usize, rng: &mut impl Rng) -> Transitions {
        let rows: Vec<usize> = (0..n).map(|_| rng.random_range(0..self.len())).collect();
        self.rows.select(rows)
    }

    /// Writes the buffer into `dir` (little-endian arrays and `replay.json`).
    pub fn save(&self, dir: &Path) -> Result<()> {
        let r = &self.rows;
        let meta = Meta {
            capacity: self.capacity,
            obs_dim: r.obs_dim,
            act_dim: r.act_dim,
            len: self.len(),
            next: self.next,
            stored_rewards: r.has_rewards(),
        };
        std::fs::write(dir.join("replay.json"), serde_json::to_string(&meta)?)?;
        let columns = [
            &r.observations,
            &r.actions,
            &r.next_observations,
            &r.rewards,
        ];
        for (name, v) in FLOATS.iter().zip(columns) {
            let bytes: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
            std::fs::write(dir.join(name), bytes)?;
        }
        for (name, v) in [
            ("replay_terminals.u8", &r.terminated),
            ("replay_truncated.u8", &r.truncated),
        ] {
            std::fs::write(
                dir.join(name),
                v.iter().map(|&t| t as u8).collect::<Vec<_>>(),
            )?;
        }
        Ok(())
    }

    /// Restores what [`save`](Self::save) wrote.
    pub fn load(dir: &Path) -> Result<Self> {
        let file = dir.join("replay.json");
        let meta: Meta = serde_json::from_str(
            &std::fs::read_to_string(&file)
                .with_context(|| format!("cannot read {}", file.display()))?,
        )
        .with_context(|| format!("{} is not a replay buffer's", file.display()))?;
        let (n, o, a) = (meta.len, meta.obs_dim, meta.act_dim);
        let floats = |name: &str, len: usize| -> Result<Vec<f32>> {
            let bytes = std::fs::read(dir.join(name))
                .with_context(|| format!("cannot read {name} in {}", dir.display()))?;
            ensure!(
                bytes.len() == 4 * len,
                "{name}: {} bytes, not {}",
                bytes.len(),
                4 * len
            );
            Ok(bytes
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect())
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
        Ok(Self {
            capacity: meta.capacity,
            rows,
            next: meta.next,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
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
            });
        }
        b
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
        buf.save(dir.path()).unwrap();
        let back = ReplayBuffer::load(dir.path()).unwrap();
        let mut a = rand_pcg::Pcg64::seed_from_u64(1);
        let mut b = rand_pcg::Pcg64::seed_from_u64(1);
        assert_eq!(back.sample(20, &mut a), buf.sample(20, &mut b));
        assert_eq!(back.next, buf.next);
    }
}
