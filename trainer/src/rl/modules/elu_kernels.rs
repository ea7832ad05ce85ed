//! The f32 loops behind the fused ELU on flex.
//!
//! Branch-free so LLVM vectorises them; recompiled for AVX-512 or AVX2+FMA and picked at run time
//! (the crate itself is built for baseline x86-64); split over rayon's threads for large tensors.

use rayon::prelude::*;

/// Below this many elements a second thread costs more than it saves.
const PARALLEL_MIN: usize = 1 << 16;
/// Elements per rayon task: 64 KiB, a comfortable L2 working set.
const CHUNK: usize = 1 << 14;

/// `exp(x)` for `x <= 0`, flushing to 0 below -87; relative error < 5e-7.
/// Cody-Waite reduction `x = n ln2 + r`, a degree-6 Taylor polynomial on |r| <= ln2/2, and `2^n`
/// built from exponent bits. Rounding uses the 1.5 * 2^23 trick: `f32::round` is a libm call on
/// baseline x86-64 and would stop vectorisation.
#[inline(always)]
pub fn exp_neg(x: f32) -> f32 {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    const LN2_HI: f32 = 0.693_145_75;
    const LN2_LO: f32 = 1.428_606_8e-6;
    const ROUND: f32 = 12_582_912.0;
    let x = x.max(-87.0);
    let t = x * LOG2E + ROUND;
    let n = t - ROUND;
    let r = x - n * LN2_HI - n * LN2_LO;
    let mut p = 1.0 / 720.0;
    p = p * r + 1.0 / 120.0;
    p = p * r + 1.0 / 24.0;
    p = p * r + 1.0 / 6.0;
    p = p * r + 0.5;
    p = p * r + 1.0;
    p = p * r + 1.0;
    // 2^n from the integer n sitting in t's low mantissa bits (n in [-126, 0], so the biased
    // exponent is in [1, 127]); integer lanes only, unlike `n as i32`, which is a saturating
    // conversion LLVM does one lane at a time.
    let scale = f32::from_bits(t.to_bits().wrapping_sub(ROUND.to_bits()).wrapping_add(127) << 23);
    p * scale
}

#[inline(always)]
fn elu(x: f32) -> f32 {
    if x > 0.0 {
        x
    } else {
        exp_neg(x) - 1.0
    }
}

/// dELU/dx from the output: 1 where y > 0, y + 1 = exp(x) elsewhere.
#[inline(always)]
fn elu_grad(g: f32, y: f32) -> f32 {
    g * (y + 1.0).min(1.0)
}

/// Instantiates `$body` three times: baseline, AVX2+FMA, AVX-512, and picks one at run time.
macro_rules! multiversion {
    (fn $name:ident($($arg:ident: $ty:ty),*) $body:block) => {
        fn $name($($arg: $ty),*) {
            #[inline(always)]
            fn body($($arg: $ty),*) $body
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx512f,avx512vl,avx2,fma")]
                unsafe fn v4($($arg: $ty),*) { body($($arg),*) }
                #[target_feature(enable = "avx2,fma")]
                unsafe fn v3($($arg: $ty),*) { body($($arg),*) }
                if std::arch::is_x86_feature_detected!("avx512f") && std::arch::is_x86_feature_detected!("avx512vl") {
                    // SAFETY: the CPU supports the features `v4` is compiled for (checked above).
                    return unsafe { v4($($arg),*) };
                }
                if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
                    // SAFETY: as above, for `v3`'s features.
                    return unsafe { v3($($arg),*) };
                }
            }
            body($($arg),*)
        }
    };
}

multiversion!(
    fn forward_chunk(x: &mut [f32]) {
        x.iter_mut().for_each(|v| *v = elu(*v));
    }
);

multiversion!(
    fn backward_chunk(g: &mut [f32], y: &[f32]) {
        g.iter_mut().zip(y).for_each(|(g, &y)| *g = elu_grad(*g, y));
    }
);

multiversion!(
    fn backward_copy_chunk(g: &[f32], y: &[f32], dst: &mut [f32]) {
        dst.iter_mut()
            .zip(g.iter().zip(y))
            .for_each(|(d, (&g, &y))| *d = elu_grad(g, y));
    }
);

/// `x = elu(x)` on the calling thread (for callers that parallelise themselves).
pub fn forward_serial(x: &mut [f32]) {
    forward_chunk(x);
}

/// `g = g * dELU(y)`, from the forward output `y`.
pub fn backward_inplace(g: &mut [f32], y: &[f32]) {
    if g.len() < PARALLEL_MIN {
        backward_chunk(g, y);
    } else {
        g.par_chunks_mut(CHUNK)
            .zip(y.par_chunks(CHUNK))
            .for_each(|(g, y)| backward_chunk(g, y));
    }
}

/// `dst = g * dELU(y)`.
pub fn backward(g: &[f32], y: &[f32], dst: &mut [f32]) {
    if dst.len() < PARALLEL_MIN {
        backward_copy_chunk(g, y, dst);
    } else {
        dst.par_chunks_mut(CHUNK)
            .zip(g.par_chunks(CHUNK).zip(y.par_chunks(CHUNK)))
            .for_each(|(d, (g, y))| backward_copy_chunk(g, y, d));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_exp_is_accurate_on_the_negative_axis() {
        let mut worst = 0.0f32;
        for k in 0..=200_000 {
            let x = -(k as f32) * 87e-5 / 2.0; // 0 .. -87
            let (got, want) = (exp_neg(x), x.exp());
            worst = worst.max(((got - want) / want).abs());
        }
        assert!(worst < 5e-7, "worst relative error {worst}");
        assert_eq!(exp_neg(-200.0), exp_neg(-87.0), "clamped far below");
    }

    #[test]
    fn all_kernels_agree_with_the_scalar_formula_on_both_sides_of_the_pool_threshold() {
        for n in [5usize, PARALLEL_MIN + 3 * CHUNK + 7] {
            let x: Vec<f32> = (0..n).map(|i| ((i as f32) * 0.37).sin() * 6.0).collect();
            let g: Vec<f32> = (0..n).map(|i| ((i as f32) * 0.11).cos()).collect();
            let want_y: Vec<f32> = x
                .iter()
                .map(|&v| if v > 0.0 { v } else { v.exp() - 1.0 })
                .collect();
            let want_g: Vec<f32> = g
                .iter()
                .zip(&x)
                .map(|(&g, &v)| if v > 0.0 { g } else { g * v.exp() })
                .collect();
            let mut y = x.clone();
            forward_serial(&mut y);
            assert!(y
                .iter()
                .zip(&want_y)
                .all(|(a, b)| (a - b).abs() <= 1e-6 * (1.0 + b.abs())));
            let mut gi = g.clone();
            backward_inplace(&mut gi, &y);
            let mut g2 = vec![0.0; n];
            backward(&g, &y, &mut g2);
            assert_eq!(gi, g2);
            assert!(gi
                .iter()
                .zip(&want_g)
                .all(|(a, b)| (a - b).abs() <= 1e-5 * (1.0 + b.abs())));
        }
    }
}
