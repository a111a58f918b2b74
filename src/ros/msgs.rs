//! ROS 2 messages of the node: plain serde structs in the field order of their
//! `.msg` definitions (CDR is positional), as ros2-client expects.
//!
//! Standard messages: `std_msgs`, `geometry_msgs`, `sensor_msgs`, `diagnostic_msgs`,
//! `visualization_msgs` of ROS 2 Kilted. graspkit's own: `msg/msg/*.msg`.

#[cfg(feature = "ros")]
use ros2_client::{Message, MessageTypeName};
use serde::de::{self, SeqAccess, Visitor};
use serde::ser::SerializeTuple;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// `builtin_interfaces/msg/Time`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Time {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds, `[0, 1e9)`.
    pub nanosec: u32,
}

impl Time {
    /// The system clock now.
    pub fn now() -> Self {
        let d = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap_or_default();
        Time {
            sec: i32::try_from(d.as_secs()).unwrap_or(i32::MAX),
            nanosec: d.subsec_nanos(),
        }
    }

    /// Whether this is the zero time (an unset stamp).
    pub fn is_zero(&self) -> bool {
        self.sec == 0 && self.nanosec == 0
    }
}

/// `std_msgs/msg/Header`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Header {
    /// Time stamp.
    pub stamp: Time,
    /// Frame.
    pub frame_id: String,
}

/// `geometry_msgs/msg/Point`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Point {
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
    /// z, m.
    pub z: f64,
}

/// `geometry_msgs/msg/Vector3`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Vector3 {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

impl From<[f64; 3]> for Point {
    fn from(v: [f64; 3]) -> Self {
        Point {
            x: v[0],
            y: v[1],
            z: v[2],
        }
    }
}

impl From<[f64; 3]> for Vector3 {
    fn from(v: [f64; 3]) -> Self {
        Vector3 {
            x: v[0],
            y: v[1],
            z: v[2],
        }
    }
}

/// `geometry_msgs/msg/Wrench`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Wrench {
    /// Force, N.
    pub force: Vector3,
    /// Torque, N·m.
    pub torque: Vector3,
}

/// `geometry_msgs/msg/WrenchStamped`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct WrenchStamped {
    /// Header.
    pub header: Header,
    /// Wrench.
    pub wrench: Wrench,
}

/// `sensor_msgs/msg/JointState`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct JointState {
    /// Header.
    pub header: Header,
    /// Joint names.
    pub name: Vec<String>,
    /// Positions, rad.
    pub position: Vec<f64>,
    /// Velocities (unused).
    pub velocity: Vec<f64>,
    /// Efforts (unused).
    pub effort: Vec<f64>,
}

/// `diagnostic_msgs/msg/KeyValue`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct KeyValue {
    /// Key.
    pub key: String,
    /// Value.
    pub value: String,
}

/// `diagnostic_msgs/msg/DiagnosticStatus`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct DiagnosticStatus {
    /// OK = 0, WARN = 1, ERROR = 2, STALE = 3.
    pub level: u8,
    /// Name.
    pub name: String,
    /// Summary.
    pub message: String,
    /// Hardware id.
    pub hardware_id: String,
    /// Values.
    pub values: Vec<KeyValue>,
}

impl DiagnosticStatus {
    /// Level OK.
    pub const OK: u8 = 0;
    /// Level WARN.
    pub const WARN: u8 = 1;
    /// Level ERROR.
    pub const ERROR: u8 = 2;
    /// Level STALE.
    pub const STALE: u8 = 3;
}

/// `diagnostic_msgs/msg/DiagnosticArray`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct DiagnosticArray {
    /// Header.
    pub header: Header,
    /// Statuses.
    pub status: Vec<DiagnosticStatus>,
}

/// `graspkit_msgs/msg/HandContact` (`msg/msg/HandContact.msg`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct HandContact {
    /// Finger name.
    pub finger: String,
    /// Link, 0-based.
    pub link: u32,
    /// Position along the link, `[0, 1]`.
    pub alpha: f64,
    /// `HARD_FINGER`, `SOFT_FINGER`, `COMPLETE`.
    #[serde(rename = "type")]
    pub kind: u8,
    /// Friction coefficient; `<= 0`: the node's default.
    pub friction: f64,
}

impl HandContact {
    /// Hard finger.
    pub const HARD_FINGER: u8 = 0;
    /// Soft finger.
    pub const SOFT_FINGER: u8 = 1;
    /// Complete constraint.
    pub const COMPLETE: u8 = 2;
}

/// `graspkit_msgs/msg/HandContactArray`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct HandContactArray {
    /// Header.
    pub header: Header,
    /// Contacts.
    pub contacts: Vec<HandContact>,
    /// Whether `object_center` is given.
    pub has_object_center: bool,
    /// Object centre, m.
    pub object_center: Point,
}

/// A `float64[36]` field: a fixed-size CDR array (no length prefix). serde derives
/// arrays only up to 32 elements.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct F64x36(pub [f64; 36]);

impl Default for F64x36 {
    fn default() -> Self {
        F64x36([0.0; 36])
    }
}

impl Serialize for F64x36 {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut t = s.serialize_tuple(36)?;
        for v in &self.0 {
            t.serialize_element(v)?;
        }
        t.end()
    }
}

impl<'de> Deserialize<'de> for F64x36 {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = F64x36;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("36 float64")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<F64x36, A::Error> {
                let mut out = [0.0; 36];
                for (i, v) in out.iter_mut().enumerate() {
                    *v = seq
                        .next_element()?
                        .ok_or_else(|| de::Error::invalid_length(i, &self))?;
                }
                Ok(F64x36(out))
            }
        }
        d.deserialize_tuple(36, V)
    }
}

/// `graspkit_msgs/msg/GraspState` (`msg/msg/GraspState.msg`; the field comments
/// there give units and meaning).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct GraspState {
    pub header: Header,
    pub status: u8,
    pub status_message: String,
    pub contacts: Vec<HandContact>,
    pub joint_names: Vec<String>,
    pub joint_positions: Vec<f64>,
    pub contact_points: Vec<Point>,
    pub contact_normals: Vec<Vector3>,
    pub object_center: Point,
    pub grasp_matrix_cols: u32,
    pub grasp_matrix: Vec<f64>,
    pub stiffness: F64x36,
    pub internal_forces_dim: u32,
    pub rigid_body_motions_dim: u32,
    pub min_singular_value_g: f64,
    pub isotropy_index: f64,
    pub manipulability_ellipsoid_volume: f64,
    pub dist_singular_configuration: f64,
    pub uniformity_of_transformation: f64,
    pub ferrari_canny: f64,
    pub ferrari_canny_age_s: f64,
    pub forces_status: u8,
    pub contact_forces: Vec<Vector3>,
    pub contact_moments: Vec<Vector3>,
    pub friction_margin: f64,
    pub forces_age_s: f64,
    pub force_solve_time_us: f64,
    pub synergy_reference: Vec<f64>,
    pub compute_time_us: f64,
}

/// The constants of `GraspState.msg`: `status` and `forces_status` codes.
impl GraspState {
    /// Every analysis computed.
    pub const OK: u8 = 0;
    /// The contact set is empty.
    pub const NO_CONTACTS: u8 = 1;
    /// G·Kc·Gᵀ (or the hand compliance) is singular.
    pub const SINGULAR: u8 = 2;
    /// No contact forces satisfy equilibrium, friction and force bounds.
    pub const FORCE_INFEASIBLE: u8 = 3;
    /// The last input was rejected.
    pub const INVALID_INPUT: u8 = 4;
    /// Forces not computed.
    pub const FORCES_NOT_COMPUTED: u8 = 0;
    /// `contact_forces` is the optimal solution.
    pub const FORCES_OPTIMAL: u8 = 1;
    /// The force problem is infeasible.
    pub const FORCES_INFEASIBLE: u8 = 2;
    /// The solver gave no answer.
    pub const FORCES_NUMERICAL_FAILURE: u8 = 3;
}

/// `std_msgs/msg/ColorRGBA`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct ColorRGBA {
    pub r: f32,
    pub g: f32,
    pub b: f32,
    pub a: f32,
}

/// `geometry_msgs/msg/Quaternion`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

/// `geometry_msgs/msg/Pose`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct Pose {
    pub position: Point,
    pub orientation: Quaternion,
}

/// `geometry_msgs/msg/Transform`: the pose of a child frame in its parent.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct Transform {
    pub translation: Vector3,
    pub rotation: Quaternion,
}

/// `geometry_msgs/msg/TransformStamped`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TransformStamped {
    /// Stamp, and the parent frame.
    pub header: Header,
    /// The child frame.
    pub child_frame_id: String,
    /// The child's pose in the parent.
    pub transform: Transform,
}

/// `tf2_msgs/msg/TFMessage` (`/tf`, `/tf_static`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TfMessage {
    /// The transforms.
    pub transforms: Vec<TransformStamped>,
}

impl TfMessage {
    /// The stamp of its first transform (zero without one): its publish time in a
    /// recording.
    pub fn stamp(&self) -> Time {
        self.transforms
            .first()
            .map(|t| t.header.stamp)
            .unwrap_or_default()
    }
}

/// `builtin_interfaces/msg/Duration`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct Duration {
    pub sec: i32,
    pub nanosec: u32,
}

/// `visualization_msgs/msg/UVCoordinate`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct UVCoordinate {
    pub u: f32,
    pub v: f32,
}

/// `visualization_msgs/msg/MeshFile`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct MeshFile {
    pub filename: String,
    pub data: Vec<u8>,
}

/// `visualization_msgs/msg/Marker` (Kilted layout).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct Marker {
    pub header: Header,
    pub ns: String,
    pub id: i32,
    #[serde(rename = "type")]
    pub kind: i32,
    pub action: i32,
    pub pose: Pose,
    pub scale: Vector3,
    pub color: ColorRGBA,
    pub lifetime: Duration,
    pub frame_locked: bool,
    pub points: Vec<Point>,
    pub colors: Vec<ColorRGBA>,
    pub texture_resource: String,
    pub texture: CompressedImage,
    pub uv_coordinates: Vec<UVCoordinate>,
    pub text: String,
    pub mesh_resource: String,
    pub mesh_file: MeshFile,
    pub mesh_use_embedded_materials: bool,
}

/// `sensor_msgs/msg/CompressedImage` (inside [`Marker`]).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct CompressedImage {
    pub header: Header,
    pub format: String,
    pub data: Vec<u8>,
}

impl Marker {
    /// `ARROW`.
    pub const ARROW: i32 = 0;
    /// `SPHERE_LIST`.
    pub const SPHERE_LIST: i32 = 7;
    /// `LINE_LIST`.
    pub const LINE_LIST: i32 = 5;
    /// `SPHERE`.
    pub const SPHERE: i32 = 2;
    /// `ADD`.
    pub const ADD: i32 = 0;
    /// `DELETE`.
    pub const DELETE: i32 = 2;
    /// `DELETEALL`.
    pub const DELETEALL: i32 = 3;
}

/// `visualization_msgs/msg/MarkerArray`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct MarkerArray {
    pub markers: Vec<Marker>,
}

/// `std_msgs/msg/String`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct StdString {
    pub data: String,
}

/// `std_msgs/msg/UInt32`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct StdUInt32 {
    pub data: u32,
}

/// `ros_gz_interfaces/msg/Entity`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct GzEntity {
    pub id: u64,
    pub name: String,
    #[serde(rename = "type")]
    pub kind: u8,
}

/// `ros_gz_interfaces/msg/JointWrench`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct GzJointWrench {
    pub header: Header,
    pub body_1_name: StdString,
    pub body_1_id: StdUInt32,
    pub body_2_name: StdString,
    pub body_2_id: StdUInt32,
    pub body_1_wrench: Wrench,
    pub body_2_wrench: Wrench,
}

/// `ros_gz_interfaces/msg/Contact`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct GzContact {
    pub collision1: GzEntity,
    pub collision2: GzEntity,
    pub positions: Vec<Vector3>,
    pub normals: Vec<Vector3>,
    pub depths: Vec<f64>,
    pub wrenches: Vec<GzJointWrench>,
}

/// `ros_gz_interfaces/msg/Contacts`, as ros_gz_bridge publishes Gazebo's contact
/// sensor output.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct GzContacts {
    pub header: Header,
    pub contacts: Vec<GzContact>,
}

macro_rules! ros_message {
    ($($t:ident => $pkg:literal / $name:literal),* $(,)?) => {
        $(
            #[cfg(feature = "ros")]
            impl Message for $t {}
            impl $t {
                /// The type as `pkg/msg/Type` (MCAP schema name).
                pub const TYPE: &'static str = concat!($pkg, "/msg/", $name);
                /// The ROS 2 type name.
                #[cfg(feature = "ros")]
                pub fn type_name() -> MessageTypeName {
                    MessageTypeName::new($pkg, $name)
                }
            }
        )*
    };
}

ros_message! {
    JointState => "sensor_msgs" / "JointState",
    WrenchStamped => "geometry_msgs" / "WrenchStamped",
    DiagnosticArray => "diagnostic_msgs" / "DiagnosticArray",
    HandContactArray => "graspkit_msgs" / "HandContactArray",
    GraspState => "graspkit_msgs" / "GraspState",
    MarkerArray => "visualization_msgs" / "MarkerArray",
    GzContacts => "ros_gz_interfaces" / "Contacts",
    TfMessage => "tf2_msgs" / "TFMessage",
}

/// Nanoseconds since the epoch of a ROS time (negative times clamp to 0).
pub fn time_ns(t: &Time) -> u64 {
    (t.sec.max(0) as u64) * 1_000_000_000 + u64::from(t.nanosec)
}

/// The publish time of a recorded message: its header stamp, or the log time `log_ns`
/// where the stamp is zero (a message without its own time).
pub fn publish_ns(stamp: &Time, log_ns: u64) -> u64 {
    if stamp.is_zero() {
        log_ns
    } else {
        time_ns(stamp)
    }
}

/// The ROS time of nanoseconds since the epoch.
pub fn ns_time(ns: u64) -> Time {
    Time {
        sec: i32::try_from(ns / 1_000_000_000).unwrap_or(i32::MAX),
        nanosec: (ns % 1_000_000_000) as u32,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn f64x36_roundtrips_through_json() {
        let mut a = F64x36::default();
        a.0[35] = 2.5;
        let s = serde_json::to_string(&a).unwrap();
        let b: F64x36 = serde_json::from_str(&s).unwrap();
        assert_eq!(a, b);
    }

    #[test]
    fn cdr_round_trip_of_grasp_state() {
        let mut m = GraspState {
            status_message: "ok".into(),
            grasp_matrix: vec![1.0, 2.0, 3.0],
            contacts: vec![HandContact {
                finger: "thumb".into(),
                link: 3,
                alpha: 1.0,
                kind: 1,
                friction: 0.5,
            }],
            ..GraspState::default()
        };
        m.stiffness.0[35] = 7.0;
        m.header.stamp = Time { sec: 5, nanosec: 6 };
        let mut buf = Vec::new();
        crate::record::encode_cdr(&m, &mut buf).unwrap();
        assert_eq!(&buf[..4], &crate::record::CDR_LE_HEADER);
        let back: GraspState = crate::record::decode_cdr(&buf).unwrap();
        assert_eq!(back, m);
    }

    #[test]
    fn truncated_cdr_is_an_error() {
        let m = JointState {
            name: vec!["a".into(), "b".into()],
            position: vec![1.0, 2.0],
            ..JointState::default()
        };
        let mut buf = Vec::new();
        crate::record::encode_cdr(&m, &mut buf).unwrap();
        for n in 0..buf.len() {
            assert!(
                crate::record::decode_cdr::<JointState>(&buf[..n]).is_err(),
                "{n} bytes"
            );
        }
    }

    #[test]
    fn time_conversions_round_trip() {
        let t = Time {
            sec: 1_700_000_000,
            nanosec: 123_456_789,
        };
        assert_eq!(ns_time(time_ns(&t)), t);
    }
}
