//! `aeirl sweep`: a small grid runs as worker processes, a second call skips finished runs and resumes an
//! unfinished one, and the emitted Slurm script is valid bash that runs one array index locally.

mod common;
use common::aeirl;
use std::path::Path;
use std::process::Command;

const SWEEP: &str = r#"
seed_role = "tuning"
out_dir = "out"
summaries = "summaries"
[grid]
algo = ["gail", "bc"]
env = ["inverted_pendulum"]
seed = [0, 1]
[set]
train.total_steps = 1024
train.eval_episodes = 1
optimizer.steps_per_update = 512
imitation.bc.iterations = 100
imitation.bc.eval_every = 50
"#;

#[test]
fn a_sweep_runs_skips_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("tiny.toml"), SWEEP).unwrap();
    let o = aeirl(
        &["sweep", "--config", "tiny.toml", "--jobs", "2"],
        dir.path(),
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{}{stdout}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        stdout.contains("4 runs: 4 finished now, 0 already done"),
        "{stdout}"
    );
    // Progress on the log: how many runs are left, each finished run's final return, time left.
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr.contains("4 runs: 4 to run, 0 already done"),
        "{stderr}"
    );
    assert!(stderr.contains("(4/4), final return "), "{stderr}");
    assert!(stderr.contains("about 0h00m left"), "{stderr}");
    let names = [
        "gail-inverted_pendulum-s0",
        "gail-inverted_pendulum-s1",
        "bc-inverted_pendulum-s0",
        "bc-inverted_pendulum-s1",
    ];
    for name in names {
        let run = dir.path().join("out").join(name);
        for file in [
            "requested.toml",
            "config.toml",
            "eval.csv",
            "log.txt",
            "done",
            "checkpoint/trainer.json",
        ] {
            assert!(run.join(file).is_file(), "{name}/{file}");
        }
    }
    let config =
        std::fs::read_to_string(dir.path().join("out/gail-inverted_pendulum-s1/config.toml"))
            .unwrap();
    assert!(
        config.contains("seed = 1") && config.contains("kind = \"logistic\""),
        "{config}"
    );
    // run.json: the axes, then the provenance (seed role, method, config id, behaviour version);
    // one method's runs share their config id across seeds, another method's differ.
    let record = |name: &str| -> serde_json::Value {
        let text = std::fs::read_to_string(dir.path().join("out").join(name).join("run.json"));
        serde_json::from_str(&text.unwrap()).unwrap()
    };
    let (s0, s1, bc) = (
        record("gail-inverted_pendulum-s0"),
        record("gail-inverted_pendulum-s1"),
        record("bc-inverted_pendulum-s0"),
    );
    assert_eq!(s1["seed"], "1");
    assert_eq!(s1["seed_role"], "tuning");
    assert_eq!(s1["method"], "gail");
    assert_eq!(s1["behaviour"], aeirl_core::BEHAVIOUR_VERSION.to_string());
    let id = s1["config_id"].as_str().unwrap();
    assert!(
        id.len() == 8 && id.chars().all(|c| c.is_ascii_hexdigit()),
        "{id}"
    );
    assert_eq!(s0["config_id"], s1["config_id"]);
    assert_ne!(bc["config_id"], s1["config_id"]);

    // Each finished run's summary (no checkpoints) is copied; a fresh checkout with only the summaries
    // runs nothing again.
    let summary = dir.path().join("summaries/bc-inverted_pendulum-s1");
    for file in ["config.toml", "eval.csv", "log.txt", "done"] {
        assert!(summary.join(file).is_file(), "summary {file}");
    }
    assert!(!summary.join("checkpoint").exists());
    let clone = tempfile::tempdir().unwrap();
    std::fs::write(clone.path().join("tiny.toml"), SWEEP).unwrap();
    copy_dir(
        &dir.path().join("summaries"),
        &clone.path().join("summaries"),
    );
    let o = aeirl(&["sweep", "--config", "tiny.toml"], clone.path());
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("4 runs: 0 finished now, 4 already done"),
        "{stdout}"
    );

    // Finished runs are skipped; a run without its marker resumes from its checkpoint.
    let unfinished = dir.path().join("out/gail-inverted_pendulum-s0");
    std::fs::remove_file(unfinished.join("done")).unwrap();
    std::fs::remove_dir_all(dir.path().join("summaries/gail-inverted_pendulum-s0")).unwrap();
    let o = aeirl(
        &["sweep", "--config", "tiny.toml", "--jobs", "2"],
        dir.path(),
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("4 runs: 1 finished now, 3 already done"),
        "{stdout}"
    );
    let log = std::fs::read_to_string(unfinished.join("log.txt")).unwrap();
    assert!(log.contains("resuming"), "{log}");
    // The resumed part is appended after the first part's closing line, and closes with the final
    // evaluation too (made before the checkpoint, read back from eval.csv).
    let first = log
        .find("final evaluation return")
        .expect("the first part's log");
    assert!(first < log.find("resuming").unwrap(), "{log}");
    assert_eq!(
        log.matches("final evaluation return 113.0").count(),
        2,
        "{log}"
    );
    let metrics = std::fs::read_to_string(unfinished.join("metrics.csv")).unwrap();
    assert_eq!(
        metrics.lines().count(),
        1 + 1,
        "one iteration of 3 x 512 steps, not repeated:\n{metrics}"
    );

    // A run folder made under other settings is neither resumed nor counted as done under new ones.
    std::fs::write(
        dir.path().join("changed.toml"),
        SWEEP.replace("eval_episodes = 1", "eval_episodes = 2"),
    )
    .unwrap();
    let o = aeirl(&["sweep", "--config", "changed.toml"], dir.path());
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{stderr}");
    assert!(
        stderr.contains("holds a run made as another one") && stderr.contains("config_id: "),
        "{stderr}"
    );

    // The Slurm script: valid bash, and one array index runs locally.
    let o = aeirl(
        &["sweep", "--config", "tiny.toml", "--emit", "slurm"],
        dir.path(),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let script = dir.path().join("out/tiny.slurm");
    let text = std::fs::read_to_string(&script).unwrap();
    assert!(text.contains("#SBATCH --array=0-3"), "{text}");
    let check = Command::new("bash")
        .arg("-n")
        .arg(&script)
        .output()
        .unwrap();
    assert!(
        check.status.success(),
        "{}",
        String::from_utf8_lossy(&check.stderr)
    );
    let target = dir.path().join("out/bc-inverted_pendulum-s1");
    std::fs::remove_dir_all(&target).unwrap();
    std::fs::remove_dir_all(dir.path().join("summaries/bc-inverted_pendulum-s1")).unwrap();
    // Emitting prepared every run folder (its requested.toml) again.
    let o = aeirl(
        &["sweep", "--config", "tiny.toml", "--emit", "slurm"],
        dir.path(),
    );
    assert!(o.status.success());
    run_array_task(&script, dir.path(), 3);
    assert!(target.join("done").is_file() && target.join("eval.csv").is_file());
    // An array task of an interrupted run resumes it and appends to its log.
    std::fs::remove_file(target.join("done")).unwrap();
    std::fs::remove_dir_all(dir.path().join("summaries/bc-inverted_pendulum-s1")).unwrap();
    run_array_task(&script, dir.path(), 3);
    let log = std::fs::read_to_string(target.join("log.txt")).unwrap();
    let first = log
        .find("final evaluation return")
        .expect("the first part's log");
    assert!(first < log.find("resuming").unwrap(), "{log}");
    // It refreshed that run's summary too (and skips runs whose summary says done).
    assert!(
        dir.path()
            .join("summaries/bc-inverted_pendulum-s1/eval.csv")
            .is_file()
    );
}

#[test]
fn summaries_can_keep_the_final_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = r#"
seed_role = "tuning"
out_dir = "out"
summaries = "summaries"
summary_checkpoint = true
[grid]
algo = ["bc"]
env = ["inverted_pendulum"]
seed = [0]
[set]
train.eval_episodes = 1
imitation.bc.iterations = 20
imitation.bc.eval_every = 10
"#;
    std::fs::write(dir.path().join("keep.toml"), sweep).unwrap();
    let o = aeirl(&["sweep", "--config", "keep.toml"], dir.path());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary = dir.path().join("summaries/bc-inverted_pendulum-s0");
    assert!(summary.join("checkpoint/trainer.json").is_file());
    assert!(summary.join("checkpoint/policy.bpk").is_file());
    // The Slurm array copies it too.
    std::fs::remove_dir_all(&summary).unwrap();
    std::fs::remove_dir_all(dir.path().join("out")).unwrap();
    let o = aeirl(
        &["sweep", "--config", "keep.toml", "--emit", "slurm"],
        dir.path(),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    run_array_task(&dir.path().join("out/keep.slurm"), dir.path(), 0);
    assert!(summary.join("checkpoint/trainer.json").is_file());
}

/// Runs one task of an emitted Slurm array script locally, as Slurm would, and checks it succeeds.
fn run_array_task(script: &Path, dir: &Path, index: usize) {
    let local = Command::new("bash")
        .arg(script)
        .current_dir(dir)
        .env("SLURM_ARRAY_TASK_ID", index.to_string())
        .env("AEIRL_CONFIG_DIR", common::config_dir())
        .output()
        .unwrap();
    assert!(
        local.status.success(),
        "{}",
        String::from_utf8_lossy(&local.stderr)
    );
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        if entry.file_type().unwrap().is_dir() {
            copy_dir(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), target).unwrap();
        }
    }
}
