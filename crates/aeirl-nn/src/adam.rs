//! Adam in one pass per parameter, with burn's arithmetic.
//!
//! burn's `Adam` updates a parameter with thirteen tensor operations, most of which allocate a
//! buffer the size of the parameter. [`FusedAdam`] (2.0-2.4x faster on SAC's 70k-parameter critic,
//! `aeirl bench adam`; about 0.5 ms of SAC's 15 ms gradient step) reads the parameter, its gradient and both moments once
//! and writes them back in place, doing per element the same f32 operations in the same order as
//! burn (`m1 b1 + g (1 - b1)`, `m2 b2 + g g (1 - b2)`, `(m1 c) / (sqrt(m2) + eps s) lr`), so its
//! results are the same bits and its state is burn's `AdamState`: checkpoints written with either
//! load into the other. Tensors that are not f32 go through burn's `Adam`.

// Unsafe code here: the AVX-512 and AVX2 loops are `#[target_feature]` functions, called after the CPU check.
#![allow(unsafe_code)]

use burn::optim::{
    Adam, AdamConfig, AdamState, AdaptiveMomentumState, LearningRate, ModuleOptimizer, Optimizer,
};
use burn::tensor::{DType, Device, Tensor, TensorData};

/// Adam (no weight decay, no AMSGrad) updating each parameter in one fused loop.
#[derive(Clone)]
pub struct FusedAdam {
    beta_1: f32,
    beta_2: f32,
    epsilon: f32,
    /// burn's Adam with the same settings, for tensors that are not f32.
    reference: Adam,
}

impl FusedAdam {
    /// The betas of burn's (and PyTorch's) default, 0.9 and 0.999, and the given epsilon.
    pub fn new(epsilon: f32) -> Self {
        let (beta_1, beta_2) = (0.9, 0.999);
        let config = AdamConfig::new()
            .with_beta_1(beta_1)
            .with_beta_2(beta_2)
            .with_epsilon(epsilon);
        Self {
            beta_1,
            beta_2,
            epsilon,
            reference: config.build(),
        }
    }

    /// The whole-module optimiser (add clipping with `ModuleOptimizer::with_grad_clipping`).
    pub fn init(self) -> ModuleOptimizer {
        ModuleOptimizer::from(self)
    }
}

/// Adam with epsilon 1e-8 (PyTorch's and SB3's), fused.
pub fn adam() -> ModuleOptimizer {
    FusedAdam::new(EPSILON).init()
}

/// The epsilon of [`adam`] (PyTorch's default).
pub const EPSILON: f32 = 1e-8;

fn f32_data<const D: usize>(tensor: Tensor<D>) -> TensorData {
    // Zero-copy on the flex backend when the tensor is the buffer's only owner.
    tensor.into_data()
}

fn slice_mut(data: &mut TensorData) -> &mut [f32] {
    data.as_mut_slice::<f32>()
        .expect("checked to be f32 before converting")
}

/// One update's scalars, in f32 as burn computes them.
struct Step {
    b1: f32,
    b2: f32,
    f1: f32,
    f2: f32,
    combined: f32,
    eps: f32,
    lr: f32,
}

impl Step {
    #[inline(always)]
    fn element(&self, p: &mut f32, g: f32, m1: &mut f32, m2: &mut f32, first: bool) {
        let (m, v) = if first {
            (g * self.f1, (g * g) * self.f2)
        } else {
            (
                *m1 * self.b1 + g * self.f1,
                *m2 * self.b2 + (g * g) * self.f2,
            )
        };
        *m1 = m;
        *m2 = v;
        *p -= ((m * self.combined) / (v.sqrt() + self.eps)) * self.lr;
    }

    /// The update over whole slices, as zipped iterators with the first-step branch hoisted so
    /// that the compiler vectorises it (Rust never contracts to FMA: the same bits as burn's
    /// separate operations).
    #[inline(always)]
    fn slices(&self, p: &mut [f32], g: &[f32], m1: &mut [f32], m2: &mut [f32], first: bool) {
        let rows = p.iter_mut().zip(g).zip(m1.iter_mut().zip(m2.iter_mut()));
        if first {
            rows.for_each(|((p, g), (a, v))| self.element(p, *g, a, v, true));
        } else {
            rows.for_each(|((p, g), (a, v))| self.element(p, *g, a, v, false));
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn slices_avx2(&self, p: &mut [f32], g: &[f32], m1: &mut [f32], m2: &mut [f32], first: bool) {
        self.slices(p, g, m1, m2, first)
    }

    /// The same loop 16 lanes wide: element-wise IEEE operations without FMA contraction give the
    /// same bits at any vector width.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    fn slices_avx512(&self, p: &mut [f32], g: &[f32], m1: &mut [f32], m2: &mut [f32], first: bool) {
        self.slices(p, g, m1, m2, first)
    }

    fn apply(&self, p: &mut [f32], g: &[f32], m1: &mut [f32], m2: &mut [f32], first: bool) {
        assert!(g.len() == p.len() && m1.len() == p.len() && m2.len() == p.len());
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU has AVX-512F, checked just above.
            return unsafe { self.slices_avx512(p, g, m1, m2, first) };
        }
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2, checked just above.
            return unsafe { self.slices_avx2(p, g, m1, m2, first) };
        }
        self.slices(p, g, m1, m2, first)
    }
}

/// Whether the fused loop applies: f32 parameter, gradient and moments, no AMSGrad maximum.
fn fusable<const D: usize>(
    tensor: &Tensor<D>,
    grad: &Tensor<D>,
    state: Option<&AdamState<D>>,
) -> bool {
    let f32 = |t: &Tensor<D>| t.dtype() == DType::F32;
    f32(tensor)
        && f32(grad)
        && state.is_none_or(|s| {
            s.momentum.max_moment_2.is_none()
                && f32(&s.momentum.moment_1)
                && f32(&s.momentum.moment_2)
        })
}

impl Optimizer for FusedAdam {
    type State<const D: usize> = AdamState<D>;

    fn step<const D: usize>(
        &self,
        lr: LearningRate,
        tensor: Tensor<D>,
        grad: Tensor<D>,
        state: Option<Self::State<D>>,
    ) -> (Tensor<D>, Option<Self::State<D>>) {
        if !fusable(&tensor, &grad, state.as_ref()) {
            return self.reference.step(lr, tensor, grad, state);
        }
        let device = tensor.device();
        let shape = tensor.shape();
        let mut param = f32_data(tensor);
        let grad = f32_data(grad);
        let grad = grad.as_slice::<f32>().expect("checked to be f32");
        let (time, mut m1, mut m2) = match state {
            Some(state) => {
                let momentum = state.momentum;
                (
                    momentum.time + 1,
                    f32_data(momentum.moment_1),
                    f32_data(momentum.moment_2),
                )
            }
            None => (
                0,
                TensorData::zeros::<f32, _>(shape.clone()),
                TensorData::zeros::<f32, _>(shape.clone()),
            ),
        };
        let first = time == 0;
        let time = time.max(1);

        let (b1, b2) = (self.beta_1, self.beta_2);
        let (f1, f2) = (1.0 - b1, 1.0 - b2);
        let t = time as i32;
        let bias_correction2_sqrt = (1.0 - b2.powi(t)).sqrt();
        let combined = bias_correction2_sqrt / (1.0 - b1.powi(t));
        let eps = self.epsilon * bias_correction2_sqrt;
        // burn multiplies by the learning rate as an f32 scalar.
        let lr = lr as f32;

        let step = Step {
            b1,
            b2,
            f1,
            f2,
            combined,
            eps,
            lr,
        };
        let (p, a, v) = (
            slice_mut(&mut param),
            slice_mut(&mut m1),
            slice_mut(&mut m2),
        );
        step.apply(p, grad, a, v, first);

        let momentum = AdaptiveMomentumState::new(
            time,
            Tensor::from_data(m1, &device),
            Tensor::from_data(m2, &device),
        );
        (
            Tensor::from_data(param, &device),
            Some(AdamState::new(momentum)),
        )
    }

    fn to_device<const D: usize>(state: Self::State<D>, device: &Device) -> Self::State<D> {
        Adam::to_device(state, device)
    }
}

/// Adam's state for one flat parameter buffer (all of a network's parameters in one slice, as
/// [`dense`](crate::dense) holds them), stepped in place with [`FusedAdam`]'s arithmetic: the same
/// f32 operations in the same order per element, one step count for the whole buffer.
#[derive(Clone, Debug, PartialEq)]
pub struct FlatAdam {
    /// The first and second moments, one entry per parameter.
    pub first: Vec<f32>,
    pub second: Vec<f32>,
    /// Steps taken.
    pub time: usize,
    epsilon: f32,
}

impl FlatAdam {
    /// Fresh moments for `len` parameters, betas 0.9 and 0.999.
    pub fn new(len: usize, epsilon: f32) -> Self {
        Self {
            first: vec![0.0; len],
            second: vec![0.0; len],
            time: 0,
            epsilon,
        }
    }

    /// One step of `params` along `grads` with learning rate `lr`.
    pub fn step(&mut self, lr: f64, params: &mut [f32], grads: &[f32]) {
        let (b1, b2) = (0.9f32, 0.999f32);
        let t = (self.time + 1) as i32;
        let bias_correction2_sqrt = (1.0 - b2.powi(t)).sqrt();
        let step = Step {
            b1,
            b2,
            f1: 1.0 - b1,
            f2: 1.0 - b2,
            combined: bias_correction2_sqrt / (1.0 - b1.powi(t)),
            eps: self.epsilon * bias_correction2_sqrt,
            lr: lr as f32,
        };
        assert!(
            self.first.len() == params.len(),
            "Adam's state has {} entries for {} parameters",
            self.first.len(),
            params.len()
        );
        step.apply(
            params,
            grads,
            &mut self.first,
            &mut self.second,
            self.time == 0,
        );
        self.time += 1;
    }
}

/// A [`FlatAdam`]'s moments as a module, for their record on disk.
#[derive(burn::module::Module, Debug)]
struct Moments {
    first: burn::module::Param<Tensor<1>>,
    second: burn::module::Param<Tensor<1>>,
}

impl FlatAdam {
    /// Writes the moments to `path` (a burn record; the step count is the caller's to keep).
    pub fn save_moments(&self, path: &std::path::Path, device: &Device) -> anyhow::Result<()> {
        let param = |v: &[f32]| burn::module::Param::from_tensor(crate::vector(v.to_vec(), device));
        let moments = Moments {
            first: param(&self.first),
            second: param(&self.second),
        };
        crate::record::save(&moments, path)
    }

    /// Reads moments written by [`FlatAdam::save_moments`] for as many parameters as this state has.
    pub fn load_moments(&mut self, path: &std::path::Path, device: &Device) -> anyhow::Result<()> {
        let zeros =
            || burn::module::Param::from_tensor(crate::vector(vec![0.0; self.first.len()], device));
        let template = Moments {
            first: zeros(),
            second: zeros(),
        };
        let moments = crate::record::load(template, path)?;
        self.first = crate::values(moments.first.val());
        self.second = crate::values(moments.second.val());
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Mlp, MlpConfig, params::flat_params, seeded};
    use burn::module::Module;
    use burn::optim::GradientsParams;
    use burn::optim::grad_clipping::GradientClippingConfig;

    fn device() -> Device {
        Device::flex().autodiff()
    }

    fn network() -> Mlp {
        let device = device();
        seeded(&device, 3, || {
            let mlp = MlpConfig::new(5, &[16, 16], 3).init(&device, 1.0);
            flat_params(&mlp);
            mlp
        })
    }

    /// `steps` Adam steps on a squared-output loss, the learning rate decaying with the step.
    fn train(mut mlp: Mlp, optimizer: &mut ModuleOptimizer, steps: std::ops::Range<usize>) -> Mlp {
        let x = crate::matrix(
            (0..40)
                .map(|i| ((i * 37 % 11) as f32 - 5.0) / 3.0)
                .collect(),
            8,
            5,
            &device(),
        );
        for step in steps {
            let loss = mlp.forward(x.clone()).powf_scalar(2.0).mean();
            let grads = GradientsParams::from_grads(loss.backward(), &mlp);
            mlp = optimizer.step(1e-2 / (1.0 + step as f64), mlp, grads);
        }
        mlp
    }

    fn burn_adam(epsilon: f32) -> ModuleOptimizer {
        AdamConfig::new().with_epsilon(epsilon).init()
    }

    fn assert_same_bits(ours: &Mlp, burns: &Mlp) {
        let (ours, burns) = (flat_params(&ours.valid()), flat_params(&burns.valid()));
        let differing = ours
            .iter()
            .zip(&burns)
            .filter(|(a, b)| a.to_bits() != b.to_bits())
            .count();
        assert_eq!(
            differing,
            0,
            "{differing} of {} parameters differ",
            ours.len()
        );
    }

    #[test]
    fn same_bits_as_burns_adam() {
        for epsilon in [1e-8, 1e-5] {
            let ours = train(network(), &mut FusedAdam::new(epsilon).init(), 0..25);
            let burns = train(network(), &mut burn_adam(epsilon), 0..25);
            let start = flat_params(&network().valid());
            assert!(flat_params(&ours.valid()) != start, "it trains");
            assert_same_bits(&ours, &burns);
        }
    }

    #[test]
    fn the_fused_loop_runs_on_f32_parameters() {
        // One parameter tensor stepped by both optimisers directly, the fused path checked to apply.
        let device = Device::flex();
        let values = |k: usize| (0..30).map(|i| ((i * k % 13) as f32 - 6.0) / 7.0).collect();
        let param = crate::matrix(values(5), 5, 6, &device);
        let (ours, burns) = (
            FusedAdam::new(1e-8),
            AdamConfig::new().with_epsilon(1e-8).build(),
        );
        let (mut p_ours, mut p_burns) = (param.clone(), param);
        let (mut s_ours, mut s_burns) = (None, None);
        for step in 1..6 {
            let grad = crate::matrix(values(step + 2), 5, 6, &device);
            assert!(fusable(&p_ours, &grad, s_ours.as_ref()));
            (p_ours, s_ours) = ours.step(1e-2, p_ours, grad.clone(), s_ours);
            (p_burns, s_burns) = burns.step(1e-2, p_burns, grad, s_burns);
        }
        let bits = |t: Tensor<2>| {
            crate::values(t)
                .into_iter()
                .map(f32::to_bits)
                .collect::<Vec<_>>()
        };
        assert_eq!(bits(p_ours), bits(p_burns));
        let (s_ours, s_burns) = (s_ours.unwrap().momentum, s_burns.unwrap().momentum);
        assert_eq!(s_ours.time, s_burns.time);
        assert_eq!(bits(s_ours.moment_1), bits(s_burns.moment_1));
        assert_eq!(bits(s_ours.moment_2), bits(s_burns.moment_2));
    }

    #[test]
    fn same_bits_with_gradient_clipping() {
        let clip = || GradientClippingConfig::Norm(0.05).init();
        let mut ours = FusedAdam::new(1e-8).init().with_grad_clipping(clip());
        let mut burns = burn_adam(1e-8).with_grad_clipping(clip());
        assert_same_bits(
            &train(network(), &mut ours, 0..10),
            &train(network(), &mut burns, 0..10),
        );
    }

    #[test]
    fn state_records_are_interchangeable_with_burns() {
        // Five fused steps, the state handed to burn's Adam through bytes, five more: the same bits
        // as ten steps of burn's Adam; and the other way round.
        let mut fused = FusedAdam::new(1e-8).init();
        let half = train(network(), &mut fused, 0..5);
        let mut burns = burn_adam(1e-8)
            .from_bytes(fused.into_bytes().unwrap())
            .unwrap();
        let resumed = train(half, &mut burns, 5..10);
        let reference = train(network(), &mut burn_adam(1e-8), 0..10);
        assert_same_bits(&resumed, &reference);

        let mut burns = burn_adam(1e-8);
        let half = train(network(), &mut burns, 0..5);
        let mut fused = FusedAdam::new(1e-8)
            .init()
            .from_bytes(burns.into_bytes().unwrap())
            .unwrap();
        assert_same_bits(&train(half, &mut fused, 5..10), &reference);
    }

    #[test]
    fn flat_adam_takes_fused_adams_steps() {
        // The same parameter stepped as one tensor by FusedAdam and as a flat buffer.
        let device = Device::flex();
        let values =
            |k: usize| -> Vec<f32> { (0..30).map(|i| ((i * k % 13) as f32 - 6.0) / 7.0).collect() };
        let fused = FusedAdam::new(1e-8);
        let mut tensor = crate::matrix(values(5), 5, 6, &device);
        let mut state = None;
        let mut flat = values(5);
        let mut adam = FlatAdam::new(30, 1e-8);
        for step in 1..6 {
            let grad = values(step + 2);
            (tensor, state) = fused.step(
                1e-2,
                tensor,
                crate::matrix(grad.clone(), 5, 6, &device),
                state,
            );
            adam.step(1e-2, &mut flat, &grad);
        }
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&flat), bits(&crate::values(tensor)));
        let momentum = state.unwrap().momentum;
        assert_eq!(adam.time, momentum.time);
        assert_eq!(bits(&adam.first), bits(&crate::values(momentum.moment_1)));
        assert_eq!(bits(&adam.second), bits(&crate::values(momentum.moment_2)));
    }
}
