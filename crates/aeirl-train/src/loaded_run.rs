//! Loading a trained imitation run whole: its learner from the latest checkpoint, its reward model,
//! and the demonstrations it trained on (collected first if its config says how and they are missing).

use crate::checkpoint;
use crate::imitation::Mode;
use crate::run_dir::{REWARD_DIR, RunDir, load_checkpoint};
use crate::settings::RunConfig;
use aeirl_core::dataset::Dataset;
use aeirl_core::reward::{RewardContext, RewardModel};
use aeirl_core::{EnvSpec, Environment, Learner};
use anyhow::{Context, Result, bail};
use std::path::Path;

/// A trained imitation run: its config, task, learner, reward model and demonstrations.
pub struct LoadedRun {
    pub config: RunConfig,
    pub spec: EnvSpec,
    pub env: Box<dyn Environment>,
    pub learner: Learner,
    pub reward: Box<dyn RewardModel>,
    pub expert: Dataset,
}

/// Loads a run's latest checkpoint with its reward model; the demonstrations' relative paths are
/// resolved against `config_dir`.
pub fn load_run(dir: &Path, config_dir: &Path) -> Result<LoadedRun> {
    let run = RunDir::new(dir);
    let (config, learner) = load_checkpoint(&run.checkpoint())
        .with_context(|| format!("cannot load the run in {}", dir.display()))?;
    let (found, _) = checkpoint::find(&run.checkpoint())?;
    let env = config.build_env()?;
    let spec = env.spec().clone();
    let Some(reward_config) = &config.reward else {
        bail!(
            "{} has no reward model (its config has no [reward] section)",
            dir.display()
        );
    };
    if config.imitation.mode != Mode::Reward {
        bail!(
            "{} is behaviour cloning: it has no reward model",
            dir.display()
        );
    }
    let expert = crate::demonstrations(&config, config_dir)?;
    let mut reward = reward_config.build(&RewardContext {
        spec: &spec,
        expert: &expert,
        seed: config.seed,
        discount: learner.discount(),
    })?;
    reward.load(&found.join(REWARD_DIR))?;
    Ok(LoadedRun {
        config,
        spec,
        env,
        learner,
        reward,
        expert,
    })
}
