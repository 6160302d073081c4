//! The `ScoreNetwork` plugin family: a network that scores (s, a) pairs.

use aeirl_nn::{Device, Tensor};
use anyhow::Result;
use std::path::Path;

/// What a score means, which decides the divergences it can be paired with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ScoreKind {
    /// A reconstruction error, >= 0; lower is more expert-like (auto-encoders).
    ReconstructionError,
    /// A real number; higher is more expert-like (discriminator logits, critics).
    Logit,
}

impl ScoreKind {
    pub fn describe(self) -> &'static str {
        match self {
            Self::ReconstructionError => "a reconstruction error",
            Self::Logit => "a discriminator logit",
        }
    }
}

/// What a learned reward reads of a transition (`[reward] input`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RewardInput {
    /// (s, a), the paper's.
    #[default]
    StateAction,
    /// (s, s'): state-only imitation, from demonstrations without actions (GAIfO's input).
    StateNextState,
    /// s alone (with a discriminator's potential shaping, AIRL's state-only reward g(s) +
    /// gamma h(s') - h(s)).
    State,
}

impl RewardInput {
    /// The width of a row of this input: obs_dim + act_dim, 2 obs_dim or obs_dim.
    pub fn width(self, obs_dim: usize, act_dim: usize) -> usize {
        match self {
            Self::StateAction => obs_dim + act_dim,
            Self::StateNextState => 2 * obs_dim,
            Self::State => obs_dim,
        }
    }

    /// Whether it reads the actions (of the demonstrations too).
    pub fn reads_actions(self) -> bool {
        self == Self::StateAction
    }

    /// The row's parts, `[obs, act]`, `[obs, next obs]` or `[obs]`.
    pub fn describe(self) -> &'static str {
        match self {
            Self::StateAction => "[obs, act]",
            Self::StateNextState => "[obs, next obs]",
            Self::State => "[obs]",
        }
    }
}

/// A batch as the score network sees it, on one device. "Row" is the reward's input
/// ([`RewardInput`]): `[obs, act]` (the default), `[obs, next obs]` or `[obs]`; observations enter the
/// network normalised and actions raw, and targets are raw.
pub struct ScoreInput {
    /// The rows as the network reads them (normalised observations), (n, width).
    pub input: Tensor<2>,
    /// The reconstruction target: the raw rows, (n, width).
    pub target: Tensor<2>,
    /// The same, standardised by the demonstrations' per-dimension mean and std (fixed at build;
    /// every dimension of [obs, act] in units of the expert's spread).
    pub standardized: Tensor<2>,
    /// d target / d input and d standardized / d input per dimension, (1, width): each
    /// target is affine in `input` dimension by dimension (through the observation normaliser and
    /// the expert's std), so a reconstruction error's input gradient can follow its target.
    pub target_slope: Tensor<2>,
    pub standardized_slope: Tensor<2>,
    /// Normalised observations and next observations, (n, obs_dim) (for potential shaping).
    pub obs: Tensor<2>,
    pub next_obs: Tensor<2>,
    /// 1 where the next observation is terminal, else 0, (n).
    pub terminal: Tensor<1>,
}

/// A batch's rows as flat row-major arrays, `n x width` each (what a hand-written update reads): the
/// network's input ([`ScoreInput::input`]), the raw rows ([`ScoreInput::target`]) and the
/// expert-standardised ones ([`ScoreInput::standardized`]).
pub struct ScoreRows {
    pub n: usize,
    pub width: usize,
    pub input: Vec<f32>,
    pub raw: Vec<f32>,
    pub standardized: Vec<f32>,
}

/// A loss of two batches' scores: its value and its gradient with respect to each score.
pub struct ScoreLoss {
    pub loss: f64,
    pub expert: Vec<f32>,
    pub policy: Vec<f32>,
}

/// The scores one hand-written step trained on, and its loss.
pub struct HandWrittenStep {
    pub expert: Vec<f32>,
    pub policy: Vec<f32>,
    pub loss: f64,
}

/// The network's output for a batch.
pub struct Scored {
    /// One score per row, (n).
    pub score: Tensor<1>,
    /// A per-row regulariser the reward model adds to the loss: `+ mean` on the expert batch and
    /// `- mean` on the policy batch (a VAE's KL to its prior).
    pub regularizer: Option<Tensor<1>>,
}

/// What a score network is built for: the sizes, and the learner's discount (for potential shaping).
#[derive(Clone, Copy, Debug)]
pub struct ScoreDims {
    pub obs_dim: usize,
    pub act_dim: usize,
    /// The width of the network's input rows ([`RewardInput::width`]).
    pub input_dim: usize,
    pub discount: Option<f32>,
}

pub trait ScoreNetwork: Send {
    /// Scores on the training device (with autodiff). `rng` serves stochastic networks (a VAE's
    /// sampled latent).
    fn score(&mut self, x: &ScoreInput, rng: &mut dyn rand::RngCore) -> Scored;

    /// Scores on the inference device (no autodiff; a VAE uses its latent mean).
    fn score_inference(&self, x: &ScoreInput) -> Tensor<1>;

    /// The score and its gradient with respect to `input`, differentiable in the parameters (for a
    /// gradient penalty); `None` if this network has no such pass.
    fn input_gradient(&self, x: &ScoreInput) -> Option<(Tensor<1>, Tensor<2>)>;

    /// The first hidden layer's activations (inference device), (n, width).
    fn latent(&self, x: &ScoreInput) -> Tensor<2>;

    /// One optimiser step on `loss` (a scalar on the training device).
    fn step(&mut self, loss: Tensor<1>, lr: f64);

    /// Make [`score_inference`](Self::score_inference) a Polyak-averaged target that moves `tau`
    /// of the way to the trained parameters after each step (`reward.target_tau`; 1 copies them).
    /// The default supports only 1.
    fn set_target_tau(&mut self, tau: f64) -> Result<()> {
        anyhow::ensure!(
            tau == 1.0,
            "reward.target_tau = {tau}: this score network keeps no averaged target (only 1 is possible)"
        );
        Ok(())
    }

    /// Adds the network's arrays (of the network that scores the rewards, the target if it keeps
    /// one) and the metadata a reader needs to score with them (`network`, `score` and the
    /// network's own keys) to `out`. The default: not exportable.
    fn export(&self, _out: &mut aeirl_core::export::ArrayExport) -> Result<()> {
        anyhow::bail!("this score network has no export (it does not write itself as plain arrays)")
    }

    /// Trains from now on by [`hand_written_step`](Self::hand_written_step), a pass over flat
    /// buffers with no autodiff graph (`[reward] update = "hand-written"`). The default: no such
    /// pass.
    fn use_hand_written(&mut self) -> Result<()> {
        anyhow::bail!(
            "this score network has no hand-written update; use reward.update = \"autodiff\""
        )
    }

    /// One hand-written Adam step: scores both batches, asks `loss` for the loss of those scores and
    /// its gradient in them, and steps the parameters along it (their inference copy follows, as
    /// after [`step`](Self::step)). Only after [`use_hand_written`](Self::use_hand_written).
    fn hand_written_step(
        &mut self,
        _expert: &ScoreRows,
        _policy: &ScoreRows,
        _loss: &mut dyn FnMut(&[f32], &[f32]) -> ScoreLoss,
        _lr: f64,
    ) -> Result<HandWrittenStep> {
        anyhow::bail!("this score network has no hand-written update")
    }

    /// The scores of [`score_inference`](Self::score_inference) by the hand-written forward pass,
    /// after [`use_hand_written`](Self::use_hand_written); None without it.
    fn hand_written_scores(&mut self, _rows: &ScoreRows) -> Option<Vec<f32>> {
        None
    }

    /// Clips every weight to [-c, c] (the original WGAN's Lipschitz constraint).
    fn clip_weights(&mut self, c: f32);

    /// The L2 norm of the parameters.
    fn weight_norm(&self) -> f64;

    fn save(&self, dir: &Path) -> Result<()>;
    fn load(&mut self, dir: &Path) -> Result<()>;
}

/// The config of a score network, selected by `kind` in `[reward.score]`.
#[typetag::serde(tag = "kind")]
pub trait ScoreConfig: Send + Sync + std::fmt::Debug {
    /// What the network's score means.
    fn output(&self) -> ScoreKind;

    /// Whether [`ScoreNetwork::input_gradient`] is available (for a gradient penalty).
    fn has_input_gradient(&self) -> bool;

    /// Whether the network has a [`ScoreNetwork::hand_written_step`] (`[reward] update =
    /// "hand-written"`).
    fn has_hand_written_update(&self) -> bool {
        false
    }

    /// Checks the settings; messages name the key under `reward.score`.
    fn validate(&self) -> Result<()> {
        Ok(())
    }

    /// Builds the network (seeded) on `device` (an autodiff device).
    fn build(&self, dims: ScoreDims, device: &Device, seed: u64) -> Result<Box<dyn ScoreNetwork>>;
}

impl aeirl_core::registry::PluginFamily for dyn ScoreConfig {
    const NAME: &'static str = "score";
    const DESCRIPTION: &'static str = "score networks of learned reward models ([reward.score])";
}
