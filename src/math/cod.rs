//! Orthonormal bases of the range, the row space and the null space of a matrix of
//! known rank, from a complete orthogonal decomposition, in place.
//!
//! For an m × n matrix A of numerical rank r:
//!
//! 1. Householder QR with column pivoting, stopped after r steps:
//!    A Π = Q [R₁₁ R₁₂; 0 R₂₂], with ‖R₂₂‖_F what the r steps leave behind;
//! 2. Householder QR of [R₁₁ R₁₂]ᵀ = Z [T; 0] (n × r).
//!
//! Then Q's first r columns are a basis of R(A), Π Z's first r columns of the row
//! space N(A)^⊥ and its last n − r columns of N(A), each orthonormal to rounding;
//! they are exact for A − Q₂ R₂₂ Πᵀ, a matrix within ‖R₂₂‖_F of A. Column pivoting
//! reveals the rank of the matrices it meets here (products of stiffness-weighted
//! maps); the caller checks ‖R₂₂‖_F against its rank tolerance and takes an SVD
//! where it is not small. It costs a few Householder sweeps where an SVD with both
//! factors iterates, and the buffers are sized once.

use nalgebra::DMatrix;

/// Buffers of [`Cod::bases`] for an m × n matrix.
///
/// The sweeps run on row-major copies whose rows are padded to a multiple of
/// four columns, a reflector applied to four columns at a time in the lanes of
/// one register (two registers at a time): column j's dot product, update and
/// squared norm take the same operations in the same order as a
/// column-at-a-time sweep (`apply` and `dot` here), so the same bits, but four
/// columns share every instruction and every chain of additions runs beside
/// others.
#[derive(Debug, Clone)]
pub struct Cod {
    m: usize,
    n: usize,
    /// A, row-major (m × `np`, np = n rounded up to the lanes; padding zero).
    a: Vec<f64>,
    np: usize,
    perm: Vec<usize>,
    tau: Vec<f64>,
    /// v[1..] of the first QR's reflectors: reflector k in column k (m rows,
    /// from row k + 1).
    v: Vec<f64>,
    /// Squared norms of the trailing part of each column (np).
    norms: Vec<f64>,
    /// A pivot column gathered for its reflector (max(m, n)).
    x: Vec<f64>,
    /// Q's first r columns, row-major (m × `sp`, sp = min(m, n) rounded up).
    e: Vec<f64>,
    /// W = [R₁₁ R₁₂]ᵀ and then its R, row-major (n × sp).
    w: Vec<f64>,
    sp: usize,
    tau_w: Vec<f64>,
    /// The compact WY form Z = I − V T Vᵀ of the second QR's reflectors:
    /// V (n × r), Vᵀ, T (r × r upper triangular), Π V, Π V T and a column of
    /// Vᵀ vᵢ.
    wy_v: Vec<f64>,
    wy_vt: Vec<f64>,
    wy_t: Vec<f64>,
    wy_vp: Vec<f64>,
    wy_y: Vec<f64>,
    wy_s: Vec<f64>,
}

/// Columns per register in [`Cod`]'s sweeps (f64 lanes of AVX2).
const LANES: usize = 4;

/// Calls `$body` compiled for AVX2 when the CPU has it (four lanes for the dot
/// products' four partial sums and the axpys instead of SSE2's two), else as
/// compiled. AVX2 alone, not FMA: the same operations in the same order, so the
/// same bits on every CPU. What `$body` calls is `#[inline(always)]`, so the
/// whole sweep is compiled in the AVX2 context.
macro_rules! with_avx2 {
    (($($arg:ident : $ty:ty = $val:expr),*) -> $ret:ty $body:block) => {{
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2")]
        unsafe fn avx2($($arg: $ty),*) -> $ret $body
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (checked just above).
            #[allow(unused_unsafe)]
            return unsafe { avx2($($val),*) };
        }
        #[inline(always)]
        fn plain($($arg: $ty),*) -> $ret $body
        plain($($val),*)
    }};
}

/// A Householder reflector H = I − τ v vᵀ with v₀ = 1 that maps x to β e₁
/// (LAPACK's `dlarfg`): overwrites x[1..] with v[1..], returns (β, τ).
#[inline(always)]
fn reflector(x: &mut [f64]) -> (f64, f64) {
    let alpha = x[0];
    let tail = dot(&x[1..], &x[1..]);
    if tail == 0.0 {
        return (alpha, 0.0);
    }
    let norm = (alpha * alpha + tail).sqrt();
    let beta = if alpha > 0.0 { -norm } else { norm };
    let scale = 1.0 / (alpha - beta);
    for v in &mut x[1..] {
        *v *= scale;
    }
    (beta, (beta - alpha) / beta)
}

/// x · y in four interleaved partial sums (independent chains the CPU overlaps).
#[inline(always)]
fn dot(x: &[f64], y: &[f64]) -> f64 {
    let mut acc = [0.0; 4];
    let (xc, yc) = (x.chunks_exact(4), y.chunks_exact(4));
    let tail: f64 = xc
        .remainder()
        .iter()
        .zip(yc.remainder())
        .map(|(a, b)| a * b)
        .sum();
    for (a, b) in xc.zip(yc) {
        for k in 0..4 {
            acc[k] += a[k] * b[k];
        }
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// Applies H = I − τ v vᵀ (v₀ = 1, v[1..] = `v`) to `col`.
#[inline(always)]
fn apply(v: &[f64], tau: f64, col: &mut [f64]) {
    if tau == 0.0 {
        return;
    }
    let s = tau * (col[0] + dot(&col[1..], v));
    col[0] -= s;
    for (c, vi) in col[1..].iter_mut().zip(v) {
        *c -= s * vi;
    }
}

impl Cod {
    /// Buffers for an m × n matrix.
    pub fn new(m: usize, n: usize) -> Self {
        let s = m.min(n);
        let (np, sp) = (n.div_ceil(LANES) * LANES, s.div_ceil(LANES) * LANES);
        Cod {
            m,
            n,
            a: vec![0.0; m * np],
            np,
            perm: (0..n).collect(),
            tau: vec![0.0; s],
            v: vec![0.0; m * s],
            norms: vec![0.0; np],
            x: vec![0.0; m.max(n)],
            e: vec![0.0; m * sp],
            w: vec![0.0; n * sp],
            sp,
            tau_w: vec![0.0; s],
            wy_v: vec![0.0; n * s],
            wy_vt: vec![0.0; n * s],
            wy_t: vec![0.0; s * s],
            wy_vp: vec![0.0; n * s],
            wy_y: vec![0.0; n * s],
            wy_s: vec![0.0; s],
        }
    }

    /// Writes orthonormal bases of R(`a`) into the first `rank` columns of `range`
    /// (m rows), of N(`a`)^⊥ into the first `rank` columns of `corange` and of
    /// N(`a`) into the first n − `rank` columns of `null` (n rows each), and returns
    /// ‖R₂₂‖_F, the norm of what the bases leave out of `a` (0 for `rank` =
    /// min(m, n)). `None`, with the outputs unspecified, when a pivot column
    /// vanishes before `rank` steps (the rank is lower than claimed).
    ///
    /// # Panics
    /// Shapes other than those of [`Cod::new`], or `rank` > min(m, n) (programming
    /// errors).
    ///
    /// # Performance
    /// No allocation.
    pub fn bases(
        &mut self,
        a: &DMatrix<f64>,
        rank: usize,
        range: &mut DMatrix<f64>,
        corange: &mut DMatrix<f64>,
        null: &mut DMatrix<f64>,
    ) -> Option<f64> {
        self.decompose(a, Stop::Rank(rank), (range, corange, null))
            .map(|(_, residual)| residual)
    }

    /// [`bases`](Self::bases) with the rank that column pivoting reveals: the
    /// pivoting stops at the first step r whose trailing block has ‖R₂₂‖_F ≤ `tol`.
    /// Returns r and ‖R₂₂‖_F; the singular values of the r × r
    /// [`triangular_factor`](Self::triangular_factor) are then those of A up to
    /// ‖R₂₂‖_F (Weyl) and rounding, which is how a caller confirms r as A's rank
    /// at `tol`. `None` as for [`bases`](Self::bases).
    ///
    /// # Performance
    /// No allocation.
    pub fn bases_to_tolerance(
        &mut self,
        a: &DMatrix<f64>,
        tol: f64,
        range: &mut DMatrix<f64>,
        corange: &mut DMatrix<f64>,
        null: &mut DMatrix<f64>,
    ) -> Option<(usize, f64)> {
        self.decompose(a, Stop::Tolerance(tol), (range, corange, null))
    }

    /// Copies the r × r upper triangular T of the last decomposition's second QR
    /// ([R₁₁ R₁₂]ᵀ = Z [T; 0], so [R₁₁ R₁₂] = Tᵀ Z₁ᵀ has T's singular values) into
    /// `out` (r × r column-major, the strict lower triangle zero).
    ///
    /// # Panics
    /// `out` shorter than r² or r above the last decomposition's steps is not
    /// checked beyond the slice bounds (a programming error).
    pub fn triangular_factor(&self, r: usize, out: &mut [f64]) {
        let sp = self.sp;
        for (j, col) in out[..r * r].chunks_exact_mut(r).enumerate() {
            for (i, x) in col.iter_mut().enumerate() {
                *x = if i <= j { self.w[i * sp + j] } else { 0.0 };
            }
        }
    }

    fn decompose(&mut self, a: &DMatrix<f64>, stop: Stop, out: Bases<'_>) -> Option<(usize, f64)> {
        with_avx2!((cod: &mut Cod = self, a: &DMatrix<f64> = a, stop: Stop = stop,
            out: Bases<'_> = out) -> Option<(usize, f64)> {
            cod.bases_impl(a, stop, out)
        })
    }

    #[inline(always)]
    fn bases_impl(
        &mut self,
        a: &DMatrix<f64>,
        stop: Stop,
        (range, corange, null): Bases<'_>,
    ) -> Option<(usize, f64)> {
        let (m, n) = a.shape();
        assert_eq!((self.m, self.n), (m, n), "Cod: shape");
        let steps = match stop {
            Stop::Rank(rank) => rank,
            Stop::Tolerance(_) => m.min(n),
        };
        assert!(steps <= m.min(n), "Cod: rank {steps} of a {m} × {n} matrix");
        assert!(range.nrows() == m && range.ncols() >= steps, "Cod: range");
        assert!(
            corange.nrows() == n && corange.ncols() >= steps,
            "Cod: corange"
        );
        assert!(null.nrows() == n && null.ncols() >= n - steps, "Cod: null");
        let (np, sp) = (self.np, self.sp);
        // Row-major A; the padding columns stay zero (every sweep maps a zero
        // column to itself).
        for (j, col) in a.as_slice().chunks_exact(m).enumerate() {
            for (i, &x) in col.iter().enumerate() {
                self.a[i * np + j] = x;
            }
        }
        for (k, p) in self.perm.iter_mut().enumerate() {
            *p = k;
        }
        // 1. r steps of QR with column pivoting. The squared norms of the
        // columns' trailing parts (rows k..m at step k) come from the update of
        // the step before, or from a pass of their own.
        let am = &mut self.a[..];
        let mut fresh = false;
        let mut rank = steps;
        for k in 0..steps {
            if !fresh {
                column_norms(am, np, k, m - k, lane_start(k), &mut self.norms);
            }
            let (mut best, mut best_norm) = (k, -1.0);
            for (j, &c) in self.norms.iter().enumerate().take(n).skip(k) {
                if c > best_norm {
                    (best, best_norm) = (j, c);
                }
            }
            // The trailing block's norm is at least its largest column's (a
            // floating-point sum of nonnegative terms is at least each term), so
            // it is summed only where that column is below the tolerance.
            if let Stop::Tolerance(tol) = stop {
                #[allow(clippy::neg_cmp_op_on_partial_ord)]
                if !(best_norm.sqrt() > tol) {
                    let trailing: f64 = self.norms[k..n].iter().fold(0.0, |t, &c| t + c);
                    if trailing.sqrt() <= tol {
                        rank = k;
                        break;
                    }
                }
            }
            // Negated so that NaN also stops.
            #[allow(clippy::neg_cmp_op_on_partial_ord)]
            if !(best_norm > 0.0) {
                return None;
            }
            if best != k {
                for row in am.chunks_exact_mut(np) {
                    row.swap(k, best);
                }
                self.perm.swap(k, best);
            }
            let x = &mut self.x[..m - k];
            for (i, xi) in x.iter_mut().enumerate() {
                *xi = am[(k + i) * np + k];
            }
            let (beta, tau) = reflector(x);
            self.tau[k] = tau;
            self.v[k * m + k + 1..(k + 1) * m].copy_from_slice(&x[1..]);
            fresh = tau != 0.0;
            if fresh {
                let norms = Some(&mut self.norms[..]);
                reflect_lanes(am, np, k, &x[1..], tau, lane_start(k + 1)..np, norms);
            }
            am[k * np + k] = beta;
        }
        // The norms are those of step `rank` unless the last step left its
        // columns as they were.
        if rank == steps && !fresh {
            column_norms(am, np, rank, m - rank, lane_start(rank), &mut self.norms);
        }
        let residual: f64 = self.norms[rank..n].iter().sum();
        // Q's first r columns: H₀ ⋯ H_{r−1} [I; 0] (reflector k leaves the
        // columns before k at their unit vectors). Here and in W the columns
        // from r on are zero and stay zero under the reflections: the sweeps
        // stop at the register that holds column r − 1.
        let lanes_end = rank.div_ceil(LANES) * LANES;
        {
            let e = &mut self.e[..];
            e.fill(0.0);
            for c in 0..rank {
                e[c * sp + c] = 1.0;
            }
            for k in (0..rank).rev() {
                let tau = self.tau[k];
                if tau != 0.0 {
                    let v = &self.v[k * m + k + 1..(k + 1) * m];
                    reflect_lanes(e, sp, k, v, tau, lane_start(k)..lanes_end, None);
                }
            }
            let out = range.as_mut_slice();
            for c in 0..rank {
                for i in 0..m {
                    out[c * m + i] = e[i * sp + c];
                }
            }
        }
        // 2. W = [R₁₁ R₁₂]ᵀ (n × r), then its QR; Z = H'₀ ⋯ H'_{r−1} in full.
        let w = &mut self.w[..];
        w.fill(0.0);
        for (j, row) in w.chunks_exact_mut(sp).enumerate() {
            for (i, x) in row.iter_mut().enumerate().take(rank.min(j + 1)) {
                *x = self.a[i * np + j];
            }
        }
        let vm = &mut self.wy_v[..n * rank];
        for k in 0..rank {
            let x = &mut self.x[..n - k];
            for (i, xi) in x.iter_mut().enumerate() {
                *xi = w[(k + i) * sp + k];
            }
            let (beta, tau) = reflector(x);
            self.tau_w[k] = tau;
            let col = &mut vm[k * n..(k + 1) * n];
            col[..k].fill(0.0);
            col[k] = 1.0;
            col[k + 1..].copy_from_slice(&x[1..]);
            if tau != 0.0 && k + 1 < rank {
                reflect_lanes(w, sp, k, &x[1..], tau, lane_start(k + 1)..lanes_end, None);
            }
            w[k * sp + k] = beta;
        }
        // Z = H'₀ ⋯ H'_{r−1} = I − V T Vᵀ (LAPACK's `dlarft`, forward and
        // columnwise), formed by two products instead of r reflections of n
        // columns, and back from the pivoted coordinates (x = Π y, x[perm[i]] =
        // y[i]) on the way: Π Z = Π − (Π V) T Vᵀ, whose first r columns are the
        // basis of N(A)^⊥ and the others that of N(A). Permuting the rows of the
        // left factor leaves each entry's operations as they were.
        let (cr, nl) = (corange.as_mut_slice(), null.as_mut_slice());
        if rank == 0 {
            nl[..n * n].fill(0.0);
        } else {
            let r = rank;
            let vt = &mut self.wy_vt[..r * n];
            for (i, col) in vt.chunks_exact_mut(r).enumerate() {
                for (k, x) in col.iter_mut().enumerate() {
                    *x = vm[k * n + i];
                }
            }
            // T[..i, i] = −τᵢ T[..i, ..i] V[:, ..i]ᵀ vᵢ, T[i, i] = τᵢ.
            let t = &mut self.wy_t[..r * r];
            t.fill(0.0);
            let sv = &mut self.wy_s[..r];
            for i in 0..r {
                let tau = self.tau_w[i];
                // vᵢ is zero above row i.
                for (j, x) in sv.iter_mut().enumerate().take(i) {
                    *x = dot(&vm[j * n + i..(j + 1) * n], &vm[i * n + i..(i + 1) * n]);
                }
                for row in 0..i {
                    let acc: f64 = (row..i).map(|j| t[j * r + row] * sv[j]).sum();
                    t[i * r + row] = -tau * acc;
                }
                t[i * r + i] = tau;
            }
            let vp = &mut self.wy_vp[..n * r];
            for (src, dst) in vm.chunks_exact(n).zip(vp.chunks_exact_mut(n)) {
                for (&p, &x) in self.perm.iter().zip(src) {
                    dst[p] = x;
                }
            }
            let y = &mut self.wy_y[..n * r];
            crate::math::linalg::mul_slices(y, vp, t, (n, r), 1.0, 0.0);
            let (vt_co, vt_null) = vt.split_at(r * r);
            crate::math::linalg::mul_slices(&mut cr[..n * r], y, vt_co, (n, r), -1.0, 0.0);
            if r < n {
                let nn = &mut nl[..n * (n - r)];
                crate::math::linalg::mul_slices(nn, y, vt_null, (n, r), -1.0, 0.0);
            }
        }
        for (c, &p) in self.perm.iter().enumerate() {
            if c < rank {
                cr[c * n + p] += 1.0;
            } else {
                nl[(c - rank) * n + p] += 1.0;
            }
        }
        Some((rank, residual.sqrt()))
    }
}

/// The first lane of the register holding column `j`.
#[inline(always)]
fn lane_start(j: usize) -> usize {
    j / LANES * LANES
}

/// The squared norms of rows `r0 .. r0 + len` of the columns from `first` on of
/// the row-major `a` (row length `stride`, a multiple of [`LANES`]) into
/// `norms[first..stride]`: `Σ x²` in row order from −0, as `iter().sum()`.
#[inline(always)]
fn column_norms(a: &[f64], stride: usize, r0: usize, len: usize, first: usize, norms: &mut [f64]) {
    assert!(
        stride.is_multiple_of(LANES)
            && first.is_multiple_of(LANES)
            && (r0 + len) * stride <= a.len()
            && stride <= norms.len()
    );
    let mut g = first;
    while g < stride {
        let mut acc = [-0.0f64; LANES];
        for i in r0..r0 + len {
            // SAFETY: row i < r0 + len and g + LANES ≤ stride (both multiples of
            // LANES), so the four entries lie in `a` (asserted above).
            let x = unsafe { lanes(a, i * stride + g) };
            for l in 0..LANES {
                acc[l] += x[l] * x[l];
            }
        }
        norms[g..g + LANES].copy_from_slice(&acc);
        g += LANES;
    }
}

/// The four entries of `a` from `at`.
///
/// # Safety
/// `at + LANES ≤ a.len()`.
#[inline(always)]
unsafe fn lanes(a: &[f64], at: usize) -> [f64; LANES] {
    debug_assert!(at + LANES <= a.len());
    // SAFETY: in bounds by the caller's contract; [f64; 4] has f64's alignment
    // requirement at most, and `read_unaligned` needs none.
    unsafe { a.as_ptr().add(at).cast::<[f64; LANES]>().read_unaligned() }
}

/// Stores four entries of `a` from `at`.
///
/// # Safety
/// `at + LANES ≤ a.len()`.
#[inline(always)]
unsafe fn set_lanes(a: &mut [f64], at: usize, x: [f64; LANES]) {
    debug_assert!(at + LANES <= a.len());
    // SAFETY: as for `lanes`.
    unsafe {
        a.as_mut_ptr()
            .add(at)
            .cast::<[f64; LANES]>()
            .write_unaligned(x)
    }
}

/// Applies H = I − τ v vᵀ (v₀ = 1, v[1..] = `v`) to rows `r0 .. r0 + v.len() + 1`
/// of the columns `cols` of the row-major `a` (row length `stride`; it and both
/// ends of `cols` multiples of [`LANES`]), each column as [`apply`] would (its dot product in
/// [`dot`]'s four partial sums and tail, then the update), four columns to a
/// register. With `norms`, also writes the squared norms of the updated rows
/// after the first (`Σ x²` in row order from −0, as `iter().sum()`): the norms
/// the next pivoting step needs.
#[inline(always)]
fn reflect_lanes(
    a: &mut [f64],
    stride: usize,
    r0: usize,
    v: &[f64],
    tau: f64,
    cols: std::ops::Range<usize>,
    mut norms: Option<&mut [f64]>,
) {
    let (first, end) = (cols.start, cols.end);
    let rows = v.len() + 1;
    assert!(
        stride.is_multiple_of(LANES)
            && first.is_multiple_of(LANES)
            && end.is_multiple_of(LANES)
            && end <= stride
            && (r0 + rows) * stride <= a.len()
            && norms.as_ref().is_none_or(|n| stride <= n.len())
    );
    let mut g = first;
    // Two registers at a time while there are two: their chains of additions
    // (the partial sums, the norms) overlap.
    while g + 2 * LANES <= end {
        reflect_registers::<2>(a, stride, r0, v, tau, g, norms.as_deref_mut());
        g += 2 * LANES;
    }
    if g < end {
        reflect_registers::<1>(a, stride, r0, v, tau, g, norms);
    }
}

/// [`reflect_lanes`] on the `R` registers of columns `g .. g + R·LANES`.
#[inline(always)]
fn reflect_registers<const R: usize>(
    a: &mut [f64],
    stride: usize,
    r0: usize,
    v: &[f64],
    tau: f64,
    g: usize,
    norms: Option<&mut [f64]>,
) {
    let full = v.len() / 4;
    let at = |i: usize, k: usize| (r0 + i) * stride + g + k * LANES;
    // dot(col[1..], v): rows 1 + 4c + q into partial sum q, then the tail.
    // SAFETY (every `lanes` and `set_lanes` below): rows below r0 + v.len() + 1
    // and g + R·LANES ≤ stride, so in bounds (asserted by `reflect_lanes`).
    let mut acc = [[[0.0f64; LANES]; 4]; R];
    for c in 0..full {
        for q in 0..4 {
            let vi = v[4 * c + q];
            for (k, acck) in acc.iter_mut().enumerate() {
                let x = unsafe { lanes(a, at(1 + 4 * c + q, k)) };
                for l in 0..LANES {
                    acck[q][l] += x[l] * vi;
                }
            }
        }
    }
    let mut tail = [[-0.0f64; LANES]; R];
    for (i, &vi) in v.iter().enumerate().skip(4 * full) {
        for (k, tk) in tail.iter_mut().enumerate() {
            let x = unsafe { lanes(a, at(1 + i, k)) };
            for l in 0..LANES {
                tk[l] += x[l] * vi;
            }
        }
    }
    let mut s = [[0.0f64; LANES]; R];
    for k in 0..R {
        let mut head = unsafe { lanes(a, at(0, k)) };
        for l in 0..LANES {
            let ak = &acc[k];
            let d = (ak[0][l] + ak[1][l]) + (ak[2][l] + ak[3][l]) + tail[k][l];
            s[k][l] = tau * (head[l] + d);
            head[l] -= s[k][l];
        }
        unsafe { set_lanes(a, at(0, k), head) };
    }
    let mut sq = [[-0.0f64; LANES]; R];
    for (i, &vi) in v.iter().enumerate() {
        for k in 0..R {
            let mut x = unsafe { lanes(a, at(1 + i, k)) };
            for l in 0..LANES {
                x[l] -= s[k][l] * vi;
                sq[k][l] += x[l] * x[l];
            }
            unsafe { set_lanes(a, at(1 + i, k), x) };
        }
    }
    if let Some(n) = norms {
        for (k, sqk) in sq.iter().enumerate() {
            n[g + k * LANES..g + (k + 1) * LANES].copy_from_slice(sqk);
        }
    }
}

/// Where [`Cod`] writes the bases of R(A), N(A)^⊥ and N(A).
type Bases<'a> = (
    &'a mut DMatrix<f64>,
    &'a mut DMatrix<f64>,
    &'a mut DMatrix<f64>,
);

/// Where the column pivoting of [`Cod`] stops.
#[derive(Debug, Clone, Copy)]
enum Stop {
    /// After this many steps.
    Rank(usize),
    /// At the first step whose trailing block's Frobenius norm is at most this.
    Tolerance(f64),
}

/// The R factor of the Householder QR of a tall m × k matrix (k ≤ m), whose
/// singular values are the matrix's (to a few ulps of its largest: Householder
/// QR is backward stable).
#[derive(Debug, Clone)]
pub struct HouseholderQr {
    /// On and above the diagonal, R; below, the reflectors' v[1..].
    v: DMatrix<f64>,
}

impl HouseholderQr {
    /// Buffers for an m × k matrix.
    pub fn new(m: usize, k: usize) -> Self {
        assert!(k <= m, "HouseholderQr: {m} × {k} is not tall");
        HouseholderQr {
            v: DMatrix::zeros(m, k),
        }
    }

    /// Factors `a` (m × k, the shape of [`HouseholderQr::new`]).
    ///
    /// # Performance
    /// No allocation.
    pub fn factor(&mut self, a: &DMatrix<f64>) {
        with_avx2!((qr: &mut HouseholderQr = self, a: &DMatrix<f64> = a) -> () {
            qr.factor_impl(a)
        })
    }

    #[inline(always)]
    fn factor_impl(&mut self, a: &DMatrix<f64>) {
        assert_eq!(a.shape(), self.v.shape(), "HouseholderQr: shape");
        let (m, kk) = a.shape();
        self.v.as_mut_slice().copy_from_slice(a.as_slice());
        let w = self.v.as_mut_slice();
        for k in 0..kk {
            let (head, rest) = w.split_at_mut((k + 1) * m);
            let pivot = &mut head[k * m + k..];
            let (beta, tau) = reflector(pivot);
            pivot[0] = beta;
            let v = &pivot[1..];
            for col in rest.chunks_exact_mut(m) {
                apply(v, tau, &mut col[k..]);
            }
        }
    }

    /// Writes the k × k upper triangular factor R (column-major, zeros below the
    /// diagonal) of the last [`factor`](Self::factor) into `r` (k²).
    pub fn r(&self, r: &mut [f64]) {
        let (m, k) = self.v.shape();
        assert_eq!(r.len(), k * k, "HouseholderQr: R is {k} × {k}");
        let w = self.v.as_slice();
        for (j, col) in r.chunks_exact_mut(k).enumerate() {
            col[..=j].copy_from_slice(&w[j * m..j * m + j + 1]);
            col[j + 1..].fill(0.0);
        }
    }
}

/// Householder bidiagonalisation (Golub–Kahan) of the m × n column-major matrix
/// `a` (m ≥ n), in place: writes the diagonal into `d` (n) and the superdiagonal
/// into `e` (n − 1) of an upper bidiagonal B = U₁ᵀ a V₁, whose singular values
/// are those of `a` (backward stable: exactly those of a matrix within a few
/// ε‖a‖ of it). `v` (n) and `s` (m) are scratch.
///
/// # Panics
/// Slices of other lengths, or m < n (programming errors).
///
/// # Performance
/// No allocation.
pub fn bidiagonalize(
    a: &mut [f64],
    shape: (usize, usize),
    d: &mut [f64],
    e: &mut [f64],
    v: &mut [f64],
    s: &mut [f64],
) {
    with_avx2!((a: &mut [f64] = a, shape: (usize, usize) = shape, d: &mut [f64] = d,
        e: &mut [f64] = e, v: &mut [f64] = v, s: &mut [f64] = s) -> () {
        bidiagonalize_impl(a, shape, d, e, v, s)
    })
}

#[inline(always)]
fn bidiagonalize_impl(
    a: &mut [f64],
    (m, n): (usize, usize),
    d: &mut [f64],
    e: &mut [f64],
    v: &mut [f64],
    s: &mut [f64],
) {
    assert!(m >= n && a.len() == m * n && d.len() == n && e.len() + 1 >= n);
    assert!(v.len() >= n && s.len() >= m);
    for k in 0..n {
        // Left reflector: column k, rows k..m, applied to the columns after it.
        let (head, rest) = a.split_at_mut((k + 1) * m);
        let col = &mut head[k * m + k..];
        let (beta, tau) = reflector(col);
        for c in rest.chunks_exact_mut(m) {
            apply(&col[1..], tau, &mut c[k..]);
        }
        d[k] = beta;
        if k + 1 == n {
            break;
        }
        // Right reflector: row k over columns k+1..n, applied to rows k+1..m a
        // column at a time: s = A v, then A −= τ s vᵀ.
        let w = n - k - 1;
        for (j, x) in v[..w].iter_mut().enumerate() {
            *x = a[(k + 1 + j) * m + k];
        }
        let (beta, tau) = reflector(&mut v[..w]);
        e[k] = beta;
        if tau == 0.0 {
            continue;
        }
        v[0] = 1.0;
        let (r0, len) = (k + 1, m - k - 1);
        let acc = &mut s[..len];
        acc.fill(0.0);
        for (j, &vj) in v[..w].iter().enumerate() {
            let c = &a[(k + 1 + j) * m + r0..(k + 1 + j) * m + r0 + len];
            for (x, y) in acc.iter_mut().zip(c) {
                *x += vj * y;
            }
        }
        for (j, &vj) in v[..w].iter().enumerate() {
            let c = &mut a[(k + 1 + j) * m + r0..(k + 1 + j) * m + r0 + len];
            for (x, y) in c.iter_mut().zip(acc.iter()) {
                *x -= tau * vj * y;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rnd(r: usize, c: usize, seed: u64) -> DMatrix<f64> {
        let mut s = seed;
        DMatrix::from_fn(r, c, |_, _| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        })
    }

    fn orthonormal(b: &DMatrix<f64>) -> f64 {
        (b.transpose() * b - DMatrix::identity(b.ncols(), b.ncols())).amax()
    }

    #[test]
    fn bases_of_a_low_rank_matrix_span_its_subspaces() {
        for (m, n, r, seed) in [
            (15, 20, 9, 1),
            (9, 4, 3, 2),
            (20, 15, 15, 3),
            (6, 6, 6, 4),
            (24, 24, 10, 5),
        ] {
            let a = rnd(m, r, seed) * rnd(r, n, seed + 100);
            let mut cod = Cod::new(m, n);
            let (mut range, mut corange, mut null) = (
                DMatrix::zeros(m, m.min(n)),
                DMatrix::zeros(n, n),
                DMatrix::zeros(n, n),
            );
            let res = cod
                .bases(&a, r, &mut range, &mut corange, &mut null)
                .unwrap();
            let scale = a.norm();
            assert!(res < 1e-13 * scale, "{m}×{n} rank {r}: R22 {res}");
            let (e, v, nb) = (
                range.columns(0, r).into_owned(),
                corange.columns(0, r).into_owned(),
                null.columns(0, n - r).into_owned(),
            );
            assert!(orthonormal(&e) < 1e-14 && orthonormal(&v) < 1e-14 && orthonormal(&nb) < 1e-14);
            // A = E Eᵀ A = A V Vᵀ, A N = 0, and [V N] is square orthogonal.
            assert!((&e * e.transpose() * &a - &a).amax() < 1e-13 * scale);
            assert!((&a * &v * v.transpose() - &a).amax() < 1e-13 * scale);
            assert!((&a * &nb).amax() < 1e-13 * scale);
            assert!((v.transpose() * &nb).amax() < 1e-14);
        }
    }

    #[test]
    fn householder_r_has_the_gram_matrix_of_the_input() {
        for (m, k, seed) in [(24, 6, 21), (9, 6, 22), (6, 6, 23)] {
            let a = rnd(m, k, seed);
            let mut qr = HouseholderQr::new(m, k);
            qr.factor(&a);
            let mut r = vec![0.0; k * k];
            qr.r(&mut r);
            let r = DMatrix::from_column_slice(k, k, &r);
            assert!((r.transpose() * &r - a.transpose() * &a).amax() < 1e-13);
            assert!((0..k).all(|j| (j + 1..k).all(|i| r[(i, j)] == 0.0)));
        }
    }

    #[test]
    fn the_residual_is_what_a_lower_rank_leaves_out() {
        let a = rnd(8, 2, 7) * rnd(2, 5, 8);
        let mut cod = Cod::new(8, 5);
        let (mut range, mut corange, mut null) = (
            DMatrix::zeros(8, 5),
            DMatrix::zeros(5, 5),
            DMatrix::zeros(5, 5),
        );
        // Rank 1 of a rank-2 matrix leaves at least σ₂ behind (and at most √n σ₂
        // for a pivoting that reveals the rank).
        let res = cod
            .bases(&a, 1, &mut range, &mut corange, &mut null)
            .unwrap();
        let mut s: Vec<f64> = a
            .clone()
            .svd(false, false)
            .singular_values
            .iter()
            .copied()
            .collect();
        s.sort_by(|x, y| y.total_cmp(x));
        assert!(
            res >= s[1] * (1.0 - 1e-12) && res <= 5f64.sqrt() * s[1],
            "residual {res}, σ₂ {}",
            s[1]
        );
        // A zero matrix has no pivot.
        assert!(cod
            .bases(
                &DMatrix::zeros(8, 5),
                1,
                &mut range,
                &mut corange,
                &mut null
            )
            .is_none());
    }
}
