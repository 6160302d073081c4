//! Walker2d-v5: a two-legged planar walker (model `walker2d_v5.xml`, both feet with friction 1.9).

use super::{common_options, default_max_episode_steps, inside, task_plugin};
use crate::sim::{Data, Task, VelocityNoise, ctrl_cost_f32};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Walker2dConfig {
    /// A model file to load instead of Gymnasium's `walker2d_v5.xml`.
    pub xml_file: Option<PathBuf>,
    pub frame_skip: usize,
    pub forward_reward_weight: f64,
    pub ctrl_cost_weight: f64,
    pub healthy_reward: f64,
    pub terminate_when_unhealthy: bool,
    pub healthy_z_range: (f64, f64),
    pub healthy_angle_range: (f64, f64),
    pub reset_noise_scale: f64,
    pub exclude_current_positions_from_observation: bool,
    pub max_episode_steps: usize,
}

impl Default for Walker2dConfig {
    fn default() -> Self {
        Self {
            xml_file: None,
            frame_skip: 4,
            forward_reward_weight: 1.0,
            ctrl_cost_weight: 1e-3,
            healthy_reward: 1.0,
            terminate_when_unhealthy: true,
            healthy_z_range: (0.8, 2.0),
            healthy_angle_range: (-1.0, 1.0),
            reset_noise_scale: 5e-3,
            exclude_current_positions_from_observation: true,
            max_episode_steps: default_max_episode_steps(),
        }
    }
}

impl Task for Walker2dConfig {
    const ID: &'static str = "Walker2d-v5";
    const XML: &'static str = "walker2d_v5.xml";
    const VELOCITY_NOISE: VelocityNoise = VelocityNoise::Uniform;

    common_options!();
    fn position(&self, data: &Data) -> [f64; 2] {
        [data.qpos()[0], 0.0]
    }
    fn observe(&self, data: &Data, out: &mut Vec<f64>) {
        let skip = self.exclude_current_positions_from_observation as usize;
        out.extend_from_slice(&data.qpos()[skip..]);
        out.extend(data.qvel().iter().map(|v| v.clamp(-10.0, 10.0)));
    }
    fn reward(&self, data: &Data, velocity: [f64; 2], action: &[f32], _obs: &[f64]) -> (f64, bool) {
        let qpos = data.qpos();
        let healthy =
            inside(qpos[1], self.healthy_z_range) && inside(qpos[2], self.healthy_angle_range);
        let rewards =
            self.forward_reward_weight * velocity[0] + healthy as u8 as f64 * self.healthy_reward;
        let reward = rewards - ctrl_cost_f32(self.ctrl_cost_weight, action);
        (reward, !healthy && self.terminate_when_unhealthy)
    }
}

task_plugin!(
    Walker2dConfig,
    "Walker2d-v5",
    "two-legged planar walker, 17-d obs, 6-d action"
);
