//! The SAC learner: one gradient step per replay minibatch, in Stable-Baselines3's order:
//! the temperature (from the current actor's log pi), the twin critics towards
//! r + gamma (1 - terminated) (min target Q(s', a') - alpha log pi(a'|s')), the actor on
//! alpha log pi(a|s) - min Q(s, a) with the critics just updated, then the Polyak step of the targets.
//!
//! Actions are the environment's: the actor's squashed sample in (-1, 1) is mapped affinely onto
//! the action box, and replay actions are mapped back before the critics see them.
//!
//! The step is written by hand on flat parameter buffers ([`aeirl_nn::dense`], Adam in place by
//! [`FlatAdam`]): the graph is fixed, so it needs no autodiff tape, no copies between burn's
//! tensors and the minibatch, and no allocation in the networks' passes (their buffers live in the
//! step's `Work`; a few per-row vectors, such as the box-mapped actions and the rows' weights, are
//! still made each step). The burn forms of its losses
//! ([`Sac::critic_loss`], [`Sac::actor_loss`], [`Sac::bc_loss`]) are the definitions: the tests hold
//! the hand-written gradients to burn's autodiff of them, and those to finite differences. Records
//! on disk are burn's, of the [`Actor`] and [`Critics`] modules.

use crate::config::{EntropyCoef, SacConfig};
use crate::networks::{Actor, Critics};
use crate::squashed;
use aeirl_core::{
    EnvSpec, OffPolicy, OffPolicyOptimizer, Policy, PolicyOptimizer, Stats, Transitions,
};
use aeirl_nn::adam::FlatAdam;
use aeirl_nn::burn;
use aeirl_nn::burn::module::{Module, Param};
use aeirl_nn::dense::{Dense, Trace};
use aeirl_nn::params::{flat_params, norm, set_flat_params};
use aeirl_nn::{Device, MlpConfig, Tensor, matrix, tanh, values, vector};
use anyhow::{Context, Result, ensure};
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};
use std::path::Path;

const LOG_2PI: f32 = 1.837_877_1;
const LN_2: f32 = std::f32::consts::LN_2;
/// PyTorch's and SB3's Adam epsilon.
const ADAM_EPSILON: f32 = aeirl_nn::adam::EPSILON;

/// The entropy temperature as a module, for its record on disk: log(alpha), one entry.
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
    /// The Adam step counts of the actor, the critics and the temperature.
    adam_steps: [usize; 3],
}

/// The buffers of a gradient step, kept between steps.
#[derive(Default)]
struct Work {
    /// The actor on the minibatch's observations (kept for the actor's backward pass).
    actor: Trace,
    /// The actor on the next observations, or on the observations being acted on.
    other: Trace,
    /// Q1 and Q2, on whichever input is being evaluated.
    q: [Trace; 2],
    eps: Vec<f32>,
    eps_next: Vec<f32>,
    /// The actor's squashed sample on the minibatch and its log-density per row.
    a: Vec<f32>,
    log_prob: Vec<f32>,
    /// The next actions (squashed) and their log-densities.
    a_next: Vec<f32>,
    log_prob_next: Vec<f32>,
    /// The critics' regression targets.
    y: Vec<f32>,
    d_q: [Vec<f32>; 2],
    d_heads: Vec<f32>,
    critic_grads: Vec<f32>,
    actor_grads: Vec<f32>,
}

pub struct Sac {
    pub config: SacConfig,
    /// The plain device of the records' modules.
    device: Device,
    actor_net: Dense,
    /// Each critic's network (Q1's parameters then Q2's in `critics`).
    critic_net: Dense,
    actor: Vec<f32>,
    critics: Vec<f32>,
    /// The Polyak-averaged critics.
    target: Vec<f32>,
    log_alpha: f32,
    actor_opt: FlatAdam,
    critic_opt: FlatAdam,
    alpha_opt: FlatAdam,
    /// Modules of the networks' shapes on the autodiff device, which records are read into and
    /// written from.
    actor_template: Actor,
    critics_template: Critics,
    work: Work,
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

/// log |d tanh(u) / du| = log(1 - tanh(u)^2) = 2 (log 2 - u - softplus(-2u)), finite for every u.
fn log_tanh_slope(u: f32) -> f32 {
    let x = -2.0 * u;
    let softplus = x.max(0.0) + (-x.abs()).exp().ln_1p();
    2.0 * (LN_2 - u - softplus)
}

/// The actor's heads of row `i` of its output (rows x 2 act_dim): the mean and the clamped log
/// standard deviation of dimension `j`, and whether the clamp let the gradient through.
#[inline]
fn head(out: &[f32], ad: usize, i: usize, j: usize, range: (f32, f32)) -> (f32, f32, bool) {
    let row = &out[i * 2 * ad..(i + 1) * 2 * ad];
    let raw = row[ad + j];
    (
        row[j],
        raw.clamp(range.0, range.1),
        raw >= range.0 && raw <= range.1,
    )
}

/// The actor's mean and clamped log standard deviation at `observations`, each n x act_dim: the
/// network `actor` (its layers and flat parameters) run in `trace`.
fn actor_heads(
    actor: (&Dense, &[f32]),
    trace: &mut Trace,
    observations: &[f32],
    (od, ad): (usize, usize),
    range: (f32, f32),
) -> (Vec<f32>, Vec<f32>) {
    let n = observations.len() / od;
    trace.input(actor.0, n).copy_from_slice(observations);
    actor.0.forward(actor.1, trace);
    let out = trace.output();
    let (mut mu, mut log_std) = (Vec::with_capacity(n * ad), Vec::with_capacity(n * ad));
    for i in 0..n {
        for j in 0..ad {
            let (m, s, _) = head(out, ad, i, j, range);
            mu.push(m);
            log_std.push(s);
        }
    }
    (mu, log_std)
}

/// The environment action of the pre-squash value `u` of element `i` of a row-major batch, in the
/// action box (centre, half-width): centre + half tanh(u).
fn squash_to_box((centre, half): (&[f32], &[f32]), i: usize, u: f32) -> f32 {
    let d = i % centre.len();
    centre[d] + half[d] * u.tanh()
}

/// Environment actions mapped into the squashed box (-1, 1).
fn to_unit((centre, half): (&[f32], &[f32]), actions: &[f32]) -> Vec<f32> {
    actions
        .iter()
        .enumerate()
        .map(|(i, &a)| {
            let d = i % centre.len();
            (a - centre[d]) / half[d]
        })
        .collect()
}

/// The actions of the actor's heads in the box: tanh(mu + sigma z) with z drawn from `rng`, or
/// tanh(mu), the mode, without one.
fn act_from_heads(
    mu: &[f32],
    log_std: &[f32],
    mut rng: Option<&mut rand_pcg::Pcg64>,
    action_box: (&[f32], &[f32]),
    actions: &mut [f32],
) {
    for (i, out) in actions.iter_mut().enumerate() {
        let u = match rng.as_deref_mut() {
            None => mu[i],
            Some(rng) => {
                let z: f32 = StandardNormal.sample(rng);
                mu[i] + log_std[i].exp() * z
            }
        };
        *out = squash_to_box(action_box, i, u);
    }
}

/// [`aeirl_core::ExploreAround::explore_around`] with the actor's `log_std` at the rows: each action
/// replaced by tanh(atanh(a) + sigma z) in the box; returns the mean sigma.
fn explore_around(
    log_std: &[f32],
    action_box: (&[f32], &[f32]),
    actions: &mut [f32],
    rng: &mut dyn rand::RngCore,
) -> f64 {
    let unit = to_unit(action_box, actions);
    let mut sum = 0.0f64;
    for (i, out) in actions.iter_mut().enumerate() {
        let a = unit[i].clamp(-1.0 + 1e-6, 1.0 - 1e-6);
        let sigma = log_std[i].exp();
        sum += sigma as f64;
        let z: f32 = StandardNormal.sample(rng);
        *out = squash_to_box(action_box, i, a.atanh() + sigma * z);
    }
    sum / actions.len().max(1) as f64
}

/// The reparameterised samples a = tanh(mu + sigma eps) of the actor's output `out` and their
/// log-densities, into `a` (rows x ad) and `log_prob` (rows).
fn sample(
    out: &[f32],
    eps: &[f32],
    ad: usize,
    range: (f32, f32),
    a: &mut Vec<f32>,
    log_prob: &mut Vec<f32>,
) {
    let rows = eps.len() / ad;
    a.resize(rows * ad, 0.0);
    log_prob.resize(rows, 0.0);
    for i in 0..rows {
        let mut lp = -0.5 * ad as f32 * LOG_2PI;
        for j in 0..ad {
            let (mu, log_std, _) = head(out, ad, i, j, range);
            let e = eps[i * ad + j];
            let u = mu + log_std.exp() * e;
            lp += -0.5 * e * e - log_std - log_tanh_slope(u);
            a[i * ad + j] = u.tanh();
        }
        log_prob[i] = lp;
    }
}

/// The actor (`net`, `params`) on `obs` into `trace` (kept for a backward pass), then its
/// reparameterised samples with the draws `eps` into `a` and `log_prob` (see [`sample`]).
#[allow(clippy::too_many_arguments)]
fn actor_sample(
    net: &Dense,
    params: &[f32],
    trace: &mut Trace,
    obs: &[f32],
    eps: &[f32],
    range: (f32, f32),
    a: &mut Vec<f32>,
    log_prob: &mut Vec<f32>,
) {
    trace
        .input(net, obs.len() / net.input())
        .copy_from_slice(obs);
    net.forward(params, trace);
    sample(trace.output(), eps, net.output() / 2, range, a, log_prob);
}

/// 1 for the rows with a choice of action, 0 for those in the absorbing state (see
/// [`Sac::targets`]): neither the temperature nor the actor learns from those.
fn choices(batch: &Transitions) -> Vec<f32> {
    (0..batch.len())
        .map(|i| f32::from(!batch.absorbing.get(i).copied().unwrap_or(false)))
        .collect()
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
        let device = config.backend.device();
        let init_device = device.clone().autodiff();
        let (actor, critics) = aeirl_nn::seeded(&init_device, seed, || {
            let actor = Actor::new(obs_dim, act_dim, &config.hidden, &init_device);
            let critics = Critics::new(obs_dim, act_dim, &config.hidden, &init_device);
            // burn initialises lazily: touch every parameter now, in a fixed order.
            flat_params(&actor);
            flat_params(&critics);
            (actor, critics)
        });
        let initial_alpha = match config.ent_coef {
            EntropyCoef::Auto { initial } => initial,
            EntropyCoef::Fixed { value } => value,
        };
        let actor_net = Dense::of(&MlpConfig::new(obs_dim, &config.hidden, 2 * act_dim));
        let critic_net = Dense::of(&MlpConfig::new(obs_dim + act_dim, &config.hidden, 1));
        let (actor_params, critic_params) = (flat_params(&actor), flat_params(&critics));
        assert_eq!(actor_params.len(), actor_net.num_params());
        assert_eq!(critic_params.len(), 2 * critic_net.num_params());
        Ok(Self {
            actor_opt: FlatAdam::new(actor_params.len(), ADAM_EPSILON),
            critic_opt: FlatAdam::new(critic_params.len(), ADAM_EPSILON),
            alpha_opt: FlatAdam::new(1, ADAM_EPSILON),
            target: critic_params.clone(),
            actor: actor_params,
            critics: critic_params,
            log_alpha: initial_alpha.ln(),
            actor_template: actor,
            critics_template: critics,
            actor_net,
            critic_net,
            work: Work::default(),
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

    /// alpha as it stands.
    pub fn alpha(&self) -> f32 {
        match self.config.ent_coef {
            EntropyCoef::Auto { .. } => self.log_alpha.exp(),
            EntropyCoef::Fixed { value } => value,
        }
    }

    /// The actor's parameters, flat in burn's visit order of [`Actor`].
    pub fn actor_params(&self) -> &[f32] {
        &self.actor
    }

    /// The critics' parameters (Q1's, then Q2's), flat in burn's visit order of [`Critics`].
    pub fn critic_params(&self) -> &[f32] {
        &self.critics
    }

    /// The actor as a trainable burn module on the autodiff device (`.valid()` for the plain one).
    pub fn actor_module(&self) -> Actor {
        set_flat_params(self.actor_template.clone(), &self.actor)
    }

    /// The critics as a trainable burn module on the autodiff device.
    pub fn critics_module(&self) -> Critics {
        set_flat_params(self.critics_template.clone(), &self.critics)
    }

    /// The actor's mean and clamped log standard deviation at `observations` (n x obs_dim), each
    /// n x act_dim.
    fn heads(&mut self, observations: &[f32]) -> (Vec<f32>, Vec<f32>) {
        let range = self.log_std_range();
        actor_heads(
            (&self.actor_net, &self.actor),
            &mut self.work.other,
            observations,
            (self.obs_dim, self.act_dim),
            range,
        )
    }

    /// Environment actions mapped into the squashed box (-1, 1).
    fn to_unit(&self, actions: &[f32]) -> Vec<f32> {
        to_unit((&self.centre, &self.half), actions)
    }

    fn fill_normal(rng: &mut rand_pcg::Pcg64, out: &mut Vec<f32>, n: usize) {
        out.clear();
        out.extend((0..n).map(|_| -> f32 { StandardNormal.sample(rng) }));
    }

    /// Q1 and Q2 of `params` (the online or the target critics) at rows (obs, unit actions), into
    /// the work's critic traces.
    fn critics_at(
        net: &Dense,
        params: &[f32],
        q: &mut [Trace; 2],
        obs: &[f32],
        actions: &[f32],
        od: usize,
        ad: usize,
    ) {
        let n = obs.len() / od;
        let half = net.num_params();
        for (k, trace) in q.iter_mut().enumerate() {
            let input = trace.input(net, n);
            for ((row, o), a) in input
                .chunks_exact_mut(od + ad)
                .zip(obs.chunks_exact(od))
                .zip(actions.chunks_exact(ad))
            {
                row[..od].copy_from_slice(o);
                row[od..].copy_from_slice(a);
            }
            net.forward(&params[k * half..(k + 1) * half], trace);
        }
    }

    /// The critics' regression targets reward_scale r + gamma (1 - terminated) (min target Q(s', a') -
    /// alpha log pi(a'|s')), a' drawn by the current actor with the draws `eps` (n, act_dim).
    ///
    /// In DAC's absorbing state (rows flagged by `aeirl_core::absorbing::flag`) there is no choice:
    /// its transition's action is the zero action, so a' is that action and there is no entropy
    /// term. Otherwise the absorbing state would pay alpha x the entropy of whatever the actor does
    /// there at every step forever, and ending an episode could pay more than living.
    pub fn targets(&mut self, batch: &Transitions, eps: &[f32], alpha: f32) -> Vec<f32> {
        self.work.eps_next.clear();
        self.work.eps_next.extend_from_slice(eps);
        self.compute_targets(batch, alpha);
        self.work.y.clone()
    }

    /// [`targets`](Self::targets) with the work's `eps_next`, into the work's `y`.
    fn compute_targets(&mut self, batch: &Transitions, alpha: f32) {
        let (n, od, ad, range) = (
            batch.len(),
            self.obs_dim,
            self.act_dim,
            self.log_std_range(),
        );
        let zero_action = self.to_unit(&vec![0.0; ad]);
        let w = &mut self.work;
        actor_sample(
            &self.actor_net,
            &self.actor,
            &mut w.other,
            &batch.next_observations,
            &w.eps_next,
            range,
            &mut w.a_next,
            &mut w.log_prob_next,
        );
        if batch.has_absorbing() {
            for i in 0..n {
                if aeirl_core::absorbing::is_state(batch.next_observation(i)) {
                    w.a_next[i * ad..(i + 1) * ad].copy_from_slice(&zero_action);
                    w.log_prob_next[i] = 0.0;
                }
            }
        }
        Self::critics_at(
            &self.critic_net,
            &self.target,
            &mut w.q,
            &batch.next_observations,
            &w.a_next,
            od,
            ad,
        );
        let (q1, q2) = (w.q[0].output(), w.q[1].output());
        w.y.clear();
        w.y.extend((0..n).map(|i| {
            let soft = q1[i].min(q2[i]) - alpha * w.log_prob_next[i];
            let bootstrap = if batch.terminated[i] { 0.0 } else { soft };
            self.config.reward_scale * batch.rewards[i] + self.config.gamma * bootstrap
        }));
    }

    /// The critics' loss 0.5 (MSE(Q1, y) + MSE(Q2, y)) on `critics` (any device): the definition
    /// the hand-written step's critic gradient is tested against.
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
    /// sample with the draws `eps`; also log pi(a|s) per row. The definition the hand-written
    /// step's actor gradient is tested against.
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

    /// The behaviour-cloning term on the minibatch's demonstration rows: mean over rows and
    /// dimensions of (tanh(mu(s)) - a_expert)^2, in the squashed box, for `actor` on `device`.
    pub fn bc_loss(
        &self,
        actor: &Actor,
        batch: &Transitions,
        device: &Device,
    ) -> Result<Tensor<1>> {
        let rows = self.demonstration_rows(batch)?;
        let (k, od, ad) = (rows.len(), self.obs_dim, self.act_dim);
        let obs: Vec<f32> = rows
            .iter()
            .flat_map(|&i| batch.observation(i).to_vec())
            .collect();
        let target = matrix(self.bc_targets(batch, &rows), k, ad, device);
        let (mu, _) = actor.heads(matrix(obs, k, od, device), self.log_std_range());
        Ok((tanh(mu) - target).square().mean())
    }

    fn demonstration_rows(&self, batch: &Transitions) -> Result<Vec<usize>> {
        let rows: Vec<usize> = (0..batch.len())
            .filter(|&i| batch.demonstrations.get(i).copied().unwrap_or(false))
            .collect();
        ensure!(
            !rows.is_empty(),
            "optimizer.bc_weight clones the demonstrations in SAC's minibatches, but this minibatch holds none: set imitation.expert_in_batch (e.g. 0.25)"
        );
        Ok(rows)
    }

    /// The expert actions of `rows` in the squashed box, clamped inside it by 1e-6.
    fn bc_targets(&self, batch: &Transitions, rows: &[usize]) -> Vec<f32> {
        let actions: Vec<f32> = rows
            .iter()
            .flat_map(|&i| batch.action(i).to_vec())
            .collect();
        self.to_unit(&actions)
            .into_iter()
            .map(|a| a.clamp(-1.0 + 1e-6, 1.0 - 1e-6))
            .collect()
    }

    /// `bc_weight` at this update: falling linearly to 0 over `bc_decay_steps` gradient steps.
    fn bc_weight(&self) -> f32 {
        let w = self.config.bc_weight;
        match self.config.bc_decay_steps {
            0 => w,
            d => w * (1.0 - self.updates as f32 / d as f32).max(0.0),
        }
    }

    /// The critics' loss towards the work's `y` at the minibatch's (obs, actions), and its gradient
    /// into the work's `critic_grads`.
    fn critic_gradient(&mut self, batch: &Transitions) -> f64 {
        let (n, od, ad) = (batch.len(), self.obs_dim, self.act_dim);
        let unit = self.to_unit(&batch.actions);
        let w = &mut self.work;
        Self::critics_at(
            &self.critic_net,
            &self.critics,
            &mut w.q,
            &batch.observations,
            &unit,
            od,
            ad,
        );
        let half = self.critic_net.num_params();
        w.critic_grads.resize(2 * half, 0.0);
        let mut loss = 0.0f64;
        for k in 0..2 {
            let q = w.q[k].output();
            let d = &mut w.d_q[k];
            d.clear();
            d.extend(q.iter().zip(&w.y).map(|(q, y)| (q - y) / n as f32));
            loss += q
                .iter()
                .zip(&w.y)
                .map(|(q, y)| ((q - y) as f64).powi(2))
                .sum::<f64>()
                / n as f64;
            self.critic_net.backward(
                &self.critics[k * half..(k + 1) * half],
                &mut w.q[k],
                d,
                Some(&mut w.critic_grads[k * half..(k + 1) * half]),
                false,
            );
        }
        0.5 * loss
    }

    /// The actor's loss at the work's sample (`a`, `log_prob`, drawn with `eps` from the `actor`
    /// trace) against the current critics, with the rows weighted by `chooses` (summing to
    /// `choosing`) and the BC term on `bc` = (rows, their expert actions in the box, weight), and
    /// its gradient into the work's `actor_grads`. Returns (loss, BC loss).
    fn actor_gradient(
        &mut self,
        batch: &Transitions,
        chooses: &[f32],
        choosing: f32,
        alpha: f32,
        bc: Option<(&[usize], &[f32], f32)>,
    ) -> (f64, Option<f64>) {
        let (n, od, ad, range) = (
            batch.len(),
            self.obs_dim,
            self.act_dim,
            self.log_std_range(),
        );
        let w = &mut self.work;
        Self::critics_at(
            &self.critic_net,
            &self.critics,
            &mut w.q,
            &batch.observations,
            &w.a,
            od,
            ad,
        );
        let half = self.critic_net.num_params();
        // d loss / d Q_k of each row: -weight / choosing on the smaller of the two.
        let mut loss = 0.0f64;
        {
            let (q1, q2) = (w.q[0].output(), w.q[1].output());
            w.d_q[0].clear();
            w.d_q[1].clear();
            for i in 0..n {
                let weight = chooses[i] / choosing;
                let first = q1[i] <= q2[i];
                let min_q = if first { q1[i] } else { q2[i] };
                loss += (weight * (alpha * w.log_prob[i] - min_q)) as f64;
                w.d_q[0].push(if first { -weight } else { 0.0 });
                w.d_q[1].push(if first { 0.0 } else { -weight });
            }
        }
        // d loss / d a, through both critics' inputs (their action columns).
        w.d_heads.clear();
        w.d_heads.resize(n * 2 * ad, 0.0);
        for k in 0..2 {
            self.critic_net.backward(
                &self.critics[k * half..(k + 1) * half],
                &mut w.q[k],
                &w.d_q[k],
                None,
                true,
            );
            let grad = w.q[k].input_grad();
            for i in 0..n {
                for j in 0..ad {
                    // Collected in the mean's columns for now.
                    w.d_heads[i * 2 * ad + j] += grad[i * (od + ad) + od + j];
                }
            }
        }
        // Through the squashed sample: u = mu + sigma eps, a = tanh(u), and log pi's
        // -log_std - log(1 - tanh(u)^2), whose slope in u is 2 tanh(u).
        let out = w.actor.output();
        for (i, &chooses) in chooses.iter().enumerate() {
            let entropy_weight = alpha * chooses / choosing;
            for j in 0..ad {
                let (_, log_std, passes) = head(out, ad, i, j, range);
                let a = w.a[i * ad + j];
                let d_a = w.d_heads[i * 2 * ad + j];
                let d_u = d_a * (1.0 - a * a) + entropy_weight * 2.0 * a;
                let d_log_std = d_u * log_std.exp() * w.eps[i * ad + j] - entropy_weight;
                w.d_heads[i * 2 * ad + j] = d_u;
                w.d_heads[i * 2 * ad + ad + j] = if passes { d_log_std } else { 0.0 };
            }
        }
        let mut bc_loss = None;
        if let Some((rows, targets, weight)) = bc {
            let scale = 1.0 / (rows.len() * ad) as f32;
            let mut total = 0.0f64;
            for (r, &i) in rows.iter().enumerate() {
                for j in 0..ad {
                    let (mu, _, _) = head(out, ad, i, j, range);
                    let m = mu.tanh();
                    let gap = m - targets[r * ad + j];
                    total += (gap * gap) as f64;
                    w.d_heads[i * 2 * ad + j] += weight * scale * 2.0 * gap * (1.0 - m * m);
                }
            }
            let bc = total * scale as f64;
            loss += weight as f64 * bc;
            bc_loss = Some(bc);
        }
        w.actor_grads.resize(self.actor.len(), 0.0);
        self.actor_net.backward(
            &self.actor,
            &mut w.actor,
            &w.d_heads,
            Some(&mut w.actor_grads),
            false,
        );
        (loss, bc_loss)
    }

    /// The actor on the minibatch's observations (its trace kept for the backward pass) and its
    /// reparameterised sample with the work's `eps`, into the work's `a` and `log_prob`.
    fn sample_actor(&mut self, batch: &Transitions) {
        let range = self.log_std_range();
        let w = &mut self.work;
        actor_sample(
            &self.actor_net,
            &self.actor,
            &mut w.actor,
            &batch.observations,
            &w.eps,
            range,
            &mut w.a,
            &mut w.log_prob,
        );
    }

    /// With the BC term on (`weight` > 0): the minibatch's demonstration rows and their expert
    /// actions in the box.
    fn bc_rows(&self, batch: &Transitions, weight: f32) -> Result<Option<(Vec<usize>, Vec<f32>)>> {
        if weight <= 0.0 {
            return Ok(None);
        }
        let rows = self.demonstration_rows(batch)?;
        let targets = self.bc_targets(batch, &rows);
        Ok(Some((rows, targets)))
    }

    fn gradient_step(&mut self, batch: &Transitions) -> Result<Stats> {
        ensure!(
            batch.rewards.len() == batch.len(),
            "SAC's minibatch is unscored ({} rewards for {} rows)",
            batch.rewards.len(),
            batch.len()
        );
        let (n, ad) = (batch.len(), self.act_dim);
        let lr = self.config.learning_rate;
        Self::fill_normal(&mut self.update_rng, &mut self.work.eps, n * ad);
        Self::fill_normal(&mut self.update_rng, &mut self.work.eps_next, n * ad);

        // The actor's sample on this batch: its log pi drives the temperature, and, once the
        // critics have stepped, the actor's own loss.
        self.sample_actor(batch);
        let alpha = self.alpha();
        let chooses = choices(batch);
        let choosing = chooses.iter().sum::<f32>();
        let any_choice = choosing > 0.0;
        let choosing = choosing.max(1.0);
        let mean_log_prob = self
            .work
            .log_prob
            .iter()
            .zip(&chooses)
            .map(|(&x, &w)| (x * w) as f64)
            .sum::<f64>()
            / choosing as f64;
        let mut stats = Stats::new();
        if let (EntropyCoef::Auto { .. }, true) = (&self.config.ent_coef, any_choice) {
            // loss = log_alpha x -(log pi + target entropy): its gradient is that gap's negative.
            let gap = (mean_log_prob + self.target_entropy as f64) as f32;
            stats.insert(
                "losses/ent_coef_loss".into(),
                (self.log_alpha * -gap) as f64,
            );
            let mut log_alpha = [self.log_alpha];
            self.alpha_opt.step(lr, &mut log_alpha, &[-gap]);
            self.log_alpha = log_alpha[0];
        }

        self.compute_targets(batch, alpha);
        let critic_loss = self.critic_gradient(batch);
        stats.insert("losses/critic_loss".into(), critic_loss);
        self.critic_opt
            .step(lr, &mut self.critics, &self.work.critic_grads);

        // The actor against the updated critics.
        let bc_weight = self.bc_weight();
        let bc = self.bc_rows(batch, bc_weight)?;
        let (actor_loss, bc_loss) = self.actor_gradient(
            batch,
            &chooses,
            choosing,
            alpha,
            bc.as_ref()
                .map(|(r, t)| (r.as_slice(), t.as_slice(), bc_weight)),
        );
        if let Some(bc_loss) = bc_loss {
            stats.insert("losses/bc_loss".into(), bc_loss);
            stats.insert("train/bc_weight".into(), bc_weight as f64);
        }
        stats.insert("losses/actor_loss".into(), actor_loss);
        self.actor_opt
            .step(lr, &mut self.actor, &self.work.actor_grads);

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

    /// The gradients of one step's losses at the current parameters, without stepping: the
    /// critics' towards the targets drawn with `eps_next`, and the actor's (with the BC term when
    /// `optimizer.bc_weight` is on) against the current critics with the draws `eps`, at
    /// temperature `alpha`. Returns (critic gradient, actor gradient), each flat like the
    /// parameters, for the tests that hold them to burn's autodiff.
    pub fn loss_gradients(
        &mut self,
        batch: &Transitions,
        eps: &[f32],
        eps_next: &[f32],
        alpha: f32,
    ) -> Result<(Vec<f32>, Vec<f32>)> {
        self.work.eps_next.clear();
        self.work.eps_next.extend_from_slice(eps_next);
        self.compute_targets(batch, alpha);
        self.critic_gradient(batch);
        self.work.eps.clear();
        self.work.eps.extend_from_slice(eps);
        self.sample_actor(batch);
        let chooses = choices(batch);
        let choosing = chooses.iter().sum::<f32>().max(1.0);
        let bc_weight = self.bc_weight();
        let bc = self.bc_rows(batch, bc_weight)?;
        self.actor_gradient(
            batch,
            &chooses,
            choosing,
            alpha,
            bc.as_ref()
                .map(|(r, t)| (r.as_slice(), t.as_slice(), bc_weight)),
        );
        Ok((
            self.work.critic_grads.clone(),
            self.work.actor_grads.clone(),
        ))
    }

    /// target <- tau x online + (1 - tau) x target.
    fn polyak(&mut self) {
        let tau = self.config.tau;
        self.target
            .iter_mut()
            .zip(&self.critics)
            .for_each(|(t, o)| *t = tau * o + (1.0 - tau) * *t);
    }

    fn temperature(&self) -> Temperature {
        Temperature {
            log_alpha: Param::from_tensor(vector(vec![self.log_alpha], &self.device)),
        }
    }

    fn load_state(&mut self, dir: &Path, with_training: bool) -> Result<()> {
        let actor =
            aeirl_nn::record::load(self.actor_template.clone(), &dir.join("sac_actor.bpk"))?;
        self.actor = flat_params(&actor);
        if !with_training {
            return Ok(());
        }
        let critics = self.critics_template.clone();
        self.critics = flat_params(&aeirl_nn::record::load(
            critics.clone(),
            &dir.join("sac_critics.bpk"),
        )?);
        self.target = flat_params(&aeirl_nn::record::load(
            critics,
            &dir.join("sac_target.bpk"),
        )?);
        let temperature =
            aeirl_nn::record::load(self.temperature(), &dir.join("sac_temperature.bpk"))?;
        self.log_alpha = values(temperature.log_alpha.val())[0];
        let device = self.device.clone();
        for (opt, file) in [
            (&mut self.actor_opt, "sac_actor_adam.bpk"),
            (&mut self.critic_opt, "sac_critics_adam.bpk"),
            (&mut self.alpha_opt, "sac_temperature_adam.bpk"),
        ] {
            opt.load_moments(&dir.join(file), &device).with_context(|| {
                format!("{} holds no Adam moments of this SAC (checkpoints of SAC before its hand-written step do not resume)", dir.display())
            })?;
        }
        let file = dir.join("sac.json");
        let text = std::fs::read_to_string(&file)
            .with_context(|| format!("cannot read {}", file.display()))?;
        let state: SavedState = serde_json::from_str(&text)
            .with_context(|| format!("{} is malformed", file.display()))?;
        self.act_rng = state.act_rng;
        self.update_rng = state.update_rng;
        self.updates = state.updates;
        [
            self.actor_opt.time,
            self.critic_opt.time,
            self.alpha_opt.time,
        ] = state.adam_steps;
        Ok(())
    }
}

impl Policy for Sac {
    fn act(&mut self, observations: &[f32], deterministic: bool, actions: &mut [f32]) {
        let (mu, log_std) = self.heads(observations);
        let rng = (!deterministic).then_some(&mut self.act_rng);
        act_from_heads(&mu, &log_std, rng, (&self.centre, &self.half), actions);
    }

    fn exploration_noise(&mut self) -> Option<aeirl_core::ExplorationNoise<'_>> {
        Some(aeirl_core::ExplorationNoise::StateDependent(self))
    }

    fn snapshot(&self) -> Option<Box<dyn Policy>> {
        Some(Box::new(ActorSnapshot {
            net: self.actor_net.clone(),
            params: self.actor.clone(),
            trace: Trace::default(),
            range: self.log_std_range(),
            centre: self.centre.clone(),
            half: self.half.clone(),
            dims: (self.obs_dim, self.act_dim),
            act_rng: self.act_rng.clone(),
        }))
    }

    fn log_prob(&mut self, observations: &[f32], actions: &[f32]) -> Option<Vec<f32>> {
        let n = observations.len() / self.obs_dim;
        let ad = self.act_dim;
        let (mu, log_std) = self.heads(observations);
        let dev = self.device.clone();
        let unit = matrix(self.to_unit(actions), n, ad, &dev);
        // The density of the environment's action: the box's scaling is a constant Jacobian.
        let log_scale: f32 = self.half.iter().map(|h| h.ln()).sum();
        Some(
            values(squashed::log_prob(
                matrix(mu, n, ad, &dev),
                matrix(log_std, n, ad, &dev),
                unit,
            ))
            .into_iter()
            .map(|l| l - log_scale)
            .collect(),
        )
    }
}

impl aeirl_core::ExploreAround for Sac {
    /// a = tanh(atanh(a_mode) + sigma(s) z) in the unit box, scaled back to the action bounds: the
    /// given action as the pre-squash mean, this actor's state-dependent sigma(s) as the noise.
    fn explore_around(
        &mut self,
        observations: &[f32],
        actions: &mut [f32],
        rng: &mut dyn rand::RngCore,
    ) -> f64 {
        let (_, log_std) = self.heads(observations);
        explore_around(&log_std, (&self.centre, &self.half), actions, rng)
    }
}

/// SAC's actor as it was at one moment ([`Policy::snapshot`]): a copy of its network's parameters,
/// the action box and the log-std range, acting with a copy of its acting stream, so that it can
/// draw the expert's exploration noise on another thread while the learner updates the original.
struct ActorSnapshot {
    net: Dense,
    params: Vec<f32>,
    trace: Trace,
    range: (f32, f32),
    centre: Vec<f32>,
    half: Vec<f32>,
    dims: (usize, usize),
    act_rng: rand_pcg::Pcg64,
}

impl ActorSnapshot {
    fn heads(&mut self, observations: &[f32]) -> (Vec<f32>, Vec<f32>) {
        actor_heads(
            (&self.net, &self.params),
            &mut self.trace,
            observations,
            self.dims,
            self.range,
        )
    }
}

impl Policy for ActorSnapshot {
    fn act(&mut self, observations: &[f32], deterministic: bool, actions: &mut [f32]) {
        let (mu, log_std) = self.heads(observations);
        let rng = (!deterministic).then_some(&mut self.act_rng);
        act_from_heads(&mu, &log_std, rng, (&self.centre, &self.half), actions);
    }

    fn exploration_noise(&mut self) -> Option<aeirl_core::ExplorationNoise<'_>> {
        Some(aeirl_core::ExplorationNoise::StateDependent(self))
    }
}

impl aeirl_core::ExploreAround for ActorSnapshot {
    fn explore_around(
        &mut self,
        observations: &[f32],
        actions: &mut [f32],
        rng: &mut dyn rand::RngCore,
    ) -> f64 {
        let (_, log_std) = self.heads(observations);
        explore_around(&log_std, (&self.centre, &self.half), actions, rng)
    }
}

impl PolicyOptimizer for Sac {
    fn inspect(&self) -> Option<&dyn aeirl_core::InspectLearner> {
        Some(self)
    }

    fn discount(&self) -> Option<f32> {
        Some(self.config.gamma)
    }

    fn policy(&mut self) -> &mut dyn Policy {
        self
    }

    fn save(&self, dir: &Path) -> Result<()> {
        let dev = &self.device;
        aeirl_nn::record::save(&self.actor_module(), &dir.join("sac_actor.bpk"))?;
        aeirl_nn::record::save(&self.critics_module(), &dir.join("sac_critics.bpk"))?;
        let target = set_flat_params(self.critics_template.clone(), &self.target);
        aeirl_nn::record::save(&target, &dir.join("sac_target.bpk"))?;
        aeirl_nn::record::save(&self.temperature(), &dir.join("sac_temperature.bpk"))?;
        for (opt, file) in [
            (&self.actor_opt, "sac_actor_adam.bpk"),
            (&self.critic_opt, "sac_critics_adam.bpk"),
            (&self.alpha_opt, "sac_temperature_adam.bpk"),
        ] {
            opt.save_moments(&dir.join(file), dev)?;
        }
        let state = SavedState {
            act_rng: self.act_rng.clone(),
            update_rng: self.update_rng.clone(),
            updates: self.updates,
            adam_steps: [
                self.actor_opt.time,
                self.critic_opt.time,
                self.alpha_opt.time,
            ],
        };
        std::fs::write(dir.join("sac.json"), serde_json::to_string(&state)?)?;
        Ok(())
    }

    fn load(&mut self, dir: &Path) -> Result<()> {
        self.load_state(dir, true)
    }

    fn save_policy(&self, dir: &Path) -> Result<()> {
        aeirl_nn::record::save(&self.actor_module(), &dir.join("sac_actor.bpk"))
    }

    fn load_policy(&mut self, dir: &Path) -> Result<()> {
        self.load_state(dir, false)
    }
}

impl aeirl_core::InspectLearner for Sac {
    fn weight_norms(&self) -> Stats {
        let mut s = Stats::new();
        s.insert("weights/policy".into(), norm(&self.actor));
        s.insert("weights/critics".into(), norm(&self.critics));
        s
    }

    /// The squashed Gaussian's mode as plain arrays, in the layout of the Gaussian policies' export
    /// (format `aeirl-squashed-mlp/1`): an identity normaliser (`obs_mean` 0, `obs_scale` 1; SAC
    /// normalises nothing), the mean network `mean.{i}.weight` (in, out) and `mean.{i}.bias` with
    /// ReLU between layers (the actor's layers, its last one cut to the mean's columns), and the
    /// log-std head's columns of that last layer (`log_std.weight`, `log_std.bias`, before the
    /// clamp to `log_std_min`/`log_std_max`). The action is low + (high - low) (tanh(mean) + 1) / 2.
    fn export_policy(&self) -> aeirl_core::export::ArrayExport {
        use aeirl_core::export::{ArrayExport, ExportData};
        let mut out = ArrayExport::default();
        let (o, a) = (self.obs_dim, self.act_dim);
        out.push("obs_mean", vec![o], ExportData::F64(vec![0.0; o]));
        out.push("obs_scale", vec![o], ExportData::F64(vec![1.0; o]));
        let actor = self.actor_module().valid();
        let layers = &actor.net.layers;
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
        out
    }
}

impl OffPolicyOptimizer for Sac {
    fn schedule(&self) -> OffPolicy {
        self.config.schedule()
    }

    fn update_batch(&mut self, batch: &Transitions) -> Result<Stats> {
        self.gradient_step(batch)
    }
}
