//! Frames: the tangent plane of a contact normal and the cross-product matrix.

use nalgebra::{Matrix3, Vector3};

/// Two unit vectors (u, v) completing the unit vector `n` to a right-handed
/// orthonormal basis (u, v, n): u = n × a / ‖n × a‖ with a = x̂ unless n is within
/// about 25° of it (then ŷ), v = n × u. Deterministic, so cone edges and figures
/// built on it are reproducible.
pub fn tangent_basis(n: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let helper = if n.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    complete(n, &helper)
}

/// The same completion with a = the coordinate axis least aligned with `n` (its
/// smallest component): the best-conditioned cross product. The force problem's
/// second-order friction cones use it; the cone itself does not depend on the
/// tangent basis, only the round-off does.
pub fn tangent_basis_least_aligned(n: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let mut helper = Vector3::zeros();
    helper[n.iamin()] = 1.0;
    complete(n, &helper)
}

/// (u, v) = (n × a / ‖n × a‖, n × u).
fn complete(n: &Vector3<f64>, helper: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let u = n.cross(helper).normalize();
    let v = n.cross(&u);
    (u, v)
}

/// The matrix [v]× with [v]× w = v × w.
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tangent_basis_is_right_handed_and_orthonormal() {
        for n in [
            Vector3::x(),
            Vector3::y(),
            Vector3::z(),
            -Vector3::x(),
            Vector3::new(0.3, -0.4, 0.5).normalize(),
            Vector3::new(0.95, 0.1, -0.1).normalize(),
        ] {
            for (u, v) in [tangent_basis(&n), tangent_basis_least_aligned(&n)] {
                assert!((u.norm() - 1.0).abs() < 1e-15 && (v.norm() - 1.0).abs() < 1e-15);
                assert!(
                    u.dot(&n).abs() < 1e-15 && v.dot(&n).abs() < 1e-15 && u.dot(&v).abs() < 1e-15
                );
                assert!((u.cross(&v) - n).norm() < 1e-15, "{n}");
            }
        }
    }

    #[test]
    fn skew_is_the_cross_product() {
        let a = Vector3::new(1.0, -2.0, 3.5);
        let b = Vector3::new(-0.5, 4.0, 2.0);
        assert_eq!(skew(&a) * b, a.cross(&b));
    }
}
