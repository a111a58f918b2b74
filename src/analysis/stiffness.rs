//! Grasp stiffness K = G (Kc⁻¹ + J Kq⁻¹ Jᵀ + J S Kz⁻¹ Sᵀ Jᵀ)⁻¹ Gᵀ
//! (SynGrasp's `SGgraspStiffness`): contact, joint and synergy compliances in series.

use crate::analysis::quasistatic::spd_solve_in_place;
use crate::model::grasp::{GraspData, GraspModel};
use nalgebra::{DMatrix, DMatrixView, Matrix6};

/// Buffers and result of the grasp stiffness.
#[derive(Debug, Clone)]
pub struct StiffnessData {
    /// Object stiffness (6 × 6), symmetric positive semidefinite.
    pub k: Matrix6<f64>,
    /// Equivalent contact compliance Kc⁻¹ + J Kq⁻¹ Jᵀ + J S Kz⁻¹ Sᵀ Jᵀ (nl × nl).
    pub compliance: DMatrix<f64>,
    j_kq: DMatrix<f64>,
    js_kz: DMatrix<f64>,
    chol: DMatrix<f64>,
    /// Ceq⁻¹ Gᵀ (nl × 6), Ceq the equivalent compliance, followed by Ceq⁻¹ J S
    /// (nl × nz; Ceq⁻¹ J for S = I), which the quasi-static maps are built on
    /// ([`StiffnessData::kceq_js`]): solved for, or products with `kceq`.
    solved: DMatrix<f64>,
    /// Kceq = Ceq⁻¹ (nl × nl) where J S has more columns than rows (a fully
    /// actuated hand: nq > nl), else empty: there the nl solves of the inverse
    /// and the products with the sparse Gᵀ and J S cost less than 6 + nz solves.
    kceq: DMatrix<f64>,
    /// Whether the last [`grasp_stiffness`] found the compliance positive definite.
    regular: bool,
}

impl StiffnessData {
    /// Allocates the buffers for `model`.
    pub fn new(model: &GraspModel) -> Self {
        let (nl, nq, nz) = (model.nl, model.nq(), model.nz());
        StiffnessData {
            k: Matrix6::zeros(),
            compliance: DMatrix::zeros(nl, nl),
            j_kq: DMatrix::zeros(nl, nq),
            js_kz: DMatrix::zeros(nl, nz),
            chol: DMatrix::zeros(nl, nl),
            solved: DMatrix::zeros(nl, 6 + nz),
            kceq: if nz > nl {
                DMatrix::zeros(nl, nl)
            } else {
                DMatrix::zeros(0, 0)
            },
            regular: false,
        }
    }

    /// Kceq Gᵀ (nl × 6), Kceq = Ceq⁻¹ the equivalent contact stiffness, of the
    /// last [`grasp_stiffness`].
    pub fn kceq_gt(&self) -> DMatrixView<'_, f64> {
        self.solved.columns(0, 6)
    }

    /// Whether the equivalent compliance of the last [`grasp_stiffness`] was
    /// positive definite (its result and [`kceq_gt`](Self::kceq_gt),
    /// [`kceq_js`](Self::kceq_js) are valid).
    pub fn is_regular(&self) -> bool {
        self.regular
    }

    /// Kceq J S (nl × nz) of the last [`grasp_stiffness`]; Kceq J for a fully
    /// actuated hand (S = I).
    pub fn kceq_js(&self) -> DMatrixView<'_, f64> {
        self.solved.columns(6, self.solved.ncols() - 6)
    }
}

/// Computes the grasp stiffness into `out.k`. Returns `false` if the equivalent
/// compliance is not positive definite (impossible for SPD stiffness).
///
/// # Performance
/// No allocation.
pub fn grasp_stiffness(model: &GraspModel, grasp: &GraspData, out: &mut StiffnessData) -> bool {
    crate::math::linalg::copy_to(model.kc_inv(), &mut out.compliance);
    // Diagonal compliances (the usual case) scale columns instead of a product
    // with the diagonal matrix (the same bits).
    use crate::math::linalg::{gemm, mul_diagonal_to, mul_to};
    if let Some(series) = model.series_compliance() {
        // S = I: J Kq⁻¹ Jᵀ + J Kz⁻¹ Jᵀ = J (Kq⁻¹ + Kz⁻¹) Jᵀ, one product.
        match model.series_diagonals() {
            Some((cs, _)) => mul_diagonal_to(&grasp.j, cs, &mut out.j_kq),
            None => mul_to(&grasp.j, series, &mut out.j_kq),
        }
        gemm(&mut out.compliance, 1.0, &out.j_kq, &grasp.jt, 1.0);
    } else {
        match model.compliance_diagonals() {
            Some((cq, _)) => mul_diagonal_to(&grasp.j, cq, &mut out.j_kq),
            None => mul_to(&grasp.j, model.kq_inv(), &mut out.j_kq),
        }
        gemm(&mut out.compliance, 1.0, &out.j_kq, &grasp.jt, 1.0);
        match model.compliance_diagonals() {
            Some((_, cz)) => mul_diagonal_to(&grasp.js, cz, &mut out.js_kz),
            None => mul_to(&grasp.js, model.kz_inv(), &mut out.js_kz),
        }
        gemm(&mut out.compliance, 1.0, &out.js_kz, &grasp.jst, 1.0);
    }
    crate::math::linalg::copy_to(&out.compliance, &mut out.chol);
    if out.kceq.is_empty() {
        // Ceq⁻¹ [Gᵀ J S] (Kceq J S for the quasi-static maps, from the same
        // factorisation): packed column-major, so two slice copies.
        let (gt, js) = out.solved.as_mut_slice().split_at_mut(grasp.gt.len());
        gt.copy_from_slice(grasp.gt.as_slice());
        js.copy_from_slice(grasp.js.as_slice());
        out.regular = spd_solve_in_place(&mut out.chol, &mut out.solved);
    } else {
        // Kceq itself (the solves of the identity skip its zeros above the
        // diagonal), then Kceq Gᵀ and Kceq J S with the sparse factors on the
        // right, where the product kernel skips their zeros.
        out.kceq.fill_with_identity();
        out.regular = spd_solve_in_place(&mut out.chol, &mut out.kceq);
        if out.regular {
            let nz = out.solved.ncols() - 6;
            mul_to(&out.kceq, &grasp.gt, &mut out.solved.columns_mut(0, 6));
            mul_to(&out.kceq, &grasp.js, &mut out.solved.columns_mut(6, nz));
        }
    }
    if !out.regular {
        out.k = Matrix6::zeros();
        return false;
    }
    crate::math::linalg::mul_to(&grasp.g, &out.solved.columns(0, 6), &mut out.k);
    // Symmetrise: K is symmetric in exact arithmetic.
    out.k = (out.k + out.k.transpose()) * 0.5;
    true
}
