//! DAC's absorbing states (Kostrikov et al. 2019, `imitation.absorbing`): observations carry one
//! more dimension, 0 in every real state and 1 in the absorbing state; a transition that ends in a
//! termination leads into the absorbing state instead, which then loops on itself with a zero
//! action. Nothing is terminal any more, so the critic bootstraps through the absorbing state and
//! learns the value of ending an episode from the reward the reward model gives that state, not
//! from a zero that an always-positive (AEIRL's 1 / (1 + e)) or always-negative reward makes a
//! survival bonus or an incentive to fall. Time-limit endings are not terminations and are left
//! as they are. Expert and policy data are wrapped alike (by the trainer: `aeirl_train::absorbing`).

use crate::env::{BoxSpace, EnvSpec, Environment, SimState, Step};
use crate::transition::Transitions;
use anyhow::Result;

/// The task with the indicator dimension appended to its observations (bounds [0, 1]).
pub fn spec(base: &EnvSpec) -> EnvSpec {
    let mut spec = base.clone();
    let space = &base.observation_space;
    let (mut low, mut high) = (space.low.clone(), space.high.clone());
    low.push(0.0);
    high.push(1.0);
    spec.observation_space = BoxSpace::new(low, high);
    spec
}

/// The absorbing state of observations of `dim` dimensions (indicator included): zeros, and 1
/// in the indicator.
pub fn state(dim: usize) -> Vec<f32> {
    let mut s = vec![0.0; dim];
    if let Some(last) = s.last_mut() {
        *last = 1.0;
    }
    s
}

/// Whether `observation` (of wrapped rows, indicator included) is the absorbing state.
pub fn is_state(observation: &[f32]) -> bool {
    observation.last() == Some(&1.0)
}

/// Sets the absorbing flag of every row of wrapped rows from its observation's indicator (a replay
/// buffer does not keep the flags), so a learner can tell which rows start in, or lead into, the
/// absorbing state.
pub fn flag(rows: &mut Transitions) {
    rows.absorbing = (0..rows.len())
        .map(|i| is_state(rows.observation(i)))
        .collect();
}

/// An environment whose observations carry the indicator dimension (always 0: the environment
/// never visits the absorbing state; `aeirl_train::absorbing::{transitions, dataset}` add it).
pub struct Indicator {
    inner: Box<dyn Environment>,
    spec: EnvSpec,
}

impl Indicator {
    /// Wraps `inner`, its spec extended by the indicator dimension (see [`spec()`]).
    pub fn new(inner: Box<dyn Environment>) -> Self {
        let spec = spec(inner.spec());
        Self { inner, spec }
    }
}

fn real(mut observation: Vec<f64>) -> Vec<f64> {
    observation.push(0.0);
    observation
}

impl Environment for Indicator {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    fn reset(&mut self, seed: Option<u64>) -> Vec<f64> {
        real(self.inner.reset(seed))
    }

    fn step(&mut self, action: &[f32]) -> Step {
        let step = self.inner.step(action);
        Step {
            observation: real(step.observation),
            ..step
        }
    }

    fn sim_state(&self) -> Option<SimState> {
        self.inner.sim_state()
    }

    fn set_sim_state(&mut self, state: &SimState) -> Result<Vec<f64>> {
        Ok(real(self.inner.set_sim_state(state)?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::Walk;

    #[test]
    fn the_indicator_environment_appends_a_zero() {
        let mut env = Indicator::new(Box::new(Walk::new()));
        assert_eq!(env.spec().observation_space.dim(), 2);
        assert_eq!(env.spec().observation_space.high[1], 1.0);
        let first = env.reset(Some(3));
        assert_eq!(first.len(), 2);
        assert_eq!(first[1], 0.0);
        let step = env.step(&[0.3]);
        assert_eq!((step.observation.len(), step.observation[1]), (2, 0.0));
    }
}
