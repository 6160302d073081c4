//! A multi-layer perceptron with tanh hidden layers and a linear output, and its tangent
//! (forward-mode) pass.
//!
//! tanh is computed as `2 * sigmoid(2x) - 1`: burn's CPU backends evaluate `tanh` as a scalar loop and
//! autodiff recomputes it backwards; the sigmoid form measured 2.2-2.5x faster, and equal to rounding.

use burn::module::{Module, Param};
use burn::nn::{Linear, LinearConfig};
use burn::tensor::activation::sigmoid;
use burn::tensor::{Device, Tensor, TensorData};
use serde::{Deserialize, Serialize};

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
        let mut sizes = vec![self.input];
        sizes.extend(&self.hidden);
        sizes.push(self.output);
        let mut layers: Vec<Linear> = sizes
            .windows(2)
            .map(|w| LinearConfig::new(w[0], w[1]).init(device))
            .collect();
        if output_scale != 1.0 {
            // A fresh leaf parameter (an op on the initial weight would not be trainable).
            let last = layers.pop().expect("at least one layer");
            let w = last.weight.val();
            let shape = w.shape();
            let scaled: Vec<f32> = crate::values(w).iter().map(|x| x * output_scale).collect();
            let weight =
                Param::from_tensor(Tensor::from_data(TensorData::new(scaled, shape), device));
            layers.push(Linear {
                weight,
                bias: last.bias,
            });
        }
        Mlp { layers }
    }
}

#[derive(Module, Debug)]
pub struct Mlp {
    pub layers: Vec<Linear>,
}

pub fn tanh<const D: usize>(x: Tensor<D>) -> Tensor<D> {
    sigmoid(x.mul_scalar(2.0)).mul_scalar(2.0).sub_scalar(1.0)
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
    /// (n, in), by a hand-written reverse pass made of ordinary tensor ops. The gradient is itself
    /// differentiable in the parameters, so a gradient penalty on it trains with one ordinary
    /// backward pass (burn has no double backward).
    ///
    /// For y = x W + b, dL/dx = dL/dy W^T; through tanh, dL/dy = dL/dh (1 - h^2).
    pub fn forward_input_gradient(&self, x: Tensor<2>) -> (Tensor<2>, Tensor<2>) {
        let (out, hidden) = self.forward_hidden(x);
        let [n, outputs] = out.dims();
        assert_eq!(outputs, 1, "input gradients are for single-output networks");
        let mut g: Tensor<2> = Tensor::ones([n, 1], &out.device());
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
