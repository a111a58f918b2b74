//! Subspaces of the quasi-static model: controllable internal forces R(P),
//! rigid-body motions N(P), and SynGrasp's `SGgraspAnalysis` (E, N(J), N(Jᵀ)).

use nalgebra::{DMatrix, DMatrixView, SMatrix, SVD};

/// Relative rank tolerance, times machine epsilon.
///
/// P is a product of several stiffness-weighted inverses (G Kc Gᵀ, Uq + Kq,
/// Z + Kz); its "zero" singular values carry the round-off of all of them,
/// around 1e-13 · ‖P‖ in the reference cases, far above the LAPACK/Octave default
/// `max(m, n) · ε · σ_max`, which therefore counts spurious internal forces. A
/// threshold of `1e6 · ε · ‖P‖_F` (SynGrasp's own choice for the reference data)
/// scales with P and sits between round-off and the smallest physical singular
/// value (≥ 1e-6 · ‖P‖ for any grasp whose stiffness ratios stay below 1e6).
pub const RANK_TOL_FACTOR: f64 = 1e6;

/// Absolute rank tolerance for `m`: `1e6 · ε · ‖m‖_F`.
pub fn rank_tolerance(m: &DMatrix<f64>) -> f64 {
    RANK_TOL_FACTOR * f64::EPSILON * m.norm()
}

/// Full singular value decomposition data of a matrix: left singular vectors of
/// its nonzero singular values and a complete set of right singular vectors.
#[derive(Debug, Clone)]
pub struct RangeNull {
    /// Orthonormal basis of the range (m × r).
    pub range: DMatrix<f64>,
    /// Orthonormal basis of the row space, N(m)^⊥ (n × r).
    pub corange: DMatrix<f64>,
    /// Orthonormal basis of the null space (n × (n − r)).
    pub null: DMatrix<f64>,
    /// Numerical rank r.
    pub rank: usize,
    /// Singular values, descending.
    pub singular_values: Vec<f64>,
}

/// Range and null space of `m` with the tolerance `tol`: the rank is
/// [`numerical_rank`], the bases are singular vectors of the `rank` largest
/// singular values.
///
/// A wide matrix is padded with zero rows, so that the decomposition yields a
/// complete basis of Rⁿ and the null space is exact.
pub fn range_null(m: &DMatrix<f64>, tol: f64) -> RangeNull {
    let (rows, cols) = m.shape();
    if rows == 0 || cols == 0 {
        return RangeNull {
            range: DMatrix::zeros(rows, 0),
            corange: DMatrix::zeros(cols, 0),
            null: DMatrix::identity(cols, cols),
            rank: 0,
            singular_values: vec![],
        };
    }
    let padded_rows = rows.max(cols);
    let mut a = DMatrix::zeros(padded_rows, cols);
    a.view_mut((0, 0), (rows, cols)).copy_from(m);
    let svd = crate::math::linalg::checked_svd(&a);
    let (u, vt) = (&svd.u, &svd.vt);
    // nalgebra returns singular values unordered: sort descending.
    let mut order: Vec<usize> = (0..svd.s.len()).collect();
    order.sort_unstable_by(|&i, &k| svd.s[k].total_cmp(&svd.s[i]));
    let sv: Vec<f64> = order.iter().map(|&i| svd.s[i]).collect();
    let rank = numerical_rank(m, tol);
    let mut range = DMatrix::zeros(rows, rank);
    for (c, &i) in order.iter().take(rank).enumerate() {
        range.column_mut(c).copy_from(&u.column(i).rows(0, rows));
    }
    let mut corange = DMatrix::zeros(cols, rank);
    for (c, &i) in order.iter().take(rank).enumerate() {
        corange.column_mut(c).copy_from(&vt.row(i).transpose());
    }
    let mut null = DMatrix::zeros(cols, cols - rank);
    for (c, &i) in order.iter().skip(rank).enumerate() {
        null.column_mut(c).copy_from(&vt.row(i).transpose());
    }
    RangeNull {
        range,
        corange,
        null,
        rank,
        singular_values: sv,
    }
}

/// Numerical rank of `m`: the number of its singular values above `tol`.
///
/// Counted without computing the singular values: a Householder
/// bidiagonalisation B of `m` (backward stable: the singular values of B are
/// those of `m` up to a few ε·‖m‖), then a Sturm count of the Golub–Kahan form of
/// B, the 2k × 2k symmetric tridiagonal matrix with zero diagonal and off-diagonal
/// (d₁, e₁, d₂, …, d_k) whose eigenvalues are ±σᵢ (Demmel & Kahan 1990, Fernando
/// 1998). This is the one definition of rank in this module: it does not depend on
/// nalgebra's implicit-shift QR iteration, whose singular values are sometimes
/// wrong (dimforge/nalgebra#1172), and costs about a tenth of a full SVD.
/// Allocates its buffers (see [`ControllableSubspaces::update_rank`] for the
/// allocation-free path).
pub fn numerical_rank(m: &DMatrix<f64>, tol: f64) -> usize {
    RankCount::new(m.nrows(), m.ncols()).count(m, tol)
}

/// Buffers of the rank count of one matrix shape: the bidiagonalisation of the
/// tall orientation (`m` or its transpose) and its scratch.
#[derive(Debug, Clone)]
struct RankCount {
    work: Vec<f64>,
    /// The inverse of a triangular factor (short²).
    inv: Vec<f64>,
    d: Vec<f64>,
    e: Vec<f64>,
    v: Vec<f64>,
    s: Vec<f64>,
}

impl RankCount {
    fn new(rows: usize, cols: usize) -> Self {
        let (tall, short) = (rows.max(cols), rows.min(cols));
        RankCount {
            work: vec![0.0; tall * short],
            inv: vec![0.0; short * short],
            d: vec![0.0; short],
            e: vec![0.0; short.saturating_sub(1)],
            v: vec![0.0; short],
            s: vec![0.0; tall],
        }
    }

    /// The numbers of singular values above each of `tols` of the r × r
    /// triangular factor of `cod`'s last decomposition
    /// ([`crate::math::cod::Cod::triangular_factor`]; r at most the short side of
    /// this counter's shape). No allocation.
    fn count_triangular<const K: usize>(
        &mut self,
        cod: &crate::math::cod::Cod,
        r: usize,
        tols: [f64; K],
    ) -> [usize; K] {
        let mut out = [0; K];
        if r == 0 {
            return out;
        }
        let t = &mut self.work[..r * r];
        cod.triangular_factor(r, t);
        let scale = t.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        // Negated so that NaN counts as rank 0.
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        if !(scale > 0.0) {
            return out;
        }
        let inv = 1.0 / scale;
        t.iter_mut().for_each(|x| *x *= inv);
        crate::math::cod::bidiagonalize(
            t,
            (r, r),
            &mut self.d[..r],
            &mut self.e[..r - 1],
            &mut self.v[..r],
            &mut self.s[..r],
        );
        for (n, tol) in out.iter_mut().zip(tols) {
            *n = count_above(&self.d[..r], &self.e[..r - 1], tol / scale);
        }
        out
    }

    /// Whether every singular value of the r × r triangular factor T of `cod`'s
    /// last decomposition is provably above `x`, by enough that
    /// [`count_triangular`](Self::count_triangular) counts r at `x` too: σ_min(T)
    /// ≥ 1/‖T⁻¹‖_F, with T⁻¹ from back substitution (about r³/6 multiply-adds
    /// where the count takes a bidiagonalisation). The computed inverse is
    /// within c·r·ε·‖T‖_F·‖T⁻¹‖_F of its norm (Higham, *Accuracy and Stability*,
    /// §8.3), accepted here only while that is below half; the count's own
    /// rounding (its bidiagonal form is exact for a T within a few r²·ε·‖T‖ of
    /// it) is added to `x`. `false` decides nothing. No allocation.
    fn triangular_clearly_above(&mut self, cod: &crate::math::cod::Cod, r: usize, x: f64) -> bool {
        if r == 0 {
            return true;
        }
        let t = &mut self.work[..r * r];
        cod.triangular_factor(r, t);
        let inv = &mut self.inv[..r * r];
        for j in 0..r {
            let col = &mut inv[j * r..(j + 1) * r];
            col.fill(0.0);
            col[j] = 1.0 / t[j * r + j];
            for i in (0..j).rev() {
                let s: f64 = (i + 1..=j).map(|k| t[k * r + i] * col[k]).sum();
                col[i] = -s / t[i * r + i];
            }
        }
        let norm = |m: &[f64]| m.iter().map(|v| v * v).sum::<f64>().sqrt();
        let (tn, xn) = (norm(t), norm(inv));
        let u = 64.0 * (r * r) as f64 * f64::EPSILON;
        // Negated so that NaN and infinity decline.
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        if !(xn > 0.0 && u * tn * xn <= 0.5) {
            return false;
        }
        1.0 / (1.5 * xn) > x + u * tn
    }

    /// The number of singular values of `m` above `tol` (no allocation).
    fn count(&mut self, m: &DMatrix<f64>, tol: f64) -> usize {
        if m.is_empty() {
            return 0;
        }
        let scale = m.amax();
        // Negated so that NaN counts as rank 0 rather than as full rank.
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        if !(scale > 0.0) || !(tol >= 0.0) {
            return 0;
        }
        let (rows, cols) = m.shape();
        let (tall, short) = (rows.max(cols), rows.min(cols));
        let inv = 1.0 / scale;
        if rows >= cols {
            for (w, x) in self.work.iter_mut().zip(m.as_slice()) {
                *w = x * inv;
            }
        } else {
            // The transpose, column-major: column i of mᵀ is row i of m.
            for (i, col) in self.work.chunks_exact_mut(tall).enumerate() {
                for (j, w) in col.iter_mut().enumerate() {
                    *w = m[(i, j)] * inv;
                }
            }
        }
        crate::math::cod::bidiagonalize(
            &mut self.work,
            (tall, short),
            &mut self.d,
            &mut self.e,
            &mut self.v,
            &mut self.s,
        );
        count_above(&self.d, &self.e, tol / scale)
    }
}

/// Number of singular values of the bidiagonal matrix with diagonal `d` and
/// off-diagonal `e` (upper or lower: the same singular values) that are ≥ `x`.
///
/// The eigenvalues of the Golub–Kahan matrix T (zero diagonal, off-diagonal
/// b = (d₁, e₁, d₂, e₂, …, d_k)) are ±σᵢ; the pivots of the LDLᵀ factorisation of
/// T − x·I, q₁ = −x and qⱼ = −x − bⱼ₋₁² / qⱼ₋₁, have as many negative signs as T
/// has eigenvalues below x (Sylvester's law of inertia): k + #{σᵢ < x} for x > 0.
/// A zero pivot is replaced by a tiny negative one, as LAPACK's bisection does.
fn count_above(d: &[f64], e: &[f64], x: f64) -> usize {
    let k = d.len();
    if k == 0 {
        return 0;
    }
    // x = 0 would count every σ ≥ 0; a rank counts σ > 0.
    let x = x.max(f64::MIN_POSITIVE);
    let bmax = d.iter().chain(e.iter()).fold(0.0f64, |m, v| m.max(v.abs()));
    let pivmin = f64::MIN_POSITIVE * bmax.max(1.0).powi(2);
    let mut negative = 0usize;
    let mut q = -x;
    if q < 0.0 {
        negative += 1;
    }
    for j in 1..2 * k {
        let b = if j % 2 == 1 { d[j / 2] } else { e[j / 2 - 1] };
        if q.abs() < pivmin {
            q = -pivmin;
        }
        q = -x - b * b / q;
        if q < 0.0 {
            negative += 1;
        }
    }
    2 * k - negative
}

/// Controllable internal forces E = R(P) and rigid-body synergy motions N(P),
/// updated in place every configuration.
///
/// The bases come from a complete orthogonal decomposition of P
/// ([`ControllableSubspaces::new`]); where it does not resolve the rank, and for
/// [`ControllableSubspaces::svd_only`], from an SVD. The SVD of P runs on a stack
/// matrix of a fixed size class, chosen once for the model's nl × nz (nalgebra's
/// SVD of a dynamically sized matrix allocates on every call). P is embedded
/// block-diagonally as `[P 0; 0 s·I]` with `s` far above ‖P‖_F: the padding then
/// has its own singular values and vectors, exactly separated from P's (zero
/// padding would mix padding directions into N(P)).
/// Larger grasps than the classes cover fall back to the allocating SVD.
#[derive(Debug, Clone)]
pub struct ControllableSubspaces {
    range: DMatrix<f64>,
    null: DMatrix<f64>,
    corange: DMatrix<f64>,
    rank: usize,
    class: SvdClass,
    /// The complete orthogonal decomposition of P ([`ControllableSubspaces::new`]);
    /// `None` for [`ControllableSubspaces::svd_only`]. The SVD of its class where
    /// the decomposition's residual is not below the rank tolerance.
    cod: Option<crate::math::cod::Cod>,
    /// Whether the last bases came from `cod`.
    from_cod: bool,
    /// The rank count's buffers.
    counter: RankCount,
    /// Whether range, null and corange belong to the last P (`update`) or are
    /// stale (`update_rank`).
    bases: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum SvdClass {
    C9x4,
    C18x4,
    C18x6,
    C36x6,
    C16x8,
    C18x12,
    C36x12,
    C20x20,
    C36x24,
    Dynamic,
}

impl SvdClass {
    fn for_shape(nl: usize, nz: usize) -> Self {
        // [P 0; 0 s·I] needs nz ≤ C and nl + (C − nz) ≤ R.
        let fits = |r: usize, c: usize| nz <= c && nl + (c - nz) <= r;
        [
            (9, 4, SvdClass::C9x4),
            (18, 4, SvdClass::C18x4),
            (18, 6, SvdClass::C18x6),
            (36, 6, SvdClass::C36x6),
            // Five hard contacts and 7 or 8 synergies (15 × 8): the next class,
            // 36 × 12, costs five times as much.
            (16, 8, SvdClass::C16x8),
            (18, 12, SvdClass::C18x12),
            (36, 12, SvdClass::C36x12),
            // A fully actuated 20-joint hand with 5 hard contacts (15 × 20): the
            // 36 × 24 class would cost about 2.5 times as much.
            (20, 20, SvdClass::C20x20),
            (36, 24, SvdClass::C36x24),
        ]
        .into_iter()
        .find(|&(r, c, _)| fits(r, c))
        .map_or(SvdClass::Dynamic, |(_, _, class)| class)
    }
}

impl ControllableSubspaces {
    /// Buffers for a P of size nl × nz whose bases are P's singular vectors
    /// (an SVD with both factors on every update): the reference the
    /// decomposition of [`new`](Self::new) is checked against.
    pub fn svd_only(nl: usize, nz: usize) -> Self {
        ControllableSubspaces {
            range: DMatrix::zeros(nl, nz.min(nl)),
            null: DMatrix::zeros(nz, nz),
            corange: DMatrix::zeros(nz, nz),
            rank: 0,
            class: SvdClass::for_shape(nl, nz),
            cod: None,
            from_cod: false,
            counter: RankCount::new(nl, nz),
            bases: true,
        }
    }

    /// Buffers for a P of size nl × nz (nz = nq for a fully actuated hand), whose
    /// bases come from a complete orthogonal decomposition ([`crate::math::cod`]):
    /// two Householder sweeps instead of an SVD with both factors, the largest
    /// cost of an update. Any orthonormal bases of R(P), N(P) and N(P)^⊥ serve
    /// (the force problem and the reports use the subspaces). Where the
    /// decomposition's residual is not below the rank tolerance, the SVD of
    /// [`svd_only`](Self::svd_only) gives them.
    pub fn new(nl: usize, nz: usize) -> Self {
        ControllableSubspaces {
            cod: Some(crate::math::cod::Cod::new(nl, nz)),
            ..Self::svd_only(nl, nz)
        }
    }

    /// Whether the bases belong to the last update: `false` after
    /// [`update_rank`](Self::update_rank), which computes the dimensions only.
    pub fn has_bases(&self) -> bool {
        self.bases
    }

    fn assert_bases(&self) {
        assert!(
            self.bases,
            "ControllableSubspaces: bases requested after update_rank (call update)"
        );
    }

    /// Orthonormal basis of the controllable internal forces E = R(P) (nl × nh).
    ///
    /// # Panics
    /// After [`update_rank`](Self::update_rank) without a later
    /// [`update`](Self::update) (see [`has_bases`](Self::has_bases)); likewise
    /// [`rb_zr`](Self::rb_zr) and [`force_zr`](Self::force_zr).
    pub fn internal_forces(&self) -> DMatrixView<'_, f64> {
        self.assert_bases();
        self.range.columns(0, self.rank)
    }

    /// Orthonormal basis of the synergy references moving the object rigidly,
    /// without changing contact forces: Zrb = N(P) (nz × nrb).
    pub fn rb_zr(&self) -> DMatrixView<'_, f64> {
        self.assert_bases();
        self.null.columns(0, self.null.nrows() - self.rank)
    }

    /// Orthonormal basis of N(P)^⊥ (nz × nh): the references that change forces.
    pub fn force_zr(&self) -> DMatrixView<'_, f64> {
        self.assert_bases();
        self.corange.columns(0, self.rank)
    }

    /// Whether the bases of the last [`update`](Self::update) came from the complete
    /// orthogonal decomposition of P ([`new`](Self::new)) rather than from an SVD.
    pub fn bases_from_decomposition(&self) -> bool {
        self.from_cod
    }

    /// Dimension of the controllable internal forces (rank of P).
    pub fn internal_forces_dim(&self) -> usize {
        self.rank
    }

    /// Dimension of the rigid-body motions.
    pub fn rigid_body_dim(&self) -> usize {
        self.null.nrows() - self.rank
    }

    /// Recomputes both subspaces for `p` with [`rank_tolerance`]: the rank by
    /// [`numerical_rank`]'s count, the bases from the decomposition (or an SVD).
    ///
    /// # Performance
    /// No allocation for P up to 36 × 24.
    pub fn update(&mut self, p: &DMatrix<f64>) {
        // ‖P‖_F once: the tolerance and the decomposition's rounding bound both
        // scale with it.
        let pn = p.norm();
        let tol = RANK_TOL_FACTOR * f64::EPSILON * pn;
        self.bases = true;
        self.from_cod = false;
        if let Some(rank) = self.revealed_rank(p, tol, pn) {
            self.rank = rank;
            self.from_cod = true;
            if rank == 0 {
                self.null.fill_with_identity();
            }
            return;
        }
        self.rank = self.count_rank(p, tol);
        let rank = self.rank;
        if let Some(cod) = &mut self.cod {
            if rank == 0 {
                self.null.fill_with_identity();
                self.from_cod = true;
                return;
            }
            let fit = cod.bases(p, rank, &mut self.range, &mut self.corange, &mut self.null);
            if fit.is_some_and(|residual| residual <= tol) {
                self.from_cod = true;
                return;
            }
        }
        match self.class {
            SvdClass::C9x4 => self.update_9x4(p, tol, rank),
            SvdClass::C18x4 => self.update_18x4(p, tol, rank),
            SvdClass::C18x6 => self.update_18x6(p, tol, rank),
            SvdClass::C36x6 => self.update_36x6(p, tol, rank),
            SvdClass::C16x8 => self.update_16x8(p, tol, rank),
            SvdClass::C18x12 => self.update_18x12(p, tol, rank),
            SvdClass::C36x12 => self.update_36x12(p, tol, rank),
            SvdClass::C20x20 => self.update_20x20(p, tol, rank),
            SvdClass::C36x24 => self.update_36x24(p, tol, rank),
            SvdClass::Dynamic => self.update_dynamic(p, tol),
        }
    }

    /// Recomputes the dimensions only (the rank of `p`, as [`update`](Self::update)
    /// counts it) and marks the bases stale: a bidiagonalisation instead of a full
    /// SVD with both factors, for callers that need the bases only now and then
    /// (the pipeline: at force solves).
    ///
    /// # Performance
    /// No allocation.
    pub fn update_rank(&mut self, p: &DMatrix<f64>) {
        self.rank = self.count_rank(p, rank_tolerance(p));
        self.bases = false;
    }

    /// [`numerical_rank`] on the buffers sized for the model.
    fn count_rank(&mut self, p: &DMatrix<f64>, tol: f64) -> usize {
        self.counter.count(p, tol)
    }

    /// The bases from the complete orthogonal
    /// decomposition with the rank its column pivoting reveals, and that rank,
    /// where it is provably [`numerical_rank`]'s count; `None` otherwise (the
    /// caller counts and decomposes again).
    ///
    /// The pivoting stops at the first r with ‖R₂₂‖_F = ρ ≤ `tol`; the r × r
    /// triangular factor T of the second QR has the singular values of
    /// [R₁₁ R₁₂], within ρ of P's (Weyl). Each decomposition's singular values
    /// are exact for a matrix within γ = 4·m·n·ε·‖P‖_F of its input (Householder
    /// reductions are backward stable, with a few ε·‖P‖ in practice), so when T has
    /// as many singular values above tol + ρ + 2γ as above tol − ρ − 2γ, none of
    /// P's lies within γ of tol and the Sturm count on P's own bidiagonal form
    /// gives the same number; r is P's rank when that number is r. The rank then
    /// costs the inverse of the r × r T where its smallest singular value is
    /// clearly above tol + ρ + 2γ (every T of a sound grasp), else a
    /// bidiagonalisation of T, instead of that of the nq × nl Pᵀ; and
    /// the bases are those of [`crate::math::cod::Cod::bases`] for that rank, bit
    /// for bit (the same pivoting steps).
    fn revealed_rank(&mut self, p: &DMatrix<f64>, tol: f64, pn: f64) -> Option<usize> {
        let cod = self.cod.as_mut()?;
        let (rank, rho) =
            cod.bases_to_tolerance(p, tol, &mut self.range, &mut self.corange, &mut self.null)?;
        let (m, n) = p.shape();
        let gamma = 4.0 * (m * n) as f64 * f64::EPSILON * pn;
        let margin = rho + 2.0 * gamma;
        // Negated so that NaN also declines.
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        if !(margin < tol) {
            return None;
        }
        if self
            .counter
            .triangular_clearly_above(cod, rank, tol + margin)
        {
            return Some(rank);
        }
        let [above, below] = self
            .counter
            .count_triangular(cod, rank, [tol + margin, tol - margin]);
        (above == rank && below == rank).then_some(rank)
    }

    /// The allocating path: [`range_null`] with its checked SVD.
    fn update_dynamic(&mut self, p: &DMatrix<f64>, tol: f64) {
        let rn = range_null(p, tol);
        debug_assert_eq!(rn.rank, self.rank, "the same count on the same P");
        self.rank = rn.rank;
        self.range.columns_mut(0, rn.rank).copy_from(&rn.range);
        self.corange.columns_mut(0, rn.rank).copy_from(&rn.corange);
        let nrb = rn.null.ncols();
        self.null.columns_mut(0, nrb).copy_from(&rn.null);
    }
}

macro_rules! fixed_svd_update {
    ($name:ident, $r:literal, $c:literal) => {
        fn $name(&mut self, p: &DMatrix<f64>, tol: f64, rank: usize) {
            const R: usize = $r;
            const C: usize = $c;
            let (nl, nz) = p.shape();
            let mut a = SMatrix::<f64, R, C>::zeros();
            a.view_mut((0, 0), (nl, nz)).copy_from(p);
            // Relative to ‖P‖ (not ‖P‖ + 1): the padding sets the scale of the
            // decomposition's round-off, which must stay far below the rank tolerance.
            let pn = p.norm();
            let pad = if pn > 0.0 { 1e3 * pn } else { 1.0 };
            for k in 0..C - nz {
                a[(nl + k, nz + k)] = pad;
            }
            // Bounded iterations (nalgebra's default never gives up), then a check
            // of the factors: nalgebra 0.34's SVD occasionally returns factors that
            // do not reproduce the input (see `linalg::checked_svd`). Either
            // failure takes the checked, allocating path; it is rare.
            let Some(svd) = SVD::try_new(a, true, true, f64::EPSILON, 200 * R) else {
                return self.update_dynamic(p, tol);
            };
            let (Some(u), Some(vt)) = (svd.u, svd.v_t) else {
                unreachable!("u and v requested")
            };
            {
                let mut us = u;
                for i in 0..C {
                    let sv = svd.singular_values[i];
                    us.column_mut(i).scale_mut(sv);
                }
                let rec = us * vt;
                let mut err = 0.0f64;
                for j in 0..nz {
                    for i in 0..nl {
                        err = err.max((rec[(i, j)] - p[(i, j)]).abs());
                    }
                }
                let ou = (u.transpose() * u - SMatrix::<f64, C, C>::identity()).amax();
                let ov = (vt * vt.transpose() - SMatrix::<f64, C, C>::identity()).amax();
                let accept = (0.25 * tol).max(1e-14 * pad);
                #[allow(clippy::neg_cmp_op_on_partial_ord)]
                if !(err <= accept && ou <= 1e-10 && ov <= 1e-10) {
                    return self.update_dynamic(p, tol);
                }
            }
            // The C − nz padding singular values (= pad) have right vectors on the
            // padding coordinates; keep the nz that live on P's columns.
            let mut order = [0usize; C];
            let mut count = 0;
            for i in 0..C {
                let in_domain = vt.row(i).columns(nz, C - nz).amax() < 0.5;
                if in_domain && count < nz {
                    order[count] = i;
                    count += 1;
                }
            }
            let order = &mut order[..count];
            order.sort_unstable_by(|&i, &k| {
                svd.singular_values[k].total_cmp(&svd.singular_values[i])
            });
            // The rank is the Sturm count's (`count_rank`); P has nz singular
            // values here, so rank ≤ count unless the check above let a broken
            // factorisation through.
            if rank > count {
                return self.update_dynamic(p, tol);
            }
            for (c, &i) in order.iter().enumerate() {
                if c < rank {
                    self.range.column_mut(c).copy_from(&u.column(i).rows(0, nl));
                    self.corange
                        .column_mut(c)
                        .tr_copy_from(&vt.row(i).columns(0, nz));
                } else {
                    self.null
                        .column_mut(c - rank)
                        .tr_copy_from(&vt.row(i).columns(0, nz));
                }
            }
        }
    };
}

impl ControllableSubspaces {
    fixed_svd_update!(update_9x4, 9, 4);
    fixed_svd_update!(update_18x4, 18, 4);
    fixed_svd_update!(update_18x6, 18, 6);
    fixed_svd_update!(update_36x6, 36, 6);
    fixed_svd_update!(update_16x8, 16, 8);
    fixed_svd_update!(update_18x12, 18, 12);
    fixed_svd_update!(update_36x12, 36, 12);
    fixed_svd_update!(update_20x20, 20, 20);
    fixed_svd_update!(update_36x24, 36, 24);
}

/// E = R(P) and Zrb = N(P) with [`rank_tolerance`] (allocating convenience form).
pub fn controllable_subspaces(p: &DMatrix<f64>) -> ControllableSubspaces {
    let mut s = ControllableSubspaces::svd_only(p.nrows(), p.ncols());
    s.update(p);
    s
}

/// Rigid-body motions (SynGrasp's `SGrbMotions`) for a basis Zrb of N(P).
#[derive(Debug, Clone)]
pub struct RigidBodyMotions {
    /// Synergy reference variations (nz × nrb).
    pub zrb: DMatrix<f64>,
    /// Object motions V Zrb (6 × nrb).
    pub urb: DMatrix<f64>,
    /// Joint motions Q Zrb (nq × nrb).
    pub qrb: DMatrix<f64>,
    /// Actual synergy motions Y Zrb (equal to Zrb).
    pub zarb: DMatrix<f64>,
    /// Contact force variations P Zrb (zero: a check).
    pub lrb: DMatrix<f64>,
    /// Joint torque variations T Zrb (zero: a check).
    pub trb: DMatrix<f64>,
}

/// Images of `zrb` under the maps.
pub fn rigid_body_motions(
    qs: &crate::analysis::quasistatic::QuasiStaticData,
    zrb: &DMatrix<f64>,
) -> RigidBodyMotions {
    let zrb = zrb.clone();
    RigidBodyMotions {
        urb: &qs.v * &zrb,
        qrb: &qs.q * &zrb,
        zarb: &qs.y * &zrb,
        lrb: &qs.p * &zrb,
        trb: &qs.t * &zrb,
        zrb,
    }
}

/// SynGrasp's `SGgraspAnalysis` for a hand with all joints actuated and unit
/// stiffness: active internal forces, internal joint motions and structural forces.
#[derive(Debug, Clone)]
pub struct GraspAnalysisBases {
    /// Active internal forces E: internal forces (in N(G)) that joint torques
    /// can generate with the hand at equilibrium (nl × ·).
    pub active_internal_forces: DMatrix<f64>,
    /// N(J): joint motions that do not move the contact points (nq × ·).
    pub internal_motions: DMatrix<f64>,
    /// N(Jᵀ): contact forces that load no joint (structural forces) (nl × ·).
    pub structural_forces: DMatrix<f64>,
}

/// `[E, V, N] = SGgraspAnalysis(hand)`: with A = N(G), B = N([A, −J, Gᵀ]),
/// E = orth(A B₁) (B₁ the first columns(A) rows of B), V = N(J), N = N(Jᵀ).
pub fn grasp_analysis(g: &DMatrix<f64>, j: &DMatrix<f64>) -> GraspAnalysisBases {
    let tol_of = |m: &DMatrix<f64>| {
        m.shape().0.max(m.shape().1) as f64 * f64::EPSILON * m.amax().max(1.0) * 1e3
    };
    let a = range_null(g, tol_of(g)).null;
    let (nl, nq) = j.shape();
    let na = a.ncols();
    let mut qm = DMatrix::zeros(nl, na + nq + 6);
    qm.view_mut((0, 0), (nl, na)).copy_from(&a);
    qm.view_mut((0, na), (nl, nq)).copy_from(&(-j));
    qm.view_mut((0, na + nq), (nl, 6)).copy_from(&g.transpose());
    let b = range_null(&qm, tol_of(&qm)).null;
    let b1 = b.rows(0, na).into_owned();
    let ab1 = &a * b1;
    let e = range_null(&ab1, tol_of(&ab1).max(1e-12)).range;
    GraspAnalysisBases {
        active_internal_forces: e,
        internal_motions: range_null(j, tol_of(j)).null,
        structural_forces: range_null(&j.transpose(), tol_of(j)).null,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn projector(b: &DMatrix<f64>) -> DMatrix<f64> {
        b * b.transpose()
    }

    #[test]
    fn fixed_classes_match_the_dynamic_svd_on_rank_deficient_matrices() {
        // Shapes hitting every class and the fallback; rank-deficient by construction.
        for &(nl, nz, rank) in &[
            (9, 4, 3),
            (15, 4, 2),
            (12, 6, 4),
            (30, 4, 3),
            (15, 10, 6),
            (15, 8, 5),
            (16, 7, 7),
            (30, 12, 5),
            (15, 20, 9),
            (30, 20, 8),
            (40, 30, 7),
        ] {
            let a = DMatrix::from_fn(nl, rank, |i, j| ((i * 31 + j * 17) % 13) as f64 - 6.0);
            let b = DMatrix::from_fn(rank, nz, |i, j| ((i * 7 + j * 11) % 5) as f64 - 2.0);
            let p = &a * &b * 1e-3;
            let dynamic = range_null(&p, rank_tolerance(&p));
            let fixed = controllable_subspaces(&p);
            assert_eq!(fixed.internal_forces_dim(), dynamic.rank, "{nl}×{nz}");
            assert_eq!(fixed.rigid_body_dim(), nz - dynamic.rank, "{nl}×{nz}");
            let d1 = (projector(&fixed.internal_forces().into_owned()) - projector(&dynamic.range))
                .amax();
            let d2 = (projector(&fixed.rb_zr().into_owned()) - projector(&dynamic.null)).amax();
            assert!(d1 < 1e-9 && d2 < 1e-9, "{nl}×{nz}: {d1:e} {d2:e}");
            assert!((&p * fixed.rb_zr()).amax() < 1e-12);
        }
    }

    #[test]
    fn decomposition_bases_span_the_svds_subspaces() {
        // Rank-deficient products of the shapes of fully actuated grasps; the last
        // has full row rank, the second a zero block of columns.
        // Then those of synergy hands (nz columns), of full and deficient rank.
        for &(nl, nq, rank, seed) in &[
            (15, 20, 9, 1u64),
            (15, 24, 9, 2),
            (9, 9, 3, 3),
            (9, 8, 6, 4),
            (12, 16, 12, 5),
            (15, 8, 8, 6),
            (15, 8, 5, 7),
            (9, 4, 3, 8),
            (15, 15, 9, 9),
        ] {
            let mut b = noise(rank, nq, seed + 50);
            if seed == 2 {
                b.columns_mut(20, 4).fill(0.0);
            }
            let p = noise(nl, rank, seed) * b * 1e-3;
            let svd = range_null(&p, rank_tolerance(&p));
            let mut s = ControllableSubspaces::new(nl, nq);
            s.update(&p);
            assert!(s.from_cod, "{nl}×{nq}: the SVD was taken");
            assert_eq!(s.internal_forces_dim(), svd.rank, "{nl}×{nq}");
            let e = s.internal_forces().into_owned();
            let (v, n) = (s.force_zr().into_owned(), s.rb_zr().into_owned());
            let d = [
                (projector(&e) - projector(&svd.range)).amax(),
                (projector(&v) - projector(&svd.corange)).amax(),
                (projector(&n) - projector(&svd.null)).amax(),
            ];
            assert!(d.iter().all(|d| *d < 1e-12), "{nl}×{nq}: {d:?}");
            let id = |k| DMatrix::<f64>::identity(k, k);
            assert!((e.transpose() * &e - id(rank)).amax() < 1e-14);
            assert!((n.transpose() * &n - id(nq - rank)).amax() < 1e-14);
            assert!((&p * &n).amax() < 1e-15);
        }
        // The zero matrix: no internal forces, every motion rigid.
        let mut s = ControllableSubspaces::new(6, 8);
        s.update(&DMatrix::zeros(6, 8));
        assert_eq!((s.internal_forces_dim(), s.rigid_body_dim()), (0, 8));
        assert_eq!(s.rb_zr().into_owned(), DMatrix::<f64>::identity(8, 8));
    }

    #[test]
    fn the_inverse_bound_decides_only_where_the_count_agrees() {
        for &(nl, nq, rank, seed) in &[(15, 24, 9, 17u64), (15, 20, 12, 18), (9, 8, 6, 19)] {
            for smin in [1e-1f64, 1e-4, 1e-9] {
                let (u, v) = (
                    noise(nl, nl, seed).qr().q(),
                    noise(nq, nq, seed + 1).qr().q(),
                );
                let sigma = DMatrix::from_fn(nl, nq, |i, j| {
                    if i != j || i >= rank {
                        0.0
                    } else {
                        smin.powf(i as f64 / (rank - 1) as f64)
                    }
                });
                let p = &u * sigma * v.transpose();
                let mut s = ControllableSubspaces::new(nl, nq);
                let cod = s.cod.as_mut().unwrap();
                let (r, _) = cod
                    .bases_to_tolerance(
                        &p,
                        rank_tolerance(&p),
                        &mut s.range,
                        &mut s.corange,
                        &mut s.null,
                    )
                    .unwrap();
                assert_eq!(r, rank);
                let cod = s.cod.as_ref().unwrap();
                let mut decided = 0;
                for f in [0.1, 0.2, 0.5, 0.9, 0.999, 1.001, 2.0] {
                    let x = f * smin;
                    let clear = s.counter.triangular_clearly_above(cod, r, x);
                    let [count] = s.counter.count_triangular(cod, r, [x]);
                    assert!(!clear || count == r, "{nl}×{nq} σ_min {smin:e}, x {x:e}");
                    assert!(!clear || f < 1.0, "{nl}×{nq} σ_min {smin:e}, x {x:e}");
                    decided += usize::from(clear);
                }
                // 1/‖T⁻¹‖_F ≥ σ_min/√r: at least x ≤ σ_min/(1.5·√r·1.01) decides.
                let first = (1.0 / (1.5 * (r as f64).sqrt() * 1.01)).min(1.0);
                assert!(decided >= [0.1, 0.2, 0.5].iter().filter(|&&f| f <= first).count());
            }
        }
    }

    #[test]
    fn revealed_rank_is_the_sturm_count_and_declines_near_the_tolerance() {
        // Products with singular values 1 … 1e-3 and, past the rank, ones far below,
        // near or above the tolerance.
        for &(nl, nq, rank, seed) in &[(15, 24, 9, 7u64), (15, 20, 5, 8), (9, 8, 3, 9)] {
            for &(tail, decides) in &[(0.0, true), (1e-14, true), (1e-7, true), (2.2e-10, false)] {
                let (u, v) = (
                    noise(nl, nl, seed).qr().q(),
                    noise(nq, nq, seed + 1).qr().q(),
                );
                let k = nl.min(nq);
                let sigma = DMatrix::from_fn(nl, nq, |i, j| {
                    if i != j || i >= k {
                        0.0
                    } else if i < rank {
                        10f64.powf(-3.0 * i as f64 / rank as f64)
                    } else {
                        tail
                    }
                });
                let p = &u * sigma * v.transpose();
                let tol = rank_tolerance(&p);
                let count = numerical_rank(&p, tol);
                let mut s = ControllableSubspaces::new(nl, nq);
                let revealed = s.revealed_rank(&p, tol, p.norm());
                if decides {
                    assert_eq!(revealed, Some(count), "{nl}×{nq}, tail {tail:e}");
                    // The bases are Cod::bases' for that rank, bit for bit.
                    let (e, c, n) = (s.range.clone(), s.corange.clone(), s.null.clone());
                    let mut cod = crate::math::cod::Cod::new(nl, nq);
                    cod.bases(&p, count, &mut s.range, &mut s.corange, &mut s.null)
                        .unwrap();
                    assert_eq!(s.range.columns(0, count), e.columns(0, count));
                    assert_eq!(s.corange.columns(0, count), c.columns(0, count));
                    assert_eq!(s.null.columns(0, nq - count), n.columns(0, nq - count));
                } else {
                    // Singular values just below the tolerance whose sum of squares
                    // is above it: the pivoting runs past the rank, and `update`
                    // takes the count.
                    assert_eq!(revealed, None, "{nl}×{nq}, tail {tail:e}");
                    s.update(&p);
                    assert_eq!(s.internal_forces_dim(), count);
                }
            }
        }
    }

    /// A deterministic pseudo-random matrix (entries in [−1, 1)).
    fn noise(r: usize, c: usize, seed: u64) -> DMatrix<f64> {
        let mut x = seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1;
        DMatrix::from_fn(r, c, |_, _| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        })
    }

    #[test]
    fn sturm_count_agrees_with_the_checked_svd() {
        // Products of random factors with singular values spread over 12 decades:
        // the count at a threshold between two of them is the number above it.
        let mut cases = 0;
        for seed in 0..300u64 {
            let (m, n) = [(15, 20), (9, 3), (6, 15), (30, 12), (20, 20), (4, 9)][seed as usize % 6];
            let k = m.min(n);
            let u = crate::math::linalg::checked_svd(&noise(m, k, seed)).u;
            let v = crate::math::linalg::checked_svd(&noise(n, k, seed + 1000)).u;
            let sv: Vec<f64> = (0..k)
                .map(|i| 10f64.powf(-(12.0 * i as f64) / k as f64 + (seed % 7) as f64 - 3.0))
                .collect();
            let mut a = DMatrix::zeros(m, n);
            for (i, s) in sv.iter().enumerate() {
                a += *s * u.column(i) * v.column(i).transpose();
            }
            let exact = crate::math::linalg::checked_svd(&a).s;
            for i in 0..k - 1 {
                // Geometric mean of neighbours: decades away from both.
                let tol = (sv[i] * sv[i + 1]).sqrt();
                let want = exact.iter().filter(|&&s| s > tol).count();
                assert_eq!(want, i + 1, "seed {seed}");
                assert_eq!(numerical_rank(&a, tol), want, "seed {seed} {m}×{n} i {i}");
                cases += 1;
            }
            assert_eq!(numerical_rank(&a, 0.5 * sv[k - 1]), k);
            assert_eq!(numerical_rank(&a, 2.0 * sv[0]), 0);
        }
        assert!(cases > 1000);
        // Exact zeros and degenerate inputs.
        assert_eq!(numerical_rank(&DMatrix::zeros(5, 7), 1e-12), 0);
        assert_eq!(numerical_rank(&DMatrix::zeros(0, 3), 1e-12), 0);
        assert_eq!(numerical_rank(&DMatrix::identity(6, 6), 0.0), 6);
        assert_eq!(numerical_rank(&DMatrix::from_element(3, 5, 1.0), 1e-9), 1);
        assert_eq!(
            numerical_rank(&DMatrix::from_element(3, 3, f64::NAN), 1e-9),
            0
        );
    }

    #[test]
    fn workspace_count_equals_the_svds_on_spread_singular_values() {
        // Matrices U diag(σ) Vᵀ with σ over 12 decades, tall and wide, against the
        // checked SVD's count at tolerances between the singular values.
        for (m, n, seed) in [
            (15, 20, 1u64),
            (20, 15, 2),
            (9, 4, 3),
            (36, 24, 4),
            (6, 6, 5),
        ] {
            let k = m.min(n);
            let u = noise(m, k, seed).qr().q();
            let v = noise(n, k, seed + 9).qr().q();
            let sigma = DMatrix::from_diagonal(&nalgebra::DVector::from_fn(k, |i, _| {
                10f64.powf(-12.0 * i as f64 / (k - 1) as f64)
            }));
            let a = &u * sigma * v.transpose();
            let svd = crate::math::linalg::checked_svd(&a);
            let mut sv: Vec<f64> = svd.s.iter().copied().collect();
            sv.sort_by(|x, y| y.total_cmp(x));
            let mut s = ControllableSubspaces::svd_only(m, n);
            for i in 0..k - 1 {
                let tol = (sv[i] * sv[i + 1]).sqrt();
                assert_eq!(
                    s.count_rank(&a, tol),
                    i + 1,
                    "{m}×{n} between σ{i} and σ{}",
                    i + 1
                );
                assert_eq!(numerical_rank(&a, tol), i + 1);
            }
        }
    }

    #[test]
    fn rank_only_update_counts_as_the_full_one() {
        for &(nl, nz, rank) in &[(9, 4, 3), (15, 20, 9), (30, 20, 8), (40, 30, 7), (15, 4, 4)] {
            let a = noise(nl, rank, nl as u64);
            let b = noise(rank, nz, nz as u64 + 7);
            let p = &a * &b * 1e-3;
            let mut s = ControllableSubspaces::svd_only(nl, nz);
            s.update_rank(&p);
            assert!(!s.has_bases());
            assert_eq!(s.internal_forces_dim(), rank, "{nl}×{nz}");
            assert_eq!(s.rigid_body_dim(), nz - rank);
            s.update(&p);
            assert!(s.has_bases());
            assert_eq!(s.internal_forces_dim(), rank);
            assert!((&p * s.rb_zr()).amax() < 1e-12);
        }
    }

    #[test]
    #[should_panic(expected = "bases requested after update_rank")]
    fn stale_bases_are_not_handed_out() {
        let p = noise(15, 20, 3);
        let mut s = ControllableSubspaces::svd_only(15, 20);
        s.update_rank(&p);
        let _ = s.internal_forces();
    }
}
