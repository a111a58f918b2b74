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
//! These are SynGrasp's formulas; graspkit computes the same maps another way.
//! The joint springs Kq and the synergy springs Kz act in series: Δq = S Δz_r −
//! Cs Δτ with the compliance Cs = Kq⁻¹ + S Kz⁻¹ Sᵀ (Kq⁻¹ + Kz⁻¹ for a fully
//! actuated hand, S = I). The hand in series with the contacts has the equivalent
//! contact stiffness Kceq = (Kc⁻¹ + J Cs Jᵀ)⁻¹, the matrix of the grasp stiffness
//! K = G Kceq Gᵀ ([`crate::analysis::stiffness`]). A reference Δz_r then gives
//! Δλ = Kceq (J S Δz_r − Gᵀ Δu) with G Δλ = 0, so every map follows from the
//! stiffness stage's one factorisation of the nl × nl Kc⁻¹ + J Cs Jᵀ (solved for
//! Gᵀ and J S, or inverted where J S has more columns than rows) and the 6 × 6 K:
//!
//! ```text
//! V = K⁻¹ (Kceq Gᵀ)ᵀ J S   P = Kceq J S − (Kceq Gᵀ) V   T = Jᵀ P
//! Y = I − Kz⁻¹ Sᵀ T        Q = S Y − Kq⁻¹ T
//! ```
//!
//! (Δτ = Jᵀ Δλ; Δσ = Sᵀ Δτ = Kz (Δz_r − Δz); Δq = S Δz − Kq⁻¹ Δτ.) For S = I,
//! Q = I − Cs T and Y = I − Kz⁻¹ T. SynGrasp's formulas factorise the nq × nq
//! Uq + Kq and the nz × nz Z + Kz instead (P = Pq X S Y with X S Y = (Uq + Kq)⁻¹
//! Kq S (Z + Kz)⁻¹ Kz, by the push-through identity); the sparse J and the
//! usually diagonal compliances are right factors here, whose zeros the product
//! kernel skips. Vq and Pq, the maps with the joints held rigid, are formed on
//! request ([`rigid_hand_maps`]).
//!
//! Every size follows `nl`, the row count of H, so soft-finger and complete
//! contacts are handled (SynGrasp assumes 3 rows per contact and fails there).
//! Geometric stiffness terms (Kju, Kjq, Ksz) are zero, as in SynGrasp's default.

use crate::analysis::stiffness::StiffnessData;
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
    /// The equivalent compliance Kc⁻¹ + J Cs Jᵀ of the stiffness stage is not
    /// positive definite (cannot happen for SPD stiffness; reported rather than
    /// producing NaN).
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
    /// Joint motion → object motion with the joints held rigid (6 × nq):
    /// [`vq`](Self::vq).
    vq: DMatrix<f64>,
    /// Joint motion → contact forces with the joints held rigid (nl × nq):
    /// [`pq`](Self::pq).
    pq: DMatrix<f64>,
    /// Whether `vq` and `pq` belong to the last update.
    rigid: bool,
    /// The Cholesky factor of G Kc Gᵀ ([`gkg_inv`](Self::gkg_inv)).
    gkg: Option<Cholesky<f64, nalgebra::U6>>,
    /// K⁻¹ ([`k_inv`](Self::k_inv)).
    k_inv: Matrix6<f64>,
    /// Kc Gᵀ (nl × 6).
    pub kc_gt: DMatrix<f64>,
    kc_j: DMatrix<f64>,
    g_kc: DMatrix<f64>,
    gkcj: DMatrix<f64>,
    pinv_gk: DMatrix<f64>,
    /// (Kceq Gᵀ)ᵀ (6 × nl), (Kceq Gᵀ)ᵀ J S (6 × nz), Pᵀ (nz × nl), Pᵀ J (nz × nq).
    ft: DMatrix<f64>,
    ftj: DMatrix<f64>,
    pt: DMatrix<f64>,
    ptj: DMatrix<f64>,
    /// S = I with a non-diagonal Kq⁻¹ or Kz⁻¹: Tᵀ Cs or Tᵀ Kz⁻¹ (nq × nq).
    ptj_c: DMatrix<f64>,
    /// Synergies: Sᵀ T = Pᵀ J S and Kz⁻¹ Sᵀ T (nz × nz), Kq⁻¹ T (nq × nz).
    w: DMatrix<f64>,
    kz_w: DMatrix<f64>,
    kq_t: DMatrix<f64>,
    /// Status of the last update.
    pub status: QuasiStaticStatus,
}

impl QuasiStaticData {
    /// Allocates the buffers for `model`.
    pub fn new(model: &GraspModel) -> Self {
        let (nl, nq, nz) = (model.nl, model.nq(), model.nz());
        // The buffers of S = I (empty for synergies), and those of synergies
        // (empty for S = I).
        let full = model.synergies.is_identity();
        let fq = if full { nq } else { 0 };
        let (sq, sz) = if full { (0, 0) } else { (nq, nz) };
        QuasiStaticData {
            v: DMatrix::zeros(6, nz),
            p: DMatrix::zeros(nl, nz),
            q: DMatrix::zeros(nq, nz),
            t: DMatrix::zeros(nq, nz),
            y: DMatrix::zeros(nz, nz),
            vq: DMatrix::zeros(6, nq),
            pq: DMatrix::zeros(nl, nq),
            gkg: None,
            k_inv: Matrix6::zeros(),
            kc_gt: DMatrix::zeros(nl, 6),
            kc_j: DMatrix::zeros(nl, nq),
            g_kc: DMatrix::zeros(6, nl),
            gkcj: DMatrix::zeros(6, nq),
            pinv_gk: DMatrix::zeros(nl, 6),
            ft: DMatrix::zeros(6, nl),
            ftj: DMatrix::zeros(6, nz),
            pt: DMatrix::zeros(nz, nl),
            ptj: DMatrix::zeros(nz, nq),
            ptj_c: DMatrix::zeros(fq, fq),
            w: DMatrix::zeros(sz, sz),
            kz_w: DMatrix::zeros(sz, sz),
            kq_t: DMatrix::zeros(sq, sz),
            rigid: false,
            status: QuasiStaticStatus::Ok,
        }
    }

    /// Vq = (G Kc Gᵀ)⁻¹ G Kc J (6 × nq): joint motion → object motion with the
    /// joints held rigid. The maps do without it: it is formed on request by
    /// [`rigid_hand_maps`] (`None` until then).
    pub fn vq(&self) -> Option<&DMatrix<f64>> {
        self.rigid.then_some(&self.vq)
    }

    /// Pq = (I − Kc Gᵀ (G Kc Gᵀ)⁻¹ G) Kc J (nl × nq): joint motion → contact
    /// forces with the joints held rigid; `None` as for [`vq`](Self::vq).
    pub fn pq(&self) -> Option<&DMatrix<f64>> {
        self.rigid.then_some(&self.pq)
    }

    /// (G Kc Gᵀ)⁻¹ of the last `Ok` update, from the factor the update's check of
    /// the grasp kept (six solves; the maps do without it); `None` before one.
    pub fn gkg_inv(&self) -> Option<Matrix6<f64>> {
        if self.status != QuasiStaticStatus::Ok {
            return None;
        }
        self.gkg.as_ref().map(cholesky_inverse6)
    }

    /// K⁻¹, the inverse of the grasp stiffness, of the last `Ok` update (the maps
    /// form it); `None` before one.
    pub fn k_inv(&self) -> Option<&Matrix6<f64>> {
        (self.status == QuasiStaticStatus::Ok && self.gkg.is_some()).then_some(&self.k_inv)
    }

    /// Marks Vq, Pq, (G Kc Gᵀ)⁻¹ and K⁻¹ stale (an update that did not reach the
    /// maps).
    pub(crate) fn clear_rigid(&mut self) {
        self.rigid = false;
        self.gkg = None;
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
    spd_factor6(m).map(|ch| cholesky_inverse6(&ch))
}

/// The inverse of L Lᵀ from its Cholesky factor L, as LAPACK's `dpotri`: L⁻¹ by
/// forward substitution, then L⁻ᵀ L⁻¹, one triangle mirrored (so the result is
/// exactly symmetric). About 100 multiply-adds on fixed-size arrays, where
/// nalgebra's `Cholesky::inverse` solves the identity through generic views: a
/// fully actuated update, which forms two of these inverses, took about 0.85 µs
/// longer that way (docs/benchmarks.md).
fn cholesky_inverse6(ch: &Cholesky<f64, nalgebra::U6>) -> Matrix6<f64> {
    let l = ch.l_dirty();
    // li[i][j] = (L⁻¹)ᵢⱼ for j ≤ i.
    let mut li = [[0.0f64; 6]; 6];
    for j in 0..6 {
        li[j][j] = 1.0 / l[(j, j)];
        for i in j + 1..6 {
            let mut s = 0.0;
            for k in j..i {
                s += l[(i, k)] * li[k][j];
            }
            li[i][j] = -s / l[(i, i)];
        }
    }
    let mut inv = Matrix6::zeros();
    for j in 0..6 {
        for i in j..6 {
            let mut s = 0.0;
            for row in &li[i..] {
                s += row[i] * row[j];
            }
            inv[(i, j)] = s;
            inv[(j, i)] = s;
        }
    }
    inv
}

/// The Cholesky factor of the 6×6 SPD matrix `m`, or `None` when `m` is
/// numerically singular (the test of [`spd_inverse6`]).
fn spd_factor6(m: &Matrix6<f64>) -> Option<Cholesky<f64, nalgebra::U6>> {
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
    Some(ch)
}

/// Computes the quasi-static maps for the current grasp matrices, built on the
/// equivalent contact stiffness in `stiffness`, which must hold the
/// [`grasp_stiffness`] of the same grasp (the update runs that stage first).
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
    qs.rigid = false;
    if !stiffness.is_regular() {
        return QuasiStaticStatus::SingularHand;
    }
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
    // The check of the grasp needs the factor only; (G Kc Gᵀ)⁻¹ is formed on
    // request.
    qs.gkg = spd_factor6(&gkg);
    if qs.gkg.is_none() {
        return QuasiStaticStatus::SingularGrasp;
    }
    let Some(k_inv) = spd_inverse6(&stiffness.k) else {
        qs.gkg = None;
        return QuasiStaticStatus::SingularGrasp;
    };
    qs.k_inv = k_inv;
    // V = K⁻¹ (Kceq Gᵀ)ᵀ J S, with J S (the sparse J itself for S = I) as the
    // right factor.
    let f = stiffness.kceq_gt();
    let kceq_js = stiffness.kceq_js();
    f.transpose_to(&mut qs.ft);
    crate::math::linalg::mul_to(&qs.ft, &grasp.js, &mut qs.ftj);
    crate::math::linalg::mul_to(&k_inv, &qs.ftj, &mut qs.v);
    // P = Kceq J S − (Kceq Gᵀ) V
    qs.p.copy_from(&kceq_js);
    crate::math::linalg::gemm(&mut qs.p, -1.0, &f, &qs.v, 1.0);
    // T = Jᵀ P = (Pᵀ J)ᵀ
    qs.p.transpose_to(&mut qs.pt);
    crate::math::linalg::mul_to(&qs.pt, &grasp.j, &mut qs.ptj);
    qs.ptj.transpose_to(&mut qs.t);
    match model.series_compliance() {
        Some(cs) => full_actuation_maps(model, cs, qs),
        None => synergy_maps(model, grasp, qs),
    }
    QuasiStaticStatus::Ok
}

/// Vq and Pq from Kc Gᵀ and (G Kc Gᵀ)⁻¹ (the module doc).
fn rigid_maps(model: &GraspModel, grasp: &GraspData, qs: &mut QuasiStaticData) {
    let (g, j) = (&grasp.g, &grasp.j);
    let Some(gkg_inv) = qs.gkg_inv() else {
        return;
    };
    // Vq = (G Kc Gᵀ)⁻¹ G Kc J, using Kcᵀ = Kc
    crate::math::linalg::mul_to(&model.kc, j, &mut qs.kc_j);
    crate::math::linalg::mul_to(g, &qs.kc_j, &mut qs.gkcj);
    crate::math::linalg::mul_to(&gkg_inv, &qs.gkcj, &mut qs.vq);
    // Pq = Kc J − Kc Gᵀ (G Kc Gᵀ)⁻¹ (G Kc J)
    crate::math::linalg::mul_to(&qs.kc_gt, &gkg_inv, &mut qs.pinv_gk);
    crate::math::linalg::copy_to(&qs.kc_j, &mut qs.pq);
    crate::math::linalg::gemm(&mut qs.pq, -1.0, &qs.pinv_gk, &qs.gkcj, 1.0);
    qs.rigid = true;
}

/// Forms [`QuasiStaticData::vq`] and [`QuasiStaticData::pq`] for the last
/// update where they are not formed yet (the maps do without them). Nothing to
/// do after an update whose maps failed.
///
/// # Performance
/// No allocation.
pub fn rigid_hand_maps(model: &GraspModel, grasp: &GraspData, qs: &mut QuasiStaticData) {
    if qs.status == QuasiStaticStatus::Ok && !qs.rigid {
        rigid_maps(model, grasp, qs);
    }
}

/// Q and Y for S = I from T (the module doc), `cs` = Kq⁻¹ + Kz⁻¹.
fn full_actuation_maps(model: &GraspModel, cs: &DMatrix<f64>, qs: &mut QuasiStaticData) {
    // Q = I − Cs T and Y = I − Kz⁻¹ T. Diagonal compliances scale T's rows;
    // others as I − (Tᵀ C)ᵀ for the symmetric C.
    if let Some((cs, kz)) = model.series_diagonals() {
        crate::math::linalg::identity_minus_diagonal_mul(cs, &qs.t, &mut qs.q);
        crate::math::linalg::identity_minus_diagonal_mul(kz, &qs.t, &mut qs.y);
        return;
    }
    for (c, out) in [(cs, &mut qs.q), (model.kz_inv(), &mut qs.y)] {
        crate::math::linalg::mul_to(&qs.ptj, c, &mut qs.ptj_c);
        qs.ptj_c.transpose_to(out);
        out.neg_mut();
        for i in 0..out.nrows() {
            out[(i, i)] += 1.0;
        }
    }
}

/// Y and Q for synergies from T (the module doc): Y = I − Kz⁻¹ Sᵀ T with Sᵀ T =
/// Pᵀ J S (nz × nz), and Q = S Y − Kq⁻¹ T.
fn synergy_maps(model: &GraspModel, grasp: &GraspData, qs: &mut QuasiStaticData) {
    // Sᵀ T = Sᵀ Jᵀ P = (Pᵀ J S)ᵀ
    crate::math::linalg::mul_to(&qs.pt, &grasp.js, &mut qs.kz_w);
    qs.kz_w.transpose_to(&mut qs.w);
    let diagonals = model.compliance_diagonals();
    match diagonals {
        Some((_, cz)) => crate::math::linalg::identity_minus_diagonal_mul(cz, &qs.w, &mut qs.y),
        None => {
            crate::math::linalg::mul_to(model.kz_inv(), &qs.w, &mut qs.kz_w);
            qs.kz_w.neg_mut();
            crate::math::linalg::copy_to(&qs.kz_w, &mut qs.y);
            for i in 0..qs.y.nrows() {
                qs.y[(i, i)] += 1.0;
            }
        }
    }
    crate::math::linalg::mul_to(model.synergies.s(), &qs.y, &mut qs.q);
    match diagonals {
        Some((cq, _)) => {
            let n = qs.t.nrows();
            let cols = qs.q.as_mut_slice().chunks_exact_mut(n);
            for (qc, tc) in cols.zip(qs.t.as_slice().chunks_exact(n)) {
                for ((o, &t), &c) in qc.iter_mut().zip(tc).zip(cq) {
                    *o -= c * t;
                }
            }
        }
        None => {
            crate::math::linalg::mul_to(model.kq_inv(), &qs.t, &mut qs.kq_t);
            qs.q -= &qs.kq_t;
        }
    }
}

/// X = (Uq + Kq)⁻¹ Kq (nq × nq): reference joint motion → joint motion without
/// synergies, with Uq = Pqᵀ J. `None` before [`rigid_hand_maps`] formed Pq for the
/// last update, or where Uq + Kq is not positive definite. Not part of the
/// per-update path (allocates).
pub fn joint_map(
    model: &GraspModel,
    grasp: &GraspData,
    qs: &QuasiStaticData,
) -> Option<DMatrix<f64>> {
    let a = qs.pq()?.transpose() * &grasp.j + &model.kq;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_6x6_inverse_from_the_factor_is_symmetric_and_matches_nalgebras() {
        // SPD matrices Q diag(d) Qᵀ with condition numbers 1 … 1e10.
        let mut seed = 5u64;
        let mut rnd = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        for case in 0..200 {
            let q = Matrix6::from_fn(|_, _| rnd()).qr().q();
            let kappa = 10f64.powi(case % 11);
            let d = Matrix6::from_diagonal(&nalgebra::Vector6::from_fn(|i, _| {
                kappa.powf(-(i as f64) / 5.0) * (1.0 + 0.1 * rnd())
            }));
            let m = q * d * q.transpose();
            let m = (m + m.transpose()) * 0.5;
            let ours = spd_inverse6(&m).expect("SPD");
            let theirs = Cholesky::new(m).unwrap().inverse();
            assert_eq!(ours, ours.transpose(), "case {case}");
            let scale = theirs.amax();
            let diff = (ours - theirs).amax();
            assert!(
                diff <= 1e-13 * kappa * scale,
                "case {case}: κ {kappa:e}, difference {diff:e} of {scale:e}"
            );
            let residual = (m * ours - Matrix6::identity()).amax();
            assert!(
                residual <= 1e-13 * kappa,
                "case {case}: residual {residual:e}"
            );
        }
    }
}
