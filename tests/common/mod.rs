//! Helpers shared by the tests that run the `aeirl` binary.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The repository's `configs/` folder.
pub fn config_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs")
}

/// Runs the `aeirl` binary with `args` in `dir`, with the repository's configs and default logging.
pub fn aeirl(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_aeirl"))
        .args(args)
        .current_dir(dir)
        .env("AEIRL_CONFIG_DIR", config_dir())
        .env("RUST_BACKTRACE", "1")
        .env_remove("AEIRL_LOG")
        .output()
        .expect("the aeirl binary runs")
}

/// Imitation with `algo` on InvertedPendulum-v5 in `dir`, seed 0, with the overrides `sets`; `resume`
/// continues the run in `dir`.
pub fn train_pendulum(
    algo: &str,
    dir: &Path,
    sets: Vec<String>,
    resume: bool,
) -> anyhow::Result<aeirl_train::TrainOutcome> {
    train_pendulum_seeded(algo, dir, sets, resume, 0)
}

/// [`train_pendulum`] with another seed.
pub fn train_pendulum_seeded(
    algo: &str,
    dir: &Path,
    sets: Vec<String>,
    resume: bool,
    seed: u64,
) -> anyhow::Result<aeirl_train::TrainOutcome> {
    aeirl::train::train(
        &aeirl::train::TrainArgs {
            config: aeirl::args::ConfigArgs {
                env: Some("inverted_pendulum".into()),
                algo: Some(algo.into()),
                sets,
                ..aeirl::args::ConfigArgs::default()
            },
            run_dir: Some(dir.to_path_buf()),
            resume,
            seed: Some(seed),
        },
        aeirl_train::Objective::Imitation,
    )
}
