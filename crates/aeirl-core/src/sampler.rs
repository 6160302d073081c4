//! Collecting on-policy experience from a vectorised environment, and evaluating a policy.

use crate::env::{BoxSpace, Environment};
use crate::optimizer::{EpisodeStat, Rollout};
use crate::policy::Policy;
use crate::transition::Transitions;
use crate::vec_env::VecEnv;

/// Steps a [`VecEnv`] with a policy, across updates: episodes run on from one rollout to the next.
pub struct Sampler {
    venv: VecEnv,
    obs: Vec<Vec<f64>>,
    ep_return: Vec<f64>,
    ep_len: Vec<usize>,
    space: BoxSpace,
    /// Env steps taken so far.
    pub total_steps: u64,
    /// Seconds spent inside the environment's `step` so far.
    pub env_seconds: f64,
}

impl Sampler {
    /// Resets the copies (copy `i` with `seed + i`).
    pub fn new(mut venv: VecEnv, seed: u64) -> Self {
        let obs = venv.reset(Some(seed));
        let n = venv.len();
        let space = venv.spec().action_space.clone();
        Self {
            venv,
            obs,
            ep_return: vec![0.0; n],
            ep_len: vec![0; n],
            space,
            total_steps: 0,
            env_seconds: 0.0,
        }
    }

    pub fn num_envs(&self) -> usize {
        self.venv.len()
    }

    /// Collects at least `steps` rows (a whole number of steps of every copy), unscored. The
    /// policy's actions are clipped to the action bounds before they reach the environment; the
    /// rollout keeps them as sampled.
    pub fn collect(&mut self, policy: &mut dyn Policy, steps: usize) -> Rollout {
        let n = self.venv.len();
        let spec = self.venv.spec();
        let (obs_dim, act_dim) = (spec.observation_space.dim(), spec.action_space.dim());
        let rounds = steps.div_ceil(n).max(1);
        let rows = rounds * n;
        let mut t = Transitions::with_capacity(obs_dim, act_dim, rows);
        t.actions.resize(rows * act_dim, 0.0);
        let mut env_rewards = Vec::with_capacity(rows);
        let mut episodes = Vec::new();
        let mut clipped = vec![0.0f32; n * act_dim];
        for step_index in 0..rounds {
            let first = step_index * n;
            let obs_start = t.observations.len();
            for o in &self.obs {
                t.observations.extend(o.iter().map(|&x| x as f32));
            }
            let acts = &mut t.actions[first * act_dim..(first + n) * act_dim];
            policy.act(&t.observations[obs_start..], false, acts);
            clipped.copy_from_slice(acts);
            self.space.clip(&mut clipped);
            let t0 = std::time::Instant::now();
            let step = self.venv.step(&clipped);
            self.env_seconds += t0.elapsed().as_secs_f64();
            for e in 0..n {
                let reward = step.rewards[e];
                env_rewards.push(reward as f32);
                t.terminated.push(step.terminated[e]);
                t.truncated.push(step.truncated[e] && !step.terminated[e]);
                self.ep_return[e] += reward;
                self.ep_len[e] += 1;
                // An ended episode's next observation is its last one (the copy has been reset).
                let next = step.final_observations[e]
                    .as_ref()
                    .unwrap_or(&step.observations[e]);
                t.next_observations.extend(next.iter().map(|&x| x as f32));
                if step.final_observations[e].is_some() {
                    episodes.push(EpisodeStat {
                        ret: self.ep_return[e],
                        len: self.ep_len[e],
                    });
                    self.ep_return[e] = 0.0;
                    self.ep_len[e] = 0;
                }
            }
            self.obs = step.observations;
        }
        self.total_steps += rows as u64;
        Rollout {
            num_envs: n,
            steps: rounds,
            transitions: t,
            env_rewards,
            episodes,
        }
    }
}

/// Runs `episodes` episodes with the policy's mode (episode `i` reset with `seed + i`) and returns
/// their environment returns.
pub fn evaluate(
    env: &mut dyn Environment,
    policy: &mut dyn Policy,
    episodes: usize,
    seed: u64,
) -> Vec<f64> {
    let space = env.spec().action_space.clone();
    let mut action = vec![0.0f32; space.dim()];
    let mut returns = Vec::with_capacity(episodes);
    for i in 0..episodes {
        let mut obs: Vec<f32> = env
            .reset(Some(seed + i as u64))
            .iter()
            .map(|&x| x as f32)
            .collect();
        let mut total = 0.0;
        loop {
            policy.act(&obs, true, &mut action);
            space.clip(&mut action);
            let step = env.step(&action);
            total += step.reward;
            if step.done() {
                break;
            }
            obs = step.observation.iter().map(|&x| x as f32).collect();
        }
        returns.push(total);
    }
    returns
}
