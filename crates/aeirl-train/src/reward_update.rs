//! The reward model's side of an iteration: scoring rows for the learner (relabelling), and the
//! `d_steps` adversarial updates on policy samples against as many expert rows. On- and off-policy
//! training share it; they differ only in where the policy samples come from ([`PolicySamples`]).

use crate::guard::Guard;
use crate::imitation::{self, ImitationConfig, Minibatches, RowSampler};
use crate::replay::ReplayBuffer;
use crate::run::{Collected, LoopState, Run};
use crate::sampler::Sampler;
use aeirl_core::dataset::Dataset;
use aeirl_core::reward::{RewardModel, fill_log_probs};
use aeirl_core::{Policy, Rollout, Stats, Transitions};
use anyhow::{Context, Result};
use rand_distr::Distribution;
use std::collections::BTreeMap;
use std::time::Instant;

/// Where the reward model's policy samples come from.
pub(crate) enum PolicySamples<'a> {
    /// The recent rollouts pooled: minibatches without replacement (`imitation.minibatches`).
    Recent {
        pool: Box<Transitions>,
        epochs: RowSampler,
    },
    /// Uniform draws from a replay buffer's newest `window` rows (0: all of them).
    Replay {
        buffer: &'a ReplayBuffer,
        window: usize,
    },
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
            Self::Replay { buffer, .. } => buffer.is_empty(),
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
            Self::Replay { buffer, window } => buffer.sample_recent(n, *window, rng).unscored(),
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

    /// The learner's rewards from the reward model's: `imitation.reward_power` and
    /// `reward_normalization` applied (its running statistics kept in the trainer's state).
    pub(crate) fn for_learner(&mut self, mut rewards: Vec<f32>) -> Result<Vec<f32>> {
        let shaping = self.config.imitation.reward_shaping();
        if !shaping.is_identity() {
            let it = self.state.iteration + 1;
            shaping
                .apply(&mut self.state.reward_stats, &mut rewards)
                .with_context(|| format!("iteration {it}: the learner's reward"))?;
        }
        Ok(rewards)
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
        samples: PolicySamples<'_>,
        row: &mut BTreeMap<String, f64>,
    ) -> Result<()> {
        let noise = self.expert_noise(lp.demo_sigma, samples.is_empty(), row)?;
        let (Some(steps), policy, _) = self.reward_steps(lp, noise) else {
            return Ok(());
        };
        let needs_policy =
            steps.model.needs_log_probs() || matches!(steps.exploration, ExpertNoise::Policy);
        row.extend(steps.run(data, samples, needs_policy.then_some(policy))?);
        Ok(())
    }

    /// The reward update's `d_steps` (None when there is none to do: `noise` None, no model or no
    /// expert rows), borrowed apart from the learner's policy and the sampler, which come with it.
    fn reward_steps<'a>(
        &'a mut self,
        lp: &'a mut LoopState,
        noise: Option<ExpertNoise>,
    ) -> (Option<RewardSteps<'a>>, &'a mut dyn Policy, &'a mut Sampler) {
        let steps = match (noise, self.reward.as_mut(), lp.expert_rows.as_mut()) {
            (Some(exploration), Some(model), Some(expert_rows)) => Some(RewardSteps {
                model: model.as_mut(),
                expert_rows,
                rng: &mut lp.rng,
                imitation: &self.config.imitation,
                guard: &self.guard,
                iteration: self.state.iteration + 1,
                exploration,
            }),
            _ => None,
        };
        (steps, self.learner.policy(), &mut lp.sampler)
    }

    /// Whether [`update_reward_while_collecting`](Self::update_reward_while_collecting) can run:
    /// the reward model trains without the policy (no log pi(a|s), and any matched noise is the
    /// policy's state-independent std, read before the update), so the two touch disjoint state.
    pub(crate) fn reward_update_overlaps(&mut self) -> bool {
        let noise_needs_policy = self.config.imitation.match_exploration_noise
            && self.learner.policy().exploration_std().is_none();
        !noise_needs_policy
            && self
                .reward
                .as_ref()
                .is_some_and(|m| m.is_learned() && !m.needs_log_probs())
    }

    /// [`update_reward`](Self::update_reward) on a second thread while this one collects the next
    /// rollout (of `steps` rows) with the updated policy: the reward update reads no policy and the
    /// collection no reward model, and each keeps its own random stream, so the results are the
    /// bits of running them one after the other, in less time. The rollout is for the next
    /// iteration's first update; the seconds are the reward update's own.
    pub(crate) fn update_reward_while_collecting(
        &mut self,
        lp: &mut LoopState,
        data: &Dataset,
        samples: PolicySamples<'_>,
        steps: usize,
        row: &mut BTreeMap<String, f64>,
    ) -> Result<(Collected, f64)> {
        let noise = self.expert_noise(lp.demo_sigma, samples.is_empty(), row)?;
        let (update, policy, sampler) = self.reward_steps(lp, noise);
        let (collected, update) = std::thread::scope(|scope| {
            let reward = update.map(|u| {
                scope.spawn(move || {
                    let t = Instant::now();
                    let stats = u.run(data, samples, None);
                    (stats, t.elapsed().as_secs_f64())
                })
            });
            let collected = Collected::collect(sampler, policy, steps);
            let update = reward.map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)));
            (collected, update)
        });
        let mut seconds = 0.0;
        if let Some((stats, secs)) = update {
            row.extend(stats?);
            seconds = secs;
        }
        Ok((collected, seconds))
    }

    /// The noise for the expert's actions in the reward update (logged into `row`), or None when
    /// there is no update to do (a fixed reward, or no policy samples yet).
    fn expert_noise(
        &mut self,
        demo_sigma: f64,
        no_samples: bool,
        row: &mut BTreeMap<String, f64>,
    ) -> Result<Option<ExpertNoise>> {
        let learned = self.reward.as_ref().is_some_and(|m| m.is_learned());
        if !learned || no_samples {
            return Ok(None);
        }
        if !self.config.imitation.match_exploration_noise {
            return Ok(Some(ExpertNoise::None));
        }
        // A policy without a state-independent std (SAC) adds its own noise in each update.
        let Some(policy_std) = self.learner.policy().exploration_std() else {
            return Ok(Some(ExpertNoise::Policy));
        };
        let std = imitation::matched_action_noise(&policy_std, demo_sigma);
        row.insert(
            "reward/expert_action_noise".into(),
            std.iter().map(|&x| x as f64).sum::<f64>() / std.len().max(1) as f64,
        );
        Ok(Some(ExpertNoise::Fixed(std)))
    }
}

/// The noise added to the expert's actions in the reward update (`imitation.match_exploration_noise`).
enum ExpertNoise {
    None,
    /// N(0, std^2) per action dimension (a policy with state-independent Gaussian noise).
    Fixed(Vec<f32>),
    /// The policy's own state-dependent noise around each expert action ([`Policy::explore_around`]).
    Policy,
}

/// A reward update's `d_steps`, with everything they touch borrowed apart from the learner (the
/// policy is passed only to a model that reads log pi(a|s), or for [`ExpertNoise::Policy`]).
struct RewardSteps<'a> {
    model: &'a mut dyn RewardModel,
    expert_rows: &'a mut RowSampler,
    rng: &'a mut rand_pcg::Pcg64,
    imitation: &'a ImitationConfig,
    guard: &'a Guard,
    /// The iteration (1-based), for the guard's message.
    iteration: u64,
    exploration: ExpertNoise,
}

impl RewardSteps<'_> {
    fn run(
        self,
        data: &Dataset,
        mut samples: PolicySamples<'_>,
        mut policy: Option<&mut dyn Policy>,
    ) -> Result<Stats> {
        let imitation = self.imitation;
        let mut row = Stats::new();
        for _ in 0..imitation.d_steps {
            let mut policy_rows =
                samples.draw(imitation.reward_batch, imitation.minibatches, self.rng);
            let mut expert =
                Transitions::from_dataset(data, self.expert_rows.draw(policy_rows.len(), self.rng));
            match &self.exploration {
                ExpertNoise::None => {}
                ExpertNoise::Fixed(std) => {
                    for (i, a) in expert.actions.iter_mut().enumerate() {
                        let z: f32 = rand_distr::StandardNormal.sample(self.rng);
                        *a += std[i % std.len()] * z;
                    }
                }
                ExpertNoise::Policy => {
                    let policy = policy
                        .as_deref_mut()
                        .context("matched exploration noise needs the policy")?;
                    let std = policy
                        .explore_around(&expert.observations, &mut expert.actions, self.rng)
                        .context(
                            "imitation.match_exploration_noise needs an optimiser with Gaussian exploration noise",
                        )?;
                    row.insert("reward/expert_action_noise".into(), std);
                }
            }
            if self.model.needs_log_probs() {
                let policy = policy
                    .as_deref_mut()
                    .context("this reward model reads log pi(a|s) and was given no policy")?;
                fill_log_probs(&mut policy_rows, policy)?;
                fill_log_probs(&mut expert, policy)?;
            }
            let stats = self.model.update(&expert, &policy_rows);
            row.extend(
                self.guard
                    .stats(self.iteration, "reward-model update", stats)?,
            );
        }
        Ok(row)
    }
}
