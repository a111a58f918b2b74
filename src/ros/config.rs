//! The configuration file of `graspkit node` (YAML; the default is
//! `config/node.yaml`, which documents every key). No ROS here: offline replay reads
//! the same file and builds the same [`Pipeline`].
//!
//! Units are SI. Built-in SynGrasp hands are in millimetres and are converted to
//! metres at load ([`crate::model::hand::HandModel::scaled`]); so is a hand file whose
//! `length_unit` is `mm`.
//!
//! The values that are also ROS parameters are checked by the parameters' rules
//! ([`NodeConfig::validate`], [`crate::ros::params`]), which are those of the
//! library settings that own them. A renamed key ([`crate::ros::params::RENAMED`]:
//! `friction`, `forces.min_normal`, `forces.max`) is refused naming its new key,
//! with its line; any other unknown key is refused with its line.

use crate::formats::hand_file::load_hand;
use crate::formats::scenario::{JointValues, StiffnessValue, SynergySpec};
use crate::formats::{builtin, InputError, InputResult};
use crate::model::contact::ContactType;
use crate::model::grasp::{Stiffness, StiffnessSpec};
use crate::model::hand::HandModel;
use crate::model::synergy::Synergies;
use crate::stream::{
    ContactInput, ContactSetInput, ForceObjective, OptimizerStage, Pipeline, PipelineSettings,
};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Deserializer};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// A contact of the default contact set.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ContactConfig {
    /// Finger name.
    pub finger: String,
    /// Link, 0-based.
    pub link: usize,
    /// Position along the link, `[0, 1]`.
    pub alpha: f64,
    /// Contact type (`hard_finger`, `soft_finger`, `complete`).
    #[serde(rename = "type", default = "default_contact_type")]
    pub kind: ContactType,
    /// Friction coefficient; absent or `<= 0`: the default `mu`.
    #[serde(default)]
    pub mu: f64,
    #[serde(default, rename = "friction", deserialize_with = "friction_is_mu")]
    _friction: Option<()>,
}

fn default_joint_state_timeout() -> f64 {
    1.0
}

/// Refuses a renamed key, naming the new one (serde adds the line and column).
macro_rules! renamed_key {
    ($fn:ident, $old:literal, $new:literal) => {
        fn $fn<'de, D: Deserializer<'de>>(_: D) -> Result<Option<()>, D::Error> {
            Err(serde::de::Error::custom(concat!(
                "`",
                $old,
                "` is renamed to `",
                $new,
                "`"
            )))
        }
    };
}

renamed_key!(friction_is_mu, "friction", "mu");
renamed_key!(min_normal_is_fmin, "forces.min_normal", "forces.fmin");
renamed_key!(max_is_fmax, "forces.max", "forces.fmax");

fn default_contact_type() -> ContactType {
    ContactType::HardFinger
}

/// A hand link in the model, as a Gazebo collision maps to it.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LinkRef {
    /// Finger name.
    pub finger: String,
    /// Link, 0-based.
    pub link: usize,
}

/// The optional Gazebo input: `ros_gz_interfaces/msg/Contacts` from a contact
/// sensor through ros_gz_bridge.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GazeboConfig {
    /// Topic of the `ros_gz_interfaces/Contacts` messages.
    pub topic: String,
    /// Contact model of every Gazebo contact.
    #[serde(default = "default_contact_type")]
    pub contact_type: ContactType,
    /// Friction coefficient; absent or `<= 0`: the default `mu`.
    #[serde(default)]
    pub mu: f64,
    #[serde(default, rename = "friction", deserialize_with = "friction_is_mu")]
    _friction: Option<()>,
    /// Scoped collision name (e.g. `hand::index_distal::collision`) → hand link.
    /// Contacts whose collisions are all unknown (object on the table) are ignored.
    pub collisions: HashMap<String, LinkRef>,
}

/// Stiffness, SI.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StiffnessConfig {
    /// Contact stiffness Kc, N/m (N·m/rad on moment rows): scalar or matrix.
    pub contact: StiffnessValue,
    /// Joint stiffness Kq, N·m/rad.
    pub joint: StiffnessValue,
    /// Synergy stiffness Kz.
    pub synergy: StiffnessValue,
    /// Wrist stiffness Kw (6 × 6).
    #[serde(default = "unit_stiffness")]
    pub wrist: StiffnessValue,
}

fn unit_stiffness() -> StiffnessValue {
    StiffnessValue::Scalar(1.0)
}

/// The force stage ([`crate::forces`], a clarabel SOCP).
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ForcesConfig {
    /// Optimise contact forces (off: GraspState says FORCES_NOT_COMPUTED).
    pub optimize: bool,
    /// `margin`, `min_normal` or `min_torque` ([`ForceObjective`]).
    pub objective: String,
    /// Minimum normal force per contact, N.
    pub fmin: f64,
    /// Maximum force per contact, N.
    pub fmax: f64,
    #[serde(
        default,
        rename = "min_normal",
        deserialize_with = "min_normal_is_fmin"
    )]
    _min_normal: Option<()>,
    #[serde(default, rename = "max", deserialize_with = "max_is_fmax")]
    _max: Option<()>,
    /// Torsional coefficient e of soft-finger contacts, m (‖(λₜ, m/e)‖ ≤ μλₙ).
    #[serde(default = "default_torsional")]
    pub torsional_coefficient: f64,
    /// Most force solves per second; 0: one per update.
    #[serde(default)]
    pub max_rate_hz: f64,
}

fn default_torsional() -> f64 {
    0.002
}

/// The Ferrari–Canny ε of GraspState (a nearest-facet search of the wrench-space
/// hull, ≈ 0.45 ms per evaluation for 5 contacts × 8 edges, so at a bounded rate).
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct EpsilonConfig {
    /// Most evaluations per second; 0: never (GraspState.ferrari_canny stays 0).
    pub rate_hz: f64,
    /// Friction-cone edges of the linearisation (≥ 3).
    #[serde(default = "default_edges")]
    pub edges: usize,
}

fn default_edges() -> usize {
    8
}

impl Default for EpsilonConfig {
    fn default() -> Self {
        EpsilonConfig {
            rate_hz: 10.0,
            edges: 8,
        }
    }
}

/// Topic names (relative names resolve in the node's namespace).
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TopicsConfig {
    /// `sensor_msgs/JointState` in.
    pub joint_states: String,
    /// `graspkit_msgs/HandContactArray` in.
    pub contacts: String,
    /// `geometry_msgs/WrenchStamped` in: the external load on the object.
    pub external_wrench: String,
    /// `graspkit_msgs/GraspState` out.
    pub state: String,
    /// `geometry_msgs/WrenchStamped` out: net contact wrench G·λ.
    pub object_wrench: String,
    /// `visualization_msgs/MarkerArray` out.
    pub markers: String,
    /// `diagnostic_msgs/DiagnosticArray` out.
    pub diagnostics: String,
}

/// Reliability of a topic.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Reliability {
    /// Reliable: matches reliable publishers only (as a subscription).
    Reliable,
    /// Best effort: as a subscription, matches every publisher.
    BestEffort,
}

/// QoS of one topic.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(deny_unknown_fields)]
pub struct QosConfig {
    /// Reliability.
    pub reliability: Reliability,
    /// Keep-last depth.
    pub depth: i32,
}

/// QoS of the inputs and outputs.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(deny_unknown_fields)]
pub struct QosSet {
    /// `/joint_states` subscription.
    pub joint_states: QosConfig,
    /// Contacts and external wrench subscriptions.
    pub contacts: QosConfig,
    /// Every publisher.
    pub outputs: QosConfig,
}

/// The whole node configuration.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct NodeConfig {
    /// Node name (the command line may override it).
    pub node_name: String,
    /// Node namespace.
    pub namespace: String,
    /// `frame_id` of the published messages (the hand frame).
    pub frame_id: String,
    /// Built-in hand name, or a hand file path (relative to the config file).
    pub hand: String,
    /// Synergies (`santello: N`, `matrix: rows` or `file: PATH`); absent: full
    /// actuation.
    #[serde(default)]
    pub synergies: Option<SynergySpec>,
    /// Reference posture q0 and the initial joint values: a list (rad) or
    /// `santello_mean`; absent: all zeros.
    #[serde(default)]
    pub posture: Option<JointValues>,
    /// Outside joint name → model joint name. Names not listed match model joint
    /// names directly.
    #[serde(default)]
    pub joint_map: HashMap<String, String>,
    /// Contact set in force until the first contacts message.
    #[serde(default)]
    pub contacts: Vec<ContactConfig>,
    /// Object centre of the default contact set, m; absent: the contact centroid.
    #[serde(default)]
    pub object_center: Option<[f64; 3]>,
    /// Stiffness, SI.
    pub stiffness: StiffnessConfig,
    /// Gazebo contacts input; absent: none.
    #[serde(default)]
    pub gazebo: Option<GazeboConfig>,
    /// Default friction coefficient μ of contacts without their own.
    pub mu: f64,
    #[serde(default, rename = "friction", deserialize_with = "friction_is_mu")]
    _friction: Option<()>,
    /// Force optimisation.
    pub forces: ForcesConfig,
    /// Ferrari–Canny ε; absent: 10 Hz, 8 edges.
    #[serde(default)]
    pub ferrari_canny: EpsilonConfig,
    /// Topic names.
    pub topics: TopicsConfig,
    /// QoS.
    pub qos: QosSet,
    /// Publish `visualization_msgs/MarkerArray`.
    pub markers: bool,
    /// Most updates per second; 0: one update per input message.
    pub max_rate_hz: f64,
    /// Period of `/diagnostics`, s.
    pub diagnostics_period_s: f64,
    /// `/diagnostics` says WARN when no joint state has arrived this long after
    /// start, STALE when none has arrived for this long since the last one, s.
    #[serde(default = "default_joint_state_timeout")]
    pub joint_state_timeout_s: f64,
    /// The URDF source when `hand` is `robot_description`; absent: topic
    /// `/robot_description`, 10 s, palm = root link, fingers found.
    #[serde(default)]
    pub robot_description: Option<RobotDescriptionConfig>,
    /// Directory of the config file, for relative paths.
    #[serde(skip)]
    pub base_dir: Option<PathBuf>,
}

/// The hand from a URDF string on a topic (`hand: robot_description`), as
/// robot_state_publisher publishes it (`std_msgs/String`, reliable, transient local).
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RobotDescriptionConfig {
    /// Topic of the URDF string.
    #[serde(default = "default_robot_description_topic")]
    pub topic: String,
    /// How long the node waits for it at start-up, s.
    #[serde(default = "default_robot_description_timeout")]
    pub timeout_s: f64,
    /// Palm and tips, as in a URDF hand description file ([`crate::formats::urdf_file`]).
    #[serde(default)]
    pub palm: Option<String>,
    /// Tip links in finger order; absent: found from the palm.
    #[serde(default)]
    pub tips: Vec<crate::formats::urdf_file::TipEntry>,
    /// Link radius, m.
    #[serde(default)]
    pub link_radius: Option<f64>,
}

impl Default for RobotDescriptionConfig {
    fn default() -> Self {
        RobotDescriptionConfig {
            topic: default_robot_description_topic(),
            timeout_s: default_robot_description_timeout(),
            palm: None,
            tips: Vec::new(),
            link_radius: None,
        }
    }
}

fn default_robot_description_topic() -> String {
    "/robot_description".into()
}

fn default_robot_description_timeout() -> f64 {
    10.0
}

/// The `hand` value that selects the `robot_description` topic as hand source.
pub const ROBOT_DESCRIPTION: &str = "robot_description";

fn invalid(field: &str, message: String) -> InputError {
    InputError::Invalid {
        field: field.into(),
        message,
    }
}

fn stiffness(v: &StiffnessValue, field: &str) -> InputResult<Stiffness> {
    Ok(match v {
        StiffnessValue::Scalar(k) => Stiffness::Scalar(*k),
        StiffnessValue::Matrix(rows) => {
            let cols = rows.first().map_or(0, Vec::len);
            if rows.is_empty() || rows.iter().any(|r| r.len() != cols) {
                return Err(invalid(
                    field,
                    "matrix rows must be non-empty and of equal length".into(),
                ));
            }
            Stiffness::Matrix(DMatrix::from_fn(rows.len(), cols, |r, c| rows[r][c]))
        }
    })
}

/// The smallest positive rate accepted for `max_rate_hz`, `forces.max_rate_hz` and
/// `ferrari_canny.rate_hz` (config and parameters): a period of at most 10⁶ s, far
/// from where `Duration` (and `Instant + period`) overflow.
pub const MIN_RATE_HZ: f64 = 1e-6;

/// Checks a rate: 0 (no bound, or never, by context) or a finite value of at least
/// [`MIN_RATE_HZ`].
///
/// # Errors
/// A message that starts with `name`.
pub fn check_rate(name: &str, rate_hz: f64) -> Result<f64, String> {
    if rate_hz == 0.0 || (rate_hz.is_finite() && rate_hz >= MIN_RATE_HZ) {
        Ok(rate_hz)
    } else {
        Err(format!(
            "{name}: {rate_hz:?} must be 0 or at least {MIN_RATE_HZ:e} Hz"
        ))
    }
}

/// The period of a rate in Hz; `None` for 0 (no bound, or never, by context), and
/// for a rate whose period no `Duration` holds (refused by [`check_rate`] anyway).
pub fn period(rate_hz: f64) -> Option<Duration> {
    if rate_hz > 0.0 {
        Duration::try_from_secs_f64(1.0 / rate_hz).ok()
    } else {
        None
    }
}

impl NodeConfig {
    /// The default configuration (`config/node.yaml`, embedded).
    pub const DEFAULT_YAML: &'static str = include_str!("../../config/node.yaml");

    /// Parses YAML text.
    ///
    /// # Errors
    /// [`InputError::Parse`] with line and column.
    pub fn from_yaml(text: &str, what: &str) -> InputResult<Self> {
        serde_saphyr::from_str(text).map_err(|e| InputError::Parse {
            what: what.to_string(),
            message: e.to_string(),
        })
    }

    /// Reads a config file.
    ///
    /// # Errors
    /// Unreadable file or parse error.
    pub fn from_path(path: &Path) -> InputResult<Self> {
        let text = crate::formats::hand_file::read(path)?;
        let mut c = Self::from_yaml(&text, &path.display().to_string())?;
        c.base_dir = path.parent().map(Path::to_path_buf);
        Ok(c)
    }

    /// The hand, in metres.
    ///
    /// # Errors
    /// Unknown hand, bad file, a length unit other than `mm` or `m`.
    pub fn hand_si(&self) -> InputResult<HandModel> {
        if self.hand_from_robot_description() {
            return Err(invalid(
                "hand",
                "`robot_description`: the hand comes from the topic; build the pipeline with build_pipeline_with_hand(robot_description_hand(urdf))".into(),
            ));
        }
        let hand = load_hand(&self.hand, self.base_dir.as_deref())?;
        Self::si(hand)
    }

    /// Whether the hand is read from the `robot_description` topic.
    pub fn hand_from_robot_description(&self) -> bool {
        self.hand == ROBOT_DESCRIPTION
    }

    /// The `robot_description` settings (defaults when absent).
    pub fn robot_description_config(&self) -> RobotDescriptionConfig {
        self.robot_description.clone().unwrap_or_default()
    }

    /// The hand built from a URDF string received on the `robot_description`
    /// topic, with the palm and tips of `robot_description`, in metres.
    ///
    /// # Errors
    /// A URDF that does not give a hand, naming the link or joint.
    pub fn robot_description_hand(&self, urdf: &str) -> InputResult<HandModel> {
        let rd = self.robot_description_config();
        if !(rd.timeout_s.is_finite() && rd.timeout_s > 0.0) {
            return Err(invalid(
                "robot_description.timeout_s",
                format!("{} must be > 0", rd.timeout_s),
            ));
        }
        let options = crate::formats::urdf_file::UrdfHandOptions {
            palm: rd.palm,
            tips: rd.tips,
            link_radius: rd.link_radius,
            ..Default::default()
        };
        let hand = crate::formats::urdf_file::urdf_hand(urdf, &options, None, &rd.topic)?;
        Self::si(hand)
    }

    fn si(hand: HandModel) -> InputResult<HandModel> {
        match hand.length_unit.as_str() {
            "m" => Ok(hand),
            "mm" => Ok(hand.scaled(1e-3, "m")),
            other => Err(invalid(
                "hand",
                format!(
                    "length_unit `{other}` of hand `{}`: expected mm or m",
                    hand.name
                ),
            )),
        }
    }

    /// The force objective.
    ///
    /// # Errors
    /// An unknown name.
    pub fn objective(&self) -> InputResult<ForceObjective> {
        self.forces
            .objective
            .parse()
            .map_err(|e: String| invalid("forces.objective", e))
    }

    /// The default contact set.
    pub fn default_contacts(&self) -> ContactSetInput {
        ContactSetInput {
            contacts: self
                .contacts
                .iter()
                .map(|c| ContactInput {
                    finger: c.finger.clone(),
                    link: c.link,
                    alpha: c.alpha,
                    kind: c.kind,
                    mu: c.mu,
                    offset: [0.0; 3],
                })
                .collect(),
            object_center: self.object_center,
            normals: None,
        }
    }

    /// Checks the node-level settings.
    ///
    /// # Errors
    /// A value that breaks its rule (a rate, a force bound, a period, a QoS
    /// depth), naming the key.
    pub fn validate(&self) -> InputResult<()> {
        let t = self.joint_state_timeout_s;
        if !(t.is_finite() && (0.01..=3600.0).contains(&t)) {
            return Err(invalid(
                "joint_state_timeout_s",
                format!("{t} must be between 0.01 and 3600 s"),
            ));
        }
        for (name, q) in [
            ("qos.joint_states", self.qos.joint_states),
            ("qos.contacts", self.qos.contacts),
            ("qos.outputs", self.qos.outputs),
        ] {
            if q.depth < 1 {
                return Err(invalid(name, format!("depth {} must be >= 1", q.depth)));
            }
        }
        // The values the node declares as parameters pass the parameters' rules
        // (the library settings' rules, and `check_rate`), so that the node never
        // declares a value it would refuse to set again.
        crate::ros::params::RuntimeParams::from_config(self)?
            .validate()
            .map_err(|(name, reason)| invalid(&name, reason))
    }

    /// Builds the pipeline with the default contact set applied.
    ///
    /// # Errors
    /// Every inconsistency, naming the field.
    pub fn build_pipeline(&self) -> InputResult<Pipeline> {
        self.validate()?;
        self.build_pipeline_with_hand(self.hand_si()?)
    }

    /// Builds the pipeline for a given hand (metres), for example one from
    /// [`NodeConfig::robot_description_hand`].
    ///
    /// # Errors
    /// Every inconsistency, naming the field.
    pub fn build_pipeline_with_hand(&self, hand: HandModel) -> InputResult<Pipeline> {
        self.validate()?;
        let nq = hand.nq;
        let santello = |field: &str| -> InputResult<Synergies> {
            if hand.name != "paradigmatic" || nq != 20 {
                return Err(invalid(
                    field,
                    format!(
                        "the Santello synergies are defined for the 20-joint paradigmatic hand, not `{}`",
                        hand.name
                    ),
                ));
            }
            builtin::synergies("santello")?.synergies(None)
        };
        let q0 = match &self.posture {
            None => DVector::zeros(nq),
            Some(JointValues::Values(v)) => {
                if v.len() != nq {
                    return Err(invalid(
                        "posture",
                        format!(
                            "hand `{}` has {nq} joints, posture has {} values",
                            hand.name,
                            v.len()
                        ),
                    ));
                }
                if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                    return Err(invalid(&format!("posture[{i}]"), "not finite".into()));
                }
                DVector::from_vec(v.clone())
            }
            Some(JointValues::Named(n)) if n == "santello_mean" => santello("posture")?.q0,
            Some(JointValues::Named(n)) => {
                return Err(invalid(
                    "posture",
                    format!("unknown posture `{n}` (known: santello_mean)"),
                ))
            }
        };
        let mut synergies = match &self.synergies {
            None => Synergies::identity(q0.clone()),
            Some(SynergySpec::Santello(n)) => {
                let all = santello("synergies.santello")?;
                if *n == 0 || *n > all.nz() {
                    return Err(invalid(
                        "synergies.santello",
                        format!(
                            "{n} synergies asked for, between 1 and {} available",
                            all.nz()
                        ),
                    ));
                }
                all.first(*n)?
            }
            Some(SynergySpec::Matrix(rows)) => {
                let cols = rows.first().map_or(0, Vec::len);
                if rows.len() != nq || cols == 0 || rows.iter().any(|r| r.len() != cols) {
                    return Err(invalid(
                        "synergies.matrix",
                        format!(
                            "must be {nq} rows (joints of `{}`) of equal, non-zero length",
                            hand.name
                        ),
                    ));
                }
                Synergies::new(DMatrix::from_fn(nq, cols, |r, c| rows[r][c]), q0.clone())?
            }
            Some(SynergySpec::File(path)) => crate::formats::synergy_file::load_synergy_file(
                path,
                self.base_dir.as_deref(),
                &hand,
                "synergies.file",
            )?,
        };
        synergies.q0 = q0;
        let s = &self.stiffness;
        let settings = PipelineSettings {
            stiffness: StiffnessSpec {
                contact: stiffness(&s.contact, "stiffness.contact")?,
                joint: stiffness(&s.joint, "stiffness.joint")?,
                synergy: stiffness(&s.synergy, "stiffness.synergy")?,
                wrist: stiffness(&s.wrist, "stiffness.wrist")?,
            },
            mu: self.mu,
            fmin: self.forces.fmin,
            fmax: self.forces.fmax,
            objective: self.objective()?,
            torsional_coefficient: self.forces.torsional_coefficient,
            optimize_forces: self.forces.optimize,
            force_period: period(self.forces.max_rate_hz),
            epsilon_period: period(self.ferrari_canny.rate_hz),
            epsilon_edges: self.ferrari_canny.edges,
        };
        let mut p = Pipeline::new(hand, synergies, settings, &self.joint_map)
            .map_err(|e| invalid("config", e.message))?;
        if self.forces.optimize {
            p.set_force_stage(Box::new(OptimizerStage::new()));
        }
        p.set_contacts(&self.default_contacts())
            .map_err(|e| invalid("contacts", e.message))?;
        Ok(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_config_builds() {
        let c = NodeConfig::from_yaml(NodeConfig::DEFAULT_YAML, "default").unwrap();
        let mut p = c.build_pipeline().unwrap();
        assert_eq!(p.hand().length_unit, "m");
        let out = p.update();
        assert_eq!(
            out.status,
            crate::stream::OutputStatus::Ok,
            "{}",
            out.message
        );
    }

    #[test]
    fn bad_keys_are_named() {
        let text = NodeConfig::DEFAULT_YAML.replace("\nmu: 0.5", "\nmus: 0.5");
        let e = NodeConfig::from_yaml(&text, "x").unwrap_err().to_string();
        assert!(e.contains("mus"), "{e}");
        let text = NodeConfig::DEFAULT_YAML.replace("hand: paradigmatic", "hand: nohand");
        let e = NodeConfig::from_yaml(&text, "x")
            .unwrap()
            .build_pipeline()
            .unwrap_err()
            .to_string();
        assert!(e.contains("nohand"), "{e}");
    }

    #[test]
    fn renamed_keys_are_refused_naming_the_new_key() {
        // Every rename of the parameters' table, as a config key.
        for (old, new) in crate::ros::params::RENAMED {
            let (from, to) = match *old {
                "friction" => ("\nmu: 0.5", "\nfriction: 0.5"),
                "forces.min_normal" => ("  fmin: 1.0", "  min_normal: 1.0"),
                "forces.max" => ("  fmax: 30.0", "  max: 30.0"),
                other => panic!("no config case for {other}"),
            };
            let text = NodeConfig::DEFAULT_YAML.replacen(from, to, 1);
            assert_ne!(text, NodeConfig::DEFAULT_YAML, "{from}");
            let e = NodeConfig::from_yaml(&text, "x").unwrap_err().to_string();
            assert!(e.contains(&format!("renamed to `{new}`")), "{e}");
            assert!(e.contains("line"), "{e}");
        }
        // Also in a contact and in the Gazebo block.
        let text = NodeConfig::DEFAULT_YAML.replacen(
            "type: hard_finger}",
            "type: hard_finger, friction: 0.8}",
            1,
        );
        let e = NodeConfig::from_yaml(&text, "x").unwrap_err().to_string();
        assert!(e.contains("renamed to `mu`"), "{e}");
    }

    #[test]
    fn force_values_are_checked_by_the_force_settings_rules() {
        for (from, to, expect) in [
            ("\nmu: 0.5", "\nmu: -0.5", "mu: must be finite and ≥ 0"),
            (
                "  fmin: 1.0",
                "  fmin: 31.0",
                "forces.fmin: 31 exceeds forces.fmax = 30",
            ),
            (
                "  fmax: 30.0",
                "  fmax: 0.0",
                "forces.fmax: must be finite and > 0",
            ),
            (
                "torsional_coefficient: 0.002",
                "torsional_coefficient: 0",
                "forces.torsional_coefficient: must be finite and > 0",
            ),
            (
                "  edges: 8",
                "  edges: 2",
                "ferrari_canny.edges: must be between 3 and 1000",
            ),
            (
                "diagnostics_period_s: 1.0",
                "diagnostics_period_s: 0",
                "diagnostics_period_s: 0 must be between 0.01 and 3600 s",
            ),
            (
                "joint_state_timeout_s: 1.0",
                "joint_state_timeout_s: -1",
                "joint_state_timeout_s: -1 must be between 0.01 and 3600 s",
            ),
        ] {
            let text = NodeConfig::DEFAULT_YAML.replacen(from, to, 1);
            assert_ne!(text, NodeConfig::DEFAULT_YAML, "{from}");
            let e = NodeConfig::from_yaml(&text, "x")
                .unwrap()
                .build_pipeline()
                .map(|_| ())
                .unwrap_err()
                .to_string();
            assert!(e.starts_with(expect), "{e}");
        }
    }

    #[test]
    fn tiny_positive_rates_are_refused_not_a_panic() {
        for (from, to, name) in [
            ("\nmax_rate_hz: 0", "\nmax_rate_hz: 1.0e-20", "max_rate_hz"),
            (
                "  max_rate_hz: 100",
                "  max_rate_hz: 1.0e-19",
                "forces.max_rate_hz",
            ),
            (
                "  rate_hz: 10",
                "  rate_hz: 5.0e-324",
                "ferrari_canny.rate_hz",
            ),
        ] {
            let text = NodeConfig::DEFAULT_YAML.replacen(from, to, 1);
            assert_ne!(text, NodeConfig::DEFAULT_YAML, "{from}");
            let e = NodeConfig::from_yaml(&text, "x")
                .and_then(|c| c.build_pipeline().map(|_| ()))
                .unwrap_err()
                .to_string();
            assert!(e.contains(name) && e.contains("at least 1e-6"), "{e}");
        }
        assert_eq!(super::period(1e-20), None);
        assert_eq!(super::period(0.0), None);
        assert_eq!(super::period(4.0), Some(Duration::from_millis(250)));
    }
}
