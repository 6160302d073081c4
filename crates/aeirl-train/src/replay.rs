//! The replay buffer of off-policy learning: a ring of transitions (s, a, s', terminated) that keeps
//! no learned reward, so every minibatch is scored by the reward model as it is now. Only rewards
//! that cannot be recomputed are stored: the environment's (reinforcement learning) and an episodic
//! model's (scored once, at collection).

use aeirl_core::reward::Batch;
use anyhow::{Context, Result, ensure};
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::path::Path;

pub struct ReplayBuffer {
    capacity: usize,
    obs_dim: usize,
    act_dim: usize,
    observations: Vec<f32>,
    actions: Vec<f32>,
    next_observations: Vec<f32>,
    terminals: Vec<bool>,
    /// Stored rewards (empty when the reward is relabelled at sample time).
    rewards: Vec<f32>,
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

impl ReplayBuffer {
    pub fn new(capacity: usize, obs_dim: usize, act_dim: usize) -> Self {
        Self {
            capacity: capacity.max(1),
            obs_dim,
            act_dim,
            observations: Vec::new(),
            actions: Vec::new(),
            next_observations: Vec::new(),
            terminals: Vec::new(),
            rewards: Vec::new(),
            next: 0,
        }
    }

    pub fn len(&self) -> usize {
        self.terminals.len()
    }

    pub fn is_empty(&self) -> bool {
        self.terminals.is_empty()
    }

    /// Adds `rows` (with their `rewards` if this buffer stores them; every push must agree),
    /// overwriting the oldest rows once full.
    pub fn push(&mut self, rows: &Batch, rewards: Option<&[f32]>) -> Result<()> {
        ensure!(
            (rows.obs_dim, rows.act_dim) == (self.obs_dim, self.act_dim),
            "replay rows of other dimensions"
        );
        ensure!(
            self.is_empty() || rewards.is_some() != self.rewards.is_empty(),
            "a replay buffer stores rewards for every row or for none"
        );
        let (o, a) = (self.obs_dim, self.act_dim);
        for i in 0..rows.len() {
            let reward = rewards.map(|r| r[i]);
            if self.len() < self.capacity {
                self.observations.extend_from_slice(rows.observation(i));
                self.actions.extend_from_slice(rows.action(i));
                self.next_observations
                    .extend_from_slice(rows.next_observation(i));
                self.terminals.push(rows.terminals[i]);
                self.rewards.extend(reward);
            } else {
                let j = self.next;
                self.observations[j * o..(j + 1) * o].copy_from_slice(rows.observation(i));
                self.actions[j * a..(j + 1) * a].copy_from_slice(rows.action(i));
                self.next_observations[j * o..(j + 1) * o]
                    .copy_from_slice(rows.next_observation(i));
                self.terminals[j] = rows.terminals[i];
                if let Some(r) = reward {
                    self.rewards[j] = r;
                }
                self.next = (j + 1) % self.capacity;
            }
        }
        Ok(())
    }

    /// `n` rows drawn uniformly (with replacement), with their stored rewards if any.
    pub fn sample(&self, n: usize, rng: &mut impl Rng) -> (Batch, Option<Vec<f32>>) {
        let rows: Vec<usize> = (0..n).map(|_| rng.random_range(0..self.len())).collect();
        let mut b = Batch::new(self.obs_dim, self.act_dim);
        let (o, a) = (self.obs_dim, self.act_dim);
        for &i in &rows {
            b.push(
                &self.observations[i * o..(i + 1) * o],
                &self.actions[i * a..(i + 1) * a],
                &self.next_observations[i * o..(i + 1) * o],
                self.terminals[i],
            );
        }
        let rewards =
            (!self.rewards.is_empty()).then(|| rows.iter().map(|&i| self.rewards[i]).collect());
        (b, rewards)
    }

    /// Writes the buffer into `dir` (little-endian arrays and `replay.json`).
    pub fn save(&self, dir: &Path) -> Result<()> {
        let meta = Meta {
            capacity: self.capacity,
            obs_dim: self.obs_dim,
            act_dim: self.act_dim,
            len: self.len(),
            next: self.next,
            stored_rewards: !self.rewards.is_empty(),
        };
        std::fs::write(dir.join("replay.json"), serde_json::to_string(&meta)?)?;
        for (name, v) in [
            ("replay_observations.f32", &self.observations),
            ("replay_actions.f32", &self.actions),
            ("replay_next_observations.f32", &self.next_observations),
            ("replay_rewards.f32", &self.rewards),
        ] {
            let bytes: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
            std::fs::write(dir.join(name), bytes)?;
        }
        let terminals: Vec<u8> = self.terminals.iter().map(|&t| t as u8).collect();
        std::fs::write(dir.join("replay_terminals.u8"), terminals)?;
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
        let floats = |name: &str, len: usize| -> Result<Vec<f32>> {
            let bytes = std::fs::read(dir.join(name))?;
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
        let (n, o, a) = (meta.len, meta.obs_dim, meta.act_dim);
        let terminals: Vec<bool> = std::fs::read(dir.join("replay_terminals.u8"))?
            .into_iter()
            .map(|b| b != 0)
            .collect();
        ensure!(
            terminals.len() == n,
            "replay_terminals.u8: {} rows, not {n}",
            terminals.len()
        );
        Ok(Self {
            capacity: meta.capacity,
            obs_dim: o,
            act_dim: a,
            observations: floats("replay_observations.f32", n * o)?,
            actions: floats("replay_actions.f32", n * a)?,
            next_observations: floats("replay_next_observations.f32", n * o)?,
            terminals,
            rewards: floats(
                "replay_rewards.f32",
                if meta.stored_rewards { n } else { 0 },
            )?,
            next: meta.next,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn rows(from: usize, n: usize) -> Batch {
        let mut b = Batch::new(1, 1);
        for i in from..from + n {
            let x = i as f32;
            b.push(&[x], &[-x], &[x + 0.5], i % 4 == 3);
        }
        b
    }

    #[test]
    fn the_ring_keeps_the_newest_rows_and_round_trips() {
        let mut buf = ReplayBuffer::new(5, 1, 1);
        buf.push(&rows(0, 3), Some(&[0.0, 1.0, 2.0])).unwrap();
        buf.push(&rows(3, 4), Some(&[3.0, 4.0, 5.0, 6.0])).unwrap();
        assert_eq!(buf.len(), 5);
        // Rows 0 and 1 were overwritten by 5 and 6.
        let mut kept: Vec<f32> = buf.observations.clone();
        kept.sort_by(f32::total_cmp);
        assert_eq!(kept, vec![2.0, 3.0, 4.0, 5.0, 6.0]);
        let mut rng = rand_pcg::Pcg64::seed_from_u64(0);
        let (b, r) = buf.sample(50, &mut rng);
        let r = r.unwrap();
        for (i, &reward) in r.iter().enumerate() {
            let x = b.observation(i)[0];
            assert_eq!(
                (b.action(i)[0], b.next_observation(i)[0], reward),
                (-x, x + 0.5, x)
            );
            assert_eq!(b.terminals[i], x as usize % 4 == 3);
        }
        assert!(
            buf.push(&rows(7, 1), None).is_err(),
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
