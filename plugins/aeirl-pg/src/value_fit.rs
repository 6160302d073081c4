//! Fitting the value function: the state it reads and changes, apart from the actor-critic so the
//! fit can run on another thread while the policy step runs.

use crate::network_config::NetworkConfig;
use aeirl_core::normalize::RunningMeanStd;
use aeirl_nn::burn::optim::GradientsParams;
use aeirl_nn::{Device, Mlp, matrix};
use rand::seq::SliceRandom;

/// The value network with its optimiser, the generator that shuffles its minibatches and the
/// normaliser it reads (and, with `normalizer_in_value_fit`, updates).
pub struct ValueFit {
    pub(crate) value: Mlp,
    pub(crate) opt: aeirl_nn::burn::optim::ModuleOptimizer,
    pub(crate) rng: rand_pcg::Pcg64,
    pub(crate) obs_rms: RunningMeanStd,
    pub(crate) config: NetworkConfig,
    pub(crate) device: Device,
    pub(crate) obs_dim: usize,
}

impl ValueFit {
    /// Regresses the value network on `targets` with Adam, `epochs` passes of shuffled minibatches of
    /// the raw observations `obs` (normalised per minibatch, after updating the normaliser on it if
    /// `normalizer_in_value_fit`); returns the mean squared error of the last epoch.
    pub fn run(
        &mut self,
        obs: &[f32],
        targets: &[f32],
        epochs: usize,
        minibatch: usize,
        lr: f64,
    ) -> f64 {
        let n = targets.len();
        let mut order: Vec<usize> = (0..n).collect();
        let mut last = 0.0;
        let normalize = self.config.normalize_observations;
        let update_rms = normalize && self.config.normalizer_in_value_fit;
        for _ in 0..epochs {
            order.shuffle(&mut self.rng);
            let (mut sum, mut batches) = (0.0, 0);
            for chunk in order.chunks(minibatch.max(1)) {
                let mut x = Vec::with_capacity(chunk.len() * self.obs_dim);
                let mut y = Vec::with_capacity(chunk.len());
                for &i in chunk {
                    x.extend_from_slice(&obs[i * self.obs_dim..(i + 1) * self.obs_dim]);
                    y.push(targets[i]);
                }
                if update_rms {
                    self.obs_rms.update(&x);
                }
                if normalize {
                    self.obs_rms.normalize(&mut x, self.config.obs_clip);
                }
                let x = matrix(x, chunk.len(), self.obs_dim, &self.device);
                let y = matrix(y, chunk.len(), 1, &self.device);
                let loss = (self.value.forward(x) - y).square().mean();
                sum += loss.clone().into_scalar::<f32>() as f64;
                batches += 1;
                let grads = GradientsParams::from_grads(loss.backward(), &self.value);
                self.value = self.opt.step(lr, self.value.clone(), grads);
            }
            last = sum / batches.max(1) as f64;
        }
        last
    }
}
