//! The Gaussian policy: an MLP for the mean and a state-independent log standard deviation.

use crate::mlp::{Init, Mlp, MlpConfig};
use burn::module::{Module, Param};
use burn::tensor::{Device, Tensor};

#[derive(Module, Debug)]
pub struct GaussianPolicy {
    pub mean: Mlp,
    /// Declared last, so it is the last `act_dim` entries of the flat parameter vector.
    pub log_std: Param<Tensor<1>>,
}

const LOG_2PI: f32 = 1.837_877_1;

impl GaussianPolicy {
    pub fn new(
        obs_dim: usize,
        act_dim: usize,
        hidden: &[usize],
        init_log_std: f32,
        init: Init,
        device: &Device,
    ) -> Self {
        Self {
            mean: MlpConfig::new(obs_dim, hidden, act_dim).init_with(device, init, 0.01),
            log_std: Param::from_tensor(
                Tensor::<1>::ones([act_dim], device).mul_scalar(init_log_std),
            ),
        }
    }

    pub fn act_dim(&self) -> usize {
        self.log_std.val().dims()[0]
    }

    /// log pi(a | s), summed over action dimensions: one value per row, `[batch]`.
    pub fn log_prob(&self, obs: Tensor<2>, actions: Tensor<2>) -> Tensor<1> {
        let mu = self.mean.forward(obs);
        log_prob(mu, self.log_std.val(), actions)
    }

    /// The entropy of the (state-independent) distribution.
    pub fn entropy(&self) -> Tensor<1> {
        let ls = self.log_std.val();
        ls.sum()
            .add_scalar(0.5 * self.act_dim() as f32 * (1.0 + LOG_2PI))
    }
}

/// The log density of `actions` under N(mu, exp(log_std)^2), summed over dimensions.
pub fn log_prob(mu: Tensor<2>, log_std: Tensor<1>, actions: Tensor<2>) -> Tensor<1> {
    let act_dim = log_std.dims()[0] as f32;
    let ls: Tensor<2> = log_std.unsqueeze_dim(0);
    let z = (actions - mu) / ls.clone().exp();
    let per_dim = z.square().mul_scalar(-0.5) - ls;
    per_dim
        .sum_dim(1)
        .squeeze_dim::<1>(1)
        .sub_scalar(0.5 * act_dim * LOG_2PI)
}

/// Mean KL(old || new) between diagonal Gaussians over a batch.
pub fn mean_kl(
    mu_old: Tensor<2>,
    log_std_old: Tensor<1>,
    mu: Tensor<2>,
    log_std: Tensor<1>,
) -> Tensor<1> {
    let lso: Tensor<2> = log_std_old.unsqueeze_dim(0);
    let ls: Tensor<2> = log_std.unsqueeze_dim(0);
    let var_old = lso.clone().mul_scalar(2.0).exp();
    let var = ls.clone().mul_scalar(2.0).exp();
    let kl = ls - lso + (var_old + (mu_old - mu).square()) / var.mul_scalar(2.0) - 0.5;
    kl.sum_dim(1).mean()
}
