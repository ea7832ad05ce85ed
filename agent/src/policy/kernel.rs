//! Dense-layer kernels for batch-1 inference: a panel weight layout and three matrix-vector kernels over it, AVX-512
//! and AVX2+FMA ones chosen at run time (the AVX-512 one lives in `kernel_avx512.rs`) and a portable one that LLVM
//! vectorises for baseline x86-64 (SSE2) or any other target.
//!
//! Layout: outputs are grouped into panels of [`PANEL`] (zero-padded at the end); inside a panel, for each input `i`
//! the `PANEL` weights `W[p·PANEL + j][i]` are contiguous and 64-byte aligned. So `y_panel += W_panel[i] · x[i]` is a
//! vector FMA with a broadcast, without horizontal sums, reading one sequential stream. The AVX2 kernel sends even and
//! odd inputs to two accumulator sets (8 independent FMA chains: 2 pipes × 4 cycles latency); the portable one uses one
//! set. The summation orders differ, so the kernels agree to rounding (tested to 1e-5), not bit for bit.
//!
//! bf16 stream: when every weight of a layer is a bfloat16 number (an f32 whose low 16 bits are zero — what the
//! trainer exports with `actor_weights = "bf16"`, see `bf16.rs`), the layer also keeps its panels at 16 bits, one
//! input's 32 outputs in one cache line, and the AVX-512 and AVX2 kernels stream those: half the bytes, which is what
//! bounds batch-1 inference (739 KiB of f32 weights spill a 512 KiB L2 to L3; 370 KiB fit). Widening bf16 to f32 is
//! exact and each kernel keeps its FMA order, so each gives bit for bit what it computes from the f32 panels (tested).
//! The portable kernel reads the f32 panels: widening with SSE2 measured slower than reading twice the bytes.

use super::bf16::is_bf16;
use super::elu::elu_in_place;

/// Outputs per panel: four 8-lane vectors.
pub(crate) const PANEL: usize = 32;
const BLOCK: usize = 16;

/// One cache line of weights; `Vec<Block>` gives 64-byte aligned rows.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
struct Block([f32; BLOCK]);

/// One cache line of bf16 weights: 32 outputs of one input, u32 lane `k` holding output `k` in its high half and
/// output `k + 16` in its low half, so a shift and a mask widen the line into the two 16-lane f32 vectors.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
struct HalfBlock([u32; BLOCK]);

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
    /// The weights at 16 bits (see the module doc); empty unless every weight is a bf16 number.
    bf16: Vec<HalfBlock>,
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
        let bf16 = if weights.iter().all(|&w| is_bf16(w)) {
            as_floats(&packed)
                .chunks_exact(PANEL)
                .map(|row| {
                    HalfBlock(std::array::from_fn(|k| {
                        row[k].to_bits() | row[k + BLOCK].to_bits() >> 16
                    }))
                })
                .collect()
        } else {
            Vec::new()
        };
        PackedLayer {
            n_in,
            n_out,
            weights: packed,
            bias: packed_bias,
            bf16,
        }
    }

    /// Whether the layer keeps its weights at 16 bits too (every weight is a bf16 number).
    pub(crate) fn has_bf16(&self) -> bool {
        !self.bf16.is_empty()
    }

    #[cfg(target_arch = "x86_64")]
    /// The bf16 panels (`padded_width(n_out) · n_in / 2` u32s, one cache line per input of a panel), 64-byte aligned;
    /// empty unless [`PackedLayer::has_bf16`].
    pub(super) fn packed_bf16(&self) -> &[u32] {
        // SAFETY: HalfBlock is repr(C) around [u32; BLOCK] with no padding, so the blocks are contiguous u32s.
        unsafe {
            std::slice::from_raw_parts(self.bf16.as_ptr().cast::<u32>(), self.bf16.len() * BLOCK)
        }
    }

    #[cfg(test)]
    /// The same layer without its bf16 panels, so tests can run the f32 stream on bf16 weights.
    pub(crate) fn without_bf16(&self) -> PackedLayer {
        PackedLayer {
            bf16: Vec::new(),
            ..self.clone()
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
    if layer.has_bf16() {
        forward_avx2_panels::<true>(layer, x, y, elu)
    } else {
        forward_avx2_panels::<false>(layer, x, y, elu)
    }
}

/// Row `i` of a panel (f32 panels from `w`, or bf16 panels from `h` when `HALF`) as four 8-lane vectors, outputs
/// 0-7, 8-15, 16-23, 24-31. A bf16 line's first 32 bytes hold outputs 0-7 (high halves) and 16-23 (low halves), its
/// second 32 bytes outputs 8-15 and 24-31.
///
/// # Safety
/// AVX2; the row lies inside the stream `HALF` selects, 32-byte aligned.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn avx2_row<const HALF: bool>(
    w: *const f32,
    h: *const u32,
    i: usize,
    mask: std::arch::x86_64::__m256i,
) -> [std::arch::x86_64::__m256; 4] {
    use std::arch::x86_64::*;
    if HALF {
        let r = h.add(i * PANEL / 2).cast::<__m256i>();
        let (v0, v1) = (_mm256_load_si256(r), _mm256_load_si256(r.add(1)));
        [
            _mm256_castsi256_ps(_mm256_and_si256(v0, mask)),
            _mm256_castsi256_ps(_mm256_and_si256(v1, mask)),
            _mm256_castsi256_ps(_mm256_slli_epi32::<16>(v0)),
            _mm256_castsi256_ps(_mm256_slli_epi32::<16>(v1)),
        ]
    } else {
        let r = w.add(i * PANEL);
        [
            _mm256_load_ps(r),
            _mm256_load_ps(r.add(8)),
            _mm256_load_ps(r.add(16)),
            _mm256_load_ps(r.add(24)),
        ]
    }
}

/// The AVX2 kernel over one weight stream; `HALF` picks the bf16 panels. Same FMA order for both, so the same bits.
///
/// # Safety
/// As [`forward_avx2`]; with `HALF` the layer must have its bf16 panels.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn forward_avx2_panels<const HALF: bool>(
    layer: &PackedLayer,
    x: &[f32],
    y: &mut [f32],
    elu: bool,
) {
    use std::arch::x86_64::*;
    let n_in = layer.n_in;
    let n_panels = y.len() / PANEL;
    let xp = x.as_ptr();
    let half = layer.packed_bf16().as_ptr();
    // Opaque to LLVM, which would otherwise turn the `and` into a 16-bit blend with zero (`vpblendw`); on Zen 2 the
    // `vandps` it emits instead measured 7.97 against 8.27 µs for the 512-256-128 network.
    let mask = _mm256_set1_epi32(std::hint::black_box(0xFFFF_0000_u32) as i32);
    for p in 0..n_panels {
        // SAFETY (whole block): panel p spans n_in·PANEL floats from p·n_in·PANEL, inside `weights` because
        // weights hold padded·n_in floats, or n_in·PANEL/2 u32s from p·n_in·PANEL/2 in the bf16 panels (present when
        // HALF); rows start at multiples of 64 bytes from 64-byte aligned bases, so every aligned load is aligned;
        // bias holds `padded` floats; x has n_in and y has n_panels·PANEL floats.
        let w = as_floats(&layer.weights).as_ptr().add(p * n_in * PANEL);
        let h = half.wrapping_add(p * n_in * PANEL / 2);
        let b = as_floats(&layer.bias).as_ptr().add(p * PANEL);
        let mut even = [
            _mm256_load_ps(b),
            _mm256_load_ps(b.add(8)),
            _mm256_load_ps(b.add(16)),
            _mm256_load_ps(b.add(24)),
        ];
        let mut odd = [_mm256_setzero_ps(); 4];
        // Pointers bumped per row rather than indexed: with bf16 weights the loop is bound by instructions per cycle,
        // not by L2, and the index arithmetic was 4 of its ~30 instructions per two rows (7.64 -> 7.46 µs).
        let (mut wr, mut hr, mut xr) = (w, h, xp);
        let x_end = xp.add(n_in);
        while xr.add(1) < x_end {
            let x0 = _mm256_broadcast_ss(&*xr);
            let x1 = _mm256_broadcast_ss(&*xr.add(1));
            let r0 = avx2_row::<HALF>(wr, hr, 0, mask);
            let r1 = avx2_row::<HALF>(wr, hr, 1, mask);
            for k in 0..4 {
                even[k] = _mm256_fmadd_ps(r0[k], x0, even[k]);
            }
            for k in 0..4 {
                odd[k] = _mm256_fmadd_ps(r1[k], x1, odd[k]);
            }
            xr = xr.add(2);
            if HALF {
                hr = hr.add(PANEL);
            } else {
                wr = wr.add(2 * PANEL);
            }
        }
        if xr < x_end {
            let x0 = _mm256_broadcast_ss(&*xr);
            let r0 = avx2_row::<HALF>(wr, hr, 0, mask);
            for k in 0..4 {
                even[k] = _mm256_fmadd_ps(r0[k], x0, even[k]);
            }
        }
        let out = y.as_mut_ptr().add(p * PANEL);
        for k in 0..4 {
            _mm256_storeu_ps(out.add(8 * k), _mm256_add_ps(even[k], odd[k]));
        }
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
        for ((n_in, n_out), bf16) in [(1, 1), (2, 5), (3, 16), (45, 64), (7, 33), (128, 12)]
            .into_iter()
            .flat_map(|shape| [(shape, false), (shape, true)])
        {
            let (w, b, packed) = if bf16 {
                bf16_layer(n_in, n_out)
            } else {
                layer(n_in, n_out)
            };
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

    /// `layer`'s weights rounded to bf16 (round to nearest even), so the layer keeps its 16-bit panels.
    fn bf16_layer(n_in: usize, n_out: usize) -> (Vec<f32>, Vec<f32>, PackedLayer) {
        let (w, b, _) = layer(n_in, n_out);
        let w: Vec<f32> = w
            .iter()
            .map(|&v| super::super::bf16::round_bf16(v))
            .collect();
        let packed = PackedLayer::pack(n_in, n_out, &w, &b);
        (w, b, packed)
    }

    #[test]
    fn only_bf16_weights_get_the_16_bit_panels_and_they_keep_every_weight() {
        let (_, _, plain) = layer(45, 64);
        assert!(!plain.has_bf16(), "f32 weights are not all bf16 numbers");
        for (n_in, n_out) in [(1, 1), (45, 512), (7, 33), (128, 12)] {
            let (w, _, packed) = bf16_layer(n_in, n_out);
            assert!(packed.has_bf16());
            #[cfg(target_arch = "x86_64")]
            {
                let half = packed.packed_bf16();
                assert_eq!(half.len(), padded_width(n_out) * n_in / 2);
                for o in 0..n_out {
                    for i in 0..n_in {
                        let lane = ((o / PANEL) * n_in + i) * BLOCK + o % BLOCK;
                        let bits = if o % PANEL < BLOCK {
                            half[lane] & 0xFFFF_0000
                        } else {
                            half[lane] << 16
                        };
                        assert_eq!(
                            f32::from_bits(bits),
                            w[o * n_in + i],
                            "{n_in}x{n_out} o={o} i={i}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn the_bf16_stream_gives_the_f32_streams_bits() {
        for (n_in, n_out) in [(1, 1), (2, 5), (3, 16), (45, 512), (7, 33), (128, 12)] {
            let (_, _, packed) = bf16_layer(n_in, n_out);
            let f32_only = packed.without_bf16();
            let x: Vec<f32> = (0..n_in).map(|i| (i as f32 * 0.37).sin()).collect();
            for kernel in Kernel::ALL.into_iter().filter(|k| k.is_available()) {
                for elu in [false, true] {
                    let mut half_y = vec![f32::NAN; padded_width(n_out)];
                    let mut full_y = vec![f32::NAN; padded_width(n_out)];
                    packed.forward(kernel, &x, &mut half_y, elu);
                    f32_only.forward(kernel, &x, &mut full_y, elu);
                    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                    assert_eq!(
                        bits(&half_y),
                        bits(&full_y),
                        "{kernel:?} {n_in}x{n_out} elu={elu}"
                    );
                }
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
