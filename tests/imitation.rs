//! Imitation that learns, from the shipped 25-episode InvertedPendulum-v5 dataset: AEIRL, GAIL and AIRL
//! reach >= 900 ground-truth return in each of three seeds and end there in at least two (a random
//! policy scores about 5), BC reaches >= 500; a run resumes
//! where it stopped, and a diverging run stops with the quantity named and the last good checkpoint
//! saved.

mod common;
use aeirl_train::TrainOutcome;

fn run(algo: &str, dir: &std::path::Path, sets: &[&str]) -> anyhow::Result<TrainOutcome> {
    train_with(algo, dir, sets, false)
}

/// `algo` on InvertedPendulum-v5 in `dir`, seed 0, small evaluations, then `sets`; `resume` continues
/// the run in `dir`.
fn train_with(
    algo: &str,
    dir: &std::path::Path,
    sets: &[&str],
    resume: bool,
) -> anyhow::Result<TrainOutcome> {
    let mut all = vec![
        "train.eval_every=6144".to_string(),
        "train.eval_episodes=5".to_string(),
    ];
    all.extend(sets.iter().map(|s| s.to_string()));
    common::train_pendulum(algo, dir, all, resume)
}

fn learns_the_pendulum(algo: &str) {
    common::learns_the_pendulum(algo, &[], &[]);
}

#[test]
fn aeirl_learns_inverted_pendulum_from_demonstrations() {
    learns_the_pendulum("aeirl");
}

#[test]
fn gail_learns_inverted_pendulum_from_demonstrations() {
    learns_the_pendulum("gail");
}

/// AIRL as AIRL: its reward f - log pi(a|s) reads the learner's policy density at every relabelling.
#[test]
fn airl_learns_inverted_pendulum_from_demonstrations() {
    learns_the_pendulum("airl");
}

#[test]
fn bc_learns_inverted_pendulum_from_demonstrations() {
    let dir = tempfile::tempdir().unwrap();
    let out = run(
        "bc",
        dir.path(),
        &[
            "imitation.bc.iterations=5000",
            "imitation.bc.eval_every=1000",
        ],
    )
    .unwrap();
    let last = out.evaluations.last().unwrap().1;
    assert!(
        last >= 500.0,
        "BC final return {last}: {:?}",
        out.evaluations
    );
    assert!(dir.path().join("checkpoint/policy.bpk").is_file());
}

#[test]
fn imitation_resumes_where_it_stopped() {
    let dir = tempfile::tempdir().unwrap();
    let sets = ["train.checkpoint_every=3072"];
    let first = run("pwil", dir.path(), &[sets[0], "train.total_steps=6144"]).unwrap();
    assert_eq!(first.state.iteration, 2);
    assert!(dir.path().join("checkpoint/reward/pwil.json").is_file());
    let resumed = train_with("gail", dir.path(), &["train.total_steps=12288"], true);
    // A checkpoint of one reward model does not load into another.
    assert!(resumed.is_err());

    let dir = tempfile::tempdir().unwrap();
    run("gail", dir.path(), &[sets[0], "train.total_steps=6144"]).unwrap();
    let resumed = train_with(
        "gail",
        dir.path(),
        &["train.total_steps=12288", sets[0]],
        true,
    )
    .unwrap();
    assert_eq!(resumed.state.iteration, 4);
    assert_eq!(resumed.state.env_steps, 12288);
    let metrics = std::fs::read_to_string(dir.path().join("metrics.csv")).unwrap();
    assert_eq!(metrics.lines().count(), 1 + 4, "{metrics}");
    assert!(
        dir.path()
            .join("checkpoint/reward/discriminator.bpk")
            .is_file()
    );
}

#[test]
fn a_diverging_run_names_the_quantity_and_keeps_the_last_good_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    let err = run(
        "gail",
        dir.path(),
        &[
            "train.total_steps=61440",
            "reward={kind = \"test-diverging\", after = 3}",
        ],
    )
    .err()
    .expect("diverges");
    let msg = format!("{err:#}");
    assert!(
        msg.contains("iteration")
            && msg.contains("diverged")
            && msg.contains("last good checkpoint"),
        "{msg}"
    );
    assert!(
        msg.contains("iteration 3") && msg.contains("`loss/reward_model` is inf"),
        "names the iteration, the quantity and its value: {msg}"
    );
    assert!(dir.path().join("checkpoint/trainer.json").is_file());
    assert!(!dir.path().join(".last_good").exists());
}

#[test]
fn a_bc_warm_start_runs_before_adversarial_training() {
    let dir = tempfile::tempdir().unwrap();
    let out = run(
        "gail",
        dir.path(),
        &["train.total_steps=3072", "imitation.bc.warm_start=2000"],
    )
    .unwrap();
    // The first evaluation (env step 0) is of the warm-started policy.
    let (steps, first) = out.evaluations[0];
    assert_eq!(steps, 0);
    assert!(first >= 500.0, "warm-started return {first}");
    let log = std::fs::read_to_string(dir.path().join("bc.csv")).unwrap();
    assert!(log.starts_with("bc/iteration,loss/bc"), "{log}");
    assert_eq!(out.state.env_steps, 3072);
}

#[test]
fn bc_resumes_from_its_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    let sets = ["imitation.bc.eval_every=1000", "train.eval_episodes=1"];
    let first = run(
        "bc",
        dir.path(),
        &[sets[0], sets[1], "imitation.bc.iterations=2000"],
    )
    .unwrap();
    assert_eq!(first.state.iteration, 2000);
    let resumed = train_with(
        "bc",
        dir.path(),
        &[sets[0], sets[1], "imitation.bc.iterations=3000"],
        true,
    )
    .unwrap();
    assert_eq!(resumed.state.iteration, 3000);
    let evals = std::fs::read_to_string(dir.path().join("eval.csv")).unwrap();
    assert_eq!(
        evals.lines().count(),
        1 + 3,
        "evaluations at 1000, 2000, 3000:\n{evals}"
    );
    let log = std::fs::read_to_string(dir.path().join("bc.csv")).unwrap();
    assert_eq!(log.lines().count(), 1 + 3, "bc.csv appended:\n{log}");
}

#[test]
fn a_budget_in_counted_timesteps_stops_where_the_authors_counter_says() {
    let dir = tempfile::tempdir().unwrap();
    let out = run(
        "gail",
        dir.path(),
        &[
            "train.unit=counted_steps",
            "train.total_steps=5000",
            "train.cadence_unit=iterations",
            "train.eval_every=2",
            "train.checkpoint_every=2",
        ],
    )
    .unwrap();
    let metrics = aeirl_train::metrics::read_columns(
        &dir.path().join("metrics.csv"),
        &["iteration", "env_steps", "counted_steps"],
    )
    .unwrap();
    let last = metrics.last().unwrap();
    let before = &metrics[metrics.len() - 2];
    assert!(last[2] >= 5000.0 && before[2] < 5000.0, "{metrics:?}");
    assert_eq!(out.state.counted_steps as f64, last[2]);
    for (prev, row) in metrics.iter().zip(&metrics[1..]) {
        // Per iteration, at most the last of its 3 rollouts (1024 steps) ends episodes that count,
        // each at most 1000 steps long from before it: never more than the 3 rollouts.
        let counted = row[2] - prev[2];
        assert!((0.0..=3072.0).contains(&counted), "{prev:?} -> {row:?}");
        assert_eq!(row[1] - prev[1], 3072.0);
    }
    // About a third of the env steps.
    let ratio = last[2] / last[1];
    assert!((0.2..0.5).contains(&ratio), "counted / env steps = {ratio}");
    let evals =
        aeirl_train::metrics::read_columns(&dir.path().join("eval.csv"), &["iteration"]).unwrap();
    let iterations: Vec<f64> = evals.iter().map(|r| r[0]).collect();
    assert!(
        iterations[..iterations.len() - 1]
            .iter()
            .enumerate()
            .all(|(i, &it)| it == 2.0 * i as f64),
        "every 2 iterations, and at the end: {iterations:?}"
    );
    assert_eq!(*iterations.last().unwrap(), last[0]);
}

/// A reward model that records the policy rows of every update (as bit patterns of their
/// observations), to see what the trainer hands it.
mod recorder {
    use aeirl_core::Transitions;
    use aeirl_core::reward::{RewardConfig, RewardContext, RewardModel};
    use serde::{Deserialize, Serialize};
    use std::collections::BTreeSet;
    use std::sync::Mutex;

    pub static UPDATES: Mutex<Vec<(usize, BTreeSet<Vec<u32>>)>> = Mutex::new(Vec::new());

    #[derive(Debug, Default, Serialize, Deserialize)]
    pub struct RecorderConfig {}

    #[typetag::serde(name = "test-recorder")]
    impl RewardConfig for RecorderConfig {
        fn build(&self, _: &RewardContext) -> anyhow::Result<Box<dyn RewardModel>> {
            Ok(Box::new(Recorder))
        }
    }

    aeirl_core::register_plugin!(dyn RewardConfig, RecorderConfig, "records its updates");

    /// A reward model whose update `after` reports an infinite loss (and whose rewards are NaN
    /// from then on): a divergence on demand.
    #[derive(Debug, Default, Serialize, Deserialize)]
    pub struct DivergingConfig {
        pub after: usize,
    }

    #[typetag::serde(name = "test-diverging")]
    impl RewardConfig for DivergingConfig {
        fn build(&self, _: &RewardContext) -> anyhow::Result<Box<dyn RewardModel>> {
            Ok(Box::new(Diverging {
                updates: 0,
                after: self.after,
            }))
        }
    }

    aeirl_core::register_plugin!(dyn RewardConfig, DivergingConfig, "diverges on demand");

    struct Diverging {
        updates: usize,
        after: usize,
    }

    impl RewardModel for Diverging {
        fn reward(&mut self, batch: &Transitions) -> anyhow::Result<Vec<f32>> {
            let r = if self.updates >= self.after {
                f32::NAN
            } else {
                1.0
            };
            Ok(vec![r; batch.len()])
        }
        fn update(
            &mut self,
            _: &Transitions,
            _: &Transitions,
        ) -> anyhow::Result<aeirl_core::Stats> {
            self.updates += 1;
            let loss = if self.updates >= self.after {
                f64::INFINITY
            } else {
                0.5
            };
            Ok(aeirl_core::Stats::from([(
                "loss/reward_model".to_string(),
                loss,
            )]))
        }
        fn save(&self, _: &std::path::Path) -> anyhow::Result<()> {
            Ok(())
        }
        fn load(&mut self, _: &std::path::Path) -> anyhow::Result<()> {
            Ok(())
        }
    }

    struct Recorder;

    impl RewardModel for Recorder {
        fn reward(&mut self, batch: &Transitions) -> anyhow::Result<Vec<f32>> {
            Ok(vec![1.0; batch.len()])
        }
        fn update(
            &mut self,
            _: &Transitions,
            policy: &Transitions,
        ) -> anyhow::Result<aeirl_core::Stats> {
            let rows = (0..policy.len())
                .map(|i| policy.observation(i).iter().map(|x| x.to_bits()).collect())
                .collect();
            UPDATES.lock().unwrap().push((policy.len(), rows));
            Ok(aeirl_core::Stats::new())
        }
        fn save(&self, _: &std::path::Path) -> anyhow::Result<()> {
            Ok(())
        }
        fn load(&mut self, _: &std::path::Path) -> anyhow::Result<()> {
            Ok(())
        }
    }
}

/// A reward model run one step after the other on the trainer's thread: a wrapper that asks for
/// log pi(a|s) (and does not use it), which keeps the trainer from overlapping its updates with the
/// next collection.
mod in_turn {
    use aeirl_core::reward::{RewardConfig, RewardContext, RewardModel};
    use aeirl_core::{Stats, Transitions};
    use serde::{Deserialize, Serialize};

    #[derive(Debug, Serialize, Deserialize)]
    pub struct InTurnConfig {
        pub inner: Box<dyn RewardConfig>,
    }

    impl Default for InTurnConfig {
        fn default() -> Self {
            Self {
                inner: Box::new(super::recorder::RecorderConfig {}),
            }
        }
    }

    #[typetag::serde(name = "test-in-turn")]
    impl RewardConfig for InTurnConfig {
        fn build(&self, ctx: &RewardContext) -> anyhow::Result<Box<dyn RewardModel>> {
            Ok(Box::new(InTurn(self.inner.build(ctx)?)))
        }
    }

    aeirl_core::register_plugin!(
        dyn RewardConfig,
        InTurnConfig,
        "its inner model, never overlapped"
    );

    struct InTurn(Box<dyn RewardModel>);

    impl RewardModel for InTurn {
        fn reward(&mut self, batch: &Transitions) -> anyhow::Result<Vec<f32>> {
            self.0.reward(batch)
        }
        fn needs_log_probs(&self) -> bool {
            true
        }
        fn update(&mut self, expert: &Transitions, policy: &Transitions) -> anyhow::Result<Stats> {
            assert!(policy.has_log_probs(), "the trainer filled in log pi(a|s)");
            self.0.update(expert, policy)
        }
        fn save(&self, dir: &std::path::Path) -> anyhow::Result<()> {
            self.0.save(dir)
        }
        fn load(&mut self, dir: &std::path::Path) -> anyhow::Result<()> {
            self.0.load(dir)
        }
    }
}

#[test]
fn the_reward_update_beside_the_next_collection_gives_the_bits_of_running_them_in_turn() {
    // AEIRL's reward model (configs/algo/aeirl.toml), with the overlap and without it.
    let reward = "reward={kind = \"adversarial\", lr = 3e-4, score = {kind = \"autoencoder\", target = \"expert-std\", hidden = [100, 100], reduction = \"sum\"}, divergence = {kind = \"ae-wasserstein\"}}";
    let (overlapped, in_turn) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let steps = "train.total_steps=12288";
    let a = run("aeirl", overlapped.path(), &[steps, reward]).unwrap();
    let wrapped = format!(
        "reward={{kind = \"test-in-turn\", inner = {}}}",
        reward.strip_prefix("reward=").unwrap()
    );
    let b = run("aeirl", in_turn.path(), &[steps, &wrapped]).unwrap();
    assert_eq!(
        a.state.env_steps, 12288,
        "no rollout collected past the budget"
    );
    assert_eq!(a.evaluations, b.evaluations);
    // Every logged quantity but the clocks, value by value.
    let table = |dir: &std::path::Path| {
        let text = std::fs::read_to_string(dir.join("metrics.csv")).unwrap();
        let mut lines = text.lines();
        let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
        let rows: Vec<Vec<String>> = lines
            .map(|l| l.split(',').map(String::from).collect())
            .collect();
        (header, rows)
    };
    let ((ha, ra), (hb, rb)) = (table(overlapped.path()), table(in_turn.path()));
    assert_eq!(ha, hb);
    assert_eq!(ra.len(), 4);
    let mut compared = 0;
    for (i, h) in ha.iter().enumerate() {
        if h.starts_with("time/") || h == "wall_seconds" {
            continue;
        }
        for (x, y) in ra.iter().zip(&rb) {
            assert_eq!(x[i], y[i], "{h}");
            compared += 1;
        }
    }
    assert!(ha.iter().any(|h| h == "loss/reward_model") && compared > 40);
}

#[test]
fn the_reward_model_learns_from_the_last_policy_buffer_rollouts() {
    let dir = tempfile::tempdir().unwrap();
    // Two iterations of 3 rollouts of 1024 steps; a buffer of 6 rollouts, minibatches as large as it.
    run(
        "gail",
        dir.path(),
        &[
            "reward={kind = \"test-recorder\"}",
            "train.total_steps=6144",
            "imitation.policy_buffer=6",
            "imitation.reward_batch=100000",
        ],
    )
    .unwrap();
    let updates = std::mem::take(&mut *recorder::UPDATES.lock().unwrap());
    assert_eq!(updates.len(), 2);
    assert_eq!(
        (updates[0].0, updates[1].0),
        (3072, 6144),
        "all rows of 3, then 6 rollouts"
    );
    assert!(
        updates[1].1.is_superset(&updates[0].1),
        "the second update still sees the first iteration's rollouts"
    );
}

#[test]
fn matched_exploration_noise_adds_the_policy_sigma_or_tops_noisy_demonstrations_up_to_it() {
    // (demonstrations' own noise, net of it, the noise added to their actions at policy sigma 1).
    for (demo_sigma, net, want) in [(0.0, true, 1.0), (0.6, false, 1.0), (0.6, true, 0.8)] {
        let dir = tempfile::tempdir().unwrap();
        run(
            "gail",
            dir.path(),
            &[
                "train.total_steps=3072",
                "imitation.match_exploration_noise=true",
                "optimizer.network.train_log_std=false",
                &format!("imitation.noise.sigma={demo_sigma}"),
                &format!("imitation.net_of_demonstration_noise={net}"),
            ],
        )
        .unwrap();
        let metrics = std::fs::read_to_string(dir.path().join("metrics.csv")).unwrap();
        let mut lines = metrics.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        let row: Vec<&str> = lines.next().unwrap().split(',').collect();
        let col = |name: &str| -> f64 {
            let i = header.iter().position(|h| *h == name).expect(name);
            row[i].parse().unwrap()
        };
        assert_eq!(col("policy/log_std_mean"), 0.0, "sigma stays 1");
        let added = col("reward/expert_action_noise");
        assert!(
            (added - want).abs() < 1e-6,
            "sigma_d {demo_sigma}, net {net}: {added}"
        );
    }
}
