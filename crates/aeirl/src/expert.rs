//! `aeirl expert train`: train a policy on the environment's own reward (TRPO or PPO, per config), with
//! a progress bar, periodic evaluation, CSV metrics, atomic checkpoints and `--resume`.
//! `aeirl expert collect`: roll out a trained policy and write a demonstration dataset.

use aeirl_core::dataset::mean_std;
use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};
use std::path::PathBuf;

#[derive(Subcommand)]
pub enum ExpertCommand {
    /// Train a policy on the environment's reward.
    Train(crate::train::TrainArgs),
    /// Roll out a trained policy and write a dataset.
    Collect(CollectArgs),
}

#[derive(Args, Debug)]
pub struct CollectArgs {
    /// A checkpoint folder written by `expert train` (its run's config.toml sits one level up).
    #[arg(long)]
    pub policy: PathBuf,
    #[arg(long, default_value_t = 25)]
    pub episodes: usize,
    /// Episode `i` is reset with seed `seed + i`.
    #[arg(long, default_value_t = aeirl_train::imitation::COLLECT_SEED)]
    pub seed: u64,
    /// Sample actions instead of taking the policy's mode.
    #[arg(long)]
    pub stochastic: bool,
    #[arg(long)]
    pub out: PathBuf,
    /// Replace `--out` if it exists (else an existing dataset is refused).
    #[arg(long)]
    pub overwrite: bool,
}

pub fn run(command: &ExpertCommand) -> Result<()> {
    match command {
        ExpertCommand::Train(args) => {
            aeirl_train::stop::catch_signals();
            crate::train::train(args, aeirl_train::Objective::Environment).map(|_| ())
        }
        ExpertCommand::Collect(args) => collect_dataset(args),
    }
}

fn collect_dataset(args: &CollectArgs) -> Result<()> {
    crate::rollout::check_new_output(&args.out, args.overwrite)?;
    if args.episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    let bar = aeirl_train::progress::bar(args.episodes as u64, "episodes");
    let (spec, data) = aeirl_train::collect_dataset(
        &args.policy,
        args.episodes,
        args.seed,
        args.stochastic,
        |_, ret| {
            bar.set_prefix(format!("last return {ret:.1}"));
            bar.inc(1);
        },
    )?;
    bar.finish_and_clear();
    if let Some(dir) = args.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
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
