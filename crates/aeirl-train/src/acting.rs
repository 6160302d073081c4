//! A learner's policy as a plain [`Policy`]: what rollouts, dataset collection and analyses act with.

use aeirl_core::rollout::Policy;
use aeirl_core::{BoxSpace, PolicyOptimizer};

/// A trained learner's policy (actions clipped to the bounds): its mode, or samples when
/// `stochastic`.
pub struct Acting<'a> {
    learner: &'a mut dyn PolicyOptimizer,
    space: BoxSpace,
    name: String,
    stochastic: bool,
    obs: Vec<f32>,
}

impl<'a> Acting<'a> {
    pub fn new(
        learner: &'a mut dyn PolicyOptimizer,
        space: BoxSpace,
        name: String,
        stochastic: bool,
    ) -> Self {
        Self {
            learner,
            space,
            name,
            stochastic,
            obs: Vec::new(),
        }
    }
}

impl Policy for Acting<'_> {
    fn name(&self) -> String {
        self.name.clone()
    }

    fn act(&mut self, observation: &[f64], action: &mut [f32]) {
        self.obs.clear();
        self.obs.extend(observation.iter().map(|&x| x as f32));
        self.learner.act(&self.obs, !self.stochastic, action);
        self.space.clip(action);
    }
}
