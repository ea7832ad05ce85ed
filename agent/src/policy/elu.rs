//! ELU written branch-free with a polynomial `exp`, so that LLVM vectorises it (libm's `expf` would be a call per
//! element: ~900 calls per 512-256-128 inference, more than the whole matrix work).

/// `exp(x)` for `x <= 0` (inputs below -87 are clamped: the result is then ~1e-38, which ELU turns into -1).
/// Cephes `expf` polynomial after reduction by ln 2; relative error about 2 ulp. Rounding uses the 1.5·2²³ trick and
/// 2ⁿ is built from bits, because `floor` and saturating casts do not vectorise on baseline SSE2.
#[inline(always)]
fn exp_nonpositive(x: f32) -> f32 {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    const ROUND: f32 = 12_582_912.0; // 1.5 * 2^23
    const LN2_HI: f32 = 0.693_359_4;
    const LN2_LO: f32 = -2.121_944_4e-4;
    let x = x.clamp(-87.0, 0.0);
    let t = x * LOG2E + ROUND;
    let n_bits = t.to_bits().wrapping_sub(ROUND.to_bits()); // n as two's complement, n in [-126, 0]
    let n = t - ROUND;
    let r = x - n * LN2_HI - n * LN2_LO;
    let mut p = 1.987_569_1e-4_f32;
    p = p * r + 1.398_199_9e-3;
    p = p * r + 8.333_452e-3;
    p = p * r + 4.166_579_6e-2;
    p = p * r + 1.666_666_5e-1;
    p = p * r + 0.5;
    let e = p * r * r + r + 1.0;
    let scale = f32::from_bits(n_bits.wrapping_add(127).wrapping_shl(23));
    e * scale
}

/// ELU with α = 1: `x` for `x > 0`, `exp(x) - 1` otherwise. NaN stays NaN.
#[inline(always)]
pub(crate) fn elu(x: f32) -> f32 {
    let neg = exp_nonpositive(x.min(0.0)) - 1.0;
    if x > 0.0 || x.is_nan() {
        x
    } else {
        neg
    }
}

/// ELU over a slice; `inline(always)` so each SIMD kernel gets its own vectorisation of it.
#[inline(always)]
pub(crate) fn elu_in_place(values: &mut [f32]) {
    for v in values {
        *v = elu(*v);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn elu_matches_f64_definition() {
        let mut x = -100.0_f32;
        while x < 20.0 {
            let reference = if x > 0.0 {
                x as f64
            } else {
                (x as f64).exp_m1()
            };
            let got = elu(x) as f64;
            assert!(
                (got - reference).abs() <= 2e-7 * reference.abs().max(1.0),
                "elu({x}) = {got}, want {reference}"
            );
            x += 0.013;
        }
        assert_eq!(elu(0.0), 0.0);
        assert_eq!(elu(-200.0), -1.0);
        assert_eq!(elu(f32::INFINITY), f32::INFINITY);
        assert_eq!(elu(f32::NEG_INFINITY), -1.0);
        assert!(elu(f32::NAN).is_nan());
    }

    #[test]
    fn exp_is_accurate_in_relative_terms() {
        let mut x = -87.0_f32;
        while x <= 0.0 {
            let reference = (x as f64).exp();
            let got = exp_nonpositive(x) as f64;
            assert!(
                (got - reference).abs() <= 3e-7 * reference,
                "exp({x}) = {got}, want {reference}"
            );
            x += 0.0071;
        }
    }
}
