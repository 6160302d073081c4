//! What TRPO and PPO share: the Gaussian policy, the value function, the observation normaliser, the
//! sampling generator, and their records on disk.

use aeirl_core::normalize::RunningMeanStd;
use aeirl_core::optimizer::CloningLoss;
use aeirl_nn::burn::module::Module;
use aeirl_nn::burn::optim::GradientsParams;
use aeirl_nn::params::flat_params;
use aeirl_nn::{Device, GaussianPolicy, Mlp, MlpConfig, Tensor, matrix, values};
use anyhow::{Context, Result};
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};
use std::path::Path;

use crate::value_fit::ValueFit;

pub use crate::network_config::NetworkConfig;

/// What acting needs beside the policy network (`policy.json`; also read from `actor_critic.json`).
#[derive(Serialize, Deserialize)]
struct PolicyState {
    obs_rms: RunningMeanStd,
}

#[derive(Serialize, Deserialize)]
struct SavedState {
    obs_rms: RunningMeanStd,
    rng: rand_pcg::Pcg64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    reward_scale: Option<RewardScale>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    cloned_log_std: Option<Vec<f32>>,
    /// 0: written before `cloned_log_std` existed (its absence then says nothing about cloning).
    #[serde(default)]
    format: u32,
}

/// The running statistics of `normalize_rewards`: each copy's discounted return so far, and the
/// running variance of those returns.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RewardScale {
    pub returns: Vec<f64>,
    pub rms: RunningMeanStd,
}

impl RewardScale {
    /// The rewards of `r` divided by the running std of the discounted return, clipped to +-10.
    fn scale(&mut self, r: &aeirl_core::Rollout, gamma: f32) -> Vec<f32> {
        let n = r.num_envs;
        if self.returns.len() != n {
            self.returns = vec![0.0; n];
        }
        let t = &r.transitions;
        let mut seen = Vec::with_capacity(r.len());
        for row in 0..r.len() {
            let e = row % n;
            self.returns[e] = self.returns[e] * gamma as f64 + t.rewards[row] as f64;
            seen.push(self.returns[e] as f32);
            if t.ended(row) {
                self.returns[e] = 0.0;
            }
        }
        self.rms.update(&seen);
        let std = (self.rms.var[0] + 1e-8).sqrt();
        t.rewards
            .iter()
            .map(|&x| ((x as f64 / std) as f32).clamp(-10.0, 10.0))
            .collect()
    }
}

pub struct ActorCritic {
    /// The autodiff device the networks train on.
    pub device: Device,
    pub policy: GaussianPolicy,
    /// The policy without autodiff, for acting; refreshed by [`sync`](Self::sync).
    pub policy_inf: GaussianPolicy,
    /// exp(log_std) of `policy_inf`, for sampling (refreshed by [`sync`](Self::sync)).
    pub policy_std: Vec<f32>,
    pub value: Mlp,
    pub value_opt: aeirl_nn::burn::optim::ModuleOptimizer,
    /// Adam for behaviour cloning of the policy (made at the first cloning step; not checkpointed).
    pub bc_opt: Option<aeirl_nn::burn::optim::ModuleOptimizer>,
    pub obs_rms: RunningMeanStd,
    /// `normalize_rewards`' statistics (None when off).
    pub reward_scale: Option<RewardScale>,
    /// The log-std after the last behaviour-cloning step (None if the policy was never cloned):
    /// `min_log_std` floors at no more than this.
    pub cloned_log_std: Option<Vec<f32>>,
    pub rng: rand_pcg::Pcg64,
    pub config: NetworkConfig,
    pub obs_dim: usize,
    pub act_dim: usize,
}

impl ActorCritic {
    pub fn new(obs_dim: usize, act_dim: usize, config: &NetworkConfig, seed: u64) -> Self {
        let device = config.backend.device().autodiff();
        let (policy, value) = aeirl_nn::seeded(&device, seed, || {
            let policy = GaussianPolicy::new(
                obs_dim,
                act_dim,
                &config.hidden,
                config.init_log_std,
                config.init,
                &device,
            );
            let value =
                MlpConfig::new(obs_dim, &config.hidden, 1).init_with(&device, config.init, 1.0);
            // burn initialises lazily: touch every parameter now, in a fixed order.
            flat_params(&policy);
            flat_params(&value);
            (policy, value)
        });
        Self {
            policy_std: values(policy.valid().log_std.val().exp()),
            policy_inf: policy.valid(),
            policy,
            value,
            value_opt: aeirl_nn::adam::adam(),
            bc_opt: None,
            obs_rms: RunningMeanStd::with_min_std(obs_dim, config.obs_min_std),
            reward_scale: config.normalize_rewards.then(|| RewardScale {
                returns: Vec::new(),
                rms: RunningMeanStd::new(1),
            }),
            cloned_log_std: None,
            rng: rand_pcg::Pcg64::seed_from_u64(seed ^ 0x5eed_ac70),
            config: config.clone(),
            obs_dim,
            act_dim,
            device,
        }
    }

    /// The inference device (no autodiff).
    pub fn inference_device(&self) -> Device {
        self.device.clone().without_autodiff()
    }

    /// Refreshes the acting copy after the policy changed (flooring the log-std first, if asked).
    pub fn sync(&mut self) {
        if let Some(floor) = self.log_std_floor() {
            let log_std = values(self.policy.log_std.val());
            if log_std.iter().zip(&floor).any(|(x, f)| x < f) {
                let mut flat = flat_params(&self.policy);
                let n = flat.len();
                flat[n - self.act_dim..]
                    .iter_mut()
                    .zip(&floor)
                    .for_each(|(x, f)| *x = x.max(*f));
                self.policy = aeirl_nn::params::set_flat_params(self.policy.clone(), &flat);
            }
        }
        self.policy_inf = self.policy.valid();
        self.policy_std = values(self.policy_inf.log_std.val().exp());
    }

    /// The floor of each log-std dimension: `min_log_std`, lowered to where cloning left it.
    pub fn log_std_floor(&self) -> Option<Vec<f32>> {
        let min = self.config.min_log_std?;
        Some(match &self.cloned_log_std {
            Some(cloned) => cloned.iter().map(|&c| c.min(min)).collect(),
            None => vec![min; self.act_dim],
        })
    }

    /// Normalised observations, row-major.
    pub fn normalized(&self, obs: &[f32]) -> Vec<f32> {
        let mut x = obs.to_vec();
        if self.config.normalize_observations {
            self.obs_rms.normalize(&mut x, self.config.obs_clip);
        }
        x
    }

    /// Actions for a batch of raw observations.
    pub fn act(&mut self, obs: &[f32], deterministic: bool, out: &mut [f32]) {
        let n = obs.len() / self.obs_dim;
        let x = matrix(
            self.normalized(obs),
            n,
            self.obs_dim,
            &self.inference_device(),
        );
        let mu = values(self.policy_inf.mean.forward(x));
        if deterministic {
            out.copy_from_slice(&mu);
            return;
        }
        let std = &self.policy_std;
        for (i, (o, m)) in out.iter_mut().zip(&mu).enumerate() {
            let z: f32 = StandardNormal.sample(&mut self.rng);
            *o = m + std[i % self.act_dim] * z;
        }
    }

    /// V of normalised observations, by the value network without autodiff.
    pub fn values_of(&self, obs_norm: Vec<f32>) -> Vec<f32> {
        let n = obs_norm.len() / self.obs_dim;
        if n == 0 {
            return Vec::new();
        }
        let x = matrix(obs_norm, n, self.obs_dim, &self.inference_device());
        values(self.value.valid().forward(x))
    }

    /// What fitting the value function reads and changes, moved out so that the fit can run on
    /// another thread while the policy step runs (the two touch disjoint state); hand it back with
    /// [`restore_value_fit`](Self::restore_value_fit).
    pub fn take_value_fit(&mut self) -> ValueFit {
        ValueFit {
            value: self.value.clone(),
            opt: std::mem::replace(&mut self.value_opt, aeirl_nn::adam::adam()),
            rng: self.rng.clone(),
            obs_rms: self.obs_rms.clone(),
            config: self.config.clone(),
            device: self.device.clone(),
            obs_dim: self.obs_dim,
        }
    }

    /// Takes back what [`take_value_fit`](Self::take_value_fit) moved out, as the fit left it.
    pub fn restore_value_fit(&mut self, fit: ValueFit) {
        self.value = fit.value;
        self.value_opt = fit.opt;
        self.rng = fit.rng;
        self.obs_rms = fit.obs_rms;
    }

    /// Writes the networks, the value optimiser, the normaliser and the generator into `dir`.
    pub fn save(&self, dir: &Path) -> Result<()> {
        aeirl_nn::record::save(&self.policy, &dir.join("policy.bpk"))?;
        aeirl_nn::record::save(&self.value, &dir.join("value.bpk"))?;
        aeirl_nn::record::save_optimizer(&self.value_opt, &dir.join("value_adam.bpk"))?;
        let state = SavedState {
            obs_rms: self.obs_rms.clone(),
            rng: self.rng.clone(),
            reward_scale: self.reward_scale.clone(),
            cloned_log_std: self.cloned_log_std.clone(),
            format: 1,
        };
        std::fs::write(
            dir.join("actor_critic.json"),
            serde_json::to_string(&state)?,
        )?;
        Ok(())
    }

    /// Writes the policy and its observation normaliser only (a snapshot to act with).
    pub fn save_policy(&self, dir: &Path) -> Result<()> {
        aeirl_nn::record::save(&self.policy, &dir.join("policy.bpk"))?;
        let state = PolicyState {
            obs_rms: self.obs_rms.clone(),
        };
        std::fs::write(dir.join("policy.json"), serde_json::to_string(&state)?)?;
        Ok(())
    }

    /// Restores what [`save_policy`](Self::save_policy) wrote, or the policy part of what
    /// [`save`](Self::save) wrote.
    pub fn load_policy(&mut self, dir: &Path) -> Result<()> {
        self.policy = aeirl_nn::record::load(self.policy.clone(), &dir.join("policy.bpk"))?;
        let file = ["policy.json", "actor_critic.json"]
            .map(|f| dir.join(f))
            .into_iter()
            .find(|f| f.is_file())
            .with_context(|| format!("{} has no policy.json", dir.display()))?;
        let text = std::fs::read_to_string(&file)
            .with_context(|| format!("cannot read {}", file.display()))?;
        let state: PolicyState = serde_json::from_str(&text)
            .with_context(|| format!("{} is malformed", file.display()))?;
        self.set_normalizer(state.obs_rms, &file)?;
        self.sync();
        Ok(())
    }

    fn set_normalizer(&mut self, obs_rms: RunningMeanStd, file: &Path) -> Result<()> {
        anyhow::ensure!(
            obs_rms.dim() == self.obs_dim,
            "{} normalises {} observation dimensions, the task has {}",
            file.display(),
            obs_rms.dim(),
            self.obs_dim
        );
        self.obs_rms = obs_rms;
        Ok(())
    }

    pub fn load(&mut self, dir: &Path) -> Result<()> {
        self.policy = aeirl_nn::record::load(self.policy.clone(), &dir.join("policy.bpk"))?;
        self.value = aeirl_nn::record::load(self.value.clone(), &dir.join("value.bpk"))?;
        // Load into the optimiser as configured (learning settings such as clipping are not saved).
        let configured = std::mem::replace(&mut self.value_opt, aeirl_nn::adam::adam());
        self.value_opt = aeirl_nn::record::load_optimizer(configured, &dir.join("value_adam.bpk"))?;
        let file = dir.join("actor_critic.json");
        let text = std::fs::read_to_string(&file)
            .with_context(|| format!("cannot read {}", file.display()))?;
        let state: SavedState = serde_json::from_str(&text)
            .with_context(|| format!("{} is malformed", file.display()))?;
        self.set_normalizer(state.obs_rms, &file)?;
        self.rng = state.rng;
        if self.reward_scale.is_some() {
            self.reward_scale = state.reward_scale.or(self.reward_scale.take());
        }
        self.cloned_log_std = state.cloned_log_std;
        if state.format == 0 && self.cloned_log_std.is_none() {
            // A checkpoint from before the floor knew about cloning: its log-std is where training
            // left it, so a floor must not raise it (a frozen log-std below `min_log_std` would jump).
            self.cloned_log_std = Some(values(self.policy.log_std.val()));
        }
        self.sync();
        Ok(())
    }

    /// GAE advantages (standardised if asked) and value targets for a rollout, with the values it
    /// used, all under the current normaliser (the rewards scaled first if `normalize_rewards`).
    pub fn advantages(
        &mut self,
        r: &aeirl_core::Rollout,
        gamma: f32,
        lambda: f32,
        bootstrap_timeouts: bool,
        standardize: bool,
    ) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
        let scaled;
        let r = match self.reward_scale.as_mut() {
            Some(scale) => {
                let mut copy = r.clone();
                copy.transitions.rewards = scale.scale(r, gamma);
                scaled = copy;
                &scaled
            }
            None => r,
        };
        let p = crate::gae::plan(r, bootstrap_timeouts);
        let values = self.values_of(self.normalized(&r.transitions.observations));
        let extra = self.values_of(self.normalized(&p.extra_observations));
        let (mut adv, returns) = crate::gae::gae(r, &values, &extra, &p, gamma, lambda);
        if standardize {
            crate::gae::standardize(&mut adv);
        }
        (adv, returns, values)
    }

    /// Log-probabilities of `actions` under the current policy (no autodiff).
    pub fn log_probs(&self, obs_norm: Tensor<2>, actions: Tensor<2>) -> Tensor<1> {
        self.policy_inf.log_prob(obs_norm, actions)
    }

    /// The policy's mode as plain arrays: the normaliser (`obs_mean`, `obs_scale`, float64: an
    /// observation becomes clip((x - mean) * scale, +-obs_clip), rounded to float32), each layer of
    /// the mean network (`mean.{i}.weight` (in, out), `mean.{i}.bias`, tanh between layers) and
    /// `log_std`.
    pub fn export_policy(&self) -> aeirl_core::export::ArrayExport {
        use aeirl_core::export::{ArrayExport, ExportData};
        let mut out = ArrayExport::default();
        let normalize = self.config.normalize_observations;
        let rms = &self.obs_rms;
        let (mean, scale): (Vec<f64>, Vec<f64>) = if normalize {
            (
                rms.mean.clone(),
                rms.var
                    .iter()
                    .map(|v| 1.0 / (v + 1e-8).sqrt().max(rms.min_std))
                    .collect(),
            )
        } else {
            (vec![0.0; self.obs_dim], vec![1.0; self.obs_dim])
        };
        out.push("obs_mean", vec![self.obs_dim], ExportData::F64(mean));
        out.push("obs_scale", vec![self.obs_dim], ExportData::F64(scale));
        let layers = &self.policy_inf.mean.layers;
        for (i, layer) in layers.iter().enumerate() {
            let w = layer.weight.val();
            let dims = w.dims().to_vec();
            out.push(
                format!("mean.{i}.weight"),
                dims.clone(),
                ExportData::F32(values(w)),
            );
            let bias = match &layer.bias {
                Some(b) => values(b.val()),
                None => vec![0.0; dims[1]],
            };
            out.push(
                format!("mean.{i}.bias"),
                vec![dims[1]],
                ExportData::F32(bias),
            );
        }
        out.push(
            "log_std",
            vec![self.act_dim],
            ExportData::F32(values(self.policy_inf.log_std.val())),
        );
        out.meta("format", "aeirl-gaussian-mlp/1");
        out.meta("activation", "tanh");
        out.meta("layers", layers.len());
        out.meta("obs_dim", self.obs_dim);
        out.meta("act_dim", self.act_dim);
        out.meta(
            "obs_clip",
            if normalize {
                self.config.obs_clip
            } else {
                f32::INFINITY
            },
        );
        out
    }

    pub fn weight_norms(&self) -> aeirl_core::Stats {
        aeirl_core::Stats::from([
            (
                "weights/policy".to_string(),
                aeirl_nn::params::norm(&flat_params(&self.policy)),
            ),
            (
                "weights/value".to_string(),
                aeirl_nn::params::norm(&flat_params(&self.value)),
            ),
        ])
    }
}

impl aeirl_core::Policy for ActorCritic {
    fn act(&mut self, observations: &[f32], deterministic: bool, actions: &mut [f32]) {
        ActorCritic::act(self, observations, deterministic, actions);
    }

    fn log_prob(&mut self, observations: &[f32], actions: &[f32]) -> Option<Vec<f32>> {
        let n = observations.len() / self.obs_dim;
        let inf = self.inference_device();
        let obs = matrix(self.normalized(observations), n, self.obs_dim, &inf);
        let act = matrix(actions.to_vec(), n, self.act_dim, &inf);
        Some(values(self.log_probs(obs, act)))
    }

    fn exploration_noise(&mut self) -> Option<aeirl_core::ExplorationNoise<'_>> {
        Some(aeirl_core::ExplorationNoise::Gaussian(
            self.policy_std.clone(),
        ))
    }
}

impl aeirl_core::InspectLearner for ActorCritic {
    fn weight_norms(&self) -> aeirl_core::Stats {
        ActorCritic::weight_norms(self)
    }

    fn export_policy(&self) -> aeirl_core::export::ArrayExport {
        ActorCritic::export_policy(self)
    }
}

impl aeirl_core::CloningTarget for ActorCritic {
    fn fit_normalizer(&mut self, observations: &[f32]) {
        if self.config.normalize_observations {
            self.obs_rms = RunningMeanStd::with_min_std(self.obs_dim, self.config.obs_min_std);
            self.obs_rms.update(observations);
        }
    }

    fn clone_step(
        &mut self,
        observations: &[f32],
        actions: &[f32],
        loss: CloningLoss,
        lr: f64,
    ) -> Result<f64> {
        let n = observations.len() / self.obs_dim;
        anyhow::ensure!(
            n > 0 && actions.len() == n * self.act_dim,
            "behaviour cloning needs matching observation and action rows"
        );
        let x = matrix(self.normalized(observations), n, self.obs_dim, &self.device);
        let a = matrix(actions.to_vec(), n, self.act_dim, &self.device);
        let objective = match loss {
            CloningLoss::Gaussian => self.policy.log_prob(x, a).mean().neg(),
            CloningLoss::Mse => (self.policy.mean.forward(x) - a).square().sum_dim(1).mean(),
            CloningLoss::SampleMse => {
                let noise: Vec<f32> = (0..n * self.act_dim)
                    .map(|_| StandardNormal.sample(&mut self.rng))
                    .collect();
                let noise = matrix(noise, n, self.act_dim, &self.device);
                let std: Tensor<2> = self.policy.log_std.val().exp().unsqueeze_dim(0);
                let sample = self.policy.mean.forward(x) + noise * std;
                (sample - a).square().mean()
            }
        };
        let value = objective.clone().into_scalar::<f32>() as f64;
        anyhow::ensure!(value.is_finite(), "the behaviour-cloning loss is {value}");
        let grads = GradientsParams::from_grads(objective.backward(), &self.policy);
        let opt = self.bc_opt.get_or_insert_with(aeirl_nn::adam::adam);
        self.policy = opt.step(lr, self.policy.clone(), grads);
        self.cloned_log_std = Some(values(self.policy.log_std.val()));
        self.sync();
        Ok(value)
    }
}

/// The fraction of the targets' variance that the predictions explain.
pub fn explained_variance(pred: &[f32], target: &[f32]) -> f64 {
    let n = target.len().max(1) as f64;
    let mean = target.iter().map(|&t| t as f64).sum::<f64>() / n;
    let var = target
        .iter()
        .map(|&t| (t as f64 - mean).powi(2))
        .sum::<f64>()
        / n;
    let resid: Vec<f64> = pred
        .iter()
        .zip(target)
        .map(|(&p, &t)| t as f64 - p as f64)
        .collect();
    let rmean = resid.iter().sum::<f64>() / n;
    let rvar = resid.iter().map(|r| (r - rmean).powi(2)).sum::<f64>() / n;
    if var == 0.0 { 0.0 } else { 1.0 - rvar / var }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rollout(scale: f32) -> aeirl_core::Rollout {
        let rows = 2000;
        let transitions = aeirl_core::Transitions {
            obs_dim: 1,
            act_dim: 1,
            observations: vec![0.0; rows],
            actions: vec![0.0; rows],
            next_observations: vec![0.0; rows],
            rewards: (0..rows)
                .map(|i| scale * (1.0 + (i as f32 * 0.37).sin()))
                .collect(),
            terminated: (0..rows).map(|i| i % 100 == 99).collect(),
            truncated: vec![false; rows],
            ..aeirl_core::Transitions::default()
        };
        aeirl_core::Rollout {
            num_envs: 1,
            steps: rows,
            transitions,
            env_rewards: vec![0.0; rows],
            episodes: Vec::new(),
        }
    }

    #[test]
    fn scaled_rewards_give_returns_of_unit_std_whatever_the_reward_scale() {
        let fresh = || RewardScale {
            returns: Vec::new(),
            rms: RunningMeanStd::new(1),
        };
        let (small, large) = (rollout(0.01), rollout(100.0));
        let a = fresh().scale(&small, 0.99);
        let b = fresh().scale(&large, 0.99);
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() < 1e-4 * x.abs().max(1.0), "{x} vs {y}");
        }
        // The discounted returns of the scaled rewards have a std of about 1.
        let mut ret = 0.0f64;
        let returns: Vec<f64> = a
            .iter()
            .enumerate()
            .map(|(i, &r)| {
                ret = ret * 0.99 + r as f64;
                let out = ret;
                if i % 100 == 99 {
                    ret = 0.0;
                }
                out
            })
            .collect();
        let (m, sd) = aeirl_core::dataset::mean_std(&returns);
        assert!((sd - 1.0).abs() < 0.05, "std {sd} (mean {m})");
    }
}
