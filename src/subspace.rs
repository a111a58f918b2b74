//! Subspaces of the quasi-static model: controllable internal forces R(P),
//! rigid-body motions N(P), and SynGrasp's `SGgraspAnalysis` (E, N(J), N(Jᵀ)).

use nalgebra::{DMatrix, SVD};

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

/// Range and null space of `m` with the tolerance `tol`.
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
    let svd = SVD::new(a, true, true);
    let u = svd.u.expect("u requested");
    let vt = svd.v_t.expect("v requested");
    // nalgebra returns singular values unordered: sort descending.
    let mut order: Vec<usize> = (0..svd.singular_values.len()).collect();
    order.sort_by(|&i, &k| svd.singular_values[k].total_cmp(&svd.singular_values[i]));
    let sv: Vec<f64> = order.iter().map(|&i| svd.singular_values[i]).collect();
    let rank = sv.iter().filter(|&&s| s > tol).count();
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

/// Controllable internal forces E = R(P) and rigid-body synergy motions N(P).
#[derive(Debug, Clone)]
pub struct ControllableSubspaces {
    /// Orthonormal basis of the controllable internal forces (nl × nh).
    pub internal_forces: DMatrix<f64>,
    /// Orthonormal basis of the synergy references that move the object rigidly,
    /// without changing contact forces: Zrb (nz × nrb).
    pub rb_zr: DMatrix<f64>,
}

/// E = R(P) and Zrb = N(P) with [`rank_tolerance`].
pub fn controllable_subspaces(p: &DMatrix<f64>) -> ControllableSubspaces {
    let rn = range_null(p, rank_tolerance(p));
    ControllableSubspaces {
        internal_forces: rn.range,
        rb_zr: rn.null,
    }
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
    qs: &crate::quasistatic::QuasiStaticData,
    zrb: &DMatrix<f64>,
) -> RigidBodyMotions {
    RigidBodyMotions {
        zrb: zrb.clone(),
        urb: &qs.v * zrb,
        qrb: &qs.q * zrb,
        zarb: &qs.y * zrb,
        lrb: &qs.p * zrb,
        trb: &qs.t * zrb,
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
