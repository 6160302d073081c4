//! A learned reward, frozen (`[reward] kind = "frozen"`, `aeirl train --reward-from RUN`): AEIRL's
//! auto-encoder reward learned on InvertedPendulum-v5 is re-optimised from scratch by TRPO, PPO and
//! SAC with no demonstrations, each reaching >= 900 (a random policy scores about 5); the reward
//! model is not updated; what cannot be frozen is refused, saying why.

mod common;
use std::path::{Path, PathBuf};

/// An AEIRL run on the pendulum (seed 0, 61,440 env steps), into `dir`.
fn learned_reward(dir: &Path) -> PathBuf {
    let run = dir.join("aeirl");
    let sets = vec![
        "train.total_steps=61440".to_string(),
        "train.eval_every=30720".to_string(),
        "train.eval_episodes=5".to_string(),
    ];
    common::train_pendulum_layered("aeirl", &[], &run, sets, false, 0).unwrap();
    run
}

/// The best evaluation of the learner re-optimising `run`'s frozen reward, seed `seed`.
fn reoptimise(run: &Path, into: &Path, seed: u64, sets: &[&str]) -> Vec<f64> {
    let mut all = vec![
        format!("reward.run=\"{}\"", run.display()),
        // No demonstrations are read: a path that does not exist is never opened.
        "imitation.dataset=\"no/such/demonstrations.npz\"".to_string(),
        "train.eval_episodes=5".to_string(),
    ];
    all.extend(sets.iter().map(|s| s.to_string()));
    let out = common::train_pendulum_layered("frozen", &[], into, all, false, seed).unwrap();
    out.evaluations.iter().map(|e| e.1).collect()
}

#[test]
fn a_frozen_aeirl_reward_is_reoptimised_by_trpo_ppo_and_sac() {
    let dir = tempfile::tempdir().unwrap();
    let run = learned_reward(dir.path());
    let weights = std::fs::read(run.join("checkpoint/reward/autoencoder.bpk")).unwrap();
    let budget = ["train.total_steps=61440", "train.eval_every=6144"];
    for seed in 0..3 {
        let returns = reoptimise(&run, &dir.path().join(format!("trpo{seed}")), seed, &budget);
        assert!(
            returns[0] < 50.0,
            "TRPO seed {seed} starts near random: {returns:?}"
        );
        assert!(
            returns.iter().any(|&r| r >= 900.0),
            "TRPO seed {seed} on the frozen reward: {returns:?}"
        );
    }
    let ppo: Vec<&str> = budget
        .iter()
        .copied()
        .chain(["optimizer.kind=ppo"])
        .collect();
    let returns = reoptimise(&run, &dir.path().join("ppo"), 0, &ppo);
    assert!(returns.iter().any(|&r| r >= 900.0), "PPO: {returns:?}");
    let sac = [
        "optimizer.kind=sac",
        "optimizer.hidden=[64, 64]",
        "optimizer.learning_starts=1000",
        "train.total_steps=10000",
        "train.eval_every=2000",
    ];
    let into = dir.path().join("sac");
    let returns = reoptimise(&run, &into, 0, &sac);
    assert!(returns.iter().any(|&r| r >= 900.0), "SAC: {returns:?}");
    // Frozen: the re-optimising run saves the reward model as it loaded it.
    assert_eq!(
        std::fs::read(into.join("checkpoint/reward/autoencoder.bpk")).unwrap(),
        weights,
        "the frozen reward model is never updated"
    );
    // The command line's flag is the same run.
    let o = common::aeirl(
        &[
            "train",
            "--env",
            "inverted_pendulum",
            "--reward-from",
            &run.display().to_string(),
            "--set",
            "train.total_steps=2048",
            "--run-dir",
            &dir.path().join("cli").display().to_string(),
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = common::aeirl(
        &["train", "--algo", "gail", "--reward-from", "x"],
        dir.path(),
    );
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("cannot be used with"),
        "--reward-from with --algo: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn what_cannot_be_frozen_is_refused_saying_why() {
    let dir = tempfile::tempdir().unwrap();
    let err_with = |run: &Path, task: &str, set: Option<&str>| -> String {
        let layers = aeirl_train::config::ConfigSources {
            task: Some(task.into()),
            algo: Some("frozen".into()),
            sets: [format!("reward.run=\"{}\"", run.display())]
                .into_iter()
                .chain(set.map(str::to_string))
                .collect(),
            ..aeirl::args::default_sources()
        };
        let spec = aeirl_train::RunSpec {
            run_dir: Some(dir.path().join("out")),
            ..aeirl_train::RunSpec::from_layers(layers, aeirl_train::Objective::Imitation)
        };
        match spec.run() {
            Ok(_) => panic!("{} refused", run.display()),
            Err(e) => format!("{e:#}"),
        }
    };
    let err = |run: &Path, task: &str| err_with(run, task, None);
    assert!(err(&dir.path().join("nothing"), "inverted_pendulum").contains("no run there"));
    // A PWIL run: its reward is its demonstrations.
    let pwil = dir.path().join("pwil");
    let sets = vec!["train.total_steps=2048".to_string()];
    common::train_pendulum_layered("pwil", &[], &pwil, sets.clone(), false, 0).unwrap();
    assert!(err(&pwil, "inverted_pendulum").contains("nothing to freeze"));
    // An AEIRL reward of the pendulum cannot score Hopper's rows.
    let aeirl = dir.path().join("aeirl");
    common::train_pendulum_layered("aeirl", &[], &aeirl, sets, false, 0).unwrap();
    let e = err(&aeirl, "hopper");
    assert!(e.contains("learned on InvertedPendulum-v5"), "{e}");
    // Nothing to clone: a frozen reward's run has no demonstrations.
    let e = err_with(
        &aeirl,
        "inverted_pendulum",
        Some("imitation.bc.warm_start=100"),
    );
    assert!(e.contains("this run has no demonstrations"), "{e}");
    // A reward model without its saved state.
    std::fs::remove_dir_all(aeirl.join("checkpoint/reward")).unwrap();
    assert!(err(&aeirl, "inverted_pendulum").contains("no saved reward model"));
    assert!(
        !dir.path().join("out/metrics.csv").exists(),
        "refused before training"
    );
}
