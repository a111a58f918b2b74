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
}
