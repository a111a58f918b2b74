//! What the node and offline replay share without DDS: the names of topics and
//! nodes, the node's errors, its recording ([`NodeRecorder`]) and its input
//! message types ([`NodeInput`]).

// Without `ros` only replay uses this: the running node's recorder is unused.
#![cfg_attr(not(feature = "ros"), allow(dead_code))]

use super::config::NodeConfig;
use super::msgs::*;
use super::processor::{Clock, Input, NodeCore, OutputSink};
use crate::formats::InputError;
use crate::record::writer::ChannelId;
use crate::record::{OfferedQos, Recorder, RecorderOptions};
use crate::ros::offered_qos;
use std::collections::BTreeMap;
use std::net::IpAddr;
use std::path::PathBuf;
use thiserror::Error;

/// How to run the node, beyond the config file.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Overrides `node_name` of the config.
    pub node_name: Option<String>,
    /// DDS domain (the binary reads `ROS_DOMAIN_ID`).
    pub domain_id: u16,
    /// Network interfaces DDS may use (default: loopback only).
    pub networks: Vec<IpAddr>,
    /// Record every input used and every output published to this MCAP file.
    pub record: Option<PathBuf>,
    /// Write `record` as a rosbag2 bag directory (metadata.yaml and the MCAP file,
    /// [`Recorder::create_bag`]) instead of a bare MCAP file.
    pub record_rosbag2: bool,
    /// The config text and where it came from, for the recording's metadata.
    pub config_source: Option<(String, String)>,
    /// The ROS arguments applied to the config, without files
    /// ([`crate::ros::args::Applied::resolved`]), for the recording's metadata:
    /// replay applies them to the recorded config.
    pub ros_args: Vec<String>,
    /// Publish the log on `/rosout` (`--disable-rosout-logs` turns it off).
    pub rosout: bool,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            node_name: None,
            domain_id: 0,
            networks: vec![IpAddr::from([127, 0, 0, 1])],
            record: None,
            record_rosbag2: false,
            config_source: None,
            ros_args: Vec::new(),
            rosout: true,
        }
    }
}

/// Errors that stop the node from starting.
#[derive(Debug, Error)]
pub enum NodeError {
    /// The configuration is invalid.
    #[error("config: {0}")]
    Config(#[from] InputError),
    /// A name (node, namespace, topic) is not a valid ROS 2 name.
    #[error("invalid ROS 2 name `{name}`: {reason}")]
    Name {
        /// The name.
        name: String,
        /// Why.
        reason: String,
    },
    /// DDS or ros2-client failed to create an entity.
    #[error("ROS 2: {0}")]
    Ros(String),
    /// The recording could not be created or closed.
    #[error("recording: {0}")]
    Record(String),
}

/// The fully qualified node name `namespace/name` (what `/parameter_events` carries,
/// so recording and replay must agree on it).
pub fn node_fqn(namespace: &str, name: &str) -> String {
    format!("{}/{name}", namespace.trim_end_matches('/'))
}

/// `s` resolved against the node namespace: an absolute topic name.
pub fn resolve_topic(s: &str, namespace: &str) -> String {
    let full = if s.starts_with('/') {
        s.to_string()
    } else {
        format!("{}/{s}", namespace.trim_end_matches('/'))
    };
    if full.starts_with('/') {
        full
    } else {
        format!("/{full}")
    }
}

/// The node's inputs and outputs, as recorded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum In {
    JointState,
    Contacts,
    Wrench,
    Gazebo,
}

/// The recording of a running node: one channel per topic it uses.
pub struct NodeRecorder {
    pub(crate) recorder: Recorder,
    pub(crate) inputs: [Option<ChannelId>; 4],
    pub(crate) state: ChannelId,
    pub(crate) object_wrench: ChannelId,
    pub(crate) markers: Option<ChannelId>,
    pub(crate) diagnostics: ChannelId,
    /// Topic of the markers channel, created at the first markers message when
    /// `markers` was off at start (the parameter may turn it on).
    pub(crate) markers_topic: String,
    /// The QoS recorded for outputs (the markers channel made later too).
    pub(crate) outputs_qos: OfferedQos,
    /// `/parameter_events`, created at the first parameter change.
    pub(crate) parameters: Option<ChannelId>,
    /// `/tf` and `/tf_static`, created at their first message.
    pub(crate) tf: [Option<ChannelId>; 2],
}

/// The metadata record `graspkit` of a recording or replay output.
pub fn recording_metadata(
    config: &NodeConfig,
    hand: &crate::model::hand::HandModel,
    config_source: Option<&(String, String)>,
    kind: &str,
) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    m.insert("graspkit_version".into(), env!("CARGO_PKG_VERSION").into());
    m.insert("kind".into(), kind.into());
    m.insert("hand".into(), config.hand.clone());
    m.insert("hand_name".into(), hand.name.clone());
    m.insert("hand_joints".into(), hand.nq.to_string());
    m.insert(
        "joint_names".into(),
        hand.joint_names().collect::<Vec<_>>().join(","),
    );
    if let Some((source, text)) = config_source {
        m.insert("config_source".into(), source.clone());
        m.insert("config_yaml".into(), text.clone());
    }
    if let Some(dir) = &config.base_dir {
        m.insert("config_dir".into(), dir.display().to_string());
    }
    m
}

impl NodeRecorder {
    /// Creates the recording `path` for a node with `config` and its `hand` (the
    /// pipeline's): metadata, then one channel per input and output topic. With
    /// `robot_description` (the URDF the hand was built from, `hand:
    /// robot_description`), that URDF is the first message (at `clock`), on the
    /// `robot_description` topic (`std_msgs/msg/String`), so that replay builds the
    /// same hand.
    ///
    /// # Errors
    /// The file cannot be created or written.
    pub fn create(
        path: &std::path::Path,
        config: &NodeConfig,
        hand: &crate::model::hand::HandModel,
        robot_description: Option<&str>,
        options: &RunOptions,
        clock: &Clock,
    ) -> Result<Self, NodeError> {
        let e = |e: crate::record::RecordError| NodeError::Record(e.to_string());
        let mut recorder = if options.record_rosbag2 {
            Recorder::create_bag(path, RecorderOptions::default())
        } else {
            Recorder::create(path, RecorderOptions::default())
        }
        .map_err(e)?;
        let mut meta = recording_metadata(config, hand, options.config_source.as_ref(), "node");
        // Replay applies the parameter events of this node only.
        let name = options.node_name.as_deref().unwrap_or(&config.node_name);
        meta.insert("node".into(), node_fqn(&config.namespace, name));
        if !options.ros_args.is_empty() {
            meta.insert(
                "ros_args".into(),
                serde_json::Value::from(options.ros_args.clone()).to_string(),
            );
        }
        recorder.metadata("graspkit", meta).map_err(e)?;
        let ns = &config.namespace;
        let t = &config.topics;
        let (q_js, q_in) = (config.qos.joint_states, config.qos.contacts);
        let q_out = offered_qos::of(config.qos.outputs);
        let mut ch = |topic: &str, ty: &str, q: OfferedQos| {
            recorder.channel(&resolve_topic(topic, ns), ty, &[q])
        };
        let inputs = [
            Some(ch(&t.joint_states, JointState::TYPE, offered_qos::of(q_js)).map_err(e)?),
            Some(ch(&t.contacts, HandContactArray::TYPE, offered_qos::of(q_in)).map_err(e)?),
            Some(
                ch(
                    &t.external_wrench,
                    WrenchStamped::TYPE,
                    offered_qos::of(q_in),
                )
                .map_err(e)?,
            ),
            match &config.gazebo {
                Some(gz) => {
                    Some(ch(&gz.topic, GzContacts::TYPE, offered_qos::of(q_js)).map_err(e)?)
                }
                None => None,
            },
        ];
        let state = ch(&t.state, GraspState::TYPE, q_out).map_err(e)?;
        let object_wrench = ch(&t.object_wrench, WrenchStamped::TYPE, q_out).map_err(e)?;
        let markers = if config.markers {
            Some(ch(&t.markers, MarkerArray::TYPE, q_out).map_err(e)?)
        } else {
            None
        };
        let diagnostics = ch(&t.diagnostics, DiagnosticArray::TYPE, q_out).map_err(e)?;
        if let Some(urdf) = robot_description {
            let topic = resolve_topic(&config.robot_description_config().topic, ns);
            let rd = recorder
                .channel(
                    &topic,
                    super::robot_description::RobotDescription::TYPE,
                    &[offered_qos::ROBOT_DESCRIPTION],
                )
                .map_err(e)?;
            let now = clock.time_ns;
            let msg = super::robot_description::RobotDescription { data: urdf.into() };
            recorder.write(rd, now, now, &msg).map_err(e)?;
        }
        recorder.flush().map_err(e)?;
        Ok(NodeRecorder {
            recorder,
            inputs,
            state,
            object_wrench,
            markers,
            diagnostics,
            markers_topic: resolve_topic(&t.markers, ns),
            outputs_qos: q_out,
            parameters: None,
            tf: [None; 2],
        })
    }

    pub(crate) fn write<T: serde::Serialize>(
        &mut self,
        channel: ChannelId,
        clock: &Clock,
        stamp: Time,
        msg: &T,
    ) -> Result<(), String> {
        let publish = crate::ros::msgs::publish_ns(&stamp, clock.time_ns);
        self.recorder
            .write(channel, clock.time_ns, publish, msg)
            .map_err(|e| format!("recording: {e}"))
    }

    /// Writes the summary and closes the file; returns the number of messages.
    ///
    /// # Errors
    /// Write failure.
    pub fn finish(self) -> Result<u64, crate::record::RecordError> {
        let n = self.recorder.messages();
        self.recorder.finish()?;
        Ok(n)
    }
}

/// The topic of `/tf` (`is_static` false) or `/tf_static`.
pub(crate) fn tf_topic(is_static: bool) -> &'static str {
    if is_static {
        "/tf_static"
    } else {
        "/tf"
    }
}

/// An input message type of the node: its recording channel, its topic's name in
/// warnings, its stamp and the core's handler for it (also used by replay).
pub(crate) trait NodeInput: serde::Serialize {
    /// The recording channel of its topic.
    const INPUT: In;
    /// The input it is to the core (counts, and the answer to an undecodable one).
    const SOURCE: Input;
    /// The stamp of its header.
    fn stamp(&self) -> Time;
    /// Feeds it to `core`.
    fn feed(&self, core: &mut NodeCore, clock: &Clock, sink: &mut dyn OutputSink);
}

macro_rules! node_input {
    ($t:ty, $input:ident, $on:ident) => {
        impl NodeInput for $t {
            const INPUT: In = In::$input;
            const SOURCE: Input = Input::$input;
            fn stamp(&self) -> Time {
                self.header.stamp
            }
            fn feed(&self, core: &mut NodeCore, clock: &Clock, sink: &mut dyn OutputSink) {
                core.$on(self, clock, sink)
            }
        }
    };
}
node_input!(JointState, JointState, on_joint_state);
node_input!(HandContactArray, Contacts, on_contacts);
node_input!(WrenchStamped, Wrench, on_wrench);
node_input!(GzContacts, Gazebo, on_gz_contacts);
