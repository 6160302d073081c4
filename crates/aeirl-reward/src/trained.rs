//! A network with its Adam state and an inference copy: what every score network plugin keeps.

use aeirl_nn::Tensor;
use aeirl_nn::burn::module::Module;
use aeirl_nn::burn::optim::{GradientsParams, ModuleOptimizer};
use aeirl_nn::params::{flat_params, norm, set_flat_params};
use anyhow::{Result, ensure};
use std::path::Path;

pub struct Trained<M: Module> {
    /// On the autodiff device.
    pub module: M,
    /// The parameters that score without autodiff, refreshed after every step: a copy of
    /// `module`'s, or with a target rate below 1 their Polyak average.
    pub inference: M,
    optimizer: ModuleOptimizer,
    target_tau: f64,
}

impl<M: Module> Trained<M> {
    pub fn new(module: M) -> Self {
        Self {
            inference: module.valid(),
            module,
            optimizer: aeirl_nn::adam::adam(),
            target_tau: 1.0,
        }
    }

    /// After each step the inference copy moves `tau` of the way to the trained parameters
    /// (`inference = tau x module + (1 - tau) x inference`): 1 (the default) copies them, below 1 it
    /// is a slowly moving target network. `tau` must lie in (0, 1].
    pub fn set_target_tau(&mut self, tau: f64) {
        assert!(tau > 0.0 && tau <= 1.0, "target tau {tau} outside (0, 1]");
        self.target_tau = tau;
    }

    /// The target rate of [`Trained::set_target_tau`].
    pub fn target_tau(&self) -> f64 {
        self.target_tau
    }

    /// Sets the trained parameters and their inference copy from flat buffers (in
    /// [`flat_params`]'s order), for an update made outside burn.
    pub fn set_params(&mut self, trained: &[f32], inference: &[f32]) {
        self.module = set_flat_params(self.module.clone(), trained);
        self.inference = set_flat_params(self.inference.clone(), inference);
    }

    /// One Adam step on `loss`.
    pub fn step(&mut self, loss: Tensor<1>, lr: f64) {
        let grads = GradientsParams::from_grads(loss.backward(), &self.module);
        self.module = self.optimizer.step(lr, self.module.clone(), grads);
        self.refresh();
    }

    fn refresh(&mut self) {
        if self.target_tau >= 1.0 {
            self.inference = self.module.valid();
            return;
        }
        let mut mixed = flat_params(&self.inference);
        aeirl_nn::params::polyak(
            &mut mixed,
            &flat_params(&self.module),
            self.target_tau as f32,
        );
        self.inference = set_flat_params(self.module.valid(), &mixed);
    }

    /// Clips every parameter to [-c, c].
    pub fn clip(&mut self, c: f32) {
        let clipped: Vec<f32> = flat_params(&self.module)
            .into_iter()
            .map(|w| w.clamp(-c, c))
            .collect();
        self.module = set_flat_params(self.module.clone(), &clipped);
        self.inference = self.module.valid();
    }

    pub fn weight_norm(&self) -> f64 {
        norm(&flat_params(&self.inference))
    }

    /// Writes `<name>.bpk` and `<name>_adam.bpk` into `dir`, and with a target rate below 1 the
    /// averaged copy as `<name>_target.bpk`.
    pub fn save(&self, dir: &Path, name: &str) -> Result<()> {
        aeirl_nn::record::save(&self.module, &dir.join(format!("{name}.bpk")))?;
        if self.target_tau < 1.0 {
            aeirl_nn::record::save(&self.inference, &dir.join(format!("{name}_target.bpk")))?;
        }
        aeirl_nn::record::save_optimizer(&self.optimizer, &dir.join(format!("{name}_adam.bpk")))
    }

    pub fn load(&mut self, dir: &Path, name: &str) -> Result<()> {
        self.module =
            aeirl_nn::record::load(self.module.clone(), &dir.join(format!("{name}.bpk")))?;
        let optimizer = std::mem::replace(&mut self.optimizer, aeirl_nn::adam::adam());
        self.optimizer =
            aeirl_nn::record::load_optimizer(optimizer, &dir.join(format!("{name}_adam.bpk")))?;
        self.inference = self.module.valid();
        if self.target_tau < 1.0 {
            let target = dir.join(format!("{name}_target.bpk"));
            ensure!(
                target.is_file(),
                "{} is missing: this run's reward model keeps a Polyak-averaged target (reward.target_tau < 1), and the checkpoint was written without one",
                target.display()
            );
            self.inference = aeirl_nn::record::load(self.inference.clone(), &target)?;
        }
        Ok(())
    }
}

/// The `ScoreNetwork` methods that only hand over to a [`Trained`] field (`step`, `set_target_tau`, `clip_weights`,
/// `weight_norm`, `save`, `load`), for use inside an `impl ScoreNetwork` block:
///
/// ```ignore
/// impl ScoreNetwork for AutoEncoder {
///     aeirl_reward::trained_network_methods!(net, "autoencoder");
///     // score, score_inference, input_gradient, latent ...
/// }
/// ```
///
/// With `without_save` after the name, `save` and `load` are left to the block (a network that
/// keeps more state than its [`Trained`] field).
#[macro_export]
macro_rules! trained_network_methods {
    ($field:ident, $name:expr) => {
        $crate::trained_network_methods!($field, $name, without_save);

        fn save(&self, dir: &::std::path::Path) -> ::anyhow::Result<()> {
            self.$field.save(dir, $name)
        }

        fn load(&mut self, dir: &::std::path::Path) -> ::anyhow::Result<()> {
            self.$field.load(dir, $name)
        }
    };
    ($field:ident, $name:expr, without_save) => {
        fn step(&mut self, loss: $crate::__Tensor<1>, lr: f64) {
            self.$field.step(loss, lr);
        }

        fn set_target_tau(&mut self, tau: f64) -> ::anyhow::Result<()> {
            self.$field.set_target_tau(tau);
            Ok(())
        }

        fn clip_weights(&mut self, c: f32) {
            self.$field.clip(c);
        }

        fn weight_norm(&self) -> f64 {
            self.$field.weight_norm()
        }
    };
}
