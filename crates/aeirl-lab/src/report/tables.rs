//! The paper's tables: cells of returns over seeds, scaled scores, reference rows, the paper's own
//! table and the comparison with it.

use super::RunResult;
use anyhow::{Context, Result, bail};
use std::collections::BTreeMap;
use std::path::Path;

/// Mean and (population) standard deviation.
pub fn mean_std(v: &[f64]) -> (f64, f64) {
    aeirl_core::dataset::mean_std(v)
}

/// The paper's scaled score of a return.
pub fn scaled(ret: f64, random: f64, expert: f64) -> f64 {
    (ret - random) / (expert - random)
}

/// Reference returns of a task. Scaled scores take `random` and `expert`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reference {
    /// The random policy's mean return.
    pub random: f64,
    /// The expert policy's evaluation, as the runs are evaluated (its mode, the same episodes), or
    /// the demonstrations' mean return where they name no policy that can be loaded.
    pub expert: f64,
    /// The demonstrations' mean episode return.
    pub dataset: f64,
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
    let reference_row = |name: &str, pick: fn(&Reference) -> f64, scale: Option<&str>| {
        let mut row = format!("| {name} |");
        let mut scaled_values = Vec::new();
        for t in &tasks {
            match refs.get(t) {
                Some(r) => {
                    row.push_str(&format!(" {:.1} |", pick(r)));
                    scaled_values.push(scaled(pick(r), r.random, r.expert));
                }
                None => row.push_str(" - |"),
            }
        }
        let average = scaled_values.iter().sum::<f64>() / scaled_values.len().max(1) as f64;
        match scale {
            Some(fixed) => row.push_str(&format!(" {fixed} |\n")),
            None => row.push_str(&format!(" {average:.3} |\n")),
        }
        row
    };
    s.push_str(&reference_row("Random", |r| r.random, Some("0")));
    s.push_str(&reference_row("Expert", |r| r.expert, Some("1")));
    s.push_str(&reference_row("Expert's dataset", |r| r.dataset, None));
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

/// A task's reference returns, from its config layers: the random policy's (10 episodes, seeds
/// 0..9), the expert policy's that the demonstrations name, evaluated as the runs are (its mode,
/// `train.eval_episodes` episodes from [`aeirl_train::EVAL_SEED`]), and the demonstrations' mean.
/// `dataset`: the demonstrations the runs read, if not the task file's (`imitation.dataset`).
pub fn reference(task: &str, dataset: Option<&str>) -> Result<Reference> {
    use aeirl_core::RandomPolicy;
    use aeirl_train::episodes::collect as rollout;
    let sources = aeirl_train::config::ConfigSources {
        task: Some(task.to_string()),
        sets: dataset
            .map(|d| vec![format!("imitation.dataset={}", toml::Value::from(d))])
            .unwrap_or_default(),
        ..aeirl_train::config::ConfigSources::standard()
    };
    let config = sources.load()?;
    let config_dir = sources.config_dir.clone().unwrap_or_default();
    let mut env = config.env.build()?;
    let spec = env.spec().clone();
    let mut policy = RandomPolicy::new(&spec.action_space, 0);
    let random = rollout(env.as_mut(), &mut policy, "random", false, 10, 0, |_, _| {});
    let data = aeirl_train::demonstrations(&config, &config_dir)
        .with_context(|| format!("the expert reference of {task}"))?;
    let dataset = mean_std(&data.episode_returns()).0;
    // The policy the demonstrations name (`metadata/policy`, a path under the project folder).
    let root = config_dir.parent().map(Path::to_path_buf);
    let policy = root
        .map(|r| r.join(&data.metadata.policy))
        .filter(|p| !data.metadata.policy.is_empty() && p.exists());
    let expert = match policy {
        Some(path) => {
            let (_, mut learner) = aeirl_train::load_policy(&path)
                .with_context(|| format!("the expert policy of {task}"))?;
            let returns = aeirl_train::episodes::evaluate(
                env.as_mut(),
                learner.policy(),
                config.train.eval_episodes,
                aeirl_train::EVAL_SEED,
            );
            mean_std(&returns).0
        }
        None => {
            tracing::warn!(
                "{task}: the demonstrations name no expert policy that can be loaded (`{}`); the expert's return is their mean",
                data.metadata.policy
            );
            dataset
        }
    };
    Ok(Reference {
        random: mean_std(&random.metadata.episode_returns).0,
        expert,
        dataset,
    })
}

/// A report's `references.csv` (`task,random,expert,expert_dataset`).
pub fn read_references(file: &Path) -> Result<BTreeMap<String, Reference>> {
    let text =
        std::fs::read_to_string(file).with_context(|| format!("cannot read {}", file.display()))?;
    let mut lines = text.lines();
    if lines.next().map(str::trim) != Some("task,random,expert,expert_dataset") {
        bail!(
            "{}: expected the header task,random,expert,expert_dataset (a report's references.csv)",
            file.display()
        );
    }
    let mut out = BTreeMap::new();
    for (i, line) in lines.enumerate().filter(|(_, l)| !l.trim().is_empty()) {
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        let num = |k: usize| {
            f.get(k)
                .and_then(|v| v.parse::<f64>().ok())
                .filter(|v| v.is_finite())
        };
        let (Some(random), Some(expert), Some(dataset)) = (num(1), num(2), num(3)) else {
            bail!(
                "{} line {}: expected task,random,expert,expert_dataset with finite numbers",
                file.display(),
                i + 2
            );
        };
        out.insert(
            f[0].to_string(),
            Reference {
                random,
                expert,
                dataset,
            },
        );
    }
    Ok(out)
}

/// The paper's table: (setting, algo, task) -> mean return.
pub type PaperTable = BTreeMap<(String, String, String), f64>;

pub fn read_paper(file: &Path) -> Result<PaperTable> {
    let text =
        std::fs::read_to_string(file).with_context(|| format!("cannot read {}", file.display()))?;
    let header = text.lines().next().unwrap_or_default();
    if !header
        .replace(' ', "")
        .starts_with("setting,algorithm,task,mean")
    {
        bail!(
            "{}: expected a CSV with the header setting,algorithm,task,mean[,std], found `{}`",
            file.display(),
            header.chars().take(60).collect::<String>()
        );
    }
    let mut out = PaperTable::new();
    for (i, line) in text.lines().enumerate().skip(1) {
        if line.trim().is_empty() || line.starts_with('#') {
            continue;
        }
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        let Some(mean) = f
            .get(3)
            .and_then(|m| m.parse::<f64>().ok())
            .filter(|m| m.is_finite())
        else {
            bail!(
                "{} line {}: expected setting,algorithm,task,mean[,std] with a numeric mean",
                file.display(),
                i + 1
            );
        };
        out.insert((f[0].into(), f[1].into(), f[2].into()), mean);
    }
    if out.is_empty() {
        bail!("{}: no rows under the header", file.display());
    }
    Ok(out)
}

/// The paper's table with the rows of each `(table, setting)` pair's `table` standing for
/// `setting` (its own rows dropped); a `table` with no rows is an error.
pub fn paper_as(table: PaperTable, pairs: &[(String, String)]) -> Result<PaperTable> {
    for (from, _) in pairs {
        if !table.keys().any(|(s, ..)| s == from) {
            let mut settings: Vec<&str> = table.keys().map(|(s, ..)| s.as_str()).collect();
            settings.dedup();
            bail!(
                "no rows of setting `{from}` (settings: {})",
                settings.join(", ")
            );
        }
    }
    let replaced = |s: &str| pairs.iter().any(|(_, to)| to == s);
    Ok(table
        .iter()
        .filter_map(|((s, a, t), v)| {
            let setting = match pairs.iter().find(|(from, _)| from == s) {
                Some((_, to)) => to.clone(),
                None if replaced(s) => return None,
                None => s.clone(),
            };
            Some(((setting, a.clone(), t.clone()), *v))
        })
        .collect())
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

#[cfg(test)]
mod tests {
    use super::*;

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
                    dataset: 90.0,
                },
            ),
            (
                "b".to_string(),
                Reference {
                    random: -10.0,
                    expert: 10.0,
                    dataset: 10.0,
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
        assert!(md.contains("| Expert | 100.0 | 10.0 | 1 |"), "{md}");
        // (0.9 + 1.0) / 2
        assert!(
            md.contains("| Expert's dataset | 90.0 | 10.0 | 0.950 |"),
            "{md}"
        );
    }
    #[test]
    fn paper_as_puts_one_tables_rows_in_place_of_a_settings_own() {
        let key = |s: &str, a: &str| (s.to_string(), a.to_string(), "hopper".to_string());
        let table: PaperTable = [
            (key("clean", "Expert"), 2719.8),
            (key("clean", "Ours"), 1.0),
            (key("noisy", "Ours"), 2.0),
            (key("table4", "Expert"), 3548.0),
        ]
        .into_iter()
        .collect();
        let pairs = [("table4".to_string(), "clean".to_string())];
        let moved = paper_as(table.clone(), &pairs).unwrap();
        assert_eq!(moved.get(&key("clean", "Expert")), Some(&3548.0));
        assert_eq!(
            moved.get(&key("clean", "Ours")),
            None,
            "Table 1's clean rows dropped"
        );
        assert_eq!(moved.get(&key("noisy", "Ours")), Some(&2.0));
        assert_eq!(moved.len(), 2);
        assert_eq!(paper_as(table.clone(), &[]).unwrap(), table);
        let err = paper_as(table, &[("table5".into(), "clean".into())]).unwrap_err();
        assert!(
            err.to_string().contains("table5") && err.to_string().contains("table4"),
            "{err}"
        );
    }

    #[test]
    fn references_read_back_from_a_reports_csv_and_bad_ones_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("references.csv");
        std::fs::write(
            &file,
            "task,random,expert,expert_dataset\nhopper,13.1,3651.7,3654.4\n\n",
        )
        .unwrap();
        let refs = read_references(&file).unwrap();
        assert_eq!(
            refs["hopper"],
            Reference {
                random: 13.1,
                expert: 3651.7,
                dataset: 3654.4
            }
        );
        std::fs::write(&file, "task,mean\nhopper,1\n").unwrap();
        let e = read_references(&file).unwrap_err().to_string();
        assert!(e.contains("expected the header"), "{e}");
        std::fs::write(&file, "task,random,expert,expert_dataset\nhopper,1,NaN,2\n").unwrap();
        let e = read_references(&file).unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("finite"), "{e}");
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
        // Table 4 (appendix A.7's text): AEIRL best on Walker2d, HalfCheetah and Ant, PWIL on Hopper.
        let table4 = paper_as(paper, &[("table4".into(), "clean".into())]).unwrap();
        for (task, expected) in [
            ("walker2d", "aeirl"),
            ("halfcheetah", "aeirl"),
            ("ant", "aeirl"),
            ("hopper", "pwil"),
        ] {
            let best = ["gail", "wgail", "fairl", "pwil", "aeirl"]
                .into_iter()
                .max_by(|a, b| {
                    let of = |x: &str| table4[&("clean".into(), x.into(), task.into())];
                    of(a).total_cmp(&of(b))
                })
                .unwrap();
            assert_eq!(best, expected, "{task}");
        }
    }
}
