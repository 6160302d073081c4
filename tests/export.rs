//! `aeirl export` round trip: a trained policy (TRPO's Gaussian, SAC's squashed Gaussian) written
//! as safetensors and loaded by `scripts/load_policy.py` (numpy alone, in a venv) gives the actions
//! aeirl takes, to 1e-5.

mod common;
use common::{aeirl, python_venv};
use rand::{Rng, SeedableRng};

#[test]
fn an_exported_policy_acts_in_numpy_as_it_does_in_aeirl() {
    // A briefly trained Hopper policy: its normaliser and weights are no longer their initial ones.
    exported_policy_acts_as_in_aeirl(&[]);
}

#[test]
fn an_exported_sac_policy_acts_in_numpy_as_it_does_in_aeirl() {
    // SAC's squashed Gaussian (the Humanoid expert's kind), after some gradient steps.
    exported_policy_acts_as_in_aeirl(&[
        "--set",
        "optimizer.kind=sac",
        "--set",
        "optimizer.hidden=[32, 32]",
        "--set",
        "optimizer.learning_starts=1000",
    ]);
}

fn exported_policy_acts_as_in_aeirl(learner: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let mut args = vec![
        "expert",
        "train",
        "--env",
        "hopper",
        "--run-dir",
        "run",
        "--set",
        "train.total_steps=3072",
        "--set",
        "train.eval_every=3072",
        "--set",
        "train.eval_episodes=1",
    ];
    args.extend_from_slice(learner);
    let o = aeirl(&args, dir.path());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = aeirl(
        &[
            "export",
            "--policy",
            "run/checkpoint",
            "--out",
            "policy.safetensors",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    // Observations around the training distribution and far outside it (the normaliser's clip).
    let (obs_dim, n) = (11, 200);
    let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
    let obs: Vec<f32> = (0..n * obs_dim)
        .map(|i| rng.random_range(-1.0f32..1.0) * if i % 7 == 0 { 40.0 } else { 2.0 })
        .collect();
    let (config, mut learner) =
        aeirl_train::load_policy(&dir.path().join("run/checkpoint")).unwrap();
    let spec = config.env.build().unwrap().spec().clone();
    let act_dim = spec.action_space.dim();
    let mut ours = vec![0.0f32; n * act_dim];
    learner.policy().act(&obs, true, &mut ours);
    spec.action_space.clip(&mut ours);

    let file = dir.path().join("obs.npz");
    aeirl_core::npz::write_npz(
        &file,
        &[(
            "observations".to_string(),
            aeirl_core::npz::Array::f32(vec![n, obs_dim], obs),
        )]
        .into(),
    )
    .unwrap();
    let python = python_venv("numpy", &["numpy==2.2.6"]);
    let scripts = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts");
    let o = std::process::Command::new(python)
        .current_dir(dir.path())
        .args([
            "-c",
            "import json, sys, numpy as np; sys.path.insert(0, sys.argv[1]); \
             from load_policy import load_policy; \
             act = load_policy('policy.safetensors'); \
             print(json.dumps(act(np.load('obs.npz')['observations']).tolist()))",
        ])
        .arg(&scripts)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let theirs: Vec<Vec<f64>> = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(theirs.len(), n);
    let mut worst = 0.0f64;
    for (i, row) in theirs.iter().enumerate() {
        assert_eq!(row.len(), act_dim);
        for (j, &a) in row.iter().enumerate() {
            worst = worst.max((a - ours[i * act_dim + j] as f64).abs());
        }
    }
    eprintln!("largest action difference, numpy vs aeirl: {worst:e}");
    assert!(worst <= 1e-5, "largest difference {worst}");
    // Not a trivial policy: its actions differ between observations.
    assert!(ours.iter().any(|&a| (a - ours[0]).abs() > 1e-3));
}
