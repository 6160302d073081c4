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
        let learned = LearnedReward::load(
            &self.run,
            &self.state,
            Some(ctx.spec),
            ctx.seed,
            ctx.discount,
        )?;
        Ok(Box::new(Frozen {
            model: learned.model,
        }))
    }
}

/// The reward model an earlier run learned, as its saved state holds it.
pub struct LearnedReward {
    /// The run's config (its `config.toml`).
    pub config: crate::settings::RunConfig,
    /// The model, loaded (still a learning one: wrap it to freeze it).
    pub model: Box<dyn RewardModel>,
}

impl LearnedReward {
    /// The reward model of the run folder `run` at its saved state `state` (`checkpoint`, `best`
    /// or a snapshot), built for `spec` (by default the run's own task; another must have its
    /// widths) with no demonstrations (the saved state holds what the model took from them), and
    /// `discount` for a model whose shaping reads the learner's (by default the run's learner's). Errors say why a run's reward
    /// cannot be had so: no run, no learned reward (an expert's, BC's, PWIL's), another task's
    /// widths, DAC's absorbing states, no saved model.
    pub fn load(
        run: &Path,
        state: &str,
        spec: Option<&aeirl_core::EnvSpec>,
        seed: u64,
        discount: Option<f32>,
    ) -> Result<Self> {
        let file = run.join("config.toml");
        ensure!(
            file.is_file(),
            "reward.run = {}: no run there (no config.toml)",
            run.display()
        );
        let source = ConfigSources {
            files: vec![file.clone()],
            ..Default::default()
        }
        .load()
        .with_context(|| format!("reward.run = {}", run.display()))?;
        let Some(reward) = &source.reward else {
            bail!(
                "reward.run = {}: that run learned no reward model (an expert's or behaviour cloning's)",
                run.display()
            );
        };
        ensure!(
            reward.needs_demonstrations(),
            "reward.run = {}: that run's reward is itself frozen; freeze the run that learned it",
            run.display()
        );
        ensure!(
            !source.imitation.absorbing,
            "reward.run = {}: that run's reward reads DAC's absorbing-state indicator (imitation.absorbing), which a frozen reward does not carry over",
            run.display()
        );
        let source_spec = source.env.build()?.spec().clone();
        let spec = spec.unwrap_or(&source_spec);
        let (obs, act) = (spec.observation_space.dim(), spec.action_space.dim());
        ensure!(
            (
                source_spec.observation_space.dim(),
                source_spec.action_space.dim()
            ) == (obs, act),
            "reward.run = {}: its reward was learned on {} ({} observation and {} action dimensions), and this task has {obs} and {act}",
            run.display(),
            source_spec.id,
            source_spec.observation_space.dim(),
            source_spec.action_space.dim()
        );
        // Shaping with the learner's discount: the given one, else the run's own learner's.
        let discount = match (discount, &source.optimizer) {
            (Some(d), _) => Some(d),
            (None, Some(opt)) => opt.build(&source_spec, seed)?.discount(),
            (None, None) => None,
        };
        let no_demonstrations = Dataset::new(obs, act);
        let mut model = reward
            .build(&RewardContext {
                spec,
                expert: &no_demonstrations,
                seed,
                discount,
            })
            .with_context(|| {
                format!(
                    "reward.run = {}: that run's reward model cannot be built without its demonstrations (PWIL's reward is its demonstrations): there is nothing to freeze",
                    run.display()
                )
            })?;
        ensure!(
            model.is_learned() && model.episodic().is_none(),
            "reward.run = {}: that run's reward is not learned (PWIL's is its demonstrations, coupled episode by episode); there is nothing to freeze",
            run.display()
        );
        let dir = run.join(state).join("reward");
        ensure!(
            dir.is_dir(),
            "reward.run = {}: no saved reward model at {} (reward.state = \"{state}\")",
            run.display(),
            dir.display()
        );
        model
            .load(&dir)
            .with_context(|| format!("reward.run = {}", run.display()))?;
        Ok(Self {
            config: source,
            model,
        })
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
