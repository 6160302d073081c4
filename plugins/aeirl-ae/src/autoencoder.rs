//! `[reward.score] kind = "autoencoder"`: the paper's auto-encoder.

use crate::{Reduction, Target, reconstruction_error};
use aeirl_core::check;
use aeirl_nn::params::flat_params;
use aeirl_nn::{Device, Init, Mlp, MlpConfig, Tensor};
use aeirl_reward::{ScoreConfig, ScoreDims, ScoreInput, ScoreKind, ScoreNetwork, Scored, Trained};
use anyhow::Result;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AutoEncoderConfig {
    /// Hidden layer widths (tanh); the output layer is linear, of the input's width ([obs, act] by default).
    pub hidden: Vec<usize>,
    /// `sum` (the authors' code) or `mean` (the paper's text) of the squared differences.
    pub reduction: Reduction,
    /// `raw` [obs, act] (the authors' code) or the network's own `input` (normalised observations).
    pub target: Target,
    /// Weight initialisation: `default` (burn's) or `xavier` (Xavier-uniform, zero biases: the
    /// authors' auto-encoder, OpenAI baselines' discriminator).
    pub init: Init,
}

impl Default for AutoEncoderConfig {
    fn default() -> Self {
        Self {
            hidden: vec![100, 100],
            reduction: Reduction::Sum,
            target: Target::Raw,
            init: Init::Default,
        }
    }
}

aeirl_core::register_plugin!(
    dyn ScoreConfig,
    AutoEncoderConfig,
    "auto-encoder; score = reconstruction error of the raw (s, a)"
);

#[typetag::serde(name = "autoencoder")]
impl ScoreConfig for AutoEncoderConfig {
    fn output(&self) -> ScoreKind {
        ScoreKind::ReconstructionError
    }

    fn has_input_gradient(&self) -> bool {
        true
    }

    fn validate(&self) -> Result<()> {
        check::widths("reward.score.hidden", &self.hidden)?;
        Ok(())
    }

    fn build(&self, dims: ScoreDims, device: &Device, seed: u64) -> Result<Box<dyn ScoreNetwork>> {
        let width = dims.input_dim;
        let net = aeirl_nn::seeded(device, seed, || {
            let net = MlpConfig::new(width, &self.hidden, width).init_with(device, self.init, 1.0);
            flat_params(&net);
            net
        });
        Ok(Box::new(AutoEncoder {
            net: Trained::new(net),
            reduction: self.reduction,
            target: self.target,
        }))
    }
}

pub struct AutoEncoder {
    pub net: Trained<Mlp>,
    pub reduction: Reduction,
    pub target: Target,
}

impl AutoEncoder {
    fn error(&self, net: &Mlp, x: &ScoreInput) -> Tensor<1> {
        reconstruction_error(
            net.forward(x.input.clone()),
            self.target.of(x),
            self.reduction,
        )
    }
}

impl ScoreNetwork for AutoEncoder {
    aeirl_reward::trained_network_methods!(net, "autoencoder");

    fn score(&mut self, x: &ScoreInput, _rng: &mut dyn rand::RngCore) -> Scored {
        Scored {
            score: self.error(&self.net.module, x),
            regularizer: None,
        }
    }

    fn score_inference(&self, x: &ScoreInput) -> Tensor<1> {
        self.error(&self.net.inference, x)
    }

    /// e = k sum_j (f_j(x) - t_j(x))^2 with the target t affine in x per dimension, so
    /// de/dx = 2k (J_f^T (f - t) - slope * (f - t)).
    fn input_gradient(&self, x: &ScoreInput) -> Option<(Tensor<1>, Tensor<2>)> {
        let target = self.target.of(x);
        let twice_k = 2.0 * self.reduction.weight(target.dims()[1]);
        let (out, through_net) = self.net.module.forward_backward(x.input.clone(), |out| {
            (out.clone() - target.clone()).mul_scalar(twice_k)
        });
        let residual = out.clone() - target.clone();
        let through_target = (residual * self.target.slope(x)).mul_scalar(twice_k);
        Some((
            reconstruction_error(out, target, self.reduction),
            through_net - through_target,
        ))
    }

    fn export(&self, out: &mut aeirl_core::export::ArrayExport) -> Result<()> {
        out.meta("network", "autoencoder");
        out.meta("score", "reconstruction-error");
        crate::export_reconstruction(self.target, self.reduction, out);
        aeirl_reward::divergence::export_mlp(&self.net.inference, "net", out);
        Ok(())
    }

    fn latent(&self, x: &ScoreInput) -> Tensor<2> {
        let (_, hidden) = self.net.inference.forward_hidden(x.input.clone());
        hidden
            .into_iter()
            .next()
            .expect("at least one hidden layer")
    }
}
