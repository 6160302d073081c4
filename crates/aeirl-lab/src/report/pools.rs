//! What a row of the report may pool: runs of one method (the same resolved config apart from the
//! task, its demonstrations, their noise and the seed; the same behaviour version), on seeds of one
//! role (tuning or evaluation). A report over folders that mix them is refused, naming what differs,
//! so that two algorithms never sit in one row under one name.

use super::RunResult;
use crate::provenance::{self, SeedRole};
use anyhow::{Result, bail};
use std::collections::{BTreeMap, BTreeSet};

/// A run's seed role as the report shows it; runs from before seed roles were declared are tuning
/// runs (their seeds chose settings too).
pub fn role(run: &RunResult) -> SeedRole {
    run.seed_role.unwrap_or(SeedRole::Tuning)
}

/// Refuses rows that pool runs of different seed roles, behaviour versions or configs: within a task
/// the runs' [`provenance::identity`] must be equal, across tasks too but for `task_keys` (what task
/// files set). `despite` names config keys (or `behaviour`) that may differ within a row.
pub fn check(runs: &[RunResult], task_keys: &BTreeSet<String>, despite: &[String]) -> Result<()> {
    let mut rows: BTreeMap<&str, Vec<&RunResult>> = BTreeMap::new();
    for r in runs {
        rows.entry(r.algo.as_str()).or_default().push(r);
    }
    for (row, members) in rows {
        let roles: BTreeSet<SeedRole> = members.iter().map(|r| role(r)).collect();
        if roles.len() > 1 {
            let example = |want: SeedRole| {
                members
                    .iter()
                    .find(|r| role(r) == want)
                    .map(|r| r.dir.display().to_string())
                    .unwrap_or_default()
            };
            bail!(
                "row `{row}` pools evaluation-seed runs (e.g. {}) with tuning-seed runs (e.g. {}): report them apart (other folders, or --rename)",
                example(SeedRole::Evaluation),
                example(SeedRole::Tuning)
            );
        }
        let versions: BTreeSet<Option<u32>> = members.iter().map(|r| r.behaviour).collect();
        if versions.len() > 1 && !despite.iter().any(|d| d == "behaviour") {
            let show = |v: &Option<u32>| v.map_or("none".to_string(), |v| v.to_string());
            bail!(
                "row `{row}` pools runs of behaviour versions {} (made by code that computes different results from one config): report them apart, or pass --pool-despite behaviour",
                versions.iter().map(show).collect::<Vec<_>>().join(" and ")
            );
        }
        // Each task's first run stands for the task; the row's first task's for the row.
        let mut firsts: BTreeMap<&str, (&RunResult, &toml::Table)> = BTreeMap::new();
        let mut pairs: Vec<(&RunResult, toml::Table, &RunResult, toml::Table)> = Vec::new();
        for r in &members {
            let Some(identity) = r.identity.as_ref() else {
                continue;
            };
            match firsts.get(r.task.as_str()) {
                Some((first, reference)) => {
                    pairs.push((first, (*reference).clone(), r, identity.clone()))
                }
                None => {
                    firsts.insert(r.task.as_str(), (r, identity));
                }
            }
        }
        let mut tasks = firsts.values();
        if let Some((row_first, row_reference)) = tasks.next() {
            for (first, reference) in tasks {
                pairs.push((
                    row_first,
                    provenance::without(row_reference, task_keys),
                    first,
                    provenance::without(reference, task_keys),
                ));
            }
        }
        let mut differing: BTreeMap<String, String> = BTreeMap::new();
        for (a, ia, b, ib) in &pairs {
            for (key, ours, theirs) in provenance::differing_keys(ia, ib) {
                if !despite.contains(&key) {
                    differing.entry(key).or_insert_with(|| {
                        format!(
                            "{ours} in {}, {theirs} in {}",
                            a.dir.display(),
                            b.dir.display()
                        )
                    });
                }
            }
        }
        if !differing.is_empty() {
            let shown: Vec<String> = differing
                .iter()
                .take(4)
                .map(|(k, v)| format!("`{k}` ({v})"))
                .collect();
            let more = match differing.len() {
                n if n > 4 => format!(" and {} more", n - 4),
                _ => String::new(),
            };
            bail!(
                "row `{row}` pools runs whose configs differ beyond task, data, noise and seed: {}{more}; they are not one method: report them apart (other folders, or --rename), or pass --pool-despite KEY for each of {}",
                shown.join(", "),
                differing.keys().cloned().collect::<Vec<_>>().join(", ")
            );
        }
    }
    Ok(())
}

/// Seeds as short text: `10-19`, `0-2, 4`.
pub fn seed_list(seeds: &BTreeSet<u64>) -> String {
    let mut parts = Vec::new();
    let mut it = seeds.iter().copied().peekable();
    while let Some(start) = it.next() {
        let mut end = start;
        while it.peek() == Some(&(end + 1)) {
            end = it.next().expect("peeked");
        }
        parts.push(match end - start {
            0 => format!("{start}"),
            _ => format!("{start}-{end}"),
        });
    }
    parts.join(", ")
}

/// Each row's seed role and seeds (`evaluation seeds 10-19`), over the runs of one setting.
pub fn seed_labels(runs: &[RunResult], noisy: bool) -> BTreeMap<String, String> {
    let mut seeds: BTreeMap<String, (SeedRole, BTreeSet<u64>)> = BTreeMap::new();
    for r in runs.iter().filter(|r| r.noisy == noisy) {
        let entry = seeds
            .entry(r.algo.clone())
            .or_insert_with(|| (role(r), BTreeSet::new()));
        entry.1.insert(r.seed);
    }
    seeds
        .into_iter()
        .map(|(row, (role, s))| (row, format!("{} seeds {}", role.name(), seed_list(&s))))
        .collect()
}

/// The line that labels a table with its seed roles: one role for the whole table, or each row's.
pub fn seed_line(labels: &BTreeMap<String, String>) -> String {
    let distinct: BTreeSet<&String> = labels.values().collect();
    match distinct.len() {
        0 => String::new(),
        1 => format!(
            "Seeds: {} (every row).\n\n",
            distinct.into_iter().next().expect("one")
        ),
        _ => {
            let mut by_label: BTreeMap<&String, Vec<&str>> = BTreeMap::new();
            for (row, label) in labels {
                by_label.entry(label).or_default().push(row);
            }
            let parts: Vec<String> = by_label
                .into_iter()
                .map(|(label, rows)| format!("{label} for {}", rows.join(", ")))
                .collect();
            format!("Seeds: {}.\n\n", parts.join("; "))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn run(algo: &str, seed: u64, role: Option<SeedRole>, config: &str) -> RunResult {
        RunResult {
            dir: PathBuf::from(format!("runs/{algo}-s{seed}")),
            algo: algo.into(),
            task: if seed.is_multiple_of(2) {
                "hopper"
            } else {
                "ant"
            }
            .into(),
            noisy: false,
            seed,
            final_return: 1.0,
            initial_return: 0.0,
            curve: vec![(0, 1.0)],
            env_steps: 0,
            counted_steps: None,
            eval_episodes: None,
            seconds: None,
            seed_role: role,
            behaviour: role.map(|_| 1),
            identity: Some(toml::from_str(config).unwrap()),
            dataset: None,
        }
    }

    #[test]
    fn rows_pool_one_method_on_one_seed_role_only() {
        let eval = Some(SeedRole::Evaluation);
        let d10 = "[imitation]\nd_steps = 10\n";
        let none = BTreeSet::new();
        let check = |runs: &[RunResult], despite: &[String]| check(runs, &none, despite);
        let ok = [run("aeirl", 10, eval, d10), run("aeirl", 11, eval, d10)];
        assert!(check(&ok, &[]).is_ok());
        // A key task files set may differ across tasks (seeds 10 and 11 are Hopper and Ant), not
        // within one task.
        let warm =
            |w: u32| format!("[imitation]\nd_steps = 10\n[imitation.bc]\nwarm_start = {w}\n");
        let tasks = [
            run("aeirl", 10, eval, &warm(0)),
            run("aeirl", 11, eval, &warm(10)),
        ];
        let keys = BTreeSet::from(["imitation.bc.warm_start".to_string()]);
        assert!(super::check(&tasks, &keys, &[]).is_ok());
        let same_task = [
            run("aeirl", 10, eval, &warm(0)),
            run("aeirl", 12, eval, &warm(10)),
        ];
        let e = super::check(&same_task, &keys, &[])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`imitation.bc.warm_start` (0 in runs/aeirl-s10, 10 in runs/aeirl-s12)"),
            "{e}"
        );
        // The paper's schedule and the shipped one under one name.
        let mixed = [
            run("aeirl", 10, eval, d10),
            run("aeirl", 11, eval, "[imitation]\nd_steps = 1\n"),
        ];
        let e = check(&mixed, &[]).unwrap_err().to_string();
        assert!(
            e.contains("row `aeirl`")
                && e.contains("`imitation.d_steps` (1 in runs/aeirl-s11, 10 in runs/aeirl-s10)")
                && e.contains("--pool-despite KEY for each of imitation.d_steps"),
            "{e}"
        );
        assert!(check(&mixed, &["imitation.d_steps".into()]).is_ok());
        // Evaluation seeds with tuning seeds (a run from before roles counts as tuning).
        let roles = [run("gail", 10, eval, d10), run("gail", 0, None, d10)];
        let e = check(&roles, &[]).unwrap_err().to_string();
        assert!(
            e.contains("pools evaluation-seed runs (e.g. runs/gail-s10)"),
            "{e}"
        );
        // Different behaviour versions.
        let mut old = run("bc", 12, eval, d10);
        old.behaviour = Some(0);
        let versions = [run("bc", 10, eval, d10), old];
        let e = check(&versions, &[]).unwrap_err().to_string();
        assert!(e.contains("behaviour versions 0 and 1"), "{e}");
        assert!(check(&versions, &["behaviour".into()]).is_ok());
    }

    #[test]
    fn tables_say_which_seeds_they_hold() {
        let set = |v: &[u64]| v.iter().copied().collect::<BTreeSet<u64>>();
        assert_eq!(
            seed_list(&set(&[10, 11, 12, 13, 14, 15, 16, 17, 18, 19])),
            "10-19"
        );
        assert_eq!(seed_list(&set(&[0, 1, 2, 4])), "0-2, 4");
        let eval = Some(SeedRole::Evaluation);
        let runs: Vec<RunResult> = (10..20)
            .map(|s| run("aeirl", s, eval, ""))
            .chain((0..5).map(|s| run("pwil", s, None, "")))
            .collect();
        let labels = seed_labels(&runs, false);
        assert_eq!(labels["aeirl"], "evaluation seeds 10-19");
        assert_eq!(
            seed_line(&labels),
            "Seeds: evaluation seeds 10-19 for aeirl; tuning seeds 0-4 for pwil.\n\n"
        );
        assert_eq!(
            seed_line(&seed_labels(&runs[..3], false)),
            "Seeds: evaluation seeds 10-12 (every row).\n\n"
        );
    }
}
