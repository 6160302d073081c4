//! A whole training through the library API alone: a task, a learner and a reward model of this
//! test's own (no plugin crate, no command line), run by `Trainer::new(...).run()`.
//!
//! The task: a point on a line, x' = x + 0.1 a, reward -(x' - 1)^2, 20-step episodes. The learner:
//! a linear-Gaussian policy a = w0 x + w1 + 0.3 eps trained by a one-step policy gradient on the
//! rewards it is handed. On the environment's reward it learns to walk to x = 1; imitating with a
//! learned reward of -(a - 0.5)^2 it learns to act 0.5 instead: the trainer hands the learner the
//! reward model's reward, never the environment's.

use aeirl_core::Transitions;
use aeirl_core::dataset::Dataset;
use aeirl_core::reward::RewardModel;
use aeirl_core::{EnvConfig, Learner, OnPolicyOptimizer, Policy, PolicyOptimizer, Rollout, Stats};
use aeirl_train::imitation::ImitationConfig;
use aeirl_train::settings::RunConfig;
use aeirl_train::{Teacher, Trainer};
use common::{LineConfig, column, line_run};

mod common;
use anyhow::Result;
use rand::SeedableRng;
use rand_distr::Distribution;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// a = w0 x + w1 + sigma eps, trained by the one-step policy gradient of the rewards it is given.
#[derive(Serialize, Deserialize)]
struct Linear {
    w: [f64; 2],
    rng: rand_pcg::Pcg64,
}

const SIGMA: f64 = 0.3;

impl PolicyOptimizer for Linear {
    fn policy(&mut self) -> &mut dyn Policy {
        self
    }
    fn save(&self, dir: &Path) -> Result<()> {
        Ok(std::fs::write(
            dir.join("linear.json"),
            serde_json::to_string(self)?,
        )?)
    }
    fn load(&mut self, dir: &Path) -> Result<()> {
        *self = serde_json::from_str(&std::fs::read_to_string(dir.join("linear.json"))?)?;
        Ok(())
    }
}

impl OnPolicyOptimizer for Linear {
    fn steps_per_update(&self) -> usize {
        200
    }

    fn update(&mut self, r: &Rollout) -> Result<Stats> {
        let n = r.len() as f64;
        let baseline = r.rewards().iter().map(|&x| x as f64).sum::<f64>() / n;
        let mut grad = [0.0; 2];
        for i in 0..r.len() {
            let (x, a) = (
                r.transitions.observation(i)[0] as f64,
                r.transitions.action(i)[0] as f64,
            );
            let score = (a - (self.w[0] * x + self.w[1])) / (SIGMA * SIGMA);
            let adv = r.rewards()[i] as f64 - baseline;
            grad[0] += adv * score * x / n;
            grad[1] += adv * score / n;
        }
        for (w, g) in self.w.iter_mut().zip(grad) {
            *w += 0.5 * g;
        }
        Ok(Stats::from([("linear/bias".into(), self.w[1])]))
    }
}

impl Policy for Linear {
    fn act(&mut self, observations: &[f32], deterministic: bool, actions: &mut [f32]) {
        for (o, a) in observations.iter().zip(actions.iter_mut()) {
            let noise: f64 = if deterministic {
                0.0
            } else {
                rand_distr::StandardNormal.sample(&mut self.rng)
            };
            *a = (self.w[0] * *o as f64 + self.w[1] + SIGMA * noise) as f32;
        }
    }
}

/// A "learned" reward of -(a - 0.5)^2 that counts its updates.
struct Target {
    updates: usize,
}

impl RewardModel for Target {
    fn reward(&mut self, batch: &Transitions) -> Result<Vec<f32>> {
        Ok((0..batch.len())
            .map(|i| -(batch.action(i)[0] - 0.5).powi(2))
            .collect())
    }
    fn update(&mut self, expert: &Transitions, policy: &Transitions) -> Result<Stats> {
        assert_eq!(expert.len(), policy.len(), "equal-sized batches");
        self.updates += 1;
        Ok(Stats::from([(
            "target/updates".into(),
            self.updates as f64,
        )]))
    }
    fn save(&self, dir: &Path) -> Result<()> {
        Ok(std::fs::write(
            dir.join("updates"),
            self.updates.to_string(),
        )?)
    }
    fn load(&mut self, dir: &Path) -> Result<()> {
        self.updates = std::fs::read_to_string(dir.join("updates"))?.parse()?;
        Ok(())
    }
}

fn config(total_steps: u64) -> RunConfig {
    let imitation = ImitationConfig {
        g_steps: 2,
        d_steps: 3,
        reward_batch: 64,
        ..ImitationConfig::default()
    };
    line_run(3, total_steps, 3, imitation)
}

fn learner() -> Learner {
    Learner::on_policy(Linear {
        w: [0.0, 0.0],
        rng: rand_pcg::Pcg64::seed_from_u64(1),
    })
}

fn weights(run_dir: &Path) -> [f64; 2] {
    let text = std::fs::read_to_string(run_dir.join("checkpoint/linear.json")).unwrap();
    serde_json::from_str::<serde_json::Value>(&text).unwrap()["w"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect::<Vec<_>>()
        .try_into()
        .unwrap()
}

#[test]
fn a_training_on_the_environment_reward_learns_through_the_library_alone() {
    let dir = tempfile::tempdir().unwrap();
    let outcome = Trainer::new(config(20_000), dir.path().join("run"))
        .learner(learner())
        .run()
        .unwrap();
    let returns: Vec<f64> = outcome.evaluations.iter().map(|e| e.1).collect();
    println!("evaluations {returns:?}");
    // The untrained policy stands still at x = 0: about -20 per episode; walking to x = 1 at full
    // speed and stopping there scores about -4.
    let mut env = LineConfig {}.build().unwrap();
    let untrained = aeirl_train::episodes::evaluate(env.as_mut(), learner().policy(), 3, 0);
    assert!(untrained.iter().all(|&r| r < -15.0), "{untrained:?}");
    assert!(*returns.last().unwrap() > -6.0, "{returns:?}");
    assert_eq!(outcome.state.env_steps, 20_000);
    let iterations = column(&outcome.run_dir.join("metrics.csv"), "iteration");
    assert_eq!(iterations, (1..=100).map(f64::from).collect::<Vec<_>>());
    assert!(outcome.run_dir.join("checkpoint/trainer.json").is_file());
    assert!(outcome.run_dir.join("best/linear.json").is_file());
}

#[test]
fn imitation_hands_the_learner_the_reward_models_reward_and_resumes() {
    let mut demos = Dataset::new(1, 1);
    for i in 0..100 {
        let x = i as f64 * 0.05;
        let last = i % 20 == 19;
        demos.push(&[x], &[0.5], 0.0, &[x + 0.05], false, last, None);
    }
    let dir = tempfile::tempdir().unwrap();
    let run_dir = dir.path().join("run");
    let train = |total: u64, resume: bool| {
        let model: Box<dyn RewardModel> = Box::new(Target { updates: 0 });
        Trainer::new(config(total), &run_dir)
            .learner(learner())
            .teacher(Teacher::RewardModel {
                demonstrations: demos.clone(),
                model,
            })
            .resume(resume)
            .run()
            .unwrap()
    };
    train(8_000, false);
    let outcome = train(16_000, true);
    // 16,000 steps at 2 updates of 200 steps per iteration: 40 iterations of 3 reward updates.
    assert_eq!(outcome.state.iteration, 40);
    let metrics = outcome.run_dir.join("metrics.csv");
    assert_eq!(
        column(&metrics, "iteration"),
        (1..=40).map(f64::from).collect::<Vec<_>>(),
        "each iteration logged once across the resume"
    );
    assert_eq!(column(&metrics, "target/updates").last(), Some(&120.0));
    let [w0, w1] = weights(&outcome.run_dir);
    // The environment's reward would push the action to +1; the learned one wants 0.5.
    assert!((w1 - 0.5).abs() < 0.1 && w0.abs() < 0.5, "w = {w0}, {w1}");
}
