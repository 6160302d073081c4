//! `aeirl expert train`: train a policy on the environment's own reward (TRPO or PPO, per config), with
//! a progress bar, periodic evaluation, CSV metrics, atomic checkpoints and `--resume`.
//! `aeirl expert collect`: roll out a trained policy and write a demonstration dataset.

use crate::checkpoint::{self, TrainerState};
use crate::cli::ConfigArgs;
use crate::metrics::CsvLog;
use aeirl_core::config::RunConfig;
use aeirl_core::dataset::mean_std;
use aeirl_core::rollout::{Policy, collect};
use aeirl_core::sampler::{Sampler, evaluate};
use aeirl_core::{BoxSpace, PolicyOptimizer, Stats, VecEnv};
use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Subcommand)]
pub enum ExpertCommand {
    /// Train a policy on the environment's reward.
    Train(TrainArgs),
    /// Roll out a trained policy and write a dataset.
    Collect(CollectArgs),
}

#[derive(Args, Debug)]
pub struct TrainArgs {
    #[command(flatten)]
    pub config: ConfigArgs,
    /// The run folder (default: `<out_dir>/expert-<task>-<optimizer>-s<seed>`).
    #[arg(long)]
    pub run_dir: Option<PathBuf>,
    /// Continue the run in the run folder from its checkpoint.
    #[arg(long)]
    pub resume: bool,
    #[arg(long)]
    pub seed: Option<u64>,
}

#[derive(Args, Debug)]
pub struct CollectArgs {
    /// A checkpoint folder written by `expert train` (its run's config.toml sits one level up).
    #[arg(long)]
    pub policy: PathBuf,
    #[arg(long, default_value_t = 25)]
    pub episodes: usize,
    /// Episode `i` is reset with seed `seed + i`.
    #[arg(long, default_value_t = 1000)]
    pub seed: u64,
    /// Sample actions instead of taking the policy's mode.
    #[arg(long)]
    pub stochastic: bool,
    #[arg(long)]
    pub out: PathBuf,
}

pub fn run(command: &ExpertCommand) -> Result<()> {
    match command {
        ExpertCommand::Train(args) => train(args).map(|_| ()),
        ExpertCommand::Collect(args) => collect_dataset(args),
    }
}

/// The outcome of a training run.
pub struct TrainOutcome {
    pub run_dir: PathBuf,
    pub state: TrainerState,
    /// The mean evaluation return of each evaluation, in order.
    pub evaluations: Vec<(u64, f64)>,
}

pub fn train(args: &TrainArgs) -> Result<TrainOutcome> {
    let mut config_args = args.config.clone();
    if let Some(seed) = args.seed {
        config_args.sets.push(format!("seed={seed}"));
    }
    let config = config_args.load()?;
    let Some(opt_config) = &config.optimizer else {
        bail!("no [optimizer] section: set one, e.g. --set optimizer.kind=trpo");
    };
    let mut env = config.env.build()?;
    let spec = env.spec().clone();
    let kind = aeirl_core::registry::config_table(opt_config)
        .ok()
        .and_then(|t| t.get("kind").and_then(|k| k.as_str()).map(str::to_owned))
        .unwrap_or_else(|| "optimizer".into());
    let run_dir = args.run_dir.clone().unwrap_or_else(|| {
        config
            .out_dir
            .join(format!("expert-{}-{kind}-s{}", spec.id, config.seed))
    });
    std::fs::create_dir_all(&run_dir)
        .with_context(|| format!("cannot create {}", run_dir.display()))?;
    let ckpt_dir = run_dir.join("checkpoint");

    let mut optimizer = opt_config.build(&spec, config.seed)?;
    let mut state = TrainerState::default();
    if args.resume {
        let (found, saved) = checkpoint::find(&ckpt_dir)?;
        optimizer.load(&found)?;
        state = saved;
        tracing::info!(
            iteration = state.iteration,
            env_steps = state.env_steps,
            "resuming from {}",
            found.display()
        );
    } else if ckpt_dir.exists() {
        bail!(
            "{} already holds a checkpoint: pass --resume to continue it, or choose another --run-dir",
            run_dir.display()
        );
    }
    std::fs::write(
        run_dir.join("config.toml"),
        aeirl_core::config::to_toml(&config)?,
    )?;

    let venv = VecEnv::from_fn(config.vec_env.num_envs, config.vec_env.threads, || {
        config.env.build()
    })?;
    // A resumed run starts fresh episodes, seeded apart from the ones before.
    let sample_seed = config
        .seed
        .wrapping_add(state.iteration.wrapping_mul(1_000_003));
    let mut sampler = Sampler::new(venv, sample_seed);
    let mut metrics = CsvLog::open(&run_dir.join("metrics.csv"), args.resume)?;
    let mut evals = CsvLog::open(&run_dir.join("eval.csv"), args.resume)?;
    let train = &config.train;
    let steps_per_update = opt_config.steps_per_update();

    let bar = crate::logging::progress(train.total_steps, "env steps");
    bar.set_position(state.env_steps.min(train.total_steps));
    let start = Instant::now();
    let wall_before = state.wall_seconds;
    let mut evaluations = Vec::new();
    let mut recent: Vec<f64> = Vec::new();
    let mut next_eval = next_multiple(state.env_steps, train.eval_every);
    let mut next_ckpt = next_multiple(state.env_steps, train.checkpoint_every);
    let save_checkpoint = |optimizer: &dyn PolicyOptimizer, state: &TrainerState| {
        checkpoint::save(&ckpt_dir, state, |dir| optimizer.save(dir))
    };

    while state.env_steps < train.total_steps {
        let rollout = sampler.collect(optimizer.as_mut(), steps_per_update);
        let stats = optimizer.update(&rollout).with_context(|| {
            format!(
                "iteration {} (env step {})",
                state.iteration + 1,
                state.env_steps
            )
        });
        let stats = match stats {
            Ok(s) => s,
            Err(e) => {
                // The last good checkpoint is already on disk; say so.
                return Err(e.context(format!(
                    "training stopped; the last good checkpoint is in {}",
                    ckpt_dir.display()
                )));
            }
        };
        check_finite(&stats, state.iteration + 1)?;
        state.iteration += 1;
        state.env_steps += rollout.len() as u64;
        state.episodes += rollout.episodes.len() as u64;
        state.wall_seconds = wall_before + start.elapsed().as_secs_f64();
        recent.extend(rollout.episodes.iter().map(|e| e.ret));
        let keep = recent.len().saturating_sub(20);
        recent.drain(..keep);

        let mut row: BTreeMap<String, f64> = stats.into_iter().collect();
        row.insert("iteration".into(), state.iteration as f64);
        row.insert("env_steps".into(), state.env_steps as f64);
        row.insert("wall_seconds".into(), state.wall_seconds);
        row.insert("episodes".into(), state.episodes as f64);
        let (train_ret, _) = mean_std(&recent);
        row.insert("charts/episodic_return".into(), train_ret);
        metrics.write(&row)?;
        bar.set_position(state.env_steps.min(train.total_steps));
        bar.set_prefix(format!("return {train_ret:.1}"));

        let last = state.env_steps >= train.total_steps;
        if state.env_steps >= next_eval || last {
            next_eval = next_multiple(state.env_steps, train.eval_every);
            let returns = evaluate(
                env.as_mut(),
                optimizer.as_mut(),
                train.eval_episodes,
                // Evaluation episodes never share seeds with training episodes.
                u64::MAX / 2,
            );
            let (mean, std) = mean_std(&returns);
            evals.write(&BTreeMap::from([
                ("env_steps".into(), state.env_steps as f64),
                ("eval/return_mean".into(), mean),
                ("eval/return_std".into(), std),
            ]))?;
            evaluations.push((state.env_steps, mean));
            bar.suspend(|| {
                tracing::info!(
                    env_steps = state.env_steps,
                    "evaluation: return {mean:.1} +- {std:.1} ({} episodes)",
                    returns.len()
                )
            });
        }
        if state.env_steps >= next_ckpt || last {
            next_ckpt = next_multiple(state.env_steps, train.checkpoint_every);
            save_checkpoint(optimizer.as_ref(), &state)?;
        }
    }
    bar.finish_and_clear();
    if let Some((steps, ret)) = evaluations.last() {
        println!(
            "{}: {steps} env steps in {:.0} s, final evaluation return {ret:.1}; run folder {}",
            spec.id,
            state.wall_seconds,
            run_dir.display()
        );
    }
    Ok(TrainOutcome {
        run_dir,
        state,
        evaluations,
    })
}

fn next_multiple(now: u64, every: u64) -> u64 {
    let every = every.max(1);
    (now / every + 1) * every
}

/// A NaN or an infinity in an update's statistics ends the run with a message naming it.
pub fn check_finite(stats: &Stats, iteration: u64) -> Result<()> {
    if let Some((name, value)) = stats.iter().find(|(_, v)| !v.is_finite()) {
        bail!("iteration {iteration}: `{name}` is {value}; the run diverged");
    }
    Ok(())
}

/// A trained optimiser acting as a plain policy: its mode (or a sample), clipped to the bounds.
struct Acting<'a> {
    optimizer: &'a mut dyn PolicyOptimizer,
    space: BoxSpace,
    name: String,
    stochastic: bool,
    obs: Vec<f32>,
}

impl Policy for Acting<'_> {
    fn name(&self) -> String {
        self.name.clone()
    }

    fn act(&mut self, observation: &[f64], action: &mut [f32]) {
        self.obs.clear();
        self.obs.extend(observation.iter().map(|&x| x as f32));
        self.optimizer.act(&self.obs, !self.stochastic, action);
        for (d, a) in action.iter_mut().enumerate() {
            *a = a.clamp(self.space.low[d] as f32, self.space.high[d] as f32);
        }
    }
}

/// Loads the optimiser of a checkpoint folder, with its run's config.
pub fn load_checkpoint(ckpt: &Path) -> Result<(RunConfig, Box<dyn PolicyOptimizer>)> {
    let (found, _) = checkpoint::find(ckpt)?;
    let run_dir = found
        .parent()
        .ok_or_else(|| anyhow::anyhow!("{} has no parent folder", found.display()))?;
    let config_file = run_dir.join("config.toml");
    if !config_file.is_file() {
        bail!("{} has no config.toml beside it", found.display());
    }
    let sources = aeirl_core::config::ConfigSources {
        files: vec![config_file],
        ..aeirl_core::config::ConfigSources::new()
    };
    let config: RunConfig = aeirl_core::config::load(&sources)?;
    let Some(opt_config) = &config.optimizer else {
        bail!("the run's config has no [optimizer] section");
    };
    let spec = config.env.build()?.spec().clone();
    let mut optimizer = opt_config.build(&spec, config.seed)?;
    optimizer.load(&found)?;
    Ok((config, optimizer))
}

fn collect_dataset(args: &CollectArgs) -> Result<()> {
    if args.episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    let (config, mut optimizer) = load_checkpoint(&args.policy)?;
    let mut env = config.env.build()?;
    let spec = env.spec().clone();
    let mut policy = Acting {
        optimizer: optimizer.as_mut(),
        space: spec.action_space.clone(),
        name: args.policy.display().to_string(),
        stochastic: args.stochastic,
        obs: Vec::new(),
    };
    let bar = crate::logging::progress(args.episodes as u64, "episodes");
    let data = collect(
        env.as_mut(),
        &mut policy,
        args.episodes,
        args.seed,
        |_, ret| {
            bar.set_prefix(format!("last return {ret:.1}"));
            bar.inc(1);
        },
    );
    bar.finish_and_clear();
    if let Some(dir) = args.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    data.save(&args.out)?;
    let (mean, std) = mean_std(&data.metadata.episode_returns);
    println!(
        "{}: {} episodes, {} steps: return {mean:.2} +- {std:.2}; wrote {}",
        spec.id,
        args.episodes,
        data.len(),
        args.out.display()
    );
    Ok(())
}
