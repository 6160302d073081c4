//! State-only imitation: demonstrations without actions (a dataset with no `actions`, or a dataset's
//! dropped by `imitation.observations_only`), with reward models that read (s, s') (the adversarial
//! ones, `reward.input = "state-next-state"`) or observations (PWIL, `reward.use_actions = false`).
//! Each method learns InvertedPendulum-v5 from the shipped 25-episode dataset's states (AEIRL,
//! its VAE form and GAIL: >= 900 in each of three seeds within 61,440 env steps, ending there in two,
//! `common::learns_the_pendulum`; the slower learners with a longer budget, as they need with
//! actions too), and whatever needs the expert's actions says so before anything trains.

mod common;
use aeirl_core::dataset::Dataset;
use std::path::PathBuf;

fn state_only_profile() -> PathBuf {
    common::config_dir().join("profile/state-only.toml")
}

/// The shipped pendulum demonstrations written without their actions.
fn states_only_file(dir: &std::path::Path) -> PathBuf {
    let shipped = common::config_dir().join("../data/inverted_pendulum-expert-25.npz");
    let mut data = Dataset::load(&shipped, None).unwrap();
    data.drop_actions();
    let file = dir.join("pendulum-states.npz");
    data.save(&file).unwrap();
    let back = Dataset::load(&file, None).unwrap();
    assert!(!back.has_actions(), "the file holds no `actions`");
    file
}

#[test]
fn aeirl_learns_the_pendulum_from_a_dataset_without_actions() {
    let dir = tempfile::tempdir().unwrap();
    let file = states_only_file(dir.path());
    common::learns_the_pendulum(
        "aeirl-state-only",
        &[],
        &[
            "imitation.observations_only=false".into(),
            format!("imitation.dataset=\"{}\"", file.display()),
        ],
    );
}

#[test]
fn the_auto_encoder_variants_learn_the_pendulum_from_states() {
    let profile = [state_only_profile()];
    common::learns_the_pendulum("aeirl-vae", &profile, &[]);
    // The JS forms learn the pendulum more slowly with actions too: at 61,440 env steps neither
    // reaches 900 in more than one seed of three (this machine, AMD EPYC Zen 5); at 153,600
    // aeirl-exp with actions reaches and ends there in two, as it does from states.
    let longer = |reach, end| common::Pendulum {
        steps: 153_600,
        reach,
        end,
    };
    common::learns_the_pendulum_within("aeirl-sigmoid", &profile, &[], longer(3, 2));
    common::learns_the_pendulum_within("aeirl-exp", &profile, &[], longer(2, 2));
}

#[test]
fn gail_learns_the_pendulum_from_states() {
    common::learns_the_pendulum("gail-state-only", &[], &[]);
}

/// AIRL's state-only reward, g(s) + gamma h(s') - h(s): the discriminator reads no action, but its
/// D = exp(f) / (exp(f) + pi(a|s)) reads the learner's density of the expert's actions, so these
/// demonstrations keep them.
#[test]
fn airl_with_a_state_only_reward_learns_the_pendulum() {
    common::learns_the_pendulum("airl-state-only", &[], &[]);
}

/// PWIL learns the pendulum slowly with actions too (at 153,600 env steps one seed of three reaches
/// 900 with them, two from states alone; this machine, AMD EPYC Zen 5).
#[test]
fn pwil_learns_the_pendulum_from_states() {
    let ask = common::Pendulum {
        steps: 153_600,
        reach: 2,
        end: 1,
    };
    common::learns_the_pendulum_within("pwil-state-only", &[], &[], ask);
}

#[test]
fn what_needs_the_expert_actions_says_so_before_training() {
    let dir = tempfile::tempdir().unwrap();
    let file = states_only_file(dir.path());
    let dataset = format!("imitation.dataset=\"{}\"", file.display());
    let err = |algo: &str, files: &[PathBuf], sets: &[&str]| -> String {
        let run = tempfile::tempdir().unwrap();
        let mut all: Vec<String> = vec!["train.total_steps=2048".into()];
        all.extend(sets.iter().map(|s| s.to_string()));
        let Err(e) = common::train_pendulum_layered(algo, files, run.path(), all, false, 0) else {
            panic!("{algo} {sets:?}: refused");
        };
        assert!(
            !run.path().join("metrics.csv").exists(),
            "{algo} {sets:?}: refused before training"
        );
        format!("{e:#}")
    };
    let profile = [state_only_profile()];
    let cases: Vec<(String, &str)> = vec![
        // The paper's AEIRL reads (s, a).
        (
            err(
                "aeirl",
                &[],
                &[&dataset, "imitation.match_exploration_noise=false"],
            ),
            "this [reward] model reads the expert's actions",
        ),
        (
            err("pwil", &[], &["imitation.observations_only=true"]),
            "imitation.observations_only = true drops their actions",
        ),
        // AIRL's discriminator reads log pi(a|s) on the expert's rows too.
        (
            err("airl", &profile, &[]),
            "this [reward] model reads the expert's actions",
        ),
        (
            err("bc", &[], &["imitation.observations_only=true"]),
            "behaviour cloning (imitation.mode = \"bc\") learns the expert's actions",
        ),
        (
            err("aeirl-state-only", &[], &["imitation.bc.warm_start=100"]),
            "imitation.bc.warm_start clones the expert's actions",
        ),
        (
            err(
                "aeirl-state-only",
                &[],
                &["imitation.match_exploration_noise=true"],
            ),
            "imitation.match_exploration_noise perturbs the expert's actions",
        ),
    ];
    for (message, expected) in &cases {
        assert!(message.contains(expected), "{expected:?} in: {message}");
        assert!(message.contains("hold states only"), "{message}");
    }
    // The file's name is in the message when the file itself has no actions.
    assert!(cases[0].0.contains("pendulum-states.npz"), "{}", cases[0].0);
}
