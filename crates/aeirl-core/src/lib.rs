//! aeirl's core: the traits plugins implement, the data types they share, the plugin registry and the
//! layered config. It depends on no plugin.

pub mod absorbing;
pub mod check;
pub mod config;
pub mod dataset;
pub mod env;
pub mod export;
pub mod hdf5;
pub mod imitation;
pub mod normalize;
pub mod npz;
pub mod optimizer;
pub mod policy;
pub mod registry;
pub mod reward;
pub mod rollout;
pub mod sampler;
pub mod transition;
pub mod vec_env;

pub use env::{BoxSpace, EnvConfig, EnvSpec, Environment, SimState, Step, TimeLimit};
pub use optimizer::{
    CloningTarget, OffPolicy, OptimizerConfig, PolicyOptimizer, Rollout, Schedule, Stats,
};
pub use policy::{Policy, RandomPolicy};
pub use reward::{RewardConfig, RewardContext, RewardModel};
pub use transition::{Transition, Transitions};
pub use vec_env::{VecEnv, VecStep};

// Re-exported for the registration macro and for plugin crates.
pub use inventory;
pub use typetag;
