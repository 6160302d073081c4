//! The third-party reward model is selected by a config file alone, trains through the framework's
//! imitation loop, and checkpoints its own files.

use aeirl::args::ConfigArgs;
use aeirl::train::{TrainArgs, train};
use aeirl_train::Objective;
use std::path::PathBuf;

#[test]
fn red_is_selected_from_config_and_learns_inverted_pendulum() {
    let mut plugins = aeirl::builtin_plugins();
    plugins.push(custom_reward::plugin());
    aeirl::plugins::install(&plugins).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let red = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("red.toml");
    let outcome = train(
        &TrainArgs {
            config: ConfigArgs {
                env: Some("inverted_pendulum".into()),
                configs: vec![red],
                sets: vec![
                    "train.total_steps=61440".into(),
                    "train.eval_every=12288".into(),
                    "train.eval_episodes=5".into(),
                ],
                ..ConfigArgs::default()
            },
            run_dir: Some(dir.path().to_path_buf()),
            resume: false,
            fresh: false,
            empty_replay: false,
            seed: Some(0),
        },
        Objective::Imitation,
    )
    .unwrap();
    let config = std::fs::read_to_string(dir.path().join("config.toml")).unwrap();
    assert!(config.contains("kind = \"red\""), "{config}");
    for file in [
        "red_target.bpk",
        "red_predictor.bpk",
        "red_predictor_adam.bpk",
        "red.json",
    ] {
        assert!(
            dir.path().join("checkpoint/reward").join(file).is_file(),
            "{file}"
        );
    }
    let first = outcome.evaluations[0].1;
    let best = outcome
        .evaluations
        .iter()
        .map(|e| e.1)
        .fold(f64::MIN, f64::max);
    assert!(
        first < 50.0 && best >= 900.0,
        "RED: {:?}",
        outcome.evaluations
    );
}
