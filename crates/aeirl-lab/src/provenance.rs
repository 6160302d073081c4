//! A run's provenance, its `run.json`: the sweep's axis values (`algo`, `env`, `noise`, `seed`, and
//! any other axis), and what pins the run to one method and one measurement protocol:
//!
//! - `seed_role`: `tuning` (seeds that choose settings: studies, triages, fixes) or `evaluation`
//!   (seeds [`EVALUATION_SEEDS`], used only for the tables that are quoted). A sweep file declares it.
//! - `method`: the algorithm file and the profile layers the run was made from (`gail+aeirl-schedule`).
//! - `config_id`: a short hash of the resolved config without the task's environment, its
//!   demonstrations, their noise and the seed ([`identity`]): two runs of one method on one task, clean
//!   or noisy, any seed, share it; two runs whose settings differ anywhere else do not (a task's own
//!   settings, such as a BC warm start, are part of it: [`task_keys`] names them for comparisons
//!   across tasks).
//! - `behaviour`: [`aeirl_core::BEHAVIOUR_VERSION`] of the binary that made the run, so that a change of
//!   results under an unchanged config (a fix with no config key) still tells the runs apart.
//! - `machine`: the CPU the run trained on and the matmul kernels this build used on it ([`machine`];
//!   `A, then B` for a run resumed on another).
//!   Results are bit-identical only on one CPU kind (SIMD paths differ), so this says which runs a
//!   rerun can match bit for bit; it does not keep runs apart.
//!
//! Runs from before these fields exist have the axis values only; [`RunRecord::read`] fills in what
//! can be recomputed (`config_id`, from the run's `config.toml`) and leaves the rest unknown.

use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};
use sha2::Digest;
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// The seeds of the quoted tables, used by nothing else.
pub const EVALUATION_SEEDS: std::ops::RangeInclusive<u64> = 10..=19;

/// What a run's seed is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SeedRole {
    /// Choosing: studies, triages, fixes (any seed outside [`EVALUATION_SEEDS`]).
    Tuning,
    /// Measuring: the quoted tables (seeds [`EVALUATION_SEEDS`] only).
    Evaluation,
}

impl SeedRole {
    pub fn name(self) -> &'static str {
        match self {
            SeedRole::Tuning => "tuning",
            SeedRole::Evaluation => "evaluation",
        }
    }

    /// Refuses a seed the role does not allow.
    pub fn check(self, seed: u64) -> Result<()> {
        let (lo, hi) = (EVALUATION_SEEDS.start(), EVALUATION_SEEDS.end());
        match (self, EVALUATION_SEEDS.contains(&seed)) {
            (SeedRole::Evaluation, false) => bail!(
                "seed {seed} is not an evaluation seed: `seed_role = \"evaluation\"` takes seeds {lo}-{hi} only"
            ),
            (SeedRole::Tuning, true) => bail!(
                "seed {seed} is an evaluation seed ({lo}-{hi}), which tuning may not use: pick tuning seeds outside it (e.g. 100-109), or declare `seed_role = \"evaluation\"`"
            ),
            _ => Ok(()),
        }
    }
}

/// The keys of `run.json` that are provenance, not grid axes.
const RECORD_KEYS: [&str; 5] = ["seed_role", "method", "config_id", "behaviour", "machine"];

/// A run folder's `run.json`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunRecord {
    /// The grid axes: (axis, value), `algo`, `env`, `noise` and `seed` among them.
    pub axes: BTreeMap<String, String>,
    /// None for runs from before seed roles.
    pub seed_role: Option<SeedRole>,
    pub method: Option<String>,
    pub config_id: Option<String>,
    /// None for runs from before behaviour versions (what they ran is the code of their commit).
    pub behaviour: Option<u32>,
    /// None for runs from before machine records.
    pub machine: Option<String>,
}

impl RunRecord {
    /// Reads `dir/run.json`; an empty record when there is none. A run without a `config_id` gets
    /// it from its `config.toml`, when it has one.
    pub fn read(dir: &Path) -> Result<Self> {
        let file = dir.join("run.json");
        if !file.is_file() {
            return Ok(Self::default());
        }
        let text = std::fs::read_to_string(&file)
            .with_context(|| format!("cannot read {}", file.display()))?;
        let map: serde_json::Map<String, serde_json::Value> = serde_json::from_str(&text)
            .with_context(|| format!("{} is malformed", file.display()))?;
        let mut record = Self::default();
        for (key, value) in map {
            let text = match &value {
                serde_json::Value::String(s) => s.clone(),
                serde_json::Value::Number(n) => n.to_string(),
                other => bail!(
                    "{}: `{key}` is {other}, not a string or a number",
                    file.display()
                ),
            };
            match key.as_str() {
                "seed_role" => {
                    record.seed_role = Some(
                        serde_json::from_value(serde_json::Value::String(text.clone())).map_err(
                            |_| {
                                anyhow::anyhow!(
                                    "{}: seed_role `{text}` is not `tuning` or `evaluation`",
                                    file.display()
                                )
                            },
                        )?,
                    )
                }
                "method" => record.method = Some(text),
                "machine" => record.machine = Some(text),
                "config_id" => record.config_id = Some(text),
                "behaviour" => {
                    record.behaviour = Some(text.parse().with_context(|| {
                        format!(
                            "{}: behaviour `{text}` is not a version number",
                            file.display()
                        )
                    })?)
                }
                _ => {
                    record.axes.insert(key, text);
                }
            }
        }
        if record.config_id.is_none()
            && let Ok(config) = resolved_config(&dir.join("config.toml"))
        {
            record.config_id = Some(config_id(&identity(&config)));
        }
        Ok(record)
    }

    /// `run.json`'s text: the axes in `order` (the grid's), then the provenance.
    pub fn to_json(&self, order: &[(String, String)]) -> Result<String> {
        let mut map = serde_json::Map::new();
        for (k, v) in order {
            debug_assert!(!RECORD_KEYS.contains(&k.as_str()));
            map.insert(k.clone(), serde_json::Value::String(v.clone()));
        }
        if let Some(role) = self.seed_role {
            map.insert("seed_role".into(), role.name().into());
        }
        if let Some(m) = &self.method {
            map.insert("method".into(), m.clone().into());
        }
        if let Some(c) = &self.config_id {
            map.insert("config_id".into(), c.clone().into());
        }
        if let Some(b) = self.behaviour {
            map.insert("behaviour".into(), b.to_string().into());
        }
        if let Some(m) = &self.machine {
            map.insert("machine".into(), m.clone().into());
        }
        Ok(serde_json::to_string_pretty(&map)?)
    }

    /// The fields that make two records of one grid point different runs (axes aside), as
    /// `field: ours vs theirs`.
    pub fn differences(&self, other: &RunRecord) -> Vec<String> {
        let show = |x: Option<String>| x.unwrap_or_else(|| "none".into());
        let mut out = Vec::new();
        for (name, a, b) in [
            (
                "seed_role",
                self.seed_role.map(|r| r.name().to_string()),
                other.seed_role.map(|r| r.name().to_string()),
            ),
            ("method", self.method.clone(), other.method.clone()),
            ("config_id", self.config_id.clone(), other.config_id.clone()),
            (
                "behaviour",
                self.behaviour.map(|b| b.to_string()),
                other.behaviour.map(|b| b.to_string()),
            ),
        ] {
            if a != b {
                out.push(format!("{name}: {} vs {}", show(a), show(b)));
            }
        }
        out
    }
}

/// This machine's CPU and this build's matmul kernels on it, as a run's `machine`: the CPU's model
/// name, vendor, family and model numbers, the widest vector instructions it has (`avx512`, `avx2`
/// or `sse`), and the kernels ([`aeirl_nn::matmul_isa`]), e.g.
/// `AMD EPYC (AuthenticAMD family 26 model 2), avx512, avx512 matmuls`.
pub fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .map(|text| describe_cpu(&text))
        .unwrap_or_else(|_| "unknown CPU".into());
    format!("{cpu}, {} matmuls", aeirl_nn::matmul_isa())
}

/// [`machine`]'s description of a `/proc/cpuinfo` text (its first processor).
pub fn describe_cpu(cpuinfo: &str) -> String {
    let first = cpuinfo.split("\n\n").next().unwrap_or("");
    let field = |name: &str| {
        first
            .lines()
            .find_map(|l| {
                let (k, v) = l.split_once(':')?;
                (k.trim() == name).then(|| v.trim().to_string())
            })
            .unwrap_or_default()
    };
    let flags = field("flags");
    let has = |f: &str| flags.split_whitespace().any(|x| x == f);
    let simd = if has("avx512f") {
        "avx512"
    } else if has("avx2") {
        "avx2"
    } else {
        "sse"
    };
    let name = field("model name");
    let name = if name.is_empty() {
        "unknown CPU".into()
    } else {
        name
    };
    format!(
        "{name} ({} family {} model {}), {simd}",
        field("vendor_id"),
        field("cpu family"),
        field("model")
    )
}

/// A run's `config.toml` as this build reads it: parsed into the run config and written back, so a
/// config from before a key existed gains that key's default (and floats are tidied), or the file's
/// table as it is when this build no longer reads it.
pub fn resolved_config(file: &Path) -> Result<toml::Table> {
    let text =
        std::fs::read_to_string(file).with_context(|| format!("cannot read {}", file.display()))?;
    if let Ok(config) = toml::from_str::<aeirl_train::settings::RunConfig>(&text)
        && let Ok(table) = aeirl_train::config::to_toml(&config)
            .and_then(|t| toml::from_str::<toml::Table>(&t).map_err(Into::into))
    {
        return Ok(table);
    }
    toml::from_str(&text).with_context(|| format!("{} is not TOML", file.display()))
}

/// The keys the task files of `<config_dir>/env/` set (dotted, `imitation.bc.warm_start`): what may
/// differ between two tasks' runs of one method.
pub fn task_keys(config_dir: &Path) -> BTreeSet<String> {
    let mut keys = BTreeSet::new();
    let Ok(entries) = std::fs::read_dir(config_dir.join("env")) else {
        return keys;
    };
    for entry in entries.filter_map(|e| e.ok()) {
        let layer: Option<toml::Table> = std::fs::read_to_string(entry.path())
            .ok()
            .and_then(|t| toml::from_str(&t).ok());
        if let Some(layer) = layer {
            keys.extend(leaves(&layer).into_iter().map(|(k, _)| k));
        }
    }
    keys
}

/// The part of a resolved config that is the method on its task: everything but the seed, the
/// output folder, the environment (`[env]`), the demonstrations and their noise
/// (`imitation.dataset`, `imitation.collect`, `imitation.noise`).
pub fn identity(config: &toml::Table) -> toml::Table {
    let mut t = config.clone();
    for key in ["seed", "out_dir", "env"] {
        t.remove(key);
    }
    if let Some(toml::Value::Table(im)) = t.get_mut("imitation") {
        for key in ["dataset", "collect", "noise"] {
            im.remove(key);
        }
    }
    t
}

/// `identity` without `keys` (dotted): e.g. without the keys task files set, to compare one
/// method's runs across tasks.
pub fn without(identity: &toml::Table, keys: &BTreeSet<String>) -> toml::Table {
    let mut t = identity.clone();
    for key in keys {
        remove_path(&mut t, key);
    }
    t
}

/// A table's leaves as (dotted key, value), keys sorted.
pub fn leaves(t: &toml::Table) -> Vec<(String, toml::Value)> {
    fn walk(prefix: &str, t: &toml::Table, out: &mut Vec<(String, toml::Value)>) {
        for (k, v) in t {
            let key = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            match v {
                toml::Value::Table(inner) => walk(&key, inner, out),
                other => out.push((key, other.clone())),
            }
        }
    }
    let mut out = Vec::new();
    walk("", t, &mut out);
    out.sort_by(|a, b| a.0.cmp(&b.0));
    out
}

fn remove_path(t: &mut toml::Table, dotted: &str) {
    match dotted.split_once('.') {
        None => {
            t.remove(dotted);
        }
        Some((head, rest)) => {
            if let Some(toml::Value::Table(inner)) = t.get_mut(head) {
                remove_path(inner, rest);
                if inner.is_empty() {
                    t.remove(head);
                }
            }
        }
    }
}

/// Eight hex digits of the SHA-256 of the identity's leaves (sorted keys, so the order the config
/// was written in does not matter).
pub fn config_id(identity: &toml::Table) -> String {
    let mut hasher = sha2::Sha256::new();
    for (k, v) in leaves(identity) {
        hasher.update(format!("{k}={v}\n").as_bytes());
    }
    hasher
        .finalize()
        .iter()
        .take(4)
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// The leaves in which two identities differ: (key, value in `a`, value in `b`), `-` for absent.
pub fn differing_keys(a: &toml::Table, b: &toml::Table) -> Vec<(String, String, String)> {
    let (a, b): (BTreeMap<_, _>, BTreeMap<_, _>) = (
        leaves(a).into_iter().collect(),
        leaves(b).into_iter().collect(),
    );
    let keys: BTreeSet<&String> = a.keys().chain(b.keys()).collect();
    let show = |v: Option<&toml::Value>| v.map_or("-".to_string(), |v| v.to_string());
    keys.into_iter()
        .filter(|k| a.get(*k) != b.get(*k))
        .map(|k| (k.clone(), show(a.get(k)), show(b.get(k))))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(s: &str) -> toml::Table {
        toml::from_str(s).unwrap()
    }

    #[test]
    fn the_identity_leaves_out_the_task_its_data_noise_and_seed_and_nothing_else() {
        let task_keys: BTreeSet<String> =
            ["env.kind", "imitation.dataset", "imitation.bc.warm_start"]
                .map(String::from)
                .into();
        let ant = table(concat!(
            "seed = 3\nout_dir = \"runs\"\n[env]\nkind = \"Ant-v5\"\n",
            "[imitation]\nd_steps = 10\ndataset = \"a.npz\"\n[imitation.noise]\nsigma = 0.03\n",
            "[imitation.bc]\nwarm_start = 10\nlr = 0.1\n",
        ));
        let hopper = table(concat!(
            "seed = 12\nout_dir = \"x\"\n[env]\nkind = \"Hopper-v5\"\n",
            "[imitation]\nd_steps = 10\ndataset = \"h.npz\"\n[imitation.bc]\nlr = 0.1\nwarm_start = 0\n",
        ));
        let (a, h) = (identity(&ant), identity(&hopper));
        assert_eq!(
            a,
            table("[imitation]\nd_steps = 10\n[imitation.bc]\nwarm_start = 10\nlr = 0.1\n")
        );
        // A task's own settings make its config id its own; across tasks they are left out.
        assert_ne!(config_id(&a), config_id(&h));
        let (a, h) = (without(&a, &task_keys), without(&h, &task_keys));
        assert_eq!(config_id(&a), config_id(&h));
        assert_eq!(config_id(&a).len(), 8);
        // Key order does not matter; a value anywhere else does, and is named.
        let reordered = table("[imitation.bc]\nlr = 0.1\n[imitation]\nd_steps = 10\n");
        assert_eq!(config_id(&reordered), config_id(&a));
        let d1 = table("[imitation]\nd_steps = 1\n[imitation.bc]\nlr = 0.1\nx = true\n");
        assert_ne!(config_id(&d1), config_id(&a));
        assert_eq!(
            differing_keys(&a, &d1),
            [
                (
                    "imitation.bc.x".to_string(),
                    "-".to_string(),
                    "true".to_string()
                ),
                (
                    "imitation.d_steps".to_string(),
                    "10".to_string(),
                    "1".to_string()
                ),
            ]
        );
    }

    #[test]
    fn seed_roles_keep_evaluation_seeds_for_evaluation() {
        assert!(SeedRole::Evaluation.check(10).is_ok() && SeedRole::Evaluation.check(19).is_ok());
        let e = SeedRole::Evaluation.check(3).unwrap_err().to_string();
        assert!(e.contains("seeds 10-19 only"), "{e}");
        assert!(SeedRole::Tuning.check(100).is_ok() && SeedRole::Tuning.check(0).is_ok());
        let e = SeedRole::Tuning.check(12).unwrap_err().to_string();
        assert!(e.contains("is an evaluation seed (10-19)"), "{e}");
    }

    #[test]
    fn run_json_round_trips_and_old_ones_read_as_axes() {
        let dir = tempfile::tempdir().unwrap();
        let axes: Vec<(String, String)> = [("algo", "aeirl"), ("env", "hopper"), ("seed", "12")]
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .to_vec();
        let record = RunRecord {
            axes: axes.iter().cloned().collect(),
            seed_role: Some(SeedRole::Evaluation),
            method: Some("aeirl".into()),
            config_id: Some("0a1b2c3d".into()),
            behaviour: Some(1),
            machine: Some("AMD EPYC (AuthenticAMD family 26 model 2), avx512".into()),
        };
        std::fs::write(dir.path().join("run.json"), record.to_json(&axes).unwrap()).unwrap();
        assert_eq!(RunRecord::read(dir.path()).unwrap(), record);
        // A run.json from before provenance: axes only, nothing invented.
        std::fs::write(
            dir.path().join("run.json"),
            "{\"algo\": \"gail\", \"env\": \"nosuchtask\", \"seed\": \"0\"}",
        )
        .unwrap();
        let old = RunRecord::read(dir.path()).unwrap();
        assert_eq!(
            (old.seed_role, old.behaviour, &old.config_id, &old.machine),
            (None, None, &None, &None)
        );
        assert_eq!(old.axes["algo"], "gail");
        assert_eq!(
            record.differences(&old),
            [
                "seed_role: evaluation vs none",
                "method: aeirl vs none",
                "config_id: 0a1b2c3d vs none",
                "behaviour: 1 vs none"
            ]
        );
        std::fs::write(dir.path().join("run.json"), "{\"seed_role\": \"testing\"}").unwrap();
        let e = format!("{:#}", RunRecord::read(dir.path()).unwrap_err());
        assert!(
            e.contains("seed_role `testing` is not `tuning` or `evaluation`"),
            "{e}"
        );
    }

    #[test]
    fn a_cpu_is_described_by_its_name_numbers_and_widest_vectors() {
        let info = "processor\t: 0\nvendor_id\t: AuthenticAMD\ncpu family\t: 26\nmodel\t\t: 2\nmodel name\t: AMD EPYC\nflags\t\t: fpu sse avx2 fma avx512f avx512bw\n\nprocessor\t: 1\nmodel name\t: other\n";
        assert_eq!(
            describe_cpu(info),
            "AMD EPYC (AuthenticAMD family 26 model 2), avx512"
        );
        let no512 = info.replace(" avx512f avx512bw", "");
        assert!(describe_cpu(&no512).ends_with("), avx2"));
        assert!(describe_cpu("").starts_with("unknown CPU"));
    }
}
