//! `aeirl bench env`: for each task, in one run, the bare `mj_step` rate, the env-step rate of one
//! environment (frame skip, observation, reward, resets included) and of the vectorised environment,
//! each as a ratio to the bare rate divided by the frame skip.

use super::single;
use aeirl_core::{EnvConfig, Policy, RandomPolicy};
use aeirl_train::VecEnv;
use aeirl_train::config::ConfigSources;
use anyhow::Result;
use clap::Args;
use std::time::Instant;

const TASKS: [&str; 7] = [
    "Hopper-v5",
    "Walker2d-v5",
    "HalfCheetah-v5",
    "Swimmer-v5",
    "Ant-v5",
    "Humanoid-v5",
    "InvertedPendulum-v5",
];

const REPEATS: usize = 3;

#[derive(Args, Debug)]
pub struct BenchEnvArgs {
    /// Env steps per measurement.
    #[arg(long, default_value_t = 20_000)]
    pub steps: usize,
    /// Tasks to measure (default: all seven).
    #[arg(long = "task")]
    pub tasks: Vec<String>,
    /// Copies in the vectorised measurement.
    #[arg(long, default_value_t = 8)]
    pub num_envs: usize,
    /// Threads of the vectorised measurement.
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
}

fn default_config(id: &str) -> Result<Box<dyn EnvConfig>> {
    // The task's defaults only: no user environment variables.
    let sources = ConfigSources {
        task: Some(id.to_string()),
        ..ConfigSources::in_dir(crate::args::default_config_dir())
    };
    Ok(aeirl_train::config::load::<aeirl_train::settings::RunConfig>(&sources)?.env)
}

fn vectorised(
    config: &dyn EnvConfig,
    steps: usize,
    num_envs: usize,
    threads: usize,
) -> Result<f64> {
    let mut venv = VecEnv::from_fn(num_envs, threads, || config.build())?;
    let mut policy = RandomPolicy::new(&venv.spec().action_space, 0);
    let act_dim = venv.spec().action_space.dim();
    let mut actions = vec![0.0f32; act_dim * num_envs];
    venv.reset(Some(0));
    let rounds = steps.div_ceil(num_envs);
    let start = Instant::now();
    for _ in 0..rounds {
        policy.act(&[], false, &mut actions);
        venv.step(&actions);
    }
    Ok((rounds * num_envs) as f64 / start.elapsed().as_secs_f64())
}

pub fn env(args: &BenchEnvArgs) -> Result<()> {
    let tasks: Vec<String> = if args.tasks.is_empty() {
        TASKS.iter().map(|s| s.to_string()).collect()
    } else {
        args.tasks.clone()
    };
    println!(
        "| task | frame skip | mj_step/s | bare env-step/s (mj_step/s / frame skip) | 1 env step/s | ratio | {} envs on {} threads step/s | ratio |",
        args.num_envs, args.threads
    );
    println!("|---|---|---|---|---|---|---|---|");
    for id in &tasks {
        let config = default_config(id)?;
        let mut env = config.build()?;
        // Warm up, and learn the mean episode length so the bare loop resets as often.
        let (_, mean_len) = single(env.as_mut(), args.steps / 4);
        // Best of `REPEATS` interleaved measurements, to damp the noise of a shared machine.
        let (mut env_rate, mut vec_rate, mut raw_rate) = (0.0f64, 0.0f64, 0.0f64);
        let mut frame_skip = 1;
        for _ in 0..REPEATS {
            let raw = aeirl_mujoco::bench::raw_rate(id, args.steps, mean_len.round() as usize, 0)?;
            raw_rate = raw_rate.max(raw.mj_steps_per_sec);
            frame_skip = raw.frame_skip;
            env_rate = env_rate.max(single(env.as_mut(), args.steps).0);
            vec_rate = vec_rate.max(vectorised(
                config.as_ref(),
                args.steps,
                args.num_envs,
                args.threads,
            )?);
        }
        let raw = aeirl_mujoco::bench::RawRate {
            mj_steps_per_sec: raw_rate,
            frame_skip,
        };
        let bare = raw.mj_steps_per_sec / raw.frame_skip as f64;
        println!(
            "| {id} | {} | {:.0} | {bare:.0} | {env_rate:.0} | {:.2} | {vec_rate:.0} | {:.2} |",
            raw.frame_skip,
            raw.mj_steps_per_sec,
            env_rate / bare,
            vec_rate / bare
        );
    }
    Ok(())
}
