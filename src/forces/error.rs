//! The errors of the force optimisation: input that does not describe a valid
//! force problem. An infeasible problem is not an error but a
//! [`ForceStatus`](super::ForceStatus).

use crate::analysis::GraspStatus;
use crate::error::SettingError;
use thiserror::Error;

/// Errors: input that does not describe a valid force problem. An infeasible
/// problem is not an error but a [`ForceStatus`](super::ForceStatus).
#[derive(Debug, Error, Clone, PartialEq)]
pub enum OptimizeError {
    /// A setting breaks its rule ([`ForceSettings::validate`](super::ForceSettings::validate)).
    #[error(transparent)]
    Setting(#[from] SettingError),
    /// An input value does not fit the model: the wrench `w` (its length, a
    /// value that is not finite) or the number of `contact_mu` values.
    #[error("{field}: {message}")]
    Invalid {
        /// The input: `w`, `w[2]`, `contact_mu`.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// The workspace holds no valid analysis (singular grasp or hand).
    #[error("the grasp analysis is not valid ({0:?}): no internal forces are defined")]
    GraspNotReady(GraspStatus),
    /// The workspace's last update counted the internal forces without
    /// computing their basis ([`crate::analysis::SubspaceDetail::RankOnly`]):
    /// call [`crate::analysis::GraspWorkspace::ensure_subspace_bases`] first.
    #[error("the workspace holds no internal-force basis (a rank-only update): call ensure_subspace_bases")]
    NoBasis,
    /// The workspace was not built for this model.
    #[error("the workspace does not belong to this model: {0}")]
    ModelMismatch(String),
    /// The margin objective needs a contact with friction.
    #[error("objective margin: the grasp has no hard- or soft-finger contact, so no friction margin exists")]
    NoFrictionalContact,
    /// clarabel refused the problem data (a bug in the formulation, reported
    /// rather than panicking).
    #[error("solver setup failed: {0}")]
    Solver(String),
}

impl OptimizeError {
    /// The field at fault, where the error is about one field: a
    /// [`ForceSettings`](super::ForceSettings) field name (`mu`, `fmin`,
    /// `contact_mu[2]`, …), `contact_mu` or `w`.
    pub fn field(&self) -> Option<&str> {
        match self {
            OptimizeError::Setting(e) => Some(&e.field),
            OptimizeError::Invalid { field, .. } => Some(field),
            _ => None,
        }
    }
}

pub(super) fn invalid(field: impl Into<String>, message: impl Into<String>) -> OptimizeError {
    OptimizeError::Invalid {
        field: field.into(),
        message: message.into(),
    }
}
