//! One iteration of off-policy learning: `update_every` env steps into the replay buffer (random
//! actions during the warm-up), then `gradient_steps` learner updates on minibatches scored by the
//! reward model as it is now (relabelled at sample time; stored rewards only for the environment's
//! and an episodic model's; with `imitation.expert_in_batch`, a share of each minibatch is expert
//! rows, scored alike; `imitation.reward_power` and `reward_normalization` shape what the learner
//! sees), then `d_steps` reward-model updates on buffer samples against expert
//! rows. No per-iteration safety save: a divergence falls back to the last periodic checkpoint,
//! which holds the buffer.

use crate::guard::Guard;
use crate::imitation::ImitationConfig;
use crate::replay::ReplayBuffer;
use crate::reward_learner::{PolicySamples, RewardUpdate};
use crate::run::{LoopState, Row, Run, Timing, mean};
use aeirl_core::dataset::Dataset;
use aeirl_core::reward::RewardModel;
use aeirl_core::{
    OffPolicy as OffPolicySchedule, OffPolicyOptimizer, PolicyOptimizer, RandomPolicy, Transitions,
};
use anyhow::{Context, Result};
use std::time::Instant;

/// The off-policy strategy: the learner and its schedule, the replay buffer and the warm-up
/// policy.
pub(crate) struct OffPolicy {
    pub(crate) learner: Box<dyn OffPolicyOptimizer>,
    schedule: OffPolicySchedule,
    replay: ReplayBuffer,
    random: RandomPolicy,
}

impl OffPolicy {
    /// The strategy of `learner`, over `replay` (a resumed run's, else a new one for rows of
    /// `dims`); warm-up actions drawn from `random`.
    pub(crate) fn new(
        learner: Box<dyn OffPolicyOptimizer>,
        replay: Option<ReplayBuffer>,
        dims: (usize, usize),
        random: RandomPolicy,
    ) -> Self {
        let schedule = learner.schedule();
        let replay =
            replay.unwrap_or_else(|| ReplayBuffer::new(schedule.buffer_capacity, dims.0, dims.1));
        Self {
            learner,
            schedule,
            replay,
            random,
        }
    }

    /// The learner, and the replay buffer that the run's checkpoints save with it.
    pub(crate) fn parts(&mut self) -> (&mut dyn PolicyOptimizer, &mut ReplayBuffer) {
        (self.learner.as_mut(), &mut self.replay)
    }

    /// One iteration: `update_every` env steps into the buffer, then (after the warm-up) the
    /// learner's `gradient_steps` and the reward model's update; returns the metrics row.
    pub(crate) fn iteration(
        &mut self,
        run: &mut Run,
        lp: &mut LoopState,
        expert: Option<&Dataset>,
    ) -> Result<Row> {
        let schedule = self.schedule;
        let mut timing = Timing::default();
        let it = run.state.iteration + 1;
        let mut row = Row::new();
        let (t, env_before) = (Instant::now(), lp.sampler.env_seconds);
        let warming_up = run.state.env_steps < schedule.warmup_steps as u64;
        let r = if warming_up {
            lp.sampler.collect(&mut self.random, schedule.update_every)
        } else {
            lp.sampler
                .collect(self.learner.policy(), schedule.update_every)
        };
        timing.sampling = t.elapsed().as_secs_f64();
        timing.env = lp.sampler.env_seconds - env_before;
        // Rewards that cannot be recomputed later are stored with the rows.
        let stored = match run.reward.as_mut() {
            None => Some(r.env_rewards.clone()),
            Some(model) => match model.episodic() {
                Some(episodic) => {
                    let rewards = episodic
                        .relabel(&r)
                        .with_context(|| format!("iteration {it}: scoring the episodes"))?;
                    let rewards = run.guard.values(it, "the episodic reward", rewards)?;
                    Some(run.for_learner(rewards)?)
                }
                None => None,
            },
        };
        let mut rows = r.transitions.clone();
        rows.rewards = stored.unwrap_or_default();
        if run.config.imitation.absorbing {
            rows = crate::absorbing::transitions(&rows);
        }
        self.replay.push(&rows)?;
        run.state.env_steps += r.len() as u64;
        run.state.episodes += r.episodes.len() as u64;
        run.state.counted_steps += r.episodes.iter().map(|e| e.len as u64).sum::<u64>();
        lp.recent_returns.extend(r.episodes.iter().map(|e| e.ret));

        if !warming_up {
            let from_expert = match expert {
                Some(_) => expert_rows(run.config.imitation.expert_in_batch, schedule.batch_size),
                None => 0,
            };
            let mut relabelled = Vec::new();
            if run.config.imitation.overlap_reward_update {
                let prepared = Prepared {
                    expert,
                    from_expert,
                    relabelled: &mut relabelled,
                    timing: &mut timing,
                };
                self.updates_overlapped(run, lp, prepared, &mut row)?;
            } else {
                let t = Instant::now();
                for _ in 0..schedule.gradient_steps {
                    let batch =
                        self.minibatch(run, lp, expert, from_expert, &mut relabelled, &mut timing)?;
                    let stats = self.learner.update_batch(&batch);
                    row.extend(run.guard.stats(it, "policy update", stats)?);
                }
                timing.policy_update = t.elapsed().as_secs_f64() - timing.relabel;
                if let Some((data, update)) = reward_update(
                    run.reward.as_deref_mut(),
                    &run.config.imitation,
                    &run.guard,
                    it,
                    lp,
                    expert,
                ) {
                    let t = Instant::now();
                    let samples = PolicySamples::Replay {
                        buffer: &self.replay,
                        window: update.imitation.policy_window,
                    };
                    update.run(data, samples, self.learner.policy(), &mut row)?;
                    timing.reward_update = t.elapsed().as_secs_f64();
                }
            }
            if !relabelled.is_empty() {
                row.insert("reward/learned_mean".into(), mean(&relabelled));
            }
        }
        row.extend(timing.stats());
        Ok(row)
    }
}

/// What [`OffPolicy::updates_overlapped`] takes besides the run and the loop: the demonstrations,
/// how many of each minibatch's rows are theirs, and where the relabelled rewards and the timings go.
struct Prepared<'p> {
    expert: Option<&'p Dataset>,
    from_expert: usize,
    relabelled: &'p mut Vec<f32>,
    timing: &'p mut Timing,
}

impl OffPolicy {
    /// One minibatch for the learner: replay rows (and `from_expert` demonstration rows, marked),
    /// absorbing-state flags where the run uses them, and rewards from the reward model as it is
    /// now where the rows carry none (their mean goes to `relabelled`, the seconds to `timing`).
    fn minibatch(
        &mut self,
        run: &mut Run,
        lp: &mut LoopState,
        expert: Option<&Dataset>,
        from_expert: usize,
        relabelled: &mut Vec<f32>,
        timing: &mut Timing,
    ) -> Result<Transitions> {
        let batch_size = self.schedule.batch_size;
        let mut batch = self.replay.sample(batch_size - from_expert, &mut lp.rng);
        if let (Some(data), true) = (expert, from_expert > 0) {
            let rows = crate::imitation::sample_rows(data.len(), from_expert, &mut lp.rng);
            let mut demos = Transitions::from_dataset(data, rows);
            // Marked, so that a learner can tell them apart (SAC's `bc_weight`).
            batch.demonstrations = vec![false; batch.len()];
            demos.demonstrations = vec![true; demos.len()];
            batch.append(&demos);
        }
        if run.config.imitation.absorbing {
            aeirl_core::absorbing::flag(&mut batch);
        }
        if !batch.has_rewards() {
            let t = Instant::now();
            let rewards = run.score_rows(self.learner.policy(), &batch, "relabelling")?;
            relabelled.extend_from_slice(&rewards);
            batch.rewards = run.for_learner(rewards)?;
            timing.relabel += t.elapsed().as_secs_f64();
        }
        Ok(batch)
    }

    /// `imitation.overlap_reward_update`: the iteration's minibatches drawn and relabelled first,
    /// then the reward model's rows (the expert's actions get the policy's exploration noise as the
    /// policy is before this iteration's updates), then the learner's gradient steps on this thread
    /// and the reward model's update on a second one. Every random draw happens in the order of the
    /// sequential path and neither update reads what the other writes, so the result is its bits
    /// whenever the reward model's rows do not read the policy (no matched noise from a
    /// state-dependent policy); with SAC's matched noise, the one difference is that noise's sigma(s)
    /// from the actor of one update earlier.
    fn updates_overlapped(
        &mut self,
        run: &mut Run,
        lp: &mut LoopState,
        p: Prepared<'_>,
        row: &mut Row,
    ) -> Result<()> {
        let it = run.state.iteration + 1;
        let t = Instant::now();
        let mut batches = Vec::with_capacity(self.schedule.gradient_steps);
        for _ in 0..self.schedule.gradient_steps {
            batches.push(self.minibatch(
                run,
                lp,
                p.expert,
                p.from_expert,
                p.relabelled,
                p.timing,
            )?);
        }
        let drawing = t.elapsed().as_secs_f64() - p.timing.relabel;
        // The reward model's rows are drawn with the policy as it is now: on the second thread from
        // a copy of it when the policy gives one, else here before the learner's update.
        let mut snapshot = self.learner.policy().snapshot();
        let t = Instant::now();
        let mut reward = reward_update(
            run.reward.as_deref_mut(),
            &run.config.imitation,
            &run.guard,
            it,
            lp,
            p.expert,
        );
        let replay = &self.replay;
        let window = run.config.imitation.policy_window;
        let samples = || PolicySamples::Replay {
            buffer: replay,
            window,
        };
        // Drawn here when there is no copy to draw with.
        let mut drawn_here = None;
        if snapshot.is_none()
            && let Some((data, update)) = reward.take()
        {
            drawn_here = update.draw(data, samples(), self.learner.policy(), row)?;
        }
        let reward_drawing = t.elapsed().as_secs_f64();
        let learner = &mut self.learner;
        let guard = &run.guard;
        let (updates, learner_seconds, reward) = std::thread::scope(|scope| {
            let handle = match (reward, snapshot.as_mut(), drawn_here) {
                (Some((data, update)), Some(policy), _) => Some(scope.spawn(move || {
                    let t = Instant::now();
                    let mut row = Row::new();
                    let stats = update
                        .draw(data, samples(), policy.as_mut(), &mut row)
                        .and_then(|drawn| drawn.map(|d| d.apply()).transpose())
                        .map(|stats| {
                            row.extend(stats.unwrap_or_default());
                            row
                        });
                    (stats, t.elapsed().as_secs_f64())
                })),
                (_, _, Some(drawn)) => Some(scope.spawn(move || {
                    let t = Instant::now();
                    (drawn.apply(), t.elapsed().as_secs_f64())
                })),
                _ => None,
            };
            let t = Instant::now();
            let updates: Vec<_> = batches.iter().map(|b| learner.update_batch(b)).collect();
            let seconds = t.elapsed().as_secs_f64();
            let reward = handle.map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)));
            (updates, seconds, reward)
        });
        for stats in updates {
            row.extend(guard.stats(it, "policy update", stats)?);
        }
        p.timing.policy_update = drawing + learner_seconds;
        if let Some((stats, seconds)) = reward {
            row.extend(stats?);
            p.timing.reward_update = reward_drawing + seconds;
        }
        Ok(())
    }
}

/// The iteration's reward update and its demonstrations, when the run learns a reward from some:
/// the run's parts it borrows (`model`, `imitation`, `guard`) passed apart, so that the caller can
/// still read the rest of the run.
fn reward_update<'a>(
    model: Option<&'a mut (dyn RewardModel + 'static)>,
    imitation: &'a ImitationConfig,
    guard: &'a Guard,
    iteration: u64,
    lp: &'a mut LoopState,
    expert: Option<&'a Dataset>,
) -> Option<(&'a Dataset, RewardUpdate<'a>)> {
    let (data, model, expert_rows) = (expert?, model?, lp.expert_rows.as_mut()?);
    Some((
        data,
        RewardUpdate {
            model,
            expert_rows,
            rng: &mut lp.rng,
            imitation,
            guard,
            iteration,
            demo_sigma: lp.demo_sigma,
        },
    ))
}

/// The expert rows of a minibatch of `batch` rows with `share` of them from the demonstrations.
fn expert_rows(share: f64, batch: usize) -> usize {
    ((share * batch as f64).round() as usize).min(batch)
}
