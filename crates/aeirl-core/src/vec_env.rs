//! N copies of an environment stepped together, with auto-reset.
//!
//! Copy `i` is seeded with `seed + i` at the first reset and continues its own random stream after, so the
//! results do not depend on the number of threads.

use crate::env::{EnvSpec, Environment, Step};
use anyhow::{Context, Result, ensure};

/// The result of stepping every copy once.
#[derive(Clone, Debug, Default)]
pub struct VecStep {
    /// The observation each copy will act on next: after an episode ends, that of the new episode.
    pub observations: Vec<Vec<f64>>,
    pub rewards: Vec<f64>,
    pub terminated: Vec<bool>,
    pub truncated: Vec<bool>,
    /// For each copy whose episode just ended, that episode's last observation.
    pub final_observations: Vec<Option<Vec<f64>>>,
}

pub struct VecEnv {
    envs: Vec<Box<dyn Environment>>,
    pool: Option<rayon::ThreadPool>,
    spec: EnvSpec,
}

impl VecEnv {
    /// `threads` > 1 steps the copies on a pool of that many threads.
    pub fn new(envs: Vec<Box<dyn Environment>>, threads: usize) -> Result<Self> {
        ensure!(
            !envs.is_empty(),
            "a vectorised environment needs at least one copy"
        );
        let spec = envs[0].spec().clone();
        let pool = if threads > 1 {
            Some(
                // The calling thread is one of the `threads`.
                rayon::ThreadPoolBuilder::new()
                    .num_threads(threads - 1)
                    .thread_name(|i| format!("aeirl-env-{i}"))
                    .build()
                    .context("cannot start the environment threads")?,
            )
        } else {
            None
        };
        Ok(Self { envs, pool, spec })
    }

    /// Builds `n` copies with `make`.
    pub fn from_fn(
        n: usize,
        threads: usize,
        mut make: impl FnMut() -> Result<Box<dyn Environment>>,
    ) -> Result<Self> {
        let envs = (0..n).map(|_| make()).collect::<Result<Vec<_>>>()?;
        Self::new(envs, threads)
    }

    pub fn len(&self) -> usize {
        self.envs.len()
    }

    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    pub fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    pub fn envs(&self) -> &[Box<dyn Environment>] {
        &self.envs
    }

    /// Resets every copy; copy `i` gets `seed + i`.
    pub fn reset(&mut self, seed: Option<u64>) -> Vec<Vec<f64>> {
        self.envs
            .iter_mut()
            .enumerate()
            .map(|(i, env)| env.reset(seed.map(|s| s + i as u64)))
            .collect()
    }

    /// Steps copy `i` with `actions[i * act_dim..]`; finished episodes reset automatically.
    pub fn step(&mut self, actions: &[f32]) -> VecStep {
        let act_dim = self.spec.action_space.dim();
        assert_eq!(
            actions.len(),
            act_dim * self.envs.len(),
            "one action per environment copy"
        );
        let mut results: Vec<Option<(Step, Option<Vec<f64>>)>> = vec![None; self.envs.len()];
        match &self.pool {
            Some(pool) => {
                // One chunk of copies per thread: the calling thread steps the first chunk itself
                // while the pool's workers step the others.
                let threads = pool.current_num_threads() + 1;
                let per = self.envs.len().div_ceil(threads);
                pool.in_place_scope(|scope| {
                    let mut chunks = self
                        .envs
                        .chunks_mut(per)
                        .zip(actions.chunks(per * act_dim))
                        .zip(results.chunks_mut(per));
                    let first = chunks.next();
                    for ((envs, acts), out) in chunks {
                        scope.spawn(move |_| step_chunk(envs, acts, out));
                    }
                    if let Some(((envs, acts), out)) = first {
                        step_chunk(envs, acts, out);
                    }
                });
            }
            None => step_chunk(&mut self.envs, actions, &mut results),
        }
        let mut out = VecStep::default();
        for (step, last) in results.into_iter().map(|r| r.expect("every copy stepped")) {
            out.rewards.push(step.reward);
            out.terminated.push(step.terminated);
            out.truncated.push(step.truncated);
            out.observations.push(step.observation);
            out.final_observations.push(last);
        }
        out
    }
}

/// Steps each copy with its action, resetting the copies whose episode ended.
fn step_chunk(
    envs: &mut [Box<dyn Environment>],
    actions: &[f32],
    out: &mut [Option<(Step, Option<Vec<f64>>)>],
) {
    let act_dim = actions.len() / envs.len().max(1);
    for ((env, action), slot) in envs.iter_mut().zip(actions.chunks(act_dim)).zip(out) {
        let mut step = env.step(action);
        let last = if step.done() {
            let first = env.reset(None);
            Some(std::mem::replace(&mut step.observation, first))
        } else {
            None
        };
        *slot = Some((step, last));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::TimeLimit;
    use crate::env::tests::Walk;

    fn make() -> Result<Box<dyn Environment>> {
        Ok(Box::new(TimeLimit::new(Walk::new(), 5)))
    }

    fn run(threads: usize) -> Vec<(Vec<Vec<f64>>, Vec<bool>, Vec<Option<Vec<f64>>>)> {
        let mut venv = VecEnv::from_fn(3, threads, make).unwrap();
        venv.reset(Some(10));
        (0..12)
            .map(|t| {
                let a = [(t % 3) as f32 - 1.0, 1.0, -1.0];
                let s = venv.step(&a);
                (s.observations, s.truncated, s.final_observations)
            })
            .collect()
    }

    #[test]
    fn auto_reset_keeps_the_final_observation() {
        let steps = run(1);
        // Episodes last 5 steps: step index 4 ends them.
        let (obs, truncated, finals) = &steps[4];
        assert_eq!(truncated, &vec![true; 3]);
        for i in 0..3 {
            let last = finals[i].as_ref().expect("final observation kept");
            assert_ne!(
                last, &obs[i],
                "the returned observation is the new episode's"
            );
            assert!(obs[i][0].abs() <= 0.1, "a fresh reset state");
        }
        assert!(steps[3].2.iter().all(Option::is_none));
    }

    #[test]
    fn threads_do_not_change_results() {
        assert_eq!(run(1), run(2));
    }
}
