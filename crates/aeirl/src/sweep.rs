//! `aeirl sweep --config configs/sweeps/NAME.toml`: a grid of runs (any config key can be an axis),
//! executed as separate `aeirl train` processes, at most `--jobs` at a time, resumable; or, with
//! `--emit slurm`, a Slurm job-array script with one array task per run.
//!
//! ```toml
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
//! Each run gets `<out_dir>/<name>/` with `requested.toml` (its fully resolved config, which is all the
//! worker command reads), the run's own `config.toml`, `metrics.csv`, `eval.csv`, checkpoints and
//! `log.txt`. A run with a `done` marker is skipped; one with a checkpoint and no marker is resumed (its
//! log appended to).

use crate::args::ConfigArgs;
use anyhow::{Context, Result, bail, ensure};
use clap::{Args, ValueEnum};
use serde::Deserialize;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

#[derive(Args, Debug)]
pub struct SweepArgs {
    /// The sweep file.
    #[arg(long)]
    pub config: PathBuf,
    /// Runs at once (worker processes).
    #[arg(long, default_value_t = 1)]
    pub jobs: usize,
    /// Write a cluster script instead of running locally.
    #[arg(long)]
    pub emit: Option<Emit>,
    /// The folder holding base.toml, env/, algo/ and noise/.
    #[arg(long, value_name = "DIR")]
    pub config_dir: Option<PathBuf>,
    /// List the runs and stop.
    #[arg(long)]
    pub dry_run: bool,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum Emit {
    Slurm,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepFile {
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

/// One run of a sweep.
#[derive(Clone, Debug)]
pub struct RunSpec {
    /// The run folder's name: the axis values, in axis order.
    pub name: String,
    /// The config layers of the run.
    pub layers: ConfigArgs,
    /// (axis, value) of each grid axis, in axis order (written to the run's `run.json`).
    pub axes: Vec<(String, String)>,
}

/// The leaves of a (possibly nested) table as (dotted key, value), in file order.
fn leaves<'a>(prefix: &str, t: &'a toml::Table, out: &mut Vec<(String, &'a toml::Value)>) {
    for (k, v) in t {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(inner) => leaves(&key, inner, out),
            other => out.push((key, other)),
        }
    }
}

/// A sweep file's axes, as (dotted key, values), in file order; nested tables flattened.
fn axes(grid: &toml::Table) -> Result<Vec<(String, Vec<toml::Value>)>> {
    let mut flat = Vec::new();
    leaves("", grid, &mut flat);
    ensure!(!flat.is_empty(), "the sweep's [grid] has no axes");
    flat.into_iter()
        .map(|(key, v)| match v {
            toml::Value::Array(values) => {
                ensure!(!values.is_empty(), "sweep axis `{key}` has no values");
                Ok((key, values.clone()))
            }
            other => bail!("sweep axis `{key}` must be a list of values, not {other}"),
        })
        .collect()
}

/// Dotted `key=value` overrides of a (possibly nested) table.
fn sets(t: &toml::Table) -> Vec<String> {
    let mut flat = Vec::new();
    leaves("", t, &mut flat);
    flat.into_iter()
        .map(|(key, v)| format!("{key}={}", value_text(v)))
        .collect()
}

fn value_text(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// The runs of a grid: the cartesian product of its axes, the first axis varying slowest.
pub fn expand(grid: &toml::Table, shared: &toml::Table) -> Result<Vec<RunSpec>> {
    let axes = axes(grid)?;
    let shared_sets = sets(shared);
    let total: usize = axes.iter().map(|(_, v)| v.len()).product();
    let mut runs = Vec::with_capacity(total);
    for index in 0..total {
        let mut rest = index;
        let mut picks = Vec::with_capacity(axes.len());
        for (key, values) in axes.iter().rev() {
            picks.push((key.as_str(), &values[rest % values.len()]));
            rest /= values.len();
        }
        picks.reverse();
        let mut layers = ConfigArgs {
            sets: shared_sets.clone(),
            ..ConfigArgs::default()
        };
        let mut name = Vec::new();
        let mut chosen = Vec::new();
        for (key, value) in picks {
            let text = value_text(value);
            chosen.push((key.to_string(), text.clone()));
            match key {
                "algo" => layers.algo = Some(text.clone()),
                "env" => layers.env = Some(text.clone()),
                "noise" if text == "clean" => {}
                "noise" => layers
                    .configs
                    .push(PathBuf::from(format!("noise/{text}.toml"))),
                "profile" if text == "none" => {}
                "profile" => layers
                    .configs
                    .push(PathBuf::from(format!("profile/{text}.toml"))),
                "seed" => layers.sets.push(format!("seed={text}")),
                other => layers.sets.push(format!("{other}={text}")),
            }
            name.push(match key {
                "algo" | "env" | "noise" => text,
                "profile" => format!("profile={text}"),
                "seed" => format!("s{text}"),
                other => format!("{}={text}", other.rsplit('.').next().unwrap_or(other)),
            });
        }
        let name: String = name
            .join("-")
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || "-_.=".contains(c) {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        runs.push(RunSpec {
            name,
            layers,
            axes: chosen,
        });
    }
    Ok(runs)
}

/// A sweep, read: where its runs go, where their summaries go, and the runs.
pub struct Sweep {
    pub out_dir: PathBuf,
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
    let sweep: SweepFile =
        toml::from_str(&text).with_context(|| format!("{} is not a sweep file", file.display()))?;
    let mut runs = expand(&sweep.grid, &sweep.set)
        .with_context(|| format!("sweep file {}", file.display()))?;
    let stem = file.file_stem().unwrap_or_default().to_string_lossy();
    let out = sweep
        .out_dir
        .unwrap_or_else(|| PathBuf::from("runs/sweeps").join(stem.as_ref()));
    let dir = config_dir
        .map(Path::to_path_buf)
        .unwrap_or_else(crate::args::default_config_dir);
    for run in &mut runs {
        run.layers.config_dir = Some(dir.clone());
        // The sweep's own files, the noise and profile files live in the config folder.
        let axis_files = std::mem::take(&mut run.layers.configs);
        run.layers.configs = sweep
            .configs
            .iter()
            .chain(&axis_files)
            .map(|c| dir.join(c))
            .collect();
    }
    Ok(Sweep {
        out_dir: out,
        summaries: sweep.summaries.map(|dir| Summaries {
            dir,
            checkpoint: sweep.summary_checkpoint,
        }),
        runs,
    })
}

/// Writes the run's resolved config into its folder; returns the worker's `aeirl` arguments.
fn prepare(run: &RunSpec, dir: &Path) -> Result<Vec<String>> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let config = run
        .layers
        .load()
        .with_context(|| format!("run {}", run.name))?;
    config
        .validate_imitation()
        .with_context(|| format!("run {}", run.name))?;
    let requested = dir.join("requested.toml");
    std::fs::write(&requested, aeirl_core::config::to_toml(&config)?)?;
    let axes: serde_json::Map<String, serde_json::Value> = run
        .axes
        .iter()
        .map(|(k, v)| (k.clone(), serde_json::Value::String(v.clone())))
        .collect();
    std::fs::write(dir.join("run.json"), serde_json::to_string_pretty(&axes)?)?;
    let mut args = vec![
        "train".to_string(),
        "--config".to_string(),
        requested.display().to_string(),
        "--run-dir".to_string(),
        dir.display().to_string(),
    ];
    if let Some(d) = &run.layers.config_dir {
        args.extend(["--config-dir".to_string(), d.display().to_string()]);
    }
    Ok(args)
}

pub fn run(args: &SweepArgs) -> Result<()> {
    crate::link_plugins();
    ensure!(args.jobs >= 1, "--jobs must be at least 1");
    let Sweep {
        out_dir: out,
        summaries,
        runs,
    } = load(&args.config, args.config_dir.as_deref())?;
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
    if args.dry_run {
        for r in &runs {
            println!("{}", r.name);
        }
        println!("{} runs into {}", runs.len(), out.display());
        return Ok(());
    }
    let mut prepared = Vec::with_capacity(runs.len());
    for r in &runs {
        let dir = out.join(&r.name);
        prepared.push((r.name.clone(), dir.clone(), prepare(r, &dir)?));
    }
    match args.emit {
        Some(Emit::Slurm) => emit_slurm(&out, &args.config, &prepared, summaries.as_ref()),
        None => execute(&prepared, args.jobs, summaries.as_ref()),
    }
}

fn is_done(dir: &Path) -> bool {
    dir.join("done").is_file()
}

/// Copies a finished run's summary files (and its `done` marker, and with `checkpoint` its final
/// checkpoint folder) into `to`.
pub fn summarize(run: &Path, to: &Path, checkpoint: bool) -> Result<()> {
    std::fs::create_dir_all(to).with_context(|| format!("cannot create {}", to.display()))?;
    for f in SUMMARY_FILES.iter().chain(&["done"]) {
        if run.join(f).is_file() {
            std::fs::copy(run.join(f), to.join(f))
                .with_context(|| format!("cannot copy {} into {}", f, to.display()))?;
        }
    }
    if checkpoint {
        copy_tree(&run.join("checkpoint"), &to.join("checkpoint"))?;
    }
    Ok(())
}

/// Copies a folder and everything in it.
fn copy_tree(from: &Path, to: &Path) -> Result<()> {
    std::fs::create_dir_all(to).with_context(|| format!("cannot create {}", to.display()))?;
    for entry in
        std::fs::read_dir(from).with_context(|| format!("cannot read {}", from.display()))?
    {
        let path = entry?.path();
        let target = to.join(path.file_name().unwrap_or_default());
        if path.is_dir() {
            copy_tree(&path, &target)?;
        } else {
            std::fs::copy(&path, &target)
                .with_context(|| format!("cannot copy {}", path.display()))?;
        }
    }
    Ok(())
}

/// Runs every unfinished run as a worker process, at most `jobs` at once.
fn execute(
    runs: &[(String, PathBuf, Vec<String>)],
    jobs: usize,
    summaries: Option<&Summaries>,
) -> Result<()> {
    let exe = std::env::current_exe()?;
    let (mut finished, mut failed) = (0usize, Vec::new());
    let summarized = |name: &str| summaries.is_some_and(|s| is_done(&s.dir.join(name)));
    let pending: Vec<_> = runs
        .iter()
        .filter(|(name, dir, _)| !(is_done(dir) || summarized(name)))
        .collect();
    let (todo, skipped) = (pending.len(), runs.len() - pending.len());
    tracing::info!(
        "{} runs: {todo} to run, {skipped} already done, {jobs} at a time",
        runs.len()
    );
    let start = std::time::Instant::now();
    let mut running: Vec<(String, PathBuf, Child)> = Vec::new();
    let mut queue = pending.into_iter();
    loop {
        while running.len() < jobs {
            let Some((name, dir, args)) = queue.next() else {
                break;
            };
            let mut args = args.clone();
            let resume = dir
                .join("checkpoint")
                .join(aeirl_train::checkpoint::STATE_FILE)
                .is_file();
            if resume {
                args.push("--resume".into());
            }
            // A resumed run keeps the log of its earlier part.
            let log = std::fs::OpenOptions::new()
                .create(true)
                .write(true)
                .append(resume)
                .truncate(!resume)
                .open(dir.join("log.txt"))?;
            let child = Command::new(&exe)
                .args(&args)
                .stdout(log.try_clone()?)
                .stderr(log)
                .stdin(Stdio::null())
                .spawn()
                .with_context(|| format!("cannot start run {name}"))?;
            tracing::info!("started {name}");
            running.push((name.clone(), dir.clone(), child));
        }
        if running.is_empty() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
        let mut i = 0;
        while i < running.len() {
            if let Some(status) = running[i].2.try_wait()? {
                let (name, dir, _) = running.swap_remove(i);
                if status.success() {
                    std::fs::write(dir.join("done"), "")?;
                    if let Some(s) = summaries {
                        summarize(&dir, &s.dir.join(&name), s.checkpoint)?;
                    }
                    finished += 1;
                    tracing::info!(
                        "finished {name} ({finished}/{todo}){}; {}",
                        final_return(&dir),
                        time_left(start.elapsed(), finished, todo)
                    );
                } else {
                    tracing::error!("{name} failed; see {}", dir.join("log.txt").display());
                    failed.push(name);
                }
            } else {
                i += 1;
            }
        }
    }
    println!(
        "{} runs: {finished} finished now, {skipped} already done, {} failed",
        runs.len(),
        failed.len()
    );
    if !failed.is_empty() {
        bail!("runs failed: {}", failed.join(", "));
    }
    Ok(())
}

/// `, final return R` from a finished run's last evaluation, or nothing.
fn final_return(dir: &Path) -> String {
    aeirl_train::metrics::evaluations(&dir.join("eval.csv"))
        .ok()
        .and_then(|rows| rows.last().copied())
        .map(|(_, ret)| format!(", final return {ret:.1}"))
        .unwrap_or_default()
}

/// The remaining time at the rate so far (runs finished per wall-clock second, all workers together).
fn time_left(elapsed: std::time::Duration, finished: usize, todo: usize) -> String {
    let left = elapsed.as_secs_f64() / finished.max(1) as f64 * (todo - finished) as f64;
    let minutes = (left / 60.0).round() as u64;
    format!("about {}h{:02}m left", minutes / 60, minutes % 60)
}

/// Quotes a word for bash.
fn quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

fn emit_slurm(
    out: &Path,
    file: &Path,
    runs: &[(String, PathBuf, Vec<String>)],
    summaries: Option<&Summaries>,
) -> Result<()> {
    let exe = std::env::current_exe()?;
    let cwd = std::env::current_dir()?;
    let name = file.file_stem().unwrap_or_default().to_string_lossy();
    let mut s = String::new();
    s.push_str("#!/usr/bin/env bash\n");
    s.push_str(&format!(
        "# Written by `aeirl sweep --config {} --emit slurm`: one array task per run.\n",
        file.display()
    ));
    s.push_str(&format!("#SBATCH --job-name=aeirl-{name}\n"));
    s.push_str(&format!(
        "#SBATCH --array=0-{}\n",
        runs.len().saturating_sub(1)
    ));
    s.push_str("#SBATCH --cpus-per-task=1\n");
    s.push_str(&format!(
        "#SBATCH --output={}/slurm-%A_%a.out\n",
        out.display()
    ));
    s.push_str("set -euo pipefail\n");
    s.push_str(&format!(
        "AEIRL=${{AEIRL:-{}}}\n",
        quote(&exe.display().to_string())
    ));
    s.push_str(&format!("cd {}\n", quote(&cwd.display().to_string())));
    s.push_str("DIRS=(\n");
    for (_, dir, _) in runs {
        s.push_str(&format!("  {}\n", quote(&dir.display().to_string())));
    }
    s.push_str(")\n");
    s.push_str("i=${SLURM_ARRAY_TASK_ID:?set by Slurm: the run index}\n");
    s.push_str("dir=${DIRS[$i]}\n");
    s.push_str("[ -f \"$dir/done\" ] && { echo \"$dir is done\"; exit 0; }\n");
    if let Some(sum) = summaries {
        s.push_str(&format!(
            "summary={}/\"$(basename \"$dir\")\"\n",
            quote(&sum.dir.display().to_string())
        ));
        s.push_str("[ -f \"$summary/done\" ] && { echo \"$summary is done\"; exit 0; }\n");
    }
    // A resumed run appends to the log of its earlier part.
    s.push_str("resume=()\n");
    s.push_str(
        "[ -f \"$dir/checkpoint/trainer.json\" ] && resume=(--resume) || : > \"$dir/log.txt\"\n",
    );
    // Every run's command has the same shape: its resolved config and its folder.
    let config_dir = runs.first().and_then(|(_, _, a)| {
        a.iter()
            .position(|x| x == "--config-dir")
            .map(|p| a[p + 1].clone())
    });
    let mut cmd =
        String::from("\"$AEIRL\" train --config \"$dir/requested.toml\" --run-dir \"$dir\"");
    if let Some(d) = config_dir {
        cmd.push_str(&format!(" --config-dir {}", quote(&d)));
    }
    cmd.push_str(" \"${resume[@]}\" >> \"$dir/log.txt\" 2>&1");
    s.push_str(&format!("{cmd}\n"));
    s.push_str("touch \"$dir/done\"\n");
    if let Some(sum) = summaries {
        s.push_str("mkdir -p \"$summary\"\n");
        s.push_str(&format!(
            "for f in {} done; do [ -f \"$dir/$f\" ] && cp \"$dir/$f\" \"$summary/\"; done\n",
            SUMMARY_FILES.join(" ")
        ));
        if sum.checkpoint {
            s.push_str("cp -r \"$dir/checkpoint\" \"$summary/\"\n");
        }
    }
    let path = out.join(format!("{name}.slurm"));
    std::fs::write(&path, s)?;
    println!(
        "{} runs; wrote {} (submit with `sbatch {}`)",
        runs.len(),
        path.display(),
        path.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_left_is_the_rate_so_far_times_the_runs_left() {
        let ten_minutes = std::time::Duration::from_secs(600);
        assert_eq!(time_left(ten_minutes, 2, 6), "about 0h20m left");
        assert_eq!(time_left(ten_minutes, 1, 10), "about 1h30m left");
        assert_eq!(time_left(ten_minutes, 6, 6), "about 0h00m left");
    }

    #[test]
    fn grids_expand_in_order_with_nested_keys() {
        let grid: toml::Table = toml::from_str(
            r#"
            algo = ["aeirl", "gail"]
            noise = ["clean", "paper"]
            seed = [0, 1]
            [train]
            total_steps = [1000, 2000]
            "#,
        )
        .unwrap();
        let shared: toml::Table = toml::from_str("[optimizer]\nmax_kl = 0.02\n").unwrap();
        let runs = expand(&grid, &shared).unwrap();
        assert_eq!(runs.len(), 16);
        assert_eq!(runs[0].name, "aeirl-clean-s0-total_steps=1000");
        assert_eq!(runs[1].name, "aeirl-clean-s0-total_steps=2000");
        assert_eq!(runs[15].name, "gail-paper-s1-total_steps=2000");
        let r = &runs[15];
        assert_eq!(r.layers.algo.as_deref(), Some("gail"));
        assert_eq!(r.layers.configs, vec![PathBuf::from("noise/paper.toml")]);
        assert_eq!(
            r.layers.sets,
            vec!["optimizer.max_kl=0.02", "seed=1", "train.total_steps=2000"]
        );
        assert!(runs[0].layers.configs.is_empty(), "clean adds no layer");
        let names: std::collections::BTreeSet<_> = runs.iter().map(|r| &r.name).collect();
        assert_eq!(names.len(), 16, "names are unique");
    }

    #[test]
    fn profiles_and_sweep_configs_layer_from_the_config_folder() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("s.toml");
        std::fs::write(
            &file,
            concat!(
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
            sweep.runs[1].layers.configs,
            ["budget", "noise/paper", "profile/authors"]
                .map(|f| configs.join(format!("{}.toml", f.replace("budget", "profile/budget"))))
        );
        assert_eq!(
            sweep.runs[0].layers.configs.len(),
            2,
            "`none` adds no layer"
        );
    }

    #[test]
    fn bad_grids_are_refused() {
        let bad: toml::Table = toml::from_str("seed = 3").unwrap();
        assert!(
            expand(&bad, &toml::Table::new())
                .unwrap_err()
                .to_string()
                .contains("list")
        );
        let empty: toml::Table = toml::from_str("seed = []").unwrap();
        assert!(
            expand(&empty, &toml::Table::new())
                .unwrap_err()
                .to_string()
                .contains("no values")
        );
        assert!(expand(&toml::Table::new(), &toml::Table::new()).is_err());
    }

    #[test]
    fn quoting_survives_bash() {
        assert_eq!(quote("a b"), "'a b'");
        assert_eq!(quote("it's"), r"'it'\''s'");
    }
}
