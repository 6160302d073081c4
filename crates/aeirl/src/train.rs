//! `aeirl train` and `aeirl expert train`: the command line's side of a training (its arguments,
//! the layered config, the default run folder); the loop itself is `aeirl_train`'s.

use crate::args::ConfigArgs;
use aeirl_train::{Objective, RunSpec, TrainOutcome};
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
    /// Re-optimise the reward model an earlier run learned, frozen, with no demonstrations: a run
    /// folder. The same as `--algo frozen --set reward.run=RUN`; the learner is `[optimizer]`'s
    /// (e.g. `--set optimizer.kind=sac`).
    #[arg(long, value_name = "RUN", conflicts_with = "algo")]
    pub reward_from: Option<PathBuf>,
}

impl TrainArgs {
    /// The run these arguments describe ([`RunSpec`]): the layers, `--seed` as the last override.
    pub fn spec(&self, objective: Objective) -> RunSpec {
        let mut layers = self.config.sources();
        if let Some(run) = &self.reward_from {
            layers.algo = Some("frozen".into());
            // First, so that a --set of the user's comes after it.
            let run = toml::Value::String(run.display().to_string());
            layers.sets.insert(0, format!("reward.run={run}"));
        }
        if let Some(seed) = self.seed {
            layers.sets.push(format!("seed={seed}"));
        }
        RunSpec {
            run_dir: self.run_dir.clone(),
            resume: self.resume,
            fresh: self.fresh,
            empty_replay: self.empty_replay,
            ..RunSpec::from_layers(layers, objective)
        }
    }
}

/// Loads the layered config of `args` and trains it.
pub fn train(args: &TrainArgs, objective: Objective) -> Result<TrainOutcome> {
    args.spec(objective).run()
}
