//! `aeirl report RUNS_DIR...`: the paper's tables from run folders (or their committed summaries): the
//! final ground-truth return of each run (its last evaluation: policy mode, `train.eval_episodes`
//! episodes; or, with `--final`, its best evaluation or the mean of its last K), mean ± std over
//! seeds per algorithm and task, clean and noisy, with Random and Expert reference rows and the scaled
//! score (R - R_random) / (R_expert - R_random) averaged over tasks.
//!
//! A run folder is read from its `run.json` (the sweep's axis values: `algo`, `env`, `noise`, `seed`;
//! any other axis, such as an ablation's `optimizer.gamma`, is added to the row's name) and its
//! `eval.csv`. References: the random policy's return over 10 episodes (seeds 0..9) and the
//! mean episode return of the task's demonstrations (`imitation.dataset`).
//!
//! Besides `tables.md`, `tables.csv`, `curves.csv` and `curves-{clean,noisy}.png`, it writes the
//! same curves against the training clock (`curves-{clean,noisy}-wall.png`, for runs whose metrics
//! record it), the steps and seconds to a scaled score of `--target` (`time-to-score.csv`), with
//! `--metric` training metrics at the end of training (`training-metrics.csv`), and `README.md`:
//! the scaled scores next to the paper's over the same tasks (`--paper`, the paper's Tables 1 and 2
//! as CSV), the tables, the curves, every figure and summary table under
//! `<out>/analysis/` (from `aeirl analyze`), and `<out>/discussion.md`, the hand-written part.

pub mod aggregate;
mod command;
mod intervals;
mod pools;
mod readme;
pub mod readme_block;
mod runs;
mod speed;
mod tables;
mod training_metrics;
mod versus;

use readme::analyses;

pub use intervals::parse_group;
pub use runs::{
    FinalMeasure, Reading, RunResult, XAxis, budget, collect, curve_panels, curve_rows,
};
pub use speed::{Reach, first_reach, reach_cells, wall_curve_panels};
pub use tables::{
    Cells, PaperTable, Reference, average_scaled, cells, comparison, csv_rows, markdown, mean_std,
    paper_scaled, read_paper, reference, scaled, start_cells,
};

use anyhow::{Context, Result, bail};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

#[derive(Debug)]
#[cfg_attr(feature = "cli", derive(clap::Args))]
pub struct ReportArgs {
    /// Folders of run folders (sweeps' `out_dir`s or their `summaries`), or run folders themselves
    /// (`docs/results/runs/core/gail-hopper-*` picks one cell of a sweep).
    #[cfg_attr(feature = "cli", arg(required = true))]
    pub runs: Vec<PathBuf>,
    /// Where the tables go (default: the first RUNS_DIR/report).
    #[cfg_attr(feature = "cli", arg(long))]
    pub out: Option<PathBuf>,
    /// The paper's results as CSV (setting,algorithm,task,mean,std; algorithms `Random` and `Expert`
    /// give its reference rows), for the scaled-score comparison.
    #[cfg_attr(feature = "cli", arg(long))]
    pub paper: Option<PathBuf>,
    /// `TABLE=SETTING`, repeatable: the paper's rows of setting TABLE stand for our SETTING
    /// (`clean` or `noisy`) in place of that setting's own. `--paper-as table4=clean` compares clean
    /// runs with the paper's Table 4 (appendix A.7's stronger experts) instead of its Table 1.
    #[cfg_attr(feature = "cli", arg(long, value_name = "TABLE=SETTING", value_parser = parse_rename))]
    pub paper_as: Vec<(String, String)>,
    /// The x-axis of the training curves: real env steps, or the authors' counted timesteps (the
    /// lengths of the episodes that end in each iteration's last rollout, about a third).
    #[cfg_attr(feature = "cli", arg(long, value_enum, default_value = "env-steps"))]
    pub x: XAxis,
    /// Which evaluation of each run the tables take: `last` (the paper's measure), `best` (each
    /// run's best evaluation: optimistic, the maximum of noisy estimates) or `last-K` (the mean of
    /// its last K evaluations, e.g. `last-5`). Curves and the time-to-score table do not change.
    #[cfg_attr(
        feature = "cli",
        arg(
            long = "final",
            value_name = "last|best|last-K",
            default_value = "last"
        )
    )]
    pub final_measure: FinalMeasure,
    /// Report runs whose final return is NaN or infinite (a diverged run) as they are, instead of
    /// refusing them.
    #[cfg_attr(feature = "cli", arg(long))]
    pub allow_nan: bool,
    /// Report runs whose last evaluation is short of their config's budget (a run cut short, or a
    /// truncated copy of one), which are otherwise left out with a warning.
    #[cfg_attr(feature = "cli", arg(long))]
    pub allow_short: bool,
    /// Read every run as it stood at this many env steps: its evaluations after it are dropped
    /// (tables, curves, the time to `--target`), so runs of a longer budget compare with shorter
    /// ones at theirs (on-policy AEIRL's 1M-step runs at off-policy's 300k); a run whose
    /// evaluations end before it is left out with a warning.
    #[cfg_attr(feature = "cli", arg(long, value_name = "ENV_STEPS"))]
    pub at: Option<u64>,
    /// A config key (dotted, `imitation.d_steps`), or `behaviour`, in which the runs of one row may
    /// differ; repeatable. Without it a row whose runs' resolved configs differ anywhere but the
    /// task, its demonstrations, their noise and the seed is refused, naming the keys.
    #[cfg_attr(feature = "cli", arg(long, value_name = "KEY"))]
    pub pool_despite: Vec<String>,
    /// The scaled score of the time-to-score table: each run's steps and training seconds until its
    /// evaluation first reaches it.
    #[cfg_attr(feature = "cli", arg(long, default_value_t = ReportArgs::default().target))]
    pub target: f64,
    /// `FROM=TO`, repeatable: the runs of row FROM join row TO. `--rename aeirl-paper=aeirl` puts
    /// runs made with configs/algo/aeirl-paper.toml in the row of the runs that `--algo aeirl` made
    /// before issue 12 (the same configuration under its old name).
    #[cfg_attr(feature = "cli", arg(long, value_name = "FROM=TO", value_parser = parse_rename))]
    pub rename: Vec<(String, String)>,
    /// A column of the runs' `metrics.csv` (`reward/policy_mean`, `train/ent_coef`), repeatable: its
    /// mean over each run's last `--metric-window` env steps, per algorithm and task and over all of
    /// an algorithm's tasks, in the README and `training-metrics.csv`.
    #[cfg_attr(feature = "cli", arg(long = "metric", value_name = "NAME"))]
    pub metrics: Vec<String>,
    /// Bootstrap resamples for each confidence interval of the aggregate section (IQM, median, mean,
    /// optimality gap, probability of improvement, performance profiles, IQM curves).
    #[cfg_attr(feature = "cli", arg(long, value_name = "N", default_value_t = ReportArgs::default().bootstrap_reps, value_parser = clap::value_parser!(u64).range(100..)))]
    pub bootstrap_reps: u64,
    /// Tasks to aggregate over besides each method's own (comma-separated, e.g.
    /// `hopper,halfcheetah,walker2d,swimmer,ant`), for the methods that have all of them;
    /// repeatable.
    #[cfg_attr(feature = "cli", arg(long, value_name = "TASKS", value_parser = intervals::parse_group))]
    pub task_group: Vec<Vec<String>>,
    /// A Markdown file (a README) whose results block (see `report::readme_block`) is replaced by
    /// this report's: per method, its seeds and tasks, the IQM clean and noisy with intervals (over
    /// the first `--task-group`, or each method's tasks), and Hopper's time to `--target`.
    #[cfg_attr(feature = "cli", arg(long, value_name = "FILE"))]
    pub readme: Option<PathBuf>,
    /// Take the random, expert and dataset returns from this `references.csv` (a report's own)
    /// instead of computing them: regenerating a report from committed summaries then needs no
    /// environment rollouts or datasets. A task missing from it is an error.
    #[cfg_attr(feature = "cli", arg(long, value_name = "FILE"))]
    pub references: Option<PathBuf>,
    /// The env steps at the end of each run that `--metric` averages over.
    #[cfg_attr(feature = "cli", arg(long, value_name = "ENV_STEPS", default_value_t = ReportArgs::default().metric_window))]
    pub metric_window: u64,
    /// Only the runs of these seeds (`--seeds 10,11,12,13,14`), e.g. to set a table of five
    /// evaluation seeds beside the same five of a ten-seed sweep; all if empty.
    #[cfg_attr(
        feature = "cli",
        arg(long, value_name = "SEEDS", value_delimiter = ',')
    )]
    pub seeds: Vec<u64>,
    /// A numeric grid axis of the runs' sweep (`imitation.episodes`), repeatable: the scaled score
    /// against its values, per setting, row and task (`versus-<axis>.csv` and `.png`).
    #[cfg_attr(feature = "cli", arg(long, value_name = "AXIS"))]
    pub versus: Vec<String>,
}

impl Default for ReportArgs {
    fn default() -> Self {
        Self {
            runs: Vec::new(),
            out: None,
            paper: None,
            paper_as: Vec::new(),
            x: XAxis::default(),
            final_measure: FinalMeasure::default(),
            allow_nan: false,
            allow_short: false,
            at: None,
            pool_despite: Vec::new(),
            target: speed::TARGET,
            rename: Vec::new(),
            metrics: Vec::new(),
            bootstrap_reps: aggregate::REPS,
            task_group: Vec::new(),
            readme: None,
            references: None,
            metric_window: training_metrics::WINDOW,
            seeds: Vec::new(),
            versus: Vec::new(),
        }
    }
}

/// `FROM=TO` as `--rename` reads it: two row names.
pub fn parse_rename(s: &str) -> Result<(String, String)> {
    match s.split_once('=') {
        Some((from, to)) if !from.trim().is_empty() && !to.trim().is_empty() => {
            Ok((from.trim().to_string(), to.trim().to_string()))
        }
        _ => bail!("`{s}` is not FROM=TO (two row names, e.g. aeirl-paper=aeirl)"),
    }
}

/// Applies `--rename`: every run whose row is a FROM takes its TO. A FROM that names no run is an
/// error (a typo would otherwise leave a row silently apart).
pub fn rename(runs: &mut [RunResult], renames: &[(String, String)]) -> Result<()> {
    for (from, to) in renames {
        let mut found = false;
        for r in runs.iter_mut().filter(|r| &r.algo == from) {
            r.algo = to.clone();
            found = true;
        }
        if !found {
            let mut rows: Vec<&str> = runs.iter().map(|r| r.algo.as_str()).collect();
            rows.sort_unstable();
            rows.dedup();
            bail!(
                "--rename {from}={to}: no run's row is `{from}` (rows: {})",
                rows.join(", ")
            );
        }
    }
    Ok(())
}

/// The command line that made the report, for its README.
fn command_line() -> String {
    let args: Vec<String> = std::env::args().skip(1).collect();
    format!("aeirl {}", command::braced(&args).join(" "))
}

/// The command line without the options that say where its outputs go (`--out`, `--readme`): what
/// a results block records, so that running it again elsewhere writes the same block.
fn block_command() -> String {
    let mut args = Vec::new();
    let mut it = std::env::args().skip(1);
    while let Some(a) = it.next() {
        match a.as_str() {
            "--out" | "--readme" => {
                it.next();
            }
            s if s.starts_with("--out=") || s.starts_with("--readme=") => {}
            _ => args.push(a),
        }
    }
    format!("aeirl {}", command::braced(&args).join(" "))
}

pub fn run(args: &ReportArgs) -> Result<()> {
    let reading = Reading {
        x: args.x,
        measure: args.final_measure,
        allow_nan: args.allow_nan,
        allow_short: args.allow_short,
        at: args.at,
    };
    let mut runs = Vec::new();
    for dir in &args.runs {
        runs.extend(collect(dir, &reading)?);
    }
    if !args.seeds.is_empty() {
        runs.retain(|r| args.seeds.contains(&r.seed));
    }
    rename(&mut runs, &args.rename)?;
    let task_keys = crate::provenance::task_keys(&aeirl_train::config::default_dir());
    pools::check(&runs, &task_keys, &args.pool_despite)?;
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
    // Before anything is written: a metric no run records is refused without a half-made report.
    let metric_cells = if args.metrics.is_empty() {
        None
    } else {
        Some(training_metrics::cells(
            &runs,
            &args.metrics,
            args.metric_window,
        )?)
    };
    let paper = args
        .paper
        .as_deref()
        .map(|file| {
            let table = read_paper(file)?;
            tables::paper_as(table, &args.paper_as)
                .with_context(|| format!("--paper-as with {}", file.display()))
        })
        .transpose()?;
    let given = args
        .references
        .as_deref()
        .map(tables::read_references)
        .transpose()?;
    let mut refs = BTreeMap::new();
    for task in runs.iter().map(|r| r.task.clone()) {
        if !refs.contains_key(&task) {
            // The expert of the demonstrations the task's runs read: one dataset per task.
            let mut datasets: Vec<&str> = runs
                .iter()
                .filter(|r| r.task == task)
                .filter_map(|r| r.dataset.as_deref())
                .collect();
            datasets.sort_unstable();
            datasets.dedup();
            if datasets.len() > 1 && given.is_none() {
                bail!(
                    "the {task} runs read different demonstrations ({}), so no one expert scales them: report them apart, or give --references",
                    datasets.join(", ")
                );
            }
            let r = match &given {
                Some(given) => *given.get(&task).with_context(|| {
                    format!(
                        "{} has no row for {task}",
                        args.references
                            .as_deref()
                            .unwrap_or(Path::new(""))
                            .display()
                    )
                })?,
                None => reference(&task, datasets.first().copied())?,
            };
            refs.insert(task.clone(), r);
        }
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| args.runs[0].join("report"));
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
    let (clean, noisy) = (cells(&runs, false), cells(&runs, true));
    let episodes = runs::episodes_text(&runs);
    let mut md = format!(
        "{}, mean ± std over seeds (number of seeds); best per task in bold; scaled score = (R - R_random) / (R_expert - R_random), averaged over tasks.\n\n",
        args.final_measure.caption(&episodes),
    );
    let mut csv = vec!["setting,algorithm,task,seeds,mean,std,scaled".to_string()];
    for (c, name) in [(&clean, "clean"), (&noisy, "noisy")] {
        if !c.is_empty() {
            md.push_str(&markdown(c, &refs, &format!("{name} demonstrations")));
            md.push('\n');
            md.push_str(&pools::seed_line(&pools::seed_labels(
                &runs,
                name == "noisy",
            )));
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

    let mut wall_figures = String::new();
    for (noisy, name) in [(false, "clean"), (true, "noisy")] {
        let panels = wall_curve_panels(&runs, noisy);
        if !panels.is_empty() {
            let file = format!("curves-{name}-wall.png");
            crate::plot::curves(
                &panels,
                "training seconds (log scale)",
                "ground-truth return",
            )
            .log_x()
            .save(&out.join(&file))?;
            wall_figures.push_str(&format!(
                "![training curves against the training clock, {name} demonstrations]({file})\n\n"
            ));
        }
    }
    let mut reach_md = String::new();
    let mut reach_csv =
        vec!["setting,algorithm,task,seeds,reached,median_steps,median_seconds".to_string()];
    for (noisy, name) in [(false, "clean"), (true, "noisy")] {
        let cells = reach_cells(&runs, &refs, noisy, args.target);
        if !cells.is_empty() {
            reach_md.push_str(&speed::reach_markdown(
                &cells,
                &format!("{name} demonstrations"),
                args.x.label(),
                args.target,
            ));
            reach_md.push('\n');
            reach_csv.extend(speed::reach_csv(&cells, name));
        }
    }
    std::fs::write(out.join("time-to-score.csv"), reach_csv.join("\n") + "\n")?;
    let aggregates = intervals::section(
        &runs,
        &refs,
        &intervals::Options {
            reps: args.bootstrap_reps as usize,
            groups: args.task_group.clone(),
            x_label: args.x.label().to_string(),
        },
    );
    let mut header = vec!["setting,algorithm,tasks,runs,metric,point,low,high".to_string()];
    header.extend(aggregates.aggregates.iter().cloned());
    std::fs::write(out.join("aggregates.csv"), header.join("\n") + "\n")?;
    let mut header = vec!["setting,x,y,tasks,runs_x,runs_y,point,low,high".to_string()];
    header.extend(aggregates.improvement.iter().cloned());
    std::fs::write(out.join("improvement.csv"), header.join("\n") + "\n")?;
    for (file, figure) in &aggregates.figures {
        figure.save(&out.join(file))?;
    }
    let mut reference_rows = vec!["task,random,expert,expert_dataset".to_string()];
    for (task, r) in &refs {
        reference_rows.push(format!("{task},{},{},{}", r.random, r.expert, r.dataset));
    }
    std::fs::write(out.join("references.csv"), reference_rows.join("\n") + "\n")?;

    let discussion = out.join("discussion.md");
    let run_dirs: Vec<String> = args.runs.iter().map(|d| d.display().to_string()).collect();
    let folders = command::braced(&run_dirs)
        .iter()
        .map(|d| format!("`{d}`"))
        .collect::<Vec<_>>()
        .join(", ");
    let mut readme = format!(
        "# Results\n\nGenerated by `{}` from the run folders in {folders} (each run's resolved config, evaluation and metrics CSVs, and log); do not edit by hand: the discussion is `discussion.md`, included at the end.\n\n## Scaled scores\n\n",
        command_line(),
    );
    readme.push_str(&comparison(
        &[("clean", &clean), ("noisy", &noisy)],
        &refs,
        paper.as_ref(),
    ));
    readme.push_str(&format!(
        "\n## Aggregate scores\n\nOver tasks x seeds, as `rliable` computes them (Agarwal et al., 2021): the interquartile mean (IQM), median and mean of the scaled score and the optimality gap (how far below 1 it falls, scores above 1 counted as 1), with 95% stratified-bootstrap intervals (each task's runs resampled on their own); the probability that a run of one method scores above a run of another on the same task; performance profiles (the fraction of runs above each score, with 95% bands); the IQM against {} (each run's last evaluation at each point). The expert's return that scales the scores is the expert policy's evaluation (its mode, the runs' evaluation episodes and seeds), the demonstrations' mean beside it in the tables. Data: `aggregates.csv`, `improvement.csv`, `references.csv`.\n\n",
        args.x.label()
    ));
    readme.push_str(&aggregates.markdown);
    readme.push_str("\n## Tables\n\n");
    if let Some(at) = args.at {
        readme.push_str(&format!(
            "Every run as it stood at {at} env steps (`--at`): its last evaluation at or before them; later ones are left out.\n\n"
        ));
    }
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
    readme.push_str(&format!("## Training curves\n\nGround-truth return of the policy's mode ({episodes}) against {}; mean ± std over seeds. Data: `curves.csv`.\n\n", args.x.label()));
    readme.push_str(&figures);
    if !reach_md.is_empty() {
        readme.push_str(&format!(
            "## Time to a scaled score of {t}\n\nThe first evaluation at which a run's return reaches a scaled score of {t} ({t} of the way from the random policy's return to the expert's), in {x} and in the run's training clock (seconds of training, evaluation excluded, on the machine and with the load it ran under: runs that shared their cores run slower); medians over the seeds that reach it. A run at 0 was there at its first evaluation (a behaviour-cloning warm start). Data: `time-to-score.csv`.\n\n",
            t = args.target,
            x = args.x.label()
        ));
        readme.push_str(&reach_md);
    }
    if !wall_figures.is_empty() {
        readme.push_str("## Training curves against the training clock\n\nThe curves above against the mean training seconds of the seeds at each evaluation (log scale), for runs whose metrics record the clock.\n\n");
        readme.push_str(&wall_figures);
    }
    let mut written = vec![
        "tables.md",
        "tables.csv",
        "curves.csv",
        "time-to-score.csv",
        "aggregates.csv",
        "improvement.csv",
        "references.csv",
    ];
    let mut versus_files = Vec::new();
    for axis in &args.versus {
        let v = versus::section(&runs, &refs, axis)?;
        let (csv, png) = (format!("versus-{axis}.csv"), format!("versus-{axis}.png"));
        std::fs::write(out.join(&csv), v.csv.join("\n") + "\n")?;
        v.figure.save(&out.join(&png))?;
        readme.push_str(&format!(
            "## Against `{axis}`\n\n{}\n![the scaled score against {axis}]({png})\n\n",
            v.markdown
        ));
        versus_files.push(csv);
    }
    written.extend(versus_files.iter().map(String::as_str));
    if let Some(cells) = &metric_cells {
        let mut rows = vec!["setting,algorithm,task,metric,runs,mean,min,max".to_string()];
        rows.extend(training_metrics::csv_rows(cells));
        std::fs::write(out.join("training-metrics.csv"), rows.join("\n") + "\n")?;
        readme.push_str(&training_metrics::markdown(
            cells,
            &args.metrics,
            args.metric_window,
        ));
        written.push("training-metrics.csv");
    }
    if let Some(file) = &args.readme {
        // The seeds of the runs the block's IQMs are taken over (the first task group's tasks).
        let in_group: Vec<RunResult> = runs
            .iter()
            .filter(|r| args.task_group.first().is_none_or(|g| g.contains(&r.task)))
            .cloned()
            .collect();
        let mut seeds = pools::seed_labels(&in_group, true);
        seeds.extend(pools::seed_labels(&in_group, false));
        let block = readme_block::block(&readme_block::Inputs {
            command: &block_command(),
            iqms: &aggregates.iqms,
            group: (!args.task_group.is_empty()).then_some(0),
            seeds: &seeds,
            hopper: &reach_cells(&runs, &refs, false, args.target),
            target: args.target,
            paper: paper.as_ref(),
        });
        let text = std::fs::read_to_string(file)
            .with_context(|| format!("cannot read {}", file.display()))?;
        let new =
            readme_block::replace(&text, &block).with_context(|| format!("{}", file.display()))?;
        std::fs::write(file, new).with_context(|| format!("cannot write {}", file.display()))?;
    }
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
    // The aggregate tables too (the figures' links are for the README).
    let mut tables: Vec<&str> = Vec::new();
    for line in aggregates.markdown.lines().filter(|l| !l.starts_with("![")) {
        if !(line.is_empty() && tables.last().is_none_or(|l| l.is_empty())) {
            tables.push(line);
        }
    }
    println!("## Aggregate scores\n\n{}", tables.join("\n").trim_end());
    let last = written.pop().expect("not empty");
    println!(
        "wrote {}, {} and {last}",
        out.join("README.md").display(),
        written.join(", ")
    );
    Ok(())
}
