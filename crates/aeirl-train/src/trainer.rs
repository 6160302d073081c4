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
use crate::run::{Run, TrainOutcome};
use crate::run_dir::{REPLAY_DIR, REWARD_DIR, RunDir};
use crate::settings::RunConfig;
use crate::tensorboard::EventFile;
use aeirl_core::dataset::Dataset;
use aeirl_core::reward::{RewardContext, RewardModel};
use aeirl_core::{EnvSpec, Learner, Schedule};
use anyhow::{Context, Result, bail, ensure};
use std::path::{Path, PathBuf};

/// What the policy learns from: the one choice of a training's mode.
pub enum Teacher {
    /// The environment's reward (experts, reinforcement learning).
    Environment,
    /// A reward model learned from demonstrations (Algorithm 1 of the paper; with
    /// `imitation.bc.warm_start`, behaviour cloning of the demonstrations first).
    RewardModel {
        /// The demonstrations, as the learner sees the task (noise added, absorbing states wrapped).
        demonstrations: Dataset,
        /// The reward model, built for the task.
        model: Box<dyn RewardModel>,
    },
    /// Behaviour cloning of demonstrations (`imitation.bc`).
    Cloning {
        /// The demonstrations, as the learner sees the task.
        demonstrations: Dataset,
    },
}

impl Teacher {
    /// The teacher `[imitation]` and `[reward]` describe: the demonstrations made if missing,
    /// loaded, checked and given their noise ([`demonstrations`]); `imitation.mode = "bc"` clones
    /// them, else the `[reward]` model is built for the task (with `learner`'s discount).
    /// `config_dir` resolves the dataset's relative path.
    pub fn from_config(config: &RunConfig, learner: &Learner, config_dir: &Path) -> Result<Self> {
        let (task, spec) = config.specs()?;
        Self::for_task(config, learner, (&task, &spec), config_dir)
    }

    /// [`Teacher::from_config`] for the task and the learner's view of it (`specs`, as
    /// [`RunConfig::specs`] gives them).
    fn for_task(
        config: &RunConfig,
        learner: &Learner,
        (task, spec): (&EnvSpec, &EnvSpec),
        config_dir: &Path,
    ) -> Result<Self> {
        config.validate_imitation()?;
        let demonstrations = match &config.reward {
            // A reward that learns from none (one frozen from an earlier run): no dataset is read.
            Some(reward)
                if config.imitation.mode == Mode::Reward && !reward.needs_demonstrations() =>
            {
                Dataset::new(task.observation_space.dim(), task.action_space.dim())
            }
            _ => demonstrations_for(config, task, config_dir)?,
        };
        Ok(match (&config.imitation.mode, &config.reward) {
            (Mode::Bc, _) => Teacher::Cloning { demonstrations },
            (Mode::Reward, Some(reward)) => {
                if !demonstrations.has_actions() && reward.reads_expert_actions() {
                    bail!(
                        "{}, and this [reward] model reads the expert's actions: a state-only reward reads [obs, next obs] (reward.input = \"state-next-state\", for an adversarial model whose divergence does not read log pi(a|s)) or observations (reward.use_actions = false, for PWIL)",
                        states_only(config)
                    );
                }
                let model = reward.build(&RewardContext {
                    spec,
                    expert: &demonstrations,
                    seed: config.seed,
                    discount: learner.discount(),
                })?;
                Teacher::RewardModel {
                    demonstrations,
                    model,
                }
            }
            (Mode::Reward, None) => unreachable!("validate_imitation asks for a [reward] section"),
        })
    }

    /// The demonstrations it teaches from, if any.
    pub fn demonstrations(&self) -> Option<&Dataset> {
        match self {
            Teacher::Environment => None,
            Teacher::RewardModel { demonstrations, .. } | Teacher::Cloning { demonstrations } => {
                Some(demonstrations)
            }
        }
    }
}

/// The demonstrations of `config`'s `[imitation]` as the learner sees the task: collected first
/// if the recipe says how and the file is missing, loaded and checked against the task, noise
/// added (`imitation.noise`), absorbing states wrapped (`imitation.absorbing`). `config_dir`
/// resolves a relative dataset path.
pub fn demonstrations(config: &RunConfig, config_dir: &Path) -> Result<Dataset> {
    demonstrations_for(config, &config.specs()?.0, config_dir)
}

/// [`demonstrations`] for `task`, the config's task as [`RunConfig::specs`] gives it.
fn demonstrations_for(config: &RunConfig, task: &EnvSpec, config_dir: &Path) -> Result<Dataset> {
    crate::collect::ensure_demonstrations(config, config_dir)?;
    config
        .imitation
        .demonstrations(task, config_dir, config.seed)
}

/// "the demonstrations (PATH) hold states only (no `actions`)", for errors about what needs them.
fn states_only(config: &RunConfig) -> String {
    match (&config.imitation.dataset, config.imitation.observations_only) {
        (_, true) => {
            "the demonstrations hold states only (imitation.observations_only = true drops their actions)".into()
        }
        (Some(path), false) => format!(
            "the demonstrations ({}) hold states only (no `actions`)",
            path.display()
        ),
        (None, false) => "the demonstrations hold states only (no `actions`)".into(),
    }
}

/// State-only demonstrations serve only what reads their states: not behaviour cloning, a
/// cloning warm start, expert rows in the learner's minibatches, or exploration noise matched on
/// their actions.
fn check_states_only(config: &RunConfig, data: &Dataset, cloning: bool) -> Result<()> {
    debug_assert!(!data.has_actions());
    let im = &config.imitation;
    let need = if cloning {
        Some("behaviour cloning (imitation.mode = \"bc\") learns the expert's actions")
    } else if im.bc.warm_start > 0 {
        Some("imitation.bc.warm_start clones the expert's actions first")
    } else if im.expert_in_batch > 0.0 {
        Some(
            "imitation.expert_in_batch puts the expert's (s, a) rows into the learner's minibatches",
        )
    } else if im.match_exploration_noise {
        Some("imitation.match_exploration_noise perturbs the expert's actions (set it to false)")
    } else {
        None
    };
    match need {
        Some(need) => bail!("{}, and {need}", states_only(config)),
        None => Ok(()),
    }
}

/// A reward model that needs no demonstrations (a frozen one) leaves the run none: nothing may
/// read them.
fn check_no_demonstrations(config: &RunConfig, data: &Dataset) -> Result<()> {
    debug_assert!(data.is_empty());
    let im = &config.imitation;
    let need = if im.bc.warm_start > 0 {
        Some("imitation.bc.warm_start clones them first (set it to 0)")
    } else if im.expert_in_batch > 0.0 {
        Some(
            "imitation.expert_in_batch puts their rows into the learner's minibatches (set it to 0)",
        )
    } else {
        None
    };
    match need {
        Some(need) => bail!(
            "this run has no demonstrations (its [reward] model needs none, a frozen reward's), and {need}"
        ),
        None => Ok(()),
    }
}

/// The teacher a [`Trainer`] will use.
enum TeacherChoice {
    Given(Box<Teacher>),
    /// [`Teacher::from_config`], with the config folder that resolves the dataset's path.
    FromConfig(PathBuf),
}

/// A training, ready to run: a config and its parts, each built from the config's plugin sections
/// unless the caller gives its own.
///
/// ```ignore
/// let outcome = Trainer::new(config, "runs/hopper")
///     .learner(learner)                                   // optional: else built from [optimizer]
///     .teacher(Teacher::RewardModel { demonstrations, model })  // optional: else the environment's reward
///     .resume(true)
///     .run()?;
/// ```
pub struct Trainer {
    config: RunConfig,
    run_dir: PathBuf,
    resume: bool,
    fresh: bool,
    empty_replay: bool,
    learner: Option<Learner>,
    teacher: TeacherChoice,
}

impl Trainer {
    /// A training of `config` into the run folder `run_dir` (created if missing): on the
    /// environment's reward, with the learner of `[optimizer]`, unless told otherwise. The config
    /// gives the task (`env`), the schedule (`train`, `imitation`, `vec_env`) and the seed; plugin
    /// sections whose parts the caller gives are only recorded in the run's `config.toml`.
    pub fn new(config: RunConfig, run_dir: impl Into<PathBuf>) -> Self {
        Self {
            config,
            run_dir: run_dir.into(),
            resume: false,
            fresh: false,
            empty_replay: false,
            learner: None,
            teacher: TeacherChoice::Given(Box::new(Teacher::Environment)),
        }
    }

    /// The learner to train (else the one `[optimizer]` builds).
    pub fn learner(mut self, learner: Learner) -> Self {
        self.learner = Some(learner);
        self
    }

    /// What the policy learns from (else the environment's reward).
    pub fn teacher(mut self, teacher: Teacher) -> Self {
        self.teacher = TeacherChoice::Given(Box::new(teacher));
        self
    }

    /// Imitation as `[imitation]` and `[reward]` say ([`Teacher::from_config`]), the dataset's
    /// relative path resolved against `config_dir` (the config folder, whose parent is the project
    /// folder; see [`crate::imitation::resolve`]).
    pub fn imitate(mut self, config_dir: impl Into<PathBuf>) -> Self {
        self.teacher = TeacherChoice::FromConfig(config_dir.into());
        self
    }

    /// Continue the run in the folder from its checkpoint (else the folder must hold none).
    pub fn resume(mut self, resume: bool) -> Self {
        self.resume = resume;
        self
    }

    /// Start over: delete what an earlier run left in the folder (saved states, logs) first.
    pub fn fresh(mut self, fresh: bool) -> Self {
        self.fresh = fresh;
        self
    }

    /// Resume an off-policy run whose checkpoint holds no replay buffer with an empty one (else
    /// such a resume is refused, naming what is missing).
    pub fn empty_replay(mut self, empty_replay: bool) -> Self {
        self.empty_replay = empty_replay;
        self
    }

    /// Trains to `train.total_steps` (resuming if the options say so) and returns the outcome.
    pub fn run(self) -> Result<TrainOutcome> {
        let Trainer {
            config,
            run_dir,
            resume,
            fresh,
            empty_replay,
            learner,
            teacher,
        } = self;
        if learner.is_none() {
            config.validate()?;
        }
        let (task, spec) = config.specs()?;
        let mut learner = match learner {
            Some(learner) => learner,
            None => {
                let Some(opt_config) = &config.optimizer else {
                    bail!("no [optimizer] section: set one, e.g. --set optimizer.kind=trpo");
                };
                opt_config.build(&spec, config.seed)?
            }
        };
        let mut teacher = match teacher {
            TeacherChoice::Given(teacher) => *teacher,
            TeacherChoice::FromConfig(config_dir) => {
                Teacher::for_task(&config, &learner, (&task, &spec), &config_dir)?
            }
        };
        let options = RunOptions {
            run_dir,
            resume,
            fresh,
            empty_replay,
        };
        let schedule = learner.schedule();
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
            let Teacher::RewardModel { model, .. } = &mut teacher else {
                bail!(
                    "imitation.expert_in_batch needs an imitation run with a reward model (imitation.mode = \"reward\")"
                );
            };
            ensure!(
                model.episodic().is_none(),
                "imitation.expert_in_batch needs a reward model that scores single rows; this one scores whole episodes (PWIL), which expert rows mixed into a minibatch are not"
            );
        }
        if config.imitation.overlap_reward_update {
            ensure!(
                matches!(schedule, Schedule::OffPolicy(_)),
                "imitation.overlap_reward_update runs the reward update beside an off-policy learner's gradient steps: this learner is on-policy, and overlaps its reward update with the next rollout by itself whenever that gives the same bits"
            );
            if let Teacher::RewardModel { model, .. } = &teacher {
                ensure!(
                    !model.needs_log_probs(),
                    "imitation.overlap_reward_update needs a reward model that does not read log pi(a|s) (this one does: AIRL's), since the learner's update changes the policy meanwhile"
                );
            }
        }
        let shaping = config.imitation.reward_shaping();
        ensure!(
            shaping.is_identity() || matches!(teacher, Teacher::RewardModel { .. }),
            "imitation.reward_power and imitation.reward_normalization shape a learned reward: this run has no reward model (imitation.mode = \"reward\" with a [reward] model)"
        );
        ensure!(
            config.imitation.policy_window == 0 || matches!(schedule, Schedule::OffPolicy(_)),
            "imitation.policy_window chooses the reward model's samples from a replay buffer: this learner is on-policy (its window is imitation.policy_buffer, in rollouts)"
        );
        let (mut reward, demonstrations, cloning) = match teacher {
            Teacher::Environment => (None, None, false),
            Teacher::RewardModel {
                demonstrations,
                model,
            } => (Some(model), Some(demonstrations), false),
            Teacher::Cloning { demonstrations } => (None, Some(demonstrations), true),
        };
        if let Some(data) = demonstrations.as_ref().filter(|d| d.is_empty()) {
            check_no_demonstrations(&config, data)?;
        } else if let Some(data) = demonstrations.as_ref().filter(|d| !d.has_actions()) {
            check_states_only(&config, data, cloning)?;
        }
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
        let bc = cloning;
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
            reward,
            state,
            evals,
            evaluations,
            events,
        };
        if let Some(data) = &demonstrations {
            let bc = run.config.imitation.bc.clone();
            if cloning {
                let how = Cloning::Algorithm { resumed: resume };
                run.behaviour_cloning(&mut *learner, data, env.as_mut(), bc.iterations, how)?;
                return Ok(run.finish(&spec.id));
            }
            if !resume {
                if bc.warm_start > 0 {
                    run.behaviour_cloning(
                        &mut *learner,
                        data,
                        env.as_mut(),
                        bc.warm_start,
                        Cloning::WarmStart,
                    )?;
                }
                run.pretrain_reward(data)?;
            }
        }
        crate::drive::train_policy(
            &mut run,
            learner,
            demonstrations.as_ref(),
            env.as_mut(),
            resume,
            replay,
        )?;
        Ok(run.finish(&spec.id))
    }
}

/// Where and how a training runs (the [`Trainer`]'s settings).
struct RunOptions {
    run_dir: PathBuf,
    resume: bool,
    fresh: bool,
    empty_replay: bool,
}

/// The replay buffer an off-policy run resumes with, checked against the run's capacity and
/// sizes: the store's rows at the checkpoint's position, or a checkpoint's whole buffer (the
/// earlier layout, moved into the store). A checkpoint past its first steps without either is
/// refused unless `empty_replay`.
fn resumed_replay(
    dir: &RunDir,
    found: &Path,
    saved: &TrainerState,
    options: &RunOptions,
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
