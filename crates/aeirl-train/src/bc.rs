//! Behaviour cloning of the demonstrations: as the algorithm (`imitation.mode = "bc"`, with
//! evaluations and checkpoints, resumable) or as a warm start before the first rollout.

use crate::episodes::evaluate;
use crate::imitation::RowSampler;
use crate::metrics::CsvLog;
use crate::run::Run;
use aeirl_core::dataset::{Dataset, mean_std};
use aeirl_core::{Environment, PolicyOptimizer};
use anyhow::{Result, bail};
use rand::SeedableRng;
use std::collections::BTreeMap;
use std::time::Instant;

/// Where cloning stands when it starts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cloning {
    /// The algorithm itself, fresh or resumed from the checkpoint's step.
    Algorithm { resumed: bool },
    /// A warm start of an imitation run.
    WarmStart,
}

impl Run {
    /// `iterations` Adam steps on minibatches of the first `bc.train_fraction` of the transitions,
    /// logged to `bc.csv` every 1000 steps. As the algorithm: an evaluation and a checkpoint every
    /// `bc.eval_every` steps (a resumed run starts from its checkpoint's step; BC's Adam moments start
    /// afresh). As a warm start: one evaluation at the end, in the log.
    pub(crate) fn behaviour_cloning(
        &mut self,
        learner: &mut dyn PolicyOptimizer,
        data: &Dataset,
        env: &mut dyn Environment,
        iterations: usize,
        how: Cloning,
    ) -> Result<()> {
        let bc = self.config.imitation.bc.clone();
        let Some(target) = learner.cloning() else {
            bail!("the configured optimiser cannot be trained by behaviour cloning");
        };
        let (o, a) = (data.obs_dim, data.act_dim);
        let rows = ((data.len() as f64 * bc.train_fraction) as usize)
            .max(1)
            .min(data.len());
        let as_algorithm = matches!(how, Cloning::Algorithm { .. });
        let resumed = how == Cloning::Algorithm { resumed: true };
        let first = if resumed {
            self.state.iteration as usize + 1
        } else {
            // A resumed run keeps the normaliser its checkpoint restored.
            if bc.fit_normalizer {
                target.fit_normalizer(&data.observations[..rows * o]);
            }
            1
        };
        let mut rng = rand_pcg::Pcg64::seed_from_u64(
            self.config.seed ^ 0xbc ^ (first as u64).wrapping_mul(7919),
        );
        let mut sampler = RowSampler::new(rows, self.config.imitation.minibatches);
        let bc_file = self.dir.bc_log();
        // A warm start's losses go to a TensorBoard run of their own (`tensorboard/warm_start/`):
        // at BC steps, they would otherwise sit among the env steps of the run's own scalars, where
        // a resume's restart marker discards those past its step.
        let events = match (&self.events, as_algorithm) {
            (Some(_), false) => Some(
                crate::tensorboard::EventFile::create(
                    &self.dir.tensorboard().join("warm_start"),
                    None,
                )?
                .shared(),
            ),
            _ => self.events.clone(),
        };
        let mut log = if resumed {
            CsvLog::resume(&bc_file, "bc/iteration", self.state.iteration as f64)?
        } else {
            CsvLog::open(&bc_file, false)?
        }
        .mirrored(events, "bc/iteration");
        let bar = crate::progress::bar(iterations as u64, "BC steps");
        bar.set_position(first as u64 - 1);
        let (start, wall_before) = (Instant::now(), self.state.wall_seconds);
        let (mut recent, mut since) = (0.0, 0usize);
        for it in first..=iterations {
            let rows = sampler.draw(bc.batch_size, &mut rng);
            let mut obs = Vec::with_capacity(rows.len() * o);
            let mut act = Vec::with_capacity(rows.len() * a);
            for &r in &rows {
                obs.extend_from_slice(&data.observations[r * o..(r + 1) * o]);
                act.extend_from_slice(&data.actions[r * a..(r + 1) * a]);
            }
            let target = learner.cloning().expect("checked above");
            let loss = target
                .clone_step(&obs, &act, bc.loss, bc.lr)
                .map_err(|e| anyhow::anyhow!("behaviour cloning step {it}: {e}"))?;
            recent += loss;
            since += 1;
            if it % 1000 == 0 || it == iterations {
                // The mean over the steps since the last row (fewer after a resume).
                let mean = recent / since as f64;
                log.write(&BTreeMap::from([
                    ("bc/iteration".into(), it as f64),
                    ("loss/bc".into(), mean),
                ]))?;
                bar.set_prefix(format!("loss {mean:.3}"));
                (recent, since) = (0.0, 0);
            }
            bar.set_position(it as u64);
            if as_algorithm {
                self.state.iteration = it as u64;
                self.state.wall_seconds = wall_before + start.elapsed().as_secs_f64();
                if it % bc.eval_every.max(1) == 0 || it == iterations {
                    self.evaluate(learner, env, &bar)?;
                    self.save_checkpoint(learner, None)?;
                }
                if let (Some(signal), false) = (crate::stop::requested(), it == iterations) {
                    bar.finish_and_clear();
                    self.save_checkpoint(learner, None)?;
                    return Err(crate::stop::Stopped {
                        signal,
                        env_steps: self.state.env_steps,
                        iteration: self.state.iteration,
                        checkpoint: self.dir.checkpoint(),
                    }
                    .into());
                }
            }
        }
        bar.finish_and_clear();
        if !as_algorithm {
            let returns = evaluate(
                env,
                learner.policy(),
                self.config.train.eval_episodes,
                crate::EVAL_SEED,
            );
            tracing::info!(
                "behaviour-cloning warm start: {iterations} steps, return {:.1}",
                mean_std(&returns).0
            );
        }
        Ok(())
    }
}
