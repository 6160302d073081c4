//! Hopper-v5: a one-legged robot that hops forward.

use super::{common_options, default_max_episode_steps, inside, task_plugin};
use crate::sim::{Data, Task, VelocityNoise, ctrl_cost_f32};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HopperConfig {
    /// A model file to load instead of Gymnasium's `hopper.xml`.
    pub xml_file: Option<PathBuf>,
    pub frame_skip: usize,
    pub forward_reward_weight: f64,
    pub ctrl_cost_weight: f64,
    pub healthy_reward: f64,
    pub terminate_when_unhealthy: bool,
    pub healthy_state_range: (f64, f64),
    pub healthy_z_range: (f64, f64),
    pub healthy_angle_range: (f64, f64),
    pub reset_noise_scale: f64,
    pub exclude_current_positions_from_observation: bool,
    pub max_episode_steps: usize,
}

impl Default for HopperConfig {
    fn default() -> Self {
        Self {
            xml_file: None,
            frame_skip: 4,
            forward_reward_weight: 1.0,
            ctrl_cost_weight: 1e-3,
            healthy_reward: 1.0,
            terminate_when_unhealthy: true,
            healthy_state_range: (-100.0, 100.0),
            healthy_z_range: (0.7, f64::INFINITY),
            healthy_angle_range: (-0.2, 0.2),
            reset_noise_scale: 5e-3,
            exclude_current_positions_from_observation: true,
            max_episode_steps: default_max_episode_steps(),
        }
    }
}

impl HopperConfig {
    fn is_healthy(&self, data: &Data) -> bool {
        let (qpos, qvel) = (data.qpos(), data.qvel());
        let state_ok = qpos[2..]
            .iter()
            .chain(qvel)
            .all(|&x| inside(x, self.healthy_state_range));
        state_ok
            && inside(qpos[1], self.healthy_z_range)
            && inside(qpos[2], self.healthy_angle_range)
    }
}

impl Task for HopperConfig {
    const ID: &'static str = "Hopper-v5";
    const XML: &'static str = "hopper.xml";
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
        let healthy = self.is_healthy(data);
        let rewards =
            self.forward_reward_weight * velocity[0] + healthy as u8 as f64 * self.healthy_reward;
        let reward = rewards - ctrl_cost_f32(self.ctrl_cost_weight, action);
        (reward, !healthy && self.terminate_when_unhealthy)
    }
}

task_plugin!(
    HopperConfig,
    "Hopper-v5",
    "one-legged hopper, 11-d obs, 3-d action"
);
