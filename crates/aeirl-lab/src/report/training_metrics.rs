//! `aeirl report --metric NAME`: a training metric at the end of training (a reward model's mean
//! reward on the policy's and the expert's rows, a loss, the entropy temperature), per algorithm and
//! task. Each run's value is the mean of its `metrics.csv` rows over the last `--metric-window` env
//! steps; a cell holds the mean of its runs' values and their range, and each algorithm has a row over
//! all its tasks ("all"), the range a discussion quotes.

use super::RunResult;
use super::readme::significant;
use super::tables::mean_std;
use anyhow::{Result, bail};
use std::collections::BTreeMap;

/// The default window: the last 50k env steps of each run.
pub const WINDOW: u64 = 50_000;

/// The name of the row over all of an algorithm's tasks.
pub const ALL_TASKS: &str = "all";

/// One metric in one cell: its runs' end-of-training values.
#[derive(Clone, Debug, PartialEq)]
pub struct MetricCell {
    pub noisy: bool,
    pub algo: String,
    /// A task, or [`ALL_TASKS`].
    pub task: String,
    pub metric: String,
    /// One value per run that records the metric: the mean of its rows in the window.
    pub values: Vec<f64>,
}

impl MetricCell {
    pub fn mean(&self) -> f64 {
        mean_std(&self.values).0
    }

    pub fn min(&self) -> f64 {
        self.values.iter().copied().fold(f64::INFINITY, f64::min)
    }

    pub fn max(&self) -> f64 {
        self.values
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max)
    }
}

/// The mean of `metric` over the rows of a run's `metrics.csv` within `window` env steps of its last
/// row; None if the run records no such column (or no row of it).
fn run_value(run: &RunResult, metric: &str, window: u64) -> Option<f64> {
    let rows =
        aeirl_train::metrics::read_columns(&run.dir.join("metrics.csv"), &["env_steps", metric])
            .ok()?;
    let end = rows.iter().map(|r| r[0]).fold(f64::NEG_INFINITY, f64::max);
    let kept: Vec<f64> = rows
        .iter()
        .filter(|r| r[0] > end - window as f64)
        .map(|r| r[1])
        .collect();
    (!kept.is_empty()).then(|| mean_std(&kept).0)
}

/// Every metric's cells, in the order of `metrics`, then setting (clean first), algorithm, task (the
/// all-tasks row last). A metric that no run records is an error; runs that do not record a metric
/// (a BC run has no reward) are left out of its cells.
pub fn cells(runs: &[RunResult], metrics: &[String], window: u64) -> Result<Vec<MetricCell>> {
    if window == 0 {
        bail!("--metric-window must be at least 1 env step");
    }
    let mut out = Vec::new();
    for metric in metrics {
        let mut by: BTreeMap<(bool, String), BTreeMap<String, Vec<f64>>> = BTreeMap::new();
        for r in runs {
            if let Some(v) = run_value(r, metric, window) {
                by.entry((r.noisy, r.algo.clone()))
                    .or_default()
                    .entry(r.task.clone())
                    .or_default()
                    .push(v);
            }
        }
        if by.is_empty() {
            bail!(
                "--metric {metric}: no run's metrics.csv has a `{metric}` column (the first run's is {})",
                runs.first()
                    .map(|r| r.dir.join("metrics.csv").display().to_string())
                    .unwrap_or_default()
            );
        }
        for ((noisy, algo), tasks) in by {
            let all: Vec<f64> = tasks.values().flatten().copied().collect();
            let several = tasks.len() > 1;
            for (task, values) in tasks {
                out.push(MetricCell {
                    noisy,
                    algo: algo.clone(),
                    task,
                    metric: metric.clone(),
                    values,
                });
            }
            if several {
                out.push(MetricCell {
                    noisy,
                    algo: algo.clone(),
                    task: ALL_TASKS.into(),
                    metric: metric.clone(),
                    values: all,
                });
            }
        }
    }
    Ok(out)
}

/// The cells as CSV rows (`setting,algorithm,task,metric,runs,mean,min,max`).
pub fn csv_rows(cells: &[MetricCell]) -> Vec<String> {
    cells
        .iter()
        .map(|c| {
            let setting = if c.noisy { "noisy" } else { "clean" };
            format!(
                "{setting},{},{},{},{},{},{},{}",
                c.algo,
                c.task,
                c.metric,
                c.values.len(),
                c.mean(),
                c.min(),
                c.max()
            )
        })
        .collect()
}

/// The README's section: one table per setting, a row per (algorithm, task), a column per metric;
/// values to three significant digits (metrics range from rewards near 0.01 to losses near 1e3).
pub fn markdown(cells: &[MetricCell], metrics: &[String], window: u64) -> String {
    let mut s = format!(
        "## Training metrics at the end of training\n\nEach run's mean of its `metrics.csv` rows over its last {window} env steps; per cell, the mean over its runs, their range and their number (`all`: every run of the algorithm). Data: `training-metrics.csv`.\n\n"
    );
    for (noisy, name) in [(false, "clean"), (true, "noisy")] {
        let mut rows: Vec<(&str, &str)> = cells
            .iter()
            .filter(|c| c.noisy == noisy)
            .map(|c| (c.algo.as_str(), c.task.as_str()))
            .collect();
        if rows.is_empty() {
            continue;
        }
        // Row order: algorithm, then task, the all-tasks row last.
        rows.sort_by_key(|&(a, t)| (a, t == ALL_TASKS, t));
        rows.dedup();
        s.push_str(&format!(
            "**{name} demonstrations**\n\n| algorithm | task | {} |\n|---|---|{}\n",
            metrics
                .iter()
                .map(|m| format!("`{m}`"))
                .collect::<Vec<_>>()
                .join(" | "),
            "---|".repeat(metrics.len())
        ));
        for (algo, task) in rows {
            let entries: Vec<String> = metrics
                .iter()
                .map(|m| {
                    cells
                        .iter()
                        .find(|c| {
                            c.noisy == noisy && c.algo == algo && c.task == task && &c.metric == m
                        })
                        .map(|c| {
                            let n = c.values.len();
                            format!(
                                "{} ({} to {}, {n} run{})",
                                significant(c.mean(), 3),
                                significant(c.min(), 3),
                                significant(c.max(), 3),
                                if n == 1 { "" } else { "s" }
                            )
                        })
                        .unwrap_or_else(|| "-".into())
                })
                .collect();
            let task = if task == ALL_TASKS { "**all**" } else { task };
            s.push_str(&format!("| {algo} | {task} | {} |\n", entries.join(" | ")));
        }
        s.push('\n');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn run(dir: &Path, name: &str, algo: &str, task: &str, metrics: Option<&str>) -> RunResult {
        let d = dir.join(name);
        std::fs::create_dir_all(&d).unwrap();
        if let Some(m) = metrics {
            std::fs::write(d.join("metrics.csv"), m).unwrap();
        }
        RunResult {
            dir: d,
            algo: algo.into(),
            task: task.into(),
            noisy: false,
            seed: 0,
            final_return: 1.0,
            initial_return: 0.0,
            curve: vec![(0, 0.0), (300, 1.0)],
            env_steps: 300,
            counted_steps: None,
            eval_episodes: None,
            seconds: None,
            seed_role: None,
            behaviour: None,
            identity: None,
            dataset: None,
        }
    }

    #[test]
    fn each_run_averages_its_last_window_and_cells_give_mean_and_range() {
        let dir = tempfile::tempdir().unwrap();
        let header = "env_steps,reward/policy_mean,loss\n";
        let runs = vec![
            // Rows at 100, 200, 300; a blank cell (a row that logged other metrics) is skipped.
            run(
                dir.path(),
                "a",
                "gail-sac",
                "hopper",
                Some(&format!("{header}100,9,1\n200,0.2,1\n250,,1\n300,0.4,1\n")),
            ),
            run(
                dir.path(),
                "b",
                "gail-sac",
                "hopper",
                Some(&format!("{header}100,9,1\n300,0.6,1\n")),
            ),
            run(
                dir.path(),
                "c",
                "gail-sac",
                "walker2d",
                Some(&format!("{header}300,1.0,1\n")),
            ),
            // A BC run: no metrics.
            run(dir.path(), "d", "bc", "hopper", None),
        ];
        let metric = vec!["reward/policy_mean".to_string()];
        // A window of 150 env steps keeps the rows after 150: run a's 0.2 and 0.4, run b's 0.6.
        let got = cells(&runs, &metric, 150).unwrap();
        let summary: Vec<(&str, Vec<f64>)> = got
            .iter()
            .map(|c| (c.task.as_str(), c.values.clone()))
            .collect();
        let close = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12);
        assert_eq!(summary.len(), 3, "{summary:?}");
        assert_eq!(summary[0].0, "hopper");
        assert!(close(&summary[0].1, &[0.3, 0.6]), "{summary:?}");
        assert_eq!(summary[1].0, "walker2d");
        assert_eq!(summary[2].0, ALL_TASKS);
        assert!(close(&summary[2].1, &[0.3, 0.6, 1.0]), "{summary:?}");
        let all = &got[2];
        assert!((all.mean() - 1.9 / 3.0).abs() < 1e-12);
        assert!(close(&[all.min(), all.max()], &[0.3, 1.0]), "{all:?}");
        // A window wide enough for every row takes run a's first row too.
        let wide = cells(&runs, &metric, 1_000).unwrap();
        assert!(close(&wide[0].values, &[9.6 / 3.0, 4.8]), "{:?}", wide[0]);

        let csv = csv_rows(&got);
        assert_eq!(csv[1], "clean,gail-sac,walker2d,reward/policy_mean,1,1,1,1");
        let md = markdown(&got, &metric, 150);
        assert!(md.contains("last 150 env steps"), "{md}");
        assert!(
            md.contains("| gail-sac | hopper | 0.450 (0.300 to 0.600, 2 runs) |"),
            "{md}"
        );
        assert!(md.contains("| gail-sac | **all** |"), "{md}");
        assert!(
            md.contains("| gail-sac | walker2d | 1.00 (1.00 to 1.00, 1 run) |"),
            "{md}"
        );
        assert!(
            md.find("walker2d").unwrap() < md.find("**all**").unwrap(),
            "{md}"
        );

        // A metric no run records is an error that names it.
        let err = cells(&runs, &["reward/expert_mean".to_string()], 150)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("no run's metrics.csv has a `reward/expert_mean` column"),
            "{err}"
        );
        let err = cells(&runs, &metric, 0).unwrap_err().to_string();
        assert!(err.contains("--metric-window"), "{err}");
    }

    #[test]
    fn values_keep_three_significant_digits() {
        assert_eq!(significant(0.01449, 3), "0.0145");
        assert_eq!(significant(0.975, 3), "0.975");
        assert_eq!(significant(1.949, 3), "1.95");
        assert_eq!(significant(1234.4, 3), "1234");
        assert_eq!(significant(0.0, 3), "0");
    }
}
