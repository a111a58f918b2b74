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
//! with the compliance Cs = Kq⁻¹ + Kz⁻¹, and the hand in series with the contacts
//! has the equivalent contact stiffness Kceq = (Kc⁻¹ + J Cs Jᵀ)⁻¹, the matrix of
//! the grasp stiffness K = G Kceq Gᵀ ([`crate::analysis::stiffness`]). A reference
//! motion Δq_r then gives Δλ = Kceq (J Δq_r − Gᵀ Δu) with G Δλ = 0, so every map
//! follows from the stiffness stage's one factorisation of the nl × nl Kc⁻¹ +
//! J Cs Jᵀ (solved for Gᵀ and J) and the 6 × 6 K:
//!
//! ```text
//! V = K⁻¹ (Kceq Gᵀ)ᵀ J     P = Kceq J − (Kceq Gᵀ) V
//! T = Jᵀ P                 Q = I − Cs T              Y = I − Kz⁻¹ T
//! ```
//!
//! (Δτ = Jᵀ Δλ = Ks (Δq_r − Δq) with Ks = Cs⁻¹, and Δσ = Δτ = Kz (Δz_r − Δz).)
//! These are SynGrasp's maps: P = Pq X Y with X Y = (Uq + Ks)⁻¹ Ks, by the
//! push-through identity. SynGrasp's formulas factorise the nq × nq Uq + Kq and
//! Z + Kz instead; the sparse J and the usually diagonal compliances are right
//! factors here, whose zeros the product kernel skips.
//!
//! Every size follows `nl`, the row count of H, so soft-finger and complete
//! contacts are handled (SynGrasp assumes 3 rows per contact and fails there).
//! Geometric stiffness terms (Kju, Kjq, Ksz) are zero, as in SynGrasp's default.

use crate::analysis::stiffness::StiffnessData;
use crate::model::grasp::{GraspData, GraspModel};
use nalgebra::{Cholesky, DMatrix, DMatrixView, DVector, Matrix6};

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
    /// Joint motion → object motion, without synergies (6 × nq): [`vq`](Self::vq).
    vq: DMatrix<f64>,
    /// Joint motion → contact forces (nl × nq): [`pq`](Self::pq).
    pq: DMatrix<f64>,
    /// Whether `vq` and `pq` belong to the last update.
    rigid: bool,
    /// Uq = Jᵀ Pq (nq × nq; synergies only, not formed for S = I).
    uq: DMatrix<f64>,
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
    /// S = I: (Kceq Gᵀ)ᵀ (6 × nl), (Kceq Gᵀ)ᵀ J (6 × nq), Pᵀ (nq × nl),
    /// Tᵀ = Pᵀ J and Tᵀ Cs or Tᵀ Kz⁻¹ (nq × nq).
    ft: DMatrix<f64>,
    ftj: DMatrix<f64>,
    pt: DMatrix<f64>,
    ptj: DMatrix<f64>,
    ptj_c: DMatrix<f64>,
    /// Status of the last update.
    pub status: QuasiStaticStatus,
}

impl QuasiStaticData {
    /// Allocates the buffers for `model`.
    pub fn new(model: &GraspModel) -> Self {
        let (nl, nq, nz) = (model.nl, model.nq(), model.nz());
        // The synergy formulas' buffers (empty for S = I), and those of S = I
        // (empty for synergies).
        let full = model.synergies.is_identity();
        let (sq, sz) = if full { (0, 0) } else { (nq, nz) };
        let (fl, fq) = if full { (nl, nq) } else { (0, 0) };
        QuasiStaticData {
            v: DMatrix::zeros(6, nz),
            p: DMatrix::zeros(nl, nz),
            q: DMatrix::zeros(nq, nz),
            t: DMatrix::zeros(nq, nz),
            y: DMatrix::zeros(nz, nz),
            vq: DMatrix::zeros(6, nq),
            pq: DMatrix::zeros(nl, nq),
            uq: DMatrix::zeros(sq, sq),
            z: DMatrix::zeros(sz, sz),
            gkg_inv: Matrix6::zeros(),
            kc_gt: DMatrix::zeros(nl, 6),
            kc_j: DMatrix::zeros(nl, nq),
            g_kc: DMatrix::zeros(6, nl),
            gkcj: DMatrix::zeros(6, nq),
            pinv_gk: DMatrix::zeros(nl, 6),
            pqt: DMatrix::zeros(sq, nl),
            xs: DMatrix::zeros(sq, sz),
            uq_xs: DMatrix::zeros(sq, sz),
            chol_q: DMatrix::zeros(sq, sq),
            chol_z: DMatrix::zeros(sz, sz),
            ft: DMatrix::zeros(6, fl),
            ftj: DMatrix::zeros(6, fq),
            pt: DMatrix::zeros(fq, fl),
            ptj: DMatrix::zeros(fq, fq),
            ptj_c: DMatrix::zeros(fq, fq),
            rigid: false,
            status: QuasiStaticStatus::Ok,
        }
    }

    /// Vq = (G Kc Gᵀ)⁻¹ G Kc J (6 × nq): joint motion → object motion with the
    /// joints held rigid. Part of the synergy formulas, so formed by every update
    /// of a synergy hand; a fully actuated hand's maps do without it, and it is
    /// formed on request by [`rigid_hand_maps`] (`None` until then).
    pub fn vq(&self) -> Option<&DMatrix<f64>> {
        self.rigid.then_some(&self.vq)
    }

    /// Pq = (I − Kc Gᵀ (G Kc Gᵀ)⁻¹ G) Kc J (nl × nq): joint motion → contact
    /// forces with the joints held rigid; `None` as for [`vq`](Self::vq).
    pub fn pq(&self) -> Option<&DMatrix<f64>> {
        self.rigid.then_some(&self.pq)
    }

    /// Marks Vq and Pq stale (an update that did not reach the maps).
    pub(crate) fn clear_rigid(&mut self) {
        self.rigid = false;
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

/// Computes the quasi-static maps for the current grasp matrices. For a fully
/// actuated hand (S = I) they are built on the equivalent contact stiffness in
/// `stiffness`, which must hold the [`grasp_stiffness`] of the same grasp (the
/// update runs that stage first).
///
/// # Performance
/// No allocation: writes into `qs`.
///
/// [`grasp_stiffness`]: crate::analysis::stiffness::grasp_stiffness
pub fn quasistatic_maps(
    model: &GraspModel,
    grasp: &GraspData,
    stiffness: &StiffnessData,
    qs: &mut QuasiStaticData,
) -> QuasiStaticStatus {
    qs.status = compute(model, grasp, stiffness, qs);
    qs.status
}

fn compute(
    model: &GraspModel,
    grasp: &GraspData,
    stiffness: &StiffnessData,
    qs: &mut QuasiStaticData,
) -> QuasiStaticStatus {
    let g = &grasp.g;
    // Kc Gᵀ and G Kc Gᵀ
    // Kc Gᵀ = (G Kc)ᵀ (Kc symmetric): Kc as the right factor, where the product
    // kernel skips the zeros of a diagonal stiffness.
    match model.kc_diagonal() {
        Some(kc) => crate::math::linalg::mul_diagonal_to(g, kc, &mut qs.g_kc),
        None => crate::math::linalg::mul_to(g, &model.kc, &mut qs.g_kc),
    }
    qs.g_kc.transpose_to(&mut qs.kc_gt);
    let mut gkg = Matrix6::zeros();
    crate::math::linalg::mul_to(g, &qs.kc_gt, &mut gkg);
    let Some(gkg_inv) = spd_inverse6(&gkg) else {
        return QuasiStaticStatus::SingularGrasp;
    };
    qs.gkg_inv = gkg_inv;
    qs.rigid = false;
    match (model.series_compliance(), stiffness.kceq_j()) {
        (Some(cs), Some(kceq_j)) => full_actuation_maps(model, grasp, stiffness, kceq_j, cs, qs),
        _ => {
            rigid_maps(model, grasp, qs);
            synergy_maps(model, grasp, qs)
        }
    }
}

/// Vq and Pq from Kc Gᵀ and (G Kc Gᵀ)⁻¹ (the module doc).
fn rigid_maps(model: &GraspModel, grasp: &GraspData, qs: &mut QuasiStaticData) {
    let (g, j) = (&grasp.g, &grasp.j);
    // Vq = (G Kc Gᵀ)⁻¹ G Kc J, using Kcᵀ = Kc
    crate::math::linalg::mul_to(&model.kc, j, &mut qs.kc_j);
    crate::math::linalg::mul_to(g, &qs.kc_j, &mut qs.gkcj);
    crate::math::linalg::mul_to(&qs.gkg_inv, &qs.gkcj, &mut qs.vq);
    // Pq = Kc J − Kc Gᵀ (G Kc Gᵀ)⁻¹ (G Kc J)
    crate::math::linalg::mul_to(&qs.kc_gt, &qs.gkg_inv, &mut qs.pinv_gk);
    crate::math::linalg::copy_to(&qs.kc_j, &mut qs.pq);
    crate::math::linalg::gemm(&mut qs.pq, -1.0, &qs.pinv_gk, &qs.gkcj, 1.0);
    qs.rigid = true;
}

/// Forms [`QuasiStaticData::vq`] and [`QuasiStaticData::pq`] for the last
/// update where it did not (a fully actuated hand's; a synergy hand's update
/// forms them itself). Nothing to do after an update whose maps failed.
///
/// # Performance
/// No allocation.
pub fn rigid_hand_maps(model: &GraspModel, grasp: &GraspData, qs: &mut QuasiStaticData) {
    if qs.status == QuasiStaticStatus::Ok && !qs.rigid {
        rigid_maps(model, grasp, qs);
    }
}

/// Uq, X S, Z, Y and the maps for synergies (the formulas of the module doc).
fn synergy_maps(
    model: &GraspModel,
    grasp: &GraspData,
    qs: &mut QuasiStaticData,
) -> QuasiStaticStatus {
    // Uq = Jᵀ Kc' J with Kc' = Kc − Kc Gᵀ(G Kc Gᵀ)⁻¹G Kc symmetric, so Uq = Pqᵀ J:
    // the same matrix with the sparse J as the right factor, which the product
    // kernel exploits (each contact row involves only its own finger's joints).
    qs.pq.transpose_to(&mut qs.pqt);
    crate::math::linalg::mul_to(&qs.pqt, &grasp.j, &mut qs.uq);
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

/// The maps for S = I on the equivalent contact stiffness (the module doc):
/// `kceq_j` = Kceq J and `cs` = Kq⁻¹ + Kz⁻¹.
fn full_actuation_maps(
    model: &GraspModel,
    grasp: &GraspData,
    stiffness: &StiffnessData,
    kceq_j: DMatrixView<'_, f64>,
    cs: &DMatrix<f64>,
    qs: &mut QuasiStaticData,
) -> QuasiStaticStatus {
    let Some(k_inv) = spd_inverse6(&stiffness.k) else {
        return QuasiStaticStatus::SingularGrasp;
    };
    // V = K⁻¹ (Kceq Gᵀ)ᵀ J, with the sparse J as the right factor.
    let f = stiffness.kceq_gt();
    f.transpose_to(&mut qs.ft);
    crate::math::linalg::mul_to(&qs.ft, &grasp.j, &mut qs.ftj);
    crate::math::linalg::mul_to(&k_inv, &qs.ftj, &mut qs.v);
    // P = Kceq J − (Kceq Gᵀ) V
    qs.p.copy_from(&kceq_j);
    crate::math::linalg::gemm(&mut qs.p, -1.0, &f, &qs.v, 1.0);
    // T = Jᵀ P = (Pᵀ J)ᵀ
    qs.p.transpose_to(&mut qs.pt);
    crate::math::linalg::mul_to(&qs.pt, &grasp.j, &mut qs.ptj);
    qs.ptj.transpose_to(&mut qs.t);
    // Q = I − Cs T and Y = I − Kz⁻¹ T. Diagonal compliances scale T's rows
    // (each entry −(0 + cᵢ Tᵢⱼ), as the product kernel forms it); others as
    // I − (Tᵀ C)ᵀ for the symmetric C.
    if let Some((cs, kz)) = model.series_diagonals() {
        let n = qs.t.nrows();
        for (d, out) in [(cs, &mut qs.q), (kz, &mut qs.y)] {
            let cols = out.as_mut_slice().chunks_exact_mut(n);
            for (j, (oc, tc)) in cols.zip(qs.t.as_slice().chunks_exact(n)).enumerate() {
                for ((o, &t), &c) in oc.iter_mut().zip(tc).zip(d) {
                    *o = -(0.0 + c * t);
                }
                oc[j] += 1.0;
            }
        }
        return QuasiStaticStatus::Ok;
    }
    for (c, out) in [(cs, &mut qs.q), (model.kz_inv(), &mut qs.y)] {
        crate::math::linalg::mul_to(&qs.ptj, c, &mut qs.ptj_c);
        qs.ptj_c.transpose_to(out);
        out.neg_mut();
        for i in 0..out.nrows() {
            out[(i, i)] += 1.0;
        }
    }
    QuasiStaticStatus::Ok
}

/// X = (Uq + Kq)⁻¹ Kq (nq × nq): reference joint motion → joint motion without
/// synergies, with Uq = Pqᵀ J. Not part of the per-update path (allocates).
pub fn joint_map(
    model: &GraspModel,
    grasp: &GraspData,
    qs: &QuasiStaticData,
) -> Option<DMatrix<f64>> {
    let a = qs.pq.transpose() * &grasp.j + &model.kq;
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
