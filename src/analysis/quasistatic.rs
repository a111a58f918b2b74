//! The compliant quasi-static model (Prattichizzo, Malvezzi, Bicchi, RSS 2010;
//! SynGrasp's `SGquasistaticMaps` and `SGquasistatic`).
//!
//! For a synergy reference variation Δz_r the linearised equilibrium of hand and
//! object gives
//! Δu = V Δz_r, Δλ = P Δz_r, Δq = Q Δz_r, Δτ = T Δz_r, Δz = Y Δz_r, with
//!
//! ```text
//! Pq = (I − Kc Gᵀ (G Kc Gᵀ)⁻¹ G) Kc J     Vq = (G Kc Gᵀ)⁻¹ G Kc J
//! Uq = Jᵀ Pq                              X  = (Uq + Kq)⁻¹ Kq
//! Z  = Sᵀ Uq X S                          Y  = (Z + Kz)⁻¹ Kz
//! V = Vq X S Y   P = Pq X S Y   Q = X S Y   T = Uq X S Y
//! ```
//!
//! For a fully actuated hand (S = I) the joint and synergy springs act in series,
//! Ks = (Kq⁻¹ + Kz⁻¹)⁻¹, and the same maps follow from one factorisation of
//! Uq + Ks, solved for the nl columns of Pqᵀ rather than twice for nq columns:
//!
//! ```text
//! W = (Uq + Ks)⁻¹ Pqᵀ      Q = (Uq + Ks)⁻¹ Ks = I − W J     P = Pq Q = Wᵀ Ks
//! T = Uq Q = Jᵀ P          Y = X⁻¹ Q = Q + Kq⁻¹ T           V = Vq Q
//! ```
//!
//! (Q = X Y = (Uq + Kq)⁻¹ Kq (Uq X + Kz)⁻¹ Kz = ((I + Kz Kq⁻¹) Uq + Kz)⁻¹ Kz, and
//! (I + Kz Kq⁻¹)⁻¹ Kz = Ks; Uq = Jᵀ Pq.) The sparse J and the usually diagonal
//! stiffness are right factors there, whose zeros the product kernel skips.
//!
//! Every size follows `nl`, the row count of H, so soft-finger and complete
//! contacts are handled (SynGrasp assumes 3 rows per contact and fails there).
//! Geometric stiffness terms (Kju, Kjq, Ksz) are zero, as in SynGrasp's default.

use crate::model::grasp::{GraspData, GraspModel};
use nalgebra::{Cholesky, DMatrix, DVector, Matrix6};

/// Smallest accepted ratio of the smallest to the largest squared Cholesky pivot
/// of G·Kc·Gᵀ: below it the grasp cannot resist some object wrench.
const SINGULAR_PIVOT_RATIO: f64 = 1e-12;

/// Outcome of a quasi-static update.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QuasiStaticStatus {
    /// Maps computed.
    Ok,
    /// G·Kc·Gᵀ is singular: the contacts do not constrain every object motion
    /// (for example two point contacts, or all contacts on one line).
    SingularGrasp,
    /// Uq + Kq or Z + Kz is not positive definite (cannot happen for SPD
    /// stiffness; reported rather than producing NaN).
    SingularHand,
}

/// Buffers and results of the quasi-static maps.
#[derive(Debug, Clone)]
pub struct QuasiStaticData {
    /// Δz_r → object motion Δu (6 × nz).
    pub v: DMatrix<f64>,
    /// Δz_r → contact forces Δλ (nl × nz).
    pub p: DMatrix<f64>,
    /// Δz_r → joint motion Δq (nq × nz).
    pub q: DMatrix<f64>,
    /// Δz_r → joint torques Δτ (nq × nz).
    pub t: DMatrix<f64>,
    /// Δz_r → actual synergy values Δz (nz × nz).
    pub y: DMatrix<f64>,
    /// Joint motion → object motion, without synergies (6 × nq).
    pub vq: DMatrix<f64>,
    /// Joint motion → contact forces (nl × nq).
    pub pq: DMatrix<f64>,
    /// Uq = Jᵀ Pq (nq × nq).
    pub uq: DMatrix<f64>,
    /// Z = Sᵀ Uq X S (nz × nz; not formed for S = I).
    z: DMatrix<f64>,
    /// (G Kc Gᵀ)⁻¹.
    pub gkg_inv: Matrix6<f64>,
    /// Kc Gᵀ (nl × 6).
    pub kc_gt: DMatrix<f64>,
    kc_j: DMatrix<f64>,
    g_kc: DMatrix<f64>,
    gkcj: DMatrix<f64>,
    pinv_gk: DMatrix<f64>,
    pqt: DMatrix<f64>,
    xs: DMatrix<f64>,
    uq_xs: DMatrix<f64>,
    chol_q: DMatrix<f64>,
    chol_z: DMatrix<f64>,
    /// S = I: W = (Uq + Ks)⁻¹ Pqᵀ (nq × nl), Wᵀ, Pᵀ and Tᵀ Kq⁻¹.
    w: DMatrix<f64>,
    wt: DMatrix<f64>,
    yt: DMatrix<f64>,
    /// Status of the last update.
    pub status: QuasiStaticStatus,
}

impl QuasiStaticData {
    /// Allocates the buffers for `model`.
    pub fn new(model: &GraspModel) -> Self {
        let (nl, nq, nz) = (model.nl, model.nq(), model.nz());
        QuasiStaticData {
            v: DMatrix::zeros(6, nz),
            p: DMatrix::zeros(nl, nz),
            q: DMatrix::zeros(nq, nz),
            t: DMatrix::zeros(nq, nz),
            y: DMatrix::zeros(nz, nz),
            vq: DMatrix::zeros(6, nq),
            pq: DMatrix::zeros(nl, nq),
            uq: DMatrix::zeros(nq, nq),
            z: DMatrix::zeros(nz, nz),
            gkg_inv: Matrix6::zeros(),
            kc_gt: DMatrix::zeros(nl, 6),
            kc_j: DMatrix::zeros(nl, nq),
            g_kc: DMatrix::zeros(6, nl),
            gkcj: DMatrix::zeros(6, nq),
            pinv_gk: DMatrix::zeros(nl, 6),
            pqt: DMatrix::zeros(nq, nl),
            xs: DMatrix::zeros(nq, nz),
            uq_xs: DMatrix::zeros(nq, nz),
            chol_q: DMatrix::zeros(nq, nq),
            chol_z: DMatrix::zeros(nz, nz),
            w: DMatrix::zeros(nq, nl),
            wt: DMatrix::zeros(nl, nq),
            yt: DMatrix::zeros(nq, nz),
            status: QuasiStaticStatus::Ok,
        }
    }
}

/// Factorises the SPD matrix in `buf` in place and overwrites `rhs` with `buf⁻¹ rhs`.
/// Returns `false` (and leaves `rhs` unspecified) when `buf` is not positive definite.
/// On return `buf` holds the factor's transpose Lᵀ in its upper triangle (its
/// strict lower triangle is unspecified).
///
/// `Cholesky::new` takes its matrix by value and factorises it in place; the
/// buffer is moved out and back, so nothing is allocated. The two triangular
/// solves (`L y = b`, then `Lᵀ x = y` on the transposed factor) are
/// [`crate::math::linalg::triangular_solve_in_place`]'s column sweeps:
/// `Cholesky::solve_mut` solves with Lᵀ by dot products, which took half the time
/// of a 20 × 20 solve.
pub(crate) fn spd_solve_in_place(buf: &mut DMatrix<f64>, rhs: &mut DMatrix<f64>) -> bool {
    let (r, c) = buf.shape();
    let m = std::mem::replace(buf, DMatrix::zeros(0, 0));
    match Cholesky::new(m) {
        Some(ch) => {
            *buf = ch.unpack_dirty();
            crate::math::linalg::triangular_solve_in_place(buf, rhs, true);
            buf.transpose_mut();
            crate::math::linalg::triangular_solve_in_place(buf, rhs, false);
            true
        }
        None => {
            *buf = DMatrix::zeros(r, c);
            false
        }
    }
}

/// Inverts the 6×6 SPD matrix `m`, or `None` when it is numerically singular.
pub fn spd_inverse6(m: &Matrix6<f64>) -> Option<Matrix6<f64>> {
    let ch = Cholesky::new(*m)?;
    let l = ch.l_dirty();
    let (mut lo, mut hi) = (f64::INFINITY, 0.0_f64);
    for i in 0..6 {
        let d = l[(i, i)] * l[(i, i)];
        lo = lo.min(d);
        hi = hi.max(d);
    }
    // Negated so that a NaN pivot also counts as singular.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    if !(lo > SINGULAR_PIVOT_RATIO * hi) {
        return None;
    }
    Some(ch.inverse())
}

/// Computes the quasi-static maps for the current grasp matrices.
///
/// # Performance
/// No allocation: writes into `qs`.
pub fn quasistatic_maps(
    model: &GraspModel,
    grasp: &GraspData,
    qs: &mut QuasiStaticData,
) -> QuasiStaticStatus {
    qs.status = compute(model, grasp, qs);
    qs.status
}

fn compute(model: &GraspModel, grasp: &GraspData, qs: &mut QuasiStaticData) -> QuasiStaticStatus {
    let g = &grasp.g;
    let j = &grasp.j;
    // Kc Gᵀ and G Kc Gᵀ
    // Kc Gᵀ = (G Kc)ᵀ (Kc symmetric): Kc as the right factor, where the product
    // kernel skips the zeros of a diagonal stiffness.
    crate::math::linalg::mul_to(g, &model.kc, &mut qs.g_kc);
    qs.g_kc.transpose_to(&mut qs.kc_gt);
    let mut gkg = Matrix6::zeros();
    crate::math::linalg::mul_to(g, &qs.kc_gt, &mut gkg);
    let Some(gkg_inv) = spd_inverse6(&gkg) else {
        return QuasiStaticStatus::SingularGrasp;
    };
    qs.gkg_inv = gkg_inv;
    // Vq = (G Kc Gᵀ)⁻¹ G Kc J, using Kcᵀ = Kc
    crate::math::linalg::mul_to(&model.kc, j, &mut qs.kc_j);
    crate::math::linalg::mul_to(g, &qs.kc_j, &mut qs.gkcj);
    crate::math::linalg::mul_to(&qs.gkg_inv, &qs.gkcj, &mut qs.vq);
    // Pq = Kc J − Kc Gᵀ (G Kc Gᵀ)⁻¹ (G Kc J)
    crate::math::linalg::mul_to(&qs.kc_gt, &qs.gkg_inv, &mut qs.pinv_gk);
    crate::math::linalg::copy_to(&qs.kc_j, &mut qs.pq);
    crate::math::linalg::gemm(&mut qs.pq, -1.0, &qs.pinv_gk, &qs.gkcj, 1.0);
    // Uq = Jᵀ Pq ; X = (Uq + Kq)⁻¹ Kq
    // Uq = Jᵀ Kc' J with Kc' = Kc − Kc Gᵀ(G Kc Gᵀ)⁻¹G Kc symmetric, so Uq = Pqᵀ J:
    // the same matrix with the sparse J as the right factor, which the product
    // kernel exploits (each contact row involves only its own finger's joints).
    qs.pq.transpose_to(&mut qs.pqt);
    crate::math::linalg::mul_to(&qs.pqt, &grasp.j, &mut qs.uq);
    match model.series_stiffness() {
        Some(ks) => full_actuation_maps(model, grasp, ks, qs),
        None => synergy_maps(model, qs),
    }
}

/// X S, Z, Y and the maps for synergies (the formulas of the module doc).
fn synergy_maps(model: &GraspModel, qs: &mut QuasiStaticData) -> QuasiStaticStatus {
    // X S = (Uq + Kq)⁻¹ Kq S: solving for the nz columns of X S rather than the
    // nq columns of X (which `joint_map` computes on request).
    crate::math::linalg::copy_to(&qs.uq, &mut qs.chol_q);
    crate::math::linalg::add_to(&model.kq, &mut qs.chol_q);
    crate::math::linalg::copy_to(model.kq_s(), &mut qs.xs);
    if !spd_solve_in_place(&mut qs.chol_q, &mut qs.xs) {
        return QuasiStaticStatus::SingularHand;
    }
    // Z = Sᵀ Uq X S ; Y = (Z + Kz)⁻¹ Kz
    crate::math::linalg::mul_to(&qs.uq, &qs.xs, &mut qs.uq_xs);
    crate::math::linalg::mul_to(model.synergies.st(), &qs.uq_xs, &mut qs.z);
    crate::math::linalg::copy_to(&qs.z, &mut qs.chol_z);
    crate::math::linalg::add_to(&model.kz, &mut qs.chol_z);
    crate::math::linalg::copy_to(&model.kz, &mut qs.y);
    if !spd_solve_in_place(&mut qs.chol_z, &mut qs.y) {
        return QuasiStaticStatus::SingularHand;
    }
    // Q = X S Y ; V = Vq Q ; P = Pq Q ; T = Uq Q
    crate::math::linalg::mul_to(&qs.xs, &qs.y, &mut qs.q);
    crate::math::linalg::mul_to(&qs.vq, &qs.q, &mut qs.v);
    crate::math::linalg::mul_to(&qs.pq, &qs.q, &mut qs.p);
    crate::math::linalg::mul_to(&qs.uq, &qs.q, &mut qs.t);
    QuasiStaticStatus::Ok
}

/// The maps for S = I from one factorisation of Uq + Ks (the module doc).
fn full_actuation_maps(
    model: &GraspModel,
    grasp: &GraspData,
    ks: &DMatrix<f64>,
    qs: &mut QuasiStaticData,
) -> QuasiStaticStatus {
    // W = (Uq + Ks)⁻¹ Pqᵀ
    crate::math::linalg::copy_to(&qs.uq, &mut qs.chol_q);
    crate::math::linalg::add_to(ks, &mut qs.chol_q);
    crate::math::linalg::copy_to(&qs.pqt, &mut qs.w);
    if !spd_solve_in_place(&mut qs.chol_q, &mut qs.w) {
        return QuasiStaticStatus::SingularHand;
    }
    // Q = I − W J (Uq = Pqᵀ J)
    crate::math::linalg::mul_to(&qs.w, &grasp.j, &mut qs.q);
    qs.q.neg_mut();
    for i in 0..qs.q.nrows() {
        qs.q[(i, i)] += 1.0;
    }
    // P = Wᵀ Ks (Pᵀ = Qᵀ Pqᵀ = Ks (Uq + Ks)⁻¹ Pqᵀ)
    qs.w.transpose_to(&mut qs.wt);
    crate::math::linalg::mul_to(&qs.wt, ks, &mut qs.p);
    // T = Jᵀ P, as (Pᵀ J)ᵀ; the Pᵀ goes in `w`, which is done with.
    qs.p.transpose_to(&mut qs.w);
    crate::math::linalg::mul_to(&qs.w, &grasp.j, &mut qs.uq_xs);
    qs.uq_xs.transpose_to(&mut qs.t);
    // Y = Q + Kq⁻¹ T = Q + (Tᵀ Kq⁻¹)ᵀ
    crate::math::linalg::mul_to(&qs.uq_xs, model.kq_inv(), &mut qs.yt);
    qs.yt.transpose_to(&mut qs.y);
    crate::math::linalg::add_to(&qs.q, &mut qs.y);
    // V = Vq Q
    crate::math::linalg::mul_to(&qs.vq, &qs.q, &mut qs.v);
    QuasiStaticStatus::Ok
}

/// X = (Uq + Kq)⁻¹ Kq (nq × nq): reference joint motion → joint motion without
/// synergies. Not part of the per-update path (allocates).
pub fn joint_map(model: &GraspModel, qs: &QuasiStaticData) -> Option<DMatrix<f64>> {
    let a = &qs.uq + &model.kq;
    Some(Cholesky::new(a)?.solve(&model.kq))
}

/// The quasi-static response to a synergy reference variation Δz_r
/// (SynGrasp's `SGquasistatic`).
#[derive(Debug, Clone, PartialEq)]
pub struct QuasiStaticSolution {
    /// Object motion Δu (6).
    pub delta_u: DVector<f64>,
    /// Contact force variation Δλ (nl).
    pub delta_lambda: DVector<f64>,
    /// Joint torque variation Δτ (nq).
    pub delta_tau: DVector<f64>,
    /// Joint motion Δq (nq).
    pub delta_q: DVector<f64>,
    /// Synergy force variation Δσ = Z Y Δz_r = Sᵀ T Δz_r (nz).
    pub delta_sigma: DVector<f64>,
    /// Actual synergy variation Δz (nz).
    pub delta_z: DVector<f64>,
    /// Reference joint variation Δq_r = S Δz_r (nq).
    pub delta_qr: DVector<f64>,
}

/// Evaluates the maps for `delta_zr` (length nz, checked by the caller).
pub fn quasistatic_solution(
    model: &GraspModel,
    qs: &QuasiStaticData,
    delta_zr: &DVector<f64>,
) -> QuasiStaticSolution {
    let delta_tau = &qs.t * delta_zr;
    QuasiStaticSolution {
        delta_u: &qs.v * delta_zr,
        delta_lambda: &qs.p * delta_zr,
        delta_q: &qs.q * delta_zr,
        delta_sigma: model.synergies.st() * &delta_tau,
        delta_tau,
        delta_z: &qs.y * delta_zr,
        delta_qr: model.synergies.s() * delta_zr,
    }
}
