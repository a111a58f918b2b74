//! Postural synergies: `q = q0 + S z` (SynGrasp's `SGdefineSynergies`,
//! `SGactivateSynergies`).

use crate::error::{check_finite, check_len, GraspError, GraspResult};
use nalgebra::{DMatrix, DVector};

/// A synergy matrix `S` (nq × nz) with its reference posture `q0`.
///
/// S is private so that its cached transpose cannot go stale; build a new
/// `Synergies` to change it.
#[derive(Debug, Clone, PartialEq)]
pub struct Synergies {
    s: DMatrix<f64>,
    /// Reference posture (the posture at z = 0).
    pub q0: DVector<f64>,
    /// Sᵀ, kept for allocation-free products.
    st: DMatrix<f64>,
    /// S is exactly the identity (full actuation): products with S are copies.
    identity: bool,
}

impl Synergies {
    /// Defines synergies `s` (nq × nz) around posture `q0`.
    ///
    /// # Errors
    /// Size mismatch between `s` and `q0`, a synergy matrix without columns, or a
    /// non-finite entry.
    pub fn new(s: DMatrix<f64>, q0: DVector<f64>) -> GraspResult<Self> {
        check_len("synergy matrix rows", s.nrows(), q0.len())?;
        if s.ncols() == 0 {
            return Err(GraspError::SizeMismatch {
                input: "synergy matrix columns".into(),
                required: 1,
                actual: 0,
            });
        }
        check_finite("synergy matrix", s.as_slice())?;
        check_finite("q0", q0.as_slice())?;
        let st = s.transpose();
        let identity = s.is_square() && s == DMatrix::identity(s.nrows(), s.ncols());
        Ok(Synergies {
            s,
            q0,
            st,
            identity,
        })
    }

    /// The default synergies of `hand` around `q0`: its mimic coupling
    /// ([`crate::model::hand::HandModel::coupling`], nq × na: z are displacements
    /// of the actuated joints, the mimic joints follow) when it has mimic joints,
    /// else full actuation `S = I`. `q0` should respect the coupling
    /// ([`crate::model::hand::HandModel::apply_mimics`]).
    ///
    /// # Errors
    /// `q0` of the wrong length or non-finite.
    pub fn of_hand(hand: &crate::model::hand::HandModel, q0: DVector<f64>) -> GraspResult<Self> {
        check_len("q0", q0.len(), hand.nq)?;
        if hand.mimics.is_empty() {
            check_finite("q0", q0.as_slice())?;
            return Ok(Self::identity(q0));
        }
        Self::new(hand.coupling().0, q0)
    }

    /// Full actuation: `S = I`, so that z are joint displacements.
    pub fn identity(q0: DVector<f64>) -> Self {
        let n = q0.len();
        Synergies {
            s: DMatrix::identity(n, n),
            q0,
            st: DMatrix::identity(n, n),
            identity: true,
        }
    }

    /// Whether S is exactly the identity (full actuation, z = q − q0). The
    /// per-update products skip S then: they would be copies.
    pub fn is_identity(&self) -> bool {
        self.identity
    }

    /// The synergy matrix S (nq × nz), one column per synergy.
    pub fn s(&self) -> &DMatrix<f64> {
        &self.s
    }

    /// Sᵀ (nz × nq).
    pub fn st(&self) -> &DMatrix<f64> {
        &self.st
    }

    /// Number of joints.
    pub fn nq(&self) -> usize {
        self.s.nrows()
    }

    /// Number of synergies.
    pub fn nz(&self) -> usize {
        self.s.ncols()
    }

    /// Activates synergies: writes `q0 + S z` into `q`.
    ///
    /// # Errors
    /// Wrong length of `z` or `q`, or a non-finite `z`.
    pub fn activate(&self, z: &[f64], q: &mut [f64]) -> GraspResult<()> {
        check_len("z", z.len(), self.nz())?;
        check_len("q", q.len(), self.nq())?;
        check_finite("z", z)?;
        for (i, qi) in q.iter_mut().enumerate() {
            let mut v = self.q0[i];
            for (k, zk) in z.iter().enumerate() {
                v += self.s[(i, k)] * zk;
            }
            *qi = v;
        }
        Ok(())
    }

    /// The first `n` synergies (columns).
    ///
    /// # Errors
    /// `n` is zero or exceeds the number of synergies.
    pub fn first(&self, n: usize) -> GraspResult<Self> {
        if n == 0 || n > self.nz() {
            return Err(GraspError::SizeMismatch {
                input: "number of synergies".into(),
                required: self.nz(),
                actual: n,
            });
        }
        let s = self.s.columns(0, n).into_owned();
        Synergies::new(s, self.q0.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::Synergies;
    use nalgebra::{DMatrix, DVector};

    #[test]
    fn identity_is_recognised_exactly() {
        let q0 = DVector::from_vec(vec![0.1, 0.2, 0.3]);
        assert!(Synergies::identity(q0.clone()).is_identity());
        assert!(Synergies::new(DMatrix::identity(3, 3), q0.clone())
            .unwrap()
            .is_identity());
        let mut s = DMatrix::identity(3, 3);
        s[(0, 1)] = 1e-300;
        assert!(!Synergies::new(s, q0.clone()).unwrap().is_identity());
        let wide = DMatrix::identity(3, 2);
        assert!(!Synergies::new(wide, q0).unwrap().is_identity());
    }
}
