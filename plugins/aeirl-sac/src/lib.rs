//! Soft actor-critic (Haarnoja et al. 2018) for aeirl, registered in the `optimizer` family as
//! `kind = "sac"`: a squashed-Gaussian actor, twin critics with Polyak-averaged targets and an
//! automatically tuned entropy temperature, learning from replay minibatches (the trainer's
//! off-policy schedule: it owns the buffer and scores each minibatch with the current reward).
//! Defaults are Stable-Baselines3's.

pub mod config;
pub mod networks;
pub mod sac;
pub mod squashed;

pub use config::SacConfig;
pub use sac::Sac;

// `plugin()`: this crate in a program's plugin list.
aeirl_core::plugin!();
