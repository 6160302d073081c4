//! The divergence guard: a run stops on the first NaN or infinity (in a learned reward or in any
//! statistic of an update) or on a failed update, and the state the iteration started from becomes
//! the checkpoint, so nothing after the last good state is ever saved.

use crate::checkpoint;
use aeirl_core::Stats;
use anyhow::Result;
use std::path::{Path, PathBuf};

pub struct Guard {
    /// Where each iteration's starting state is kept.
    pub last_good: PathBuf,
    /// The run's checkpoint folder, which the last good state replaces on a divergence.
    pub checkpoint: PathBuf,
}

impl Guard {
    /// The error that ends the run at `iteration` (1-based) for `what`, after promoting the last good
    /// state to the checkpoint.
    pub fn diverged(&self, iteration: u64, what: String) -> anyhow::Error {
        let where_ = if self.last_good.join(checkpoint::STATE_FILE).is_file() {
            match promote(&self.last_good, &self.checkpoint) {
                Ok(()) => format!(
                    "the last good checkpoint is in {}",
                    self.checkpoint.display()
                ),
                Err(e) => format!(
                    "the last good state is in {} ({e})",
                    self.last_good.display()
                ),
            }
        } else if self.checkpoint.exists() {
            format!(
                "the last good checkpoint is in {}",
                self.checkpoint.display()
            )
        } else {
            "no checkpoint was written yet".to_string()
        };
        anyhow::anyhow!(
            "iteration {iteration}: {what}; the run diverged and stopped ({where_}; --resume replays the failing iteration, so change the config first, e.g. a smaller learning rate)"
        )
    }

    /// The statistics of an update (`what`: "policy update", ...), or the divergence error if it
    /// failed or any statistic is not finite.
    pub fn stats(&self, iteration: u64, what: &str, result: Result<Stats>) -> Result<Stats> {
        let stats =
            result.map_err(|e| self.diverged(iteration, format!("{what} failed: {e:#}")))?;
        match first_non_finite(&stats) {
            Some((name, value)) => Err(self.diverged(iteration, format!("`{name}` is {value}"))),
            None => Ok(stats),
        }
    }

    /// `values` (a learned reward), or the divergence error at the first that is not finite.
    pub fn values(&self, iteration: u64, what: &str, values: Vec<f32>) -> Result<Vec<f32>> {
        match values.iter().find(|x| !x.is_finite()) {
            Some(bad) => Err(self.diverged(iteration, format!("{what} is {bad}"))),
            None => Ok(values),
        }
    }
}

/// The first statistic that is NaN or infinite.
pub fn first_non_finite(stats: &Stats) -> Option<(&String, f64)> {
    stats
        .iter()
        .find(|(_, v)| !v.is_finite())
        .map(|(k, v)| (k, *v))
}

/// Makes `from` the checkpoint folder `to`, keeping the old one until the swap is done.
fn promote(from: &Path, to: &Path) -> std::io::Result<()> {
    let old = to.with_extension("replaced");
    let _ = std::fs::remove_dir_all(&old);
    if to.exists() {
        std::fs::rename(to, &old)?;
    }
    match std::fs::rename(from, to) {
        Ok(()) => {
            let _ = std::fs::remove_dir_all(&old);
            Ok(())
        }
        Err(e) => {
            let _ = std::fs::rename(&old, to);
            Err(e)
        }
    }
}
