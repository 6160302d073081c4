//! The machinery every task shares (Gymnasium's `MujocoEnv`): model loading, frame skip, reset noise,
//! state access. A task supplies its observation, reward and termination through [`Task`].

// Unsafe code here: MuJoCo's log handler is set through its C API.
#![allow(unsafe_code)]

use aeirl_core::{BoxSpace, EnvSpec, Environment, SimState, Step};
use anyhow::{Context, Result, ensure};
use mujoco_rs::prelude::*;
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;
use std::path::PathBuf;
use std::sync::Arc;

pub type Data = MjData<Arc<MjModel>>;

/// How reset noise is drawn for qvel (qpos always gets U(-s, s)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum VelocityNoise {
    /// init_qvel + U(-s, s)
    Uniform,
    /// init_qvel + s * N(0, 1)
    Normal,
}

/// What one task defines on top of the shared machinery.
pub trait Task: Send + 'static {
    /// The Gymnasium id, e.g. `Hopper-v5`.
    const ID: &'static str;
    /// The bundled Gymnasium model file.
    const XML: &'static str;
    const VELOCITY_NOISE: VelocityNoise;

    fn frame_skip(&self) -> usize;
    fn reset_noise_scale(&self) -> f64;
    /// A user's model file instead of the bundled one.
    fn xml_file(&self) -> Option<&PathBuf>;
    /// The same options on the bundled model (no `xml_file`).
    fn bundled(&self) -> Self
    where
        Self: Sized;
    /// The (x, y) position whose change gives the velocity terms of the reward.
    fn position(&self, data: &Data) -> [f64; 2];
    /// Appends the observation to `out`.
    fn observe(&self, data: &Data, out: &mut Vec<f64>);
    /// Reward and `terminated`, given the velocity and the action as passed to `step`.
    fn reward(&self, data: &Data, velocity: [f64; 2], action: &[f32], obs: &[f64]) -> (f64, bool);
}

/// A Gymnasium MuJoCo task (without the time limit, which `TimeLimit` adds).
pub struct MujocoEnv<T: Task> {
    task: T,
    data: Data,
    spec: EnvSpec,
    init_qpos: Vec<f64>,
    init_qvel: Vec<f64>,
    dt: f64,
    rng: rand_pcg::Pcg64,
    obs: Vec<f64>,
}

/// Sends MuJoCo's messages (warnings such as "Nan, Inf or huge value in QACC") to `tracing` instead of
/// stdout and `MUJOCO_LOG.TXT`. Runs once, before the first model is loaded.
pub fn init_logging() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    fn forward(message: &MjLogMessage) {
        let text = message.subject();
        // Gymnasium's half_cheetah.xml uses the deprecated `settotalmass`; MuJoCo warns on every load.
        if text.contains("'settotalmass' is deprecated") {
            tracing::debug!(target: "mujoco", "{text}");
            return;
        }
        match message.level() {
            MjtLogLevel::mjLOG_ERROR => tracing::error!(target: "mujoco", "{text}"),
            MjtLogLevel::mjLOG_WARNING => tracing::warn!(target: "mujoco", "{text}"),
            MjtLogLevel::mjLOG_INFO => tracing::debug!(target: "mujoco", "{text}"),
            _ => tracing::debug!(target: "mujoco", "{text}"),
        }
    }
    // SAFETY: models are loaded on the calling thread, and this runs before the first one is.
    ONCE.call_once(|| unsafe { mujoco_rs::logging::set_log_handler(forward) });
}

impl<T: Task> MujocoEnv<T> {
    pub fn new(task: T) -> Result<Self> {
        init_logging();
        let model = match task.xml_file() {
            Some(path) => MjModel::from_xml(path)
                .map_err(|e| anyhow::anyhow!("{e}"))
                .with_context(|| format!("{}: cannot load model {}", T::ID, path.display()))?,
            None => MjModel::from_xml_string(
                crate::assets::xml(T::XML).expect("every task's model is bundled"),
            )
            .map_err(|e| anyhow::anyhow!("{e}"))
            .with_context(|| format!("{}: cannot load the bundled {}", T::ID, T::XML))?,
        };
        ensure!(
            task.frame_skip() >= 1,
            "{}: frame_skip must be at least 1",
            T::ID
        );
        let model = Arc::new(model);
        let data = MjData::new(model.clone());
        let dt = model.ffi().opt.timestep * task.frame_skip() as f64;
        let (low, high): (Vec<f64>, Vec<f64>) = model
            .actuator_ctrlrange()
            .iter()
            // Gymnasium's action space is float32.
            .map(|r| (r[0] as f32 as f64, r[1] as f32 as f64))
            .unzip();
        let init_qpos = data.qpos().to_vec();
        let init_qvel = data.qvel().to_vec();
        let mut env = Self {
            task,
            data,
            spec: EnvSpec {
                id: T::ID.into(),
                observation_space: BoxSpace::unbounded(0),
                action_space: BoxSpace::new(low, high),
                max_episode_steps: None,
            },
            init_qpos,
            init_qvel,
            dt,
            rng: rand_pcg::Pcg64::seed_from_u64(0),
            obs: Vec::new(),
        };
        let dim = env.observe().len();
        env.spec.observation_space = BoxSpace::unbounded(dim);
        if let Some(path) = env.task.xml_file() {
            // A user's model must be a model of this task: runs, datasets and checkpoints carry
            // the task's id, and the task's observation and action sizes with it.
            let reference = MujocoEnv::new(env.task.bundled())?;
            let (obs, act) = (
                reference.spec.observation_space.dim(),
                reference.spec.action_space.dim(),
            );
            let act_here = env.spec.action_space.dim();
            ensure!(
                dim == obs && act_here == act,
                "env.xml_file: {} gives {dim}-d observations and {act_here}-d actions, but {} has {obs} and {act}: a model of this task must keep its joints and actuators",
                path.display(),
                T::ID
            );
        }
        Ok(env)
    }

    pub fn data(&self) -> &Data {
        &self.data
    }

    /// Seconds of simulated time per step.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    fn observe(&mut self) -> Vec<f64> {
        self.obs.clear();
        self.task.observe(&self.data, &mut self.obs);
        self.obs.clone()
    }

    /// Gymnasium's `set_state`: write qpos and qvel, then `mj_forward`.
    fn set_state(&mut self, qpos: &[f64], qvel: &[f64]) {
        self.data.qpos_mut().copy_from_slice(qpos);
        self.data.qvel_mut().copy_from_slice(qvel);
        self.data.forward();
    }
}

impl<T: Task> Environment for MujocoEnv<T> {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    fn reset(&mut self, seed: Option<u64>) -> Vec<f64> {
        if let Some(seed) = seed {
            self.rng = rand_pcg::Pcg64::seed_from_u64(seed);
        }
        self.data.reset();
        let s = self.task.reset_noise_scale();
        let uniform = |rng: &mut rand_pcg::Pcg64| {
            if s > 0.0 {
                rng.random_range(-s..s)
            } else {
                0.0
            }
        };
        let qpos: Vec<f64> = self
            .init_qpos
            .iter()
            .map(|q| q + uniform(&mut self.rng))
            .collect();
        let qvel: Vec<f64> = match T::VELOCITY_NOISE {
            VelocityNoise::Uniform => self
                .init_qvel
                .iter()
                .map(|v| v + uniform(&mut self.rng))
                .collect(),
            VelocityNoise::Normal => self
                .init_qvel
                .iter()
                .map(|v| v + s * self.rng.sample::<f64, _>(StandardNormal))
                .collect(),
        };
        self.set_state(&qpos, &qvel);
        self.observe()
    }

    fn step(&mut self, action: &[f32]) -> Step {
        assert_eq!(
            action.len(),
            self.spec.action_space.dim(),
            "{}: action length",
            T::ID
        );
        let before = self.task.position(&self.data);
        for (c, &a) in self.data.ctrl_mut().iter_mut().zip(action) {
            *c = a as f64;
        }
        for _ in 0..self.task.frame_skip() {
            self.data.step();
        }
        self.data.rne_post_constraint();
        let after = self.task.position(&self.data);
        let velocity = [
            (after[0] - before[0]) / self.dt,
            (after[1] - before[1]) / self.dt,
        ];
        let observation = self.observe();
        let (reward, terminated) = self.task.reward(&self.data, velocity, action, &observation);
        Step {
            observation,
            reward,
            terminated,
            truncated: false,
        }
    }

    fn sim_state(&self) -> Option<SimState> {
        Some(SimState {
            qpos: self.data.qpos().to_vec(),
            qvel: self.data.qvel().to_vec(),
        })
    }

    fn set_sim_state(&mut self, state: &SimState) -> Result<Vec<f64>> {
        ensure!(
            state.qpos.len() == self.init_qpos.len() && state.qvel.len() == self.init_qvel.len(),
            "{}: state has {} qpos and {} qvel values, the model {} and {}",
            T::ID,
            state.qpos.len(),
            state.qvel.len(),
            self.init_qpos.len(),
            self.init_qvel.len()
        );
        self.data.reset();
        self.set_state(&state.qpos, &state.qvel);
        Ok(self.observe())
    }
}

/// `weight * np.sum(np.square(action))` as Gymnasium computes it on a float32 action under NumPy 2:
/// squares, NumPy's pairwise sum and the product all in float32.
pub fn ctrl_cost_f32(weight: f64, action: &[f32]) -> f64 {
    let squares: Vec<f32> = action.iter().map(|a| a * a).collect();
    (weight as f32 * (0.0 + pairwise_sum(&squares))) as f64
}

/// NumPy's pairwise summation (`pairwise_sum` in `loops_utils.h`), which `np.sum` uses on a contiguous
/// array; it differs from a plain loop in the last bits once there are 8 or more terms.
pub fn pairwise_sum<F>(a: &[F]) -> F
where
    F: Copy + std::ops::Add<Output = F> + Default,
{
    let n = a.len();
    if n < 8 {
        let mut res = F::default();
        for &x in a {
            res = res + x;
        }
        res
    } else if n <= 128 {
        let mut r = [F::default(); 8];
        r.copy_from_slice(&a[..8]);
        let mut i = 8;
        while i < n - n % 8 {
            for j in 0..8 {
                r[j] = r[j] + a[i + j];
            }
            i += 8;
        }
        let mut res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        for &x in &a[i..] {
            res = res + x;
        }
        res
    } else {
        let mut half = n / 2;
        half -= half % 8;
        pairwise_sum(&a[..half]) + pairwise_sum(&a[half..])
    }
}

/// `np.sum(np.square(x))` in float64.
pub fn sum_of_squares(x: impl IntoIterator<Item = f64>) -> f64 {
    let squares: Vec<f64> = x.into_iter().map(|v| v * v).collect();
    0.0 + pairwise_sum(&squares)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pairwise_sum_matches_numpy_order() {
        let a: Vec<f32> = (0..16)
            .map(|i| 1.0 + i as f32 * 1.3e-7 + (i % 3) as f32 * 3e-8)
            .collect();
        let tree = |r: &[f32]| ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        // 16 terms: the second block is added into the 8 accumulators, then the tree.
        let r: Vec<f32> = (0..8).map(|j| a[j] + a[8 + j]).collect();
        assert_eq!(pairwise_sum(&a), tree(&r));
        // 13 terms: the tree of the first 8, then the rest one by one.
        let mut expected = tree(&a[..8]);
        for &x in &a[8..13] {
            expected += x;
        }
        assert_eq!(pairwise_sum(&a[..13]), expected);
        // Fewer than 8: a plain loop.
        assert_eq!(pairwise_sum(&a[..3]), (a[0] + a[1]) + a[2]);
    }
}
