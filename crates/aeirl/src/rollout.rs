//! `aeirl rollout`: run a policy, write a dataset, print the return statistics.
//! `aeirl dataset`: validate and summarise a dataset.

use crate::args::ConfigArgs;
use aeirl_core::dataset::{Dataset, mean_std};
use aeirl_core::{Policy, RandomPolicy};
use aeirl_train::episodes::collect;
use anyhow::{Context, Result, bail};
use clap::Args;
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct RolloutArgs {
    #[command(flatten)]
    pub config: ConfigArgs,
    /// The policy: `random` (uniform in the action bounds).
    #[arg(long, default_value = "random")]
    pub policy: String,
    #[arg(long, default_value_t = 10)]
    pub episodes: usize,
    /// Episode `i` is reset with seed `seed + i` (overrides the config's `seed`).
    #[arg(long)]
    pub seed: Option<u64>,
    /// The dataset to write; its resolved config goes beside it as `<name>.config.toml`.
    #[arg(long)]
    pub out: PathBuf,
    /// Replace `--out` if it exists (else an existing dataset is refused).
    #[arg(long)]
    pub overwrite: bool,
}

/// Refuses to write a dataset over an existing file unless asked to.
pub fn check_new_output(out: &Path, overwrite: bool) -> Result<()> {
    anyhow::ensure!(
        overwrite || !out.exists(),
        "{} exists: pass --overwrite to replace it, or choose another --out",
        out.display()
    );
    Ok(())
}

pub fn run(args: &RolloutArgs) -> Result<()> {
    check_new_output(&args.out, args.overwrite)?;
    let mut config_args = args.config.clone();
    if let Some(seed) = args.seed {
        config_args.sets.push(format!("seed={seed}"));
    }
    let config = config_args.load()?;
    if args.episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    let mut env = config.env.build()?;
    let spec = env.spec().clone();
    let mut policy: Box<dyn Policy> = match args.policy.as_str() {
        "random" => Box::new(RandomPolicy::new(&spec.action_space, config.seed)),
        other => bail!("unknown policy `{other}` (available: random)"),
    };
    if let Some(dir) = args.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    tracing::info!(env = %spec.id, policy = %args.policy, episodes = args.episodes, seed = config.seed, "rollout");
    let bar = aeirl_train::progress::bar(args.episodes as u64, "episodes");
    let data = collect(
        env.as_mut(),
        policy.as_mut(),
        &args.policy,
        false,
        args.episodes,
        config.seed,
        |_, ret| {
            bar.set_prefix(format!("last return {ret:.1}"));
            bar.inc(1);
        },
    );
    bar.finish_and_clear();
    data.save(&args.out)?;
    let config_path = beside(&args.out, "config.toml");
    std::fs::write(&config_path, aeirl_train::config::to_toml(&config)?)
        .with_context(|| format!("cannot write {}", config_path.display()))?;
    let (mean, std) = mean_std(&data.metadata.episode_returns);
    println!(
        "{}: {} episodes of policy `{}`, {} steps: return {mean:.2} +- {std:.2}",
        spec.id,
        args.episodes,
        args.policy,
        data.len()
    );
    println!("wrote {} and {}", args.out.display(), config_path.display());
    Ok(())
}

/// `dir/name.npz` -> `dir/name.<suffix>`.
fn beside(path: &Path, suffix: &str) -> PathBuf {
    let stem = path.file_stem().unwrap_or_default().to_string_lossy();
    path.with_file_name(format!("{stem}.{suffix}"))
}

/// Writes `data` as a Minari dataset under `root` (the task from `env`, else its metadata).
pub fn export_minari(
    data: &Dataset,
    env: Option<&str>,
    root: &Path,
    dataset_id: Option<String>,
    overwrite: bool,
) -> Result<()> {
    let task = match env {
        Some(t) => t.to_string(),
        None if !data.metadata.env_id.is_empty() => data.metadata.env_id.clone(),
        None => anyhow::bail!("the dataset does not say its task: pass --env"),
    };
    let args = ConfigArgs {
        env: Some(task),
        ..ConfigArgs::default()
    };
    let spec = args.load()?.env.build()?.spec().clone();
    let id = dataset_id.unwrap_or_else(|| {
        let name = spec.id.split('-').next().unwrap_or(&spec.id).to_lowercase();
        format!("aeirl/{name}/expert-v0")
    });
    let dir = aeirl_core::minari::write_minari(
        data,
        root,
        &id,
        &aeirl_core::minari::MinariTask {
            env_id: &spec.id,
            max_episode_steps: spec.max_episode_steps,
            action_low: &spec.action_space.low,
            action_high: &spec.action_space.high,
        },
        overwrite,
    )?;
    println!(
        "{}: Minari dataset `{id}` ({} episodes); load it with MINARI_DATASETS_PATH={} and minari.load_dataset(\"{id}\")",
        dir.display(),
        data.episodes().len(),
        root.display()
    );
    Ok(())
}

pub fn check_dataset(file: &Path, env: Option<&str>) -> Result<Dataset> {
    let spec = match env {
        Some(task) => {
            let args = ConfigArgs {
                env: Some(task.to_string()),
                ..ConfigArgs::default()
            };
            Some(args.load()?.env.build()?.spec().clone())
        }
        None => None,
    };
    let data = Dataset::load(file, spec.as_ref())?;
    let returns = data.episode_returns();
    let (mean, std) = mean_std(&returns);
    println!(
        "{}: valid; task {}, policy `{}`, {} transitions, {} episodes, obs_dim {}, {}, return {mean:.2} +- {std:.2}{}",
        file.display(),
        if data.metadata.env_id.is_empty() {
            "?"
        } else {
            &data.metadata.env_id
        },
        data.metadata.policy,
        data.len(),
        returns.len(),
        data.obs_dim,
        match data.has_actions() {
            true => format!("act_dim {}", data.act_dim),
            false => "states only (no actions)".into(),
        },
        if data.qpos.is_some() {
            ", with simulator states"
        } else {
            ""
        }
    );
    println!("{}", data.endings());
    Ok(data)
}
