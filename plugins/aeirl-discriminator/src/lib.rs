//! The discriminator baselines.
//!
//! Score network (`[reward.score] kind = "mlp"`): an MLP on [normalised obs, act] with a linear
//! scalar output h (a logit, or a critic value), optionally with AIRL's potential shaping
//! h = g(s, a) + gamma (1 - done) phi(s') - phi(s).
//!
//! Divergences (`[reward.divergence]`): `logistic` (GAIL: binary cross-entropy, r = -log(1 - D) =
//! softplus(h)), `wasserstein` (WGAIL: r = h, needs a Lipschitz constraint), `forward-kl` (FAIRL:
//! r = -h e^h, gradient penalty on by default) and `airl` (r = h).

pub mod divergences;
pub mod mlp;

pub use divergences::{Airl, ForwardKl, Logistic, Wasserstein};
pub use mlp::{MlpDiscriminatorConfig, ShapingConfig};

// `plugin()`: this crate in a program's plugin list.
aeirl_core::plugin!();
