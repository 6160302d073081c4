//! Policy-gradient optimisers for aeirl, registered in the `optimizer` family: TRPO (`kind = "trpo"`,
//! the paper's) and PPO (`kind = "ppo"`). Both own an [`actor_critic::ActorCritic`]: a Gaussian MLP
//! policy, a separate value MLP and a running observation normaliser.

pub mod actor_critic;
pub mod cg;
pub mod gae;
pub mod network_config;
pub mod ppo;
pub mod trpo;
pub mod value_fit;

pub use ppo::PpoConfig;
pub use trpo::TrpoConfig;

// `plugin()`: this crate in a program's plugin list.
aeirl_core::plugin!();
