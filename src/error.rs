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
    #[error("joint `{joint}` is {kind}: only revolute, continuous, prismatic and fixed joints are supported")]
    UnsupportedJoint {
        /// Joint name.
        joint: String,
        /// Its URDF type (`planar`, `floating`, `spherical`).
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

/// A setting value that breaks its rule: the typed error of the settings structs'
/// `validate` ([`crate::forces::ForceSettings::validate`],
/// [`crate::quality::epsilon::EpsilonSettings::validate`],
/// [`crate::planning::PlannerSettings::validate`]).
///
/// `field` is the struct's field name; a front end that exposes the setting under
/// another name (a config key, a ROS parameter, a command-line flag) reports it with
/// [`SettingError::renamed`].
#[derive(Debug, Error, Clone, PartialEq)]
#[error("{field}: {}", self.message())]
pub struct SettingError {
    /// The setting (`mu`, `contact_mu[2]`, `fmin`, `edges`, …).
    pub field: String,
    /// The value given (a count as a float).
    pub value: f64,
    /// The rule it breaks.
    pub rule: Rule,
}

/// The rule a setting value must satisfy.
#[derive(Debug, Clone, PartialEq)]
pub enum Rule {
    /// Finite and ≥ 0.
    NonNegative,
    /// Finite and > 0.
    Positive,
    /// > 0, infinite allowed (no limit).
    PositiveOrInfinite,
    /// In (0, 1).
    OpenUnitInterval,
    /// An angle in [0, π/2) radians.
    AcuteAngle,
    /// An integer in `min..=max`.
    Count {
        /// Smallest value.
        min: usize,
        /// Largest value (`usize::MAX`: no upper bound).
        max: usize,
    },
    /// Not larger than the setting `other`, whose value is `limit`.
    NotAbove {
        /// The other setting.
        other: String,
        /// Its value.
        limit: f64,
    },
    /// Not smaller than the setting `other`, whose value is `limit`.
    NotBelow {
        /// The other setting.
        other: String,
        /// Its value.
        limit: f64,
    },
}

impl Rule {
    /// Whether `value` satisfies the rule.
    pub fn holds(&self, value: f64) -> bool {
        match self {
            Rule::NonNegative => value.is_finite() && value >= 0.0,
            Rule::Positive => value.is_finite() && value > 0.0,
            Rule::PositiveOrInfinite => value > 0.0,
            Rule::OpenUnitInterval => value.is_finite() && value > 0.0 && value < 1.0,
            Rule::AcuteAngle => (0.0..std::f64::consts::FRAC_PI_2).contains(&value),
            Rule::Count { min, max } => value >= *min as f64 && value <= *max as f64,
            Rule::NotAbove { limit, .. } => value <= *limit,
            Rule::NotBelow { limit, .. } => value >= *limit,
        }
    }

    /// `Ok` when `value` satisfies the rule, else the error naming `field`.
    ///
    /// # Errors
    /// A [`SettingError`] for `field`.
    pub fn check(self, field: &str, value: f64) -> Result<(), SettingError> {
        if self.holds(value) {
            Ok(())
        } else {
            Err(SettingError {
                field: field.into(),
                value,
                rule: self,
            })
        }
    }
}

impl SettingError {
    /// What is wrong, without the field name.
    pub fn message(&self) -> String {
        let v = self.value;
        match &self.rule {
            Rule::NonNegative => format!("must be finite and ≥ 0, got {v}"),
            Rule::Positive => format!("must be finite and > 0, got {v}"),
            Rule::PositiveOrInfinite => format!("must be > 0 (infinite: no limit), got {v}"),
            Rule::OpenUnitInterval => format!("must be in (0, 1), got {v}"),
            Rule::AcuteAngle => format!("must be in [0, π/2) radians, got {v}"),
            Rule::Count { min, max } if *max == usize::MAX => {
                format!("must be at least {min}, got {v}")
            }
            Rule::Count { min, max } => format!("must be between {min} and {max}, got {v}"),
            Rule::NotAbove { other, limit } => format!("{v} exceeds {other} = {limit}"),
            Rule::NotBelow { other, limit } => format!("{v} is below {other} = {limit}"),
        }
    }

    /// The error with the settings named as the front end names them: `name` maps
    /// a field (`fmin`) to its name there (`forces.fmin`, `--fmin`); an indexed
    /// field keeps its index (`contact_mu[2]`).
    pub fn renamed(self, name: impl Fn(&str) -> String) -> SettingError {
        let rename = |f: &str| match f.find('[') {
            Some(i) => format!("{}{}", name(&f[..i]), &f[i..]),
            None => name(f),
        };
        let rule = match self.rule {
            Rule::NotAbove { other, limit } => Rule::NotAbove {
                other: rename(&other),
                limit,
            },
            Rule::NotBelow { other, limit } => Rule::NotBelow {
                other: rename(&other),
                limit,
            },
            r => r,
        };
        SettingError {
            field: rename(&self.field),
            value: self.value,
            rule,
        }
    }

    /// The same broken rule stated for `field` when `field` is the other side of
    /// an order between two settings (`fmax` = 0.5 when `fmin` = 1 exceeds it: "0.5
    /// is below fmin = 1"); otherwise the error itself.
    pub fn seen_from(self, field: &str) -> SettingError {
        match &self.rule {
            Rule::NotAbove { other, limit } if other == field => SettingError {
                field: other.clone(),
                value: *limit,
                rule: Rule::NotBelow {
                    other: self.field,
                    limit: self.value,
                },
            },
            Rule::NotBelow { other, limit } if other == field => SettingError {
                field: other.clone(),
                value: *limit,
                rule: Rule::NotAbove {
                    other: self.field,
                    limit: self.value,
                },
            },
            _ => self,
        }
    }
}

impl From<SettingError> for GraspError {
    fn from(e: SettingError) -> Self {
        GraspError::InvalidParameter {
            reason: e.message(),
            name: e.field,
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn setting_errors_are_named_as_the_front_end_names_them() {
        let e = Rule::NotAbove {
            other: "fmax".into(),
            limit: 30.0,
        }
        .check("fmin", 40.0)
        .unwrap_err();
        assert_eq!(e.to_string(), "fmin: 40 exceeds fmax = 30");
        let node = e
            .clone()
            .renamed(|f| format!("forces.{f}"))
            .seen_from("forces.fmax");
        assert_eq!(
            node.to_string(),
            "forces.fmax: 30 is below forces.fmin = 40"
        );
        let flag = e.renamed(|f| format!("--{f}"));
        assert_eq!(flag.to_string(), "--fmin: 40 exceeds --fmax = 30");
        let e = Rule::NonNegative.check("contact_mu[2]", -1.0).unwrap_err();
        assert_eq!(
            e.renamed(|f| format!("x.{f}")).to_string(),
            "x.contact_mu[2]: must be finite and ≥ 0, got -1"
        );
        assert!(Rule::PositiveOrInfinite.holds(f64::INFINITY));
        assert!(!Rule::PositiveOrInfinite.holds(f64::NAN));
        assert!(!Rule::Positive.holds(f64::INFINITY));
    }
}
