//! Layered configuration with figment.
//!
//! Layers, lowest first: `configs/base.toml` < a task file (`configs/env/<task>.toml`) < an algorithm file
//! (`configs/algo/<name>.toml`) < user files (`--config`, in order) < environment variables (a prefix
//! the caller names, `AEIRL_` for the CLI; `__` for nesting: `AEIRL_ENV__RESET_NOISE_SCALE=0.1`) <
//! `--set a.b=value`. The config folder is the caller's too ([`ConfigSources`]).
//!
//! Errors name the key path and the file the offending value came from, and fit on one line.

mod error;
mod files;
mod layers;
mod text;

pub use error::ConfigError;
pub use layers::{ConfigSources, EnvVars, Layers, default_dir, load, parse_set};
pub use text::{tidy_floats, to_toml};
