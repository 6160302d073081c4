//! The report's aggregate section: per setting and method, the IQM, median, mean and optimality
//! gap of the scaled score over tasks x seeds with 95% stratified-bootstrap intervals, the
//! probability of improvement of each method over each other, performance profiles and IQM
//! sample-efficiency curves (statistics in [`super::aggregate`]).
//!
//! A task group is the tasks an aggregate is taken over: by default each method's own tasks; with
//! `--task-group a,b,c` also those tasks, for the methods that have all of them.

use super::aggregate::{self, Estimate, METRICS};
use super::{Reference, RunResult, scaled};
use crate::plot::{Figure, Series};
use std::collections::{BTreeMap, BTreeSet};

/// What the section computes.
#[derive(Clone, Debug)]
pub struct Options {
    /// Bootstrap resamples per interval.
    pub reps: usize,
    /// Task groups besides each method's own tasks.
    pub groups: Vec<Vec<String>>,
    /// The x axis of the IQM curves (the report's).
    pub x_label: String,
}

/// The section, ready to write.
pub struct Section {
    pub markdown: String,
    /// `setting,algorithm,tasks,runs,metric,point,low,high`
    pub aggregates: Vec<String>,
    /// `setting,x,y,tasks,runs_x,runs_y,point,low,high`
    pub improvement: Vec<String>,
    /// (file name, figure)
    pub figures: Vec<(String, Figure)>,
    /// Every IQM estimate, for the README's results block.
    pub iqms: Vec<Iqm>,
}

/// One method's IQM in one setting over one task group.
#[derive(Clone, Debug)]
pub struct Iqm {
    pub noisy: bool,
    /// None: the method's own tasks; else the index of its `--task-group`.
    pub group: Option<usize>,
    pub method: String,
    pub tasks: Vec<String>,
    pub runs: usize,
    pub estimate: Estimate,
}

/// A method's runs by task, in seed order.
type ByTask<'a> = BTreeMap<String, Vec<&'a RunResult>>;

/// Thresholds of the performance profiles: 0 to 1.25 in steps of 0.025.
fn taus() -> Vec<f64> {
    (0..=50).map(|i| i as f64 * 0.025).collect()
}

/// Points of the IQM curves: 21, from 0 to the smallest last x of the runs.
const CURVE_POINTS: usize = 21;

fn score(run: &RunResult, refs: &BTreeMap<String, Reference>, ret: f64) -> f64 {
    let r = &refs[&run.task];
    scaled(ret, r.random, r.expert)
}

/// The scores of `tasks` of one method: per task, its runs' scaled table entries in seed order.
fn matrix(by_task: &ByTask, tasks: &[String], refs: &BTreeMap<String, Reference>) -> Vec<Vec<f64>> {
    tasks
        .iter()
        .map(|t| {
            by_task[t]
                .iter()
                .map(|r| score(r, refs, r.final_return))
                .collect()
        })
        .collect()
}

/// Each run's scaled score at `grid` (its last evaluation at or before each point).
fn curve_matrix(
    by_task: &ByTask,
    tasks: &[String],
    refs: &BTreeMap<String, Reference>,
    grid: &[f64],
) -> Vec<Vec<Vec<f64>>> {
    tasks
        .iter()
        .map(|t| {
            by_task[t]
                .iter()
                .map(|r| {
                    grid.iter()
                        .map(|&g| {
                            let ret = r
                                .curve
                                .iter()
                                .take_while(|(x, _)| *x as f64 <= g)
                                .last()
                                .map_or(r.curve[0].1, |p| p.1);
                            score(r, refs, ret)
                        })
                        .collect()
                })
                .collect()
        })
        .collect()
}

fn interval(e: &Estimate) -> String {
    format!("{:.3} [{:.3}, {:.3}]", e.point, e.low, e.high)
}

/// The section over `runs` (their table entries, as `--final` chose them).
pub fn section(runs: &[RunResult], refs: &BTreeMap<String, Reference>, opts: &Options) -> Section {
    let mut out = Section {
        markdown: String::new(),
        aggregates: Vec::new(),
        improvement: Vec::new(),
        figures: Vec::new(),
        iqms: Vec::new(),
    };
    for (noisy, setting) in [(false, "clean"), (true, "noisy")] {
        let mut methods: BTreeMap<String, ByTask> = BTreeMap::new();
        for r in runs
            .iter()
            .filter(|r| r.noisy == noisy && refs.contains_key(&r.task))
        {
            methods
                .entry(r.algo.clone())
                .or_default()
                .entry(r.task.clone())
                .or_default()
                .push(r);
        }
        if methods.is_empty() {
            continue;
        }
        for by_task in methods.values_mut() {
            for v in by_task.values_mut() {
                v.sort_by_key(|r| r.seed);
            }
        }
        // None: each method's own tasks.
        let mut groups: Vec<(Option<usize>, Option<Vec<String>>)> = vec![(None, None)];
        groups.extend(
            opts.groups
                .iter()
                .cloned()
                .enumerate()
                .map(|(i, g)| (Some(i), Some(g))),
        );
        out.markdown
            .push_str(&format!("### {setting} demonstrations\n\n"));
        let mut profile_panels = Vec::new();
        let mut curve_panels = Vec::new();
        for (group_index, group) in &groups {
            let tasks_of = |by_task: &ByTask| -> Option<Vec<String>> {
                match group {
                    None => Some(by_task.keys().cloned().collect()),
                    Some(g) => g.iter().all(|t| by_task.contains_key(t)).then(|| g.clone()),
                }
            };
            let members: Vec<(&String, &ByTask, Vec<String>)> = methods
                .iter()
                .filter_map(|(m, b)| tasks_of(b).map(|t| (m, b, t)))
                .collect();
            if members.is_empty() {
                continue;
            }
            let group_name = match group {
                None => "each method's tasks".to_string(),
                Some(g) => g.join(", "),
            };
            out.markdown.push_str(&format!(
                "**Over {group_name}** (scaled scores; 95% stratified-bootstrap intervals, {} resamples)\n\n| method | tasks | runs | {} |\n|---|---|---|{}\n",
                opts.reps,
                METRICS.join(" | "),
                "---|".repeat(METRICS.len())
            ));
            let mut profiles = Vec::new();
            let mut curves = Vec::new();
            for (method, by_task, tasks) in &members {
                let scores = matrix(by_task, tasks, refs);
                let runs_n: usize = scores.iter().map(Vec::len).sum();
                let label = format!("{setting}/{group_name}/{method}");
                let estimates = aggregate::bootstrap(
                    &scores,
                    aggregate::aggregates,
                    opts.reps,
                    &mut aggregate::generator(&format!("{label}/aggregates")),
                );
                out.iqms.push(Iqm {
                    noisy,
                    group: *group_index,
                    method: (*method).clone(),
                    tasks: tasks.clone(),
                    runs: runs_n,
                    estimate: estimates[0],
                });
                let task_text = tasks.join(" ");
                for (metric, e) in METRICS.iter().zip(&estimates) {
                    out.aggregates.push(format!(
                        "{setting},{method},{task_text},{runs_n},{metric},{},{},{}",
                        e.point, e.low, e.high
                    ));
                }
                out.markdown.push_str(&format!(
                    "| {method} | {} | {runs_n} | {} |\n",
                    tasks.len(),
                    estimates
                        .iter()
                        .map(interval)
                        .collect::<Vec<_>>()
                        .join(" | ")
                ));
                let taus = taus();
                let profile = aggregate::bootstrap(
                    &scores,
                    |s| aggregate::profile(s, &taus),
                    opts.reps,
                    &mut aggregate::generator(&format!("{label}/profile")),
                );
                profiles.push(Series {
                    label: (*method).clone(),
                    points: taus
                        .iter()
                        .zip(&profile)
                        .map(|(&t, e)| (t, e.point, e.low, e.high))
                        .collect(),
                });
                // Sample efficiency: methods that step an environment (not BC).
                let last = by_task
                    .values()
                    .flatten()
                    .map(|r| r.curve.last().map_or(0, |p| p.0))
                    .min()
                    .unwrap_or(0);
                if last > 0 {
                    let grid: Vec<f64> = (0..CURVE_POINTS)
                        .map(|i| last as f64 * i as f64 / (CURVE_POINTS - 1) as f64)
                        .collect();
                    let m = curve_matrix(by_task, tasks, refs, &grid);
                    let iqm = aggregate::bootstrap(
                        &m,
                        aggregate::iqm_curve,
                        opts.reps,
                        &mut aggregate::generator(&format!("{label}/iqm-curve")),
                    );
                    curves.push(Series {
                        label: (*method).clone(),
                        points: grid
                            .iter()
                            .zip(&iqm)
                            .map(|(&x, e)| (x, e.point, e.low, e.high))
                            .collect(),
                    });
                }
            }
            out.markdown.push('\n');
            // Probability of improvement, over the tasks both methods have in this group.
            if members.len() > 1 {
                out.markdown.push_str(&format!(
                    "Probability of improvement P(row > column) over {group_name} (the tasks both have), 95% interval:\n\n| | {} |\n|---|{}\n",
                    members.iter().map(|m| m.0.as_str()).collect::<Vec<_>>().join(" | "),
                    "---|".repeat(members.len())
                ));
                for (x, bx, tx) in &members {
                    out.markdown.push_str(&format!("| {x} |"));
                    for (y, by, ty) in &members {
                        if x == y {
                            out.markdown.push_str(" - |");
                            continue;
                        }
                        let both: Vec<String> =
                            tx.iter().filter(|t| ty.contains(t)).cloned().collect();
                        if both.is_empty() {
                            out.markdown.push_str(" no common task |");
                            continue;
                        }
                        let (sx, sy) = (matrix(bx, &both, refs), matrix(by, &both, refs));
                        let e = aggregate::improvement(
                            &sx,
                            &sy,
                            opts.reps,
                            &mut aggregate::generator(&format!("{setting}/{group_name}/{x}>{y}")),
                        );
                        let count = |s: &Vec<Vec<f64>>| s.iter().map(Vec::len).sum::<usize>();
                        out.improvement.push(format!(
                            "{setting},{x},{y},{},{},{},{},{},{}",
                            both.join(" "),
                            count(&sx),
                            count(&sy),
                            e.point,
                            e.low,
                            e.high
                        ));
                        out.markdown.push_str(&format!(" {} |", interval(&e)));
                    }
                    out.markdown.push('\n');
                }
                out.markdown.push('\n');
            }
            profile_panels.push((format!("over {group_name}"), profiles));
            if !curves.is_empty() {
                curve_panels.push((format!("over {group_name}"), curves));
            }
        }
        let profile_file = format!("profiles-{setting}.png");
        out.figures.push((
            profile_file.clone(),
            crate::plot::curves(
                &profile_panels,
                "scaled score tau",
                "fraction of runs with score > tau",
            ),
        ));
        let mut figures_md =
            format!("![performance profiles, {setting} demonstrations]({profile_file})\n\n");
        if !curve_panels.is_empty() {
            let file = format!("iqm-curves-{setting}.png");
            out.figures.push((
                file.clone(),
                crate::plot::curves(&curve_panels, &opts.x_label, "IQM of the scaled score"),
            ));
            figures_md.push_str(&format!(
                "![IQM against {}, {setting} demonstrations]({file})\n\n",
                opts.x_label
            ));
        }
        out.markdown.push_str(&figures_md);
    }
    out
}

/// A `--task-group` value: distinct task names, comma-separated.
pub fn parse_group(s: &str) -> Result<Vec<String>, String> {
    let tasks: Vec<String> = s
        .split(',')
        .map(|t| t.trim().to_string())
        .filter(|t| !t.is_empty())
        .collect();
    let distinct: BTreeSet<&String> = tasks.iter().collect();
    if tasks.is_empty() || distinct.len() != tasks.len() {
        return Err(format!(
            "`{s}` is not a list of distinct tasks (e.g. hopper,halfcheetah,walker2d,swimmer,ant)"
        ));
    }
    Ok(tasks)
}
