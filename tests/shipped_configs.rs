//! Every config file the repository ships loads and validates: each sweep (`aeirl sweep --dry-run`
//! checks every run's layered config, as a run would) and each expert file over its task
//! (`configs/expert/<task>[-<variant>].toml`), so a typo in a file no test runs fails here rather
//! than hours into a sweep.

mod common;
use aeirl_train::config::ConfigSources;
use aeirl_train::settings::RunConfig;
use std::path::{Path, PathBuf};

fn toml_files(dir: &Path) -> Vec<PathBuf> {
    let mut files = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            files.extend(toml_files(&path));
        } else if path.extension().is_some_and(|e| e == "toml") {
            files.push(path);
        }
    }
    files.sort();
    files
}

#[test]
fn every_sweep_file_expands_to_valid_runs() {
    let dir = tempfile::tempdir().unwrap();
    let sweeps = toml_files(&common::config_dir().join("sweeps"));
    assert!(sweeps.len() >= 20, "{sweeps:?}");
    for file in sweeps {
        let o = common::aeirl(
            &["sweep", "--config", file.to_str().unwrap(), "--dry-run"],
            dir.path(),
        );
        assert!(
            o.status.success() && String::from_utf8_lossy(&o.stdout).contains(" runs into "),
            "{}: {}",
            file.display(),
            String::from_utf8_lossy(&o.stderr)
        );
    }
}

#[test]
fn every_expert_file_loads_over_its_task() {
    aeirl::plugins::install(&aeirl::builtin_plugins()).unwrap();
    let experts = toml_files(&common::config_dir().join("expert"));
    assert!(experts.len() >= 8, "{experts:?}");
    for file in experts {
        let stem = file.file_stem().unwrap().to_str().unwrap();
        let task = stem.split('-').next().unwrap();
        let sources = ConfigSources {
            task: Some(task.into()),
            files: vec![file.clone()],
            ..ConfigSources::in_dir(common::config_dir())
        };
        let config: RunConfig = aeirl_train::config::load(&sources)
            .unwrap_or_else(|e| panic!("{}: {e:#}", file.display()));
        config
            .validate()
            .unwrap_or_else(|e| panic!("{}: {e:#}", file.display()));
        assert!(config.train.total_steps > 0, "{}", file.display());
    }
}
