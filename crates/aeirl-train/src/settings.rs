//! What a run is: the schema of a resolved config ([`RunConfig`]: seed, output folder, the plugin
//! sections, the training schedule and the imitation settings), and its checks.

use crate::imitation::ImitationConfig;
use aeirl_core::check;
use aeirl_core::env::EnvConfig;
use aeirl_core::optimizer::OptimizerConfig;
use aeirl_core::reward::RewardConfig;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// The settings every run shares. Later issues add sections (reward model, optimiser, ...).
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunConfig {
    /// Master seed; environment `i` of a vectorised run is seeded with `seed + i`.
    pub seed: u64,
    /// Where runs write their outputs.
    pub out_dir: PathBuf,
    /// How many environment copies run side by side, and on how many threads.
    #[serde(default)]
    pub vec_env: VecEnvConfig,
    /// The task.
    pub env: Box<dyn EnvConfig>,
    /// The policy optimiser (`kind = "trpo"`, `"ppo"`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub optimizer: Option<Box<dyn OptimizerConfig>>,
    /// The training schedule.
    #[serde(default)]
    pub train: TrainConfig,
    /// The reward model an imitation run learns from (`kind = "adversarial"`, `"pwil"`, ...).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reward: Option<Box<dyn RewardConfig>>,
    /// Demonstrations, noise and the imitation schedule.
    #[serde(default)]
    pub imitation: ImitationConfig,
}

impl RunConfig {
    /// One environment of the task as the learner sees it: `env`'s, with the absorbing-state
    /// indicator dimension when `imitation.absorbing` is on.
    pub fn build_env(&self) -> anyhow::Result<Box<dyn aeirl_core::Environment>> {
        Ok(self.wrap_env(self.env.build()?))
    }

    /// The task's environment `env` as the learner sees it (see [`build_env`](Self::build_env)).
    pub fn wrap_env(
        &self,
        env: Box<dyn aeirl_core::Environment>,
    ) -> Box<dyn aeirl_core::Environment> {
        match self.imitation.absorbing {
            true => Box::new(aeirl_core::absorbing::Indicator::new(env)),
            false => env,
        }
    }

    /// The task's spec and the learner's (the task's with the absorbing indicator dimension when
    /// `imitation.absorbing` is on), from one environment build.
    pub fn specs(&self) -> anyhow::Result<(aeirl_core::EnvSpec, aeirl_core::EnvSpec)> {
        let env = self.env.build()?;
        let task = env.spec().clone();
        Ok((task, self.wrap_env(env).spec().clone()))
    }

    /// Checks what the schema cannot: every value's range, in every section present. A failure is
    /// an [`InvalidValue`](aeirl_core::check::InvalidValue) naming the key (see [`Layers::invalid`](crate::config::Layers::invalid)).
    pub fn validate(&self) -> anyhow::Result<()> {
        check::count("vec_env.num_envs", self.vec_env.num_envs as u64)?;
        check::count("vec_env.threads", self.vec_env.threads as u64)?;
        self.env.validate()?;
        if let Some(optimizer) = &self.optimizer {
            optimizer.validate()?;
        }
        self.train.validate()?;
        if let Some(reward) = &self.reward {
            reward.validate()?;
        }
        self.imitation.validate()?;
        Ok(())
    }

    /// [`validate`](Self::validate), and the combinations an imitation run needs.
    pub fn validate_imitation(&self) -> anyhow::Result<()> {
        use crate::imitation::Mode;
        self.validate()?;
        if let (Mode::Reward, None) = (&self.imitation.mode, &self.reward) {
            anyhow::bail!(
                "no [reward] section: choose a reward model (e.g. --algo aeirl, or --set reward.kind=pwil), or set imitation.mode = \"bc\""
            );
        }
        if self.imitation.mode == Mode::Reward && self.optimizer.is_none() {
            anyhow::bail!("no [optimizer] section: set one, e.g. --set optimizer.kind=trpo");
        }
        Ok(())
    }
}

/// The training schedule shared by every training command.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrainConfig {
    /// How long to train, in `unit`s.
    pub total_steps: u64,
    /// The unit of `total_steps`: `env_steps` (real environment steps), `counted_steps` (the
    /// authors' counter, about a third of them: see [`StepUnit::CountedSteps`]) or `iterations`.
    pub unit: StepUnit,
    /// Evaluate (policy mode, `eval_episodes` episodes) every this many `cadence_unit`s.
    pub eval_every: u64,
    pub eval_episodes: usize,
    /// Write a checkpoint every this many `cadence_unit`s (and at the end).
    pub checkpoint_every: u64,
    /// Save the policy every this many `cadence_unit`s (and before the first update) into
    /// `<run>/snapshots/<env steps>`, for analyses over policy levels (`aeirl analyze denseness`).
    /// 0: no snapshots.
    pub snapshot_every: u64,
    /// The unit of `eval_every`, `checkpoint_every`, `snapshot_every` and `log_every` (as `unit`).
    pub cadence_unit: StepUnit,
    /// Write a `metrics.csv` row at least every this many `cadence_unit`s (and at every checkpoint
    /// and the end); a row stands for the iterations since the previous one: their statistics
    /// averaged, their `time/*` columns summed. 1: a row per iteration. Off-policy learners, whose
    /// iteration is one env step, set it higher.
    pub log_every: u64,
    /// Also write every logged row as TensorBoard scalars into `<run>/tensorboard/` (at the row's
    /// env step; behaviour cloning's at its iteration).
    pub tensorboard: bool,
}

/// How training time is counted. Every run logs all three (`env_steps`, `counted_steps`,
/// `iteration` columns of `metrics.csv` and `eval.csv`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StepUnit {
    /// Real environment steps.
    #[default]
    EnvSteps,
    /// The authors' "timesteps" (OpenAI baselines' GAIL counter): per iteration, the lengths of
    /// the episodes that end inside its *last* policy-update rollout. About a third of the env
    /// steps at 3 updates per iteration: their `--num_timesteps 1e7` is about 3e7 env steps.
    CountedSteps,
    /// Loop iterations (policy updates plus reward-model updates; for BC, its steps).
    Iterations,
}

impl TrainConfig {
    /// Every count at least 1 (`snapshot_every` 0 means no snapshots).
    pub fn validate(&self) -> check::Check {
        check::count("train.total_steps", self.total_steps)?;
        check::count("train.eval_every", self.eval_every)?;
        check::count("train.eval_episodes", self.eval_episodes as u64)?;
        check::count("train.checkpoint_every", self.checkpoint_every)?;
        check::count("train.log_every", self.log_every)
    }
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            total_steps: 1_000_000,
            eval_every: 20_480,
            eval_episodes: 10,
            checkpoint_every: 102_400,
            snapshot_every: 0,
            unit: StepUnit::EnvSteps,
            cadence_unit: StepUnit::EnvSteps,
            log_every: 1,
            tensorboard: true,
        }
    }
}

/// Settings of the vectorised environment.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VecEnvConfig {
    pub num_envs: usize,
    /// Worker threads; 1 steps the copies in the calling thread.
    pub threads: usize,
}

impl Default for VecEnvConfig {
    fn default() -> Self {
        Self {
            num_envs: 1,
            threads: 1,
        }
    }
}
