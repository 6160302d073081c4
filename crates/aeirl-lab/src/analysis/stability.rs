//! `aeirl analyze stability RUNS_DIR`: the paper's Figure 11, the policy network's weight norm
//! (`weights/policy`) and the relative variance of its policy gradient over minibatches
//! (`grad/relative_variance`, logged when `optimizer.gradient_variance_batches` >= 2) over training.
//! One panel per task and setting, one line per algorithm: each run's values averaged in 50 bins of
//! env steps, then mean +- std over seeds.
//!
//! Writes `stability.csv`, `stability-weights.png` and `stability-variance.png`.

use super::axes;
use crate::plot::{Series, curves};
use aeirl_core::dataset::mean_std;
use anyhow::{Context, Result, bail};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

#[derive(Debug)]
#[cfg_attr(feature = "cli", derive(clap::Args))]
pub struct StabilityArgs {
    /// A folder of run folders (each with `run.json` and `metrics.csv`).
    pub runs: PathBuf,
    /// Bins of env steps per curve.
    #[cfg_attr(feature = "cli", arg(long, default_value_t = StabilityArgs::default().bins))]
    pub bins: usize,
    #[cfg_attr(feature = "cli", arg(long))]
    pub out: PathBuf,
}

impl Default for StabilityArgs {
    fn default() -> Self {
        Self {
            runs: PathBuf::new(),
            bins: 50,
            out: PathBuf::new(),
        }
    }
}

pub const WEIGHTS: &str = "weights/policy";
pub const VARIANCE: &str = "grad/relative_variance";

/// One run's (env steps, weight norm, relative gradient variance) rows.
pub struct RunSeries {
    /// "`<task> <clean|noisy>`".
    pub panel: String,
    pub algo: String,
    pub rows: Vec<[f64; 3]>,
}

/// Reads every run under `dir` whose metrics have both columns; names the ones skipped.
pub fn collect(dir: &Path) -> Result<Vec<RunSeries>> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("cannot read {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("run.json").is_file() && p.join("metrics.csv").is_file())
        .collect();
    paths.sort();
    let mut out = Vec::new();
    for p in paths {
        let axes = match axes(&p) {
            Ok(a) => a,
            Err(e) => {
                tracing::warn!("{e:#}; skipped");
                continue;
            }
        };
        let cols = aeirl_train::metrics::read_columns(
            &p.join("metrics.csv"),
            &["env_steps", WEIGHTS, VARIANCE],
        );
        let rows = match cols {
            Ok(rows) if !rows.is_empty() => rows,
            Ok(_) => {
                tracing::warn!("{}: metrics.csv has no rows yet; skipped", p.display());
                continue;
            }
            Err(e) => {
                tracing::warn!(
                    "{e:#} (TRPO logs {VARIANCE} with --set optimizer.gradient_variance_batches=8); skipped"
                );
                continue;
            }
        };
        let setting = match axes.get("noise") {
            Some(n) if n != "clean" => "noisy",
            _ => "clean",
        };
        out.push(RunSeries {
            panel: format!(
                "{} {setting}",
                axes.get("env").map(String::as_str).unwrap_or("?")
            ),
            algo: axes.get("algo").cloned().unwrap_or_else(|| "?".into()),
            rows: rows.into_iter().map(|r| [r[0], r[1], r[2]]).collect(),
        });
    }
    Ok(out)
}

/// (panel, algo) -> bin -> (the bin's centre in env steps, one mean per run).
pub type Binned = BTreeMap<(String, String), BTreeMap<usize, (f64, Vec<f64>)>>;

/// (panel, algo, bin) -> per-run bin means of column `col` (1: weights, 2: variance), with the bin's
/// centre in env steps.
pub fn binned(runs: &[RunSeries], bins: usize, col: usize) -> Binned {
    let max_steps = runs
        .iter()
        .flat_map(|r| r.rows.iter().map(|x| x[0]))
        .fold(0.0, f64::max);
    let width = (max_steps / bins.max(1) as f64).max(1.0);
    let mut out = Binned::new();
    for r in runs {
        let mut per_bin: BTreeMap<usize, Vec<f64>> = BTreeMap::new();
        for x in &r.rows {
            let b = ((x[0] / width) as usize).min(bins.max(1) - 1);
            per_bin.entry(b).or_default().push(x[col]);
        }
        let entry = out.entry((r.panel.clone(), r.algo.clone())).or_default();
        for (b, v) in per_bin {
            let slot = entry
                .entry(b)
                .or_insert(((b as f64 + 0.5) * width, Vec::new()));
            slot.1.push(mean_std(&v).0);
        }
    }
    out
}

fn panels(data: &Binned) -> Vec<(String, Vec<Series>)> {
    let mut by_panel: BTreeMap<String, Vec<Series>> = BTreeMap::new();
    for ((panel, algo), bins) in data {
        by_panel.entry(panel.clone()).or_default().push(Series {
            label: algo.clone(),
            points: crate::plot::std_band(bins.values().map(|(x, v)| {
                let (m, s) = mean_std(v);
                (*x, m, s)
            })),
        });
    }
    by_panel.into_iter().collect()
}

pub fn run(args: &StabilityArgs) -> Result<()> {
    let runs = collect(&args.runs)?;
    if runs.is_empty() {
        bail!(
            "no run in {} has {WEIGHTS} and {VARIANCE} in its metrics.csv",
            args.runs.display()
        );
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let (weights, variance) = (binned(&runs, args.bins, 1), binned(&runs, args.bins, 2));
    let mut rows = vec![
        "panel,algorithm,env_steps,weights_mean,weights_std,variance_mean,variance_std,seeds"
            .to_string(),
    ];
    for (key, bins) in &weights {
        for (b, (x, w)) in bins {
            let v = &variance[key][b].1;
            let ((wm, ws), (vm, vs)) = (mean_std(w), mean_std(v));
            rows.push(format!(
                "{},{},{x},{wm},{ws},{vm},{vs},{}",
                key.0,
                key.1,
                w.len()
            ));
        }
    }
    std::fs::write(args.out.join("stability.csv"), rows.join("\n") + "\n")?;
    curves(&panels(&weights), "env steps", "policy weight norm")
        .save(&args.out.join("stability-weights.png"))?;
    curves(
        &panels(&variance),
        "env steps",
        "relative policy-gradient variance",
    )
    .save(&args.out.join("stability-variance.png"))?;
    // Each algorithm's variance and weight norm averaged over training, per panel: the figure's
    // claim as numbers.
    let mut summary = vec![
        "panel,algorithm,runs,mean_relative_variance,mean_weight_norm,final_weight_norm"
            .to_string(),
    ];
    for (key, bins) in &variance {
        let all: Vec<f64> = bins.values().flat_map(|(_, v)| v.iter().copied()).collect();
        let w = &weights[key];
        let w_all: Vec<f64> = w.values().flat_map(|(_, v)| v.iter().copied()).collect();
        let w_last = w.values().last().map_or(f64::NAN, |(_, v)| mean_std(v).0);
        let count = runs
            .iter()
            .filter(|r| r.panel == key.0 && r.algo == key.1)
            .count();
        summary.push(format!(
            "{},{},{count},{:.4e},{:.3},{w_last:.3}",
            key.0,
            key.1,
            mean_std(&all).0,
            mean_std(&w_all).0
        ));
    }
    std::fs::write(
        args.out.join("stability-summary.csv"),
        summary.join("\n") + "\n",
    )?;
    println!("{}", summary.join("\n"));
    println!(
        "wrote {}, stability-weights.png and stability-variance.png",
        args.out.join("stability.csv").display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_are_binned_then_averaged_over_seeds() {
        let run = |algo: &str, scale: f64| RunSeries {
            panel: "hopper clean".into(),
            algo: algo.into(),
            rows: (1..=4)
                .map(|i| [i as f64 * 25.0, scale * i as f64, scale])
                .collect(),
        };
        // Two bins of 50 steps: rows at 25 (bin 0), 50, 75 (bin 1), 100 (clamped into bin 1).
        let b = binned(&[run("a", 1.0), run("a", 3.0), run("b", 2.0)], 2, 1);
        let a = &b[&("hopper clean".into(), "a".into())];
        assert_eq!(a[&0], (25.0, vec![1.0, 3.0]));
        assert_eq!(a[&1], (75.0, vec![3.0, 9.0]));
        let p = panels(&b);
        assert_eq!(p.len(), 1);
        assert_eq!(p[0].1[0].points[0], (25.0, 2.0, 1.0, 3.0));
    }
}
