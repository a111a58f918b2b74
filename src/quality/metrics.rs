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
    /// σ_min(H_O) (`SGdistSingularConfiguration`); larger is farther from singular.
    pub dist_singular_configuration: f64,
    /// √det(H_O H_Oᵀ) (`SGmanipEllipsoidVolume`); larger is better.
    pub manipulability_ellipsoid_volume: f64,
    /// σ_max(H_O) / σ_min(H_O) (`SGunifTransf`); smaller is better. Zero when
    /// H_O is singular (σ_min = 0), where the ratio is undefined.
    pub uniformity_of_transformation: f64,
    /// Whether H_O is rank deficient (the hand cannot move the object in every
    /// direction): the last three metrics then describe a singular configuration.
    pub singular_configuration: bool,
}

/// Buffers of the quality metrics.
#[derive(Debug, Clone)]
pub struct QualityData {
    gj: DMatrix<f64>,
    ho: DMatrix<f64>,
    hot: DMatrix<f64>,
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

/// Computes the five matrix metrics from `grasp.g`, `grasp.ggt` and `j` (the
/// hand Jacobian J, or J·S for the metrics in synergy space). `ggt_inv` is
/// (G Gᵀ)⁻¹, `None` for a singular G.
///
/// # Performance
/// No allocation: 6 × 6 eigenproblems on the stack.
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
            let mut hht = Matrix6::zeros();
            data.ho.transpose_to(&mut data.hot);
            crate::math::linalg::mul_to(&data.ho, &data.hot, &mut hht);
            let ev = sorted_eigenvalues(&hht);
            let lo = ev[0].max(0.0);
            let hi = ev[5].max(0.0);
            // Round-off floor of the eigenvalues of H_O H_Oᵀ.
            let singular = lo <= 64.0 * f64::EPSILON * hi;
            m.singular_configuration = singular;
            m.dist_singular_configuration = if singular { 0.0 } else { lo.sqrt() };
            m.manipulability_ellipsoid_volume = if singular {
                0.0
            } else {
                ev.iter().map(|e| e.max(0.0)).product::<f64>().sqrt()
            };
            m.uniformity_of_transformation = if singular { 0.0 } else { (hi / lo).sqrt() };
        }
    }
    data.metrics = m;
    m
}
