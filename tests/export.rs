//! `aeirl export` round trip: a trained policy (TRPO's Gaussian, SAC's squashed Gaussian) written
//! as safetensors and loaded by `scripts/load_policy.py` (numpy alone, in a venv) gives the actions
//! aeirl takes, to 1e-5; a learned reward (`aeirl export --reward`) loaded by `scripts/load_reward.py`
//! gives the rewards aeirl gives, to 1e-6.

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

/// `aeirl export --reward`: each learned reward kind, trained briefly on the pendulum, scores a
/// batch of transitions in numpy (`scripts/load_reward.py`) as aeirl does, to 1e-6 (relative to
/// the reward's size where it exceeds 1); AIRL's reward, which reads the learner's log pi, is refused.
#[test]
fn an_exported_reward_scores_in_numpy_as_it_does_in_aeirl() {
    let dir = tempfile::tempdir().unwrap();
    let methods: &[(&str, &[&str])] = &[
        ("aeirl", &[]),
        ("aeirl-state-only", &[]),
        ("aeirl-vae", &[]),
        ("aeirl-exp", &[]),
        ("aeirl-sigmoid", &[]),
        ("gail", &[]),
        ("gail", &["reward.score.shaping.hidden=[8]"]),
        ("wgail", &[]),
        ("fairl", &[]),
    ];
    let data = aeirl_core::dataset::Dataset::load(
        &common::config_dir().join("../data/inverted_pendulum-expert-25.npz"),
        None,
    )
    .unwrap();
    // Demonstration rows, and the same rows pushed off the expert's distribution.
    let mut rng = rand_pcg::Pcg64::seed_from_u64(5);
    let rows: Vec<usize> = (0..300).map(|_| rng.random_range(0..data.len())).collect();
    let mut batch = aeirl_core::Transitions::from_dataset(&data, rows);
    for (i, x) in batch.observations.iter_mut().enumerate() {
        if i % 3 == 0 {
            *x += rng.random_range(-1.0f32..1.0);
        }
    }
    for a in batch.actions.iter_mut() {
        *a = (*a + rng.random_range(-0.5f32..0.5)).clamp(-3.0, 3.0);
    }
    let file = dir.path().join("batch.npz");
    let (n, o, a) = (batch.len(), batch.obs_dim, batch.act_dim);
    aeirl_core::npz::write_npz(
        &file,
        &[
            (
                "observations",
                aeirl_core::npz::Array::f32(vec![n, o], batch.observations.clone()),
            ),
            (
                "actions",
                aeirl_core::npz::Array::f32(vec![n, a], batch.actions.clone()),
            ),
            (
                "next_observations",
                aeirl_core::npz::Array::f32(vec![n, o], batch.next_observations.clone()),
            ),
            (
                "terminals",
                aeirl_core::npz::Array::bool(vec![n], batch.terminated.clone()),
            ),
        ]
        .map(|(k, v)| (k.to_string(), v))
        .into(),
    )
    .unwrap();
    let python = python_venv("numpy", &["numpy==2.2.6"]);
    let scripts = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts");
    for (k, (algo, sets)) in methods.iter().enumerate() {
        let run = format!("run{k}");
        let mut args = vec![
            "train",
            "--algo",
            algo,
            "--env",
            "inverted_pendulum",
            "--run-dir",
            &run,
            "--set",
            "train.total_steps=6144",
            "--set",
            "train.eval_every=6144",
            "--set",
            "train.eval_episodes=1",
        ];
        for s in *sets {
            args.extend(["--set", s]);
        }
        let o = aeirl(&args, dir.path());
        assert!(
            o.status.success(),
            "{algo}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let out = format!("reward{k}.safetensors");
        let o = aeirl(&["export", "--reward", &run, "--out", &out], dir.path());
        assert!(
            o.status.success(),
            "{algo}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let mut learned = aeirl_train::frozen_reward::LearnedReward::load(
            &dir.path().join(&run),
            "checkpoint",
            None,
            0,
            None,
        )
        .unwrap();
        let ours = learned.model.reward(&batch).unwrap();
        let o = std::process::Command::new(&python)
            .current_dir(dir.path())
            .arg(scripts.join("load_reward.py"))
            .args([&out, "batch.npz"])
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{algo}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let theirs: Vec<f64> = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(theirs.len(), n);
        let worst = ours
            .iter()
            .zip(&theirs)
            .map(|(&x, &y)| (x as f64 - y).abs() / (x as f64).abs().max(1.0))
            .fold(0.0, f64::max);
        eprintln!("{algo} {sets:?}: largest reward difference, numpy vs aeirl: {worst:e}");
        assert!(worst <= 1e-6, "{algo} {sets:?}: largest difference {worst}");
        // Not a constant reward: the batch's rows are told apart.
        let spread = ours.iter().cloned().fold(f32::MIN, f32::max)
            - ours.iter().cloned().fold(f32::MAX, f32::min);
        assert!(spread > 1e-4, "{algo}: rewards {:?}", &ours[..5]);
    }
    let o = aeirl(
        &[
            "train",
            "--algo",
            "airl",
            "--env",
            "inverted_pendulum",
            "--run-dir",
            "airl",
            "--set",
            "train.total_steps=3072",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = aeirl(
        &["export", "--reward", "airl", "--out", "airl.safetensors"],
        dir.path(),
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("reads log pi(a|s)"),
        "{err}"
    );
}
