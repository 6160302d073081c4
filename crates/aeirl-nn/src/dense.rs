//! MLPs (ReLU or tanh hidden layers) on flat f32 buffers with a hand-written backward pass, for
//! learners whose update is one fixed graph (SAC; an auto-encoder reward's update): no autodiff
//! tape, no allocation once the buffers have grown (a [`Trace`] keeps each layer's outputs and
//! deltas between calls), transposes as gemm strides, gemm called directly.
//!
//! The parameters are laid out as burn visits an [`Mlp`](crate::Mlp): each layer's weight
//! `[input, output]` row-major, then its bias. So [`params::flat_params`](crate::params::flat_params)
//! of a burn network is a valid buffer, and
//! [`params::set_flat_params`](crate::params::set_flat_params) turns one back into a network.

// Unsafe code here: gemm's matrix product takes raw pointers and strides.
#![allow(unsafe_code)]

/// The widths of an MLP's layers, input first, output last, and the activation after every layer
/// but the last, which is linear.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Dense {
    sizes: Vec<usize>,
    activation: Activation,
}

/// The hidden layers' nonlinearity.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Activation {
    /// max(x, 0): SAC's networks ([`Mlp::forward_relu`](crate::Mlp::forward_relu)).
    Relu,
    /// [`tanh_slice`](crate::tanh::tanh_slice), the same values as [`Mlp::forward`](crate::Mlp::forward)'s.
    Tanh,
}

/// One pass's buffers: the input, each layer's output (after its activation), the deltas of the backward
/// pass and the gradient with respect to the input. Reused across calls of the same batch size.
#[derive(Clone, Debug, Default)]
pub struct Trace {
    rows: usize,
    input: Vec<f32>,
    outputs: Vec<Vec<f32>>,
    delta: Vec<f32>,
    delta_below: Vec<f32>,
    input_grad: Vec<f32>,
    /// tanh's pre-activations and slopes (unused by ReLU networks).
    pre: Vec<f32>,
    slope: Vec<f32>,
}

impl Trace {
    /// The number of rows of the last [`Trace::input`].
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// The input buffer for `rows` rows of `dense`'s input width, to be filled before
    /// [`Dense::forward`].
    pub fn input(&mut self, dense: &Dense, rows: usize) -> &mut [f32] {
        self.rows = rows;
        self.input.resize(rows * dense.input(), 0.0);
        &mut self.input
    }

    /// The last forward pass's output, `rows x output` row-major.
    pub fn output(&self) -> &[f32] {
        self.outputs.last().map_or(&[], |o| o.as_slice())
    }

    /// The gradient with respect to the input of the last backward pass that asked for it.
    pub fn input_grad(&self) -> &[f32] {
        &self.input_grad
    }
}

/// Where a matrix operand lives: its values and the strides of a row and of a column.
#[derive(Clone, Copy)]
struct Operand<'a> {
    values: &'a [f32],
    row_stride: usize,
    col_stride: usize,
}

impl<'a> Operand<'a> {
    fn rows(values: &'a [f32], cols: usize) -> Self {
        Self {
            values,
            row_stride: cols,
            col_stride: 1,
        }
    }

    /// The transpose of a row-major matrix with `cols` columns.
    fn transposed(values: &'a [f32], cols: usize) -> Self {
        Self {
            values,
            row_stride: 1,
            col_stride: cols,
        }
    }

    /// Whether element (rows - 1, cols - 1) is inside the values.
    fn holds(&self, rows: usize, cols: usize) -> bool {
        rows == 0
            || cols == 0
            || (rows - 1) * self.row_stride + (cols - 1) * self.col_stride < self.values.len()
    }
}

/// One thread for small products or when rayon has one (`RAYON_NUM_THREADS=1`), else rayon's
/// threads, from burn-flex's threshold (192^3 multiply-adds).
fn parallelism(m: usize, n: usize, k: usize) -> gemm::Parallelism {
    if m.saturating_mul(n).saturating_mul(k) >= 192 * 192 * 192 && rayon::current_num_threads() > 1
    {
        gemm::Parallelism::Rayon(0)
    } else {
        gemm::Parallelism::None
    }
}

/// `dst` (m x n, row-major) = `lhs` (m x k) `rhs` (k x n), added to what `dst` holds if `accumulate`.
fn matmul(
    dst: &mut [f32],
    m: usize,
    n: usize,
    k: usize,
    lhs: Operand,
    rhs: Operand,
    accumulate: bool,
) {
    assert!(dst.len() >= m * n && lhs.holds(m, k) && rhs.holds(k, n));
    if m == 0 || n == 0 {
        return;
    }
    if k == 0 {
        if !accumulate {
            dst[..m * n].fill(0.0);
        }
        return;
    }
    // SAFETY: every element gemm reads or writes is inside the slices (asserted above), and `dst`
    // does not alias the operands (it is borrowed mutably).
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            dst.as_mut_ptr(),
            1,
            n as isize,
            accumulate,
            lhs.values.as_ptr(),
            lhs.col_stride as isize,
            lhs.row_stride as isize,
            rhs.values.as_ptr(),
            rhs.col_stride as isize,
            rhs.row_stride as isize,
            1.0,
            1.0,
            false,
            false,
            false,
            parallelism(m, n, k),
        )
    }
}

impl Dense {
    /// A ReLU network with these layer widths (input, hidden..., output).
    pub fn new(sizes: &[usize]) -> Self {
        Self::with_activation(sizes, Activation::Relu)
    }

    /// A network with these layer widths and hidden activation.
    pub fn with_activation(sizes: &[usize], activation: Activation) -> Self {
        assert!(sizes.len() >= 2, "a network has an input and an output");
        Self {
            sizes: sizes.to_vec(),
            activation,
        }
    }

    /// The ReLU network of an [`MlpConfig`](crate::MlpConfig) (as [`Mlp::forward_relu`](crate::Mlp::forward_relu) reads it).
    pub fn of(config: &crate::MlpConfig) -> Self {
        Self::of_with(config, Activation::Relu)
    }

    /// The network of an [`MlpConfig`](crate::MlpConfig) with this hidden activation
    /// ([`Activation::Tanh`]: as [`Mlp::forward`](crate::Mlp::forward) reads it).
    pub fn of_with(config: &crate::MlpConfig, activation: Activation) -> Self {
        let mut sizes = vec![config.input];
        sizes.extend(&config.hidden);
        sizes.push(config.output);
        Self::with_activation(&sizes, activation)
    }

    pub fn input(&self) -> usize {
        self.sizes[0]
    }

    pub fn output(&self) -> usize {
        self.sizes[self.sizes.len() - 1]
    }

    fn layers(&self) -> usize {
        self.sizes.len() - 1
    }

    /// The number of parameters (weights and biases).
    pub fn num_params(&self) -> usize {
        self.offset(self.layers())
    }

    /// Multiply-adds x 2 of one forward pass over `rows` rows.
    pub fn forward_flops(&self, rows: usize) -> usize {
        self.sizes.windows(2).map(|w| 2 * rows * w[0] * w[1]).sum()
    }

    /// Layer `l`'s weight and bias within a flat buffer.
    /// Where layer `l`'s weight starts in a flat buffer (`l` = the number of layers: its length).
    fn offset(&self, l: usize) -> usize {
        self.sizes[..l + 1]
            .windows(2)
            .map(|w| w[0] * w[1] + w[1])
            .sum()
    }

    fn split<'p>(&self, params: &'p [f32], l: usize) -> (&'p [f32], &'p [f32]) {
        let offset = self.offset(l);
        let (a, b) = (self.sizes[l], self.sizes[l + 1]);
        let w = &params[offset..offset + a * b];
        (w, &params[offset + a * b..offset + a * b + b])
    }

    fn split_mut<'p>(&self, params: &'p mut [f32], l: usize) -> (&'p mut [f32], &'p mut [f32]) {
        let offset = self.offset(l);
        let (a, b) = (self.sizes[l], self.sizes[l + 1]);
        let (w, rest) = params[offset..].split_at_mut(a * b);
        (w, &mut rest[..b])
    }

    /// The forward pass over the rows of `trace`'s input (see [`Trace::input`]); the output is
    /// [`Trace::output`].
    pub fn forward(&self, params: &[f32], trace: &mut Trace) {
        assert_eq!(params.len(), self.num_params(), "parameter buffer length");
        let rows = trace.rows;
        assert_eq!(
            trace.input.len(),
            rows * self.input(),
            "input buffer length"
        );
        trace.outputs.resize_with(self.layers(), Vec::new);
        for l in 0..self.layers() {
            let (a, b) = (self.sizes[l], self.sizes[l + 1]);
            let (w, bias) = self.split(params, l);
            let (below, rest) = trace.outputs.split_at_mut(l);
            let x = if l == 0 { &trace.input } else { &below[l - 1] };
            let out = &mut rest[0];
            out.resize(rows * b, 0.0);
            matmul(
                out,
                rows,
                b,
                a,
                Operand::rows(x, a),
                Operand::rows(w, b),
                false,
            );
            // The bias and the activation in one pass over the product (tanh: the biased product
            // is its input).
            let hidden = l + 1 < self.layers();
            let relu = hidden && self.activation == Activation::Relu;
            for row in out.chunks_exact_mut(b) {
                if relu {
                    row.iter_mut()
                        .zip(bias)
                        .for_each(|(v, c)| *v = (*v + c).max(0.0));
                } else {
                    row.iter_mut().zip(bias).for_each(|(v, c)| *v += c);
                }
            }
            if hidden && self.activation == Activation::Tanh {
                trace.pre.clear();
                trace.pre.extend_from_slice(out);
                trace.slope.resize(out.len(), 0.0);
                crate::tanh::tanh_slice(&trace.pre, out, &mut trace.slope);
            }
        }
    }

    /// The backward pass of the last [`forward`](Self::forward) from the gradient `output_grad`
    /// (rows x output) of a loss with respect to the output: writes the loss's gradient with
    /// respect to the parameters into `grads` (if given; same layout as the parameters) and, if
    /// `input_grad`, with respect to the input into [`Trace::input_grad`].
    pub fn backward(
        &self,
        params: &[f32],
        trace: &mut Trace,
        output_grad: &[f32],
        mut grads: Option<&mut [f32]>,
        input_grad: bool,
    ) {
        let rows = trace.rows;
        assert_eq!(
            output_grad.len(),
            rows * self.output(),
            "output gradient length"
        );
        assert_eq!(
            trace.outputs.len(),
            self.layers(),
            "backward before forward"
        );
        if let Some(g) = grads.as_deref() {
            assert_eq!(g.len(), self.num_params(), "gradient buffer length");
        }
        let Trace {
            input,
            outputs,
            delta,
            delta_below,
            input_grad: d_input,
            ..
        } = trace;
        delta.clear();
        delta.extend_from_slice(output_grad);
        for l in (0..self.layers()).rev() {
            let (a, b) = (self.sizes[l], self.sizes[l + 1]);
            let (w, _) = self.split(params, l);
            let x: &[f32] = if l == 0 {
                input.as_slice()
            } else {
                outputs[l - 1].as_slice()
            };
            if let Some(g) = grads.as_deref_mut() {
                let (dw, db) = self.split_mut(g, l);
                // dW = X^T delta, db = the column sums of delta.
                matmul(
                    dw,
                    a,
                    b,
                    rows,
                    Operand::transposed(x, a),
                    Operand::rows(delta, b),
                    false,
                );
                db.fill(0.0);
                for row in delta.chunks_exact(b) {
                    db.iter_mut().zip(row).for_each(|(s, v)| *s += v);
                }
            }
            if l == 0 && !input_grad {
                break;
            }
            // dX = delta W^T, then through the activation below (a ReLU's output is positive where
            // it passed).
            let below = if l == 0 {
                &mut *d_input
            } else {
                &mut *delta_below
            };
            below.resize(rows * a, 0.0);
            matmul(
                below,
                rows,
                a,
                b,
                Operand::rows(delta, b),
                Operand::transposed(w, b),
                false,
            );
            if l > 0 {
                match self.activation {
                    Activation::Relu => below
                        .iter_mut()
                        .zip(x)
                        .for_each(|(d, &v)| *d = if v > 0.0 { *d } else { 0.0 }),
                    // d tanh(y) / dy = 1 - tanh(y)^2, from the layer's output.
                    Activation::Tanh => below
                        .iter_mut()
                        .zip(x)
                        .for_each(|(d, &v)| *d *= 1.0 - v * v),
                }
                std::mem::swap(delta, delta_below);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::{flat_grads, flat_params};
    use crate::{Device, MlpConfig, matrix, values};

    fn lcg(n: usize, seed: u64) -> Vec<f32> {
        let mut s = seed;
        (0..n)
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((s >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
            })
            .collect()
    }

    /// The forward pass, the parameters' gradient and the input's gradient equal burn's autodiff
    /// of the same network on the loss sum(output * c), for either activation.
    #[test]
    fn forward_and_backward_match_burn() {
        for activation in [Activation::Relu, Activation::Tanh] {
            matches_burn(activation);
        }
    }

    fn matches_burn(activation: Activation) {
        let device = Device::flex().autodiff();
        let config = MlpConfig::new(5, &[7, 6], 3);
        let mlp = crate::seeded(&device, 3, || {
            let m = config.init(&device, 1.0);
            flat_params(&m);
            m
        });
        let params = flat_params(&mlp);
        let rows = 4;
        let x = lcg(rows * 5, 1);
        let c = lcg(rows * 3, 2);

        let input = matrix(x.clone(), rows, 5, &device).require_grad();
        let out = match activation {
            Activation::Relu => mlp.forward_relu(input.clone()),
            Activation::Tanh => mlp.forward(input.clone()),
        };
        let burn_out = values(out.clone().inner());
        let grads = (out * matrix(c.clone(), rows, 3, &device)).sum().backward();
        let burn_grads = flat_grads(&mlp, &grads);
        let burn_input_grad = values(input.grad(&grads).expect("input gradient"));

        let dense = Dense::of_with(&config, activation);
        assert_eq!(dense.num_params(), params.len());
        let mut trace = Trace::default();
        trace.input(&dense, rows).copy_from_slice(&x);
        dense.forward(&params, &mut trace);
        let mut g = vec![f32::NAN; params.len()];
        dense.backward(&params, &mut trace, &c, Some(&mut g), true);
        let close = |what: &str, a: &[f32], b: &[f32]| {
            assert_eq!(a.len(), b.len(), "{what}");
            for (i, (x, y)) in a.iter().zip(b).enumerate() {
                assert!(
                    (x - y).abs() <= 1e-5 * (1.0 + y.abs()),
                    "{activation:?} {what}[{i}]: {x} vs {y}"
                );
            }
        };
        close("output", trace.output(), &burn_out);
        close("parameter gradient", &g, &burn_grads);
        close("input gradient", trace.input_grad(), &burn_input_grad);

        // Again, reusing the buffers: the same values.
        let first = g.clone();
        dense.forward(&params, &mut trace);
        dense.backward(&params, &mut trace, &c, Some(&mut g), false);
        assert_eq!(g, first);
    }
}
