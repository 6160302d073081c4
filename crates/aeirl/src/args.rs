//! The config layers every command reads from the command line (`--env`, `--algo`, `--config`,
//! `--set`, `--config-dir`), and loading them.

use aeirl_core::config::{ConfigSources, RunConfig};
use anyhow::Result;
use clap::Args;
use std::path::PathBuf;

/// The config layers a command reads (see `aeirl_core::config`).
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
        let mut sources = ConfigSources::new();
        if let Some(dir) = &self.config_dir {
            sources.config_dir = dir.clone();
        }
        sources.task = self.env.clone();
        sources.algo = self.algo.clone();
        sources.files = self.configs.clone();
        sources.sets = self.sets.clone();
        sources
    }

    pub fn load(&self) -> Result<RunConfig> {
        crate::link_plugins();
        Ok(aeirl_core::config::load(&self.sources())?)
    }
}
