#![allow(clippy::needless_range_loop)] // index loops mirror the matrix formulas
//! TRPO's Fisher-vector product (tangent pass + one backward) against the Fisher assembled
//! explicitly from per-output gradients, and CG on it against a direct solve.

use aeirl_core::{BoxSpace, EnvSpec};
use aeirl_nn::params::{flat_grads, flat_params};
use aeirl_nn::{matrix, values};
use aeirl_pg::actor_critic::NetworkConfig;
use aeirl_pg::cg::conjugate_gradient;
use aeirl_pg::trpo::{Trpo, TrpoConfig};

fn small_trpo(damping: f64) -> Trpo {
    let config = TrpoConfig {
        cg_damping: damping,
        network: NetworkConfig {
            hidden: vec![5, 4],
            init_log_std: -0.3,
            ..NetworkConfig::default()
        },
        ..TrpoConfig::default()
    };
    let spec = EnvSpec {
        id: "Test-v0".into(),
        observation_space: BoxSpace::unbounded(3),
        action_space: BoxSpace::new(vec![-1.0; 2], vec![1.0; 2]),
        max_episode_steps: None,
    };
    let mut t = Trpo {
        ac: aeirl_pg::actor_critic::ActorCritic::new(3, 2, &config.network, 11),
        config,
    };
    // A less trivial output layer than the 0.01-scaled init.
    let theta: Vec<f32> = flat_params(&t.ac.policy)
        .iter()
        .enumerate()
        .map(|(i, w)| w + 0.05 * ((i % 7) as f32 - 3.0))
        .collect();
    t.ac.policy = aeirl_nn::params::set_flat_params(t.ac.policy.clone(), &theta);
    t.ac.sync();
    let _ = spec;
    t
}

fn observations() -> (Vec<f32>, usize) {
    let n = 9;
    (
        (0..n * 3)
            .map(|i| ((i * 13 % 11) as f32 / 5.0) - 1.0)
            .collect(),
        n,
    )
}

/// F = (1/N) sum_n sum_d J_nd^T J_nd / sigma_d^2 on the mean parameters, 2 I on the log-stds.
fn explicit_fisher(t: &Trpo, obs: &[f32], n: usize) -> Vec<Vec<f64>> {
    let ac = &t.ac;
    let p = flat_params(&ac.policy).len();
    let act = ac.act_dim;
    let sigma2: Vec<f64> = values(ac.policy_inf.log_std.val())
        .iter()
        .map(|&l| (2.0 * l as f64).exp())
        .collect();
    let mut f = vec![vec![0.0f64; p]; p];
    for row in 0..n {
        for d in 0..act {
            let x = matrix(obs[row * 3..(row + 1) * 3].to_vec(), 1, 3, &ac.device);
            let mu = ac.policy.mean.forward(x);
            let out = mu.slice([0..1, d..d + 1]).sum();
            let g: Vec<f64> = flat_grads(&ac.policy, &out.backward())
                .iter()
                .map(|&v| v as f64)
                .collect();
            for i in 0..p {
                for j in 0..p {
                    f[i][j] += g[i] * g[j] / sigma2[d] / n as f64;
                }
            }
        }
    }
    for k in 0..act {
        f[p - act + k][p - act + k] = 2.0;
    }
    f
}

#[test]
fn fvp_matches_the_explicit_fisher() {
    let t = small_trpo(0.0);
    let (obs, n) = observations();
    let f = explicit_fisher(&t, &obs, n);
    let p = f.len();
    let v: Vec<f32> = (0..p).map(|i| ((i as f32) * 0.37).sin()).collect();
    let ad = matrix(obs.clone(), n, 3, &t.ac.device);
    let inf = matrix(obs, n, 3, &t.ac.inference_device());
    let fv = t.fisher_vector_product(&ad, &inf, &v);
    let exact: Vec<f64> = (0..p)
        .map(|i| (0..p).map(|j| f[i][j] * v[j] as f64).sum())
        .collect();
    let err = fv
        .iter()
        .zip(&exact)
        .map(|(a, b)| (*a as f64 - b).powi(2))
        .sum::<f64>()
        .sqrt();
    let scale = exact.iter().map(|b| b * b).sum::<f64>().sqrt();
    println!(
        "FVP relative error vs the explicit Fisher: {:e}",
        err / scale
    );
    assert!(err / scale < 1e-4, "relative error {:e}", err / scale);
}

#[test]
fn damping_adds_a_multiple_of_v() {
    let (obs, n) = observations();
    let plain = small_trpo(0.0);
    let damped = small_trpo(0.1);
    let ad = matrix(obs.clone(), n, 3, &plain.ac.device);
    let inf = matrix(obs, n, 3, &plain.ac.inference_device());
    let p = flat_params(&plain.ac.policy).len();
    let v: Vec<f32> = (0..p).map(|i| (i as f32 * 0.1).cos()).collect();
    let a = plain.fisher_vector_product(&ad, &inf, &v);
    let b = damped.fisher_vector_product(&ad, &inf, &v);
    for i in 0..p {
        assert!((b[i] - a[i] - 0.1 * v[i]).abs() < 1e-5);
    }
}

#[test]
fn cg_on_the_fisher_matches_a_direct_solve() {
    let t = small_trpo(0.1);
    let (obs, n) = observations();
    let mut f = explicit_fisher(&t, &obs, n);
    let p = f.len();
    for (i, row) in f.iter_mut().enumerate() {
        row[i] += 0.1;
    }
    let g: Vec<f32> = (0..p).map(|i| ((i * 5 % 9) as f32 - 4.0) / 4.0).collect();
    let ad = matrix(obs.clone(), n, 3, &t.ac.device);
    let inf = matrix(obs, n, 3, &t.ac.inference_device());
    let x = conjugate_gradient(|v| t.fisher_vector_product(&ad, &inf, v), &g, 200, 1e-14);
    // Residual of the direct system.
    let r: f64 = (0..p)
        .map(|i| ((0..p).map(|j| f[i][j] * x[j] as f64).sum::<f64>() - g[i] as f64).powi(2))
        .sum::<f64>()
        .sqrt();
    let gn = g.iter().map(|&v| (v as f64).powi(2)).sum::<f64>().sqrt();
    assert!(r / gn < 1e-3, "relative residual {:e}", r / gn);
}

#[test]
fn every_parameter_gets_a_gradient() {
    let t = small_trpo(0.0);
    let (obs, n) = observations();
    let ad = matrix(obs, n, 3, &t.ac.device);
    let loss = t.ac.policy.mean.forward(ad).sum() + t.ac.policy.log_std.val().sum();
    let g = flat_grads(&t.ac.policy, &loss.backward());
    let zero: Vec<usize> = (0..g.len()).filter(|&i| g[i] == 0.0).collect();
    assert!(zero.is_empty(), "parameters without gradient: {zero:?}");
}
