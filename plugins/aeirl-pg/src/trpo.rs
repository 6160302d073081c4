//! TRPO (Schulman et al. 2015), the paper's policy optimiser, as in OpenAI baselines' `trpo_mpi`:
//! natural gradient by conjugate gradients on Fisher-vector products, a step scaled to the KL
//! bound, and a backtracking line search that checks the KL and the surrogate's improvement; the
//! value function is fitted separately with Adam.
//!
//! Fisher-vector products without double backward: for the Gaussian policy the Fisher is
//! F = E[J^T M J], with J the Jacobian of the mean output with respect to the mean network's
//! parameters and M = 1/sigma^2; the log-std block is 2 I. `J v` comes from the MLP's tangent pass,
//! `J^T (M J v)` from one ordinary backward pass of sum(stopgrad(M J v / N) * mu(theta)).

use crate::actor_critic::{ActorCritic, NetworkConfig, explained_variance};
use crate::cg::{conjugate_gradient, dot};
use aeirl_core::check;
use aeirl_core::{
    EnvSpec, Learner, OnPolicyOptimizer, OptimizerConfig, Policy, PolicyOptimizer, Rollout, Stats,
};
use aeirl_nn::gaussian::{log_prob, mean_kl};
use aeirl_nn::params::{flat_grads, flat_params, norm, set_flat_params};
use aeirl_nn::{Tensor, matrix, values, vector};
use anyhow::{Result, bail};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// TRPO's settings; the defaults are the paper's (the authors' code, after OpenAI baselines).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrpoConfig {
    /// Env steps per policy update.
    pub steps_per_update: usize,
    /// Discount.
    pub gamma: f32,
    /// GAE's lambda.
    pub lambda: f32,
    /// The KL bound of each step.
    pub max_kl: f64,
    pub cg_iters: usize,
    pub cg_damping: f64,
    /// Fisher-vector products use every k-th sample (baselines: 5).
    pub fvp_subsample: usize,
    /// Halvings tried by the line search.
    pub line_search_steps: usize,
    /// Standardise advantages per batch.
    pub normalize_advantages: bool,
    /// Entropy bonus of the surrogate (0 in the paper).
    pub entropy_coef: f64,
    /// Bootstrap the value at a time-limit truncation; `false` treats it as terminal (the authors' code).
    pub bootstrap_timeouts: bool,
    pub vf_epochs: usize,
    pub vf_lr: f64,
    pub vf_minibatch: usize,
    /// A diagnostic (the paper's Figure 11): when at least 2, each update also computes the policy
    /// gradient on this many disjoint minibatches of its batch (rows i, i + k, i + 2k, ...) and logs
    /// their variance, `grad/variance` (mean over parameters) and `grad/relative_variance` (summed
    /// over parameters, over the squared norm of the weights). Costs about one more backward pass;
    /// does not change training. 0 turns it off.
    pub gradient_variance_batches: usize,
    pub network: NetworkConfig,
}

impl Default for TrpoConfig {
    fn default() -> Self {
        Self {
            steps_per_update: 1024,
            gamma: 0.995,
            lambda: 0.97,
            max_kl: 0.01,
            cg_iters: 10,
            cg_damping: 0.1,
            fvp_subsample: 5,
            line_search_steps: 10,
            normalize_advantages: true,
            entropy_coef: 0.0,
            bootstrap_timeouts: true,
            vf_epochs: 5,
            vf_lr: 1e-3,
            vf_minibatch: 128,
            gradient_variance_batches: 0,
            network: NetworkConfig::default(),
        }
    }
}

#[typetag::serde(name = "trpo")]
impl OptimizerConfig for TrpoConfig {
    fn validate(&self) -> Result<()> {
        check::count("optimizer.steps_per_update", self.steps_per_update as u64)?;
        check::discount("optimizer.gamma", self.gamma)?;
        check::fraction("optimizer.lambda", self.lambda)?;
        check::positive("optimizer.max_kl", self.max_kl)?;
        check::count("optimizer.cg_iters", self.cg_iters as u64)?;
        check::non_negative("optimizer.cg_damping", self.cg_damping)?;
        check::count("optimizer.fvp_subsample", self.fvp_subsample as u64)?;
        check::count("optimizer.line_search_steps", self.line_search_steps as u64)?;
        check::finite("optimizer.entropy_coef", self.entropy_coef)?;
        check::count("optimizer.vf_epochs", self.vf_epochs as u64)?;
        check::learning_rate("optimizer.vf_lr", self.vf_lr)?;
        check::count("optimizer.vf_minibatch", self.vf_minibatch as u64)?;
        if self.gradient_variance_batches == 1 {
            check::fail(
                "optimizer.gradient_variance_batches",
                "must be 0 (off) or at least 2, not 1 (one minibatch has no variance)".into(),
            )?;
        }
        self.network.validate()
    }

    fn build(&self, spec: &EnvSpec, seed: u64) -> Result<Learner> {
        self.validate()?;
        let ac = ActorCritic::new(
            spec.observation_space.dim(),
            spec.action_space.dim(),
            &self.network,
            seed,
        );
        Ok(Learner::on_policy(Trpo {
            config: self.clone(),
            ac,
        }))
    }
}

aeirl_core::register_plugin!(
    dyn OptimizerConfig,
    TrpoConfig,
    "trust region policy optimisation (the paper's optimiser)"
);

pub struct Trpo {
    pub config: TrpoConfig,
    pub ac: ActorCritic,
}

/// The surrogate objective's pieces, on one batch.
struct Batch {
    obs: Tensor<2>,
    actions: Tensor<2>,
    adv: Tensor<1>,
    logp_old: Tensor<1>,
    mu_old: Tensor<2>,
    log_std_old: Tensor<1>,
}

impl Trpo {
    /// Surrogate (mean ratio * advantage, plus the entropy bonus) and mean KL from the old policy,
    /// for the policy `policy` (inference copy).
    fn surrogate_and_kl(&self, policy: &aeirl_nn::GaussianPolicy, b: &Batch) -> (f64, f64) {
        let mu = policy.mean.forward(b.obs.clone());
        let ls = policy.log_std.val();
        let logp = log_prob(mu.clone(), ls.clone(), b.actions.clone());
        let surr = ((logp - b.logp_old.clone()).exp() * b.adv.clone()).mean();
        let mut surr = surr.into_scalar::<f32>() as f64;
        if self.config.entropy_coef != 0.0 {
            surr += self.config.entropy_coef * policy.entropy().into_scalar::<f32>() as f64;
        }
        let kl =
            mean_kl(b.mu_old.clone(), b.log_std_old.clone(), mu, ls).into_scalar::<f32>() as f64;
        (surr, kl)
    }

    /// The gradient of the mean surrogate ratio * advantage over the rows `rows` of the batch.
    fn surrogate_gradient(
        &self,
        obs_norm: &[f32],
        r: &Rollout,
        adv: &[f32],
        logp_old: &[f32],
        rows: &[usize],
    ) -> Vec<f32> {
        let (obs_dim, act_dim) = (self.ac.obs_dim, self.ac.act_dim);
        let dev = &self.ac.device;
        let pick = |v: &[f32], d: usize| -> Vec<f32> {
            rows.iter()
                .flat_map(|&i| v[i * d..(i + 1) * d].iter().copied())
                .collect()
        };
        let obs = matrix(pick(obs_norm, obs_dim), rows.len(), obs_dim, dev);
        let actions = matrix(
            pick(&r.transitions.actions, act_dim),
            rows.len(),
            act_dim,
            dev,
        );
        let logp = self.ac.policy.log_prob(obs, actions);
        let ratio = (logp - vector(pick(logp_old, 1), dev)).exp();
        let surr = (ratio * vector(pick(adv, 1), dev)).mean();
        flat_grads(&self.ac.policy, &surr.backward())
    }

    /// Variance of the policy gradient over `k` disjoint minibatches (rows i mod k): the mean
    /// per-parameter variance, and the summed variance relative to the squared weight norm.
    fn gradient_variance(
        &self,
        obs_norm: &[f32],
        r: &Rollout,
        adv: &[f32],
        logp_old: &[f32],
        k: usize,
    ) -> (f64, f64) {
        let grads: Vec<Vec<f32>> = (0..k)
            .map(|j| {
                let rows: Vec<usize> = (j..r.len()).step_by(k).collect();
                self.surrogate_gradient(obs_norm, r, adv, logp_old, &rows)
            })
            .collect();
        let p = grads[0].len();
        let mut total = 0.0f64;
        for i in 0..p {
            let m = grads.iter().map(|g| g[i] as f64).sum::<f64>() / k as f64;
            total += grads.iter().map(|g| (g[i] as f64 - m).powi(2)).sum::<f64>() / (k - 1) as f64;
        }
        let w = norm(&flat_params(&self.ac.policy));
        (total / p as f64, total / (w * w).max(1e-12))
    }

    /// F v + damping v on the subsampled batch `obs_ad` (autodiff) / `obs_inf` (plain).
    pub fn fisher_vector_product(
        &self,
        obs_ad: &Tensor<2>,
        obs_inf: &Tensor<2>,
        v: &[f32],
    ) -> Vec<f32> {
        let ac = &self.ac;
        let n_params = v.len();
        let act_dim = ac.act_dim;
        let mean_params = n_params - act_dim;
        // The direction, laid out like the mean network.
        let mut mean_dir = v[..mean_params].to_vec();
        mean_dir.extend(std::iter::repeat_n(0.0, act_dim));
        let tangent = set_flat_params(ac.policy_inf.clone(), &mean_dir);
        let (_, jv) = ac
            .policy_inf
            .mean
            .forward_tangent(obs_inf.clone(), &tangent.mean);
        let n = obs_inf.dims()[0] as f32;
        let inv_var: Tensor<2> = ac
            .policy_inf
            .log_std
            .val()
            .mul_scalar(-2.0)
            .exp()
            .unsqueeze_dim(0);
        let c = (jv * inv_var).div_scalar(n);
        let mu = ac.policy.mean.forward(obs_ad.clone());
        let grads = (mu * Tensor::from_inner(c)).sum().backward();
        let mut fv = flat_grads(&ac.policy, &grads);
        for i in 0..act_dim {
            fv[mean_params + i] = 2.0 * v[mean_params + i];
        }
        for (f, x) in fv.iter_mut().zip(v) {
            *f += (self.config.cg_damping as f32) * x;
        }
        fv
    }
    /// The natural-gradient step of the policy on the batch `r` (observations normalised in
    /// `obs_norm`, advantages `adv`), with its statistics.
    fn policy_step(&mut self, r: &Rollout, obs_norm: &[f32], adv: &[f32]) -> Result<Stats> {
        let cfg = self.config.clone();
        let rows = r.len();
        let (obs_dim, act_dim) = (self.ac.obs_dim, self.ac.act_dim);
        let inf = self.ac.inference_device();
        let dev = self.ac.device.clone();

        // The old policy's outputs, constants of the step.
        let obs_inf = matrix(obs_norm.to_vec(), rows, obs_dim, &inf);
        let actions_inf = matrix(r.transitions.actions.clone(), rows, act_dim, &inf);
        let mu_old = self.ac.policy_inf.mean.forward(obs_inf.clone());
        let log_std_old = self.ac.policy_inf.log_std.val();
        let logp_old = log_prob(mu_old.clone(), log_std_old.clone(), actions_inf.clone());
        let batch = Batch {
            obs: obs_inf.clone(),
            actions: actions_inf,
            adv: vector(adv.to_vec(), &inf),
            logp_old: logp_old.clone(),
            mu_old: mu_old.clone(),
            log_std_old: log_std_old.clone(),
        };
        let (surr_before, _) = self.surrogate_and_kl(&self.ac.policy_inf, &batch);

        // The policy gradient.
        let obs_ad = matrix(obs_norm.to_vec(), rows, obs_dim, &dev);
        let actions_ad = matrix(r.transitions.actions.clone(), rows, act_dim, &dev);
        let logp = self.ac.policy.log_prob(obs_ad, actions_ad);
        let ratio = (logp - Tensor::from_inner(logp_old.clone())).exp();
        let mut surr = (ratio * vector(adv.to_vec(), &dev)).mean();
        if cfg.entropy_coef != 0.0 {
            surr = surr + self.ac.policy.entropy().mul_scalar(cfg.entropy_coef as f32);
        }
        let mut g = flat_grads(&self.ac.policy, &surr.backward());
        if !cfg.network.train_log_std {
            // The log-std is the last act_dim entries. With its gradient zero, the Fisher (block
            // diagonal between the mean and the log-std) keeps CG's direction, and so the step, at
            // exactly zero there.
            let mean_params = g.len() - act_dim;
            g[mean_params..].iter_mut().for_each(|x| *x = 0.0);
        }
        if g.iter().any(|x| !x.is_finite()) {
            bail!("trpo: the policy gradient is not finite");
        }
        let mut stats = Stats::new();
        let k = cfg.gradient_variance_batches;
        if k >= 2 && rows >= 2 * k {
            let logp_old = values(logp_old.clone());
            let (var, relative) = self.gradient_variance(obs_norm, r, adv, &logp_old, k);
            stats.insert("grad/variance".into(), var);
            stats.insert("grad/relative_variance".into(), relative);
        }
        let theta = flat_params(&self.ac.policy);
        let mut step_size = 0.0;
        let mut kl_after = 0.0;
        if g.iter().any(|&x| x != 0.0) {
            // Natural gradient direction by CG on the subsampled Fisher.
            let k = cfg.fvp_subsample.max(1);
            let sub: Vec<usize> = (0..rows).step_by(k).collect();
            let mut sub_obs = Vec::with_capacity(sub.len() * obs_dim);
            for &i in &sub {
                sub_obs.extend_from_slice(&obs_norm[i * obs_dim..(i + 1) * obs_dim]);
            }
            let sub_ad = matrix(sub_obs.clone(), sub.len(), obs_dim, &dev);
            let sub_inf = matrix(sub_obs, sub.len(), obs_dim, &inf);
            let fvp = |v: &[f32]| self.fisher_vector_product(&sub_ad, &sub_inf, v);
            let stepdir = conjugate_gradient(fvp, &g, cfg.cg_iters, 1e-10);
            let shs = 0.5
                * dot(
                    &stepdir,
                    &self.fisher_vector_product(&sub_ad, &sub_inf, &stepdir),
                );
            if !(shs.is_finite() && shs > 0.0) {
                bail!("trpo: the Fisher quadratic form is {shs}");
            }
            let lm = (shs / cfg.max_kl).sqrt();
            let fullstep: Vec<f32> = stepdir.iter().map(|&s| (s as f64 / lm) as f32).collect();
            let expected = dot(&g, &fullstep);
            // Backtracking line search.
            let mut frac = 1.0f64;
            let mut accepted = None;
            for _ in 0..cfg.line_search_steps.max(1) {
                let candidate: Vec<f32> = theta
                    .iter()
                    .zip(&fullstep)
                    .map(|(&t, &s)| t + (frac as f32) * s)
                    .collect();
                let policy = set_flat_params(self.ac.policy_inf.clone(), &candidate);
                let (surr, kl) = self.surrogate_and_kl(&policy, &batch);
                let improve = surr - surr_before;
                if surr.is_finite() && kl.is_finite() && kl <= 1.5 * cfg.max_kl && improve > 0.0 {
                    accepted = Some((candidate, kl, improve));
                    break;
                }
                frac *= 0.5;
            }
            stats.insert("trpo/expected_improve".into(), expected);
            match accepted {
                Some((candidate, kl, improve)) => {
                    self.ac.policy = set_flat_params(self.ac.policy.clone(), &candidate);
                    step_size = frac;
                    kl_after = kl;
                    stats.insert("trpo/improve".into(), improve);
                }
                None => {
                    stats.insert("trpo/improve".into(), 0.0);
                }
            }
        }
        self.ac.sync();
        stats.insert("trpo/step_fraction".into(), step_size);
        stats.insert("losses/approx_kl".into(), kl_after);
        stats.insert("losses/surrogate".into(), surr_before);
        stats.insert("trpo/grad_norm".into(), norm(&g));
        stats.insert(
            "policy/log_std_mean".into(),
            values(self.ac.policy_inf.log_std.val())
                .iter()
                .map(|&x| x as f64)
                .sum::<f64>()
                / act_dim as f64,
        );
        stats.insert(
            "policy/entropy".into(),
            self.ac.policy_inf.entropy().into_scalar::<f32>() as f64,
        );

        Ok(stats)
    }
}

impl PolicyOptimizer for Trpo {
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
        self.ac.save(dir)
    }

    fn save_policy(&self, dir: &Path) -> Result<()> {
        self.ac.save_policy(dir)
    }

    fn load_policy(&mut self, dir: &Path) -> Result<()> {
        self.ac.load_policy(dir)
    }

    fn load(&mut self, dir: &Path) -> Result<()> {
        self.ac.load(dir)
    }

    fn inspect(&self) -> Option<&dyn aeirl_core::InspectLearner> {
        Some(&self.ac)
    }
}

impl OnPolicyOptimizer for Trpo {
    fn steps_per_update(&self) -> usize {
        self.config.steps_per_update
    }

    fn update(&mut self, r: &Rollout) -> Result<Stats> {
        r.check_scored()?;
        let cfg = self.config.clone();
        let (adv, returns, values_before) = self.ac.advantages(
            r,
            cfg.gamma,
            cfg.lambda,
            cfg.bootstrap_timeouts,
            cfg.normalize_advantages,
        );
        if cfg.network.normalize_observations {
            self.ac.obs_rms.update(&r.transitions.observations);
        }
        let obs_norm = self.ac.normalized(&r.transitions.observations);
        // The value function, fitted on the lambda-returns on a second thread while the policy
        // step runs: the two share no state, so the result is the same as one after the other.
        let mut fit = self.ac.take_value_fit();
        let (step, vf_loss) = std::thread::scope(|s| {
            let fitting = s.spawn(|| {
                fit.run(
                    &r.transitions.observations,
                    &returns,
                    cfg.vf_epochs,
                    cfg.vf_minibatch,
                    cfg.vf_lr,
                )
            });
            let step = self.policy_step(r, &obs_norm, &adv);
            (step, fitting.join())
        });
        self.ac.restore_value_fit(fit);
        let vf_loss = vf_loss.unwrap_or_else(|panic| std::panic::resume_unwind(panic));
        let mut stats = step?;
        stats.insert("losses/value_loss".into(), vf_loss);
        stats.insert(
            "losses/explained_variance".into(),
            explained_variance(&values_before, &returns),
        );
        Ok(stats)
    }
}
