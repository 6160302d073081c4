//! aeirl's training library: what a run is (its settings and the layered config loader), the loop
//! every training program shares (imitation from demonstrations, or reinforcement learning on the
//! environment's reward), behaviour cloning, checkpoints, metrics files and the run-folder layout. It
//! knows no command line and no plugin: parts come built from a [`RunConfig`]'s plugin sections, or
//! from the caller ([`Trainer::learner`], [`Trainer::teacher`]). Its one registration of its own is
//! the `frozen` reward ([`frozen_reward`]: an earlier run's learned reward, read from its run
//! folder), so it is a plugin crate too ([`plugin`]).
//!
//! ```no_run
//! use aeirl_train::config::{ConfigSources, Layers};
//! use aeirl_train::Trainer;
//!
//! # fn main() -> anyhow::Result<()> {
//! // The program names the plugin crates the config uses (`aeirl::builtin_plugins()` names the
//! // repository's), which keeps their registrations in it.
//! let mut sources = ConfigSources::in_dir("configs");
//! sources.task = Some("hopper".into());
//! sources.algo = Some("aeirl".into());
//! let config = Layers::load(&sources)?.run_config()?;
//! let outcome = Trainer::new(config, "runs/hopper").imitate("configs").run()?;
//! println!("final return {:?}", outcome.evaluations.last());
//! # Ok(())
//! # }
//! ```

pub mod absorbing;
mod bc;
pub mod checkpoint;
pub mod collect;
pub mod config;
mod drive;
pub mod episodes;
pub mod frozen_reward;
mod guard;
pub mod imitation;
mod loaded_run;
pub mod metrics;
mod off_policy;
mod on_policy;
pub mod progress;
pub mod replay;
pub mod replay_store;
mod reward_learner;
pub mod reward_shaping;
mod run;
pub mod run_dir;
pub mod run_spec;
pub mod sampler;
pub mod settings;
pub mod stop;
pub mod tensorboard;
pub mod trainer;
pub mod vec_env;

/// Evaluation episode `i` is reset with seed `EVAL_SEED + i`: the same initial states for every
/// evaluation of every run (and of the expert, in `aeirl report`), never a training episode's.
pub const EVAL_SEED: u64 = u64::MAX / 2;

// `plugin()`: this crate in a program's plugin list (for the `frozen` reward).
aeirl_core::plugin!();

pub use checkpoint::TrainerState;
pub use collect::{collect_dataset, ensure_demonstrations};
pub use loaded_run::{LoadedRun, load_run};
pub use run::TrainOutcome;
pub use run_dir::{RunDir, load_checkpoint, load_policy};
pub use run_spec::{Objective, RunSpec, run_name};
pub use settings::{RunConfig, StepUnit, TrainConfig, VecEnvConfig};
pub use trainer::{Teacher, Trainer, demonstrations};
pub use vec_env::{VecEnv, VecStep};
