//! tanh as one vectorised pass over the values, with its derivative taken from the same pass.
//!
//! burn's CPU backends evaluate `tanh` (and `sigmoid`, of which this crate used to build tanh as
//! 2 sigmoid(2x) minus 1) as a scalar loop over libm, and autodiff evaluates it a second time in the
//! backward pass. Here the values leave the tensor once, and [`tanh_slice`] computes tanh(x) and its
//! slope 1 - tanh(x)^2 in one branch-free loop that the compiler vectorises (AVX2 where the CPU has
//! it, SSE2 otherwise; no fused multiply-adds, so both paths give the same bits). On an autodiff
//! device the result carries the slope as its gradient: y + (x - stopgrad(x)) * slope, which is y
//! exactly in value (x - x is 0) and has derivative `slope` in x. Only first derivatives flow through
//! it, which is all this workspace takes (the gradient penalty's input gradient and the
//! Fisher-vector products are hand-written first-order passes).
//!
//! Accuracy: within a few units in the last place of f32 everywhere (tested against f64 tanh):
//! |x| < 0.4 by the odd Taylor series to x^13, beyond by 1 - 2 / (e^{2|x|} + 1) with e^y from
//! Cody-Waite range reduction and a degree-7 polynomial; +-1 from |x| = 9.02 on; NaN stays NaN.

// Unsafe code here: the AVX2 loop is a `#[target_feature]` function, called after the CPU check.
#![allow(unsafe_code)]

use burn::tensor::{DType, Tensor, TensorData};

/// Below this |x| the Taylor series is used; above, the exponential form (whose cancellation
/// 1 - 2/(e+1) costs under 2 bits here).
const SERIES_BELOW: f32 = 0.4;
/// |x| is clamped here: f32 tanh rounds to +-1 from |x| = 9.02 on.
const SATURATES_AT: f32 = 10.0;
/// Taylor coefficients of tanh(x) / x in powers of x^2: 1, -1/3, 2/15, -17/315, 62/2835,
/// -1382/155925, 21844/6081075 (the first omitted term is below 3e-10 relative at |x| = 0.4).
const SERIES: [f32; 7] = [
    1.0,
    -1.0 / 3.0,
    2.0 / 15.0,
    -17.0 / 315.0,
    62.0 / 2835.0,
    -1382.0 / 155_925.0,
    21844.0 / 6_081_075.0,
];
const LOG2_E: f32 = std::f32::consts::LOG2_E;
/// ln 2 split so that n * LN2_HI is exact for the n that occur (|n| < 2^8).
const LN2_HI: f32 = 0.693_359_4;
const LN2_LO: f32 = -2.121_944_4e-4;
/// 1.5 * 2^23: adding it rounds to an integer held in the low mantissa bits.
const ROUNDER: f32 = 12_582_912.0;

/// e^y for y in [0, 20]: y = n ln 2 + r with |r| <= ln2 / 2, e^r by its Taylor polynomial of degree
/// 7 (truncation below 6e-9 relative), times 2^n built from its exponent bits.
#[inline(always)]
fn exp_reduced(y: f32) -> f32 {
    let shifted = y * LOG2_E + ROUNDER;
    let n = shifted - ROUNDER;
    let r = (y - n * LN2_HI) - n * LN2_LO;
    let mut p = 1.0 / 5040.0;
    for c in [
        1.0 / 720.0,
        1.0 / 120.0,
        1.0 / 24.0,
        1.0 / 6.0,
        0.5,
        1.0,
        1.0,
    ] {
        p = p * r + c;
    }
    let k = shifted.to_bits() as i32 - ROUNDER.to_bits() as i32;
    p * f32::from_bits(((k + 127) as u32) << 23)
}

#[inline(always)]
fn tanh_one(x: f32) -> f32 {
    let a = x.abs().min(SATURATES_AT);
    let z = a * a;
    let mut s = SERIES[6];
    for &c in SERIES[..6].iter().rev() {
        s = s * z + c;
    }
    let series = a * s;
    let far = 1.0 - 2.0 / (exp_reduced(2.0 * a) + 1.0);
    let t = if a < SERIES_BELOW { series } else { far };
    // `min` above maps NaN to SATURATES_AT: hand NaN back unchanged.
    if x.is_nan() { x } else { t.copysign(x) }
}

#[inline(always)]
fn tanh_loop(x: &[f32], y: &mut [f32], slope: &mut [f32]) {
    for ((&xi, yi), si) in x.iter().zip(y.iter_mut()).zip(slope.iter_mut()) {
        let t = tanh_one(xi);
        *yi = t;
        *si = 1.0 - t * t;
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn tanh_loop_avx2(x: &[f32], y: &mut [f32], slope: &mut [f32]) {
    tanh_loop(x, y, slope)
}

/// `y[i] = tanh(x[i])` and `slope[i] = 1 - y[i]^2`.
pub fn tanh_slice(x: &[f32], y: &mut [f32], slope: &mut [f32]) {
    assert!(y.len() == x.len() && slope.len() == x.len());
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2, checked just above.
        return unsafe { tanh_loop_avx2(x, y, slope) };
    }
    tanh_loop(x, y, slope)
}

/// tanh of a float tensor, differentiable (first order) on an autodiff device.
pub fn tanh<const D: usize>(x: Tensor<D>) -> Tensor<D> {
    if x.dtype() != DType::F32 {
        return x.tanh();
    }
    let device = x.device();
    let shape = x.shape();
    let data = x.clone().into_data();
    let values = data.as_slice::<f32>().expect("an f32 tensor holds f32");
    let mut y = vec![0.0; values.len()];
    let mut slope = vec![0.0; values.len()];
    tanh_slice(values, &mut y, &mut slope);
    let y = Tensor::<D>::from_data(TensorData::new(y, shape.clone()), &device);
    if !x.is_tracked() {
        return y;
    }
    let slope = Tensor::<D>::from_data(TensorData::new(slope, shape), &device);
    y + (x.clone() - x.detach()) * slope
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Device;

    /// Distance in units in the last place of f32 between `got` and the f64 truth.
    fn ulps(got: f32, truth: f64) -> f64 {
        let t = truth as f32;
        let ulp = (f32::from_bits(t.abs().to_bits() + 1) - t.abs()) as f64;
        (got as f64 - truth).abs() / ulp
    }

    #[test]
    fn within_a_few_ulps_of_f64_tanh_over_the_whole_range() {
        let mut x = Vec::new();
        let mut v = 1e-7f32;
        while v < 20.0 {
            x.push(v);
            x.push(-v);
            v *= 1.0 + 1.0 / 4096.0;
        }
        x.extend([
            0.0,
            -0.0,
            SERIES_BELOW,
            -SERIES_BELOW,
            SATURATES_AT,
            1e30,
            -1e30,
        ]);
        let (mut y, mut s) = (vec![0.0; x.len()], vec![0.0; x.len()]);
        tanh_slice(&x, &mut y, &mut s);
        let mut worst = (0.0, 0.0);
        for ((&xi, &yi), &si) in x.iter().zip(&y).zip(&s) {
            let truth = (xi as f64).tanh();
            let err = ulps(yi, truth);
            if err > worst.0 {
                worst = (err, xi);
            }
            assert_eq!(si, 1.0 - yi * yi);
            assert_eq!(yi.is_sign_negative(), xi.is_sign_negative(), "sign at {xi}");
        }
        assert!(worst.0 <= 4.0, "{} ulps at x = {}", worst.0, worst.1);
    }

    #[test]
    fn nan_stays_nan_and_the_tails_are_exactly_one() {
        let x = [f32::NAN, 9.1, -50.0, f32::INFINITY, f32::NEG_INFINITY];
        let (mut y, mut s) = ([0.0; 5], [0.0; 5]);
        tanh_slice(&x, &mut y, &mut s);
        assert!(y[0].is_nan());
        assert_eq!(&y[1..], &[1.0, -1.0, 1.0, -1.0]);
        assert_eq!(&s[1..], &[0.0; 4]);
    }

    #[test]
    fn the_vectorised_path_gives_the_bits_of_the_plain_loop() {
        let x: Vec<f32> = (0..1000).map(|i| (i as f32 - 500.0) * 0.0173).collect();
        let (mut y1, mut s1) = (vec![0.0; 1000], vec![0.0; 1000]);
        let (mut y2, mut s2) = (vec![0.0; 1000], vec![0.0; 1000]);
        tanh_slice(&x, &mut y1, &mut s1);
        tanh_loop(&x, &mut y2, &mut s2);
        assert_eq!(y1, y2);
        assert_eq!(s1, s2);
    }

    #[test]
    fn its_gradient_is_one_minus_tanh_squared() {
        let device = Device::flex().autodiff();
        let xs = vec![-3.0f32, -0.7, -0.1, 0.0, 0.25, 1.5, 12.0];
        let x = crate::vector(xs.clone(), &device).require_grad();
        let y = tanh(x.clone());
        // d/dx sum(w * tanh(x)) = w (1 - tanh(x)^2).
        let w: Vec<f32> = (1..=xs.len()).map(|i| i as f32).collect();
        let grads = (y.clone() * crate::vector(w.clone(), &device))
            .sum()
            .backward();
        let g = crate::values(x.grad(&grads).expect("x has a gradient"));
        let values = crate::values(y);
        for i in 0..xs.len() {
            let t = xs[i].tanh();
            assert!(
                (values[i] - t).abs() <= 2.0 * f32::EPSILON,
                "{} vs {t}",
                values[i]
            );
            let want = w[i] * (1.0 - values[i] * values[i]);
            assert!((g[i] - want).abs() <= 1e-6 * w[i], "{} vs {want}", g[i]);
        }
    }
}
