//! Reading run folders: each finished run's final return, its curve, the budget they share.

use super::tables::mean_std;
use crate::provenance::{self, RunRecord, SeedRole};
use anyhow::{Context, Result, bail};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// What the training curves are drawn against.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum XAxis {
    #[default]
    EnvSteps,
    CountedSteps,
}

impl XAxis {
    /// The `eval.csv` column.
    pub fn column(self) -> &'static str {
        match self {
            XAxis::EnvSteps => "env_steps",
            XAxis::CountedSteps => "counted_steps",
        }
    }

    pub fn label(self) -> &'static str {
        match self {
            XAxis::EnvSteps => "env steps",
            XAxis::CountedSteps => "counted timesteps (the authors' counter)",
        }
    }
}

/// Which of a run's evaluations its table entry is (`--final`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum FinalMeasure {
    /// The last evaluation: the paper's measure, and the default.
    #[default]
    Last,
    /// The best evaluation: an optimistic measure (the maximum of noisy estimates).
    Best,
    /// The mean of the last K evaluations (of all of them, for a run that has fewer).
    MeanOfLast(usize),
}

impl FinalMeasure {
    /// The measure of a curve of (x, mean evaluation return); `curve` is not empty.
    pub fn of(self, curve: &[(u64, f64)]) -> f64 {
        match self {
            FinalMeasure::Last => curve.last().expect("not empty").1,
            FinalMeasure::Best => curve.iter().map(|&(_, r)| r).fold(f64::NAN, f64::max),
            FinalMeasure::MeanOfLast(k) => {
                let tail = &curve[curve.len().saturating_sub(k)..];
                tail.iter().map(|&(_, r)| r).sum::<f64>() / tail.len() as f64
            }
        }
    }

    /// What the tables hold, as the start of their caption; `episodes` says how each evaluation
    /// was averaged.
    pub fn caption(self, episodes: &str) -> String {
        match self {
            FinalMeasure::Last => format!("Final ground-truth return (policy mode, {episodes})"),
            FinalMeasure::Best => format!(
                "Best ground-truth return (policy mode, {episodes}; each run's best evaluation, not its last: an optimistic measure)"
            ),
            FinalMeasure::MeanOfLast(k) => format!(
                "Ground-truth return (policy mode, {episodes}) averaged over each run's last {k} evaluations"
            ),
        }
    }
}

impl std::str::FromStr for FinalMeasure {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || {
            format!(
                "`{s}` is not last, best or last-K (the mean of the last K evaluations, e.g. last-5)"
            )
        };
        match s.trim() {
            "last" => Ok(FinalMeasure::Last),
            "best" => Ok(FinalMeasure::Best),
            other => match other.strip_prefix("last-").map(str::parse::<usize>) {
                Some(Ok(k)) if k >= 1 => Ok(FinalMeasure::MeanOfLast(k)),
                _ => Err(bad()),
            },
        }
    }
}

/// One finished run.
#[derive(Clone, Debug, PartialEq)]
pub struct RunResult {
    /// The run's folder (its `metrics.csv` is read for `--metric`).
    pub dir: PathBuf,
    pub algo: String,
    /// The task's file stem (`hopper`).
    pub task: String,
    pub noisy: bool,
    pub seed: u64,
    /// Its table entry: the return of its last evaluation, or what `--final` chose.
    pub final_return: f64,
    /// The first evaluation's return: at env step 0, after any BC warm start, before any policy
    /// update (how much of a score the warm start explains).
    pub initial_return: f64,
    /// (x, mean evaluation return) of every evaluation, x as the report's [`XAxis`] says.
    pub curve: Vec<(u64, f64)>,
    /// The env steps and (for runs that recorded them) the authors' counted timesteps of the last
    /// evaluation.
    pub env_steps: u64,
    pub counted_steps: Option<u64>,
    /// Episodes per evaluation (`train.eval_episodes` of the run's config), if known.
    pub eval_episodes: Option<usize>,
    /// The training clock at each evaluation (seconds, evaluation time excluded; aligned with
    /// `curve`), for runs whose `metrics.csv` records `wall_seconds`.
    pub seconds: Option<Vec<f64>>,
    /// What its seed is for (`run.json`), None for runs from before seed roles.
    pub seed_role: Option<SeedRole>,
    /// The behaviour version that made it (`run.json`), None for runs from before versions.
    pub behaviour: Option<u32>,
    /// The method part of its resolved config ([`provenance::identity`]), for runs with a
    /// `config.toml`.
    pub identity: Option<toml::Table>,
    /// The demonstrations it read (`imitation.dataset` of its `config.toml`), if known: the
    /// report's expert reference is that dataset's policy.
    pub dataset: Option<String>,
}

/// How [`collect`] reads run folders.
#[derive(Clone, Copy, Debug, Default)]
pub struct Reading {
    /// What the curves are drawn against.
    pub x: XAxis,
    /// Which evaluation is each run's table entry.
    pub measure: FinalMeasure,
    /// Keep runs whose table entry is NaN or infinite.
    pub allow_nan: bool,
    /// Keep runs that ended short of their budget.
    pub allow_short: bool,
    /// Read each run as it stood at this many env steps: its evaluations after it dropped (so a
    /// longer run compares with shorter ones at their budget), a run whose evaluations end before
    /// it left out. Runs that step no environment (BC) are as they are.
    pub at: Option<u64>,
}

/// Reads every run folder under `dir` that has a `run.json` and an `eval.csv` (or `dir` itself, if it
/// is a run folder: so a shell glob can pick some runs of a sweep), its curve against `reading.x`, its
/// table entry as `reading.measure` says. A run that has not finished (a checkpoint and no `done`
/// marker), or whose last evaluation is short of its config's budget (a truncated copy), is left out
/// with a warning; the latter is kept with `reading.allow_short`.
pub fn collect(dir: &Path, reading: &Reading) -> Result<Vec<RunResult>> {
    let Reading {
        x,
        measure,
        allow_nan,
        allow_short,
        at,
    } = *reading;
    let mut out = Vec::new();
    let mut paths: Vec<PathBuf> = if dir.join("run.json").is_file() {
        vec![dir.to_path_buf()]
    } else {
        let entries =
            std::fs::read_dir(dir).with_context(|| format!("cannot read {}", dir.display()))?;
        entries.filter_map(|e| e.ok().map(|e| e.path())).collect()
    };
    paths.sort();
    for run in paths {
        let (meta, evals) = (run.join("run.json"), run.join("eval.csv"));
        let looks_like_a_run =
            meta.is_file() || evals.is_file() || run.join("config.toml").is_file();
        if !looks_like_a_run {
            continue;
        }
        if !meta.is_file() || !evals.is_file() {
            let missing = if meta.is_file() {
                "eval.csv"
            } else {
                "run.json"
            };
            tracing::warn!("{}: no {missing}; left out", run.display());
            continue;
        }
        let record = RunRecord::read(&run)?;
        let axes = &record.axes;
        let get = |k: &str| {
            axes.get(k)
                .cloned()
                .with_context(|| format!("{} has no `{k}`", meta.display()))
        };
        // A run that has just started has an empty eval.csv; one that has not finished is left out.
        let by_env_steps = match aeirl_train::metrics::evaluations(&evals) {
            Ok(c) if !c.is_empty() => c,
            Ok(_) => {
                tracing::warn!("{}: no evaluation yet; left out", evals.display());
                continue;
            }
            Err(e) => {
                tracing::warn!("{}: unreadable ({e:#}); left out", evals.display());
                continue;
            }
        };
        // Runs from before step accounting have no counted_steps column.
        let mut counted: Option<Vec<u64>> =
            aeirl_train::metrics::read_columns(&evals, &[XAxis::CountedSteps.column()])
                .ok()
                .map(|rows| rows.into_iter().map(|r| r[0] as u64).collect());
        let mut by_env_steps = by_env_steps;
        if let Some(at) = at {
            let last = by_env_steps.last().expect("not empty").0;
            if last > 0 && last < at {
                tracing::warn!(
                    "{}: its evaluations end at {last} env steps, before --at {at}; left out",
                    run.display()
                );
                continue;
            }
            let keep = by_env_steps.iter().take_while(|(s, _)| *s <= at).count();
            by_env_steps.truncate(keep);
            if let Some(c) = counted.as_mut() {
                c.truncate(keep);
            }
            if by_env_steps.is_empty() {
                tracing::warn!(
                    "{}: no evaluation at or before --at {at} env steps; left out",
                    run.display()
                );
                continue;
            }
        }
        let curve = match (x, &counted) {
            (XAxis::EnvSteps, _) => by_env_steps.clone(),
            (XAxis::CountedSteps, Some(c)) if c.len() == by_env_steps.len() => c
                .iter()
                .zip(&by_env_steps)
                .map(|(&c, &(_, ret))| (c, ret))
                .collect(),
            (XAxis::CountedSteps, _) => bail!(
                "{} has no counted_steps column (a run from before step accounting): draw its curves with --x env-steps",
                evals.display()
            ),
        };
        if !run.join("done").is_file() && run.join("checkpoint").exists() {
            tracing::warn!(
                "{}: not finished (no `done` marker); left out",
                run.display()
            );
            continue;
        }
        let config = run.join("config.toml");
        let mut dataset = None;
        let identity = match config.is_file() {
            true => {
                let resolved = provenance::resolved_config(&config)?;
                if let Some(short) = short_of_budget(&resolved, &evals)? {
                    if !allow_short {
                        tracing::warn!(
                            "{}: {short}; left out (--allow-short keeps it)",
                            run.display()
                        );
                        continue;
                    }
                    tracing::warn!("{}: {short}; kept (--allow-short)", run.display());
                }
                dataset = resolved
                    .get("imitation")
                    .and_then(|i| i.get("dataset"))
                    .and_then(|d| d.as_str())
                    .map(str::to_owned);
                Some(provenance::identity(&resolved))
            }
            false => None,
        };
        // A run whose last evaluation diverged is refused whichever measure the table takes.
        let final_return = measure.of(&curve);
        for (what, value) in [
            ("final evaluation return", FinalMeasure::Last.of(&curve)),
            ("table entry", final_return),
        ] {
            if !value.is_finite() && !allow_nan {
                bail!(
                    "{}: the {what} is {value} (a diverged run?); pass --allow-nan to report it as it is",
                    evals.display()
                );
            }
        }
        let eval_episodes = eval_episodes(&run);
        let seconds = training_seconds(&run, &by_env_steps);
        let initial_return = curve[0].1;
        let env_steps = by_env_steps.last().expect("not empty").0;
        let counted_steps = counted.and_then(|c| c.last().copied());
        let seed = get("seed")?;
        // Axes other than the algorithm, task, noise and seed (an ablation's `optimizer.gamma`, say)
        // make rows of their own.
        let mut algo = get("algo")?;
        for (k, v) in axes {
            if !["algo", "env", "noise", "seed"].contains(&k.as_str()) {
                algo.push_str(&format!(" {k}={v}"));
            }
        }
        out.push(RunResult {
            dir: run.clone(),
            algo,
            task: get("env")?,
            noisy: axes.get("noise").is_some_and(|n| n != "clean"),
            seed: seed
                .parse()
                .with_context(|| format!("{}: seed `{seed}` is not an integer", meta.display()))?,
            final_return,
            initial_return,
            curve,
            env_steps,
            counted_steps,
            eval_episodes,
            seconds,
            seed_role: record.seed_role,
            behaviour: record.behaviour,
            identity,
            dataset,
        });
    }
    Ok(out)
}

/// Why a run's last evaluation is short of the budget its config sets (`train.total_steps` in
/// `train.unit`s; BC's `imitation.bc.iterations`), or None if it is not.
fn short_of_budget(config: &toml::Table, evals: &Path) -> Result<Option<String>> {
    let get = |path: &[&str]| -> Option<&toml::Value> {
        let mut v = config.get(path[0])?;
        for p in &path[1..] {
            v = v.get(p)?;
        }
        Some(v)
    };
    let bc = get(&["imitation", "mode"]).and_then(|m| m.as_str()) == Some("bc");
    let (column, wanted) = if bc {
        ("iteration", get(&["imitation", "bc", "iterations"]))
    } else {
        let unit = get(&["train", "unit"]).and_then(|u| u.as_str());
        let column = match unit {
            Some("counted_steps") => "counted_steps",
            _ => "env_steps",
        };
        (column, get(&["train", "total_steps"]))
    };
    let Some(wanted) = wanted.and_then(|w| w.as_integer()) else {
        return Ok(None);
    };
    let Ok(rows) = aeirl_train::metrics::read_columns(evals, &[column]) else {
        return Ok(None);
    };
    let reached = rows.last().map_or(0.0, |r| r[0]);
    Ok((reached < wanted as f64).then(|| {
        format!(
            "its last evaluation is at {reached} {column}, short of its budget of {wanted} (a run cut short, or a truncated copy)"
        )
    }))
}

/// The training clock at each of `evals`' env steps: the `wall_seconds` of the last `metrics.csv`
/// row at or before it (0 before the first row), or None for a run that records no clock.
fn training_seconds(run: &Path, evals: &[(u64, f64)]) -> Option<Vec<f64>> {
    let clock = aeirl_train::metrics::read_columns(
        &run.join("metrics.csv"),
        &["env_steps", "wall_seconds"],
    )
    .ok()?;
    if clock.is_empty() {
        return None;
    }
    Some(
        evals
            .iter()
            .map(|&(steps, _)| {
                clock
                    .iter()
                    .filter(|row| row[0] <= steps as f64)
                    .map(|row| row[1])
                    .fold(0.0, f64::max)
            })
            .collect(),
    )
}

/// The episodes per evaluation a run's config says (`train.eval_episodes`), if it has a config.
fn eval_episodes(run: &Path) -> Option<usize> {
    let text = std::fs::read_to_string(run.join("config.toml")).ok()?;
    let table: toml::Table = toml::from_str(&text).ok()?;
    let n = table.get("train")?.get("eval_episodes")?.as_integer()?;
    usize::try_from(n).ok()
}

/// How the runs' evaluations were averaged, for the report's text: "10 episodes", or the range.
pub fn episodes_text(runs: &[RunResult]) -> String {
    let counts: std::collections::BTreeSet<usize> =
        runs.iter().filter_map(|r| r.eval_episodes).collect();
    match (counts.first(), counts.last()) {
        (Some(a), Some(b)) if a == b => format!("{a} episodes"),
        (Some(a), Some(b)) => format!("{a} to {b} episodes"),
        _ => "episodes as each run's config set".to_string(),
    }
}

/// Training curves: per (setting, algo, task) and env step, mean and std over the seeds that
/// evaluated at that step, as CSV rows.
pub fn curve_rows(runs: &[RunResult]) -> Vec<String> {
    let mut at: BTreeMap<(bool, String, String, u64), Vec<f64>> = BTreeMap::new();
    for r in runs {
        for &(steps, ret) in &r.curve {
            at.entry((r.noisy, r.algo.clone(), r.task.clone(), steps))
                .or_default()
                .push(ret);
        }
    }
    at.into_iter()
        .map(|((noisy, a, t, steps), v)| {
            let (m, sd) = mean_std(&v);
            let setting = if noisy { "noisy" } else { "clean" };
            format!("{setting},{a},{t},{steps},{m},{sd},{}", v.len())
        })
        .collect()
}

/// One panel per task, one series per algorithm: mean and std over seeds at each evaluation step.
pub fn curve_panels(runs: &[RunResult], noisy: bool) -> Vec<(String, Vec<crate::plot::Series>)> {
    let mut at: BTreeMap<String, BTreeMap<String, BTreeMap<u64, Vec<f64>>>> = BTreeMap::new();
    for r in runs.iter().filter(|r| r.noisy == noisy) {
        let per = at
            .entry(r.task.clone())
            .or_default()
            .entry(r.algo.clone())
            .or_default();
        for &(steps, ret) in &r.curve {
            per.entry(steps).or_default().push(ret);
        }
    }
    at.into_iter()
        .map(|(task, algos)| {
            let series = algos
                .into_iter()
                .map(|(label, steps)| crate::plot::Series {
                    label,
                    points: crate::plot::std_band(steps.into_iter().map(|(s, v)| {
                        let (m, sd) = mean_std(&v);
                        (s as f64, m, sd)
                    })),
                })
                .collect();
            (task, series)
        })
        .collect()
}

/// The budget the runs ended at, in both units: env steps and the authors' counted timesteps. Runs
/// that step no environment (BC) are left out.
pub fn budget(runs: &[RunResult]) -> String {
    let stepped: Vec<&RunResult> = runs.iter().filter(|r| r.env_steps > 0).collect();
    if stepped.is_empty() {
        return String::new();
    }
    let (lo, hi) = stepped.iter().fold((u64::MAX, 0), |(lo, hi), r| {
        (lo.min(r.env_steps), hi.max(r.env_steps))
    });
    let steps = if lo == hi {
        format!("{lo}")
    } else {
        format!("{lo} to {hi}")
    };
    let counted: Vec<f64> = stepped
        .iter()
        .filter_map(|r| r.counted_steps.map(|c| c as f64))
        .collect();
    let counted = if counted.is_empty() {
        String::new()
    } else {
        let (m, _) = mean_std(&counted);
        format!(
            "; the authors' counter (the lengths of the episodes that end in each iteration's last rollout) gives {m:.0} timesteps on average over the {} runs that record it",
            counted.len()
        )
    };
    format!("Budget: the runs end at {steps} env steps{counted}.\n\n")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A report folder `dir/r` holding one run of `algo` on Hopper, seed 0; returns the run's folder.
    fn one_run(dir: &Path, algo: &str) -> PathBuf {
        let d = dir.join("r");
        std::fs::create_dir_all(&d).unwrap();
        let meta = format!(r#"{{"algo": "{algo}", "env": "hopper", "seed": "0"}}"#);
        std::fs::write(d.join("run.json"), meta).unwrap();
        d
    }

    #[test]
    fn runs_are_read_from_their_folders() {
        let dir = tempfile::tempdir().unwrap();
        let write = |name: &str, json: &str, evals: &str| {
            let d = dir.path().join(name);
            std::fs::create_dir_all(&d).unwrap();
            std::fs::write(d.join("run.json"), json).unwrap();
            std::fs::write(d.join("eval.csv"), evals).unwrap();
        };
        let header = "env_steps,eval/return_mean,eval/return_std,iteration\n";
        write(
            "a",
            r#"{"algo": "gail", "env": "hopper", "noise": "paper", "seed": "3"}"#,
            &format!("{header}0,10,1,0\n1000,250.5,2,3\n"),
        );
        write(
            "b",
            r#"{"algo": "bc", "env": "hopper", "seed": "0"}"#,
            &format!("{header}0,7,1,0\n"),
        );
        write(
            "empty",
            r#"{"algo": "bc", "env": "hopper", "seed": "1"}"#,
            header,
        );
        std::fs::create_dir_all(dir.path().join("not-a-run")).unwrap();
        write(
            "c",
            r#"{"algo": "gail", "env": "hopper", "noise": "clean", "optimizer.gamma": "0.9999", "seed": "0"}"#,
            &format!("{header}0,5,1,0\n"),
        );
        let mut runs = collect(dir.path(), &Reading::default()).unwrap();
        // A run folder given itself is read alone.
        let alone = collect(&dir.path().join("a"), &Reading::default()).unwrap();
        assert_eq!(alone, vec![runs[0].clone()]);
        // An ablation axis names its own row.
        let ablation = runs.pop().unwrap();
        assert_eq!(ablation.algo, "gail optimizer.gamma=0.9999");
        assert!(!ablation.noisy);
        assert_eq!(
            runs,
            vec![
                RunResult {
                    dir: dir.path().join("a"),
                    algo: "gail".into(),
                    task: "hopper".into(),
                    noisy: true,
                    seed: 3,
                    final_return: 250.5,
                    initial_return: 10.0,
                    curve: vec![(0, 10.0), (1000, 250.5)],
                    env_steps: 1000,
                    counted_steps: None,
                    eval_episodes: None,
                    seconds: None,
                    seed_role: None,
                    behaviour: None,
                    identity: None,
                    dataset: None,
                },
                RunResult {
                    dir: dir.path().join("b"),
                    algo: "bc".into(),
                    task: "hopper".into(),
                    noisy: false,
                    seed: 0,
                    final_return: 7.0,
                    initial_return: 7.0,
                    curve: vec![(0, 7.0)],
                    env_steps: 0,
                    counted_steps: None,
                    eval_episodes: None,
                    seconds: None,
                    seed_role: None,
                    behaviour: None,
                    identity: None,
                    dataset: None,
                },
            ]
        );
        let mut two = runs.clone();
        two[1] = RunResult {
            algo: "gail".into(),
            noisy: true,
            seed: 4,
            curve: vec![(0, 20.0)],
            ..two[1].clone()
        };
        assert_eq!(
            curve_rows(&two),
            vec![
                "noisy,gail,hopper,0,15,5,2",
                "noisy,gail,hopper,1000,250.5,0,1"
            ]
        );
        // These runs predate step accounting: no counted-steps curves, said plainly.
        let counted = Reading {
            x: XAxis::CountedSteps,
            ..Reading::default()
        };
        let err = collect(dir.path(), &counted).unwrap_err();
        assert!(err.to_string().contains("--x env-steps"), "{err}");
    }
    #[test]
    fn the_table_entry_is_the_last_the_best_or_the_mean_of_the_last_k_evaluations() {
        let parse = |s: &str| s.parse::<FinalMeasure>();
        assert_eq!(parse("last"), Ok(FinalMeasure::Last));
        assert_eq!(parse("best"), Ok(FinalMeasure::Best));
        assert_eq!(parse("last-5"), Ok(FinalMeasure::MeanOfLast(5)));
        for bad in ["last-0", "last-", "last-x", "first", "mean"] {
            let err = parse(bad).unwrap_err();
            assert!(err.contains(bad) && err.contains("last-K"), "{err}");
        }
        let curve = [(0, 10.0), (1, 40.0), (2, 30.0), (3, 20.0)];
        assert_eq!(FinalMeasure::Last.of(&curve), 20.0);
        assert_eq!(FinalMeasure::Best.of(&curve), 40.0);
        assert_eq!(FinalMeasure::MeanOfLast(2).of(&curve), 25.0);
        // A run with fewer evaluations than K: the mean of all of them.
        assert_eq!(FinalMeasure::MeanOfLast(9).of(&curve), 25.0);
        // The tables say which measure they hold.
        for (m, says) in [
            (FinalMeasure::Last, "Final"),
            (FinalMeasure::Best, "best evaluation"),
            (FinalMeasure::MeanOfLast(5), "last 5 evaluations"),
        ] {
            let caption = m.caption("10 episodes");
            assert!(
                caption.contains(says) && caption.contains("10 episodes"),
                "{caption}"
            );
        }

        let dir = tempfile::tempdir().unwrap();
        let d = one_run(dir.path(), "gail");
        let header = "env_steps,eval/return_mean,eval/return_std,iteration\n";
        let evals = |rows: &str| std::fs::write(d.join("eval.csv"), format!("{header}{rows}"));
        evals("0,10,1,0\n1000,40,1,1\n2000,20,1,2\n").unwrap();
        let entry = |m| {
            collect(
                dir.path(),
                &Reading {
                    measure: m,
                    ..Reading::default()
                },
            )
            .map(|r| r[0].final_return)
        };
        assert_eq!(entry(FinalMeasure::Best).unwrap(), 40.0);
        assert_eq!(entry(FinalMeasure::MeanOfLast(2)).unwrap(), 30.0);
        // A run whose last evaluation diverged is refused under every measure, and one whose
        // table entry is not finite too.
        evals("0,10,1,0\n1000,40,1,1\n2000,NaN,1,2\n").unwrap();
        let err = entry(FinalMeasure::Best).unwrap_err().to_string();
        assert!(err.contains("final evaluation return is NaN"), "{err}");
        evals("0,10,1,0\n1000,NaN,1,1\n2000,20,1,2\n").unwrap();
        let err = entry(FinalMeasure::MeanOfLast(2)).unwrap_err().to_string();
        assert!(err.contains("table entry is NaN"), "{err}");
        assert_eq!(entry(FinalMeasure::Best).unwrap(), 20.0);
    }

    #[test]
    fn runs_short_of_their_budget_are_left_out_unless_asked_for() {
        let dir = tempfile::tempdir().unwrap();
        let d = one_run(dir.path(), "gail");
        let header = "env_steps,eval/return_mean,eval/return_std,iteration\n";
        std::fs::write(
            d.join("eval.csv"),
            format!("{header}0,10,1,0\n1000,40,1,1\n"),
        )
        .unwrap();
        let budget = |total: u64| {
            std::fs::write(
                d.join("config.toml"),
                format!("seed = 0\n[train]\ntotal_steps = {total}\n"),
            )
            .unwrap()
        };
        // A truncated copy: its config asks for 2000 env steps, its evaluations stop at 1000.
        budget(2000);
        assert!(collect(dir.path(), &Reading::default()).unwrap().is_empty());
        let kept = collect(
            dir.path(),
            &Reading {
                allow_short: true,
                ..Reading::default()
            },
        )
        .unwrap();
        assert_eq!(kept.len(), 1);
        // One that reached its budget, with its config's method part read.
        budget(1000);
        let runs = collect(dir.path(), &Reading::default()).unwrap();
        assert_eq!(runs.len(), 1);
        let identity = runs[0].identity.as_ref().expect("a config.toml");
        assert!(identity.get("seed").is_none() && identity.get("train").is_some());
        // BC's budget is its iterations.
        std::fs::write(
            d.join("config.toml"),
            "[imitation]\nmode = \"bc\"\n[imitation.bc]\niterations = 5\n",
        )
        .unwrap();
        assert!(collect(dir.path(), &Reading::default()).unwrap().is_empty());
        std::fs::write(d.join("eval.csv"), format!("{header}0,10,1,0\n0,40,1,5\n")).unwrap();
        assert_eq!(collect(dir.path(), &Reading::default()).unwrap().len(), 1);
    }

    #[test]
    fn at_reads_each_run_as_it_stood_then_and_leaves_out_runs_that_end_before() {
        let dir = tempfile::tempdir().unwrap();
        let d = one_run(dir.path(), "aeirl");
        let header = "env_steps,eval/return_mean,eval/return_std,iteration\n";
        std::fs::write(
            d.join("eval.csv"),
            format!("{header}0,10,1,0\n1000,40,1,1\n2000,20,1,2\n3000,90,1,3\n"),
        )
        .unwrap();
        let at = |steps: u64| {
            collect(
                dir.path(),
                &Reading {
                    at: Some(steps),
                    ..Reading::default()
                },
            )
            .unwrap()
        };
        // At 2500 env steps: the evaluation at 2000 is its entry; its curve stops there.
        let runs = at(2500);
        assert_eq!(runs.len(), 1);
        assert_eq!(
            (runs[0].final_return, runs[0].env_steps, runs[0].curve.len()),
            (20.0, 2000, 3)
        );
        assert_eq!(
            at(3000)[0].final_return,
            90.0,
            "an evaluation at the point counts"
        );
        // A run whose evaluations end before the point is not a run at it.
        assert!(at(5000).is_empty());
        assert_eq!(
            collect(dir.path(), &Reading::default()).unwrap()[0].final_return,
            90.0
        );
    }

    #[test]
    fn curves_follow_either_step_count() {
        let dir = tempfile::tempdir().unwrap();
        let d = one_run(dir.path(), "aeirl");
        std::fs::write(
            d.join("eval.csv"),
            "counted_steps,env_steps,eval/return_mean,eval/return_std,iteration\n0,0,5,1,0\n1000,3072,50,2,1\n",
        )
        .unwrap();
        // The training clock: the last metrics row at or before each evaluation.
        std::fs::write(
            d.join("metrics.csv"),
            "env_steps,loss,wall_seconds\n1024,0.5,1.5\n2048,0.4,\n3072,0.3,4\n4096,0.2,5\n",
        )
        .unwrap();
        let by_env = collect(dir.path(), &Reading::default()).unwrap();
        assert_eq!(by_env[0].seconds, Some(vec![0.0, 4.0]));
        let counted = Reading {
            x: XAxis::CountedSteps,
            ..Reading::default()
        };
        let by_counted = collect(dir.path(), &counted).unwrap();
        assert_eq!(by_env[0].curve, vec![(0, 5.0), (3072, 50.0)]);
        assert_eq!(by_counted[0].curve, vec![(0, 5.0), (1000, 50.0)]);
        assert_eq!(
            (by_env[0].env_steps, by_env[0].counted_steps),
            (3072, Some(1000))
        );
        let line = budget(&by_env);
        assert!(
            line.contains("3072 env steps") && line.contains("1000 timesteps"),
            "{line}"
        );
        // A BC run steps no environment: it does not widen the budget to "0 to ...".
        let mut with_bc = by_env.clone();
        with_bc.push(RunResult {
            env_steps: 0,
            counted_steps: None,
            ..by_env[0].clone()
        });
        assert_eq!(budget(&with_bc), line);
    }
}
