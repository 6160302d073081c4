//! `aeirl bench train` and `aeirl bench imitation`: the whole loop against the bare env-step rate.

use super::single;
use crate::args::ConfigArgs;
use aeirl_train::{Objective, RunSpec};
use anyhow::Result;
use clap::Args;
use std::path::Path;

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
pub(super) fn timed_training(
    config: &ConfigArgs,
    steps: u64,
    objective: Objective,
    dir: &Path,
) -> Result<(aeirl_train::TrainOutcome, aeirl_core::EnvSpec, f64)> {
    let loaded = config.load()?;
    let mut env = loaded.env.build()?;
    let (bare, _) = single(env.as_mut(), 20_000);
    let mut layers = config.sources();
    layers.sets.extend([
        format!("train.total_steps={steps}"),
        format!("train.eval_every={}", u64::MAX / 4),
        format!("train.checkpoint_every={}", u64::MAX / 4),
        "train.eval_episodes=1".to_string(),
        format!("seed={}", loaded.seed),
    ]);
    let outcome = RunSpec {
        run_dir: Some(dir.join("run")),
        ..RunSpec::from_layers(layers, objective)
    }
    .run()?;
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
