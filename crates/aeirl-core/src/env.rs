//! The `Environment` trait (Gymnasium semantics) and the plugin family that builds environments.

use anyhow::Result;
use serde::{Deserialize, Serialize};

/// A box of reals with per-dimension bounds (Gymnasium's `Box` space).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BoxSpace {
    /// The lower bound of each dimension (`-inf`: none).
    pub low: Vec<f64>,
    /// The upper bound of each dimension (`inf`: none).
    pub high: Vec<f64>,
}

impl BoxSpace {
    /// A box with these bounds; panics if their lengths differ.
    pub fn new(low: Vec<f64>, high: Vec<f64>) -> Self {
        assert_eq!(low.len(), high.len(), "space bounds of different lengths");
        Self { low, high }
    }

    /// An unbounded box of `dim` dimensions.
    pub fn unbounded(dim: usize) -> Self {
        Self::new(vec![f64::NEG_INFINITY; dim], vec![f64::INFINITY; dim])
    }

    /// The number of dimensions.
    pub fn dim(&self) -> usize {
        self.low.len()
    }

    /// Clips an action (or a row-major batch of them) to the bounds, as float32.
    pub fn clip(&self, actions: &mut [f32]) {
        let dim = self.dim().max(1);
        for row in actions.chunks_mut(dim) {
            for (d, a) in row.iter_mut().enumerate() {
                *a = a.clamp(self.low[d] as f32, self.high[d] as f32);
            }
        }
    }

    /// Whether `x` has [`dim`](Self::dim) entries, each within its bounds (inclusive; NaN is not).
    pub fn contains(&self, x: &[f64]) -> bool {
        x.len() == self.dim()
            && x.iter()
                .zip(self.low.iter().zip(&self.high))
                .all(|(v, (lo, hi))| v >= lo && v <= hi)
    }
}

/// What a learner needs to know about a task.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EnvSpec {
    /// The Gymnasium id, e.g. `Hopper-v5`.
    pub id: String,
    /// The space observations lie in (float64, as the environment returns them).
    pub observation_space: BoxSpace,
    /// Actions are float32, as in Gymnasium.
    pub action_space: BoxSpace,
    /// Episodes are truncated after this many steps (`None`: never).
    pub max_episode_steps: Option<usize>,
}

/// The result of one `step`.
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    /// The observation after the action.
    pub observation: Vec<f64>,
    /// The environment's reward for the step.
    pub reward: f64,
    /// The episode reached a terminal state of the MDP.
    pub terminated: bool,
    /// The episode was cut short (time limit); the state is not terminal.
    pub truncated: bool,
}

impl Step {
    /// Whether the episode ended (terminated or truncated).
    pub fn done(&self) -> bool {
        self.terminated || self.truncated
    }
}

/// The simulator's full state, for the datasets' `infos/qpos` and `infos/qvel`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SimState {
    /// The generalised positions (MuJoCo's `qpos`, `nq` values).
    pub qpos: Vec<f64>,
    /// The generalised velocities (MuJoCo's `qvel`, `nv` values).
    pub qvel: Vec<f64>,
}

/// A Gymnasium-style environment.
///
/// `reset(Some(seed))` reseeds the environment's generator, so the same seed gives the same episode;
/// `reset(None)` continues its random stream.
pub trait Environment: Send {
    /// The task: its id, spaces and time limit.
    fn spec(&self) -> &EnvSpec;
    /// Starts an episode and returns its first observation (`Some(seed)` reseeds first, see above).
    fn reset(&mut self, seed: Option<u64>) -> Vec<f64>;
    /// Applies `action` (length `action_space.dim()`); the environment does not clip it.
    fn step(&mut self, action: &[f32]) -> Step;
    /// The simulator state, where the environment has one.
    fn sim_state(&self) -> Option<SimState> {
        None
    }
    /// Puts the simulator in `state` and returns the observation there (for replaying recorded data).
    fn set_sim_state(&mut self, _state: &SimState) -> Result<Vec<f64>> {
        anyhow::bail!("{} has no settable simulator state", self.spec().id)
    }
}

/// The config of an environment plugin, selected in config files by `kind = "<task id>"`.
#[typetag::serde(tag = "kind")]
pub trait EnvConfig: Send + Sync + std::fmt::Debug {
    /// Checks the values' ranges (keys named under `env`), before anything is built.
    fn validate(&self) -> Result<()> {
        Ok(())
    }

    /// Builds one environment, time limit included.
    fn build(&self) -> Result<Box<dyn Environment>>;
}

impl crate::registry::PluginFamily for dyn EnvConfig {
    const NAME: &'static str = "env";
    const DESCRIPTION: &'static str = "environments (tasks)";
}

/// Truncates episodes after `max_steps` steps, like Gymnasium's `TimeLimit` wrapper.
pub struct TimeLimit<E> {
    inner: E,
    spec: EnvSpec,
    elapsed: usize,
}

impl<E: Environment> TimeLimit<E> {
    /// Wraps `inner`, whose spec's `max_episode_steps` becomes `max_steps`.
    pub fn new(inner: E, max_steps: usize) -> Self {
        let mut spec = inner.spec().clone();
        spec.max_episode_steps = Some(max_steps);
        Self {
            inner,
            spec,
            elapsed: 0,
        }
    }

    /// The wrapped environment.
    pub fn inner(&self) -> &E {
        &self.inner
    }
}

impl<E: Environment> Environment for TimeLimit<E> {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    fn reset(&mut self, seed: Option<u64>) -> Vec<f64> {
        self.elapsed = 0;
        self.inner.reset(seed)
    }

    fn step(&mut self, action: &[f32]) -> Step {
        let mut step = self.inner.step(action);
        self.elapsed += 1;
        if self
            .spec
            .max_episode_steps
            .is_some_and(|max| self.elapsed >= max)
        {
            step.truncated = true;
        }
        step
    }

    fn sim_state(&self) -> Option<SimState> {
        self.inner.sim_state()
    }

    fn set_sim_state(&mut self, state: &SimState) -> Result<Vec<f64>> {
        self.inner.set_sim_state(state)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::Walk;

    #[test]
    fn time_limit_truncates_at_max_steps() {
        let mut env = TimeLimit::new(Walk::new(), 3);
        env.reset(Some(0));
        let flags: Vec<bool> = (0..3).map(|_| env.step(&[0.0]).truncated).collect();
        assert_eq!(flags, [false, false, true]);
        env.reset(None);
        assert!(!env.step(&[0.0]).truncated, "reset restarts the count");
    }

    #[test]
    fn same_seed_same_episode() {
        let mut a = Walk::new();
        let mut b = Walk::new();
        assert_eq!(a.reset(Some(7)), b.reset(Some(7)));
        assert_ne!(a.reset(Some(7)), a.reset(Some(8)));
    }
}
