//! The task of the library's tests: a point on a line, x' = x + 0.1 a (a in [-1, 1]), reward
//! -(x' - 1)^2, 20-step episodes from x in [-0.1, 0.1).

use aeirl_core::{BoxSpace, EnvConfig, EnvSpec, Environment, Step};
use anyhow::Result;
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

pub struct Line {
    spec: EnvSpec,
    x: f64,
    t: usize,
    rng: rand_pcg::Pcg64,
}

impl Environment for Line {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }
    fn reset(&mut self, seed: Option<u64>) -> Vec<f64> {
        if let Some(s) = seed {
            self.rng = rand_pcg::Pcg64::seed_from_u64(s);
        }
        self.x = self.rng.random_range(-0.1..0.1);
        self.t = 0;
        vec![self.x]
    }
    fn step(&mut self, action: &[f32]) -> Step {
        self.x += 0.1 * action[0] as f64;
        self.t += 1;
        Step {
            observation: vec![self.x],
            reward: -(self.x - 1.0).powi(2),
            terminated: false,
            truncated: self.t >= 20,
        }
    }
}

#[derive(Debug, Default, Serialize, Deserialize)]
pub struct LineConfig {}

#[typetag::serde(name = "Line-v0")]
impl EnvConfig for LineConfig {
    fn build(&self) -> Result<Box<dyn Environment>> {
        Ok(Box::new(Line {
            spec: EnvSpec {
                id: "Line-v0".into(),
                observation_space: BoxSpace::unbounded(1),
                action_space: BoxSpace::new(vec![-1.0], vec![1.0]),
                max_episode_steps: Some(20),
            },
            x: 0.0,
            t: 0,
            rng: rand_pcg::Pcg64::seed_from_u64(0),
        }))
    }
}
