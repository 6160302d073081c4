//! The training loop every training program shares: reinforcement learning on the environment's
//! reward (experts), and imitation (a reward model learned from demonstrations, the paper's
//! Algorithm 1, or behaviour cloning).
//!
//! Each iteration takes `g_steps` policy updates, each on a fresh rollout relabelled by the reward
//! model (collect, relabel, learn), then `d_steps` reward-model updates on equal-sized policy and
//! expert batches; a guard stops the run on the first NaN or infinity. The environment's reward is
//! recorded for evaluation only; the learner never sees it in imitation. Progress bar, evaluation
//! (policy mode, ground truth), metrics CSV, atomic checkpoints and resuming.

use crate::bc::Cloning;
use crate::checkpoint::{self, TrainerState};
use crate::guard::Guard;
use crate::imitation::Mode;
use crate::metrics::CsvLog;
use crate::replay::ReplayBuffer;
use crate::replay_store::{self, ReplayStore};
use crate::run::Run;
use crate::run_dir::{REPLAY_DIR, REWARD_DIR, RunDir};
use crate::settings::RunConfig;
use crate::tensorboard::EventFile;
use aeirl_core::dataset::Dataset;
use aeirl_core::reward::{RewardContext, RewardModel};
use aeirl_core::{EnvSpec, Learner, Schedule};
use anyhow::{Context, Result, bail, ensure};
use std::path::{Path, PathBuf};

/// What the policy learns from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Objective {
    /// The environment's reward (experts).
    Environment,
    /// Demonstrations, as `[imitation]` and `[reward]` say.
    Imitation,
}

/// Where and how a training runs.
#[derive(Clone, Debug)]
pub struct TrainOptions {
    /// The run folder (created if missing).
    pub run_dir: PathBuf,
    /// Continue the run in the folder from its checkpoint (else the folder must hold none).
    pub resume: bool,
    pub objective: Objective,
    /// Start over: delete what an earlier run left in the folder (saved states, logs) first.
    pub fresh: bool,
    /// Resume an off-policy run whose checkpoint holds no replay buffer with an empty one (else
    /// such a resume is refused, naming what is missing).
    pub empty_replay: bool,
    /// Where `imitation.dataset`'s relative paths are resolved: the config folder, whose parent is
    /// the project folder (see [`crate::imitation::resolve`]).
    pub config_dir: PathBuf,
}

impl TrainOptions {
    /// A fresh run in `run_dir`, relative dataset paths resolved against `./configs` (the project
    /// folder is the working directory; set `config_dir` otherwise).
    pub fn new(run_dir: impl Into<PathBuf>, objective: Objective) -> Self {
        Self {
            run_dir: run_dir.into(),
            resume: false,
            objective,
            fresh: false,
            empty_replay: false,
            config_dir: PathBuf::from("configs"),
        }
    }
}

/// The outcome of a training run.
pub struct TrainOutcome {
    pub run_dir: PathBuf,
    pub state: TrainerState,
    /// (env steps, mean evaluation return) of each evaluation, in order.
    pub evaluations: Vec<(u64, f64)>,
}

/// A training, ready to run: a config and its built parts.
pub struct Trainer {
    config: RunConfig,
    options: TrainOptions,
    learner: Learner,
    reward: Option<Box<dyn RewardModel>>,
    demonstrations: Option<Dataset>,
}

impl Trainer {
    /// Builds every part from the config's plugin sections: the learner from `[optimizer]`, for
    /// imitation the demonstrations from `[imitation]` and the reward model from `[reward]`.
    pub fn from_config(config: RunConfig, options: TrainOptions) -> Result<Self> {
        match options.objective {
            Objective::Imitation => config.validate_imitation()?,
            Objective::Environment => config.validate()?,
        }
        let Some(opt_config) = &config.optimizer else {
            bail!("no [optimizer] section: set one, e.g. --set optimizer.kind=trpo");
        };
        let (task, spec) = config.specs()?;
        let learner = opt_config.build(&spec, config.seed)?;
        let (demonstrations, reward) = match options.objective {
            Objective::Environment => (None, None),
            Objective::Imitation => {
                crate::collect::ensure_demonstrations(&config, &options.config_dir)?;
                let data =
                    config
                        .imitation
                        .demonstrations(&task, &options.config_dir, config.seed)?;
                let reward = match (&config.imitation.mode, &config.reward) {
                    (Mode::Reward, Some(r)) => Some(r.build(&RewardContext {
                        spec: &spec,
                        expert: &data,
                        seed: config.seed,
                        discount: learner.discount(),
                    })?),
                    _ => None,
                };
                (Some(data), reward)
            }
        };
        Ok(Self::new(config, options, learner, reward, demonstrations))
    }

    /// A training of parts built by the caller (a learner or reward model of its own, say). The
    /// config gives the task (`env`), the schedule (`train`, `imitation`, `vec_env`) and the seed; its
    /// plugin sections (`optimizer`, `reward`) are only recorded in the run's `config.toml`.
    /// Imitation needs `demonstrations`; without a reward model it is behaviour cloning.
    pub fn new(
        config: RunConfig,
        options: TrainOptions,
        learner: Learner,
        reward: Option<Box<dyn RewardModel>>,
        demonstrations: Option<Dataset>,
    ) -> Self {
        Self {
            config,
            options,
            learner,
            reward,
            demonstrations,
        }
    }

    /// Trains to `train.total_steps` (resuming if the options say so) and returns the outcome.
    pub fn run(self) -> Result<TrainOutcome> {
        let Trainer {
            config,
            options,
            mut learner,
            mut reward,
            demonstrations,
        } = self;
        let schedule = learner.schedule();
        if options.objective == Objective::Imitation && demonstrations.is_none() {
            bail!("an imitation run needs demonstrations");
        }
        if config.imitation.absorbing && !matches!(schedule, Schedule::OffPolicy(_)) {
            bail!(
                "imitation.absorbing needs an off-policy learner (e.g. --set optimizer.kind=sac): an on-policy learner ends its returns at terminations"
            );
        }
        if config.imitation.expert_in_batch > 0.0 {
            ensure!(
                matches!(schedule, Schedule::OffPolicy(_)),
                "imitation.expert_in_batch puts expert rows into an off-policy learner's minibatches: this learner is on-policy (e.g. --set optimizer.kind=sac)"
            );
            ensure!(
                options.objective == Objective::Imitation && config.imitation.mode == Mode::Reward,
                "imitation.expert_in_batch needs an imitation run with a reward model (imitation.mode = \"reward\")"
            );
            ensure!(
                reward.as_mut().is_some_and(|r| r.episodic().is_none()),
                "imitation.expert_in_batch needs a reward model that scores single rows; this one scores whole episodes (PWIL), which expert rows mixed into a minibatch are not"
            );
        }
        let shaping = config.imitation.reward_shaping();
        ensure!(
            shaping.is_identity() || (reward.is_some() && config.imitation.mode == Mode::Reward),
            "imitation.reward_power and imitation.reward_normalization shape a learned reward: this run has no reward model (imitation.mode = \"reward\" with a [reward] model)"
        );
        ensure!(
            config.imitation.policy_window == 0 || matches!(schedule, Schedule::OffPolicy(_)),
            "imitation.policy_window chooses the reward model's samples from a replay buffer: this learner is on-policy (its window is imitation.policy_buffer, in rollouts)"
        );
        let mut env = config.build_env()?;
        let spec = env.spec().clone();
        if let Some(data) = &demonstrations {
            let dim = spec.observation_space.dim();
            ensure!(
                data.obs_dim == dim,
                "the demonstrations have {} observation dimensions and the task {dim}{}",
                data.obs_dim,
                match config.imitation.absorbing {
                    true =>
                        " (with the absorbing-state indicator: wrap them with crate::absorbing::dataset)",
                    false => "",
                }
            );
        }
        let dir = RunDir::new(&options.run_dir);
        std::fs::create_dir_all(dir.path())
            .with_context(|| format!("cannot create {}", dir.path().display()))?;
        let _lock = dir.lock()?;
        if options.fresh {
            ensure!(!options.resume, "--fresh starts over: it cannot --resume");
            dir.clear()?;
        }
        let found = checkpoint::newest(&dir.saved_states())?;
        if !options.resume && found.is_some() {
            bail!(
                "{} already holds a checkpoint: pass --resume to continue it, --fresh to start over (deleting it), or choose another --run-dir",
                dir.path().display()
            );
        }
        let resume = options.resume && found.is_some();
        // Logs without a state to continue them: a fresh start would write over them.
        let logs = dir.logs();
        if !resume && !logs.is_empty() {
            let names: Vec<String> = logs
                .iter()
                .map(|p| {
                    p.file_name()
                        .unwrap_or_default()
                        .to_string_lossy()
                        .to_string()
                })
                .collect();
            bail!(
                "{} holds the logs of an earlier run ({}) but no saved state to {}: pass --fresh to start over (deleting them), or choose another --run-dir",
                dir.path().display(),
                names.join(", "),
                if options.resume {
                    "resume from"
                } else {
                    "continue"
                }
            );
        }
        if options.resume && !resume {
            tracing::warn!(
                "{} holds no saved state yet: starting the run afresh",
                dir.path().display()
            );
        }
        let mut state = TrainerState::default();
        let mut replay = None;
        if let Some((found, saved)) = found.filter(|_| resume) {
            check_resumed_config(&dir, &config)?;
            learner.load(&found)?;
            if let Some(r) = reward.as_mut() {
                r.load(&found.join(REWARD_DIR))?;
            }
            if let Schedule::OffPolicy(off) = schedule {
                replay =
                    resumed_replay(&dir, &found, &saved, &options, &spec, off.buffer_capacity)?;
            }
            state = saved;
            // An evaluation after the state was saved may have replaced `best/`: keep its return.
            if let Ok((_, best)) = checkpoint::find(&dir.best())
                && best.best_return > state.best_return
            {
                state.best_return = best.best_return;
            }
            tracing::info!(
                iteration = state.iteration,
                env_steps = state.env_steps,
                "resuming from {}",
                found.display()
            );
        }
        std::fs::write(dir.config(), crate::config::to_toml(&config)?)
            .with_context(|| format!("cannot write {}", dir.config().display()))?;
        let eval_file = dir.evaluations();
        let bc = options.objective == Objective::Imitation && config.imitation.mode == Mode::Bc;
        let events = match config.train.tensorboard {
            true => Some(
                EventFile::create(
                    &dir.tensorboard(),
                    resume.then_some(if bc { state.iteration } else { state.env_steps }),
                )?
                .shared(),
            ),
            false => None,
        };
        let (evals, evaluations) = if resume {
            let log = CsvLog::resume(&eval_file, "iteration", state.iteration as f64)?;
            (log, crate::metrics::evaluations(&eval_file)?)
        } else {
            (CsvLog::open(&eval_file, false)?, Vec::new())
        };
        // BC's evaluations at its own step (gradient steps): it takes no env steps.
        let evals = evals.mirrored(events.clone(), if bc { "iteration" } else { "env_steps" });
        let guard = Guard {
            last_good: dir.last_good(),
            checkpoint: dir.checkpoint(),
        };
        let mut run = Run {
            config,
            dir,
            guard,
            learner,
            reward,
            state,
            evals,
            evaluations,
            schedule,
            replay,
            events,
        };
        if let Some(data) = &demonstrations {
            let bc = run.config.imitation.bc.clone();
            if run.config.imitation.mode == Mode::Bc {
                let how = Cloning::Algorithm { resumed: resume };
                run.behaviour_cloning(data, env.as_mut(), bc.iterations, how)?;
                return Ok(run.finish(&spec.id));
            }
            if !resume {
                if bc.warm_start > 0 {
                    run.behaviour_cloning(data, env.as_mut(), bc.warm_start, Cloning::WarmStart)?;
                }
                run.pretrain_reward(data)?;
            }
        }
        run.train_policy(demonstrations.as_ref(), env.as_mut(), resume)?;
        Ok(run.finish(&spec.id))
    }
}

/// The replay buffer an off-policy run resumes with, checked against the run's capacity and
/// sizes: the store's rows at the checkpoint's position, or a checkpoint's whole buffer (the
/// earlier layout, moved into the store). A checkpoint past its first steps without either is
/// refused unless `empty_replay`.
fn resumed_replay(
    dir: &RunDir,
    found: &Path,
    saved: &TrainerState,
    options: &TrainOptions,
    spec: &EnvSpec,
    capacity: usize,
) -> Result<Option<ReplayBuffer>> {
    let dims = (spec.observation_space.dim(), spec.action_space.dim());
    let check = |b: &ReplayBuffer, what: &str| -> Result<()> {
        ensure!(
            b.capacity() == capacity && b.dims() == dims,
            "{what} holds a buffer of capacity {} with observation and action sizes {:?}, but this run's has capacity {capacity} (optimizer.buffer_capacity) and sizes {dims:?}",
            b.capacity(),
            b.dims()
        );
        Ok(())
    };
    if let Some(position) = replay_store::read_position(found)? {
        let store_meta = dir.replay().join("replay.json");
        if !(store_meta.is_file() || position.len == 0) && options.empty_replay {
            tracing::warn!(
                "{} is missing: resuming with an empty replay buffer (--empty-replay)",
                store_meta.display()
            );
            let _ = std::fs::remove_dir_all(dir.replay());
            return Ok(None);
        }
        let store = ReplayStore::open(&dir.replay()).map_err(|e| {
            e.context("resume with --empty-replay to continue from an empty buffer")
        })?;
        let buffer = store
            .read(position, Some(found))
            .with_context(|| format!("resuming from {}", found.display()))?;
        check(&buffer, &dir.replay().display().to_string())?;
        return Ok(Some(buffer));
    }
    let whole = found.join(REPLAY_DIR);
    if whole.is_dir() {
        let mut buffer = ReplayBuffer::load_whole(&whole)?;
        check(&buffer, &whole.display().to_string())?;
        if !buffer.is_empty() {
            // Into the store, so that later checkpoints write only their new rows.
            let _ = std::fs::remove_dir_all(dir.replay());
            let store = ReplayStore::for_buffer(&dir.replay(), &buffer)?;
            buffer.mark_unsaved();
            store.write(&mut buffer)?;
        }
        return Ok(Some(buffer));
    }
    if saved.env_steps == 0 {
        return Ok(None);
    }
    ensure!(
        options.empty_replay,
        "{} holds no replay buffer (no {} in it, no {}): resume with --empty-replay to continue from an empty buffer",
        found.display(),
        replay_store::POSITION_FILE,
        REPLAY_DIR
    );
    tracing::warn!(
        "{} holds no replay buffer: resuming with an empty one (--empty-replay)",
        found.display()
    );
    Ok(None)
}

/// Refuses to resume a run with a config other than the one it trained with (its `config.toml`):
/// only how long it trains (`train.total_steps`, `imitation.bc.iterations`) and `out_dir` may change. Keys only one side has (a
/// config written by an older or newer version) are not compared.
fn check_resumed_config(dir: &RunDir, config: &RunConfig) -> Result<()> {
    let file = dir.config();
    let Ok(text) = std::fs::read_to_string(&file) else {
        return Ok(());
    };
    let mut before: toml::Table = toml::from_str(&text)
        .with_context(|| format!("{} is not a config file", file.display()))?;
    // Files written before floats were tidied hold f32 values with all their f64 digits.
    crate::config::tidy_floats(&mut before);
    let now: toml::Table = toml::from_str(&crate::config::to_toml(config)?)?;
    let mut differ = Vec::new();
    differences("", &before, &now, &mut differ);
    // How long to train (behaviour cloning's is its iteration count) may change.
    let extendable = ["train.total_steps", "imitation.bc.iterations", "out_dir"];
    differ.retain(|(k, _, _)| !extendable.contains(&k.as_str()));
    if let Some((key, was, is)) = differ.first() {
        bail!(
            "--resume: `{key}` was {was} in {} and is {is} now{}; resume with the run's own settings (only train.total_steps and imitation.bc.iterations may change), e.g. --config {}",
            file.display(),
            if differ.len() > 1 {
                format!(" ({} more keys differ)", differ.len() - 1)
            } else {
                String::new()
            },
            file.display()
        );
    }
    Ok(())
}

/// The dotted keys whose values differ between two tables (both present), with both values.
fn differences(
    prefix: &str,
    a: &toml::Table,
    b: &toml::Table,
    out: &mut Vec<(String, String, String)>,
) {
    for (k, va) in a {
        let Some(vb) = b.get(k) else { continue };
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match (va, vb) {
            (toml::Value::Table(ta), toml::Value::Table(tb)) => differences(&key, ta, tb, out),
            _ if va != vb => out.push((key, va.to_string(), vb.to_string())),
            _ => {}
        }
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
