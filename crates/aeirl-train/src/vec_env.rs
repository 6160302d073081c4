//! N copies of an environment stepped together, with auto-reset, optionally on several threads.
//!
//! Copy `i` is seeded with `seed + i` at the first reset and continues its own random stream after, so
//! the results do not depend on the number of threads.
//!
//! Threads: the copies are split into one chunk per thread. The calling thread steps the first chunk;
//! each other chunk belongs to a persistent worker that spins briefly between steps (a parked thread
//! takes tens of microseconds to wake, as long as a whole env step) and parks when left idle longer.

use aeirl_core::env::{EnvSpec, Environment, Step};
use anyhow::{Context, Result, ensure};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// How long an idle worker spins before it parks.
const SPIN: Duration = Duration::from_micros(300);

/// The result of stepping every copy once.
#[derive(Clone, Debug, Default)]
pub struct VecStep {
    /// The observation each copy will act on next: after an episode ends, that of the new episode.
    pub observations: Vec<Vec<f64>>,
    /// Each copy's environment reward.
    pub rewards: Vec<f64>,
    /// Whether each copy's episode reached a terminal state.
    pub terminated: Vec<bool>,
    /// Whether each copy's episode was cut short (a time limit; it can coincide with `terminated`).
    pub truncated: Vec<bool>,
    /// For each copy whose episode just ended, that episode's last observation.
    pub final_observations: Vec<Option<Vec<f64>>>,
}

type Outcome = (Step, Option<Vec<f64>>);

/// One chunk of copies, shared between the calling thread and (for chunks after the first) a worker.
struct Chunk {
    envs: Mutex<Vec<Box<dyn Environment>>>,
    actions: Mutex<Vec<f32>>,
    results: Mutex<Vec<Outcome>>,
    posted: AtomicU64,
    finished: AtomicU64,
    stop: AtomicBool,
}

impl Chunk {
    fn new(envs: Vec<Box<dyn Environment>>) -> Self {
        Self {
            envs: Mutex::new(envs),
            actions: Mutex::new(Vec::new()),
            results: Mutex::new(Vec::new()),
            posted: AtomicU64::new(0),
            finished: AtomicU64::new(0),
            stop: AtomicBool::new(false),
        }
    }

    fn envs(&self) -> MutexGuard<'_, Vec<Box<dyn Environment>>> {
        // A worker that panicked poisons its lock; the panic itself is reported when it is joined.
        self.envs.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn run(&self) {
        let actions = self.actions.lock().unwrap_or_else(|e| e.into_inner());
        let outcomes = step_all(&mut self.envs(), &actions);
        *self.results.lock().unwrap_or_else(|e| e.into_inner()) = outcomes;
    }
}

struct Worker {
    chunk: Arc<Chunk>,
    handle: Option<JoinHandle<()>>,
}

fn worker_loop(chunk: Arc<Chunk>) {
    let mut seen = 0;
    loop {
        let start = Instant::now();
        let mut spins = 0u32;
        loop {
            if chunk.stop.load(Ordering::Acquire) {
                return;
            }
            let posted = chunk.posted.load(Ordering::Acquire);
            if posted > seen {
                seen = posted;
                break;
            }
            spins = spins.wrapping_add(1);
            if !spins.is_multiple_of(64) || start.elapsed() < SPIN {
                std::hint::spin_loop();
            } else {
                std::thread::park_timeout(Duration::from_millis(50));
            }
        }
        chunk.run();
        chunk.finished.store(seen, Ordering::Release);
    }
}

/// N copies of one task stepped together, with auto-reset (see the module docs).
pub struct VecEnv {
    spec: EnvSpec,
    /// Chunk 0 is stepped by the calling thread; chunk `k > 0` by `workers[k - 1]`.
    chunks: Vec<Arc<Chunk>>,
    workers: Vec<Worker>,
    len: usize,
}

impl VecEnv {
    /// Steps the copies on `threads` threads (the calling one included).
    pub fn new(envs: Vec<Box<dyn Environment>>, threads: usize) -> Result<Self> {
        ensure!(
            !envs.is_empty(),
            "a vectorised environment needs at least one copy"
        );
        let spec = envs[0].spec().clone();
        ensure!(
            envs.iter().all(|e| e.spec() == &spec),
            "the copies of a vectorised environment must be of one task"
        );
        let len = envs.len();
        let threads = threads.clamp(1, len);
        let per = len.div_ceil(threads);
        let mut envs = envs.into_iter();
        let mut chunks = Vec::new();
        loop {
            let part: Vec<_> = envs.by_ref().take(per).collect();
            if part.is_empty() {
                break;
            }
            chunks.push(Arc::new(Chunk::new(part)));
        }
        let workers = chunks[1..]
            .iter()
            .enumerate()
            .map(|(i, chunk)| {
                let chunk = chunk.clone();
                let shared = chunk.clone();
                let handle = std::thread::Builder::new()
                    .name(format!("aeirl-env-{}", i + 1))
                    .spawn(move || worker_loop(shared))
                    .context("cannot start an environment thread")?;
                Ok(Worker {
                    chunk,
                    handle: Some(handle),
                })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Self {
            spec,
            chunks,
            workers,
            len,
        })
    }

    /// Builds `n` copies with `make`.
    pub fn from_fn(
        n: usize,
        threads: usize,
        mut make: impl FnMut() -> Result<Box<dyn Environment>>,
    ) -> Result<Self> {
        let envs = (0..n).map(|_| make()).collect::<Result<Vec<_>>>()?;
        Self::new(envs, threads)
    }

    /// The number of copies.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether there are no copies (never: [`VecEnv::new`] refuses none).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The task every copy runs.
    pub fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    /// Calls `f` on each copy in order (between steps, when no worker is busy).
    pub fn for_each(&mut self, mut f: impl FnMut(usize, &mut dyn Environment)) {
        let mut i = 0;
        for chunk in &self.chunks {
            for env in chunk.envs().iter_mut() {
                f(i, env.as_mut());
                i += 1;
            }
        }
    }

    /// Resets every copy; copy `i` gets `seed + i`.
    pub fn reset(&mut self, seed: Option<u64>) -> Vec<Vec<f64>> {
        let mut out = Vec::with_capacity(self.len);
        self.for_each(|i, env| out.push(env.reset(seed.map(|s| s + i as u64))));
        out
    }

    /// Steps copy `i` with `actions[i * act_dim..(i + 1) * act_dim]`; finished episodes reset
    /// automatically.
    pub fn step(&mut self, actions: &[f32]) -> VecStep {
        let act_dim = self.spec.action_space.dim();
        assert_eq!(
            actions.len(),
            act_dim * self.len,
            "one action per environment copy"
        );
        let per = self.len.div_ceil(self.chunks.len());
        let mut parts = actions.chunks(per * act_dim);
        let own = parts.next().expect("at least one chunk");
        for (worker, part) in self.workers.iter().zip(parts) {
            let chunk = &worker.chunk;
            {
                let mut buf = chunk.actions.lock().unwrap_or_else(|e| e.into_inner());
                buf.clear();
                buf.extend_from_slice(part);
            }
            chunk.posted.fetch_add(1, Ordering::AcqRel);
            if let Some(h) = &worker.handle {
                h.thread().unpark();
            }
        }
        let mut outcomes = step_all(&mut self.chunks[0].envs(), own);
        for worker in &mut self.workers {
            let chunk = &worker.chunk;
            let target = chunk.posted.load(Ordering::Acquire);
            let start = Instant::now();
            while chunk.finished.load(Ordering::Acquire) < target {
                if worker.handle.as_ref().is_some_and(|h| h.is_finished()) {
                    let handle = worker.handle.take().expect("checked");
                    match handle.join() {
                        Err(panic) => std::panic::resume_unwind(panic),
                        Ok(()) => panic!("an environment thread stopped"),
                    }
                }
                if start.elapsed() < SPIN {
                    std::hint::spin_loop();
                } else {
                    std::thread::yield_now();
                }
            }
            outcomes.append(&mut chunk.results.lock().unwrap_or_else(|e| e.into_inner()));
        }
        let mut out = VecStep::default();
        for (step, last) in outcomes {
            out.rewards.push(step.reward);
            out.terminated.push(step.terminated);
            out.truncated.push(step.truncated);
            out.observations.push(step.observation);
            out.final_observations.push(last);
        }
        out
    }
}

impl Drop for VecEnv {
    fn drop(&mut self) {
        for worker in &mut self.workers {
            worker.chunk.stop.store(true, Ordering::Release);
            if let Some(h) = worker.handle.take() {
                h.thread().unpark();
                let _ = h.join();
            }
        }
    }
}

/// Steps each copy with its action, resetting the copies whose episode ended.
fn step_all(envs: &mut [Box<dyn Environment>], actions: &[f32]) -> Vec<Outcome> {
    let act_dim = actions.len() / envs.len().max(1);
    envs.iter_mut()
        .zip(actions.chunks(act_dim.max(1)))
        .map(|(env, action)| {
            let mut step = env.step(action);
            let last = if step.done() {
                let first = env.reset(None);
                Some(std::mem::replace(&mut step.observation, first))
            } else {
                None
            };
            (step, last)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use aeirl_core::env::TimeLimit;
    use aeirl_core::testing::Walk;

    fn make() -> Result<Box<dyn Environment>> {
        Ok(Box::new(TimeLimit::new(Walk::new(), 5)))
    }

    type Trace = Vec<(Vec<Vec<f64>>, Vec<bool>, Vec<Option<Vec<f64>>>)>;

    fn run(n: usize, threads: usize) -> Trace {
        let mut venv = VecEnv::from_fn(n, threads, make).unwrap();
        venv.reset(Some(10));
        (0..12)
            .map(|t| {
                let a: Vec<f32> = (0..n).map(|i| ((t + i) % 3) as f32 - 1.0).collect();
                let s = venv.step(&a);
                (s.observations, s.truncated, s.final_observations)
            })
            .collect()
    }

    #[test]
    fn auto_reset_keeps_the_final_observation() {
        let steps = run(3, 1);
        // Episodes last 5 steps: step index 4 ends them.
        let (obs, truncated, finals) = &steps[4];
        assert_eq!(truncated, &vec![true; 3]);
        for i in 0..3 {
            let last = finals[i].as_ref().expect("final observation kept");
            assert_ne!(
                last, &obs[i],
                "the returned observation is the new episode's"
            );
            assert!(obs[i][0].abs() <= 0.1, "a fresh reset state");
        }
        assert!(steps[3].2.iter().all(Option::is_none));
    }

    #[test]
    fn threads_do_not_change_results() {
        let one = run(5, 1);
        assert_eq!(one, run(5, 2));
        assert_eq!(one, run(5, 3));
        assert_eq!(one, run(5, 8), "more threads than copies");
    }

    #[test]
    fn copies_are_seeded_apart() {
        let mut venv = VecEnv::from_fn(3, 2, make).unwrap();
        let obs = venv.reset(Some(0));
        assert_ne!(obs[0], obs[1]);
        let mut single = make().unwrap();
        assert_eq!(
            obs[2],
            single.reset(Some(2)),
            "copy i is seeded with seed + i"
        );
    }
}
