//! A full disk never destroys what was there: commands run with a file-size limit (RLIMIT_FSIZE,
//! which fails a write past it as a full disk does, and needs no privileges) fail in one `error:`
//! line that names the file, and every file or dataset they were replacing is left as it was;
//! without the limit, the same command then succeeds (a run resumes from its intact checkpoint).

// Unsafe code here: a full disk is simulated with setrlimit (a libc call).
#![allow(unsafe_code)]

mod common;
use common::{aeirl, config_dir};
use std::os::unix::process::CommandExt;
use std::path::Path;
use std::process::{Command, Output};

/// `aeirl args` in `dir`, with files limited to `limit` bytes if given.
fn run(args: &[&str], dir: &Path, limit: Option<u64>) -> Output {
    match limit {
        Some(l) => limited(args, dir, l),
        None => aeirl(args, dir),
    }
}

/// `aeirl args` in `dir` with files limited to `limit` bytes.
fn limited(args: &[&str], dir: &Path, limit: u64) -> Output {
    let mut command = Command::new(env!("CARGO_BIN_EXE_aeirl"));
    command
        .args(args)
        .current_dir(dir)
        .env("AEIRL_CONFIG_DIR", config_dir())
        .env_remove("AEIRL_LOG");
    // SAFETY: between fork and exec only async-signal-safe calls (signal, setrlimit) are made.
    unsafe {
        command.pre_exec(move || {
            libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
            let rl = libc::rlimit {
                rlim_cur: limit,
                rlim_max: limit,
            };
            if libc::setrlimit(libc::RLIMIT_FSIZE, &rl) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    command.output().unwrap()
}

/// The one `error:` line of a failure that names a file, with no Debug formatting.
fn names_a_file(o: &Output, case: &str) -> String {
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(2), "{case}: {err}");
    assert!(!err.contains("panicked"), "{case}: {err}");
    let lines: Vec<&str> = err.lines().filter(|l| l.starts_with("error:")).collect();
    assert_eq!(lines.len(), 1, "{case}: {err}");
    let line = lines[0];
    assert!(
        line.contains("cannot write") && line.contains('/') && !line.contains("Io("),
        "{case}: the error names the file: {line}"
    );
    line.to_string()
}

/// Every file under `dir`, with its bytes.
fn snapshot(dir: &Path) -> Vec<(std::path::PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push((p.clone(), std::fs::read(&p).unwrap()));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn replacing_a_dataset_policy_or_minari_export_on_a_full_disk_leaves_the_old_one() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let rollout = |episodes: &str, extra: &[&str], limit: Option<u64>| {
        let mut args = vec![
            "rollout",
            "--env",
            "hopper",
            "--policy",
            "random",
            "--episodes",
            episodes,
            "--out",
            "data.npz",
        ];
        args.extend_from_slice(extra);
        run(&args, d, limit)
    };
    let o = rollout("3", &[], None);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let before = std::fs::read(d.join("data.npz")).unwrap();
    // An existing dataset is refused without --overwrite, and kept on a full disk with it.
    let o = rollout("3", &[], None);
    assert!(String::from_utf8_lossy(&o.stderr).contains("data.npz exists: pass --overwrite"));
    names_a_file(&rollout("40", &["--overwrite"], Some(20_000)), "rollout");
    assert_eq!(std::fs::read(d.join("data.npz")).unwrap(), before);

    // A Minari export over an existing one.
    let export = |limit: Option<u64>, extra: &[&str]| {
        let mut args = vec![
            "dataset",
            "data.npz",
            "--export-minari",
            "minari",
            "--dataset-id",
            "test/hopper/random-v0",
        ];
        args.extend_from_slice(extra);
        run(&args, d, limit)
    };
    let o = export(None, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let kept = snapshot(&d.join("minari"));
    let o = export(None, &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("already holds the Minari dataset") && err.contains("--overwrite"),
        "{err}"
    );
    let o = rollout("30", &["--overwrite"], None);
    assert!(o.status.success());
    names_a_file(&export(Some(20_000), &["--overwrite"]), "export-minari");
    assert_eq!(
        snapshot(&d.join("minari")),
        kept,
        "the old Minari dataset, whole"
    );
    let o = aeirl(&["dataset", "minari/test/hopper/random-v0"], d);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // Ids stay inside the root.
    let mut args = vec![
        "dataset",
        "data.npz",
        "--export-minari",
        "minari",
        "--dataset-id",
    ];
    for id in ["../outside-v0", "/abs/x-v0", "a/../b-v0"] {
        args.push(id);
        let o = aeirl(&args, d);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains("no `..`") && o.status.code() == Some(2),
            "{id}: {err}"
        );
        args.pop();
    }
    assert!(!d.join("outside-v0").exists());
}

#[test]
fn a_run_on_a_full_disk_keeps_its_checkpoint_and_an_export_its_old_file() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let train = |total: &str, limit: Option<u64>| {
        let args = [
            "train",
            "--algo",
            "gail",
            "--env",
            "inverted_pendulum",
            "--run-dir",
            "run",
            "--set",
            total,
            "--set",
            "train.eval_every=1024",
            "--set",
            "train.checkpoint_every=1024",
            "--resume",
        ];
        run(&args, d, limit)
    };
    let o = train("train.total_steps=2048", None);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for limit in [2_000, 20_000, 60_000] {
        names_a_file(&train("train.total_steps=8192", Some(limit)), "train");
        // Whatever was saved, a whole state is there to resume from: the last one, or a newer one.
        let saved = aeirl_train::checkpoint::newest(
            &aeirl_train::RunDir::new(d.join("run")).saved_states(),
        );
        assert!(
            matches!(saved, Ok(Some((_, ref s))) if s.env_steps >= 2048),
            "limit {limit}: {saved:?}"
        );
    }
    let o = train("train.total_steps=4096", None);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let iterations = aeirl_train::metrics::read_columns(&d.join("run/metrics.csv"), &["iteration"])
        .unwrap()
        .into_iter()
        .map(|r| r[0])
        .collect::<Vec<_>>();
    assert!(
        iterations.windows(2).all(|w| w[0] < w[1]),
        "each iteration once: {iterations:?}"
    );

    let export = |limit: Option<u64>, extra: &[&str]| {
        let mut args = vec![
            "export",
            "--policy",
            "run/checkpoint",
            "--out",
            "policy.safetensors",
        ];
        args.extend_from_slice(extra);
        run(&args, d, limit)
    };
    let o = export(None, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let before = std::fs::read(d.join("policy.safetensors")).unwrap();
    let o = export(None, &[]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("exists: pass --overwrite"));
    names_a_file(&export(Some(1_000), &["--overwrite"]), "export");
    assert_eq!(std::fs::read(d.join("policy.safetensors")).unwrap(), before);
    // Never into the checkpoint it reads.
    let o = aeirl(
        &[
            "export",
            "--policy",
            "run/checkpoint",
            "--out",
            "run/checkpoint/p.safetensors",
        ],
        d,
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("is inside the checkpoint"), "{err}");
}
