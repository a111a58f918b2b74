//! Underactuated hands: actuation matrices that play the role of synergies
//! (SynGrasp §3.5, `SGexampleUnderactuated`, `SGexampleUnderactuatedNL`).
//!
//! An underactuated finger has fewer actuators than joints. Its joint motion is
//! `Δq = S Δz` with `z = (z_a, z_p)`: the *active* coordinates z_a move the
//! actuators, the *passive* coordinates z_p the directions the actuators leave
//! free (held by springs). With the synergy stiffness Kz = diag(k_a, k_p), S and
//! Kz enter the quasi-static model exactly as postural synergies do
//! ([`crate::model::synergy::Synergies`]), so every analysis applies unchanged.
//!
//! - [`TendonActuation`]: tendons wound on pulleys. The tendon constraint is
//!   `R q = z_a`, row t of R holding the pulley radii of tendon t (tendon
//!   displacement per joint rotation). The active column of a tendon turns its
//!   first joint by `1/r₀` (so `R s_a = e_t`), the passive columns
//!   `e_k − (r_k/r₀) e₀` span N(R): they move the finger without changing the
//!   tendon length.
//! - [`FourBarLinkage`]: a finger whose distal joint is driven through a
//!   four-bar linkage. The joint angles are a non-linear function of (z_a, z_p),
//!   `q₁ = z_a + γ(z_p)`, `q₂ = α + z_p − π`, and S(z_p) = ∂q/∂z holds the
//!   non-linear term dγ/dz_p.

use crate::error::{GraspError, GraspResult};
use crate::model::synergy::Synergies;
use nalgebra::{DMatrix, DVector, Matrix2};

fn bad(what: &str, reason: String) -> GraspError {
    GraspError::InvalidParameter {
        name: what.to_string(),
        reason,
    }
}

/// One tendon: the joints it is wound on (first = the joint its active
/// coordinate turns) and the pulley radius at each.
#[derive(Debug, Clone, PartialEq)]
pub struct Tendon {
    /// Joint indices in the hand's joint vector.
    pub joints: Vec<usize>,
    /// Pulley radius at each joint (length unit of the hand), > 0.
    pub radii: Vec<f64>,
}

/// Tendon-driven underactuation: one tendon per finger (or per joint group).
#[derive(Debug, Clone, PartialEq)]
pub struct TendonActuation {
    nq: usize,
    tendons: Vec<Tendon>,
}

impl TendonActuation {
    /// Tendons over a hand of `nq` joints. Every joint is on exactly one tendon.
    ///
    /// # Errors
    /// A tendon without joints, radii of the wrong count or not positive and
    /// finite, a joint index past `nq`, or a joint on no tendon or on two.
    pub fn new(nq: usize, tendons: Vec<Tendon>) -> GraspResult<Self> {
        let mut owner = vec![None; nq];
        for (t, tendon) in tendons.iter().enumerate() {
            if tendon.joints.is_empty() {
                return Err(bad("tendon actuation", format!("tendon {t} has no joints")));
            }
            if tendon.radii.len() != tendon.joints.len() {
                return Err(bad(
                    "tendon actuation",
                    format!(
                        "tendon {t}: {} joints but {} radii",
                        tendon.joints.len(),
                        tendon.radii.len()
                    ),
                ));
            }
            for (&j, &r) in tendon.joints.iter().zip(&tendon.radii) {
                if !(r.is_finite() && r > 0.0) {
                    return Err(bad(
                        "tendon actuation",
                        format!("tendon {t}: pulley radius {r} at joint {j} must be positive"),
                    ));
                }
                let slot = owner.get_mut(j).ok_or_else(|| {
                    bad(
                        "tendon actuation",
                        format!("tendon {t}: joint {j} does not exist (the hand has {nq})"),
                    )
                })?;
                if let Some(other) = *slot {
                    return Err(bad(
                        "tendon actuation",
                        format!("joint {j} is on tendons {other} and {t}"),
                    ));
                }
                *slot = Some(t);
            }
        }
        if let Some(j) = owner.iter().position(Option::is_none) {
            return Err(bad(
                "tendon actuation",
                format!("joint {j} is on no tendon"),
            ));
        }
        Ok(TendonActuation { nq, tendons })
    }

    /// One tendon per finger of `hand`, over all its joints, with `radii[f]` the
    /// pulley radii of finger f (base to tip).
    ///
    /// # Errors
    /// As [`TendonActuation::new`], or a radius list of the wrong length.
    pub fn per_finger(
        hand: &crate::model::hand::HandModel,
        radii: &[Vec<f64>],
    ) -> GraspResult<Self> {
        if radii.len() != hand.fingers.len() {
            return Err(GraspError::SizeMismatch {
                input: "pulley radii (one list per finger)".into(),
                required: hand.fingers.len(),
                actual: radii.len(),
            });
        }
        let tendons = hand
            .fingers
            .iter()
            .zip(radii)
            .map(|(f, r)| Tendon {
                joints: (f.first_joint..f.first_joint + f.joints.len()).collect(),
                radii: r.clone(),
            })
            .collect();
        TendonActuation::new(hand.nq, tendons)
    }

    /// Number of tendons (active coordinates).
    pub fn n_active(&self) -> usize {
        self.tendons.len()
    }

    /// Number of passive coordinates: nq − tendons.
    pub fn n_passive(&self) -> usize {
        self.nq - self.tendons.len()
    }

    /// The tendon routing matrix R (tendons × nq): tendon displacement `R Δq`.
    pub fn routing_matrix(&self) -> DMatrix<f64> {
        let mut r = DMatrix::zeros(self.tendons.len(), self.nq);
        for (t, tendon) in self.tendons.iter().enumerate() {
            for (&j, &rad) in tendon.joints.iter().zip(&tendon.radii) {
                r[(t, j)] = rad;
            }
        }
        r
    }

    /// The actuation matrix S (nq × nq): first one active column per tendon,
    /// then the passive columns (tendon by tendon, joint by joint), which span
    /// N(R). `R S = [I 0]`.
    pub fn actuation_matrix(&self) -> DMatrix<f64> {
        let mut s = DMatrix::zeros(self.nq, self.nq);
        let mut col = self.tendons.len();
        for (t, tendon) in self.tendons.iter().enumerate() {
            let (j0, r0) = (tendon.joints[0], tendon.radii[0]);
            s[(j0, t)] = 1.0 / r0;
            for (&j, &r) in tendon.joints.iter().zip(&tendon.radii).skip(1) {
                // Turning joint j by 1 pulls r of tendon; joint j0 gives it back.
                s[(j, col)] = 1.0;
                s[(j0, col)] = -r / r0;
                col += 1;
            }
        }
        s
    }

    /// The actuation as [`Synergies`] around posture `q0`.
    ///
    /// # Errors
    /// `q0` of the wrong length or not finite.
    pub fn synergies(&self, q0: DVector<f64>) -> GraspResult<Synergies> {
        Synergies::new(self.actuation_matrix(), q0)
    }

    /// The synergy stiffness Kz = diag(k_active per tendon, k_passive per
    /// passive coordinate), in the order of [`TendonActuation::actuation_matrix`].
    pub fn stiffness(&self, k_active: f64, k_passive: f64) -> DMatrix<f64> {
        let na = self.n_active();
        DMatrix::from_diagonal(&DVector::from_fn(self.nq, |i, _| {
            if i < na {
                k_active
            } else {
                k_passive
            }
        }))
    }
}

/// A finger whose two joints are coupled by a four-bar linkage (SynGrasp's
/// `SGexampleUnderactuatedNL`).
///
/// The linkage is a quadrilateral with sides a₁ (proximal phalanx), a₂, a₃ and a₄;
/// z_p is the angle between a₁ and a₄ and `d² = a₁² + a₄² − 2a₁a₄ cos z_p` the
/// diagonal. γ₁ is the angle between a₁ and d (triangle a₁, a₄, d), γ₂ the angle
/// between a₂ and d (triangle a₂, a₃, d), γ = γ₁ + γ₂, and
/// `q₁ = z_a + γ(z_p)`, `q₂ = α + z_p − π`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FourBarLinkage {
    /// Side a₁.
    pub a1: f64,
    /// Side a₂.
    pub a2: f64,
    /// Side a₃.
    pub a3: f64,
    /// Side a₄.
    pub a4: f64,
    /// Fixed angle α between the distal phalanx and a₄, radians.
    pub alpha: f64,
}

/// The angle of a triangle opposite side `c`, with the other sides `a`, `b`,
/// and its derivative with respect to `b` (a, c fixed); `None` when the sides
/// do not close a triangle.
fn angle_and_derivative(a: f64, b: f64, c: f64) -> Option<(f64, f64)> {
    let cos = (a * a + b * b - c * c) / (2.0 * a * b);
    // Strictly inside (−1, 1): at ±1 the triangle is flat and dγ is infinite.
    if !(cos > -1.0 && cos < 1.0) {
        return None;
    }
    // d cos / d b = (b² − a² + c²) / (2 a b²)
    let dcos = (b * b - a * a + c * c) / (2.0 * a * b * b);
    Some((cos.acos(), -dcos / (1.0 - cos * cos).sqrt()))
}

impl FourBarLinkage {
    /// SynGrasp's example linkage: a₁ = 38, a₂ = 20, a₃ = 35, a₄ = 15 (mm), α = 3π/4.
    pub fn syngrasp_example() -> Self {
        FourBarLinkage {
            a1: 38.0,
            a2: 20.0,
            a3: 35.0,
            a4: 15.0,
            alpha: 0.75 * std::f64::consts::PI,
        }
    }

    /// The diagonal d(z_p) and dd/dz_p.
    fn diagonal(&self, zp: f64) -> (f64, f64) {
        let d = (self.a1 * self.a1 + self.a4 * self.a4 - 2.0 * self.a1 * self.a4 * zp.cos()).sqrt();
        (d, self.a1 * self.a4 * zp.sin() / d)
    }

    /// γ(z_p) = γ₁ + γ₂; `None` where the linkage cannot close.
    pub fn gamma(&self, zp: f64) -> Option<f64> {
        self.gamma_and_derivative(zp).map(|(g, _)| g)
    }

    /// The non-linear term dγ/dz_p; `None` where the linkage cannot close (or
    /// at a singular configuration, d = 0).
    pub fn dgamma_dzp(&self, zp: f64) -> Option<f64> {
        self.gamma_and_derivative(zp).map(|(_, dg)| dg)
    }

    fn gamma_and_derivative(&self, zp: f64) -> Option<(f64, f64)> {
        let (d, dd) = self.diagonal(zp);
        if !(d > 0.0 && d.is_finite()) {
            return None;
        }
        let (g1, dg1) = angle_and_derivative(self.a1, d, self.a4)?;
        let (g2, dg2) = angle_and_derivative(self.a2, d, self.a3)?;
        Some((g1 + g2, (dg1 + dg2) * dd))
    }

    /// Joint angles (q₁, q₂) for the coordinates (z_a, z_p).
    pub fn joint_angles(&self, za: f64, zp: f64) -> Option<(f64, f64)> {
        Some((za + self.gamma(zp)?, self.alpha + zp - std::f64::consts::PI))
    }

    /// S(z_p) = ∂(q₁, q₂)/∂(z_a, z_p) = [1 dγ/dz_p; 0 1].
    pub fn actuation_matrix(&self, zp: f64) -> Option<Matrix2<f64>> {
        Some(Matrix2::new(1.0, self.dgamma_dzp(zp)?, 0.0, 1.0))
    }
}

/// A hand of two-joint fingers, each driven by a [`FourBarLinkage`], at the
/// coordinates `za[f]`, `zp[f]` of finger f (whose joints are `first_joint[f]`
/// and `first_joint[f] + 1`).
#[derive(Debug, Clone, PartialEq)]
pub struct LinkageActuation {
    /// One linkage per finger.
    pub linkages: Vec<FourBarLinkage>,
    /// Index of each finger's first (proximal) joint.
    pub first_joint: Vec<usize>,
    /// Number of joints of the hand.
    pub nq: usize,
}

impl LinkageActuation {
    /// Joint values q(z_a, z_p) (nq), joints not on a linkage at 0.
    ///
    /// # Errors
    /// Wrong lengths, or a linkage that cannot close at its z_p.
    pub fn joint_values(&self, za: &[f64], zp: &[f64]) -> GraspResult<DVector<f64>> {
        self.check(za, zp)?;
        let mut q = DVector::zeros(self.nq);
        for (f, l) in self.linkages.iter().enumerate() {
            let (q1, q2) = l
                .joint_angles(za[f], zp[f])
                .ok_or_else(|| Self::open(f, zp[f]))?;
            q[self.first_joint[f]] = q1;
            q[self.first_joint[f] + 1] = q2;
        }
        Ok(q)
    }

    /// S(z) (nq × 2·fingers): the active columns (one per finger) then the
    /// passive ones, as [`TendonActuation::actuation_matrix`] orders them.
    ///
    /// # Errors
    /// As [`LinkageActuation::joint_values`].
    pub fn actuation_matrix(&self, za: &[f64], zp: &[f64]) -> GraspResult<DMatrix<f64>> {
        self.check(za, zp)?;
        let n = self.linkages.len();
        let mut s = DMatrix::zeros(self.nq, 2 * n);
        for (f, l) in self.linkages.iter().enumerate() {
            let m = l
                .actuation_matrix(zp[f])
                .ok_or_else(|| Self::open(f, zp[f]))?;
            let j = self.first_joint[f];
            s[(j, f)] = m[(0, 0)];
            s[(j, n + f)] = m[(0, 1)];
            s[(j + 1, n + f)] = m[(1, 1)];
        }
        Ok(s)
    }

    fn open(f: usize, zp: f64) -> GraspError {
        bad(
            "four-bar linkage",
            format!("finger {f}: the linkage does not close at z_p = {zp}"),
        )
    }

    fn check(&self, za: &[f64], zp: &[f64]) -> GraspResult<()> {
        let n = self.linkages.len();
        for (what, len) in [
            ("z_a", za.len()),
            ("z_p", zp.len()),
            ("first_joint", self.first_joint.len()),
        ] {
            if len != n {
                return Err(GraspError::SizeMismatch {
                    input: what.into(),
                    required: n,
                    actual: len,
                });
            }
        }
        if let Some(f) = self.first_joint.iter().position(|&j| j + 1 >= self.nq) {
            return Err(bad(
                "four-bar linkage",
                format!(
                    "finger {f}: joints {} and {} do not exist (the hand has {})",
                    self.first_joint[f],
                    self.first_joint[f] + 1,
                    self.nq
                ),
            ));
        }
        crate::error::check_finite("z_a", za)?;
        crate::error::check_finite("z_p", zp)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn tendon_hand(r1: f64, r2: f64) -> TendonActuation {
        let t = |j0: usize| Tendon {
            joints: vec![j0, j0 + 1],
            radii: vec![r1, r2],
        };
        TendonActuation::new(6, vec![t(0), t(2), t(4)]).unwrap()
    }

    #[test]
    fn tendon_actuation_matches_syngrasp_for_equal_radii() {
        // SynGrasp's SGexampleUnderactuated S (r1 = r2 = 10), columns reordered
        // as there: three active, then three passive.
        let s = tendon_hand(10.0, 10.0).actuation_matrix();
        #[rustfmt::skip]
        let syngrasp = DMatrix::from_row_slice(6, 6, &[
            0.1, 0.0, 0.0, -1.0, 0.0, 0.0,
            0.0, 0.0, 0.0, 1.0, 0.0, 0.0,
            0.0, 0.1, 0.0, 0.0, -1.0, 0.0,
            0.0, 0.0, 0.0, 0.0, 1.0, 0.0,
            0.0, 0.0, 0.1, 0.0, 0.0, -1.0,
            0.0, 0.0, 0.0, 0.0, 0.0, 1.0,
        ]);
        assert!((s - syngrasp).amax() < 1e-15);
    }

    #[test]
    fn passive_columns_keep_the_tendon_length() {
        // r1 ≠ r2: R S = [I 0], i.e. the passive columns span N(R).
        let a = tendon_hand(8.0, 5.0);
        let rs = a.routing_matrix() * a.actuation_matrix();
        let mut expected = DMatrix::zeros(3, 6);
        for t in 0..3 {
            expected[(t, t)] = 1.0;
        }
        assert!((rs - expected).amax() < 1e-14);
        assert_eq!(a.actuation_matrix().rank(1e-12), 6);
        assert_eq!((a.n_active(), a.n_passive()), (3, 3));
        let kz = a.stiffness(1.0, 100.0);
        assert_eq!(kz[(2, 2)], 1.0);
        assert_eq!(kz[(3, 3)], 100.0);
    }

    #[test]
    fn tendon_errors_name_the_problem() {
        let e = TendonActuation::new(
            4,
            vec![Tendon {
                joints: vec![0, 1],
                radii: vec![1.0, 1.0],
            }],
        )
        .unwrap_err();
        assert!(e.to_string().contains("joint 2 is on no tendon"), "{e}");
        let e = TendonActuation::new(
            2,
            vec![Tendon {
                joints: vec![0, 1],
                radii: vec![1.0, -1.0],
            }],
        )
        .unwrap_err();
        assert!(e.to_string().contains("must be positive"), "{e}");
        let e = TendonActuation::new(
            2,
            vec![
                Tendon {
                    joints: vec![0, 1],
                    radii: vec![1.0, 1.0],
                },
                Tendon {
                    joints: vec![1],
                    radii: vec![1.0],
                },
            ],
        )
        .unwrap_err();
        assert!(
            e.to_string().contains("joint 1 is on tendons 0 and 1"),
            "{e}"
        );
    }

    /// SynGrasp's closed-form S12 of `SGexampleUnderactuatedNL`, transcribed.
    fn syngrasp_s12(a1: f64, a2: f64, a3: f64, a4: f64, zp: f64) -> f64 {
        let c = zp.cos();
        let s = zp.sin();
        let dd = a1 * a1 - 2.0 * c * a1 * a4 + a4 * a4;
        -((a4 * s) / dd.sqrt()
            - (a4 * s * (2.0 * a1 * a1 - 2.0 * a1 * a4 * c)) / (2.0 * dd.powf(1.5)))
            / (1.0 - (2.0 * a1 * a1 - 2.0 * a1 * a4 * c).powi(2) / (4.0 * a1 * a1 * dd)).sqrt()
            - ((a1 * a4 * s) / (a2 * dd.sqrt())
                - (a1 * a4 * s * (dd + a2 * a2 - a3 * a3)) / (2.0 * a2 * dd.powf(1.5)))
                / (1.0 - (dd + a2 * a2 - a3 * a3).powi(2) / (4.0 * a2 * a2 * dd)).sqrt()
    }

    #[test]
    fn dgamma_matches_syngrasp_and_finite_differences() {
        let l = FourBarLinkage::syngrasp_example();
        for zp in [0.9, 1.5, 2.0, 0.75 * PI, 2.6] {
            let dg = l.dgamma_dzp(zp).unwrap();
            let sg = syngrasp_s12(l.a1, l.a2, l.a3, l.a4, zp);
            assert!(
                (dg - sg).abs() < 1e-12 * sg.abs().max(1.0),
                "zp {zp}: {dg} vs {sg}"
            );
            let h = 1e-6;
            let fd = (l.gamma(zp + h).unwrap() - l.gamma(zp - h).unwrap()) / (2.0 * h);
            assert!((dg - fd).abs() < 1e-7, "zp {zp}: {dg} vs fd {fd}");
        }
    }

    #[test]
    fn linkage_closes_the_quadrilateral() {
        // Rebuild the four corners from γ₁, γ₂ and check all four side lengths.
        let l = FourBarLinkage::syngrasp_example();
        let zp = 0.75 * PI;
        let (d, _) = l.diagonal(zp);
        let (g1, _) = angle_and_derivative(l.a1, d, l.a4).unwrap();
        let (g2, _) = angle_and_derivative(l.a2, d, l.a3).unwrap();
        // Corner O at the origin, a₁ along x; the diagonal at angle γ₁, a₂ at γ₁ + γ₂.
        let p1 = nalgebra::Vector2::new(l.a1, 0.0);
        let pd = nalgebra::Vector2::new(d * g1.cos(), d * g1.sin());
        let p2 = nalgebra::Vector2::new(l.a2 * (g1 + g2).cos(), l.a2 * (g1 + g2).sin());
        assert!(((pd - p1).norm() - l.a4).abs() < 1e-10);
        assert!(((pd - p2).norm() - l.a3).abs() < 1e-10);
        // The angle at the a₁ end between a₁ and a₄ is z_p.
        let u = -p1 / l.a1;
        let v = (pd - p1) / l.a4;
        assert!((u.dot(&v).acos() - zp).abs() < 1e-10);
    }

    #[test]
    fn linkage_actuation_is_the_jacobian_of_the_joint_map() {
        let l = FourBarLinkage::syngrasp_example();
        let a = LinkageActuation {
            linkages: vec![l; 3],
            first_joint: vec![0, 2, 4],
            nq: 6,
        };
        let za = [PI / 10.0, 0.2, 0.4];
        let zp = [0.75 * PI, 2.0, 1.7];
        let s = a.actuation_matrix(&za, &zp).unwrap();
        let h = 1e-6;
        for k in 0..6 {
            let (mut zap, mut zam, mut zpp, mut zpm) = (za, za, zp, zp);
            if k < 3 {
                zap[k] += h;
                zam[k] -= h;
            } else {
                zpp[k - 3] += h;
                zpm[k - 3] -= h;
            }
            let fd = (a.joint_values(&zap, &zpp).unwrap() - a.joint_values(&zam, &zpm).unwrap())
                / (2.0 * h);
            assert!((fd - s.column(k)).amax() < 1e-7, "column {k}");
        }
        // SynGrasp's configuration: q₂ = α + z_p − π = π/2.
        let q = a.joint_values(&za, &zp).unwrap();
        assert!((q[1] - PI / 2.0).abs() < 1e-12);
        let e = a.joint_values(&za, &[0.75 * PI, 2.0]).unwrap_err();
        assert!(e.to_string().contains("z_p"), "{e}");
    }

    #[test]
    fn linkage_that_cannot_close_is_none() {
        let l = FourBarLinkage {
            a1: 38.0,
            a2: 2.0,
            a3: 100.0,
            a4: 15.0,
            alpha: 0.0,
        };
        assert!(l.gamma(1.0).is_none());
        assert!(l.actuation_matrix(1.0).is_none());
    }
}
