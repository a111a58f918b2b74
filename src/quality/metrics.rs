//! Grasp quality metrics (SynGrasp's `grasp_quality_metrics`, Roa & Suárez 2015
//! survey names): minimum singular value of G, grasp isotropy index,
//! manipulability ellipsoid volume, distance to singular configurations,
//! uniformity of transformation; and the Ferrari–Canny ε.
//!
//! The last three use the hand–object Jacobian H_O = G⁺ᵀ J = (G Gᵀ)⁻¹ G J, the map
//! from joint velocities to object twists.

use crate::model::grasp::GraspData;
use nalgebra::{DMatrix, Matrix6};

/// The five matrix metrics.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct QualityMetrics {
    /// σ_min(G) (`SGminSVG`); larger is better.
    pub min_singular_value_g: f64,
    /// σ_min(G) / σ_max(G) (`SGgraspIsotropyIndex`); larger is better, 1 is isotropic.
    pub isotropy_index: f64,
    /// σ_min(H_O) (`SGdistSingularConfiguration`); larger is farther from
    /// singular. Zero when H_O is singular.
    pub dist_singular_configuration: f64,
    /// √det(H_O H_Oᵀ) = Π σᵢ(H_O) (`SGmanipEllipsoidVolume`); larger is better.
    /// Zero when H_O is singular.
    pub manipulability_ellipsoid_volume: f64,
    /// σ_max(H_O) / σ_min(H_O) (`SGunifTransf`); smaller is better. Zero when
    /// H_O is singular (σ_min = 0), where the ratio is undefined.
    pub uniformity_of_transformation: f64,
    /// Whether H_O is rank deficient (the hand cannot move the object in every
    /// direction): σ_min(H_O) ≤ max(6, n_q) · ε · κ(G)² · σ_max(H_O), with the
    /// singular values of H_O itself, ε the machine epsilon and κ(G)² =
    /// (σ_max(G)/σ_min(G))² the round-off amplification of the (G Gᵀ)⁻¹ that
    /// forms H_O (MATLAB's `rank` rule for the matrix as computed). The last
    /// three metrics are then zero (σ_min is round-off); for every regular H_O
    /// they are the computed values, however small.
    pub singular_configuration: bool,
}

/// Buffers of the quality metrics.
#[derive(Debug, Clone)]
pub struct QualityData {
    gj: DMatrix<f64>,
    ho: DMatrix<f64>,
    hot: DMatrix<f64>,
    /// The QR of H_Oᵀ (nq > 6), whose R has H_O's singular values.
    qr: Option<crate::math::cod::HouseholderQr>,
    /// The metrics of the last update.
    pub metrics: QualityMetrics,
}

impl QualityData {
    /// Allocates the buffers for `nq` joints.
    pub fn new(nq: usize) -> Self {
        QualityData {
            gj: DMatrix::zeros(6, nq),
            ho: DMatrix::zeros(6, nq),
            hot: DMatrix::zeros(nq, 6),
            qr: (nq > 6).then(|| crate::math::cod::HouseholderQr::new(nq, 6)),
            metrics: QualityMetrics::default(),
        }
    }
}

fn sorted_eigenvalues(m: &Matrix6<f64>) -> [f64; 6] {
    // Eigenvalues only: no eigenvectors are needed for the metrics.
    let mut ev: [f64; 6] = m.symmetric_eigenvalues().into();
    ev.sort_by(f64::total_cmp);
    ev
}

/// The six singular values of the 6 × n matrix whose transpose `at` holds
/// (n × 6), ascending, by one-sided Jacobi (Hestenes) rotations of the columns
/// of `at`, which it overwrites. The singular values come from the matrix
/// itself, not from its Gram matrix, so each is accurate to a few ulps of σ_max
/// (the Gram matrix's eigenvalues would square the condition number, and lose
/// every σ below √ε·σ_max). With n < 6 the missing values are round-off.
///
/// # Performance
/// No allocation; 6·5/2 column pairs per sweep, a handful of sweeps.
pub(crate) fn singular_values_6(at: &mut DMatrix<f64>) -> [f64; 6] {
    debug_assert_eq!(at.ncols(), 6);
    let n = at.nrows();
    jacobi_singular_values(at.as_mut_slice(), n)
}

/// [`singular_values_6`] of the n × 6 `at` (n > 6, the shape of `qr`) from its
/// QR: the rotations run on the 6 × 6 R (Householder QR is backward stable, so
/// R's singular values are those of `at` to a few ulps of σ_max), n/6 times
/// fewer operations per sweep.
pub(crate) fn singular_values_6_qr(
    qr: &mut crate::math::cod::HouseholderQr,
    at: &DMatrix<f64>,
) -> [f64; 6] {
    qr.factor(at);
    let mut r = [0.0; 36];
    qr.r(&mut r);
    jacobi_singular_values(&mut r, 6)
}

/// One-sided Jacobi on the columns of the n × 6 column-major `data`.
fn jacobi_singular_values(data: &mut [f64], n: usize) -> [f64; 6] {
    const MAX_SWEEPS: usize = 60;
    if n == 0 {
        return [0.0; 6];
    }
    for _ in 0..MAX_SWEEPS {
        let mut rotated = false;
        for i in 0..5 {
            for j in i + 1..6 {
                // Columns i < j of the column-major n × 6 slice.
                let (lo, hi) = data.split_at_mut(j * n);
                let (ci, cj) = (&mut lo[i * n..(i + 1) * n], &mut hi[..n]);
                let (mut alpha, mut beta, mut gamma) = (0.0, 0.0, 0.0);
                for (a, b) in ci.iter().zip(cj.iter()) {
                    alpha += a * a;
                    beta += b * b;
                    gamma += a * b;
                }
                if gamma == 0.0 || gamma.abs() <= f64::EPSILON * (alpha * beta).sqrt() {
                    continue;
                }
                rotated = true;
                let zeta = (beta - alpha) / (2.0 * gamma);
                let t = zeta.signum() / (zeta.abs() + (1.0 + zeta * zeta).sqrt());
                let c = 1.0 / (1.0 + t * t).sqrt();
                let s = c * t;
                for (a, b) in ci.iter_mut().zip(cj.iter_mut()) {
                    let (x, y) = (*a, *b);
                    *a = c * x - s * y;
                    *b = s * x + c * y;
                }
            }
        }
        if !rotated {
            break;
        }
    }
    let mut sv = [0.0; 6];
    for (v, col) in sv.iter_mut().zip(data.chunks_exact(n)) {
        *v = col.iter().map(|x| x * x).sum::<f64>().sqrt();
    }
    sv.sort_by(f64::total_cmp);
    sv
}

/// Whether a 6 × n matrix with singular values `sv` (ascending) is rank
/// deficient: σ_min ≤ max(6, n) · ε · κ · σ_max, or σ_max = 0. `κ` ≥ 1 is the
/// factor by which the computation of the matrix amplified round-off (1 for a
/// matrix given exactly: MATLAB's `rank` rule); below that level σ_min cannot be
/// told from zero.
pub(crate) fn rank_deficient(sv: &[f64; 6], n: usize, kappa: f64) -> bool {
    let tol = 6.max(n) as f64 * f64::EPSILON * kappa.max(1.0) * sv[5];
    sv[5] == 0.0 || sv[0] <= tol
}

/// Computes the five matrix metrics from `grasp.g`, `grasp.ggt` and `j` (the
/// hand Jacobian J, or J·S for the metrics in synergy space). `ggt_inv` is
/// (G Gᵀ)⁻¹, `None` for a singular G.
///
/// The H_O metrics use the singular values of H_O itself (see
/// [`QualityMetrics::singular_configuration`] for the rank rule).
///
/// # Performance
/// No allocation: a 6 × 6 eigenproblem on the stack, and Jacobi rotations of
/// the R of the QR of the workspace's copy of H_Oᵀ (of H_Oᵀ itself for at most
/// 6 joints).
pub fn quality_metrics(
    grasp: &GraspData,
    ggt_inv: Option<&Matrix6<f64>>,
    j: &DMatrix<f64>,
    data: &mut QualityData,
) -> QualityMetrics {
    let ev_g = sorted_eigenvalues(&grasp.ggt);
    let smin = ev_g[0].max(0.0).sqrt();
    let smax = ev_g[5].max(0.0).sqrt();
    let mut m = QualityMetrics {
        min_singular_value_g: smin,
        isotropy_index: if smax > 0.0 { smin / smax } else { 0.0 },
        ..QualityMetrics::default()
    };
    match ggt_inv {
        None => m.singular_configuration = true,
        Some(inv) => {
            crate::math::linalg::mul_to(&grasp.g, j, &mut data.gj);
            crate::math::linalg::mul_to(inv, &data.gj, &mut data.ho);
            data.ho.transpose_to(&mut data.hot);
            let sv = match &mut data.qr {
                Some(qr) => singular_values_6_qr(qr, &data.hot),
                None => singular_values_6(&mut data.hot),
            };
            // H_O is formed with (G Gᵀ)⁻¹, whose round-off grows as κ(G)².
            let kappa = if smin > 0.0 {
                (smax / smin).powi(2)
            } else {
                f64::INFINITY
            };
            let singular = rank_deficient(&sv, j.ncols(), kappa);
            m.singular_configuration = singular;
            if !singular {
                m.dist_singular_configuration = sv[0];
                m.manipulability_ellipsoid_volume = sv.iter().product();
                m.uniformity_of_transformation = sv[5] / sv[0];
            }
        }
    }
    data.metrics = m;
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jacobi_singular_values_equal_an_svd_and_resolve_tiny_ones() {
        // A 6 × 9 matrix with singular values spread over 14 decades: the
        // Jacobi values match the prescribed ones to a few ulps of σ_max.
        let mut seed = 7u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let u = DMatrix::from_fn(6, 6, |_, _| rnd()).qr().q();
        let v = DMatrix::from_fn(9, 6, |_, _| rnd()).qr().q();
        let sigma = [1e-13, 1e-9, 1e-5, 0.1, 2.0, 30.0];
        let a = &u
            * DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(&sigma))
            * v.transpose();
        let mut at = a.transpose();
        let mut qr = crate::math::cod::HouseholderQr::new(9, 6);
        let from_r = singular_values_6_qr(&mut qr, &at);
        let sv = singular_values_6(&mut at);
        for (got, want) in sv.iter().chain(&from_r).zip(sigma.iter().chain(&sigma)) {
            assert!((got - want).abs() <= 1e-14 * 30.0, "{sv:?} {from_r:?}");
        }
        assert!(!rank_deficient(&sv, 9, 1.0));
        assert!(
            rank_deficient(&sv, 9, 1e4),
            "1e-13 is round-off when κ = 1e4"
        );
        // Fewer columns than rows: the missing values are zero, the rank deficient.
        let mut at = DMatrix::from_fn(4, 6, |_, _| rnd());
        let sv = singular_values_6(&mut at);
        assert!(sv[1] <= 1e-15 * sv[5], "{sv:?}");
        assert!(sv[2] > 1e-3 * sv[5] && rank_deficient(&sv, 4, 1.0));
        assert!(rank_deficient(&[0.0; 6], 6, 1.0));
    }
}
