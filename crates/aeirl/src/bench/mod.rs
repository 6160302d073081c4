//! `aeirl bench`: a file per benchmark (env, train and imitation, sac, adam, datasets), and what
//! they share.

mod adam;
mod datasets;
mod env;
mod sac;
mod training;

pub use adam::{BenchAdamArgs, adam};
pub use datasets::{BenchDatasetsArgs, datasets};
pub use env::{BenchEnvArgs, env};
pub use sac::{BenchSacArgs, sac};
pub use training::{BenchImitationArgs, BenchTrainArgs, imitation, peak_memory_mb, train};

use aeirl_core::{Environment, Policy, RandomPolicy};
use std::time::Instant;

/// One environment with random actions; returns (env steps per second, mean episode length).
pub(crate) fn single(env: &mut dyn Environment, steps: usize) -> (f64, f64) {
    let mut policy = RandomPolicy::new(&env.spec().action_space, 0);
    let mut action = vec![0.0f32; env.spec().action_space.dim()];
    env.reset(Some(0));
    let (mut episodes, mut in_episode) = (0usize, 0usize);
    let mut lengths = 0usize;
    let start = Instant::now();
    for _ in 0..steps {
        // A random policy ignores the observation: none is converted, so the rate is the env's.
        policy.act(&[], false, &mut action);
        let step = env.step(&action);
        in_episode += 1;
        if step.done() {
            episodes += 1;
            lengths += in_episode;
            in_episode = 0;
            env.reset(None);
        }
    }
    let rate = steps as f64 / start.elapsed().as_secs_f64();
    let mean_len = if episodes == 0 {
        steps as f64
    } else {
        lengths as f64 / episodes as f64
    };
    (rate, mean_len)
}
