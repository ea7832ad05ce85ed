//! The networks: actor and critic MLPs, their action distributions (Gaussian, categorical), the observation
//! normaliser, bf16 weights, and the fused linear + ELU layer with the CPU kernels behind it.

pub mod actor_critic;
pub mod bf16;
pub mod categorical;
pub mod distribution;
mod elu_kernels;
mod flex_gemm;
pub mod fused_linear;
pub mod gaussian;
pub mod normalizer;
