//! Config files as layers: `include = [...]` chains, `[when.<section>.<kind>]` tables, and the task
//! file of a config folder.

use super::error::{ConfigError, one_line};
use figment::providers::Serialized;
use std::path::{Path, PathBuf};

/// A file's layers: the files its `include = [...]` names (paths relative to the file's folder), each
/// with its own includes, in order, then the file itself, so that the file overrides what it includes.
/// `configs/algo/aeirl.toml` includes `../profile/aeirl-schedule.toml`, the schedule every AE variant
/// shares.
pub(super) fn file_layers(path: &Path) -> Result<Vec<FileLayer>, ConfigError> {
    let mut layers = Vec::new();
    collect_file_layers(path, &mut Vec::new(), &mut layers)?;
    Ok(layers)
}

fn collect_file_layers(
    path: &Path,
    including: &mut Vec<PathBuf>,
    layers: &mut Vec<FileLayer>,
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
    layers.push(file);
    Ok(())
}

/// A TOML file's settings, and its `when` tables apart.
pub(super) struct FileLayer {
    path: PathBuf,
    table: toml::Table,
    pub(super) when: Vec<When>,
}

/// `[when.<section>.<kind>]`: settings of `[<section>]` that apply only when its `kind` is `<kind>`.
/// `[when.reward.adversarial.score] init = "xavier"` sets `reward.score.init` for the adversarial
/// reward models (AEIRL, GAIL, ...) and leaves a PWIL or BC config alone, so one file can hold
/// settings for several plugin kinds.
pub(super) struct When {
    pub(super) section: String,
    pub(super) kind: String,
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

pub(super) fn find_task_file(dir: &Path, task: &str) -> Result<Option<PathBuf>, ConfigError> {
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

pub(super) fn stems(dir: &Path) -> Vec<String> {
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
