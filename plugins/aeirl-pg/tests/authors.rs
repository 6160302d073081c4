//! The switches of the authors' profile on the optimiser side, each doing what it says: a frozen
//! log-std stays bit-identical through TRPO and PPO updates while the mean moves; normc starts with
//! unit-norm columns; behaviour cloning on the sampled action lowers sigma; the normaliser counts
//! every value-function minibatch when asked to; the log-std floor holds, but never above where
//! cloning left sigma.

use aeirl_core::optimizer::CloningLoss;
use aeirl_core::{CloningTarget, EnvConfig, EnvSpec, OnPolicyOptimizer};
use aeirl_nn::params::{flat_params, set_flat_params};
use aeirl_nn::{Init, values};
use aeirl_pg::actor_critic::{ActorCritic, NetworkConfig};
use aeirl_pg::ppo::{Ppo, PpoConfig};
use aeirl_pg::trpo::{Trpo, TrpoConfig};
use aeirl_train::VecEnv;
use aeirl_train::sampler::Sampler;

fn pendulum() -> Box<dyn EnvConfig> {
    aeirl_core::registry::check_plugins(&[aeirl_mujoco::plugin()]).unwrap();
    serde_json::from_value(serde_json::json!({"kind": "InvertedPendulum-v5"})).unwrap()
}

fn spec() -> EnvSpec {
    pendulum().build().unwrap().spec().clone()
}

/// (log-std, mean-network output on fixed observations) of an actor-critic.
fn state(ac: &ActorCritic) -> (Vec<f32>, Vec<f32>) {
    let obs: Vec<f32> = (0..8).map(|i| (i as f32 * 0.7).sin()).collect();
    let x = aeirl_nn::matrix(obs, 2, 4, &ac.inference_device());
    (
        values(ac.policy_inf.log_std.val()),
        values(ac.policy_inf.mean.forward(x)),
    )
}

/// Runs `updates` updates of `opt` on fresh pendulum rollouts of 512 steps.
fn train(opt: &mut dyn OnPolicyOptimizer, updates: usize) {
    let env = pendulum();
    let mut sampler = Sampler::new(VecEnv::from_fn(1, 1, || env.build()).unwrap(), 3);
    for _ in 0..updates {
        let r = sampler.collect(opt.policy(), 512).with_env_rewards();
        opt.update(&r).unwrap();
    }
}

fn network(train_log_std: bool) -> NetworkConfig {
    NetworkConfig {
        train_log_std,
        ..NetworkConfig::default()
    }
}

fn trpo(train_log_std: bool) -> Trpo {
    let config = TrpoConfig {
        steps_per_update: 512,
        network: network(train_log_std),
        ..TrpoConfig::default()
    };
    let spec = spec();
    Trpo {
        ac: ActorCritic::new(
            spec.observation_space.dim(),
            spec.action_space.dim(),
            &config.network,
            1,
        ),
        config,
    }
}

#[test]
fn trpo_with_a_frozen_log_std_moves_only_the_mean() {
    for frozen in [true, false] {
        let mut t = trpo(!frozen);
        let (ls0, mu0) = state(&t.ac);
        train(&mut t, 5);
        let (ls, mu) = state(&t.ac);
        assert_ne!(mu, mu0, "the mean moves");
        if frozen {
            assert_eq!(
                ls.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                ls0.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                "the log-std stays bit for bit"
            );
        } else {
            assert_ne!(ls, ls0, "trained, the log-std moves");
        }
    }
}

#[test]
fn ppo_with_a_frozen_log_std_moves_only_the_mean() {
    let spec = spec();
    for frozen in [true, false] {
        let config: PpoConfig = serde_json::from_value(serde_json::json!({
            "steps_per_update": 512,
            "network": {"train_log_std": !frozen},
        }))
        .unwrap();
        let mut p: Ppo = config.ppo(&spec, 1).unwrap();
        let (ls0, mu0) = state(&p.ac);
        train(&mut p, 3);
        let (ls, mu) = state(&p.ac);
        assert_ne!(mu, mu0);
        assert_eq!(ls == ls0, frozen, "frozen {frozen}: {ls0:?} -> {ls:?}");
    }
}

#[test]
fn normc_starts_the_networks_with_unit_norm_columns_and_zero_biases() {
    let config = NetworkConfig {
        init: Init::Normc,
        ..NetworkConfig::default()
    };
    let ac = ActorCritic::new(11, 3, &config, 2);
    let column_norms = |layer: &aeirl_nn::burn::nn::Linear| {
        let w = layer.weight.val();
        let [input, output] = w.dims();
        let w = values(w);
        (0..output)
            .map(|j| {
                (0..input)
                    .map(|i| (w[i * output + j] as f64).powi(2))
                    .sum::<f64>()
                    .sqrt()
            })
            .collect::<Vec<f64>>()
    };
    let layers = &ac.policy_inf.mean.layers;
    for (i, layer) in layers.iter().enumerate() {
        let want = if i + 1 == layers.len() { 0.01 } else { 1.0 };
        assert!(column_norms(layer).iter().all(|n| (n - want).abs() < 1e-5));
        let b = values(layer.bias.as_ref().unwrap().val());
        assert!(b.iter().all(|&x| x == 0.0));
    }
    for layer in &ac.value.layers {
        assert!(column_norms(layer).iter().all(|n| (n - 1.0).abs() < 1e-5));
    }
}

#[test]
fn cloning_the_sampled_action_lowers_sigma_and_cloning_the_mean_does_not() {
    // Deterministic demonstrations: a = tanh(obs_0).
    let obs: Vec<f32> = (0..128 * 4)
        .map(|i| ((i * 37 % 101) as f32 / 50.0) - 1.0)
        .collect();
    let act: Vec<f32> = obs.chunks(4).map(|o| o[0].tanh()).collect();
    for (loss, falls) in [(CloningLoss::SampleMse, true), (CloningLoss::Mse, false)] {
        let mut ac = ActorCritic::new(4, 1, &NetworkConfig::default(), 3);
        let before = values(ac.policy_inf.log_std.val())[0];
        let mut first = None;
        let mut last = 0.0;
        for _ in 0..300 {
            last = ac.clone_step(&obs, &act, loss, 3e-3).unwrap();
            first.get_or_insert(last);
        }
        let after = values(ac.policy_inf.log_std.val())[0];
        assert!(last < first.unwrap(), "{loss:?}: the loss falls");
        if falls {
            assert!(
                after < before - 0.5,
                "{loss:?}: log-std {before} -> {after}"
            );
        } else {
            assert_eq!(after, before, "{loss:?}: log-std untouched");
        }
    }
}

#[test]
fn the_normaliser_can_count_every_value_minibatch() {
    for in_value_fit in [false, true] {
        let mut t = trpo(true);
        t.ac.config.normalizer_in_value_fit = in_value_fit;
        let before = t.ac.obs_rms.count;
        train(&mut t, 1);
        let counted = t.ac.obs_rms.count - before;
        // 512 rows once per batch, plus vf_epochs (5) passes of them.
        let want = if in_value_fit { 512.0 * 6.0 } else { 512.0 };
        assert!((counted - want).abs() < 1e-6, "{in_value_fit}: {counted}");
    }
}

/// Sets the policy's log-std (as a policy update would) and refreshes the acting copy.
fn set_log_std(ac: &mut ActorCritic, log_std: f32) -> f32 {
    let mut flat = flat_params(&ac.policy);
    let n = flat.len();
    flat[n - 1] = log_std;
    ac.policy = set_flat_params(ac.policy.clone(), &flat);
    ac.sync();
    values(ac.policy_inf.log_std.val())[0]
}

#[test]
fn a_floored_log_std_stops_at_its_floor_but_never_above_a_cloned_one() {
    let obs: Vec<f32> = (0..64 * 4)
        .map(|i| ((i * 37 % 101) as f32 / 50.0) - 1.0)
        .collect();
    let act: Vec<f32> = obs.chunks(4).map(|o| o[0].tanh()).collect();
    let config = NetworkConfig {
        min_log_std: Some(-0.5),
        ..NetworkConfig::default()
    };
    // No warm start: an update below the floor is raised to it, in both copies.
    let mut fresh = ActorCritic::new(4, 1, &config, 3);
    assert_eq!(set_log_std(&mut fresh, -2.0), -0.5, "held at the floor");
    assert_eq!(values(fresh.policy.log_std.val())[0], -0.5, "trained copy");
    assert_eq!(set_log_std(&mut fresh, -0.25), -0.25, "free above it");

    // Cloning the sampled action takes sigma below the floor, and the floor does not undo it.
    let mut ac = ActorCritic::new(4, 1, &config, 3);
    for _ in 0..300 {
        ac.clone_step(&obs, &act, CloningLoss::SampleMse, 3e-3)
            .unwrap();
    }
    let cloned = values(ac.policy_inf.log_std.val())[0];
    assert!(cloned < -0.55, "cloning lowered the log-std to {cloned}");
    assert_eq!(ac.log_std_floor(), Some(vec![cloned]));
    // Later updates are floored at the cloned value, not raised to -0.5 ...
    assert_eq!(set_log_std(&mut ac, cloned - 1.0), cloned);
    // ... and the lowered floor survives a checkpoint round trip.
    let dir = tempfile::tempdir().unwrap();
    ac.save(dir.path()).unwrap();
    let mut resumed = ActorCritic::new(4, 1, &config, 3);
    resumed.load(dir.path()).unwrap();
    assert_eq!(resumed.log_std_floor(), Some(vec![cloned]));
    assert_eq!(set_log_std(&mut resumed, cloned - 1.0), cloned);

    // A checkpoint written before the floor knew about cloning (no `cloned_log_std`, no `format`)
    // keeps its log-std where it was, below the floor: resuming must not raise it.
    let file = dir.path().join("actor_critic.json");
    // (Edited as text: the generator's 128-bit state does not survive serde_json::Value.)
    let text = std::fs::read_to_string(&file).unwrap();
    let start = text.find(",\"cloned_log_std\":[").expect("the key");
    let end = start + text[start..].find(']').unwrap() + 1;
    let legacy_text = format!("{}{}", &text[..start], &text[end..]).replace(",\"format\":1", "");
    assert!(!legacy_text.contains("cloned_log_std") && !legacy_text.contains("format"));
    std::fs::write(&file, legacy_text).unwrap();
    let mut legacy = ActorCritic::new(4, 1, &config, 3);
    legacy.load(dir.path()).unwrap();
    assert_eq!(values(legacy.policy_inf.log_std.val())[0], cloned);
    assert_eq!(legacy.log_std_floor(), Some(vec![cloned]));
    // A current checkpoint of a run without cloning keeps the plain floor.
    let fresh_dir = tempfile::tempdir().unwrap();
    fresh.save(fresh_dir.path()).unwrap();
    let mut fresh_resumed = ActorCritic::new(4, 1, &config, 3);
    fresh_resumed.load(fresh_dir.path()).unwrap();
    assert_eq!(fresh_resumed.log_std_floor(), Some(vec![-0.5]));
}
