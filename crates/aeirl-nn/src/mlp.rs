//! A multi-layer perceptron with tanh hidden layers and a linear output, and its tangent
//! (forward-mode) pass.
//!
//! tanh is [`crate::tanh::tanh`]: one vectorised pass that also yields the derivative, where burn's
//! CPU backends take a scalar libm loop and autodiff evaluates it a second time backwards.

use burn::module::{Module, Param};
use burn::nn::{Linear, LinearConfig};
use burn::tensor::{Device, Distribution, Tensor, TensorData};
use serde::{Deserialize, Serialize};

use crate::tanh::tanh;

/// The architecture, as data.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MlpConfig {
    pub input: usize,
    pub hidden: Vec<usize>,
    pub output: usize,
}

impl MlpConfig {
    pub fn new(input: usize, hidden: &[usize], output: usize) -> Self {
        Self {
            input,
            hidden: hidden.to_vec(),
            output,
        }
    }

    /// Burn's default initialisation (uniform, scale 1/sqrt(fan_in)), the output layer's weights scaled
    /// by `output_scale` (e.g. 0.01 for a policy mean, as in the baselines).
    pub fn init(&self, device: &Device, output_scale: f32) -> Mlp {
        self.init_with(device, Init::Default, output_scale)
    }

    /// The network initialised by `init`, the output layer's weights scaled by `output_scale` (for
    /// `normc`, the norm of each output unit's weight column).
    pub fn init_with(&self, device: &Device, init: Init, output_scale: f32) -> Mlp {
        let mut sizes = vec![self.input];
        sizes.extend(&self.hidden);
        sizes.push(self.output);
        let last = sizes.len() - 2;
        let layers = sizes
            .windows(2)
            .enumerate()
            .map(|(i, w)| {
                let scale = if i == last { output_scale } else { 1.0 };
                init.layer(w[0], w[1], scale, device)
            })
            .collect();
        Mlp { layers }
    }
}

/// How a network's weights and biases start.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Init {
    /// burn's (and PyTorch's) default: weights and biases uniform in +-1/sqrt(fan_in).
    #[default]
    Default,
    /// OpenAI baselines' `normc_initializer`: each unit's incoming weights drawn N(0, 1) and scaled to
    /// L2 norm 1 (the output layer's to its scale), biases zero. The authors' policy and value nets.
    Normc,
    /// Xavier (Glorot) uniform weights in +-sqrt(6 / (fan_in + fan_out)), biases zero: TensorFlow's
    /// dense-layer default, the authors' auto-encoder and the baselines' GAIL discriminator.
    Xavier,
}

impl Init {
    /// One linear layer `input -> output`, its weights scaled by `scale`.
    fn layer(self, input: usize, output: usize, scale: f32, device: &Device) -> Linear {
        let default = LinearConfig::new(input, output).init(device);
        let (weights, bias): (Vec<f32>, Option<Param<Tensor<1>>>) = match self {
            Init::Default => {
                if scale == 1.0 {
                    return default;
                }
                let w = crate::values(default.weight.val());
                (w.iter().map(|x| x * scale).collect(), default.bias)
            }
            Init::Normc => {
                let mut w = crate::values(Tensor::<2>::random(
                    [input, output],
                    Distribution::Normal(0.0, 1.0),
                    device,
                ));
                // Row-major [input, output]: column j holds unit j's incoming weights.
                for j in 0..output {
                    let norm = (0..input)
                        .map(|i| (w[i * output + j] as f64).powi(2))
                        .sum::<f64>()
                        .sqrt();
                    for i in 0..input {
                        w[i * output + j] = (w[i * output + j] as f64 * scale as f64 / norm) as f32;
                    }
                }
                (w, Some(zeros(output, device)))
            }
            Init::Xavier => {
                let bound = (6.0 / (input + output) as f64).sqrt();
                let w = crate::values(Tensor::<2>::random(
                    [input, output],
                    Distribution::Uniform(-bound, bound),
                    device,
                ));
                (
                    w.iter().map(|x| x * scale).collect(),
                    Some(zeros(output, device)),
                )
            }
        };
        // Fresh leaf parameters (an op on an initial weight would not be trainable).
        Linear {
            weight: Param::from_tensor(Tensor::from_data(
                TensorData::new(weights, [input, output]),
                device,
            )),
            bias,
        }
    }
}

fn zeros(n: usize, device: &Device) -> Param<Tensor<1>> {
    Param::from_tensor(Tensor::zeros([n], device))
}

#[derive(Module, Debug)]
pub struct Mlp {
    pub layers: Vec<Linear>,
}

/// log(1 + e^x), computed without overflow (or loss of the tail) as max(x, 0) + log1p(e^-|x|).
pub fn softplus<const D: usize>(x: Tensor<D>) -> Tensor<D> {
    let tail = x.clone().abs().neg().exp().log1p();
    x.clamp_min(0.0) + tail
}

impl Mlp {
    pub fn forward(&self, x: Tensor<2>) -> Tensor<2> {
        self.forward_hidden(x).0
    }

    /// The output with ReLU hidden layers (the same weights read as a ReLU network: SAC's actor and
    /// critics).
    pub fn forward_relu(&self, x: Tensor<2>) -> Tensor<2> {
        let last = self.layers.len() - 1;
        let mut h = x;
        for (i, layer) in self.layers.iter().enumerate() {
            h = layer.forward(h);
            if i < last {
                h = burn::tensor::activation::relu(h);
            }
        }
        h
    }

    /// The output, and the activations of every hidden layer.
    pub fn forward_hidden(&self, x: Tensor<2>) -> (Tensor<2>, Vec<Tensor<2>>) {
        let last = self.layers.len() - 1;
        let mut hidden = Vec::with_capacity(last);
        let mut h = x;
        for (i, layer) in self.layers.iter().enumerate() {
            h = layer.forward(h);
            if i < last {
                h = tanh(h);
                hidden.push(h.clone());
            }
        }
        (h, hidden)
    }

    /// The output (n, out) and, for a single-output network, its gradient with respect to the input
    /// (n, in): [`Mlp::forward_backward`] with a unit upstream gradient.
    pub fn forward_input_gradient(&self, x: Tensor<2>) -> (Tensor<2>, Tensor<2>) {
        self.forward_backward(x, |out| {
            let [n, outputs] = out.dims();
            assert_eq!(outputs, 1, "input gradients are for single-output networks");
            Tensor::ones([n, 1], &out.device())
        })
    }

    /// The output (n, out) and the gradient of a per-row loss with respect to the input (n, in),
    /// given the loss's gradient with respect to the output, `upstream(output)` (n, out), by a
    /// hand-written reverse pass made of ordinary tensor ops. The gradient is itself differentiable
    /// in the parameters, so a gradient penalty on it trains with one ordinary backward pass (burn
    /// has no double backward).
    ///
    /// For y = x W + b, dL/dx = dL/dy W^T; through tanh, dL/dy = dL/dh (1 - h^2).
    pub fn forward_backward(
        &self,
        x: Tensor<2>,
        upstream: impl FnOnce(&Tensor<2>) -> Tensor<2>,
    ) -> (Tensor<2>, Tensor<2>) {
        let (out, hidden) = self.forward_hidden(x);
        let mut g = upstream(&out);
        for (i, layer) in self.layers.iter().enumerate().rev() {
            if i < self.layers.len() - 1 {
                let h = hidden[i].clone();
                g = g * h.square().neg().add_scalar(1.0);
            }
            g = g.matmul(layer.weight.val().transpose());
        }
        (out, g)
    }

    /// The output and its directional derivative with respect to the parameters, in the direction
    /// given by `tangent` (an `Mlp` of the same shape holding the direction): J(x) . v.
    ///
    /// For a layer y = x W + b with input tangent dx: dy = dx W + x dW + db; through tanh,
    /// d tanh(y) = (1 - tanh(y)^2) dy.
    pub fn forward_tangent(&self, x: Tensor<2>, tangent: &Mlp) -> (Tensor<2>, Tensor<2>) {
        let last = self.layers.len() - 1;
        let mut h = x;
        let mut dh: Option<Tensor<2>> = None;
        for (i, (layer, dlayer)) in self.layers.iter().zip(&tangent.layers).enumerate() {
            let w = layer.weight.val();
            let mut dy = h.clone().matmul(dlayer.weight.val());
            if let Some(d) = dh {
                dy = dy + d.matmul(w.clone());
            }
            if let Some(db) = &dlayer.bias {
                dy = dy + db.val().unsqueeze_dim(0);
            }
            let mut y = layer.forward(h);
            if i < last {
                y = tanh(y);
                let slope = y.clone().square().neg().add_scalar(1.0);
                dy = dy * slope;
            }
            h = y;
            dh = Some(dy);
        }
        (h, dh.expect("at least one layer"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn weights(layer: &Linear) -> (Vec<f32>, [usize; 2], Vec<f32>) {
        let w = layer.weight.val();
        let dims = w.dims();
        let b = layer.bias.as_ref().expect("has a bias").val();
        (crate::values(w), dims, crate::values(b))
    }

    #[test]
    fn normc_columns_have_the_layer_norm_and_biases_are_zero() {
        let device = Device::flex();
        let net = crate::seeded(&device, 3, || {
            MlpConfig::new(5, &[7, 6], 2).init_with(&device, Init::Normc, 0.01)
        });
        for (i, layer) in net.layers.iter().enumerate() {
            let (w, [input, output], b) = weights(layer);
            let want = if i == 2 { 0.01 } else { 1.0 };
            for j in 0..output {
                let norm = (0..input)
                    .map(|r| (w[r * output + j] as f64).powi(2))
                    .sum::<f64>()
                    .sqrt();
                assert!((norm - want).abs() < 1e-5, "layer {i} unit {j}: {norm}");
            }
            assert!(b.iter().all(|&x| x == 0.0), "layer {i} biases {b:?}");
        }
    }

    #[test]
    fn xavier_weights_lie_in_their_bound_and_biases_are_zero() {
        let device = Device::flex();
        let net = crate::seeded(&device, 4, || {
            MlpConfig::new(10, &[30], 20).init_with(&device, Init::Xavier, 1.0)
        });
        for layer in &net.layers {
            let (w, [input, output], b) = weights(layer);
            let bound = (6.0 / (input + output) as f32).sqrt();
            assert!(w.iter().all(|x| x.abs() <= bound));
            // Spread over the whole range, not a narrower default.
            assert!(w.iter().any(|x| x.abs() > 0.9 * bound));
            assert!(b.iter().all(|&x| x == 0.0));
        }
    }

    #[test]
    fn the_default_keeps_burns_biases_and_scales_the_output_layer() {
        let device = Device::flex();
        let build = |scale| {
            crate::seeded(&device, 5, || {
                let net = MlpConfig::new(4, &[8], 3).init_with(&device, Init::Default, scale);
                crate::params::flat_params(&net);
                net
            })
        };
        let (one, small) = (build(1.0), build(0.5));
        let (w1, _, b1) = weights(&one.layers[1]);
        let (w2, _, _) = weights(&small.layers[1]);
        let bound = 1.0 / (8.0f32).sqrt();
        assert!(w1.iter().all(|x| x.abs() <= bound));
        assert!(b1.iter().any(|&x| x != 0.0), "non-zero biases");
        assert!(w2.iter().all(|x| x.abs() <= 0.5 * bound));
    }
}
