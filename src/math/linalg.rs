//! Allocation-free matrix products for the per-update path.
//!
//! nalgebra hands dynamically sized products whose three dimensions all exceed 5
//! to `matrixmultiply`, which allocates packing buffers on every call. Splitting
//! the right factor into blocks of at most 5 columns keeps every product on
//! nalgebra's own column-by-column kernel, which allocates nothing and is as fast
//! for the sizes of a grasp (tens of rows).

use nalgebra::{DMatrix, DVector, Dim, Matrix, RawStorage, RawStorageMut};

/// Right-hand sides per group of the lanes triangular solves.
const W: usize = 8;

/// Largest system the lanes triangular solves hold on the stack.
const MAX_N: usize = 64;

/// Widest column block that nalgebra multiplies without `matrixmultiply`.
const BLOCK: usize = 5;

/// `out = alpha · a · b + beta · out`, without allocating.
///
/// # Panics
/// On inconsistent dimensions (a programming error: sizes are fixed by the model).
pub(crate) fn gemm<R1, C1, S1, R2, C2, S2, R3, C3, S3>(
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
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2 (checked just above).
        unsafe { skip_zeros_kernel_avx2(ov, av, bv, m, k, alpha, beta) };
        return Some(());
    }
    skip_zeros_kernel(ov, av, bv, m, k, alpha, beta);
    Some(())
}

/// `out = alpha · a · b + beta · out` for packed column-major slices: `a` is
/// m × k, `b` k × n and `out` m × n, with n = `b.len() / k` (the product kernel
/// of [`gemm`], for buffers sized for the largest case and used in part).
///
/// # Panics
/// k = 0 or slices of inconsistent lengths (programming errors).
pub(crate) fn mul_slices(
    out: &mut [f64],
    a: &[f64],
    b: &[f64],
    (m, k): (usize, usize),
    alpha: f64,
    beta: f64,
) {
    assert!(k > 0 && a.len() == m * k && b.len().is_multiple_of(k));
    assert_eq!(out.len(), m * (b.len() / k), "mul_slices: output");
    if m == 0 {
        return;
    }
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2 (checked just above).
        unsafe { skip_zeros_kernel_avx2(out, a, b, m, k, alpha, beta) };
        return;
    }
    skip_zeros_kernel(out, a, b, m, k, alpha, beta);
}

/// The packed kernel, column by column. Each output column is accumulated in
/// registers, a block of rows at a time (blocks of 16 while more than 24 rows
/// remain, then the rest in one block), over every k: the same operations on every element in the same order as a column
/// axpy sweep (`o += (α b[k, j]) · a[i, k]` for k ascending, after `o *= β`), so
/// the same bits, without storing and reloading the column at each k.
#[inline(always)]
fn skip_zeros_kernel(
    ov: &mut [f64],
    av: &[f64],
    bv: &[f64],
    m: usize,
    k: usize,
    alpha: f64,
    beta: f64,
) {
    macro_rules! rest {
        ($oc:ident, $bc:ident, $r0:ident, $rows:expr; $($n:literal)*) => {
            match $rows {
                $($n => row_block::<$n>($oc, av, $bc, m, $r0, alpha, beta),)*
                _ => unreachable!("at most 24 rows remain"),
            }
        };
    }
    for (oc, bc) in ov.chunks_exact_mut(m).zip(bv.chunks_exact(k)) {
        let mut r0 = 0;
        while m - r0 > 24 {
            row_block::<16>(oc, av, bc, m, r0, alpha, beta);
            r0 += 16;
        }
        // The rest of the column (the whole column of every matrix of a grasp
        // update: 6, nl, nq or nz rows) in one pass over k, on registers.
        rest!(oc, bc, r0, m - r0;
            1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24);
    }
}

/// Rows `r0 .. r0 + B` of one output column of [`skip_zeros_kernel`].
#[inline(always)]
fn row_block<const B: usize>(
    oc: &mut [f64],
    av: &[f64],
    bc: &[f64],
    m: usize,
    r0: usize,
    alpha: f64,
    beta: f64,
) {
    let o: &mut [f64; B] = (&mut oc[r0..r0 + B])
        .try_into()
        .expect("a block of the column");
    let mut acc = [0.0f64; B];
    if beta == 1.0 {
        acc.copy_from_slice(o);
    } else if beta != 0.0 {
        for i in 0..B {
            acc[i] = o[i] * beta;
        }
    }
    for (ac, &bkj) in av.chunks_exact(m).zip(bc) {
        if bkj == 0.0 {
            continue;
        }
        let s = alpha * bkj;
        // A fixed-size view: the block's loop unrolls onto registers.
        let a: &[f64; B] = ac[r0..r0 + B].try_into().expect("a block of the column");
        for i in 0..B {
            acc[i] += s * a[i];
        }
    }
    *o = acc;
}

/// [`skip_zeros_kernel`] compiled for AVX2: four lanes instead of SSE2's two. AVX2
/// alone, not FMA: the multiply and the add stay two roundings, so both paths give
/// the same bits and results do not depend on the CPU.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn skip_zeros_kernel_avx2(
    ov: &mut [f64],
    av: &[f64],
    bv: &[f64],
    m: usize,
    k: usize,
    alpha: f64,
    beta: f64,
) {
    skip_zeros_kernel(ov, av, bv, m, k, alpha, beta)
}

/// Solves `t x = b` in place for every column of `b`, `t` triangular (the lower
/// triangle when `lower`, else the upper; the other is not read) with a nonzero
/// diagonal (a Cholesky factor's). Column sweeps, as nalgebra's
/// `solve_lower_triangular_mut` and `solve_upper_triangular_mut` (same operations
/// in the same order, so the same bits), in the AVX2 build of the kernel when the
/// CPU has it.
///
/// # Panics
/// `t` not square or `b` with another row count (a programming error).
pub(crate) fn triangular_solve_in_place(t: &DMatrix<f64>, b: &mut DMatrix<f64>, lower: bool) {
    let n = t.nrows();
    assert!(t.ncols() == n && b.nrows() == n, "triangular solve: sizes");
    let (tv, bv) = (t.as_slice(), b.as_mut_slice());
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2 (checked just above).
        unsafe { triangular_kernel_avx2(tv, bv, n, lower) };
        return;
    }
    triangular_kernel(tv, bv, n, lower);
}

/// The triangular sweeps for W = 8 right-hand sides at a time, in lanes: the
/// group is transposed into rows of W (one value per right-hand side), and each
/// step of the sweep (`o += (−xⱼ) · tᵢⱼ`, j ascending for `lower`, descending
/// otherwise; `xⱼ = bⱼ / tⱼⱼ`) runs on all W at once, on blocks of 4 rows held
/// in registers. Each element receives the same operations in the same order as in
/// the column sweep of one right-hand side, so the same bits; the divisions, a
/// chain within each column, go 4 to an instruction. Systems larger than the
/// stack buffer take the one-column path.
#[inline(always)]
fn triangular_kernel(t: &[f64], b: &mut [f64], n: usize, lower: bool) {
    if n == 0 {
        return;
    }
    if n > MAX_N {
        for bc in b.chunks_exact_mut(n) {
            column_sweep(t, bc, n, lower);
        }
        return;
    }
    // Groups of W right-hand sides, a last one of at most 4 in 4 lanes; a
    // group padded with zero lanes where it is short (a zero right-hand side
    // solves to zero, and each lane's operations are its own).
    for bg in b.chunks_mut(W * n) {
        if bg.len() > 4 * n {
            solve_group::<W>(t, bg, n, lower);
        } else {
            solve_group::<4>(t, bg, n, lower);
        }
    }
}

/// The lanes sweep of [`triangular_kernel`] for the right-hand sides in `bg`
/// (at most L columns of n ≤ [`MAX_N`]), transposed into n rows of L lanes on
/// the stack.
#[inline(always)]
fn solve_group<const L: usize>(t: &[f64], bg: &mut [f64], n: usize, lower: bool) {
    assert!(n <= MAX_N && bg.len() <= L * n);
    // Uninitialised: its first n rows are written below before any is read (a
    // zeroed buffer costs a memset of MAX_N rows per group).
    let mut buf = [std::mem::MaybeUninit::<[f64; L]>::uninit(); MAX_N];
    let cols = bg.len() / n;
    for (i, slot) in buf[..n].iter_mut().enumerate() {
        let mut row = [0.0f64; L];
        for (g, v) in row.iter_mut().enumerate().take(cols) {
            *v = bg[g * n + i];
        }
        slot.write(row);
    }
    // SAFETY: rows 0..n were initialised just above, and MaybeUninit<[f64; L]>
    // has the layout of [f64; L].
    let xt: &mut [[f64; L]] =
        unsafe { &mut *(std::ptr::from_mut(&mut buf[..n]) as *mut [[f64; L]]) };
    macro_rules! block {
        ($f:ident, $r0:expr, $rows:expr, $bound:expr; $($k:literal)*) => {
            match $rows {
                $($k => $f::<$k, L>(t, xt, n, $r0, $bound),)*
                _ => unreachable!("blocks of at most ROWS rows"),
            }
        };
    }
    // Blocks of 4 rows: with 8 lanes, 8 registers of accumulators and two
    // independent chains of divisions and eliminations per row.
    const ROWS: usize = 4;
    let blocks = n.div_ceil(ROWS);
    // Rows that are zero in every right-hand side of the group stay zero until
    // the sweep reaches a nonzero one (before the first for `lower`, after the
    // last otherwise): J's columns, a contact's rows each, are mostly zero.
    // Skipping them leaves every other entry's operations as they were (their
    // terms are ±0), up to the sign of an exact zero.
    let nonzero = |row: &[f64; L]| row.iter().any(|&v| v != 0.0);
    if lower {
        let from = xt.iter().position(nonzero).unwrap_or(n);
        for k in from / ROWS..blocks {
            block!(lower_lanes, ROWS * k, (n - ROWS * k).min(ROWS), from; 1 2 3 4);
        }
    } else {
        let to = xt.iter().rposition(nonzero).map_or(0, |i| i + 1);
        for k in (0..to.div_ceil(ROWS)).rev() {
            block!(upper_lanes, ROWS * k, (n - ROWS * k).min(ROWS), to; 1 2 3 4);
        }
    }
    for (i, row) in xt.iter().enumerate() {
        for (g, &v) in row.iter().enumerate().take(cols) {
            bg[g * n + i] = v;
        }
    }
}

/// One right-hand side, the plain column sweep.
#[inline(always)]
fn column_sweep(t: &[f64], bc: &mut [f64], n: usize, lower: bool) {
    if lower {
        for j in 0..n {
            let col = &t[j * n..(j + 1) * n];
            let x = bc[j] / col[j];
            bc[j] = x;
            let coeff = -x;
            for (o, &l) in bc[j + 1..].iter_mut().zip(&col[j + 1..]) {
                *o += coeff * l;
            }
        }
    } else {
        for j in (0..n).rev() {
            let col = &t[j * n..(j + 1) * n];
            let x = bc[j] / col[j];
            bc[j] = x;
            let coeff = -x;
            for (o, &u) in bc[..j].iter_mut().zip(&col[..j]) {
                *o += coeff * u;
            }
        }
    }
}

/// Subtracts solved row `j` (`xj`, L lanes) times rows `r0 .. r0 + B` of column `j`
/// of `t` from the block's accumulators.
#[inline(always)]
fn eliminate_lanes<const B: usize, const L: usize>(
    acc: &mut [[f64; L]; B],
    t: &[f64],
    xj: [f64; L],
    n: usize,
    j: usize,
    r0: usize,
) {
    let coeff = xj.map(|x| -x);
    let col: &[f64; B] = t[j * n + r0..j * n + r0 + B]
        .try_into()
        .expect("a block of the column");
    for i in 0..B {
        for g in 0..L {
            acc[i][g] += coeff[g] * col[i];
        }
    }
}

/// Rows `r0 .. r0 + B` of a forward substitution (`t` lower triangular), L
/// right-hand sides in lanes (`xt[i]`: row i of each), the rows before `from`
/// zero.
#[inline(always)]
fn lower_lanes<const B: usize, const L: usize>(
    t: &[f64],
    xt: &mut [[f64; L]],
    n: usize,
    r0: usize,
    from: usize,
) {
    let mut acc: [[f64; L]; B] = xt[r0..r0 + B].try_into().expect("a block of rows");
    for (j, &xj) in xt[..r0].iter().enumerate().skip(from) {
        eliminate_lanes(&mut acc, t, xj, n, j, r0);
    }
    for jj in 0..B {
        let col = &t[(r0 + jj) * n + r0..(r0 + jj) * n + r0 + B];
        let d = col[jj];
        let x = acc[jj].map(|v| v / d);
        acc[jj] = x;
        let coeff = x.map(|v| -v);
        for i in jj + 1..B {
            for g in 0..L {
                acc[i][g] += coeff[g] * col[i];
            }
        }
    }
    xt[r0..r0 + B].copy_from_slice(&acc);
}

/// Rows `r0 .. r0 + B` of a back substitution (`t` upper triangular), L
/// right-hand sides in lanes, the rows from `to` on zero.
#[inline(always)]
fn upper_lanes<const B: usize, const L: usize>(
    t: &[f64],
    xt: &mut [[f64; L]],
    n: usize,
    r0: usize,
    to: usize,
) {
    let mut acc: [[f64; L]; B] = xt[r0..r0 + B].try_into().expect("a block of rows");
    for j in (r0 + B..to.min(n)).rev() {
        eliminate_lanes(&mut acc, t, xt[j], n, j, r0);
    }
    for jj in (0..B).rev() {
        let col = &t[(r0 + jj) * n + r0..(r0 + jj) * n + r0 + B];
        let d = col[jj];
        let x = acc[jj].map(|v| v / d);
        acc[jj] = x;
        let coeff = x.map(|v| -v);
        for i in 0..jj {
            for g in 0..L {
                acc[i][g] += coeff[g] * col[i];
            }
        }
    }
    xt[r0..r0 + B].copy_from_slice(&acc);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn triangular_kernel_avx2(t: &[f64], b: &mut [f64], n: usize, lower: bool) {
    triangular_kernel(t, b, n, lower)
}

/// `out = a · diag(d)` for packed column-major `a` and `out` (m × n, n =
/// `d.len()`): column k scaled by d[k], each entry `0 + d[k]·a[i, k]` as the
/// product kernel forms it with the diagonal matrix as its right factor (the
/// same bits), without its pass over the zeros.
///
/// # Panics
/// Inconsistent sizes (a programming error).
pub(crate) fn mul_diagonal_to(a: &DMatrix<f64>, d: &[f64], out: &mut DMatrix<f64>) {
    let m = a.nrows();
    assert!(
        a.ncols() == d.len() && out.shape() == a.shape(),
        "mul_diagonal_to: sizes"
    );
    if m == 0 {
        return;
    }
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2 (checked just above).
        unsafe { mul_diagonal_avx2(a.as_slice(), d, out.as_mut_slice(), m) };
        return;
    }
    mul_diagonal_kernel(a.as_slice(), d, out.as_mut_slice(), m);
}

#[inline(always)]
fn mul_diagonal_kernel(a: &[f64], d: &[f64], out: &mut [f64], m: usize) {
    for ((oc, ac), &dk) in out.chunks_exact_mut(m).zip(a.chunks_exact(m)).zip(d) {
        for (o, &x) in oc.iter_mut().zip(ac) {
            *o = 0.0 + dk * x;
        }
    }
}

/// [`mul_diagonal_kernel`] compiled for AVX2 (no FMA: the same bits).
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn mul_diagonal_avx2(a: &[f64], d: &[f64], out: &mut [f64], m: usize) {
    mul_diagonal_kernel(a, d, out, m)
}

/// `out = I − diag(d) · m` for the square packed column-major `m` and `out`
/// (n × n, n = `d.len()`): each entry −(0 + dᵢ·mᵢⱼ), as the product kernel forms
/// diag(d) · m, then 1 added on the diagonal.
///
/// # Panics
/// Inconsistent sizes (a programming error).
pub(crate) fn identity_minus_diagonal_mul(d: &[f64], m: &DMatrix<f64>, out: &mut DMatrix<f64>) {
    let n = d.len();
    assert!(
        m.shape() == (n, n) && out.shape() == (n, n),
        "identity_minus_diagonal_mul: sizes"
    );
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2 (checked just above).
        unsafe { identity_minus_diagonal_mul_avx2(d, m.as_slice(), out.as_mut_slice()) };
        return;
    }
    identity_minus_diagonal_mul_kernel(d, m.as_slice(), out.as_mut_slice());
}

#[inline(always)]
fn identity_minus_diagonal_mul_kernel(d: &[f64], m: &[f64], out: &mut [f64]) {
    let n = d.len();
    if n == 0 {
        return;
    }
    for (j, (oc, mc)) in out.chunks_exact_mut(n).zip(m.chunks_exact(n)).enumerate() {
        for ((o, &x), &c) in oc.iter_mut().zip(mc).zip(d) {
            *o = -(0.0 + c * x);
        }
        oc[j] += 1.0;
    }
}

/// [`identity_minus_diagonal_mul_kernel`] compiled for AVX2 (no FMA: the same
/// bits).
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn identity_minus_diagonal_mul_avx2(d: &[f64], m: &[f64], out: &mut [f64]) {
    identity_minus_diagonal_mul_kernel(d, m, out)
}

/// `dst = src` for two owned matrices of the same shape, as one slice copy
/// (nalgebra's `copy_from` walks the elements one by one).
///
/// # Panics
/// Different shapes (a programming error).
pub(crate) fn copy_to(src: &DMatrix<f64>, dst: &mut DMatrix<f64>) {
    assert_eq!(src.shape(), dst.shape(), "copy_to: shapes");
    dst.as_mut_slice().copy_from_slice(src.as_slice());
}

/// `out = a · b`, without allocating.
pub(crate) fn mul_to<R1, C1, S1, R2, C2, S2, R3, C3, S3>(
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

/// A singular value decomposition `a = u · diag(s) · vt` (thin: u is m × k, vt is
/// k × n, k = min(m, n)), singular values unordered as nalgebra returns them.
#[derive(Debug, Clone)]
pub struct CheckedSvd {
    /// Left singular vectors (m × k).
    pub u: DMatrix<f64>,
    /// Singular values (k).
    pub s: DVector<f64>,
    /// Right singular vectors, transposed (k × n).
    pub vt: DMatrix<f64>,
    /// max(‖a − u s vt‖_max / ‖a‖_max, ‖uᵀu − I‖_max, ‖vt vtᵀ − I‖_max).
    pub residual: f64,
}

/// Residual below which an SVD is accepted.
pub const SVD_ACCEPT: f64 = 1e-10;

fn svd_residual(a: &DMatrix<f64>, u: &DMatrix<f64>, s: &DVector<f64>, vt: &DMatrix<f64>) -> f64 {
    let scale = a.amax().max(f64::MIN_POSITIVE);
    let mut us = u.clone();
    for (mut c, sv) in us.column_iter_mut().zip(s.iter()) {
        c *= *sv;
    }
    let rec = (a - us * vt).amax() / scale;
    let k = s.len();
    let ou = (u.transpose() * u - DMatrix::<f64>::identity(k, k)).amax();
    let ov = (vt * vt.transpose() - DMatrix::<f64>::identity(k, k)).amax();
    let r = rec.max(ou).max(ov);
    if r.is_finite() {
        r
    } else {
        f64::INFINITY
    }
}

fn try_svd(a: &DMatrix<f64>) -> Option<(DMatrix<f64>, DVector<f64>, DMatrix<f64>)> {
    // Bounded iterations: nalgebra's default (0) iterates without limit, and we
    // have seen it fail to terminate.
    let iters = 200 * a.nrows().max(a.ncols()).max(8);
    let svd = nalgebra::SVD::try_new(a.clone(), true, true, f64::EPSILON, iters)?;
    Some((svd.u?, svd.singular_values, svd.v_t?))
}

/// A deterministic Householder reflection H = I − 2 v vᵀ of size n (k-th variant).
fn reflection(n: usize, k: usize) -> DMatrix<f64> {
    let mut v = DVector::from_fn(n, |i, _| {
        // Irrational-ish, distinct per (i, k): no structure shared with the input.
        ((i as f64 + 1.0) * (0.754_877_666 + k as f64 * 0.569_840_290)).fract() - 0.5
    });
    v /= v.norm();
    DMatrix::identity(n, n) - 2.0 * &v * v.transpose()
}

/// nalgebra's SVD, checked: nalgebra 0.34's Golub–Kahan iteration occasionally
/// returns factors that do not reproduce the input (relative errors up to 1e-4
/// seen on rank-deficient P of real grasps; dimforge/nalgebra#1172) or does not
/// terminate. The result is verified (reconstruction and orthogonality); when the
/// check fails, the same decomposition is computed from an orthogonally
/// transformed input (Aᵀ, A·H, H·A with fixed Householder reflections H), whose
/// factors map back exactly, and the best attempt is returned. Allocates.
pub fn checked_svd(a: &DMatrix<f64>) -> CheckedSvd {
    let (m, n) = a.shape();
    let mut best: Option<CheckedSvd> = None;
    let mut consider = |u: DMatrix<f64>, s: DVector<f64>, vt: DMatrix<f64>| {
        let residual = svd_residual(a, &u, &s, &vt);
        if best.as_ref().is_none_or(|b| residual < b.residual) {
            best = Some(CheckedSvd { u, s, vt, residual });
        }
        residual <= SVD_ACCEPT
    };
    if let Some((u, s, vt)) = try_svd(a) {
        if consider(u, s, vt) {
            return best.expect("just set");
        }
    }
    // Aᵀ = V S Uᵀ.
    if let Some((u2, s, vt2)) = try_svd(&a.transpose()) {
        if consider(vt2.transpose(), s, u2.transpose()) {
            return best.expect("just set");
        }
    }
    for k in 0..3 {
        // A H = U S (Vᵀ H) ⇒ A = U S (H V)ᵀ … with H = Hᵀ = H⁻¹: Vᵀ_A = Vᵀ_AH · H.
        let h = reflection(n, k);
        if let Some((u, s, vt)) = try_svd(&(a * &h)) {
            if consider(u, s, vt * &h) {
                return best.expect("just set");
            }
        }
        // H A = (H U) … ⇒ U_A = H U_HA.
        let h = reflection(m, k);
        if let Some((u, s, vt)) = try_svd(&(&h * a)) {
            if consider(&h * u, s, vt) {
                return best.expect("just set");
            }
        }
    }
    best.unwrap_or_else(|| {
        let k = m.min(n);
        CheckedSvd {
            u: DMatrix::zeros(m, k),
            s: DVector::zeros(k),
            vt: DMatrix::zeros(k, n),
            residual: f64::INFINITY,
        }
    })
}

#[cfg(test)]
mod tests {
    use nalgebra::DMatrix;

    /// Pseudo-random entries in [−1, 1), some exactly zero (a deterministic LCG:
    /// no test dependency).
    fn lcg_matrix(r: usize, c: usize, seed: u64, zeros: bool) -> DMatrix<f64> {
        let mut x = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        DMatrix::from_fn(r, c, |_, _| {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let v = ((x >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0;
            if zeros && (x >> 60) < 6 {
                0.0
            } else {
                v
            }
        })
    }

    #[test]
    fn both_builds_of_the_product_kernel_give_the_same_bits() {
        for (m, k, n, seed) in [(20, 20, 20, 1), (15, 6, 20, 2), (6, 15, 6, 3), (1, 7, 3, 4)] {
            let a = lcg_matrix(m, k, seed, false);
            let b = lcg_matrix(k, n, seed + 10, true);
            let c0 = lcg_matrix(m, n, seed + 20, false);
            let mut generic = c0.clone();
            super::skip_zeros_kernel(
                generic.as_mut_slice(),
                a.as_slice(),
                b.as_slice(),
                m,
                k,
                -0.75,
                0.5,
            );
            let mut dispatched = c0.clone();
            super::gemm(&mut dispatched, -0.75, &a, &b, 0.5);
            assert_eq!(generic, dispatched, "{m}×{k}·{k}×{n}");
            let expected = (&a * &b) * -0.75 + &c0 * 0.5;
            assert!((&generic - expected).amax() < 1e-12);
        }
    }

    #[test]
    fn triangular_solves_equal_nalgebra_bit_for_bit() {
        for (n, k, seed) in [(20, 20, 5), (15, 6, 6), (1, 3, 7), (6, 1, 8)] {
            // An SPD matrix and its Cholesky factor.
            let r = lcg_matrix(n, n, seed, false);
            let spd = &r * r.transpose() + DMatrix::identity(n, n) * n as f64;
            let l = nalgebra::Cholesky::new(spd.clone()).unwrap().unpack();
            let b = lcg_matrix(n, k, seed + 1, true);
            let mut ours = b.clone();
            super::triangular_solve_in_place(&l, &mut ours, true);
            let mut theirs = b.clone();
            assert!(l.solve_lower_triangular_mut(&mut theirs));
            assert_eq!(ours, theirs, "lower, n = {n}");
            let u = l.transpose();
            super::triangular_solve_in_place(&u, &mut ours, false);
            assert!(u.solve_upper_triangular_mut(&mut theirs));
            assert_eq!(ours, theirs, "upper, n = {n}");
            // And it solved spd · x = b.
            assert!((&spd * &ours - &b).amax() < 1e-10);
            // The generic build too.
            let mut generic = b.clone();
            super::triangular_kernel(l.as_slice(), generic.as_mut_slice(), n, true);
            super::triangular_kernel(u.as_slice(), generic.as_mut_slice(), n, false);
            assert_eq!(generic, ours);
        }
    }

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

    /// The column-axpy sweep the blocked kernel replaced: its bits are the
    /// reference (stored results, recordings and replays did not change).
    fn axpy_sweep(
        ov: &mut [f64],
        av: &[f64],
        bv: &[f64],
        m: usize,
        k: usize,
        alpha: f64,
        beta: f64,
    ) {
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
    }

    #[test]
    fn register_blocked_kernel_gives_the_axpy_sweeps_bits() {
        let mut seed = 100;
        for m in [1, 3, 4, 5, 6, 15, 16, 17, 20, 21, 36, 40] {
            for (k, n) in [(1, 1), (6, 20), (20, 20), (15, 6), (9, 3)] {
                for (alpha, beta) in [(1.0, 0.0), (-1.0, 1.0), (0.37, -2.5)] {
                    seed += 1;
                    let a = lcg_matrix(m, k, seed, false);
                    let b = lcg_matrix(k, n, seed + 7, true);
                    let c0 = lcg_matrix(m, n, seed + 13, false);
                    let mut want = c0.clone();
                    axpy_sweep(
                        want.as_mut_slice(),
                        a.as_slice(),
                        b.as_slice(),
                        m,
                        k,
                        alpha,
                        beta,
                    );
                    let mut got = c0.clone();
                    super::skip_zeros_kernel(
                        got.as_mut_slice(),
                        a.as_slice(),
                        b.as_slice(),
                        m,
                        k,
                        alpha,
                        beta,
                    );
                    assert_eq!(got, want, "{m}×{k}·{k}×{n} α {alpha} β {beta}");
                    let mut dispatched = c0.clone();
                    super::gemm(&mut dispatched, alpha, &a, &b, beta);
                    assert_eq!(dispatched, want, "dispatched {m}×{k}·{k}×{n}");
                }
            }
        }
    }

    #[test]
    fn blocked_triangular_kernel_gives_the_column_sweeps_bits() {
        for n in [1, 2, 5, 6, 7, 8, 9, 15, 16, 17, 20, 24, 31, 64, 70] {
            for k in [1, 6, 20] {
                let r = lcg_matrix(n, n, n as u64 * 31 + k as u64, false);
                let spd = &r * r.transpose() + DMatrix::identity(n, n) * n as f64;
                let l = nalgebra::Cholesky::new(spd).unwrap().unpack();
                let u = l.transpose();
                let dense = lcg_matrix(n, k, n as u64 + 5, true);
                // And right-hand sides that are zero outside a window of rows
                // (J's columns), some windows empty.
                let windowed = DMatrix::from_fn(n, k, |i, j| {
                    let (lo, len) = ((j * 3) % n.max(1), 1 + j % 4);
                    if j % 5 == 4 || i < lo || i >= lo + len {
                        if j % 2 == 0 {
                            0.0
                        } else {
                            -0.0
                        }
                    } else {
                        dense[(i, j)]
                    }
                });
                for ((t, lower), b) in [(&l, true), (&u, false)]
                    .into_iter()
                    .flat_map(|tl| [(tl, &dense), (tl, &windowed)])
                {
                    let mut want = b.clone();
                    // The one-column sweep (the kernel before the lanes) on each
                    // right-hand side.
                    for bc in want.as_mut_slice().chunks_exact_mut(n) {
                        super::column_sweep(t.as_slice(), bc, n, lower);
                    }
                    let mut got = b.clone();
                    super::triangular_kernel(t.as_slice(), got.as_mut_slice(), n, lower);
                    assert_eq!(got, want, "n {n} k {k} lower {lower}");
                    let mut dispatched = b.clone();
                    super::triangular_solve_in_place(t, &mut dispatched, lower);
                    assert_eq!(dispatched, want, "dispatched n {n} k {k} lower {lower}");
                }
            }
        }
    }
}
