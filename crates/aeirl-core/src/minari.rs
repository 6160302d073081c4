//! Writing a dataset as a Minari dataset (Farama's format, D4RL's successor) that
//! `minari.load_dataset` reads; reading one is [`crate::hdf5`].

use crate::hdf5::h5;
use anyhow::{Context, Result, ensure};
use hdf5_pure::AttrValue;
use std::path::{Path, PathBuf};

/// What a Minari dataset's `metadata.json` says of the task beyond the demonstrations themselves.
pub struct MinariTask<'a> {
    /// The Gymnasium id, e.g. `Hopper-v5`.
    pub env_id: &'a str,
    /// The time limit, if any (the `env_spec`'s `max_episode_steps`).
    pub max_episode_steps: Option<usize>,
    /// The lower bound of each action dimension.
    pub action_low: &'a [f64],
    /// The upper bound of each action dimension.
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
        data.has_actions(),
        "these demonstrations hold states only (no `actions`), so they cannot be written as Minari, whose episodes record each step's action"
    );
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
