//! The driver of a training's main loop: the strategy its learner's kind calls for (on-policy:
//! fresh rollouts; off-policy: a replay buffer), then per iteration the strategy's step, the
//! metrics row, evaluation, checkpoint and snapshot when due, and a stop when one is asked for.

use crate::off_policy::OffPolicy;
use crate::on_policy::OnPolicy;
use crate::replay::ReplayBuffer;
use crate::run::Run;
use aeirl_core::dataset::Dataset;
use aeirl_core::{Environment, Learner, PolicyOptimizer, RandomPolicy};
use anyhow::Result;
use std::time::Instant;

/// How the learner gets its experience; each strategy owns its learner, of its kind.
enum Strategy {
    OnPolicy(OnPolicy),
    OffPolicy(Box<OffPolicy>),
}

/// Trains `learner` to `train.total_steps`: on the environment's reward (`expert` None) or on the
/// reward model's. `replay`: a resumed off-policy run's buffer.
pub(crate) fn train_policy(
    run: &mut Run,
    learner: Learner,
    expert: Option<&Dataset>,
    env: &mut dyn Environment,
    resumed: bool,
    replay: Option<ReplayBuffer>,
) -> Result<()> {
    let mut strategy = match learner {
        Learner::OnPolicy(learner) => Strategy::OnPolicy(OnPolicy {
            steps_per_update: learner.steps_per_update(),
            learner,
        }),
        Learner::OffPolicy(learner) => {
            let space = &env.spec().action_space;
            let dims = (env.spec().observation_space.dim(), space.dim());
            // Warm-up actions, seeded apart from a resumed run's earlier ones.
            let seed = run.config.seed ^ 0x7a4d ^ run.state.iteration.wrapping_mul(7919);
            let random = RandomPolicy::new(space, seed);
            Strategy::OffPolicy(Box::new(OffPolicy::new(learner, replay, dims, random)))
        }
    };
    // The strategy's learner, and its replay buffer if it has one.
    fn parts(strategy: &mut Strategy) -> (&mut dyn PolicyOptimizer, Option<&mut ReplayBuffer>) {
        match strategy {
            Strategy::OnPolicy(s) => (s.learner.as_mut(), None),
            Strategy::OffPolicy(s) => {
                let (learner, replay) = s.parts();
                (learner, Some(replay))
            }
        }
    }
    let mut lp = run.loop_state(expert, env, resumed)?;
    // The evaluation before any update, unless a resumed run (from a state saved before its
    // first update) has logged it already.
    let imitating = expert.is_some() && run.reward.is_some();
    let evaluated_at_start = run.evaluations.iter().any(|&(steps, _)| steps == 0);
    if imitating && run.state.env_steps == 0 && !evaluated_at_start {
        run.evaluate(parts(&mut strategy).0, env, &lp.bar)?;
    }
    lp.start = Instant::now();
    if run.config.train.snapshot_every > 0 && run.state.env_steps == 0 {
        run.snapshot(parts(&mut strategy).0)?;
    }
    let (unit, total) = (run.config.train.unit, run.config.train.total_steps);
    while run.state.at(unit) < total {
        let row = match &mut strategy {
            Strategy::OnPolicy(s) => s.iteration(run, &mut lp, expert)?,
            Strategy::OffPolicy(s) => s.iteration(run, &mut lp, expert)?,
        };
        run.state.iteration += 1;
        let (learner, mut replay) = parts(&mut strategy);
        run.log_iteration(learner, &mut lp, row)?;
        run.after_iteration(learner, &mut lp, env, replay.as_deref_mut())?;
        run.stop_if_asked(learner, &mut lp, replay)?;
    }
    lp.bar.finish_and_clear();
    let _ = std::fs::remove_dir_all(&run.guard.last_good);
    Ok(())
}
