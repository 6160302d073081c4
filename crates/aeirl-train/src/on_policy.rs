//! The on-policy schedule (TRPO, PPO): each iteration takes `g_steps` x (collect a fresh rollout,
//! relabel it with the reward model, learn from it), then the reward model's `d_steps` updates on
//! the recent rollouts against as many expert rows (beside the next iteration's first collection
//! when the two touch disjoint state). Each iteration starts from a safety save, which the guard
//! promotes to the checkpoint if the iteration diverges.

use crate::reward_learner::{self, PolicySamples, RewardUpdate};
use crate::run::{LoopState, Row, Run, Timing, mean};
use crate::sampler::Collected;
use aeirl_core::OnPolicyOptimizer;
use aeirl_core::dataset::Dataset;
use aeirl_core::optimizer::Rollout;
use anyhow::Result;
use std::time::Instant;

/// The on-policy strategy: its learner, and how many env steps each policy update's rollout
/// takes.
pub(crate) struct OnPolicy {
    pub(crate) learner: Box<dyn OnPolicyOptimizer>,
    pub(crate) steps_per_update: usize,
}

impl OnPolicy {
    /// One iteration: `g_steps` x (collect, relabel, learn), then the reward model's updates;
    /// returns the iteration's metrics row.
    pub(crate) fn iteration(
        &mut self,
        run: &mut Run,
        lp: &mut LoopState,
        expert: Option<&Dataset>,
    ) -> Result<Row> {
        let imitating = expert.is_some() && run.reward.is_some();
        let g_steps = if imitating {
            run.config.imitation.g_steps
        } else {
            1
        };
        let mut timing = Timing::default();
        let t = Instant::now();
        // The state this iteration starts from, promoted to the checkpoint if it diverges.
        run.save_to(self.learner.as_ref(), &run.guard.last_good)?;
        timing.safety_save += t.elapsed().as_secs_f64();
        let mut row = Row::new();
        let mut rollout = None;
        for _ in 0..g_steps {
            let r = self.collect_and_learn(run, lp, &mut row, &mut timing)?;
            if imitating {
                lp.recent_policy.push_back(r.transitions.clone().unscored());
                if lp.recent_policy.len() > run.config.imitation.policy_buffer {
                    lp.recent_policy.pop_front();
                }
            }
            rollout = Some(r);
        }
        // The authors' counter: the lengths of the episodes that ended in the last rollout.
        if let Some(r) = &rollout {
            run.state.counted_steps += r.episodes.iter().map(|e| e.len as u64).sum::<u64>();
        }
        if let (Some(data), Some(model), Some(expert_rows)) =
            (expert, run.reward.as_deref_mut(), lp.expert_rows.as_mut())
        {
            let samples = PolicySamples::recent(&lp.recent_policy);
            let train = &run.config.train;
            let last = run.state.at(train.unit) >= train.total_steps;
            let policy = self.learner.policy();
            let overlap = !last && reward_learner::overlaps(model, &run.config.imitation, policy);
            let update = RewardUpdate {
                model,
                expert_rows,
                rng: &mut lp.rng,
                imitation: &run.config.imitation,
                guard: &run.guard,
                iteration: run.state.iteration + 1,
                demo_sigma: lp.demo_sigma,
            };
            if overlap {
                // The next iteration's first rollout is collected while the reward model trains.
                let (next, seconds) = update.run_while_collecting(
                    data,
                    samples,
                    policy,
                    &mut lp.sampler,
                    self.steps_per_update,
                    &mut row,
                )?;
                lp.next_rollout = Some(next);
                timing.reward_update += seconds;
            } else {
                let t = Instant::now();
                update.run(data, samples, policy, &mut row)?;
                timing.reward_update += t.elapsed().as_secs_f64();
            }
        }
        row.extend(timing.stats());
        Ok(row)
    }

    /// One policy update: collects a rollout, relabels it with the reward model (if any), and
    /// updates the learner on it.
    fn collect_and_learn(
        &mut self,
        run: &mut Run,
        lp: &mut LoopState,
        row: &mut Row,
        timing: &mut Timing,
    ) -> Result<Rollout> {
        let it = run.state.iteration + 1;
        let collected = match lp.next_rollout.take() {
            Some(c) => c,
            None => Collected::collect(
                &mut lp.sampler,
                self.learner.policy(),
                self.steps_per_update,
            ),
        };
        timing.sampling += collected.sampling;
        timing.env += collected.env;
        let mut r = collected.rollout;
        let t = Instant::now();
        if let Some(model) = run.reward.as_deref_mut() {
            let it = run.state.iteration + 1;
            let policy = self.learner.policy();
            let learned = reward_learner::relabel(model, &r, policy, &run.guard, it)?;
            row.insert("reward/learned_mean".into(), mean(&learned));
            r.transitions.rewards = run.for_learner(learned)?;
        } else {
            r = r.with_env_rewards();
        }
        timing.relabel += t.elapsed().as_secs_f64();
        let t = Instant::now();
        let stats = self.learner.update(&r);
        timing.policy_update += t.elapsed().as_secs_f64();
        let stats = run.guard.stats(it, "policy update", stats)?;
        run.state.env_steps += r.len() as u64;
        run.state.episodes += r.episodes.len() as u64;
        lp.recent_returns.extend(r.episodes.iter().map(|e| e.ret));
        row.extend(stats);
        Ok(r)
    }
}
