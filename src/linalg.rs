//! Allocation-free matrix products for the per-update path.
//!
//! nalgebra hands dynamically sized products whose three dimensions all exceed 5
//! to `matrixmultiply`, which allocates packing buffers on every call. Splitting
//! the right factor into blocks of at most 5 columns keeps every product on
//! nalgebra's own column-by-column kernel, which allocates nothing and is as fast
//! for the sizes of a grasp (tens of rows).

use nalgebra::{Dim, Matrix, RawStorage, RawStorageMut};

/// Widest column block that nalgebra multiplies without `matrixmultiply`.
const BLOCK: usize = 5;

/// `out = alpha · a · b + beta · out`, without allocating.
///
/// # Panics
/// On inconsistent dimensions (a programming error: sizes are fixed by the model).
pub fn gemm<R1, C1, S1, R2, C2, S2, R3, C3, S3>(
    out: &mut Matrix<f64, R1, C1, S1>,
    alpha: f64,
    a: &Matrix<f64, R2, C2, S2>,
    b: &Matrix<f64, R3, C3, S3>,
    beta: f64,
) where
    R1: Dim,
    C1: Dim,
    S1: RawStorageMut<f64, R1, C1>,
    R2: Dim,
    C2: Dim,
    S2: RawStorage<f64, R2, C2>,
    R3: Dim,
    C3: Dim,
    S3: RawStorage<f64, R3, C3>,
{
    let (m, k) = a.shape();
    let (k2, n) = b.shape();
    assert!(
        k == k2 && out.shape() == (m, n),
        "gemm: {m}×{k} · {k2}×{n} into {:?}",
        out.shape()
    );
    if m == 0 || n == 0 {
        return;
    }
    if k == 0 {
        if beta == 0.0 {
            out.fill(0.0);
        } else {
            out.apply(|x| *x *= beta);
        }
        return;
    }
    if let Some(()) = contiguous_gemm(out, alpha, a, b, beta) {
        return;
    }
    let mut c0 = 0;
    while c0 < n {
        let w = BLOCK.min(n - c0);
        let av = a.view((0, 0), (m, k));
        let bv = b.view((0, c0), (k, w));
        let mut ov = out.view_mut((0, c0), (m, w));
        ov.gemm(alpha, &av, &bv, beta);
        c0 += w;
    }
}

/// The kernel for packed column-major operands (every owned matrix of the
/// workspace): `out[:, j] = β out[:, j] + α Σₖ b[k, j] a[:, k]`, skipping the zero
/// entries of `b`. The right factors of a grasp update are often sparse — diagonal
/// stiffness, J and Jᵀ (a contact row involves only its own finger's joints) — so
/// this skips most of the work there, exactly (the skipped terms are zero, and every
/// input is finite). Returns `None` when an operand is a strided view.
fn contiguous_gemm<R1, C1, S1, R2, C2, S2, R3, C3, S3>(
    out: &mut Matrix<f64, R1, C1, S1>,
    alpha: f64,
    a: &Matrix<f64, R2, C2, S2>,
    b: &Matrix<f64, R3, C3, S3>,
    beta: f64,
) -> Option<()>
where
    R1: Dim,
    C1: Dim,
    S1: RawStorageMut<f64, R1, C1>,
    R2: Dim,
    C2: Dim,
    S2: RawStorage<f64, R2, C2>,
    R3: Dim,
    C3: Dim,
    S3: RawStorage<f64, R3, C3>,
{
    let (m, k) = a.shape();
    let n = b.ncols();
    let packed = |strides: (usize, usize), rows: usize, cols: usize| {
        strides.0 == 1 && (strides.1 == rows || cols <= 1)
    };
    if !(packed(a.strides(), m, k) && packed(b.strides(), k, n) && packed(out.strides(), m, n)) {
        return None;
    }
    // SAFETY: each operand is packed column-major (unit row stride, column stride =
    // row count), so its m·n entries are one contiguous allocation starting at
    // `as_ptr`; `out` is borrowed mutably, so it aliases neither `a` nor `b`.
    let (av, bv, ov) = unsafe {
        (
            std::slice::from_raw_parts(a.as_ptr(), m * k),
            std::slice::from_raw_parts(b.as_ptr(), k * n),
            std::slice::from_raw_parts_mut(out.as_mut_ptr(), m * n),
        )
    };
    for (oc, bc) in ov.chunks_exact_mut(m).zip(bv.chunks_exact(k)) {
        if beta == 0.0 {
            oc.fill(0.0);
        } else if beta != 1.0 {
            oc.iter_mut().for_each(|x| *x *= beta);
        }
        for (ac, &bkj) in av.chunks_exact(m).zip(bc) {
            if bkj == 0.0 {
                continue;
            }
            let s = alpha * bkj;
            for (o, &x) in oc.iter_mut().zip(ac) {
                *o += s * x;
            }
        }
    }
    Some(())
}

/// `out = a · b`, without allocating.
pub fn mul_to<R1, C1, S1, R2, C2, S2, R3, C3, S3>(
    a: &Matrix<f64, R2, C2, S2>,
    b: &Matrix<f64, R3, C3, S3>,
    out: &mut Matrix<f64, R1, C1, S1>,
) where
    R1: Dim,
    C1: Dim,
    S1: RawStorageMut<f64, R1, C1>,
    R2: Dim,
    C2: Dim,
    S2: RawStorage<f64, R2, C2>,
    R3: Dim,
    C3: Dim,
    S3: RawStorage<f64, R3, C3>,
{
    gemm(out, 1.0, a, b, 0.0);
}

#[cfg(test)]
mod tests {
    use nalgebra::DMatrix;

    #[test]
    fn blocked_product_equals_plain_product() {
        let a = DMatrix::from_fn(13, 9, |i, j| (i * 7 + j * 3) as f64 % 5.0 - 2.0);
        let b = DMatrix::from_fn(9, 17, |i, j| (i * 2 + j * 5) as f64 % 7.0 - 3.0);
        let mut c = DMatrix::from_element(13, 17, 1.0);
        super::gemm(&mut c, 2.0, &a, &b, 0.5);
        let expected = (&a * &b) * 2.0 + DMatrix::from_element(13, 17, 0.5);
        assert!((c - expected).amax() < 1e-12);
    }

    #[test]
    fn packed_kernel_equals_nalgebra_for_sparse_factors_betas_and_views() {
        let a = DMatrix::from_fn(7, 6, |i, j| ((i * 5 + j * 11) % 9) as f64 - 4.0);
        // Right factor with zero entries (as J and diagonal stiffness have).
        let b = DMatrix::from_fn(6, 8, |i, j| {
            if (i + j) % 3 == 0 {
                0.0
            } else {
                (i * 3 + j) as f64 * 0.25 - 1.0
            }
        });
        for (alpha, beta) in [(1.0, 0.0), (-1.0, 1.0), (0.5, -2.0)] {
            let mut c = DMatrix::from_fn(7, 8, |i, j| (i + 2 * j) as f64);
            let expected = (&a * &b) * alpha + &c * beta;
            super::gemm(&mut c, alpha, &a, &b, beta);
            assert!((&c - &expected).amax() < 1e-12);
            // A strided view of a larger matrix takes the generic path.
            let big = DMatrix::from_fn(10, 8, |i, j| if i < 6 { b[(i, j)] } else { 99.0 });
            let mut c2 = DMatrix::from_fn(7, 8, |i, j| (i + 2 * j) as f64);
            super::gemm(&mut c2, alpha, &a, &big.rows(0, 6), beta);
            assert!((&c2 - &expected).amax() < 1e-12);
        }
        // NaN in the output is overwritten when β = 0.
        let mut c = DMatrix::from_element(7, 8, f64::NAN);
        super::mul_to(&a, &b, &mut c);
        assert!((c - &a * &b).amax() < 1e-12);
    }
}
