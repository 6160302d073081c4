//! Demonstration datasets: the project's `.npz` format, with D4RL's key names.
//!
//! | key | shape | dtype |
//! |---|---|---|
//! | `observations`, `next_observations` | (N, obs_dim) | float32 (float64 accepted) |
//! | `actions` | (N, act_dim) | float32 (float64 accepted); absent in state-only demonstrations |
//! | `rewards` | (N,) | float32 |
//! | `terminals`, `timeouts` | (N,) | bool |
//! | `infos/qpos`, `infos/qvel` | (N, nq), (N, nv) | float64, the simulator state before each step (MuJoCo tasks) |
//! | `metadata/env_id`, `metadata/policy` | () | str |
//! | `metadata/seed`, `metadata/num_episodes` | () | int64 |
//! | `metadata/episode_returns` | (E,) | float64 |
//!
//! Episodes end at `terminals | timeouts`. Reading validates shapes, finiteness and the task. A
//! dataset without `actions` (states only: motion capture, another body's logs) loads with
//! `act_dim` 0 ([`Dataset::has_actions`]); what needs the expert's actions says so when it meets one.

use crate::env::EnvSpec;
use crate::npz::{self, Array, Arrays, Data};
use anyhow::{Context, Result, bail, ensure};
use std::path::Path;

/// Where a dataset came from: its `metadata/` keys (each empty or 0 when the file lacks it).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Metadata {
    /// The task's Gymnasium id, e.g. `Hopper-v5` (empty: unknown, and not checked on load).
    pub env_id: String,
    /// What acted: a policy's name or path.
    pub policy: String,
    /// The reset seed of the first episode (episode `i` is reset with `seed + i`).
    pub seed: i64,
    /// The number of episodes recorded.
    pub num_episodes: usize,
    /// Each episode's environment return, as the recorder summed it in float64.
    pub episode_returns: Vec<f64>,
}

/// Transitions laid end to end, row-major.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Dataset {
    /// Observation dimensions (the columns of `observations` and `next_observations`).
    pub obs_dim: usize,
    /// Action dimensions (the columns of `actions`); 0 for state-only demonstrations.
    pub act_dim: usize,
    /// (len, obs_dim): the observation each step starts from.
    pub observations: Vec<f32>,
    /// (len, obs_dim): the observation each step leads to (at an episode's end, its last one).
    pub next_observations: Vec<f32>,
    /// (len, act_dim): the action of each step.
    pub actions: Vec<f32>,
    /// The environment's reward of each step.
    pub rewards: Vec<f32>,
    /// Whether each step ends its episode in a terminal state.
    pub terminals: Vec<bool>,
    /// Whether each step ends its episode at the time limit (not a terminal state).
    pub timeouts: Vec<bool>,
    /// Simulator positions before each step, if recorded: `nq` and the (len, nq) values.
    pub qpos: Option<(usize, Vec<f64>)>,
    /// Simulator velocities before each step, if recorded: `nv` and the (len, nv) values.
    pub qvel: Option<(usize, Vec<f64>)>,
    /// Where the data came from (the `metadata/` keys).
    pub metadata: Metadata,
}

/// Episode counts and sums by how the episodes end ([`Dataset::endings`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Endings {
    /// Episodes whose last step terminates.
    pub terminated: usize,
    /// Their steps, summed.
    pub terminated_steps: usize,
    /// Their returns, summed.
    pub terminated_return: f64,
    /// The other episodes (time limit, or an unfinished tail).
    pub other: usize,
    /// Their returns, summed.
    pub other_return: f64,
}

impl std::fmt::Display for Endings {
    /// "3 of 320 episodes terminate (439.0 steps, return 2353.5 on average); the other 317 average 5417.5".
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mean = |sum: f64, n: usize| sum / n.max(1) as f64;
        write!(
            f,
            "{} of {} episodes terminate",
            self.terminated,
            self.terminated + self.other
        )?;
        if self.terminated > 0 {
            write!(
                f,
                " ({:.1} steps, return {:.1} on average)",
                mean(self.terminated_steps as f64, self.terminated),
                mean(self.terminated_return, self.terminated)
            )?;
        }
        if self.other > 0 && self.terminated > 0 {
            write!(
                f,
                "; the other {} average {:.1}",
                self.other,
                mean(self.other_return, self.other)
            )?;
        }
        Ok(())
    }
}

/// One episode's row range in a dataset.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpisodeSpan {
    /// The episode's first row.
    pub start: usize,
    /// One past its last row.
    pub end: usize,
}

impl Dataset {
    /// An empty dataset of these dimensions, without simulator states or metadata.
    pub fn new(obs_dim: usize, act_dim: usize) -> Self {
        Self {
            obs_dim,
            act_dim,
            ..Self::default()
        }
    }

    /// Whether it records the actions taken (else it holds states only: `act_dim` 0).
    pub fn has_actions(&self) -> bool {
        self.act_dim > 0
    }

    /// Forgets the actions, as if the file held none (state-only imitation from a dataset that has
    /// them: whatever still reads them then fails, naming the need).
    pub fn drop_actions(&mut self) {
        self.act_dim = 0;
        self.actions = Vec::new();
    }

    /// The number of transitions (rows).
    pub fn len(&self) -> usize {
        self.rewards.len()
    }

    /// Whether it holds no transitions.
    pub fn is_empty(&self) -> bool {
        self.rewards.is_empty()
    }

    /// Keeps the first `rows` transitions (and the episode metadata of the episodes kept).
    pub fn truncate(&mut self, rows: usize) {
        if rows >= self.len() {
            return;
        }
        self.observations.truncate(rows * self.obs_dim);
        self.next_observations.truncate(rows * self.obs_dim);
        self.actions.truncate(rows * self.act_dim);
        self.rewards.truncate(rows);
        self.terminals.truncate(rows);
        self.timeouts.truncate(rows);
        for (width, values) in [&mut self.qpos, &mut self.qvel].into_iter().flatten() {
            values.truncate(rows * *width);
        }
        let episodes = self.episodes().len();
        self.metadata.num_episodes = episodes;
        self.metadata.episode_returns.truncate(episodes);
    }

    /// Keeps only the episodes at `which` (indices into [`Dataset::episodes`], in that order), with
    /// their recorded returns. The episodes' reset seeds are then no longer `metadata.seed + i`:
    /// the choice is the caller's to name (`imitation.episodes_seed`).
    pub fn keep_episodes(&mut self, which: &[usize]) {
        let spans = self.episodes();
        fn gather<T: Clone>(
            values: &[T],
            width: usize,
            spans: &[EpisodeSpan],
            which: &[usize],
        ) -> Vec<T> {
            which
                .iter()
                .flat_map(|&e| {
                    values[spans[e].start * width..spans[e].end * width]
                        .iter()
                        .cloned()
                })
                .collect()
        }
        let (o, a) = (self.obs_dim, self.act_dim);
        self.observations = gather(&self.observations, o, &spans, which);
        self.next_observations = gather(&self.next_observations, o, &spans, which);
        self.actions = gather(&self.actions, a, &spans, which);
        self.rewards = gather(&self.rewards, 1, &spans, which);
        self.terminals = gather(&self.terminals, 1, &spans, which);
        self.timeouts = gather(&self.timeouts, 1, &spans, which);
        for (width, values) in [&mut self.qpos, &mut self.qvel].into_iter().flatten() {
            *values = gather(values, *width, &spans, which);
        }
        let returns = &self.metadata.episode_returns;
        if returns.len() == spans.len() {
            self.metadata.episode_returns = which.iter().map(|&e| returns[e]).collect();
        }
        self.metadata.num_episodes = which.len();
    }

    /// Appends one transition. Panics if `state`'s widths differ from the first row's (rows of
    /// one task have one width).
    #[allow(clippy::too_many_arguments)]
    pub fn push(
        &mut self,
        obs: &[f64],
        action: &[f32],
        reward: f64,
        next_obs: &[f64],
        terminal: bool,
        timeout: bool,
        state: Option<(&[f64], &[f64])>,
    ) {
        self.observations.extend(obs.iter().map(|&x| x as f32));
        self.actions.extend_from_slice(action);
        self.rewards.push(reward as f32);
        self.next_observations
            .extend(next_obs.iter().map(|&x| x as f32));
        self.terminals.push(terminal);
        self.timeouts.push(timeout);
        if let Some((qpos, qvel)) = state {
            let (nq, q) = self.qpos.get_or_insert_with(|| (qpos.len(), Vec::new()));
            assert_eq!(*nq, qpos.len(), "qpos width differs from the first row's");
            q.extend_from_slice(qpos);
            let (nv, v) = self.qvel.get_or_insert_with(|| (qvel.len(), Vec::new()));
            assert_eq!(*nv, qvel.len(), "qvel width differs from the first row's");
            v.extend_from_slice(qvel);
        }
    }

    /// Episode boundaries (an unfinished tail counts as an episode).
    pub fn episodes(&self) -> Vec<EpisodeSpan> {
        let mut spans = Vec::new();
        let mut start = 0;
        for i in 0..self.len() {
            if self.terminals[i] || self.timeouts[i] {
                spans.push(EpisodeSpan { start, end: i + 1 });
                start = i + 1;
            }
        }
        if start < self.len() {
            spans.push(EpisodeSpan {
                start,
                end: self.len(),
            });
        }
        spans
    }

    /// The sum of rewards of each episode (from the `rewards` column).
    pub fn episode_returns(&self) -> Vec<f64> {
        self.episodes()
            .iter()
            .map(|s| self.rewards[s.start..s.end].iter().map(|&r| r as f64).sum())
            .collect()
    }

    /// How the episodes end: those whose last step is a termination (a fall, on the locomotion
    /// tasks) against those cut by the time limit or the file's end.
    pub fn endings(&self) -> Endings {
        let mut e = Endings::default();
        for (span, ret) in self.episodes().iter().zip(self.episode_returns()) {
            if self.terminals[span.end - 1] {
                e.terminated += 1;
                e.terminated_steps += span.end - span.start;
                e.terminated_return += ret;
            } else {
                e.other += 1;
                e.other_return += ret;
            }
        }
        e
    }

    /// The dataset as the named arrays of the `.npz` format (the table above).
    pub fn to_arrays(&self) -> Arrays {
        let n = self.len();
        let mut a = Arrays::new();
        a.insert(
            "observations".into(),
            Array::f32(vec![n, self.obs_dim], self.observations.clone()),
        );
        a.insert(
            "next_observations".into(),
            Array::f32(vec![n, self.obs_dim], self.next_observations.clone()),
        );
        if self.has_actions() {
            a.insert(
                "actions".into(),
                Array::f32(vec![n, self.act_dim], self.actions.clone()),
            );
        }
        a.insert("rewards".into(), Array::f32(vec![n], self.rewards.clone()));
        a.insert(
            "terminals".into(),
            Array::bool(vec![n], self.terminals.clone()),
        );
        a.insert(
            "timeouts".into(),
            Array::bool(vec![n], self.timeouts.clone()),
        );
        if let Some((nq, q)) = &self.qpos {
            a.insert("infos/qpos".into(), Array::f64(vec![n, *nq], q.clone()));
        }
        if let Some((nv, v)) = &self.qvel {
            a.insert("infos/qvel".into(), Array::f64(vec![n, *nv], v.clone()));
        }
        let m = &self.metadata;
        a.insert("metadata/env_id".into(), Array::string(&m.env_id));
        a.insert("metadata/policy".into(), Array::string(&m.policy));
        a.insert("metadata/seed".into(), Array::scalar_i64(m.seed));
        a.insert(
            "metadata/num_episodes".into(),
            Array::scalar_i64(m.num_episodes as i64),
        );
        a.insert(
            "metadata/episode_returns".into(),
            Array::f64(vec![m.episode_returns.len()], m.episode_returns.clone()),
        );
        a
    }

    /// Writes the dataset to `path` as this project's `.npz`, atomically.
    pub fn save(&self, path: &Path) -> Result<()> {
        npz::write_npz(path, &self.to_arrays())
    }

    /// Reads and validates a dataset; with `spec`, also checks that it belongs to that task. The
    /// format comes from the path: a Minari dataset folder or an HDF5 file (Minari or D4RL layout,
    /// see [`crate::hdf5`]), else this project's `.npz`.
    pub fn load(path: &Path, spec: Option<&EnvSpec>) -> Result<Self> {
        let arrays = if path.is_dir() || crate::hdf5::is_hdf5(path) {
            crate::hdf5::read(path)
                .with_context(|| format!("invalid dataset {}", path.display()))?
        } else {
            npz::read_npz_keys(path, is_dataset_key)?
        };
        Self::from_arrays(&arrays, spec)
            .with_context(|| format!("invalid dataset {}", path.display()))
    }

    /// Validates named arrays (an `.npz`'s, or what [`crate::hdf5::read`] makes of an HDF5 file) into a
    /// dataset; with `spec`, also checks that it belongs to that task. An error names the offending key.
    pub fn from_arrays(a: &Arrays, spec: Option<&EnvSpec>) -> Result<Self> {
        let get = |key: &str| -> Result<&Array> {
            let arr = a.get(key).with_context(|| {
                format!(
                    "missing key `{key}` (found: {})",
                    a.keys().cloned().collect::<Vec<_>>().join(", ")
                )
            })?;
            let declared = arr.shape.iter().try_fold(1usize, |n, &d| n.checked_mul(d));
            ensure!(
                declared == Some(arr.len()),
                "`{key}` declares shape {:?} but holds {} values",
                arr.shape,
                arr.len()
            );
            Ok(arr)
        };
        let obs = get("observations")?;
        ensure!(
            obs.shape.len() == 2,
            "`observations` must be 2-D (N, obs_dim), found shape {:?}",
            obs.shape
        );
        let (n, obs_dim) = (obs.shape[0], obs.shape[1]);
        ensure!(
            n >= 1,
            "it holds no transitions (`observations` has 0 rows)"
        );
        ensure!(obs_dim >= 1, "`observations` has 0 columns");
        let matrix = |key: &str, cols: Option<usize>| -> Result<(usize, &Array)> {
            let arr = get(key)?;
            ensure!(
                arr.shape.len() == 2 && arr.shape[0] == n,
                "`{key}` has shape {:?}, expected ({n}, ..) like `observations`",
                arr.shape
            );
            if let Some(c) = cols {
                ensure!(
                    arr.shape[1] == c,
                    "`{key}` has {} columns, expected {c}",
                    arr.shape[1]
                );
            }
            Ok((arr.shape[1], arr))
        };
        // Learning data: float32, finite once in float32 (a float64 beyond its range is not).
        let floats = |key: &str, arr: &Array| -> Result<Vec<f32>> {
            let v = arr.to_f32().with_context(|| format!("`{key}`"))?;
            finite(key, &v, arr.shape.get(1).copied().unwrap_or(1))?;
            Ok(v)
        };
        let column = |key: &str| -> Result<&Array> {
            let arr = get(key)?;
            ensure!(
                arr.shape == [n],
                "`{key}` has shape {:?}, expected ({n},)",
                arr.shape
            );
            Ok(arr)
        };
        let (_, o) = matrix("observations", None)?;
        let observations = floats("observations", o)?;
        let (_, o) = matrix("next_observations", Some(obs_dim))?;
        let next_observations = floats("next_observations", o)?;
        // No `actions`: states only (act_dim 0).
        let (act_dim, actions) = match a.contains_key("actions") {
            true => {
                let (act_dim, o) = matrix("actions", None)?;
                ensure!(act_dim >= 1, "`actions` has 0 columns");
                (act_dim, floats("actions", o)?)
            }
            false => (0, Vec::new()),
        };
        let rewards = floats("rewards", column("rewards")?)?;
        let terminals = flags("terminals", column("terminals")?)?;
        let timeouts = flags("timeouts", column("timeouts")?)?;
        // Simulator states: float64, as the simulator keeps them.
        let state = |key: &str| -> Result<Option<(usize, Vec<f64>)>> {
            if !a.contains_key(key) {
                return Ok(None);
            }
            let (cols, arr) = matrix(key, None)?;
            let v = arr.to_f64().with_context(|| format!("`{key}`"))?;
            finite(key, &v, cols)?;
            Ok(Some((cols, v)))
        };
        let qpos = state("infos/qpos")?;
        let qvel = state("infos/qvel")?;

        // Metadata is optional, but what is there must be what it says it is.
        let text = |key: &str| -> Result<String> {
            match a.get(key) {
                None => Ok(String::new()),
                Some(x) => x
                    .as_str()
                    .map(str::to_string)
                    .with_context(|| format!("`{key}` is {}, not a string", x.dtype())),
            }
        };
        let int = |key: &str| -> Result<i64> {
            let Some(x) = a.get(key) else { return Ok(0) };
            match &x.data {
                Data::I64(v) if v.len() == 1 => return Ok(v[0]),
                Data::I32(v) if v.len() == 1 => return Ok(v[0] as i64),
                _ => {}
            }
            let v = x
                .to_f64()
                .ok()
                .filter(|v| v.len() == 1 && v[0].fract() == 0.0 && v[0].abs() < 9.0e15)
                .with_context(|| format!("`{key}` is not one integer (shape {:?})", x.shape))?;
            Ok(v[0] as i64)
        };
        let num_episodes = int("metadata/num_episodes")?;
        ensure!(
            num_episodes >= 0,
            "`metadata/num_episodes` is {num_episodes}"
        );
        let episode_returns = a
            .get("metadata/episode_returns")
            .map(|x| x.to_f64())
            .transpose()
            .context("`metadata/episode_returns`")?
            .unwrap_or_default();
        let metadata = Metadata {
            env_id: text("metadata/env_id")?,
            policy: text("metadata/policy")?,
            seed: int("metadata/seed")?,
            num_episodes: num_episodes as usize,
            episode_returns,
        };

        if let Some(spec) = spec {
            if !metadata.env_id.is_empty() && metadata.env_id != spec.id {
                bail!(
                    "it was recorded on {} but the task is {}",
                    metadata.env_id,
                    spec.id
                );
            }
            ensure!(
                obs_dim == spec.observation_space.dim(),
                "observations have {obs_dim} dimensions but {} has {}",
                spec.id,
                spec.observation_space.dim()
            );
            ensure!(
                act_dim == 0 || act_dim == spec.action_space.dim(),
                "actions have {act_dim} dimensions but {} has {}",
                spec.id,
                spec.action_space.dim()
            );
        }

        Ok(Self {
            obs_dim,
            act_dim,
            observations,
            next_observations,
            actions,
            rewards,
            terminals,
            timeouts,
            qpos,
            qvel,
            metadata,
        })
    }
}

/// A flag column: booleans, or numbers that are each 0 or 1.
fn flags(key: &str, arr: &Array) -> Result<Vec<bool>> {
    if let Data::Bool(v) = &arr.data {
        return Ok(v.clone());
    }
    let v = arr
        .to_f64()
        .with_context(|| format!("`{key}` is {}, not flags", arr.dtype()))?;
    if let Some(i) = v.iter().position(|&x| x != 0.0 && x != 1.0) {
        bail!(
            "`{key}` holds {} at row {i}; a flag is true/false or 1/0",
            v[i]
        );
    }
    Ok(v.into_iter().map(|x| x == 1.0).collect())
}

/// Whether an archive member is one a dataset reads (the others are not decoded).
pub fn is_dataset_key(key: &str) -> bool {
    matches!(
        key,
        "observations"
            | "next_observations"
            | "actions"
            | "rewards"
            | "terminals"
            | "timeouts"
            | "infos/qpos"
            | "infos/qvel"
    ) || key.starts_with("metadata/")
}

fn finite<T: Copy + Into<f64>>(key: &str, values: &[T], cols: usize) -> Result<()> {
    if let Some(i) = values.iter().position(|&v| !v.into().is_finite()) {
        bail!(
            "`{key}` holds a non-finite value ({}) at row {}",
            values[i].into(),
            i / cols.max(1)
        );
    }
    Ok(())
}

/// Mean and (population) standard deviation.
pub fn mean_std(values: &[f64]) -> (f64, f64) {
    if values.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
    (mean, var.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::BoxSpace;

    #[test]
    fn endings_split_terminated_episodes_from_the_rest() {
        let e = tiny().endings();
        assert_eq!(
            e,
            Endings {
                terminated: 1,
                terminated_steps: 2,
                terminated_return: 3.0,
                other: 1,
                other_return: 4.0,
            }
        );
        assert_eq!(
            e.to_string(),
            "1 of 2 episodes terminate (2.0 steps, return 3.0 on average); the other 1 average 4.0"
        );
        assert_eq!(
            Dataset::new(2, 1).endings().to_string(),
            "0 of 0 episodes terminate"
        );
    }

    fn tiny() -> Dataset {
        let mut d = Dataset::new(2, 1);
        d.push(
            &[0.0, 1.0],
            &[0.5],
            1.0,
            &[0.1, 1.1],
            false,
            false,
            Some((&[1.0], &[2.0])),
        );
        d.push(
            &[0.1, 1.1],
            &[-0.5],
            2.0,
            &[0.2, 1.2],
            true,
            false,
            Some((&[1.5], &[2.5])),
        );
        d.push(
            &[0.0, 1.0],
            &[0.25],
            4.0,
            &[0.3, 1.3],
            false,
            true,
            Some((&[1.0], &[2.0])),
        );
        d.metadata = Metadata {
            env_id: "Walk-v0".into(),
            policy: "random".into(),
            seed: 3,
            num_episodes: 2,
            episode_returns: vec![3.0, 4.0],
        };
        d
    }

    fn spec(obs: usize, act: usize) -> EnvSpec {
        EnvSpec {
            id: "Walk-v0".into(),
            observation_space: BoxSpace::unbounded(obs),
            action_space: BoxSpace::unbounded(act),
            max_episode_steps: None,
        }
    }

    #[test]
    fn kept_episodes_carry_their_rows_states_and_returns_in_the_order_asked() {
        let mut d = tiny();
        d.keep_episodes(&[1]);
        assert_eq!(d.len(), 1);
        assert_eq!(d.observations, vec![0.0, 1.0]);
        assert_eq!(d.next_observations, vec![0.3, 1.3]);
        assert_eq!(
            (d.actions.clone(), d.rewards.clone()),
            (vec![0.25], vec![4.0])
        );
        assert_eq!(
            (d.terminals.clone(), d.timeouts.clone()),
            (vec![false], vec![true])
        );
        assert_eq!(d.qpos, Some((1, vec![1.0])));
        assert_eq!(
            (d.metadata.num_episodes, d.metadata.episode_returns.clone()),
            (1, vec![4.0])
        );
        let mut both = tiny();
        both.keep_episodes(&[1, 0]);
        assert_eq!(both.episode_returns(), vec![4.0, 3.0]);
        assert_eq!(both.qvel, Some((1, vec![2.0, 2.0, 2.5])));
    }

    #[test]
    fn round_trip_and_episodes() {
        let d = tiny();
        let back = Dataset::from_arrays(&d.to_arrays(), Some(&spec(2, 1))).unwrap();
        assert_eq!(back, d);
        assert_eq!(back.episode_returns(), vec![3.0, 4.0]);
    }

    #[test]
    fn a_dataset_without_actions_loads_as_states_only_and_round_trips() {
        let mut a = tiny().to_arrays();
        a.remove("actions");
        // Checked against a task with actions all the same: the states are the task's.
        let d = Dataset::from_arrays(&a, Some(&spec(2, 1))).unwrap();
        assert!(!d.has_actions());
        assert_eq!((d.obs_dim, d.act_dim, d.len()), (2, 0, 3));
        assert_eq!(d.observations, tiny().observations);
        assert!(!d.to_arrays().contains_key("actions"));
        assert_eq!(Dataset::from_arrays(&d.to_arrays(), None).unwrap(), d);
        // Dropping a dataset's actions is the same as a file without them.
        let mut dropped = tiny();
        dropped.drop_actions();
        assert_eq!(dropped, d);
        // Its observations are still checked against the task.
        let e = format!(
            "{:#}",
            Dataset::from_arrays(&a, Some(&spec(3, 1))).unwrap_err()
        );
        assert!(
            e.contains("observations have 2 dimensions but Walk-v0 has 3"),
            "{e}"
        );
    }

    #[test]
    fn validation_errors_are_clear() {
        let d = tiny();
        let err = |a: &Arrays, s: Option<&EnvSpec>| {
            format!("{:#}", Dataset::from_arrays(a, s).unwrap_err())
        };

        let mut a = d.to_arrays();
        a.remove("observations");
        assert!(err(&a, None).contains("missing key `observations`"));

        let mut a = d.to_arrays();
        a.insert("rewards".into(), Array::f32(vec![2], vec![1.0, 2.0]));
        assert!(err(&a, None).contains("`rewards` has shape [2], expected (3,)"));

        let mut a = d.to_arrays();
        a.insert(
            "observations".into(),
            Array::f32(vec![3, 2], vec![0.0, 1.0, f32::NAN, 0.0, 0.0, 0.0]),
        );
        assert!(err(&a, None).contains("non-finite value (NaN) at row 1"));

        let a = d.to_arrays();
        assert!(err(&a, Some(&spec(3, 1))).contains("observations have 2 dimensions"));
        let mut other = spec(2, 1);
        other.id = "Hopper-v5".into();
        assert!(err(&a, Some(&other)).contains("recorded on Walk-v0 but the task is Hopper-v5"));

        let mut a = d.to_arrays();
        a.insert(
            "terminals".into(),
            Array::new(vec![3], Data::Str("x".into())),
        );
        assert!(err(&a, None).contains("terminals"));
    }
}
