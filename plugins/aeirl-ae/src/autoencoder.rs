//! `[reward.score] kind = "autoencoder"`: the paper's auto-encoder.

use crate::{Reduction, Target, reconstruction_error};
use aeirl_core::check;
use aeirl_nn::adam::FlatAdam;
use aeirl_nn::dense::{Activation, Dense, Trace};
use aeirl_nn::params::flat_params;
use aeirl_nn::{Device, Init, Mlp, MlpConfig, Tensor};
use aeirl_reward::{
    HandWrittenStep, ScoreConfig, ScoreDims, ScoreInput, ScoreKind, ScoreLoss, ScoreNetwork,
    ScoreRows, Scored, Trained,
};
use anyhow::{Context, Result, ensure};
use serde::{Deserialize, Serialize};
use std::path::Path;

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

    fn has_hand_written_update(&self) -> bool {
        true
    }

    fn validate(&self) -> Result<()> {
        check::widths("reward.score.hidden", &self.hidden)?;
        Ok(())
    }

    fn build(&self, dims: ScoreDims, device: &Device, seed: u64) -> Result<Box<dyn ScoreNetwork>> {
        let width = dims.input_dim;
        let layout = MlpConfig::new(width, &self.hidden, width);
        let net = aeirl_nn::seeded(device, seed, || {
            let net = layout.init_with(device, self.init, 1.0);
            flat_params(&net);
            net
        });
        Ok(Box::new(AutoEncoder {
            net: Trained::new(net),
            reduction: self.reduction,
            target: self.target,
            layout,
            device: device.clone(),
            hand_written: None,
        }))
    }
}

pub struct AutoEncoder {
    pub net: Trained<Mlp>,
    pub reduction: Reduction,
    pub target: Target,
    layout: MlpConfig,
    device: Device,
    /// The flat-buffer training state once [`ScoreNetwork::use_hand_written`] is called; `net` then
    /// follows it after every step.
    hand_written: Option<HandWritten>,
}

/// The auto-encoder trained on flat buffers: the parameters, their inference copy (a Polyak
/// average below `reward.target_tau` = 1), Adam's moments and each batch's pass buffers.
struct HandWritten {
    dense: Dense,
    params: Vec<f32>,
    inference: Vec<f32>,
    adam: FlatAdam,
    /// The expert batch's, the policy batch's and scoring's (with the inference parameters).
    traces: [Trace; 3],
    /// Each trace's last f - t, the reconstruction's residual.
    residuals: [Vec<f32>; 3],
    grads: [Vec<f32>; 2],
    output_grad: Vec<f32>,
}

/// The file beside the network's record that holds the hand-written update's Adam moments, and the
/// one with its step count.
const HAND_WRITTEN_ADAM: &str = "autoencoder_flat_adam.bpk";
const HAND_WRITTEN_STEPS: &str = "autoencoder_flat_adam.json";

impl HandWritten {
    /// Scores `rows` (their reconstruction error against `target`) by a forward pass through
    /// trace `t` (2: with the inference parameters, else the trained ones), keeping `f - t` per
    /// entry in `residuals[t]` for the backward pass.
    fn score(&mut self, t: usize, rows: &ScoreRows, target: &[f32], weight: f32) -> Vec<f32> {
        let trace = &mut self.traces[t];
        trace
            .input(&self.dense, rows.n)
            .copy_from_slice(&rows.input);
        let params = if t == 2 {
            &self.inference
        } else {
            &self.params
        };
        self.dense.forward(params, trace);
        let residual = &mut self.residuals[t];
        residual.clear();
        residual.extend(trace.output().iter().zip(target).map(|(f, t)| f - t));
        residual
            .chunks_exact(rows.width)
            .map(|r| weight * r.iter().map(|d| d * d).sum::<f32>())
            .collect()
    }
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
    aeirl_reward::trained_network_methods!(net, "autoencoder", without_save);

    /// The network's records, and with the hand-written update its Adam moments and step count.
    fn save(&self, dir: &Path) -> Result<()> {
        self.net.save(dir, "autoencoder")?;
        if let Some(hand) = &self.hand_written {
            hand.adam
                .save_moments(&dir.join(HAND_WRITTEN_ADAM), &self.device)?;
            std::fs::write(dir.join(HAND_WRITTEN_STEPS), hand.adam.time.to_string())?;
        }
        Ok(())
    }

    fn load(&mut self, dir: &Path) -> Result<()> {
        self.net.load(dir, "autoencoder")?;
        if let Some(hand) = &mut self.hand_written {
            hand.params = flat_params(&self.net.module);
            hand.inference = flat_params(&self.net.inference);
            let written_by = || {
                format!(
                    "{} holds no hand-written update's state (reward.update = \"hand-written\"): a checkpoint of the autodiff update resumes only with reward.update = \"autodiff\"",
                    dir.display()
                )
            };
            hand.adam
                .load_moments(&dir.join(HAND_WRITTEN_ADAM), &self.device)
                .with_context(written_by)?;
            let steps =
                std::fs::read_to_string(dir.join(HAND_WRITTEN_STEPS)).with_context(written_by)?;
            hand.adam.time = steps.trim().parse().with_context(written_by)?;
        }
        Ok(())
    }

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

    fn use_hand_written(&mut self) -> Result<()> {
        let params = flat_params(&self.net.module);
        self.hand_written = Some(HandWritten {
            dense: Dense::of_with(&self.layout, Activation::Tanh),
            inference: flat_params(&self.net.inference),
            adam: FlatAdam::new(params.len(), aeirl_nn::adam::EPSILON),
            params,
            traces: Default::default(),
            residuals: Default::default(),
            grads: Default::default(),
            output_grad: Vec::new(),
        });
        Ok(())
    }

    /// e_i = k sum_j (f_ij - t_ij)^2, so dL/df_ij = dL/de_i 2k (f_ij - t_ij) (the target does
    /// not depend on the parameters); the two batches' parameter gradients add.
    fn hand_written_step(
        &mut self,
        expert: &ScoreRows,
        policy: &ScoreRows,
        loss: &mut dyn FnMut(&[f32], &[f32]) -> ScoreLoss,
        lr: f64,
    ) -> Result<HandWrittenStep> {
        let tau = self.net.target_tau() as f32;
        let (target, reduction) = (self.target, self.reduction);
        let hand = self
            .hand_written
            .as_mut()
            .context("the auto-encoder's hand-written step before use_hand_written")?;
        let width = hand.dense.input();
        ensure!(
            expert.width == width && policy.width == width,
            "rows of width {} and {} for an auto-encoder of width {width}",
            expert.width,
            policy.width
        );
        let k = reduction.weight(width);
        let se = hand.score(0, expert, target.of_rows(expert), k);
        let sp = hand.score(1, policy, target.of_rows(policy), k);
        let grad = loss(&se, &sp);
        let n = hand.params.len();
        for (t, dscore) in [&grad.expert, &grad.policy].into_iter().enumerate() {
            hand.output_grad.clear();
            hand.output_grad.extend(
                hand.residuals[t]
                    .chunks_exact(width)
                    .zip(dscore.iter())
                    .flat_map(|(r, &d)| r.iter().map(move |&x| 2.0 * k * d * x)),
            );
            hand.grads[t].resize(n, 0.0);
            hand.dense.backward(
                &hand.params,
                &mut hand.traces[t],
                &hand.output_grad,
                Some(&mut hand.grads[t]),
                false,
            );
        }
        let [g_expert, g_policy] = &mut hand.grads;
        g_expert
            .iter_mut()
            .zip(g_policy.iter())
            .for_each(|(a, b)| *a += b);
        hand.adam.step(lr, &mut hand.params, g_expert);
        if tau >= 1.0 {
            hand.inference.copy_from_slice(&hand.params);
        } else {
            aeirl_nn::params::polyak(&mut hand.inference, &hand.params, tau);
        }
        self.net.set_params(&hand.params, &hand.inference);
        Ok(HandWrittenStep {
            expert: se,
            policy: sp,
            loss: grad.loss,
        })
    }

    fn hand_written_scores(&mut self, rows: &ScoreRows) -> Option<Vec<f32>> {
        let (target, k) = (self.target, self.reduction.weight(rows.width));
        let hand = self.hand_written.as_mut()?;
        Some(hand.score(2, rows, target.of_rows(rows), k))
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
