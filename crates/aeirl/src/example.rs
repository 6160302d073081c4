//! What `cargo run --release --example <variant>` runs: that variant on Hopper from the shipped
//! dataset with a short budget, printing evaluations as it goes, with the command line's
//! `--env`/`--config`/`--set` layers on top (`--set env.kind=Walker2d-v5`, `--env walker2d`).

use crate::args::ConfigArgs;
use crate::train::{TrainArgs, train};
use aeirl_train::Objective;
use anyhow::Result;
use clap::Parser;
use std::path::PathBuf;

#[derive(Parser)]
struct ExampleArgs {
    #[command(flatten)]
    config: ConfigArgs,
    /// Where the run is written (replaced if it exists).
    #[arg(long)]
    run_dir: Option<PathBuf>,
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

/// Trains `algo` (a file stem of `configs/algo`) with `defaults` under the command line's overrides.
pub fn main(algo: &str, defaults: &[&str]) -> Result<()> {
    crate::logging::init();
    crate::plugins::install(&crate::builtin_plugins())?;
    let args = ExampleArgs::parse_from(std::env::args());
    let mut config = args.config;
    config.algo = Some(algo.to_string());
    if config.env.is_none() {
        config.env = Some("hopper".into());
    }
    let mut sets: Vec<String> = defaults.iter().map(|s| s.to_string()).collect();
    sets.append(&mut config.sets);
    config.sets = sets;
    let run_dir = args
        .run_dir
        .unwrap_or_else(|| PathBuf::from("runs/examples").join(algo));
    if run_dir.exists() {
        std::fs::remove_dir_all(&run_dir)?;
    }
    println!(
        "{algo}: training on {} (run folder {}); evaluations follow",
        config.env.as_deref().unwrap_or("hopper"),
        run_dir.display()
    );
    let outcome = train(
        &TrainArgs {
            config,
            run_dir: Some(run_dir),
            seed: Some(args.seed),
            ..TrainArgs::default()
        },
        Objective::Imitation,
    )?;
    println!("| env steps | ground-truth return (policy mode) |");
    println!("|---|---|");
    for (steps, ret) in &outcome.evaluations {
        println!("| {steps} | {ret:.1} |");
    }
    Ok(())
}

/// The short default budget of the adversarial and PWIL examples.
pub const SHORT: &[&str] = &["train.total_steps=153600", "train.eval_every=30720"];

/// The default budget of the off-policy (SAC) examples.
pub const OFF_POLICY: &[&str] = &["train.total_steps=100000", "train.eval_every=10000"];
