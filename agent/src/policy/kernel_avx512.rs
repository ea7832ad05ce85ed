//! The AVX-512F matrix-vector kernel over the panel layout of `kernel.rs`, with bias and ELU fused into the panel's
//! registers.
//!
//! Why it looks like this (measured on the AMD EPYC (Zen 4) this project runs on, 45-512-256-128-12, batch 1):
//! - The bound is the weight stream, not arithmetic: the 739 KiB of f32 weights live in L2 (1 MiB per core), and L2
//!   delivers about 32 bytes per cycle (the inference bench's "L2 read" floor, ~105-117 GB/s), half a 512-bit load per
//!   cycle, while the FMA units take one 512-bit FMA per cycle. So the kernel reads the weights once, in order, with
//!   64-byte aligned loads: one 32-output panel row is exactly two cache lines, two `zmm` loads.
//! - Four input rows per step, each into its own pair of accumulators: 8 independent FMA chains, which covers FMA
//!   latency (4 cycles) even on cores with two 512-bit FMA pipes or when a small network sits in L1. On Zen 4, one,
//!   two, four and eight rows per step measured the same (all wait on L2), so the choice costs nothing here.
//! - Bias is the first accumulator's start value and ELU runs on the two finished panel registers before the
//!   store, so there is no second pass over the output row. That measured 0.4-0.5 us (~6 %) faster than the separate
//!   `elu_in_place` pass the other kernels use.
//! - No software prefetch: the stream is sequential within and across panels, the hardware prefetchers keep up,
//!   and prefetching 2-16 KiB ahead measured equal or slower (extra load-port traffic).
//! - bf16 panels halve that stream: one cache line is one input's 32 outputs, widened by an `and` and a shift
//!   (integer ops on pipes the FMAs do not use). Both streams share the FMA order, so they give the same bits.
//! - The panel stays 32 wide (shared with the AVX2 and portable kernels, so one packing serves all three): a 16-wide
//!   panel would halve the padding of the 12-output layer (~4 KiB less) but double the panel count and x re-reads.
//!
//! ELU is the same Cephes polynomial as `elu.rs`, operation for operation without FMA contraction, so it gives the
//! scalar function's results bit for bit (tested); only the matrix-vector summation order differs from the other
//! kernels, which agree to rounding.

use std::arch::x86_64::*;

use super::kernel::{padded_width, PackedLayer, PANEL};

/// Input rows per loop step; each row has its own two accumulators.
const ROWS: usize = 4;

/// `y = W x + b`, then ELU if `elu`; padding lanes come out as zero (their weights and bias are zero, ELU(0) = 0).
/// Streams the bf16 panels when the layer has them (the same numbers, half the bytes), else the f32 ones.
///
/// # Safety
/// The CPU must support AVX-512F; `x.len() == layer.n_in()`, `y.len() == padded_width(layer.n_out())`.
#[target_feature(enable = "avx512f")]
pub(super) unsafe fn forward_avx512(layer: &PackedLayer, x: &[f32], y: &mut [f32], elu: bool) {
    debug_assert_eq!(x.len(), layer.n_in());
    debug_assert_eq!(y.len(), padded_width(layer.n_out()));
    // SAFETY: forwarded from the caller's contract.
    unsafe {
        if layer.has_bf16() {
            forward_panels::<true>(layer, x, y, elu)
        } else {
            forward_panels::<false>(layer, x, y, elu)
        }
    }
}

/// Row `i` of the panel starting at `w` (f32 panels) or `h` (bf16 panels) as the two 16-lane halves of its 32
/// outputs. Widening bf16 is exact: the high half of a lane is output `k` with zero low bits, the low half shifted up
/// is output `k + 16`.
///
/// # Safety
/// AVX-512F; the row lies inside the stream `HALF` selects, 64-byte aligned.
#[target_feature(enable = "avx512f")]
unsafe fn row<const HALF: bool>(w: *const f32, h: *const u32, i: usize) -> (__m512, __m512) {
    // SAFETY: forwarded from the caller's contract.
    unsafe {
        if HALF {
            let v = _mm512_load_si512(h.add(i * PANEL / 2).cast());
            let lo = _mm512_and_si512(v, _mm512_set1_epi32(0xFFFF_0000_u32 as i32));
            let hi = _mm512_slli_epi32::<16>(v);
            (_mm512_castsi512_ps(lo), _mm512_castsi512_ps(hi))
        } else {
            let r = w.add(i * PANEL);
            (_mm512_load_ps(r), _mm512_load_ps(r.add(16)))
        }
    }
}

/// The kernel over one weight stream; `HALF` picks the bf16 panels. The FMA order is the same for both, so the two
/// give the same bits on the same (bf16) weights.
///
/// # Safety
/// As [`forward_avx512`]; with `HALF` the layer must have its bf16 panels.
#[target_feature(enable = "avx512f")]
unsafe fn forward_panels<const HALF: bool>(
    layer: &PackedLayer,
    x: &[f32],
    y: &mut [f32],
    elu: bool,
) {
    let n_in = layer.n_in();
    let weights = layer.packed_weights().as_ptr();
    let half = layer.packed_bf16().as_ptr();
    let bias = layer.packed_bias().as_ptr();
    let xp = x.as_ptr();
    for p in 0..y.len() / PANEL {
        // SAFETY (whole block): panel p spans n_in·PANEL floats from p·n_in·PANEL in the packed weights (padded·n_in
        // floats), or n_in·PANEL/2 u32s from p·n_in·PANEL/2 in the bf16 panels (padded·n_in/2 u32s, present when
        // HALF); rows start at multiples of 64 bytes from 64-byte aligned bases, so every aligned load is aligned;
        // bias holds `padded` aligned floats; x has n_in and y has padded floats.
        unsafe {
            let w = weights.add(p * n_in * PANEL);
            let h = half.wrapping_add(p * n_in * PANEL / 2);
            let mut lo = [_mm512_setzero_ps(); ROWS];
            let mut hi = [_mm512_setzero_ps(); ROWS];
            lo[0] = _mm512_load_ps(bias.add(p * PANEL));
            hi[0] = _mm512_load_ps(bias.add(p * PANEL + 16));
            let mut i = 0;
            while i + ROWS <= n_in {
                for u in 0..ROWS {
                    let xi = _mm512_set1_ps(*xp.add(i + u));
                    let (wl, wh) = row::<HALF>(w, h, i + u);
                    lo[u] = _mm512_fmadd_ps(wl, xi, lo[u]);
                    hi[u] = _mm512_fmadd_ps(wh, xi, hi[u]);
                }
                i += ROWS;
            }
            for (u, i) in (i..n_in).enumerate() {
                let xi = _mm512_set1_ps(*xp.add(i));
                let (wl, wh) = row::<HALF>(w, h, i);
                lo[u] = _mm512_fmadd_ps(wl, xi, lo[u]);
                hi[u] = _mm512_fmadd_ps(wh, xi, hi[u]);
            }
            let mut sum_lo = lo[1..].iter().fold(lo[0], |s, &v| _mm512_add_ps(s, v));
            let mut sum_hi = hi[1..].iter().fold(hi[0], |s, &v| _mm512_add_ps(s, v));
            if elu {
                sum_lo = elu_avx512(sum_lo);
                sum_hi = elu_avx512(sum_hi);
            }
            let out = y.as_mut_ptr().add(p * PANEL);
            _mm512_storeu_ps(out, sum_lo);
            _mm512_storeu_ps(out.add(16), sum_hi);
        }
    }
}

/// ELU (α = 1) on 16 lanes: `elu.rs`'s `elu` with the same constants and operation order. NaN stays NaN.
#[target_feature(enable = "avx512f")]
fn elu_avx512(v: __m512) -> __m512 {
    const ROUND: f32 = 12_582_912.0; // 1.5 * 2^23
    let splat = _mm512_set1_ps;
    // max then min: clamp to [-87, 0]; a NaN lane becomes -87 here and is restored by the final blend.
    let x = _mm512_min_ps(_mm512_max_ps(v, splat(-87.0)), _mm512_setzero_ps());
    let t = _mm512_add_ps(
        _mm512_mul_ps(x, splat(std::f32::consts::LOG2_E)),
        splat(ROUND),
    );
    let n_bits = _mm512_sub_epi32(_mm512_castps_si512(t), _mm512_castps_si512(splat(ROUND)));
    let n = _mm512_sub_ps(t, splat(ROUND));
    let r = _mm512_sub_ps(
        _mm512_sub_ps(x, _mm512_mul_ps(n, splat(0.693_359_4))),
        _mm512_mul_ps(n, splat(-2.121_944_4e-4)),
    );
    let mut p = splat(1.987_569_1e-4);
    for c in [
        1.398_199_9e-3,
        8.333_452e-3,
        4.166_579_6e-2,
        1.666_666_5e-1,
        0.5,
    ] {
        p = _mm512_add_ps(_mm512_mul_ps(p, r), splat(c));
    }
    let e = _mm512_add_ps(
        _mm512_add_ps(_mm512_mul_ps(_mm512_mul_ps(p, r), r), r),
        splat(1.0),
    );
    let scale = _mm512_castsi512_ps(_mm512_slli_epi32::<23>(_mm512_add_epi32(
        n_bits,
        _mm512_set1_epi32(127),
    )));
    let negative = _mm512_sub_ps(_mm512_mul_ps(e, scale), splat(1.0));
    // Ordered compare: false for NaN, so NaN and positive lanes keep their input.
    let take_negative = _mm512_cmp_ps_mask::<_CMP_LE_OQ>(v, _mm512_setzero_ps());
    _mm512_mask_blend_ps(take_negative, v, negative)
}

#[cfg(test)]
mod tests {
    use super::super::elu::elu;
    use super::*;

    #[test]
    fn vector_elu_equals_the_scalar_one_bit_for_bit() {
        if !is_x86_feature_detected!("avx512f") {
            eprintln!("CPU lacks AVX-512F: nothing to test");
            return;
        }
        let mut inputs: Vec<f32> = (0..16_000).map(|k| -100.0 + k as f32 * 0.0075).collect();
        inputs.extend([
            0.0,
            -0.0,
            -87.0,
            -87.5,
            f32::MIN_POSITIVE,
            -f32::MIN_POSITIVE,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::MAX,
            f32::MIN,
            f32::NAN,
        ]);
        inputs.resize(inputs.len().div_ceil(16) * 16, 0.5);
        for chunk in inputs.chunks_exact(16) {
            let mut got = [0.0_f32; 16];
            // SAFETY: AVX-512F checked above; chunk and got hold 16 floats.
            unsafe {
                _mm512_storeu_ps(
                    got.as_mut_ptr(),
                    elu_avx512(_mm512_loadu_ps(chunk.as_ptr())),
                )
            };
            for (&x, &g) in chunk.iter().zip(&got) {
                let want = elu(x);
                assert!(
                    g.to_bits() == want.to_bits() || (g.is_nan() && want.is_nan()),
                    "elu({x}): vector {g}, scalar {want}"
                );
            }
        }
    }
}
