//! The reward model's side of an iteration: scoring rows for the learner (relabelling), and the
//! `d_steps` adversarial updates on policy samples against as many expert rows. On- and off-policy
//! training share it; they differ only in where the policy samples come from ([`PolicySamples`]).

use crate::replay::ReplayBuffer;
use crate::run::{LoopState, Run};
use aeirl_core::dataset::Dataset;
use aeirl_core::imitation::{self, Minibatches, RowSampler};
use aeirl_core::reward::fill_log_probs;
use aeirl_core::{Rollout, Transitions};
use anyhow::{Context, Result};
use rand_distr::Distribution;
use std::collections::BTreeMap;

/// Where the reward model's policy samples come from.
pub(crate) enum PolicySamples<'a> {
    /// The recent rollouts pooled: minibatches without replacement (`imitation.minibatches`).
    Recent {
        pool: Box<Transitions>,
        epochs: RowSampler,
    },
    /// Uniform draws from a replay buffer.
    Replay(&'a ReplayBuffer),
}

impl<'a> PolicySamples<'a> {
    /// The pool of the given rollouts' rows.
    pub(crate) fn recent<'r>(rollouts: impl IntoIterator<Item = &'r Transitions>) -> Self {
        let mut rollouts = rollouts.into_iter();
        let mut pool = rollouts.next().cloned().unwrap_or_default();
        for r in rollouts {
            pool.append(r);
        }
        let epochs = RowSampler::new(pool.len(), Minibatches::Epochs);
        Self::Recent {
            pool: Box::new(pool),
            epochs,
        }
    }

    fn is_empty(&self) -> bool {
        match self {
            Self::Recent { pool, .. } => pool.is_empty(),
            Self::Replay(buffer) => buffer.is_empty(),
        }
    }

    /// Up to `n` rows (a pool smaller than `n` gives all of its rows).
    fn draw(
        &mut self,
        n: usize,
        minibatches: Minibatches,
        rng: &mut rand_pcg::Pcg64,
    ) -> Transitions {
        match self {
            Self::Recent { pool, epochs } => {
                let n = n.min(pool.len());
                let order = match minibatches {
                    Minibatches::Independent => {
                        let mut order = imitation::shuffled(pool.len(), rng);
                        order.truncate(n);
                        order
                    }
                    Minibatches::Epochs => epochs.draw(n, rng),
                };
                pool.select(order)
            }
            Self::Replay(buffer) => buffer.sample(n, rng).unscored(),
        }
    }
}

impl Run {
    /// The learned reward of `rows` (log pi(a|s) under the current policy filled in if the model
    /// reads it), checked for NaN and infinity.
    pub(crate) fn score_rows(&mut self, rows: &Transitions, what: &str) -> Result<Vec<f32>> {
        let model = self.reward.as_mut().expect("scoring needs a reward model");
        let rewards = aeirl_core::reward::score(model.as_mut(), rows, self.learner.policy());
        self.checked_reward(rewards, what)
    }

    /// The learned reward of a fresh rollout (walked in order by an episodic model, else scored row
    /// by row as in [`score_rows`](Self::score_rows)), checked for NaN and infinity.
    pub(crate) fn relabel_rollout(&mut self, rollout: &Rollout) -> Result<Vec<f32>> {
        let model = self
            .reward
            .as_mut()
            .expect("relabelling needs a reward model");
        let rewards = aeirl_core::reward::relabel(model.as_mut(), rollout, self.learner.policy());
        self.checked_reward(rewards, "relabelling")
    }

    /// `rewards`, or the error of `what` at this iteration: the scoring's own, or the divergence
    /// guard's at the first value that is not finite.
    fn checked_reward(&self, rewards: Result<Vec<f32>>, what: &str) -> Result<Vec<f32>> {
        let it = self.state.iteration + 1;
        let rewards = rewards.with_context(|| format!("iteration {it}: {what}"))?;
        self.guard.values(it, "the learned reward", rewards)
    }

    /// The reward model's `d_steps` updates, each on policy samples against as many expert rows
    /// (whose actions get the policy's exploration noise when matching is on).
    pub(crate) fn update_reward(
        &mut self,
        lp: &mut LoopState,
        data: &Dataset,
        mut samples: PolicySamples<'_>,
        row: &mut BTreeMap<String, f64>,
    ) -> Result<()> {
        let it = self.state.iteration + 1;
        let imitation = &self.config.imitation;
        let (Some(model), Some(expert_rows)) = (self.reward.as_mut(), lp.expert_rows.as_mut())
        else {
            return Ok(());
        };
        if !model.is_learned() || samples.is_empty() {
            return Ok(());
        }
        let exploration_std = if imitation.match_exploration_noise {
            let policy_std = self.learner.policy().exploration_std().context(
                "imitation.match_exploration_noise needs an optimiser with Gaussian exploration noise",
            )?;
            let std = imitation::matched_action_noise(&policy_std, lp.demo_sigma);
            row.insert(
                "reward/expert_action_noise".into(),
                std.iter().map(|&x| x as f64).sum::<f64>() / std.len().max(1) as f64,
            );
            Some(std)
        } else {
            None
        };
        let rng = &mut lp.rng;
        for _ in 0..imitation.d_steps {
            let mut policy = samples.draw(imitation.reward_batch, imitation.minibatches, rng);
            let mut expert = Transitions::from_dataset(data, expert_rows.draw(policy.len(), rng));
            if let Some(std) = &exploration_std {
                for (i, a) in expert.actions.iter_mut().enumerate() {
                    let z: f32 = rand_distr::StandardNormal.sample(rng);
                    *a += std[i % std.len()] * z;
                }
            }
            if model.needs_log_probs() {
                fill_log_probs(&mut policy, self.learner.policy())?;
                fill_log_probs(&mut expert, self.learner.policy())?;
            }
            let stats = model.update(&expert, &policy);
            row.extend(self.guard.stats(it, "reward-model update", stats)?);
        }
        Ok(())
    }
}
