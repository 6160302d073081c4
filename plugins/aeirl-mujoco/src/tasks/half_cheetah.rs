//! HalfCheetah-v5: a planar running cheetah; never terminates.

use super::{common_options, default_max_episode_steps, task_plugin};
use crate::sim::{Data, Task, VelocityNoise, ctrl_cost_f32};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HalfCheetahConfig {
    /// A model file to load instead of Gymnasium's `half_cheetah.xml`.
    pub xml_file: Option<PathBuf>,
    pub frame_skip: usize,
    pub forward_reward_weight: f64,
    pub ctrl_cost_weight: f64,
    pub reset_noise_scale: f64,
    pub exclude_current_positions_from_observation: bool,
    pub max_episode_steps: usize,
}

impl Default for HalfCheetahConfig {
    fn default() -> Self {
        Self {
            xml_file: None,
            frame_skip: 5,
            forward_reward_weight: 1.0,
            ctrl_cost_weight: 0.1,
            reset_noise_scale: 0.1,
            exclude_current_positions_from_observation: true,
            max_episode_steps: default_max_episode_steps(),
        }
    }
}

impl Task for HalfCheetahConfig {
    const ID: &'static str = "HalfCheetah-v5";
    const XML: &'static str = "half_cheetah.xml";
    const VELOCITY_NOISE: VelocityNoise = VelocityNoise::Normal;

    common_options!();
    fn position(&self, data: &Data) -> [f64; 2] {
        [data.qpos()[0], 0.0]
    }
    fn observe(&self, data: &Data, out: &mut Vec<f64>) {
        let skip = self.exclude_current_positions_from_observation as usize;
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
    HalfCheetahConfig,
    "HalfCheetah-v5",
    "planar cheetah, 17-d obs, 6-d action"
);
