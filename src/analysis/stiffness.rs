//! Grasp stiffness K = G (Kc⁻¹ + J Kq⁻¹ Jᵀ + J S Kz⁻¹ Sᵀ Jᵀ)⁻¹ Gᵀ
//! (SynGrasp's `SGgraspStiffness`): contact, joint and synergy compliances in series.

use crate::analysis::quasistatic::spd_solve_in_place;
use crate::model::grasp::{GraspData, GraspModel};
use nalgebra::{DMatrix, Matrix6};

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
    solved: DMatrix<f64>,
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
            solved: DMatrix::zeros(nl, 6),
        }
    }
}

/// Computes the grasp stiffness into `out.k`. Returns `false` if the equivalent
/// compliance is not positive definite (impossible for SPD stiffness).
///
/// # Performance
/// No allocation.
pub fn grasp_stiffness(model: &GraspModel, grasp: &GraspData, out: &mut StiffnessData) -> bool {
    crate::math::linalg::copy_to(model.kc_inv(), &mut out.compliance);
    if let Some(series) = model.series_compliance() {
        // S = I: J Kq⁻¹ Jᵀ + J Kz⁻¹ Jᵀ = J (Kq⁻¹ + Kz⁻¹) Jᵀ, one product.
        crate::math::linalg::mul_to(&grasp.j, series, &mut out.j_kq);
        crate::math::linalg::gemm(&mut out.compliance, 1.0, &out.j_kq, &grasp.jt, 1.0);
    } else {
        crate::math::linalg::mul_to(&grasp.j, model.kq_inv(), &mut out.j_kq);
        crate::math::linalg::gemm(&mut out.compliance, 1.0, &out.j_kq, &grasp.jt, 1.0);
        crate::math::linalg::mul_to(&grasp.js, model.kz_inv(), &mut out.js_kz);
        crate::math::linalg::gemm(&mut out.compliance, 1.0, &out.js_kz, &grasp.jst, 1.0);
    }
    crate::math::linalg::copy_to(&out.compliance, &mut out.chol);
    crate::math::linalg::copy_to(&grasp.gt, &mut out.solved);
    if !spd_solve_in_place(&mut out.chol, &mut out.solved) {
        out.k = Matrix6::zeros();
        return false;
    }
    crate::math::linalg::mul_to(&grasp.g, &out.solved, &mut out.k);
    // Symmetrise: K is symmetric in exact arithmetic.
    out.k = (out.k + out.k.transpose()) * 0.5;
    true
}
