//! The bare physics rate of a task, for `aeirl bench env`: `mj_step` in a loop with random controls,
//! no observation or reward, restarting from the initial state every `reset_every` env steps.

use crate::sim::Task;
use crate::tasks::*;
use anyhow::{Result, bail};
use mujoco_rs::prelude::*;
use rand::{Rng, SeedableRng};
use std::sync::Arc;
use std::time::Instant;

/// (task id, model file, frame skip) of the bundled tasks.
fn bundled(id: &str) -> Option<(&'static str, usize)> {
    Some(match id {
        hopper::HopperConfig::ID => (
            hopper::HopperConfig::XML,
            hopper::HopperConfig::default().frame_skip,
        ),
        walker2d::Walker2dConfig::ID => (
            walker2d::Walker2dConfig::XML,
            walker2d::Walker2dConfig::default().frame_skip,
        ),
        half_cheetah::HalfCheetahConfig::ID => (
            half_cheetah::HalfCheetahConfig::XML,
            half_cheetah::HalfCheetahConfig::default().frame_skip,
        ),
        swimmer::SwimmerConfig::ID => (
            swimmer::SwimmerConfig::XML,
            swimmer::SwimmerConfig::default().frame_skip,
        ),
        ant::AntConfig::ID => (ant::AntConfig::XML, ant::AntConfig::default().frame_skip),
        humanoid::HumanoidConfig::ID => (
            humanoid::HumanoidConfig::XML,
            humanoid::HumanoidConfig::default().frame_skip,
        ),
        inverted_pendulum::InvertedPendulumConfig::ID => (
            inverted_pendulum::InvertedPendulumConfig::XML,
            inverted_pendulum::InvertedPendulumConfig::default().frame_skip,
        ),
        _ => return None,
    })
}

/// Measured bare physics: `mj_step` calls per second, and the task's frame skip.
pub struct RawRate {
    pub mj_steps_per_sec: f64,
    pub frame_skip: usize,
}

/// Runs `env_steps` env steps' worth of bare `mj_step` calls.
pub fn raw_rate(id: &str, env_steps: usize, reset_every: usize, seed: u64) -> Result<RawRate> {
    let Some((xml, frame_skip)) = bundled(id) else {
        bail!("no bundled MuJoCo task `{id}`");
    };
    crate::sim::init_logging();
    let model = Arc::new(
        MjModel::from_xml_string(crate::assets::xml(xml).expect("bundled"))
            .map_err(|e| anyhow::anyhow!("{e}"))?,
    );
    let mut data = MjData::new(model.clone());
    let ranges: Vec<(f64, f64)> = model
        .actuator_ctrlrange()
        .iter()
        .map(|r| (r[0], r[1]))
        .collect();
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed);
    let reset_every = reset_every.max(1);
    let start = Instant::now();
    for i in 0..env_steps {
        if i % reset_every == 0 {
            data.reset();
            data.forward();
        }
        for (c, (lo, hi)) in data.ctrl_mut().iter_mut().zip(&ranges) {
            *c = rng.random_range(*lo as f32..=*hi as f32) as f64;
        }
        for _ in 0..frame_skip {
            data.step();
        }
    }
    let secs = start.elapsed().as_secs_f64();
    Ok(RawRate {
        mj_steps_per_sec: (env_steps * frame_skip) as f64 / secs,
        frame_skip,
    })
}
