//! `aeirl sweep --config configs/sweeps/NAME.toml`: a grid of runs (any config key can be an axis),
//! executed as separate `aeirl train` processes, at most `--jobs` at a time, resumable; or, with
//! `--emit slurm`, a Slurm job-array script with one array task per run.
//!
//! ```toml
//! seed_role = "tuning"              # or "evaluation" (seeds 10-19 only): what the seeds are for
//! [grid]
//! algo = ["aeirl", "gail"]          # configs/algo/<name>.toml
//! env = ["hopper", "swimmer"]       # configs/env/<name>.toml
//! noise = ["clean", "paper"]        # "clean", or configs/noise/<name>.toml
//! profile = ["none", "authors"]     # "none", or configs/profile/<name>.toml
//! seed = [0, 1, 2, 3, 4]
//! train.total_steps = [1_000_000]   # any other key is a config key (nested tables work too)
//! [set]                             # overrides every run shares
//! train.eval_every = 20_480
//! ```
//!
//! A value may name an axis in braces: `reward.run = "runs/sweeps/sources/aeirl-ant-clean-s{seed}"`
//! is each run's own seed's source run (`{env}`, `{algo}` and a key's last segment alike).
//!
//! Each run gets `<out_dir>/<name>/` with `requested.toml` (its fully resolved config, which is all the
//! worker command reads), the run's own `config.toml`, `metrics.csv`, `eval.csv`, checkpoints and
//! `log.txt`, and `run.json` (its axis values and provenance: the seed role, the method, the config id
//! and the behaviour version; see [`crate::provenance`]). A run with a `done` marker is skipped; one
//! with a checkpoint and no marker is resumed (its log appended to); either is refused if its
//! `run.json` says it was made as another run (another method, config or behaviour version).

mod grid;
mod runner;
mod slurm;

pub use grid::{RunSpec, expand};
pub use runner::summarize;

use runner::{execute, prepare, resolve};
use slurm::emit_slurm;

use crate::provenance::SeedRole;
use anyhow::{Context, Result, ensure};
use serde::Deserialize;
use std::path::{Path, PathBuf};

#[derive(Debug)]
#[cfg_attr(feature = "cli", derive(clap::Args))]
pub struct SweepArgs {
    /// The sweep file.
    #[cfg_attr(feature = "cli", arg(long))]
    pub config: PathBuf,
    /// Runs at once (worker processes).
    #[cfg_attr(feature = "cli", arg(long, default_value_t = SweepArgs::default().jobs))]
    pub jobs: usize,
    /// Write a cluster script instead of running locally.
    #[cfg_attr(feature = "cli", arg(long))]
    pub emit: Option<Emit>,
    /// The folder holding base.toml, env/, algo/ and noise/.
    #[cfg_attr(feature = "cli", arg(long, value_name = "DIR"))]
    pub config_dir: Option<PathBuf>,
    /// List the runs and stop.
    #[cfg_attr(feature = "cli", arg(long))]
    pub dry_run: bool,
    /// Only the runs whose grid axis has one of these values, e.g. `--only seed=0` (first a one-seed
    /// table, the other seeds in a later call) or `--only env=hopper,ant`; repeat for several axes.
    #[cfg_attr(feature = "cli", arg(long, value_name = "AXIS=VALUES"))]
    pub only: Vec<String>,
    /// The training program each run's worker process is (it is given `train --config F
    /// --run-dir D`): by default the running program, which is right for the `aeirl` command line
    /// and any program made with `aeirl::main_with`.
    #[cfg_attr(feature = "cli", arg(skip))]
    pub program: Option<PathBuf>,
}

impl Default for SweepArgs {
    fn default() -> Self {
        Self {
            config: PathBuf::new(),
            jobs: 1,
            emit: None,
            config_dir: None,
            dry_run: false,
            only: Vec::new(),
            program: None,
        }
    }
}

/// The runs that pass every `--only AXIS=V1,V2` filter.
fn select(runs: Vec<RunSpec>, only: &[String]) -> Result<Vec<RunSpec>> {
    let mut runs = runs;
    for filter in only {
        let Some((axis, values)) = filter.split_once('=') else {
            anyhow::bail!("--only {filter}: expected AXIS=VALUE[,VALUE...], e.g. --only seed=0");
        };
        let values: Vec<&str> = values.split(',').map(str::trim).collect();
        let known: Vec<&str> = runs
            .first()
            .map(|r| r.axes.iter().map(|(k, _)| k.as_str()).collect())
            .unwrap_or_default();
        ensure!(
            known.contains(&axis),
            "--only {filter}: the sweep has no axis `{axis}` (its axes: {})",
            known.join(", ")
        );
        runs.retain(|r| {
            r.axes
                .iter()
                .any(|(k, v)| k == axis && values.contains(&v.as_str()))
        });
        ensure!(
            !runs.is_empty(),
            "--only {filter}: no run of the sweep matches"
        );
    }
    Ok(runs)
}

#[derive(Clone, Copy, Debug)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Emit {
    Slurm,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepFile {
    /// What the sweep's seeds are for: `tuning` (choosing settings; any seed outside 10-19) or
    /// `evaluation` (the quoted tables; seeds 10-19 only).
    seed_role: Option<String>,
    /// Where the run folders go (default: `runs/sweeps/<file stem>`).
    out_dir: Option<PathBuf>,
    /// Where each finished run's summary (resolved config, evaluation and metrics CSVs, log; no
    /// checkpoints) is copied, e.g. a committed `docs/results/runs/<sweep>`. A run with a summary there
    /// counts as finished, so a fresh clone does not run it again.
    summaries: Option<PathBuf>,
    /// Also copy each finished run's final `checkpoint/` (policy and reward model, a few hundred KB)
    /// into its summary, so analyses that need the trained models (`aeirl analyze tsne`, `denseness`)
    /// run from a fresh clone.
    #[serde(default)]
    summary_checkpoint: bool,
    /// Config files (paths in the config folder, e.g. `profile/authors.toml`) layered over every
    /// run, after its algorithm file and before its noise and profile axes.
    #[serde(default)]
    configs: Vec<PathBuf>,
    grid: toml::Table,
    #[serde(default)]
    set: toml::Table,
}

/// A sweep, read: where its runs go, where their summaries go, and the runs.
pub struct Sweep {
    pub out_dir: PathBuf,
    pub seed_role: SeedRole,
    pub summaries: Option<Summaries>,
    pub runs: Vec<RunSpec>,
}

/// Where finished runs' summaries go, and whether they keep the final checkpoint.
#[derive(Clone, Debug)]
pub struct Summaries {
    pub dir: PathBuf,
    pub checkpoint: bool,
}

/// The files of a finished run that its summary keeps.
pub const SUMMARY_FILES: [&str; 7] = [
    "run.json",
    "config.toml",
    "requested.toml",
    "eval.csv",
    "metrics.csv",
    "bc.csv",
    "log.txt",
];

/// Reads a sweep file into its output folder and runs.
pub fn load(file: &Path, config_dir: Option<&Path>) -> Result<Sweep> {
    let text = std::fs::read_to_string(file)
        .with_context(|| format!("cannot read sweep file {}", file.display()))?;
    let sweep: SweepFile = toml::from_str(&text).map_err(|e| {
        let line = e
            .span()
            .map(|s| format!(" (line {})", text[..s.start].matches('\n').count() + 1))
            .unwrap_or_default();
        anyhow::anyhow!(
            "{} is not a sweep file{line}: {}",
            file.display(),
            e.message().trim()
        )
    })?;
    let seed_role = match sweep.seed_role.as_deref() {
        Some("tuning") => Some(SeedRole::Tuning),
        Some("evaluation") => Some(SeedRole::Evaluation),
        Some(other) => anyhow::bail!(
            "sweep file {}: seed_role `{other}` is neither `tuning` nor `evaluation`",
            file.display()
        ),
        None => None,
    };
    let Some(seed_role) = seed_role else {
        anyhow::bail!(
            "sweep file {}: no `seed_role`: say what its seeds are for, `seed_role = \"tuning\"` (choosing settings: any seed outside 10-19, e.g. 100-109) or `seed_role = \"evaluation\"` (the quoted tables: seeds 10-19 only)",
            file.display()
        );
    };
    let mut runs = expand(&sweep.grid, &sweep.set)
        .with_context(|| format!("sweep file {}", file.display()))?;
    let stem = file.file_stem().unwrap_or_default().to_string_lossy();
    let out = sweep
        .out_dir
        .unwrap_or_else(|| PathBuf::from("runs/sweeps").join(stem.as_ref()));
    let dir = config_dir
        .map(Path::to_path_buf)
        .unwrap_or_else(aeirl_train::config::default_dir);
    for run in &mut runs {
        run.layers.config_dir = Some(dir.clone());
        // The sweep's own files, the noise and profile files live in the config folder.
        let axis_files = std::mem::take(&mut run.layers.files);
        run.layers.files = sweep
            .configs
            .iter()
            .chain(&axis_files)
            .map(|c| dir.join(c))
            .collect();
    }
    Ok(Sweep {
        out_dir: out,
        seed_role,
        summaries: sweep.summaries.map(|dir| Summaries {
            dir,
            checkpoint: sweep.summary_checkpoint,
        }),
        runs,
    })
}

pub fn run(args: &SweepArgs) -> Result<()> {
    ensure!(args.jobs >= 1, "--jobs must be at least 1");
    let program = match &args.program {
        Some(program) => program.clone(),
        None => std::env::current_exe().context("the running program's path")?,
    };
    let Sweep {
        out_dir: out,
        seed_role,
        summaries,
        runs,
    } = load(&args.config, args.config_dir.as_deref())?;
    let runs = select(runs, &args.only)?;
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
    if args.dry_run {
        for r in &runs {
            resolve(r, seed_role)?;
            println!("{}", r.name);
        }
        println!("{} runs into {}", runs.len(), out.display());
        return Ok(());
    }
    // One sweep per output folder at a time (a second would start the same runs).
    let _lock = aeirl_train::RunDir::new(&out).lock()?;
    let mut prepared = Vec::with_capacity(runs.len());
    for r in &runs {
        let dir = out.join(&r.name);
        prepared.push((r.name.clone(), dir.clone(), prepare(r, &dir, seed_role)?));
    }
    match args.emit {
        Some(Emit::Slurm) => {
            emit_slurm(&program, &out, &args.config, &prepared, summaries.as_ref())
        }
        None => execute(&program, &prepared, args.jobs, summaries.as_ref()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_keeps_the_runs_with_the_given_axis_values() {
        let grid: toml::Table = toml::from_str(
            "algo = [\"aeirl\", \"gail\"]\nenv = [\"hopper\", \"ant\"]\nseed = [0, 1, 2]",
        )
        .unwrap();
        let runs = || expand(&grid, &toml::Table::new()).unwrap();
        let names = |only: &[&str]| -> Vec<String> {
            let only: Vec<String> = only.iter().map(|s| s.to_string()).collect();
            select(runs(), &only)
                .unwrap()
                .into_iter()
                .map(|r| r.name)
                .collect()
        };
        assert_eq!(
            names(&["seed=0"]),
            [
                "aeirl-hopper-s0",
                "aeirl-ant-s0",
                "gail-hopper-s0",
                "gail-ant-s0"
            ]
        );
        assert_eq!(
            names(&["seed=1,2", "env=ant", "algo=gail"]),
            ["gail-ant-s1", "gail-ant-s2"]
        );
        assert_eq!(names(&[]).len(), 12);
        let err = |only: &str| select(runs(), &[only.to_string()]).unwrap_err().to_string();
        assert!(err("task=hopper").contains("no axis `task` (its axes: algo, env, seed)"));
        assert!(err("seed=7").contains("no run of the sweep matches"));
        assert!(err("seed").contains("expected AXIS=VALUE"));
    }

    #[test]
    fn profiles_and_sweep_configs_layer_from_the_config_folder() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("s.toml");
        std::fs::write(
            &file,
            concat!(
                "seed_role = \"tuning\"\n",
                "configs = [\"profile/budget.toml\"]\n",
                "[grid]\nalgo = [\"gail\"]\nnoise = [\"paper\"]\n",
                "profile = [\"none\", \"authors\"]\nseed = [0]\n",
            ),
        )
        .unwrap();
        let configs = Path::new("/cfg");
        let sweep = load(&file, Some(configs)).unwrap();
        let names: Vec<&str> = sweep.runs.iter().map(|r| r.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "gail-paper-profile=none-s0",
                "gail-paper-profile=authors-s0"
            ]
        );
        assert_eq!(
            sweep.runs[1].layers.files,
            ["budget", "noise/paper", "profile/authors"]
                .map(|f| configs.join(format!("{}.toml", f.replace("budget", "profile/budget"))))
        );
        assert_eq!(sweep.runs[0].layers.files.len(), 2, "`none` adds no layer");
    }
}
