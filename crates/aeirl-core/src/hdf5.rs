//! Demonstrations in HDF5, the formats researchers already have, read with a pure-Rust HDF5 decoder
//! (nothing to install):
//!
//! - **Minari** (Farama, D4RL's successor): a dataset folder with `data/main_data.hdf5` (or the file
//!   itself), one group `episode_<id>` per episode holding `observations` (T+1, obs_dim), `actions`
//!   (T, act_dim), `rewards`, `terminations` and `truncations` (T); the task in the root attribute
//!   `env_spec` (JSON) or in the `metadata.json` beside the file.
//! - **D4RL**: one file of flat arrays `observations` (N, obs_dim), `actions`, `rewards`, `terminals`,
//!   `timeouts` (N), optionally `next_observations`; episodes end where `terminals | timeouts`.
//!   Without `actions`, the file holds states only (a state-only dataset, `act_dim` 0).
//!
//! Both become the arrays of this project's own dataset format (its D4RL keys), which the dataset
//! reader validates as it validates an `.npz`. Writing a dataset as Minari is [`crate::minari`].

use crate::npz::{Array, Arrays};
use crate::read_budget::ReadBudget;
use anyhow::{Context, Result, bail, ensure};
use hdf5_pure::{AttrValue, DType, Dataset as H5Dataset, File, Group};
use std::path::{Path, PathBuf};

/// The first bytes of every HDF5 file (at offset 0 for the files h5py and Minari write).
pub const SIGNATURE: &[u8; 8] = b"\x89HDF\r\n\x1a\n";

/// Whether `path` starts like an HDF5 file.
pub fn is_hdf5(path: &Path) -> bool {
    let mut head = [0u8; 8];
    std::fs::File::open(path)
        .and_then(|mut f| std::io::Read::read_exact(&mut f, &mut head))
        .is_ok()
        && &head == SIGNATURE
}

/// The HDF5 file of a Minari dataset folder, or `path` itself.
pub fn minari_file(path: &Path) -> PathBuf {
    if path.is_dir() {
        path.join("data").join("main_data.hdf5")
    } else {
        path.to_path_buf()
    }
}

/// Reads a Minari or D4RL HDF5 file (or a Minari dataset folder) into a dataset's arrays. Every
/// dataset's declared size is bounded by the file's (see [`ReadBudget`]) before it is read.
pub fn read(path: &Path) -> Result<Arrays> {
    let file_path = minari_file(path);
    ensure!(
        file_path.is_file(),
        "{} is not a Minari dataset folder (no data/main_data.hdf5)",
        path.display()
    );
    let budget = ReadBudget::for_file(&file_path)?;
    let file = File::open(&file_path)
        .map_err(|e| anyhow::anyhow!("{e}"))
        .with_context(|| format!("{} is not a readable HDF5 file", file_path.display()))?;
    let reader = Reader {
        budget,
        declared: std::cell::Cell::new(0),
    };
    let root = file.root();
    let datasets = root.datasets().map_err(h5)?;
    let groups = root.groups().map_err(h5)?;
    if datasets.iter().any(|d| d == "observations") {
        reader.d4rl(&root)
    } else if groups.iter().any(|g| g.starts_with("episode_")) {
        reader.minari(&root, path)
    } else {
        bail!(
            "neither a D4RL file (a root dataset `observations`) nor a Minari one (groups `episode_<id>`): found datasets [{}] and groups [{}]",
            datasets.join(", "),
            groups.join(", ")
        )
    }
}

pub(crate) fn h5(e: hdf5_pure::Error) -> anyhow::Error {
    anyhow::anyhow!("{e}")
}

/// Reads datasets within one file's budget: each one's declared size, and all of them together.
struct Reader {
    budget: ReadBudget,
    /// Bytes the datasets read so far declared.
    declared: std::cell::Cell<u64>,
}

impl Reader {
    /// The dataset `name` of `group` (called `path` in messages), its shape checked against the
    /// file's size before anything is read.
    fn open(&self, group: &Group, name: &str, path: &str) -> Result<(H5Dataset, Vec<usize>)> {
        let ds = group
            .dataset(name)
            .map_err(h5)
            .with_context(|| format!("no dataset `{path}`"))?;
        let shape = ds.shape().map_err(h5)?;
        let item = ds.element_size().map_err(h5)?;
        let compressed = !ds.filters().is_empty();
        let n = self
            .budget
            .check(path, &shape, item, self.budget.file_bytes, compressed)?;
        // Output buffers hold 8 bytes an element at most: bound those too, and all the file's
        // datasets together as one.
        self.budget
            .check_bytes(path, n.saturating_mul(8), u64::MAX, true)?;
        let total = self.declared.get().saturating_add(n.saturating_mul(item));
        self.declared.set(total);
        self.budget.check_bytes(
            &format!("{path} (with the datasets read before it)"),
            total,
            self.budget.file_bytes,
            compressed,
        )?;
        Ok((ds, shape.iter().map(|&d| d as usize).collect()))
    }

    /// A numeric dataset's shape and values as float32 (a float64 beyond float32's range becomes
    /// infinite, which validation then names).
    fn floats(&self, group: &Group, name: &str, path: &str) -> Result<(Vec<usize>, Vec<f32>)> {
        let (ds, shape) = self.open(group, name, path)?;
        let dtype = ds.dtype().map_err(h5)?;
        ensure!(
            matches!(
                dtype,
                DType::F32
                    | DType::F64
                    | DType::I8
                    | DType::I16
                    | DType::I32
                    | DType::I64
                    | DType::U8
                    | DType::U16
                    | DType::U32
                    | DType::U64
            ),
            "`{path}` is {dtype}, not numbers"
        );
        let values = ds
            .read_f64()
            .map_err(h5)
            .with_context(|| format!("`{path}` is unreadable"))?;
        ensure!(
            values.len() == shape.iter().product::<usize>(),
            "`{path}` declares shape {shape:?} but holds {} values",
            values.len()
        );
        Ok((shape, values.into_iter().map(|x| x as f32).collect()))
    }

    /// A flag dataset: numpy's bool (an enum over int8), or numbers that are each 0 or 1.
    fn flags(&self, group: &Group, name: &str, path: &str) -> Result<Vec<bool>> {
        let (ds, _) = self.open(group, name, path)?;
        let dtype = ds.dtype().map_err(h5)?;
        let one_byte = ds.element_size().map_err(h5)? == 1;
        let values: Vec<f64> = match dtype {
            DType::Enum(_) | DType::U8 | DType::I8 if one_byte => ds
                .read_raw()
                .map_err(h5)
                .with_context(|| format!("`{path}` is unreadable"))?
                .into_iter()
                .map(|b| b as i8 as f64)
                .collect(),
            DType::F32
            | DType::F64
            | DType::I16
            | DType::I32
            | DType::I64
            | DType::U16
            | DType::U32
            | DType::U64 => ds
                .read_f64()
                .map_err(h5)
                .with_context(|| format!("`{path}` is unreadable"))?,
            other => bail!("`{path}` is {other}, not flags"),
        };
        if let Some(i) = values.iter().position(|&x| x != 0.0 && x != 1.0) {
            bail!(
                "`{path}` holds {} at row {i}; a flag is true/false or 1/0",
                values[i]
            );
        }
        Ok(values.into_iter().map(|x| x == 1.0).collect())
    }

    fn d4rl(&self, root: &Group) -> Result<Arrays> {
        let (shape, obs) = self.floats(root, "observations", "observations")?;
        let obs_dim = columns(&shape, "observations")?;
        let n = shape[0];
        // Without `actions`: states only.
        let has_actions = root.datasets().map_err(h5)?.iter().any(|d| d == "actions");
        let (act_shape, actions) = match has_actions {
            true => self.floats(root, "actions", "actions")?,
            false => (vec![n, 0], Vec::new()),
        };
        let act_dim = match has_actions {
            true => columns(&act_shape, "actions")?,
            false => 0,
        };
        let (reward_shape, rewards) = self.floats(root, "rewards", "rewards")?;
        let terminals = self.flags(root, "terminals", "terminals")?;
        let timeouts = self.flags(root, "timeouts", "timeouts")?;
        ensure!(
            reward_shape.len() == 1,
            "`rewards` has shape {reward_shape:?}, expected ({n},)"
        );
        for (key, len) in [
            ("actions", act_shape[0]),
            ("rewards", rewards.len()),
            ("terminals", terminals.len()),
            ("timeouts", timeouts.len()),
        ] {
            ensure!(len == n, "`{key}` has {len} rows, `observations` {n}");
        }
        let next = if root
            .datasets()
            .map_err(h5)?
            .iter()
            .any(|d| d == "next_observations")
        {
            let (next_shape, next) = self.floats(root, "next_observations", "next_observations")?;
            ensure!(
                next_shape == shape,
                "`next_observations` has shape {next_shape:?}, `observations` {shape:?}"
            );
            next
        } else {
            // Without them: the next row within an episode; at an episode's end, its own observation.
            (0..n)
                .flat_map(|i| {
                    let j = if terminals[i] || timeouts[i] || i + 1 == n {
                        i
                    } else {
                        i + 1
                    };
                    obs[j * obs_dim..(j + 1) * obs_dim].to_vec()
                })
                .collect()
        };
        let mut a = transition_arrays(
            obs_dim,
            act_dim,
            [obs, next, actions, rewards],
            terminals,
            timeouts,
        );
        a.insert("metadata/policy".into(), Array::string("d4rl"));
        Ok(a)
    }

    fn minari(&self, root: &Group, path: &Path) -> Result<Arrays> {
        // One pass over the root's groups, each episode read through its own group: looking each
        // dataset up from the root by path costs a scan of the root's links, quadratic overall.
        let mut episodes: Vec<(u64, String, Group)> = Vec::new();
        for (name, group) in root.iter_groups().map_err(h5)? {
            let Some(id) = name.strip_prefix("episode_") else {
                continue;
            };
            let id = id.parse().with_context(|| {
                format!("group `{name}`: a Minari episode group is `episode_<number>`")
            })?;
            episodes.push((id, name, group));
        }
        ensure!(!episodes.is_empty(), "no episode groups");
        episodes.sort_by_key(|(id, ..)| *id);
        let progress = Progress::new(episodes.len());
        let (mut obs, mut next, mut actions, mut rewards) = (vec![], vec![], vec![], vec![]);
        let (mut terminals, mut timeouts) = (vec![], vec![]);
        let (mut obs_dim, mut act_dim) = (None, None);
        for (done, (_, g, group)) in episodes.iter().enumerate() {
            progress.at(done);
            let at = |k: &str| format!("{g}/{k}");
            let (o_shape, o) = self
                .floats(group, "observations", &at("observations"))
                .with_context(|| format!("episode group `{g}`"))?;
            let d = columns(&o_shape, &at("observations"))?;
            let (a_shape, a) = self.floats(group, "actions", &at("actions"))?;
            let ad = columns(&a_shape, &at("actions"))?;
            let t = a_shape[0];
            ensure!(
                o_shape[0] == t + 1,
                "`{}` has {} rows; Minari stores T + 1 = {} observations for {t} actions",
                at("observations"),
                o_shape[0],
                t + 1
            );
            ensure!(
                *obs_dim.get_or_insert(d) == d && *act_dim.get_or_insert(ad) == ad,
                "`{g}` has other observation or action sizes than the episodes before it"
            );
            let (_, r) = self.floats(group, "rewards", &at("rewards"))?;
            let term = self.flags(group, "terminations", &at("terminations"))?;
            let mut trunc = self.flags(group, "truncations", &at("truncations"))?;
            for (key, len) in [
                ("rewards", r.len()),
                ("terminations", term.len()),
                ("truncations", trunc.len()),
            ] {
                ensure!(
                    len == t,
                    "`{}` has {len} rows, `{}` {t}",
                    at(key),
                    at("actions")
                );
            }
            // An episode the collection stopped in the middle of still ends here.
            if let (Some(last), Some(&ended)) = (trunc.last_mut(), term.last())
                && !ended
            {
                *last = true;
            }
            obs.extend_from_slice(&o[..t * d]);
            next.extend_from_slice(&o[d..]);
            actions.extend(a);
            rewards.extend(r);
            terminals.extend(term);
            timeouts.extend(trunc);
        }
        progress.finish();
        let (obs_dim, act_dim) = (obs_dim.unwrap_or(0), act_dim.unwrap_or(0));
        let mut a = transition_arrays(
            obs_dim,
            act_dim,
            [obs, next, actions, rewards],
            terminals,
            timeouts,
        );
        let attrs = root.attrs().map_err(h5)?;
        let text = |k: &str| attrs.get(k).and_then(AttrValue::as_str).map(str::to_string);
        // The task: the env_spec attribute, or the folder's metadata.json; either, if there, must
        // be readable.
        let spec = match text("env_spec") {
            Some(spec) => Some(spec),
            None => {
                let file = minari_file(path).with_file_name("metadata.json");
                match std::fs::read_to_string(&file) {
                    Err(_) => None,
                    Ok(text) => {
                        let meta: serde_json::Value = serde_json::from_str(&text)
                            .with_context(|| format!("{} is not JSON", file.display()))?;
                        meta.get("env_spec")
                            .map(|v| {
                                v.as_str().map(str::to_string).with_context(|| {
                                    format!("{}: `env_spec` is not a string", file.display())
                                })
                            })
                            .transpose()?
                    }
                }
            }
        };
        if let Some(spec) = spec {
            let spec: serde_json::Value =
                serde_json::from_str(&spec).context("the `env_spec` is not JSON")?;
            let id = spec
                .get("id")
                .and_then(|v| v.as_str())
                .context("the `env_spec` names no task `id`")?;
            a.insert("metadata/env_id".into(), Array::string(id));
        }
        let name = text("dataset_id")
            .or_else(|| text("dataset_name"))
            .unwrap_or_default();
        a.insert(
            "metadata/policy".into(),
            Array::string(&format!("minari:{name}")),
        );
        a.insert(
            "metadata/num_episodes".into(),
            Array::scalar_i64(episodes.len() as i64),
        );
        Ok(a)
    }
}

/// A progress bar for long reads, drawn only once a read has taken a few seconds.
struct Progress {
    bar: indicatif::ProgressBar,
    start: std::time::Instant,
}

impl Progress {
    fn new(len: usize) -> Self {
        let bar = indicatif::ProgressBar::with_draw_target(
            Some(len as u64),
            indicatif::ProgressDrawTarget::hidden(),
        );
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{msg:>12} [{elapsed_precise}] {wide_bar} {pos}/{len} episodes ({eta} left)",
            )
            .expect("a valid template"),
        );
        bar.set_message("reading");
        Self {
            bar,
            start: std::time::Instant::now(),
        }
    }

    fn at(&self, done: usize) {
        if self.bar.is_hidden() && self.start.elapsed().as_secs() >= 3 {
            self.bar
                .set_draw_target(indicatif::ProgressDrawTarget::stderr());
        }
        self.bar.set_position(done as u64);
    }

    fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

/// The rows of a 2-D array (a 1-D one is one column).
fn columns(shape: &[usize], key: &str) -> Result<usize> {
    match shape {
        [_, c] => Ok(*c),
        [_] => Ok(1),
        other => bail!("`{key}` has shape {other:?}, expected (N, dim)"),
    }
}

/// The transition columns of a dataset's arrays: observations, next observations, actions and
/// rewards (row-major), then the terminal and timeout flags. Shapes are those of the values there
/// are, so that a short column is a mismatch validation names.
fn transition_arrays(
    obs_dim: usize,
    act_dim: usize,
    [obs, next, actions, rewards]: [Vec<f32>; 4],
    terminals: Vec<bool>,
    timeouts: Vec<bool>,
) -> Arrays {
    let rows = |v: &Vec<f32>, d: usize| v.len() / d.max(1);
    let mut arrays = Arrays::from([
        (
            "observations".into(),
            Array::f32(vec![rows(&obs, obs_dim), obs_dim], obs),
        ),
        (
            "next_observations".into(),
            Array::f32(vec![rows(&next, obs_dim), obs_dim], next),
        ),
        (
            "actions".into(),
            Array::f32(vec![rows(&actions, act_dim), act_dim], actions),
        ),
        ("rewards".into(), Array::f32(vec![rewards.len()], rewards)),
        (
            "terminals".into(),
            Array::bool(vec![terminals.len()], terminals),
        ),
        (
            "timeouts".into(),
            Array::bool(vec![timeouts.len()], timeouts),
        ),
    ]);
    if act_dim == 0 {
        // States only (a D4RL file without `actions`).
        arrays.remove("actions");
    }
    arrays
}
