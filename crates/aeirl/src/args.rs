//! The config layers every command reads from the command line (`--env`, `--algo`, `--config`,
//! `--set`, `--config-dir`), and loading them.

use aeirl_train::config::{ConfigSources, EnvVars};

use aeirl_train::settings::RunConfig;
use anyhow::Result;
use clap::Args;
use std::path::{Path, PathBuf};

/// `AEIRL_*` variables that are the program's own settings, not config keys (logging, the config
/// folder, and the MuJoCo build's).
const NON_CONFIG_ENV: [&str; 6] = [
    "LOG",
    "CONFIG_DIR",
    "MUJOCO_WHEEL",
    "GYMNASIUM_WHEEL",
    "PYTHON",
    "PKG_CONFIG_DIR",
];

/// The config folder when `--config-dir` is not given: `$AEIRL_CONFIG_DIR`, else `./configs`, else
/// this repository's `configs/` (for a binary run from elsewhere).
pub fn default_config_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os("AEIRL_CONFIG_DIR") {
        return dir.into();
    }
    let local = PathBuf::from("configs");
    if local.join("base.toml").is_file() {
        return local;
    }
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs")
}

/// The command line's config sources: the default config folder and `AEIRL_*` variables.
pub fn default_sources() -> ConfigSources {
    ConfigSources {
        env: Some(EnvVars {
            prefix: "AEIRL_".into(),
            ignore: NON_CONFIG_ENV.iter().map(|s| s.to_string()).collect(),
        }),
        unknown_kind_hint: Some(format!(
            "this program's plugin crates are {}; another crate joins them with its `plugin()` in the list the program gives `aeirl::main_with`",
            crate::plugins::names(&crate::plugins::installed())
        )),
        ..ConfigSources::in_dir(default_config_dir())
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
        aeirl_train::config::Layers::load(&self.sources())?.run_config()
    }
}
