//! The `aeirl` facade: links every plugin crate and implements the command line.

pub mod analysis;
pub mod args;
pub mod bench;
pub mod cli;
pub mod example;
pub mod expert;
pub mod export;
pub mod fma_peak;
pub mod logging;
pub mod plot;
pub mod plugins;
pub mod provenance;
pub mod report;
pub mod rollout;
pub mod sweep;
pub mod train;

/// Names every plugin crate this binary links, so that their registrations are kept.
pub fn link_plugins() {
    aeirl_mujoco::link();
    aeirl_pg::link();
    aeirl_reward::link();
    aeirl_ae::link();
    aeirl_discriminator::link();
    aeirl_pwil::link();
    aeirl_sac::link();
}
