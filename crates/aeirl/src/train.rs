//! `aeirl train` and `aeirl expert train`: the command line's side of a training (its arguments,
//! the layered config, the default run folder); the loop itself is `aeirl_train`'s.

use crate::args::ConfigArgs;
use aeirl_train::{Objective, TrainOutcome, Trainer};
use anyhow::Result;
use clap::Args;
use std::path::PathBuf;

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
    /// Start over in the run folder: what an earlier run left there (saved states, logs) is
    /// deleted first.
    #[arg(long, conflicts_with = "resume")]
    pub fresh: bool,
    /// With --resume: continue an off-policy run whose checkpoint holds no replay buffer from an
    /// empty buffer (without it, such a resume is refused).
    #[arg(long, requires = "resume")]
    pub empty_replay: bool,
    #[arg(long)]
    pub seed: Option<u64>,
}

/// Loads the layered config of `args` and trains it.
pub fn train(args: &TrainArgs, objective: Objective) -> Result<TrainOutcome> {
    let mut config_args = args.config.clone();
    if let Some(seed) = args.seed {
        config_args.sets.push(format!("seed={seed}"));
    }
    let layers = &config_args;
    let alone = layers.env.is_none()
        && layers.algo.is_none()
        && layers.configs.is_empty()
        && layers.sets.is_empty();
    let own_config = args.run_dir.as_ref().map(|d| d.join("config.toml"));
    let config = match own_config.filter(|f| args.resume && alone && f.is_file()) {
        // `--resume --run-dir D` alone continues D with the config it trained with.
        Some(file) => aeirl_train::config::Layers::load(&aeirl_train::config::ConfigSources {
            files: vec![file],
            ..Default::default()
        })?
        .run_config()?,
        None => config_args.load()?,
    };
    let run_dir = match &args.run_dir {
        Some(dir) => dir.clone(),
        None => {
            let task = config.env.build()?.spec().id.clone();
            let name =
                aeirl_train::run_name(&config, config_args.algo.as_deref(), objective, &task);
            config
                .out_dir
                .join(format!("{name}-{task}-s{}", config.seed))
        }
    };
    let trainer = Trainer::new(config, run_dir)
        .resume(args.resume)
        .fresh(args.fresh)
        .empty_replay(args.empty_replay);
    match objective {
        Objective::Environment => trainer,
        Objective::Imitation => trainer.imitate(config_args.config_dir()),
    }
    .run()
}
