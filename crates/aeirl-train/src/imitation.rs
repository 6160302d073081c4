//! The `[imitation]` settings: which demonstrations, how much noise on them, the schedule of the
//! adversarial loop (the paper's Algorithm 1) and behaviour cloning.

pub use crate::reward_shaping::RewardNormalization;
use aeirl_core::check;
use aeirl_core::dataset::Dataset;
use aeirl_core::env::EnvSpec;
use aeirl_core::optimizer::CloningLoss;
use anyhow::{Context, Result, bail, ensure};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// How the policy learns from the demonstrations.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// Reinforcement learning on the `[reward]` model's reward (AEIRL, GAIL, PWIL, ...).
    #[default]
    Reward,
    /// Behaviour cloning only: supervised learning of the expert's actions, no environment reward.
    Bc,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ImitationConfig {
    pub mode: Mode,
    /// The demonstrations (.npz). Relative paths are looked up in the working folder, then in the
    /// project folder (the parent of the config folder). Each task file sets its shipped dataset.
    pub dataset: Option<PathBuf>,
    /// How to make `dataset` where it is missing (a file too large to ship): collected from an
    /// expert policy before training, and kept at `dataset` for the runs after.
    pub collect: Option<CollectRecipe>,
    /// Use only the first this many episodes of the dataset (all if unset).
    pub episodes: Option<usize>,
    /// With `episodes`: that many episodes drawn at random by this seed instead of the first (kept
    /// in the dataset's order). The draw is the first `episodes` of one seeded shuffle, so one
    /// seed's subsets are nested: its 4 episodes hold its 1, its 16 its 4.
    pub episodes_seed: Option<u64>,
    /// Policy updates per iteration (each on a fresh rollout relabelled by the reward model).
    pub g_steps: usize,
    /// Reward-model updates per iteration, on minibatches of the last `policy_buffer` rollouts.
    pub d_steps: usize,
    /// How many of the most recent rollouts (of `optimizer.steps_per_update` steps each) the reward
    /// model's policy samples come from: 1 (the authors') is the iteration's last rollout, 3 all of
    /// the iteration's at the paper's schedule, more reach back into earlier iterations.
    pub policy_buffer: usize,
    /// Policy (and as many expert) samples per reward-model update.
    pub reward_batch: usize,
    /// How minibatches of expert rows (reward-model updates, behaviour cloning) and of the rollout
    /// (reward-model updates) are drawn: `independent` (each minibatch on its own: expert rows
    /// uniformly with replacement, rollout rows without replacement within the minibatch) or
    /// `epochs` (the authors': consecutive slices of a shuffled permutation, reshuffled once every
    /// row has been drawn, so each epoch visits every row once; an iteration's `d_steps` minibatches
    /// partition its rollout when `d_steps * reward_batch` is the rollout's length).
    pub minibatches: Minibatches,
    /// Perturb the expert's actions in every reward-model minibatch so that their noise matches the
    /// policy's current exploration noise: the reward model then compares the demonstrations as the
    /// learner would act them, and cannot tell the two apart by the learner's noise alone (the
    /// demonstrations are an expert's mode; the learner's samples are its mean plus noise). Needs an
    /// optimiser with Gaussian exploration: TRPO and PPO (a state-independent std, added to the
    /// actions) or SAC (its state-dependent std, added before the squashing:
    /// [`ExploreAround::explore_around`](aeirl_core::ExploreAround::explore_around)).
    pub match_exploration_noise: bool,
    /// With `match_exploration_noise`, add only the noise that noisy demonstrations (`noise`, which
    /// carry N(0, sigma_d^2) on every action already) lack: N(0, sigma_pi^2 - sigma_d^2) per
    /// dimension ([`matched_action_noise`]), instead of all of sigma_pi. Off by default: on noisy
    /// Hopper it did not help (docs/results/discussion.md, triage 9).
    pub net_of_demonstration_noise: bool,
    /// DAC's absorbing states for expert and policy data ([`aeirl_core::absorbing`]): observations get
    /// an indicator dimension, terminations lead into an absorbing state that loops on itself, and
    /// the learner bootstraps through it. Needs an off-policy learner (SAC).
    pub absorbing: bool,
    /// The share of each of an off-policy learner's minibatches drawn from the demonstrations
    /// instead of the replay buffer (HyPE's hybrid and RLPD's symmetric sampling; 0.5 is RLPD's),
    /// scored by the reward model like the replay rows: the learner's critic then sees the expert's
    /// state-actions from its first update. `round(share x batch)` expert rows, uniformly with
    /// replacement. Off (0) by default; needs an off-policy learner and a reward model that scores
    /// rows (not an episodic one such as PWIL's, whose rewards exist only for whole episodes).
    pub expert_in_batch: f64,
    /// With an off-policy learner: the reward model's policy samples are drawn from the replay
    /// buffer's newest this many rows (the learner's recent behaviour, as on-policy training sees
    /// it) instead of the whole buffer; 0 (default) is the whole buffer.
    pub policy_window: usize,
    /// The learner's reward is the reward model's raised to this power (1, the default: as it
    /// is). Below 1 it lifts the small rewards of rows far from the expert the most, giving the
    /// reward more slope there (AEIRL's 1/(1+e) becomes (1+e)^-p), and keeps positive rewards
    /// positive; it needs rewards >= 0. The reward model trains on its own form all the same.
    pub reward_power: f64,
    /// Running scaling of the learner's rewards ([`RewardNormalization`]): `none` (default),
    /// `scale` (divided by their running std) or `standardize` (minus the mean, too).
    pub reward_normalization: RewardNormalization,
    pub noise: NoiseConfig,
    pub bc: BcConfig,
    /// State-only imitation from a dataset that has actions: they are dropped once the
    /// demonstrations are loaded and noised, as if the file held none (a dataset without
    /// `actions` is state-only as it is). The reward model must then read no actions
    /// (`reward.input = "state-next-state"`, or PWIL's `reward.use_actions = false`), and nothing
    /// may clone them.
    pub observations_only: bool,
    /// With an off-policy learner: run the reward model's update on a second thread beside the
    /// learner's gradient steps (one run on two cores). The iteration's minibatches are drawn and
    /// relabelled first and the reward model's rows next, in the sequential order, so the result
    /// is the same bits as without it unless those rows read the policy: with SAC's matched
    /// exploration noise (`match_exploration_noise`), the expert's actions get the noise of the
    /// actor before the iteration's gradient steps rather than after them. Off by default (two
    /// runs on two cores gain nothing from it); refused for an on-policy learner (which overlaps
    /// its reward update with the next rollout whenever that gives the same bits) and for a
    /// reward model that reads log pi(a|s).
    pub overlap_reward_update: bool,
}

impl Default for ImitationConfig {
    fn default() -> Self {
        Self {
            mode: Mode::Reward,
            dataset: None,
            collect: None,
            episodes: None,
            episodes_seed: None,
            g_steps: 3,
            d_steps: 1,
            policy_buffer: 1,
            reward_batch: 1024,
            minibatches: Minibatches::Independent,
            match_exploration_noise: false,
            net_of_demonstration_noise: false,
            absorbing: false,
            expert_in_batch: 0.0,
            policy_window: 0,
            reward_power: 1.0,
            reward_normalization: RewardNormalization::None,
            noise: NoiseConfig::default(),
            bc: BcConfig::default(),
            observations_only: false,
            overlap_reward_update: false,
        }
    }
}

/// `[imitation.collect]`: the demonstrations as `aeirl expert collect` makes them, so a dataset too
/// large to ship is built where it is missing.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CollectRecipe {
    /// The expert policy's run folder or checkpoint (relative paths as for `dataset`).
    pub policy: PathBuf,
    /// Episodes of the policy's mode, seeded `seed`, `seed + 1`, ...
    pub episodes: usize,
    #[serde(default = "default_collect_seed")]
    pub seed: u64,
}

/// The first episode's seed of collected demonstrations (`aeirl expert collect --seed`), apart from
/// training's and evaluation's.
pub const COLLECT_SEED: u64 = 1000;

fn default_collect_seed() -> u64 {
    COLLECT_SEED
}

/// How minibatches are drawn (`imitation.minibatches`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Minibatches {
    #[default]
    Independent,
    Epochs,
}

/// Draws minibatches of row indices of a data set of `len` rows, as [`Minibatches`] says.
#[derive(Clone, Debug)]
pub struct RowSampler {
    len: usize,
    mode: Minibatches,
    order: Vec<usize>,
    next: usize,
}

impl RowSampler {
    pub fn new(len: usize, mode: Minibatches) -> Self {
        Self {
            len,
            mode,
            order: Vec::new(),
            next: 0,
        }
    }

    /// `n` row indices. `independent`: uniform with replacement. `epochs`: the next `n` rows of
    /// the current permutation, continuing in a fresh one when it runs out.
    pub fn draw(&mut self, n: usize, rng: &mut impl rand::Rng) -> Vec<usize> {
        match self.mode {
            Minibatches::Independent => sample_rows(self.len, n, rng),
            Minibatches::Epochs => {
                let mut rows = Vec::with_capacity(n);
                while rows.len() < n && self.len > 0 {
                    if self.next == self.order.len() {
                        self.order = shuffled(self.len, rng);
                        self.next = 0;
                    }
                    let take = (n - rows.len()).min(self.order.len() - self.next);
                    rows.extend_from_slice(&self.order[self.next..self.next + take]);
                    self.next += take;
                }
                rows
            }
        }
    }
}

/// I.i.d. Gaussian noise on every dimension of the expert observations and actions.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NoiseConfig {
    /// Standard deviation (0: clean demonstrations).
    pub sigma: f64,
    /// Per-task standard deviations by task id (`"Ant-v5" = 0.03`), over `sigma`.
    pub by_task: BTreeMap<String, f64>,
    /// The noise's own seed (default: the run's seed).
    pub seed: Option<u64>,
}

impl NoiseConfig {
    /// The standard deviation for a task.
    pub fn sigma_for(&self, task: &str) -> f64 {
        self.by_task.get(task).copied().unwrap_or(self.sigma)
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BcConfig {
    /// Iterations when behaviour cloning is the algorithm (`mode = "bc"`).
    pub iterations: usize,
    /// Iterations of behaviour cloning before adversarial training (0: start from scratch). The task
    /// files of Ant, HalfCheetah and Humanoid set 10_000, as the authors do.
    pub warm_start: usize,
    pub batch_size: usize,
    pub lr: f64,
    pub loss: CloningLoss,
    /// Evaluate every this many iterations in `mode = "bc"`.
    pub eval_every: usize,
    /// Train on the first this fraction of the transitions (the authors: 0.7, the rest held out).
    pub train_fraction: f64,
    /// Fit the policy's observation normaliser to the demonstrations before cloning. The authors do
    /// not: their policy clones raw observations (clipped to +-5) and the normaliser is fitted from
    /// the first policy update on.
    pub fit_normalizer: bool,
}

impl Default for BcConfig {
    fn default() -> Self {
        Self {
            iterations: 100_000,
            warm_start: 0,
            batch_size: 128,
            lr: 3e-4,
            loss: CloningLoss::Gaussian,
            eval_every: 10_000,
            train_fraction: 1.0,
            fit_normalizer: true,
        }
    }
}

impl ImitationConfig {
    /// What the learner makes of a learned reward: `reward_power` and `reward_normalization`.
    pub fn reward_shaping(&self) -> crate::reward_shaping::RewardShaping {
        crate::reward_shaping::RewardShaping {
            power: self.reward_power,
            normalization: self.reward_normalization,
        }
    }

    /// Checks every value's range; failures name the key.
    pub fn validate(&self) -> Result<()> {
        check::count("imitation.g_steps", self.g_steps as u64)?;
        check::count("imitation.d_steps", self.d_steps as u64)?;
        check::count("imitation.policy_buffer", self.policy_buffer as u64)?;
        check::count("imitation.reward_batch", self.reward_batch as u64)?;
        check::fraction("imitation.expert_in_batch", self.expert_in_batch)?;
        check::positive("imitation.reward_power", self.reward_power)?;
        if let Some(episodes) = self.episodes {
            check::count("imitation.episodes", episodes as u64)?;
        }
        if self.episodes_seed.is_some() && self.episodes.is_none() {
            check::fail(
                "imitation.episodes_seed",
                "chooses which imitation.episodes to keep; set imitation.episodes too".into(),
            )?;
        }
        check::non_negative("imitation.noise.sigma", self.noise.sigma)?;
        let tasks = aeirl_core::registry::kinds("env");
        for (task, sigma) in &self.noise.by_task {
            let key = format!("imitation.noise.by_task.{task}");
            check::non_negative(&key, *sigma)?;
            if !tasks.contains(task) {
                check::fail(
                    &key,
                    format!(
                        "`{task}` is not a task (a Gymnasium id, one of: {})",
                        tasks.join(", ")
                    ),
                )?;
            }
        }
        if let Some(recipe) = &self.collect {
            check::count("imitation.collect.episodes", recipe.episodes as u64)?;
            if self.dataset.is_none() {
                check::fail(
                    "imitation.collect",
                    "needs imitation.dataset: the file it makes and keeps".into(),
                )?;
            }
        }
        let bc = &self.bc;
        if self.mode == Mode::Bc {
            check::count("imitation.bc.iterations", bc.iterations as u64)?;
        }
        check::count("imitation.bc.batch_size", bc.batch_size as u64)?;
        check::learning_rate("imitation.bc.lr", bc.lr)?;
        check::count("imitation.bc.eval_every", bc.eval_every as u64)?;
        if !(bc.train_fraction > 0.0 && bc.train_fraction <= 1.0) {
            check::fail(
                "imitation.bc.train_fraction",
                format!("must lie in (0, 1], not {}", bc.train_fraction),
            )?;
        }
        Ok(())
    }

    /// Reads the demonstrations for a task: checked against the task, cut to `episodes`, noised.
    pub fn demonstrations(
        &self,
        spec: &EnvSpec,
        config_dir: &Path,
        run_seed: u64,
    ) -> Result<Dataset> {
        let Some(path) = &self.dataset else {
            bail!(
                "no demonstrations for {}: set imitation.dataset (e.g. --set imitation.dataset=data/hopper-expert-25.npz)",
                spec.id
            );
        };
        let file = resolve(path, config_dir);
        let mut data = Dataset::load(&file, Some(spec))
            .with_context(|| format!("imitation.dataset = {}", path.display()))?;
        if let Some(keep) = self.episodes {
            let spans = data.episodes();
            ensure!(
                keep <= spans.len(),
                "imitation.episodes = {keep}, but {} holds {} episodes",
                file.display(),
                spans.len()
            );
            match self.episodes_seed {
                None => data.truncate(spans[keep - 1].end),
                Some(seed) => data.keep_episodes(&episode_subset(spans.len(), keep, seed)),
            }
        }
        add_noise(
            &mut data,
            self.noise.sigma_for(&spec.id),
            self.noise.seed.unwrap_or(run_seed),
        );
        // After the noise, so that the states are those of the same run with actions.
        if self.observations_only {
            data.drop_actions();
        }
        if self.absorbing {
            data = crate::absorbing::dataset(&data);
        }
        Ok(data)
    }
}

/// A relative path as given if it exists from here, else under the project folder.
pub fn resolve(path: &Path, config_dir: &Path) -> PathBuf {
    if path.is_absolute() || path.exists() {
        return path.to_path_buf();
    }
    let root = config_dir.parent().unwrap_or(Path::new("."));
    let under_root = root.join(path);
    if under_root.exists() {
        under_root
    } else {
        path.to_path_buf()
    }
}

/// The std of the noise that brings demonstrated actions, which already carry i.i.d. noise of std
/// `demo_sigma`, to the policy's exploration std, per action dimension: sqrt(sigma_pi^2 - demo_sigma^2),
/// or 0 where the demonstrations are already the noisier.
pub fn matched_action_noise(policy_std: &[f32], demo_sigma: f64) -> Vec<f32> {
    policy_std
        .iter()
        .map(|&s| ((s as f64).powi(2) - demo_sigma.powi(2)).max(0.0).sqrt() as f32)
        .collect()
}

/// Adds i.i.d. N(0, sigma^2) noise to every observation and action entry (next observations get the
/// noise of the following row's observation within an episode, so the pairs stay consistent).
pub fn add_noise(data: &mut Dataset, sigma: f64, seed: u64) {
    if sigma == 0.0 {
        return;
    }
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed ^ 0x0015_e5eed);
    let normal = Normal::new(0.0, sigma).expect("sigma is finite and >= 0");
    let o = data.obs_dim;
    let mut noise_obs = vec![0f32; data.observations.len()];
    for x in noise_obs.iter_mut() {
        *x = normal.sample(&mut rng) as f32;
    }
    for a in data.actions.iter_mut() {
        *a += normal.sample(&mut rng) as f32;
    }
    for (x, e) in data.observations.iter_mut().zip(&noise_obs) {
        *x += e;
    }
    for span in data.episodes() {
        for i in span.start..span.end {
            let next = &mut data.next_observations[i * o..(i + 1) * o];
            if i + 1 < span.end {
                next.copy_from_slice(&data.observations[(i + 1) * o..(i + 2) * o]);
            } else {
                for x in next.iter_mut() {
                    *x += normal.sample(&mut rng) as f32;
                }
            }
        }
    }
}

/// `keep` of `0..episodes` drawn by `seed` (`imitation.episodes_seed`), ascending: the first
/// `keep` of one seeded shuffle, so the subsets of one seed are nested.
pub fn episode_subset(episodes: usize, keep: usize, seed: u64) -> Vec<usize> {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed ^ 0x0e91_50de);
    let mut chosen = shuffled(episodes, &mut rng);
    chosen.truncate(keep);
    chosen.sort_unstable();
    chosen
}

/// Draws `n` row indices of a dataset uniformly with replacement.
pub fn sample_rows(len: usize, n: usize, rng: &mut impl rand::Rng) -> Vec<usize> {
    (0..n).map(|_| rng.random_range(0..len)).collect()
}

/// A shuffled order of `0..len`.
pub fn shuffled(len: usize, rng: &mut impl rand::Rng) -> Vec<usize> {
    let mut v: Vec<usize> = (0..len).collect();
    v.shuffle(rng);
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matched_noise_tops_noisy_demonstrations_up_to_the_policy_std() {
        // Clean demonstrations get all of the policy's noise.
        assert_eq!(matched_action_noise(&[0.5, 1.0], 0.0), vec![0.5, 1.0]);
        // Noisy ones only the rest: 0.3^2 + 0.4^2 = 0.5^2.
        let topped = matched_action_noise(&[0.5], 0.3);
        assert!((topped[0] - 0.4).abs() < 1e-6, "{topped:?}");
        // None where the demonstrations are already noisier than the policy.
        assert_eq!(matched_action_noise(&[0.2], 0.3), vec![0.0]);
        // Drawn through `add_noise`, the two stages together have the policy's std.
        let mut data = Dataset {
            obs_dim: 1,
            act_dim: 1,
            observations: vec![0.0; 20_000],
            next_observations: vec![0.0; 20_000],
            actions: vec![0.0; 20_000],
            rewards: vec![0.0; 20_000],
            terminals: vec![false; 20_000],
            timeouts: vec![false; 20_000],
            ..Dataset::default()
        };
        add_noise(&mut data, 0.3, 1);
        let mut rng = rand_pcg::Pcg64::seed_from_u64(2);
        let total: Vec<f64> = data
            .actions
            .iter()
            .map(|&a| {
                let z: f32 = rand_distr::StandardNormal.sample(&mut rng);
                (a + topped[0] * z) as f64
            })
            .collect();
        let (_, sd) = aeirl_core::dataset::mean_std(&total);
        assert!((sd - 0.5).abs() < 0.01, "total std {sd}");
    }

    fn tiny() -> Dataset {
        let mut d = Dataset::new(2, 1);
        for ep in 0..3 {
            for t in 0..4 {
                let x = (ep * 10 + t) as f32;
                d.observations.extend([x, -x]);
                d.next_observations.extend([x + 1.0, -x - 1.0]);
                d.actions.push(x / 10.0);
                d.rewards.push(1.0);
                d.terminals.push(false);
                d.timeouts.push(t == 3);
            }
        }
        d
    }

    #[test]
    fn noise_is_seeded_centred_and_keeps_pairs_consistent() {
        let clean = tiny();
        let (mut a, mut b, mut c) = (clean.clone(), clean.clone(), clean.clone());
        add_noise(&mut a, 0.3, 7);
        add_noise(&mut b, 0.3, 7);
        add_noise(&mut c, 0.3, 8);
        assert_eq!(a, b, "same seed, same noise");
        assert_ne!(a, c, "another seed, other noise");
        // next_observations[i] == observations[i + 1] inside an episode.
        for i in [0usize, 1, 2, 4, 5, 6] {
            assert_eq!(
                a.next_observations[i * 2..i * 2 + 2],
                a.observations[(i + 1) * 2..(i + 2) * 2]
            );
        }
        let mut big = Dataset::new(1, 1);
        big.observations = vec![0.0; 20_000];
        big.next_observations = vec![0.0; 20_000];
        big.actions = vec![0.0; 20_000];
        big.terminals = vec![false; 20_000];
        big.timeouts = vec![false; 20_000];
        big.rewards = vec![0.0; 20_000];
        add_noise(&mut big, 0.3, 1);
        let n = big.actions.len() as f64;
        let mean = big.actions.iter().map(|&x| x as f64).sum::<f64>() / n;
        let var = big
            .actions
            .iter()
            .map(|&x| (x as f64 - mean).powi(2))
            .sum::<f64>()
            / n;
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var.sqrt() - 0.3).abs() < 0.01, "std {}", var.sqrt());
        let mut same = clean.clone();
        add_noise(&mut same, 0.0, 1);
        assert_eq!(same, clean, "sigma 0 leaves the data alone");
    }

    #[test]
    fn a_named_episode_subset_is_seeded_nested_and_in_order() {
        let four = episode_subset(25, 4, 7);
        assert_eq!(
            four,
            episode_subset(25, 4, 7),
            "the same seed, the same episodes"
        );
        assert_ne!(four, episode_subset(25, 4, 8), "another seed, others");
        assert!(four.windows(2).all(|w| w[0] < w[1]) && four.iter().all(|&e| e < 25));
        let sixteen = episode_subset(25, 16, 7);
        assert!(
            four.iter().all(|e| sixteen.contains(e)),
            "{four:?} in {sixteen:?}"
        );
        assert!(episode_subset(25, 1, 7).iter().all(|e| four.contains(e)));
        assert_eq!(episode_subset(25, 25, 7), (0..25).collect::<Vec<_>>());
        assert_ne!(four, vec![0, 1, 2, 3], "not the first four");
    }

    #[test]
    fn epochs_visit_every_row_once_before_any_row_again() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(1);
        let mut sampler = RowSampler::new(10, Minibatches::Epochs);
        // Batches of 4 over 10 rows: the third batch crosses into the second epoch.
        let rows: Vec<usize> = (0..5).flat_map(|_| sampler.draw(4, &mut rng)).collect();
        for epoch in rows.chunks(10) {
            let mut seen = epoch.to_vec();
            seen.sort();
            assert_eq!(seen, (0..10).collect::<Vec<_>>(), "{rows:?}");
        }
        assert_ne!(rows[..10], rows[10..], "reshuffled per epoch");
        // Independent draws repeat rows within an epoch's worth.
        let mut uniform = RowSampler::new(10, Minibatches::Independent);
        let drawn = uniform.draw(10, &mut rng);
        let mut unique = drawn.clone();
        unique.sort();
        unique.dedup();
        assert!(unique.len() < 10, "{drawn:?}");
    }

    #[test]
    fn per_task_sigma_overrides_the_default() {
        let noise = NoiseConfig {
            sigma: 0.3,
            by_task: [("Ant-v5".to_string(), 0.03)].into_iter().collect(),
            seed: None,
        };
        assert_eq!(noise.sigma_for("Ant-v5"), 0.03);
        assert_eq!(noise.sigma_for("Hopper-v5"), 0.3);
    }

    #[test]
    fn schedule_errors_name_the_key() {
        let bad = ImitationConfig {
            g_steps: 0,
            ..ImitationConfig::default()
        };
        assert!(
            bad.validate()
                .unwrap_err()
                .to_string()
                .contains("imitation.g_steps")
        );
        let bad = ImitationConfig {
            noise: NoiseConfig {
                sigma: -1.0,
                ..NoiseConfig::default()
            },
            ..ImitationConfig::default()
        };
        assert!(
            bad.validate()
                .unwrap_err()
                .to_string()
                .contains("imitation.noise.sigma")
        );
        let recipe = CollectRecipe {
            policy: "data/experts/humanoid/best".into(),
            episodes: 0,
            seed: 0,
        };
        let bad = ImitationConfig {
            dataset: Some("data/humanoid-expert-320.npz".into()),
            collect: Some(recipe.clone()),
            ..ImitationConfig::default()
        };
        let err = bad.validate().unwrap_err().to_string();
        assert!(err.contains("imitation.collect.episodes"), "{err}");
        let bad = ImitationConfig {
            collect: Some(CollectRecipe {
                episodes: 320,
                ..recipe
            }),
            ..ImitationConfig::default()
        };
        let err = bad.validate().unwrap_err().to_string();
        assert!(
            err.contains("imitation.collect") && err.contains("imitation.dataset"),
            "{err}"
        );
    }
}
