//! `aeirl export --policy RUN/checkpoint --out policy.safetensors`: a trained policy's mode for use
//! outside aeirl. The file holds the learner's arrays (normaliser, mean network, log-std; see
//! `InspectLearner::export_policy`, through `PolicyOptimizer::inspect`), the task's action bounds (`action_low`, `action_high`) and
//! text metadata (format, activation, sizes, task); `scripts/load_policy.py` reads it with numpy
//! alone and returns the actions `aeirl` takes (its evaluation's: the mode, clipped to the bounds).
//!
//! `aeirl export --reward RUN --out reward.safetensors`: a run's learned reward (its saved state's
//! reward model, with its input normaliser, the demonstrations' scale and the reward's form: see
//! `Inspect::export_reward`), with the run's `[reward]` section as metadata; `scripts/load_reward.py`
//! scores transitions with it, numpy alone, as `aeirl` does.

use aeirl_core::export::ExportData;
use anyhow::{Context, Result};
use clap::Args;
use safetensors::tensor::{Dtype, TensorView};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct ExportArgs {
    /// A policy: a checkpoint folder (a run's `checkpoint/` or `best/`, or a snapshot).
    #[arg(long, required_unless_present = "reward", conflicts_with = "reward")]
    pub policy: Option<PathBuf>,
    /// A learned reward: a run folder (an imitation run with a learned reward model).
    #[arg(long)]
    pub reward: Option<PathBuf>,
    /// With --reward: the run's saved state to export (`checkpoint`, `best` or a snapshot).
    #[arg(long, default_value = "checkpoint", requires = "reward")]
    pub state: String,
    /// The file to write (`.safetensors`); never inside the checkpoint folder.
    #[arg(long)]
    pub out: PathBuf,
    /// Replace `--out` if it exists (else an existing file is refused).
    #[arg(long)]
    pub overwrite: bool,
}

pub fn run(args: &ExportArgs) -> Result<()> {
    match (&args.policy, &args.reward) {
        (Some(policy), _) => export_policy(args, policy),
        (None, Some(run)) => export_reward(args, run),
        (None, None) => anyhow::bail!("say what to export: --policy CHECKPOINT or --reward RUN"),
    }
}

fn export_reward(args: &ExportArgs, run: &Path) -> Result<()> {
    check_destination(args, &run.join(&args.state))?;
    let learned = aeirl_train::frozen_reward::LearnedReward::load(run, &args.state, None, 0, None)?;
    let mut model = learned.model;
    let mut export = model
        .inspect()
        .context("this reward model has no export (`RewardModel::inspect`)")?
        .export_reward()
        .with_context(|| format!("the reward of {}", run.display()))?;
    if let Some((name, bad)) = first_non_finite(&export) {
        anyhow::bail!(
            "the reward model of {} holds {bad} in `{name}`: it diverged; export an earlier state (--state best or a snapshot)",
            run.display()
        );
    }
    let spec = learned.config.env.build()?.spec().clone();
    let reward = learned
        .config
        .reward
        .as_ref()
        .context("a learned reward's run has [reward]")?;
    export.meta(
        "reward_config",
        toml::to_string(&aeirl_core::registry::config_table(reward).map_err(anyhow::Error::msg)?)?,
    );
    finish(
        export,
        &spec.id,
        &run.join(&args.state),
        "the learned reward",
        &args.out,
    )
}

fn export_policy(args: &ExportArgs, policy: &Path) -> Result<()> {
    check_destination(args, policy)?;
    let (config, learner) = aeirl_train::load_policy(policy)?;
    let spec = config.env.build()?.spec().clone();
    let mut export = learner.inspect().map(|i| i.export_policy()).with_context(|| {
        format!(
            "the learner of {} has no policy export (`PolicyOptimizer::inspect`): its plugin does not write its policy as plain arrays",
            policy.display()
        )
    })?;
    // A diverged policy is not exported: every array must be finite.
    if let Some((name, bad)) = first_non_finite(&export) {
        anyhow::bail!(
            "the policy of {} holds {bad} in `{name}`: it diverged; export an earlier state (the run's best/ or a snapshot)",
            policy.display()
        );
    }
    let bounds = |v: &[f64]| ExportData::F32(v.iter().map(|&x| x as f32).collect());
    let act_dim = spec.action_space.dim();
    export.push("action_low", vec![act_dim], bounds(&spec.action_space.low));
    export.push(
        "action_high",
        vec![act_dim],
        bounds(&spec.action_space.high),
    );
    finish(export, &spec.id, policy, "the policy", &args.out)
}

/// Names the task and the source in `export`'s metadata, writes it to `out` and says so.
fn finish(
    mut export: aeirl_core::export::ArrayExport,
    task: &str,
    source: &Path,
    what: &str,
    out: &Path,
) -> Result<()> {
    export.meta("task", task);
    export.meta("source", source.display());
    let arrays = write(&export, out)?;
    println!(
        "{}: {arrays} arrays of {what} of {} ({task})",
        out.display(),
        source.display()
    );
    Ok(())
}

/// Writes `export` as safetensors at `out` (beside, then renamed); returns the number of arrays.
fn write(export: &aeirl_core::export::ArrayExport, out: &Path) -> Result<usize> {
    let bytes: Vec<(String, Dtype, Vec<usize>, Vec<u8>)> = export
        .tensors
        .iter()
        .map(|t| {
            let (dtype, raw) = match &t.data {
                ExportData::F32(v) => {
                    (Dtype::F32, v.iter().flat_map(|x| x.to_le_bytes()).collect())
                }
                ExportData::F64(v) => {
                    (Dtype::F64, v.iter().flat_map(|x| x.to_le_bytes()).collect())
                }
            };
            (t.name.clone(), dtype, t.shape.clone(), raw)
        })
        .collect();
    let views = bytes
        .iter()
        .map(|(name, dtype, shape, raw)| {
            Ok((name.clone(), TensorView::new(*dtype, shape.clone(), raw)?))
        })
        .collect::<Result<Vec<_>, safetensors::SafeTensorError>>()
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let metadata: HashMap<String, String> = export.metadata.clone().into_iter().collect();
    // Written beside, then renamed: a failed write never leaves a truncated file at `--out`.
    let tmp = out.with_file_name(format!(
        ".{}.tmp{}",
        out.file_name().unwrap_or_default().to_string_lossy(),
        std::process::id()
    ));
    let written = safetensors::tensor::serialize_to_file(views, Some(metadata), &tmp)
        .map_err(|e| anyhow::anyhow!("{e}"))
        .and_then(|()| std::fs::rename(&tmp, out).map_err(anyhow::Error::from));
    if let Err(e) = written {
        let _ = std::fs::remove_file(&tmp);
        return Err(e.context(format!("cannot write {}", out.display())));
    }
    Ok(bytes.len())
}

/// `--out` must not exist (unless `--overwrite`) and must not be inside the folder `source` it
/// exports.
fn check_destination(args: &ExportArgs, source: &Path) -> Result<()> {
    anyhow::ensure!(
        args.overwrite || !args.out.exists(),
        "{} exists: pass --overwrite to replace it, or choose another --out",
        args.out.display()
    );
    let parent = match args.out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let (Ok(parent), Ok(inside)) = (parent.canonicalize(), source.canonicalize()) else {
        return Ok(());
    };
    anyhow::ensure!(
        !parent.starts_with(&inside),
        "{} is inside the checkpoint {} it exports: write it elsewhere",
        args.out.display(),
        source.display()
    );
    Ok(())
}

/// The first array holding a NaN or an infinity, and that value.
fn first_non_finite(export: &aeirl_core::export::ArrayExport) -> Option<(&str, f64)> {
    export.tensors.iter().find_map(|t| {
        let bad = match &t.data {
            ExportData::F32(v) => v.iter().find(|x| !x.is_finite()).map(|&x| x as f64),
            ExportData::F64(v) => v.iter().find(|x| !x.is_finite()).copied(),
        };
        bad.map(|b| (t.name.as_str(), b))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_policy_with_a_nan_or_an_infinity_is_found_out() {
        let mut export = aeirl_core::export::ArrayExport::default();
        export.push("obs_mean", vec![2], ExportData::F64(vec![0.0, 1.0]));
        export.push("mean.0.weight", vec![2], ExportData::F32(vec![0.5, 0.25]));
        assert_eq!(first_non_finite(&export), None);
        export.push("mean.0.bias", vec![2], ExportData::F32(vec![0.0, f32::NAN]));
        export.push("log_std", vec![1], ExportData::F32(vec![f32::INFINITY]));
        let (name, value) = first_non_finite(&export).unwrap();
        assert_eq!(name, "mean.0.bias");
        assert!(value.is_nan());
    }
}
