//! bfloat16 weights: f32 numbers whose low 16 bits are zero (8 significant bits, f32's range). A policy whose weights
//! are all such numbers is streamed at 16 bits by the AVX-512 and AVX2 kernels — half the bytes, which bounds
//! batch-1 inference with f32 weights — with no change to the function the network computes. The trainer rounds an actor's
//! weights with [`round_bf16`] in every forward pass when asked (`actor_weights = "bf16"`), so the network it trains,
//! evaluates and exports is the one the robot runs.

/// Whether `w` is a bf16 number, so keeping its high 16 bits loses nothing.
pub fn is_bf16(w: f32) -> bool {
    w.to_bits() & 0xFFFF == 0
}

/// `w` rounded to the nearest bf16 number, ties to even; NaN stays NaN, infinities stay, and values beyond the
/// largest bf16 number become infinite.
pub fn round_bf16(w: f32) -> f32 {
    if w.is_nan() {
        return w;
    }
    let bits = w.to_bits();
    let lsb = (bits >> 16) & 1;
    f32::from_bits(bits.wrapping_add(0x7FFF + lsb) & 0xFFFF_0000)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounding_is_to_the_nearest_bf16_ties_to_even() {
        let ulp_at_one = 2.0_f32.powi(-7);
        assert_eq!(round_bf16(1.0), 1.0);
        assert_eq!(round_bf16(1.0 + 0.49 * ulp_at_one), 1.0);
        assert_eq!(round_bf16(1.0 + 0.51 * ulp_at_one), 1.0 + ulp_at_one);
        // Ties: 1 + ulp/2 goes down to the even 1.0, 1 + 3 ulp/2 up to the even 1 + 2 ulp.
        assert_eq!(round_bf16(1.0 + 0.5 * ulp_at_one), 1.0);
        assert_eq!(round_bf16(1.0 + 1.5 * ulp_at_one), 1.0 + 2.0 * ulp_at_one);
        assert_eq!(
            round_bf16(-3.0e-3).to_bits(),
            (-round_bf16(3.0e-3)).to_bits()
        );
        assert_eq!(round_bf16(-0.0).to_bits(), (-0.0_f32).to_bits());
        assert!(round_bf16(f32::NAN).is_nan());
        assert_eq!(round_bf16(f32::INFINITY), f32::INFINITY);
        assert_eq!(round_bf16(f32::MAX), f32::INFINITY);
    }

    #[test]
    fn rounded_values_are_bf16_and_within_half_a_unit() {
        let mut x = 1.234_567e-6_f32;
        while x < 1.0e6 {
            for v in [x, -x] {
                let r = round_bf16(v);
                assert!(is_bf16(r));
                assert!(((r - v) / v).abs() <= 2.0_f32.powi(-8), "{v} -> {r}");
                assert_eq!(round_bf16(r), r, "rounding is idempotent");
            }
            x *= 1.093;
        }
        assert!(!is_bf16(1.0 + f32::EPSILON));
    }
}
