//! What rosbag2 keeps beside the messages: the QoS profile offered on each topic
//! (`offered_qos_profiles`, in MCAP channel metadata and in a bag's `metadata.yaml`),
//! and a bag directory's `metadata.yaml`.

use std::fmt::Write as _;

/// rosbag2's metadata version of the bags graspkit writes: 8, the last whose QoS
/// profiles hold their policies as integers, the form Humble's rosbag2 reads (it
/// decodes `history`, `reliability`, `durability` and `liveliness` only as
/// integers) and that later ones read for bags of version 8 and earlier. Version 8
/// also carries each topic's `type_description_hash`.
pub const METADATA_VERSION: u32 = 8;

/// The `ros_distro` of the bags graspkit writes: its message definitions and type
/// hashes are those of ROS 2 Kilted.
pub const ROS_DISTRO: &str = "kilted";

/// The QoS a topic is offered with, as rosbag2 records it (one profile per
/// publisher; graspkit records one per topic). Deadline, lifespan and liveliness lease
/// are infinite and liveliness automatic: graspkit's publishers set none of them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OfferedQos {
    /// Reliable (else best effort).
    pub reliable: bool,
    /// Transient local (else volatile).
    pub transient_local: bool,
    /// Keep-last depth.
    pub depth: u32,
}

/// rmw's infinite duration (`RMW_DURATION_INFINITE`) as rosbag2 writes it.
const INFINITE: (u64, u64) = (9_223_372_036, 854_775_807);

impl OfferedQos {
    /// Reliable, volatile, keep last `depth`.
    pub fn reliable(depth: u32) -> Self {
        OfferedQos {
            reliable: true,
            transient_local: false,
            depth,
        }
    }

    /// The rmw enum values of (history, reliability, durability, liveliness):
    /// `RMW_QOS_POLICY_HISTORY_KEEP_LAST` = 1, `RELIABILITY_RELIABLE` = 1 /
    /// `BEST_EFFORT` = 2, `DURABILITY_TRANSIENT_LOCAL` = 1 / `VOLATILE` = 2,
    /// `LIVELINESS_AUTOMATIC` = 1.
    fn policies(&self) -> (u8, u8, u8, u8) {
        (
            1,
            if self.reliable { 1 } else { 2 },
            if self.transient_local { 1 } else { 2 },
            1,
        )
    }

    /// `offered_qos_profiles` of a topic offered with `profiles` (one per publisher):
    /// the YAML text rosbag2 writes into MCAP channel metadata and, for metadata
    /// version 8, into `metadata.yaml` (a block sequence of maps, policies as
    /// integers); empty for no profile.
    pub fn yaml(profiles: &[OfferedQos]) -> String {
        let mut s = String::new();
        for p in profiles {
            let (history, reliability, durability, liveliness) = p.policies();
            let duration = |s: &mut String, key: &str| {
                let _ = write!(
                    s,
                    "\n  {key}:\n    sec: {}\n    nsec: {}",
                    INFINITE.0, INFINITE.1
                );
            };
            if !s.is_empty() {
                s.push('\n');
            }
            let _ = write!(
                s,
                "- history: {history}\n  depth: {}\n  reliability: {reliability}\n  durability: {durability}",
                p.depth
            );
            duration(&mut s, "deadline");
            duration(&mut s, "lifespan");
            let _ = write!(s, "\n  liveliness: {liveliness}");
            duration(&mut s, "liveliness_lease_duration");
            s.push_str("\n  avoid_ros_namespace_conventions: false");
        }
        s
    }
}

/// One topic of a bag's metadata.yaml.
#[derive(Debug, Clone, Copy)]
pub struct TopicInfo<'a> {
    /// Topic name.
    pub name: &'a str,
    /// `pkg/msg/Type`.
    pub type_name: &'a str,
    /// [`OfferedQos::yaml`] of its publishers.
    pub offered_qos_profiles: &'a str,
    /// REP 2011 hash ([`super::schemas::type_hash`]).
    pub type_description_hash: &'a str,
    /// Messages written.
    pub message_count: u64,
}

/// A YAML double-quoted scalar of `s`.
fn quoted(s: &str) -> String {
    let mut o = String::with_capacity(s.len() + 2);
    o.push('"');
    for c in s.chars() {
        match c {
            '"' => o.push_str("\\\""),
            '\\' => o.push_str("\\\\"),
            '\n' => o.push_str("\\n"),
            c if (c as u32) < 0x20 => {
                let _ = write!(o, "\\x{:02x}", c as u32);
            }
            c => o.push(c),
        }
    }
    o.push('"');
    o
}

/// The `metadata.yaml` of a bag of one MCAP file `file` (rosbag2 metadata version
/// [`METADATA_VERSION`], storage `mcap`, no rosbag2 compression: the MCAP chunks are
/// zstd-compressed, as rosbag2's `zstd_fast` storage preset does), with `topics`
/// and the first and last log times `time_range` (ns since the epoch).
pub fn metadata_yaml(
    file: &str,
    topics: &[TopicInfo<'_>],
    time_range: Option<(u64, u64)>,
) -> String {
    let (start, end) = time_range.unwrap_or((0, 0));
    let duration = end - start;
    let count: u64 = topics.iter().map(|t| t.message_count).sum();
    let mut o = String::new();
    let _ = write!(
        o,
        "rosbag2_bagfile_information:\n  version: {METADATA_VERSION}\n  storage_identifier: mcap\n  \
         duration:\n    nanoseconds: {duration}\n  starting_time:\n    nanoseconds_since_epoch: {start}\n  \
         message_count: {count}\n  topics_with_message_count:"
    );
    if topics.is_empty() {
        o.push_str(" []");
    }
    for t in topics {
        let _ = write!(
            o,
            "\n    - topic_metadata:\n        name: {}\n        type: {}\n        \
             serialization_format: cdr\n        offered_qos_profiles: {}\n        \
             type_description_hash: {}\n      message_count: {}",
            quoted(t.name),
            quoted(t.type_name),
            quoted(t.offered_qos_profiles),
            quoted(t.type_description_hash),
            t.message_count
        );
    }
    let _ = write!(
        o,
        "\n  compression_format: \"\"\n  compression_mode: \"\"\n  relative_file_paths:\n    - {f}\n  \
         files:\n    - path: {f}\n      starting_time:\n        nanoseconds_since_epoch: {start}\n      \
         duration:\n        nanoseconds: {duration}\n      message_count: {count}\n  custom_data: ~\n  \
         ros_distro: {ROS_DISTRO}\n",
        f = quoted(file)
    );
    o
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn qos_yaml_is_rosbag2s_block_form() {
        let q = OfferedQos {
            reliable: false,
            transient_local: true,
            depth: 7,
        };
        let y = OfferedQos::yaml(&[q]);
        assert!(y.starts_with("- history: 1\n  depth: 7\n  reliability: 2\n  durability: 1\n"));
        assert!(y.contains("\n  deadline:\n    sec: 9223372036\n    nsec: 854775807\n"));
        assert!(y.ends_with("\n  avoid_ros_namespace_conventions: false"));
        let two = OfferedQos::yaml(&[q, OfferedQos::reliable(10)]);
        assert_eq!(two.matches("- history: 1\n").count(), 2);
        assert_eq!(two.lines().count(), 2 * y.lines().count());
        assert_eq!(OfferedQos::yaml(&[]), "");
    }

    #[test]
    fn metadata_yaml_parses_with_the_counts() {
        let qos = OfferedQos::yaml(&[OfferedQos::reliable(10)]);
        let topics = [
            TopicInfo {
                name: "/joint_states",
                type_name: "sensor_msgs/msg/JointState",
                offered_qos_profiles: &qos,
                type_description_hash: "RIHS01_00",
                message_count: 3,
            },
            TopicInfo {
                name: "/grasp/state",
                type_name: "graspkit_msgs/msg/GraspState",
                offered_qos_profiles: &qos,
                type_description_hash: "RIHS01_11",
                message_count: 4,
            },
        ];
        let text = metadata_yaml("b_0.mcap", &topics, Some((10, 25)));
        #[derive(serde::Deserialize)]
        struct Meta {
            rosbag2_bagfile_information: Info,
        }
        #[derive(serde::Deserialize)]
        struct Info {
            version: u32,
            message_count: u64,
            duration: std::collections::BTreeMap<String, u64>,
            relative_file_paths: Vec<String>,
            topics_with_message_count: Vec<Topic>,
        }
        #[derive(serde::Deserialize)]
        struct Topic {
            topic_metadata: std::collections::BTreeMap<String, String>,
            message_count: u64,
        }
        let m: Meta = serde_saphyr::from_str(&text).unwrap();
        let i = m.rosbag2_bagfile_information;
        assert_eq!((i.version, i.message_count), (8, 7));
        assert_eq!(i.duration["nanoseconds"], 15);
        assert_eq!(i.relative_file_paths, ["b_0.mcap"]);
        let t = &i.topics_with_message_count[1];
        assert_eq!(t.message_count, 4);
        assert_eq!(t.topic_metadata["offered_qos_profiles"], qos);
        assert_eq!(t.topic_metadata["type"], "graspkit_msgs/msg/GraspState");
    }
}
