//! The SAC learner: one gradient step per replay minibatch, in Stable-Baselines3's order:
//! the temperature (from the current actor's log pi), the twin critics towards
//! r + gamma (1 - terminated) (min target Q(s', a') - alpha log pi(a'|s')), the actor on
//! alpha log pi(a|s) - min Q(s, a) with the critics just updated, then the Polyak step of the targets.
//!
//! Actions are the environment's: the actor's squashed sample in (-1, 1) is mapped affinely onto
//! the action box, and replay actions are mapped back before the critics see them.

use crate::config::{EntropyCoef, SacConfig};
use crate::networks::{Actor, Critics};
use crate::squashed;
use aeirl_core::{EnvSpec, Policy, PolicyOptimizer, Schedule, Stats, Transitions};
use aeirl_nn::adam::adam;
use aeirl_nn::burn;
use aeirl_nn::burn::module::{Module, Param};
use aeirl_nn::burn::optim::{GradientsParams, ModuleOptimizer};
use aeirl_nn::params::{flat_params, norm, set_flat_params};
use aeirl_nn::{Device, Tensor, matrix, tanh, values, vector};
use anyhow::{Context, Result, ensure};
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The entropy temperature as a trainable parameter: log(alpha), one entry.
#[derive(Module, Debug)]
pub struct Temperature {
    pub log_alpha: Param<Tensor<1>>,
}

/// What `save` writes beside the networks and optimisers.
#[derive(Serialize, Deserialize)]
struct SavedState {
    act_rng: rand_pcg::Pcg64,
    update_rng: rand_pcg::Pcg64,
    updates: u64,
}

pub struct Sac {
    pub config: SacConfig,
    /// The autodiff device the networks train on.
    device: Device,
    pub actor: Actor,
    /// The actor without autodiff, for acting and for the targets' next actions.
    actor_inf: Actor,
    pub critics: Critics,
    /// The Polyak-averaged critics (inference device) and their parameters, flat.
    target: Critics,
    target_flat: Vec<f32>,
    pub temperature: Temperature,
    actor_opt: ModuleOptimizer,
    critic_opt: ModuleOptimizer,
    alpha_opt: ModuleOptimizer,
    /// Exploration noise while acting, and the updates' draws: apart, so that evaluating or
    /// collecting a dataset does not change what training draws.
    act_rng: rand_pcg::Pcg64,
    update_rng: rand_pcg::Pcg64,
    /// Gradient steps taken.
    pub updates: u64,
    target_entropy: f32,
    /// The action box: a = centre + half x squashed.
    centre: Vec<f32>,
    half: Vec<f32>,
    obs_dim: usize,
    act_dim: usize,
}

impl Sac {
    pub fn new(config: SacConfig, spec: &EnvSpec, seed: u64) -> Result<Self> {
        let (obs_dim, act_dim) = (spec.observation_space.dim(), spec.action_space.dim());
        let space = &spec.action_space;
        ensure!(
            space.low.iter().chain(&space.high).all(|x| x.is_finite())
                && space.low.iter().zip(&space.high).all(|(l, h)| l < h),
            "SAC squashes its actions into a bounded box; this task's action space is not one"
        );
        let centre = space
            .low
            .iter()
            .zip(&space.high)
            .map(|(l, h)| ((l + h) / 2.0) as f32)
            .collect();
        let half = space
            .low
            .iter()
            .zip(&space.high)
            .map(|(l, h)| ((h - l) / 2.0) as f32)
            .collect();
        let device = config.backend.device().autodiff();
        let (actor, critics) = aeirl_nn::seeded(&device, seed, || {
            let actor = Actor::new(obs_dim, act_dim, &config.hidden, &device);
            let critics = Critics::new(obs_dim, act_dim, &config.hidden, &device);
            // burn initialises lazily: touch every parameter now, in a fixed order.
            flat_params(&actor);
            flat_params(&critics);
            (actor, critics)
        });
        let initial_alpha = match config.ent_coef {
            EntropyCoef::Auto { initial } => initial,
            EntropyCoef::Fixed { value } => value,
        };
        let temperature = Temperature {
            log_alpha: Param::from_tensor(vector(vec![initial_alpha.ln()], &device)),
        };
        let target = critics.valid();
        Ok(Self {
            target_flat: flat_params(&target),
            target,
            actor_inf: actor.valid(),
            actor,
            critics,
            temperature,
            actor_opt: adam(),
            critic_opt: adam(),
            alpha_opt: adam(),
            act_rng: rand_pcg::Pcg64::seed_from_u64(seed ^ 0xac70),
            update_rng: rand_pcg::Pcg64::seed_from_u64(seed ^ 0x5ac_0bda),
            updates: 0,
            target_entropy: config.target_entropy.unwrap_or(-(act_dim as f32)),
            centre,
            half,
            obs_dim,
            act_dim,
            device,
            config,
        })
    }

    fn log_std_range(&self) -> (f32, f32) {
        (self.config.log_std_min, self.config.log_std_max)
    }

    /// alpha as it stands (not tracked by autodiff).
    pub fn alpha(&self) -> f32 {
        match self.config.ent_coef {
            EntropyCoef::Auto { .. } => values(self.temperature.log_alpha.val().inner())[0].exp(),
            EntropyCoef::Fixed { value } => value,
        }
    }

    /// The inference actor's (mu, log_std) at `observations` (n, obs_dim), for acting and densities.
    fn inference_heads(&self, observations: &[f32]) -> (Tensor<2>, Tensor<2>) {
        let n = observations.len() / self.obs_dim;
        let inf = self.device.clone().without_autodiff();
        let x = matrix(observations.to_vec(), n, self.obs_dim, &inf);
        self.actor_inf.heads(x, self.log_std_range())
    }

    /// The environment action of the pre-squash value `u` of element `i` of a row-major batch:
    /// tanh(u) in (-1, 1), mapped onto the action box (the inverse of [`to_unit`](Self::to_unit)).
    fn squash_to_box(&self, i: usize, u: f32) -> f32 {
        let d = i % self.act_dim;
        self.centre[d] + self.half[d] * u.tanh()
    }

    /// Environment actions mapped into the squashed box (-1, 1).
    fn to_unit(&self, actions: &[f32]) -> Vec<f32> {
        actions
            .iter()
            .enumerate()
            .map(|(i, &a)| {
                let d = i % self.act_dim;
                (a - self.centre[d]) / self.half[d]
            })
            .collect()
    }

    fn normal(&mut self, n: usize) -> Vec<f32> {
        (0..n)
            .map(|_| StandardNormal.sample(&mut self.update_rng))
            .collect()
    }

    /// The critics' regression targets reward_scale r + gamma (1 - terminated) (min target Q(s', a') -
    /// alpha log pi(a'|s')), a' drawn by the current actor with the draws `eps` (n, act_dim).
    ///
    /// In DAC's absorbing state (rows flagged by `aeirl_core::absorbing::flag`) there is no choice:
    /// its transition's action is the zero action, so a' is that action and there is no entropy
    /// term. Otherwise the absorbing state would pay alpha x the entropy of whatever the actor does
    /// there at every step forever, and ending an episode could pay more than living.
    pub fn targets(&self, batch: &Transitions, eps: Vec<f32>, alpha: f32) -> Vec<f32> {
        let (n, ad) = (batch.len(), self.act_dim);
        let inf = self.device.clone().without_autodiff();
        let next = matrix(batch.next_observations.clone(), n, self.obs_dim, &inf);
        let (mu, log_std) = self.actor_inf.heads(next.clone(), self.log_std_range());
        let (mut a, mut log_prob) = squashed::sample(mu, log_std, matrix(eps, n, ad, &inf));
        let into_absorbing: Vec<usize> = (0..n)
            .filter(|&i| {
                batch.has_absorbing() && aeirl_core::absorbing::is_state(batch.next_observation(i))
            })
            .collect();
        if !into_absorbing.is_empty() {
            let zero_action = self.to_unit(&vec![0.0; ad]);
            let (mut av, mut lp) = (values(a), values(log_prob));
            for &i in &into_absorbing {
                av[i * ad..(i + 1) * ad].copy_from_slice(&zero_action);
                lp[i] = 0.0;
            }
            (a, log_prob) = (matrix(av, n, ad, &inf), vector(lp, &inf));
        }
        let soft = values(self.target.min_q(next, a) - log_prob.mul_scalar(alpha));
        (0..n)
            .map(|i| {
                let bootstrap = if batch.terminated[i] { 0.0 } else { soft[i] };
                self.config.reward_scale * batch.rewards[i] + self.config.gamma * bootstrap
            })
            .collect()
    }

    /// The critics' loss 0.5 (MSE(Q1, y) + MSE(Q2, y)) on `critics` (any device).
    pub fn critic_loss(
        critics: &Critics,
        obs: Tensor<2>,
        actions: Tensor<2>,
        targets: Tensor<1>,
    ) -> Tensor<1> {
        let (q1, q2) = critics.forward(obs, actions);
        ((q1 - targets.clone()).square().mean() + (q2 - targets).square().mean()).mul_scalar(0.5)
    }

    /// The actor's loss mean(alpha log pi(a|s) - min Q(s, a)), a = the actor's reparameterised
    /// sample with the draws `eps`; also log pi(a|s) per row.
    pub fn actor_loss(
        &self,
        actor: &Actor,
        critics: &Critics,
        obs: Tensor<2>,
        eps: Tensor<2>,
        alpha: f32,
    ) -> (Tensor<1>, Tensor<1>) {
        let (mu, log_std) = actor.heads(obs.clone(), self.log_std_range());
        let (a, log_prob) = squashed::sample(mu, log_std, eps);
        let loss = (log_prob.clone().mul_scalar(alpha) - critics.min_q(obs, a)).mean();
        (loss, log_prob)
    }

    fn gradient_step(&mut self, batch: &Transitions) -> Result<Stats> {
        ensure!(
            batch.rewards.len() == batch.len(),
            "SAC's minibatch is unscored ({} rewards for {} rows)",
            batch.rewards.len(),
            batch.len()
        );
        let (n, od, ad) = (batch.len(), self.obs_dim, self.act_dim);
        let dev = self.device.clone();
        let lr = self.config.learning_rate;
        let eps = self.normal(n * ad);
        let eps_next = self.normal(n * ad);
        let obs = matrix(batch.observations.clone(), n, od, &dev);

        // The actor's sample on this batch: its log pi drives the temperature, and, once the
        // critics have stepped, the actor's own loss.
        let (mu, log_std) = self.actor.heads(obs.clone(), self.log_std_range());
        let (a_pi, log_prob) = squashed::sample(mu, log_std, matrix(eps, n, ad, &dev));
        let alpha = self.alpha();
        // Rows in the absorbing state have no choice of action (see `targets`): neither the
        // temperature nor the actor learns from them.
        let chooses: Vec<f32> = (0..n)
            .map(|i| f32::from(!batch.absorbing.get(i).copied().unwrap_or(false)))
            .collect();
        let choosing = chooses.iter().sum::<f32>();
        let any_choice = choosing > 0.0;
        let choosing = choosing.max(1.0);
        let log_prob_values = values(log_prob.clone().inner());
        let mean_log_prob = log_prob_values
            .iter()
            .zip(&chooses)
            .map(|(&x, &w)| (x * w) as f64)
            .sum::<f64>()
            / choosing as f64;
        let mut stats = Stats::new();
        if let (EntropyCoef::Auto { .. }, true) = (&self.config.ent_coef, any_choice) {
            let gap = (mean_log_prob + self.target_entropy as f64) as f32;
            let loss = self.temperature.log_alpha.val().mul_scalar(-gap).sum();
            stats.insert(
                "losses/ent_coef_loss".into(),
                values(loss.clone().inner())[0] as f64,
            );
            let grads = GradientsParams::from_grads(loss.backward(), &self.temperature);
            self.temperature = self.alpha_opt.step(lr, self.temperature.clone(), grads);
        }

        let targets = self.targets(batch, eps_next, alpha);
        let actions = matrix(self.to_unit(&batch.actions), n, ad, &dev);
        let critic_loss =
            Self::critic_loss(&self.critics, obs.clone(), actions, vector(targets, &dev));
        stats.insert(
            "losses/critic_loss".into(),
            values(critic_loss.clone().inner())[0] as f64,
        );
        let grads = GradientsParams::from_grads(critic_loss.backward(), &self.critics);
        self.critics = self.critic_opt.step(lr, self.critics.clone(), grads);

        // The actor against the updated critics, whose weights take no gradient here.
        let frozen = self.critics.clone().no_grad();
        let per_row = log_prob.mul_scalar(alpha) - frozen.min_q(obs, a_pi);
        let mut actor_loss = if choosing == n as f32 {
            per_row.mean()
        } else {
            (per_row * vector(chooses, &dev)).sum().div_scalar(choosing)
        };
        let bc_weight = self.bc_weight();
        if bc_weight > 0.0 {
            let bc = self.bc_loss(batch)?;
            stats.insert(
                "losses/bc_loss".into(),
                values(bc.clone().inner())[0] as f64,
            );
            stats.insert("train/bc_weight".into(), bc_weight as f64);
            actor_loss = actor_loss + bc.mul_scalar(bc_weight);
        }
        stats.insert(
            "losses/actor_loss".into(),
            values(actor_loss.clone().inner())[0] as f64,
        );
        let grads = GradientsParams::from_grads(actor_loss.backward(), &self.actor);
        self.actor = self.actor_opt.step(lr, self.actor.clone(), grads);
        self.actor_inf = self.actor.valid();

        self.updates += 1;
        if self
            .updates
            .is_multiple_of(self.config.target_update_interval as u64)
        {
            self.polyak();
        }
        stats.insert("train/ent_coef".into(), alpha as f64);
        stats.insert("train/entropy".into(), -mean_log_prob);
        Ok(stats)
    }

    /// `bc_weight` at this update: falling linearly to 0 over `bc_decay_steps` gradient steps.
    fn bc_weight(&self) -> f32 {
        let w = self.config.bc_weight;
        match self.config.bc_decay_steps {
            0 => w,
            d => w * (1.0 - self.updates as f32 / d as f32).max(0.0),
        }
    }

    /// The behaviour-cloning term on the minibatch's demonstration rows: mean over rows and
    /// dimensions of (tanh(mu(s)) - a_expert)^2, in the squashed box; differentiable in the actor.
    pub fn bc_loss(&self, batch: &Transitions) -> Result<Tensor<1>> {
        let rows: Vec<usize> = (0..batch.len())
            .filter(|&i| batch.demonstrations.get(i).copied().unwrap_or(false))
            .collect();
        ensure!(
            !rows.is_empty(),
            "optimizer.bc_weight clones the demonstrations in SAC's minibatches, but this minibatch holds none: set imitation.expert_in_batch (e.g. 0.25)"
        );
        let (k, od, ad) = (rows.len(), self.obs_dim, self.act_dim);
        let obs: Vec<f32> = rows
            .iter()
            .flat_map(|&i| batch.observation(i).to_vec())
            .collect();
        let actions: Vec<f32> = rows
            .iter()
            .flat_map(|&i| batch.action(i).to_vec())
            .collect();
        let target =
            matrix(self.to_unit(&actions), k, ad, &self.device).clamp(-1.0 + 1e-6, 1.0 - 1e-6);
        let (mu, _) = self
            .actor
            .heads(matrix(obs, k, od, &self.device), self.log_std_range());
        Ok((tanh(mu) - target).square().mean())
    }

    /// target <- tau x online + (1 - tau) x target.
    fn polyak(&mut self) {
        let tau = self.config.tau;
        let online = flat_params(&self.critics);
        self.target_flat
            .iter_mut()
            .zip(&online)
            .for_each(|(t, o)| *t = tau * o + (1.0 - tau) * *t);
        self.target = set_flat_params(self.target.clone(), &self.target_flat);
    }

    fn load_state(&mut self, dir: &Path, with_training: bool) -> Result<()> {
        self.actor = aeirl_nn::record::load(self.actor.clone(), &dir.join("sac_actor.bpk"))?;
        self.actor_inf = self.actor.valid();
        if !with_training {
            return Ok(());
        }
        self.critics = aeirl_nn::record::load(self.critics.clone(), &dir.join("sac_critics.bpk"))?;
        self.target = aeirl_nn::record::load(self.target.clone(), &dir.join("sac_target.bpk"))?;
        self.target_flat = flat_params(&self.target);
        self.temperature =
            aeirl_nn::record::load(self.temperature.clone(), &dir.join("sac_temperature.bpk"))?;
        for (opt, file) in [
            (&mut self.actor_opt, "sac_actor_adam.bpk"),
            (&mut self.critic_opt, "sac_critics_adam.bpk"),
            (&mut self.alpha_opt, "sac_temperature_adam.bpk"),
        ] {
            let fresh = std::mem::replace(opt, adam());
            *opt = aeirl_nn::record::load_optimizer(fresh, &dir.join(file))?;
        }
        let file = dir.join("sac.json");
        let text = std::fs::read_to_string(&file)
            .with_context(|| format!("cannot read {}", file.display()))?;
        let state: SavedState = serde_json::from_str(&text)
            .with_context(|| format!("{} is malformed", file.display()))?;
        self.act_rng = state.act_rng;
        self.update_rng = state.update_rng;
        self.updates = state.updates;
        Ok(())
    }
}

impl Policy for Sac {
    fn act(&mut self, observations: &[f32], deterministic: bool, actions: &mut [f32]) {
        let (mu, log_std) = self.inference_heads(observations);
        let (mu, log_std) = (values(mu), values(log_std));
        for (i, out) in actions.iter_mut().enumerate() {
            let u = if deterministic {
                mu[i]
            } else {
                let z: f32 = StandardNormal.sample(&mut self.act_rng);
                mu[i] + log_std[i].exp() * z
            };
            *out = self.squash_to_box(i, u);
        }
    }

    /// a = tanh(atanh(a_mode) + sigma(s) z) in the unit box, scaled back to the action bounds: the
    /// given action as the pre-squash mean, this actor's state-dependent sigma(s) as the noise.
    fn explore_around(
        &mut self,
        observations: &[f32],
        actions: &mut [f32],
        rng: &mut dyn rand::RngCore,
    ) -> Option<f64> {
        let (_, log_std) = self.inference_heads(observations);
        let log_std = values(log_std);
        let unit = self.to_unit(actions);
        let mut sum = 0.0f64;
        for (i, out) in actions.iter_mut().enumerate() {
            let a = unit[i].clamp(-1.0 + 1e-6, 1.0 - 1e-6);
            let sigma = log_std[i].exp();
            sum += sigma as f64;
            let z: f32 = StandardNormal.sample(rng);
            *out = self.squash_to_box(i, a.atanh() + sigma * z);
        }
        Some(sum / actions.len().max(1) as f64)
    }

    fn log_prob(&mut self, observations: &[f32], actions: &[f32]) -> Option<Vec<f32>> {
        let n = observations.len() / self.obs_dim;
        let inf = self.device.clone().without_autodiff();
        let (mu, log_std) = self.inference_heads(observations);
        let unit = matrix(self.to_unit(actions), n, self.act_dim, &inf);
        // The density of the environment's action: the box's scaling is a constant Jacobian.
        let log_scale: f32 = self.half.iter().map(|h| h.ln()).sum();
        Some(
            values(squashed::log_prob(mu, log_std, unit))
                .into_iter()
                .map(|l| l - log_scale)
                .collect(),
        )
    }
}

impl PolicyOptimizer for Sac {
    fn schedule(&self) -> Schedule {
        Schedule::OffPolicy(self.config.schedule())
    }

    /// The squashed Gaussian's mode as plain arrays, in the layout of the Gaussian policies' export
    /// (format `aeirl-squashed-mlp/1`): an identity normaliser (`obs_mean` 0, `obs_scale` 1; SAC
    /// normalises nothing), the mean network `mean.{i}.weight` (in, out) and `mean.{i}.bias` with
    /// ReLU between layers (the actor's layers, its last one cut to the mean's columns), and the
    /// log-std head's columns of that last layer (`log_std.weight`, `log_std.bias`, before the
    /// clamp to `log_std_min`/`log_std_max`). The action is low + (high - low) (tanh(mean) + 1) / 2.
    fn export_policy(&self) -> Option<aeirl_core::export::PolicyExport> {
        use aeirl_core::export::{ExportData, PolicyExport};
        let mut out = PolicyExport::default();
        let (o, a) = (self.obs_dim, self.act_dim);
        out.push("obs_mean", vec![o], ExportData::F64(vec![0.0; o]));
        out.push("obs_scale", vec![o], ExportData::F64(vec![1.0; o]));
        let layers = &self.actor_inf.net.layers;
        for (i, layer) in layers.iter().enumerate() {
            let w = layer.weight.val();
            let (rows, cols) = (w.dims()[0], w.dims()[1]);
            let w = values(w);
            let b = match &layer.bias {
                Some(b) => values(b.val()),
                None => vec![0.0; cols],
            };
            if i + 1 < layers.len() {
                out.push(
                    format!("mean.{i}.weight"),
                    vec![rows, cols],
                    ExportData::F32(w),
                );
                out.push(format!("mean.{i}.bias"), vec![cols], ExportData::F32(b));
                continue;
            }
            // The last layer's columns: the mean's first, then the log-std's.
            let part = |from: usize| -> Vec<f32> {
                (0..rows)
                    .flat_map(|r| w[r * cols + from..r * cols + from + a].to_vec())
                    .collect()
            };
            out.push(
                format!("mean.{i}.weight"),
                vec![rows, a],
                ExportData::F32(part(0)),
            );
            out.push(
                format!("mean.{i}.bias"),
                vec![a],
                ExportData::F32(b[..a].to_vec()),
            );
            out.push("log_std.weight", vec![rows, a], ExportData::F32(part(a)));
            out.push("log_std.bias", vec![a], ExportData::F32(b[a..].to_vec()));
        }
        out.meta("format", "aeirl-squashed-mlp/1");
        out.meta("activation", "relu");
        out.meta("squash", "tanh");
        out.meta("layers", layers.len());
        out.meta("obs_dim", o);
        out.meta("act_dim", a);
        out.meta("obs_clip", f32::INFINITY);
        out.meta("log_std_min", self.config.log_std_min);
        out.meta("log_std_max", self.config.log_std_max);
        Some(out)
    }

    fn discount(&self) -> Option<f32> {
        Some(self.config.gamma)
    }

    fn policy(&mut self) -> &mut dyn Policy {
        self
    }

    fn update_batch(&mut self, batch: &Transitions) -> Result<Stats> {
        self.gradient_step(batch)
    }

    fn save(&self, dir: &Path) -> Result<()> {
        aeirl_nn::record::save(&self.actor, &dir.join("sac_actor.bpk"))?;
        aeirl_nn::record::save(&self.critics, &dir.join("sac_critics.bpk"))?;
        aeirl_nn::record::save(&self.target, &dir.join("sac_target.bpk"))?;
        aeirl_nn::record::save(&self.temperature, &dir.join("sac_temperature.bpk"))?;
        for (opt, file) in [
            (&self.actor_opt, "sac_actor_adam.bpk"),
            (&self.critic_opt, "sac_critics_adam.bpk"),
            (&self.alpha_opt, "sac_temperature_adam.bpk"),
        ] {
            aeirl_nn::record::save_optimizer(opt, &dir.join(file))?;
        }
        let state = SavedState {
            act_rng: self.act_rng.clone(),
            update_rng: self.update_rng.clone(),
            updates: self.updates,
        };
        std::fs::write(dir.join("sac.json"), serde_json::to_string(&state)?)?;
        Ok(())
    }

    fn load(&mut self, dir: &Path) -> Result<()> {
        self.load_state(dir, true)
    }

    fn save_policy(&self, dir: &Path) -> Result<()> {
        aeirl_nn::record::save(&self.actor, &dir.join("sac_actor.bpk"))
    }

    fn load_policy(&mut self, dir: &Path) -> Result<()> {
        self.load_state(dir, false)
    }

    fn weight_norms(&self) -> Stats {
        let mut s = Stats::new();
        s.insert("weights/policy".into(), norm(&flat_params(&self.actor)));
        s.insert("weights/critics".into(), norm(&flat_params(&self.critics)));
        s
    }
}
