//! Whole episodes of a policy in one environment: evaluation (their returns) and recording (a
//! [`Dataset`]), one loop for both.

use aeirl_core::dataset::{Dataset, Metadata};
use aeirl_core::env::Environment;
use aeirl_core::policy::Policy;

/// Runs `episodes` whole episodes of `policy` (its mode when `deterministic`; actions clipped to the
/// bounds), episode `i` reset with seed `seed + i`, and returns their environment returns. With
/// `record`, every step is pushed onto it as the environment got it (with the simulator state
/// before the step, when the environment has one). `on_episode` is called with each finished
/// episode's index and return.
pub fn run(
    env: &mut dyn Environment,
    policy: &mut dyn Policy,
    deterministic: bool,
    episodes: usize,
    seed: u64,
    mut record: Option<&mut Dataset>,
    mut on_episode: impl FnMut(usize, f64),
) -> Vec<f64> {
    let space = env.spec().action_space.clone();
    let mut action = vec![0.0f32; space.dim()];
    let mut obs32 = Vec::with_capacity(env.spec().observation_space.dim());
    let mut returns = Vec::with_capacity(episodes);
    for episode in 0..episodes {
        let mut obs = env.reset(Some(seed + episode as u64));
        let mut total = 0.0;
        loop {
            obs32.clear();
            obs32.extend(obs.iter().map(|&x| x as f32));
            policy.act(&obs32, deterministic, &mut action);
            space.clip(&mut action);
            let state = record.as_ref().and_then(|_| env.sim_state());
            let step = env.step(&action);
            total += step.reward;
            if let Some(data) = record.as_deref_mut() {
                data.push(
                    &obs,
                    &action,
                    step.reward,
                    &step.observation,
                    step.terminated,
                    step.truncated && !step.terminated,
                    state
                        .as_ref()
                        .map(|s| (s.qpos.as_slice(), s.qvel.as_slice())),
                );
            }
            if step.done() {
                break;
            }
            obs = step.observation;
        }
        returns.push(total);
        on_episode(episode, total);
    }
    returns
}

/// Runs `episodes` episodes with the policy's mode (episode `i` reset with `seed + i`) and returns
/// their environment returns.
pub fn evaluate(
    env: &mut dyn Environment,
    policy: &mut dyn Policy,
    episodes: usize,
    seed: u64,
) -> Vec<f64> {
    run(env, policy, true, episodes, seed, None, |_, _| {})
}

/// Runs `episodes` whole episodes as [`run`] does and records them; `name` is the dataset's `policy`
/// metadata.
pub fn collect(
    env: &mut dyn Environment,
    policy: &mut dyn Policy,
    name: &str,
    deterministic: bool,
    episodes: usize,
    seed: u64,
    on_episode: impl FnMut(usize, f64),
) -> Dataset {
    let spec = env.spec().clone();
    let mut data = Dataset::new(spec.observation_space.dim(), spec.action_space.dim());
    let returns = run(
        env,
        policy,
        deterministic,
        episodes,
        seed,
        Some(&mut data),
        on_episode,
    );
    data.metadata = Metadata {
        env_id: spec.id,
        policy: name.to_string(),
        seed: seed as i64,
        num_episodes: episodes,
        episode_returns: returns,
    };
    data
}

#[cfg(test)]
mod tests {
    use super::*;
    use aeirl_core::env::{Environment, TimeLimit};
    use aeirl_core::policy::RandomPolicy;
    use aeirl_core::testing::Walk;

    #[test]
    fn collect_records_whole_episodes_reproducibly() {
        let run = || {
            let mut env = TimeLimit::new(Walk::new(), 50);
            let mut policy = RandomPolicy::new(&env.spec().action_space.clone(), 1);
            collect(&mut env, &mut policy, "random", false, 4, 0, |_, _| {})
        };
        let d = run();
        assert_eq!(d.episodes().len(), 4);
        assert_eq!(d.metadata.episode_returns.len(), 4);
        for (a, b) in d.episode_returns().iter().zip(&d.metadata.episode_returns) {
            assert!((a - b).abs() < 1e-4, "{a} vs {b}");
        }
        assert!(d.actions.iter().all(|a| (-1.0..=1.0).contains(a)));
        assert_eq!(d, run(), "same seed, same data");
    }
}
