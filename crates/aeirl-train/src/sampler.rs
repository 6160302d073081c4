//! Collecting on-policy experience from a vectorised environment.

use crate::vec_env::VecEnv;
use aeirl_core::env::BoxSpace;
use aeirl_core::optimizer::{EpisodeStat, Rollout};
use aeirl_core::policy::Policy;
use aeirl_core::transition::Transitions;
use std::time::Instant;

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

/// A rollout and the seconds its collection took, in all and inside `env.step`.
pub(crate) struct Collected {
    pub(crate) rollout: Rollout,
    pub(crate) sampling: f64,
    pub(crate) env: f64,
}

impl Collected {
    /// Collects at least `steps` rows with `policy`, timed.
    pub(crate) fn collect(sampler: &mut Sampler, policy: &mut dyn Policy, steps: usize) -> Self {
        let (t, env_before) = (Instant::now(), sampler.env_seconds);
        let rollout = sampler.collect(policy, steps);
        Self {
            rollout,
            sampling: t.elapsed().as_secs_f64(),
            env: sampler.env_seconds - env_before,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use aeirl_core::optimizer::Stats;
    use aeirl_core::policy::RandomPolicy;
    use aeirl_core::reward::{RewardModel, relabel};
    use anyhow::Result;
    use std::path::Path;

    /// Scores a row by its next observation's first coordinate.
    struct NextObs;

    impl RewardModel for NextObs {
        fn reward(&mut self, batch: &Transitions) -> Result<Vec<f32>> {
            assert!(
                !batch.has_rewards(),
                "a reward model is shown unscored rows"
            );
            Ok((0..batch.len())
                .map(|i| batch.next_observation(i)[0])
                .collect())
        }
        fn update(&mut self, _: &Transitions, _: &Transitions) -> Result<Stats> {
            Ok(Stats::new())
        }
        fn save(&self, _: &Path) -> Result<()> {
            Ok(())
        }
        fn load(&mut self, _: &Path) -> Result<()> {
            Ok(())
        }
    }

    #[test]
    fn a_rollout_is_relabelled_from_its_real_next_observations() {
        // A counter task that terminates every third step: the terminal row's next observation is
        // the real terminal one (3), not the reset (0) nor the row's own.
        let spec = aeirl_core::testing::counter_spec();
        let venv = VecEnv::new(
            (0..2)
                .map(|_| {
                    Box::new(aeirl_core::testing::Counter::new(3))
                        as Box<dyn aeirl_core::Environment>
                })
                .collect(),
            1,
        )
        .unwrap();
        let mut sampler = Sampler::new(venv, 0);
        let mut policy = RandomPolicy::new(&spec.action_space, 0);
        let r = sampler.collect(&mut policy, 8);
        assert_eq!(
            r.transitions.observations,
            vec![0., 0., 1., 1., 2., 2., 0., 0.]
        );
        assert_eq!(
            r.transitions.next_observations,
            vec![1., 1., 2., 2., 3., 3., 1., 1.]
        );
        assert_eq!(r.transitions.terminated[4..6], [true, true]);
        assert_eq!(r.episodes.len(), 2);
        let rewards = relabel(&mut NextObs, &r, &mut policy).unwrap();
        assert_eq!(rewards, r.transitions.next_observations);
    }
}
