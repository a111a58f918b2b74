//! `ros2msg` schema texts: a type's `.msg` definition followed by those of all the
//! types it depends on, as rosbag2 writes them into MCAP files (each dependency after
//! a line of 80 `=` and `MSG: pkg/msg/Type`).
//!
//! The definitions are embedded at build time: the standard ones are the exact files
//! of the ROS 2 Kilted wheels (see `src/record/schemas/README.md`), graspkit's are
//! `msg/msg/*.msg`.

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

/// The complex field types of a definition, as `pkg/msg/Type`, in field order.
fn dependencies(package: &str, text: &str) -> Vec<String> {
    let mut out = Vec::new();
    for line in text.lines() {
        let line = line.split('#').next().unwrap_or("").trim();
        let Some(ty) = line.split_whitespace().next() else {
            continue;
        };
        // Strip array suffixes (`[]`, `[N]`, `[<=N]`) and string bounds (`string<=N`).
        let ty = ty.split('[').next().unwrap_or(ty);
        let ty = ty.split("<=").next().unwrap_or(ty);
        if PRIMITIVES.contains(&ty) {
            continue;
        }
        out.push(if ty.contains('/') {
            full_type_name(ty)
        } else {
            format!("{package}/msg/{ty}")
        });
    }
    out
}

/// The full `ros2msg` schema text of `type_name` (`pkg/msg/Type` or `pkg/Type`): its
/// definition, then each dependency (depth-first, each once) after a separator line
/// of 80 `=` and `MSG: pkg/msg/Type`. `None` when a definition is not embedded.
pub fn schema_text(type_name: &str) -> Option<String> {
    let root = full_type_name(type_name);
    let mut text = definition(&root)?.to_string();
    let mut seen = vec![root.clone()];
    let mut stack: Vec<String> = Vec::new();
    let package = |t: &str| t.split('/').next().unwrap_or("").to_string();
    let mut deps = dependencies(&package(&root), definition(&root)?);
    deps.reverse();
    stack.extend(deps);
    while let Some(dep) = stack.pop() {
        if seen.contains(&dep) {
            continue;
        }
        let body = definition(&dep)?;
        if !text.ends_with('\n') {
            text.push('\n');
        }
        text.push_str(&"=".repeat(80));
        text.push('\n');
        text.push_str("MSG: ");
        text.push_str(&dep);
        text.push('\n');
        text.push_str(body);
        let mut more = dependencies(&package(&dep), body);
        more.reverse();
        stack.extend(more);
        seen.push(dep);
    }
    Some(text)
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
        let sep = format!("{}\nMSG: ", "=".repeat(80));
        s.split(&sep)
            .skip(1)
            .map(|b| b.lines().next().unwrap())
            .collect()
    }

    #[test]
    fn joint_state_schema_has_header_and_time_once() {
        let s = schema_text("sensor_msgs/JointState").unwrap();
        assert!(s.starts_with(definition("sensor_msgs/msg/JointState").unwrap()));
        let deps = dependencies(&s);
        assert_eq!(deps, ["std_msgs/msg/Header", "builtin_interfaces/msg/Time"]);
    }

    #[test]
    fn marker_array_schema_has_every_dependency() {
        let s = schema_text("visualization_msgs/msg/MarkerArray").unwrap();
        for dep in [
            "visualization_msgs/msg/Marker",
            "std_msgs/msg/Header",
            "builtin_interfaces/msg/Time",
            "builtin_interfaces/msg/Duration",
            "geometry_msgs/msg/Pose",
            "geometry_msgs/msg/Point",
            "geometry_msgs/msg/Quaternion",
            "geometry_msgs/msg/Vector3",
            "std_msgs/msg/ColorRGBA",
            "sensor_msgs/msg/CompressedImage",
            "visualization_msgs/msg/UVCoordinate",
            "visualization_msgs/msg/MeshFile",
        ] {
            assert_eq!(
                s.matches(&format!("MSG: {dep}\n")).count(),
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
                "builtin_interfaces/msg/Time",
                "rcl_interfaces/msg/Parameter",
                "rcl_interfaces/msg/ParameterValue"
            ]
        );
    }

    #[test]
    fn unknown_type_is_none() {
        assert!(schema_text("nav_msgs/msg/Odometry").is_none());
    }
}
