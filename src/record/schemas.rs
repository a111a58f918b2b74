//! `ros2msg` schema texts: a type's `.msg` definition followed by those of all the
//! types it depends on, as rosbag2 writes them into MCAP files (each dependency after
//! a line of 80 `=` and `MSG: pkg/Type`; see [`schema_text`]).
//!
//! The definitions are embedded at build time: the standard ones are the exact files
//! of the ROS 2 Kilted wheels (see `src/record/schemas/README.md`), graspkit's are
//! `msg/msg/*.msg`.

use std::collections::{BTreeMap, BTreeSet};

/// Every embedded definition: (`pkg/msg/Type`, text).
const DEFINITIONS: &[(&str, &str)] = &[
    (
        "builtin_interfaces/msg/Time",
        include_str!("schemas/builtin_interfaces/Time.msg"),
    ),
    (
        "builtin_interfaces/msg/Duration",
        include_str!("schemas/builtin_interfaces/Duration.msg"),
    ),
    (
        "std_msgs/msg/Header",
        include_str!("schemas/std_msgs/Header.msg"),
    ),
    (
        "std_msgs/msg/ColorRGBA",
        include_str!("schemas/std_msgs/ColorRGBA.msg"),
    ),
    (
        "std_msgs/msg/String",
        include_str!("schemas/std_msgs/String.msg"),
    ),
    (
        "std_msgs/msg/UInt32",
        include_str!("schemas/std_msgs/UInt32.msg"),
    ),
    (
        "geometry_msgs/msg/Point",
        include_str!("schemas/geometry_msgs/Point.msg"),
    ),
    (
        "geometry_msgs/msg/Pose",
        include_str!("schemas/geometry_msgs/Pose.msg"),
    ),
    (
        "geometry_msgs/msg/Quaternion",
        include_str!("schemas/geometry_msgs/Quaternion.msg"),
    ),
    (
        "geometry_msgs/msg/Transform",
        include_str!("schemas/geometry_msgs/Transform.msg"),
    ),
    (
        "geometry_msgs/msg/TransformStamped",
        include_str!("schemas/geometry_msgs/TransformStamped.msg"),
    ),
    (
        "tf2_msgs/msg/TFMessage",
        include_str!("schemas/tf2_msgs/TFMessage.msg"),
    ),
    (
        "geometry_msgs/msg/Vector3",
        include_str!("schemas/geometry_msgs/Vector3.msg"),
    ),
    (
        "geometry_msgs/msg/Wrench",
        include_str!("schemas/geometry_msgs/Wrench.msg"),
    ),
    (
        "geometry_msgs/msg/WrenchStamped",
        include_str!("schemas/geometry_msgs/WrenchStamped.msg"),
    ),
    (
        "sensor_msgs/msg/JointState",
        include_str!("schemas/sensor_msgs/JointState.msg"),
    ),
    (
        "sensor_msgs/msg/CompressedImage",
        include_str!("schemas/sensor_msgs/CompressedImage.msg"),
    ),
    (
        "visualization_msgs/msg/Marker",
        include_str!("schemas/visualization_msgs/Marker.msg"),
    ),
    (
        "visualization_msgs/msg/MarkerArray",
        include_str!("schemas/visualization_msgs/MarkerArray.msg"),
    ),
    (
        "visualization_msgs/msg/MeshFile",
        include_str!("schemas/visualization_msgs/MeshFile.msg"),
    ),
    (
        "visualization_msgs/msg/UVCoordinate",
        include_str!("schemas/visualization_msgs/UVCoordinate.msg"),
    ),
    (
        "diagnostic_msgs/msg/DiagnosticArray",
        include_str!("schemas/diagnostic_msgs/DiagnosticArray.msg"),
    ),
    (
        "diagnostic_msgs/msg/DiagnosticStatus",
        include_str!("schemas/diagnostic_msgs/DiagnosticStatus.msg"),
    ),
    (
        "diagnostic_msgs/msg/KeyValue",
        include_str!("schemas/diagnostic_msgs/KeyValue.msg"),
    ),
    (
        "ros_gz_interfaces/msg/Contacts",
        include_str!("schemas/ros_gz_interfaces/Contacts.msg"),
    ),
    (
        "ros_gz_interfaces/msg/Contact",
        include_str!("schemas/ros_gz_interfaces/Contact.msg"),
    ),
    (
        "ros_gz_interfaces/msg/Entity",
        include_str!("schemas/ros_gz_interfaces/Entity.msg"),
    ),
    (
        "ros_gz_interfaces/msg/JointWrench",
        include_str!("schemas/ros_gz_interfaces/JointWrench.msg"),
    ),
    (
        "rcl_interfaces/msg/ParameterEvent",
        include_str!("schemas/rcl_interfaces/ParameterEvent.msg"),
    ),
    (
        "rcl_interfaces/msg/Parameter",
        include_str!("schemas/rcl_interfaces/Parameter.msg"),
    ),
    (
        "rcl_interfaces/msg/ParameterValue",
        include_str!("schemas/rcl_interfaces/ParameterValue.msg"),
    ),
    (
        "graspkit_msgs/msg/HandContact",
        include_str!("../../msg/msg/HandContact.msg"),
    ),
    (
        "graspkit_msgs/msg/HandContactArray",
        include_str!("../../msg/msg/HandContactArray.msg"),
    ),
    (
        "graspkit_msgs/msg/GraspState",
        include_str!("../../msg/msg/GraspState.msg"),
    ),
];

const PRIMITIVES: &[&str] = &[
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
    "uint32", "int64", "uint64", "string", "wstring",
];

/// Normalises `pkg/Type` or `pkg/msg/Type` to `pkg/msg/Type`.
pub fn full_type_name(name: &str) -> String {
    let mut parts = name.split('/');
    match (parts.next(), parts.next(), parts.next()) {
        (Some(p), Some(t), None) => format!("{p}/msg/{t}"),
        _ => name.to_string(),
    }
}

/// The embedded `.msg` text of `pkg/msg/Type` (or `pkg/Type`).
pub fn definition(type_name: &str) -> Option<&'static str> {
    let full = full_type_name(type_name);
    DEFINITIONS
        .iter()
        .find(|(n, _)| *n == full)
        .map(|(_, t)| *t)
}

/// The message types a definition's fields name, as rosbag2 finds them
/// (`rosbag2_cpp`'s `LocalMessageDefinitionSource`): the leading word of each line,
/// array suffix allowed, followed by white space, that is not a primitive type; a name
/// with a package (`std_msgs/Header`) is kept as written, a bare one (`HandContact`)
/// gets the definition's package (`graspkit_msgs/HandContact`). Sorted and unique.
fn dependencies(package: &str, text: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for line in text.lines() {
        let line = line.trim_start();
        let end = line
            .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_' || c == '/'))
            .unwrap_or(line.len());
        let (ty, mut rest) = line.split_at(end);
        if ty.is_empty() || PRIMITIVES.contains(&ty) {
            continue;
        }
        if rest.starts_with('[') {
            match rest.find(']') {
                Some(close) => rest = &rest[close + 1..],
                None => continue,
            }
        }
        if !rest.starts_with(|c: char| c.is_whitespace()) {
            continue;
        }
        out.insert(if ty.contains('/') {
            ty.to_string()
        } else {
            format!("{package}/{ty}")
        });
    }
    out
}

/// The full `ros2msg` schema text of `type_name` (`pkg/msg/Type` or `pkg/Type`), byte
/// for byte as rosbag2 writes it: the type's definition, then depth-first each type
/// its fields name (in sorted order, each once), as a newline, a line of 80 `=`, a
/// line `MSG: pkg/Type` (the name as the field writes it, package added to a bare
/// name) and that type's definition with its own dependencies after it. This is the
/// text that Foxglove's parser (`@foxglove/rosmsg`), `mcap-ros2-support` and
/// `rosbags` read. `None` when a definition is not embedded.
pub fn schema_text(type_name: &str) -> Option<String> {
    fn append(name: &str, seen: &mut BTreeSet<String>, out: &mut String) -> Option<()> {
        let full = full_type_name(name);
        let body = definition(&full)?;
        out.push_str(body);
        let package = full.split('/').next().unwrap_or("");
        for dep in dependencies(package, body) {
            if seen.insert(dep.clone()) {
                out.push('\n');
                out.push_str(&"=".repeat(80));
                out.push_str("\nMSG: ");
                out.push_str(&dep);
                out.push('\n');
                append(&dep, seen, out)?;
            }
        }
        Some(())
    }
    let mut text = String::new();
    append(type_name, &mut BTreeSet::new(), &mut text)?;
    Some(text)
}

/// One field of a definition as REP 2011 describes it for hashing.
struct HashedField {
    name: String,
    type_id: u32,
    capacity: u64,
    string_capacity: u64,
    nested: String,
}

/// The fields (constants left out) of a definition of package `package`, as
/// `type_description_interfaces/msg/Field`: `type_id` the `FieldType` constant (plus
/// 48 for an array, 96 for a bounded sequence, 144 for an unbounded one), `nested`
/// the `pkg/msg/Type` of a message field. `None` for a line it cannot read.
fn hashed_fields(package: &str, text: &str) -> Option<Vec<HashedField>> {
    let mut out = Vec::new();
    for line in text.lines() {
        let line = line.split('#').next().unwrap_or("").trim();
        let mut words = line.split_whitespace();
        let (Some(ty), Some(rest)) = (words.next(), words.next()) else {
            continue;
        };
        if line[ty.len()..].contains('=') {
            continue; // a constant
        }
        let (base, array) = match ty.find('[') {
            Some(i) => (&ty[..i], &ty[i..]),
            None => (ty, ""),
        };
        let (offset, capacity) = match array {
            "" => (0, 0),
            "[]" => (144, 0),
            a if a.starts_with("[<=") => (96, a[3..a.len() - 1].parse().ok()?),
            a => (48, a[1..a.len() - 1].parse().ok()?),
        };
        let (base, string_capacity) = match base.split_once("<=") {
            Some((b, n)) => (b, n.parse().ok()?),
            None => (base, 0),
        };
        let (id, nested) = match (base, string_capacity) {
            ("string", 0) => (17, String::new()),
            ("wstring", 0) => (18, String::new()),
            ("string", _) => (21, String::new()),
            ("wstring", _) => (22, String::new()),
            ("int8", _) => (2, String::new()),
            // `char` is rosidl's alias of uint8 in .msg files.
            ("uint8" | "char", _) => (3, String::new()),
            ("int16", _) => (4, String::new()),
            ("uint16", _) => (5, String::new()),
            ("int32", _) => (6, String::new()),
            ("uint32", _) => (7, String::new()),
            ("int64", _) => (8, String::new()),
            ("uint64", _) => (9, String::new()),
            ("float32", _) => (10, String::new()),
            ("float64", _) => (11, String::new()),
            ("bool", _) => (15, String::new()),
            ("byte", _) => (16, String::new()),
            (t, 0) if t.contains('/') => (1, full_type_name(t)),
            (t, 0) => (1, format!("{package}/msg/{t}")),
            _ => return None,
        };
        out.push(HashedField {
            name: rest.to_string(),
            type_id: id + offset,
            capacity,
            string_capacity,
            nested,
        });
    }
    if out.is_empty() {
        // rosidl gives an empty message this one member.
        out.push(HashedField {
            name: "structure_needs_at_least_one_member".into(),
            type_id: 3,
            capacity: 0,
            string_capacity: 0,
            nested: String::new(),
        });
    }
    Some(out)
}

/// The REP 2011 type description hash of `type_name` (`RIHS01_` and 64 hex digits):
/// SHA-256 of the JSON of its type description (its fields, and those of every type
/// it uses sorted by name), in the form `rosidl_generator_type_description` hashes
/// (Python `json.dumps` separators, no default values, no comments). rosbag2 writes
/// it as `type_description_hash` (metadata.yaml) and `topic_type_hash` (MCAP
/// channel metadata). `None` when a definition is not embedded.
pub fn type_hash(type_name: &str) -> Option<String> {
    use sha2::Digest as _;
    use std::fmt::Write as _;
    fn description(name: &str, fields: &[HashedField]) -> String {
        let mut s = format!("{{\"type_name\": \"{name}\", \"fields\": [");
        for (k, f) in fields.iter().enumerate() {
            if k > 0 {
                s.push_str(", ");
            }
            let _ = write!(
                s,
                "{{\"name\": \"{}\", \"type\": {{\"type_id\": {}, \"capacity\": {}, \
                 \"string_capacity\": {}, \"nested_type_name\": \"{}\"}}}}",
                f.name, f.type_id, f.capacity, f.string_capacity, f.nested
            );
        }
        s.push_str("]}");
        s
    }
    let root = full_type_name(type_name);
    let package = |t: &str| t.split('/').next().unwrap_or("").to_string();
    let root_fields = hashed_fields(&package(&root), definition(&root)?)?;
    let mut referenced: BTreeMap<String, Vec<HashedField>> = BTreeMap::new();
    let mut stack: Vec<String> = root_fields.iter().map(|f| f.nested.clone()).collect();
    while let Some(t) = stack.pop() {
        if t.is_empty() || t == root || referenced.contains_key(&t) {
            continue;
        }
        let fields = hashed_fields(&package(&t), definition(&t)?)?;
        stack.extend(fields.iter().map(|f| f.nested.clone()));
        referenced.insert(t, fields);
    }
    let mut json = format!(
        "{{\"type_description\": {}, \"referenced_type_descriptions\": [",
        description(&root, &root_fields)
    );
    for (k, (name, fields)) in referenced.iter().enumerate() {
        if k > 0 {
            json.push_str(", ");
        }
        json.push_str(&description(name, fields));
    }
    json.push_str("]}");
    let digest = sha2::Sha256::digest(json.as_bytes());
    let mut out = String::from("RIHS01_");
    for b in digest {
        let _ = write!(out, "{b:02x}");
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_embedded_type_resolves() {
        for (name, _) in DEFINITIONS {
            assert!(schema_text(name).is_some(), "{name}");
        }
    }

    /// The `MSG:` types of a schema text, in order.
    fn dependencies(s: &str) -> Vec<&str> {
        let sep = format!("\n{}\nMSG: ", "=".repeat(80));
        s.split(&sep)
            .skip(1)
            .map(|b| b.lines().next().unwrap())
            .collect()
    }

    #[test]
    fn wrench_stamped_schema_is_rosbag2s_text() {
        let sep = |name: &str| format!("\n{}\nMSG: {name}\n", "=".repeat(80));
        let expected = [
            definition("geometry_msgs/msg/WrenchStamped")
                .unwrap()
                .to_string(),
            sep("geometry_msgs/Wrench"),
            definition("geometry_msgs/msg/Wrench").unwrap().into(),
            sep("geometry_msgs/Vector3"),
            definition("geometry_msgs/msg/Vector3").unwrap().into(),
            sep("std_msgs/Header"),
            definition("std_msgs/msg/Header").unwrap().into(),
            sep("builtin_interfaces/Time"),
            definition("builtin_interfaces/msg/Time").unwrap().into(),
        ]
        .concat();
        assert_eq!(
            schema_text("geometry_msgs/msg/WrenchStamped").unwrap(),
            expected
        );
    }

    #[test]
    fn joint_state_schema_has_header_and_time_once() {
        let s = schema_text("sensor_msgs/JointState").unwrap();
        assert!(s.starts_with(definition("sensor_msgs/msg/JointState").unwrap()));
        let deps = dependencies(&s);
        assert_eq!(deps, ["std_msgs/Header", "builtin_interfaces/Time"]);
    }

    #[test]
    fn bare_names_get_their_package_and_sorted_order() {
        let s = schema_text("graspkit_msgs/msg/GraspState").unwrap();
        let deps = dependencies(&s);
        assert_eq!(
            deps,
            [
                "geometry_msgs/Point",
                "geometry_msgs/Vector3",
                "graspkit_msgs/HandContact",
                "std_msgs/Header",
                "builtin_interfaces/Time"
            ]
        );
    }

    #[test]
    fn marker_array_schema_has_every_dependency() {
        let s = schema_text("visualization_msgs/msg/MarkerArray").unwrap();
        for dep in [
            "visualization_msgs/Marker",
            "std_msgs/Header",
            "builtin_interfaces/Time",
            "builtin_interfaces/Duration",
            "geometry_msgs/Pose",
            "geometry_msgs/Point",
            "geometry_msgs/Quaternion",
            "geometry_msgs/Vector3",
            "std_msgs/ColorRGBA",
            "sensor_msgs/CompressedImage",
            "visualization_msgs/UVCoordinate",
            "visualization_msgs/MeshFile",
        ] {
            assert_eq!(
                s.matches(&format!("\nMSG: {dep}\n")).count(),
                1,
                "{dep} once in the MarkerArray schema"
            );
        }
    }

    #[test]
    fn parameter_event_schema_has_its_dependencies() {
        let s = schema_text("rcl_interfaces/msg/ParameterEvent").unwrap();
        let deps = dependencies(&s);
        assert_eq!(
            deps,
            [
                "builtin_interfaces/Time",
                "rcl_interfaces/Parameter",
                "rcl_interfaces/ParameterValue"
            ]
        );
    }

    /// The hashes in the `type_hashes` of the Kilted wheels' `share/<pkg>/msg/*.json`
    /// (rosidl's own type description files).
    #[test]
    fn type_hashes_are_rosidls() {
        for (ty, hash) in [
            (
                "sensor_msgs/msg/JointState",
                "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e",
            ),
            (
                "builtin_interfaces/msg/Time",
                "RIHS01_b106235e25a4c5ed35098aa0a61a3ee9c9b18d197f398b0e4206cea9acf9c197",
            ),
        ] {
            assert_eq!(type_hash(ty).as_deref(), Some(hash), "{ty}");
        }
        for (name, _) in DEFINITIONS {
            let h = type_hash(name).unwrap_or_else(|| panic!("{name}: no hash"));
            assert_eq!(h.len(), 7 + 64, "{name}");
        }
    }

    #[test]
    fn unknown_type_is_none() {
        assert!(type_hash("nav_msgs/msg/Odometry").is_none());
        assert!(schema_text("nav_msgs/msg/Odometry").is_none());
    }
}
