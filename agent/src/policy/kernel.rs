//! Dense-layer kernels for batch-1 inference: a panel weight layout and three matrix-vector kernels over it, AVX-512
//! and AVX2+FMA ones chosen at run time (the AVX-512 one lives in `kernel_avx512.rs`) and a portable one that LLVM
//! vectorises for baseline x86-64 (SSE2) or any other target.
//!
//! Layout: outputs are grouped into panels of [`PANEL`] (zero-padded at the end); inside a panel, for each input `i`
//! the `PANEL` weights `W[p·PANEL + j][i]` are contiguous and 64-byte aligned. So `y_panel += W_panel[i] · x[i]` is a
//! vector FMA with a broadcast, without horizontal sums, reading one sequential stream. The AVX2 kernel sends even and
//! odd inputs to two accumulator sets (8 independent FMA chains: 2 pipes × 4 cycles latency); the portable one uses one
//! set. The summation orders differ, so the kernels agree to rounding (tested to 1e-5), not bit for bit.

use super::elu::elu_in_place;

/// Outputs per panel: four 8-lane vectors.
pub(crate) const PANEL: usize = 32;
const BLOCK: usize = 16;

/// One cache line of weights; `Vec<Block>` gives 64-byte aligned rows.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
struct Block([f32; BLOCK]);

/// Which matrix-vector implementation inference uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kernel {
    /// Plain Rust that LLVM auto-vectorises for the build's baseline target features.
    Portable,
    /// `std::arch` AVX2 + FMA, used only where the CPU reports both at run time.
    Avx2Fma,
    /// `std::arch` AVX-512F (which includes FMA on 512-bit vectors), used only where the CPU reports it at run time.
    Avx512,
}

impl Kernel {
    /// Every kernel, fastest first; [`Kernel::is_available`] says which this CPU runs.
    pub const ALL: [Kernel; 3] = [Kernel::Avx512, Kernel::Avx2Fma, Kernel::Portable];

    /// The fastest kernel this CPU supports.
    pub fn detect() -> Kernel {
        Kernel::ALL
            .into_iter()
            .find(|k| k.is_available())
            .unwrap_or(Kernel::Portable)
    }

    /// Whether this CPU can run the kernel.
    pub fn is_available(self) -> bool {
        match self {
            Kernel::Portable => true,
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx2Fma => is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma"),
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx512 => is_x86_feature_detected!("avx512f"),
            #[cfg(not(target_arch = "x86_64"))]
            Kernel::Avx2Fma | Kernel::Avx512 => false,
        }
    }
}

/// A dense layer `y = W x + b` in panel layout. Shape is checked by the caller (`Mlp::new`).
#[derive(Clone, Debug)]
pub(crate) struct PackedLayer {
    n_in: usize,
    n_out: usize,
    weights: Vec<Block>,
    bias: Vec<Block>,
}

fn as_floats(blocks: &[Block]) -> &[f32] {
    // SAFETY: Block is repr(C) around [f32; BLOCK] with no padding (64 bytes), so the blocks are contiguous f32s.
    unsafe { std::slice::from_raw_parts(blocks.as_ptr().cast::<f32>(), blocks.len() * BLOCK) }
}

fn as_floats_mut(blocks: &mut [Block]) -> &mut [f32] {
    // SAFETY: as in `as_floats`; the exclusive borrow is carried over.
    unsafe {
        std::slice::from_raw_parts_mut(blocks.as_mut_ptr().cast::<f32>(), blocks.len() * BLOCK)
    }
}

impl PackedLayer {
    /// Packs `weights` given as `[n_out][n_in]` row-major and `bias` of `n_out`.
    pub(crate) fn pack(n_in: usize, n_out: usize, weights: &[f32], bias: &[f32]) -> PackedLayer {
        debug_assert_eq!(weights.len(), n_in * n_out);
        debug_assert_eq!(bias.len(), n_out);
        let padded = padded_width(n_out);
        let mut packed = vec![Block([0.0; BLOCK]); padded * n_in / BLOCK];
        let mut packed_bias = vec![Block([0.0; BLOCK]); padded / BLOCK];
        let w = as_floats_mut(&mut packed);
        for (o, row) in weights.chunks_exact(n_in).enumerate() {
            let (panel, lane) = (o / PANEL, o % PANEL);
            for (i, &value) in row.iter().enumerate() {
                w[(panel * n_in + i) * PANEL + lane] = value;
            }
        }
        as_floats_mut(&mut packed_bias)[..n_out].copy_from_slice(bias);
        PackedLayer {
            n_in,
            n_out,
            weights: packed,
            bias: packed_bias,
        }
    }

    pub(crate) fn n_in(&self) -> usize {
        self.n_in
    }

    pub(crate) fn n_out(&self) -> usize {
        self.n_out
    }

    /// `W[o][i]` in the file's row-major sense.
    pub(crate) fn weight(&self, o: usize, i: usize) -> f32 {
        as_floats(&self.weights)[((o / PANEL) * self.n_in + i) * PANEL + o % PANEL]
    }

    pub(crate) fn bias(&self) -> &[f32] {
        &as_floats(&self.bias)[..self.n_out]
    }

    #[cfg(target_arch = "x86_64")]
    /// All packed weights (`padded_width(n_out) · n_in` floats, panel after panel), 64-byte aligned.
    pub(super) fn packed_weights(&self) -> &[f32] {
        as_floats(&self.weights)
    }

    #[cfg(target_arch = "x86_64")]
    /// Bias zero-padded to `padded_width(n_out)` floats, 64-byte aligned.
    pub(super) fn packed_bias(&self) -> &[f32] {
        as_floats(&self.bias)
    }

    /// `y[..padded_width(n_out)] = W x + b`, then ELU if `elu`; padding lanes come out as zero.
    /// Panics if `x` is shorter than `n_in` or `y` shorter than the padded width (scratch sized by the controller).
    pub(crate) fn forward(&self, kernel: Kernel, x: &[f32], y: &mut [f32], elu: bool) {
        let padded = padded_width(self.n_out);
        assert!(
            x.len() >= self.n_in && y.len() >= padded,
            "scratch too small for layer"
        );
        let (x, y) = (&x[..self.n_in], &mut y[..padded]);
        match kernel {
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx512 if Kernel::Avx512.is_available() => {
                // SAFETY: the CPU supports AVX-512F (checked just above); lengths were checked above.
                unsafe { super::kernel_avx512::forward_avx512(self, x, y, elu) }
            }
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx2Fma if Kernel::Avx2Fma.is_available() => {
                // SAFETY: the CPU supports AVX2 and FMA (checked just above); lengths were checked above.
                unsafe { forward_avx2(self, x, y, elu) }
            }
            _ => forward_portable(self, x, y, elu),
        }
    }
}

/// Output width rounded up to whole panels.
pub(crate) fn padded_width(n_out: usize) -> usize {
    n_out.div_ceil(PANEL) * PANEL
}

/// One accumulator set (8 SSE registers): without FMA the chains are add-latency bound (3 cycles, 2 pipes), which 8
/// chains cover; two sets would not fit the 16 registers and LLVM would keep them on the stack.
fn forward_portable(layer: &PackedLayer, x: &[f32], y: &mut [f32], elu: bool) {
    let n_in = layer.n_in;
    let weights = as_floats(&layer.weights);
    let bias = as_floats(&layer.bias);
    for ((panel, out), b) in weights
        .chunks_exact(n_in * PANEL)
        .zip(y.chunks_exact_mut(PANEL))
        .zip(bias.chunks_exact(PANEL))
    {
        let mut acc = [0.0_f32; PANEL];
        acc.copy_from_slice(b);
        for (row, &xi) in panel.chunks_exact(PANEL).zip(x) {
            for (a, w) in acc.iter_mut().zip(row) {
                *a += w * xi;
            }
        }
        out.copy_from_slice(&acc);
    }
    if elu {
        elu_in_place(y);
    }
}

/// # Safety
/// The CPU must support AVX2 and FMA; `x.len() == layer.n_in`, `y.len() == padded_width(layer.n_out)`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn forward_avx2(layer: &PackedLayer, x: &[f32], y: &mut [f32], elu: bool) {
    use std::arch::x86_64::*;
    let n_in = layer.n_in;
    let n_panels = y.len() / PANEL;
    let xp = x.as_ptr();
    for p in 0..n_panels {
        // SAFETY (whole block): panel p spans n_in·PANEL floats from p·n_in·PANEL, inside `weights` because
        // weights hold padded·n_in floats; rows start at multiples of PANEL floats from a 64-byte aligned base, so
        // every aligned load is aligned; bias holds `padded` floats; x has n_in and y has n_panels·PANEL floats.
        let w = as_floats(&layer.weights).as_ptr().add(p * n_in * PANEL);
        let b = as_floats(&layer.bias).as_ptr().add(p * PANEL);
        let mut e0 = _mm256_load_ps(b);
        let mut e1 = _mm256_load_ps(b.add(8));
        let mut e2 = _mm256_load_ps(b.add(16));
        let mut e3 = _mm256_load_ps(b.add(24));
        let mut o0 = _mm256_setzero_ps();
        let mut o1 = _mm256_setzero_ps();
        let mut o2 = _mm256_setzero_ps();
        let mut o3 = _mm256_setzero_ps();
        let mut i = 0;
        while i + 1 < n_in {
            let r = w.add(i * PANEL);
            let x0 = _mm256_broadcast_ss(&*xp.add(i));
            let x1 = _mm256_broadcast_ss(&*xp.add(i + 1));
            e0 = _mm256_fmadd_ps(_mm256_load_ps(r), x0, e0);
            e1 = _mm256_fmadd_ps(_mm256_load_ps(r.add(8)), x0, e1);
            e2 = _mm256_fmadd_ps(_mm256_load_ps(r.add(16)), x0, e2);
            e3 = _mm256_fmadd_ps(_mm256_load_ps(r.add(24)), x0, e3);
            o0 = _mm256_fmadd_ps(_mm256_load_ps(r.add(32)), x1, o0);
            o1 = _mm256_fmadd_ps(_mm256_load_ps(r.add(40)), x1, o1);
            o2 = _mm256_fmadd_ps(_mm256_load_ps(r.add(48)), x1, o2);
            o3 = _mm256_fmadd_ps(_mm256_load_ps(r.add(56)), x1, o3);
            i += 2;
        }
        if i < n_in {
            let r = w.add(i * PANEL);
            let x0 = _mm256_broadcast_ss(&*xp.add(i));
            e0 = _mm256_fmadd_ps(_mm256_load_ps(r), x0, e0);
            e1 = _mm256_fmadd_ps(_mm256_load_ps(r.add(8)), x0, e1);
            e2 = _mm256_fmadd_ps(_mm256_load_ps(r.add(16)), x0, e2);
            e3 = _mm256_fmadd_ps(_mm256_load_ps(r.add(24)), x0, e3);
        }
        let out = y.as_mut_ptr().add(p * PANEL);
        _mm256_storeu_ps(out, _mm256_add_ps(e0, o0));
        _mm256_storeu_ps(out.add(8), _mm256_add_ps(e1, o1));
        _mm256_storeu_ps(out.add(16), _mm256_add_ps(e2, o2));
        _mm256_storeu_ps(out.add(24), _mm256_add_ps(e3, o3));
    }
    if elu {
        elu_in_place(y);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn layer(n_in: usize, n_out: usize) -> (Vec<f32>, Vec<f32>, PackedLayer) {
        let w: Vec<f32> = (0..n_in * n_out)
            .map(|k| ((k * 7919 % 1000) as f32 - 500.0) / 700.0)
            .collect();
        let b: Vec<f32> = (0..n_out).map(|k| (k as f32 - 3.0) / 10.0).collect();
        let packed = PackedLayer::pack(n_in, n_out, &w, &b);
        (w, b, packed)
    }

    #[test]
    fn pack_keeps_every_weight_and_bias() {
        for (n_in, n_out) in [(1, 1), (45, 512), (7, 33), (128, 12)] {
            let (w, b, packed) = layer(n_in, n_out);
            for o in 0..n_out {
                for i in 0..n_in {
                    assert_eq!(packed.weight(o, i), w[o * n_in + i]);
                }
            }
            assert_eq!(packed.bias(), &b[..]);
        }
    }

    #[test]
    fn every_kernel_computes_the_affine_map_and_zeroes_the_padding() {
        // n_in 128, 1, 2, 3 leave remainders 0-3 of the AVX-512 kernel's 4-row step; n_out 1, 5, 12, 33 pad.
        for (n_in, n_out) in [(1, 1), (2, 5), (3, 16), (45, 64), (7, 33), (128, 12)] {
            let (w, b, packed) = layer(n_in, n_out);
            let x: Vec<f32> = (0..n_in).map(|i| (i as f32 * 0.37).sin()).collect();
            for kernel in Kernel::ALL.into_iter().filter(|k| k.is_available()) {
                let mut y = vec![f32::NAN; padded_width(n_out)];
                packed.forward(kernel, &x, &mut y, false);
                for o in 0..n_out {
                    let want: f64 = b[o] as f64
                        + (0..n_in)
                            .map(|i| w[o * n_in + i] as f64 * x[i] as f64)
                            .sum::<f64>();
                    assert!(
                        (y[o] as f64 - want).abs() < 1e-5,
                        "{kernel:?} {n_in}x{n_out} o={o}: {} vs {want}",
                        y[o]
                    );
                }
                assert!(
                    y[n_out..].iter().all(|&v| v == 0.0),
                    "{kernel:?}: padding not zero"
                );
            }
        }
    }

    #[test]
    fn detect_picks_the_first_available_of_all() {
        let first = Kernel::ALL.into_iter().find(|k| k.is_available());
        assert_eq!(Some(Kernel::detect()), first);
        assert!(Kernel::Portable.is_available());
        #[cfg(target_arch = "x86_64")]
        if is_x86_feature_detected!("avx512f") {
            assert_eq!(Kernel::detect(), Kernel::Avx512);
        }
    }
}
