//! `aeirl analyze`: the paper's Section 5 analyses of trained runs.
//! - `tsne`: the reward model's first hidden layer on policy and expert samples, embedded by t-SNE
//!   (Figure 4), with a neighbour-agreement score of how separable the two sets are;
//! - `denseness`: a learned reward's per-step score of trajectories from policy levels between random
//!   and expert, scaled so random = 0 and expert = 1 (Figure 5);
//! - `stability`: the policy's weight norm and policy-gradient variance over training (Figure 11).
//!
//! A run is read from its folder: `config.toml` (its resolved config), `checkpoint/` (the policy and
//! `reward/`), and `run.json` (the sweep's axis values) for its label.

pub mod denseness;
pub mod latent;
pub mod replot;
pub mod stability;
pub mod tsne;

use aeirl_core::Transitions;
use aeirl_core::dataset::Dataset;
use aeirl_core::{Environment, Policy};
use aeirl_train::episodes::collect;
use anyhow::{Context, Result};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

#[cfg_attr(feature = "cli", derive(clap::Subcommand))]
pub enum AnalyzeCommand {
    /// t-SNE of the reward model's first hidden layer on policy vs expert samples (Figure 4).
    Tsne(latent::TsneArgs),
    /// Learned rewards of trajectories from policy levels, random = 0, expert = 1 (Figure 5).
    Denseness(denseness::DensenessArgs),
    /// Policy weight norm and policy-gradient variance over training (Figure 11).
    Stability(stability::StabilityArgs),
    /// Redraw a t-SNE or denseness figure from the table it wrote (no runs or simulation needed).
    Replot(replot::ReplotArgs),
}

pub fn run(command: &AnalyzeCommand) -> Result<()> {
    match command {
        AnalyzeCommand::Tsne(args) => latent::run(args),
        AnalyzeCommand::Denseness(args) => denseness::run(args),
        AnalyzeCommand::Stability(args) => stability::run(args),
        AnalyzeCommand::Replot(args) => replot::run(args),
    }
}

/// A trained imitation run, as loaded for an analysis: its checkpoint's config, learner, reward
/// model and demonstrations (noisy if its config adds noise), and its label.
pub struct TrainedRun {
    pub dir: PathBuf,
    /// `algo` (with ` noisy` for noisy demonstrations) from `run.json`, else the folder's name.
    pub label: String,
    pub loaded: aeirl_train::LoadedRun,
}

/// Reads a run folder's axis values (`run.json`), empty when it has none.
pub fn axes(dir: &Path) -> Result<BTreeMap<String, String>> {
    let file = dir.join("run.json");
    if !file.is_file() {
        return Ok(BTreeMap::new());
    }
    serde_json::from_str(&std::fs::read_to_string(&file)?)
        .with_context(|| format!("{} is malformed", file.display()))
}

/// A run's label: its algorithm and, for noisy demonstrations, ` noisy`.
pub fn label(dir: &Path) -> Result<String> {
    let axes = axes(dir)?;
    Ok(match axes.get("algo") {
        Some(algo) => match axes.get("noise") {
            Some(n) if n != "clean" => format!("{algo} noisy"),
            _ => algo.clone(),
        },
        None => dir
            .file_name()
            .unwrap_or_default()
            .to_string_lossy()
            .into_owned(),
    })
}

/// Loads a run's latest checkpoint with its reward model (datasets resolved against the default
/// config folder).
pub fn load_run(dir: &Path) -> Result<TrainedRun> {
    let config_dir = aeirl_train::config::default_dir();
    Ok(TrainedRun {
        dir: dir.to_path_buf(),
        label: label(dir)?,
        loaded: aeirl_train::load_run(dir, &config_dir)?,
    })
}

/// Runs whole episodes of a policy (sampling), one dataset each, until at least `rows` transitions
/// are recorded (episode `i` reset with `seed + i`).
pub fn episodes(
    env: &mut dyn Environment,
    policy: &mut dyn Policy,
    rows: usize,
    seed: u64,
) -> Vec<Dataset> {
    let mut out: Vec<Dataset> = Vec::new();
    while out.is_empty() || out.iter().map(Dataset::len).sum::<usize>() < rows {
        let episode_seed = seed + out.len() as u64;
        out.push(collect(
            env,
            policy,
            "policy",
            false,
            1,
            episode_seed,
            |_, _| {},
        ));
    }
    out
}

/// Every transition of some datasets as one reward-model batch.
pub fn batch_of(data: &[Dataset]) -> Transitions {
    let mut b = Transitions::new(data[0].obs_dim, data[0].act_dim);
    for d in data {
        b.append(&Transitions::from_dataset(d, 0..d.len()));
    }
    b
}
