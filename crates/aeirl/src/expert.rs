//! `aeirl expert train`: train a policy on the environment's own reward (TRPO or PPO, per config), with
//! a progress bar, periodic evaluation, CSV metrics, atomic checkpoints and `--resume`.
//! `aeirl expert collect`: roll out a trained policy and write a demonstration dataset.

use crate::checkpoint;
use aeirl_core::config::RunConfig;
use aeirl_core::dataset::mean_std;
use aeirl_core::rollout::{Policy, collect};
use aeirl_core::{BoxSpace, PolicyOptimizer};
use anyhow::{Result, bail};
use clap::{Args, Subcommand};
use std::path::{Path, PathBuf};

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
        ExpertCommand::Train(args) => {
            crate::train::train(args, crate::train::Objective::Environment).map(|_| ())
        }
        ExpertCommand::Collect(args) => collect_dataset(args),
    }
}

/// A trained optimiser acting as a plain policy: its mode (or a sample), clipped to the bounds.
/// A trained optimiser's policy as a [`Policy`] (actions clipped to the bounds): its mode, or
/// samples when `stochastic`.
pub struct Acting<'a> {
    optimizer: &'a mut dyn PolicyOptimizer,
    space: BoxSpace,
    name: String,
    stochastic: bool,
    obs: Vec<f32>,
}

impl<'a> Acting<'a> {
    pub fn new(
        optimizer: &'a mut dyn PolicyOptimizer,
        space: BoxSpace,
        name: String,
        stochastic: bool,
    ) -> Self {
        Self {
            optimizer,
            space,
            name,
            stochastic,
            obs: Vec::new(),
        }
    }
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
    // The run's config is beside a checkpoint, or one level up for a snapshot (`snapshots/<steps>`).
    let Some(config_file) = found
        .ancestors()
        .skip(1)
        .take(2)
        .map(|d| d.join("config.toml"))
        .find(|f| f.is_file())
    else {
        bail!("{} has no config.toml beside it", found.display());
    };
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
    let mut policy = Acting::new(
        optimizer.as_mut(),
        spec.action_space.clone(),
        args.policy.display().to_string(),
        args.stochastic,
    );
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
