//! SAC's networks: the actor (observation -> mean and log standard deviation of the pre-squash
//! Gaussian) and the twin critics (observation and action -> Q), ReLU MLPs with burn's default
//! initialisation (PyTorch's, as in SB3).

use aeirl_nn::burn;
use aeirl_nn::burn::module::Module;
use aeirl_nn::{Device, Mlp, MlpConfig, Tensor};

#[derive(Module, Debug)]
pub struct Actor {
    /// obs -> hidden -> (mu, log_std), the two heads side by side in one output layer.
    pub net: Mlp,
}

impl Actor {
    pub fn new(obs_dim: usize, act_dim: usize, hidden: &[usize], device: &Device) -> Self {
        Self {
            net: MlpConfig::new(obs_dim, hidden, 2 * act_dim).init(device, 1.0),
        }
    }

    /// The mean and the log standard deviation (clamped to [min, max]), each (n, act_dim).
    pub fn heads(&self, obs: Tensor<2>, log_std_range: (f32, f32)) -> (Tensor<2>, Tensor<2>) {
        let out = self.net.forward_relu(obs);
        let act_dim = out.dims()[1] / 2;
        let mu = out.clone().narrow(1, 0, act_dim);
        let log_std = out
            .narrow(1, act_dim, act_dim)
            .clamp(log_std_range.0, log_std_range.1);
        (mu, log_std)
    }
}

#[derive(Module, Debug)]
pub struct Critics {
    pub q1: Mlp,
    pub q2: Mlp,
}

impl Critics {
    pub fn new(obs_dim: usize, act_dim: usize, hidden: &[usize], device: &Device) -> Self {
        let config = MlpConfig::new(obs_dim + act_dim, hidden, 1);
        Self {
            q1: config.init(device, 1.0),
            q2: config.init(device, 1.0),
        }
    }

    /// Q1 and Q2 of (obs, actions), each (n).
    pub fn forward(&self, obs: Tensor<2>, actions: Tensor<2>) -> (Tensor<1>, Tensor<1>) {
        let x = Tensor::cat(vec![obs, actions], 1);
        (
            self.q1.forward_relu(x.clone()).squeeze_dim::<1>(1),
            self.q2.forward_relu(x).squeeze_dim::<1>(1),
        )
    }

    /// min(Q1, Q2), the clipped double-Q estimate.
    pub fn min_q(&self, obs: Tensor<2>, actions: Tensor<2>) -> Tensor<1> {
        let (q1, q2) = self.forward(obs, actions);
        q1.min_pair(q2)
    }
}
