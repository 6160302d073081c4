//! Humanoid-v5: a 3-D bipedal humanoid.

use super::{common_options, default_max_episode_steps, inside, task_plugin};
use crate::sim::{Data, Task, VelocityNoise, pairwise_sum, sum_of_squares};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HumanoidConfig {
    /// A model file to load instead of Gymnasium's `humanoid.xml`.
    pub xml_file: Option<PathBuf>,
    pub frame_skip: usize,
    pub forward_reward_weight: f64,
    pub ctrl_cost_weight: f64,
    pub contact_cost_weight: f64,
    pub contact_cost_range: (f64, f64),
    pub healthy_reward: f64,
    pub terminate_when_unhealthy: bool,
    pub healthy_z_range: (f64, f64),
    pub reset_noise_scale: f64,
    pub exclude_current_positions_from_observation: bool,
    pub include_cinert_in_observation: bool,
    pub include_cvel_in_observation: bool,
    pub include_qfrc_actuator_in_observation: bool,
    pub include_cfrc_ext_in_observation: bool,
    pub max_episode_steps: usize,
}

impl Default for HumanoidConfig {
    fn default() -> Self {
        Self {
            xml_file: None,
            frame_skip: 5,
            forward_reward_weight: 1.25,
            ctrl_cost_weight: 0.1,
            contact_cost_weight: 5e-7,
            contact_cost_range: (f64::NEG_INFINITY, 10.0),
            healthy_reward: 5.0,
            terminate_when_unhealthy: true,
            healthy_z_range: (1.0, 2.0),
            reset_noise_scale: 1e-2,
            exclude_current_positions_from_observation: true,
            include_cinert_in_observation: true,
            include_cvel_in_observation: true,
            include_qfrc_actuator_in_observation: true,
            include_cfrc_ext_in_observation: true,
            max_episode_steps: default_max_episode_steps(),
        }
    }
}

impl Task for HumanoidConfig {
    const ID: &'static str = "Humanoid-v5";
    const XML: &'static str = "humanoid.xml";
    const VELOCITY_NOISE: VelocityNoise = VelocityNoise::Uniform;

    common_options!();
    /// The mass-weighted centre of the bodies' `xipos` (world body included).
    fn position(&self, data: &Data) -> [f64; 2] {
        let mass = data.model().body_mass();
        let mut weighted = [0.0; 2];
        for (m, p) in mass.iter().zip(data.xipos()) {
            weighted[0] += m * p[0];
            weighted[1] += m * p[1];
        }
        let total = 0.0 + pairwise_sum(mass);
        [weighted[0] / total, weighted[1] / total]
    }
    fn observe(&self, data: &Data, out: &mut Vec<f64>) {
        let skip = if self.exclude_current_positions_from_observation {
            2
        } else {
            0
        };
        out.extend_from_slice(&data.qpos()[skip..]);
        out.extend_from_slice(data.qvel());
        if self.include_cinert_in_observation {
            out.extend(data.cinert()[1..].iter().flatten());
        }
        if self.include_cvel_in_observation {
            out.extend(data.cvel()[1..].iter().flatten());
        }
        if self.include_qfrc_actuator_in_observation {
            out.extend_from_slice(&data.qfrc_actuator()[6..]);
        }
        if self.include_cfrc_ext_in_observation {
            out.extend(data.cfrc_ext()[1..].iter().flatten());
        }
    }
    fn reward(
        &self,
        data: &Data,
        velocity: [f64; 2],
        _action: &[f32],
        _obs: &[f64],
    ) -> (f64, bool) {
        let healthy = inside(data.qpos()[2], self.healthy_z_range);
        let rewards =
            self.forward_reward_weight * velocity[0] + healthy as u8 as f64 * self.healthy_reward;
        // Humanoid's ctrl cost reads data.ctrl (float64), not the float32 action.
        let ctrl_cost = self.ctrl_cost_weight * sum_of_squares(data.ctrl().iter().copied());
        let (lo, hi) = self.contact_cost_range;
        let contact =
            self.contact_cost_weight * sum_of_squares(data.cfrc_ext().iter().flatten().copied());
        let costs = ctrl_cost + contact.clamp(lo, hi);
        (rewards - costs, !healthy && self.terminate_when_unhealthy)
    }
}

task_plugin!(
    HumanoidConfig,
    "Humanoid-v5",
    "3-D humanoid, 348-d obs, 17-d action"
);
