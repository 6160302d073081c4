//! `[reward] kind = "adversarial"`: a score network trained against the policy's samples under a
//! divergence. The paper's AEIRL is an auto-encoder under the `ae-wasserstein` form; GAIL a
//! discriminator under `logistic`; the other variants and baselines swap one half.

use crate::divergence::Divergence;
use crate::score::{
    RewardInput, ScoreConfig, ScoreDims, ScoreInput, ScoreKind, ScoreNetwork, ScoreRows,
};
use aeirl_core::Stats;
use aeirl_core::Transitions;
use aeirl_core::check;
use aeirl_core::normalize::RunningMeanStd;
use aeirl_core::registry::{self, PluginFamily, Registration, config_table};
use aeirl_core::reward::{Inspect, RewardConfig, RewardContext, RewardModel};
use aeirl_nn::{Backend, Device, Tensor, matrix, values, vector};
use anyhow::{Context, Result, bail, ensure};
use rand::{Rng, SeedableRng};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::path::Path;

fn default_lr() -> f64 {
    3e-4
}
fn default_true() -> bool {
    true
}
fn default_one() -> f64 {
    1.0
}
fn default_pretrain_batch() -> usize {
    256
}
fn is_state_action(input: &RewardInput) -> bool {
    *input == RewardInput::StateAction
}
fn is_autodiff(update: &ScoreUpdate) -> bool {
    *update == ScoreUpdate::Autodiff
}

/// How the score network's update is computed (`[reward] update`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ScoreUpdate {
    /// burn's autodiff of the loss (every network, every option).
    #[default]
    Autodiff,
    /// A hand-written forward and backward pass over flat buffers, with no autodiff graph (the
    /// auto-encoder; no gradient penalty, weight clipping, pretraining or log-density): the same
    /// loss, held to the autodiff update's to float rounding (on the machine of docs/benchmarks.md
    /// the same bits over 10k `aeirl-sac` updates, which nothing pins elsewhere).
    HandWritten,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdversarialConfig {
    /// The score network (`kind = "autoencoder"`, `"vae"`, `"mlp"`).
    pub score: Box<dyn ScoreConfig>,
    /// The objective and reward form (`kind = "ae-wasserstein"`, `"logistic"`, ...).
    pub divergence: Box<dyn Divergence>,
    /// What the network reads of a transition: `"state-action"` (default), `"state-next-state"`
    /// (state-only imitation: demonstrations without actions do) or `"state"`.
    #[serde(default, skip_serializing_if = "is_state_action")]
    pub input: RewardInput,
    /// Adam learning rate of the score network.
    #[serde(default = "default_lr")]
    pub lr: f64,
    /// Normalise the observations fed to the network by a running mean/std of both batches.
    #[serde(default = "default_true")]
    pub normalize_observations: bool,
    /// Floor of that normaliser's standard deviation (0: none; the authors' 0.1).
    #[serde(default)]
    pub normalizer_min_std: f64,
    /// Weight of the gradient penalty (||grad_x score|| - 1)^2 on interpolates of expert and
    /// policy inputs. Unset: the divergence's default (10 for `wasserstein` and `forward-kl`, else 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gradient_penalty: Option<f64>,
    /// `"two-sided"` (||grad|| - 1)^2, WGAN-GP's and DAC's, or `"one-sided"` max(0, ||grad|| - 1)^2,
    /// which only caps the slope. (On AEIRL's auto-encoder both drove the error of every row, expert
    /// and policy alike, to about 2000: docs/results/off-policy-check/README.md, "Walker2d".)
    #[serde(default)]
    pub gradient_penalty_sides: PenaltySides,
    /// Clip every weight to [-c, c] after each step (the original WGAN constraint).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub weight_clip: Option<f32>,
    /// Weight of the score network's regulariser (a VAE's KL terms).
    #[serde(default = "default_one")]
    pub regularizer_weight: f64,
    /// Which batches' regulariser enters the loss: `"both"` adds the expert's and subtracts the
    /// policy's (the paper's Eq. 9); `"expert"` only adds the expert's (an ordinary VAE on the
    /// demonstrations), because the subtracted policy KL is unbounded below and, left in, the network
    /// drives it up instead of learning to reconstruct.
    #[serde(default)]
    pub regularizer_sides: RegularizerSides,
    /// Adam steps on the expert data alone before the adversarial loop, minimising its score (an
    /// auto-encoder's reconstruction error, plus a VAE's regulariser), so that the first rewards
    /// already prefer expert-like pairs. Only for reconstruction-error scores. 0: none.
    #[serde(default)]
    pub pretrain_steps: usize,
    /// Expert rows per pretraining step.
    #[serde(default = "default_pretrain_batch")]
    pub pretrain_batch: usize,
    /// The rewards are scored by a Polyak-averaged copy of the score network that moves this much
    /// of the way to the trained one after each step (a target network, as DQN's and SAC's
    /// critics have): below 1, a minibatch relabelled now and one relabelled a few updates later
    /// see nearly the same reward. 1 (default): the trained network itself.
    #[serde(default = "default_one")]
    pub target_tau: f64,
    /// `"autodiff"` (default) or `"hand-written"` (see [`ScoreUpdate`]).
    #[serde(default, skip_serializing_if = "is_autodiff")]
    pub update: ScoreUpdate,
    #[serde(default)]
    pub backend: Backend,
}

/// See [`AdversarialConfig::gradient_penalty_sides`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PenaltySides {
    #[default]
    TwoSided,
    OneSided,
}

impl PenaltySides {
    /// The mean over rows of (||g|| - 1)^2, or of max(0, ||g|| - 1)^2, for row gradients g (n, d).
    pub fn of(self, grad: Tensor<2>) -> Tensor<1> {
        let excess = grad
            .square()
            .sum_dim(1)
            .add_scalar(1e-12)
            .sqrt()
            .sub_scalar(1.0);
        let excess = match self {
            Self::TwoSided => excess,
            Self::OneSided => excess.clamp_min(0.0),
        };
        excess.square().mean()
    }
}

/// See [`AdversarialConfig::regularizer_sides`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RegularizerSides {
    #[default]
    Both,
    Expert,
}

const DEFAULT: &str = r#"
kind = "adversarial"
[score]
kind = "autoencoder"
[divergence]
kind = "ae-wasserstein"
"#;

aeirl_core::inventory::submit! {
    Registration {
        family: <dyn RewardConfig as PluginFamily>::NAME,
        family_description: <dyn RewardConfig as PluginFamily>::DESCRIPTION,
        summary: "a score network trained adversarially under a divergence (AEIRL, GAIL, WGAIL, FAIRL, AIRL)",
        default_config: || {
            let config: Box<dyn RewardConfig> = toml::from_str(DEFAULT).map_err(|e| e.to_string())?;
            config_table(&config)
        },
        module: module_path!(),
    }
}

/// A plugin config's `kind`.
fn kind_of<T: Serialize + ?Sized>(config: &T) -> String {
    config_table(config)
        .ok()
        .and_then(|t| t.get("kind").and_then(|k| k.as_str()).map(str::to_owned))
        .unwrap_or_else(|| "?".into())
}

/// A copy of a boxed plugin config, through its serialised form.
fn clone_plugin<T: ?Sized + Serialize>(config: &T) -> Result<Box<T>>
where
    Box<T>: DeserializeOwned,
{
    let value = toml::Value::try_from(config)?;
    Ok(value.try_into()?)
}

/// The registered divergences that read `kind` of score.
pub fn divergences_for(kind: ScoreKind) -> Vec<String> {
    registry::registrations()
        .into_iter()
        .filter(|r| r.family == <dyn Divergence as PluginFamily>::NAME)
        .filter_map(|r| {
            let table = (r.default_config)().ok()?;
            let d: Box<dyn Divergence> = toml::Value::Table(table).try_into().ok()?;
            (d.accepts() == kind).then(|| r.kind())
        })
        .collect()
}

impl AdversarialConfig {
    pub fn gradient_penalty(&self) -> f64 {
        self.gradient_penalty
            .unwrap_or_else(|| self.divergence.default_gradient_penalty())
    }
}

#[typetag::serde(name = "adversarial")]
impl RewardConfig for AdversarialConfig {
    fn validate(&self) -> Result<()> {
        let (score, divergence) = (kind_of(&self.score), kind_of(&self.divergence));
        let output = self.score.output();
        if self.divergence.accepts() != output {
            bail!(
                "reward.divergence.kind = \"{divergence}\" reads {}, but reward.score.kind = \"{score}\" gives {}; pair it with one of: {}",
                self.divergence.accepts().describe(),
                output.describe(),
                divergences_for(output).join(", ")
            );
        }
        check::learning_rate("reward.lr", self.lr)?;
        check::non_negative("reward.normalizer_min_std", self.normalizer_min_std)?;
        check::non_negative("reward.regularizer_weight", self.regularizer_weight)?;
        let gp = self.gradient_penalty();
        check::non_negative("reward.gradient_penalty", gp)?;
        if gp > 0.0 && !self.score.has_input_gradient() {
            bail!(
                "reward.gradient_penalty = {gp} needs the score network's input gradient, which reward.score.kind = \"{score}\" does not provide; set reward.gradient_penalty = 0"
            );
        }
        if self.pretrain_steps > 0 {
            ensure!(
                output == ScoreKind::ReconstructionError,
                "reward.pretrain_steps = {} pretrains a reconstruction error on the expert data alone, but reward.score.kind = \"{score}\" gives {}; set reward.pretrain_steps = 0",
                self.pretrain_steps,
                output.describe()
            );
            check::count("reward.pretrain_batch", self.pretrain_batch as u64)?;
        }
        if let Some(c) = self.weight_clip {
            check::positive("reward.weight_clip", c)?;
        }
        if !(self.target_tau > 0.0 && self.target_tau <= 1.0) {
            check::fail(
                "reward.target_tau",
                format!("must lie in (0, 1], not {}", self.target_tau),
            )?;
        }
        ensure!(
            self.target_tau == 1.0 || self.weight_clip.is_none(),
            "reward.target_tau = {} with reward.weight_clip: the averaged target of clipped weights is not supported; use one of them",
            self.target_tau
        );
        if self.update == ScoreUpdate::HandWritten {
            let refuse = |what: &str| {
                check::fail(
                    "reward.update",
                    format!(
                        "\"hand-written\" does not support {what}; use reward.update = \"autodiff\""
                    ),
                )
            };
            if !self.score.has_hand_written_update() {
                refuse(&format!(
                    "reward.score.kind = \"{score}\" (only \"autoencoder\" has it)"
                ))?;
            }
            if gp > 0.0 {
                refuse("a gradient penalty (reward.gradient_penalty)")?;
            }
            if self.weight_clip.is_some() {
                refuse("reward.weight_clip")?;
            }
            if self.pretrain_steps > 0 {
                refuse("reward.pretrain_steps")?;
            }
            if self.divergence.uses_log_prob() {
                refuse(&format!(
                    "reward.divergence.kind = \"{divergence}\" (it reads log pi(a|s))"
                ))?;
            }
        }
        if self.divergence.needs_lipschitz() && gp == 0.0 && self.weight_clip.is_none() {
            bail!(
                "reward.divergence.kind = \"{divergence}\" is unbounded without a Lipschitz constraint: set reward.gradient_penalty (e.g. 10) or reward.weight_clip (e.g. 0.01)"
            );
        }
        self.divergence.validate()?;
        self.score.validate()
    }

    fn build(&self, ctx: &RewardContext) -> Result<Box<dyn RewardModel>> {
        Ok(Box::new(self.build_adversarial(ctx)?))
    }

    /// The actions enter through `input`, and through log pi(a|s) for a divergence that reads it
    /// (AIRL's, on the expert's rows too).
    fn reads_expert_actions(&self) -> bool {
        self.input.reads_actions() || self.divergence.uses_log_prob()
    }
}

impl AdversarialConfig {
    /// The model [`RewardConfig::build`] boxes, as its own type (for tests and analyses that read
    /// its score network).
    pub fn build_adversarial(&self, ctx: &RewardContext) -> Result<Adversarial> {
        self.validate()?;
        let (obs_dim, act_dim) = (
            ctx.spec.observation_space.dim(),
            ctx.spec.action_space.dim(),
        );
        let device = self.backend.device().autodiff();
        let dims = ScoreDims {
            obs_dim,
            act_dim,
            input_dim: self.input.width(obs_dim, act_dim),
            discount: ctx.discount,
        };
        let mut score = self.score.build(dims, &device, ctx.seed ^ 0x5c0e)?;
        score.set_target_tau(self.target_tau)?;
        if self.update == ScoreUpdate::HandWritten {
            score.use_hand_written()?;
        }
        Ok(Adversarial {
            score,
            divergence: clone_plugin(self.divergence.as_ref())?,
            lr: self.lr,
            gradient_penalty: self.gradient_penalty(),
            penalty_sides: self.gradient_penalty_sides,
            weight_clip: self.weight_clip,
            regularizer_weight: self.regularizer_weight,
            regularizer_sides: self.regularizer_sides,
            pretrain: (self.pretrain_steps, self.pretrain_batch),
            expert_scale: expert_scale(self.input, ctx.expert),
            built_with_demonstrations: !ctx.expert.is_empty(),
            input_kind: self.input,
            hand_written: self.update == ScoreUpdate::HandWritten,
            normalize: self.normalize_observations,
            obs_rms: RunningMeanStd::with_min_std(obs_dim, self.normalizer_min_std),
            rng: rand_pcg::Pcg64::seed_from_u64(ctx.seed ^ 0xad7e_25a1),
            device,
            dims,
        })
    }
}

#[derive(Serialize, Deserialize)]
struct SavedState {
    obs_rms: RunningMeanStd,
    rng: rand_pcg::Pcg64,
    /// The demonstrations' per-dimension mean and std (absent in states saved before 2026-12-25,
    /// when it was only rebuilt from the demonstrations): what a frozen reward, built without
    /// demonstrations, scores with.
    #[serde(default)]
    expert_scale: Option<(Vec<f64>, Vec<f64>)>,
}

pub struct Adversarial {
    pub score: Box<dyn ScoreNetwork>,
    pub divergence: Box<dyn Divergence>,
    lr: f64,
    gradient_penalty: f64,
    penalty_sides: PenaltySides,
    weight_clip: Option<f32>,
    regularizer_weight: f64,
    regularizer_sides: RegularizerSides,
    /// (steps, batch) of pretraining on the expert data.
    pretrain: (usize, usize),
    /// Per-dimension mean and std (floored at 1e-3) of the demonstrations' rows (`input_kind`).
    expert_scale: (Vec<f64>, Vec<f64>),
    /// What a row is.
    input_kind: RewardInput,
    /// Whether `expert_scale` came from demonstrations (else it waits for a saved state's).
    built_with_demonstrations: bool,
    /// `reward.update = "hand-written"`.
    hand_written: bool,
    normalize: bool,
    pub obs_rms: RunningMeanStd,
    rng: rand_pcg::Pcg64,
    device: Device,
    dims: ScoreDims,
}

impl Adversarial {
    /// The score network's (autodiff) device.
    pub fn device(&self) -> &Device {
        &self.device
    }

    /// A batch's rows as flat arrays (the network's input, the raw and the expert-standardised
    /// rows), and its normalised observations and next observations; rows of another width than
    /// the task's the model was built for are an error (their actions' only if the input reads
    /// them).
    fn rows(&self, b: &Transitions) -> Result<(ScoreRows, Vec<f32>, Vec<f32>)> {
        let n = b.len();
        let (o, a) = (self.dims.obs_dim, self.dims.act_dim);
        let kind = self.input_kind;
        ensure!(
            b.obs_dim == o && (b.act_dim == a || !kind.reads_actions()),
            "the reward model was built for {o} observation and {a} action dimensions, and these rows have {} and {}{}",
            b.obs_dim,
            b.act_dim,
            if b.obs_dim.abs_diff(o) == 1 {
                " (the absorbing-state indicator, imitation.absorbing, is one dimension)"
            } else if b.act_dim == 0 {
                " (states only: a reward of reward.input = \"state-next-state\" reads no actions)"
            } else {
                ""
            }
        );
        let norm = |x: &[f32]| {
            let mut x = x.to_vec();
            if self.normalize {
                self.obs_rms.normalize(&mut x, f32::INFINITY);
            }
            x
        };
        let obs = norm(&b.observations);
        let next = norm(&b.next_observations);
        let w = kind.width(o, a);
        let mut input = Vec::with_capacity(n * w);
        for i in 0..n {
            input.extend_from_slice(&obs[i * o..(i + 1) * o]);
            match kind {
                RewardInput::StateAction => input.extend_from_slice(b.action(i)),
                RewardInput::StateNextState => input.extend_from_slice(&next[i * o..(i + 1) * o]),
                RewardInput::State => {}
            }
        }
        let raw = raw_rows(kind, b);
        let standardized: Vec<f32> = raw
            .iter()
            .enumerate()
            .map(|(i, &x)| {
                let d = i % w;
                ((x as f64 - self.expert_scale.0[d]) / self.expert_scale.1[d]) as f32
            })
            .collect();
        let rows = ScoreRows {
            n,
            width: w,
            input,
            raw,
            standardized,
        };
        Ok((rows, obs, next))
    }

    /// A batch as the score network's input, on `device`: its rows (the network's input, the raw and the
    /// expert-standardised rows), the targets' slopes and the normalised observations; rows of another
    /// width than the task's the model was built for are an error.
    pub fn input(&self, b: &Transitions, device: &Device) -> Result<ScoreInput> {
        let (rows, obs, next) = self.rows(b)?;
        let (n, w, o, a) = (rows.n, rows.width, self.dims.obs_dim, self.dims.act_dim);
        let kind = self.input_kind;
        // raw obs = normalised obs * std + mean (next obs alike); actions enter raw.
        let obs_slope = match self.normalize {
            true => self.obs_rms.std(),
            false => vec![1.0f64; o],
        };
        let mut target_slope = obs_slope.clone();
        match kind {
            RewardInput::StateAction => target_slope.extend(std::iter::repeat_n(1.0, a)),
            RewardInput::StateNextState => target_slope.extend_from_slice(&obs_slope),
            RewardInput::State => {}
        }
        let standardized_slope: Vec<f32> = target_slope
            .iter()
            .zip(&self.expert_scale.1)
            .map(|(s, e)| (s / e) as f32)
            .collect();
        let target_slope: Vec<f32> = target_slope.iter().map(|&s| s as f32).collect();
        Ok(ScoreInput {
            input: matrix(rows.input, n, w, device),
            target: matrix(rows.raw, n, w, device),
            standardized: matrix(rows.standardized, n, w, device),
            target_slope: matrix(target_slope, 1, w, device),
            standardized_slope: matrix(standardized_slope, 1, w, device),
            obs: matrix(obs, n, o, device),
            next_obs: matrix(next, n, o, device),
            terminal: vector(
                b.terminated.iter().map(|&t| t as u8 as f32).collect(),
                device,
            ),
        })
    }

    /// [`RewardModel::update`] by the score network's hand-written step (`reward.update =
    /// "hand-written"`), after the normaliser's update: the same loss and statistics.
    fn hand_written_update(&mut self, expert: &Transitions, policy: &Transitions) -> Result<Stats> {
        let ((xe, ..), (xp, ..)) = (self.rows(expert)?, self.rows(policy)?);
        let (divergence, device) = (&self.divergence, &self.device);
        let step = self.score.hand_written_step(
            &xe,
            &xp,
            &mut |e, p| divergence.loss_gradient(e, p, device),
            self.lr,
        )?;
        let inf = self.device.clone().without_autodiff();
        let reward_mean = |scores: Vec<f32>| mean(&values(divergence.reward(vector(scores, &inf))));
        let mut stats = Stats::new();
        stats.insert("loss/reward_model".into(), step.loss);
        stats.insert("reward/expert_mean".into(), reward_mean(step.expert));
        stats.insert("reward/policy_mean".into(), reward_mean(step.policy));
        stats.insert("weights/reward_model".into(), self.score.weight_norm());
        Ok(stats)
    }

    /// The score as the divergence reads it: f, or f - log pi(a|s) if it uses the log-density.
    fn net_of_log_prob(
        &self,
        score: Tensor<1>,
        b: &Transitions,
        device: &Device,
    ) -> Result<Tensor<1>> {
        if !self.divergence.uses_log_prob() {
            return Ok(score);
        }
        ensure!(
            b.log_probs.len() == b.len(),
            "the divergence reads log pi(a|s), and the rows carry none (fill them with aeirl_core::reward::fill_log_probs)"
        );
        Ok(score - vector(b.log_probs.clone(), device))
    }

    /// The penalty (||grad|| - 1)^2, or its one-sided form, at random interpolates of the two
    /// batches' inputs.
    fn penalty(&mut self, expert: &ScoreInput, policy: &ScoreInput) -> Option<Tensor<1>> {
        let n = expert.input.dims()[0].min(policy.input.dims()[0]);
        let eps: Vec<f32> = (0..n).map(|_| self.rng.random::<f32>()).collect();
        let eps = matrix(eps, n, 1, &self.device);
        let mix = |a: &Tensor<2>, b: &Tensor<2>| {
            let (a, b) = (a.clone().slice(0..n), b.clone().slice(0..n));
            a * eps.clone() + b * eps.clone().neg().add_scalar(1.0)
        };
        let interp = ScoreInput {
            input: mix(&expert.input, &policy.input),
            target: mix(&expert.target, &policy.target),
            standardized: mix(&expert.standardized, &policy.standardized),
            target_slope: policy.target_slope.clone(),
            standardized_slope: policy.standardized_slope.clone(),
            obs: mix(&expert.obs, &policy.obs),
            next_obs: mix(&expert.next_obs, &policy.next_obs),
            terminal: policy.terminal.clone().slice(0..n),
        };
        let (_, grad) = self.score.input_gradient(&interp)?;
        Some(self.penalty_sides.of(grad))
    }
}

impl RewardModel for Adversarial {
    fn reward(&mut self, batch: &Transitions) -> Result<Vec<f32>> {
        if batch.is_empty() {
            return Ok(Vec::new());
        }
        let inf = self.device.clone().without_autodiff();
        if self.hand_written {
            let (rows, ..) = self.rows(batch)?;
            if let Some(scores) = self.score.hand_written_scores(&rows) {
                return Ok(values(self.divergence.reward(vector(scores, &inf))));
            }
        }
        let x = self.input(batch, &inf)?;
        let h = self.net_of_log_prob(self.score.score_inference(&x), batch, &inf)?;
        Ok(values(self.divergence.reward(h)))
    }

    fn needs_log_probs(&self) -> bool {
        self.divergence.uses_log_prob()
    }

    fn update(&mut self, expert: &Transitions, policy: &Transitions) -> Result<Stats> {
        ensure!(
            !expert.is_empty() && !policy.is_empty(),
            "a reward update needs expert and policy samples"
        );
        if self.normalize {
            self.obs_rms.update(&expert.observations);
            self.obs_rms.update(&policy.observations);
        }
        if self.hand_written {
            return self.hand_written_update(expert, policy);
        }
        let dev = self.device.clone();
        let (xe, xp) = (self.input(expert, &dev)?, self.input(policy, &dev)?);
        let mut se = self.score.score(&xe, &mut self.rng);
        let mut sp = self.score.score(&xp, &mut self.rng);
        se.score = self.net_of_log_prob(se.score, expert, &dev)?;
        sp.score = self.net_of_log_prob(sp.score, policy, &dev)?;
        let re = values(self.divergence.reward(se.score.clone().detach()));
        let rp = values(self.divergence.reward(sp.score.clone().detach()));
        let mut loss = self.divergence.loss(se.score, sp.score);
        let mut stats = Stats::new();
        if let (Some(ge), Some(gp)) = (se.regularizer, sp.regularizer) {
            let (ge, gp) = (ge.mean(), gp.mean());
            stats.insert("reward/regularizer_expert".into(), scalar(&ge));
            stats.insert("reward/regularizer_policy".into(), scalar(&gp));
            let regularizer = match self.regularizer_sides {
                RegularizerSides::Both => ge - gp,
                RegularizerSides::Expert => ge,
            };
            loss = loss + regularizer.mul_scalar(self.regularizer_weight);
        }
        if self.gradient_penalty > 0.0 {
            let penalty = self
                .penalty(&xe, &xp)
                .context("the score network has no input gradient for the gradient penalty")?;
            stats.insert("reward/gradient_penalty".into(), scalar(&penalty));
            loss = loss + penalty.mul_scalar(self.gradient_penalty);
        }
        stats.insert("loss/reward_model".into(), scalar(&loss));
        stats.insert("reward/expert_mean".into(), mean(&re));
        stats.insert("reward/policy_mean".into(), mean(&rp));
        self.score.step(loss, self.lr);
        if let Some(c) = self.weight_clip {
            self.score.clip_weights(c);
        }
        stats.insert("weights/reward_model".into(), self.score.weight_norm());
        Ok(stats)
    }

    fn pretrain(&mut self, expert: &aeirl_core::dataset::Dataset) -> Result<Stats> {
        let (steps, batch) = self.pretrain;
        let mut stats = Stats::new();
        if steps == 0 || expert.is_empty() {
            return Ok(stats);
        }
        if self.normalize {
            self.obs_rms.update(&expert.observations);
        }
        let dev = self.device.clone();
        let mut first = None;
        let mut last = 0.0;
        for _ in 0..steps {
            let rows: Vec<usize> = (0..batch)
                .map(|_| self.rng.random_range(0..expert.len()))
                .collect();
            let x = self.input(&Transitions::from_dataset(expert, rows), &dev)?;
            let scored = self.score.score(&x, &mut self.rng);
            let mut loss = scored.score.mean();
            let error = scalar(&loss);
            if let Some(reg) = scored.regularizer {
                loss = loss + reg.mean().mul_scalar(self.regularizer_weight);
            }
            ensure!(
                error.is_finite(),
                "reward-model pretraining: the error is {error}"
            );
            first.get_or_insert(error);
            last = error;
            self.score.step(loss, self.lr);
        }
        stats.insert("pretrain/error_first".into(), first.unwrap_or(last));
        stats.insert("pretrain/error_last".into(), last);
        Ok(stats)
    }

    fn inspect(&mut self) -> Option<&mut dyn Inspect> {
        Some(self)
    }

    fn save(&self, dir: &Path) -> Result<()> {
        self.score.save(dir)?;
        let state = SavedState {
            obs_rms: self.obs_rms.clone(),
            rng: self.rng.clone(),
            expert_scale: Some(self.expert_scale.clone()),
        };
        std::fs::write(
            dir.join("reward_model.json"),
            serde_json::to_string(&state)?,
        )?;
        Ok(())
    }

    fn load(&mut self, dir: &Path) -> Result<()> {
        self.score.load(dir)?;
        let file = dir.join("reward_model.json");
        let text = std::fs::read_to_string(&file)
            .with_context(|| format!("cannot read {}", file.display()))?;
        let state: SavedState = serde_json::from_str(&text)
            .with_context(|| format!("{} is malformed", file.display()))?;
        ensure!(
            state.obs_rms.dim() == self.dims.obs_dim,
            "{} normalises {} observation dimensions, the task has {}",
            file.display(),
            state.obs_rms.dim(),
            self.dims.obs_dim
        );
        match state.expert_scale {
            Some(scale) => {
                ensure!(
                    scale.0.len() == self.expert_scale.0.len(),
                    "{} scales {} input dimensions, the model reads {}",
                    file.display(),
                    scale.0.len(),
                    self.expert_scale.0.len()
                );
                self.expert_scale = scale;
            }
            None => ensure!(
                self.built_with_demonstrations,
                "{} was saved before reward models kept the demonstrations' scale (2026-12-25), and this model was built without demonstrations (a frozen reward): train the reward again, or resume that run once to save it anew",
                file.display()
            ),
        }
        self.obs_rms = state.obs_rms;
        self.rng = state.rng;
        Ok(())
    }
}

/// Per-dimension mean and std of a dataset's rows (std floored at 1e-3, so a constant dimension
/// does not divide by zero).
fn expert_scale(kind: RewardInput, data: &aeirl_core::dataset::Dataset) -> (Vec<f64>, Vec<f64>) {
    let mut rms = RunningMeanStd::new(kind.width(data.obs_dim, data.act_dim));
    let rows = raw_rows(kind, &Transitions::from_dataset(data, 0..data.len()));
    rms.update(&rows);
    let std = rms.var.iter().map(|v| v.sqrt().max(1e-3)).collect();
    (rms.mean, std)
}

/// The rows of `b` as `kind` reads them, raw, (len, width) row-major.
fn raw_rows(kind: RewardInput, b: &Transitions) -> Vec<f32> {
    match kind {
        RewardInput::StateAction => b.concatenated(),
        RewardInput::StateNextState => {
            let mut x = Vec::with_capacity(b.len() * 2 * b.obs_dim);
            for i in 0..b.len() {
                x.extend_from_slice(b.observation(i));
                x.extend_from_slice(b.next_observation(i));
            }
            x
        }
        RewardInput::State => b.observations.clone(),
    }
}

fn scalar(t: &Tensor<1>) -> f64 {
    t.clone().into_scalar::<f32>() as f64
}

fn mean(v: &[f32]) -> f64 {
    v.iter().map(|&x| x as f64).sum::<f64>() / v.len().max(1) as f64
}

impl Inspect for Adversarial {
    fn latent(&mut self, batch: &Transitions) -> Result<(Vec<f32>, usize)> {
        let inf = self.device.clone().without_autodiff();
        let h = self.score.latent(&self.input(batch, &inf)?);
        let width = h.dims()[1];
        Ok((values(h), width))
    }

    /// Format `aeirl-reward/1`: `input` and its widths, the observation normaliser (`obs_mean`,
    /// `obs_std`: x' = (x - mean) / std in float64, then float32; identity if the model does not
    /// normalise), the demonstrations' scale (`expert_mean`, `expert_std`, for an `expert-std`
    /// target), the score network's arrays and keys, and the divergence's `form`.
    fn export_reward(&mut self) -> Result<aeirl_core::export::ArrayExport> {
        use aeirl_core::export::{ArrayExport, ExportData};
        ensure!(
            !self.divergence.uses_log_prob(),
            "this reward reads log pi(a|s) of the learner that trains on it (AIRL's f - log pi): it is no function of the transition alone, so it has no standalone export"
        );
        let mut out = ArrayExport::default();
        out.meta("format", "aeirl-reward/1");
        let input = match self.input_kind {
            RewardInput::StateAction => "state-action",
            RewardInput::StateNextState => "state-next-state",
            RewardInput::State => "state",
        };
        out.meta("input", input);
        out.meta("obs_dim", self.dims.obs_dim);
        out.meta("act_dim", self.dims.act_dim);
        let o = self.dims.obs_dim;
        let (mean, std) = match self.normalize {
            true => (self.obs_rms.mean.clone(), self.obs_rms.std()),
            false => (vec![0.0; o], vec![1.0; o]),
        };
        out.push("obs_mean", vec![o], ExportData::F64(mean));
        out.push("obs_std", vec![o], ExportData::F64(std));
        let w = self.expert_scale.0.len();
        out.push(
            "expert_mean",
            vec![w],
            ExportData::F64(self.expert_scale.0.clone()),
        );
        out.push(
            "expert_std",
            vec![w],
            ExportData::F64(self.expert_scale.1.clone()),
        );
        self.score.export(&mut out)?;
        self.divergence.export_form(&mut out)?;
        Ok(out)
    }
}
