//! Swimmer-v5: a three-link swimmer in a viscous fluid; never terminates.

use super::{common_options, default_max_episode_steps, task_plugin};
use crate::sim::{Data, Task, VelocityNoise, ctrl_cost_f32};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SwimmerConfig {
    /// A model file to load instead of Gymnasium's `swimmer.xml`.
    pub xml_file: Option<PathBuf>,
    pub frame_skip: usize,
    pub forward_reward_weight: f64,
    pub ctrl_cost_weight: f64,
    pub reset_noise_scale: f64,
    pub exclude_current_positions_from_observation: bool,
    pub max_episode_steps: usize,
}

impl Default for SwimmerConfig {
    fn default() -> Self {
        Self {
            xml_file: None,
            frame_skip: 4,
            forward_reward_weight: 1.0,
            ctrl_cost_weight: 1e-4,
            reset_noise_scale: 0.1,
            exclude_current_positions_from_observation: true,
            max_episode_steps: default_max_episode_steps(),
        }
    }
}

impl Task for SwimmerConfig {
    const ID: &'static str = "Swimmer-v5";
    const XML: &'static str = "swimmer.xml";
    const VELOCITY_NOISE: VelocityNoise = VelocityNoise::Uniform;

    common_options!();
    fn position(&self, data: &Data) -> [f64; 2] {
        [data.qpos()[0], data.qpos()[1]]
    }
    fn observe(&self, data: &Data, out: &mut Vec<f64>) {
        let skip = if self.exclude_current_positions_from_observation {
            2
        } else {
            0
        };
        out.extend_from_slice(&data.qpos()[skip..]);
        out.extend_from_slice(data.qvel());
    }
    fn reward(
        &self,
        _data: &Data,
        velocity: [f64; 2],
        action: &[f32],
        _obs: &[f64],
    ) -> (f64, bool) {
        let forward = self.forward_reward_weight * velocity[0];
        (
            forward - ctrl_cost_f32(self.ctrl_cost_weight, action),
            false,
        )
    }
}

task_plugin!(
    SwimmerConfig,
    "Swimmer-v5",
    "three-link swimmer, 8-d obs, 2-d action"
);
