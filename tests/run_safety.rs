//! Runs that never lie: SIGKILL at any moment and `--resume` loses at most one iteration (an
//! off-policy run at most 1,000 env steps) and logs every iteration once; SIGTERM loses nothing; one
//! writer per run folder; a killed sweep leaves no worker behind.

mod common;
use common::{aeirl, config_dir};
use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const TOTAL_ITERATIONS: u64 = 12;

fn args(resume: bool) -> Vec<&'static str> {
    let mut a = vec![
        "train",
        "--algo",
        "gail",
        "--env",
        "InvertedPendulum-v5",
        "--run-dir",
        "run",
        "--set",
        "train.total_steps=36864",
        "--set",
        "train.checkpoint_every=9216",
        "--set",
        "train.eval_every=3072",
        "--set",
        "train.eval_episodes=2",
    ];
    if resume {
        a.push("--resume");
    }
    a
}

fn spawn(args: &[&str], dir: &Path) -> Child {
    Command::new(env!("CARGO_BIN_EXE_aeirl"))
        .args(args)
        .current_dir(dir)
        .env("AEIRL_CONFIG_DIR", config_dir())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap()
}

/// The rows of a CSV file (0 if it does not exist yet).
fn rows(file: &Path) -> u64 {
    std::fs::read_to_string(file)
        .map(|t| t.lines().count().saturating_sub(1) as u64)
        .unwrap_or(0)
}

fn column(file: &Path, column: &str) -> Vec<f64> {
    aeirl_train::metrics::read_columns(file, &[column])
        .unwrap()
        .into_iter()
        .map(|row| row[0])
        .collect()
}

/// Waits until `ready` holds (panicking after a minute, or if `child` ends first).
fn wait_for(child: &mut Child, mut ready: impl FnMut() -> bool) {
    let deadline = Instant::now() + Duration::from_secs(60);
    while !ready() {
        assert!(Instant::now() < deadline, "no progress");
        assert!(child.try_wait().unwrap().is_none(), "ended early");
        std::thread::sleep(Duration::from_millis(2));
    }
}

#[test]
fn sigkill_at_any_moment_then_resume_loses_at_most_one_iteration_and_logs_each_once() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let metrics = run.join("metrics.csv");
    // Killed before its first iteration ends (nothing saved yet), then after 1, 4 and 7 logged
    // iterations: between checkpoints, just after one, and mid-way, each time in a resumed process
    // (or, with no state saved yet, one that starts over, as a sweep does: a resume would refuse to
    // write over the first attempt's logs).
    for (i, after_rows) in [0u64, 1, 4, 7].into_iter().enumerate() {
        let saved = aeirl_train::RunDir::new(&run).has_saved_state().unwrap();
        let mut a = args(saved);
        if i > 0 && !saved {
            a.push("--fresh");
        }
        let mut child = spawn(&a, dir.path());
        wait_for(&mut child, || {
            if after_rows == 0 {
                run.join(".lock").is_file()
            } else {
                rows(&metrics) >= after_rows
            }
        });
        child.kill().unwrap();
        child.wait().unwrap();
        let logged = rows(&metrics);
        let saved = aeirl_train::checkpoint::newest(&aeirl_train::RunDir::new(&run).saved_states())
            .unwrap()
            .map_or(0, |(_, s)| s.iteration);
        assert!(
            saved + 1 >= logged,
            "killed with {logged} iterations logged, {saved} saved: lost more than one"
        );
    }
    // A resume is a function of the saved state: a copy of the folder resumed apart ends the same.
    let twin = tempfile::tempdir().unwrap();
    copy_tree(&run, &twin.path().join("run"));
    for d in [dir.path(), twin.path()] {
        let o = aeirl(&args(true), d);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let eval = |d: &Path| std::fs::read_to_string(d.join("run/eval.csv")).unwrap();
    assert_eq!(eval(dir.path()), eval(twin.path()), "the same evaluations");
    for col in [
        "charts/episodic_return",
        "losses/value_loss",
        "reward/learned_mean",
    ] {
        assert_eq!(
            column(&metrics, col),
            column(&twin.path().join("run/metrics.csv"), col),
            "{col}"
        );
    }
    let iterations = column(&metrics, "iteration");
    let expected: Vec<f64> = (1..=TOTAL_ITERATIONS).map(|i| i as f64).collect();
    assert_eq!(iterations, expected, "each iteration once, in order");
    let evals = column(&run.join("eval.csv"), "iteration");
    assert!(
        evals.windows(2).all(|w| w[0] < w[1]),
        "each evaluation once, in order: {evals:?}"
    );
    assert_eq!(
        (evals.first(), evals.last()),
        (Some(&0.0), Some(&(TOTAL_ITERATIONS as f64)))
    );
    // The report sees one run, one seed.
    std::fs::write(
        run.join("run.json"),
        r#"{"algo": "gail", "env": "inverted_pendulum", "noise": "clean", "seed": "0"}"#,
    )
    .unwrap();
    std::fs::write(run.join("done"), "").unwrap();
    let o = aeirl(&["report", ".", "--out", "report"], dir.path());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let tables = std::fs::read_to_string(dir.path().join("report/tables.csv")).unwrap();
    let row = tables
        .lines()
        .find(|l| l.starts_with("clean,gail,inverted_pendulum,"))
        .unwrap_or_else(|| panic!("{tables}"));
    assert_eq!(row.split(',').nth(3), Some("1"), "one seed: {row}");
    // Its training clock, resumed across the interruption, gives the wall-clock curves and a row
    // of the time-to-score table.
    assert!(dir.path().join("report/curves-clean-wall.png").is_file());
    let reach = std::fs::read_to_string(dir.path().join("report/time-to-score.csv")).unwrap();
    assert!(
        reach
            .lines()
            .any(|l| l.starts_with("clean,gail,inverted_pendulum,1,")),
        "{reach}"
    );
}

#[test]
fn a_second_writer_of_a_run_folder_is_refused_naming_the_first() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let mut first = spawn(&args(false), dir.path());
    wait_for(&mut first, || rows(&run.join("metrics.csv")) >= 1);
    let o = aeirl(&args(true), dir.path());
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains(&format!(
            "in use by another aeirl process (pid {})",
            first.id()
        )),
        "{err}"
    );
    first.kill().unwrap();
    first.wait().unwrap();
    // The lock died with its holder.
    let o = aeirl(&args(true), dir.path());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

fn copy_tree(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let path = entry.unwrap().path();
        let target = to.join(path.file_name().unwrap());
        if path.is_dir() {
            copy_tree(&path, &target);
        } else {
            std::fs::copy(&path, &target).unwrap();
        }
    }
}

/// Whether process `pid` is still running (a zombie counts as gone).
fn alive(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .map(|s| s.split_whitespace().nth(2).is_none_or(|state| state != "Z"))
        .unwrap_or(false)
}

/// The pid in a run folder's lock, once a worker holds it.
fn worker_pid(run: &Path) -> Option<u32> {
    std::fs::read_to_string(run.join(".lock"))
        .ok()?
        .trim()
        .parse()
        .ok()
}

fn wait_gone(pid: u32) -> bool {
    let deadline = Instant::now() + Duration::from_secs(20);
    while Instant::now() < deadline {
        if !alive(pid) {
            return true;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    false
}

#[test]
fn a_killed_sweep_leaves_no_worker_behind() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("sweep.toml"),
        "seed_role = \"tuning\"\nout_dir = \"sweep\"\n[grid]\nalgo = [\"gail\"]\nenv = [\"inverted_pendulum\"]\nseed = [0]\n[set]\ntrain.total_steps = 1_000_000\n",
    )
    .unwrap();
    let run = dir.path().join("sweep/gail-inverted_pendulum-s0");
    for signal in ["KILL", "TERM"] {
        let mut sweep = spawn(&["sweep", "--config", "sweep.toml"], dir.path());
        let (mut pid, sweep_pid) = (None, sweep.id());
        wait_for(&mut sweep, || {
            pid = worker_pid(&run).filter(|&p| p != sweep_pid && alive(p));
            pid.is_some() && rows(&run.join("metrics.csv")) >= 1
        });
        let pid = pid.unwrap();
        let status = Command::new("kill")
            .args([format!("-{signal}"), sweep.id().to_string()])
            .status()
            .unwrap();
        assert!(status.success());
        let ended = sweep.wait().unwrap();
        assert!(
            !ended.success(),
            "SIG{signal}: the sweep reports it was stopped"
        );
        assert!(
            wait_gone(pid),
            "SIG{signal}: worker {pid} outlived its sweep"
        );
    }
}

/// An off-policy imitation run (AEIRL with SAC) on InvertedPendulum, small enough for a test: light
/// checkpoints every 1,000 env steps as the off-policy profile ships them, a metrics row every 100.
fn off_policy_args(resume: bool) -> Vec<&'static str> {
    let mut a = vec![
        "train",
        "--algo",
        "aeirl-sac",
        "--env",
        "inverted_pendulum",
        "--run-dir",
        "run",
        "--set",
        "optimizer.hidden=[32, 32]",
        "--set",
        "optimizer.learning_starts=500",
        "--set",
        "train.total_steps=8000",
        "--set",
        "train.eval_every=2000",
        "--set",
        "train.eval_episodes=2",
        "--set",
        "train.log_every=100",
    ];
    if resume {
        a.push("--resume");
    }
    a
}

/// The env steps of the newest saved state of the run in `run`.
fn saved_env_steps(run: &Path) -> u64 {
    aeirl_train::checkpoint::newest(&aeirl_train::RunDir::new(run).saved_states())
        .unwrap()
        .map_or(0, |(_, s)| s.env_steps)
}

/// Every log of a finished run holds each row once: metrics and evaluations by iteration, and
/// TensorBoard's scalars at the CSVs' steps with their values.
fn each_row_once(run: &Path, total_steps: u64) {
    let metrics = run.join("metrics.csv");
    let steps = column(&metrics, "env_steps");
    assert!(
        steps.windows(2).all(|w| w[0] < w[1]) && steps.last() == Some(&(total_steps as f64)),
        "metrics rows each once, in order: {steps:?}"
    );
    let evals = column(&run.join("eval.csv"), "env_steps");
    assert!(
        evals.windows(2).all(|w| w[0] < w[1]),
        "each evaluation once: {evals:?}"
    );
    let mut expected = BTreeMap::new();
    common::csv_scalars(&metrics, &mut expected);
    common::csv_scalars(&run.join("eval.csv"), &mut expected);
    let got = common::tensorboard_scalars(&run.join("tensorboard"));
    for (tag, rows) in &expected {
        let got: Vec<u64> = got[tag].iter().map(|r| r.0).collect();
        let want: Vec<u64> = rows.iter().map(|r| r.0).collect();
        assert_eq!(got, want, "{tag}: TensorBoard holds each step once");
    }
}

#[test]
fn an_off_policy_run_killed_at_random_moments_loses_at_most_1000_env_steps_each_time() {
    use rand::{Rng, SeedableRng};
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let metrics = run.join("metrics.csv");
    let mut rng = rand_pcg::Pcg64::seed_from_u64(37);
    for i in 0..3 {
        // Resumed, or (no state saved yet) started over, as a sweep does.
        let saved = aeirl_train::RunDir::new(&run).has_saved_state().unwrap();
        let mut a = off_policy_args(saved);
        if i > 0 && !saved {
            a.push("--fresh");
        }
        let mut child = spawn(&a, dir.path());
        let after = rows(&metrics) + rng.random_range(5..15);
        wait_for(&mut child, || rows(&metrics) >= after);
        std::thread::sleep(Duration::from_millis(rng.random_range(0..400)));
        child.kill().unwrap();
        child.wait().unwrap();
        let logged = column(&metrics, "env_steps").last().copied().unwrap_or(0.0) as u64;
        let saved = saved_env_steps(&run);
        assert!(
            logged <= saved + 1000,
            "kill {i}: {logged} env steps logged, {saved} saved: more than 1,000 lost"
        );
        let newest =
            aeirl_train::checkpoint::newest(&aeirl_train::RunDir::new(&run).saved_states())
                .unwrap();
        assert!(
            saved == 0 || newest.is_some_and(|(dir, _)| dir.join("replay_position.json").is_file()),
            "kill {i}: the checkpoint holds the buffer's position"
        );
    }
    let o = aeirl(&off_policy_args(true), dir.path());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    each_row_once(&run, 8000);
}

#[test]
fn sigterm_saves_the_state_of_the_last_iteration_so_nothing_is_lost() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let metrics = run.join("metrics.csv");
    let child = Command::new(env!("CARGO_BIN_EXE_aeirl"))
        .args(off_policy_args(false))
        .current_dir(dir.path())
        .env("AEIRL_CONFIG_DIR", config_dir())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut child = child;
    wait_for(&mut child, || rows(&metrics) >= 12);
    let status = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(128 + 15), "{err}");
    assert!(
        err.contains("stopped by signal 15 at env step") && err.contains("--resume"),
        "{err}"
    );
    let logged = column(&metrics, "env_steps").last().copied().unwrap() as u64;
    assert_eq!(
        saved_env_steps(&run),
        logged,
        "the state of the last logged step is saved"
    );
    let o = aeirl(&off_policy_args(true), dir.path());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let resumed = String::from_utf8_lossy(&o.stderr);
    assert!(
        resumed.contains(&format!("env_steps={logged}")) || resumed.contains("resuming"),
        "{resumed}"
    );
    each_row_once(&run, 8000);
}

#[test]
fn an_off_policy_resume_refuses_a_missing_or_damaged_replay_buffer_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let with = |total: &'static str, extra: &[&'static str]| {
        let mut a: Vec<&str> = off_policy_args(false)
            .into_iter()
            .map(|x| {
                if x == "train.total_steps=8000" {
                    total
                } else {
                    x
                }
            })
            .collect();
        a.extend_from_slice(extra);
        aeirl(&a, dir.path())
    };
    let o = with("train.total_steps=2000", &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // A NaN in the store's observations: named, with the row.
    let file = run.join("replay/observations.f32");
    let good = std::fs::read(&file).unwrap();
    let mut bad = good.clone();
    bad[8..12].copy_from_slice(&f32::NAN.to_le_bytes());
    std::fs::write(&file, &bad).unwrap();
    let o = with("train.total_steps=3000", &["--resume"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("observations.f32 holds NaN at row 0") && err.contains("damaged"),
        "{err}"
    );
    std::fs::write(&file, &good).unwrap();
    // No buffer at all: refused unless asked to start from an empty one.
    std::fs::remove_file(run.join("checkpoint/replay_position.json")).unwrap();
    let o = with("train.total_steps=3000", &["--resume"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("holds no replay buffer") && err.contains("--empty-replay"),
        "{err}"
    );
    let o = with("train.total_steps=3000", &["--resume", "--empty-replay"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(saved_env_steps(&run), 3000);
}
