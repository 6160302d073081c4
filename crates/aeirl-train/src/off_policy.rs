//! One iteration of off-policy learning: `update_every` env steps into the replay buffer (random
//! actions during the warm-up), then `gradient_steps` learner updates on minibatches scored by the
//! reward model as it is now (relabelled at sample time; stored rewards only for the environment's
//! and an episodic model's; with `imitation.expert_in_batch`, a share of each minibatch is expert
//! rows, scored alike; `imitation.reward_power` and `reward_normalization` shape what the learner
//! sees), then `d_steps` reward-model updates on buffer samples against expert
//! rows. No per-iteration safety save: a divergence falls back to the last periodic checkpoint,
//! which holds the buffer.

use crate::reward_learner::{PolicySamples, RewardUpdate};
use crate::run::{LoopState, Run};
use aeirl_core::dataset::Dataset;
use aeirl_core::{Learner, OffPolicy, RandomPolicy, Transitions};
use anyhow::{Context, Result};
use std::collections::BTreeMap;
use std::time::Instant;

impl Run {
    pub(crate) fn off_policy_iteration(
        &mut self,
        lp: &mut LoopState,
        schedule: OffPolicy,
        random: &mut RandomPolicy,
        expert: Option<&Dataset>,
    ) -> Result<()> {
        let it = self.state.iteration + 1;
        let mut row: BTreeMap<String, f64> = BTreeMap::new();
        let t = Instant::now();
        let warming_up = self.state.env_steps < schedule.warmup_steps as u64;
        let r = if warming_up {
            lp.sampler.collect(random, schedule.update_every)
        } else {
            lp.sampler
                .collect(self.learner.policy(), schedule.update_every)
        };
        row.insert("time/sampling".into(), t.elapsed().as_secs_f64());
        // Rewards that cannot be recomputed later are stored with the rows.
        let stored = match self.reward.as_mut() {
            None => Some(r.env_rewards.clone()),
            Some(model) => match model.episodic() {
                Some(episodic) => {
                    let rewards = episodic
                        .relabel(&r)
                        .with_context(|| format!("iteration {it}: scoring the episodes"))?;
                    let rewards = self.guard.values(it, "the episodic reward", rewards)?;
                    Some(self.for_learner(rewards)?)
                }
                None => None,
            },
        };
        let mut rows = r.transitions.clone();
        rows.rewards = stored.unwrap_or_default();
        if self.config.imitation.absorbing {
            rows = crate::absorbing::transitions(&rows);
        }
        let replay = self.replay.as_mut().expect("created before the loop");
        replay.push(&rows)?;
        self.state.env_steps += r.len() as u64;
        self.state.episodes += r.episodes.len() as u64;
        self.state.counted_steps += r.episodes.iter().map(|e| e.len as u64).sum::<u64>();
        lp.recent_returns.extend(r.episodes.iter().map(|e| e.ret));

        if !warming_up {
            let t = Instant::now();
            let mut relabelled = Vec::new();
            let from_expert = match expert {
                Some(_) => expert_rows(self.config.imitation.expert_in_batch, schedule.batch_size),
                None => 0,
            };
            for _ in 0..schedule.gradient_steps {
                let replay = self.replay.as_ref().expect("created before the loop");
                let mut batch = replay.sample(schedule.batch_size - from_expert, &mut lp.rng);
                if let (Some(data), true) = (expert, from_expert > 0) {
                    let rows = crate::imitation::sample_rows(data.len(), from_expert, &mut lp.rng);
                    let mut demos = Transitions::from_dataset(data, rows);
                    // Marked, so that a learner can tell them apart (SAC's `bc_weight`).
                    batch.demonstrations = vec![false; batch.len()];
                    demos.demonstrations = vec![true; demos.len()];
                    batch.append(&demos);
                }
                if self.config.imitation.absorbing {
                    aeirl_core::absorbing::flag(&mut batch);
                }
                if !batch.has_rewards() {
                    let rewards = self.score_rows(&batch, "relabelling")?;
                    relabelled.extend_from_slice(&rewards);
                    batch.rewards = self.for_learner(rewards)?;
                }
                let Learner::OffPolicy(learner) = &mut self.learner else {
                    unreachable!("the off-policy loop is chosen by the learner's kind")
                };
                let stats = learner.update_batch(&batch);
                row.extend(self.guard.stats(it, "policy update", stats)?);
            }
            if !relabelled.is_empty() {
                let mean =
                    relabelled.iter().map(|&x| x as f64).sum::<f64>() / relabelled.len() as f64;
                row.insert("reward/learned_mean".into(), mean);
            }
            row.insert("time/policy_update".into(), t.elapsed().as_secs_f64());
            if let (Some(data), Some(model), Some(expert_rows), Some(replay)) = (
                expert,
                self.reward.as_deref_mut(),
                lp.expert_rows.as_mut(),
                self.replay.as_ref(),
            ) {
                let t = Instant::now();
                let samples = PolicySamples::Replay {
                    buffer: replay,
                    window: self.config.imitation.policy_window,
                };
                RewardUpdate {
                    model,
                    expert_rows,
                    rng: &mut lp.rng,
                    imitation: &self.config.imitation,
                    guard: &self.guard,
                    iteration: self.state.iteration + 1,
                    demo_sigma: lp.demo_sigma,
                }
                .run(data, samples, self.learner.policy(), &mut row)?;
                row.insert("time/reward_update".into(), t.elapsed().as_secs_f64());
            }
        }
        self.state.iteration += 1;
        self.log_iteration(lp, row)
    }
}

/// The expert rows of a minibatch of `batch` rows with `share` of them from the demonstrations.
fn expert_rows(share: f64, batch: usize) -> usize {
    ((share * batch as f64).round() as usize).min(batch)
}
