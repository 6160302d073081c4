//! Demonstrations in HDF5, the formats researchers already have, read with a pure-Rust HDF5 decoder
//! (nothing to install):
//!
//! - **Minari** (Farama, D4RL's successor): a dataset folder with `data/main_data.hdf5` (or the file
//!   itself), one group `episode_<id>` per episode holding `observations` (T+1, obs_dim), `actions`
//!   (T, act_dim), `rewards`, `terminations` and `truncations` (T); the task in the root attribute
//!   `env_spec` (JSON) or in the `metadata.json` beside the file.
//! - **D4RL**: one file of flat arrays `observations` (N, obs_dim), `actions`, `rewards`, `terminals`,
//!   `timeouts` (N), optionally `next_observations`; episodes end where `terminals | timeouts`.
//!
//! Both become the arrays of [`Dataset`](crate::dataset::Dataset)'s own format (its D4RL keys), which
//! validate them as they validate an `.npz`.

use crate::npz::{Array, Arrays};
use crate::read_budget::ReadBudget;
use anyhow::{Context, Result, bail, ensure};
use hdf5_pure::{AttrValue, DType, Dataset, File, Group};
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

fn h5(e: hdf5_pure::Error) -> anyhow::Error {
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
    fn open(&self, group: &Group, name: &str, path: &str) -> Result<(Dataset, Vec<usize>)> {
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
        let (act_shape, actions) = self.floats(root, "actions", "actions")?;
        let act_dim = columns(&act_shape, "actions")?;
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
    Arrays::from([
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
    ])
}

/// What a Minari dataset's `metadata.json` says of the task beyond the demonstrations themselves.
pub struct MinariTask<'a> {
    /// The Gymnasium id, e.g. `Hopper-v5`.
    pub env_id: &'a str,
    pub max_episode_steps: Option<usize>,
    pub action_low: &'a [f64],
    pub action_high: &'a [f64],
}

/// Writes `data` as the Minari dataset `dataset_id` (e.g. `aeirl/hopper/expert-v0`) under `root`
/// (a `MINARI_DATASETS_PATH`): `<root>/<dataset_id>/data/main_data.hdf5` and `metadata.json`, in
/// the layout minari 0.5's DataCollector writes, so that `minari.load_dataset(dataset_id)` reads it.
/// The dataset is written into a folder beside and renamed into place, so a failed write leaves
/// what was there; an existing dataset is replaced only with `overwrite`. Returns the dataset folder.
pub fn write_minari(
    data: &crate::dataset::Dataset,
    root: &Path,
    dataset_id: &str,
    task: &MinariTask,
    overwrite: bool,
) -> Result<PathBuf> {
    ensure!(
        dataset_id.split('/').all(|p| {
            !p.is_empty()
                && p != "."
                && p != ".."
                && p.chars()
                    .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c))
        }) && dataset_id.ends_with(|c: char| c.is_ascii_digit()),
        "a Minari dataset id looks like namespace/name-v0 (letters, digits, `-`, `_`, `.`; no `..`), not `{dataset_id}`"
    );
    let dir = root.join(dataset_id);
    ensure!(
        overwrite || !dir.exists(),
        "{} already holds the Minari dataset `{dataset_id}`: pass --overwrite to replace it, or choose another --dataset-id",
        dir.display()
    );
    let name = dir
        .file_name()
        .unwrap_or_default()
        .to_string_lossy()
        .to_string();
    let tmp = dir.with_file_name(format!(".{name}.tmp{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    let written = write_minari_into(data, root, dataset_id, &tmp, task);
    if let Err(e) = written {
        let _ = std::fs::remove_dir_all(&tmp);
        return Err(e);
    }
    // The old dataset moves aside until the new one is in place.
    let old = dir.with_file_name(format!(".{name}.old{}", std::process::id()));
    if dir.exists() {
        std::fs::rename(&dir, &old).with_context(|| format!("cannot move {}", dir.display()))?;
    }
    if let Err(e) = std::fs::rename(&tmp, &dir) {
        let _ = std::fs::rename(&old, &dir);
        let _ = std::fs::remove_dir_all(&tmp);
        return Err(e).with_context(|| format!("cannot write {}", dir.display()));
    }
    let _ = std::fs::remove_dir_all(&old);
    Ok(dir)
}

/// [`write_minari`]'s files, into the folder `dir` (the dataset's `data/` inside it).
fn write_minari_into(
    data: &crate::dataset::Dataset,
    root: &Path,
    dataset_id: &str,
    dir: &Path,
    task: &MinariTask,
) -> Result<()> {
    use hdf5_pure::{EnumTypeBuilder, FileBuilder, make_i8_type};
    // Minari keeps one observation sequence per episode, so each row's next observation must be
    // the next row's observation; a dataset where they differ cannot be written unchanged.
    let d = data.obs_dim;
    for s in data.episodes() {
        for i in s.start..s.end - 1 {
            ensure!(
                data.next_observations[i * d..(i + 1) * d]
                    == data.observations[(i + 1) * d..(i + 2) * d],
                "row {i}'s next observation is not row {}'s observation, within one episode: Minari stores one observation sequence per episode, so this dataset cannot be written as Minari without changing it",
                i + 1
            );
        }
    }
    let data_dir = dir.join("data");
    std::fs::create_dir_all(&data_dir)
        .with_context(|| format!("cannot create {}", data_dir.display()))?;
    // Each namespace folder on the way carries its (empty) metadata, as minari writes it.
    let mut ns = root.to_path_buf();
    for part in dataset_id
        .split('/')
        .rev()
        .skip(1)
        .collect::<Vec<_>>()
        .into_iter()
        .rev()
    {
        ns = ns.join(part);
        let file = ns.join("namespace_metadata.json");
        if !file.exists() {
            std::fs::write(&file, "{}")
                .with_context(|| format!("cannot write {}", file.display()))?;
        }
    }
    // numpy's bool, as h5py stores it: enum { FALSE = 0, TRUE = 1 } over int8.
    let boolean = EnumTypeBuilder::with_base(make_i8_type())
        .value("FALSE", 0)
        .value("TRUE", 1)
        .build()
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let a = data.act_dim;
    let mut builder = FileBuilder::new();
    let spans = data.episodes();
    for (i, s) in spans.iter().enumerate() {
        let t = s.end - s.start;
        let mut g = builder.create_group(&format!("episode_{i}"));
        g.set_attr("id", AttrValue::I64(i as i64));
        g.set_attr("total_steps", AttrValue::I64(t as i64));
        g.set_attr(
            "seed",
            AttrValue::I64(data.metadata.seed.wrapping_add(i as i64)),
        );
        let mut obs: Vec<f64> = data.observations[s.start * d..s.end * d]
            .iter()
            .map(|&x| x as f64)
            .collect();
        obs.extend(
            data.next_observations[(s.end - 1) * d..s.end * d]
                .iter()
                .map(|&x| x as f64),
        );
        g.create_dataset("observations")
            .with_f64_data(&obs)
            .with_shape(&[t as u64 + 1, d as u64]);
        g.create_dataset("actions")
            .with_f32_data(&data.actions[s.start * a..s.end * a])
            .with_shape(&[t as u64, a as u64]);
        let rewards: Vec<f64> = data.rewards[s.start..s.end]
            .iter()
            .map(|&r| r as f64)
            .collect();
        g.create_dataset("rewards").with_f64_data(&rewards);
        let flags = |v: &[bool]| v.iter().map(|&b| b as u8).collect::<Vec<u8>>();
        g.create_dataset("terminations")
            .with_enum_u8_data(boolean.clone(), &flags(&data.terminals[s.start..s.end]));
        // The last step of an episode the data cut short (neither terminal nor a timeout) is a
        // truncation, as the data collector would record it.
        let mut trunc = data.timeouts[s.start..s.end].to_vec();
        if let (Some(last), false) = (trunc.last_mut(), data.terminals[s.end - 1]) {
            *last = true;
        }
        g.create_dataset("truncations")
            .with_enum_u8_data(boolean.clone(), &flags(&trunc));
        let infos = g.create_group("infos");
        g.add_group(infos.finish());
        builder.add_group(g.finish());
    }
    let main = data_dir.join("main_data.hdf5");
    builder
        .write(&main)
        .map_err(h5)
        .with_context(|| format!("cannot write {}", main.display()))?;
    let class = task.env_id.split('-').next().unwrap_or(task.env_id);
    let module: String = class
        .chars()
        .enumerate()
        .flat_map(|(i, c)| {
            let sep = (i > 0 && c.is_ascii_uppercase()).then_some('_');
            sep.into_iter()
                .chain(std::iter::once(c.to_ascii_lowercase()))
        })
        .collect();
    let box_space = |dtype: &str, n: usize, low: Vec<f64>, high: Vec<f64>| {
        let finite = |v: Vec<f64>| -> Vec<serde_json::Value> {
            v.into_iter()
                .map(|x| match x {
                    x if x.is_finite() => serde_json::json!(x),
                    x if x > 0.0 => serde_json::json!("Infinity"),
                    _ => serde_json::json!("-Infinity"),
                })
                .collect()
        };
        // minari writes Python's json, whose infinities are bare `Infinity` tokens.
        serde_json::json!({"type": "Box", "dtype": dtype, "shape": [n], "low": finite(low), "high": finite(high)})
            .to_string()
            .replace("\"Infinity\"", "Infinity")
            .replace("\"-Infinity\"", "-Infinity")
    };
    let env_spec = serde_json::json!({
        "id": task.env_id,
        "entry_point": format!("gymnasium.envs.mujoco.{module}_v5:{class}Env"),
        "reward_threshold": null,
        "nondeterministic": false,
        "max_episode_steps": task.max_episode_steps,
        "order_enforce": true,
        "disable_env_checker": false,
        "kwargs": {},
        "additional_wrappers": [],
        "vector_entry_point": null,
    });
    let size_mb = std::fs::metadata(&main).map(|m| m.len()).unwrap_or(0) as f64 / 1e6;
    let metadata = serde_json::json!({
        "total_episodes": spans.len(),
        "total_steps": data.len(),
        "data_format": "hdf5",
        "observation_space": box_space("float64", d, vec![f64::NEG_INFINITY; d], vec![f64::INFINITY; d]),
        "action_space": box_space("float32", a, task.action_low.to_vec(), task.action_high.to_vec()),
        "env_spec": env_spec.to_string(),
        "dataset_size": (size_mb * 10.0).round() / 10.0,
        "dataset_id": dataset_id,
        "author": ["aeirl"],
        "algorithm_name": data.metadata.policy,
        "minari_version": "0.5.3",
    });
    let file = data_dir.join("metadata.json");
    std::fs::write(&file, serde_json::to_string_pretty(&metadata)?)
        .with_context(|| format!("cannot write {}", file.display()))?;
    Ok(())
}
