//! The merge of the layers (figment) and the extraction of a typed config from it.

use super::error::{ConfigError, one_line};
use super::files::{FileLayer, file_layers, find_task_file, stems};
use crate::settings::RunConfig;
use aeirl_core::check;
use figment::Figment;
use figment::providers::{Env, Serialized};
use serde::de::DeserializeOwned;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Where the layers come from.
#[derive(Clone, Debug, Default)]
pub struct ConfigSources {
    /// The folder with `base.toml`, `env/` and `algo/`; without one, only `files` and `sets` are
    /// layered (over the schema's defaults).
    pub config_dir: Option<PathBuf>,
    /// A task: a file stem in `env/` (`hopper`), or a task id (`Hopper-v5`, matched against the files'
    /// `env.kind`, else set as `env.kind` directly).
    pub task: Option<String>,
    /// An algorithm file stem in `algo/`.
    pub algo: Option<String>,
    /// User files, in order.
    pub files: Vec<PathBuf>,
    /// `a.b=value` overrides, in order.
    pub sets: Vec<String>,
    /// Environment variables as a layer between the files and `sets`, if any.
    pub env: Option<EnvVars>,
    /// Added to the error for an unknown `kind`, which may be a plugin the program does not link:
    /// how this program links plugins (the CLI names its plugin list).
    pub unknown_kind_hint: Option<String>,
}

/// Environment variables read as config keys: `<prefix>VEC_ENV__NUM_ENVS=8` sets `vec_env.num_envs`.
#[derive(Clone, Debug, Default)]
pub struct EnvVars {
    /// `AEIRL_`, say.
    pub prefix: String,
    /// Variables under the prefix that are not config keys (the program's own settings), without
    /// the prefix.
    pub ignore: Vec<String>,
}

/// `AEIRL_*` variables that are the aeirl programs' own settings, not config keys (logging, the
/// config folder, and the MuJoCo build's).
const PROGRAM_VARIABLES: [&str; 6] = [
    "LOG",
    "CONFIG_DIR",
    "MUJOCO_WHEEL",
    "GYMNASIUM_WHEEL",
    "PYTHON",
    "PKG_CONFIG_DIR",
];

/// The config folder of the aeirl programs when none is given: `$AEIRL_CONFIG_DIR`, else
/// `./configs`, else this repository's `configs/` (for a program run from elsewhere).
pub fn default_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os("AEIRL_CONFIG_DIR") {
        return dir.into();
    }
    let local = PathBuf::from("configs");
    if local.join("base.toml").is_file() {
        return local;
    }
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs")
}

impl ConfigSources {
    /// Sources rooted at a config folder, no environment variables.
    pub fn in_dir(dir: impl Into<PathBuf>) -> Self {
        Self {
            config_dir: Some(dir.into()),
            ..Self::default()
        }
    }

    /// The sources the aeirl programs read: the [`default_dir`] folder and the `AEIRL_*`
    /// variables (but the programs' own settings, `AEIRL_LOG` and the like).
    pub fn standard() -> Self {
        Self {
            env: Some(EnvVars {
                prefix: "AEIRL_".into(),
                ignore: PROGRAM_VARIABLES.iter().map(|s| s.to_string()).collect(),
            }),
            ..Self::in_dir(default_dir())
        }
    }

    /// These layers merged and checked as a run's config ([`Layers::load`], then
    /// [`Layers::run_config`]).
    pub fn load(&self) -> anyhow::Result<crate::settings::RunConfig> {
        Layers::load(self)?.run_config()
    }
}

/// The merged layers, not yet checked against a schema.
pub struct Layers {
    figment: Figment,
    /// [`ConfigSources::unknown_kind_hint`].
    unknown_kind_hint: Option<String>,
    /// The environment variables' prefix, to name a variable in an error.
    env_prefix: String,
}

impl Layers {
    pub fn load(sources: &ConfigSources) -> Result<Self, ConfigError> {
        let dir = sources.config_dir.as_deref();
        let mut layers = match dir {
            Some(dir) => files(&dir.join("base.toml"))?,
            None => Vec::new(),
        };
        if let Some(task) = &sources.task {
            let file = match dir {
                Some(dir) => find_task_file(dir, task)?,
                None => None,
            };
            layers.extend(match file {
                Some(file) => files(&file)?,
                None => vec![Layer::Task(Serialized::default(
                    "env",
                    toml::Value::Table(toml::Table::from_iter([(
                        "kind".to_string(),
                        toml::Value::String(task.clone()),
                    )])),
                ))],
            });
        }
        if let Some(algo) = &sources.algo {
            let Some(dir) = dir else {
                return Err(ConfigError::plain(format!(
                    "the algorithm `{algo}` names a file in a config folder's algo/, and no config folder is set"
                )));
            };
            let file = dir.join("algo").join(format!("{algo}.toml"));
            if !file.is_file() {
                return Err(ConfigError::plain(format!(
                    "no algorithm file {} (known: {})",
                    file.display(),
                    stems(&dir.join("algo")).join(", ")
                )));
            }
            layers.extend(files(&file)?);
        }
        for file in &sources.files {
            layers.extend(files(file)?);
        }
        if let Some(vars) = &sources.env {
            let ignore: Vec<&str> = vars.ignore.iter().map(String::as_str).collect();
            layers.push(Layer::Env(
                Env::prefixed(&vars.prefix)
                    .ignore(&ignore)
                    .split("__")
                    .lowercase(true),
            ));
        }
        for set in &sources.sets {
            let (key, value) = parse_set(set)?;
            layers.push(Layer::Set(SetOverride {
                raw: set.clone(),
                inner: Serialized::default(&key, value),
            }));
        }
        // `[when.<section>.<kind>]` tables apply once the kinds are known: the kinds come from the
        // layers without them (a `when` table may not set a kind), then every layer is merged again
        // with its matching `when` tables right after it, so later layers still override them.
        let plain = merge(&layers, &BTreeMap::new());
        let mut kinds = BTreeMap::new();
        for layer in &layers {
            let Layer::File(file) = layer else { continue };
            for w in &file.when {
                kinds.entry(w.section.clone()).or_insert_with(|| {
                    plain
                        .extract_inner::<toml::Value>(&format!("{}.kind", w.section))
                        .ok()
                        .and_then(|v| v.as_str().map(str::to_owned))
                });
            }
        }
        let figment = if kinds.is_empty() {
            plain
        } else {
            merge(&layers, &kinds)
        };
        let env_prefix = sources
            .env
            .as_ref()
            .map(|v| v.prefix.clone())
            .unwrap_or_default();
        Ok(Self {
            figment,
            env_prefix,
            unknown_kind_hint: sources.unknown_kind_hint.clone(),
        })
    }

    /// Checks the merged config against `T`, naming the key and the file of any problem.
    pub fn extract<T: DeserializeOwned>(&self) -> Result<T, ConfigError> {
        // Through a TOML value (not JSON, which has no infinities: `healthy_z_range = [0.7, inf]`).
        let value: toml::Value = self.figment.extract().map_err(|e| self.figment_error(e))?;
        let value = kind_first(value);
        serde_path_to_error::deserialize(value).map_err(|e| {
            let path = e.path().to_string();
            let message = e.inner().to_string();
            let mut key = (path != ".").then_some(path);
            // An unknown field is reported at its parent: point at the field itself.
            if let Some(field) = backticked(&message, "unknown field `") {
                key = Some(match key {
                    Some(k) if !k.ends_with(&field) => format!("{k}.{field}"),
                    Some(k) => k,
                    None => field,
                });
            }
            let source = key.as_deref().and_then(|k| self.source_of(k));
            let mut message = one_line(&message);
            // A plugin whose crate the program does not link is unknown too: say how to link it.
            if let Some(kind) = backticked(&message, "unknown variant `") {
                message.push_str(&format!(
                    "; if `{kind}` is a plugin's, the program must link its crate"
                ));
                if let Some(hint) = &self.unknown_kind_hint {
                    message.push_str(&format!(": {hint}"));
                }
            }
            ConfigError {
                key,
                source,
                message,
            }
        })
    }

    /// `error` as a one-line [`ConfigError`] naming the key and where its value came from, if it is
    /// (or wraps) an [`InvalidValue`](check::InvalidValue); else `error` as it is.
    pub fn invalid(&self, error: anyhow::Error) -> anyhow::Error {
        match error
            .chain()
            .find_map(|e| e.downcast_ref::<check::InvalidValue>())
        {
            Some(invalid) => ConfigError {
                source: self.source_of(&invalid.key),
                key: Some(invalid.key.clone()),
                message: invalid.message.clone(),
            }
            .into(),
            None => error,
        }
    }

    /// Extracts a [`RunConfig`] and validates every value (errors as [`invalid`](Self::invalid)).
    pub fn run_config(&self) -> anyhow::Result<RunConfig> {
        let config: RunConfig = self.extract()?;
        config.validate().map_err(|e| self.invalid(e))?;
        Ok(config)
    }

    /// The file (or variable, or `--set`) that gave `key` (or its closest parent) its value.
    pub fn source_of(&self, key: &str) -> Option<String> {
        let mut key = key.to_string();
        loop {
            if let Some(meta) = self.figment.find_metadata(&key) {
                return Some(match &meta.source {
                    Some(figment::Source::File(p)) => p.display().to_string(),
                    // Environment variables: name the variable.
                    None if meta.name.contains("environment") => format!(
                        "environment variable {}{}",
                        self.env_prefix,
                        key.replace('.', "__").to_uppercase()
                    ),
                    _ => meta.name.to_string(),
                });
            }
            key = key.rsplit_once('.')?.0.to_string();
        }
    }

    fn figment_error(&self, e: figment::Error) -> ConfigError {
        let key = (!e.path.is_empty()).then(|| e.path.join("."));
        let source = e.metadata.as_ref().map(|m| match &m.source {
            Some(figment::Source::File(p)) => p.display().to_string(),
            _ => m.name.to_string(),
        });
        ConfigError {
            key,
            source,
            message: one_line(&e.kind.to_string()),
        }
    }
}

/// Loads and checks a config in one go.
pub fn load<T: DeserializeOwned>(sources: &ConfigSources) -> Result<T, ConfigError> {
    Layers::load(sources)?.extract()
}

/// One `--set` override, named after itself in error messages.
struct SetOverride {
    raw: String,
    inner: Serialized<toml::Value>,
}

impl figment::Provider for SetOverride {
    fn metadata(&self) -> figment::Metadata {
        figment::Metadata::named(format!("--set {}", self.raw))
    }

    fn data(
        &self,
    ) -> Result<figment::value::Map<figment::Profile, figment::value::Dict>, figment::Error> {
        self.inner.data()
    }
}

/// A file's layers ([`file_layers`]) as merge layers.
fn files(path: &std::path::Path) -> Result<Vec<Layer>, ConfigError> {
    Ok(file_layers(path)?.into_iter().map(Layer::File).collect())
}

/// One config layer, in merge order.
enum Layer {
    File(FileLayer),
    /// A task given as a bare id: `env.kind`.
    Task(Serialized<toml::Value>),
    Env(Env),
    Set(SetOverride),
}

/// The layers merged in order, each file followed by those of its `when` tables whose section has
/// that kind in `kinds` (section -> resolved kind).
fn merge(layers: &[Layer], kinds: &BTreeMap<String, Option<String>>) -> Figment {
    let mut figment = Figment::new();
    for layer in layers {
        figment = match layer {
            Layer::File(file) => {
                let mut figment = figment.merge(file);
                for w in &file.when {
                    if kinds
                        .get(&w.section)
                        .is_some_and(|k| k.as_deref() == Some(&w.kind))
                    {
                        figment = figment.merge(w);
                    }
                }
                figment
            }
            Layer::Task(task) => figment.merge(task),
            Layer::Env(env) => figment.merge(env.clone()),
            Layer::Set(set) => figment.merge(set),
        };
    }
    figment
}

/// Parses `a.b=value`; the value is read as TOML (`0.1`, `true`, `[1, 2]`, `"x"`), else taken as a string.
pub fn parse_set(set: &str) -> Result<(String, toml::Value), ConfigError> {
    let (key, raw) = set
        .split_once('=')
        .ok_or_else(|| ConfigError::plain(format!("--set expects key=value, got `{set}`")))?;
    let key = key.trim();
    if key.is_empty() || key.split('.').any(str::is_empty) {
        return Err(ConfigError::plain(format!(
            "--set has a malformed key `{key}`"
        )));
    }
    let raw = raw.trim();
    let digits = raw.strip_prefix(['+', '-']).unwrap_or(raw).replace('_', "");
    if !digits.is_empty()
        && digits.bytes().all(|b| b.is_ascii_digit())
        && raw.parse::<i64>().is_err()
    {
        return Err(ConfigError {
            key: Some(key.to_string()),
            source: Some(format!("--set {set}")),
            message: format!(
                "{raw} is beyond the range of config integers ({} to {})",
                i64::MIN,
                i64::MAX
            ),
        });
    }
    let value = format!("v = {raw}")
        .parse::<toml::Table>()
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(raw.to_string()));
    Ok((key.to_string(), value))
}

/// Moves every table's `kind` key to the front, so that `typetag` reads the tag first and deserialises
/// the rest in place (which keeps the key paths in error messages).
fn kind_first(value: toml::Value) -> toml::Value {
    match value {
        toml::Value::Table(map) => {
            let mut out = toml::Table::new();
            let mut rest = Vec::new();
            for (k, v) in map {
                if k == "kind" {
                    out.insert(k, kind_first(v));
                } else {
                    rest.push((k, v));
                }
            }
            for (k, v) in rest {
                out.insert(k, kind_first(v));
            }
            toml::Value::Table(out)
        }
        toml::Value::Array(items) => {
            toml::Value::Array(items.into_iter().map(kind_first).collect())
        }
        other => other,
    }
}

fn backticked(message: &str, prefix: &str) -> Option<String> {
    let rest = &message[message.find(prefix)? + prefix.len()..];
    Some(rest[..rest.find('`')?].to_string())
}

#[cfg(test)]
#[path = "tests.rs"]
mod tests;
