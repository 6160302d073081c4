//! The `aeirl` command as a user runs it: listings, resolved configs, errors, rollouts and datasets.

use std::path::Path;
use std::process::{Command, Output};

fn aeirl(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_aeirl"))
        .args(args)
        .current_dir(dir)
        .env(
            "AEIRL_CONFIG_DIR",
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs"),
        )
        .env("RUST_BACKTRACE", "1")
        .env_remove("AEIRL_LOG")
        .output()
        .expect("the aeirl binary runs")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A failure reported as one `error:` line, with no panic or backtrace.
fn assert_clean_error(o: &Output) -> String {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "exit code; stderr: {err}");
    let lines: Vec<&str> = err.lines().filter(|l| l.starts_with("error:")).collect();
    assert_eq!(lines.len(), 1, "one error line: {err}");
    assert!(
        !err.contains("panicked") && !err.contains("backtrace"),
        "{err}"
    );
    lines[0].to_string()
}

const TASKS: [&str; 7] = [
    "Hopper-v5",
    "Walker2d-v5",
    "HalfCheetah-v5",
    "Swimmer-v5",
    "Ant-v5",
    "Humanoid-v5",
    "InvertedPendulum-v5",
];

#[test]
fn plugins_lists_the_seven_tasks_with_defaults() {
    let dir = tempfile::tempdir().unwrap();
    let o = aeirl(&["plugins"], dir.path());
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    for id in TASKS {
        assert!(
            out.contains(&format!("## {id} (")),
            "{id} missing from:\n{out}"
        );
        assert!(
            out.contains(&format!("kind = \"{id}\"")),
            "{id}'s default config"
        );
    }
    assert!(
        out.contains("reset_noise_scale = 0.005"),
        "Hopper's default noise"
    );
}

#[test]
fn an_unknown_kind_lists_the_valid_kinds() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("bad.toml"), "[env]\nkind = \"hoper\"\n").unwrap();
    let line = assert_clean_error(&aeirl(&["config", "--config", "bad.toml"], dir.path()));
    assert!(line.contains("unknown variant `hoper`"), "{line}");
    assert!(line.contains("bad.toml"), "names the file: {line}");
    for id in TASKS {
        assert!(line.contains(&format!("`{id}`")), "lists {id}: {line}");
    }
}

#[test]
fn unknown_fields_and_wrong_types_name_key_and_file() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("typo.toml"),
        "[env]\nreset_noise_scal = 0.1\n",
    )
    .unwrap();
    let line = assert_clean_error(&aeirl(&["config", "--config", "typo.toml"], dir.path()));
    assert!(
        line.contains("`env.reset_noise_scal`") && line.contains("typo.toml"),
        "{line}"
    );
    let line = assert_clean_error(&aeirl(
        &["config", "--set", "env.frame_skip=four"],
        dir.path(),
    ));
    assert!(
        line.contains("`env.frame_skip`") && line.contains("--set"),
        "{line}"
    );
}

#[test]
fn set_shows_up_in_the_resolved_config() {
    let dir = tempfile::tempdir().unwrap();
    let o = aeirl(
        &[
            "config",
            "--env",
            "walker2d",
            "--set",
            "env.reset_noise_scale=0.1",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(out.contains("kind = \"Walker2d-v5\""), "{out}");
    assert!(out.contains("reset_noise_scale = 0.1\n"), "{out}");
}

#[test]
fn rollout_writes_a_valid_dataset_and_its_config() {
    let dir = tempfile::tempdir().unwrap();
    let run = |out: &str| {
        aeirl(
            &[
                "rollout",
                "--env",
                "InvertedPendulum-v5",
                "--policy",
                "random",
                "--episodes",
                "4",
                "--seed",
                "3",
                "--out",
                out,
            ],
            dir.path(),
        )
    };
    let o = run("data/pend.npz");
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("InvertedPendulum-v5: 4 episodes"),
        "{}",
        stdout(&o)
    );
    assert!(
        stdout(&o).contains("return"),
        "prints the return statistics"
    );
    let config = std::fs::read_to_string(dir.path().join("data/pend.config.toml")).unwrap();
    assert!(
        config.contains("seed = 3") && config.contains("InvertedPendulum-v5"),
        "{config}"
    );

    let o = aeirl(
        &["dataset", "data/pend.npz", "--env", "InvertedPendulum-v5"],
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("valid") && stdout(&o).contains("4 episodes"),
        "{}",
        stdout(&o)
    );

    // Same seed, same data.
    assert!(run("data/again.npz").status.success());
    let a = aeirl_core::dataset::Dataset::load(&dir.path().join("data/pend.npz"), None).unwrap();
    let b = aeirl_core::dataset::Dataset::load(&dir.path().join("data/again.npz"), None).unwrap();
    assert_eq!(a, b);
    assert!(
        a.qpos.is_some() && a.qvel.is_some(),
        "MuJoCo datasets carry the simulator state"
    );

    // A dataset of another task is refused.
    let line = assert_clean_error(&aeirl(
        &["dataset", "data/pend.npz", "--env", "Hopper-v5"],
        dir.path(),
    ));
    assert!(
        line.contains("recorded on InvertedPendulum-v5 but the task is Hopper-v5"),
        "{line}"
    );
}

#[test]
fn a_malformed_dataset_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("junk.npz"), b"not a zip file").unwrap();
    let line = assert_clean_error(&aeirl(&["dataset", "junk.npz"], dir.path()));
    assert!(
        line.contains("junk.npz is not a readable .npz archive"),
        "{line}"
    );
    let line = assert_clean_error(&aeirl(&["dataset", "missing.npz"], dir.path()));
    assert!(line.contains("cannot open missing.npz"), "{line}");
}

#[test]
fn an_unknown_policy_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let line = assert_clean_error(&aeirl(
        &[
            "rollout",
            "--env",
            "Hopper-v5",
            "--policy",
            "expert",
            "--out",
            "x.npz",
        ],
        dir.path(),
    ));
    assert!(
        line.contains("unknown policy `expert` (available: random)"),
        "{line}"
    );
}
