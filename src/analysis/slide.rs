//! A hand pressed against an environmental constraint through a compliant wrist
//! (SynGrasp's `SGslide`).
//!
//! The hand's joints and its wrist (a 6-DoF spring between the arm and the hand
//! frame) are driven to references `δq_r = (δq_r,joints, δw_r)`; the contacts
//! touch a fixed environment through springs Kc. With the extended Jacobian
//! `J_ext = [J  J_w]` (contact motion per joint and per wrist twist) and
//! `K_ext = diag(Kq, Kw)`:
//!
//! ```text
//! δc = J_ext δq          λ = Kc δc          τ = J_extᵀ λ = K_ext (δq_r − δq)
//! δq = (K_ext + J_extᵀ Kc J_ext)⁻¹ K_ext δq_r
//! ```
//!
//! λ is the force the hand exerts on the environment. Each contact then slides
//! where its tangential force exceeds μ times its normal load ([`friction_state`]).
//! Only the contacts' translational rows are used (SynGrasp's 3 rows per contact).

use nalgebra::{DMatrix, DVector, Point3, Vector3};

/// The wrist Jacobian J_w (3nc × 6): the motion of each contact point for a wrist
/// twist (v, ω) at `wrist` (translation first): `δp = v + ω × (p − wrist)`.
pub fn wrist_jacobian(contact_points: &[Point3<f64>], wrist: &Point3<f64>) -> DMatrix<f64> {
    let mut jw = DMatrix::zeros(3 * contact_points.len(), 6);
    for (i, p) in contact_points.iter().enumerate() {
        let r = p - wrist;
        for k in 0..3 {
            jw[(3 * i + k, k)] = 1.0;
        }
        // ω × r = −[r]× ω
        let rows = [[0.0, r.z, -r.y], [-r.z, 0.0, r.x], [r.y, -r.x, 0.0]];
        for (k, row) in rows.iter().enumerate() {
            for (c, v) in row.iter().enumerate() {
                jw[(3 * i + k, 3 + c)] = *v;
            }
        }
    }
    jw
}

/// The compliant response of hand, wrist and contacts to a reference change.
#[derive(Debug, Clone, PartialEq)]
pub struct SlideSolution {
    /// Joint displacement δq (nq).
    pub delta_q: DVector<f64>,
    /// Wrist displacement (translation, rotation) (6).
    pub delta_wrist: DVector<f64>,
    /// Contact point displacement δc = J_ext δq (3nc).
    pub delta_c: DVector<f64>,
    /// Contact forces on the environment λ = Kc δc (3nc).
    pub lambda: DVector<f64>,
    /// Joint torques and wrist wrench τ = J_extᵀ λ (nq + 6).
    pub tau: DVector<f64>,
}

/// Solves the compliant equilibrium for the reference change `dqr` (nq + 6:
/// joints, then wrist translation and rotation).
///
/// `j` holds the contacts' translational rows (3nc × nq), `jw` is
/// [`wrist_jacobian`], `kc` (3nc × 3nc), `kq` (nq × nq), `kw` (6 × 6).
/// `None` when sizes disagree or K_ext + J_extᵀ Kc J_ext is not positive definite.
pub fn slide(
    j: &DMatrix<f64>,
    jw: &DMatrix<f64>,
    kc: &DMatrix<f64>,
    kq: &DMatrix<f64>,
    kw: &DMatrix<f64>,
    dqr: &DVector<f64>,
) -> Option<SlideSolution> {
    let (nc3, nq) = j.shape();
    let n = nq + 6;
    if jw.shape() != (nc3, 6)
        || kc.shape() != (nc3, nc3)
        || kq.shape() != (nq, nq)
        || kw.shape() != (6, 6)
        || dqr.len() != n
    {
        return None;
    }
    let mut jext = DMatrix::zeros(nc3, n);
    jext.columns_mut(0, nq).copy_from(j);
    jext.columns_mut(nq, 6).copy_from(jw);
    let mut kext = DMatrix::zeros(n, n);
    kext.view_mut((0, 0), (nq, nq)).copy_from(kq);
    kext.view_mut((nq, nq), (6, 6)).copy_from(kw);
    let a = &kext + jext.transpose() * kc * &jext;
    let dq = a.cholesky()?.solve(&(&kext * dqr));
    let delta_c = &jext * &dq;
    let lambda = kc * &delta_c;
    let tau = jext.transpose() * &lambda;
    Some(SlideSolution {
        delta_q: dq.rows(0, nq).into_owned(),
        delta_wrist: dq.rows(nq, 6).into_owned(),
        delta_c,
        lambda,
        tau,
    })
}

/// The friction state of one environment contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactFriction {
    /// Normal load on the environment, −n·λ (positive: pressing).
    pub normal_load: f64,
    /// Magnitude of the tangential force.
    pub tangential: f64,
    /// Whether the contact slides (or lifts off): ‖λₜ‖ > μ · normal load.
    pub sliding: bool,
}

/// For each contact: normal load, tangential force and whether it slides, for
/// the forces `lambda` (3 per contact) on an environment with outward normals
/// `normals` (pointing from the environment toward the hand) and friction `mu`.
pub fn friction_state(
    lambda: &DVector<f64>,
    normals: &[Vector3<f64>],
    mu: f64,
) -> Vec<ContactFriction> {
    normals
        .iter()
        .enumerate()
        .map(|(i, n)| {
            let f = Vector3::new(lambda[3 * i], lambda[3 * i + 1], lambda[3 * i + 2]);
            let load = -n.dot(&f);
            let tangential = (f + n * load).norm();
            ContactFriction {
                normal_load: load,
                tangential,
                sliding: load <= 0.0 || tangential > mu * load,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrist_jacobian_is_the_derivative_of_a_rigid_motion() {
        let pts = [Point3::new(10.0, -3.0, 40.0), Point3::new(-5.0, 20.0, 35.0)];
        let w = Point3::new(1.0, 2.0, -3.0);
        let jw = wrist_jacobian(&pts, &w);
        let h = 1e-6;
        for k in 0..6 {
            let mut tw = nalgebra::Vector6::zeros();
            tw[k] = h;
            let iso = |s: f64| {
                nalgebra::Isometry3::new(
                    Vector3::new(tw[0], tw[1], tw[2]) * s,
                    Vector3::new(tw[3], tw[4], tw[5]) * s,
                )
            };
            for (i, p) in pts.iter().enumerate() {
                // Rotation about the wrist, then the translation.
                let moved = |s: f64| (iso(s) * Point3::from(p - w)).coords + w.coords;
                let fd = (moved(1.0) - moved(-1.0)) / (2.0 * h);
                for a in 0..3 {
                    assert!((fd[a] - jw[(3 * i + a, k)]).abs() < 1e-6, "col {k} row {a}");
                }
            }
        }
    }

    #[test]
    fn slide_matches_syngrasps_block_system() {
        // Two contacts, three joints, SGslide's A x = b solved directly.
        let j = DMatrix::from_fn(6, 3, |r, c| ((r * 3 + c) as f64 * 0.37).sin() * 20.0);
        let pts = [Point3::new(10.0, 0.0, 50.0), Point3::new(-10.0, 5.0, 45.0)];
        let jw = wrist_jacobian(&pts, &Point3::origin());
        let kc = DMatrix::from_diagonal_element(6, 6, 2.0);
        let kq = DMatrix::from_diagonal(&DVector::from_vec(vec![100.0, 200.0, 150.0]));
        let kw = DMatrix::from_diagonal(&DVector::from_vec(vec![5.0, 5.0, 8.0, 1e4, 1e4, 2e4]));
        let dqr = DVector::from_vec(vec![0.1, -0.05, 0.2, 0.0, 0.0, -2.0, 0.01, 0.0, 0.0]);
        let s = slide(&j, &jw, &kc, &kq, &kw, &dqr).unwrap();
        let (c, m) = (6, 9);
        let mut jext = DMatrix::zeros(c, m);
        jext.columns_mut(0, 3).copy_from(&j);
        jext.columns_mut(3, 6).copy_from(&jw);
        let mut kext = DMatrix::zeros(m, m);
        kext.view_mut((0, 0), (3, 3)).copy_from(&kq);
        kext.view_mut((3, 3), (6, 6)).copy_from(&kw);
        let n = c + m + m + c;
        let mut a = DMatrix::zeros(n, n);
        // [I, −Jext, 0, 0; 0, 0, I, −Jextᵀ; 0, Kext, I, 0; −Kc, 0, 0, I]
        a.view_mut((0, 0), (c, c)).fill_with_identity();
        a.view_mut((0, c), (c, m)).copy_from(&(-&jext));
        a.view_mut((c, c + m), (m, m)).fill_with_identity();
        a.view_mut((c, c + 2 * m), (m, c))
            .copy_from(&(-jext.transpose()));
        a.view_mut((c + m, c), (m, m)).copy_from(&kext);
        a.view_mut((c + m, c + m), (m, m)).fill_with_identity();
        a.view_mut((c + 2 * m, 0), (c, c)).copy_from(&(-&kc));
        a.view_mut((c + 2 * m, c + 2 * m), (c, c))
            .fill_with_identity();
        let mut b = DVector::zeros(n);
        b.rows_mut(c + m, m).copy_from(&(&kext * &dqr));
        let x = a.lu().solve(&b).unwrap();
        let tol = 1e-9 * x.amax();
        assert!((x.rows(0, c) - &s.delta_c).amax() < tol);
        assert!((x.rows(c, 3) - &s.delta_q).amax() < tol);
        assert!((x.rows(c + 3, 6) - &s.delta_wrist).amax() < tol);
        assert!((x.rows(c + m, m) - &s.tau).amax() < tol);
        assert!((x.rows(c + 2 * m, c) - &s.lambda).amax() < tol);
    }

    #[test]
    fn friction_state_classifies_sticking_sliding_and_lifting() {
        let n = [Vector3::z(), Vector3::z(), Vector3::z()];
        // Pressing 10 N with 3 N tangential; 10 N with 6 N; pulling up.
        let l = DVector::from_vec(vec![3.0, 0.0, -10.0, 0.0, 6.0, -10.0, 0.0, 0.0, 1.0]);
        let f = friction_state(&l, &n, 0.5);
        assert_eq!(f[0].normal_load, 10.0);
        assert!((f[0].tangential - 3.0).abs() < 1e-12);
        assert!(!f[0].sliding);
        assert!(f[1].sliding);
        assert!(f[2].sliding && f[2].normal_load < 0.0);
    }

    #[test]
    fn mismatched_sizes_are_none() {
        let j = DMatrix::zeros(3, 2);
        let jw = wrist_jacobian(&[Point3::origin()], &Point3::origin());
        let k = |n| DMatrix::identity(n, n);
        assert!(slide(&j, &jw, &k(3), &k(2), &k(6), &DVector::zeros(7)).is_none());
        assert!(slide(&j, &jw, &k(3), &k(2), &k(6), &DVector::zeros(8)).is_some());
    }
}
