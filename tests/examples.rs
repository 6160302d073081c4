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

#[test]
fn every_example_runs_with_overrides() {
    let dir = tempfile::tempdir().unwrap();
    let config_dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../configs");
    for name in [
        "aeirl",
        "aeirl_vae",
        "aeirl_exp",
        "aeirl_sigmoid",
        "gail",
        "wgail",
        "fairl",
        "airl",
        "pwil",
        "bc",
    ] {
        let bin = example(name);
        assert!(bin.is_file(), "{} is built by cargo test", bin.display());
        let out = Command::new(&bin)
            .current_dir(dir.path())
            .env("AEIRL_CONFIG_DIR", &config_dir)
            .args(["--env", "inverted_pendulum"])
            .args(["--set", "train.total_steps=2048"])
            .args(["--set", "optimizer.steps_per_update=512"])
            .args(["--set", "train.eval_episodes=1"])
            .args(["--set", "imitation.bc.iterations=200"])
            .args(["--set", "imitation.bc.eval_every=100"])
            .output()
            .unwrap();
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
        assert!(dir.path().join("runs/examples").is_dir());
    }
}
