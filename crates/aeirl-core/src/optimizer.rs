//! The `PolicyOptimizer` plugin family: a learner that owns its policy (and value functions), on-policy
//! (fresh rollouts) or off-policy (minibatches of a replay buffer), as its [`Schedule`] says.
//!
//! The optimiser never sees the environment: the sampler ([`crate::sampler`]) asks it for actions, and
//! hands it a [`Rollout`] whose `rewards` come from whoever trains it (the environment's reward for
//! experts, a learned reward model for imitation). The ground truth travels along in `env_rewards`
//! for logging only.

use crate::env::EnvSpec;
use crate::policy::Policy;
use anyhow::Result;
use std::collections::BTreeMap;
use std::path::Path;

/// One finished episode, as the environment scored it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpisodeStat {
    pub ret: f64,
    pub len: usize,
}

/// On-policy experience of `num_envs` copies over `steps` steps, time-major: row `t * num_envs + e` is
/// copy `e` at step `t`.
#[derive(Clone, Debug, Default)]
pub struct Rollout {
    pub num_envs: usize,
    pub steps: usize,
    pub obs_dim: usize,
    pub act_dim: usize,
    /// The observations acted on, (steps * num_envs, obs_dim).
    pub observations: Vec<f32>,
    /// The actions as the policy sampled them (before clipping to the bounds), (rows, act_dim).
    pub actions: Vec<f32>,
    /// The learner's reward of each row.
    pub rewards: Vec<f32>,
    /// The environment's reward of each row (evaluation only; never a learning signal).
    pub env_rewards: Vec<f32>,
    pub terminated: Vec<bool>,
    pub truncated: Vec<bool>,
    /// For rows whose episode ended (terminated or truncated): the episode's last observation (a
    /// time-out's value is bootstrapped from it; a termination's is a transition's real s').
    pub final_observations: BTreeMap<usize, Vec<f32>>,
    /// The observation of each copy after the last step, (num_envs, obs_dim).
    pub last_observations: Vec<f32>,
    /// Episodes that finished during this rollout.
    pub episodes: Vec<EpisodeStat>,
}

impl Rollout {
    pub fn len(&self) -> usize {
        self.rewards.len()
    }

    pub fn is_empty(&self) -> bool {
        self.rewards.is_empty()
    }

    pub fn observation(&self, row: usize) -> &[f32] {
        &self.observations[row * self.obs_dim..(row + 1) * self.obs_dim]
    }

    pub fn action(&self, row: usize) -> &[f32] {
        &self.actions[row * self.act_dim..(row + 1) * self.act_dim]
    }
}

/// Named statistics of an update (`loss/value`, `kl`, ...), for logs and metrics files.
pub type Stats = BTreeMap<String, f64>;

/// How a learner wants its experience collected.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Schedule {
    /// A fresh rollout of (at least) `steps_per_update` env steps before each update (TRPO, PPO):
    /// [`PolicyOptimizer::update`].
    OnPolicy { steps_per_update: usize },
    /// Minibatches of a replay buffer ([`PolicyOptimizer::update_batch`]), see [`OffPolicy`].
    OffPolicy(OffPolicy),
}

/// The schedule of an off-policy learner (SAC and the like).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct OffPolicy {
    /// Transitions the replay buffer keeps (the oldest go first).
    pub buffer_capacity: usize,
    /// Env steps taken with uniformly random actions before the first update.
    pub warmup_steps: usize,
    /// Env steps (all copies together) between two update phases.
    pub update_every: usize,
    /// Gradient steps per update phase, each on its own minibatch.
    pub gradient_steps: usize,
    /// Transitions per minibatch.
    pub batch_size: usize,
}

/// A learner: it owns its policy (and whatever else it learns: value functions, normalisers) and
/// updates them from experience.
pub trait PolicyOptimizer: Send {
    /// The experience each update needs.
    fn schedule(&self) -> Schedule;

    /// The policy it learns, to act with (sampling, evaluation, datasets).
    fn policy(&mut self) -> &mut dyn Policy;

    /// An on-policy learner's update on a fresh `rollout` (whose `rewards` the trainer filled).
    fn update(&mut self, _rollout: &Rollout) -> Result<Stats> {
        anyhow::bail!(
            "this learner is off-policy: it learns from replay minibatches (update_batch)"
        )
    }

    /// An off-policy learner's gradient step on a replay minibatch: `batch` (with real next
    /// observations, `terminals` the terminations only) and the reward of each row, which the
    /// trainer computed just now (a learned reward relabels every minibatch with its latest state).
    fn update_batch(&mut self, _batch: &crate::reward::Batch, _rewards: &[f32]) -> Result<Stats> {
        anyhow::bail!("this learner is on-policy: it learns from fresh rollouts (update)")
    }

    /// Writes the policy, value function, normaliser and optimiser state into `dir`.
    fn save(&self, dir: &Path) -> Result<()>;

    /// Restores what [`save`](Self::save) wrote.
    fn load(&mut self, dir: &Path) -> Result<()>;

    /// The L2 norm of each parameter group (for analyses), e.g. `policy`, `value`.
    fn weight_norms(&self) -> Stats {
        Stats::new()
    }

    /// The policy as a target of behaviour cloning, if this optimiser's policy can be trained on
    /// demonstrated actions.
    fn cloning(&mut self) -> Option<&mut dyn CloningTarget> {
        None
    }
}

/// A policy trained by supervised learning on (observation, action) pairs: behaviour cloning.
pub trait CloningTarget {
    /// Sets the observation normaliser from the demonstrations (before the first step).
    fn fit_normalizer(&mut self, observations: &[f32]);

    /// One Adam step of `loss` on a minibatch of rows; returns the loss before the step.
    fn clone_step(
        &mut self,
        observations: &[f32],
        actions: &[f32],
        loss: crate::imitation::BcLoss,
        lr: f64,
    ) -> Result<f64>;
}

/// The config of a policy optimiser, selected by `kind` in the `[optimizer]` section.
#[typetag::serde(tag = "kind")]
pub trait OptimizerConfig: Send + Sync + std::fmt::Debug {
    /// Builds the optimiser (fresh networks) for a task.
    fn build(&self, spec: &EnvSpec, seed: u64) -> Result<Box<dyn PolicyOptimizer>>;
}

impl crate::registry::PluginFamily for dyn OptimizerConfig {
    const NAME: &'static str = "optimizer";
    const DESCRIPTION: &'static str = "policy optimisers";
}
