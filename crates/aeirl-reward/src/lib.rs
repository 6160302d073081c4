//! Learned reward models: a score network (an auto-encoder's reconstruction error, a discriminator's
//! logit) composed with a divergence (which turns scores on expert and policy batches into the score
//! network's loss, and a score into the policy's reward).
//!
//! Both halves are plugin families: score networks in `[reward.score]`, divergences in
//! `[reward.divergence]`; [`adversarial::AdversarialConfig`] (`[reward] kind = "adversarial"`) composes
//! them, with the input normaliser, the optimiser and the Lipschitz constraints (gradient penalty,
//! weight clipping) every such model shares. Plugin crates: `aeirl-ae` (AE, VAE and their forms),
//! `aeirl-discriminator` (GAIL, WGAIL, FAIRL, AIRL).

pub mod adversarial;
pub mod divergence;
pub mod score;
pub mod trained;

pub use adversarial::AdversarialConfig;
pub use divergence::Divergence;
pub use score::{
    HandWrittenStep, RewardInput, ScoreConfig, ScoreDims, ScoreInput, ScoreKind, ScoreLoss,
    ScoreNetwork, ScoreRows, Scored,
};
pub use trained::Trained;

#[doc(hidden)]
pub use aeirl_nn::Tensor as __Tensor;

// `plugin()`: this crate in a program's plugin list.
aeirl_core::plugin!();
