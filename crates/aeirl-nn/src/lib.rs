//! aeirl's networks on burn 0.22: the backend choice, MLPs (with a hand-written tangent pass for
//! Fisher-vector products, since burn has no forward-mode or double backward), the Gaussian policy,
//! flat parameter vectors, and records on disk.
//!
//! In burn 0.22 a tensor's backend is a property of its `Device`: `Device::flex()`, `Device::ndarray()`,
//! and `.autodiff()` for a device that records gradients. Rollouts run on the plain device (a module's
//! `.valid()` copy); training on the autodiff one.

pub mod adam;
pub mod backend;
pub mod dense;
pub mod gaussian;
pub mod mlp;
pub mod params;
pub mod record;
pub mod tanh;

pub use backend::Backend;
pub use burn;
pub use gaussian::GaussianPolicy;
pub use mlp::{Init, Mlp, MlpConfig, softplus};
pub use tanh::tanh;

pub use burn::tensor::{Device, Tensor, TensorData};

/// Whether this build has gemm's AVX-512 matmul kernels (the `avx512` feature); they run only on
/// CPUs with AVX-512F, the AVX2 ones elsewhere.
pub const AVX512_MATMULS: bool = cfg!(feature = "avx512");

/// Which matmul kernels this build runs on this CPU (`avx512`, `avx2` or `scalar`): gemm's
/// AVX-512 ones need both the `avx512` build feature and the CPU's AVX-512F.
pub fn matmul_isa() -> &'static str {
    #[cfg(target_arch = "x86_64")]
    {
        if AVX512_MATMULS && std::arch::is_x86_feature_detected!("avx512f") {
            return "avx512";
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            return "avx2";
        }
    }
    "scalar"
}

/// A `[rows, cols]` tensor from row-major values.
pub fn matrix(values: Vec<f32>, rows: usize, cols: usize, device: &Device) -> Tensor<2> {
    Tensor::from_data(TensorData::new(values, [rows, cols]), device)
}

/// A vector tensor.
pub fn vector(values: Vec<f32>, device: &Device) -> Tensor<1> {
    let n = values.len();
    Tensor::from_data(TensorData::new(values, [n]), device)
}

/// A tensor's values, row-major.
pub fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data()
        .try_into_vec::<f32>()
        .expect("float tensors hold f32")
}

/// Runs `build` with the backend's generator seeded, holding a process-wide lock so that concurrent
/// builds (tests on threads) cannot interleave their draws. `build` must touch every parameter
/// (burn initialises lazily, at first access), e.g. with [`params::flat_params`].
pub fn seeded<T>(device: &Device, seed: u64, build: impl FnOnce() -> T) -> T {
    static LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _guard = LOCK.lock().unwrap_or_else(|e| e.into_inner());
    device.seed(seed);
    build()
}
