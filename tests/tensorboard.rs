//! TensorBoard sees what the CSV logs hold: every run's event files, read back by the `tensorboard`
//! package itself, give each logged scalar at its env step, once, with the CSV's value (as float32),
//! also after a resume that redoes iterations.

mod common;
use common::{aeirl, csv_scalars, tensorboard_scalars};
use std::collections::BTreeMap;
use std::path::Path;

fn train(dir: &Path, total: u64, resume: bool) {
    let total = format!("train.total_steps={total}");
    let mut args = vec![
        "train",
        "--algo",
        "gail",
        "--env",
        "inverted_pendulum",
        "--run-dir",
        "run",
        "--set",
        &total,
        "--set",
        "train.eval_every=3072",
        "--set",
        "train.checkpoint_every=3072",
        "--set",
        "train.eval_episodes=2",
    ];
    if resume {
        args.push("--resume");
    }
    let o = aeirl(&args, dir);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn tensorboard_reads_every_logged_scalar_once_with_the_csv_value() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    train(dir.path(), 3072, false);
    // Keep the state after iteration 1, run on to iteration 3, then go back to iteration 1 and
    // redo 2 and 3: their first rows in the event files are orphans TensorBoard must drop.
    let copy = |from: &Path, to: &Path| {
        std::fs::create_dir_all(to).unwrap();
        for e in std::fs::read_dir(from).unwrap() {
            let p = e.unwrap().path();
            if p.is_file() {
                std::fs::copy(&p, to.join(p.file_name().unwrap())).unwrap();
            }
        }
    };
    copy(&run.join("checkpoint"), &dir.path().join("kept"));
    copy(
        &run.join("checkpoint/reward"),
        &dir.path().join("kept/reward"),
    );
    train(dir.path(), 9216, true);
    std::fs::remove_dir_all(run.join("checkpoint")).unwrap();
    copy(&dir.path().join("kept"), &run.join("checkpoint"));
    copy(
        &dir.path().join("kept/reward"),
        &run.join("checkpoint/reward"),
    );
    train(dir.path(), 9216, true);
    let files = std::fs::read_dir(run.join("tensorboard")).unwrap().count();
    assert_eq!(files, 3, "one event file per process");

    let mut expected = BTreeMap::new();
    csv_scalars(&run.join("metrics.csv"), &mut expected);
    csv_scalars(&run.join("eval.csv"), &mut expected);
    let got = tensorboard_scalars(&run.join("tensorboard"));
    assert!(
        expected.contains_key("eval/return_mean") && expected.contains_key("losses/value_loss")
    );
    assert_eq!(
        got.keys().collect::<Vec<_>>(),
        expected.keys().collect::<Vec<_>>(),
        "the same tags"
    );
    let as_f32 = |rows: &[(u64, f64)]| -> Vec<(u64, f32)> {
        rows.iter().map(|&(s, v)| (s, v as f32)).collect()
    };
    for (tag, rows) in &expected {
        assert_eq!(
            as_f32(&got[tag]),
            as_f32(rows),
            "{tag}: each step once, the CSV's value"
        );
    }
    // Switched off, no event files.
    let o = aeirl(
        &[
            "train",
            "--algo",
            "gail",
            "--env",
            "inverted_pendulum",
            "--run-dir",
            "off",
            "--set",
            "train.total_steps=1024",
            "--set",
            "train.tensorboard=false",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!dir.path().join("off/tensorboard").exists());
}

#[test]
fn bc_logs_its_evaluations_at_its_own_steps_and_keeps_every_point_across_a_resume() {
    let dir = tempfile::tempdir().unwrap();
    let bc = |iterations: &str, resume: bool| {
        let mut args = vec![
            "train",
            "--algo",
            "bc",
            "--env",
            "inverted_pendulum",
            "--run-dir",
            "run",
            "--set",
            iterations,
            "--set",
            "imitation.bc.eval_every=1000",
            "--set",
            "train.eval_episodes=1",
        ];
        if resume {
            args.push("--resume");
        }
        let o = aeirl(&args, dir.path());
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    bc("imitation.bc.iterations=2000", false);
    bc("imitation.bc.iterations=4000", true);
    let got = tensorboard_scalars(&dir.path().join("run/tensorboard"));
    let steps = |tag: &str| got[tag].iter().map(|r| r.0).collect::<Vec<_>>();
    assert_eq!(steps("eval/return_mean"), vec![1000, 2000, 3000, 4000]);
    assert_eq!(steps("loss/bc"), vec![1000, 2000, 3000, 4000]);
}

#[test]
fn a_warm_start_logs_to_a_tensorboard_run_of_its_own() {
    let dir = tempfile::tempdir().unwrap();
    let o = aeirl(
        &[
            "train",
            "--algo",
            "gail",
            "--env",
            "inverted_pendulum",
            "--run-dir",
            "run",
            "--set",
            "train.total_steps=1024",
            "--set",
            "imitation.bc.warm_start=2000",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let run = dir.path().join("run/tensorboard");
    let warm = tensorboard_scalars(&run.join("warm_start"));
    let steps: Vec<u64> = warm["loss/bc"].iter().map(|r| r.0).collect();
    assert_eq!(steps, vec![1000, 2000], "the warm start's BC steps");
    let main = tensorboard_scalars(&run);
    assert!(
        !main.contains_key("loss/bc") && main.contains_key("eval/return_mean"),
        "the run's own scalars apart: {:?}",
        main.keys().collect::<Vec<_>>()
    );
}
