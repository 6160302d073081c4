//! SAC's settings, as the `[optimizer]` section reads them (`kind = "sac"`).

use aeirl_core::check;
use aeirl_core::{EnvSpec, Learner, OffPolicy, OptimizerConfig};
use aeirl_nn::Backend;
use anyhow::Result;
use serde::{Deserialize, Serialize};

/// The entropy temperature alpha: tuned towards a target entropy, or fixed.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EntropyCoef {
    /// Learned by gradient descent on -log(alpha) (log pi + target), from `initial`.
    Auto { initial: f32 },
    /// Held at this value.
    Fixed { value: f32 },
}

/// SAC's settings; the defaults are Stable-Baselines3's (and rl-baselines3-zoo's for MuJoCo).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SacConfig {
    /// Hidden layer sizes of the actor and of each critic (ReLU).
    pub hidden: Vec<usize>,
    /// Adam's step size for the actor, the critics and the temperature.
    pub learning_rate: f64,
    pub buffer_size: usize,
    /// Env steps taken with uniformly random actions before the first update (SB3's
    /// `learning_starts`).
    pub learning_starts: usize,
    pub batch_size: usize,
    /// Polyak coefficient of the target critics: target <- tau x online + (1 - tau) x target.
    pub tau: f32,
    pub gamma: f32,
    /// Every reward is multiplied by this in the critics' target (SAC's first paper tuned it per task,
    /// 5-20; with the tuned temperature SB3 leaves it at 1, and the temperature follows the scale:
    /// 20 did not help off-policy AEIRL on Walker2d, docs/results/off-policy-check/README.md).
    pub reward_scale: f32,
    /// Env steps between update phases (SB3's `train_freq`, in steps).
    pub train_freq: usize,
    /// Gradient steps per update phase.
    pub gradient_steps: usize,
    pub ent_coef: EntropyCoef,
    /// The entropy the temperature aims at; `None`: -act_dim.
    pub target_entropy: Option<f32>,
    /// Gradient steps between target updates.
    pub target_update_interval: usize,
    /// The actor's log standard deviation is clamped to this range.
    pub log_std_min: f32,
    pub log_std_max: f32,
    /// `flex` (default) or `ndarray`: where the networks' burn modules live (records, export,
    /// densities); the gradient step and acting are hand-written on flat buffers
    /// (`aeirl_nn::dense`) whichever is chosen.
    pub backend: Backend,
    /// A behaviour-cloning term in the actor's loss on the minibatch's demonstration rows
    /// (`imitation.expert_in_batch` puts them there): this weight x the mean squared distance of the
    /// actor's mode tanh(mu(s)) from the expert's action, both in the squashed box (TD3+BC's form;
    /// the mode, so that it does not fight the entropy term). 0 (default) is off.
    pub bc_weight: f32,
    /// Gradient steps over which `bc_weight` falls linearly to 0; 0 keeps it constant.
    pub bc_decay_steps: u64,
}

impl Default for SacConfig {
    fn default() -> Self {
        Self {
            hidden: vec![256, 256],
            learning_rate: 3e-4,
            buffer_size: 1_000_000,
            learning_starts: 10_000,
            batch_size: 256,
            tau: 0.005,
            gamma: 0.99,
            reward_scale: 1.0,
            train_freq: 1,
            gradient_steps: 1,
            ent_coef: EntropyCoef::Auto { initial: 1.0 },
            target_entropy: None,
            target_update_interval: 1,
            log_std_min: -20.0,
            log_std_max: 2.0,
            backend: Backend::Flex,
            bc_weight: 0.0,
            bc_decay_steps: 0,
        }
    }
}

impl SacConfig {
    /// The learner with fresh networks for a task.
    pub fn sac(&self, spec: &EnvSpec, seed: u64) -> Result<crate::Sac> {
        OptimizerConfig::validate(self)?;
        crate::Sac::new(self.clone(), spec, seed)
    }

    /// The trainer's side of the schedule.
    pub fn schedule(&self) -> OffPolicy {
        OffPolicy {
            buffer_capacity: self.buffer_size,
            warmup_steps: self.learning_starts,
            update_every: self.train_freq,
            gradient_steps: self.gradient_steps,
            batch_size: self.batch_size,
        }
    }
}

#[typetag::serde(name = "sac")]
impl OptimizerConfig for SacConfig {
    fn validate(&self) -> Result<()> {
        check::widths("optimizer.hidden", &self.hidden)?;
        check::learning_rate("optimizer.learning_rate", self.learning_rate)?;
        check::count("optimizer.buffer_size", self.buffer_size as u64)?;
        check::count("optimizer.batch_size", self.batch_size as u64)?;
        check::fraction("optimizer.tau", self.tau)?;
        check::positive("optimizer.tau", self.tau)?;
        check::discount("optimizer.gamma", self.gamma)?;
        check::positive("optimizer.reward_scale", self.reward_scale)?;
        check::count("optimizer.train_freq", self.train_freq as u64)?;
        check::count("optimizer.gradient_steps", self.gradient_steps as u64)?;
        check::count(
            "optimizer.target_update_interval",
            self.target_update_interval as u64,
        )?;
        match self.ent_coef {
            EntropyCoef::Auto { initial } => {
                check::positive("optimizer.ent_coef.initial", initial)?
            }
            EntropyCoef::Fixed { value } => check::non_negative("optimizer.ent_coef.value", value)?,
        }
        if let Some(t) = self.target_entropy {
            check::finite("optimizer.target_entropy", t)?;
        }
        check::finite("optimizer.log_std_min", self.log_std_min)?;
        check::finite("optimizer.log_std_max", self.log_std_max)?;
        check::non_negative("optimizer.bc_weight", self.bc_weight)?;
        if self.log_std_min >= self.log_std_max {
            check::fail(
                "optimizer.log_std_min",
                format!(
                    "must be below log_std_max ({}), not {}",
                    self.log_std_max, self.log_std_min
                ),
            )?;
        }
        Ok(())
    }

    fn build(&self, spec: &EnvSpec, seed: u64) -> Result<Learner> {
        Ok(Learner::off_policy(self.sac(spec, seed)?))
    }
}

aeirl_core::register_plugin!(
    dyn OptimizerConfig,
    SacConfig,
    "soft actor-critic (off-policy, replay minibatches)"
);
