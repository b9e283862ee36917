//! The matrix multiply behind the layers that are large enough to gain from one.
//!
//! The hand-written loops of [`super`] win for the paper's tiny nets (4-20-2, 2-50-3,
//! 2-20-4), where a GEMM's packing costs more than the arithmetic; from about 500 weights a
//! layer, a register-blocked GEMM that picks its SIMD at run time wins by far (BENCHMARKS.md:
//! one Double-DQN update of 64-128-128-4 at batch 32 went from 1.82 ms to 264 us measured
//! side by side, 6.9x). Of the two crates measured, `gemm` (faer's kernels; AVX2/FMA picked
//! at run time) beat `matrixmultiply` on the whole update (264 us against 322-358 us): it is
//! faster on the narrow output layers (128x4) and the short inner dimension of the weight
//! gradients (the batch), though slower on 128x128. With gemm 0.19's `x86-v4` feature it also
//! picks AVX-512 at run time on stable Rust (gemm 0.18 needed nightly for it): 1.4x on the
//! whole 64-128-128-4 update, same run (BENCHMARKS.md). Both sum each element's `k` products
//! in order, so the weights trained on either were the same bits on this machine. It runs single-threaded
//! (`Parallelism::None`): experiments parallelise over runs, and one thread per run keeps the
//! results independent of `--jobs`. It allocates its packing scratch on every call (17 small
//! allocations per update of 64-128-128-4; `tests/alloc.rs` checks the count); the loops of
//! the paper's nets allocate nothing.
//!
//! Results are bit-identical across runs and threads on one machine. The GEMM sums in
//! another order than the loops, so a GEMM-sized layer agrees with them within the usual
//! bound of a sum of `k` products, `2 k eps sum |a b|`, not bit for bit (tested), and may
//! differ in the last bits between CPUs whose SIMD differs.

// The one unsafe call of the crate: `gemm::gemm` takes raw pointers and strides. The safe
// wrapper below checks that every index the strides reach lies inside its slice, and the
// borrow checker guarantees that the output does not alias the inputs.
#![allow(unsafe_code)]

/// Layers with at least this many weights (inputs x outputs) run through the GEMM when the
/// batch has more than one row; smaller ones, and one observation (acting), run the loops.
/// Measured: 128x4 (512) runs 6.8x faster on the GEMM, 4x20 (80) 1.7x slower. The paper's
/// nets have at most 150 weights a layer and keep the loops, bit for bit.
pub const GEMM_MIN_WEIGHTS: usize = 512;

/// A strided read-only matrix: element `(r, c)` is `data[r * rs + c * cs]`.
#[derive(Clone, Copy)]
pub struct Mat<'a> {
    pub data: &'a [f32],
    pub rs: usize,
    pub cs: usize,
}

fn reaches(rows: usize, cols: usize, rs: usize, cs: usize) -> usize {
    if rows == 0 || cols == 0 {
        0
    } else {
        (rows - 1) * rs + (cols - 1) * cs + 1
    }
}

/// `C = A B` (or `C += A B` with `accumulate`), `A` of `m x k`, `B` of `k x n`, `C` of
/// `m x n` with row stride `rsc` and column stride `csc`.
#[allow(clippy::too_many_arguments)]
pub fn gemm(
    m: usize,
    n: usize,
    k: usize,
    a: Mat<'_>,
    b: Mat<'_>,
    c: &mut [f32],
    rsc: usize,
    csc: usize,
    accumulate: bool,
) {
    assert!(reaches(m, k, a.rs, a.cs) <= a.data.len(), "A out of bounds");
    assert!(reaches(k, n, b.rs, b.cs) <= b.data.len(), "B out of bounds");
    assert!(reaches(m, n, rsc, csc) <= c.len(), "C out of bounds");
    if m == 0 || n == 0 {
        return;
    }
    if k == 0 {
        if !accumulate {
            for r in 0..m {
                for col in 0..n {
                    c[r * rsc + col * csc] = 0.0;
                }
            }
        }
        return;
    }
    let s = |x: usize| isize::try_from(x).expect("a stride fits in isize");
    // SAFETY: the asserts above keep every element the strides reach inside its slice; `c`
    // is borrowed mutably, so it cannot alias `a` or `b`; `gemm` writes only `c`'s elements.
    // Its argument order is (dst, dst column stride, dst row stride, read_dst, lhs, cs, rs,
    // rhs, cs, rs, alpha, beta, ...): dst = alpha dst + beta lhs rhs.
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            c.as_mut_ptr(),
            s(csc),
            s(rsc),
            accumulate,
            a.data.as_ptr(),
            s(a.cs),
            s(a.rs),
            b.data.as_ptr(),
            s(b.cs),
            s(b.rs),
            1.0,
            1.0,
            false,
            false,
            false,
            gemm::Parallelism::None,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gemm_multiplies_strided_matrices() {
        // A = [[1, 2, 3], [4, 5, 6]] stored column-major; B = [[1, 0], [0, 1], [1, 1]].
        let a = [1.0, 4.0, 2.0, 5.0, 3.0, 6.0];
        let b = [1.0, 0.0, 0.0, 1.0, 1.0, 1.0];
        let mut c = [10.0; 4];
        gemm(
            2,
            2,
            3,
            Mat { data: &a, rs: 1, cs: 2 },
            Mat { data: &b, rs: 2, cs: 1 },
            &mut c,
            2,
            1,
            false,
        );
        assert_eq!(c, [4.0, 5.0, 10.0, 11.0]);
        gemm(
            2,
            2,
            3,
            Mat { data: &a, rs: 1, cs: 2 },
            Mat { data: &b, rs: 2, cs: 1 },
            &mut c,
            2,
            1,
            true,
        );
        assert_eq!(c, [8.0, 10.0, 20.0, 22.0]);
    }

    #[test]
    #[should_panic(expected = "B out of bounds")]
    fn strides_past_a_slice_are_refused() {
        let a = [1.0; 6];
        let mut c = [0.0; 4];
        gemm(
            2,
            2,
            3,
            Mat { data: &a, rs: 3, cs: 1 },
            Mat {
                data: &a[..5],
                rs: 2,
                cs: 1,
            },
            &mut c,
            2,
            1,
            false,
        );
    }
}
