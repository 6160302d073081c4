//! The layout of a run folder, in one place, and loading a checkpoint's learner or policy
//! (a whole imitation run with its reward model: [`crate::load_run`]).
//!
//! ```text
//! <run>/config.toml      the fully resolved config the run trained with
//! <run>/metrics.csv      one row per iteration
//! <run>/eval.csv         one row per evaluation
//! <run>/bc.csv           behaviour cloning's losses
//! <run>/tensorboard/     the same rows as TensorBoard event files (`train.tensorboard`)
//! <run>/checkpoint/      the latest resume state (learner, reward model in reward/, trainer.json)
//! <run>/best/            the state of the best evaluation so far
//! <run>/snapshots/<env steps, 9 digits>/   policy snapshots (train.snapshot_every)
//! <run>/.last_good/      the state an iteration started from (promoted if it diverges)
//! ```

use crate::checkpoint;
use crate::config::ConfigSources;
use crate::settings::RunConfig;
use aeirl_core::Learner;
use anyhow::{Context, Result, bail};
use std::path::{Path, PathBuf};

/// The folder of the reward model inside a checkpoint.
pub const REWARD_DIR: &str = "reward";
/// The folder of an off-policy learner's replay buffer: in the run folder, the incremental store
/// ([`crate::replay_store`]); inside a checkpoint of the earlier layout, a whole buffer.
pub const REPLAY_DIR: &str = "replay";
/// The folder of a run's policy snapshots.
pub const SNAPSHOTS_DIR: &str = "snapshots";

/// A run folder's lock, held while this lives (see [`RunDir::lock`]).
#[derive(Debug)]
pub struct RunLock(#[allow(dead_code)] std::fs::File);

/// A run folder's paths.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RunDir(pub PathBuf);

impl RunDir {
    pub fn new(path: impl Into<PathBuf>) -> Self {
        Self(path.into())
    }
    pub fn path(&self) -> &Path {
        &self.0
    }
    pub fn config(&self) -> PathBuf {
        self.0.join("config.toml")
    }
    pub fn metrics(&self) -> PathBuf {
        self.0.join("metrics.csv")
    }
    pub fn evaluations(&self) -> PathBuf {
        self.0.join("eval.csv")
    }
    pub fn bc_log(&self) -> PathBuf {
        self.0.join("bc.csv")
    }
    pub fn checkpoint(&self) -> PathBuf {
        self.0.join("checkpoint")
    }
    pub fn best(&self) -> PathBuf {
        self.0.join("best")
    }
    pub fn last_good(&self) -> PathBuf {
        self.0.join(".last_good")
    }
    pub fn tensorboard(&self) -> PathBuf {
        self.0.join("tensorboard")
    }
    /// The off-policy replay buffer's store (see [`crate::replay_store`]).
    pub fn replay(&self) -> PathBuf {
        self.0.join(REPLAY_DIR)
    }
    pub fn snapshots(&self) -> PathBuf {
        self.0.join(SNAPSHOTS_DIR)
    }
    /// Where a resume may start from: the checkpoint, and the state the last iteration started
    /// from (newer when a run is killed between checkpoints).
    pub fn saved_states(&self) -> Vec<PathBuf> {
        vec![self.checkpoint(), self.last_good()]
    }

    /// The logs an earlier run left here (metrics, evaluations, BC losses, TensorBoard events).
    pub fn logs(&self) -> Vec<PathBuf> {
        let tensorboard = self.tensorboard();
        let events = std::fs::read_dir(&tensorboard).is_ok_and(|mut d| d.next().is_some());
        [self.metrics(), self.evaluations(), self.bc_log()]
            .into_iter()
            .filter(|f| f.is_file())
            .chain(events.then_some(tensorboard))
            .collect()
    }

    /// Deletes what training writes here (saved states, best policy, snapshots, replay buffer,
    /// logs), for a run that starts over; files others keep in the folder (a sweep's `run.json`,
    /// `log.txt`) stay.
    pub fn clear(&self) -> Result<()> {
        // Only a folder an aeirl run wrote: its config.toml is a run's resolved config.
        let config = std::fs::read_to_string(self.config()).ok();
        let is_run = config
            .as_deref()
            .and_then(|t| t.parse::<toml::Table>().ok())
            .is_some_and(|t| t.contains_key("train") && t.contains_key("seed"));
        let anything = self.has_saved_state()? || !self.logs().is_empty();
        if anything && !is_run {
            bail!(
                "{} does not look like an aeirl run folder (no run's config.toml): --fresh deletes a run's outputs only in a run's folder",
                self.0.display()
            );
        }
        let mut paths = vec![
            self.best(),
            self.snapshots(),
            self.replay(),
            self.tensorboard(),
            self.metrics(),
            self.evaluations(),
            self.bc_log(),
            self.config(),
        ];
        for state in self.saved_states().into_iter().chain([self.best()]) {
            let name = state
                .file_name()
                .unwrap_or_default()
                .to_string_lossy()
                .to_string();
            for suffix in ["old", "tmp", "replaced"] {
                paths.push(state.with_file_name(format!("{name}.{suffix}")));
            }
            paths.push(state);
        }
        for path in paths {
            let removed = if path.is_dir() {
                std::fs::remove_dir_all(&path)
            } else if path.exists() {
                std::fs::remove_file(&path)
            } else {
                Ok(())
            };
            removed.with_context(|| format!("cannot delete {}", path.display()))?;
        }
        Ok(())
    }

    /// Whether the run left a state to resume from.
    pub fn has_saved_state(&self) -> Result<bool> {
        Ok(checkpoint::newest(&self.saved_states())?.is_some())
    }

    /// Takes the run folder's lock (`<run>/.lock`, an OS file lock the process holds until the
    /// returned file is dropped or the process dies, so a stale lock cannot block): a second
    /// writer of one folder is refused, naming the holder's process id.
    pub fn lock(&self) -> Result<RunLock> {
        use std::io::{Read, Seek, Write};
        let path = self.0.join(".lock");
        let mut file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .with_context(|| format!("cannot open {}", path.display()))?;
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                let mut holder = String::new();
                let _ = file.read_to_string(&mut holder);
                bail!(
                    "{} is in use by another aeirl process (pid {}): wait for it to finish, or choose another --run-dir",
                    self.0.display(),
                    holder.trim()
                );
            }
            Err(std::fs::TryLockError::Error(e)) => {
                return Err(e).with_context(|| format!("cannot lock {}", path.display()));
            }
        }
        file.set_len(0)?;
        file.rewind()?;
        write!(file, "{}", std::process::id())?;
        file.flush()?;
        Ok(RunLock(file))
    }

    /// The snapshot folder of the policy at `env_steps`.
    pub fn snapshot(&self, env_steps: u64) -> PathBuf {
        self.snapshots().join(format!("{env_steps:09}"))
    }
}

/// Loads the learner of a checkpoint folder (a run's `checkpoint/` or `best/`), with its run's
/// config: everything, as a resume needs it.
pub fn load_checkpoint(ckpt: &Path) -> Result<(RunConfig, Learner)> {
    load_learner(ckpt, false)
}

/// Loads the policy of a checkpoint folder or a policy snapshot (`snapshots/<steps>`), with its
/// run's config: enough to act (evaluate, collect), not to resume.
pub fn load_policy(ckpt: &Path) -> Result<(RunConfig, Learner)> {
    load_learner(ckpt, true)
}

fn load_learner(ckpt: &Path, policy_only: bool) -> Result<(RunConfig, Learner)> {
    let (found, _) = checkpoint::find(ckpt)?;
    // The run's config is beside a checkpoint, or one level up for a snapshot (`snapshots/<steps>`).
    let Some(config_file) = found
        .ancestors()
        .skip(1)
        .take(2)
        .map(|d| d.join("config.toml"))
        .find(|f| f.is_file())
    else {
        bail!("{} has no config.toml beside it", found.display());
    };
    // The run's config.toml is fully resolved: no base layer under it, no environment variables.
    let sources = ConfigSources {
        files: vec![config_file],
        ..ConfigSources::default()
    };
    let config: RunConfig = crate::config::load(&sources)?;
    let Some(opt_config) = &config.optimizer else {
        bail!("the run's config has no [optimizer] section");
    };
    let spec = config.build_env()?.spec().clone();
    let mut learner = opt_config.build(&spec, config.seed)?;
    if policy_only {
        learner.load_policy(&found)?;
    } else {
        learner.load(&found)?;
    }
    Ok((config, learner))
}
