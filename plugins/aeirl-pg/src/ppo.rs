//! PPO (Schulman et al. 2017) with the clipped surrogate, GAE, shuffled minibatches over several
//! epochs, an optional KL early stop and optional value clipping. The policy and the value function
//! are separate networks with separate Adam optimisers.

use crate::actor_critic::{ActorCritic, NetworkConfig, explained_variance};
use aeirl_core::check;
use aeirl_core::{
    EnvSpec, Learner, OnPolicyOptimizer, OptimizerConfig, Policy, PolicyOptimizer, Rollout, Stats,
};
use aeirl_nn::burn::grad_clipping::GradientClippingConfig;
use aeirl_nn::burn::optim::{GradientsParams, ModuleOptimizer};
use aeirl_nn::{Tensor, matrix, vector};
use anyhow::Result;
use rand::seq::SliceRandom;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// PPO's settings; the defaults are Stable-Baselines3's for MuJoCo.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PpoConfig {
    pub steps_per_update: usize,
    pub gamma: f32,
    pub lambda: f32,
    pub learning_rate: f64,
    pub epochs: usize,
    pub minibatch: usize,
    /// The ratio clip range.
    pub clip_range: f32,
    /// Clip the value prediction to +-this around the old one (`None`: no value clipping).
    pub clip_range_vf: Option<f32>,
    pub entropy_coef: f32,
    /// Gradient clipping by norm, per parameter tensor (`None`: none).
    pub max_grad_norm: Option<f32>,
    /// Stop the epochs early once the approximate KL exceeds 1.5 x this (`None`: never).
    pub target_kl: Option<f64>,
    pub normalize_advantages: bool,
    pub bootstrap_timeouts: bool,
    pub network: NetworkConfig,
}

impl Default for PpoConfig {
    fn default() -> Self {
        Self {
            steps_per_update: 2048,
            gamma: 0.99,
            lambda: 0.95,
            learning_rate: 3e-4,
            epochs: 10,
            minibatch: 64,
            clip_range: 0.2,
            clip_range_vf: None,
            entropy_coef: 0.0,
            max_grad_norm: Some(0.5),
            target_kl: None,
            normalize_advantages: true,
            bootstrap_timeouts: true,
            network: NetworkConfig::default(),
        }
    }
}

impl PpoConfig {
    fn adam(&self) -> ModuleOptimizer {
        let adam = aeirl_nn::adam::adam();
        match self.max_grad_norm {
            Some(norm) => adam.with_grad_clipping(GradientClippingConfig::Norm(norm).init()),
            None => adam,
        }
    }

    /// The optimiser with fresh networks for a task.
    pub fn ppo(&self, spec: &EnvSpec, seed: u64) -> Result<Ppo> {
        OptimizerConfig::validate(self)?;
        let mut ac = ActorCritic::new(
            spec.observation_space.dim(),
            spec.action_space.dim(),
            &self.network,
            seed,
        );
        ac.value_opt = self.adam();
        Ok(Ppo {
            policy_opt: self.adam(),
            config: self.clone(),
            ac,
        })
    }
}

#[typetag::serde(name = "ppo")]
impl OptimizerConfig for PpoConfig {
    fn validate(&self) -> Result<()> {
        check::count("optimizer.steps_per_update", self.steps_per_update as u64)?;
        check::discount("optimizer.gamma", self.gamma)?;
        check::fraction("optimizer.lambda", self.lambda)?;
        check::learning_rate("optimizer.learning_rate", self.learning_rate)?;
        check::count("optimizer.epochs", self.epochs as u64)?;
        check::count("optimizer.minibatch", self.minibatch as u64)?;
        check::positive("optimizer.clip_range", self.clip_range)?;
        if let Some(clip) = self.clip_range_vf {
            check::positive("optimizer.clip_range_vf", clip)?;
        }
        check::finite("optimizer.entropy_coef", self.entropy_coef)?;
        if let Some(norm) = self.max_grad_norm {
            check::positive("optimizer.max_grad_norm", norm)?;
        }
        if let Some(kl) = self.target_kl {
            check::positive("optimizer.target_kl", kl)?;
        }
        self.network.validate()
    }

    fn build(&self, spec: &EnvSpec, seed: u64) -> Result<Learner> {
        Ok(Learner::on_policy(self.ppo(spec, seed)?))
    }
}

aeirl_core::register_plugin!(
    dyn OptimizerConfig,
    PpoConfig,
    "proximal policy optimisation (clipped)"
);

pub struct Ppo {
    pub config: PpoConfig,
    pub ac: ActorCritic,
    pub policy_opt: ModuleOptimizer,
}

impl PolicyOptimizer for Ppo {
    fn discount(&self) -> Option<f32> {
        Some(self.config.gamma)
    }

    fn policy(&mut self) -> &mut dyn Policy {
        &mut self.ac
    }

    fn cloning(&mut self) -> Option<&mut dyn aeirl_core::CloningTarget> {
        Some(&mut self.ac)
    }

    fn save(&self, dir: &Path) -> Result<()> {
        self.ac.save(dir)?;
        aeirl_nn::record::save_optimizer(&self.policy_opt, &dir.join("policy_adam.bpk"))
    }

    fn save_policy(&self, dir: &Path) -> Result<()> {
        self.ac.save_policy(dir)
    }

    fn load_policy(&mut self, dir: &Path) -> Result<()> {
        self.ac.load_policy(dir)
    }

    fn load(&mut self, dir: &Path) -> Result<()> {
        self.ac.load(dir)?;
        let configured = std::mem::replace(&mut self.policy_opt, self.config.adam());
        self.policy_opt =
            aeirl_nn::record::load_optimizer(configured, &dir.join("policy_adam.bpk"))?;
        self.ac.sync();
        Ok(())
    }

    fn inspect(&self) -> Option<&dyn aeirl_core::InspectLearner> {
        Some(&self.ac)
    }
}

impl OnPolicyOptimizer for Ppo {
    fn steps_per_update(&self) -> usize {
        self.config.steps_per_update
    }

    fn update(&mut self, r: &Rollout) -> Result<Stats> {
        r.check_scored()?;
        let cfg = self.config.clone();
        let (adv, returns, values_old) =
            self.ac
                .advantages(r, cfg.gamma, cfg.lambda, cfg.bootstrap_timeouts, false);
        if cfg.network.normalize_observations {
            self.ac.obs_rms.update(&r.transitions.observations);
        }
        let rows = r.len();
        let (obs_dim, act_dim) = (self.ac.obs_dim, self.ac.act_dim);
        let obs_norm = self.ac.normalized(&r.transitions.observations);
        let inf = self.ac.inference_device();
        let dev = self.ac.device.clone();
        let logp_old = aeirl_nn::values(self.ac.log_probs(
            matrix(obs_norm.clone(), rows, obs_dim, &inf),
            matrix(r.transitions.actions.clone(), rows, act_dim, &inf),
        ));

        let mut order: Vec<usize> = (0..rows).collect();
        let (mut pg_sum, mut vf_sum, mut kl_sum, mut clip_sum, mut batches) =
            (0.0, 0.0, 0.0, 0.0, 0usize);
        let mut last_kl = 0.0;
        let mut epochs_done = 0;
        'epochs: for _ in 0..cfg.epochs {
            order.shuffle(&mut self.ac.rng);
            for chunk in order.chunks(cfg.minibatch) {
                let gather = |src: &[f32], width: usize| -> Vec<f32> {
                    let mut out = Vec::with_capacity(chunk.len() * width);
                    for &i in chunk {
                        out.extend_from_slice(&src[i * width..(i + 1) * width]);
                    }
                    out
                };
                let m = chunk.len();
                let mut mb_adv = gather(&adv, 1);
                if cfg.normalize_advantages && m > 1 {
                    crate::gae::standardize(&mut mb_adv);
                }
                let obs = matrix(gather(&obs_norm, obs_dim), m, obs_dim, &dev);
                let actions = matrix(gather(&r.transitions.actions, act_dim), m, act_dim, &dev);
                let old = vector(gather(&logp_old, 1), &dev);
                let advt = vector(mb_adv, &dev);

                let logp = self.ac.policy.log_prob(obs.clone(), actions);
                let log_ratio = logp - old;
                let ratio = log_ratio.clone().exp();
                let unclipped = ratio.clone() * advt.clone();
                let clipped = ratio
                    .clone()
                    .clamp(1.0 - cfg.clip_range, 1.0 + cfg.clip_range)
                    * advt;
                let mut loss = unclipped.min_pair(clipped).mean().neg();
                if cfg.entropy_coef != 0.0 {
                    loss = loss - self.ac.policy.entropy().mul_scalar(cfg.entropy_coef);
                }
                // Diagnostics without autodiff.
                let lr_inf = log_ratio.inner();
                let kl = ((lr_inf.clone().exp().sub_scalar(1.0)) - lr_inf.clone())
                    .mean()
                    .into_scalar::<f32>() as f64;
                let clip_frac = lr_inf
                    .exp()
                    .sub_scalar(1.0)
                    .abs()
                    .greater_elem(cfg.clip_range)
                    .float()
                    .mean()
                    .into_scalar::<f32>() as f64;
                pg_sum += loss.clone().into_scalar::<f32>() as f64;
                let mut grads = GradientsParams::from_grads(loss.backward(), &self.ac.policy);
                if !cfg.network.train_log_std {
                    // Adam leaves a parameter without a gradient untouched.
                    grads.remove::<1>(self.ac.policy.log_std.id);
                }
                self.ac.policy =
                    self.policy_opt
                        .step(cfg.learning_rate, self.ac.policy.clone(), grads);

                let v = self.ac.value.forward(obs).squeeze_dim::<1>(1);
                let target = vector(gather(&returns, 1), &dev);
                let vf_loss = match cfg.clip_range_vf {
                    None => (v - target).square().mean(),
                    Some(c) => {
                        let v_old: Tensor<1> = vector(gather(&values_old, 1), &dev);
                        let v_clip = v_old.clone() + (v.clone() - v_old).clamp(-c, c);
                        let a = (v - target.clone()).square();
                        let b = (v_clip - target).square();
                        a.max_pair(b).mean()
                    }
                };
                vf_sum += vf_loss.clone().into_scalar::<f32>() as f64;
                let grads = GradientsParams::from_grads(vf_loss.backward(), &self.ac.value);
                self.ac.value =
                    self.ac
                        .value_opt
                        .step(cfg.learning_rate, self.ac.value.clone(), grads);

                kl_sum += kl;
                clip_sum += clip_frac;
                batches += 1;
                last_kl = kl;
                if cfg.target_kl.is_some_and(|t| kl > 1.5 * t) {
                    epochs_done += 1;
                    break 'epochs;
                }
            }
            epochs_done += 1;
        }
        self.ac.sync();
        let b = batches.max(1) as f64;
        let mut stats = Stats::new();
        stats.insert("losses/policy_loss".into(), pg_sum / b);
        stats.insert("losses/value_loss".into(), vf_sum / b);
        stats.insert("losses/approx_kl".into(), kl_sum / b);
        stats.insert("losses/last_approx_kl".into(), last_kl);
        stats.insert("losses/clip_fraction".into(), clip_sum / b);
        stats.insert(
            "losses/explained_variance".into(),
            explained_variance(&values_old, &returns),
        );
        stats.insert("ppo/epochs".into(), epochs_done as f64);
        stats.insert(
            "policy/entropy".into(),
            self.ac.policy_inf.entropy().into_scalar::<f32>() as f64,
        );
        Ok(stats)
    }
}
