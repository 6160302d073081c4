//! Helpers shared by the tests that run the `aeirl` binary.
#![allow(dead_code)]

use std::collections::BTreeMap;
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
    train_pendulum_layered(algo, &[], dir, sets, resume, seed)
}

/// [`train_pendulum_seeded`] with config files (`--config`) layered over the algorithm's.
pub fn train_pendulum_layered(
    algo: &str,
    files: &[PathBuf],
    dir: &Path,
    sets: Vec<String>,
    resume: bool,
    seed: u64,
) -> anyhow::Result<aeirl_train::TrainOutcome> {
    let layers = aeirl_train::config::ConfigSources {
        task: Some("inverted_pendulum".into()),
        algo: Some(algo.into()),
        files: files.to_vec(),
        sets: sets.into_iter().chain([format!("seed={seed}")]).collect(),
        ..aeirl::args::default_sources()
    };
    aeirl_train::RunSpec {
        run_dir: Some(dir.to_path_buf()),
        resume,
        ..aeirl_train::RunSpec::from_layers(layers, aeirl_train::Objective::Imitation)
    }
    .run()
}

/// A Python virtual environment under the build's scratch folder with `packages` (pinned
/// `name==version` requirements) installed from PyPI, made once and reused; returns its
/// interpreter. Fails with the pip output if the packages cannot be installed.
pub fn python_venv(name: &str, packages: &[&str]) -> PathBuf {
    static MADE: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _one_at_a_time = MADE.lock().unwrap_or_else(|e| e.into_inner());
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("python")
        .join(name);
    let python = dir.join("bin/python");
    let stamp = dir.join("installed.txt");
    let wanted = packages.join("\n");
    if std::fs::read_to_string(&stamp).ok().as_deref() == Some(wanted.as_str()) {
        return python;
    }
    let _ = std::fs::remove_dir_all(&dir);
    let interpreter = std::env::var("AEIRL_PYTHON").unwrap_or_else(|_| "python3".into());
    let o = Command::new(&interpreter)
        .args(["-m", "venv"])
        .arg(&dir)
        .output()
        .expect("python3 runs");
    assert!(
        o.status.success(),
        "python3 -m venv: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let o = Command::new(&python)
        .args([
            "-m",
            "pip",
            "install",
            "--quiet",
            "--disable-pip-version-check",
        ])
        .args(packages)
        .output()
        .expect("pip runs");
    assert!(
        o.status.success(),
        "pip install {packages:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    std::fs::write(&stamp, wanted).unwrap();
    python
}

const READ: &str = r#"
import json, sys
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
acc = EventAccumulator(sys.argv[1], size_guidance={"scalars": 0})
acc.Reload()
print(json.dumps({t: [[e.step, e.value] for e in acc.Scalars(t)] for t in acc.Tags()["scalars"]}))
"#;

/// tag -> [(step, value)] as TensorBoard reads the event files in `events` (a run's `tensorboard/`).
pub fn tensorboard_scalars(events: &Path) -> BTreeMap<String, Vec<(u64, f64)>> {
    let python = python_venv("tensorboard", &["tensorboard==2.18.0"]);
    let o = std::process::Command::new(python)
        .args(["-c", READ])
        .arg(events)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

/// tag -> [(env step, value as float32)] of every measured column of a run's CSV log.
pub fn csv_scalars(file: &Path, out: &mut BTreeMap<String, Vec<(u64, f64)>>) {
    let text = std::fs::read_to_string(file).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let step = header.iter().position(|h| *h == "env_steps").unwrap();
    for line in lines {
        let fields: Vec<&str> = line.split(',').collect();
        let at: u64 = fields[step].parse::<f64>().unwrap() as u64;
        for (h, f) in header.iter().zip(&fields) {
            if ["env_steps", "iteration", "counted_steps"].contains(h) || f.is_empty() {
                continue;
            }
            let v = f.parse::<f64>().unwrap() as f32 as f64;
            out.entry(h.to_string()).or_default().push((at, v));
        }
    }
}

/// `algo` (with `files` layered over it, then `sets`) on InvertedPendulum-v5 for 61,440 env steps,
/// seeds 0, 1 and 2: every seed starts near random (< 50) and reaches >= 900 at some evaluation, and
/// at least two of the three end there (a random policy scores about 5).
///
/// Runs are deterministic on one machine but not across CPUs (SIMD paths round differently), so one
/// seed's last evaluation is not a claim that holds everywhere: the majority of a few seeds is.
pub fn learns_the_pendulum(algo: &str, files: &[PathBuf], sets: &[String]) {
    learns_the_pendulum_within(algo, files, sets, Pendulum::default());
}

/// How much a pendulum learning test asks: within `steps` env steps (evaluated every tenth), at
/// least `reach` of seeds 0-2 reach >= 900 at some evaluation and `end` of them end there.
pub struct Pendulum {
    pub steps: u64,
    pub reach: usize,
    pub end: usize,
}

impl Default for Pendulum {
    fn default() -> Self {
        Self {
            steps: 61_440,
            reach: 3,
            end: 2,
        }
    }
}

/// [`learns_the_pendulum`] with the budget and counts of `ask`; every seed starts near random.
pub fn learns_the_pendulum_within(algo: &str, files: &[PathBuf], sets: &[String], ask: Pendulum) {
    let (mut reached, mut ended) = (0, 0);
    let mut all_returns = Vec::new();
    for seed in 0..3u64 {
        let dir = tempfile::tempdir().unwrap();
        let mut all = vec![
            format!("train.eval_every={}", ask.steps / 10),
            "train.eval_episodes=5".to_string(),
            format!("train.total_steps={}", ask.steps),
        ];
        all.extend_from_slice(sets);
        let out = train_pendulum_layered(algo, files, dir.path(), all, false, seed).unwrap();
        let returns: Vec<f64> = out.evaluations.iter().map(|e| e.1).collect();
        assert!(
            returns[0] < 50.0,
            "{algo} seed {seed} starts near random: {returns:?}"
        );
        reached += returns.iter().any(|&r| r >= 900.0) as usize;
        ended += (*returns.last().unwrap() >= 900.0) as usize;
        all_returns.push(returns);
    }
    assert!(
        reached >= ask.reach && ended >= ask.end,
        "{algo}: {reached} of seeds 0-2 reach 900 (asked {}), {ended} end there (asked {}): {all_returns:?}",
        ask.reach,
        ask.end
    );
}

/// A finished run folder as a sweep leaves it, for the report: `run.json` with these grid axes (in
/// order), `eval.csv` with these rows under its header (`env_steps,eval/return_mean,
/// eval/return_std,iteration`), the `done` marker and, if given, a `config.toml`.
pub fn finished_run(dir: &Path, axes: &[(&str, &str)], eval_rows: &str, config: Option<&str>) {
    std::fs::create_dir_all(dir).unwrap();
    let fields: Vec<String> = axes
        .iter()
        .map(|(k, v)| format!(r#""{k}": "{v}""#))
        .collect();
    std::fs::write(dir.join("run.json"), format!("{{{}}}", fields.join(", "))).unwrap();
    std::fs::write(
        dir.join("eval.csv"),
        format!("env_steps,eval/return_mean,eval/return_std,iteration\n{eval_rows}"),
    )
    .unwrap();
    if let Some(config) = config {
        std::fs::write(dir.join("config.toml"), config).unwrap();
    }
    std::fs::write(dir.join("done"), "").unwrap();
}
