//! Demonstrations from an expert policy: what `aeirl expert collect` writes, and what a run makes of
//! `[imitation.collect]` when its `imitation.dataset` is missing (a file too large to ship, built once
//! and kept).

use crate::imitation::resolve;
use crate::run_dir::load_policy;
use crate::settings::RunConfig;
use aeirl_core::EnvSpec;
use aeirl_core::dataset::Dataset;
use anyhow::{Context, Result, bail, ensure};
use std::path::Path;

/// `episodes` episodes of the policy in `policy` (a run folder or checkpoint) on the task it was
/// trained on, seeded `seed`, `seed + 1`, ...: its mode, or samples if `stochastic`. `on_episode` sees
/// each episode's index and return.
pub fn collect_dataset(
    policy: &Path,
    episodes: usize,
    seed: u64,
    stochastic: bool,
    on_episode: impl FnMut(usize, f64),
) -> Result<(EnvSpec, Dataset)> {
    ensure!(episodes > 0, "collecting needs at least 1 episode");
    let (config, mut learner) = load_policy(policy)?;
    if config.imitation.absorbing {
        bail!(
            "{} was trained with imitation.absorbing: its policy reads the absorbing-state indicator, which a dataset of the task has no column for",
            policy.display()
        );
    }
    let mut env = config.env.build()?;
    let spec = env.spec().clone();
    let data = crate::episodes::collect(
        env.as_mut(),
        learner.policy(),
        &policy.display().to_string(),
        !stochastic,
        episodes,
        seed,
        on_episode,
    );
    Ok((spec, data))
}

/// Makes `imitation.dataset` from `[imitation.collect]` if the file is missing (relative paths under
/// the project folder, the parent of `config_dir`); nothing if it exists or there is no recipe. The
/// file is written whole or not at all, so runs started together at worst collect it twice.
pub fn ensure_demonstrations(config: &RunConfig, config_dir: &Path) -> Result<()> {
    let imitation = &config.imitation;
    let (Some(path), Some(recipe)) = (&imitation.dataset, &imitation.collect) else {
        return Ok(());
    };
    if resolve(path, config_dir).exists() {
        return Ok(());
    }
    let root = config_dir.parent().unwrap_or(Path::new("."));
    let out = if path.is_absolute() {
        path.clone()
    } else {
        root.join(path)
    };
    let policy = resolve(&recipe.policy, config_dir);
    tracing::info!(
        "{} is missing: collecting {} episodes from {} (imitation.collect)",
        out.display(),
        recipe.episodes,
        policy.display()
    );
    let bar = crate::progress::bar(recipe.episodes as u64, "episodes");
    let (spec, data) = collect_dataset(&policy, recipe.episodes, recipe.seed, false, |_, ret| {
        bar.set_prefix(format!("last return {ret:.1}"));
        bar.inc(1);
    })
    .with_context(|| format!("imitation.collect: making {}", out.display()))?;
    bar.finish_and_clear();
    let task = config.env.build()?.spec().id.clone();
    ensure!(
        spec.id == task,
        "imitation.collect: {} acts on {}, but this run's task is {task}",
        policy.display(),
        spec.id
    );
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    let tmp = out.with_extension(format!("{}.tmp.npz", std::process::id()));
    data.save(&tmp)?;
    std::fs::rename(&tmp, &out).with_context(|| format!("cannot write {}", out.display()))?;
    tracing::info!("wrote {} ({} steps)", out.display(), data.len());
    Ok(())
}
