//! The `aeirl` command line as a library: its commands, and [`main_with`], the program that runs
//! them with a given plugin list ([`builtin_plugins`] for the `aeirl` binary).

pub mod args;
pub mod bench;
pub mod cli;
pub mod example;
pub mod expert;
pub mod export;
pub mod fma_peak;
pub mod logging;
pub mod plugins;
pub mod rollout;
pub mod train;

pub use cli::main_with;
pub use plugins::builtin_plugins;
