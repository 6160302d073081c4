//! `aeirl bench sac`: SAC's env steps per second and the cost of its gradient step.

use super::training::timed_training;
use crate::args::ConfigArgs;
use aeirl_core::{Learner, Transitions};
use aeirl_train::Objective;
use anyhow::{Context, Result, bail, ensure};
use clap::Args;
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use std::time::{Duration, Instant};

#[derive(Args, Debug)]
pub struct BenchSacArgs {
    /// The task (and any config layers: --config, --set optimizer.hidden=[64, 64], ...).
    #[command(flatten)]
    pub config: ConfigArgs,
    /// Env steps with updates to time, after the 10k random warm-up steps.
    #[arg(long, default_value_t = 5_000)]
    pub steps: u64,
    /// Rounds of the gradient step alone, each a block of about 0.2 s of steps followed by a
    /// measurement of the core's FMA peak (0 skips it).
    #[arg(long, default_value_t = 15)]
    pub rounds: usize,
}

/// SAC's multiply-adds per gradient step, per minibatch row: the actor forward on s and s'
/// (4 passes with its backward), the twin critics forward on (s, a), their targets on s', their
/// backward (12 passes together with the actor loss's forward and input-gradient pass).
fn sac_macs_per_row(obs: usize, act: usize, hidden: &[usize]) -> f64 {
    let macs = |sizes: Vec<usize>| -> f64 { sizes.windows(2).map(|w| (w[0] * w[1]) as f64).sum() };
    let mut actor = vec![obs];
    actor.extend(hidden);
    actor.push(2 * act);
    let mut critic = vec![obs + act];
    critic.extend(hidden);
    critic.push(1);
    4.0 * macs(actor) + 12.0 * macs(critic)
}

/// One timed SAC run of `aeirl bench sac`.
struct SacTiming {
    task: String,
    hidden: Vec<usize>,
    batch: usize,
    obs_dim: usize,
    act_dim: usize,
    /// Env steps per second after the warm-up, updates included.
    rate: f64,
    /// Milliseconds per gradient step (its minibatch's relabelling included).
    ms: f64,
}

/// Trains SAC for `warm + steps` env steps and times the part after the warm-up.
fn time_sac(config: &ConfigArgs, warm: u64, steps: u64) -> Result<SacTiming> {
    let dir = tempfile::tempdir()?;
    let (outcome, spec, _) =
        timed_training(config, warm + steps, Objective::Environment, dir.path())?;
    let resolved: toml::Table = toml::from_str(&std::fs::read_to_string(
        outcome.run_dir.join("config.toml"),
    )?)?;
    let opt = resolved["optimizer"]
        .as_table()
        .context("an [optimizer] table")?;
    let hidden: Vec<usize> = opt["hidden"]
        .as_array()
        .context("a list of widths")?
        .iter()
        .map(|w| w.as_integer().unwrap_or(0) as usize)
        .collect();
    let batch = opt["batch_size"].as_integer().unwrap_or(0) as usize;
    // The clock from every row; the updates from the rows after the warm-up (the only ones with
    // the column filled in).
    let metrics = outcome.run_dir.join("metrics.csv");
    let clock = aeirl_train::metrics::read_columns(&metrics, &["env_steps", "wall_seconds"])?;
    let updates =
        aeirl_train::metrics::read_columns(&metrics, &["env_steps", "time/policy_update"])?;
    let at_warm = clock.iter().find(|r| r[0] as u64 >= warm);
    let (Some(at_warm), Some(last)) = (at_warm, clock.last()) else {
        anyhow::bail!("no metrics rows after the warm-up: pass more --steps");
    };
    let steps = last[0] - at_warm[0];
    ensure!(
        steps > 0.0,
        "no metrics rows after the warm-up: pass more --steps"
    );
    let updates: f64 = updates
        .iter()
        .filter(|r| r[0] > at_warm[0])
        .map(|r| r[1])
        .sum();
    Ok(SacTiming {
        task: spec.id.clone(),
        hidden,
        batch,
        obs_dim: spec.observation_space.dim(),
        act_dim: spec.action_space.dim(),
        rate: steps / (last[1] - at_warm[1]),
        ms: updates / steps * 1e3,
    })
}

/// A minibatch of `rows` random transitions (standard normal observations and rewards, actions in
/// [-1, 1], nothing terminal): the gradient step's products have the same shapes whatever the values.
fn random_minibatch(obs_dim: usize, act_dim: usize, rows: usize, seed: u64) -> Transitions {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let mut normal = |n: usize| -> Vec<f32> {
        (0..n)
            .map(|_| StandardNormal.sample(&mut rng))
            .collect::<Vec<f32>>()
    };
    let observations = normal(rows * obs_dim);
    let next_observations = normal(rows * obs_dim);
    let rewards = normal(rows);
    let actions = normal(rows * act_dim).iter().map(|a| a.tanh()).collect();
    Transitions {
        obs_dim,
        act_dim,
        observations,
        actions,
        next_observations,
        rewards,
        terminated: vec![false; rows],
        truncated: vec![false; rows],
        ..Transitions::new(obs_dim, act_dim)
    }
}

/// One round of [`alone`]: the milliseconds of a gradient step in its block and the FMA peak
/// measured right after it.
struct Round {
    ms: f64,
    peak: f64,
}

/// The gradient step alone: SAC built from `config`, stepped on one fixed random minibatch, in
/// `rounds` rounds that each time a block of about 0.2 s of gradient steps and then measure the
/// core's `isa` FMA peak for about 0.1 s. A round's share divides its step's rate by the peak
/// measured beside it, so a host whose speed moves (other guests on the same physical core) moves
/// both halves alike, which a peak measured minutes away from the steps does not.
fn alone(config: &ConfigArgs, isa: &str, rounds: usize) -> Result<Vec<Round>> {
    let loaded = config.load()?;
    let spec = loaded.build_env()?.spec().clone();
    let optimizer = loaded
        .optimizer
        .as_ref()
        .context("an [optimizer] section")?;
    let Learner::OffPolicy(mut sac) = optimizer.build(&spec, loaded.seed)? else {
        bail!("`aeirl bench sac` times an off-policy learner, and optimizer.kind is on-policy");
    };
    let rows = sac.schedule().batch_size;
    let batch = random_minibatch(
        spec.observation_space.dim(),
        spec.action_space.dim(),
        rows,
        loaded.seed,
    );
    // Buffers grown, caches warm, and the block's length calibrated to about 0.2 s.
    for _ in 0..10 {
        sac.update_batch(&batch)?;
    }
    let start = Instant::now();
    let mut block = 0usize;
    while start.elapsed() < Duration::from_millis(200) {
        sac.update_batch(&batch)?;
        block += 1;
    }
    let mut out = Vec::with_capacity(rounds);
    for _ in 0..rounds {
        let t = Instant::now();
        for _ in 0..block {
            sac.update_batch(&batch)?;
        }
        let ms = t.elapsed().as_secs_f64() * 1e3 / block as f64;
        let Some(peak) = crate::fma_peak::measure_isa(isa, 0.1, 1) else {
            bail!("this CPU has no {isa} FMA to measure");
        };
        out.push(Round {
            ms,
            peak: peak.gflops,
        });
    }
    Ok(out)
}

/// The median of `values` (the mean of the middle two for an even count).
fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    match n {
        0 => f64::NAN,
        _ if n % 2 == 1 => values[n / 2],
        _ => (values[n / 2 - 1] + values[n / 2]) / 2.0,
    }
}

/// `aeirl bench sac`: SAC's env steps per second with one gradient step each (after the warm-up),
/// the milliseconds of a gradient step, how much of it is per-op overhead (the same run with 4-4
/// hidden layers has the same ops at no arithmetic to speak of), and the arithmetic rate of the
/// gradient step beside the core's measured FMA peak ([`crate::fma_peak`]) for the vector width
/// this build's matmuls use on this CPU, measured before and after the timed run (the share is of
/// their mean).
pub fn sac(args: &BenchSacArgs) -> Result<()> {
    let mut base = args.config.clone();
    if base.env.is_none() {
        base.env = Some("hopper".into());
    }
    base.sets.splice(
        0..0,
        [
            "optimizer.kind=sac".to_string(),
            "optimizer.learning_starts=10000".to_string(),
            "train.log_every=1000".to_string(),
        ],
    );
    let warm = 10_000u64;
    let peaks = crate::fma_peak::measure(0.3, 3);
    let isa = aeirl_nn::matmul_isa();
    println!(
        "machine: {}; threads: {}; FMA peak of one core: {}",
        aeirl_lab::provenance::machine(),
        std::env::var("RAYON_NUM_THREADS")
            .unwrap_or_else(|_| "all (RAYON_NUM_THREADS unset)".into()),
        peaks
            .iter()
            .map(|p| format!("{:.1} GFLOP/s ({})", p.gflops, p.isa))
            .collect::<Vec<_>>()
            .join(", ")
    );
    println!(
        "| task | hidden | batch | env steps/s with updates | ms per gradient step | GFLOP/s | of the {isa} peak | per-op overhead ms (4-4 net) |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    let t = time_sac(&base, warm, args.steps)?;
    // The peak again once the timed run is over: on a shared host it moves, and the share is only
    // as good as the peak it divides by.
    let after = crate::fma_peak::measure(0.3, 3);
    let mut tiny = base.clone();
    tiny.sets.push("optimizer.hidden=[4, 4]".into());
    let overhead = time_sac(&tiny, warm, args.steps)?.ms;
    let flops = sac_macs_per_row(t.obs_dim, t.act_dim, &t.hidden) * t.batch as f64 * 2.0;
    let gflops = flops / (t.ms * 1e-3) / 1e9;
    let peak_of =
        |peaks: &[crate::fma_peak::Peak]| peaks.iter().find(|p| p.isa == isa).map(|p| p.gflops);
    let of_peak = match (peak_of(&peaks), peak_of(&after)) {
        (Some(before), Some(after)) => {
            let mean = (before + after) / 2.0;
            format!(
                "{:.0}% (of {mean:.1}: {before:.1} before, {after:.1} after)",
                100.0 * gflops / mean
            )
        }
        _ => "-".into(),
    };
    let widths: Vec<String> = t.hidden.iter().map(|w| w.to_string()).collect();
    println!(
        "| {} | {} | {} | {:.0} | {:.2} | {gflops:.1} | {of_peak} | {overhead:.2} |",
        t.task,
        widths.join("-"),
        t.batch,
        t.rate,
        t.ms
    );
    if args.rounds > 0 && isa != "scalar" {
        let rounds = alone(&base, isa, args.rounds)?;
        let mut shares: Vec<f64> = rounds
            .iter()
            .map(|r| flops / (r.ms * 1e-3) / 1e9 / r.peak)
            .collect();
        let mut ms: Vec<f64> = rounds.iter().map(|r| r.ms).collect();
        let mut peaks: Vec<f64> = rounds.iter().map(|r| r.peak).collect();
        let (lo, hi) = shares
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &s| {
                (lo.min(s), hi.max(s))
            });
        println!();
        println!(
            "The gradient step alone (one fixed random minibatch of {}), {} rounds of about 0.2 s of steps, each followed by the {isa} FMA peak:",
            t.batch,
            rounds.len()
        );
        println!(
            "| ms per gradient step (median) | GFLOP/s (median) | FMA peak beside it (median) | share of the peak beside it: median | lowest | highest |"
        );
        println!("|---|---|---|---|---|---|");
        let ms_median = median(&mut ms);
        println!(
            "| {ms_median:.2} | {:.1} | {:.1} | {:.0}% | {:.0}% | {:.0}% |",
            flops / (ms_median * 1e-3) / 1e9,
            median(&mut peaks),
            100.0 * median(&mut shares),
            100.0 * lo,
            100.0 * hi
        );
    }
    Ok(())
}
