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
/// of `at`, which it may overwrite. The singular values come from the matrix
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

/// The pairs (i, j) of one row-cyclic sweep over 6 columns ((0, 1), (0, 2), …,
/// (4, 5)) in wavefronts. The pairs of a wavefront share no column, and of any
/// two pairs that share one, the earlier in the row-cyclic order is in an earlier
/// wavefront: so each pair sees its two columns as the row-cyclic order leaves
/// them (the same rotations, bit for bit), while the pairs of one wavefront are
/// independent chains of divisions and square roots that the processor overlaps.
const WAVEFRONTS: [&[(usize, usize)]; 9] = [
    &[(0, 1)],
    &[(0, 2)],
    &[(0, 3), (1, 2)],
    &[(0, 4), (1, 3)],
    &[(0, 5), (1, 4), (2, 3)],
    &[(1, 5), (2, 4)],
    &[(2, 5), (3, 4)],
    &[(3, 5)],
    &[(4, 5)],
];

/// One-sided Jacobi on the columns of the n × 6 column-major `data` (n ≤ 6;
/// larger n by [`jacobi_singular_values_tall`]): row-cyclic sweeps, in
/// [`WAVEFRONTS`], on a copy padded with zero rows to 6 × 6. The padding changes
/// no sum (a zero term added to a sum leaves it as it is, but for the sign of a
/// zero, which the rotations' test `γ = 0` and the squared norms ignore) and
/// stays zero under the rotations.
fn jacobi_singular_values(data: &mut [f64], n: usize) -> [f64; 6] {
    const MAX_SWEEPS: usize = 60;
    if n == 0 {
        return [0.0; 6];
    }
    if n > 6 {
        return jacobi_singular_values_tall(data, n);
    }
    let mut cols = [[0.0f64; 6]; 6];
    for (c, col) in cols.iter_mut().zip(data.chunks_exact(n)) {
        c[..n].copy_from_slice(col);
    }
    for _ in 0..MAX_SWEEPS {
        let mut rotated = false;
        for wave in WAVEFRONTS {
            let mut dots = [(0.0f64, 0.0f64, 0.0f64); 3];
            for (d, &(i, j)) in dots.iter_mut().zip(wave) {
                let (mut alpha, mut beta, mut gamma) = (0.0, 0.0, 0.0);
                for (a, b) in cols[i].iter().zip(&cols[j]) {
                    alpha += a * a;
                    beta += b * b;
                    gamma += a * b;
                }
                *d = (alpha, beta, gamma);
            }
            let mut rotations = [None; 3];
            for (r, &(alpha, beta, gamma)) in rotations.iter_mut().zip(&dots[..wave.len()]) {
                *r = rotation(alpha, beta, gamma);
            }
            for (r, &(i, j)) in rotations.iter().zip(wave) {
                let Some((c, s)) = *r else { continue };
                rotated = true;
                let (ci, cj) = (cols[i], cols[j]);
                for k in 0..6 {
                    let (x, y) = (ci[k], cj[k]);
                    cols[i][k] = c * x - s * y;
                    cols[j][k] = s * x + c * y;
                }
            }
        }
        if !rotated {
            break;
        }
    }
    let mut sv = [0.0; 6];
    for (v, col) in sv.iter_mut().zip(&cols) {
        *v = col[..n].iter().map(|x| x * x).sum::<f64>().sqrt();
    }
    sv.sort_by(f64::total_cmp);
    sv
}

/// One-sided Jacobi on the columns of the n × 6 column-major `data`, in place,
/// for any n: the row-cyclic order pair by pair.
fn jacobi_singular_values_tall(data: &mut [f64], n: usize) -> [f64; 6] {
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
                let Some((c, s)) = rotation(alpha, beta, gamma) else {
                    continue;
                };
                rotated = true;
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

/// The Jacobi rotation (c, s) that makes two columns with squared norms α, β and
/// dot product γ orthogonal, or `None` where they already are to rounding.
#[inline(always)]
fn rotation(alpha: f64, beta: f64, gamma: f64) -> Option<(f64, f64)> {
    if gamma == 0.0 || gamma.abs() <= f64::EPSILON * (alpha * beta).sqrt() {
        return None;
    }
    let zeta = (beta - alpha) / (2.0 * gamma);
    let t = zeta.signum() / (zeta.abs() + (1.0 + zeta * zeta).sqrt());
    let c = 1.0 / (1.0 + t * t).sqrt();
    Some((c, c * t))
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

    /// Uniform numbers in [−½, ½) from a linear congruential generator.
    fn uniform(mut seed: u64) -> impl FnMut() -> f64 {
        move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        }
    }

    #[test]
    fn the_wavefronts_rotate_as_the_row_cyclic_order_bit_for_bit() {
        // Random 6 × 6 triangular factors (the QR path) and n × 6 matrices (n ≤ 6),
        // with singular values spread over up to 12 decades.
        let mut rnd = uniform(11);
        let mut rotated = 0;
        for case in 0..600 {
            let n = 1 + case % 6;
            let spread = 10f64.powi((case % 13) as i32);
            let mut a: Vec<f64> = (0..6 * n)
                .map(|k| {
                    let (row, col) = (k % n, k / n);
                    let x = rnd() * spread.powf(-(col as f64) / 5.0);
                    if case % 2 == 0 && n == 6 && row > col {
                        0.0
                    } else {
                        x
                    }
                })
                .collect();
            if case % 50 == 7 {
                // Two equal columns and a zero one.
                let (c0, rest) = a.split_at_mut(n);
                rest[..n].copy_from_slice(c0);
                rest[2 * n..3 * n].fill(0.0);
            }
            let mut b = a.clone();
            let fast = jacobi_singular_values(&mut a, n);
            let rowwise = jacobi_singular_values_tall(&mut b, n);
            assert_eq!(
                fast.map(f64::to_bits),
                rowwise.map(f64::to_bits),
                "case {case}"
            );
            rotated += usize::from(fast.iter().any(|v| *v > 0.0));
        }
        assert_eq!(rotated, 600);
    }

    #[test]
    fn jacobi_singular_values_equal_an_svd_and_resolve_tiny_ones() {
        // A 6 × 9 matrix with singular values spread over 14 decades: the
        // Jacobi values match the prescribed ones to a few ulps of σ_max.
        let mut rnd = uniform(7);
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
