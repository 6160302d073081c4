//! The `aeirl` command as a user runs it: listings, resolved configs, errors, rollouts and datasets.

mod common;
use common::aeirl;
use std::path::Path;
use std::process::Output;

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
    // A kind of a plugin the program does not have: the error names the program's plugin list.
    for plugin in aeirl::builtin_plugins() {
        assert!(line.contains(&plugin.to_string()), "names {plugin}: {line}");
    }
    assert!(
        line.contains("aeirl::main_with"),
        "says how a crate joins: {line}"
    );
}

#[test]
fn plugins_names_the_crate_of_each_kind() {
    let dir = tempfile::tempdir().unwrap();
    let o = aeirl(&["plugins"], dir.path());
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(out.contains("## Hopper-v5 ("), "{out}");
    let hopper = out
        .lines()
        .find(|l| l.starts_with("## Hopper-v5 ("))
        .unwrap();
    assert!(hopper.ends_with("; crate `aeirl_mujoco`)"), "{hopper}");
    let trpo = out.lines().find(|l| l.starts_with("## trpo (")).unwrap();
    assert!(trpo.ends_with("; crate `aeirl_pg`)"), "{trpo}");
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
    // A random pendulum always falls: every episode terminates, and the line says how long they last.
    let data = aeirl_core::dataset::Dataset::load(&dir.path().join("data/pend.npz"), None).unwrap();
    let steps = data.len() as f64 / 4.0;
    assert!(
        stdout(&o).contains(&format!("4 of 4 episodes terminate ({steps:.1} steps")),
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

fn expert_train(dir: &Path, total: u64, extra: &[&str]) -> Output {
    let total = format!("train.total_steps={total}");
    let mut args = vec![
        "expert",
        "train",
        "--env",
        "InvertedPendulum-v5",
        "--run-dir",
        "run",
        "--set",
        &total,
        "--set",
        "optimizer.steps_per_update=512",
        "--set",
        "train.eval_every=1024",
        "--set",
        "train.checkpoint_every=1024",
        "--set",
        "train.eval_episodes=2",
    ];
    args.extend_from_slice(extra);
    aeirl(&args, dir)
}

#[test]
fn expert_train_resume_and_collect() {
    let dir = tempfile::tempdir().unwrap();
    let o = expert_train(dir.path(), 2048, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let run = dir.path().join("run");
    for file in [
        "config.toml",
        "metrics.csv",
        "eval.csv",
        "checkpoint/trainer.json",
        "checkpoint/policy.bpk",
    ] {
        assert!(run.join(file).is_file(), "{file} written");
    }
    let metrics = std::fs::read_to_string(run.join("metrics.csv")).unwrap();
    assert_eq!(
        metrics.lines().count(),
        1 + 4,
        "a header and 4 iterations of 512 steps:\n{metrics}"
    );

    // Without --resume, an existing run is not overwritten.
    let line = assert_clean_error(&expert_train(dir.path(), 4096, &[]));
    assert!(line.contains("--resume"), "{line}");

    // --resume continues from step 2048 to 4096: iterations 5..8 appended.
    let o = expert_train(dir.path(), 4096, &["--resume"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let metrics = std::fs::read_to_string(run.join("metrics.csv")).unwrap();
    let header: Vec<&str> = metrics.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let rows: Vec<Vec<f64>> = metrics
        .lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .map(|v| v.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    let iterations: Vec<f64> = rows.iter().map(|r| r[col("iteration")]).collect();
    assert_eq!(iterations, [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0]);
    assert_eq!(rows.last().unwrap()[col("env_steps")], 4096.0);
    let state = std::fs::read_to_string(run.join("checkpoint/trainer.json")).unwrap();
    assert!(state.contains("\"env_steps\": 4096"), "{state}");

    // Collect a dataset from the checkpoint; the dataset reader accepts it.
    let o = aeirl(
        &[
            "expert",
            "collect",
            "--policy",
            "run/checkpoint",
            "--episodes",
            "3",
            "--out",
            "demo.npz",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let o = aeirl(
        &["dataset", "demo.npz", "--env", "InvertedPendulum-v5"],
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("3 episodes"), "{}", stdout(&o));
    let data = aeirl_core::dataset::Dataset::load(&dir.path().join("demo.npz"), None).unwrap();
    assert_eq!(data.metadata.episode_returns.len(), 3);
    assert!(
        data.actions.iter().all(|a| a.abs() <= 3.0),
        "actions clipped to the bounds"
    );

    // A run whose dataset is missing makes it from [imitation.collect]: the same episodes as
    // `expert collect`, kept for the runs after.
    let made = dir.path().join("made.npz");
    let policy = run.join("checkpoint");
    let recipe = format!(
        "imitation.collect={{policy = \"{}\", episodes = 3}}",
        policy.display()
    );
    let dataset = format!("imitation.dataset={}", made.display());
    let bc = |run_dir: &str| {
        aeirl(
            &[
                "train",
                "--algo",
                "bc",
                "--env",
                "inverted_pendulum",
                "--set",
                &dataset,
                "--set",
                &recipe,
                "--set",
                "imitation.bc.iterations=20",
                "--run-dir",
                run_dir,
            ],
            dir.path(),
        )
    };
    let o = bc("bc1");
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("collecting 3 episodes"),
        "{}",
        stderr(&o)
    );
    let collected = aeirl_core::dataset::Dataset::load(&made, None).unwrap();
    assert_eq!(collected.observations, data.observations);
    assert_eq!(collected.actions, data.actions);
    assert_eq!(
        collected.metadata.episode_returns,
        data.metadata.episode_returns
    );
    let o = bc("bc2");
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        !stderr(&o).contains("collecting"),
        "made once: {}",
        stderr(&o)
    );
}

#[test]
fn a_missing_checkpoint_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let line = assert_clean_error(&aeirl(
        &["expert", "collect", "--policy", "nowhere", "--out", "x.npz"],
        dir.path(),
    ));
    assert!(line.contains("no checkpoint in nowhere"), "{line}");
}

#[test]
fn train_refuses_bad_imitation_configs_in_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let cases: [(&[&str], &str); 9] = [
        (
            &[
                "--algo",
                "aeirl",
                "--set",
                "reward.divergence.kind=logistic",
            ],
            "pair it with one of: ae-exponential, ae-sigmoid, ae-wasserstein",
        ),
        (&["--algo", "nope"], "no algorithm file"),
        (&[], "no [reward] section"),
        (
            &["--algo", "gail", "--set", "imitation.dataset=missing.npz"],
            "missing.npz",
        ),
        (
            &["--algo", "gail", "--set", "imitation.episodes=99"],
            "imitation.episodes = 99",
        ),
        (
            &["--algo", "gail", "--set", "optimizer.network.hidden=[0]"],
            "`optimizer.network.hidden` (from --set optimizer.network.hidden=[0]): must list widths",
        ),
        (
            &["--algo", "gail", "--set", "optimizer.network.obs_clip=-1"],
            "`optimizer.network.obs_clip` (from --set optimizer.network.obs_clip=-1): must be a finite number > 0",
        ),
        (
            &["--algo", "aeirl", "--set", "imitation.bc.train_fraction=0"],
            "`imitation.bc.train_fraction` (from --set imitation.bc.train_fraction=0): must lie in (0, 1]",
        ),
        (
            &["--algo", "gail", "--set", "reward.pretrain_steps=5"],
            "reward.pretrain_steps = 5 pretrains a reconstruction error",
        ),
    ];
    for (extra, expected) in cases {
        let mut args = vec!["train", "--env", "inverted_pendulum", "--run-dir", "run"];
        args.extend_from_slice(extra);
        let line = assert_clean_error(&aeirl(&args, dir.path()));
        assert!(line.contains(expected), "{extra:?}: {line}");
        assert!(
            !dir.path().join("run/checkpoint").exists(),
            "nothing ran: {extra:?}"
        );
    }
}

/// The values of `column` in every row of a CSV file.
fn column(file: &Path, column: &str) -> Vec<f64> {
    aeirl_train::metrics::read_columns(file, &[column])
        .unwrap()
        .into_iter()
        .map(|row| row[0])
        .collect()
}

/// The trainer state's iteration of a run's checkpoint, if it has one.
fn checkpoint_iteration(run: &Path) -> Option<u64> {
    let text = std::fs::read_to_string(run.join("checkpoint/trainer.json")).ok()?;
    let state: serde_json::Value = serde_json::from_str(&text).ok()?;
    state["iteration"].as_u64()
}

#[test]
fn a_run_killed_after_its_checkpoint_resumes_with_every_iteration_logged_once() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let args = |resume: bool| {
        let mut a = vec![
            "train",
            "--algo",
            "gail",
            "--env",
            "InvertedPendulum-v5",
            "--run-dir",
            "run",
            "--set",
            "train.total_steps=30720",
            "--set",
            "train.checkpoint_every=6144",
            "--set",
            "train.eval_every=3072",
            "--set",
            "train.eval_episodes=2",
        ];
        if resume {
            a.push("--resume");
        }
        a
    };
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_aeirl"))
        .args(args(false))
        .current_dir(dir.path())
        .env("AEIRL_CONFIG_DIR", common::config_dir())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Kill it (SIGKILL) once it has logged iterations past its first checkpoint, so that the rows
    // after the checkpoint are redone by the resumed run.
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(120);
    let killed_at = loop {
        assert!(
            std::time::Instant::now() < deadline,
            "the run made no progress"
        );
        if let Some(ckpt) = checkpoint_iteration(&run) {
            let logged = std::fs::read_to_string(run.join("metrics.csv"))
                .map(|t| t.lines().count().saturating_sub(1) as u64)
                .unwrap_or(0);
            if logged > ckpt {
                child.kill().unwrap();
                child.wait().unwrap();
                break ckpt;
            }
        }
        assert!(child.try_wait().unwrap().is_none(), "the run ended early");
        std::thread::sleep(std::time::Duration::from_millis(5));
    };
    // Killed between a row and the next checkpoint: the log holds rows the resume will redo.
    let before = column(&run.join("metrics.csv"), "iteration");
    assert!(before.len() as u64 > killed_at, "{before:?}");
    let o = aeirl(&args(true), dir.path());
    assert!(o.status.success(), "{}", stderr(&o));
    let iterations = column(&run.join("metrics.csv"), "iteration");
    let expected: Vec<f64> = (1..=10).map(|i| i as f64).collect();
    assert_eq!(iterations, expected, "each iteration once, in order");
    let evals = column(&run.join("eval.csv"), "iteration");
    let mut unique = evals.clone();
    unique.dedup();
    assert_eq!(evals, unique, "each evaluation once: {evals:?}");
    assert_eq!(evals.first(), Some(&0.0));
    assert_eq!(evals.last(), Some(&10.0));
    assert!(evals.windows(2).all(|w| w[0] < w[1]), "{evals:?}");
}
