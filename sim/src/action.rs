//! The action mapping (paper §2): q_des = q + 0.1·clip(a, ±5), relative to the current joint positions.

use crate::robot::NUM_JOINTS;

pub const ACTION_DIM: usize = NUM_JOINTS;
pub const ACTION_CLIP: f32 = 5.0;
pub const ACTION_SCALE: f32 = 0.1;

/// Clips a raw policy output to the action range; non-finite entries become 0 so that they cannot reach a joint.
#[inline]
pub fn clip_action(a: &[f32; ACTION_DIM]) -> [f32; ACTION_DIM] {
    a.map(|v| {
        if v.is_finite() {
            v.clamp(-ACTION_CLIP, ACTION_CLIP)
        } else {
            0.0
        }
    })
}

/// Joint position targets for the PD servo from the current positions and a (clipped) action.
#[inline]
pub fn joint_targets(q: &[f32; NUM_JOINTS], a: &[f32; ACTION_DIM]) -> [f32; NUM_JOINTS] {
    let a = clip_action(a);
    std::array::from_fn(|j| q[j] + ACTION_SCALE * a[j])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_to_the_current_position_and_clipped() {
        let mut q = [0.0; NUM_JOINTS];
        q[0] = 1.0;
        let mut a = [0.0; NUM_JOINTS];
        a[0] = 2.0;
        a[1] = 100.0;
        a[2] = f32::NAN;
        a[3] = -7.0;
        let t = joint_targets(&q, &a);
        assert!((t[0] - 1.2).abs() < 1e-6);
        assert!((t[1] - 0.5).abs() < 1e-6);
        assert_eq!(t[2], 0.0);
        assert!((t[3] + 0.5).abs() < 1e-6);
    }
}
