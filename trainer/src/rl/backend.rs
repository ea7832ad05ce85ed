//! Which burn backend trains and runs the networks.
//!
//! burn 0.22 tensors carry no backend type: the `Device` a tensor lives on picks the backend at run
//! time. So the choice is this enum and [`DEFAULT_BACKEND`] rather than a type alias. The CPU default
//! is `flex` (pure Rust; `gemm` with its AVX-512 kernels enabled through burn's `x86-v4` feature,
//! chosen at run time so older CPUs still work; rayon over all cores), picked by the `update` benchmark (`cargo bench -p trainer --bench update`):
//! see the crate's report for the measured alternatives. GPU backends are cargo features
//! (`cuda`, `wgpu`) that the default build does not compile.

use burn::tensor::Device;

/// A compiled-in backend.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BackendKind {
    Flex,
    #[cfg(feature = "ndarray")]
    NdArray,
    #[cfg(feature = "cuda")]
    Cuda,
    #[cfg(feature = "wgpu")]
    Wgpu,
}

/// The backend `Ppo::new` uses: a GPU when one was compiled in, flex otherwise.
#[cfg(feature = "cuda")]
pub const DEFAULT_BACKEND: BackendKind = BackendKind::Cuda;
#[cfg(all(feature = "wgpu", not(feature = "cuda")))]
pub const DEFAULT_BACKEND: BackendKind = BackendKind::Wgpu;
#[cfg(not(any(feature = "cuda", feature = "wgpu")))]
pub const DEFAULT_BACKEND: BackendKind = BackendKind::Flex;

impl BackendKind {
    /// Every backend compiled into this build.
    pub fn compiled() -> Vec<BackendKind> {
        vec![
            BackendKind::Flex,
            #[cfg(feature = "ndarray")]
            BackendKind::NdArray,
            #[cfg(feature = "cuda")]
            BackendKind::Cuda,
            #[cfg(feature = "wgpu")]
            BackendKind::Wgpu,
        ]
    }

    pub fn name(self) -> &'static str {
        match self {
            BackendKind::Flex => "flex",
            #[cfg(feature = "ndarray")]
            BackendKind::NdArray => {
                if cfg!(feature = "openblas") {
                    "ndarray+openblas"
                } else {
                    "ndarray"
                }
            }
            #[cfg(feature = "cuda")]
            BackendKind::Cuda => "cuda",
            #[cfg(feature = "wgpu")]
            BackendKind::Wgpu => "wgpu",
        }
    }

    /// The device for inference (no autodiff).
    #[allow(deprecated)] // burn-ndarray is deprecated; it is here only to be measured against flex.
    pub fn device(self) -> Device {
        match self {
            BackendKind::Flex => Device::flex(),
            #[cfg(feature = "ndarray")]
            BackendKind::NdArray => Device::ndarray(),
            #[cfg(feature = "cuda")]
            BackendKind::Cuda => Device::cuda(burn::tensor::DeviceIndex::Default),
            #[cfg(feature = "wgpu")]
            BackendKind::Wgpu => Device::wgpu(burn::tensor::DeviceKind::DiscreteGpu(0)),
        }
    }

    /// The device for training: the same backend with autodiff.
    pub fn training_device(self) -> Device {
        self.device().autodiff()
    }
}
