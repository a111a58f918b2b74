//! Typed errors of the library.
//!
//! A grasp that is singular or a force problem without solution is an *outcome*
//! (a status inside a result), not an error; errors are for input that does not
//! describe a valid model or configuration.

use thiserror::Error;

/// Everything that can go wrong when building a model or updating a workspace.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum GraspError {
    /// A vector or matrix argument has the wrong size.
    #[error("{input}: expected {required} values, got {actual}")]
    SizeMismatch {
        /// Name of the offending input (for example `q`).
        input: String,
        /// Required length.
        required: usize,
        /// Length that was given.
        actual: usize,
    },
    /// A value is NaN or infinite.
    #[error("{input}: value {index} is not finite ({value})")]
    NotFinite {
        /// Name of the offending input.
        input: String,
        /// Index of the first non-finite entry.
        index: usize,
        /// The value itself.
        value: f64,
    },
    /// A contact names a finger the hand does not have.
    #[error("finger {finger} does not exist: hand `{hand}` has {count} fingers (0-based)")]
    UnknownFinger {
        /// Contact index.
        contact: usize,
        /// Hand model name.
        hand: String,
        /// Index or name asked for.
        finger: String,
        /// Number of fingers of the hand.
        count: usize,
    },
    /// A contact names a link past the end of its finger.
    #[error("link {link} does not exist: finger {finger} has {count} links (0-based)")]
    LinkOutOfRange {
        /// Contact index.
        contact: usize,
        /// Finger index.
        finger: usize,
        /// Link index asked for.
        link: usize,
        /// Number of links of the finger.
        count: usize,
    },
    /// Contact position parameter outside `[0, 1]`.
    #[error("alpha = {alpha} is outside [0, 1]")]
    AlphaOutOfRange {
        /// Contact index.
        contact: usize,
        /// The value given.
        alpha: f64,
    },
    /// A grasp needs at least one contact.
    #[error("no contacts: a grasp needs at least one contact")]
    NoContacts,
    /// A contact lies on the object centre, so no normal toward the centre exists.
    #[error("contact {contact} coincides with the object center: its normal is undefined")]
    ContactAtCenter {
        /// Contact index.
        contact: usize,
    },
    /// A stiffness matrix that is not symmetric positive definite.
    #[error("{which} stiffness must be symmetric positive definite ({reason})")]
    BadStiffness {
        /// Which stiffness (contact, joint, synergy, wrist).
        which: String,
        /// What is wrong with it.
        reason: String,
    },
    /// An ill-formed hand model.
    #[error("hand model `{hand}`: {reason}")]
    BadHandModel {
        /// Hand model name.
        hand: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A matrix that should be invertible is (numerically) singular.
    #[error("singular {what}: {reason}")]
    Singular {
        /// Which matrix.
        what: String,
        /// Why it is singular, in the user's terms.
        reason: String,
    },
    /// A parameter outside its valid range.
    #[error("{name}: {reason}")]
    InvalidParameter {
        /// Parameter name.
        name: String,
        /// What is wrong with it.
        reason: String,
    },
    /// Input of the synergy mapping ([`crate::mapping`]) that cannot be mapped;
    /// `field` names it (for example `human.reference_points`).
    #[error("{reason}")]
    Mapping {
        /// The input field at fault, in the mapping's terms (`human.q`,
        /// `robot.reference_points[2].link`, `human.synergies`, ...).
        field: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A geometric computation (for example a convex hull) failed.
    #[error("{what} failed: {reason}")]
    Geometry {
        /// What was computed.
        what: String,
        /// The underlying failure.
        reason: String,
    },
    /// A URDF hand that cannot be converted ([`crate::formats::urdf`]).
    #[error("URDF: {0}")]
    Urdf(UrdfError),
}

/// What is wrong with a URDF hand; every variant names the link or joint at fault.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum UrdfError {
    /// The text is not a well-formed URDF document (XML or URDF schema error).
    #[error("malformed URDF: {message}")]
    Malformed {
        /// The parser's message.
        message: String,
    },
    /// The robot has no link, two links or joints of one name, or a joint whose
    /// parent or child link does not exist.
    #[error("invalid URDF tree: {reason}")]
    BadTree {
        /// What is wrong, naming the link or joint.
        reason: String,
    },
    /// A link named as palm or tip does not exist.
    #[error("{role} link `{link}` does not exist in robot `{robot}`")]
    UnknownLink {
        /// `palm` or `tip`.
        role: String,
        /// The name asked for.
        link: String,
        /// Robot name.
        robot: String,
    },
    /// The palm link is not an ancestor of a tip link.
    #[error("palm link `{palm}` is not an ancestor of tip link `{tip}`")]
    NotAncestor {
        /// Palm link.
        palm: String,
        /// Tip link.
        tip: String,
    },
    /// A joint on a finger chain has a type graspkit does not model.
    #[error("joint `{joint}` is {kind}: only revolute, continuous and fixed joints are supported")]
    UnsupportedJoint {
        /// Joint name.
        joint: String,
        /// Its URDF type (`prismatic`, `planar`, `floating`, `spherical`).
        kind: String,
    },
    /// A joint of a supported type with unusable data (zero axis, empty or reversed limits).
    #[error("joint `{joint}`: {reason}")]
    BadJoint {
        /// Joint name.
        joint: String,
        /// What is wrong.
        reason: String,
    },
    /// The finger chains cannot be built (shared joints, a chain without a movable joint, no tips).
    #[error("finger chains: {reason}")]
    BadChains {
        /// What is wrong, naming the links and joints.
        reason: String,
    },
}

impl From<UrdfError> for GraspError {
    fn from(e: UrdfError) -> Self {
        GraspError::Urdf(e)
    }
}

impl GraspError {
    /// The input field at fault, in the scenario format's terms (for example
    /// `contacts[2].link`), where the error is about one field.
    pub fn field(&self) -> Option<String> {
        match self {
            GraspError::UnknownFinger { contact, .. } => {
                Some(format!("contacts[{contact}].finger"))
            }
            GraspError::LinkOutOfRange { contact, .. } => Some(format!("contacts[{contact}].link")),
            GraspError::AlphaOutOfRange { contact, .. } => {
                Some(format!("contacts[{contact}].alpha"))
            }
            GraspError::NoContacts => Some("contacts".into()),
            GraspError::Mapping { field, .. } => Some(field.clone()),
            _ => None,
        }
    }
}

/// Result alias of the library.
pub type GraspResult<T> = Result<T, GraspError>;

/// Checks that every entry of `values` is finite.
pub(crate) fn check_finite(input: &str, values: &[f64]) -> GraspResult<()> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(index) => Err(GraspError::NotFinite {
            input: input.to_string(),
            index,
            value: values[index],
        }),
    }
}

/// Checks that `values` has `required` entries.
pub(crate) fn check_len(input: &str, actual: usize, required: usize) -> GraspResult<()> {
    if actual == required {
        Ok(())
    } else {
        Err(GraspError::SizeMismatch {
            input: input.to_string(),
            required,
            actual,
        })
    }
}
