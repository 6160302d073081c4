//! `aeirl analyze denseness --levels RUN REWARD_RUN...`: the paper's Figure 5. Trajectories of `--count`
//! policy levels, from random to expert (the snapshots of a training run made with
//! `train.snapshot_every`, the paper's "trajectories saved every 100 iterations"), are scored by each
//! run's final learned reward. A trajectory's score is its per-step mean (the paper normalises by
//! length), a level's score the mean over its `--episodes` sampled episodes, scaled so that the uniform
//! random policy's trajectories score 0 and the (clean) demonstrations score 1. Levels are ordered by
//! ground-truth return; a denser reward rises more steadily across them.
//!
//! Writes `denseness.csv` (per level: snapshot, return, scaled return, each reward's scaled score),
//! `denseness-summary.csv` (per reward: random and expert scores, Spearman rank correlation of the
//! scaled score with the return over levels) and `denseness.png`.

use super::{TrainedRun, load_run};
use crate::plot::{Series, curves};
use aeirl_core::RandomPolicy;
use aeirl_core::Transitions;
use aeirl_core::dataset::{Dataset, mean_std};
use aeirl_train::episodes::collect;
use anyhow::{Context, Result, bail, ensure};
use std::path::{Path, PathBuf};

#[derive(Debug)]
#[cfg_attr(feature = "cli", derive(clap::Args))]
pub struct DensenessArgs {
    /// A run folder with `snapshots/` (trained with `--set train.snapshot_every=N`).
    #[cfg_attr(feature = "cli", arg(long))]
    pub levels: PathBuf,
    /// Run folders of the learned rewards to score with.
    #[cfg_attr(feature = "cli", arg(required = true))]
    pub rewards: Vec<PathBuf>,
    /// Policy levels, spread evenly over the snapshots (first and last included).
    #[cfg_attr(feature = "cli", arg(long, default_value_t = DensenessArgs::default().count))]
    pub count: usize,
    /// Sampled episodes per level (and of the random policy).
    #[cfg_attr(feature = "cli", arg(long, default_value_t = DensenessArgs::default().episodes))]
    pub episodes: usize,
    #[cfg_attr(feature = "cli", arg(long, default_value_t = DensenessArgs::default().seed))]
    pub seed: u64,
    #[cfg_attr(feature = "cli", arg(long))]
    pub out: PathBuf,
}

impl Default for DensenessArgs {
    fn default() -> Self {
        Self {
            levels: PathBuf::new(),
            rewards: Vec::new(),
            count: 50,
            episodes: 5,
            seed: 0,
            out: PathBuf::new(),
        }
    }
}

/// The snapshot folders of a run, in order of env steps.
pub fn snapshots(run: &Path) -> Result<Vec<PathBuf>> {
    let dir = run.join(aeirl_train::run_dir::SNAPSHOTS_DIR);
    let mut out: Vec<PathBuf> = std::fs::read_dir(&dir)
        .with_context(|| {
            format!(
                "{} has no snapshots: train it with --set train.snapshot_every=N",
                run.display()
            )
        })?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join(aeirl_train::checkpoint::STATE_FILE).is_file())
        .collect();
    out.sort();
    Ok(out)
}

/// `count` indices spread evenly over `0..n`, first and last included.
pub fn spread(n: usize, count: usize) -> Vec<usize> {
    if count >= n {
        return (0..n).collect();
    }
    if count == 1 {
        return vec![n - 1];
    }
    let mut out: Vec<usize> = (0..count)
        .map(|k| ((k as f64) * (n - 1) as f64 / (count - 1) as f64).round() as usize)
        .collect();
    out.dedup();
    out
}

/// The mean over episodes of each episode's per-step learned reward. `data` is of the bare task;
/// a run that learned with absorbing states (`imitation.absorbing`) scores it as its learner saw
/// it, with the indicator dimension, and only at the episode's real states (not the absorbing
/// state that follows a termination).
pub fn per_step_score(run: &mut TrainedRun, data: &Dataset) -> Result<f64> {
    ensure!(!data.is_empty(), "no trajectories to score");
    let absorbing = run.loaded.config.imitation.absorbing;
    let wrapped;
    let data = if absorbing {
        wrapped = aeirl_train::absorbing::dataset(data);
        &wrapped
    } else {
        data
    };
    let mut scores = Vec::new();
    for span in data.episodes() {
        let rows = Transitions::from_dataset(data, span.start..span.end);
        // (log pi(a|s) under the run's policy, for a model that reads it: AIRL.)
        let r = aeirl_core::reward::score(
            run.loaded.reward.as_mut(),
            &rows,
            run.loaded.learner.policy(),
        )?;
        let real: Vec<f64> = r
            .iter()
            .enumerate()
            .filter(|&(i, _)| !absorbing || !aeirl_core::absorbing::is_state(rows.observation(i)))
            .map(|(_, &x)| x as f64)
            .collect();
        scores.push(real.iter().sum::<f64>() / real.len().max(1) as f64);
    }
    let (m, _) = mean_std(&scores);
    ensure!(
        m.is_finite(),
        "{}: the learned reward is not finite",
        run.dir.display()
    );
    Ok(m)
}

/// Spearman's rank correlation (average ranks for ties).
pub fn spearman(a: &[f64], b: &[f64]) -> f64 {
    fn ranks(v: &[f64]) -> Vec<f64> {
        let mut order: Vec<usize> = (0..v.len()).collect();
        order.sort_by(|&i, &j| v[i].total_cmp(&v[j]));
        let mut r = vec![0.0; v.len()];
        let mut i = 0;
        while i < order.len() {
            let mut j = i;
            while j + 1 < order.len() && v[order[j + 1]] == v[order[i]] {
                j += 1;
            }
            for &k in &order[i..=j] {
                r[k] = (i + j) as f64 / 2.0;
            }
            i = j + 1;
        }
        r
    }
    let (ra, rb) = (ranks(a), ranks(b));
    let (ma, mb) = (mean_std(&ra).0, mean_std(&rb).0);
    let cov: f64 = ra.iter().zip(&rb).map(|(x, y)| (x - ma) * (y - mb)).sum();
    let va: f64 = ra.iter().map(|x| (x - ma).powi(2)).sum();
    let vb: f64 = rb.iter().map(|y| (y - mb).powi(2)).sum();
    cov / (va * vb).sqrt().max(1e-300)
}

/// One policy level: its snapshot, episodes and return.
struct Level {
    name: String,
    data: Dataset,
    ret: f64,
}

pub fn run(args: &DensenessArgs) -> Result<()> {
    ensure!(
        args.episodes >= 1 && args.count >= 2,
        "--episodes must be at least 1 and --count at least 2"
    );
    let all = snapshots(&args.levels)?;
    if all.len() < 2 {
        bail!(
            "{} holds {} snapshots; at least 2 are needed",
            args.levels.display(),
            all.len()
        );
    }
    let chosen = spread(all.len(), args.count);
    if chosen.len() < args.count {
        tracing::warn!(
            "{} holds {} snapshots: using all of them (asked for {})",
            args.levels.display(),
            all.len(),
            args.count
        );
    }
    // The levels' task, from the first snapshot's config, before any rollout.
    let task = aeirl_train::load_policy(&all[0])?
        .0
        .env
        .build()?
        .spec()
        .id
        .clone();
    let mut runs: Vec<TrainedRun> = args
        .rewards
        .iter()
        .map(|d| load_run(d))
        .collect::<Result<_>>()?;
    let mut labels: Vec<String> = Vec::new();
    for r in &runs {
        let mut l = r.label.clone();
        if labels.contains(&l) {
            l = format!(
                "{l} {}",
                r.dir.file_name().unwrap_or_default().to_string_lossy()
            );
        }
        labels.push(l);
    }

    // The levels' trajectories.
    let bar = aeirl_train::progress::bar(chosen.len() as u64, "policy levels");
    for r in &runs {
        ensure!(
            r.loaded.spec.id == task,
            "{} is a {} run, but the levels are {task}",
            r.dir.display(),
            r.loaded.spec.id
        );
    }
    let mut levels = Vec::new();
    for (k, &i) in chosen.iter().enumerate() {
        let (config, mut optimizer) = aeirl_train::load_policy(&all[i])?;
        let mut env = config.build_env()?;
        let data = collect(
            env.as_mut(),
            optimizer.policy(),
            "policy",
            false,
            args.episodes,
            args.seed + 1000 * k as u64,
            |_, _| {},
        );
        let ret = mean_std(&data.metadata.episode_returns).0;
        levels.push(Level {
            name: all[i]
                .file_name()
                .unwrap_or_default()
                .to_string_lossy()
                .into(),
            data,
            ret,
        });
        bar.inc(1);
    }
    bar.finish_and_clear();
    levels.sort_by(|a, b| a.ret.total_cmp(&b.ret));

    // References, in the bare task (as the levels are): the uniform random policy and the clean
    // demonstrations.
    let first = &runs[0];
    let mut task_env = first.loaded.config.env.build()?;
    let task_spec = task_env.spec().clone();
    let mut random_policy = RandomPolicy::new(&task_spec.action_space, args.seed);
    let random = collect(
        task_env.as_mut(),
        &mut random_policy,
        "random",
        false,
        args.episodes,
        args.seed + 999_999,
        |_, _| {},
    );
    let mut clean = first.loaded.config.imitation.clone();
    clean.noise = Default::default();
    clean.absorbing = false;
    let expert = clean.demonstrations(
        &task_spec,
        &aeirl_train::config::default_dir(),
        first.loaded.config.seed,
    )?;
    let (ret_random, ret_expert) = (
        mean_std(&random.metadata.episode_returns).0,
        mean_std(&expert.episode_returns()).0,
    );

    let mut columns: Vec<Vec<f64>> = Vec::new();
    let mut summary = vec!["reward,run,random_score,expert_score,spearman_with_return".to_string()];
    let returns: Vec<f64> = levels.iter().map(|l| l.ret).collect();
    for (run, label) in runs.iter_mut().zip(&labels) {
        let (s_random, s_expert) = (per_step_score(run, &random)?, per_step_score(run, &expert)?);
        ensure!(
            (s_expert - s_random).abs() > 1e-9 * s_expert.abs().max(s_random.abs()).max(1e-12),
            "{label}: the reward scores the random policy and the demonstrations alike ({s_random} and {s_expert}); nothing to scale by",
        );
        let scaled: Vec<f64> = levels
            .iter()
            .map(|l| {
                per_step_score(run, &l.data).map(|s| crate::report::scaled(s, s_random, s_expert))
            })
            .collect::<Result<_>>()?;
        let rho = spearman(&scaled, &returns);
        summary.push(format!(
            "{label},{},{s_random},{s_expert},{rho:.4}",
            run.dir.display()
        ));
        tracing::info!(
            reward = %label,
            "random {s_random:.4}, expert {s_expert:.4}; Spearman with the return over levels {rho:.3}"
        );
        columns.push(scaled);
    }

    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let mut rows = vec![format!(
        "level,snapshot,return,scaled_return,{}",
        labels.join(",")
    )];
    for (k, l) in levels.iter().enumerate() {
        let mut row = format!(
            "{k},{},{},{}",
            l.name,
            l.ret,
            crate::report::scaled(l.ret, ret_random, ret_expert)
        );
        for c in &columns {
            row.push_str(&format!(",{}", c[k]));
        }
        rows.push(row);
    }
    let table = rows.join("\n") + "\n";
    std::fs::write(args.out.join("denseness.csv"), &table)?;
    std::fs::write(
        args.out.join("denseness-summary.csv"),
        summary.join("\n") + "\n",
    )?;
    figure(&table, &task)?.save(&args.out.join("denseness.png"))?;
    println!("{}", summary.join("\n"));
    println!(
        "wrote {}, denseness-summary.csv and denseness.png",
        args.out.join("denseness.csv").display()
    );
    Ok(())
}

/// The figure of a `denseness.csv` (`level,snapshot,return,scaled_return,<reward>...`): each
/// reward's scaled per-step score over the levels, and the levels' scaled return, in one panel
/// titled by `task`. `aeirl analyze denseness` draws its figure from the file it wrote, so `aeirl
/// analyze replot` redraws the same figure from a committed file.
pub fn figure(csv: &str, task: &str) -> Result<crate::plot::Figure> {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    ensure!(
        header.len() > 4 && header[..4] == ["level", "snapshot", "return", "scaled_return"],
        "not a denseness.csv: its header does not start with level,snapshot,return,scaled_return"
    );
    let labels = &header[4..];
    let mut columns = vec![Vec::new(); labels.len() + 1];
    for (i, line) in lines.enumerate() {
        let fields: Vec<&str> = line.split(',').collect();
        ensure!(
            fields.len() == header.len(),
            "denseness.csv line {}: {} fields, the header has {}",
            i + 2,
            fields.len(),
            header.len()
        );
        let k = i as f64;
        for (c, v) in columns.iter_mut().zip(fields[3..].iter()) {
            let v: f64 = v
                .parse()
                .with_context(|| format!("denseness.csv line {}: `{v}` is not a number", i + 2))?;
            c.push((k, v, 0.0));
        }
    }
    let scaled_return = columns.remove(0);
    let mut series: Vec<Series> = labels
        .iter()
        .zip(columns)
        .map(|(label, c)| Series {
            label: label.to_string(),
            points: crate::plot::std_band(c),
        })
        .collect();
    series.push(Series {
        label: "ground-truth return".into(),
        points: crate::plot::std_band(scaled_return),
    });
    Ok(curves(
        &[(format!("{task} policy levels"), series)],
        "level (by return)",
        "scaled per-step reward",
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levels_spread_over_the_snapshots() {
        assert_eq!(spread(101, 5), vec![0, 25, 50, 75, 100]);
        assert_eq!(spread(3, 50), vec![0, 1, 2]);
        assert_eq!(spread(10, 2), vec![0, 9]);
    }

    #[test]
    fn spearman_is_rank_correlation() {
        let a = [1.0, 2.0, 3.0, 4.0];
        assert!((spearman(&a, &[10.0, 20.0, 30.0, 1000.0]) - 1.0).abs() < 1e-12);
        assert!((spearman(&a, &[4.0, 3.0, 2.0, 1.0]) + 1.0).abs() < 1e-12);
        // Hand-computed: ranks (0,1,2,3) vs (1,0,3,2): 1 - 6*4/(4*15) = 0.6.
        assert!((spearman(&a, &[2.0, 1.0, 4.0, 3.0]) - 0.6).abs() < 1e-12);
    }
}
