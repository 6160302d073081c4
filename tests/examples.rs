//! Every `cargo run --example <variant>` runs, with the command line's overrides (a tiny budget and
//! another task here), and prints its evaluation table.

use std::path::PathBuf;
use std::process::Command;

fn example(name: &str) -> PathBuf {
    // target/<profile>/deps/examples-<hash> -> target/<profile>/examples/<name>
    let exe = std::env::current_exe().unwrap();
    exe.parent()
        .unwrap()
        .parent()
        .unwrap()
        .join("examples")
        .join(name)
}

/// Runs one example on InvertedPendulum with a tiny budget and checks its evaluation table.
fn runs_with_overrides(name: &str, dir: &std::path::Path, sets: &[&str]) {
    let config_dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../configs");
    let bin = example(name);
    assert!(bin.is_file(), "{} is built by cargo test", bin.display());
    let mut command = Command::new(&bin);
    command
        .current_dir(dir)
        .env("AEIRL_CONFIG_DIR", &config_dir)
        .args(["--env", "inverted_pendulum"])
        .args(["--set", "train.eval_episodes=1"]);
    for set in sets {
        command.args(["--set", set]);
    }
    let out = command.output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{name}: {}\n{stdout}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("InvertedPendulum-v5") && stdout.contains("| env steps |"),
        "{name} prints its evaluations:\n{stdout}"
    );
    assert!(
        dir.join("runs/examples")
            .join(name.replace('_', "-"))
            .is_dir()
    );
}

#[test]
fn every_example_runs_with_overrides() {
    let dir = tempfile::tempdir().unwrap();
    for name in [
        "aeirl",
        "aeirl_vae",
        "aeirl_exp",
        "aeirl_sigmoid",
        "aeirl_state_only",
        "gail",
        "wgail",
        "fairl",
        "airl",
        "pwil",
        "bc",
    ] {
        runs_with_overrides(
            name,
            dir.path(),
            &[
                "train.total_steps=2048",
                "optimizer.steps_per_update=512",
                "imitation.bc.iterations=200",
                "imitation.bc.eval_every=100",
            ],
        );
    }
    for name in ["aeirl_sac", "gail_sac"] {
        runs_with_overrides(
            name,
            dir.path(),
            &[
                "train.total_steps=700",
                "train.eval_every=350",
                "optimizer.learning_starts=500",
                "optimizer.hidden=[16, 16]",
            ],
        );
    }
}

#[test]
fn the_library_example_trains_through_the_builder() {
    let dir = tempfile::tempdir().unwrap();
    let config_dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../configs");
    let out = Command::new(example("library"))
        .current_dir(dir.path())
        .env("AEIRL_CONFIG_DIR", &config_dir)
        .args([
            "inverted_pendulum",
            "train.total_steps=6144",
            "train.eval_every=3072",
            "train.eval_episodes=1",
        ])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}\n{stdout}",
        String::from_utf8_lossy(&out.stderr)
    );
    // The evaluation before the first update, then one every 3072 env steps.
    let evaluations: Vec<&str> = stdout
        .lines()
        .filter(|l| l.contains("env steps: ground-truth return"))
        .collect();
    assert!(evaluations.len() >= 3, "{stdout}");
    assert!(evaluations[0].starts_with("0 env steps"), "{stdout}");
    let run = dir.path().join("runs/examples/library");
    for file in ["config.toml", "eval.csv", "metrics.csv", "checkpoint"] {
        assert!(run.join(file).exists(), "{file} in the run folder");
    }
    let config = std::fs::read_to_string(run.join("config.toml")).unwrap();
    assert!(config.contains("InvertedPendulum-v5"), "{config}");
    assert!(
        config.contains("autoencoder"),
        "AEIRL's score network: {config}"
    );
}
