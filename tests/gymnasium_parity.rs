//! Replays trajectories recorded from Gymnasium 1.4.0 + MuJoCo 3.17.0 (`scripts/make_parity_fixtures.py`)
//! through aeirl's tasks: same reset state and actions must give the same observations (to 1e-12),
//! rewards (to 1e-9) and termination flags.

use aeirl_core::npz::{Arrays, read_npz};
use aeirl_core::{EnvConfig, SimState};
use std::path::Path;

const OBS_TOL: f64 = 1e-12;
const REWARD_TOL: f64 = 1e-9;

fn fixture(id: &str) -> Arrays {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/fixtures/gymnasium")
        .join(format!("{id}.npz"));
    read_npz(&path).unwrap_or_else(|e| panic!("{e:#}"))
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len(), "lengths differ");
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

fn replay(id: &str) {
    aeirl_core::registry::check_plugins(&[aeirl_mujoco::plugin()]).unwrap();
    let arrays = fixture(id);
    let get = |k: String| arrays.get(&k).unwrap_or_else(|| panic!("{id}: no key {k}"));
    let episodes = get("n_episodes".into()).to_f64().unwrap()[0] as usize;
    assert!(episodes >= 3, "{id}: several episodes expected");
    let (mut worst_obs, mut worst_reward, mut steps) = (0.0f64, 0.0f64, 0usize);
    let mut long = 0;
    for ep in 0..episodes {
        let key = |name: &str| format!("ep{ep}_{name}");
        let kwargs_bytes = get(key("kwargs_json")).to_f64().unwrap();
        let kwargs: serde_json::Value =
            serde_json::from_slice(&kwargs_bytes.iter().map(|&b| b as u8).collect::<Vec<_>>())
                .unwrap();
        let mut config = kwargs.as_object().unwrap().clone();
        config.insert("kind".into(), id.into());
        let config: Box<dyn EnvConfig> =
            serde_json::from_value(serde_json::Value::Object(config)).unwrap();
        let mut env = config.build().unwrap();
        env.reset(Some(0));
        let state = SimState {
            qpos: get(key("qpos0")).to_f64().unwrap(),
            qvel: get(key("qvel0")).to_f64().unwrap(),
        };
        let obs0 = env.set_sim_state(&state).unwrap();
        let d = max_abs_diff(&obs0, &get(key("obs0")).to_f64().unwrap());
        assert!(
            d <= OBS_TOL,
            "{id} ep{ep}: reset observation differs by {d}"
        );
        worst_obs = worst_obs.max(d);

        let actions = get(key("actions"));
        let act_dim = actions.shape[1];
        let actions = actions.to_f32().unwrap();
        let obs = get(key("obs"));
        let obs_dim = obs.shape[1];
        let obs = obs.to_f64().unwrap();
        let rewards = get(key("rewards")).to_f64().unwrap();
        let terminated = get(key("terminated")).to_bool().unwrap();
        let truncated = get(key("truncated")).to_bool().unwrap();
        if rewards.len() >= 200 {
            long += 1;
        }
        for t in 0..rewards.len() {
            let step = env.step(&actions[t * act_dim..(t + 1) * act_dim]);
            let d = max_abs_diff(&step.observation, &obs[t * obs_dim..(t + 1) * obs_dim]);
            assert!(
                d <= OBS_TOL,
                "{id} ep{ep} step {t}: observation differs by {d}"
            );
            let r = (step.reward - rewards[t]).abs();
            assert!(
                r <= REWARD_TOL,
                "{id} ep{ep} step {t}: reward {} vs Gymnasium {} ({r})",
                step.reward,
                rewards[t]
            );
            assert_eq!(
                step.terminated, terminated[t],
                "{id} ep{ep} step {t}: terminated"
            );
            assert_eq!(
                step.truncated, truncated[t],
                "{id} ep{ep} step {t}: truncated"
            );
            worst_obs = worst_obs.max(d);
            worst_reward = worst_reward.max(r);
            steps += 1;
        }
    }
    assert!(
        long >= 2,
        "{id}: at least two episodes of 200+ steps expected"
    );
    println!(
        "{id}: {steps} steps, max |obs diff| {worst_obs:e}, max |reward diff| {worst_reward:e}"
    );
}

#[test]
fn hopper() {
    replay("Hopper-v5");
}

#[test]
fn walker2d() {
    replay("Walker2d-v5");
}

#[test]
fn half_cheetah() {
    replay("HalfCheetah-v5");
}

#[test]
fn swimmer() {
    replay("Swimmer-v5");
}

#[test]
fn ant() {
    replay("Ant-v5");
}

#[test]
fn humanoid() {
    replay("Humanoid-v5");
}

#[test]
fn inverted_pendulum() {
    replay("InvertedPendulum-v5");
}
