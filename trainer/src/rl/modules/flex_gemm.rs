//! Matrix products on flex tensors straight through `gemm`, into buffers burn adopts as they are.
//!
//! burn-flex's own matmul allocates its output as zeroed `Vec<u8>`, which `Bytes` then re-allocates
//! to a 64-byte alignment and copies: two extra passes and a second set of page faults per product
//! (~12 % of a 512-256-128 update in `perf`). Here the output is a `Vec<f32>` handed to
//! `Bytes::from_elems` (no copy), optionally pre-filled with the bias so that the product
//! accumulates onto it (`dst = dst + A B`): the bias add costs no pass of its own, and an
//! epilogue (the ELU) runs on each row block while it is still in cache.

use burn::backend::flex::{FlexTensor, Layout};
use burn::tensor::{Bytes, DType, Shape};
use rayon::prelude::*;

/// Products smaller than this (m*n*k) run on one thread (flex's own threshold is similar).
const PARALLEL_MIN_OPS: usize = 64 * 64 * 64;

/// A 2-D f32 operand: element `(r, c)` is `data[offset + r*rs + c*cs]`.
struct View<'a> {
    data: &'a [f32],
    offset: usize,
    rows: usize,
    cols: usize,
    rs: isize,
    cs: isize,
}

impl<'a> View<'a> {
    /// `None` for anything but a 2-D f32 tensor with positive strides that stay inside its buffer.
    fn of(t: &'a FlexTensor, transpose: bool) -> Option<Self> {
        if t.dtype() != DType::F32 || t.layout().num_dims() != 2 {
            return None;
        }
        let l = t.layout();
        let (rows, cols) = (l.shape()[0], l.shape()[1]);
        let (rs, cs) = (l.strides()[0], l.strides()[1]);
        if rs <= 0 || cs <= 0 || rows == 0 || cols == 0 {
            return None;
        }
        let data = t.storage::<f32>();
        let last = l.start_offset() + (rows - 1) * rs as usize + (cols - 1) * cs as usize;
        if last >= data.len() {
            return None;
        }
        let v = View {
            data,
            offset: l.start_offset(),
            rows,
            cols,
            rs,
            cs,
        };
        Some(if transpose {
            View {
                rows: v.cols,
                cols: v.rows,
                rs: v.cs,
                cs: v.rs,
                ..v
            }
        } else {
            v
        })
    }
}

/// Output elements per row block: 512 KiB of f32, so a block stays in L2 for its epilogue.
const BLOCK_ELEMS: usize = 1 << 17;

/// `op(a) @ op(b) [+ bias]`, then `epilogue` (e.g. ELU) in place, where `op` transposes when
/// asked and `bias` is an `[n]` row added to every output row. `None` when an operand does not
/// fit the fast path (the caller falls back to burn).
///
/// Large products with a bias or an epilogue run as row blocks spread over rayon's threads: each
/// block is filled with the bias, multiplied onto (`gemm` on one thread) and passed to the
/// epilogue while it is still in cache. Otherwise one multi-threaded `gemm` writes the output.
pub fn matmul(
    a: &FlexTensor,
    a_t: bool,
    b: &FlexTensor,
    b_t: bool,
    bias: Option<&FlexTensor>,
    epilogue: Option<fn(&mut [f32])>,
) -> Option<FlexTensor> {
    let (a, b) = (View::of(a, a_t)?, View::of(b, b_t)?);
    if a.cols != b.rows {
        return None;
    }
    let (m, k, n) = (a.rows, a.cols, b.cols);
    let bias = match bias {
        Some(bias) => {
            let (start, end) = bias.layout().contiguous_offsets()?;
            if bias.dtype() != DType::F32 || end - start != n {
                return None;
            }
            Some(&bias.storage::<f32>()[start..end])
        }
        None => None,
    };
    let mut out: Vec<f32> = Vec::with_capacity(m * n);
    let big = m.saturating_mul(n).saturating_mul(k) >= PARALLEL_MIN_OPS;
    let rows = (BLOCK_ELEMS / n).max(16);
    let blocked = big && (bias.is_some() || epilogue.is_some()) && m >= 2 * rows;
    let block =
        |r0: usize, dst: &mut [std::mem::MaybeUninit<f32>], parallelism: gemm::Parallelism| {
            let block_rows = dst.len() / n;
            if let Some(row) = bias {
                for (d, &v) in dst.iter_mut().zip(row.iter().cycle()) {
                    d.write(v);
                }
            }
            // SAFETY: `View::of` checked that every element either operand reads lies inside its
            // buffer (positive strides, last element in bounds) and rows r0..r0+block_rows of op(a)
            // exist; `dst` is exactly block_rows x n elements with row stride n, column stride 1, and
            // does not overlap the operands (fresh allocation). gemm only reads `dst` when
            // `read_dst`, i.e. after the bias fill above initialised it, and writes every element.
            unsafe {
                gemm::gemm(
                    block_rows,
                    n,
                    k,
                    dst.as_mut_ptr().cast::<f32>(),
                    1,
                    n as isize,
                    bias.is_some(),
                    a.data.as_ptr().add(a.offset + r0 * a.rs as usize),
                    a.cs,
                    a.rs,
                    b.data.as_ptr().add(b.offset),
                    b.cs,
                    b.rs,
                    1.0f32,
                    1.0f32,
                    false,
                    false,
                    false,
                    parallelism,
                );
            }
            if let Some(f) = epilogue {
                // SAFETY: gemm has written every element of `dst` (see above).
                f(unsafe {
                    std::slice::from_raw_parts_mut(dst.as_mut_ptr().cast::<f32>(), dst.len())
                });
            }
        };
    let spare = &mut out.spare_capacity_mut()[..m * n];
    if blocked {
        spare
            .par_chunks_mut(rows * n)
            .enumerate()
            .for_each(|(i, dst)| block(i * rows, dst, gemm::Parallelism::None));
    } else {
        block(
            0,
            spare,
            if big {
                gemm::Parallelism::Rayon(0)
            } else {
                gemm::Parallelism::None
            },
        );
    }
    // SAFETY: every block above wrote all of its elements, and the blocks tile 0..m*n.
    unsafe { out.set_len(m * n) };
    Some(FlexTensor::new(
        Bytes::from_elems(out),
        Layout::contiguous(Shape::new([m, n])),
        DType::F32,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::TensorData;

    fn flex(v: Vec<f32>, r: usize, c: usize) -> FlexTensor {
        FlexTensor::from_data(TensorData::new(v, [r, c]))
    }

    fn values(t: &FlexTensor) -> Vec<f32> {
        t.storage::<f32>().to_vec()
    }

    #[test]
    fn products_with_transposes_and_bias_match_hand_results() {
        let a = flex(vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0], 2, 3); // [[1,2,3],[4,5,6]]
        let b = flex(vec![1.0, 0.0, 0.0, 1.0, 1.0, 1.0], 3, 2); // [[1,0],[0,1],[1,1]]
        let ab = matmul(&a, false, &b, false, None, None).map(|t| values(&t));
        assert_eq!(ab, Some(vec![4.0, 5.0, 10.0, 11.0]));
        let bias = FlexTensor::from_data(TensorData::new(vec![0.5f32, -1.0], [2]));
        let abb = matmul(&a, false, &b, false, Some(&bias), None).map(|t| values(&t));
        assert_eq!(abb, Some(vec![4.5, 4.0, 10.5, 10.0]));
        // a a^T = [[14, 32], [32, 77]]; a^T a is 3x3 with (0,0) = 17.
        assert_eq!(
            matmul(&a, false, &a, true, None, None).map(|t| values(&t)),
            Some(vec![14.0, 32.0, 32.0, 77.0])
        );
        let ata = matmul(&a, true, &a, false, None, None)
            .map(|t| values(&t))
            .unwrap_or_default();
        assert_eq!((ata.len(), ata[0], ata[8]), (9, 17.0, 45.0));
        assert!(
            matmul(&a, false, &a, false, None, None).is_none(),
            "inner dimensions 3 and 2 do not match"
        );
    }
}
