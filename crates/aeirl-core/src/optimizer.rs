//! The `PolicyOptimizer` plugin family: a learner that owns its policy (and value functions), on-policy
//! (fresh rollouts) or off-policy (minibatches of a replay buffer), as its [`Schedule`] says.
//!
//! The optimiser never sees the environment: the trainer's sampler asks it for actions, and
//! hands it a [`Rollout`] whose `rewards` come from whoever trains it (the environment's reward for
//! experts, a learned reward model for imitation). The ground truth travels along in `env_rewards`
//! for logging only.

use crate::env::EnvSpec;
use crate::policy::Policy;
use crate::transition::Transitions;
use anyhow::Result;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// One finished episode, as the environment scored it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpisodeStat {
    /// The episode's undiscounted environment return.
    pub ret: f64,
    /// Its length in steps.
    pub len: usize,
}

/// On-policy experience of `num_envs` copies over `steps` steps, time-major: row `t * num_envs + e` is
/// copy `e` at step `t`.
#[derive(Clone, Debug, Default)]
pub struct Rollout {
    /// The copies stepped together (rows per step).
    pub num_envs: usize,
    /// The steps each copy took (rows: `num_envs * steps`).
    pub steps: usize,
    /// The rows. Actions as the policy sampled them (before clipping to the bounds); each row's
    /// next observation is the following step's, or where the episode ended its last one (a
    /// time-out's value is bootstrapped from it; a termination's is the real terminal s').
    /// `rewards` is empty as collected; whoever trains the learner fills it (the environment's
    /// reward for experts, a learned reward model's for imitation).
    pub transitions: Transitions,
    /// The environment's reward of each row (evaluation only; never a learning signal).
    pub env_rewards: Vec<f32>,
    /// Episodes that finished during this rollout.
    pub episodes: Vec<EpisodeStat>,
}

impl Rollout {
    /// The number of rows.
    pub fn len(&self) -> usize {
        self.transitions.len()
    }

    /// Whether it has no rows.
    pub fn is_empty(&self) -> bool {
        self.transitions.is_empty()
    }

    /// The learner's rewards (filled by the trainer before an update).
    pub fn rewards(&self) -> &[f32] {
        &self.transitions.rewards
    }

    /// The rollout scored by the environment's reward (reinforcement learning).
    pub fn with_env_rewards(mut self) -> Self {
        self.transitions.rewards = self.env_rewards.clone();
        self
    }

    /// An error unless every row is scored (for a learner to call before it learns).
    pub fn check_scored(&self) -> Result<()> {
        anyhow::ensure!(
            self.transitions.rewards.len() == self.len(),
            "the rollout is unscored ({} rewards for {} rows): fill rollout.transitions.rewards (with_env_rewards for the environment's)",
            self.transitions.rewards.len(),
            self.len()
        );
        Ok(())
    }
}

/// Named statistics of an update (`loss/value`, `kl`, ...), for logs and metrics files.
pub type Stats = BTreeMap<String, f64>;

/// How a learner wants its experience collected ([`Learner::schedule`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Schedule {
    /// A fresh rollout of (at least) `steps_per_update` env steps before each update (TRPO, PPO):
    /// [`OnPolicyOptimizer::update`].
    OnPolicy {
        /// Env steps (all copies together) before each update; the trainer rounds them up to a
        /// whole number of steps of every copy.
        steps_per_update: usize,
    },
    /// Minibatches of a replay buffer ([`OffPolicyOptimizer::update_batch`]), see [`OffPolicy`].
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
/// updates them from experience. This is the part every learner shares; how it learns is one of two
/// sub-traits, [`OnPolicyOptimizer`] (fresh rollouts) or [`OffPolicyOptimizer`] (replay
/// minibatches), and a config builds a [`Learner`] that says which, so that a learner can only be
/// driven by the schedule it was written for.
pub trait PolicyOptimizer: Send {
    /// The discount factor of the return it maximises, if it has one.
    fn discount(&self) -> Option<f32> {
        None
    }

    /// The policy it learns, to act with (sampling, evaluation, datasets).
    fn policy(&mut self) -> &mut dyn Policy;

    /// Writes the policy, value function, normaliser and optimiser state into `dir`.
    fn save(&self, dir: &Path) -> Result<()>;

    /// Restores what [`save`](Self::save) wrote.
    fn load(&mut self, dir: &Path) -> Result<()>;

    /// Writes what acting needs (the policy and its observation normaliser) into `dir`: a policy
    /// snapshot, without the resume state (value function, optimisers). Default: everything.
    fn save_policy(&self, dir: &Path) -> Result<()> {
        self.save(dir)
    }

    /// Restores a policy from [`save_policy`](Self::save_policy)'s files (or [`save`](Self::save)'s,
    /// which include them): enough to act, not to resume learning.
    fn load_policy(&mut self, dir: &Path) -> Result<()> {
        self.load(dir)
    }

    /// What can be read off its parameters (weight norms, the policy as plain arrays), if this
    /// learner offers it.
    fn inspect(&self) -> Option<&dyn InspectLearner> {
        None
    }

    /// The policy as a target of behaviour cloning, if this optimiser's policy can be trained on
    /// demonstrated actions.
    fn cloning(&mut self) -> Option<&mut dyn CloningTarget> {
        None
    }
}

/// What can be read off a learner's parameters ([`PolicyOptimizer::inspect`]): for analyses and
/// for use outside aeirl.
pub trait InspectLearner {
    /// The L2 norm of each parameter group (for analyses), e.g. `weights/policy`, `weights/value`.
    fn weight_norms(&self) -> Stats;

    /// The policy as plain arrays (what acting in its mode needs: networks, normaliser).
    fn export_policy(&self) -> crate::export::ArrayExport;
}

/// The loss behaviour cloning minimises (`imitation.bc.loss`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CloningLoss {
    /// Negative log-likelihood of the expert action under the Gaussian policy (mean and log-std).
    #[default]
    Gaussian,
    /// Squared error of the policy's mean (log-std untouched).
    Mse,
    /// The authors' (OpenAI baselines'): the mean squared error between the expert action and the
    /// policy's reparameterised sample, mean + sigma * noise, over rows and dimensions; its gradient
    /// also drives sigma towards 0.
    #[serde(rename = "sample-mse")]
    SampleMse,
}

/// A learner that updates on fresh rollouts of its current policy (TRPO, PPO).
pub trait OnPolicyOptimizer: PolicyOptimizer {
    /// Env steps (all copies together, at least) of the rollout each update takes.
    fn steps_per_update(&self) -> usize;

    /// The update on a fresh `rollout` (whose `rewards` the trainer filled).
    fn update(&mut self, rollout: &Rollout) -> Result<Stats>;
}

/// A learner that updates on minibatches of a replay buffer (SAC and the like).
pub trait OffPolicyOptimizer: PolicyOptimizer {
    /// Its buffer, warm-up and update cadence.
    fn schedule(&self) -> OffPolicy;

    /// One gradient step on a replay minibatch, scored: each row's `rewards` entry was computed
    /// just now (a learned reward relabels every minibatch with its latest state); `terminated`
    /// rows have no next value, `truncated` ones do.
    fn update_batch(&mut self, batch: &Transitions) -> Result<Stats>;
}

/// A built learner, of one of the two kinds. It dereferences to the shared [`PolicyOptimizer`]
/// part (`learner.policy()`, `learner.save(dir)`).
pub enum Learner {
    /// Learns from fresh rollouts.
    OnPolicy(Box<dyn OnPolicyOptimizer>),
    /// Learns from replay minibatches.
    OffPolicy(Box<dyn OffPolicyOptimizer>),
}

impl Learner {
    /// An on-policy learner.
    pub fn on_policy(learner: impl OnPolicyOptimizer + 'static) -> Self {
        Self::OnPolicy(Box::new(learner))
    }

    /// An off-policy learner.
    pub fn off_policy(learner: impl OffPolicyOptimizer + 'static) -> Self {
        Self::OffPolicy(Box::new(learner))
    }

    /// The experience its updates need.
    pub fn schedule(&self) -> Schedule {
        match self {
            Self::OnPolicy(l) => Schedule::OnPolicy {
                steps_per_update: l.steps_per_update(),
            },
            Self::OffPolicy(l) => Schedule::OffPolicy(l.schedule()),
        }
    }

    /// Whether it learns from a replay buffer.
    pub fn is_off_policy(&self) -> bool {
        matches!(self, Self::OffPolicy(_))
    }
}

impl std::ops::Deref for Learner {
    type Target = dyn PolicyOptimizer;

    fn deref(&self) -> &Self::Target {
        match self {
            Self::OnPolicy(l) => l.as_ref(),
            Self::OffPolicy(l) => l.as_ref(),
        }
    }
}

impl std::ops::DerefMut for Learner {
    fn deref_mut(&mut self) -> &mut Self::Target {
        match self {
            Self::OnPolicy(l) => l.as_mut(),
            Self::OffPolicy(l) => l.as_mut(),
        }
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
        loss: CloningLoss,
        lr: f64,
    ) -> Result<f64>;
}

/// The config of a policy optimiser, selected by `kind` in the `[optimizer]` section.
#[typetag::serde(tag = "kind")]
pub trait OptimizerConfig: Send + Sync + std::fmt::Debug {
    /// Checks the values' ranges (keys named under `optimizer`), before anything is built.
    fn validate(&self) -> Result<()> {
        Ok(())
    }

    /// Builds the optimiser (fresh networks) for a task.
    fn build(&self, spec: &EnvSpec, seed: u64) -> Result<Learner>;
}

impl crate::registry::PluginFamily for dyn OptimizerConfig {
    const NAME: &'static str = "optimizer";
    const DESCRIPTION: &'static str = "policy optimisers";
}
