//! TRPO and PPO each lift InvertedPendulum-v5 from random (about 5) to at least 900 mean return
//! (mode action, 10 episodes) within 100k env steps; checkpoints round-trip bit for bit.

use aeirl_core::{EnvConfig, Learner, OnPolicyOptimizer, OptimizerConfig};
use aeirl_train::VecEnv;
use aeirl_train::episodes::evaluate;
use aeirl_train::sampler::Sampler;

fn pendulum() -> Box<dyn EnvConfig> {
    aeirl_core::registry::check_plugins(&[aeirl_mujoco::plugin()]).unwrap();
    serde_json::from_value(serde_json::json!({"kind": "InvertedPendulum-v5"})).unwrap()
}

fn optimizer(value: serde_json::Value) -> Box<dyn OptimizerConfig> {
    aeirl_core::registry::check_plugins(&[aeirl_pg::plugin()]).unwrap();
    serde_json::from_value(value).unwrap()
}

/// Trains until the evaluation return reaches `target` or `budget` env steps pass; returns
/// (steps used, evaluations).
fn train(config: &dyn OptimizerConfig, budget: u64, target: f64) -> (u64, Vec<f64>) {
    let env = pendulum();
    let mut eval_env = env.build().unwrap();
    let spec = eval_env.spec().clone();
    let Learner::OnPolicy(mut opt) = config.build(&spec, 0).unwrap() else {
        panic!("TRPO and PPO are on-policy");
    };
    let before = evaluate(eval_env.as_mut(), opt.policy(), 10, 10_000);
    let mut evals = vec![before.iter().sum::<f64>() / 10.0];
    let venv = VecEnv::from_fn(1, 1, || env.build()).unwrap();
    let mut sampler = Sampler::new(venv, 0);
    while sampler.total_steps < budget {
        let steps_per_update = opt.steps_per_update();
        let rollout = sampler
            .collect(opt.policy(), steps_per_update)
            .with_env_rewards();
        let stats = opt.update(&rollout).unwrap();
        assert!(stats.values().all(|v| v.is_finite()), "{stats:?}");
        let returns = evaluate(eval_env.as_mut(), opt.policy(), 10, 10_000);
        evals.push(returns.iter().sum::<f64>() / 10.0);
        if *evals.last().unwrap() >= target {
            break;
        }
    }
    (sampler.total_steps, evals)
}

#[test]
fn trpo_learns_inverted_pendulum() {
    let config = optimizer(serde_json::json!({"kind": "trpo"}));
    let (steps, evals) = train(config.as_ref(), 100_000, 900.0);
    assert!(evals[0] < 50.0, "starts near random: {}", evals[0]);
    assert!(
        *evals.last().unwrap() >= 900.0,
        "after {steps} steps: {evals:?}"
    );
    println!("trpo: {} after {steps} steps", evals.last().unwrap());
}

#[test]
fn ppo_learns_inverted_pendulum() {
    let config = optimizer(serde_json::json!({"kind": "ppo"}));
    let (steps, evals) = train(config.as_ref(), 100_000, 900.0);
    assert!(evals[0] < 50.0, "starts near random: {}", evals[0]);
    assert!(
        *evals.last().unwrap() >= 900.0,
        "after {steps} steps: {evals:?}"
    );
    println!("ppo: {} after {steps} steps", evals.last().unwrap());
}

fn round_trip(kind: &str) {
    let env = pendulum();
    let spec = env.build().unwrap().spec().clone();
    let config = optimizer(serde_json::json!({"kind": kind, "steps_per_update": 256}));
    let on_policy = |learner| match learner {
        Learner::OnPolicy(learner) => learner,
        Learner::OffPolicy(_) => panic!("{kind} is on-policy"),
    };
    let mut a = on_policy(config.build(&spec, 1).unwrap());
    // Change every state a checkpoint holds: one update.
    let venv = VecEnv::from_fn(1, 1, || env.build()).unwrap();
    let mut sampler = Sampler::new(venv, 0);
    let rollout = sampler.collect(a.policy(), 256).with_env_rewards();
    a.update(&rollout).unwrap();
    let dir = tempfile::tempdir().unwrap();
    a.save(dir.path()).unwrap();
    let mut b = on_policy(config.build(&spec, 99).unwrap());
    b.load(dir.path()).unwrap();
    let obs: Vec<f32> = (0..4 * 5).map(|i| (i as f32 * 0.3).sin()).collect();
    let act = |p: &mut Box<dyn OnPolicyOptimizer>, det: bool| {
        let mut out = vec![0.0f32; 5];
        p.policy().act(&obs, det, &mut out);
        out
    };
    assert_eq!(act(&mut a, true), act(&mut b, true), "{kind}: same mode");
    assert_eq!(
        act(&mut a, false),
        act(&mut b, false),
        "{kind}: same samples (generator restored)"
    );
    let norms =
        |l: &dyn aeirl_core::OnPolicyOptimizer| l.inspect().expect("inspectable").weight_norms();
    assert_eq!(norms(a.as_ref()), norms(b.as_ref()));
    // And the next update is the same too (optimiser state restored).
    let mut sa = Sampler::new(VecEnv::from_fn(1, 1, || env.build()).unwrap(), 5);
    let mut sb = Sampler::new(VecEnv::from_fn(1, 1, || env.build()).unwrap(), 5);
    let ra = sa.collect(a.policy(), 256).with_env_rewards();
    let rb = sb.collect(b.policy(), 256).with_env_rewards();
    assert_eq!(ra.transitions, rb.transitions);
    assert_eq!(
        a.update(&ra).unwrap(),
        b.update(&rb).unwrap(),
        "{kind}: same next update"
    );
    assert_eq!(act(&mut a, true), act(&mut b, true));
}

#[test]
fn trpo_checkpoint_round_trips() {
    round_trip("trpo");
}

#[test]
fn ppo_checkpoint_round_trips() {
    round_trip("ppo");
}

#[test]
fn a_checkpoint_of_another_task_is_refused() {
    let env = pendulum();
    let spec = env.build().unwrap().spec().clone();
    let config = optimizer(serde_json::json!({"kind": "trpo"}));
    let a = config.build(&spec, 1).unwrap();
    let dir = tempfile::tempdir().unwrap();
    a.save(dir.path()).unwrap();
    let hopper: Box<dyn EnvConfig> =
        serde_json::from_value(serde_json::json!({"kind": "Hopper-v5"})).unwrap();
    let mut b = config.build(hopper.build().unwrap().spec(), 1).unwrap();
    let err = format!("{:#}", b.load(dir.path()).unwrap_err());
    assert!(err.contains("policy.bpk"), "{err}");
}

#[test]
fn the_policys_log_density_is_the_diagonal_gaussians() {
    let spec = pendulum().build().unwrap().spec().clone();
    for kind in ["trpo", "ppo"] {
        let config = optimizer(serde_json::json!({"kind": kind}));
        let mut opt = config.build(&spec, 4).unwrap();
        let policy = opt.policy();
        let obs: Vec<f32> = (0..3 * 4).map(|i| (i as f32 * 0.4).cos()).collect();
        let mut mode = vec![0.0f32; 3];
        policy.act(&obs, true, &mut mode);
        let Some(aeirl_core::ExplorationNoise::Gaussian(std)) = policy.exploration_noise() else {
            panic!("Gaussian exploration")
        };
        let z = [0.5f32, -1.0, 2.0];
        let actions: Vec<f32> = mode.iter().zip(z).map(|(m, z)| m + std[0] * z).collect();
        let got = policy.log_prob(&obs, &actions).expect("a density");
        for (row, z) in z.iter().enumerate() {
            let want = -0.5 * (z * z) as f64
                - (std[0] as f64).ln()
                - 0.5 * (2.0 * std::f64::consts::PI).ln();
            assert!(
                (got[row] as f64 - want).abs() < 1e-4,
                "{kind} row {row}: {} vs {want}",
                got[row]
            );
        }
    }
}
