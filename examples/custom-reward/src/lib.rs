//! Random expert distillation (RED; Wang et al., 2019) as an aeirl reward model, written against the
//! public traits only: no edit to any aeirl crate.
//!
//! A fixed, randomly initialised target network T and a predictor P map a standardised (s, a) to R^k;
//! P is trained to match T on expert pairs only, so its error is small where the expert went. The reward
//! is r = exp(-sigma ||P(x) - T(x)||^2). Select it with `[reward] kind = "red"` (see `red.toml`).

use aeirl_core::Stats;
use aeirl_core::Transitions;
use aeirl_core::normalize::RunningMeanStd;
use aeirl_core::reward::{Inspect, RewardConfig, RewardContext, RewardModel};
use aeirl_nn::burn::module::Module;
use aeirl_nn::params::flat_params;
use aeirl_nn::{Backend, Device, Mlp, MlpConfig, Tensor, matrix, values};
use aeirl_reward::Trained;
use anyhow::{Result, ensure};
use serde::{Deserialize, Serialize};
use std::path::Path;

// `plugin()`: this crate in a program's plugin list.
aeirl_core::plugin!();

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RedConfig {
    /// Hidden widths of both networks (tanh).
    pub hidden: Vec<usize>,
    /// The embedding dimension k.
    pub embedding: usize,
    /// The reward's sharpness.
    pub sigma: f64,
    /// Adam learning rate of the predictor.
    pub lr: f64,
    pub backend: Backend,
}

impl Default for RedConfig {
    fn default() -> Self {
        Self {
            hidden: vec![100, 100],
            embedding: 16,
            sigma: 1.0,
            lr: 1e-3,
            backend: Backend::Flex,
        }
    }
}

aeirl_core::register_plugin!(
    dyn RewardConfig,
    RedConfig,
    "random expert distillation (third-party example): r = exp(-sigma |P(x) - T(x)|^2)"
);

#[typetag::serde(name = "red")]
impl RewardConfig for RedConfig {
    fn validate(&self) -> Result<()> {
        ensure!(self.embedding > 0, "reward.embedding must be at least 1");
        ensure!(
            self.sigma > 0.0 && self.sigma.is_finite(),
            "reward.sigma must be > 0"
        );
        ensure!(
            self.lr > 0.0 && self.lr.is_finite(),
            "reward.lr must be > 0"
        );
        Ok(())
    }

    fn build(&self, ctx: &RewardContext) -> Result<Box<dyn RewardModel>> {
        self.validate()?;
        let width = ctx.spec.observation_space.dim() + ctx.spec.action_space.dim();
        let device = self.backend.device().autodiff();
        let make = |seed: u64| {
            aeirl_nn::seeded(&device, seed, || {
                let net = MlpConfig::new(width, &self.hidden, self.embedding).init(&device, 1.0);
                flat_params(&net);
                net
            })
        };
        // Inputs standardised by the expert's statistics, fixed at the start.
        let mut scale = RunningMeanStd::new(width);
        scale.update(&Transitions::from_dataset(ctx.expert, 0..ctx.expert.len()).concatenated());
        Ok(Box::new(Red {
            target: make(ctx.seed ^ 0x7a26).valid(),
            predictor: Trained::new(make(ctx.seed ^ 0x93ed)),
            scale,
            sigma: self.sigma,
            lr: self.lr,
            device,
        }))
    }
}

pub struct Red {
    target: Mlp,
    predictor: Trained<Mlp>,
    scale: RunningMeanStd,
    sigma: f64,
    lr: f64,
    device: Device,
}

impl Red {
    fn input(&self, b: &Transitions, device: &Device) -> Tensor<2> {
        let mut x = b.concatenated();
        self.scale.normalize(&mut x, 10.0);
        matrix(x, b.len(), self.scale.dim(), device)
    }

    /// ||P(x) - T(x)||^2 per row, on the inference device.
    fn errors(&self, b: &Transitions) -> Vec<f32> {
        let inf = self.device.clone().without_autodiff();
        let x = self.input(b, &inf);
        let diff = self.predictor.inference.forward(x.clone()) - self.target.forward(x);
        values(diff.square().sum_dim(1))
    }
}

impl RewardModel for Red {
    fn reward(&mut self, batch: &Transitions) -> Result<Vec<f32>> {
        Ok(self
            .errors(batch)
            .into_iter()
            .map(|e| (-self.sigma * e as f64).exp() as f32)
            .collect())
    }

    /// Distils the target on the expert batch; the policy batch is not used.
    fn update(&mut self, expert: &Transitions, _policy: &Transitions) -> Result<Stats> {
        let x = self.input(expert, &self.device);
        let target = self
            .target
            .forward(self.input(expert, &self.device.clone().without_autodiff()));
        let target = Tensor::from_inner(target);
        let loss = (self.predictor.module.forward(x) - target)
            .square()
            .sum_dim(1)
            .mean();
        let value = loss.clone().into_scalar::<f32>() as f64;
        self.predictor.step(loss, self.lr);
        Ok(Stats::from([("loss/reward_model".to_string(), value)]))
    }

    fn inspect(&mut self) -> Option<&mut dyn Inspect> {
        Some(self)
    }

    fn save(&self, dir: &Path) -> Result<()> {
        aeirl_nn::record::save(&self.target, &dir.join("red_target.bpk"))?;
        self.predictor.save(dir, "red_predictor")?;
        std::fs::write(dir.join("red.json"), serde_json::to_string(&self.scale)?)?;
        Ok(())
    }

    fn load(&mut self, dir: &Path) -> Result<()> {
        self.target = aeirl_nn::record::load(self.target.clone(), &dir.join("red_target.bpk"))?;
        self.predictor.load(dir, "red_predictor")?;
        self.scale = serde_json::from_str(&std::fs::read_to_string(dir.join("red.json"))?)?;
        Ok(())
    }
}

impl Inspect for Red {
    fn latent(&mut self, batch: &Transitions) -> Result<(Vec<f32>, usize)> {
        let inf = self.device.clone().without_autodiff();
        let (_, hidden) = self
            .predictor
            .inference
            .forward_hidden(self.input(batch, &inf));
        let h = hidden.into_iter().next().expect("a hidden layer");
        let width = h.dims()[1];
        Ok((values(h), width))
    }
}
