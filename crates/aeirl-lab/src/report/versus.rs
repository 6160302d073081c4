//! `aeirl report --versus AXIS`: the scaled score against a numeric sweep axis (`imitation.episodes`:
//! how a method scales with the number of demonstrations; `optimizer.gamma`, ...), per setting, row
//! and task, as a figure, a Markdown table and `versus-<axis>.csv`.
//!
//! A run's value on the axis is read from its row name, where the sweep put every axis other than
//! the algorithm, task, noise and seed (`aeirl imitation.episodes=4`); the row without it is the
//! series. Values a decade or more apart are drawn on a log scale.

use super::runs::RunResult;
use super::tables::{Reference, scaled};
use crate::plot::{self, Series};
use aeirl_core::dataset::mean_std;
use anyhow::{Result, bail};
use std::collections::BTreeMap;

/// (setting, row without the axis) -> task -> axis value -> the runs' scaled scores.
type Cells = BTreeMap<(String, String), BTreeMap<String, BTreeMap<OrderedX, Vec<f64>>>>;

/// An axis value, ordered numerically.
#[derive(Clone, Copy, Debug, PartialEq)]
struct OrderedX(f64);
impl Eq for OrderedX {}
impl Ord for OrderedX {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&other.0)
    }
}
impl PartialOrd for OrderedX {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

/// The row name without ` AXIS=value`, and the value; None if the row does not carry the axis.
fn split(row: &str, axis: &str) -> Result<Option<(String, f64)>> {
    let prefix = format!("{axis}=");
    let mut rest = Vec::new();
    let mut value = None;
    for part in row.split(' ') {
        match part.strip_prefix(&prefix) {
            Some(v) => match v.parse::<f64>() {
                Ok(x) if x.is_finite() => value = Some(x),
                _ => bail!("--versus {axis}: the row `{row}` gives it `{v}`, not a number"),
            },
            None => rest.push(part),
        }
    }
    Ok(value.map(|x| (rest.join(" "), x)))
}

fn cells(runs: &[RunResult], refs: &BTreeMap<String, Reference>, axis: &str) -> Result<Cells> {
    let mut out = Cells::new();
    for r in runs {
        let (Some((row, x)), Some(reference)) = (split(&r.algo, axis)?, refs.get(&r.task)) else {
            continue;
        };
        let setting = if r.noisy { "noisy" } else { "clean" };
        out.entry((setting.to_string(), row))
            .or_default()
            .entry(r.task.clone())
            .or_default()
            .entry(OrderedX(x))
            .or_default()
            .push(scaled(r.final_return, reference.random, reference.expert));
    }
    if out.is_empty() {
        let rows: Vec<&str> = runs.iter().map(|r| r.algo.as_str()).collect();
        bail!(
            "--versus {axis}: no run's row carries it (rows: {}); it must be a grid axis of the runs' sweep",
            rows.join(", ")
        );
    }
    Ok(out)
}

/// The section's Markdown, its CSV rows (`setting,algorithm,task,x,seeds,mean,std`, task `all` the
/// mean over tasks of the per-task means) and its figure (a panel per setting and task, a series per
/// row, mean +- std over seeds).
pub struct Versus {
    pub markdown: String,
    pub csv: Vec<String>,
    pub figure: plot::Figure,
}

pub fn section(
    runs: &[RunResult],
    refs: &BTreeMap<String, Reference>,
    axis: &str,
) -> Result<Versus> {
    let cells = cells(runs, refs, axis)?;
    let mut csv = vec!["setting,algorithm,task,x,seeds,mean,std".to_string()];
    let mut panels: BTreeMap<String, Vec<Series>> = BTreeMap::new();
    let xs: Vec<OrderedX> = {
        let mut xs: Vec<OrderedX> = cells
            .values()
            .flat_map(|tasks| tasks.values().flat_map(|by_x| by_x.keys().copied()))
            .collect();
        xs.sort();
        xs.dedup();
        xs
    };
    let mut markdown = format!(
        "The averaged scaled score (the mean over tasks of each task's mean over seeds) against `{axis}`; per task in `versus-{axis}.csv` and the figure (mean ± std over seeds).\n\n| setting | algorithm | tasks |{}\n|---|---|---|{}\n",
        xs.iter().map(|x| format!(" {} |", x.0)).collect::<String>(),
        "---|".repeat(xs.len())
    );
    for ((setting, row), tasks) in &cells {
        let mut averaged: BTreeMap<OrderedX, Vec<f64>> = BTreeMap::new();
        for (task, by_x) in tasks {
            let mut points = Vec::new();
            for (x, scores) in by_x {
                let (m, sd) = mean_std(scores);
                csv.push(format!(
                    "{setting},{row},{task},{},{},{m},{sd}",
                    x.0,
                    scores.len()
                ));
                averaged.entry(*x).or_default().push(m);
                points.push((x.0, m, sd));
            }
            panels
                .entry(format!("{task}, {setting}"))
                .or_default()
                .push(Series {
                    label: row.clone(),
                    points: plot::std_band(points),
                });
        }
        let names: Vec<&str> = tasks.keys().map(String::as_str).collect();
        markdown.push_str(&format!("| {setting} | {row} | {} |", names.join(", ")));
        for x in &xs {
            match averaged.get(x) {
                // Only where every task has the point: an average over fewer would not compare.
                Some(means) if means.len() == tasks.len() => {
                    let (m, _) = mean_std(means);
                    csv.push(format!("{setting},{row},all,{},{},{m},", x.0, means.len()));
                    markdown.push_str(&format!(" {m:.3} |"));
                }
                _ => markdown.push_str(" - |"),
            }
        }
        markdown.push('\n');
    }
    let panels: Vec<(String, Vec<Series>)> = panels.into_iter().collect();
    // Values over a decade or more apart (1, 4, 16, 25 trajectories) on a log scale.
    let (low, high) = (xs[0].0, xs[xs.len() - 1].0);
    let figure = if low > 0.0 && high / low >= 10.0 {
        plot::curves(&panels, &format!("{axis} (log scale)"), "scaled score").log_x()
    } else {
        plot::curves(&panels, axis, "scaled score")
    };
    Ok(Versus {
        markdown,
        csv,
        figure,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_split_into_the_series_and_the_axis_value() {
        assert_eq!(
            split("aeirl imitation.episodes=4", "imitation.episodes").unwrap(),
            Some(("aeirl".to_string(), 4.0))
        );
        assert_eq!(
            split("gail profile=x imitation.episodes=16", "imitation.episodes").unwrap(),
            Some(("gail profile=x".to_string(), 16.0))
        );
        assert_eq!(split("aeirl", "imitation.episodes").unwrap(), None);
        let err = split("aeirl optimizer.gamma=high", "optimizer.gamma").unwrap_err();
        assert!(err.to_string().contains("not a number"), "{err}");
    }
}
