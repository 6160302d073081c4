//! The reward model's side of an iteration (the trainer's reward learner): scoring rows for the learner (relabelling), and the
//! `d_steps` adversarial updates on policy samples against as many expert rows. On- and off-policy
//! training share it; they differ only in where the policy samples come from ([`PolicySamples`]).

use crate::guard::Guard;
use crate::imitation::{self, ImitationConfig, Minibatches, RowSampler};
use crate::replay::ReplayBuffer;
use crate::sampler::{Collected, Sampler};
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

/// The learned reward of `rows` (log pi(a|s) under `policy` filled in if the model reads it),
/// checked for NaN and infinity (`what` names the scoring in an error at `iteration`).
pub(crate) fn score(
    model: &mut dyn RewardModel,
    rows: &Transitions,
    policy: &mut dyn Policy,
    guard: &Guard,
    iteration: u64,
    what: &str,
) -> Result<Vec<f32>> {
    let rewards = aeirl_core::reward::score(model, rows, policy);
    checked(guard, iteration, rewards, what)
}

/// The learned reward of a fresh rollout (walked in order by an episodic model, else scored row
/// by row as in [`score`]), checked for NaN and infinity.
pub(crate) fn relabel(
    model: &mut dyn RewardModel,
    rollout: &Rollout,
    policy: &mut dyn Policy,
    guard: &Guard,
    iteration: u64,
) -> Result<Vec<f32>> {
    let rewards = aeirl_core::reward::relabel(model, rollout, policy);
    checked(guard, iteration, rewards, "relabelling")
}

/// `rewards`, or the error of `what` at `iteration`: the scoring's own, or the divergence guard's
/// at the first value that is not finite.
fn checked(
    guard: &Guard,
    iteration: u64,
    rewards: Result<Vec<f32>>,
    what: &str,
) -> Result<Vec<f32>> {
    let rewards = rewards.with_context(|| format!("iteration {iteration}: {what}"))?;
    guard.values(iteration, "the learned reward", rewards)
}

/// Whether [`RewardUpdate::run_while_collecting`] can run: the reward model trains without the
/// policy (no log pi(a|s), and any matched noise is the policy's state-independent std, read
/// before the update), so the two touch disjoint state.
pub(crate) fn overlaps(
    model: &dyn RewardModel,
    imitation: &ImitationConfig,
    policy: &mut dyn Policy,
) -> bool {
    let gaussian = matches!(
        policy.exploration_noise(),
        Some(aeirl_core::ExplorationNoise::Gaussian(_))
    );
    let noise_needs_policy = imitation.match_exploration_noise && !gaussian;
    !noise_needs_policy && model.is_learned() && !model.needs_log_probs()
}

/// One reward update (`imitation.d_steps` steps), with everything it reads besides the learner's
/// policy, which each call takes explicitly.
pub(crate) struct RewardUpdate<'a> {
    pub(crate) model: &'a mut dyn RewardModel,
    /// The expert rows' sampler.
    pub(crate) expert_rows: &'a mut RowSampler,
    pub(crate) rng: &'a mut rand_pcg::Pcg64,
    pub(crate) imitation: &'a ImitationConfig,
    pub(crate) guard: &'a Guard,
    /// The iteration (1-based), for the guard's message.
    pub(crate) iteration: u64,
    /// The noise the demonstrations' actions already carry, if matching counts it.
    pub(crate) demo_sigma: f64,
}

impl<'a> RewardUpdate<'a> {
    /// The `d_steps` updates, each on policy samples against as many expert rows (whose actions
    /// get the policy's exploration noise when matching is on).
    pub(crate) fn run(
        self,
        data: &Dataset,
        samples: PolicySamples<'_>,
        policy: &mut dyn Policy,
        row: &mut BTreeMap<String, f64>,
    ) -> Result<()> {
        if let Some(drawn) = self.draw(data, samples, policy, row)? {
            row.extend(drawn.apply()?);
        }
        Ok(())
    }

    /// [`run`](Self::run)'s rows, drawn now with the policy as it is (its exploration noise on the
    /// expert's actions, its log pi(a|s) where the model reads them), and the updates left to
    /// apply; None when there is no update to do. [`run`](Self::run) is this and the apply.
    pub(crate) fn draw(
        self,
        data: &Dataset,
        samples: PolicySamples<'_>,
        policy: &mut dyn Policy,
        row: &mut BTreeMap<String, f64>,
    ) -> Result<Option<DrawnSteps<'a>>> {
        let Some(steps) = self.steps(samples.is_empty(), policy, row)? else {
            return Ok(None);
        };
        let needs_policy =
            steps.model.needs_log_probs() || matches!(steps.exploration, ExpertNoise::Policy);
        let (drawn, stats) = steps.draw(data, samples, needs_policy.then_some(policy))?;
        row.extend(stats);
        Ok(Some(drawn))
    }

    /// [`run`](Self::run) on a second thread while this one collects the next rollout (of
    /// `steps` rows) with the updated policy: the reward update reads no policy and the
    /// collection no reward model, and each keeps its own random stream, so the results are the
    /// bits of running them one after the other, in less time. The rollout is for the next
    /// iteration's first update; the seconds are the reward update's own.
    pub(crate) fn run_while_collecting(
        self,
        data: &Dataset,
        samples: PolicySamples<'_>,
        policy: &mut dyn Policy,
        sampler: &mut Sampler,
        steps: usize,
        row: &mut BTreeMap<String, f64>,
    ) -> Result<(Collected, f64)> {
        let update = self.steps(samples.is_empty(), policy, row)?;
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

    /// The update's steps, with the noise for the expert's actions (logged into `row`), or None
    /// when there is no update to do (a fixed reward, or no policy samples yet).
    fn steps(
        self,
        no_samples: bool,
        policy: &mut dyn Policy,
        row: &mut BTreeMap<String, f64>,
    ) -> Result<Option<RewardSteps<'a>>> {
        if !self.model.is_learned() || no_samples {
            return Ok(None);
        }
        let exploration = if !self.imitation.match_exploration_noise {
            ExpertNoise::None
        } else {
            // A policy without a state-independent std (SAC) adds its own noise in each update.
            match policy.exploration_noise() {
                None | Some(aeirl_core::ExplorationNoise::StateDependent(_)) => ExpertNoise::Policy,
                Some(aeirl_core::ExplorationNoise::Gaussian(policy_std)) => {
                    let std = imitation::matched_action_noise(&policy_std, self.demo_sigma);
                    row.insert(
                        "reward/expert_action_noise".into(),
                        std.iter().map(|&x| x as f64).sum::<f64>() / std.len().max(1) as f64,
                    );
                    ExpertNoise::Fixed(std)
                }
            }
        };
        Ok(Some(RewardSteps {
            model: self.model,
            expert_rows: self.expert_rows,
            rng: self.rng,
            imitation: self.imitation,
            guard: self.guard,
            iteration: self.iteration,
            exploration,
        }))
    }
}

/// The noise added to the expert's actions in the reward update (`imitation.match_exploration_noise`).
enum ExpertNoise {
    None,
    /// N(0, std^2) per action dimension (a policy with state-independent Gaussian noise).
    Fixed(Vec<f32>),
    /// The policy's own state-dependent noise around each expert action ([`ExploreAround::explore_around`](aeirl_core::ExploreAround::explore_around)).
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

impl<'a> RewardSteps<'a> {
    fn run(
        self,
        data: &Dataset,
        samples: PolicySamples<'_>,
        policy: Option<&mut dyn Policy>,
    ) -> Result<Stats> {
        let (batches, mut row) = self.draw(data, samples, policy)?;
        row.extend(batches.apply()?);
        Ok(row)
    }

    /// Every step's expert and policy rows, drawn in the order the steps would draw them (the
    /// updates take nothing from this random stream, nor change the policy, so drawing them all
    /// first gives the same rows), and the updates that will train on them.
    fn draw(
        self,
        data: &Dataset,
        mut samples: PolicySamples<'_>,
        mut policy: Option<&mut dyn Policy>,
    ) -> Result<(DrawnSteps<'a>, Stats)> {
        let imitation = self.imitation;
        let mut row = Stats::new();
        let mut batches = Vec::with_capacity(imitation.d_steps);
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
                    let Some(aeirl_core::ExplorationNoise::StateDependent(noise)) =
                        policy.exploration_noise()
                    else {
                        anyhow::bail!(
                            "imitation.match_exploration_noise needs an optimiser with Gaussian exploration noise"
                        );
                    };
                    let std =
                        noise.explore_around(&expert.observations, &mut expert.actions, self.rng);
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
            batches.push((expert, policy_rows));
        }
        let drawn = DrawnSteps {
            model: self.model,
            guard: self.guard,
            iteration: self.iteration,
            batches,
        };
        Ok((drawn, row))
    }
}

/// A reward update's steps with their rows drawn ([`RewardUpdate::draw`]): what is left touches
/// only the reward model, so it can run beside the learner's update.
pub(crate) struct DrawnSteps<'a> {
    model: &'a mut dyn RewardModel,
    guard: &'a Guard,
    iteration: u64,
    /// Each step's (expert rows, policy rows).
    batches: Vec<(Transitions, Transitions)>,
}

impl DrawnSteps<'_> {
    /// The updates, in order; the stats of the last (each step's overwrite the one before).
    pub(crate) fn apply(self) -> Result<Stats> {
        let mut row = Stats::new();
        for (expert, policy_rows) in &self.batches {
            let stats = self.model.update(expert, policy_rows);
            row.extend(
                self.guard
                    .stats(self.iteration, "reward-model update", stats)?,
            );
        }
        Ok(row)
    }
}
