//! A training in progress: the parts behind [`Trainer::run`](crate::Trainer::run) (reward model,
//! state, logs, run folder; the learner is the strategy's, and lent to each call that needs it) and what every iteration shares: evaluation, checkpoints
//! (with an off-policy strategy's replay buffer), snapshots, the metrics row, the stop on a signal.
//! The loop is `drive.rs`'s, over the strategies of `on_policy.rs` and `off_policy.rs`; the guard
//! (`guard.rs`) stops the run on the first NaN or infinity.

use crate::checkpoint::{self, TrainerState};
use crate::episodes::evaluate;
use crate::guard::Guard;
use crate::imitation::RowSampler;
use crate::metrics::CsvLog;
use crate::replay::ReplayBuffer;
use crate::replay_store::ReplayStore;
use crate::reward_learner;
use crate::run_dir::{REWARD_DIR, RunDir};
use crate::sampler::{Collected, Sampler};
use crate::settings::{RunConfig, StepUnit};
use crate::vec_env::VecEnv;
use aeirl_core::Transitions;
use aeirl_core::dataset::{Dataset, mean_std};
use aeirl_core::reward::RewardModel;
use aeirl_core::{Environment, Policy, PolicyOptimizer, Stats};
use anyhow::{Context, Result};
use rand::SeedableRng;
use std::collections::{BTreeMap, VecDeque};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The outcome of a training run.
pub struct TrainOutcome {
    /// The run folder.
    pub run_dir: PathBuf,
    /// The trainer's state at the end (steps, iterations, wall-clock, best return).
    pub state: TrainerState,
    /// (env steps, mean evaluation return) of each evaluation, in order.
    pub evaluations: Vec<(u64, f64)>,
}

/// One iteration's metrics row (column -> value).
pub(crate) type Row = BTreeMap<String, f64>;

/// A training in progress.
pub(crate) struct Run {
    pub(crate) config: RunConfig,
    pub(crate) dir: RunDir,
    pub(crate) guard: Guard,
    pub(crate) reward: Option<Box<dyn RewardModel>>,
    pub(crate) state: TrainerState,
    pub(crate) evals: CsvLog,
    pub(crate) evaluations: Vec<(u64, f64)>,
    /// The run's TensorBoard event file (`train.tensorboard`), which every log mirrors its rows to.
    pub(crate) events: Option<crate::tensorboard::SharedEvents>,
}

/// What the main loop carries from one iteration to the next.
pub(crate) struct LoopState {
    pub(crate) sampler: Sampler,
    pub(crate) metrics: CsvLog,
    pub(crate) rng: rand_pcg::Pcg64,
    /// Expert rows for the reward model's minibatches.
    pub(crate) expert_rows: Option<RowSampler>,
    /// The most recent rollouts, the reward model's policy samples.
    pub(crate) recent_policy: VecDeque<Transitions>,
    /// The returns of the last 20 finished training episodes.
    pub(crate) recent_returns: Vec<f64>,
    /// The noise the demonstrations' actions already carry, if matching counts it.
    pub(crate) demo_sigma: f64,
    /// The next update's rollout, collected while the reward model trained.
    pub(crate) next_rollout: Option<Collected>,
    pub(crate) next_eval: u64,
    pub(crate) next_checkpoint: u64,
    pub(crate) next_snapshot: u64,
    /// The metrics of the iterations since the last row: each column's sum and count.
    pub(crate) pending: BTreeMap<String, (f64, u32)>,
    pub(crate) next_log: u64,
    pub(crate) bar: indicatif::ProgressBar,
    pub(crate) start: Instant,
    pub(crate) wall_before: f64,
}

/// Seconds spent in each phase of one iteration (metrics columns `time/*`). The reward update can
/// run beside the next iteration's first collection (`RewardUpdate::run_while_collecting`), so the
/// phases may add up to more than the wall clock.
#[derive(Default)]
pub(crate) struct Timing {
    /// Collecting rollouts, of which `env` inside the environment's step.
    pub(crate) sampling: f64,
    pub(crate) env: f64,
    /// Scoring rows with the reward model (and shaping them for the learner).
    pub(crate) relabel: f64,
    pub(crate) policy_update: f64,
    pub(crate) reward_update: f64,
    pub(crate) safety_save: f64,
}

impl Timing {
    /// The `time/*` columns: both schedules log all six.
    pub(crate) fn stats(&self) -> Stats {
        Stats::from([
            ("time/sampling".into(), self.sampling),
            ("time/env".into(), self.env),
            ("time/relabel".into(), self.relabel),
            ("time/policy_update".into(), self.policy_update),
            ("time/reward_update".into(), self.reward_update),
            ("time/safety_save".into(), self.safety_save),
        ])
    }
}

impl Run {
    /// Evaluates the policy's mode on the environment's reward and logs it; keeps the best policy so
    /// far in `best/`.
    pub(crate) fn evaluate(
        &mut self,
        learner: &mut dyn PolicyOptimizer,
        env: &mut dyn Environment,
        bar: &indicatif::ProgressBar,
    ) -> Result<f64> {
        let train = &self.config.train;
        // Evaluation episodes never share seeds with training episodes.
        let returns = evaluate(env, learner.policy(), train.eval_episodes, crate::EVAL_SEED);
        let (mean, std) = mean_std(&returns);
        self.evals.write(&BTreeMap::from([
            ("env_steps".into(), self.state.env_steps as f64),
            ("counted_steps".into(), self.state.counted_steps as f64),
            ("iteration".into(), self.state.iteration as f64),
            ("eval/return_mean".into(), mean),
            ("eval/return_std".into(), std),
        ]))?;
        self.evaluations.push((self.state.env_steps, mean));
        let (steps, it) = (self.state.env_steps, self.state.iteration);
        bar.suspend(|| {
            tracing::info!(
                env_steps = steps,
                iteration = it,
                "evaluation: return {mean:.1} +- {std:.1} ({} episodes)",
                returns.len()
            )
        });
        if self.state.best_return.is_none_or(|b| mean > b) {
            self.state.best_return = Some(mean);
            self.save_to(learner, &self.dir.best())?;
        }
        Ok(mean)
    }

    /// Saves the learner, the reward model and the trainer state into `dir`, atomically.
    pub(crate) fn save_to(&self, learner: &dyn PolicyOptimizer, dir: &Path) -> Result<()> {
        self.save(learner, dir, None)
    }

    /// The resume checkpoint: what [`save_to`](Self::save_to) writes, and the replay buffer's
    /// position, after the rows pushed since the last checkpoint are written to its store (the
    /// run folder's `replay/`).
    pub(crate) fn save_checkpoint(
        &mut self,
        learner: &dyn PolicyOptimizer,
        mut replay: Option<&mut ReplayBuffer>,
    ) -> Result<()> {
        let store = match replay.as_deref_mut() {
            Some(buffer) if !buffer.is_empty() => {
                // A new store (the first checkpoint, or one deleted since) gets every row held.
                if !self.dir.replay().join("replay.json").is_file() {
                    buffer.mark_unsaved();
                }
                Some(ReplayStore::for_buffer(&self.dir.replay(), buffer)?)
            }
            _ => None,
        };
        let tail = store.as_ref().zip(replay.as_deref());
        self.save(learner, &self.dir.checkpoint(), tail)?;
        // The checkpoint in place, its new rows go into the store.
        if let (Some(store), Some(buffer)) = (store, replay) {
            store.write(buffer)?;
        }
        Ok(())
    }

    /// The saved state into `dir`; with `replay`, the buffer's rows not yet in its store (the
    /// tail) and its position.
    fn save(
        &self,
        learner: &dyn PolicyOptimizer,
        dir: &Path,
        replay: Option<(&ReplayStore, &ReplayBuffer)>,
    ) -> Result<()> {
        checkpoint::save(dir, &self.state, |d| {
            learner.save(d)?;
            if let Some(r) = &self.reward {
                let sub = d.join(REWARD_DIR);
                std::fs::create_dir_all(&sub)
                    .with_context(|| format!("cannot create {}", sub.display()))?;
                r.save(&sub)?;
            }
            if let Some((store, buffer)) = replay {
                let position = store.write_tail(buffer, d)?;
                crate::replay_store::write_position(d, position)?;
            }
            Ok(())
        })
    }

    /// Saves the policy alone (no value function, optimiser state or reward model) as a snapshot
    /// at the current env steps.
    pub(crate) fn snapshot(&self, learner: &dyn PolicyOptimizer) -> Result<()> {
        let dir = self.dir.snapshot(self.state.env_steps);
        std::fs::create_dir_all(dir.parent().expect("has a parent"))?;
        checkpoint::save(&dir, &self.state, |d| learner.save_policy(d))
    }

    /// The learned reward of `rows` (see [`reward_learner::score`]); an error without a reward model.
    pub(crate) fn score_rows(
        &mut self,
        policy: &mut dyn Policy,
        rows: &Transitions,
        what: &str,
    ) -> Result<Vec<f32>> {
        let model = self
            .reward
            .as_deref_mut()
            .context("scoring needs a reward model")?;
        let it = self.state.iteration + 1;
        reward_learner::score(model, rows, policy, &self.guard, it, what)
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

    /// The reward model's learning from the demonstrations alone, before the adversarial loop.
    pub(crate) fn pretrain_reward(&mut self, data: &Dataset) -> Result<()> {
        let Some(model) = self.reward.as_mut() else {
            return Ok(());
        };
        let stats = model.pretrain(data).context("reward-model pretraining")?;
        if let (Some(first), Some(last)) = (
            stats.get("pretrain/error_first"),
            stats.get("pretrain/error_last"),
        ) {
            tracing::info!(
                "reward model pretrained on the demonstrations: error {first:.3} -> {last:.3}"
            );
        }
        Ok(())
    }

    /// What the loop carries from one iteration to the next, as it starts (`resumed`: continuing
    /// the metrics log of a checkpoint).
    pub(crate) fn loop_state(
        &self,
        expert: Option<&Dataset>,
        env: &dyn Environment,
        resumed: bool,
    ) -> Result<LoopState> {
        let config = &self.config;
        let venv = VecEnv::from_fn(config.vec_env.num_envs, config.vec_env.threads, || {
            config.build_env()
        })?;
        // A resumed run starts fresh episodes, seeded apart from the ones before.
        let sample_seed = config
            .seed
            .wrapping_add(self.state.iteration.wrapping_mul(1_000_003));
        let metrics_file = self.dir.metrics();
        let metrics = if resumed {
            CsvLog::resume(&metrics_file, "iteration", self.state.iteration as f64)?
        } else {
            CsvLog::open(&metrics_file, false)?
        }
        .mirrored(self.events.clone(), "env_steps");
        let train = &config.train;
        let demo_sigma = if config.imitation.net_of_demonstration_noise {
            config.imitation.noise.sigma_for(&env.spec().id)
        } else {
            0.0
        };
        let bar = crate::progress::bar(train.total_steps, unit_label(train.unit));
        bar.set_position(self.state.at(train.unit).min(train.total_steps));
        let now = self.state.at(train.cadence_unit);
        Ok(LoopState {
            sampler: Sampler::new(venv, sample_seed),
            metrics,
            rng: rand_pcg::Pcg64::seed_from_u64(
                config.seed ^ 0xd15c ^ self.state.iteration.wrapping_mul(7919),
            ),
            expert_rows: expert.map(|d| RowSampler::new(d.len(), config.imitation.minibatches)),
            recent_policy: VecDeque::with_capacity(config.imitation.policy_buffer + 1),
            recent_returns: Vec::new(),
            demo_sigma,
            next_rollout: None,
            next_eval: next_multiple(now, train.eval_every),
            next_checkpoint: next_multiple(now, train.checkpoint_every),
            next_snapshot: next_multiple(now, train.snapshot_every),
            pending: BTreeMap::new(),
            next_log: next_multiple(now, train.log_every),
            bar,
            start: Instant::now(),
            wall_before: self.state.wall_seconds,
        })
    }

    /// If a stop was asked for (SIGTERM, SIGINT; see [`crate::stop`]): the checkpoint, its metrics
    /// row, and the [`Stopped`](crate::stop::Stopped) error that ends the run.
    pub(crate) fn stop_if_asked(
        &mut self,
        learner: &dyn PolicyOptimizer,
        lp: &mut LoopState,
        replay: Option<&mut ReplayBuffer>,
    ) -> Result<()> {
        let Some(signal) = crate::stop::requested() else {
            return Ok(());
        };
        let train = &self.config.train;
        if self.state.at(train.unit) >= train.total_steps {
            // The run is done: it ends as a finished one.
            return Ok(());
        }
        lp.bar.finish_and_clear();
        if !lp.pending.is_empty() {
            self.write_row(learner, lp)?;
        }
        self.save_checkpoint(learner, replay)?;
        Err(crate::stop::Stopped {
            signal,
            env_steps: self.state.env_steps,
            iteration: self.state.iteration,
            checkpoint: self.dir.checkpoint(),
        }
        .into())
    }

    /// Evaluation, checkpoint and snapshot when they are due (and at the end).
    pub(crate) fn after_iteration(
        &mut self,
        learner: &mut dyn PolicyOptimizer,
        lp: &mut LoopState,
        env: &mut dyn Environment,
        replay: Option<&mut ReplayBuffer>,
    ) -> Result<()> {
        let train = &self.config.train;
        let last = self.state.at(train.unit) >= train.total_steps;
        let now = self.state.at(train.cadence_unit);
        let (eval_every, ckpt_every, snap_every) = (
            train.eval_every,
            train.checkpoint_every,
            train.snapshot_every,
        );
        if now >= lp.next_eval || last {
            lp.next_eval = next_multiple(now, eval_every);
            self.evaluate(learner, env, &lp.bar)?;
        }
        if now >= lp.next_checkpoint || last {
            lp.next_checkpoint = next_multiple(now, ckpt_every);
            self.save_checkpoint(learner, replay)?;
        }
        if snap_every > 0 && (now >= lp.next_snapshot || last) {
            lp.next_snapshot = next_multiple(now, snap_every);
            self.snapshot(learner)?;
        }
        Ok(())
    }

    /// Writes the iteration's metrics row and moves the progress bar.
    pub(crate) fn log_iteration(
        &mut self,
        learner: &dyn PolicyOptimizer,
        lp: &mut LoopState,
        row: BTreeMap<String, f64>,
    ) -> Result<()> {
        self.state.wall_seconds = lp.wall_before + lp.start.elapsed().as_secs_f64();
        let keep = lp.recent_returns.len().saturating_sub(20);
        lp.recent_returns.drain(..keep);
        for (key, value) in row {
            let entry = lp.pending.entry(key).or_insert((0.0, 0));
            entry.0 += value;
            entry.1 += 1;
        }
        let train = &self.config.train;
        let now = self.state.at(train.cadence_unit);
        let last = self.state.at(train.unit) >= train.total_steps;
        // A row at every checkpoint too, so that a resumed run's log continues without a gap.
        let (unit, total) = (train.unit, train.total_steps);
        if now >= lp.next_log || now >= lp.next_checkpoint || last {
            lp.next_log = next_multiple(now, train.log_every);
            self.write_row(learner, lp)?;
        }
        lp.bar.set_position(self.state.at(unit).min(total));
        Ok(())
    }

    /// The metrics row of the iterations since the last one.
    fn write_row(&mut self, learner: &dyn PolicyOptimizer, lp: &mut LoopState) -> Result<()> {
        {
            let mut row: BTreeMap<String, f64> = std::mem::take(&mut lp.pending)
                .into_iter()
                .map(|(key, (sum, n))| {
                    let value = if key.starts_with("time/") {
                        sum
                    } else {
                        sum / n as f64
                    };
                    (key, value)
                })
                .collect();
            if let Some(inspect) = learner.inspect() {
                row.extend(inspect.weight_norms());
            }
            row.insert("iteration".into(), self.state.iteration as f64);
            row.insert("env_steps".into(), self.state.env_steps as f64);
            row.insert("counted_steps".into(), self.state.counted_steps as f64);
            row.insert("wall_seconds".into(), self.state.wall_seconds);
            row.insert("episodes".into(), self.state.episodes as f64);
            let (train_ret, _) = mean_std(&lp.recent_returns);
            row.insert("charts/episodic_return".into(), train_ret);
            lp.metrics.write(&row)?;
            lp.bar.set_prefix(format!("return {train_ret:.1}"));
        }
        Ok(())
    }

    pub(crate) fn finish(self, task: &str) -> TrainOutcome {
        if let Some((steps, ret)) = self.evaluations.last() {
            println!(
                "{task}: {steps} env steps, {} iterations in {:.0} s, final evaluation return {ret:.1}; run folder {}",
                self.state.iteration,
                self.state.wall_seconds,
                self.dir.path().display()
            );
        }
        TrainOutcome {
            run_dir: self.dir.0,
            state: self.state,
            evaluations: self.evaluations,
        }
    }
}

/// The progress bar's name of a unit.
fn unit_label(unit: StepUnit) -> &'static str {
    match unit {
        StepUnit::EnvSteps => "env steps",
        StepUnit::CountedSteps => "counted steps",
        StepUnit::Iterations => "iterations",
    }
}

fn next_multiple(now: u64, every: u64) -> u64 {
    let every = every.max(1);
    (now / every + 1) * every
}

/// The mean of `v` (0 for none).
pub(crate) fn mean(v: &[f32]) -> f64 {
    v.iter().map(|&x| x as f64).sum::<f64>() / v.len().max(1) as f64
}
