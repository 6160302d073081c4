//! Modules on disk: burn records (burnpack, f32 kept as f32), written atomically.

use anyhow::{Context, Result};
use burn::module::Module;
use burn::store::ModuleRecord;
use std::path::{Path, PathBuf};

/// Writes `module`'s record to `path` (a `.bpk` file), via a temporary file and a rename.
pub fn save<M: Module>(module: &M, path: &Path) -> Result<()> {
    let tmp = temporary(path);
    module
        .clone()
        .into_record()
        .save(&tmp)
        .map_err(|e| anyhow::anyhow!("{e}"))
        .with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("cannot write {}", path.display()))
}

/// Loads a record written by [`save`] into `module` (which fixes the architecture and device).
pub fn load<M: Module>(module: M, path: &Path) -> Result<M> {
    anyhow::ensure!(path.is_file(), "no network record at {}", path.display());
    let record = ModuleRecord::load(path)
        .map_err(|e| anyhow::anyhow!("{e}"))
        .with_context(|| format!("{} is not a network record", path.display()))?;
    module
        .try_load_record(record)
        .map_err(|e| anyhow::anyhow!("{e}"))
        .with_context(|| format!("{} does not fit this network", path.display()))
}

/// Writes an optimiser's state (its moments and step counts) to `path`, via a temporary file and
/// a rename; an error names the file.
pub fn save_optimizer(optimizer: &burn::optim::ModuleOptimizer, path: &Path) -> Result<()> {
    let tmp = temporary(path);
    optimizer
        .save(&tmp)
        .map_err(|e| anyhow::anyhow!("{e}"))
        .with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("cannot write {}", path.display()))
}

/// Loads what [`save_optimizer`] wrote into `optimizer` (as configured: its learning settings are
/// not saved).
pub fn load_optimizer(
    optimizer: burn::optim::ModuleOptimizer,
    path: &Path,
) -> Result<burn::optim::ModuleOptimizer> {
    anyhow::ensure!(path.is_file(), "no optimiser state at {}", path.display());
    optimizer
        .load(path)
        .map_err(|e| anyhow::anyhow!("{e}"))
        .with_context(|| format!("{} is not an optimiser state", path.display()))
}

/// `dir/name.bpk` -> `dir/name.tmp<pid>.bpk`.
fn temporary(path: &Path) -> PathBuf {
    let stem = path.file_stem().unwrap_or_default().to_string_lossy();
    path.with_file_name(format!("{stem}.tmp{}.bpk", std::process::id()))
}
