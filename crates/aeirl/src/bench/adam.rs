//! `aeirl bench adam`: burn's Adam against the fused Adam every learner uses.

use anyhow::{Result, ensure};
use clap::Args;
use std::time::Instant;

#[derive(Args, Debug)]
pub struct BenchAdamArgs {
    /// Hidden widths of the network (default: SAC's critic on Hopper, 14 inputs, 256-256, 1 output).
    #[arg(long, value_delimiter = ',', default_value = "256,256")]
    pub hidden: Vec<usize>,
    /// Network inputs.
    #[arg(long, default_value_t = 14)]
    pub inputs: usize,
    /// Optimiser steps to time for each Adam.
    #[arg(long, default_value_t = 300)]
    pub steps: usize,
}

/// Milliseconds per `ModuleOptimizer::step` (the gradient computed outside the clock) over `steps`
/// steps on a fresh copy of `net`, and the trained parameters.
fn time_adam(
    net: &aeirl_nn::Mlp,
    mut optimizer: aeirl_nn::burn::optim::ModuleOptimizer,
    x: &aeirl_nn::Tensor<2>,
    steps: usize,
) -> (f64, Vec<f32>) {
    use aeirl_nn::burn::module::Module;
    use aeirl_nn::burn::optim::GradientsParams;
    let mut net = net.clone();
    let mut clock = std::time::Duration::ZERO;
    for _ in 0..steps {
        let loss = net.forward_relu(x.clone()).powf_scalar(2.0).mean();
        let grads = GradientsParams::from_grads(loss.backward(), &net);
        let start = Instant::now();
        net = optimizer.step(3e-4, net, grads);
        clock += start.elapsed();
    }
    let ms = clock.as_secs_f64() * 1e3 / steps as f64;
    (ms, aeirl_nn::params::flat_params(&net.valid()))
}

/// `aeirl bench adam`: burn's Adam against aeirl's fused Adam on one network, the time of the
/// optimiser step alone, and whether the two trained the same bits.
pub fn adam(args: &BenchAdamArgs) -> Result<()> {
    ensure!(args.steps > 0, "--steps must be positive");
    let device = aeirl_nn::Device::flex().autodiff();
    let config = aeirl_nn::MlpConfig::new(args.inputs, &args.hidden, 1);
    let net = aeirl_nn::seeded(&device, 0, || {
        let net = config.init(&device, 1.0);
        aeirl_nn::params::flat_params(&net);
        net
    });
    let rows = 256;
    let x = aeirl_nn::matrix(
        (0..rows * args.inputs)
            .map(|i| ((i * 7919 % 101) as f32 - 50.0) / 50.0)
            .collect(),
        rows,
        args.inputs,
        &device,
    );
    let burns = aeirl_nn::burn::optim::AdamConfig::new()
        .with_epsilon(1e-8)
        .init();
    let (burn_ms, burn_params) = time_adam(&net, burns, &x, args.steps);
    let (fused_ms, fused_params) = time_adam(&net, aeirl_nn::adam::adam(), &x, args.steps);
    let same = burn_params
        .iter()
        .zip(&fused_params)
        .all(|(a, b)| a.to_bits() == b.to_bits());
    println!("| parameters | burn's Adam ms/step | fused Adam ms/step | speed-up | same bits |");
    println!("|---|---|---|---|---|");
    println!(
        "| {} | {burn_ms:.3} | {fused_ms:.3} | {:.2}x | {} |",
        burn_params.len(),
        burn_ms / fused_ms,
        if same { "yes" } else { "no" }
    );
    Ok(())
}
