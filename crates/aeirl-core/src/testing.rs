//! Small tasks for tests of the generic machinery (`feature = "testing"`, and core's own tests): a
//! random walk (`Walk-v0`, registered like any plugin) and a counter.

use crate::env::{BoxSpace, EnvConfig, EnvSpec, Environment, Step, TimeLimit};
use anyhow::Result;
use serde::{Deserialize, Serialize};

/// A one-dimensional random walk that terminates beyond |x| > 1, for tests of the generic machinery.
pub struct Walk {
    spec: EnvSpec,
    x: f64,
    rng: rand_pcg::Pcg64Mcg,
}

impl Default for Walk {
    fn default() -> Self {
        Self::new()
    }
}

impl Walk {
    /// `Walk-v0`: x starts near 0 and moves by 0.1 times the action (in [-1, 1]); the reward is -|x|,
    /// and there is no time limit.
    pub fn new() -> Self {
        Self {
            spec: EnvSpec {
                id: "Walk-v0".into(),
                observation_space: BoxSpace::unbounded(1),
                action_space: BoxSpace::new(vec![-1.0], vec![1.0]),
                max_episode_steps: None,
            },
            x: 0.0,
            rng: rand_pcg::Pcg64Mcg::new(0),
        }
    }
}

impl Environment for Walk {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }
    fn reset(&mut self, seed: Option<u64>) -> Vec<f64> {
        use rand::Rng;
        if let Some(s) = seed {
            self.rng = rand::SeedableRng::seed_from_u64(s);
        }
        self.x = self.rng.random_range(-0.1..0.1);
        vec![self.x]
    }
    fn step(&mut self, action: &[f32]) -> Step {
        self.x += 0.1 * action[0] as f64;
        Step {
            observation: vec![self.x],
            reward: -self.x.abs(),
            terminated: self.x.abs() > 1.0,
            truncated: false,
        }
    }
}

/// Counts its steps (the observation) and terminates at `end`, for tests of row bookkeeping.
pub struct Counter {
    spec: EnvSpec,
    count: f64,
    end: f64,
}

/// [`Counter`]'s task: `Counter-v0`, one unbounded observation dimension, one action in [-1, 1].
pub fn counter_spec() -> EnvSpec {
    EnvSpec {
        id: "Counter-v0".into(),
        observation_space: BoxSpace::unbounded(1),
        action_space: BoxSpace::new(vec![-1.0], vec![1.0]),
        max_episode_steps: None,
    }
}

impl Counter {
    /// A counter that terminates at its `end`-th step (reward 1 per step).
    pub fn new(end: usize) -> Self {
        Self {
            spec: counter_spec(),
            count: 0.0,
            end: end as f64,
        }
    }
}

impl Environment for Counter {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }
    fn reset(&mut self, _seed: Option<u64>) -> Vec<f64> {
        self.count = 0.0;
        vec![0.0]
    }
    fn step(&mut self, _action: &[f32]) -> Step {
        self.count += 1.0;
        Step {
            observation: vec![self.count],
            reward: 1.0,
            terminated: self.count >= self.end,
            truncated: false,
        }
    }
}

/// The config of the test task, registered like any plugin.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WalkConfig {
    /// The time limit the built walk gets ([`TimeLimit`]).
    pub max_episode_steps: usize,
    /// For the config tests only: [`build`](EnvConfig::build) ignores it ([`Walk`] always moves
    /// by 0.1 times the action).
    pub step_size: f64,
}

impl Default for WalkConfig {
    fn default() -> Self {
        Self {
            max_episode_steps: 5,
            step_size: 0.1,
        }
    }
}

#[typetag::serde(name = "Walk-v0")]
impl EnvConfig for WalkConfig {
    fn build(&self) -> Result<Box<dyn Environment>> {
        Ok(Box::new(TimeLimit::new(
            Walk::new(),
            self.max_episode_steps,
        )))
    }
}

crate::register_plugin!(dyn EnvConfig, WalkConfig, "a 1-d random walk for tests");
