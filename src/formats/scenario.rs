//! The scenario format of the SynGrasp parity cases (`tests/data/syngrasp/README.md`, `docs/user-guide.md`),
//! with two extensions: `hand` may be a path to a hand file, and stiffness values
//! may be full matrices.

use super::hand_file::load_hand;
use super::{builtin, InputError, InputResult};
use crate::model::contact::{Contact, ContactType};
use crate::model::grasp::{GraspModel, ObjectSpec, Stiffness, StiffnessSpec};
use crate::model::synergy::Synergies;
use nalgebra::{DMatrix, DVector, Point3, Vector3};
use serde::{Deserialize, Serialize};

/// Joint values: explicit, or the mean posture of the Santello data.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum JointValues {
    /// Explicit values, radians, finger order.
    Values(Vec<f64>),
    /// A named posture (`santello_mean`).
    Named(String),
}

/// Synergy selection.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub enum SynergySpec {
    /// The first N Santello synergies (paradigmatic hand).
    Santello(usize),
    /// An explicit nq × nz matrix (rows = joints).
    Matrix(Vec<Vec<f64>>),
    /// A synergy file (the format of `config/synergies/santello.yaml`, as
    /// `graspkit map-synergies --out` writes), relative to the scenario or config
    /// file; its `hand` must name the hand model.
    File(String),
}

/// A scalar or matrix stiffness.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(untagged)]
pub enum StiffnessValue {
    /// k · I.
    Scalar(f64),
    /// Full matrix, rows.
    Matrix(Vec<Vec<f64>>),
}

/// Stiffness block.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct StiffnessBlock {
    /// Contact stiffness Kc.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contact: Option<StiffnessValue>,
    /// Joint stiffness Kq.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub joint: Option<StiffnessValue>,
    /// Synergy stiffness Kz.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub synergy: Option<StiffnessValue>,
    /// Wrist stiffness Kw.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wrist: Option<StiffnessValue>,
}

/// Object block.
#[derive(Debug, Clone, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct ObjectBlock {
    /// Object centre; absent: the centroid of the contacts.
    pub center: Option<[f64; 3]>,
    /// Inward contact normals, one per contact; absent: toward the centre.
    pub normals: Option<Vec<[f64; 3]>>,
}

/// Force block: SynGrasp's force-closure cost parameters and given contact forces.
/// `mu`, `fmin` and `fmax` are the force optimisation's settings of the same names,
/// checked by its rules where they are used (`crate::report::optimize::force_settings`).
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ForceBlock {
    /// Friction coefficient μ.
    pub mu: f64,
    /// Minimum normal force.
    pub fmin: f64,
    /// Maximum force magnitude.
    pub fmax: f64,
    /// Barrier parameter of SGVcost (default 0.01).
    #[serde(default = "default_k")]
    pub k: f64,
    /// External wrench on the object (6).
    #[serde(default)]
    pub w: Option<Vec<f64>>,
    /// Contact forces to check (3 per contact).
    #[serde(default)]
    pub lambda: Option<Vec<f64>>,
    /// Torsional coefficient e of soft-finger and complete contacts, in the hand's
    /// length unit: the force optimiser's cone ‖(λₜ, m/e)‖ ≤ μ λₙ and ε's
    /// torsional edges ±μ·e. Absent: [`DEFAULT_TORSIONAL_COEFFICIENT_M`] in the
    /// hand's unit.
    #[serde(default)]
    pub torsional_coefficient: Option<f64>,
}

/// Settings of the Ferrari–Canny ε (the node's `ferrari_canny` parameters of the
/// same names).
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FerrariCannyBlock {
    /// Friction-cone edges per contact of ε's linearisation (3 to 1000; absent:
    /// ε's default, 8).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub edges: Option<usize>,
}

/// The torsional coefficient e of a grasp that does not give one, metres: 2 mm,
/// the node's `forces.torsional_coefficient` default (for a uniform circular
/// contact patch of radius a, e = 2a/3: a 3 mm patch).
pub const DEFAULT_TORSIONAL_COEFFICIENT_M: f64 = 0.002;

/// [`DEFAULT_TORSIONAL_COEFFICIENT_M`] in `length_unit` (`mm` or `m`).
pub fn default_torsional_coefficient(length_unit: &str) -> f64 {
    match length_unit {
        "mm" => DEFAULT_TORSIONAL_COEFFICIENT_M * 1e3,
        _ => DEFAULT_TORSIONAL_COEFFICIENT_M,
    }
}

impl ForceBlock {
    /// The block's torsional coefficient, or the default in `length_unit`.
    pub fn torsional_coefficient_or_default(&self, length_unit: &str) -> f64 {
        self.torsional_coefficient
            .unwrap_or_else(|| default_torsional_coefficient(length_unit))
    }
}

fn default_k() -> f64 {
    0.01
}

/// A contact entry: on a finger link (`finger`, `link`, `alpha`, SynGrasp's
/// form) or on the palm (`palm`: a point in the hand frame, in the hand's unit,
/// without `finger`, `link` and `alpha`).
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(try_from = "RawContactEntry")]
pub struct ContactEntry {
    /// Finger index, 0-based (0 for a palm contact).
    pub finger: usize,
    /// Link index, 0-based (0 for a palm contact).
    pub link: usize,
    /// Position along the link, [0, 1] (0 for a palm contact).
    pub alpha: f64,
    /// Contact type.
    pub kind: ContactType,
    /// Palm contact: the point in the hand frame; `None` for a link contact.
    pub palm: Option<[f64; 3]>,
}

impl ContactEntry {
    /// A link contact (SynGrasp's `SGaddContact` arguments).
    pub fn on_link(finger: usize, link: usize, alpha: f64, kind: ContactType) -> Self {
        ContactEntry {
            finger,
            link,
            alpha,
            kind,
            palm: None,
        }
    }

    /// A palm contact at `point` (hand frame, hand's unit).
    pub fn on_palm(point: [f64; 3], kind: ContactType) -> Self {
        ContactEntry {
            finger: 0,
            link: 0,
            alpha: 0.0,
            kind,
            palm: Some(point),
        }
    }

    /// The core contact.
    pub fn contact(&self) -> Contact {
        match self.palm {
            Some(p) => Contact::on_palm(Point3::new(p[0], p[1], p[2]), self.kind),
            None => Contact::on_link(self.finger, self.link, self.alpha, self.kind),
        }
    }
}

/// The contact entry as written, before the link/palm forms are told apart.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawContactEntry {
    finger: Option<usize>,
    link: Option<usize>,
    alpha: Option<f64>,
    palm: Option<[f64; 3]>,
    #[serde(rename = "type")]
    kind: ContactType,
}

impl TryFrom<RawContactEntry> for ContactEntry {
    type Error = String;
    fn try_from(r: RawContactEntry) -> Result<Self, String> {
        match (r.palm, r.finger, r.link, r.alpha) {
            (Some(p), None, None, None) => Ok(ContactEntry::on_palm(p, r.kind)),
            (Some(_), ..) => {
                Err("a palm contact (`palm`) takes no `finger`, `link` or `alpha`".into())
            }
            (None, Some(finger), Some(link), Some(alpha)) => {
                Ok(ContactEntry::on_link(finger, link, alpha, r.kind))
            }
            (None, finger, link, alpha) => {
                let missing: Vec<&str> = [
                    ("finger", finger.is_none()),
                    ("link", link.is_none()),
                    ("alpha", alpha.is_none()),
                ]
                .iter()
                .filter(|(_, m)| *m)
                .map(|(n, _)| *n)
                .collect();
                Err(format!(
                    "a contact needs `finger`, `link` and `alpha` (a link contact) or `palm` (a palm contact); missing {}",
                    missing.join(", ")
                ))
            }
        }
    }
}

/// A grasp scenario.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Case name.
    pub name: String,
    /// Built-in hand name, or a path to a hand file.
    pub hand: String,
    /// Joint values.
    pub q: JointValues,
    /// Synergies; absent: S = I.
    #[serde(default)]
    pub synergies: Option<SynergySpec>,
    /// Contacts.
    pub contacts: Vec<ContactEntry>,
    /// Object definition.
    #[serde(default)]
    pub object: Option<ObjectBlock>,
    /// Stiffness.
    #[serde(default)]
    pub stiffness: Option<StiffnessBlock>,
    /// Synergy reference variation for the quasi-static solution.
    #[serde(default)]
    pub delta_zr: Option<Vec<f64>>,
    /// Force checks.
    #[serde(default)]
    pub force: Option<ForceBlock>,
    /// Ferrari–Canny ε settings; absent: 8 cone edges.
    #[serde(default)]
    pub ferrari_canny: Option<FerrariCannyBlock>,
    /// Directory of the scenario file, for relative hand paths.
    #[serde(skip)]
    pub base_dir: Option<std::path::PathBuf>,
}

/// The matrix of `rows`, or an error naming `field` (empty, ragged, non-finite).
pub(crate) fn matrix(rows: &[Vec<f64>], field: &str) -> InputResult<DMatrix<f64>> {
    let cols = rows.first().map_or(0, Vec::len);
    if rows.is_empty() || cols == 0 {
        return Err(InputError::Invalid {
            field: field.into(),
            message: "matrix is empty".into(),
        });
    }
    if let Some(r) = rows.iter().position(|r| r.len() != cols) {
        return Err(InputError::Invalid {
            field: format!("{field}[{r}]"),
            message: format!("row has {} entries, expected {cols}", rows[r].len()),
        });
    }
    if rows.iter().flatten().any(|v| !v.is_finite()) {
        return Err(InputError::Invalid {
            field: field.into(),
            message: "non-finite entry".into(),
        });
    }
    Ok(DMatrix::from_fn(rows.len(), cols, |r, c| rows[r][c]))
}

fn stiffness(v: &Option<StiffnessValue>, field: &str) -> InputResult<Stiffness> {
    Ok(match v {
        None => Stiffness::Scalar(1.0),
        Some(StiffnessValue::Scalar(k)) => Stiffness::Scalar(*k),
        Some(StiffnessValue::Matrix(m)) => Stiffness::Matrix(matrix(m, field)?),
    })
}

impl Scenario {
    /// Parses a scenario from JSON text (errors name line, column and field).
    ///
    /// # Errors
    /// [`InputError::Parse`].
    pub fn from_json(text: &str) -> InputResult<Self> {
        serde_json::from_str(text).map_err(|e| InputError::Parse {
            what: "scenario".into(),
            message: e.to_string(),
        })
    }

    /// Reads and parses a scenario file.
    ///
    /// # Errors
    /// Unreadable file or parse error.
    pub fn from_path(path: &std::path::Path) -> InputResult<Self> {
        let text = super::hand_file::read(path)?;
        let mut s = serde_json::from_str::<Scenario>(&text).map_err(|e| InputError::Parse {
            what: path.display().to_string(),
            message: e.to_string(),
        })?;
        s.base_dir = path.parent().map(|p| p.to_path_buf());
        Ok(s)
    }

    /// Builds the grasp model and the joint values of the scenario.
    ///
    /// # Errors
    /// Every inconsistency, naming the field.
    pub fn build(&self) -> InputResult<(GraspModel, DVector<f64>)> {
        let hand = load_hand(&self.hand, self.base_dir.as_deref())?;
        let nq = hand.nq;
        let santello = || -> InputResult<Synergies> {
            if hand.name != "paradigmatic" || nq != 20 {
                return Err(InputError::Invalid {
                    field: "synergies".into(),
                    message: format!("the Santello synergies are defined for the 20-joint paradigmatic hand, not `{}`", hand.name),
                });
            }
            builtin::synergies("santello")?.synergies(None)
        };
        let actuated = hand.actuated_joints();
        let q = match &self.q {
            JointValues::Values(v) => {
                if v.len() != nq && v.len() != actuated.len() {
                    let also = if actuated.len() < nq {
                        format!(" (or {} actuated joints)", actuated.len())
                    } else {
                        String::new()
                    };
                    return Err(InputError::Invalid {
                        field: "q".into(),
                        message: format!(
                            "hand `{}` has {nq} joints{also}, q has {} values",
                            hand.name,
                            v.len()
                        ),
                    });
                }
                if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                    return Err(InputError::Invalid {
                        field: format!("q[{i}]"),
                        message: "not finite".into(),
                    });
                }
                if v.len() == nq {
                    // Every joint given: mimic joints must agree with their leaders.
                    if let Some((j, want)) = hand.mimic_mismatch(v) {
                        return Err(InputError::Invalid {
                            field: format!("q[{j}]"),
                            message: format!(
                                "joint `{}` mimics `{}`: it must be {want} (within {}), is {}",
                                hand.joint(j).name,
                                hand.joint(hand.mimic_of(j).expect("a mimic").leader).name,
                                hand.mimic_tolerance(j),
                                v[j]
                            ),
                        });
                    }
                    let mut q = DVector::from_vec(v.clone());
                    hand.apply_mimics(q.as_mut_slice());
                    q
                } else {
                    // The actuated joints only: the coupling gives the rest.
                    let (c, offset) = hand.coupling();
                    c * DVector::from_column_slice(v) + offset
                }
            }
            JointValues::Named(name) if name == "santello_mean" => {
                santello()
                    .map_err(|e| match e {
                        InputError::Invalid { message, .. } => InputError::Invalid {
                            field: "q".into(),
                            message,
                        },
                        other => other,
                    })?
                    .q0
            }
            JointValues::Named(name) => {
                return Err(InputError::Invalid {
                    field: "q".into(),
                    message: format!("unknown posture `{name}` (known: santello_mean)"),
                })
            }
        };
        let synergies = match &self.synergies {
            None => Synergies::of_hand(&hand, q.clone())?,
            Some(SynergySpec::Santello(n)) => {
                let all = santello()?;
                if *n == 0 || *n > all.nz() {
                    return Err(InputError::Invalid {
                        field: "synergies.santello".into(),
                        message: format!(
                            "{n} synergies asked for, between 1 and {} available",
                            all.nz()
                        ),
                    });
                }
                let mut s = all.first(*n)?;
                s.q0 = q.clone();
                s
            }
            Some(SynergySpec::Matrix(rows)) => {
                let s = matrix(rows, "synergies.matrix")?;
                if s.nrows() == actuated.len() && actuated.len() < nq {
                    // Synergies of the actuated joints, through the coupling.
                    Synergies::new(hand.coupling().0 * s, q.clone())?
                } else {
                    if s.nrows() != nq {
                        return Err(InputError::Invalid {
                            field: "synergies.matrix".into(),
                            message: format!(
                                "has {} rows, hand `{}` has {nq} joints",
                                s.nrows(),
                                hand.name
                            ),
                        });
                    }
                    Synergies::new(s, q.clone())?
                }
            }
            Some(SynergySpec::File(path)) => {
                let mut s = crate::formats::synergy_file::load_synergy_file(
                    path,
                    self.base_dir.as_deref(),
                    &hand,
                    "synergies.file",
                )?;
                s.q0 = q.clone();
                s
            }
        };
        // Contacts are validated by GraspModel::new; its errors name the field.
        let contacts = self.contacts.iter().map(ContactEntry::contact).collect();
        let object = match &self.object {
            None => ObjectSpec::default(),
            Some(o) => ObjectSpec {
                center: o.center.map(|c| Point3::new(c[0], c[1], c[2])),
                normals: o
                    .normals
                    .as_ref()
                    .map(|n| n.iter().map(|v| Vector3::new(v[0], v[1], v[2])).collect()),
            },
        };
        let sb = self.stiffness.clone().unwrap_or_default();
        let spec = StiffnessSpec {
            contact: stiffness(&sb.contact, "stiffness.contact")?,
            joint: stiffness(&sb.joint, "stiffness.joint")?,
            synergy: stiffness(&sb.synergy, "stiffness.synergy")?,
            wrist: stiffness(&sb.wrist, "stiffness.wrist")?,
        };
        let model = GraspModel::new(hand, synergies, contacts, object, &spec)?;
        if let Some(dz) = &self.delta_zr {
            if dz.len() != model.nz() {
                return Err(InputError::Invalid {
                    field: "delta_zr".into(),
                    message: format!(
                        "has {} values, the grasp has {} synergies",
                        dz.len(),
                        model.nz()
                    ),
                });
            }
        }
        if let Some(f) = &self.force {
            if let Some(w) = &f.w {
                if w.len() != 6 {
                    return Err(InputError::Invalid {
                        field: "force.w".into(),
                        message: format!("has {} values, a wrench has 6", w.len()),
                    });
                }
            }
            if let Some(l) = &f.lambda {
                if l.len() != 3 * model.nc() {
                    return Err(InputError::Invalid {
                        field: "force.lambda".into(),
                        message: format!(
                            "has {} values, expected 3 per contact = {}",
                            l.len(),
                            3 * model.nc()
                        ),
                    });
                }
            }
            if !f.k.is_finite() {
                return Err(InputError::Invalid {
                    field: "force.k".into(),
                    message: "not finite".into(),
                });
            }
        }
        Ok((model, q))
    }
}
