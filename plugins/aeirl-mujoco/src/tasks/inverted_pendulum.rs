//! InvertedPendulum-v5: balance a pole on a cart; a fast task for tests.

use super::{common_options, default_max_episode_steps, task_plugin};
use crate::sim::{Data, Task, VelocityNoise};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InvertedPendulumConfig {
    /// A model file to load instead of Gymnasium's `inverted_pendulum.xml`.
    pub xml_file: Option<PathBuf>,
    pub frame_skip: usize,
    pub reset_noise_scale: f64,
    pub max_episode_steps: usize,
}

impl Default for InvertedPendulumConfig {
    fn default() -> Self {
        Self {
            xml_file: None,
            frame_skip: 2,
            reset_noise_scale: 0.01,
            max_episode_steps: default_max_episode_steps(),
        }
    }
}

impl Task for InvertedPendulumConfig {
    const ID: &'static str = "InvertedPendulum-v5";
    const XML: &'static str = "inverted_pendulum.xml";
    const VELOCITY_NOISE: VelocityNoise = VelocityNoise::Uniform;

    common_options!();
    fn position(&self, _data: &Data) -> [f64; 2] {
        [0.0, 0.0]
    }
    fn observe(&self, data: &Data, out: &mut Vec<f64>) {
        out.extend_from_slice(data.qpos());
        out.extend_from_slice(data.qvel());
    }
    fn reward(
        &self,
        _data: &Data,
        _velocity: [f64; 2],
        _action: &[f32],
        obs: &[f64],
    ) -> (f64, bool) {
        let terminated = !obs.iter().all(|x| x.is_finite()) || obs[1].abs() > 0.2;
        (if terminated { 0.0 } else { 1.0 }, terminated)
    }
}

task_plugin!(
    InvertedPendulumConfig,
    "InvertedPendulum-v5",
    "cart-pole balance, 4-d obs, 1-d action (fast, for tests)"
);
