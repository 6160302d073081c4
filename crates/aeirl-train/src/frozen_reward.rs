//! `[reward] kind = "frozen"`: the reward model an earlier run learned, loaded from its run folder
//! and never updated, so that a learned reward can be re-optimised from scratch by any learner (and
//! under other dynamics) with no demonstrations. `aeirl train --reward-from RUN` is
//! `--algo frozen --set reward.run=RUN`.

use crate::config::ConfigSources;
use aeirl_core::Stats;
use aeirl_core::Transitions;
use aeirl_core::dataset::Dataset;
use aeirl_core::reward::{Inspect, RewardConfig, RewardContext, RewardModel};
use anyhow::{Context, Result, bail, ensure};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

fn default_state() -> String {
    "checkpoint".into()
}

#[derive(Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrozenConfig {
    /// The run folder whose reward model is loaded: its `config.toml` names the model, its saved
    /// state holds the weights.
    #[serde(default)]
    pub run: PathBuf,
    /// Which saved state of it: `checkpoint` (the last, the default), `best`, or a snapshot
    /// folder's name.
    #[serde(default = "default_state")]
    pub state: String,
}

aeirl_core::register_plugin!(
    dyn RewardConfig,
    FrozenConfig,
    "the reward model an earlier run learned (reward.run), frozen: re-optimised by any learner, no demonstrations"
);

impl FrozenConfig {
    /// The folder of the saved reward model: `<run>/<state>/reward`.
    pub fn reward_dir(&self) -> PathBuf {
        self.run.join(&self.state).join("reward")
    }
}

#[typetag::serde(name = "frozen")]
impl RewardConfig for FrozenConfig {
    fn validate(&self) -> Result<()> {
        ensure!(
            !self.run.as_os_str().is_empty(),
            "reward.run: the run folder whose learned reward to load (e.g. --reward-from runs/aeirl-Ant-v5-s10)"
        );
        ensure!(
            !self.state.is_empty() && !self.state.contains(['/', '\\']) && self.state != "..",
            "reward.state: a saved state's folder name in the run (`checkpoint`, `best` or a snapshot), not `{}`",
            self.state
        );
        Ok(())
    }

    fn needs_demonstrations(&self) -> bool {
        false
    }

    fn reads_expert_actions(&self) -> bool {
        false
    }

    fn build(&self, ctx: &RewardContext) -> Result<Box<dyn RewardModel>> {
        self.validate()?;
        let file = self.run.join("config.toml");
        ensure!(
            file.is_file(),
            "reward.run = {}: no run there (no config.toml)",
            self.run.display()
        );
        let source = ConfigSources {
            files: vec![file.clone()],
            ..Default::default()
        }
        .load()
        .with_context(|| format!("reward.run = {}", self.run.display()))?;
        let Some(reward) = &source.reward else {
            bail!(
                "reward.run = {}: that run learned no reward model (an expert's or behaviour cloning's)",
                self.run.display()
            );
        };
        ensure!(
            reward.needs_demonstrations(),
            "reward.run = {}: that run's reward is itself frozen; freeze the run that learned it",
            self.run.display()
        );
        ensure!(
            !source.imitation.absorbing,
            "reward.run = {}: that run's reward reads DAC's absorbing-state indicator (imitation.absorbing), which a frozen reward does not carry over",
            self.run.display()
        );
        let source_spec = source.env.build()?.spec().clone();
        let (obs, act) = (
            ctx.spec.observation_space.dim(),
            ctx.spec.action_space.dim(),
        );
        ensure!(
            (
                source_spec.observation_space.dim(),
                source_spec.action_space.dim()
            ) == (obs, act),
            "reward.run = {}: its reward was learned on {} ({} observation and {} action dimensions), and this task has {obs} and {act}",
            self.run.display(),
            source_spec.id,
            source_spec.observation_space.dim(),
            source_spec.action_space.dim()
        );
        let no_demonstrations = Dataset::new(obs, act);
        let mut model = reward
            .build(&RewardContext {
                spec: ctx.spec,
                expert: &no_demonstrations,
                seed: ctx.seed,
                discount: ctx.discount,
            })
            .with_context(|| {
                format!(
                    "reward.run = {}: that run's reward model cannot be built without its demonstrations (PWIL's reward is its demonstrations): there is nothing to freeze",
                    self.run.display()
                )
            })?;
        ensure!(
            model.is_learned() && model.episodic().is_none(),
            "reward.run = {}: that run's reward is not learned (PWIL's is its demonstrations, coupled episode by episode); there is nothing to freeze",
            self.run.display()
        );
        let dir = self.reward_dir();
        ensure!(
            dir.is_dir(),
            "reward.run = {}: no saved reward model at {} (reward.state = \"{}\")",
            self.run.display(),
            dir.display(),
            self.state
        );
        model
            .load(&dir)
            .with_context(|| format!("reward.run = {}", self.run.display()))?;
        Ok(Box::new(Frozen { model }))
    }
}

/// A learned reward model that no longer learns.
struct Frozen {
    model: Box<dyn RewardModel>,
}

impl RewardModel for Frozen {
    fn reward(&mut self, batch: &Transitions) -> Result<Vec<f32>> {
        self.model.reward(batch)
    }

    fn needs_log_probs(&self) -> bool {
        self.model.needs_log_probs()
    }

    fn is_learned(&self) -> bool {
        false
    }

    fn update(&mut self, _expert: &Transitions, _policy: &Transitions) -> Result<Stats> {
        Ok(Stats::new())
    }

    fn inspect(&mut self) -> Option<&mut dyn Inspect> {
        self.model.inspect()
    }

    fn save(&self, dir: &Path) -> Result<()> {
        self.model.save(dir)
    }

    fn load(&mut self, dir: &Path) -> Result<()> {
        self.model.load(dir)
    }
}
