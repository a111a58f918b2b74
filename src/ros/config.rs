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

fn default_gz_topic() -> String {
    "grasp/gz_contacts".into()
}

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
    /// Topic of the `ros_gz_interfaces/Contacts` messages; absent:
    /// `grasp/gz_contacts`.
    #[serde(default = "default_gz_topic")]
    pub topic: String,
    /// Frame of the contact positions of a message whose `header.frame_id` is
    /// empty (Gazebo reports positions in the world frame: `world` when the bridge
    /// leaves the frame empty); absent: the hand frame, as for every input.
    #[serde(default)]
    pub frame_id: Option<String>,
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
    /// The one required key of a `gazebo` block: without it no Gazebo contact
    /// would ever be used.
    pub collisions: HashMap<String, LinkRef>,
}

/// Stiffness, SI.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StiffnessConfig {
    /// Contact stiffness Kc, N/m (N·m/rad on moment rows): scalar or matrix.
    #[serde(default = "d_stiffness_contact")]
    pub contact: StiffnessValue,
    /// Joint stiffness Kq, N·m/rad.
    #[serde(default = "d_stiffness_joint")]
    pub joint: StiffnessValue,
    /// Synergy stiffness Kz.
    #[serde(default = "d_stiffness_synergy")]
    pub synergy: StiffnessValue,
    /// Wrist stiffness Kw (6 × 6).
    #[serde(default = "d_stiffness_wrist")]
    pub wrist: StiffnessValue,
}

/// The force stage ([`crate::forces`], a clarabel SOCP).
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ForcesConfig {
    /// Optimise contact forces (off: GraspState says FORCES_NOT_COMPUTED).
    #[serde(default = "d_forces_optimize")]
    pub optimize: bool,
    /// `margin`, `min_normal` or `min_torque` ([`ForceObjective`]).
    #[serde(default = "d_forces_objective")]
    pub objective: String,
    /// Minimum normal force per contact, N.
    #[serde(default = "d_forces_fmin")]
    pub fmin: f64,
    /// Maximum force per contact, N.
    #[serde(default = "d_forces_fmax")]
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
    #[serde(default = "d_forces_torsional_coefficient")]
    pub torsional_coefficient: f64,
    /// Most force solves per second; 0: one per update.
    #[serde(default = "d_forces_max_rate_hz")]
    pub max_rate_hz: f64,
}

/// The Ferrari–Canny ε of GraspState (a nearest-facet search of the wrench-space
/// hull, ≈ 0.45 ms per evaluation for 5 contacts × 8 edges, so at a bounded rate).
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct EpsilonConfig {
    /// Most evaluations per second; 0: never (GraspState.ferrari_canny stays 0).
    #[serde(default = "d_epsilon_rate_hz")]
    pub rate_hz: f64,
    /// Friction-cone edges of the linearisation (≥ 3).
    #[serde(default = "d_epsilon_edges")]
    pub edges: usize,
}

/// Topic names (relative names resolve in the node's namespace).
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TopicsConfig {
    /// `sensor_msgs/JointState` in.
    #[serde(default = "d_topics_joint_states")]
    pub joint_states: String,
    /// `graspkit_msgs/HandContactArray` in.
    #[serde(default = "d_topics_contacts")]
    pub contacts: String,
    /// `geometry_msgs/WrenchStamped` in: the external load on the object.
    #[serde(default = "d_topics_external_wrench")]
    pub external_wrench: String,
    /// `graspkit_msgs/GraspState` out.
    #[serde(default = "d_topics_state")]
    pub state: String,
    /// `geometry_msgs/WrenchStamped` out: net contact wrench G·λ.
    #[serde(default = "d_topics_object_wrench")]
    pub object_wrench: String,
    /// `visualization_msgs/MarkerArray` out.
    #[serde(default = "d_topics_markers")]
    pub markers: String,
    /// `diagnostic_msgs/DiagnosticArray` out.
    #[serde(default = "d_topics_diagnostics")]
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

/// QoS of the inputs and outputs. Each key of each entry is optional, defaulting
/// to that entry's value in the built-in default.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(from = "QosSetFile")]
pub struct QosSet {
    /// `/joint_states` subscription.
    pub joint_states: QosConfig,
    /// Contacts and external wrench subscriptions.
    pub contacts: QosConfig,
    /// Every publisher.
    pub outputs: QosConfig,
}

/// One entry of `qos:` as written (every key optional).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct QosFile {
    reliability: Option<Reliability>,
    depth: Option<i32>,
}

/// `qos:` as written (every entry optional).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct QosSetFile {
    #[serde(default)]
    joint_states: Option<QosFile>,
    #[serde(default)]
    contacts: Option<QosFile>,
    #[serde(default)]
    outputs: Option<QosFile>,
}

impl From<QosSetFile> for QosSet {
    fn from(f: QosSetFile) -> Self {
        fn fill(given: Option<QosFile>, key: &str, get: fn(&QosSet) -> QosConfig) -> QosConfig {
            let given = given.unwrap_or(QosFile {
                reliability: None,
                depth: None,
            });
            QosConfig {
                reliability: given
                    .reliability
                    .unwrap_or_else(|| from_builtin(key, |c| get(&c.qos).reliability)),
                depth: given
                    .depth
                    .unwrap_or_else(|| from_builtin(key, |c| get(&c.qos).depth)),
            }
        }
        QosSet {
            joint_states: fill(f.joint_states, "qos.joint_states", |q| q.joint_states),
            contacts: fill(f.contacts, "qos.contacts", |q| q.contacts),
            outputs: fill(f.outputs, "qos.outputs", |q| q.outputs),
        }
    }
}

/// The whole node configuration. Every key is optional: an absent key has its
/// value in the built-in default ([`NodeConfig::DEFAULT_YAML`], `config/node.yaml`),
/// and so has an absent key of a block that is given (`forces: {fmax: 50}` keeps
/// the other force settings). The default `synergies`, `posture` and `contacts` are
/// the default hand's (Santello synergies and mean posture, fingertip contacts of
/// the paradigmatic hand): with another `hand`, an absent `synergies` is full
/// actuation, an absent `posture` zeros and an absent `contacts` no contact set
/// until a contacts message arrives ([`NodeConfig::from_yaml`]).
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct NodeConfig {
    /// Node name (the command line may override it).
    #[serde(default = "d_node_name")]
    pub node_name: String,
    /// Node namespace.
    #[serde(default = "d_namespace")]
    pub namespace: String,
    /// `frame_id` of the published messages, the hand frame, in which inputs in
    /// other frames are transformed by TF; `None`: the hand's own frame
    /// ([`NodeConfig::hand_frame`]).
    #[serde(default = "d_frame_id")]
    pub frame_id: Option<String>,
    /// Built-in hand name, or a hand file path (relative to the config file).
    #[serde(default = "d_hand")]
    pub hand: String,
    /// Synergies (`santello: N`, `matrix: rows` or `file: PATH`); `None` (`null`
    /// in the file): full actuation.
    #[serde(default = "d_synergies")]
    pub synergies: Option<SynergySpec>,
    /// Reference posture q0 and the initial joint values: a list (rad) or
    /// `santello_mean`; `None` (`null` in the file): all zeros.
    #[serde(default = "d_posture")]
    pub posture: Option<JointValues>,
    /// Outside joint name → model joint name. Names not listed match model joint
    /// names directly.
    #[serde(default = "d_joint_map")]
    pub joint_map: HashMap<String, String>,
    /// Contact set in force until the first contacts message.
    #[serde(default = "d_contacts")]
    pub contacts: Vec<ContactConfig>,
    /// Object centre of the default contact set, m; absent: the contact centroid.
    #[serde(default)]
    pub object_center: Option<[f64; 3]>,
    /// Stiffness, SI.
    #[serde(default = "d_stiffness")]
    pub stiffness: StiffnessConfig,
    /// Gazebo contacts input; absent: none.
    #[serde(default)]
    pub gazebo: Option<GazeboConfig>,
    /// Default friction coefficient μ of contacts without their own.
    #[serde(default = "d_mu")]
    pub mu: f64,
    #[serde(default, rename = "friction", deserialize_with = "friction_is_mu")]
    _friction: Option<()>,
    /// Force optimisation.
    #[serde(default = "d_forces")]
    pub forces: ForcesConfig,
    /// Ferrari–Canny ε.
    #[serde(default = "d_ferrari_canny")]
    pub ferrari_canny: EpsilonConfig,
    /// Topic names.
    #[serde(default = "d_topics")]
    pub topics: TopicsConfig,
    /// QoS.
    #[serde(default = "d_qos")]
    pub qos: QosSet,
    /// Publish `visualization_msgs/MarkerArray`.
    #[serde(default = "d_markers")]
    pub markers: bool,
    /// Most marker messages per second (the latest state's markers); 0: markers
    /// with every GraspState.
    #[serde(default = "d_markers_rate_hz")]
    pub markers_rate_hz: f64,
    /// Most contacts of a contact set (a `HandContactArray`, a Gazebo report, the
    /// default `contacts`); a larger set is refused.
    #[serde(default = "d_max_contacts")]
    pub max_contacts: usize,
    /// Most updates per second; 0: one update per input message.
    #[serde(default = "d_max_rate_hz")]
    pub max_rate_hz: f64,
    /// Period of `/diagnostics`, s.
    #[serde(default = "d_diagnostics_period_s")]
    pub diagnostics_period_s: f64,
    /// `/diagnostics` says WARN when no joint state has arrived this long after
    /// start, STALE when none has arrived for this long since the last one, s.
    #[serde(default = "d_joint_state_timeout_s")]
    pub joint_state_timeout_s: f64,
    /// Follow the simulated time of `/clock` instead of the system clock.
    #[serde(default = "d_use_sim_time")]
    pub use_sim_time: bool,
    /// The URDF source when `hand` is `robot_description`; absent: topic
    /// `/robot_description`, 10 s, palm = root link, fingers found.
    #[serde(default)]
    pub robot_description: Option<RobotDescriptionConfig>,
    /// Directory of the config file, for relative paths.
    #[serde(skip)]
    pub base_dir: Option<PathBuf>,
}

thread_local! {
    /// Whether this thread is reading the built-in default ([`NodeConfig::builtin`]),
    /// which must give every key the defaults are taken from.
    static READING_BUILTIN: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// The value of `key` in the built-in default, by `get`.
///
/// # Panics
/// When `config/node.yaml` itself lacks `key` (built-in data, not user input: the
/// unit test `the_builtin_default_gives_every_key` reads it).
fn from_builtin<T>(key: &str, get: impl FnOnce(&NodeConfig) -> T) -> T {
    if READING_BUILTIN.with(std::cell::Cell::get) {
        panic!("config/node.yaml (built in) has no `{key}`: it must give every defaulted key");
    }
    get(NodeConfig::builtin())
}

/// Default functions of the config keys: each returns the key's value in the
/// built-in default.
macro_rules! builtin_defaults {
    ($($fn:ident: $t:ty = $($field:ident).+;)*) => {
        $(
            fn $fn() -> $t {
                from_builtin(stringify!($($field).+), |c| c.$($field).+.clone())
            }
        )*
    };
}

builtin_defaults! {
    d_node_name: String = node_name;
    d_namespace: String = namespace;
    d_frame_id: Option<String> = frame_id;
    d_hand: String = hand;
    d_synergies: Option<SynergySpec> = synergies;
    d_posture: Option<JointValues> = posture;
    d_joint_map: HashMap<String, String> = joint_map;
    d_contacts: Vec<ContactConfig> = contacts;
    d_stiffness: StiffnessConfig = stiffness;
    d_stiffness_contact: StiffnessValue = stiffness.contact;
    d_stiffness_joint: StiffnessValue = stiffness.joint;
    d_stiffness_synergy: StiffnessValue = stiffness.synergy;
    d_stiffness_wrist: StiffnessValue = stiffness.wrist;
    d_mu: f64 = mu;
    d_forces: ForcesConfig = forces;
    d_forces_optimize: bool = forces.optimize;
    d_forces_objective: String = forces.objective;
    d_forces_fmin: f64 = forces.fmin;
    d_forces_fmax: f64 = forces.fmax;
    d_forces_torsional_coefficient: f64 = forces.torsional_coefficient;
    d_forces_max_rate_hz: f64 = forces.max_rate_hz;
    d_ferrari_canny: EpsilonConfig = ferrari_canny;
    d_epsilon_rate_hz: f64 = ferrari_canny.rate_hz;
    d_epsilon_edges: usize = ferrari_canny.edges;
    d_topics: TopicsConfig = topics;
    d_topics_joint_states: String = topics.joint_states;
    d_topics_contacts: String = topics.contacts;
    d_topics_external_wrench: String = topics.external_wrench;
    d_topics_state: String = topics.state;
    d_topics_object_wrench: String = topics.object_wrench;
    d_topics_markers: String = topics.markers;
    d_topics_diagnostics: String = topics.diagnostics;
    d_qos: QosSet = qos;
    d_markers: bool = markers;
    d_markers_rate_hz: f64 = markers_rate_hz;
    d_max_contacts: usize = max_contacts;
    d_max_rate_hz: f64 = max_rate_hz;
    d_diagnostics_period_s: f64 = diagnostics_period_s;
    d_joint_state_timeout_s: f64 = joint_state_timeout_s;
    d_use_sim_time: bool = use_sim_time;
}

/// Which of the hand-specific keys a config file gives (any value, `null` too).
#[derive(Deserialize)]
struct HandSpecificKeys {
    #[serde(default, deserialize_with = "given")]
    synergies: bool,
    #[serde(default, deserialize_with = "given")]
    posture: bool,
    #[serde(default, deserialize_with = "given")]
    contacts: bool,
}

fn given<'de, D: Deserializer<'de>>(d: D) -> Result<bool, D::Error> {
    serde::de::IgnoredAny::deserialize(d).map(|_| true)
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

/// Whether `text` holds no YAML node (empty, blank or comments only).
fn is_empty_yaml(text: &str) -> bool {
    text.lines().all(|l| {
        let l = l.trim();
        l.is_empty() || l.starts_with('#') || l == "---" || l == "..."
    })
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
    /// The hand frame of `hand` under this config: `frame_id` when given, else the
    /// frame the hand's source names (the palm link of a URDF hand), else `hand`.
    pub fn hand_frame(&self, hand: &HandModel) -> String {
        self.frame_id
            .as_deref()
            .or(hand.frame.as_deref())
            .unwrap_or("hand")
            .trim_start_matches('/')
            .to_string()
    }

    /// The default configuration (`config/node.yaml`, embedded).
    pub const DEFAULT_YAML: &'static str = include_str!("../../config/node.yaml");

    /// Parses YAML text.
    ///
    /// # Errors
    /// [`InputError::Parse`] with line and column.
    ///
    /// Every key is optional ([`NodeConfig`]): an absent key has the built-in
    /// default's value, except that with a `hand` other than the default's an absent
    /// `synergies` is full actuation, an absent `posture` zeros and an absent
    /// `contacts` an empty set (the defaults are the default hand's). An empty file
    /// is the built-in default.
    pub fn from_yaml(text: &str, what: &str) -> InputResult<Self> {
        let parse_error = |e: serde_saphyr::Error| InputError::Parse {
            what: what.to_string(),
            message: e.to_string(),
        };
        if is_empty_yaml(text) {
            return Ok(Self::builtin().clone());
        }
        let mut c: NodeConfig = serde_saphyr::from_str(text).map_err(parse_error)?;
        if c.hand != Self::builtin().hand {
            let keys: HandSpecificKeys = serde_saphyr::from_str(text).map_err(parse_error)?;
            if !keys.synergies {
                c.synergies = None;
            }
            if !keys.posture {
                c.posture = None;
            }
            if !keys.contacts {
                c.contacts = Vec::new();
            }
        }
        Ok(c)
    }

    /// The built-in default (`config/node.yaml`, [`NodeConfig::DEFAULT_YAML`]), read
    /// once.
    ///
    /// # Panics
    /// When the built-in default does not parse or lacks a key (built-in data, read
    /// by the unit tests).
    pub fn builtin() -> &'static NodeConfig {
        static BUILTIN: std::sync::OnceLock<NodeConfig> = std::sync::OnceLock::new();
        BUILTIN.get_or_init(|| {
            struct Reading;
            impl Drop for Reading {
                fn drop(&mut self) {
                    READING_BUILTIN.with(|r| r.set(false));
                }
            }
            READING_BUILTIN.with(|r| r.set(true));
            let _reading = Reading;
            serde_saphyr::from_str(Self::DEFAULT_YAML)
                .unwrap_or_else(|e| panic!("config/node.yaml (built in) does not parse: {e}"))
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
        if let Some(f) = &self.frame_id {
            if f.trim_start_matches('/').is_empty() {
                return Err(invalid(
                    "frame_id",
                    "empty: give a frame name, or leave the key out (or null) for the hand's own frame".into(),
                ));
            }
        }
        if let Some(f) = self.gazebo.as_ref().and_then(|g| g.frame_id.as_ref()) {
            if f.trim_start_matches('/').is_empty() {
                return Err(invalid(
                    "gazebo.frame_id",
                    "empty: give a frame name, or leave the key out for the hand frame".into(),
                ));
            }
        }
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
            .map_err(|(name, reason)| invalid(&name, reason))?;
        if self.contacts.len() > self.max_contacts {
            return Err(invalid(
                "contacts",
                format!(
                    "{} contacts, more than max_contacts = {}",
                    self.contacts.len(),
                    self.max_contacts
                ),
            ));
        }
        Ok(())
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
        // Mimic joints follow their leaders, also in the initial posture.
        let mut q0 = q0;
        hand.apply_mimics(q0.as_mut_slice());
        let mut synergies = match &self.synergies {
            None => Synergies::of_hand(&hand, q0.clone())?,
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
    fn the_builtin_default_gives_every_key() {
        // The built-in default is read without any default (a key it lacked would
        // panic here), and an empty or comment-only file is that default.
        let b = NodeConfig::builtin();
        assert_eq!(
            &NodeConfig::from_yaml(NodeConfig::DEFAULT_YAML, "default").unwrap(),
            b
        );
        for text in ["", "\n  \n", "# nothing but a comment\n---\n"] {
            assert_eq!(
                &NodeConfig::from_yaml(text, "empty").unwrap(),
                b,
                "{text:?}"
            );
        }
        assert_eq!(b.hand, "paradigmatic");
        assert_eq!(b.markers_rate_hz, 30.0);
        assert_eq!(b.max_contacts, 64);
        assert_eq!(b.contacts.len(), 3);
    }

    #[test]
    fn a_config_with_only_a_hand_runs_with_full_actuation_and_no_contacts() {
        let c = NodeConfig::from_yaml("hand: three_fingered\n", "one line").unwrap();
        let b = NodeConfig::builtin();
        // The hand-specific defaults are the paradigmatic hand's: not applied.
        assert_eq!(c.synergies, None);
        assert_eq!(c.posture, None);
        assert!(c.contacts.is_empty());
        // Everything else is the default's.
        assert_eq!(
            NodeConfig {
                hand: b.hand.clone(),
                synergies: b.synergies.clone(),
                posture: b.posture.clone(),
                contacts: b.contacts.clone(),
                ..c.clone()
            },
            *b
        );
        let mut p = c.build_pipeline().unwrap();
        let nq = p.hand().nq;
        assert_eq!((p.hand().name.as_str(), nq), ("three_fingered", 8));
        let out = p.update();
        assert_eq!(out.status, crate::stream::OutputStatus::NoContacts);
        assert_eq!(out.synergy_reference.len(), nq, "S = I");
        assert_eq!(out.joint_positions, vec![0.0; nq]);
        // The first contact set makes a grasp.
        let tip = |finger: &str, link| ContactInput {
            finger: finger.into(),
            link,
            alpha: 1.0,
            kind: ContactType::HardFinger,
            mu: 0.0,
            offset: [0.0; 3],
        };
        p.set_contacts(&ContactSetInput {
            contacts: vec![tip("finger0", 1), tip("finger1", 2), tip("finger2", 2)],
            ..ContactSetInput::default()
        })
        .unwrap();
        let names = p.joint_names().to_vec();
        p.set_joint_positions(&names, &[0.3, 0.6, 0.2, 0.5, 0.9, 0.4, 1.1, 0.7])
            .unwrap();
        let out = p.update();
        assert_eq!(
            out.status,
            crate::stream::OutputStatus::Ok,
            "{}",
            out.message
        );
        assert!(out.contact_forces.iter().flatten().all(|v| v.is_finite()));
        // The paradigmatic hand, given or not, keeps its defaults; given keys win.
        for text in ["hand: paradigmatic\n", "mu: 0.7\n"] {
            let c = NodeConfig::from_yaml(text, "x").unwrap();
            assert_eq!(c.synergies, b.synergies, "{text}");
            assert_eq!(c.contacts, b.contacts, "{text}");
        }
        let c = NodeConfig::from_yaml(
            "hand: three_fingered\nsynergies: null\nposture: [0, 0, 0, 0, 0, 0, 0, 0.1]\ncontacts:\n  - {finger: finger1, link: 2, alpha: 1.0}\n",
            "x",
        )
        .unwrap();
        assert_eq!(
            c.posture,
            Some(JointValues::Values(vec![
                0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.1
            ]))
        );
        assert_eq!(c.contacts.len(), 1);
        c.build_pipeline().unwrap();
        // `synergies: null` with the paradigmatic hand: full actuation.
        let c = NodeConfig::from_yaml("synergies: null\n", "x").unwrap();
        assert_eq!(c.synergies, None);
        assert_eq!(
            c.build_pipeline().unwrap().update().synergy_reference.len(),
            20
        );
        // The Santello synergies of the default stay the paradigmatic hand's: asked
        // for explicitly with another hand, they are refused naming the key.
        let e = NodeConfig::from_yaml("hand: three_fingered\nsynergies: {santello: 2}\n", "x")
            .unwrap()
            .build_pipeline()
            .unwrap_err()
            .to_string();
        assert!(e.contains("synergies.santello"), "{e}");
    }

    #[test]
    fn blocks_given_in_part_keep_their_other_defaults() {
        let b = NodeConfig::builtin();
        let c = NodeConfig::from_yaml(
            "forces: {fmax: 50}\nqos:\n  joint_states: {depth: 3}\n  outputs: {reliability: best_effort}\nstiffness: {joint: 2.0}\ntopics: {state: my/state}\nferrari_canny: {edges: 12}\n",
            "partial blocks",
        )
        .unwrap();
        assert_eq!(c.forces.fmax, 50.0);
        assert_eq!(
            ForcesConfig {
                fmax: b.forces.fmax,
                ..c.forces.clone()
            },
            b.forces
        );
        assert_eq!(c.qos.joint_states.depth, 3);
        assert_eq!(c.qos.joint_states.reliability, Reliability::BestEffort);
        assert_eq!(c.qos.outputs.reliability, Reliability::BestEffort);
        assert_eq!(c.qos.outputs.depth, b.qos.outputs.depth);
        assert_eq!(c.qos.contacts, b.qos.contacts);
        assert_eq!(c.stiffness.joint, StiffnessValue::Scalar(2.0));
        assert_eq!(c.stiffness.contact, b.stiffness.contact);
        assert_eq!(c.topics.state, "my/state");
        assert_eq!(c.topics.joint_states, b.topics.joint_states);
        assert_eq!((c.ferrari_canny.edges, c.ferrari_canny.rate_hz), (12, 10.0));
        assert_eq!(c.synergies, b.synergies);
        c.build_pipeline().unwrap();
    }

    #[test]
    fn unknown_keys_of_partial_files_are_refused_with_their_line() {
        for (text, key, line) in [
            ("hand: three_fingered\nmus: 0.5\n", "mus", 2),
            (
                "hand: three_fingered\nforces: {fmax: 50, fmx: 1}\n",
                "fmx",
                2,
            ),
            (
                "mu: 0.5\nqos:\n  outputs: {depth: 3, reliabilty: reliable}\n",
                "reliabilty",
                3,
            ),
            ("topics:\n  state: s\n  stat: t\n", "stat", 3),
            (
                "hand: three_fingered\nfriction: 0.5\n",
                "renamed to `mu`",
                2,
            ),
            ("forces:\n  max: 30\n", "renamed to `forces.fmax`", 2),
        ] {
            let e = NodeConfig::from_yaml(text, "x").unwrap_err().to_string();
            assert!(e.contains(key), "{text:?}: {e}");
            assert!(e.contains(&format!("line {line}")), "{text:?}: {e}");
        }
    }

    #[test]
    fn contact_limit_and_markers_rate_are_checked() {
        for (text, expect) in [
            (
                "max_contacts: 2\n",
                "contacts: 3 contacts, more than max_contacts = 2",
            ),
            (
                "max_contacts: 0\n",
                "max_contacts: 0 must be between 1 and 1000",
            ),
            (
                "max_contacts: 5000\n",
                "max_contacts: 5000 must be between 1 and 1000",
            ),
            (
                "markers_rate_hz: -1\n",
                "markers_rate_hz: -1.0 must be 0 or at least 1e-6 Hz",
            ),
            (
                "markers_rate_hz: 1.0e-30\n",
                "markers_rate_hz: 1e-30 must be 0 or at least",
            ),
        ] {
            let e = NodeConfig::from_yaml(text, "x")
                .unwrap()
                .build_pipeline()
                .map(|_| ())
                .unwrap_err()
                .to_string();
            assert!(e.starts_with(expect), "{text:?}: {e}");
        }
        let e = NodeConfig::from_yaml("max_contacts: -1\n", "x")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 1"), "{e}");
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
                "  max_rate_hz: 0",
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
