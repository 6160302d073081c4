//! `aeirl bench env`: for each task, in one run, the bare `mj_step` rate, the env-step rate of one
//! environment (frame skip, observation, reward, resets included) and of the vectorised environment,
//! each as a ratio to the bare rate divided by the frame skip.

use crate::args::ConfigArgs;
use aeirl_core::{EnvConfig, Environment, VecEnv};
use aeirl_core::{Policy, RandomPolicy};
use aeirl_train::Objective;
use aeirl_train::config::ConfigSources;
use anyhow::{Context, Result, ensure};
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
    Ok(aeirl_train::config::load::<aeirl_train::settings::RunConfig>(&sources)?.env)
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
    let (outcome, spec, bare) =
        timed_training(&args.config, args.steps, Objective::Environment, dir.path())?;
    let task = &spec.id;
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
/// outcome, the task's spec and the bare rate.
fn timed_training(
    config: &ConfigArgs,
    steps: u64,
    objective: Objective,
    dir: &Path,
) -> Result<(aeirl_train::TrainOutcome, aeirl_core::EnvSpec, f64)> {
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
            fresh: false,
            empty_replay: false,
            seed: Some(loaded.seed),
        },
        objective,
    )?;
    Ok((outcome, env.spec().clone(), bare))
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
    let (outcome, spec, bare) =
        timed_training(&config, args.steps, Objective::Imitation, dir.path())?;
    let task = &spec.id;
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
    let rows = aeirl_train::metrics::read_columns(path, &[column])?;
    Ok(rows.iter().map(|r| r[0]).filter(|x| x.is_finite()).sum())
}

#[derive(Args, Debug)]
pub struct BenchSacArgs {
    /// The task (and any config layers: --config, --set optimizer.hidden=[64, 64], ...).
    #[command(flatten)]
    pub config: ConfigArgs,
    /// Env steps with updates to time, after the 10k random warm-up steps.
    #[arg(long, default_value_t = 5_000)]
    pub steps: u64,
}

/// SAC's multiply-adds per gradient step, per minibatch row: the actor forward on s and s'
/// (4 passes with its backward), the twin critics forward on (s, a), their targets on s', their
/// backward (12 passes together with the actor loss's forward and input-gradient pass).
fn sac_macs_per_row(obs: usize, act: usize, hidden: &[usize]) -> f64 {
    let macs = |sizes: Vec<usize>| -> f64 { sizes.windows(2).map(|w| (w[0] * w[1]) as f64).sum() };
    let mut actor = vec![obs];
    actor.extend(hidden);
    actor.push(2 * act);
    let mut critic = vec![obs + act];
    critic.extend(hidden);
    critic.push(1);
    4.0 * macs(actor) + 12.0 * macs(critic)
}

/// One timed SAC run of `aeirl bench sac`.
struct SacTiming {
    task: String,
    hidden: Vec<usize>,
    batch: usize,
    obs_dim: usize,
    act_dim: usize,
    /// Env steps per second after the warm-up, updates included.
    rate: f64,
    /// Milliseconds per gradient step (its minibatch's relabelling included).
    ms: f64,
}

/// Trains SAC for `warm + steps` env steps and times the part after the warm-up.
fn time_sac(config: &ConfigArgs, warm: u64, steps: u64) -> Result<SacTiming> {
    let dir = tempfile::tempdir()?;
    let (outcome, spec, _) =
        timed_training(config, warm + steps, Objective::Environment, dir.path())?;
    let resolved: toml::Table = toml::from_str(&std::fs::read_to_string(
        outcome.run_dir.join("config.toml"),
    )?)?;
    let opt = resolved["optimizer"]
        .as_table()
        .context("an [optimizer] table")?;
    let hidden: Vec<usize> = opt["hidden"]
        .as_array()
        .context("a list of widths")?
        .iter()
        .map(|w| w.as_integer().unwrap_or(0) as usize)
        .collect();
    let batch = opt["batch_size"].as_integer().unwrap_or(0) as usize;
    // The clock from every row; the updates from the rows after the warm-up (the only ones with
    // the column filled in).
    let metrics = outcome.run_dir.join("metrics.csv");
    let clock = aeirl_train::metrics::read_columns(&metrics, &["env_steps", "wall_seconds"])?;
    let updates =
        aeirl_train::metrics::read_columns(&metrics, &["env_steps", "time/policy_update"])?;
    let at_warm = clock.iter().find(|r| r[0] as u64 >= warm);
    let (Some(at_warm), Some(last)) = (at_warm, clock.last()) else {
        anyhow::bail!("no metrics rows after the warm-up: pass more --steps");
    };
    let steps = last[0] - at_warm[0];
    ensure!(
        steps > 0.0,
        "no metrics rows after the warm-up: pass more --steps"
    );
    let updates: f64 = updates
        .iter()
        .filter(|r| r[0] > at_warm[0])
        .map(|r| r[1])
        .sum();
    Ok(SacTiming {
        task: spec.id.clone(),
        hidden,
        batch,
        obs_dim: spec.observation_space.dim(),
        act_dim: spec.action_space.dim(),
        rate: steps / (last[1] - at_warm[1]),
        ms: updates / steps * 1e3,
    })
}

/// `aeirl bench sac`: SAC's env steps per second with one gradient step each (after the warm-up),
/// the milliseconds of a gradient step, how much of it is per-op overhead (the same run with 4-4
/// hidden layers has the same ops at no arithmetic to speak of), and the arithmetic rate of the
/// gradient step beside the core's measured FMA peak ([`crate::fma_peak`]) for the vector width
/// this build's matmuls use on this CPU, measured before and after the timed run (the share is of
/// their mean).
pub fn sac(args: &BenchSacArgs) -> Result<()> {
    let mut base = args.config.clone();
    if base.env.is_none() {
        base.env = Some("hopper".into());
    }
    base.sets.splice(
        0..0,
        [
            "optimizer.kind=sac".to_string(),
            "optimizer.learning_starts=10000".to_string(),
            "train.log_every=1000".to_string(),
        ],
    );
    let warm = 10_000u64;
    let peaks = crate::fma_peak::measure(0.3, 3);
    let isa = aeirl_nn::matmul_isa();
    println!(
        "machine: {}; threads: {}; FMA peak of one core: {}",
        aeirl_lab::provenance::machine(),
        std::env::var("RAYON_NUM_THREADS")
            .unwrap_or_else(|_| "all (RAYON_NUM_THREADS unset)".into()),
        peaks
            .iter()
            .map(|p| format!("{:.1} GFLOP/s ({})", p.gflops, p.isa))
            .collect::<Vec<_>>()
            .join(", ")
    );
    println!(
        "| task | hidden | batch | env steps/s with updates | ms per gradient step | GFLOP/s | of the {isa} peak | per-op overhead ms (4-4 net) |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    let t = time_sac(&base, warm, args.steps)?;
    // The peak again once the timed run is over: on a shared host it moves, and the share is only
    // as good as the peak it divides by.
    let after = crate::fma_peak::measure(0.3, 3);
    let mut tiny = base.clone();
    tiny.sets.push("optimizer.hidden=[4, 4]".into());
    let overhead = time_sac(&tiny, warm, args.steps)?.ms;
    let flops = sac_macs_per_row(t.obs_dim, t.act_dim, &t.hidden) * t.batch as f64 * 2.0;
    let gflops = flops / (t.ms * 1e-3) / 1e9;
    let peak_of =
        |peaks: &[crate::fma_peak::Peak]| peaks.iter().find(|p| p.isa == isa).map(|p| p.gflops);
    let of_peak = match (peak_of(&peaks), peak_of(&after)) {
        (Some(before), Some(after)) => {
            let mean = (before + after) / 2.0;
            format!(
                "{:.0}% (of {mean:.1}: {before:.1} before, {after:.1} after)",
                100.0 * gflops / mean
            )
        }
        _ => "-".into(),
    };
    let widths: Vec<String> = t.hidden.iter().map(|w| w.to_string()).collect();
    println!(
        "| {} | {} | {} | {:.0} | {:.2} | {gflops:.1} | {of_peak} | {overhead:.2} |",
        t.task,
        widths.join("-"),
        t.batch,
        t.rate,
        t.ms
    );
    Ok(())
}

#[derive(Args, Debug)]
pub struct BenchAdamArgs {
    /// Hidden widths of the network (default: SAC's critic on Hopper, 14 inputs, 256-256, 1 output).
    #[arg(long, value_delimiter = ',', default_value = "256,256")]
    pub hidden: Vec<usize>,
    /// Network inputs.
    #[arg(long, default_value_t = 14)]
    pub inputs: usize,
    /// Optimiser steps to time for each Adam.
    #[arg(long, default_value_t = 300)]
    pub steps: usize,
}

/// Milliseconds per `ModuleOptimizer::step` (the gradient computed outside the clock) over `steps`
/// steps on a fresh copy of `net`, and the trained parameters.
fn time_adam(
    net: &aeirl_nn::Mlp,
    mut optimizer: aeirl_nn::burn::optim::ModuleOptimizer,
    x: &aeirl_nn::Tensor<2>,
    steps: usize,
) -> (f64, Vec<f32>) {
    use aeirl_nn::burn::module::Module;
    use aeirl_nn::burn::optim::GradientsParams;
    let mut net = net.clone();
    let mut clock = std::time::Duration::ZERO;
    for _ in 0..steps {
        let loss = net.forward_relu(x.clone()).powf_scalar(2.0).mean();
        let grads = GradientsParams::from_grads(loss.backward(), &net);
        let start = Instant::now();
        net = optimizer.step(3e-4, net, grads);
        clock += start.elapsed();
    }
    let ms = clock.as_secs_f64() * 1e3 / steps as f64;
    (ms, aeirl_nn::params::flat_params(&net.valid()))
}

/// `aeirl bench adam`: burn's Adam against aeirl's fused Adam on one network, the time of the
/// optimiser step alone, and whether the two trained the same bits.
pub fn adam(args: &BenchAdamArgs) -> Result<()> {
    ensure!(args.steps > 0, "--steps must be positive");
    let device = aeirl_nn::Device::flex().autodiff();
    let config = aeirl_nn::MlpConfig::new(args.inputs, &args.hidden, 1);
    let net = aeirl_nn::seeded(&device, 0, || {
        let net = config.init(&device, 1.0);
        aeirl_nn::params::flat_params(&net);
        net
    });
    let rows = 256;
    let x = aeirl_nn::matrix(
        (0..rows * args.inputs)
            .map(|i| ((i * 7919 % 101) as f32 - 50.0) / 50.0)
            .collect(),
        rows,
        args.inputs,
        &device,
    );
    let burns = aeirl_nn::burn::optim::AdamConfig::new()
        .with_epsilon(1e-8)
        .init();
    let (burn_ms, burn_params) = time_adam(&net, burns, &x, args.steps);
    let (fused_ms, fused_params) = time_adam(&net, aeirl_nn::adam::adam(), &x, args.steps);
    let same = burn_params
        .iter()
        .zip(&fused_params)
        .all(|(a, b)| a.to_bits() == b.to_bits());
    println!("| parameters | burn's Adam ms/step | fused Adam ms/step | speed-up | same bits |");
    println!("|---|---|---|---|---|");
    println!(
        "| {} | {burn_ms:.3} | {fused_ms:.3} | {:.2}x | {} |",
        burn_params.len(),
        burn_ms / fused_ms,
        if same { "yes" } else { "no" }
    );
    Ok(())
}

#[derive(Args, Debug)]
pub struct BenchDatasetsArgs {
    /// Episode counts of the Minari datasets to read (each episode 10 steps of Hopper's sizes).
    #[arg(long, value_delimiter = ',', default_value = "1000,2000,4000,8000")]
    pub episodes: Vec<usize>,
}

/// `aeirl bench datasets`: the time to read (and validate) Minari datasets of growing episode
/// counts, and the same transitions as an `.npz`: reading should grow linearly with the episodes.
pub fn datasets(args: &BenchDatasetsArgs) -> Result<()> {
    use aeirl_core::dataset::Dataset;
    let dir = tempfile::tempdir()?;
    let (obs_dim, act_dim, steps) = (11, 3, 10);
    println!(
        "| episodes | transitions | Minari read (s) | per 1000 episodes (s) | .npz read (s) |"
    );
    println!("|---:|---:|---:|---:|---:|");
    for &episodes in &args.episodes {
        let mut data = Dataset::new(obs_dim, act_dim);
        for e in 0..episodes {
            for t in 0..steps {
                let x = (e * steps + t) as f64 * 1e-3;
                data.push(
                    &vec![x; obs_dim],
                    &vec![0.1; act_dim],
                    1.0,
                    &vec![x + 1e-3; obs_dim],
                    t + 1 == steps,
                    false,
                    None,
                );
            }
        }
        let (low, high) = (vec![-1.0; act_dim], vec![1.0; act_dim]);
        let task = aeirl_core::minari::MinariTask {
            env_id: "Hopper-v5",
            max_episode_steps: Some(1000),
            action_low: &low,
            action_high: &high,
        };
        let id = format!("bench/hopper/e{episodes}-v0");
        let folder = aeirl_core::minari::write_minari(&data, dir.path(), &id, &task, false)?;
        let npz = dir.path().join(format!("e{episodes}.npz"));
        data.save(&npz)?;
        let start = std::time::Instant::now();
        let back = Dataset::load(&folder, None)?;
        let minari = start.elapsed().as_secs_f64();
        anyhow::ensure!(back.len() == data.len(), "read back {} rows", back.len());
        let start = std::time::Instant::now();
        Dataset::load(&npz, None)?;
        let npz_s = start.elapsed().as_secs_f64();
        println!(
            "| {episodes} | {} | {minari:.3} | {:.3} | {npz_s:.3} |",
            data.len(),
            minari / episodes as f64 * 1000.0
        );
    }
    Ok(())
}
