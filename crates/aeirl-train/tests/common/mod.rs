//! The task of the library's tests: a point on a line, x' = x + 0.1 a (a in [-1, 1]), reward
//! -(x' - 1)^2, 20-step episodes from x in [-0.1, 0.1).

use aeirl_core::{BoxSpace, EnvConfig, EnvSpec, Environment, Step};
use aeirl_train::imitation::ImitationConfig;
use aeirl_train::settings::{RunConfig, TrainConfig, VecEnvConfig};
use anyhow::Result;
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};
use std::path::Path;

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

/// A run of the line task: `total_steps` env steps, an evaluation of `eval_episodes` episodes and a
/// checkpoint every 2000 steps, with the given seed and imitation schedule; no plugin sections.
pub fn line_run(
    seed: u64,
    total_steps: u64,
    eval_episodes: usize,
    imitation: ImitationConfig,
) -> RunConfig {
    RunConfig {
        seed,
        out_dir: "runs".into(),
        vec_env: VecEnvConfig::default(),
        env: Box::new(LineConfig {}),
        optimizer: None,
        train: TrainConfig {
            total_steps,
            eval_every: 2000,
            eval_episodes,
            checkpoint_every: 2000,
            ..TrainConfig::default()
        },
        reward: None,
        imitation,
    }
}

/// One column of a run's CSV file.
pub fn column(file: &Path, name: &str) -> Vec<f64> {
    aeirl_train::metrics::read_columns(file, &[name])
        .unwrap()
        .into_iter()
        .map(|r| r[0])
        .collect()
}
