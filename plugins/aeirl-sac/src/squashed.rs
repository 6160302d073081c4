//! The squashed Gaussian of SAC's actor: u ~ N(mu, sigma^2), a = tanh(u) in (-1, 1)^d, with
//! log pi(a|s) = sum_i [log N(u_i; mu_i, sigma_i) - log(1 - tanh(u_i)^2)].
//!
//! log(1 - tanh(u)^2) is computed as 2 (log 2 - u - softplus(-2u)), exact and finite for every u
//! (SB3 writes log(1 - a^2 + 1e-6), which differs by at most about 1e-6 / (1 - a^2)).

use aeirl_nn::{Tensor, softplus, tanh};

const LOG_2PI: f32 = 1.837_877_1;
const LN_2: f32 = std::f32::consts::LN_2;

/// log |d tanh(u) / du| per element: log(1 - tanh(u)^2).
fn log_tanh_slope(u: Tensor<2>) -> Tensor<2> {
    let tail = softplus(u.clone().mul_scalar(-2.0));
    (u + tail).neg().add_scalar(LN_2).mul_scalar(2.0)
}

/// A reparameterised sample a = tanh(mu + sigma * eps) and its log-density, from the standard
/// normal draws `eps` (n, d): differentiable in mu and log_std.
pub fn sample(mu: Tensor<2>, log_std: Tensor<2>, eps: Tensor<2>) -> (Tensor<2>, Tensor<1>) {
    let d = eps.dims()[1] as f32;
    let u = mu + log_std.clone().exp() * eps.clone();
    // log N(u; mu, sigma) with (u - mu) / sigma = eps.
    let gaussian = eps.square().mul_scalar(-0.5) - log_std;
    let log_prob = (gaussian - log_tanh_slope(u.clone()))
        .sum_dim(1)
        .squeeze_dim::<1>(1)
        .sub_scalar(0.5 * d * LOG_2PI);
    (tanh(u), log_prob)
}

/// log pi(a|s) of given squashed actions `a` (n, d) in (-1, 1), clamped inside by 1e-6 so that the
/// box's edge (where a sampler's clipping may have put an action) has a finite density.
pub fn log_prob(mu: Tensor<2>, log_std: Tensor<2>, a: Tensor<2>) -> Tensor<1> {
    let d = a.dims()[1] as f32;
    let a = a.clamp(-1.0 + 1e-6, 1.0 - 1e-6);
    // atanh(a) = 0.5 ln((1 + a) / (1 - a)).
    let u = (a.clone().add_scalar(1.0) / a.neg().add_scalar(1.0))
        .log()
        .mul_scalar(0.5);
    let z = (u.clone() - mu) / log_std.clone().exp();
    let gaussian = z.square().mul_scalar(-0.5) - log_std;
    (gaussian - log_tanh_slope(u))
        .sum_dim(1)
        .squeeze_dim::<1>(1)
        .sub_scalar(0.5 * d * LOG_2PI)
}

#[cfg(test)]
mod tests {
    use super::*;
    use aeirl_nn::{Device, matrix, values};

    #[test]
    fn the_density_of_a_sample_is_the_density_of_its_action() {
        let dev = Device::flex();
        let mu = matrix(vec![0.3, -1.2, 2.5, 0.0], 2, 2, &dev);
        let log_std = matrix(vec![-0.5, 0.2, -1.0, 0.7], 2, 2, &dev);
        let eps = matrix(vec![0.1, -0.4, 1.3, -2.0], 2, 2, &dev);
        let (a, lp) = sample(mu.clone(), log_std.clone(), eps);
        let again = values(log_prob(mu, log_std, a.clone()));
        for (x, y) in values(lp).iter().zip(&again) {
            assert!((x - y).abs() < 2e-3, "{x} vs {y}");
        }
        assert!(values(a).iter().all(|x| x.abs() < 1.0));
    }

    #[test]
    fn one_dimension_integrates_to_one() {
        // The density of a = tanh(u), u ~ N(0.4, 0.8^2), over (-1, 1) by the midpoint rule.
        let dev = Device::flex();
        let n = 20_000;
        let a: Vec<f32> = (0..n)
            .map(|i| -1.0 + (i as f32 + 0.5) * 2.0 / n as f32)
            .collect();
        let mu = matrix(vec![0.4; n], n, 1, &dev);
        let log_std = matrix(vec![0.8f32.ln(); n], n, 1, &dev);
        let lp = values(log_prob(mu, log_std, matrix(a, n, 1, &dev)));
        let mass: f64 = lp.iter().map(|&l| (l as f64).exp() * 2.0 / n as f64).sum();
        assert!((mass - 1.0).abs() < 1e-3, "mass {mass}");
    }
}
