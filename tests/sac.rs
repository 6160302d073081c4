//! SAC through the whole tool: it learns InvertedPendulum-v5 on the environment's reward from
//! replay minibatches within 30k env steps (about 40 s here).

mod common;
use common::config_dir;

fn sets(pairs: &[&str]) -> Vec<String> {
    pairs.iter().map(|s| s.to_string()).collect()
}

#[test]
fn sac_learns_inverted_pendulum() {
    let dir = tempfile::tempdir().unwrap();
    let outcome = aeirl::train::train(
        &aeirl::train::TrainArgs {
            config: aeirl::args::ConfigArgs {
                env: Some("inverted_pendulum".into()),
                config_dir: Some(config_dir()),
                sets: sets(&[
                    "optimizer.kind=sac",
                    "optimizer.hidden=[64, 64]",
                    "optimizer.learning_starts=1000",
                    "train.total_steps=30000",
                    "train.eval_every=2000",
                    "train.eval_episodes=5",
                    "train.checkpoint_every=10000",
                    "train.log_every=500",
                ]),
                ..aeirl::args::ConfigArgs::default()
            },
            run_dir: Some(dir.path().join("run")),
            resume: false,
            seed: Some(0),
        },
        aeirl_train::Objective::Environment,
    )
    .unwrap();
    let returns: Vec<f64> = outcome.evaluations.iter().map(|e| e.1).collect();
    println!("evaluations {returns:?}");
    // The untrained (and the warming-up) policy drops the pole within about 100 steps.
    assert!(returns[0] < 200.0, "{returns:?}");
    let best_late = returns[returns.len() - 3..]
        .iter()
        .cloned()
        .fold(0.0, f64::max);
    assert!(best_late >= 900.0, "{returns:?}");
    // One metrics row per 500 env steps, and the buffer saved with the checkpoint.
    let metrics = std::fs::read_to_string(outcome.run_dir.join("metrics.csv")).unwrap();
    assert_eq!(metrics.lines().count(), 1 + 30000 / 500);
    assert!(
        outcome
            .run_dir
            .join("checkpoint/replay/replay.json")
            .is_file()
    );
}
