//! Ant-v5: a four-legged robot walking in 3-D.

use super::{common_options, default_max_episode_steps, task_plugin};
use crate::sim::{Data, Task, VelocityNoise, ctrl_cost_f32, sum_of_squares};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AntConfig {
    /// A model file to load instead of Gymnasium's `ant.xml`.
    pub xml_file: Option<PathBuf>,
    pub frame_skip: usize,
    pub forward_reward_weight: f64,
    pub ctrl_cost_weight: f64,
    pub contact_cost_weight: f64,
    pub healthy_reward: f64,
    /// The body whose x-y motion is rewarded (index into the model's bodies).
    pub main_body: usize,
    pub terminate_when_unhealthy: bool,
    /// Healthy while z lies in [lo, hi] (inclusive, as in Gymnasium).
    pub healthy_z_range: (f64, f64),
    pub contact_force_range: (f64, f64),
    pub reset_noise_scale: f64,
    pub exclude_current_positions_from_observation: bool,
    pub include_cfrc_ext_in_observation: bool,
    pub max_episode_steps: usize,
}

impl Default for AntConfig {
    fn default() -> Self {
        Self {
            xml_file: None,
            frame_skip: 5,
            forward_reward_weight: 1.0,
            ctrl_cost_weight: 0.5,
            contact_cost_weight: 5e-4,
            healthy_reward: 1.0,
            main_body: 1,
            terminate_when_unhealthy: true,
            healthy_z_range: (0.2, 1.0),
            contact_force_range: (-1.0, 1.0),
            reset_noise_scale: 0.1,
            exclude_current_positions_from_observation: true,
            include_cfrc_ext_in_observation: true,
            max_episode_steps: default_max_episode_steps(),
        }
    }
}

impl AntConfig {
    /// `cfrc_ext` of every body, clipped to `contact_force_range`, body-major.
    fn contact_forces(&self, data: &Data) -> impl Iterator<Item = f64> + '_ {
        let (lo, hi) = self.contact_force_range;
        let forces: Vec<f64> = data
            .cfrc_ext()
            .iter()
            .flatten()
            .map(|f| f.clamp(lo, hi))
            .collect();
        forces.into_iter()
    }
}

impl Task for AntConfig {
    const ID: &'static str = "Ant-v5";
    const XML: &'static str = "ant.xml";
    const VELOCITY_NOISE: VelocityNoise = VelocityNoise::Normal;

    common_options!();
    fn position(&self, data: &Data) -> [f64; 2] {
        // As left by the last mj_step (see note N1 of the task reference): no extra kinematics.
        let p = data.xpos()[self.main_body];
        [p[0], p[1]]
    }
    fn observe(&self, data: &Data, out: &mut Vec<f64>) {
        let skip = if self.exclude_current_positions_from_observation {
            2
        } else {
            0
        };
        out.extend_from_slice(&data.qpos()[skip..]);
        out.extend_from_slice(data.qvel());
        if self.include_cfrc_ext_in_observation {
            out.extend(self.contact_forces(data).skip(6));
        }
    }
    fn reward(&self, data: &Data, velocity: [f64; 2], action: &[f32], _obs: &[f64]) -> (f64, bool) {
        let (qpos, qvel) = (data.qpos(), data.qvel());
        let finite = qpos.iter().chain(qvel).all(|x| x.is_finite());
        let (lo, hi) = self.healthy_z_range;
        let healthy = finite && lo <= qpos[2] && qpos[2] <= hi;
        let rewards =
            velocity[0] * self.forward_reward_weight + healthy as u8 as f64 * self.healthy_reward;
        let contact_cost = self.contact_cost_weight * sum_of_squares(self.contact_forces(data));
        let costs = ctrl_cost_f32(self.ctrl_cost_weight, action) + contact_cost;
        (rewards - costs, !healthy && self.terminate_when_unhealthy)
    }
}

task_plugin!(
    AntConfig,
    "Ant-v5",
    "four-legged ant, 105-d obs, 8-d action"
);
