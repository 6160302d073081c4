//! Checkpoint folders, replaced atomically: a checkpoint is written to `<dir>.tmp`, then swapped in, so a
//! run killed at any moment leaves either the old checkpoint or the new one, never half of one.

use crate::settings::StepUnit;
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Where training stands, saved beside the optimiser's own files.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TrainerState {
    pub iteration: u64,
    pub env_steps: u64,
    /// The authors' counted timesteps (see [`StepUnit::CountedSteps`]).
    #[serde(default)]
    pub counted_steps: u64,
    pub episodes: u64,
    pub wall_seconds: f64,
    /// The best mean evaluation return so far (its state is in the run's `best/` folder).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub best_return: Option<f64>,
    /// The running statistics of the learner's rewards (`imitation.reward_normalization`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reward_stats: Option<aeirl_core::normalize::RunningMeanStd>,
}

impl TrainerState {
    /// How far training has come, in `unit`s.
    pub fn at(&self, unit: StepUnit) -> u64 {
        match unit {
            StepUnit::EnvSteps => self.env_steps,
            StepUnit::CountedSteps => self.counted_steps,
            StepUnit::Iterations => self.iteration,
        }
    }
}

pub const STATE_FILE: &str = "trainer.json";

/// Writes a checkpoint into `dir` with `write` (which fills the folder it is given), atomically.
pub fn save(
    dir: &Path,
    state: &TrainerState,
    write: impl FnOnce(&Path) -> Result<()>,
) -> Result<()> {
    let tmp = with_suffix(dir, "tmp");
    let old = with_suffix(dir, "old");
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).with_context(|| format!("cannot create {}", tmp.display()))?;
    write(&tmp)?;
    std::fs::write(tmp.join(STATE_FILE), serde_json::to_string_pretty(state)?)?;
    let _ = std::fs::remove_dir_all(&old);
    if dir.exists() {
        std::fs::rename(dir, &old).with_context(|| format!("cannot move {}", dir.display()))?;
    }
    std::fs::rename(&tmp, dir).with_context(|| format!("cannot write {}", dir.display()))?;
    let _ = std::fs::remove_dir_all(&old);
    Ok(())
}

/// Reads the trainer state of a checkpoint folder (falling back to a `.old` one a crash left behind).
pub fn find(dir: &Path) -> Result<(PathBuf, TrainerState)> {
    saved(dir)?.with_context(|| format!("no checkpoint in {}", dir.display()))
}

/// The trainer state in `dir` (or in the `.old` folder a crash left behind), if there is one.
fn saved(dir: &Path) -> Result<Option<(PathBuf, TrainerState)>> {
    for candidate in [dir.to_path_buf(), with_suffix(dir, "old")] {
        let file = candidate.join(STATE_FILE);
        if file.is_file() {
            let text = std::fs::read_to_string(&file)
                .with_context(|| format!("cannot read {}", file.display()))?;
            let state = serde_json::from_str(&text)
                .with_context(|| format!("{} is not a trainer state", file.display()))?;
            return Ok(Some((candidate, state)));
        }
    }
    Ok(None)
}

/// The newest saved state among `dirs` (each also with the `.old` folder a crash may leave): the one
/// with the highest iteration. `None` if none of them holds a state.
pub fn newest(dirs: &[PathBuf]) -> Result<Option<(PathBuf, TrainerState)>> {
    let mut best: Option<(PathBuf, TrainerState)> = None;
    for dir in dirs {
        if let Some(found) = saved(dir)?
            && best
                .as_ref()
                .is_none_or(|(_, b)| found.1.iteration > b.iteration)
        {
            best = Some(found);
        }
    }
    Ok(best)
}

fn with_suffix(dir: &Path, suffix: &str) -> PathBuf {
    let name = dir.file_name().unwrap_or_default().to_string_lossy();
    dir.with_file_name(format!("{name}.{suffix}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn save_replaces_and_find_reads() {
        let root = tempfile::tempdir().unwrap();
        let dir = root.path().join("checkpoint");
        let state = TrainerState {
            iteration: 3,
            env_steps: 3072,
            counted_steps: 1000,
            episodes: 9,
            wall_seconds: 1.5,
            best_return: None,
            reward_stats: None,
        };
        save(&dir, &state, |d| Ok(std::fs::write(d.join("a"), "1")?)).unwrap();
        let next = TrainerState {
            iteration: 4,
            ..state.clone()
        };
        save(&dir, &next, |d| Ok(std::fs::write(d.join("b"), "2")?)).unwrap();
        let (found, read) = find(&dir).unwrap();
        assert_eq!((found, read), (dir.clone(), next));
        assert!(
            dir.join("b").is_file() && !dir.join("a").exists(),
            "replaced whole"
        );
        // A failed write leaves the previous checkpoint in place.
        assert!(save(&dir, &state, |_| anyhow::bail!("disk full")).is_err());
        assert_eq!(find(&dir).unwrap().1.iteration, 4);
        assert!(find(&root.path().join("none")).is_err());
    }
}
