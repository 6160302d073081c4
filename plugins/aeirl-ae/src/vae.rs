//! `[reward.score] kind = "vae"`: a variational auto-encoder (Ours-VAE). Its score is the
//! reconstruction error of a latent sample (of the latent mean when scoring rewards), and its
//! regulariser the KL divergence of q(z | s, a) from N(0, I), added on the expert side of the loss and
//! subtracted on the policy side.

use crate::{Reduction, Target, reconstruction_error};
use aeirl_core::check;
use aeirl_nn::burn;
use aeirl_nn::burn::module::Module;
use aeirl_nn::params::flat_params;
use aeirl_nn::{Device, Init, Mlp, MlpConfig, Tensor, matrix};
use aeirl_reward::{ScoreConfig, ScoreDims, ScoreInput, ScoreKind, ScoreNetwork, Scored, Trained};
use anyhow::Result;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VaeConfig {
    /// Hidden widths of the encoder (tanh), before the linear mean and log-variance heads.
    pub encoder_hidden: Vec<usize>,
    /// The latent dimension.
    pub latent: usize,
    /// Hidden widths of the decoder (tanh); its output layer is linear, of the input's width ([obs, act] by default).
    pub decoder_hidden: Vec<usize>,
    pub reduction: Reduction,
    /// `raw` [obs, act] (the authors' code) or the network's own `input` (normalised observations).
    pub target: Target,
    /// The log-variance is clamped to [-c, c], keeping exp() finite.
    pub log_var_clamp: f32,
    /// Weight initialisation: `default` (burn's) or `xavier` (Xavier-uniform, zero biases: the
    /// authors' auto-encoder, OpenAI baselines' discriminator).
    pub init: Init,
}

impl Default for VaeConfig {
    fn default() -> Self {
        Self {
            encoder_hidden: vec![100],
            latent: 100,
            decoder_hidden: vec![100],
            reduction: Reduction::Sum,
            target: Target::Raw,
            log_var_clamp: 10.0,
            init: Init::Default,
        }
    }
}

aeirl_core::register_plugin!(
    dyn ScoreConfig,
    VaeConfig,
    "variational auto-encoder; score = reconstruction error, regulariser = KL to N(0, I)"
);

#[typetag::serde(name = "vae")]
impl ScoreConfig for VaeConfig {
    fn output(&self) -> ScoreKind {
        ScoreKind::ReconstructionError
    }

    fn has_input_gradient(&self) -> bool {
        false
    }

    fn validate(&self) -> Result<()> {
        check::count("reward.score.latent", self.latent as u64)?;
        check::widths("reward.score.encoder_hidden", &self.encoder_hidden)?;
        if !self.decoder_hidden.is_empty() {
            check::widths("reward.score.decoder_hidden", &self.decoder_hidden)?;
        }
        check::positive("reward.score.log_var_clamp", self.log_var_clamp)?;
        Ok(())
    }

    fn build(&self, dims: ScoreDims, device: &Device, seed: u64) -> Result<Box<dyn ScoreNetwork>> {
        let width = dims.input_dim;
        let net = aeirl_nn::seeded(device, seed, || {
            let net = VaeNet {
                encoder: MlpConfig::new(width, &self.encoder_hidden, 2 * self.latent)
                    .init_with(device, self.init, 1.0),
                decoder: MlpConfig::new(self.latent, &self.decoder_hidden, width)
                    .init_with(device, self.init, 1.0),
            };
            flat_params(&net);
            net
        });
        Ok(Box::new(Vae {
            net: Trained::new(net),
            config: self.clone(),
        }))
    }
}

#[derive(Module, Debug)]
pub struct VaeNet {
    pub encoder: Mlp,
    pub decoder: Mlp,
}

impl VaeNet {
    /// The latent mean and (clamped) log-variance.
    fn encode(&self, x: Tensor<2>, latent: usize, clamp: f32) -> (Tensor<2>, Tensor<2>) {
        let out = self.encoder.forward(x);
        let n = out.dims()[0];
        let mu = out.clone().slice([0..n, 0..latent]);
        let log_var = out.slice([0..n, latent..2 * latent]).clamp(-clamp, clamp);
        (mu, log_var)
    }
}

/// KL(N(mu, exp(log_var)) || N(0, I)) per row.
pub fn kl_to_prior(mu: Tensor<2>, log_var: Tensor<2>) -> Tensor<1> {
    let terms = mu.square() + log_var.clone().exp() - log_var.add_scalar(1.0);
    terms.sum_dim(1).squeeze_dim::<1>(1).mul_scalar(0.5)
}

pub struct Vae {
    pub net: Trained<VaeNet>,
    pub config: VaeConfig,
}

impl ScoreNetwork for Vae {
    aeirl_reward::trained_network_methods!(net, "vae");

    fn score(&mut self, x: &ScoreInput, rng: &mut dyn rand::RngCore) -> Scored {
        let net = &self.net.module;
        let (mu, log_var) = net.encode(
            x.input.clone(),
            self.config.latent,
            self.config.log_var_clamp,
        );
        let [n, l] = mu.dims();
        let eps: Vec<f32> = (0..n * l).map(|_| StandardNormal.sample(rng)).collect();
        let eps = matrix(eps, n, l, &mu.device());
        let z = mu.clone() + log_var.clone().mul_scalar(0.5).exp() * eps;
        let error = reconstruction_error(
            net.decoder.forward(z),
            self.config.target.of(x),
            self.config.reduction,
        );
        Scored {
            score: error,
            regularizer: Some(kl_to_prior(mu, log_var)),
        }
    }

    fn score_inference(&self, x: &ScoreInput) -> Tensor<1> {
        let net = &self.net.inference;
        let (mu, _) = net.encode(
            x.input.clone(),
            self.config.latent,
            self.config.log_var_clamp,
        );
        reconstruction_error(
            net.decoder.forward(mu),
            self.config.target.of(x),
            self.config.reduction,
        )
    }

    fn input_gradient(&self, _x: &ScoreInput) -> Option<(Tensor<1>, Tensor<2>)> {
        None
    }

    /// The rewards' network decodes the latent mean (the first `latent` outputs of the encoder).
    fn export(&self, out: &mut aeirl_core::export::ArrayExport) -> Result<()> {
        out.meta("network", "vae");
        out.meta("score", "reconstruction-error");
        out.meta("latent", self.config.latent);
        crate::export_reconstruction(self.config.target, self.config.reduction, out);
        let net = &self.net.inference;
        aeirl_reward::divergence::export_mlp(&net.encoder, "encoder", out);
        aeirl_reward::divergence::export_mlp(&net.decoder, "decoder", out);
        Ok(())
    }

    fn latent(&self, x: &ScoreInput) -> Tensor<2> {
        let (_, hidden) = self.net.inference.encoder.forward_hidden(x.input.clone());
        hidden
            .into_iter()
            .next()
            .expect("at least one hidden layer")
    }
}
