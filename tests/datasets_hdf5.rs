//! Demonstrations in the formats researchers already have: a Minari dataset made by the real
//! `minari` package (its DataCollector on the Gymnasium task) and a D4RL-layout HDF5 file made by
//! `h5py` read into exactly the arrays h5py reads from them, train `aeirl train` through
//! `imitation.dataset`, and malformed HDF5 files fail in one clear line.

mod common;
use common::{aeirl, python_venv};
use std::path::Path;

const PACKAGES: &[&str] = &[
    "minari[create,hdf5]==0.5.3",
    "gymnasium[mujoco]==1.2.0",
    "mujoco==4.1.0",
    "jax==0.10.2",
    "jaxlib==0.10.2",
    "h5py==3.12.1",
    "numpy==2.2.6",
];

/// Makes the files of `scripts/make_hdf5_datasets.py` for `env_id` in `out`.
fn make(env_id: &str, out: &Path) {
    let python = python_venv("minari", PACKAGES);
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/make_hdf5_datasets.py");
    let o = std::process::Command::new(python)
        .arg(script)
        .args([env_id, &out.display().to_string(), "6", "3"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn minari_and_d4rl_files_read_as_h5py_reads_them_and_train() {
    for (env_id, stem) in [
        ("InvertedPendulum-v5", "inverted_pendulum"),
        ("Hopper-v5", "hopper"),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path();
        make(env_id, out);
        let task = env_id.split('-').next().unwrap().to_lowercase();
        let minari = out.join(format!("minari/test/{task}/random-v0"));
        let expected = aeirl_core::npz::read_npz(&out.join("expected.npz")).unwrap();
        let spec = {
            let args = aeirl::args::ConfigArgs {
                env: Some(stem.into()),
                ..Default::default()
            };
            args.load().unwrap().env.build().unwrap().spec().clone()
        };
        for (what, path) in [
            ("minari folder", minari.clone()),
            ("minari file", minari.join("data/main_data.hdf5")),
            ("d4rl", out.join("d4rl.hdf5")),
        ] {
            let data = aeirl_core::dataset::Dataset::load(&path, Some(&spec))
                .unwrap_or_else(|e| panic!("{what}: {e:#}"));
            let f32s = |k: &str| -> Vec<f32> {
                expected[k]
                    .to_f64()
                    .unwrap()
                    .into_iter()
                    .map(|x| x as f32)
                    .collect()
            };
            let bools = |k: &str| expected[k].to_bool().unwrap();
            assert_eq!(data.observations, f32s("observations"), "{what}");
            assert_eq!(data.actions, f32s("actions"), "{what}");
            assert_eq!(data.rewards, f32s("rewards"), "{what}");
            assert_eq!(data.terminals, bools("terminals"), "{what}");
            if what == "d4rl" {
                // No next_observations in the file: the next row, or the row itself at an end.
                assert_eq!(data.timeouts, bools("timeouts"), "{what}");
            } else {
                assert_eq!(data.next_observations, f32s("next_observations"), "{what}");
                assert_eq!(data.metadata.env_id, env_id, "{what}");
                // Random episodes end by termination or by the time limit, as the file says.
                assert_eq!(data.timeouts, bools("timeouts"), "{what}");
            }
            assert_eq!(data.episodes().len(), 6, "{what}");
        }
        // Both train through imitation.dataset.
        for path in [
            minari.display().to_string(),
            out.join("d4rl.hdf5").display().to_string(),
        ] {
            let o = aeirl(
                &[
                    "train",
                    "--algo",
                    "gail",
                    "--env",
                    stem,
                    "--run-dir",
                    "run",
                    "--set",
                    "train.total_steps=2048",
                    "--set",
                    &format!("imitation.dataset=\"{path}\""),
                ],
                out,
            );
            assert!(o.status.success(), "{path}: {}", stderr(&o));
            std::fs::remove_dir_all(out.join("run")).unwrap();
        }
        // Malformed files: one clear line each, naming the file.
        std::fs::write(
            out.join("truncated.hdf5"),
            &std::fs::read(out.join("d4rl.hdf5")).unwrap()[..600],
        )
        .unwrap();
        for (file, expected) in [
            ("bad-layout.hdf5", "neither a D4RL file"),
            ("bad-rows.hdf5", "`rewards` has"),
            ("truncated.hdf5", "truncated.hdf5"),
        ] {
            let o = aeirl(&["dataset", file], out);
            let err = stderr(&o);
            assert_eq!(o.status.code(), Some(2), "{file}: {err}");
            let lines: Vec<&str> = err.lines().filter(|l| l.starts_with("error:")).collect();
            assert_eq!(lines.len(), 1, "{file}: {err}");
            assert!(
                lines[0].contains(file) && lines[0].contains(expected) && !err.contains("panicked"),
                "{file}: {err}"
            );
        }
    }
}

const LOAD_EXPORT: &str = r#"
import json, sys, minari, numpy as np
ds = minari.load_dataset(sys.argv[1])
eps = list(ds.iterate_episodes())
d = np.load(sys.argv[2])
cat = lambda f: np.concatenate([f(e) for e in eps])
print(json.dumps({
    "episodes": ds.total_episodes,
    "steps": ds.total_steps,
    "env": ds.spec.env_spec.id,
    "observations": bool(np.array_equal(cat(lambda e: e.observations[:-1]).astype(np.float32), d["observations"])),
    "next_observations": bool(np.array_equal(cat(lambda e: e.observations[1:]).astype(np.float32), d["next_observations"])),
    "actions": bool(np.array_equal(cat(lambda e: e.actions), d["actions"])),
    "rewards": bool(np.array_equal(cat(lambda e: e.rewards).astype(np.float32), d["rewards"])),
    "terminals": bool(np.array_equal(cat(lambda e: e.terminations), d["terminals"])),
    "bool": str(eps[0].terminations.dtype),
    "env_recovered": ds.recover_environment().spec.id,
}))
"#;

#[test]
fn an_exported_minari_dataset_loads_in_minari_with_every_array() {
    let dir = tempfile::tempdir().unwrap();
    let npz =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/inverted_pendulum-expert-25.npz");
    let o = aeirl(
        &[
            "dataset",
            &npz.display().to_string(),
            "--export-minari",
            "minari",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let python = python_venv("minari", PACKAGES);
    let o = std::process::Command::new(python)
        .env("MINARI_DATASETS_PATH", dir.path().join("minari"))
        .args(["-c", LOAD_EXPORT, "aeirl/invertedpendulum/expert-v0"])
        .arg(&npz)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let got: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(got["episodes"], 25, "{got}");
    assert_eq!(got["steps"], 25000, "{got}");
    assert_eq!(got["env"], "InvertedPendulum-v5", "{got}");
    assert_eq!(got["env_recovered"], "InvertedPendulum-v5", "{got}");
    assert_eq!(got["bool"], "bool", "{got}");
    for k in [
        "observations",
        "next_observations",
        "actions",
        "rewards",
        "terminals",
    ] {
        assert_eq!(got[k], true, "{k}: {got}");
    }
    // And aeirl reads its own export back as the dataset it came from.
    let back = aeirl_core::dataset::Dataset::load(
        &dir.path().join("minari/aeirl/invertedpendulum/expert-v0"),
        None,
    )
    .unwrap();
    let original = aeirl_core::dataset::Dataset::load(&npz, None).unwrap();
    assert_eq!(back.observations, original.observations);
    assert_eq!(back.next_observations, original.next_observations);
    assert_eq!(back.actions, original.actions);
    assert_eq!(back.episode_returns(), original.episode_returns());
}
