//! A training as a program's command line describes it ([`RunSpec`]): config layers, the run
//! folder (by default named by [`run_name`]), and what to do with an earlier run there; and what it
//! is asked to learn from ([`Objective`]).

use crate::config::ConfigSources;
use crate::imitation::Mode;
use crate::settings::RunConfig;
use crate::trainer::Trainer;
use anyhow::Result;
use std::path::PathBuf;

/// What the command line asks a training for (and names its run folder by, [`run_name`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Objective {
    /// The environment's reward (experts): [`Teacher::Environment`](crate::Teacher::Environment).
    Environment,
    /// Demonstrations, as `[imitation]` and `[reward]` say: [`Teacher::from_config`](crate::Teacher::from_config).
    Imitation,
}

/// A training described by config layers: [`RunSpec::from_layers`], then the options, then
/// [`RunSpec::trainer`] (or [`RunSpec::run`]).
#[derive(Clone, Debug)]
pub struct RunSpec {
    /// The config layers.
    pub layers: ConfigSources,
    /// What it learns from.
    pub objective: Objective,
    /// The run folder; by default `<out_dir>/<run_name>-<task id>-s<seed>`.
    pub run_dir: Option<PathBuf>,
    /// Continue the run in the folder from its checkpoint. With a run folder and no layers of its
    /// own (no task, algorithm, files or overrides), the run continues with the config it
    /// trained with (its `config.toml`).
    pub resume: bool,
    /// Start over: delete what an earlier run left in the folder first.
    pub fresh: bool,
    /// With `resume`, continue an off-policy run whose checkpoint holds no replay buffer from an
    /// empty one.
    pub empty_replay: bool,
}

impl RunSpec {
    /// A fresh run of `layers` learning from `objective`, into its default folder.
    pub fn from_layers(layers: ConfigSources, objective: Objective) -> Self {
        Self {
            layers,
            objective,
            run_dir: None,
            resume: false,
            fresh: false,
            empty_replay: false,
        }
    }

    /// The config it trains: the layers', or with `resume` and no layers of its own the run
    /// folder's `config.toml`.
    pub fn config(&self) -> Result<RunConfig> {
        let l = &self.layers;
        let alone = l.task.is_none() && l.algo.is_none() && l.files.is_empty() && l.sets.is_empty();
        let own_config = self.run_dir.as_ref().map(|d| d.join("config.toml"));
        match own_config.filter(|f| self.resume && alone && f.is_file()) {
            Some(file) => ConfigSources {
                files: vec![file],
                ..Default::default()
            }
            .load(),
            None => self.layers.load(),
        }
    }

    /// The trainer of this run: its config, its run folder, its options, and for imitation the
    /// demonstrations and reward model of `[imitation]` and `[reward]` (the dataset's path
    /// resolved against the layers' config folder).
    pub fn trainer(&self) -> Result<Trainer> {
        let config = self.config()?;
        let run_dir = match &self.run_dir {
            Some(dir) => dir.clone(),
            None => {
                let task = config.env.build()?.spec().id.clone();
                let name = run_name(&config, self.layers.algo.as_deref(), self.objective, &task);
                config
                    .out_dir
                    .join(format!("{name}-{task}-s{}", config.seed))
            }
        };
        let trainer = Trainer::new(config, run_dir)
            .resume(self.resume)
            .fresh(self.fresh)
            .empty_replay(self.empty_replay);
        Ok(match self.objective {
            Objective::Environment => trainer,
            // With no config folder, a dataset's relative path resolves against the working
            // directory only (`imitation::resolve` finds no project folder above "").
            Objective::Imitation => {
                trainer.imitate(self.layers.config_dir.clone().unwrap_or_default())
            }
        })
    }

    /// Builds the [`trainer`](Self::trainer) and trains.
    pub fn run(&self) -> Result<crate::TrainOutcome> {
        self.trainer()?.run()
    }
}

/// A run's name (its default folder is `<out_dir>/<name>-<task id>-s<seed>`): `algo` (the
/// algorithm file it came from) if given, else what the config trains; noisy demonstrations add
/// `-noise<sigma>`.
pub fn run_name(
    config: &RunConfig,
    algo: Option<&str>,
    objective: Objective,
    task: &str,
) -> String {
    let kind = |t: Option<toml::Table>| {
        t.and_then(|t| t.get("kind").and_then(|k| k.as_str()).map(str::to_owned))
    };
    let base = match objective {
        Objective::Environment => {
            let opt = config
                .optimizer
                .as_ref()
                .and_then(|o| kind(aeirl_core::registry::config_table(o).ok()));
            format!("expert-{}", opt.unwrap_or_else(|| "optimizer".into()))
        }
        Objective::Imitation => match (algo, config.imitation.mode) {
            (Some(algo), _) => algo.to_string(),
            (None, Mode::Bc) => "bc".into(),
            (None, Mode::Reward) => config
                .reward
                .as_ref()
                .and_then(|r| kind(aeirl_core::registry::config_table(r).ok()))
                .unwrap_or_else(|| "reward".into()),
        },
    };
    let sigma = config.imitation.noise.sigma_for(task);
    if objective == Objective::Imitation && sigma > 0.0 {
        format!("{base}-noise{sigma}")
    } else {
        base
    }
}
