//! The off-policy schedule, proven with a toy learner before SAC: tabular Q-learning (x in bins of
//! 0.1, actions -1, 0, +1) on the line task, trained from replay minibatches.
//! - On the environment's reward it learns to walk to x = 1 and stay there.
//! - Imitating, every minibatch is relabelled by the reward model as it is at that moment (a reward
//!   that is its own update count), although the buffer holds rows of many earlier versions; and
//!   the replay buffer is saved with the checkpoint (its new rows into the run's store), so a resumed
//!   run logs every iteration once.

use aeirl_core::Transitions;
use aeirl_core::dataset::Dataset;
use aeirl_core::reward::RewardModel;
use aeirl_core::{Learner, OffPolicy, OffPolicyOptimizer, Policy, PolicyOptimizer, Stats};
use aeirl_train::imitation::ImitationConfig;
use aeirl_train::settings::RunConfig;
use aeirl_train::{Teacher, Trainer};
use anyhow::Result;
use common::{LineConfig, column, line_run};
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::sync::{Arc, Mutex};

mod common;

const BINS: usize = 30;
const ACTIONS: [f32; 3] = [-1.0, 0.0, 1.0];

fn bin(x: f32) -> usize {
    ((x + 0.5) / 0.1).floor().clamp(0.0, (BINS - 1) as f32) as usize
}

#[derive(Serialize, Deserialize)]
struct QTable {
    q: Vec<[f64; 3]>,
    rng: rand_pcg::Pcg64,
    /// The rewards of every minibatch it was given (not saved: the test reads it).
    #[serde(skip)]
    seen: Option<Arc<Mutex<Vec<Vec<f32>>>>>,
}

impl QTable {
    fn greedy(&self, x: f32) -> usize {
        let q = &self.q[bin(x)];
        (0..3).max_by(|&a, &b| q[a].total_cmp(&q[b])).unwrap()
    }
}

impl Policy for QTable {
    fn act(&mut self, observations: &[f32], deterministic: bool, actions: &mut [f32]) {
        for (o, a) in observations.iter().zip(actions.iter_mut()) {
            let i = if !deterministic && self.rng.random::<f64>() < 0.2 {
                self.rng.random_range(0..3)
            } else {
                self.greedy(*o)
            };
            *a = ACTIONS[i];
        }
    }
}

impl PolicyOptimizer for QTable {
    fn policy(&mut self) -> &mut dyn Policy {
        self
    }
    fn save(&self, dir: &Path) -> Result<()> {
        Ok(std::fs::write(
            dir.join("q.json"),
            serde_json::to_string(self)?,
        )?)
    }
    fn load(&mut self, dir: &Path) -> Result<()> {
        let seen = self.seen.take();
        *self = serde_json::from_str(&std::fs::read_to_string(dir.join("q.json"))?)?;
        self.seen = seen;
        Ok(())
    }
}

impl OffPolicyOptimizer for QTable {
    fn schedule(&self) -> OffPolicy {
        OffPolicy {
            buffer_capacity: 20_000,
            warmup_steps: 1000,
            update_every: 20,
            gradient_steps: 5,
            batch_size: 64,
        }
    }
    fn update_batch(&mut self, batch: &Transitions) -> Result<Stats> {
        let rewards = &batch.rewards;
        if let Some(seen) = &self.seen {
            seen.lock().unwrap().push(rewards.to_vec());
        }
        let mut td = 0.0;
        for (i, &r) in rewards.iter().enumerate() {
            let (s, a) = (bin(batch.observation(i)[0]), batch.action(i)[0]);
            // The nearest of the three (warm-up actions are uniform in [-1, 1]).
            let a = (a.round().clamp(-1.0, 1.0) + 1.0) as usize;
            let next = self.q[bin(batch.next_observation(i)[0])];
            let bootstrap = if batch.terminated[i] {
                0.0
            } else {
                next.iter().copied().fold(f64::MIN, f64::max)
            };
            let err = r as f64 + 0.9 * bootstrap - self.q[s][a];
            self.q[s][a] += 0.2 * err;
            td += err.abs() / rewards.len() as f64;
        }
        Ok(Stats::from([("q/td_error".into(), td)]))
    }
}

fn learner(seen: Option<Arc<Mutex<Vec<Vec<f32>>>>>) -> Learner {
    Learner::off_policy(QTable {
        // Untrained, it prefers walking left.
        q: vec![[1e-3, 0.0, 0.0]; BINS],
        rng: rand_pcg::Pcg64::seed_from_u64(2),
        seen,
    })
}

/// A reward that is the number of updates it has had, for every row.
struct Versioned {
    version: usize,
}

impl RewardModel for Versioned {
    fn reward(&mut self, batch: &Transitions) -> Result<Vec<f32>> {
        Ok(vec![self.version as f32; batch.len()])
    }
    fn update(&mut self, _expert: &Transitions, _policy: &Transitions) -> Result<Stats> {
        self.version += 1;
        Ok(Stats::new())
    }
    fn save(&self, dir: &Path) -> Result<()> {
        Ok(std::fs::write(
            dir.join("version"),
            self.version.to_string(),
        )?)
    }
    fn load(&mut self, dir: &Path) -> Result<()> {
        self.version = std::fs::read_to_string(dir.join("version"))?.parse()?;
        Ok(())
    }
}

/// Demonstrations walking right at full speed: 40 rows, two episodes of 20.
fn walking_demos() -> Dataset {
    let mut demos = Dataset::new(1, 1);
    for i in 0..40 {
        let x = i as f64 * 0.05;
        demos.push(&[x], &[1.0], 0.0, &[x + 0.1], false, i % 20 == 19, None);
    }
    demos
}

fn config(total_steps: u64) -> RunConfig {
    let imitation = ImitationConfig {
        d_steps: 1,
        reward_batch: 32,
        ..ImitationConfig::default()
    };
    line_run(5, total_steps, 2, imitation)
}

#[test]
fn an_off_policy_learner_learns_the_environment_reward_from_replay() {
    let dir = tempfile::tempdir().unwrap();
    let outcome = Trainer::new(config(10_000), dir.path().join("run"))
        .learner(learner(None))
        .run()
        .unwrap();
    let returns: Vec<f64> = outcome.evaluations.iter().map(|e| e.1).collect();
    println!("evaluations {returns:?}");
    // The untrained table walks left at full speed: about -91.
    let mut env = aeirl_core::EnvConfig::build(&LineConfig {}).unwrap();
    let untrained = aeirl_train::episodes::evaluate(env.as_mut(), learner(None).policy(), 2, 0);
    assert!(untrained.iter().all(|&r| r < -30.0), "{untrained:?}");
    // Walking to x = 1 and staying there scores about -3.9.
    assert!(*returns.last().unwrap() > -5.0, "{returns:?}");
    let ckpt = outcome.run_dir.join("checkpoint");
    assert!(
        ckpt.join("replay_position.json").is_file()
            && outcome.run_dir.join("replay/replay.json").is_file(),
        "the checkpoint records the buffer's position; the run folder's store holds its rows"
    );
    assert!(
        !outcome.run_dir.join("best/replay_position.json").exists(),
        "and best/ does not"
    );
}

#[test]
fn every_minibatch_is_relabelled_by_the_reward_model_as_it_is_now() {
    let demos = walking_demos();
    let dir = tempfile::tempdir().unwrap();
    let run_dir = dir.path().join("run");
    let seen = Arc::new(Mutex::new(Vec::new()));
    let train = |total: u64, resume: bool| {
        let model: Box<dyn RewardModel> = Box::new(Versioned { version: 0 });
        Trainer::new(config(total), &run_dir)
            .learner(learner(Some(seen.clone())))
            .teacher(Teacher::RewardModel {
                demonstrations: demos.clone(),
                model,
            })
            .resume(resume)
            .run()
            .unwrap()
    };
    train(4000, false);
    let outcome = train(8000, true);
    // (8000 - 1000 warm-up) / 20 = 350 update phases of 5 minibatches, one reward update each.
    let batches = seen.lock().unwrap().clone();
    assert_eq!(batches.len(), 350 * 5);
    for (k, rewards) in batches.iter().enumerate() {
        // Phase p (from 0) is relabelled after p reward updates, whatever version scored a row
        // when it was collected: the buffer stores no learned reward.
        let phase = (k / 5) as f32;
        assert!(
            rewards.iter().all(|&r| r == phase),
            "minibatch {k}: {rewards:?}"
        );
    }
    let metrics = outcome.run_dir.join("metrics.csv");
    assert_eq!(
        column(&metrics, "iteration"),
        (1..=400).map(f64::from).collect::<Vec<_>>(),
        "each iteration logged once across the resume"
    );
    assert_eq!(outcome.state.env_steps, 8000);
}

/// A reward that marks the expert's rows: 1 for the demonstrations' action 0.5 (which neither the
/// table's actions nor, almost surely, a uniform warm-up action is), 0 otherwise.
struct ExpertMarker;

impl RewardModel for ExpertMarker {
    fn reward(&mut self, batch: &Transitions) -> Result<Vec<f32>> {
        Ok((0..batch.len())
            .map(|i| f32::from(batch.action(i)[0] == 0.5))
            .collect())
    }
    fn update(&mut self, _expert: &Transitions, _policy: &Transitions) -> Result<Stats> {
        Ok(Stats::new())
    }
    fn save(&self, _dir: &Path) -> Result<()> {
        Ok(())
    }
    fn load(&mut self, _dir: &Path) -> Result<()> {
        Ok(())
    }
}

fn marked_demos() -> Dataset {
    let mut demos = Dataset::new(1, 1);
    for i in 0..40 {
        let x = i as f64 * 0.05;
        demos.push(&[x], &[0.5], 0.0, &[x + 0.05], false, i % 20 == 19, None);
    }
    demos
}

#[test]
fn expert_in_batch_puts_that_share_of_expert_rows_into_every_minibatch_scored_by_the_reward_model()
{
    let dir = tempfile::tempdir().unwrap();
    let seen = Arc::new(Mutex::new(Vec::new()));
    let mut config = config(2000);
    config.imitation.expert_in_batch = 0.25;
    Trainer::new(config, dir.path().join("run"))
        .learner(learner(Some(seen.clone())))
        .teacher(Teacher::RewardModel {
            demonstrations: marked_demos(),
            model: Box::new(ExpertMarker),
        })
        .run()
        .unwrap();
    let batches = seen.lock().unwrap().clone();
    // (2000 - 1000 warm-up) / 20 = 50 update phases of 5 minibatches of 64 rows.
    assert_eq!(batches.len(), 50 * 5);
    for (k, rewards) in batches.iter().enumerate() {
        assert_eq!(rewards.len(), 64, "minibatch {k}");
        let expert = rewards.iter().filter(|&&r| r == 1.0).count();
        assert_eq!(expert, 16, "minibatch {k}: 0.25 x 64 expert rows");
    }
}

#[test]
fn expert_in_batch_without_a_reward_model_is_refused_and_out_of_range_shares_too() {
    let dir = tempfile::tempdir().unwrap();
    let mut config = config(2000);
    config.imitation.expert_in_batch = 0.5;
    let cloning = Teacher::Cloning {
        demonstrations: marked_demos(),
    };
    let Err(e) = Trainer::new(config, dir.path().join("run"))
        .learner(learner(None))
        .teacher(cloning)
        .run()
    else {
        panic!("an environment-reward run with expert_in_batch was accepted");
    };
    assert!(
        format!("{e:#}").contains("imitation.expert_in_batch needs an imitation run"),
        "{e:#}"
    );
    let bad = ImitationConfig {
        expert_in_batch: 1.5,
        ..ImitationConfig::default()
    };
    let e = bad.validate().unwrap_err();
    assert!(
        format!("{e:#}").contains("imitation.expert_in_batch"),
        "{e:#}"
    );
}

/// The minibatch rewards an imitation run with the `Versioned` reward hands its learner, trained to
/// `stops` in turn (resuming after the first).
fn learner_rewards(imitation: impl Fn(&mut ImitationConfig), stops: &[u64]) -> Vec<Vec<f32>> {
    let demos = walking_demos();
    let dir = tempfile::tempdir().unwrap();
    let seen = Arc::new(Mutex::new(Vec::new()));
    for (i, &total) in stops.iter().enumerate() {
        let mut config = config(total);
        imitation(&mut config.imitation);
        Trainer::new(config, dir.path().join("run"))
            .learner(learner(Some(seen.clone())))
            .teacher(Teacher::RewardModel {
                demonstrations: demos.clone(),
                model: Box::new(Versioned { version: 0 }),
            })
            .resume(i > 0)
            .run()
            .unwrap();
    }
    seen.lock().unwrap().clone()
}

#[test]
fn the_learner_sees_the_reward_raised_to_reward_power_and_scaled_by_running_statistics() {
    use aeirl_train::imitation::RewardNormalization;
    // Power 0.5 alone: minibatch k of phase p (p reward updates so far) holds sqrt(p).
    let powered = learner_rewards(|c| c.reward_power = 0.5, &[3000]);
    assert_eq!(powered.len(), 100 * 5);
    for (k, rewards) in powered.iter().enumerate() {
        let want = ((k / 5) as f64).sqrt() as f32;
        assert!(
            rewards.iter().all(|&r| r == want),
            "minibatch {k}: {rewards:?}"
        );
    }
    // With `scale`, each is divided by the running std of all so far: same sign, another size, and
    // a resumed run (statistics from the checkpoint) hands over exactly what an uninterrupted one does.
    let scale = |c: &mut ImitationConfig| {
        c.reward_power = 0.5;
        c.reward_normalization = RewardNormalization::Scale;
    };
    let scaled = learner_rewards(scale, &[3000]);
    let resumed = learner_rewards(scale, &[2000, 3000]);
    assert_eq!(scaled, resumed, "the statistics resume with the run");
    let last = (scaled.last().unwrap()[0], powered.last().unwrap()[0]);
    assert!(last.0 > 0.0 && last.0 != last.1, "{last:?}");
    // The std of sqrt(p) over phases 0..=99 (five minibatches of 64 each), computed here directly.
    let values: Vec<f64> = (0..100).map(|p| (p as f64).sqrt()).collect();
    let mean = values.iter().sum::<f64>() / 100.0;
    let sd = (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / 100.0).sqrt();
    assert!(
        ((last.0 as f64) - (last.1 as f64) / sd).abs() < 1e-3,
        "{last:?}, sd {sd}"
    );
}

#[test]
fn reward_shaping_without_a_reward_model_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let mut config = config(2000);
    config.imitation.reward_power = 0.5;
    let Err(e) = Trainer::new(config, dir.path().join("run"))
        .learner(learner(None))
        .run()
    else {
        panic!("an environment-reward run with reward_power was accepted");
    };
    assert!(
        format!("{e:#}").contains(
            "imitation.reward_power and imitation.reward_normalization shape a learned reward"
        ),
        "{e:#}"
    );
    let bad = ImitationConfig {
        reward_power: 0.0,
        ..ImitationConfig::default()
    };
    assert!(
        format!("{:#}", bad.validate().unwrap_err()).contains("imitation.reward_power"),
        "zero is refused"
    );
}
