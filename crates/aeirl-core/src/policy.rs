//! The `Policy` trait: acting, apart from learning. Sampling, evaluation and dataset collection need
//! only a policy; a learner ([`PolicyOptimizer`](crate::PolicyOptimizer)) hands out its own.

use crate::env::BoxSpace;
use rand::{Rng, SeedableRng};

/// What acts: actions for batches of observations, and optionally their densities and exploration
/// noise.
pub trait Policy: Send {
    /// Actions for a batch of observations, (n, obs_dim) -> (n, act_dim), row-major: samples, or
    /// the distribution's mode when `deterministic`. Not clipped to the action bounds (whoever
    /// steps the environment clips).
    fn act(&mut self, observations: &[f32], deterministic: bool, actions: &mut [f32]);

    /// log pi(a | s) of each row, for a policy with a density (None otherwise).
    fn log_prob(&mut self, _observations: &[f32], _actions: &[f32]) -> Option<Vec<f32>> {
        None
    }

    /// How it explores, for a policy whose noise can be matched (`imitation.match_exploration_noise`
    /// gives the demonstrations' actions the policy's own noise); None for one whose cannot.
    fn exploration_noise(&mut self) -> Option<ExplorationNoise<'_>> {
        None
    }

    /// A copy of this policy as it is now, which acts (and explores) the same while its learner goes
    /// on changing the original: an off-policy run that overlaps its reward update with the
    /// learner's (`imitation.overlap_reward_update`) draws the update's rows with it on the second
    /// thread. None (the default) when the policy gives none; the rows are then drawn before the
    /// learner's update, on the learner's thread.
    fn snapshot(&self) -> Option<Box<dyn Policy>> {
        None
    }
}

/// A policy's exploration noise ([`Policy::exploration_noise`]).
pub enum ExplorationNoise<'a> {
    /// The mode plus state-independent Gaussian noise of this standard deviation per action
    /// dimension (TRPO's and PPO's Gaussian policies).
    Gaussian(Vec<f32>),
    /// Noise that depends on the state (SAC's squashed Gaussian), which the policy draws itself.
    StateDependent(&'a mut dyn ExploreAround),
}

/// A policy that draws its own state-dependent noise around given actions.
pub trait ExploreAround {
    /// Replaces each row of `actions` (n, act_dim), taken as the mode at its row of `observations`,
    /// by a draw of this policy's own noise around it, as the policy would act if that were its
    /// mode. Returns the mean standard deviation it applied (in the policy's own noise units).
    fn explore_around(
        &mut self,
        observations: &[f32],
        actions: &mut [f32],
        rng: &mut dyn rand::RngCore,
    ) -> f64;
}

/// Uniform in the action bounds, like Gymnasium's `action_space.sample()` (also when
/// `deterministic`: it has no mode).
pub struct RandomPolicy {
    low: Vec<f32>,
    high: Vec<f32>,
    rng: rand_pcg::Pcg64Mcg,
}

impl RandomPolicy {
    /// Uniform in `space`'s bounds, its generator seeded with `seed`.
    pub fn new(space: &BoxSpace, seed: u64) -> Self {
        Self {
            low: space.low.iter().map(|&x| x as f32).collect(),
            high: space.high.iter().map(|&x| x as f32).collect(),
            rng: rand_pcg::Pcg64Mcg::seed_from_u64(seed),
        }
    }
}

impl Policy for RandomPolicy {
    fn act(&mut self, _observations: &[f32], _deterministic: bool, actions: &mut [f32]) {
        let dim = self.low.len().max(1);
        for row in actions.chunks_mut(dim) {
            for ((a, lo), hi) in row.iter_mut().zip(&self.low).zip(&self.high) {
                *a = self.rng.random_range(*lo..=*hi);
            }
        }
    }
}
