//! Layered configuration with figment.
//!
//! Layers, lowest first: `configs/base.toml` < a task file (`configs/env/<task>.toml`) < an algorithm file
//! (`configs/algo/<name>.toml`) < user files (`--config`, in order) < environment variables (a prefix
//! the caller names, `AEIRL_` for the CLI; `__` for nesting: `AEIRL_ENV__RESET_NOISE_SCALE=0.1`) <
//! `--set a.b=value`. The config folder is the caller's too ([`ConfigSources`]).
//!
//! Errors name the key path and the file the offending value came from, and fit on one line.

use crate::check;
use crate::env::EnvConfig;
use crate::imitation::ImitationConfig;
use crate::optimizer::OptimizerConfig;
use crate::reward::RewardConfig;
use figment::Figment;
use figment::providers::{Env, Serialized};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

/// The settings every run shares. Later issues add sections (reward model, optimiser, ...).
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunConfig {
    /// Master seed; environment `i` of a vectorised run is seeded with `seed + i`.
    pub seed: u64,
    /// Where runs write their outputs.
    pub out_dir: PathBuf,
    /// How many environment copies run side by side, and on how many threads.
    #[serde(default)]
    pub vec_env: VecEnvConfig,
    /// The task.
    pub env: Box<dyn EnvConfig>,
    /// The policy optimiser (`kind = "trpo"`, `"ppo"`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub optimizer: Option<Box<dyn OptimizerConfig>>,
    /// The training schedule.
    #[serde(default)]
    pub train: TrainConfig,
    /// The reward model an imitation run learns from (`kind = "adversarial"`, `"pwil"`, ...).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reward: Option<Box<dyn RewardConfig>>,
    /// Demonstrations, noise and the imitation schedule.
    #[serde(default)]
    pub imitation: ImitationConfig,
}

impl RunConfig {
    /// One environment of the task as the learner sees it: `env`'s, with the absorbing-state
    /// indicator dimension when `imitation.absorbing` is on.
    pub fn build_env(&self) -> anyhow::Result<Box<dyn crate::Environment>> {
        Ok(self.wrap_env(self.env.build()?))
    }

    /// The task's environment `env` as the learner sees it (see [`build_env`](Self::build_env)).
    pub fn wrap_env(&self, env: Box<dyn crate::Environment>) -> Box<dyn crate::Environment> {
        match self.imitation.absorbing {
            true => Box::new(crate::absorbing::Indicator::new(env)),
            false => env,
        }
    }

    /// The task's spec and the learner's (the task's with the absorbing indicator dimension when
    /// `imitation.absorbing` is on), from one environment build.
    pub fn specs(&self) -> anyhow::Result<(crate::EnvSpec, crate::EnvSpec)> {
        let env = self.env.build()?;
        let task = env.spec().clone();
        Ok((task, self.wrap_env(env).spec().clone()))
    }

    /// Checks what the schema cannot: every value's range, in every section present. A failure is
    /// an [`InvalidValue`](crate::check::InvalidValue) naming the key (see [`Layers::invalid`]).
    pub fn validate(&self) -> anyhow::Result<()> {
        check::count("vec_env.num_envs", self.vec_env.num_envs as u64)?;
        check::count("vec_env.threads", self.vec_env.threads as u64)?;
        self.env.validate()?;
        if let Some(optimizer) = &self.optimizer {
            optimizer.validate()?;
        }
        self.train.validate()?;
        if let Some(reward) = &self.reward {
            reward.validate()?;
        }
        self.imitation.validate()?;
        Ok(())
    }

    /// [`validate`](Self::validate), and the combinations an imitation run needs.
    pub fn validate_imitation(&self) -> anyhow::Result<()> {
        use crate::imitation::Mode;
        self.validate()?;
        if let (Mode::Reward, None) = (&self.imitation.mode, &self.reward) {
            anyhow::bail!(
                "no [reward] section: choose a reward model (e.g. --algo aeirl, or --set reward.kind=pwil), or set imitation.mode = \"bc\""
            );
        }
        if self.imitation.mode == Mode::Reward && self.optimizer.is_none() {
            anyhow::bail!("no [optimizer] section: set one, e.g. --set optimizer.kind=trpo");
        }
        Ok(())
    }
}

/// The training schedule shared by every training command.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrainConfig {
    /// How long to train, in `unit`s.
    pub total_steps: u64,
    /// The unit of `total_steps`: `env_steps` (real environment steps), `counted_steps` (the
    /// authors' counter, about a third of them: see [`StepUnit::CountedSteps`]) or `iterations`.
    pub unit: StepUnit,
    /// Evaluate (policy mode, `eval_episodes` episodes) every this many `cadence_unit`s.
    pub eval_every: u64,
    pub eval_episodes: usize,
    /// Write a checkpoint every this many `cadence_unit`s (and at the end).
    pub checkpoint_every: u64,
    /// Save the policy every this many `cadence_unit`s (and before the first update) into
    /// `<run>/snapshots/<env steps>`, for analyses over policy levels (`aeirl analyze denseness`).
    /// 0: no snapshots.
    pub snapshot_every: u64,
    /// The unit of `eval_every`, `checkpoint_every`, `snapshot_every` and `log_every` (as `unit`).
    pub cadence_unit: StepUnit,
    /// Write a `metrics.csv` row at least every this many `cadence_unit`s (and at every checkpoint
    /// and the end); a row stands for the iterations since the previous one: their statistics
    /// averaged, their `time/*` columns summed. 1: a row per iteration. Off-policy learners, whose
    /// iteration is one env step, set it higher.
    pub log_every: u64,
    /// Also write every logged row as TensorBoard scalars into `<run>/tensorboard/` (at the row's
    /// env step; behaviour cloning's at its iteration).
    pub tensorboard: bool,
}

/// How training time is counted. Every run logs all three (`env_steps`, `counted_steps`,
/// `iteration` columns of `metrics.csv` and `eval.csv`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StepUnit {
    /// Real environment steps.
    #[default]
    EnvSteps,
    /// The authors' "timesteps" (OpenAI baselines' GAIL counter): per iteration, the lengths of
    /// the episodes that end inside its *last* policy-update rollout. About a third of the env
    /// steps at 3 updates per iteration: their `--num_timesteps 1e7` is about 3e7 env steps.
    CountedSteps,
    /// Loop iterations (policy updates plus reward-model updates; for BC, its steps).
    Iterations,
}

impl TrainConfig {
    /// Every count at least 1 (`snapshot_every` 0 means no snapshots).
    pub fn validate(&self) -> check::Check {
        check::count("train.total_steps", self.total_steps)?;
        check::count("train.eval_every", self.eval_every)?;
        check::count("train.eval_episodes", self.eval_episodes as u64)?;
        check::count("train.checkpoint_every", self.checkpoint_every)?;
        check::count("train.log_every", self.log_every)
    }
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            total_steps: 1_000_000,
            eval_every: 20_480,
            eval_episodes: 10,
            checkpoint_every: 102_400,
            snapshot_every: 0,
            unit: StepUnit::EnvSteps,
            cadence_unit: StepUnit::EnvSteps,
            log_every: 1,
            tensorboard: true,
        }
    }
}

/// Settings of the vectorised environment.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VecEnvConfig {
    pub num_envs: usize,
    /// Worker threads; 1 steps the copies in the calling thread.
    pub threads: usize,
}

impl Default for VecEnvConfig {
    fn default() -> Self {
        Self {
            num_envs: 1,
            threads: 1,
        }
    }
}

/// A config error, ready to print as one line.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigError {
    /// The dotted key path of the offending value, when known.
    pub key: Option<String>,
    /// The file (or other source) the value came from, when known.
    pub source: Option<String>,
    pub message: String,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "config error")?;
        if let Some(key) = &self.key {
            write!(f, " at `{key}`")?;
        }
        if let Some(source) = &self.source {
            write!(f, " (from {source})")?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for ConfigError {}

impl ConfigError {
    fn plain(message: impl Into<String>) -> Self {
        Self {
            key: None,
            source: None,
            message: message.into(),
        }
    }
}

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

impl ConfigSources {
    /// Sources rooted at a config folder, no environment variables.
    pub fn in_dir(dir: impl Into<PathBuf>) -> Self {
        Self {
            config_dir: Some(dir.into()),
            ..Self::default()
        }
    }
}

/// The merged layers, not yet checked against a schema.
pub struct Layers {
    figment: Figment,
    /// The environment variables' prefix, to name a variable in an error.
    env_prefix: String,
}

impl Layers {
    pub fn load(sources: &ConfigSources) -> Result<Self, ConfigError> {
        let dir = sources.config_dir.as_deref();
        let mut layers = match dir {
            Some(dir) => file_layers(&dir.join("base.toml"))?,
            None => Vec::new(),
        };
        if let Some(task) = &sources.task {
            let file = match dir {
                Some(dir) => find_task_file(dir, task)?,
                None => None,
            };
            layers.extend(match file {
                Some(file) => file_layers(&file)?,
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
            layers.extend(file_layers(&file)?);
        }
        for file in &sources.files {
            layers.extend(file_layers(file)?);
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
                    "; if `{kind}` is a plugin's, the program must link its crate: call the crate's `link()` at start-up (`aeirl::link_plugins()` links the built-in ones)"
                ));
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

/// A resolved config as TOML text (what every run writes next to its outputs), floats tidied
/// ([`tidy_floats`]).
pub fn to_toml<T: Serialize>(config: &T) -> anyhow::Result<String> {
    let mut table = toml::Table::try_from(config)?;
    tidy_floats(&mut table);
    Ok(toml::to_string_pretty(&table)?)
}

/// Writes every float that is exactly an f32 as that f32's shortest decimal: an f32 config field
/// serialises widened to f64 (0.99 as 0.9900000095367432), and the short form reads back to the
/// same f32. Floats that are not f32 values (an f64 field's 0.99) are left as they are.
pub fn tidy_floats(table: &mut toml::Table) {
    fn tidy(value: &mut toml::Value) {
        match value {
            toml::Value::Float(x) if x.is_finite() && (*x as f32) as f64 == *x => {
                *x = (*x as f32).to_string().parse().unwrap_or(*x);
            }
            toml::Value::Table(t) => t.iter_mut().for_each(|(_, v)| tidy(v)),
            toml::Value::Array(a) => a.iter_mut().for_each(tidy),
            _ => {}
        }
    }
    table.iter_mut().for_each(|(_, v)| tidy(v));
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

/// A file's layers: the files its `include = [...]` names (paths relative to the file's folder), each
/// with its own includes, in order, then the file itself, so that the file overrides what it includes.
/// `configs/algo/aeirl.toml` includes `../profile/aeirl-schedule.toml`, the schedule every AE variant
/// shares.
fn file_layers(path: &Path) -> Result<Vec<Layer>, ConfigError> {
    let mut layers = Vec::new();
    collect_file_layers(path, &mut Vec::new(), &mut layers)?;
    Ok(layers)
}

fn collect_file_layers(
    path: &Path,
    including: &mut Vec<PathBuf>,
    layers: &mut Vec<Layer>,
) -> Result<(), ConfigError> {
    let mut file = FileLayer::read(path)?;
    let error = |message: String| ConfigError {
        key: Some("include".into()),
        source: Some(path.display().to_string()),
        message,
    };
    let includes: Vec<String> = match file.table.remove("include") {
        None => Vec::new(),
        Some(value) => value
            .try_into()
            .map_err(|_| error("`include` is a list of file paths".into()))?,
    };
    let here = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
    if including.contains(&here) {
        return Err(error(format!(
            "{} includes itself (through {})",
            path.display(),
            including
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(" -> ")
        )));
    }
    including.push(here);
    let folder = path.parent().unwrap_or(Path::new("."));
    for include in includes {
        let target = folder.join(&include);
        if !target.is_file() {
            return Err(error(format!(
                "no file {include} (looked for {})",
                target.display()
            )));
        }
        collect_file_layers(&target, including, layers)?;
    }
    including.pop();
    layers.push(Layer::File(file));
    Ok(())
}

/// A TOML file's settings, and its `when` tables apart.
struct FileLayer {
    path: PathBuf,
    table: toml::Table,
    when: Vec<When>,
}

/// `[when.<section>.<kind>]`: settings of `[<section>]` that apply only when its `kind` is `<kind>`.
/// `[when.reward.adversarial.score] init = "xavier"` sets `reward.score.init` for the adversarial
/// reward models (AEIRL, GAIL, ...) and leaves a PWIL or BC config alone, so one file can hold
/// settings for several plugin kinds.
struct When {
    section: String,
    kind: String,
    /// `{ <section> = settings }`.
    table: toml::Table,
    path: PathBuf,
}

impl FileLayer {
    fn read(path: &Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            ConfigError::plain(format!("cannot read config file {}: {e}", path.display()))
        })?;
        let error = |key: Option<String>, message: String| ConfigError {
            key,
            source: Some(path.display().to_string()),
            message,
        };
        // Parse here so that a syntax error names the file and line.
        let mut table = text
            .parse::<toml::Table>()
            .map_err(|e| error(None, one_line(&e.to_string())))?;
        let mut when = Vec::new();
        let shape = || {
            let message =
                "`when` holds tables [when.<section>.<kind>], e.g. [when.reward.adversarial]";
            error(Some("when".into()), message.into())
        };
        if let Some(value) = table.remove("when") {
            let toml::Value::Table(sections) = value else {
                return Err(shape());
            };
            for (section, kinds) in sections {
                let toml::Value::Table(kinds) = kinds else {
                    return Err(shape());
                };
                for (kind, settings) in kinds {
                    let toml::Value::Table(settings) = settings else {
                        return Err(shape());
                    };
                    if settings.contains_key("kind") {
                        return Err(error(
                            Some(format!("when.{section}.{kind}.kind")),
                            "a `when` table cannot choose the kind it depends on".into(),
                        ));
                    }
                    when.push(When {
                        table: toml::Table::from_iter([(section.clone(), settings.into())]),
                        section: section.clone(),
                        kind,
                        path: path.to_path_buf(),
                    });
                }
            }
        }
        Ok(Self {
            path: path.to_path_buf(),
            table,
            when,
        })
    }
}

impl figment::Provider for FileLayer {
    fn metadata(&self) -> figment::Metadata {
        figment::Metadata::from("TOML file", figment::Source::File(self.path.clone()))
    }

    fn data(
        &self,
    ) -> Result<figment::value::Map<figment::Profile, figment::value::Dict>, figment::Error> {
        Serialized::defaults(&self.table).data()
    }
}

impl figment::Provider for When {
    fn metadata(&self) -> figment::Metadata {
        figment::Metadata::from(
            format!("[when.{}.{}]", self.section, self.kind),
            figment::Source::File(self.path.clone()),
        )
    }

    fn data(
        &self,
    ) -> Result<figment::value::Map<figment::Profile, figment::value::Dict>, figment::Error> {
        Serialized::defaults(&self.table).data()
    }
}

fn find_task_file(dir: &Path, task: &str) -> Result<Option<PathBuf>, ConfigError> {
    let env_dir = dir.join("env");
    let direct = env_dir.join(format!("{}.toml", task.to_lowercase()));
    if direct.is_file() {
        return Ok(Some(direct));
    }
    let Ok(entries) = std::fs::read_dir(&env_dir) else {
        return Ok(None);
    };
    let mut files: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
    files.sort();
    for file in files {
        let Ok(text) = std::fs::read_to_string(&file) else {
            continue;
        };
        let kind = text
            .parse::<toml::Table>()
            .ok()
            .and_then(|t| t.get("env")?.get("kind")?.as_str().map(str::to_owned));
        if kind.as_deref() == Some(task) {
            return Ok(Some(file));
        }
    }
    Ok(None)
}

fn stems(dir: &Path) -> Vec<String> {
    let mut out: Vec<String> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .filter_map(|e| {
            let p = e.ok()?.path();
            if p.extension()? != "toml" {
                return None;
            }
            Some(p.file_stem()?.to_string_lossy().into_owned())
        })
        .collect();
    out.sort();
    out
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

fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::tests::WalkConfig;
    use std::fs;

    /// A config folder: base.toml, env/walk.toml, algo/fast.toml.
    fn folder() -> tempfile::TempDir {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path();
        fs::create_dir_all(p.join("env")).unwrap();
        fs::create_dir_all(p.join("algo")).unwrap();
        fs::write(
            p.join("base.toml"),
            "seed = 1\nout_dir = \"runs\"\n[env]\nkind = \"Walk-v0\"\n",
        )
        .unwrap();
        fs::write(
            p.join("env/walk.toml"),
            "[env]\nkind = \"Walk-v0\"\nstep_size = 0.2\n",
        )
        .unwrap();
        fs::write(p.join("algo/fast.toml"), "[vec_env]\nnum_envs = 4\n").unwrap();
        dir
    }

    fn sources(dir: &Path) -> ConfigSources {
        ConfigSources::in_dir(dir)
    }

    /// The resolved test-task config.
    fn walk(config: &RunConfig) -> WalkConfig {
        let mut table = crate::registry::config_table(&config.env).unwrap();
        assert_eq!(table.remove("kind").unwrap().as_str(), Some("Walk-v0"));
        table.try_into().unwrap()
    }

    #[test]
    fn layers_apply_in_order() {
        let dir = folder();
        let user1 = dir.path().join("u1.toml");
        let user2 = dir.path().join("u2.toml");
        fs::write(
            &user1,
            "seed = 2\n[env]\nstep_size = 0.3\nmax_episode_steps = 9\n",
        )
        .unwrap();
        fs::write(&user2, "seed = 3\n").unwrap();
        let mut s = sources(dir.path());
        s.task = Some("walk".into());
        s.algo = Some("fast".into());
        let c: RunConfig = load(&s).unwrap();
        assert_eq!(
            (c.seed, walk(&c).step_size, c.vec_env.num_envs),
            (1, 0.2, 4)
        );
        s.files = vec![user1.clone(), user2.clone()];
        let c: RunConfig = load(&s).unwrap();
        assert_eq!(
            (c.seed, walk(&c).step_size, walk(&c).max_episode_steps),
            (3, 0.3, 9)
        );
        s.sets = vec!["env.step_size=0.5".into(), "seed=7".into()];
        let c: RunConfig = load(&s).unwrap();
        assert_eq!((c.seed, walk(&c).step_size), (7, 0.5));
        // A task id finds the file whose env.kind matches.
        let mut s = sources(dir.path());
        s.task = Some("Walk-v0".into());
        assert_eq!(walk(&load::<RunConfig>(&s).unwrap()).step_size, 0.2);
    }

    #[test]
    fn an_included_file_applies_before_the_file_that_includes_it() {
        let dir = folder();
        let p = dir.path();
        let write = |name: &str, text: &str| fs::write(p.join(name), text).unwrap();
        fs::create_dir_all(p.join("profile")).unwrap();
        write(
            "profile/shared.toml",
            "seed = 7\n[vec_env]\nnum_envs = 3\n[env]\nstep_size = 0.4\n",
        );
        write(
            "algo/fast.toml",
            "include = [\"../profile/shared.toml\"]\n[vec_env]\nnum_envs = 4\n",
        );
        let mut s = sources(p);
        s.task = Some("walk".into());
        s.algo = Some("fast".into());
        let c: RunConfig = load(&s).unwrap();
        // The including file wins over what it includes; the include wins over earlier layers.
        assert_eq!(
            (c.seed, c.vec_env.num_envs, walk(&c).step_size),
            (7, 4, 0.4)
        );
        let user = p.join("u.toml");
        fs::write(&user, "seed = 8\n").unwrap();
        s.files = vec![user];
        assert_eq!(load::<RunConfig>(&s).unwrap().seed, 8);

        write("algo/fast.toml", "include = [\"../profile/none.toml\"]\n");
        let e = load::<RunConfig>(&s).unwrap_err().to_string();
        assert!(e.contains("none.toml") && e.contains("fast.toml"), "{e}");

        write("profile/shared.toml", "include = [\"../algo/fast.toml\"]\n");
        write("algo/fast.toml", "include = [\"../profile/shared.toml\"]\n");
        let e = load::<RunConfig>(&s).unwrap_err().to_string();
        assert!(e.contains("includes itself"), "{e}");

        write("algo/fast.toml", "include = \"../profile/shared.toml\"\n");
        let e = load::<RunConfig>(&s).unwrap_err().to_string();
        assert!(e.contains("list of file paths"), "{e}");
    }

    #[test]
    fn when_tables_apply_only_to_their_kind_and_yield_to_later_layers() {
        let dir = folder();
        let profile = dir.path().join("profile.toml");
        fs::write(
            &profile,
            concat!(
                "seed = 5\n",
                "[when.env.\"Walk-v0\"]\nstep_size = 0.4\n",
                "[when.env.\"Run-v0\"]\nstep_size = 9.0\nno_such_field = 1\n",
                // A section this config does not have (no [reward]): ignored.
                "[when.reward.adversarial.score]\ninit = \"xavier\"\n",
            ),
        )
        .unwrap();
        let mut s = sources(dir.path());
        s.task = Some("walk".into());
        s.files = vec![profile.clone()];
        let c: RunConfig = load(&s).unwrap();
        assert_eq!((c.seed, walk(&c).step_size), (5, 0.4));
        assert!(c.reward.is_none());
        // A later layer overrides a `when` value, as it would a plain one.
        s.sets = vec!["env.step_size=0.6".into()];
        assert_eq!(walk(&load::<RunConfig>(&s).unwrap()).step_size, 0.6);
        // A `when` table placed before a layer that sets the same key yields to it.
        let later = dir.path().join("later.toml");
        fs::write(&later, "[env]\nstep_size = 0.7\n").unwrap();
        s.sets.clear();
        s.files = vec![profile.clone(), later];
        assert_eq!(walk(&load::<RunConfig>(&s).unwrap()).step_size, 0.7);
        // Its errors name the key and the file.
        fs::write(&profile, "[when.env.\"Walk-v0\"]\nstep_sise = 1.0\n").unwrap();
        s.files = vec![profile.clone()];
        let e = load::<RunConfig>(&s).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("env.step_sise"));
        assert!(e.to_string().contains("profile.toml"), "{e}");
        fs::write(&profile, "[when.env.\"Walk-v0\"]\nkind = \"Run-v0\"\n").unwrap();
        let e = load::<RunConfig>(&s).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("when.env.Walk-v0.kind"));
        fs::write(&profile, "when = 3\n").unwrap();
        assert!(
            load::<RunConfig>(&s)
                .unwrap_err()
                .to_string()
                .contains("[when.<section>.<kind>]")
        );
    }

    #[test]
    fn without_a_config_folder_only_files_and_sets_are_layered() {
        let dir = folder();
        // A base.toml that would set num_envs, in the working directory's way.
        fs::write(
            dir.path().join("base.toml"),
            "seed = 1\nout_dir = \"runs\"\n[vec_env]\nnum_envs = 9\n",
        )
        .unwrap();
        let user = dir.path().join("user.toml");
        fs::write(
            &user,
            "seed = 7\nout_dir = \"r\"\n[vec_env]\nthreads = 2\n[env]\nkind = \"Walk-v0\"\n",
        )
        .unwrap();
        let s = ConfigSources {
            files: vec![user],
            sets: vec!["vec_env.threads=3".into()],
            ..ConfigSources::default()
        };
        let c: RunConfig = load(&s).unwrap();
        assert_eq!((c.seed, c.vec_env.threads), (7, 3));
        assert_eq!(
            c.vec_env.num_envs,
            VecEnvConfig::default().num_envs,
            "no base.toml"
        );
        let err = load::<RunConfig>(&ConfigSources {
            algo: Some("fast".into()),
            ..s
        })
        .unwrap_err()
        .to_string();
        assert!(err.contains("no config folder"), "{err}");
    }

    #[test]
    fn environment_variables_sit_between_files_and_set() {
        let dir = folder();
        // Only this test uses this prefix; `LOG` under it is a program setting, ignored.
        let vars = [
            ("CFGTEST_VEC_ENV__THREADS", "3"),
            ("CFGTEST_VEC_ENV__NUM_ENVS", "6"),
            ("CFGTEST_LOG", "debug"),
        ];
        for (k, v) in vars {
            unsafe { std::env::set_var(k, v) };
        }
        let mut s = sources(dir.path());
        s.env = Some(EnvVars {
            prefix: "CFGTEST_".into(),
            ignore: vec!["LOG".into()],
        });
        s.algo = Some("fast".into());
        s.sets = vec!["vec_env.num_envs=8".into()];
        let c = load::<RunConfig>(&s);
        s.env.as_mut().unwrap().ignore.clear();
        let unignored = load::<RunConfig>(&s).unwrap_err().to_string();
        for (k, _) in vars {
            unsafe { std::env::remove_var(k) };
        }
        let c = c.unwrap();
        assert_eq!((c.vec_env.threads, c.vec_env.num_envs), (3, 8));
        assert!(unignored.contains("CFGTEST_LOG"), "{unignored}");
    }

    #[test]
    fn errors_name_the_key_and_the_file() {
        let dir = folder();
        let user = dir.path().join("user.toml");
        let err = |body: &str, sets: &[&str]| {
            fs::write(&user, body).unwrap();
            let mut s = sources(dir.path());
            s.files = vec![user.clone()];
            s.sets = sets.iter().map(|x| x.to_string()).collect();
            load::<RunConfig>(&s).unwrap_err()
        };
        let e = err("[env]\nstep_sise = 1.0\n", &[]);
        assert_eq!(e.key.as_deref(), Some("env.step_sise"));
        assert_eq!(
            e.source.as_deref(),
            Some(user.display().to_string().as_str())
        );
        assert!(e.message.contains("unknown field `step_sise`"), "{e}");

        let e = err("[env]\nstep_size = \"big\"\n", &[]);
        assert_eq!(e.key.as_deref(), Some("env.step_size"));
        assert!(e.message.contains("invalid type"), "{e}");

        let e = err("[env]\nkind = \"Wlak-v0\"\n", &[]);
        assert_eq!(e.key.as_deref(), Some("env.kind"));
        assert!(
            e.message.contains("unknown variant `Wlak-v0`") && e.message.contains("`Walk-v0`"),
            "{e}"
        );
        assert!(e.message.contains("call the crate's `link()`"), "{e}");

        let e = err("", &["vec_env.threads=-2"]);
        assert_eq!(e.source.as_deref(), Some("--set vec_env.threads=-2"));

        let e = err("seed = [\n", &[]);
        assert!(e.to_string().contains("TOML parse error"), "{e}");
        assert!(!e.to_string().contains('\n'), "one line: {e}");

        let mut s = sources(dir.path());
        s.files = vec![dir.path().join("missing.toml")];
        assert!(
            load::<RunConfig>(&s)
                .unwrap_err()
                .message
                .contains("cannot read config file")
        );
        let mut s = sources(dir.path());
        s.algo = Some("slow".into());
        assert!(
            load::<RunConfig>(&s)
                .unwrap_err()
                .message
                .contains("known: fast")
        );
    }

    #[test]
    fn set_values_are_read_as_toml() {
        assert_eq!(
            parse_set("a.b=0.1").unwrap(),
            ("a.b".into(), toml::Value::Float(0.1))
        );
        assert_eq!(
            parse_set("a=[1, 2]").unwrap().1,
            toml::Value::Array(vec![1.into(), 2.into()])
        );
        assert_eq!(
            parse_set("a=Hopper-v5").unwrap().1,
            toml::Value::String("Hopper-v5".into())
        );
        assert!(parse_set("a..b=1").is_err());
        assert!(parse_set("novalue").is_err());
    }

    #[test]
    fn infinities_survive_the_round_trip() {
        let dir = folder();
        let user = dir.path().join("inf.toml");
        fs::write(&user, "[env]\nstep_size = inf\n").unwrap();
        let mut s = sources(dir.path());
        s.files = vec![user];
        let c: RunConfig = load(&s).unwrap();
        assert_eq!(walk(&c).step_size, f64::INFINITY);
        let back = dir.path().join("back.toml");
        fs::write(&back, to_toml(&c).unwrap()).unwrap();
        let mut s = sources(dir.path());
        s.files = vec![back];
        assert_eq!(
            walk(&load::<RunConfig>(&s).unwrap()).step_size,
            f64::INFINITY
        );
    }

    #[test]
    fn resolved_config_round_trips() {
        let dir = folder();
        let c: RunConfig = load(&sources(dir.path())).unwrap();
        let text = to_toml(&c).unwrap();
        assert!(text.contains("kind = \"Walk-v0\""), "{text}");
        let back = dir.path().join("resolved.toml");
        fs::write(&back, &text).unwrap();
        let mut s = sources(dir.path());
        s.files = vec![back];
        let again: RunConfig = load(&s).unwrap();
        assert_eq!(to_toml(&again).unwrap(), text);
    }

    #[test]
    fn f32_values_are_written_short_and_read_back_the_same() {
        let mut t: toml::Table = toml::from_str(
            "a = 0.9900000095367432\nb = 0.99\n[c]\nd = [0.004999999888241291, 1e-8, 2.5]",
        )
        .unwrap();
        tidy_floats(&mut t);
        let text = toml::to_string(&t).unwrap();
        assert!(text.contains("a = 0.99\n"), "{text}");
        assert!(text.contains("b = 0.99\n"), "{text}");
        assert!(text.contains("d = [0.005, 0.00000001, 2.5]"), "{text}");
        let back: toml::Table = toml::from_str(&text).unwrap();
        let a = back["a"].as_float().unwrap();
        assert_eq!(a as f32, 0.99f32);
        // An f64 that is not an f32 value keeps every digit.
        assert_eq!(back["b"].as_float().unwrap(), 0.99f64);
    }

    #[test]
    fn registry_lists_the_test_plugin() {
        assert!(crate::registry::kinds("env").contains(&"Walk-v0".to_string()));
    }
}
