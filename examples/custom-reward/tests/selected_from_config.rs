//! The third-party reward model is selected by a config file alone, trains through the framework's
//! imitation loop, and checkpoints its own files.

use aeirl_train::config::ConfigSources;
use aeirl_train::{Objective, RunSpec};
use std::path::PathBuf;

#[test]
fn red_is_selected_from_config_and_learns_inverted_pendulum() {
    let mut plugins = aeirl::builtin_plugins();
    plugins.push(custom_reward::plugin());
    aeirl::plugins::install(&plugins).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let red = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("red.toml");
    let layers = ConfigSources {
        task: Some("inverted_pendulum".into()),
        files: vec![red],
        sets: vec![
            "train.total_steps=61440".into(),
            "train.eval_every=12288".into(),
            "train.eval_episodes=5".into(),
            "seed=0".into(),
        ],
        ..aeirl::args::default_sources()
    };
    let outcome = RunSpec {
        run_dir: Some(dir.path().to_path_buf()),
        ..RunSpec::from_layers(layers, Objective::Imitation)
    }
    .run()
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
