//! The measured f32 arithmetic peak of one core, the yardstick of `aeirl bench sac`: twelve
//! independent chains of fused multiply-adds on the widest vectors the CPU has (AVX-512 and AVX2
//! measured apart, since which one the matmuls use depends on the build and the CPU), no memory
//! traffic, the best of a few repeats. On a core with two FMA pipes that is 2 x lanes x 2 FLOP a
//! cycle; a matmul cannot pass it.

// Unsafe code here: the FMA loops are `#[target_feature]` functions, called after the CPU check.
#![allow(unsafe_code)]

use std::time::Instant;

/// One vector width's measured peak.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Peak {
    /// `avx512` or `avx2`.
    pub isa: &'static str,
    pub gflops: f64,
}

/// The peaks this CPU has (AVX-512 first where it has it), each the best of `repeats` runs of
/// about `seconds`.
pub fn measure(seconds: f64, repeats: usize) -> Vec<Peak> {
    ["avx512", "avx2"]
        .into_iter()
        .filter_map(|isa| measure_isa(isa, seconds, repeats))
        .collect()
}

/// The peak of one vector width (`avx512` or `avx2`), the best of `repeats` runs of about
/// `seconds`, or `None` when the CPU does not have it.
pub fn measure_isa(isa: &str, seconds: f64, repeats: usize) -> Option<Peak> {
    #[cfg(target_arch = "x86_64")]
    {
        if isa == "avx512" && std::arch::is_x86_feature_detected!("avx512f") {
            return Some(best("avx512", 16, seconds, repeats, |n| unsafe {
                x86::avx512(n)
            }));
        }
        if isa == "avx2"
            && std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma")
        {
            return Some(best("avx2", 8, seconds, repeats, |n| unsafe {
                x86::avx2(n)
            }));
        }
    }
    let _ = (isa, seconds, repeats);
    None
}

fn best(
    isa: &'static str,
    lanes: u64,
    seconds: f64,
    repeats: usize,
    kernel: impl Fn(u64) -> f32,
) -> Peak {
    // Calibrate the iteration count to about `seconds`.
    let mut iters = 1_000_000u64;
    loop {
        let t = Instant::now();
        std::hint::black_box(kernel(iters));
        let dt = t.elapsed().as_secs_f64();
        if dt > seconds / 4.0 || iters > 1 << 40 {
            iters = ((iters as f64) * seconds / dt.max(1e-9)) as u64;
            break;
        }
        iters *= 4;
    }
    let flops = (iters * CHAINS * lanes * 2) as f64;
    let gflops = (0..repeats.max(1))
        .map(|_| {
            let t = Instant::now();
            std::hint::black_box(kernel(iters));
            flops / t.elapsed().as_secs_f64() / 1e9
        })
        .fold(0.0, f64::max);
    Peak { isa, gflops }
}

/// Independent FMA chains per loop: enough to cover the FMA latency (4 cycles) on two pipes.
const CHAINS: u64 = 12;

#[cfg(target_arch = "x86_64")]
mod x86 {
    use std::arch::x86_64::*;

    /// `iters` rounds of 12 chained AVX2 FMAs (8 lanes); returns a sum so nothing is optimised out.
    #[target_feature(enable = "avx2,fma")]
    pub unsafe fn avx2(iters: u64) -> f32 {
        let mut acc = [_mm256_set1_ps(0.0); 12];
        let a = _mm256_set1_ps(0.999_999);
        let b = _mm256_set1_ps(1e-7);
        for _ in 0..iters {
            for x in acc.iter_mut() {
                *x = _mm256_fmadd_ps(*x, a, b);
            }
        }
        let mut s = _mm256_setzero_ps();
        for x in acc {
            s = _mm256_add_ps(s, x);
        }
        let mut out = [0f32; 8];
        unsafe { _mm256_storeu_ps(out.as_mut_ptr(), s) };
        out.iter().sum()
    }

    /// The same with AVX-512 (16 lanes).
    #[target_feature(enable = "avx512f")]
    pub unsafe fn avx512(iters: u64) -> f32 {
        let mut acc = [_mm512_set1_ps(0.0); 12];
        let a = _mm512_set1_ps(0.999_999);
        let b = _mm512_set1_ps(1e-7);
        for _ in 0..iters {
            for x in acc.iter_mut() {
                *x = _mm512_fmadd_ps(*x, a, b);
            }
        }
        let mut s = _mm512_setzero_ps();
        for x in acc {
            s = _mm512_add_ps(s, x);
        }
        _mm512_reduce_add_ps(s)
    }
}

#[cfg(all(test, target_arch = "x86_64"))]
mod tests {
    /// Each lane runs x <- 0.999999 x + 1e-7 from 0, fused as `f32::mul_add` rounds it.
    fn scalar(iters: u64) -> f32 {
        let mut x = 0f32;
        for _ in 0..iters {
            x = x.mul_add(0.999_999, 1e-7);
        }
        x
    }

    #[test]
    fn the_kernels_compute_fused_multiply_add_chains() {
        let lane = scalar(1000);
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            let sum = unsafe { super::x86::avx2(1000) };
            assert!(
                (sum - 96.0 * lane).abs() <= 1e-3 * sum.abs(),
                "{sum} vs {lane}"
            );
        }
        if std::arch::is_x86_feature_detected!("avx512f") {
            let sum = unsafe { super::x86::avx512(1000) };
            assert!(
                (sum - 192.0 * lane).abs() <= 1e-3 * sum.abs(),
                "{sum} vs {lane}"
            );
        }
    }
}
