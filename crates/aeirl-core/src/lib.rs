#![warn(missing_docs)]
//! aeirl's core, the plugin contract: the traits plugins implement ([`Environment`], [`Policy`],
//! [`PolicyOptimizer`], [`RewardModel`], and the score-network and divergence families of
//! `aeirl-reward`), the data they share ([`Transitions`], [`Rollout`], datasets with their file
//! formats), value checks, DAC's absorbing-state predicates and the plugin registry. It has no run
//! settings, no config loader and no training loop (those are `aeirl-train`'s), and depends on no
//! plugin.

pub mod absorbing;
pub mod check;
pub mod dataset;
pub mod env;
pub mod export;
pub mod hdf5;
pub mod minari;
pub mod normalize;
pub mod npz;
pub mod optimizer;
pub mod policy;
pub mod read_budget;
pub mod registry;
pub mod reward;
#[cfg(any(test, feature = "testing"))]
pub mod testing;
pub mod transition;

pub use env::{BoxSpace, EnvConfig, EnvSpec, Environment, SimState, Step, TimeLimit};
pub use optimizer::{
    CloningLoss, CloningTarget, InspectLearner, Learner, OffPolicy, OffPolicyOptimizer,
    OnPolicyOptimizer, OptimizerConfig, PolicyOptimizer, Rollout, Schedule, Stats,
};
pub use policy::{ExplorationNoise, ExploreAround, Policy, RandomPolicy};
pub use reward::{RewardConfig, RewardContext, RewardModel};
pub use transition::{Transition, Transitions};

/// The version of what training computes for a given resolved config. A change that alters a run's
/// results while its resolved config stays the same (a fix with no config key of its own) must either
/// add a config key (whose default keeps the old behaviour, or whose new default shows in every
/// resolved config) or bump this number; runs record it in their `run.json`, and `aeirl report`
/// refuses to pool runs of different versions. History:
/// - 1: the code as of issue 36 (the log-std floor, the expert-std target and matched exploration
///   noise all in place). Runs from before have no version.
pub const BEHAVIOUR_VERSION: u32 = 1;

// Re-exported for the registration macro and for plugin crates.
pub use inventory;
pub use typetag;
