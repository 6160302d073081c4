//! The training loop every training command shares: `aeirl expert train` (the environment's reward)
//! and `aeirl train` (imitation: a reward model learned from demonstrations, the paper's
//! Algorithm 1, or behaviour cloning).
//!
//! Each iteration takes `g_steps` policy updates, each on a fresh rollout relabelled by the reward
//! model, then `d_steps` reward-model updates on equal-sized policy and expert batches. The
//! environment's reward is recorded for evaluation only; the learner never sees it in imitation.
//! Progress bar, evaluation (policy mode, ground truth), metrics CSV, atomic checkpoints, `--resume`,
//! and a clear stop on NaN/Inf (the last good state is saved first).

use crate::checkpoint::{self, TrainerState};
use crate::cli::ConfigArgs;
use crate::metrics::CsvLog;
use aeirl_core::config::RunConfig;
use aeirl_core::config::StepUnit;
use aeirl_core::dataset::{Dataset, mean_std};
use aeirl_core::imitation::{self, Minibatches, Mode, RowSampler};
use aeirl_core::reward::{Batch, RewardContext, RewardModel};
use aeirl_core::sampler::{Sampler, evaluate};
use aeirl_core::{Environment, PolicyOptimizer, Stats, VecEnv};
use anyhow::{Context, Result, bail};
use clap::Args;
use rand::SeedableRng;
use rand_distr::Distribution;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Args, Clone, Debug, Default)]
pub struct TrainArgs {
    #[command(flatten)]
    pub config: ConfigArgs,
    /// The run folder (default: `<out_dir>/<algorithm>-<task>-s<seed>`).
    #[arg(long)]
    pub run_dir: Option<PathBuf>,
    /// Continue the run in the run folder from its checkpoint.
    #[arg(long)]
    pub resume: bool,
    #[arg(long)]
    pub seed: Option<u64>,
}

/// What the policy learns from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Objective {
    /// The environment's reward (experts).
    Environment,
    /// Demonstrations, as `[imitation]` and `[reward]` say.
    Imitation,
}

/// The outcome of a training run.
pub struct TrainOutcome {
    pub run_dir: PathBuf,
    pub state: TrainerState,
    /// (env steps, mean evaluation return) of each evaluation, in order.
    pub evaluations: Vec<(u64, f64)>,
}

/// The folder of the reward model inside a checkpoint. (`<run>/checkpoint` is the latest state,
/// `<run>/best` the state of the best evaluation so far.)
pub const REWARD_DIR: &str = "reward";

/// The folder of a run's policy snapshots (`train.snapshot_every`).
pub const SNAPSHOTS_DIR: &str = "snapshots";

pub fn train(args: &TrainArgs, objective: Objective) -> Result<TrainOutcome> {
    let mut config_args = args.config.clone();
    if let Some(seed) = args.seed {
        config_args.sets.push(format!("seed={seed}"));
    }
    let config = config_args.load()?;
    if objective == Objective::Imitation {
        config.validate_imitation()?;
    }
    let Some(opt_config) = &config.optimizer else {
        bail!("no [optimizer] section: set one, e.g. --set optimizer.kind=trpo");
    };
    let mut env = config.env.build()?;
    let spec = env.spec().clone();
    let label = run_label(&config, &config_args, objective, &spec.id);
    let run_dir = args.run_dir.clone().unwrap_or_else(|| {
        config
            .out_dir
            .join(format!("{label}-{}-s{}", spec.id, config.seed))
    });
    std::fs::create_dir_all(&run_dir)
        .with_context(|| format!("cannot create {}", run_dir.display()))?;
    let ckpt_dir = run_dir.join("checkpoint");
    if !args.resume && ckpt_dir.exists() {
        bail!(
            "{} already holds a checkpoint: pass --resume to continue it, or choose another --run-dir",
            run_dir.display()
        );
    }

    let mut optimizer = opt_config.build(&spec, config.seed)?;
    let (expert, mut reward) = match objective {
        Objective::Environment => (None, None),
        Objective::Imitation => {
            let data = config.imitation.demonstrations(
                &spec,
                &config_args.sources().config_dir,
                config.seed,
            )?;
            let reward = match (&config.imitation.mode, &config.reward) {
                (Mode::Reward, Some(r)) => Some(r.build(&RewardContext {
                    spec: &spec,
                    expert: &data,
                    num_envs: config.vec_env.num_envs,
                    seed: config.seed,
                })?),
                _ => None,
            };
            (Some(data), reward)
        }
    };
    let mut state = TrainerState::default();
    if args.resume {
        let (found, saved) = checkpoint::find(&ckpt_dir)?;
        optimizer.load(&found)?;
        if let Some(r) = reward.as_mut() {
            r.load(&found.join(REWARD_DIR))?;
        }
        state = saved;
        tracing::info!(
            iteration = state.iteration,
            env_steps = state.env_steps,
            "resuming from {}",
            found.display()
        );
    }
    std::fs::write(
        run_dir.join("config.toml"),
        aeirl_core::config::to_toml(&config)?,
    )?;
    let eval_file = run_dir.join("eval.csv");
    let evals = if args.resume {
        CsvLog::resume(&eval_file, "iteration", state.iteration as f64)?
    } else {
        CsvLog::open(&eval_file, false)?
    };
    let evaluations = if args.resume {
        crate::metrics::evaluations(&eval_file)?
    } else {
        Vec::new()
    };
    let mut run = Run {
        config: &config,
        run_dir: run_dir.clone(),
        ckpt_dir,
        optimizer,
        reward,
        state,
        evals,
        evaluations,
    };

    if let Some(data) = &expert {
        let bc = &config.imitation.bc;
        if config.imitation.mode == Mode::Bc {
            run.behaviour_cloning(data, env.as_mut(), bc.iterations, true, args.resume)?;
            return run.finish(&spec.id);
        }
        if bc.warm_start > 0 && !args.resume {
            run.behaviour_cloning(data, env.as_mut(), bc.warm_start, false, false)?;
        }
        if let Some(model) = run.reward.as_mut()
            && !args.resume
        {
            let stats = model.pretrain(data).context("reward-model pretraining")?;
            if let (Some(first), Some(last)) = (
                stats.get("pretrain/error_first"),
                stats.get("pretrain/error_last"),
            ) {
                tracing::info!(
                    "reward model pretrained on the demonstrations: error {first:.3} -> {last:.3}"
                );
            }
        }
    }
    run.train_policy(expert.as_ref(), env.as_mut(), args.resume)?;
    run.finish(&spec.id)
}

/// A run's name: the `--algo` file, else what the config trains.
fn run_label(config: &RunConfig, args: &ConfigArgs, objective: Objective, task: &str) -> String {
    let kind = |t: Option<toml::Table>| {
        t.and_then(|t| t.get("kind").and_then(|k| k.as_str()).map(str::to_owned))
    };
    let base = match objective {
        Objective::Environment => {
            let opt = config
                .optimizer
                .as_ref()
                .and_then(|o| kind(aeirl_core::registry::config_table(o).ok()));
            format!("expert-{}", opt.unwrap_or_else(|| "optimizer".into()))
        }
        Objective::Imitation => match (&args.algo, config.imitation.mode) {
            (Some(algo), _) => algo.clone(),
            (None, Mode::Bc) => "bc".into(),
            (None, Mode::Reward) => config
                .reward
                .as_ref()
                .and_then(|r| kind(aeirl_core::registry::config_table(r).ok()))
                .unwrap_or_else(|| "reward".into()),
        },
    };
    let sigma = config.imitation.noise.sigma_for(task);
    if objective == Objective::Imitation && sigma > 0.0 {
        format!("{base}-noise{sigma}")
    } else {
        base
    }
}

struct Run<'a> {
    config: &'a RunConfig,
    run_dir: PathBuf,
    ckpt_dir: PathBuf,
    optimizer: Box<dyn PolicyOptimizer>,
    reward: Option<Box<dyn RewardModel>>,
    state: TrainerState,
    evals: CsvLog,
    evaluations: Vec<(u64, f64)>,
}

impl Run<'_> {
    /// Evaluates the policy's mode on the environment's reward and logs it.
    fn evaluate(&mut self, env: &mut dyn Environment, bar: &indicatif::ProgressBar) -> Result<f64> {
        let train = &self.config.train;
        // Evaluation episodes never share seeds with training episodes.
        let returns = evaluate(
            env,
            self.optimizer.as_mut(),
            train.eval_episodes,
            u64::MAX / 2,
        );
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
        // The best policy so far, by its evaluation, is kept beside the latest checkpoint.
        if self.state.best_return.is_none_or(|b| mean > b) {
            self.state.best_return = Some(mean);
            self.save_to(&self.run_dir.join("best"))?;
        }
        Ok(mean)
    }

    fn save_to(&self, dir: &Path) -> Result<()> {
        checkpoint::save(dir, &self.state, |d| {
            self.optimizer.save(d)?;
            if let Some(r) = &self.reward {
                let sub = d.join(REWARD_DIR);
                std::fs::create_dir_all(&sub)?;
                r.save(&sub)?;
            }
            Ok(())
        })
    }

    /// Saves the policy (no reward model) as `<run>/snapshots/<env steps, 9 digits>`.
    fn snapshot(&self) -> Result<()> {
        let dir = self
            .run_dir
            .join(SNAPSHOTS_DIR)
            .join(format!("{:09}", self.state.env_steps));
        std::fs::create_dir_all(dir.parent().expect("has a parent"))?;
        checkpoint::save(&dir, &self.state, |d| self.optimizer.save(d))
    }

    /// Ends the run on a non-finite value: the state of the previous iteration (kept in
    /// `last_good`) becomes the checkpoint, and the message says so.
    fn diverged(&self, what: String, last_good: &Path) -> anyhow::Error {
        let where_ = if last_good.join(checkpoint::STATE_FILE).is_file() {
            match promote(last_good, &self.ckpt_dir) {
                Ok(()) => format!("the last good checkpoint is in {}", self.ckpt_dir.display()),
                Err(e) => format!("the last good state is in {} ({e})", last_good.display()),
            }
        } else if self.ckpt_dir.exists() {
            format!("the last good checkpoint is in {}", self.ckpt_dir.display())
        } else {
            "no checkpoint was written yet".to_string()
        };
        anyhow::anyhow!(
            "iteration {}: {what}; the run diverged and stopped ({where_}; --resume replays the failing iteration, so change the config first, e.g. a smaller learning rate)",
            self.state.iteration + 1
        )
    }

    /// Behaviour cloning of the demonstrations: `iterations` Adam steps on minibatches, logged to
    /// `bc.csv`. As the algorithm, with an evaluation and a checkpoint every `bc.eval_every` steps, and
    /// resumable (from the checkpoint's step; BC's Adam moments start afresh); as a warm start, once
    /// before the first rollout.
    fn behaviour_cloning(
        &mut self,
        data: &Dataset,
        env: &mut dyn Environment,
        iterations: usize,
        as_algorithm: bool,
        resumed: bool,
    ) -> Result<()> {
        let bc = self.config.imitation.bc.clone();
        let Some(target) = self.optimizer.cloning() else {
            bail!("the configured optimiser cannot be trained by behaviour cloning");
        };
        let (o, a) = (data.obs_dim, data.act_dim);
        // Cloning learns from the first `train_fraction` of the transitions.
        let rows = ((data.len() as f64 * bc.train_fraction) as usize)
            .max(1)
            .min(data.len());
        let first = if as_algorithm && resumed {
            self.state.iteration as usize + 1
        } else {
            // A resumed run keeps the normaliser its checkpoint restored.
            if bc.fit_normalizer {
                target.fit_normalizer(&data.observations[..rows * o]);
            }
            1
        };
        let mut rng = rand_pcg::Pcg64::seed_from_u64(
            self.config.seed ^ 0xbc ^ (first as u64).wrapping_mul(7919),
        );
        let mut sampler = RowSampler::new(rows, self.config.imitation.minibatches);
        let bc_file = self.run_dir.join("bc.csv");
        let mut log = if as_algorithm && resumed {
            CsvLog::resume(&bc_file, "bc/iteration", self.state.iteration as f64)?
        } else {
            CsvLog::open(&bc_file, false)?
        };
        let bar = crate::logging::progress(iterations as u64, "BC steps");
        bar.set_position(first as u64 - 1);
        let (start, wall_before) = (Instant::now(), self.state.wall_seconds);
        let mut recent = 0.0;
        for it in first..=iterations {
            let rows = sampler.draw(bc.batch_size, &mut rng);
            let mut obs = Vec::with_capacity(rows.len() * o);
            let mut act = Vec::with_capacity(rows.len() * a);
            for &r in &rows {
                obs.extend_from_slice(&data.observations[r * o..(r + 1) * o]);
                act.extend_from_slice(&data.actions[r * a..(r + 1) * a]);
            }
            let target = self.optimizer.cloning().expect("checked above");
            let loss = target
                .clone_step(&obs, &act, bc.loss, bc.lr)
                .map_err(|e| anyhow::anyhow!("behaviour cloning step {it}: {e}"))?;
            recent += loss;
            if it % 1000 == 0 || it == iterations {
                let n = if it % 1000 == 0 { 1000 } else { it % 1000 };
                log.write(&BTreeMap::from([
                    ("bc/iteration".into(), it as f64),
                    ("loss/bc".into(), recent / n as f64),
                ]))?;
                bar.set_prefix(format!("loss {:.3}", recent / n as f64));
                recent = 0.0;
            }
            bar.set_position(it as u64);
            if as_algorithm {
                self.state.iteration = it as u64;
                self.state.wall_seconds = wall_before + start.elapsed().as_secs_f64();
                if it % bc.eval_every.max(1) == 0 || it == iterations {
                    self.evaluate(env, &bar)?;
                    self.save_to(&self.ckpt_dir)?;
                }
            }
        }
        bar.finish_and_clear();
        if !as_algorithm {
            let returns = evaluate(
                env,
                self.optimizer.as_mut(),
                self.config.train.eval_episodes,
                u64::MAX / 2,
            );
            tracing::info!(
                "behaviour-cloning warm start: {iterations} steps, return {:.1}",
                mean_std(&returns).0
            );
        }
        Ok(())
    }

    /// The main loop: on the environment's reward (`expert` None) or on the reward model's.
    fn train_policy(
        &mut self,
        expert: Option<&Dataset>,
        env: &mut dyn Environment,
        resumed: bool,
    ) -> Result<()> {
        let config = self.config;
        let opt_config = config.optimizer.as_ref().expect("checked by train");
        let venv = VecEnv::from_fn(config.vec_env.num_envs, config.vec_env.threads, || {
            config.env.build()
        })?;
        // A resumed run starts fresh episodes, seeded apart from the ones before.
        let sample_seed = config
            .seed
            .wrapping_add(self.state.iteration.wrapping_mul(1_000_003));
        let mut sampler = Sampler::new(venv, sample_seed);
        let metrics_file = self.run_dir.join("metrics.csv");
        let mut metrics = if resumed {
            CsvLog::resume(&metrics_file, "iteration", self.state.iteration as f64)?
        } else {
            CsvLog::open(&metrics_file, false)?
        };
        let mut rng = rand_pcg::Pcg64::seed_from_u64(
            config.seed ^ 0xd15c ^ self.state.iteration.wrapping_mul(7919),
        );
        let train = &config.train;
        let imitating = expert.is_some() && self.reward.is_some();
        let (g_steps, d_steps) = if imitating {
            (config.imitation.g_steps, config.imitation.d_steps)
        } else {
            (1, 0)
        };
        let steps_per_update = opt_config.steps_per_update();
        // The noise the demonstrations' actions already carry, if matching counts it.
        let demo_sigma = if config.imitation.net_of_demonstration_noise {
            config.imitation.noise.sigma_for(&env.spec().id)
        } else {
            0.0
        };
        let last_good = self.run_dir.join(".last_good");

        let (unit, cadence) = (train.unit, train.cadence_unit);
        let bar = crate::logging::progress(train.total_steps, unit_label(unit));
        bar.set_position(self.state.at(unit).min(train.total_steps));
        if imitating && self.state.env_steps == 0 {
            self.evaluate(env, &bar)?;
        }
        let start = Instant::now();
        let wall_before = self.state.wall_seconds;
        let mut recent: Vec<f64> = Vec::new();
        let now = self.state.at(cadence);
        let mut next_eval = next_multiple(now, train.eval_every);
        let mut next_ckpt = next_multiple(now, train.checkpoint_every);
        let mut next_snapshot = next_multiple(now, train.snapshot_every);
        if train.snapshot_every > 0 && self.state.env_steps == 0 {
            self.snapshot()?;
        }
        let minibatches = config.imitation.minibatches;
        let mut expert_rows = expert.map(|d| RowSampler::new(d.len(), minibatches));
        // The most recent rollouts, the reward model's policy samples.
        let keep_rollouts = config.imitation.policy_buffer;
        let mut recent_policy: std::collections::VecDeque<Batch> =
            std::collections::VecDeque::with_capacity(keep_rollouts + 1);

        while self.state.at(unit) < train.total_steps {
            // Seconds spent in each phase of this iteration (metrics columns `time/*`).
            let mut timing = Timing::default();
            let t = Instant::now();
            // The state this iteration starts from, promoted to the checkpoint if it diverges.
            self.save_to(&last_good)?;
            timing.safety_save += t.elapsed().as_secs_f64();
            let mut row: BTreeMap<String, f64> = BTreeMap::new();
            let mut rollout = None;
            for _ in 0..g_steps {
                let (t, env_before) = (Instant::now(), sampler.env_seconds);
                let mut r = sampler.collect(self.optimizer.as_mut(), steps_per_update);
                timing.sampling += t.elapsed().as_secs_f64();
                timing.env += sampler.env_seconds - env_before;
                let t = Instant::now();
                if let Some(model) = self.reward.as_mut() {
                    let learned = model.relabel(&r).with_context(|| {
                        format!("iteration {}: relabelling", self.state.iteration + 1)
                    })?;
                    if let Some(bad) = learned.iter().find(|x| !x.is_finite()) {
                        return Err(
                            self.diverged(format!("the learned reward is {bad}"), &last_good)
                        );
                    }
                    row.insert("reward/learned_mean".into(), mean(&learned));
                    r.rewards = learned;
                }
                timing.relabel += t.elapsed().as_secs_f64();
                let t = Instant::now();
                let stats = self.optimizer.update(&r);
                timing.policy_update += t.elapsed().as_secs_f64();
                let stats = match stats {
                    Ok(s) => s,
                    Err(e) => {
                        return Err(
                            self.diverged(format!("policy update failed: {e:#}"), &last_good)
                        );
                    }
                };
                if let Some((name, value)) = first_non_finite(&stats) {
                    return Err(self.diverged(format!("`{name}` is {value}"), &last_good));
                }
                self.state.env_steps += r.len() as u64;
                self.state.episodes += r.episodes.len() as u64;
                recent.extend(r.episodes.iter().map(|e| e.ret));
                row.extend(stats);
                if imitating {
                    recent_policy.push_back(Batch::from_rollout_all(&r));
                    if recent_policy.len() > keep_rollouts {
                        recent_policy.pop_front();
                    }
                }
                rollout = Some(r);
            }
            // The authors' counter: the lengths of the episodes that ended in the last rollout.
            if let Some(r) = &rollout {
                self.state.counted_steps += r.episodes.iter().map(|e| e.len as u64).sum::<u64>();
            }
            if let (Some(model), Some(data), Some(expert_rows)) =
                (self.reward.as_mut(), expert, expert_rows.as_mut())
                && model.is_learned()
                && !recent_policy.is_empty()
            {
                let t = Instant::now();
                let mut pool = recent_policy[0].clone();
                for b in recent_policy.iter().skip(1) {
                    pool.append(b);
                }
                let mut policy_rows = RowSampler::new(pool.len(), Minibatches::Epochs);
                let exploration_std = if config.imitation.match_exploration_noise {
                    let policy_std = self.optimizer.exploration_std().context(
                        "imitation.match_exploration_noise needs an optimiser with Gaussian exploration noise",
                    )?;
                    let std = imitation::matched_action_noise(&policy_std, demo_sigma);
                    row.insert(
                        "reward/expert_action_noise".into(),
                        std.iter().map(|&x| x as f64).sum::<f64>() / std.len().max(1) as f64,
                    );
                    Some(std)
                } else {
                    None
                };
                for _ in 0..d_steps {
                    let n = config.imitation.reward_batch.min(pool.len());
                    let order = match minibatches {
                        Minibatches::Independent => {
                            let mut order = imitation::shuffled(pool.len(), &mut rng);
                            order.truncate(n);
                            order
                        }
                        Minibatches::Epochs => policy_rows.draw(n, &mut rng),
                    };
                    let policy = pool.select(order);
                    let mut expert = Batch::from_dataset(data, expert_rows.draw(n, &mut rng));
                    if let Some(std) = &exploration_std {
                        for (i, a) in expert.actions.iter_mut().enumerate() {
                            let z: f32 = rand_distr::StandardNormal.sample(&mut rng);
                            *a += std[i % std.len()] * z;
                        }
                    }
                    let stats = match model.update(&expert, &policy) {
                        Ok(s) => s,
                        Err(e) => {
                            return Err(self.diverged(
                                format!("reward-model update failed: {e:#}"),
                                &last_good,
                            ));
                        }
                    };
                    if let Some((name, value)) = first_non_finite(&stats) {
                        return Err(self.diverged(format!("`{name}` is {value}"), &last_good));
                    }
                    row.extend(stats);
                }
                timing.reward_update += t.elapsed().as_secs_f64();
            }
            self.state.iteration += 1;
            row.extend(self.optimizer.weight_norms());
            row.extend(timing.stats());
            self.state.wall_seconds = wall_before + start.elapsed().as_secs_f64();
            let keep = recent.len().saturating_sub(20);
            recent.drain(..keep);

            row.insert("iteration".into(), self.state.iteration as f64);
            row.insert("env_steps".into(), self.state.env_steps as f64);
            row.insert("counted_steps".into(), self.state.counted_steps as f64);
            row.insert("wall_seconds".into(), self.state.wall_seconds);
            row.insert("episodes".into(), self.state.episodes as f64);
            let (train_ret, _) = mean_std(&recent);
            row.insert("charts/episodic_return".into(), train_ret);
            metrics.write(&row)?;
            bar.set_position(self.state.at(unit).min(train.total_steps));
            bar.set_prefix(format!("return {train_ret:.1}"));

            let last = self.state.at(unit) >= train.total_steps;
            let now = self.state.at(cadence);
            if now >= next_eval || last {
                next_eval = next_multiple(now, train.eval_every);
                self.evaluate(env, &bar)?;
            }
            if now >= next_ckpt || last {
                next_ckpt = next_multiple(now, train.checkpoint_every);
                self.save_to(&self.ckpt_dir)?;
            }
            if train.snapshot_every > 0 && (now >= next_snapshot || last) {
                next_snapshot = next_multiple(now, train.snapshot_every);
                self.snapshot()?;
            }
        }
        bar.finish_and_clear();
        let _ = std::fs::remove_dir_all(&last_good);
        Ok(())
    }

    fn finish(self, task: &str) -> Result<TrainOutcome> {
        if let Some((steps, ret)) = self.evaluations.last() {
            println!(
                "{task}: {steps} env steps, {} iterations in {:.0} s, final evaluation return {ret:.1}; run folder {}",
                self.state.iteration,
                self.state.wall_seconds,
                self.run_dir.display()
            );
        }
        Ok(TrainOutcome {
            run_dir: self.run_dir,
            state: self.state,
            evaluations: self.evaluations,
        })
    }
}

/// Where an iteration's time went.
#[derive(Default)]
struct Timing {
    /// Collecting rollouts, of which `env` inside the environment's step.
    sampling: f64,
    env: f64,
    relabel: f64,
    policy_update: f64,
    reward_update: f64,
    safety_save: f64,
}

impl Timing {
    fn stats(&self) -> Stats {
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

/// Makes `from` the checkpoint folder `to`, keeping the old one until the swap is done.
fn promote(from: &Path, to: &Path) -> std::io::Result<()> {
    let old = to.with_extension("replaced");
    let _ = std::fs::remove_dir_all(&old);
    if to.exists() {
        std::fs::rename(to, &old)?;
    }
    match std::fs::rename(from, to) {
        Ok(()) => {
            let _ = std::fs::remove_dir_all(&old);
            Ok(())
        }
        Err(e) => {
            let _ = std::fs::rename(&old, to);
            Err(e)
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

fn mean(v: &[f32]) -> f64 {
    v.iter().map(|&x| x as f64).sum::<f64>() / v.len().max(1) as f64
}

/// The first statistic that is NaN or infinite.
pub fn first_non_finite(stats: &Stats) -> Option<(&String, f64)> {
    stats
        .iter()
        .find(|(_, v)| !v.is_finite())
        .map(|(k, v)| (k, *v))
}
