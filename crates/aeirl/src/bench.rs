//! `aeirl bench env`: for each task, in one run, the bare `mj_step` rate, the env-step rate of one
//! environment (frame skip, observation, reward, resets included) and of the vectorised environment,
//! each as a ratio to the bare rate divided by the frame skip.

use crate::args::ConfigArgs;
use aeirl_core::config::ConfigSources;
use aeirl_core::{EnvConfig, Environment, VecEnv};
use aeirl_core::{Policy, RandomPolicy};
use aeirl_train::Objective;
use anyhow::Result;
use clap::Args;
use std::path::Path;
use std::time::Instant;

const TASKS: [&str; 7] = [
    "Hopper-v5",
    "Walker2d-v5",
    "HalfCheetah-v5",
    "Swimmer-v5",
    "Ant-v5",
    "Humanoid-v5",
    "InvertedPendulum-v5",
];

const REPEATS: usize = 3;

#[derive(Args, Debug)]
pub struct BenchEnvArgs {
    /// Env steps per measurement.
    #[arg(long, default_value_t = 20_000)]
    pub steps: usize,
    /// Tasks to measure (default: all seven).
    #[arg(long = "task")]
    pub tasks: Vec<String>,
    /// Copies in the vectorised measurement.
    #[arg(long, default_value_t = 8)]
    pub num_envs: usize,
    /// Threads of the vectorised measurement.
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
}

fn default_config(id: &str) -> Result<Box<dyn EnvConfig>> {
    // The task's defaults only: no user environment variables.
    let sources = ConfigSources {
        task: Some(id.to_string()),
        ..ConfigSources::in_dir(crate::args::default_config_dir())
    };
    Ok(aeirl_core::config::load::<aeirl_core::config::RunConfig>(&sources)?.env)
}

/// One environment with random actions; returns (env steps per second, mean episode length).
fn single(env: &mut dyn Environment, steps: usize) -> (f64, f64) {
    let mut policy = RandomPolicy::new(&env.spec().action_space, 0);
    let mut action = vec![0.0f32; env.spec().action_space.dim()];
    env.reset(Some(0));
    let (mut episodes, mut in_episode) = (0usize, 0usize);
    let mut lengths = 0usize;
    let start = Instant::now();
    for _ in 0..steps {
        // A random policy ignores the observation: none is converted, so the rate is the env's.
        policy.act(&[], false, &mut action);
        let step = env.step(&action);
        in_episode += 1;
        if step.done() {
            episodes += 1;
            lengths += in_episode;
            in_episode = 0;
            env.reset(None);
        }
    }
    let rate = steps as f64 / start.elapsed().as_secs_f64();
    let mean_len = if episodes == 0 {
        steps as f64
    } else {
        lengths as f64 / episodes as f64
    };
    (rate, mean_len)
}

fn vectorised(
    config: &dyn EnvConfig,
    steps: usize,
    num_envs: usize,
    threads: usize,
) -> Result<f64> {
    let mut venv = VecEnv::from_fn(num_envs, threads, || config.build())?;
    let mut policy = RandomPolicy::new(&venv.spec().action_space, 0);
    let act_dim = venv.spec().action_space.dim();
    let mut actions = vec![0.0f32; act_dim * num_envs];
    venv.reset(Some(0));
    let rounds = steps.div_ceil(num_envs);
    let start = Instant::now();
    for _ in 0..rounds {
        policy.act(&[], false, &mut actions);
        venv.step(&actions);
    }
    Ok((rounds * num_envs) as f64 / start.elapsed().as_secs_f64())
}

pub fn env(args: &BenchEnvArgs) -> Result<()> {
    let tasks: Vec<String> = if args.tasks.is_empty() {
        TASKS.iter().map(|s| s.to_string()).collect()
    } else {
        args.tasks.clone()
    };
    println!(
        "| task | frame skip | mj_step/s | bare env-step/s (mj_step/s / frame skip) | 1 env step/s | ratio | {} envs on {} threads step/s | ratio |",
        args.num_envs, args.threads
    );
    println!("|---|---|---|---|---|---|---|---|");
    for id in &tasks {
        let config = default_config(id)?;
        let mut env = config.build()?;
        // Warm up, and learn the mean episode length so the bare loop resets as often.
        let (_, mean_len) = single(env.as_mut(), args.steps / 4);
        // Best of `REPEATS` interleaved measurements, to damp the noise of a shared machine.
        let (mut env_rate, mut vec_rate, mut raw_rate) = (0.0f64, 0.0f64, 0.0f64);
        let mut frame_skip = 1;
        for _ in 0..REPEATS {
            let raw = aeirl_mujoco::bench::raw_rate(id, args.steps, mean_len.round() as usize, 0)?;
            raw_rate = raw_rate.max(raw.mj_steps_per_sec);
            frame_skip = raw.frame_skip;
            env_rate = env_rate.max(single(env.as_mut(), args.steps).0);
            vec_rate = vec_rate.max(vectorised(
                config.as_ref(),
                args.steps,
                args.num_envs,
                args.threads,
            )?);
        }
        let raw = aeirl_mujoco::bench::RawRate {
            mj_steps_per_sec: raw_rate,
            frame_skip,
        };
        let bare = raw.mj_steps_per_sec / raw.frame_skip as f64;
        println!(
            "| {id} | {} | {:.0} | {bare:.0} | {env_rate:.0} | {:.2} | {vec_rate:.0} | {:.2} |",
            raw.frame_skip,
            raw.mj_steps_per_sec,
            env_rate / bare,
            vec_rate / bare
        );
    }
    Ok(())
}

#[derive(Args, Debug)]
pub struct BenchTrainArgs {
    #[command(flatten)]
    pub config: ConfigArgs,
    /// Env steps of training to time.
    #[arg(long, default_value_t = 51_200)]
    pub steps: u64,
}

/// `aeirl bench train`: the whole training loop (sampling, value predictions, policy and value
/// updates, per-iteration safety saves) on the environment's reward, against the bare env-step rate
/// of the same task in the same run.
pub fn train(args: &BenchTrainArgs) -> Result<()> {
    let dir = tempfile::tempdir()?;
    let (outcome, task, bare) =
        timed_training(&args.config, args.steps, Objective::Environment, dir.path())?;
    let metrics = outcome.run_dir.join("metrics.csv");
    let rate = outcome.state.env_steps as f64 / outcome.state.wall_seconds;
    let returns = aeirl_train::metrics::read_columns(&metrics, &["charts/episodic_return"])?;
    let last = returns.last().map_or(f64::NAN, |r| r[0]);
    println!(
        "| task | env steps | bare env-step/s | training env-step/s | ratio | sampling s | updates s | last 20 episodes' return |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    println!(
        "| {task} | {} | {bare:.0} | {rate:.0} | {:.2} | {:.1} | {:.1} | {last:.1} |",
        outcome.state.env_steps,
        rate / bare,
        column_sum(&metrics, "time/sampling")?,
        column_sum(&metrics, "time/policy_update")?,
    );
    Ok(())
}

/// Trains `steps` env steps of `config` (one evaluation episode at the end, no checkpoint on the
/// way) into `dir`, after measuring the task's bare env-step rate with a random policy. Returns the
/// outcome, the task id and the bare rate.
fn timed_training(
    config: &ConfigArgs,
    steps: u64,
    objective: Objective,
    dir: &Path,
) -> Result<(aeirl_train::TrainOutcome, String, f64)> {
    let loaded = config.load()?;
    let mut env = loaded.env.build()?;
    let (bare, _) = single(env.as_mut(), 20_000);
    let mut config = config.clone();
    config.sets.extend([
        format!("train.total_steps={steps}"),
        format!("train.eval_every={}", u64::MAX / 4),
        format!("train.checkpoint_every={}", u64::MAX / 4),
        "train.eval_episodes=1".to_string(),
    ]);
    let outcome = crate::train::train(
        &crate::train::TrainArgs {
            config,
            run_dir: Some(dir.join("run")),
            resume: false,
            seed: Some(loaded.seed),
        },
        objective,
    )?;
    Ok((outcome, env.spec().id.clone(), bare))
}

#[derive(Args, Debug)]
pub struct BenchImitationArgs {
    /// The algorithm file (configs/algo) and the task.
    #[command(flatten)]
    pub config: ConfigArgs,
    /// Env steps of training to time.
    #[arg(long, default_value_t = 102_400)]
    pub steps: u64,
}

/// `aeirl bench imitation`: the whole imitation loop (sampling, relabelling by the reward model,
/// policy updates, reward-model updates, per-iteration safety saves) against the bare env-step rate
/// of the same task in the same run, and the process's peak memory.
pub fn imitation(args: &BenchImitationArgs) -> Result<()> {
    let mut config = args.config.clone();
    if config.algo.is_none() {
        config.algo = Some("aeirl".into());
    }
    if config.env.is_none() {
        config.env = Some("hopper".into());
    }
    let dir = tempfile::tempdir()?;
    let (outcome, task, bare) =
        timed_training(&config, args.steps, Objective::Imitation, dir.path())?;
    let rate = outcome.state.env_steps as f64 / outcome.state.wall_seconds;
    let peak = peak_memory_mb();
    // The share of the loop spent inside env.step: the learning machinery's overhead, measured on
    // the learning policy's own trajectories (whose steps cost more than a random policy's).
    let env_seconds = column_sum(&outcome.run_dir.join("metrics.csv"), "time/env")?;
    println!(
        "| task | algorithm | env steps | bare env-step/s (random policy) | imitation env-step/s | ratio | env.step share of the loop | peak memory MB |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    println!(
        "| {task} | {} | {} | {bare:.0} | {rate:.0} | {:.2} | {:.2} | {} |",
        config.algo.as_deref().unwrap_or("aeirl"),
        outcome.state.env_steps,
        rate / bare,
        env_seconds / outcome.state.wall_seconds,
        peak.map_or("?".to_string(), |m| format!("{m:.0}"))
    );
    Ok(())
}

/// The process's peak resident memory (VmHWM), in MB, where /proc tells it.
pub fn peak_memory_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

/// The sum of one column of a metrics CSV.
fn column_sum(path: &std::path::Path, column: &str) -> Result<f64> {
    let text = std::fs::read_to_string(path)?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let Some(col) = header.iter().position(|h| *h == column) else {
        anyhow::bail!("{} has no column {column}", path.display());
    };
    Ok(lines
        .filter_map(|l| l.split(',').nth(col)?.parse::<f64>().ok())
        .sum())
}
