//! Command-line parsing and dispatch.

use crate::args::ConfigArgs;
use anyhow::Result;
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "aeirl",
    version,
    about = "Auto-encoding inverse reinforcement learning and its baselines"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// List every registered plugin of every family, with its default config.
    Plugins,
    /// Print the fully resolved config of the given layers.
    Config(ConfigArgs),
    /// Run a policy for some episodes and write a dataset (.npz).
    Rollout(crate::rollout::RolloutArgs),
    /// Validate a dataset and summarise it; optionally write it as a Minari dataset.
    Dataset {
        /// The dataset: an .npz, a Minari dataset folder or HDF5 file, or a D4RL HDF5 file.
        file: PathBuf,
        /// Also check that it belongs to this task.
        #[arg(long)]
        env: Option<String>,
        /// Write it as a Minari dataset under this folder (a `MINARI_DATASETS_PATH`).
        #[arg(long, value_name = "DIR")]
        export_minari: Option<PathBuf>,
        /// The Minari dataset id (default `aeirl/<task>/expert-v0`).
        #[arg(long, requires = "export_minari")]
        dataset_id: Option<String>,
        /// Replace the Minari dataset if it exists (else an existing one is refused).
        #[arg(long, requires = "export_minari")]
        overwrite: bool,
    },
    /// Train experts on the environment's reward, and collect their demonstrations.
    Expert {
        #[command(subcommand)]
        what: crate::expert::ExpertCommand,
    },
    /// Imitate demonstrations: a reward model learned adversarially (AEIRL, GAIL, ...), PWIL, or BC.
    Train(crate::train::TrainArgs),
    /// Write a trained policy as safetensors (arrays and metadata), to act with outside aeirl
    /// (`scripts/load_policy.py` loads it with numpy).
    Export(crate::export::ExportArgs),
    /// The paper's tables (Markdown, CSV) and scaled scores from a folder of runs.
    Report(aeirl_lab::report::ReportArgs),
    /// The paper's analyses of trained runs: t-SNE of the reward's latent space, reward denseness,
    /// training stability.
    Analyze {
        #[command(subcommand)]
        what: aeirl_lab::analysis::AnalyzeCommand,
    },
    /// Run a grid of training runs (worker processes, resumable), or write a Slurm array script.
    Sweep(aeirl_lab::sweep::SweepArgs),
    /// Benchmarks.
    Bench {
        #[command(subcommand)]
        what: BenchCommand,
    },
}

#[derive(Subcommand)]
enum BenchCommand {
    /// Raw mj_step rate, single-env step rate and vectorised step rate, per task.
    Env(crate::bench::BenchEnvArgs),
    /// Training throughput (env reward, configured optimiser) against the bare env-step rate.
    Train(crate::bench::BenchTrainArgs),
    /// Imitation throughput (default: AEIRL on Hopper, paper settings) against the bare env-step
    /// rate, and peak memory.
    Imitation(crate::bench::BenchImitationArgs),
    /// SAC's env steps per second with updates, the cost of a gradient step and its per-op
    /// overhead (default: Hopper, SB3's settings).
    Sac(crate::bench::BenchSacArgs),
    /// burn's Adam against the fused Adam every learner uses: time of a step, same bits or not.
    Adam(crate::bench::BenchAdamArgs),
    /// The time to read Minari datasets of growing episode counts (and the same data as .npz).
    Datasets(crate::bench::BenchDatasetsArgs),
}

/// The `aeirl` command line with `plugins` as its plugin list: parses the arguments, runs the
/// command, and turns an error into one line on stderr and exit code 2 (a run stopped by a signal:
/// where its state was saved, and 128 + the signal's number).
pub fn main_with(plugins: &[aeirl_core::registry::Plugin]) -> ExitCode {
    let outcome = crate::plugins::install(plugins).and_then(|()| run(Cli::parse().command));
    match outcome {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            if let Some(stopped) = error.downcast_ref::<aeirl_train::stop::Stopped>() {
                eprintln!("{stopped}");
                return ExitCode::from(u8::try_from(128 + stopped.signal).unwrap_or(u8::MAX));
            }
            eprintln!("error: {error:#}");
            ExitCode::from(2)
        }
    }
}

fn run(command: Command) -> Result<()> {
    crate::logging::init();
    match command {
        Command::Plugins => crate::plugins::list(),
        Command::Config(args) => {
            print!("{}", aeirl_train::config::to_toml(&args.load()?)?);
            Ok(())
        }
        Command::Rollout(args) => crate::rollout::run(&args),
        Command::Dataset {
            file,
            env,
            export_minari,
            dataset_id,
            overwrite,
        } => {
            let data = crate::rollout::check_dataset(&file, env.as_deref())?;
            match export_minari {
                Some(root) => crate::rollout::export_minari(
                    &data,
                    env.as_deref(),
                    &root,
                    dataset_id,
                    overwrite,
                ),
                None => Ok(()),
            }
        }
        Command::Expert { what } => crate::expert::run(&what),
        Command::Sweep(args) => aeirl_lab::sweep::run(&args),
        Command::Report(args) => aeirl_lab::report::run(&args),
        Command::Export(args) => crate::export::run(&args),
        Command::Analyze { what } => aeirl_lab::analysis::run(&what),
        Command::Train(args) => {
            aeirl_train::stop::catch_signals();
            crate::train::train(&args, aeirl_train::Objective::Imitation).map(|_| ())
        }
        Command::Bench { what } => match what {
            BenchCommand::Env(args) => crate::bench::env(&args),
            BenchCommand::Train(args) => crate::bench::train(&args),
            BenchCommand::Sac(args) => crate::bench::sac(&args),
            BenchCommand::Adam(args) => crate::bench::adam(&args),
            BenchCommand::Datasets(args) => crate::bench::datasets(&args),
            BenchCommand::Imitation(args) => crate::bench::imitation(&args),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use aeirl_lab::analysis::{AnalyzeCommand, denseness, latent, stability};
    use aeirl_lab::{report, sweep};

    fn parse(args: &[&str]) -> Command {
        Cli::try_parse_from(std::iter::once("aeirl").chain(args.iter().copied()))
            .unwrap()
            .command
    }

    /// The lab's options are the library's (`Default`) and the command line's (clap's defaults):
    /// the two agree, so a program that builds them and one that parses them run the same thing.
    #[test]
    fn the_command_lines_defaults_are_the_labs() {
        let Command::Report(parsed) = parse(&["report", "runs"]) else {
            panic!("report")
        };
        let built = report::ReportArgs {
            runs: vec!["runs".into()],
            ..Default::default()
        };
        assert_eq!(format!("{parsed:?}"), format!("{built:?}"));

        let Command::Sweep(parsed) = parse(&["sweep", "--config", "s.toml"]) else {
            panic!("sweep")
        };
        let built = sweep::SweepArgs {
            config: "s.toml".into(),
            ..Default::default()
        };
        assert_eq!(format!("{parsed:?}"), format!("{built:?}"));

        let Command::Analyze { what } = parse(&["analyze", "tsne", "r", "--out", "o"]) else {
            panic!("tsne")
        };
        let AnalyzeCommand::Tsne(parsed) = what else {
            panic!("tsne")
        };
        let built = latent::TsneArgs {
            runs: vec!["r".into()],
            out: "o".into(),
            ..Default::default()
        };
        assert_eq!(format!("{parsed:?}"), format!("{built:?}"));

        let what = parse(&["analyze", "denseness", "--levels", "l", "r", "--out", "o"]);
        let Command::Analyze {
            what: AnalyzeCommand::Denseness(parsed),
        } = what
        else {
            panic!("denseness")
        };
        let built = denseness::DensenessArgs {
            levels: "l".into(),
            rewards: vec!["r".into()],
            out: "o".into(),
            ..Default::default()
        };
        assert_eq!(format!("{parsed:?}"), format!("{built:?}"));

        let what = parse(&["analyze", "stability", "r", "--out", "o"]);
        let Command::Analyze {
            what: AnalyzeCommand::Stability(parsed),
        } = what
        else {
            panic!("stability")
        };
        let built = stability::StabilityArgs {
            runs: "r".into(),
            out: "o".into(),
            ..Default::default()
        };
        assert_eq!(format!("{parsed:?}"), format!("{built:?}"));
    }
}
