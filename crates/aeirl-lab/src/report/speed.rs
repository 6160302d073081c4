//! How fast runs learn in wall-clock time: training curves against the training clock, and the steps
//! and seconds each run takes to first reach a scaled score (by default 0.9: nine tenths of the way
//! from the random policy's return to the expert's).

use super::RunResult;
use super::tables::{Reference, mean_std, scaled};
use crate::plot::Series;
use std::collections::BTreeMap;

/// The scaled score the report's time-to-score table asks for.
pub const TARGET: f64 = 0.9;

/// One panel per task, one series per algorithm: the mean ± std return over seeds at each evaluation,
/// at the mean training seconds of those seeds there. Runs without a clock (and runs that step no
/// environment, BC) are left out.
pub fn wall_curve_panels(runs: &[RunResult], noisy: bool) -> Vec<(String, Vec<Series>)> {
    type AtStep = BTreeMap<u64, Vec<(f64, f64)>>;
    let mut at: BTreeMap<String, BTreeMap<String, AtStep>> = BTreeMap::new();
    for r in runs.iter().filter(|r| r.noisy == noisy && r.env_steps > 0) {
        let Some(seconds) = &r.seconds else {
            continue;
        };
        let per = at
            .entry(r.task.clone())
            .or_default()
            .entry(r.algo.clone())
            .or_default();
        for (&(step, ret), &sec) in r.curve.iter().zip(seconds) {
            per.entry(step).or_default().push((sec, ret));
        }
    }
    at.into_iter()
        .map(|(task, algos)| {
            let series = algos
                .into_iter()
                .map(|(label, steps)| Series {
                    label,
                    points: crate::plot::std_band(steps.into_values().map(|v| {
                        let secs: Vec<f64> = v.iter().map(|p| p.0).collect();
                        let rets: Vec<f64> = v.iter().map(|p| p.1).collect();
                        let (m, sd) = mean_std(&rets);
                        (mean_std(&secs).0, m, sd)
                    })),
                })
                .collect();
            (task, series)
        })
        .collect()
}

/// One run's first evaluation at or above `target` scaled score: its x (the report's axis) and its
/// training seconds, if the run has a clock.
pub fn first_reach(
    run: &RunResult,
    reference: Reference,
    target: f64,
) -> Option<(u64, Option<f64>)> {
    let i = run
        .curve
        .iter()
        .position(|&(_, ret)| scaled(ret, reference.random, reference.expert) >= target)?;
    let seconds = run.seconds.as_ref().and_then(|s| s.get(i).copied());
    Some((run.curve[i].0, seconds))
}

/// A cell of the time-to-score table: how many of a cell's seeds reach the target, and the median
/// steps and seconds of those that do.
#[derive(Clone, Debug, PartialEq)]
pub struct Reach {
    pub seeds: usize,
    pub reached: usize,
    pub median_steps: Option<f64>,
    pub median_seconds: Option<f64>,
}

/// Per (algorithm, task) of one setting, the runs' [`first_reach`] summarised; tasks without a
/// reference and runs that step no environment are left out.
pub fn reach_cells(
    runs: &[RunResult],
    refs: &BTreeMap<String, Reference>,
    noisy: bool,
    target: f64,
) -> BTreeMap<(String, String), Reach> {
    /// A cell's run count, and the steps and seconds of the runs that reach the target.
    type Hits = (usize, Vec<f64>, Vec<f64>);
    let mut hits: BTreeMap<(String, String), Hits> = BTreeMap::new();
    for r in runs.iter().filter(|r| r.noisy == noisy && r.env_steps > 0) {
        let Some(&reference) = refs.get(&r.task) else {
            continue;
        };
        let cell = hits.entry((r.algo.clone(), r.task.clone())).or_default();
        cell.0 += 1;
        if let Some((steps, seconds)) = first_reach(r, reference, target) {
            cell.1.push(steps as f64);
            cell.2.extend(seconds);
        }
    }
    hits.into_iter()
        .map(|(key, (seeds, steps, seconds))| {
            let reach = Reach {
                seeds,
                reached: steps.len(),
                median_steps: median(&steps),
                median_seconds: median(&seconds),
            };
            (key, reach)
        })
        .collect()
}

fn median(v: &[f64]) -> Option<f64> {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    match n {
        0 => None,
        _ if n % 2 == 1 => Some(v[n / 2]),
        _ => Some((v[n / 2 - 1] + v[n / 2]) / 2.0),
    }
}

/// The time-to-score table of one setting as Markdown, `x_label` naming the steps' unit.
pub fn reach_markdown(
    cells: &BTreeMap<(String, String), Reach>,
    title: &str,
    x_label: &str,
    target: f64,
) -> String {
    let mut s = format!(
        "**{title}**\n\n| task | algorithm | seeds reaching {target} | median {x_label} to it | median training seconds to it |\n|---|---|---|---|---|\n"
    );
    let mut rows: Vec<(&(String, String), &Reach)> = cells.iter().collect();
    rows.sort_by(|a, b| (&a.0.1, &a.0.0).cmp(&(&b.0.1, &b.0.0)));
    let or_dash = |v: Option<f64>, digits: usize| {
        v.map(|x| format!("{x:.digits$}"))
            .unwrap_or_else(|| "-".into())
    };
    for ((algo, task), r) in rows {
        s.push_str(&format!(
            "| {task} | {algo} | {} of {} | {} | {} |\n",
            r.reached,
            r.seeds,
            or_dash(r.median_steps, 0),
            or_dash(r.median_seconds, 0)
        ));
    }
    s
}

/// The time-to-score cells as CSV rows (`setting,algorithm,task,seeds,reached,median_steps,median_seconds`).
pub fn reach_csv(cells: &BTreeMap<(String, String), Reach>, setting: &str) -> Vec<String> {
    let num = |v: Option<f64>| v.map(|x| x.to_string()).unwrap_or_default();
    cells
        .iter()
        .map(|((algo, task), r)| {
            format!(
                "{setting},{algo},{task},{},{},{},{}",
                r.seeds,
                r.reached,
                num(r.median_steps),
                num(r.median_seconds)
            )
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn run(algo: &str, seed: u64, curve: &[(u64, f64)], seconds: Option<&[f64]>) -> RunResult {
        RunResult {
            dir: PathBuf::from(format!("{algo}-s{seed}")),
            algo: algo.into(),
            task: "hopper".into(),
            noisy: false,
            seed,
            final_return: curve.last().unwrap().1,
            initial_return: curve[0].1,
            curve: curve.to_vec(),
            env_steps: curve.last().unwrap().0,
            counted_steps: None,
            eval_episodes: Some(10),
            seconds: seconds.map(<[f64]>::to_vec),
            seed_role: None,
            behaviour: None,
            identity: None,
            dataset: None,
        }
    }

    #[test]
    fn the_first_evaluation_at_the_target_counts_and_medians_take_the_seeds_that_reach_it() {
        let refs = BTreeMap::from([(
            "hopper".to_string(),
            Reference {
                random: 0.0,
                expert: 1000.0,
                dataset: 1000.0,
            },
        )]);
        let runs = vec![
            // Reaches 0.9 at its second evaluation (and again later: the first counts).
            run(
                "sac",
                0,
                &[(0, 0.0), (100, 950.0), (200, 500.0), (300, 990.0)],
                Some(&[0.0, 60.0, 120.0, 180.0]),
            ),
            run(
                "sac",
                1,
                &[(0, 0.0), (100, 800.0), (200, 900.0)],
                Some(&[0.0, 50.0, 100.0]),
            ),
            // Never reaches it.
            run("sac", 2, &[(0, 0.0), (100, 899.0)], Some(&[0.0, 40.0])),
            // No clock: counted in steps, not in seconds.
            run("trpo", 0, &[(0, 0.0), (3072, 950.0)], None),
        ];
        assert_eq!(
            first_reach(&runs[1], refs["hopper"], TARGET),
            Some((200, Some(100.0)))
        );
        let cells = reach_cells(&runs, &refs, false, TARGET);
        assert_eq!(
            cells[&("sac".to_string(), "hopper".to_string())],
            Reach {
                seeds: 3,
                reached: 2,
                median_steps: Some(150.0),
                median_seconds: Some(80.0)
            }
        );
        let trpo = &cells[&("trpo".to_string(), "hopper".to_string())];
        assert_eq!((trpo.reached, trpo.median_seconds), (1, None));
        let md = reach_markdown(&cells, "clean", "env steps", TARGET);
        assert!(md.contains("| hopper | sac | 2 of 3 | 150 | 80 |"), "{md}");
        assert!(md.contains("| hopper | trpo | 1 of 1 | 3072 | - |"), "{md}");
        assert_eq!(
            reach_csv(&cells, "clean"),
            vec!["clean,sac,hopper,3,2,150,80", "clean,trpo,hopper,1,1,3072,"]
        );
        // The noisy setting has no runs here.
        assert!(reach_cells(&runs, &refs, true, TARGET).is_empty());
    }

    #[test]
    fn wall_curves_put_each_evaluation_at_its_seeds_mean_clock() {
        let runs = vec![
            run("sac", 0, &[(0, 0.0), (100, 10.0)], Some(&[0.0, 60.0])),
            run("sac", 1, &[(0, 0.0), (100, 30.0)], Some(&[0.0, 40.0])),
            run("trpo", 0, &[(0, 0.0), (100, 5.0)], None),
        ];
        let panels = wall_curve_panels(&runs, false);
        assert_eq!(panels.len(), 1);
        let (task, series) = &panels[0];
        assert_eq!(task, "hopper");
        assert_eq!(series.len(), 1, "the run without a clock has no wall curve");
        assert_eq!(series[0].label, "sac");
        assert_eq!(
            series[0].points,
            crate::plot::std_band([(0.0, 0.0, 0.0), (50.0, 20.0, 10.0)])
        );
    }
}
