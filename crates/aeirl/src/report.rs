//! `aeirl report RUNS_DIR...`: the paper's tables from run folders (or their committed summaries): the
//! final ground-truth return of each run (its last evaluation: policy mode, 10 episodes), mean ± std over
//! seeds per algorithm and task, clean and noisy, with Random and Expert reference rows and the scaled
//! score (R - R_random) / (R_expert - R_random) averaged over tasks.
//!
//! A run folder is read from its `run.json` (the sweep's axis values: `algo`, `env`, `noise`, `seed`;
//! any other axis, such as an ablation's `optimizer.gamma`, is added to the row's name) and its
//! `eval.csv`. References: the random policy's return over 10 episodes (seeds 0..9) and the
//! mean episode return of the task's demonstrations (`imitation.dataset`).
//!
//! Besides `tables.md`, `tables.csv`, `curves.csv` and `curves-{clean,noisy}.png`, it writes
//! `README.md`: the scaled scores next to the paper's over the same tasks (`--paper`, the paper's
//! Tables 1 and 2 as CSV), the tables, the curves, every figure and summary table under
//! `<out>/analysis/` (from `aeirl analyze`), and `<out>/discussion.md`, the hand-written part.

use anyhow::{Context, Result, bail};
use clap::Args;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct ReportArgs {
    /// Folders of run folders (sweeps' `out_dir`s or their `summaries`).
    #[arg(required = true)]
    pub runs: Vec<PathBuf>,
    /// Where the tables go (default: the first RUNS_DIR/report).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The paper's results as CSV (setting,algorithm,task,mean,std; algorithms `Random` and `Expert`
    /// give its reference rows), for the scaled-score comparison.
    #[arg(long)]
    pub paper: Option<PathBuf>,
    /// The x-axis of the training curves: real env steps, or the authors' counted timesteps (the
    /// lengths of the episodes that end in each iteration's last rollout, about a third).
    #[arg(long, value_enum, default_value = "env-steps")]
    pub x: XAxis,
}

/// What the training curves are drawn against.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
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

/// One finished run.
#[derive(Clone, Debug, PartialEq)]
pub struct RunResult {
    pub algo: String,
    /// The task's file stem (`hopper`).
    pub task: String,
    pub noisy: bool,
    pub seed: u64,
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
}

/// Reads every run folder under `dir` that has a `run.json` and an `eval.csv`, its curve against `x`.
pub fn collect(dir: &Path, x: XAxis) -> Result<Vec<RunResult>> {
    let mut out = Vec::new();
    let entries =
        std::fs::read_dir(dir).with_context(|| format!("cannot read {}", dir.display()))?;
    let mut paths: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
    paths.sort();
    for run in paths {
        let (meta, evals) = (run.join("run.json"), run.join("eval.csv"));
        if !meta.is_file() || !evals.is_file() {
            continue;
        }
        let axes: BTreeMap<String, String> = serde_json::from_str(&std::fs::read_to_string(&meta)?)
            .with_context(|| format!("{} is malformed", meta.display()))?;
        let get = |k: &str| {
            axes.get(k)
                .cloned()
                .with_context(|| format!("{} has no `{k}`", meta.display()))
        };
        // A run that has just started has an empty eval.csv; one that has not finished is left out.
        let by_env_steps = match aeirl_train::metrics::evaluations(&evals) {
            Ok(c) if !c.is_empty() => c,
            _ => continue,
        };
        // Runs from before step accounting have no counted_steps column.
        let counted: Option<Vec<u64>> =
            aeirl_train::metrics::read_columns(&evals, &[XAxis::CountedSteps.column()])
                .ok()
                .map(|rows| rows.into_iter().map(|r| r[0] as u64).collect());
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
        let final_return = curve.last().expect("not empty").1;
        let initial_return = curve[0].1;
        let env_steps = by_env_steps.last().expect("not empty").0;
        let counted_steps = counted.and_then(|c| c.last().copied());
        let seed = get("seed")?;
        // Axes other than the algorithm, task, noise and seed (an ablation's `optimizer.gamma`, say)
        // make rows of their own.
        let mut algo = get("algo")?;
        for (k, v) in &axes {
            if !["algo", "env", "noise", "seed"].contains(&k.as_str()) {
                algo.push_str(&format!(" {k}={v}"));
            }
        }
        out.push(RunResult {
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
        });
    }
    Ok(out)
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
                    points: steps
                        .into_iter()
                        .map(|(s, v)| {
                            let (m, sd) = mean_std(&v);
                            (s as f64, m, sd)
                        })
                        .collect(),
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

/// Mean and (population) standard deviation.
pub fn mean_std(v: &[f64]) -> (f64, f64) {
    aeirl_core::dataset::mean_std(v)
}

/// The paper's scaled score of a return.
pub fn scaled(ret: f64, random: f64, expert: f64) -> f64 {
    (ret - random) / (expert - random)
}

/// Reference returns of a task.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reference {
    pub random: f64,
    pub expert: f64,
}

/// A table's cells: (algo, task) -> the final returns over seeds.
pub type Cells = BTreeMap<(String, String), Vec<f64>>;

pub fn cells(runs: &[RunResult], noisy: bool) -> Cells {
    cells_of(runs, noisy, |r| r.final_return)
}

/// The cells of the first evaluations (env step 0).
pub fn start_cells(runs: &[RunResult], noisy: bool) -> Cells {
    cells_of(runs, noisy, |r| r.initial_return)
}

fn cells_of(runs: &[RunResult], noisy: bool, value: impl Fn(&RunResult) -> f64) -> Cells {
    let mut c = Cells::new();
    for r in runs.iter().filter(|r| r.noisy == noisy) {
        c.entry((r.algo.clone(), r.task.clone()))
            .or_default()
            .push(value(r));
    }
    c
}

/// Each algorithm's scaled score averaged over the tasks it has (mean over seeds first).
pub fn average_scaled(cells: &Cells, refs: &BTreeMap<String, Reference>) -> BTreeMap<String, f64> {
    let mut per: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    for ((algo, task), returns) in cells {
        if let Some(r) = refs.get(task) {
            per.entry(algo.clone()).or_default().push(scaled(
                mean_std(returns).0,
                r.random,
                r.expert,
            ));
        }
    }
    per.into_iter()
        .map(|(a, v)| (a, v.iter().sum::<f64>() / v.len() as f64))
        .collect()
}

/// The Markdown table of one setting: algorithms as rows, tasks as columns, the best mean per task in
/// bold, and the averaged scaled score.
pub fn markdown(cells: &Cells, refs: &BTreeMap<String, Reference>, title: &str) -> String {
    let tasks: Vec<String> = {
        let mut t: Vec<String> = cells.keys().map(|(_, t)| t.clone()).collect();
        t.sort();
        t.dedup();
        t
    };
    let algos: Vec<String> = {
        let mut a: Vec<String> = cells.keys().map(|(a, _)| a.clone()).collect();
        a.sort();
        a.dedup();
        a
    };
    let scores = average_scaled(cells, refs);
    let mut s = format!(
        "### {title}\n\n| | {} | scaled score |\n|---|",
        tasks.join(" | ")
    );
    s.push_str(&"---|".repeat(tasks.len() + 1));
    s.push('\n');
    for (name, pick) in [("Random", 0), ("Expert", 1)] {
        s.push_str(&format!("| {name} |"));
        for t in &tasks {
            match refs.get(t) {
                Some(r) => s.push_str(&format!(
                    " {:.1} |",
                    if pick == 0 { r.random } else { r.expert }
                )),
                None => s.push_str(" - |"),
            }
        }
        s.push_str(&format!(" {} |\n", if pick == 0 { "0" } else { "1" }));
    }
    for a in &algos {
        s.push_str(&format!("| {a} |"));
        for t in &tasks {
            match cells.get(&(a.clone(), t.clone())) {
                Some(v) => {
                    let (m, sd) = mean_std(v);
                    let best = algos
                        .iter()
                        .filter_map(|b| cells.get(&(b.clone(), t.clone())))
                        .map(|v| mean_std(v).0)
                        .fold(f64::MIN, f64::max);
                    let cell = format!("{m:.1} ± {sd:.1} ({})", v.len());
                    if m == best {
                        s.push_str(&format!(" **{cell}** |"));
                    } else {
                        s.push_str(&format!(" {cell} |"));
                    }
                }
                None => s.push_str(" - |"),
            }
        }
        match scores.get(a) {
            Some(x) => s.push_str(&format!(" {x:.3} |\n")),
            None => s.push_str(" - |\n"),
        }
    }
    s
}

/// The same cells as CSV rows: setting, algo, task, seeds, mean, std, scaled.
pub fn csv_rows(cells: &Cells, refs: &BTreeMap<String, Reference>, setting: &str) -> Vec<String> {
    cells
        .iter()
        .map(|((a, t), v)| {
            let (m, sd) = mean_std(v);
            let sc = refs.get(t).map_or(String::new(), |r| {
                format!("{}", scaled(m, r.random, r.expert))
            });
            format!("{setting},{a},{t},{},{m},{sd},{sc}", v.len())
        })
        .collect()
}

/// Random-policy and demonstration returns of a task, from its config layers.
pub fn reference(task: &str) -> Result<Reference> {
    use aeirl_core::RandomPolicy;
    use aeirl_core::rollout::collect as rollout;
    let args = crate::args::ConfigArgs {
        env: Some(task.to_string()),
        ..Default::default()
    };
    let config = args.load()?;
    let mut env = config.env.build()?;
    let spec = env.spec().clone();
    let mut policy = RandomPolicy::new(&spec.action_space, 0);
    let random = rollout(env.as_mut(), &mut policy, "random", false, 10, 0, |_, _| {});
    let data = config
        .imitation
        .demonstrations(&spec, &args.config_dir(), config.seed)
        .with_context(|| format!("the expert reference of {task}"))?;
    Ok(Reference {
        random: mean_std(&random.metadata.episode_returns).0,
        expert: mean_std(&data.episode_returns()).0,
    })
}

/// The paper's table: (setting, algo, task) -> mean return.
pub type PaperTable = BTreeMap<(String, String, String), f64>;

pub fn read_paper(file: &Path) -> Result<PaperTable> {
    let text =
        std::fs::read_to_string(file).with_context(|| format!("cannot read {}", file.display()))?;
    let mut out = PaperTable::new();
    for (i, line) in text.lines().enumerate().skip(1) {
        if line.trim().is_empty() || line.starts_with('#') {
            continue;
        }
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        let Some(mean) = f.get(3).and_then(|m| m.parse::<f64>().ok()) else {
            bail!(
                "{} line {}: expected setting,algorithm,task,mean[,std] with a numeric mean",
                file.display(),
                i + 1
            );
        };
        out.insert((f[0].into(), f[1].into(), f[2].into()), mean);
    }
    Ok(out)
}

/// The paper's averaged scaled score of an algorithm over `tasks`, from its own Random and Expert
/// rows (the clean table's, which both tables share); None if a cell is missing.
pub fn paper_scaled(
    paper: &PaperTable,
    setting: &str,
    algo: &str,
    tasks: &[String],
) -> Option<f64> {
    let get = |s: &str, a: &str, t: &str| paper.get(&(s.into(), a.into(), t.into())).copied();
    let mut v = Vec::new();
    for t in tasks {
        let (random, expert) = (get("clean", "Random", t)?, get("clean", "Expert", t)?);
        v.push(scaled(get(setting, algo, t)?, random, expert));
    }
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

/// Markdown: per setting and algorithm, our averaged scaled score and the paper's over the same tasks.
pub fn comparison(
    settings: &[(&str, &Cells)],
    refs: &BTreeMap<String, Reference>,
    paper: Option<&PaperTable>,
) -> String {
    let mut s = String::from(
        "| setting | algorithm | tasks | seeds | scaled score (ours) | scaled score (paper, same tasks) |\n|---|---|---|---|---|---|\n",
    );
    for (setting, cells) in settings {
        let ours = average_scaled(cells, refs);
        for (algo, score) in &ours {
            let tasks: Vec<String> = cells
                .keys()
                .filter(|(a, _)| a == algo)
                .map(|(_, t)| t.clone())
                .collect();
            let seeds: Vec<String> = tasks
                .iter()
                .map(|t| cells[&(algo.clone(), t.clone())].len().to_string())
                .collect();
            let theirs = paper
                .and_then(|p| paper_scaled(p, setting, algo, &tasks))
                .map_or("-".to_string(), |x| format!("{x:.3}"));
            s.push_str(&format!(
                "| {setting} | {algo} | {} | {} | {score:.3} | {theirs} |\n",
                tasks.join(", "),
                seeds.join(", ")
            ));
        }
    }
    s
}

/// A CSV file as a Markdown table.
fn csv_table(file: &Path) -> Result<String> {
    let text = std::fs::read_to_string(file)?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let mut s = format!(
        "| {} |\n|{}\n",
        header.join(" | "),
        "---|".repeat(header.len())
    );
    for l in lines {
        s.push_str(&format!(
            "| {} |\n",
            l.split(',').map(readable).collect::<Vec<_>>().join(" | ")
        ));
    }
    Ok(s)
}

/// A table cell for reading: a fractional number to four significant digits, anything else as it is.
fn readable(cell: &str) -> String {
    let Ok(x) = cell.parse::<f64>() else {
        return cell.to_owned();
    };
    if cell.parse::<i64>().is_ok() || !x.is_finite() || x == 0.0 {
        return cell.to_owned();
    }
    let magnitude = x.abs().log10().floor();
    if !(-3.0..6.0).contains(&magnitude) {
        return format!("{x:.3e}");
    }
    format!("{x:.*}", (3.0 - magnitude).max(0.0) as usize)
}

/// The figures (`*.png`) and summary tables (`*-summary.csv`) of each folder under `analysis`, with
/// links relative to `out`.
fn analyses(out: &Path) -> Result<String> {
    let dir = out.join("analysis");
    if !dir.is_dir() {
        return Ok(String::new());
    }
    let mut folders: Vec<PathBuf> = std::fs::read_dir(&dir)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir())
        .collect();
    folders.sort();
    let mut s = String::new();
    for f in folders {
        let name = f
            .file_name()
            .unwrap_or_default()
            .to_string_lossy()
            .into_owned();
        s.push_str(&format!("### {name}\n\n"));
        let mut files: Vec<PathBuf> = std::fs::read_dir(&f)?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .collect();
        files.sort();
        for file in &files {
            let fname = file.file_name().unwrap_or_default().to_string_lossy();
            if fname.ends_with("-summary.csv") {
                s.push_str(&csv_table(file)?);
                s.push('\n');
            }
        }
        for file in &files {
            let fname = file.file_name().unwrap_or_default().to_string_lossy();
            if fname.ends_with(".png") {
                s.push_str(&format!("![{name} {fname}](analysis/{name}/{fname})\n\n"));
            }
        }
    }
    Ok(s)
}

/// The command line that made the report, for its README.
fn command_line() -> String {
    let args: Vec<String> = std::env::args().skip(1).collect();
    format!("aeirl {}", args.join(" "))
}

pub fn run(args: &ReportArgs) -> Result<()> {
    crate::link_plugins();
    let mut runs = Vec::new();
    for dir in &args.runs {
        runs.extend(collect(dir, args.x)?);
    }
    if runs.is_empty() {
        bail!(
            "no finished runs (run.json + eval.csv) in {}",
            args.runs
                .iter()
                .map(|d| d.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    let paper = args.paper.as_deref().map(read_paper).transpose()?;
    let mut refs = BTreeMap::new();
    for task in runs.iter().map(|r| r.task.clone()) {
        if !refs.contains_key(&task) {
            refs.insert(task.clone(), reference(&task)?);
        }
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| args.runs[0].join("report"));
    std::fs::create_dir_all(&out)?;
    let (clean, noisy) = (cells(&runs, false), cells(&runs, true));
    let mut md = String::from(
        "Final ground-truth return (policy mode, 10 episodes), mean ± std over seeds (number of seeds); best per task in bold; scaled score = (R - R_random) / (R_expert - R_random), averaged over tasks.\n\n",
    );
    let mut csv = vec!["setting,algorithm,task,seeds,mean,std,scaled".to_string()];
    for (c, name) in [(&clean, "clean"), (&noisy, "noisy")] {
        if !c.is_empty() {
            md.push_str(&markdown(c, &refs, &format!("{name} demonstrations")));
            md.push('\n');
            csv.extend(csv_rows(c, &refs, name));
        }
    }
    std::fs::write(out.join("tables.md"), &md)?;
    std::fs::write(out.join("tables.csv"), csv.join("\n") + "\n")?;
    let mut curves = vec![format!(
        "setting,algorithm,task,{},mean,std,seeds",
        args.x.column()
    )];
    curves.extend(curve_rows(&runs));
    std::fs::write(out.join("curves.csv"), curves.join("\n") + "\n")?;
    let mut figures = String::new();
    for (noisy, name) in [(false, "clean"), (true, "noisy")] {
        let panels = curve_panels(&runs, noisy);
        if !panels.is_empty() {
            let file = format!("curves-{name}.png");
            crate::plot::curves(&panels, args.x.label(), "ground-truth return")
                .save(&out.join(&file))?;
            figures.push_str(&format!(
                "![training curves, {name} demonstrations]({file})\n\n"
            ));
        }
    }

    let discussion = out.join("discussion.md");
    let mut readme = format!(
        "# Results\n\nGenerated by `{}` from the run folders in {} (each run's resolved config, evaluation and metrics CSVs, and log); do not edit by hand: the discussion is `discussion.md`, included at the end.\n\n## Scaled scores\n\n",
        command_line(),
        args.runs
            .iter()
            .map(|d| format!("`{}`", d.display()))
            .collect::<Vec<_>>()
            .join(", ")
    );
    readme.push_str(&comparison(
        &[("clean", &clean), ("noisy", &noisy)],
        &refs,
        paper.as_ref(),
    ));
    readme.push_str("\n## Tables\n\n");
    readme.push_str(&budget(&runs));
    readme.push_str(&md);
    readme.push_str("## Where the runs start\n\nThe first evaluation of each run, at env step 0: after any behaviour-cloning warm start (Ant, HalfCheetah and Humanoid by default), before any policy update; the part of each final score a warm start already explains.\n\n");
    for (noisy, name) in [(false, "clean"), (true, "noisy")] {
        let start = start_cells(&runs, noisy);
        if !start.is_empty() {
            readme.push_str(&markdown(
                &start,
                &refs,
                &format!("{name} demonstrations, env step 0"),
            ));
            readme.push('\n');
        }
    }
    readme.push_str(&format!("## Training curves\n\nGround-truth return of the policy's mode (10 episodes) against {}; mean ± std over seeds. Data: `curves.csv`.\n\n", args.x.label()));
    readme.push_str(&figures);
    let analysis = analyses(&out)?;
    if !analysis.is_empty() {
        readme.push_str("## Analyses (`aeirl analyze`)\n\n");
        readme.push_str(&analysis);
    }
    if discussion.is_file() {
        readme.push_str(&std::fs::read_to_string(&discussion)?);
    }
    std::fs::write(out.join("README.md"), readme)?;
    print!("{md}");
    println!(
        "wrote {}, tables.md, tables.csv and curves.csv",
        out.join("README.md").display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summary_cells_read_to_four_significant_digits() {
        assert_eq!(readable("0.01713192098507924"), "0.01713");
        assert_eq!(readable("1.1443e0"), "1.144");
        assert_eq!(readable("-13.595870932098919"), "-13.60");
        assert_eq!(readable("3654.35"), "3654");
        assert_eq!(readable("0.00001234"), "1.234e-5");
        assert_eq!(readable("500"), "500");
        assert_eq!(readable("hopper clean"), "hopper clean");
        assert_eq!(
            readable("docs/results/runs/analysis/gail-hopper-clean-s0"),
            "docs/results/runs/analysis/gail-hopper-clean-s0"
        );
    }

    #[test]
    fn scaled_scores_are_the_papers_arithmetic() {
        // Hand-computed: (2706 - 25.5) / (2719.8 - 25.5) = 0.99488...
        assert!((scaled(2706.0, 25.5, 2719.8) - 0.994878).abs() < 1e-5);
        assert_eq!(scaled(25.5, 25.5, 2719.8), 0.0);
        assert_eq!(scaled(2719.8, 25.5, 2719.8), 1.0);
        let refs = BTreeMap::from([
            (
                "a".to_string(),
                Reference {
                    random: 0.0,
                    expert: 100.0,
                },
            ),
            (
                "b".to_string(),
                Reference {
                    random: -10.0,
                    expert: 10.0,
                },
            ),
        ]);
        let mut c = Cells::new();
        c.insert(("x".into(), "a".into()), vec![40.0, 60.0]); // 0.5
        c.insert(("x".into(), "b".into()), vec![0.0]); // 0.5
        c.insert(("y".into(), "a".into()), vec![100.0]); // 1.0
        let s = average_scaled(&c, &refs);
        assert!((s["x"] - 0.5).abs() < 1e-12 && (s["y"] - 1.0).abs() < 1e-12);
        let md = markdown(&c, &refs, "t");
        assert!(
            md.contains("| x | 50.0 ± 10.0 (2) | **0.0 ± 0.0 (1)** | 0.500 |"),
            "{md}"
        );
        assert!(
            md.contains("| y | **100.0 ± 0.0 (1)** | - | 1.000 |"),
            "{md}"
        );
        assert!(md.contains("| Random | 0.0 | -10.0 | 0 |"), "{md}");
    }

    #[test]
    fn the_papers_own_averages_come_out_of_its_tables() {
        let file =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/results/paper-tables.csv");
        let paper = read_paper(&file).unwrap();
        let all: Vec<String> = [
            "walker2d",
            "hopper",
            "swimmer",
            "halfcheetah",
            "ant",
            "humanoid",
        ]
        .map(String::from)
        .to_vec();
        // The paper's text: AEIRL 0.907 clean and 0.795 noisy, AEIRL-VAE 0.845 and 0.727, FAIRL 0.78 clean.
        for (setting, algo, expected) in [
            ("clean", "aeirl", 0.907),
            ("noisy", "aeirl", 0.795),
            ("clean", "aeirl-vae", 0.845),
            ("noisy", "aeirl-vae", 0.727),
            ("clean", "fairl", 0.781),
        ] {
            let got = paper_scaled(&paper, setting, algo, &all).unwrap();
            assert!((got - expected).abs() < 5e-4, "{setting} {algo}: {got}");
        }
        // Over a subset of tasks, and a missing cell.
        let hopper = paper_scaled(&paper, "clean", "aeirl", &["hopper".into()]).unwrap();
        assert!((hopper - 0.994878).abs() < 1e-5);
        assert!(paper_scaled(&paper, "clean", "red", &all).is_none());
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
        let mut runs = collect(dir.path(), XAxis::EnvSteps).unwrap();
        // An ablation axis names its own row.
        let ablation = runs.pop().unwrap();
        assert_eq!(ablation.algo, "gail optimizer.gamma=0.9999");
        assert!(!ablation.noisy);
        assert_eq!(
            runs,
            vec![
                RunResult {
                    algo: "gail".into(),
                    task: "hopper".into(),
                    noisy: true,
                    seed: 3,
                    final_return: 250.5,
                    initial_return: 10.0,
                    curve: vec![(0, 10.0), (1000, 250.5)],
                    env_steps: 1000,
                    counted_steps: None,
                },
                RunResult {
                    algo: "bc".into(),
                    task: "hopper".into(),
                    noisy: false,
                    seed: 0,
                    final_return: 7.0,
                    initial_return: 7.0,
                    curve: vec![(0, 7.0)],
                    env_steps: 0,
                    counted_steps: None,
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
        let err = collect(dir.path(), XAxis::CountedSteps).unwrap_err();
        assert!(err.to_string().contains("--x env-steps"), "{err}");
    }

    #[test]
    fn curves_follow_either_step_count() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path().join("r");
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(
            d.join("run.json"),
            r#"{"algo": "aeirl", "env": "hopper", "seed": "0"}"#,
        )
        .unwrap();
        std::fs::write(
            d.join("eval.csv"),
            "counted_steps,env_steps,eval/return_mean,eval/return_std,iteration\n0,0,5,1,0\n1000,3072,50,2,1\n",
        )
        .unwrap();
        let by_env = collect(dir.path(), XAxis::EnvSteps).unwrap();
        let by_counted = collect(dir.path(), XAxis::CountedSteps).unwrap();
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
