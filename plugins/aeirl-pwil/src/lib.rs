//! PWIL (Dadashi et al., 2021): an offline reward from a greedy coupling of the agent's steps to the
//! expert's (s, a) atoms, with no network.
//!
//! Observations and actions are standardised with the expert's mean and std. The expert atoms are
//! `demonstrations` episodes subsampled every `subsampling` steps from a random offset, each of weight
//! 1/N. At each episode start every atom is restored; each agent step carries weight 1/T (T the
//! horizon) and greedily takes mass from its nearest remaining atoms, paying weight x distance; the
//! reward is alpha exp(-sigma c), sigma = beta T / sqrt(obs_dim + act_dim). Once the atoms are spent
//! (an episode longer than T) the reward is 0.

use aeirl_core::dataset::Dataset;
use aeirl_core::reward::{EpisodicReward, Inspect, RewardConfig, RewardContext, RewardModel};
use aeirl_core::{Rollout, Stats, Transitions};
use anyhow::{Result, ensure};
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};
use std::path::Path;

// `plugin()`: this crate in a program's plugin list.
aeirl_core::plugin!();

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PwilConfig {
    /// Expert episodes used as atoms (chosen at random, seeded).
    pub demonstrations: usize,
    /// Keep every this many steps of each, from a random offset in [0, subsampling).
    pub subsampling: usize,
    pub alpha: f64,
    pub beta: f64,
    /// T, the horizon: each agent step has weight 1/T.
    pub horizon: usize,
    /// Couple on [obs, act] (true) or on observations only (state-only imitation: demonstrations
    /// without actions do).
    pub use_actions: bool,
}

impl Default for PwilConfig {
    fn default() -> Self {
        Self {
            demonstrations: 1,
            subsampling: 20,
            alpha: 5.0,
            beta: 5.0,
            horizon: 1000,
            use_actions: true,
        }
    }
}

aeirl_core::register_plugin!(
    dyn RewardConfig,
    PwilConfig,
    "PWIL: offline Wasserstein reward by greedy coupling to expert atoms"
);

#[typetag::serde(name = "pwil")]
impl RewardConfig for PwilConfig {
    fn validate(&self) -> Result<()> {
        use aeirl_core::check;
        check::count("reward.demonstrations", self.demonstrations as u64)?;
        check::count("reward.subsampling", self.subsampling as u64)?;
        check::count("reward.horizon", self.horizon as u64)?;
        check::positive("reward.alpha", self.alpha)?;
        check::positive("reward.beta", self.beta)?;
        Ok(())
    }

    /// Only when it couples on [obs, act]: `use_actions = false` is PWIL's state-only form.
    fn reads_expert_actions(&self) -> bool {
        self.use_actions
    }

    fn build(&self, ctx: &RewardContext) -> Result<Box<dyn RewardModel>> {
        self.validate()?;
        let data = ctx.expert;
        let episodes = data.episodes();
        ensure!(
            episodes.len() >= self.demonstrations,
            "reward.demonstrations = {}, but the dataset holds {} episodes",
            self.demonstrations,
            episodes.len()
        );
        let mut rng = rand_pcg::Pcg64::seed_from_u64(ctx.seed ^ 0x9e71);
        let scaler = Scaler::fit(data, self.use_actions);
        let mut chosen: Vec<usize> = (0..episodes.len()).collect();
        chosen.shuffle(&mut rng);
        let mut atoms = Vec::new();
        for &ep in &chosen[..self.demonstrations] {
            let span = episodes[ep];
            let offset = rng.random_range(0..self.subsampling);
            for row in (span.start + offset..span.end).step_by(self.subsampling) {
                atoms.push(scaler.apply(
                    &data.observations[row * data.obs_dim..(row + 1) * data.obs_dim],
                    &data.actions[row * data.act_dim..(row + 1) * data.act_dim],
                ));
            }
        }
        ensure!(
            !atoms.is_empty(),
            "PWIL found no expert atoms (episodes shorter than the offset?)"
        );
        let dim = scaler.mean.len();
        let coupling = Coupling::new(atoms, self.horizon);
        Ok(Box::new(Pwil {
            states: vec![coupling.clone()],
            fresh: coupling,
            scaler,
            alpha: self.alpha,
            sigma: self.beta * self.horizon as f64 / (dim as f64).sqrt(),
        }))
    }
}

/// Standardisation by the expert's mean and std.
#[derive(Clone, Debug)]
pub struct Scaler {
    pub mean: Vec<f64>,
    pub std: Vec<f64>,
    use_actions: bool,
}

impl Scaler {
    pub fn fit(data: &Dataset, use_actions: bool) -> Self {
        let n = data.len().max(1);
        let dim = data.obs_dim + if use_actions { data.act_dim } else { 0 };
        let row = |i: usize| -> Vec<f64> {
            let mut v: Vec<f64> = data.observations[i * data.obs_dim..(i + 1) * data.obs_dim]
                .iter()
                .map(|&x| x as f64)
                .collect();
            if use_actions {
                v.extend(
                    data.actions[i * data.act_dim..(i + 1) * data.act_dim]
                        .iter()
                        .map(|&x| x as f64),
                );
            }
            v
        };
        let mut mean = vec![0.0; dim];
        for i in 0..data.len() {
            for (m, x) in mean.iter_mut().zip(row(i)) {
                *m += x / n as f64;
            }
        }
        let mut var = vec![0.0; dim];
        for i in 0..data.len() {
            for ((v, m), x) in var.iter_mut().zip(&mean).zip(row(i)) {
                *v += (x - m).powi(2) / n as f64;
            }
        }
        // Constant dimensions are left unscaled.
        let std = var
            .iter()
            .map(|v| if v.sqrt() > 1e-8 { v.sqrt() } else { 1.0 })
            .collect();
        Self {
            mean,
            std,
            use_actions,
        }
    }

    /// Rows of `obs_dim` observation and `act_dim` action dimensions are of the demonstrations'
    /// width (else [`apply`](Self::apply) would pair the wrong dimensions).
    pub fn check(&self, obs_dim: usize, act_dim: usize) -> Result<()> {
        let width = obs_dim + if self.use_actions { act_dim } else { 0 };
        ensure!(
            width == self.mean.len(),
            "PWIL's reward was fitted to demonstrations {} wide, and these rows are {width} wide ({obs_dim} observation and {act_dim} action dimensions)",
            self.mean.len()
        );
        Ok(())
    }

    pub fn apply(&self, obs: &[f32], act: &[f32]) -> Vec<f64> {
        let acts: &[f32] = if self.use_actions { act } else { &[] };
        obs.iter()
            .chain(acts)
            .zip(self.mean.iter().zip(&self.std))
            .map(|(&x, (m, s))| (x as f64 - m) / s)
            .collect()
    }
}

/// The greedy coupling of one episode: the expert atoms and the weight left on each.
#[derive(Clone, Debug)]
pub struct Coupling {
    atoms: Vec<Vec<f64>>,
    weights: Vec<f64>,
    step_weight: f64,
}

const SPENT: f64 = 1e-12;

impl Coupling {
    pub fn new(atoms: Vec<Vec<f64>>, horizon: usize) -> Self {
        let w = 1.0 / atoms.len() as f64;
        Self {
            weights: vec![w; atoms.len()],
            atoms,
            step_weight: 1.0 / horizon as f64,
        }
    }

    pub fn exhausted(&self) -> bool {
        self.atoms.is_empty()
    }

    /// Couples one agent point; returns its transport cost, or None when no atom is left.
    pub fn step(&mut self, x: &[f64]) -> Option<f64> {
        if self.atoms.is_empty() {
            return None;
        }
        let mut left = self.step_weight;
        let mut cost = 0.0;
        while left > SPENT && !self.atoms.is_empty() {
            let (nearest, dist) = self
                .atoms
                .iter()
                .map(|a| euclidean(a, x))
                .enumerate()
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .expect("atoms remain");
            let moved = left.min(self.weights[nearest]);
            cost += moved * dist;
            left -= moved;
            self.weights[nearest] -= moved;
            if self.weights[nearest] <= SPENT {
                self.atoms.swap_remove(nearest);
                self.weights.swap_remove(nearest);
            }
        }
        Some(cost)
    }
}

pub fn euclidean(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

pub struct Pwil {
    /// The coupling state of each vectorised copy's current episode.
    states: Vec<Coupling>,
    fresh: Coupling,
    pub scaler: Scaler,
    pub alpha: f64,
    pub sigma: f64,
}

impl Pwil {
    fn reward_of(&self, coupling: &mut Coupling, obs: &[f32], act: &[f32]) -> f32 {
        match coupling.step(&self.scaler.apply(obs, act)) {
            Some(cost) => (self.alpha * (-self.sigma * cost).exp()) as f32,
            None => 0.0,
        }
    }
}

impl RewardModel for Pwil {
    /// The rows of `batch` as consecutive steps of episodes (each ends at a termination or a
    /// time-out), from fresh atoms. Training scores rollouts through [`EpisodicReward::relabel`].
    fn reward(&mut self, batch: &Transitions) -> Result<Vec<f32>> {
        self.scaler.check(batch.obs_dim, batch.act_dim)?;
        let mut coupling = self.fresh.clone();
        let mut out = Vec::with_capacity(batch.len());
        for i in 0..batch.len() {
            out.push(self.reward_of(&mut coupling, batch.observation(i), batch.action(i)));
            if batch.ended(i) {
                coupling = self.fresh.clone();
            }
        }
        Ok(out)
    }

    fn episodic(&mut self) -> Option<&mut dyn EpisodicReward> {
        Some(self)
    }

    fn is_learned(&self) -> bool {
        false
    }

    fn update(&mut self, _expert: &Transitions, _policy: &Transitions) -> Result<Stats> {
        Ok(Stats::new())
    }

    fn inspect(&mut self) -> Option<&mut dyn Inspect> {
        Some(self)
    }

    fn save(&self, dir: &Path) -> Result<()> {
        // Nothing is learned: the atoms follow from the dataset and the seed.
        std::fs::write(dir.join("pwil.json"), r#"{"learned": false}"#)?;
        Ok(())
    }

    /// A resumed run starts fresh episodes, so every copy starts from fresh atoms.
    fn load(&mut self, _dir: &Path) -> Result<()> {
        for s in &mut self.states {
            *s = self.fresh.clone();
        }
        Ok(())
    }
}

impl EpisodicReward for Pwil {
    /// Walks each copy's steps in order, restoring the atoms when its episode ends.
    fn relabel(&mut self, r: &Rollout) -> Result<Vec<f32>> {
        self.scaler
            .check(r.transitions.obs_dim, r.transitions.act_dim)?;
        if self.states.len() < r.num_envs {
            self.states.resize(r.num_envs, self.fresh.clone());
        }
        let mut out = vec![0.0; r.len()];
        for t in 0..r.steps {
            for e in 0..r.num_envs {
                let row = t * r.num_envs + e;
                let mut state = std::mem::replace(&mut self.states[e], self.fresh.clone());
                let rows = &r.transitions;
                out[row] = self.reward_of(&mut state, rows.observation(row), rows.action(row));
                if !rows.ended(row) {
                    self.states[e] = state;
                }
            }
        }
        Ok(out)
    }
}

impl Inspect for Pwil {
    fn latent(&mut self, batch: &Transitions) -> Result<(Vec<f32>, usize)> {
        self.scaler.check(batch.obs_dim, batch.act_dim)?;
        let dim = self.scaler.mean.len();
        let mut out = Vec::with_capacity(batch.len() * dim);
        for i in 0..batch.len() {
            out.extend(
                self.scaler
                    .apply(batch.observation(i), batch.action(i))
                    .into_iter()
                    .map(|x| x as f32),
            );
        }
        Ok((out, dim))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The greedy coupling written out the slow way: at every step, every (atom, distance) pair
    /// sorted by distance, mass poured in that order.
    fn brute_force(atoms: &[Vec<f64>], points: &[Vec<f64>], horizon: usize) -> Vec<Option<f64>> {
        let mut weights = vec![1.0 / atoms.len() as f64; atoms.len()];
        points
            .iter()
            .map(|p| {
                if weights.iter().all(|&w| w <= SPENT) {
                    return None;
                }
                let mut order: Vec<(f64, usize)> = atoms
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| weights[*i] > SPENT)
                    .map(|(i, a)| (euclidean(a, p), i))
                    .collect();
                order.sort_by(|a, b| a.0.total_cmp(&b.0));
                let mut left = 1.0 / horizon as f64;
                let mut cost = 0.0;
                for (d, i) in order {
                    if left <= SPENT {
                        break;
                    }
                    let m = left.min(weights[i]);
                    cost += m * d;
                    left -= m;
                    weights[i] -= m;
                }
                Some(cost)
            })
            .collect()
    }

    fn lcg_points(n: usize, dim: usize, seed: u64) -> Vec<Vec<f64>> {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
        (0..n)
            .map(|_| (0..dim).map(|_| rng.random_range(-2.0..2.0)).collect())
            .collect()
    }

    #[test]
    fn greedy_coupling_matches_brute_force() {
        for (n_atoms, horizon, steps, seed) in
            [(3, 3, 3, 1), (4, 6, 7, 2), (5, 2, 4, 3), (2, 7, 9, 4)]
        {
            let atoms = lcg_points(n_atoms, 3, seed);
            let points = lcg_points(steps, 3, seed + 100);
            let mut c = Coupling::new(atoms.clone(), horizon);
            let fast: Vec<Option<f64>> = points.iter().map(|p| c.step(p)).collect();
            let slow = brute_force(&atoms, &points, horizon);
            assert_eq!(fast.len(), slow.len());
            for (f, s) in fast.iter().zip(&slow) {
                match (f, s) {
                    (Some(f), Some(s)) => assert!((f - s).abs() < 1e-12, "{f} vs {s}"),
                    (None, None) => {}
                    _ => panic!("exhaustion differs: {fast:?} vs {slow:?}"),
                }
            }
            // More steps than the horizon allows exhaust the atoms.
            assert_eq!(
                fast.iter().filter(|x| x.is_some()).count(),
                steps.min(horizon)
            );
        }
    }

    #[test]
    fn greedy_cost_bounds_the_optimal_transport_cost() {
        // Equal weights and as many steps as atoms: optimal transport is an assignment; brute force
        // over all permutations. Greedy can only cost more, and costs the same when every point has
        // its own nearest atom.
        let atoms = lcg_points(5, 2, 7);
        let points = lcg_points(5, 2, 8);
        let mut c = Coupling::new(atoms.clone(), 5);
        let greedy: f64 = points.iter().map(|p| c.step(p).unwrap()).sum();
        let mut best = f64::INFINITY;
        let mut perm: Vec<usize> = (0..5).collect();
        permutations(&mut perm, 0, &mut |p| {
            let cost: f64 = p
                .iter()
                .enumerate()
                .map(|(i, &j)| euclidean(&points[i], &atoms[j]))
                .sum::<f64>()
                / 5.0;
            best = best.min(cost);
        });
        assert!(greedy >= best - 1e-12, "greedy {greedy} < optimum {best}");
        let near: Vec<Vec<f64>> = atoms
            .iter()
            .map(|a| a.iter().map(|x| x + 1e-3).collect())
            .collect();
        let mut c = Coupling::new(atoms.clone(), 5);
        let greedy: f64 = near.iter().map(|p| c.step(p).unwrap()).sum();
        let exact = atoms
            .iter()
            .zip(&near)
            .map(|(a, p)| euclidean(a, p))
            .sum::<f64>()
            / 5.0;
        assert!((greedy - exact).abs() < 1e-12);
    }

    fn permutations(v: &mut Vec<usize>, k: usize, f: &mut impl FnMut(&[usize])) {
        if k == v.len() {
            f(v);
            return;
        }
        for i in k..v.len() {
            v.swap(k, i);
            permutations(v, k + 1, f);
            v.swap(k, i);
        }
    }

    fn dataset(episodes: usize, len: usize) -> Dataset {
        let mut d = Dataset::new(2, 1);
        for e in 0..episodes {
            for t in 0..len {
                let x = (t as f32 * 0.1).sin() + e as f32 * 0.01;
                d.push(
                    &[x as f64, t as f64 * 0.01],
                    &[x * 0.5],
                    1.0,
                    &[x as f64, 0.0],
                    false,
                    t + 1 == len,
                    None,
                );
            }
        }
        d
    }

    fn pwil(data: &Dataset) -> Box<dyn RewardModel> {
        let spec = aeirl_core::EnvSpec {
            id: "Tiny-v0".into(),
            observation_space: aeirl_core::BoxSpace::new(vec![-10.0; 2], vec![10.0; 2]),
            action_space: aeirl_core::BoxSpace::new(vec![-1.0], vec![1.0]),
            max_episode_steps: Some(100),
        };
        PwilConfig {
            horizon: 100,
            subsampling: 5,
            ..PwilConfig::default()
        }
        .build(&RewardContext {
            spec: &spec,
            expert: data,
            seed: 0,
            discount: None,
        })
        .unwrap()
    }

    #[test]
    fn reward_lies_in_zero_alpha_and_prefers_expert_like_steps() {
        let data = dataset(3, 100);
        let mut model = pwil(&data);
        let expert = Transitions::from_dataset(&data, 0..100);
        let r = model.reward(&expert).unwrap();
        assert!(r.iter().all(|&x| x > 0.0 && x <= 5.0), "{r:?}");
        let mut far = expert.clone();
        for a in far.actions.iter_mut() {
            *a += 3.0;
        }
        let r_far = model.reward(&far).unwrap();
        let (m, mf) = (r.iter().sum::<f32>(), r_far.iter().sum::<f32>());
        assert!(m > 2.0 * mf, "expert-like steps earn more: {m} vs {mf}");
        assert!(r_far.iter().all(|&x| x > 0.0 && x <= 5.0));
        // Past the horizon the atoms are spent.
        let long = Transitions::from_dataset(&data, 0..300);
        let mut long = long;
        long.terminated = vec![false; 300];
        long.truncated = vec![false; 300];
        let r = model.reward(&long).unwrap();
        assert!(r[..100].iter().all(|&x| x > 0.0) && r[100..].iter().all(|&x| x == 0.0));
    }

    #[test]
    fn rows_of_another_width_are_an_error() {
        let data = dataset(2, 50);
        let mut model = pwil(&data);
        let mut wide = Dataset::new(3, 1);
        wide.push(&[0.0; 3], &[0.0], 1.0, &[0.0; 3], false, true, None);
        let err = model
            .reward(&Transitions::from_dataset(&wide, 0..1))
            .unwrap_err();
        assert!(format!("{err}").contains("3 observation"), "{err}");
    }
}
