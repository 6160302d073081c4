//! The `RewardModel` plugin family: what an imitation learner optimises instead of the environment's
//! reward.
//!
//! A reward model scores (s, a) pairs. A learned one (an auto-encoder or a discriminator, trained
//! adversarially) also updates from equal-sized expert and policy batches; an offline one (PWIL) is
//! fixed by the demonstrations and only walks each episode. The trainer never lets a reward model see
//! the environment's reward.

use crate::dataset::Dataset;
use crate::env::EnvSpec;
use crate::optimizer::{Rollout, Stats};
use anyhow::Result;
use std::path::Path;

/// Transitions as plain rows: observations, actions, next observations and whether the next
/// observation is terminal.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Batch {
    pub obs_dim: usize,
    pub act_dim: usize,
    /// (len, obs_dim), row-major.
    pub observations: Vec<f32>,
    /// (len, act_dim).
    pub actions: Vec<f32>,
    /// (len, obs_dim): the observation after the action (for potential shaping).
    pub next_observations: Vec<f32>,
    /// The episode terminated at this step (its next observation has no value).
    pub terminals: Vec<bool>,
}

impl Batch {
    pub fn new(obs_dim: usize, act_dim: usize) -> Self {
        Self {
            obs_dim,
            act_dim,
            ..Self::default()
        }
    }

    pub fn len(&self) -> usize {
        self.terminals.len()
    }

    pub fn is_empty(&self) -> bool {
        self.terminals.is_empty()
    }

    pub fn observation(&self, row: usize) -> &[f32] {
        &self.observations[row * self.obs_dim..(row + 1) * self.obs_dim]
    }

    pub fn action(&self, row: usize) -> &[f32] {
        &self.actions[row * self.act_dim..(row + 1) * self.act_dim]
    }

    pub fn next_observation(&self, row: usize) -> &[f32] {
        &self.next_observations[row * self.obs_dim..(row + 1) * self.obs_dim]
    }

    pub fn push(&mut self, obs: &[f32], act: &[f32], next_obs: &[f32], terminal: bool) {
        self.observations.extend_from_slice(obs);
        self.actions.extend_from_slice(act);
        self.next_observations.extend_from_slice(next_obs);
        self.terminals.push(terminal);
    }

    /// The given rows of this batch, in the given order.
    pub fn select(&self, rows: impl IntoIterator<Item = usize>) -> Self {
        let mut b = Self::new(self.obs_dim, self.act_dim);
        for i in rows {
            b.push(
                self.observation(i),
                self.action(i),
                self.next_observation(i),
                self.terminals[i],
            );
        }
        b
    }

    /// Appends another batch's rows (of the same dimensions).
    pub fn append(&mut self, other: &Batch) {
        assert_eq!(
            (self.obs_dim, self.act_dim),
            (other.obs_dim, other.act_dim),
            "appending a batch of other dimensions"
        );
        self.observations.extend_from_slice(&other.observations);
        self.actions.extend_from_slice(&other.actions);
        self.next_observations
            .extend_from_slice(&other.next_observations);
        self.terminals.extend_from_slice(&other.terminals);
    }

    /// The given rows of a dataset.
    pub fn from_dataset(data: &Dataset, rows: impl IntoIterator<Item = usize>) -> Self {
        let (o, a) = (data.obs_dim, data.act_dim);
        let mut b = Self::new(o, a);
        for i in rows {
            b.push(
                &data.observations[i * o..(i + 1) * o],
                &data.actions[i * a..(i + 1) * a],
                &data.next_observations[i * o..(i + 1) * o],
                data.terminals[i],
            );
        }
        b
    }

    /// The given rows of a rollout. The next observation of a row is the following row of the same
    /// copy, or where the episode ended (a termination or a time-out) its last observation, as the
    /// demonstrations record it.
    pub fn from_rollout(r: &Rollout, rows: impl IntoIterator<Item = usize>) -> Self {
        let mut b = Self::new(r.obs_dim, r.act_dim);
        let n = r.num_envs;
        for row in rows {
            let (t, e) = (row / n, row % n);
            let next: &[f32] = if let Some(last) = r.final_observations.get(&row) {
                last
            } else if t + 1 < r.steps {
                r.observation(row + n)
            } else {
                &r.last_observations[e * r.obs_dim..(e + 1) * r.obs_dim]
            };
            b.push(r.observation(row), r.action(row), next, r.terminated[row]);
        }
        b
    }

    /// Every row of a rollout, in its time-major order.
    pub fn from_rollout_all(r: &Rollout) -> Self {
        Self::from_rollout(r, 0..r.len())
    }

    /// The (obs, act) rows side by side, (len, obs_dim + act_dim).
    pub fn concatenated(&self) -> Vec<f32> {
        let mut x = Vec::with_capacity(self.len() * (self.obs_dim + self.act_dim));
        for i in 0..self.len() {
            x.extend_from_slice(self.observation(i));
            x.extend_from_slice(self.action(i));
        }
        x
    }
}

pub trait RewardModel: Send {
    /// The learner's reward of each row. For a learned model a function of the transition alone
    /// (Markov), so the trainer may ask again at any time (say, for rows of a replay buffer, after
    /// the model's latest update). An [`episodic`](Self::episodic) model scores the batch as one
    /// episode from its first row (analyses use that).
    fn reward(&mut self, batch: &Batch) -> Result<Vec<f32>>;

    /// A reward that depends on the episode so far (PWIL), scored at collection through
    /// [`EpisodicReward`]; None (the default) for a Markov reward.
    fn episodic(&mut self) -> Option<&mut dyn EpisodicReward> {
        None
    }

    /// Whether [`update`](Self::update) learns anything (false for offline rewards).
    fn is_learned(&self) -> bool {
        true
    }

    /// One update on an expert batch and a policy batch of the same size.
    fn update(&mut self, expert: &Batch, policy: &Batch) -> Result<Stats>;

    /// Learning from the demonstrations alone, once before the adversarial loop (an auto-encoder's
    /// reconstruction of the expert data, say); returns statistics of it. Default: nothing.
    fn pretrain(&mut self, _expert: &Dataset) -> Result<Stats> {
        Ok(Stats::new())
    }

    /// The model's analysis hooks, if it has them (t-SNE of its latent space).
    fn inspect(&mut self) -> Option<&mut dyn Inspect> {
        None
    }

    /// Writes the model (and its optimiser state) into `dir`.
    fn save(&self, dir: &Path) -> Result<()>;

    /// Restores what [`save`](Self::save) wrote.
    fn load(&mut self, dir: &Path) -> Result<()>;
}

/// A reward that depends on the episode so far (PWIL's coupling with the demonstrations): it cannot
/// rescore a row out of its episode, so the trainer scores each rollout once, at collection, in
/// sampling order, and keeps the rewards.
pub trait EpisodicReward {
    /// The rewards of a rollout, in its time-major row order, walking each copy's steps in order;
    /// an episode that runs on from the previous rollout continues where it stopped.
    fn relabel(&mut self, rollout: &Rollout) -> Result<Vec<f32>>;
}

/// The rewards of a fresh rollout: walked in order by an episodic model, else row by row.
pub fn relabel(model: &mut dyn RewardModel, rollout: &Rollout) -> Result<Vec<f32>> {
    if let Some(episodic) = model.episodic() {
        return episodic.relabel(rollout);
    }
    model.reward(&Batch::from_rollout_all(rollout))
}

/// A reward model's optional analysis hooks (see [`RewardModel::inspect`]).
pub trait Inspect {
    /// The representation the model scores from (a learned model's first hidden layer), row-major
    /// (len, dim), and `dim`. For analyses (t-SNE).
    fn latent(&mut self, batch: &Batch) -> Result<(Vec<f32>, usize)>;
}

/// What a reward model is built from.
pub struct RewardContext<'a> {
    pub spec: &'a EnvSpec,
    /// The (possibly noised) demonstrations.
    pub expert: &'a Dataset,
    pub seed: u64,
}

/// The config of a reward model, selected by `kind` in the `[reward]` section.
#[typetag::serde(tag = "kind")]
pub trait RewardConfig: Send + Sync + std::fmt::Debug {
    /// Checks the settings (and their combination) before anything runs; the message names the
    /// offending key.
    fn validate(&self) -> Result<()> {
        Ok(())
    }

    fn build(&self, ctx: &RewardContext) -> Result<Box<dyn RewardModel>>;
}

impl crate::registry::PluginFamily for dyn RewardConfig {
    const NAME: &'static str = "reward";
    const DESCRIPTION: &'static str = "reward models for imitation";
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rollout_rows_find_their_next_observation() {
        // Two copies, three steps; copy 0 times out at step 1, copy 1 terminates at step 0.
        let obs: Vec<f32> = (0..6).map(|i| i as f32).collect();
        let r = Rollout {
            num_envs: 2,
            steps: 3,
            obs_dim: 1,
            act_dim: 1,
            observations: obs.clone(),
            actions: obs.iter().map(|x| -x).collect(),
            rewards: vec![0.0; 6],
            env_rewards: vec![0.0; 6],
            terminated: vec![false, true, false, false, false, false],
            truncated: vec![false, false, true, false, false, false],
            final_observations: [(1, vec![7.0]), (2, vec![42.0])].into_iter().collect(),
            last_observations: vec![10.0, 11.0],
            episodes: Vec::new(),
        };
        let b = Batch::from_rollout_all(&r);
        // The termination's next observation is the real terminal one (7), as in datasets.
        assert_eq!(b.next_observations, vec![2.0, 7.0, 42.0, 5.0, 10.0, 11.0]);
        assert_eq!(b.terminals, vec![false, true, false, false, false, false]);
        assert_eq!(b.action(3), &[-3.0]);
        assert_eq!(b.concatenated()[..4], [0.0, -0.0, 1.0, -1.0]);
    }

    #[test]
    fn select_and_append_keep_rows_whole() {
        let mut a = Batch::new(2, 1);
        for i in 0..3 {
            let x = i as f32;
            a.push(&[x, x + 0.5], &[-x], &[x + 1.0, x + 1.5], i == 2);
        }
        let picked = a.select([2, 0]);
        assert_eq!(picked.observations, vec![2.0, 2.5, 0.0, 0.5]);
        assert_eq!(picked.next_observation(0), &[3.0, 3.5]);
        assert_eq!(picked.terminals, vec![true, false]);
        let mut joined = picked.clone();
        joined.append(&a.select([1]));
        assert_eq!(joined.len(), 3);
        assert_eq!(joined.action(2), &[-1.0]);
        assert_eq!(joined.select([0, 1]), picked);
    }
}
