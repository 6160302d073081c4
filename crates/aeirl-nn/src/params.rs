//! A module's parameters as one flat vector (in visit order: each layer's weight then bias, fields in
//! declaration order), its gradients likewise, and writing a flat vector back.

use burn::module::{Module, ModuleMapper, ModuleVisitor, Param};
use burn::tensor::{Gradients, Tensor, TensorData};

struct Flatten {
    out: Vec<f32>,
}

impl ModuleVisitor for Flatten {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        self.out.extend(crate::values(param.val()));
    }
}

pub fn flat_params<M: Module>(module: &M) -> Vec<f32> {
    let mut v = Flatten { out: Vec::new() };
    module.visit(&mut v);
    v.out
}

struct FlattenGrads<'a> {
    grads: &'a Gradients,
    out: Vec<f32>,
}

impl ModuleVisitor for FlattenGrads<'_> {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let t = param.val();
        match t.grad(self.grads) {
            Some(g) => self.out.extend(crate::values(g)),
            None => self
                .out
                .extend(std::iter::repeat_n(0.0, t.shape().num_elements())),
        }
    }
}

/// The gradient of every parameter, flat (zeros where a parameter got none).
pub fn flat_grads<M: Module>(module: &M, grads: &Gradients) -> Vec<f32> {
    let mut v = FlattenGrads {
        grads,
        out: Vec::new(),
    };
    module.visit(&mut v);
    v.out
}

struct Load<'a> {
    src: &'a [f32],
    pos: usize,
}

impl ModuleMapper for Load<'_> {
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let src = self.src;
        let pos = &mut self.pos;
        param.map(|t| {
            let shape = t.shape();
            let n = shape.num_elements();
            let device = t.device();
            let grad = t.is_require_grad();
            let data = TensorData::new(src[*pos..*pos + n].to_vec(), shape);
            *pos += n;
            let new = Tensor::<D>::from_data(data, &device);
            if grad { new.require_grad() } else { new }
        })
    }
}

/// The module with its parameters replaced by `flat` (same ids, device and trainability).
pub fn set_flat_params<M: Module>(module: M, flat: &[f32]) -> M {
    assert_eq!(flat.len(), module.num_params(), "flat vector length");
    let mut mapper = Load { src: flat, pos: 0 };
    module.map(&mut mapper)
}

/// Moves `target` `tau` of the way to `source`, element by element (`t + tau (s - t)`): a Polyak
/// average, as a target network follows its trained one.
pub fn polyak(target: &mut [f32], source: &[f32], tau: f32) {
    assert_eq!(target.len(), source.len(), "flat vector lengths");
    target
        .iter_mut()
        .zip(source)
        .for_each(|(t, &s)| *t += tau * (s - *t));
}

/// The L2 norm of a flat vector.
pub fn norm(v: &[f32]) -> f64 {
    v.iter().map(|&x| (x as f64).powi(2)).sum::<f64>().sqrt()
}
