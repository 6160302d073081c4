//! The config layers every command reads from the command line (`--env`, `--algo`, `--config`,
//! `--set`, `--config-dir`), and loading them.

use aeirl_train::config::ConfigSources;

use aeirl_train::settings::RunConfig;
use anyhow::Result;
use clap::Args;
use std::path::PathBuf;

/// The config folder when `--config-dir` is not given ([`aeirl_train::config::default_dir`]).
pub fn default_config_dir() -> PathBuf {
    aeirl_train::config::default_dir()
}

/// The command line's config sources ([`ConfigSources::standard`]), whose error for an unknown
/// `kind` names the program's plugin list.
pub fn default_sources() -> ConfigSources {
    ConfigSources {
        unknown_kind_hint: Some(format!(
            "this program's plugin crates are {}; another crate joins them with its `plugin()` in the list the program gives `aeirl::main_with`",
            crate::plugins::names(&crate::plugins::installed())
        )),
        ..ConfigSources::standard()
    }
}

/// The config layers a command reads (see `aeirl_train::config`).
#[derive(Args, Clone, Debug, Default)]
pub struct ConfigArgs {
    /// A task: a file stem in configs/env (`hopper`) or a task id (`Hopper-v5`).
    #[arg(long)]
    pub env: Option<String>,
    /// An algorithm file in configs/algo.
    #[arg(long)]
    pub algo: Option<String>,
    /// Config files layered in order, each over the last.
    #[arg(long = "config", value_name = "FILE")]
    pub configs: Vec<PathBuf>,
    /// Overrides, highest priority: `--set env.reset_noise_scale=0.1`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// The folder holding base.toml, env/ and algo/.
    #[arg(long, value_name = "DIR")]
    pub config_dir: Option<PathBuf>,
}

impl ConfigArgs {
    pub fn sources(&self) -> ConfigSources {
        let mut sources = default_sources();
        if let Some(dir) = &self.config_dir {
            sources.config_dir = Some(dir.clone());
        }
        sources.task = self.env.clone();
        sources.algo = self.algo.clone();
        sources.files = self.configs.clone();
        sources.sets = self.sets.clone();
        sources
    }

    /// The config folder: `--config-dir`, else the default.
    pub fn config_dir(&self) -> PathBuf {
        self.config_dir.clone().unwrap_or_else(default_config_dir)
    }

    pub fn load(&self) -> Result<RunConfig> {
        self.sources().load()
    }
}
