//! The `RewardModel` plugin family: what an imitation learner optimises instead of the environment's
//! reward.
//!
//! A reward model scores transitions ((s, a) pairs, or states alone for state-only imitation). A learned one (an auto-encoder or a discriminator, trained
//! adversarially) also updates from equal-sized expert and policy batches; an offline one (PWIL) is
//! fixed by the demonstrations and only walks each episode. The trainer never lets a reward model see
//! the environment's reward.

use crate::dataset::Dataset;
use crate::env::EnvSpec;
use crate::optimizer::{Rollout, Stats};
use crate::policy::Policy;
use crate::transition::Transitions;
use anyhow::{Context, Result};
use std::path::Path;

/// A reward for imitation: scores rows and, if learned, updates from expert and policy batches.
pub trait RewardModel: Send {
    /// The learner's reward of each row. For a learned model a function of the transition alone
    /// (Markov), so the trainer may ask again at any time (say, for rows of a replay buffer, after
    /// the model's latest update). An [`episodic`](Self::episodic) model scores the batch as one
    /// episode from its first row (analyses use that).
    fn reward(&mut self, batch: &Transitions) -> Result<Vec<f32>>;

    /// A reward that depends on the episode so far (PWIL), scored at collection through
    /// [`EpisodicReward`]; None (the default) for a Markov reward.
    fn episodic(&mut self) -> Option<&mut dyn EpisodicReward> {
        None
    }

    /// Whether [`reward`](Self::reward) and [`update`](Self::update) read the rows' `log_probs`
    /// (log pi(a|s) under the learner's current policy, which the trainer fills in: AIRL).
    fn needs_log_probs(&self) -> bool {
        false
    }

    /// Whether [`update`](Self::update) learns anything (false for offline rewards).
    fn is_learned(&self) -> bool {
        true
    }

    /// One update on an expert batch and a policy batch of the same size.
    fn update(&mut self, expert: &Transitions, policy: &Transitions) -> Result<Stats>;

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

/// The rewards of a fresh rollout: walked in order by an episodic model, else row by row (see
/// [`score`]).
pub fn relabel(
    model: &mut dyn RewardModel,
    rollout: &Rollout,
    policy: &mut dyn Policy,
) -> Result<Vec<f32>> {
    if let Some(episodic) = model.episodic() {
        return episodic.relabel(rollout);
    }
    score(model, &rollout.transitions, policy)
}

/// A Markov model's rewards of `rows`, with log pi(a|s) under `policy` filled in first if the model
/// reads it and the rows lack it.
pub fn score(
    model: &mut dyn RewardModel,
    rows: &Transitions,
    policy: &mut dyn Policy,
) -> Result<Vec<f32>> {
    if model.needs_log_probs() && !rows.has_log_probs() {
        let mut rows = rows.clone();
        fill_log_probs(&mut rows, policy)?;
        return model.reward(&rows);
    }
    model.reward(rows)
}

/// Sets `rows.log_probs` to log pi(a|s) under `policy`.
pub fn fill_log_probs(rows: &mut Transitions, policy: &mut dyn Policy) -> Result<()> {
    rows.log_probs = policy
        .log_prob(&rows.observations, &rows.actions)
        .context("this reward model reads log pi(a|s), and the learner's policy has no density")?;
    Ok(())
}

/// A reward model's optional analysis hooks (see [`RewardModel::inspect`]).
pub trait Inspect {
    /// The representation the model scores from (a learned model's first hidden layer), row-major
    /// (len, dim), and `dim`. For analyses (t-SNE).
    fn latent(&mut self, batch: &Transitions) -> Result<(Vec<f32>, usize)>;

    /// The reward as plain arrays and metadata (`aeirl export --reward`): everything that turns a
    /// transition into the reward [`RewardModel::reward`] gives, for a reader outside aeirl
    /// (`scripts/load_reward.py`). The default: not exportable, saying so.
    fn export_reward(&mut self) -> Result<crate::export::ArrayExport> {
        anyhow::bail!(
            "this reward model has no export (its plugin does not write it as plain arrays)"
        )
    }
}

/// What a reward model is built from.
pub struct RewardContext<'a> {
    /// The task.
    pub spec: &'a EnvSpec,
    /// The (possibly noised) demonstrations.
    pub expert: &'a Dataset,
    /// The run's seed, for the model's own randomness (its initialisation, say).
    pub seed: u64,
    /// The learner's discount factor, if it has one (for AIRL's potential shaping).
    pub discount: Option<f32>,
}

/// The config of a reward model, selected by `kind` in the `[reward]` section.
#[typetag::serde(tag = "kind")]
pub trait RewardConfig: Send + Sync + std::fmt::Debug {
    /// Checks the settings (and their combination) before anything runs; the message names the
    /// offending key.
    fn validate(&self) -> Result<()> {
        Ok(())
    }

    /// Builds the model for `ctx`'s task and demonstrations.
    fn build(&self, ctx: &RewardContext) -> Result<Box<dyn RewardModel>>;

    /// Whether the model learns from demonstrations (true, the default); a model that does not
    /// (a reward frozen from an earlier run) is built from an empty dataset of the task's widths,
    /// and the run loads none.
    fn needs_demonstrations(&self) -> bool {
        true
    }

    /// Whether the model reads the demonstrations' actions (true, the default). A model that does
    /// not can learn from state-only demonstrations (a dataset without `actions`); the trainer
    /// refuses to build one that does from such a dataset.
    fn reads_expert_actions(&self) -> bool {
        true
    }
}

impl crate::registry::PluginFamily for dyn RewardConfig {
    const NAME: &'static str = "reward";
    const DESCRIPTION: &'static str = "reward models for imitation";
}
