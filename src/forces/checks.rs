//! Checks of given contact forces (SynGrasp's `SGVcost`, `SGcheckFriction`,
//! `SGcheckAngle`, `SGCFtau`). Only the three force components of each contact
//! are used, as in SynGrasp (hard-finger model).

use nalgebra::{DMatrix, DVector, Vector3};

/// Parameters of SynGrasp's force-closure barrier cost.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VcostParams {
    /// Friction coefficient μ.
    pub mu: f64,
    /// Minimum normal force.
    pub fmin: f64,
    /// Maximum force magnitude.
    pub fmax: f64,
    /// Barrier smoothing parameter k (SynGrasp suggests 0.01).
    pub k: f64,
}

impl VcostParams {
    /// Checks `k` (finite and > 0: the barrier divides by its powers); `mu`,
    /// `fmin` and `fmax` follow [`crate::forces::ForceSettings::validate`].
    ///
    /// # Errors
    /// The value that breaks its rule, naming the field.
    pub fn validate(&self) -> Result<(), crate::error::SettingError> {
        crate::error::Rule::Positive.check("k", self.k)
    }
}

fn force_of(lambda: &[f64], i: usize) -> Vector3<f64> {
    Vector3::new(lambda[3 * i], lambda[3 * i + 1], lambda[3 * i + 2])
}

/// SynGrasp's force-closure cost V (Gabiccini et al. 2011) at contact forces
/// `lambda` (3 per contact) with inward normals `normals`.
///
/// For each contact three constraint values σ: `fmin − λ·n` (normal force bound),
/// `‖λ‖ − fmax` (magnitude bound) and `cos(atan μ)‖λ‖ − λ·n` (friction cone); each
/// adds `1/(2σ²)` when σ < −k and the smooth quadratic `a σ² + b σ + c` otherwise.
pub fn vcost(lambda: &[f64], normals: &[Vector3<f64>], p: &VcostParams) -> f64 {
    let alpha = 1.0 / (1.0 + p.mu * p.mu).sqrt();
    let (al, ga, de) = ([0.0, 1.0, alpha], [-1.0, 0.0, -1.0], [p.fmin, -p.fmax, 0.0]);
    let k = p.k;
    let a = 3.0 / (2.0 * k.powi(4));
    let b = 4.0 / k.powi(3);
    let c = 3.0 / k.powi(2);
    let mut v = 0.0;
    for (i, n) in normals.iter().enumerate() {
        let l = force_of(lambda, i);
        for jj in 0..3 {
            let s = al[jj] * l.norm() + ga[jj] * l.dot(n) + de[jj];
            v += if s < -k {
                1.0 / (2.0 * s * s)
            } else {
                a * s * s + b * s + c
            };
        }
    }
    v
}

/// SynGrasp's `SGcheckFriction`: true when every contact force lies inside its
/// friction cone with margin k: `cos(atan μ)‖λᵢ‖ − λᵢ·nᵢ ≤ −k`.
pub fn check_friction(lambda: &[f64], normals: &[Vector3<f64>], mu: f64, k: f64) -> bool {
    let alpha = 1.0 / (1.0 + mu * mu).sqrt();
    normals.iter().enumerate().all(|(i, n)| {
        let l = force_of(lambda, i);
        alpha * l.norm() - l.dot(n) <= -k
    })
}

/// SynGrasp's `SGcheckAngle`: the angle between each contact force and its
/// normal line, `asin(‖λᵢ × nᵢ‖ / ‖λᵢ‖)` (0 for a zero force).
pub fn contact_angles(lambda: &[f64], normals: &[Vector3<f64>]) -> Vec<f64> {
    normals
        .iter()
        .enumerate()
        .map(|(i, n)| {
            let mut l = force_of(lambda, i);
            let mut norm = l.norm();
            let largest = l.amax();
            if !(1e-150..=1e150).contains(&norm) && largest > 0.0 && largest.is_finite() {
                // The angle does not depend on the force's size: scaled, ‖λᵢ‖²
                // neither overflows nor underflows.
                l /= largest;
                norm = l.norm();
            }
            if norm == 0.0 {
                0.0
            } else {
                (l.cross(n).norm() / norm).clamp(0.0, 1.0).asin()
            }
        })
        .collect()
}

/// SynGrasp's `SGCFtau` (whose code refers to an undefined `Kjoint`): the joint
/// torque cost `‖Jᵀ (λ₀ + P Δz_r)‖` of reaching the contact forces λ₀ + P Δz_r.
pub fn joint_torque_cost(
    j: &DMatrix<f64>,
    p: &DMatrix<f64>,
    lambda0: &DVector<f64>,
    delta_zr: &DVector<f64>,
) -> f64 {
    (j.transpose() * (lambda0 + p * delta_zr)).norm()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn contact_angles_do_not_depend_on_the_force_size() {
        let n = [Vector3::z()];
        for s in [1.0, 1e-300, 1e200, 1e300, f64::MAX] {
            let a = contact_angles(&[s, 0.0, s], &n)[0];
            assert!((a - std::f64::consts::FRAC_PI_4).abs() < 1e-15, "{s}: {a}");
        }
        assert_eq!(contact_angles(&[0.0; 3], &n), [0.0]);
    }
}
