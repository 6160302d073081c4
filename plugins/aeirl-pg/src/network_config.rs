//! The policy and value networks' settings and their observation and reward normalisers, shared
//! by TRPO's and PPO's configs.

use aeirl_core::check;
use aeirl_nn::{Backend, Init};
use anyhow::Result;
use serde::{Deserialize, Serialize};

/// Network and normaliser settings (shared by the optimiser configs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NetworkConfig {
    /// Hidden layer sizes of the policy's mean network and of the value network (tanh).
    pub hidden: Vec<usize>,
    /// The initial log standard deviation of the policy.
    pub init_log_std: f32,
    /// Whether the optimiser's policy updates train the log standard deviation. The authors' TRPO
    /// never does (it selects the variables by a name the log-std does not have), so sigma stays at
    /// its initial value, or at what a behaviour-cloning warm start left; behaviour cloning trains it
    /// either way.
    pub train_log_std: bool,
    /// A floor under the log standard deviation, applied after every policy update (none if unset):
    /// keeps the policy exploring while a learned reward is still catching up with it. It never
    /// raises sigma above where behaviour cloning left it: a warm start that ends below the floor
    /// lowers the floor to there (per dimension), so the floor adds no noise to a cloned policy.
    pub min_log_std: Option<f32>,
    /// Weight initialisation of the policy and value networks: `default` (burn's) or `normc` (the
    /// authors' and OpenAI baselines': unit-norm weight columns, 0.01 for the policy mean's output
    /// layer, zero biases).
    pub init: Init,
    /// Normalise observations by a running mean and std, then clip to +-obs_clip.
    pub normalize_observations: bool,
    pub obs_clip: f32,
    /// Floor of the normaliser's standard deviation (0: none; the authors' 0.1).
    pub obs_min_std: f64,
    /// Also update the normaliser on every value-function minibatch, as the authors' TRPO does (so
    /// each observation is counted 1 + vf_epochs times), not only once per batch.
    pub normalizer_in_value_fit: bool,
    /// Divide the rewards by the running standard deviation of the discounted return (SB3's
    /// VecNormalize), clipped to +-10, before advantages and value targets are computed.
    pub normalize_rewards: bool,
    /// `flex` (default) or `ndarray`.
    pub backend: Backend,
}

impl Default for NetworkConfig {
    fn default() -> Self {
        Self {
            hidden: vec![64, 64],
            init_log_std: 0.0,
            train_log_std: true,
            min_log_std: None,
            init: Init::Default,
            normalize_observations: true,
            obs_clip: 5.0,
            obs_min_std: 0.0,
            normalizer_in_value_fit: false,
            normalize_rewards: false,
            backend: Backend::Flex,
        }
    }
}

impl NetworkConfig {
    /// Checks the values; failures name the key under `optimizer.network`.
    pub fn validate(&self) -> Result<()> {
        check::widths("optimizer.network.hidden", &self.hidden)?;
        check::finite("optimizer.network.init_log_std", self.init_log_std)?;
        if let Some(min) = self.min_log_std {
            check::finite("optimizer.network.min_log_std", min)?;
        }
        check::positive("optimizer.network.obs_clip", self.obs_clip)?;
        check::non_negative("optimizer.network.obs_min_std", self.obs_min_std)?;
        Ok(())
    }
}
