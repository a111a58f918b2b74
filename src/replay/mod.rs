//! Offline replay (`graspkit replay`): the joint states, contact reports (graspkit or
//! ros_gz) and external wrenches of a recording, fed through the node's own
//! [`NodeCore`] on the recorded timeline, the results written to an MCAP file.
//!
//! Topic and type mapping come from the node config: a channel is an input when its
//! topic is the config's (resolved against its namespace) and its schema the
//! topic's type. Time is the recorded log (receive) time, so the rate limits decide
//! as they did in the node and the same input and config give the same messages
//! (only the measured `compute_time_us`/`force_solve_time_us` differ).
//!
//! With a rate, messages are fed at their recorded log time scaled by the rate on the
//! wall clock ([`Pacer`]); a [`ReplayTap`] given to [`replay_with`] sees the inputs
//! and results as they are played (`graspkit replay --publish`:
//! [`crate::replay::publish::ReplayPublisher`]). Pacing changes when messages are
//! played, never what the core computes: it runs on recorded time either way.

pub mod pace;
#[cfg(feature = "ros")]
pub mod publish;

use crate::record::reader::{self, ReadReport, RecordedMessage};
use crate::record::schemas::full_type_name;
use crate::record::writer::ChannelId;
use crate::record::{decode_cdr, RecordError, RecordResult, Recorder, RecorderOptions};
use crate::ros::config::NodeConfig;
use crate::ros::msgs::*;
use crate::ros::offered_qos;
use crate::ros::params;
use crate::ros::processor::{Clock, NodeCore, OutputSink, Stats};
use crate::ros::{recording_metadata, resolve_topic, tf_topic, NodeInput};
use crate::stream::Pipeline;
use pace::Pacer;
use std::collections::{BTreeMap, VecDeque};
use std::io::{Seek, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// How to replay.
#[derive(Debug, Clone, Default)]
pub struct ReplayOptions {
    /// Play at the recorded timing scaled by this factor (2: twice as fast), paced
    /// by [`Pacer`] from the first input; `None`: as fast as possible.
    pub rate: Option<f64>,
    /// Write the inputs used and every result to this MCAP file.
    pub out: Option<PathBuf>,
    /// Write `out` as a rosbag2 bag directory (metadata.yaml and the MCAP file,
    /// [`Recorder::create_bag`]) instead of a bare MCAP file.
    pub out_rosbag2: bool,
    /// Where the config came from and its text (the output's metadata).
    pub config_source: Option<(String, String)>,
    /// Analyse joint states up to this many messages ahead on a second thread
    /// ([`crate::stream::prefetch`]); 0: one thread. The results are the same either way.
    pub prefetch: usize,
    /// Set to true (for example on Ctrl-C) to stop: the messages still to come are
    /// not fed (a paced wait ends within 50 ms), `--out` is finished and the summary
    /// says how many were skipped.
    pub stop: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
    /// The URDF of a `hand: robot_description` config ([`recorded_robot_description`]),
    /// written to `--out` as the node records it, so that the output replays too.
    pub robot_description: Option<String>,
}

/// What a replay did.
#[derive(Debug, Clone, Default)]
pub struct ReplaySummary {
    /// What reading the input found (damage, unfinished file).
    pub read: ReadReport,
    /// Input messages used, by topic.
    pub inputs: BTreeMap<String, u64>,
    /// Messages on other topics or of other types (for example recorded outputs).
    pub other_messages: u64,
    /// Those messages by topic: (schema name, count).
    pub other_topics: BTreeMap<String, (String, u64)>,
    /// The input topics the config reads: (topic, type).
    pub input_topics: Vec<(String, String)>,
    /// The joints of the hand replayed, in model order.
    pub hand_joints: Vec<String>,
    /// Input messages whose CDR could not be decoded.
    pub undecodable: u64,
    /// The node core's counters (updates, statuses, rejections, solves).
    pub stats: Stats,
    /// Messages written to `--out`.
    pub written: u64,
    /// Messages published on ROS topics (`--publish`, see [`replay_with`]), by topic.
    pub published: BTreeMap<String, u64>,
    /// Messages that could not be published.
    pub publish_failures: u64,
    /// Whether [`ReplayOptions::stop`] stopped the replay.
    pub stopped: bool,
    /// Messages read after the stop, not fed.
    pub skipped: u64,
    /// Recorded parameter values refused by the checks the node applies.
    pub parameters_refused: u64,
    /// Why, for the first few of them.
    pub parameter_refusals: Vec<String>,
    /// Wall time of the replay, s.
    pub wall_s: f64,
    /// What the analysis on the second thread did ([`ReplayOptions::prefetch`]).
    pub prefetch: crate::stream::prefetch::PrefetchStats,
}

impl ReplaySummary {
    /// Input messages used.
    pub fn inputs_total(&self) -> u64 {
        self.inputs.values().sum()
    }

    /// Input messages per wall second.
    pub fn rate(&self) -> f64 {
        if self.wall_s > 0.0 {
            self.inputs_total() as f64 / self.wall_s
        } else {
            0.0
        }
    }
}

/// Something a replay should not have done silently ([`ReplaySummary::warnings`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ReplayWarning {
    /// `no_inputs` (no message of the recording is an input of the config),
    /// `no_joint_matched` (no joint state names a joint of the hand),
    /// `joint_states_unmatched` (some joint states name no joint of the hand) or
    /// `undecodable` (input messages whose CDR did not decode).
    pub kind: &'static str,
    /// What happened, with the names to check.
    pub message: String,
}

/// At most `n` names, and how many more.
fn some_names<S: AsRef<str>>(names: &[S], n: usize) -> String {
    let mut s = names
        .iter()
        .take(n)
        .map(|x| x.as_ref())
        .collect::<Vec<_>>()
        .join(", ");
    if names.len() > n {
        s.push_str(&format!(", … ({} in all)", names.len()));
    }
    s
}

impl ReplaySummary {
    /// Joint states fed to the pipeline.
    fn joint_states(&self) -> u64 {
        self.stats
            .received
            .get("joint_states")
            .copied()
            .unwrap_or(0)
    }

    /// Whether the replay used nothing of the recording: no message is an input of
    /// the config, or no joint state names a joint of the hand. `graspkit replay`
    /// then exits with status 3.
    pub fn used_nothing(&self) -> bool {
        let js = self.joint_states();
        (self.inputs_total() == 0 && !self.stopped)
            || (js > 0 && self.stats.joint_states_unmatched == js)
    }

    /// What the replay should not have done silently, most serious first.
    pub fn warnings(&self) -> Vec<ReplayWarning> {
        let mut out = Vec::new();
        if self.inputs_total() == 0 && !self.stopped {
            let recorded = if self.other_topics.is_empty() {
                "the recording holds no message".to_string()
            } else {
                format!(
                    "the recording holds {}",
                    self.other_topics
                        .iter()
                        .map(|(t, (ty, n))| format!("{t} ({ty}, {n})"))
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            };
            let wanted: Vec<String> = self
                .input_topics
                .iter()
                .map(|(t, ty)| format!("{t} ({ty})"))
                .collect();
            out.push(ReplayWarning {
                kind: "no_inputs",
                message: format!(
                    "no message of the recording is an input of the config: {recorded}; the \
                     config reads {} (set its `topics:` or `namespace`)",
                    wanted.join(", ")
                ),
            });
        }
        let js = self.joint_states();
        let unmatched = self.stats.joint_states_unmatched;
        if unmatched > 0 {
            let names = &self.stats.first_unmatched_names;
            let (kind, what) = if unmatched == js {
                ("no_joint_matched", format!("none of the {js} joint states"))
            } else {
                (
                    "joint_states_unmatched",
                    format!("{unmatched} of the {js} joint states"),
                )
            };
            out.push(ReplayWarning {
                kind,
                message: format!(
                    "{what} name a joint of the hand (they change nothing): the first names {}; \
                     the hand's joints are {} (set the config's `joint_names`)",
                    if names.is_empty() {
                        "no joint".to_string()
                    } else {
                        some_names(names, 6)
                    },
                    some_names(&self.hand_joints, 6)
                ),
            });
        }
        if self.undecodable > 0 {
            out.push(ReplayWarning {
                kind: "undecodable",
                message: format!(
                    "{} input messages could not be decoded as CDR of their type (see \
                     `rejected_by_reason`; a compressed bag whose compression is not read?)",
                    self.undecodable
                ),
            });
        }
        out
    }

    /// The summary as JSON.
    pub fn to_json(&self) -> serde_json::Value {
        let s = &self.stats;
        let by_status: BTreeMap<&str, u64> = s
            .states_by_status
            .iter()
            .map(|(c, n)| (status_name(*c), *n))
            .collect();
        serde_json::json!({
            "messages_read": self.read.messages,
            "inputs": self.inputs,
            "inputs_total": self.inputs_total(),
            "other_messages": self.other_messages,
            "undecodable": self.undecodable,
            "analyses": s.updates,
            "coalesced": s.coalesced,
            "grasp_states": s.states_published,
            "object_wrenches": s.wrenches_published,
            "markers": s.markers_published,
            "states_by_status": by_status,
            "rejected_by_reason": s.rejected_by_reason,
            "force_solves": s.force_solves,
            "forces_optimal": s.forces_optimal,
            "forces_infeasible": s.forces_infeasible,
            "forces_numerical_failure": s.forces_failed,
            "ferrari_canny_evaluations": s.epsilon_evaluations,
            "parameter_changes": s.parameter_changes,
            "parameters_refused": self.parameters_refused,
            "parameter_refusals": self.parameter_refusals,
            "written": self.written,
            "published": self.published,
            "published_total": self.published.values().sum::<u64>(),
            "publish_failures": self.publish_failures,
            "stopped": self.stopped,
            "skipped": self.skipped,
            "wall_s": self.wall_s,
            "inputs_per_s": self.rate(),
            "prefetch": {
                "queued": self.prefetch.queued,
                "used": self.prefetch.used,
                "discarded": self.prefetch.discarded,
                "epsilon_used": self.prefetch.epsilon_used,
                "epsilon_discarded": self.prefetch.epsilon_discarded,
                "bases_used": self.prefetch.bases_used,
            },
            "read": self.read.to_json(),
            "joint_states_unmatched": s.joint_states_unmatched,
            "used_nothing": self.used_nothing(),
            "warnings": self
                .warnings()
                .iter()
                .map(|w| serde_json::json!({"kind": w.kind, "message": w.message}))
                .collect::<Vec<_>>(),
        })
    }

    /// The human-readable summary (several lines).
    pub fn report(&self, config_source: &str) -> String {
        use std::fmt::Write as _;
        let s = &self.stats;
        let mut o = String::new();
        let _ = writeln!(o, "replay: config {config_source}");
        let _ = writeln!(
            o,
            "  read      {} messages in {} file(s), {} chunks{}",
            self.read.messages,
            self.read.files,
            self.read.chunks,
            if self.read.finished {
                ""
            } else {
                " (unfinished file)"
            }
        );
        if let Some(d) = self.read.damage_summary() {
            let _ = writeln!(o, "  damage    {d}");
            for p in self.read.problems.iter().take(5) {
                let _ = writeln!(o, "            {p}");
            }
        }
        let _ = writeln!(
            o,
            "  inputs    {} used ({}), {} other, {} undecodable",
            self.inputs_total(),
            if self.inputs.is_empty() {
                "none".to_string()
            } else {
                counts(&self.inputs)
            },
            self.other_messages,
            self.undecodable
        );
        let _ = writeln!(
            o,
            "  analyses  {} ({} coalesced), force solves {} (optimal {}, infeasible {}, failed {}), ε {}",
            s.updates,
            s.coalesced,
            s.force_solves,
            s.forces_optimal,
            s.forces_infeasible,
            s.forces_failed,
            s.epsilon_evaluations
        );
        let statuses: Vec<String> = s
            .states_by_status
            .iter()
            .map(|(c, n)| format!("{} {n}", status_name(*c)))
            .collect();
        let _ = writeln!(
            o,
            "  outputs   {} GraspState ({}), {} object wrench, {} markers; {} messages written",
            s.states_published,
            statuses.join(", "),
            s.wrenches_published,
            s.markers_published,
            self.written
        );
        if !self.published.is_empty() || self.publish_failures > 0 {
            let _ = writeln!(
                o,
                "  published {} messages ({}), {} failed",
                self.published.values().sum::<u64>(),
                counts(&self.published),
                self.publish_failures
            );
        }
        if self.stopped {
            let _ = writeln!(
                o,
                "  stopped   before the end: {} messages not played",
                self.skipped
            );
        }
        if s.parameter_changes > 0 || self.parameters_refused > 0 {
            let _ = writeln!(
                o,
                "  params    {} changes applied, {} refused{}",
                s.parameter_changes,
                self.parameters_refused,
                self.parameter_refusals
                    .first()
                    .map_or(String::new(), |r| format!(" (first: {r})"))
            );
        }
        if !s.rejected_by_reason.is_empty() {
            let _ = writeln!(o, "  rejected  {}", counts(&s.rejected_by_reason));
        }
        if self.prefetch.queued > 0 {
            let p = &self.prefetch;
            let _ = writeln!(
                o,
                "  threads   2: {} analyses done ahead, {} used, {} discarded; ε {} done ahead and used, {} discarded; bases of {} solves done ahead",
                p.queued, p.used, p.discarded, p.epsilon_used, p.epsilon_discarded, p.bases_used
            );
        }
        let _ = writeln!(
            o,
            "  time      {:.3} s wall, {:.0} input messages/s",
            self.wall_s,
            self.rate()
        );
        for w in self.warnings() {
            let _ = writeln!(o, "  warning   {}", w.message);
        }
        o
    }
}

/// `name n, name n, …` of a summary's counts.
fn counts<'a, K: std::fmt::Display + 'a>(by: impl IntoIterator<Item = (K, &'a u64)>) -> String {
    by.into_iter()
        .map(|(k, n)| format!("{k} {n}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The node config recorded in a graspkit file's metadata (`config_yaml`, its hand
/// file resolved against the recorded `config_dir`), with its text; `None` when the
/// input has none (a rosbag2 bag).
///
/// # Errors
/// The input cannot be read; the recorded config does not parse.
pub fn recorded_config(path: &Path) -> RecordResult<Option<(NodeConfig, String)>> {
    let meta = reader::read_metadata(path)?;
    let Some(text) = meta.get("graspkit").and_then(|m| m.get("config_yaml")) else {
        return Ok(None);
    };
    let mut cfg = NodeConfig::from_yaml(text, "the config recorded in the input").map_err(|e| {
        RecordError::Format {
            path: path.display().to_string(),
            message: e.to_string(),
        }
    })?;
    cfg.base_dir = meta["graspkit"].get("config_dir").map(PathBuf::from);
    if let Some(args) = meta["graspkit"].get("ros_args") {
        let bad = |message: String| RecordError::Format {
            path: path.display().to_string(),
            message: format!("the recorded ROS arguments: {message}"),
        };
        let tokens: Vec<String> = serde_json::from_str(args).map_err(|e| bad(e.to_string()))?;
        crate::ros::args::RosArgs::parse(&tokens)
            .and_then(|a| a.apply(&mut cfg, None))
            .map_err(|e| bad(e.to_string()))?;
    }
    Ok(Some((cfg, text.clone())))
}

/// The URDF a node with `hand: robot_description` recorded (the first
/// `std_msgs/msg/String` on `config`'s `robot_description` topic); `None` when the
/// input has none.
///
/// # Errors
/// The input cannot be read.
pub fn recorded_robot_description(
    path: &Path,
    config: &NodeConfig,
) -> RecordResult<Option<String>> {
    let topic = resolve_topic(&config.robot_description_config().topic, &config.namespace);
    let ty = crate::ros::robot_description::RobotDescription::TYPE;
    let mut urdf = None;
    reader::read_path(path, |m| {
        if urdf.is_none() && m.topic == topic && full_type_name(m.schema) == ty {
            urdf = decode_cdr::<crate::ros::robot_description::RobotDescription>(m.data)
                .ok()
                .map(|d| d.data);
        }
    })?;
    Ok(urdf)
}

/// The name of a GraspState status code.
pub fn status_name(code: u8) -> &'static str {
    match code {
        0 => "OK",
        1 => "NO_CONTACTS",
        2 => "SINGULAR",
        3 => "FORCE_INFEASIBLE",
        4 => "INVALID_INPUT",
        _ => "UNKNOWN",
    }
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Kind {
    JointState,
    Contacts,
    Wrench,
    Gazebo,
    Parameters,
    Tf,
    TfStatic,
}

/// A message read ahead (owned: the reader's buffers move on).
struct Owned {
    seq: u64,
    topic: String,
    schema: String,
    encoding: String,
    log_time: u64,
    publish_time: u64,
    data: Vec<u8>,
    /// The joint state decoded when it was queued for analysis ahead (decoded
    /// once, not again when it is fed).
    joint_state: Option<JointState>,
}

impl Owned {
    fn from(m: &RecordedMessage<'_>, seq: u64) -> Self {
        Owned {
            seq,
            topic: m.topic.to_string(),
            schema: m.schema.to_string(),
            encoding: m.encoding.to_string(),
            log_time: m.log_time,
            publish_time: m.publish_time,
            data: m.data.to_vec(),
            joint_state: None,
        }
    }

    fn as_recorded(&self) -> RecordedMessage<'_> {
        RecordedMessage {
            topic: &self.topic,
            schema: &self.schema,
            encoding: &self.encoding,
            log_time: self.log_time,
            publish_time: self.publish_time,
            data: &self.data,
        }
    }
}

/// Topic → input kind, from the config.
struct InputMap {
    entries: Vec<(String, &'static str, Kind)>,
}

impl InputMap {
    fn new(config: &NodeConfig) -> Self {
        let ns = &config.namespace;
        let t = &config.topics;
        let mut entries = vec![
            (
                resolve_topic(&t.joint_states, ns),
                JointState::TYPE,
                Kind::JointState,
            ),
            (
                resolve_topic(&t.contacts, ns),
                HandContactArray::TYPE,
                Kind::Contacts,
            ),
            (
                resolve_topic(&t.external_wrench, ns),
                WrenchStamped::TYPE,
                Kind::Wrench,
            ),
        ];
        if let Some(gz) = &config.gazebo {
            entries.push((resolve_topic(&gz.topic, ns), GzContacts::TYPE, Kind::Gazebo));
        }
        entries.push((
            params::PARAMETER_EVENTS_TOPIC.to_string(),
            params::PARAMETER_EVENT_TYPE,
            Kind::Parameters,
        ));
        entries.push((tf_topic(false).into(), TfMessage::TYPE, Kind::Tf));
        entries.push((tf_topic(true).into(), TfMessage::TYPE, Kind::TfStatic));
        InputMap { entries }
    }

    fn kind(&self, m: &RecordedMessage<'_>) -> Option<(Kind, &str)> {
        // rosbag2 writes topics absolute; other writers may not.
        let topic = if m.topic.starts_with('/') {
            std::borrow::Cow::Borrowed(m.topic)
        } else {
            std::borrow::Cow::Owned(format!("/{}", m.topic))
        };
        self.entries
            .iter()
            .find(|(t, ty, _)| {
                *t == topic && (m.schema.is_empty() || full_type_name(m.schema) == *ty)
            })
            .map(|(t, _, k)| (*k, t.as_str()))
    }
}

/// Writes the replay's inputs and outputs.
struct McapSink<W: Write + Seek> {
    recorder: Recorder<W>,
    inputs: [Option<ChannelId>; 7],
    state: ChannelId,
    object_wrench: ChannelId,
    markers: Option<ChannelId>,
    /// For a markers channel created when the `markers` parameter turns them on.
    markers_topic: String,
    outputs_qos: [crate::record::OfferedQos; 1],
    /// The URDF of a `hand: robot_description` replay and its channel, written at
    /// the first input's time (as the node writes it when it starts).
    robot_description: Option<(ChannelId, String)>,
    error: Option<RecordError>,
}

impl<W: Write + Seek> McapSink<W> {
    fn put<T: serde::Serialize>(
        &mut self,
        ch: ChannelId,
        clock: &Clock,
        stamp: Time,
        msg: &T,
    ) -> Result<(), String> {
        let publish = crate::ros::msgs::publish_ns(&stamp, clock.time_ns);
        match self.recorder.write(ch, clock.time_ns, publish, msg) {
            Ok(()) => Ok(()),
            Err(e) => {
                let s = e.to_string();
                self.error.get_or_insert(e);
                Err(s)
            }
        }
    }
}

impl<W: Write + Seek> OutputSink for McapSink<W> {
    fn grasp_state(&mut self, clock: &Clock, msg: &GraspState) -> Result<(), String> {
        self.put(self.state, clock, msg.header.stamp, msg)
    }
    fn object_wrench(&mut self, clock: &Clock, msg: &WrenchStamped) -> Result<(), String> {
        self.put(self.object_wrench, clock, msg.header.stamp, msg)
    }
    fn markers(&mut self, clock: &Clock, msg: &MarkerArray) -> Result<(), String> {
        let ch = match self.markers {
            Some(ch) => ch,
            None => match self.recorder.channel(
                &self.markers_topic,
                MarkerArray::TYPE,
                &self.outputs_qos,
            ) {
                Ok(ch) => *self.markers.insert(ch),
                Err(e) => {
                    let s = e.to_string();
                    self.error.get_or_insert(e);
                    return Err(s);
                }
            },
        };
        let stamp = msg
            .markers
            .first()
            .map(|m| m.header.stamp)
            .unwrap_or_default();
        self.put(ch, clock, stamp, msg)
    }
}

/// An input message as replay feeds it to the node core.
#[derive(Debug, Clone, Copy)]
pub enum InputMessage<'a> {
    /// On the config's `topics.joint_states`.
    JointState(&'a JointState),
    /// On `topics.contacts`.
    Contacts(&'a HandContactArray),
    /// On `topics.external_wrench`.
    Wrench(&'a WrenchStamped),
    /// On `gazebo.topic`.
    Gazebo(&'a GzContacts),
}

/// A second destination of a replay besides `--out`: it sees every input just before
/// the node core does, and every result (as an [`OutputSink`]) as the core produces
/// it, on the paced timeline when [`ReplayOptions::rate`] is set.
/// [`crate::replay::publish::ReplayPublisher`] plays them on ROS topics.
pub trait ReplayTap: OutputSink {
    /// An input about to be analysed; `topic` is its resolved topic name.
    fn input(&mut self, clock: &Clock, topic: &str, msg: InputMessage<'_>);
    /// Messages sent so far, by topic, and the number of failed sends.
    fn sent(&self) -> (BTreeMap<String, u64>, u64);
    /// Whether the tap takes the core's diagnostics (default: no).
    fn wants_diagnostics(&self) -> bool {
        false
    }
    /// The core's diagnostics, every `diagnostics_period_s` of recorded time as the
    /// node publishes them (when [`ReplayTap::wants_diagnostics`]).
    fn diagnostics(&mut self, _clock: &Clock, _msg: &DiagnosticArray) {}
}

/// The outputs of one replay step: `--out`, the tap, or nothing.
struct Tee<'a, W: Write + Seek> {
    mcap: Option<&'a mut McapSink<W>>,
    tap: Option<&'a mut dyn ReplayTap>,
}

impl<W: Write + Seek> Tee<'_, W> {
    fn both(
        &mut self,
        f: impl Fn(&mut dyn OutputSink) -> Result<(), String>,
    ) -> Result<(), String> {
        let a = self.mcap.as_deref_mut().map_or(Ok(()), |s| f(s));
        let b = self
            .tap
            .as_deref_mut()
            .map_or(Ok(()), |s| f(s as &mut dyn OutputSink));
        a.and(b)
    }
}

impl<W: Write + Seek> OutputSink for Tee<'_, W> {
    fn grasp_state(&mut self, clock: &Clock, msg: &GraspState) -> Result<(), String> {
        self.both(|s| s.grasp_state(clock, msg))
    }
    fn object_wrench(&mut self, clock: &Clock, msg: &WrenchStamped) -> Result<(), String> {
        self.both(|s| s.object_wrench(clock, msg))
    }
    fn markers(&mut self, clock: &Clock, msg: &MarkerArray) -> Result<(), String> {
        self.both(|s| s.markers(clock, msg))
    }
}

/// Counts the messages of `path` (for a progress bar; a first pass over the file).
///
/// # Errors
/// As [`reader::read_path`].
pub fn count_messages(path: &Path) -> RecordResult<u64> {
    Ok(reader::read_path(path, |_| {})?.messages)
}

/// Replays `input` (an MCAP file or a rosbag2 directory) through a node core built
/// from `config` with `pipeline`; `progress` is called with the number of messages
/// read so far (every 1024 and at the end).
///
/// # Errors
/// The input is not MCAP at all or cannot be read; the output cannot be written.
/// Damage inside the input is not an error: see [`ReplaySummary::read`].
pub fn replay(
    input: &Path,
    config: &NodeConfig,
    pipeline: Pipeline,
    options: &ReplayOptions,
    progress: &mut dyn FnMut(u64),
) -> RecordResult<ReplaySummary> {
    replay_with(input, config, pipeline, options, progress, None)
}

/// [`replay`], also sending every input and result to `tap` (for example ROS
/// publishers) as it is fed or produced; with [`ReplayOptions::rate`], on the
/// recorded timeline scaled by the rate (a coalesced update waits for its slot).
/// [`ReplaySummary::published`] is the tap's count.
///
/// # Errors
/// As [`replay`].
pub fn replay_with(
    input: &Path,
    config: &NodeConfig,
    pipeline: Pipeline,
    options: &ReplayOptions,
    progress: &mut dyn FnMut(u64),
    tap: Option<&mut dyn ReplayTap>,
) -> RecordResult<ReplaySummary> {
    let wall = Instant::now();
    let map = InputMap::new(config);
    let mut replay = Replay::new(input, config, &map, pipeline, options, progress, tap)?;
    let read = reader::read_path(input, |m| replay.read(m))?;
    replay.drain();
    replay.finish(read, wall)
}

/// The output file of a replay (`--out`).
type OutFile = std::io::BufWriter<std::fs::File>;

impl McapSink<OutFile> {
    /// Creates `--out` at `path`: the replay's metadata, then a channel per input of
    /// `map` (first, so that the output can be replayed again) and the result channels.
    fn create(
        path: &Path,
        input: &Path,
        config: &NodeConfig,
        map: &InputMap,
        hand: &crate::model::hand::HandModel,
        options: &ReplayOptions,
    ) -> RecordResult<Self> {
        // zstd level 1: on the replay benchmark's output (1 MiB chunks) 1.9 times
        // as fast as level 3 for 0.8 % more bytes (5.44 against 5.40 MB for 16.1 MB
        // of messages). Live recordings keep level 3: at level 1 more of an open
        // chunk stays in zstd's buffers, beyond what a SIGKILL may lose
        // (tests/ros/record.rs, `killed_recorder_recovers_the_open_chunks_blocks`).
        let recorder_options = RecorderOptions {
            flush_interval: None,
            compression_level: 1,
            ..RecorderOptions::default()
        };
        let mut recorder = if options.out_rosbag2 {
            Recorder::create_bag(path, recorder_options)?
        } else {
            Recorder::create(path, recorder_options)?
        };
        let mut meta = recording_metadata(config, hand, options.config_source.as_ref(), "replay");
        meta.insert("replay_input".into(), input.display().to_string());
        recorder.metadata("graspkit", meta)?;
        let ns = &config.namespace;
        let robot_description = match &options.robot_description {
            Some(urdf) => {
                let topic = resolve_topic(&config.robot_description_config().topic, ns);
                let ty = crate::ros::robot_description::RobotDescription::TYPE;
                let q = [offered_qos::ROBOT_DESCRIPTION];
                Some((recorder.channel(&topic, ty, &q)?, urdf.clone()))
            }
            None => None,
        };
        let t = &config.topics;
        let mut inputs = [None; 7];
        for (topic, ty, kind) in &map.entries {
            // The TF channels are created at their first message.
            if !matches!(kind, Kind::Tf | Kind::TfStatic) {
                let q = match kind {
                    Kind::JointState | Kind::Gazebo => offered_qos::of(config.qos.joint_states),
                    Kind::Contacts | Kind::Wrench => offered_qos::of(config.qos.contacts),
                    Kind::Parameters => offered_qos::PARAMETER_EVENTS,
                    Kind::Tf | Kind::TfStatic => offered_qos::tf(*kind == Kind::TfStatic),
                };
                inputs[*kind as usize] = Some(recorder.channel(topic, ty, &[q])?);
            }
        }
        let q_out = [offered_qos::of(config.qos.outputs)];
        let state = recorder.channel(&resolve_topic(&t.state, ns), GraspState::TYPE, &q_out)?;
        let object_wrench = recorder.channel(
            &resolve_topic(&t.object_wrench, ns),
            WrenchStamped::TYPE,
            &q_out,
        )?;
        let markers = if config.markers {
            Some(recorder.channel(&resolve_topic(&t.markers, ns), MarkerArray::TYPE, &q_out)?)
        } else {
            None
        };
        Ok(McapSink {
            recorder,
            inputs,
            state,
            object_wrench,
            markers,
            markers_topic: resolve_topic(&t.markers, ns),
            outputs_qos: q_out,
            robot_description,
            error: None,
        })
    }
}

/// The wall-clock pacing of a replay ([`ReplayOptions::rate`]) and its stop flag.
struct Pacing {
    pacer: Option<Pacer>,
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
}

impl Pacing {
    /// Whether the replay was asked to stop.
    fn stopped(&self) -> bool {
        self.stop.load(std::sync::atomic::Ordering::Relaxed)
    }

    /// Whether messages are played at a rate (not as fast as possible).
    fn paced(&self) -> bool {
        self.pacer.is_some()
    }

    /// Waits until recorded time `t_ns` is due on the paced clock, in slices so that a
    /// stop ends the wait; returns at once without a rate.
    fn wait(&mut self, t_ns: u64) {
        let Some(p) = self.pacer.as_mut() else {
            return;
        };
        loop {
            let d = p.delay(t_ns, Instant::now());
            if d.is_zero() || self.stop.load(std::sync::atomic::Ordering::Relaxed) {
                break;
            }
            std::thread::sleep(d.min(std::time::Duration::from_millis(50)));
        }
    }
}

/// An input message type of the node ([`NodeInput`]) as a [`ReplayTap`] sees it.
trait TapInput: NodeInput {
    /// The message as a tap sees it.
    fn as_input(&self) -> InputMessage<'_>;
}

impl TapInput for JointState {
    fn as_input(&self) -> InputMessage<'_> {
        InputMessage::JointState(self)
    }
}

impl TapInput for HandContactArray {
    fn as_input(&self) -> InputMessage<'_> {
        InputMessage::Contacts(self)
    }
}

impl TapInput for WrenchStamped {
    fn as_input(&self) -> InputMessage<'_> {
        InputMessage::Wrench(self)
    }
}

impl TapInput for GzContacts {
    fn as_input(&self) -> InputMessage<'_> {
        InputMessage::Gazebo(self)
    }
}

/// A replay under way: where it writes, the node core once the first input started
/// it, the messages read ahead and the counts of the summary.
struct Replay<'a, 't> {
    config: &'a NodeConfig,
    map: &'a InputMap,
    sink: Option<McapSink<OutFile>>,
    tap: Option<&'t mut dyn ReplayTap>,
    pacing: Pacing,
    progress: &'a mut dyn FnMut(u64),
    summary: ReplaySummary,
    /// The node's fully qualified name (the core's).
    fqn: String,
    /// The node whose recorded parameter changes are applied.
    param_node: String,
    /// The parameter values, checked as the node checks them.
    runtime: params::RuntimeParams,
    /// Diagnostics period of recorded time, ns.
    diag_ns: u64,
    /// Recorded time of the next diagnostics (0: not yet started) when the tap takes
    /// them.
    next_diag: Option<u64>,
    /// The wall-clock instant that stands for the first input's log time `base_ns`.
    base: Instant,
    base_ns: u64,
    /// The pipeline, until the core starts with it.
    pipeline: Option<Pipeline>,
    core: Option<NodeCore>,
    /// Messages handled so far (the progress count).
    seen: u64,
    /// Messages held back to analyse the joint states among them ahead (prefetch).
    ahead: VecDeque<Owned>,
    /// How many messages are held back ([`ReplayOptions::prefetch`]).
    depth: usize,
    /// Sequence number of the last message read into `ahead`.
    read_seq: u64,
    /// Sequence number of the last message of `ahead` queued for analysis.
    queued_upto: u64,
    /// Messages read after a stop (only counted: no copy, no analysis).
    skipped_unread: u64,
}

impl<'a, 't> Replay<'a, 't> {
    /// Sets up the replay of `input`: pacing, `--out`, the parameters of the recorded
    /// node (named in a graspkit recording's metadata, otherwise the config's node)
    /// starting from the config's values, the prefetch thread.
    fn new(
        input: &Path,
        config: &'a NodeConfig,
        map: &'a InputMap,
        pipeline: Pipeline,
        options: &ReplayOptions,
        progress: &'a mut dyn FnMut(u64),
        tap: Option<&'t mut dyn ReplayTap>,
    ) -> RecordResult<Self> {
        let pacing = Pacing {
            pacer: options.rate.and_then(Pacer::new),
            stop: options.stop.clone().unwrap_or_default(),
        };
        let diag_ns = (config.diagnostics_period_s * 1e9) as u64;
        let wants_diagnostics = tap.as_deref().is_some_and(|t| t.wants_diagnostics());
        let next_diag = (wants_diagnostics && diag_ns > 0).then_some(0u64);
        let sink = match &options.out {
            Some(path) => Some(McapSink::create(
                path,
                input,
                config,
                map,
                pipeline.hand(),
                options,
            )?),
            None => None,
        };
        let fqn = crate::ros::node_fqn(&config.namespace, &config.node_name);
        let param_node = reader::read_metadata(input)
            .ok()
            .and_then(|m| m.get("graspkit")?.get("node").cloned())
            .unwrap_or_else(|| fqn.clone());
        let runtime =
            params::RuntimeParams::from_config(config).map_err(|e| RecordError::Format {
                path: "config".into(),
                message: e.to_string(),
            })?;
        let base = Instant::now();
        let hand_joints = pipeline.joint_names().to_vec();
        let mut pipeline = pipeline;
        if options.prefetch > 0 {
            pipeline
                .enable_prefetch(options.prefetch)
                .map_err(|source| RecordError::Io {
                    path: "prefetch thread".into(),
                    source,
                })?;
        }
        Ok(Replay {
            config,
            map,
            sink,
            tap,
            pacing,
            progress,
            summary: ReplaySummary {
                input_topics: map
                    .entries
                    .iter()
                    .map(|(t, ty, _)| (t.clone(), ty.to_string()))
                    .collect(),
                hand_joints,
                ..ReplaySummary::default()
            },
            fqn,
            param_node,
            runtime,
            diag_ns,
            next_diag,
            base,
            base_ns: 0,
            pipeline: Some(pipeline),
            core: None,
            seen: 0,
            ahead: VecDeque::new(),
            depth: options.prefetch,
            read_seq: 0,
            queued_upto: 0,
            skipped_unread: 0,
        })
    }

    /// Takes a message from the reader: after a stop it is only counted; without
    /// prefetch it is handled at once, with prefetch it waits in `ahead` until
    /// `depth` later ones have been read.
    fn read(&mut self, m: RecordedMessage<'_>) {
        if self.pacing.stopped() {
            self.skipped_unread += 1;
            return;
        }
        if self.depth == 0 {
            self.handle(m, 0, None);
            return;
        }
        self.read_seq += 1;
        self.ahead.push_back(Owned::from(&m, self.read_seq));
        if self.ahead.len() > self.depth {
            let mut front = self.ahead.pop_front().expect("not empty");
            let decoded = front.joint_state.take();
            self.handle(front.as_recorded(), front.seq, decoded);
        }
    }

    /// Handles the messages still held back at the end of the input.
    fn drain(&mut self) {
        while let Some(mut front) = self.ahead.pop_front() {
            let decoded = front.joint_state.take();
            self.handle(front.as_recorded(), front.seq, decoded);
        }
    }

    /// Feeds message number `seq` (`decoded`: its joint state, when decoded ahead),
    /// then queues the joint states read ahead of it.
    fn handle(&mut self, m: RecordedMessage<'_>, seq: u64, decoded: Option<JointState>) {
        self.message(m, decoded);
        self.queue_ahead(seq);
    }

    /// Feeds one message: starts the core at the first input, runs a coalesced update
    /// whose slot has passed, paces, sends the diagnostics when due, then gives the
    /// input to the core (other messages are counted).
    fn message(&mut self, m: RecordedMessage<'_>, decoded: Option<JointState>) {
        self.seen += 1;
        if self.seen.is_multiple_of(1024) {
            (self.progress)(self.seen);
        }
        if self.pacing.stopped() {
            self.summary.skipped += 1;
            return;
        }
        let map = self.map;
        let Some((kind, topic)) = map.kind(&m) else {
            self.summary.other_messages += 1;
            match self.summary.other_topics.get_mut(m.topic) {
                Some((_, n)) => *n += 1,
                None => {
                    self.summary
                        .other_topics
                        .insert(m.topic.to_string(), (m.schema.to_string(), 1));
                }
            }
            return;
        };
        if self.core.is_none() {
            self.start_core(m.log_time);
        }
        let clock = Clock::recorded(self.base, self.base_ns, m.log_time);
        // A coalesced update or held-back markers whose slot has passed run first,
        // at their slots.
        self.run_due(Some(clock.instant));
        if self.pacing.paced() {
            // Recorded timing, scaled.
            self.pacing.wait(m.log_time);
            if self.pacing.stopped() {
                self.summary.skipped += 1;
                return;
            }
        }
        self.diagnostics(&clock, m.log_time);
        match kind {
            Kind::JointState => {
                let msg = decoded.map_or_else(|| decode_cdr::<JointState>(m.data), Ok);
                self.feed(kind, topic, &clock, msg);
            }
            Kind::Contacts => {
                self.feed(kind, topic, &clock, decode_cdr::<HandContactArray>(m.data))
            }
            Kind::Wrench => self.feed(kind, topic, &clock, decode_cdr::<WrenchStamped>(m.data)),
            Kind::Gazebo => self.feed(kind, topic, &clock, decode_cdr::<GzContacts>(m.data)),
            Kind::Parameters => self.parameters(topic, &clock, m.data),
            Kind::Tf | Kind::TfStatic => self.tf(kind, topic, &clock, m.data),
        }
    }

    /// Starts the core at the first input (log time `log_time`), with the default
    /// contact set analysed as the node does at start.
    fn start_core(&mut self, log_time: u64) {
        self.base_ns = log_time;
        let clock = Clock::recorded(self.base, self.base_ns, log_time);
        let mut core = NodeCore::new(
            self.pipeline.take().expect("taken once"),
            self.config,
            self.fqn.clone(),
            &clock,
        );
        core.set_quiet(true);
        if let Some(s) = self.sink.as_mut() {
            if let Some((ch, urdf)) = s.robot_description.take() {
                let msg = crate::ros::robot_description::RobotDescription { data: urdf };
                let _ = s.put(ch, &clock, Time::default(), &msg);
            }
        }
        core.run_update(
            Time::default(),
            &clock,
            &mut tee(&mut self.sink, &mut self.tap),
        );
        self.core = Some(core);
    }

    /// Runs, in time order and each at its slot (paced to it), the core's
    /// coalesced update and its held-back markers that are due by `until` (`None`:
    /// all of them, at the end of the input), as the node's timers do.
    fn run_due(&mut self, until: Option<Instant>) {
        loop {
            let Some(core) = self.core.as_mut() else {
                return;
            };
            let by = |due: Option<Instant>| due.filter(|d| until.is_none_or(|u| *d <= u));
            let update = by(core.pending_due());
            let markers = by(core.markers_due());
            let (due, is_update) = match (update, markers) {
                (Some(u), Some(m)) if m < u => (m, false),
                (Some(u), _) => (u, true),
                (None, Some(m)) => (m, false),
                (None, None) => return,
            };
            let at = Clock {
                instant: due,
                time_ns: self.base_ns + due.duration_since(self.base).as_nanos() as u64,
            };
            self.pacing.wait(at.time_ns);
            let sink = &mut tee(&mut self.sink, &mut self.tap);
            if is_update {
                core.run_pending(&at, sink);
            } else {
                core.run_pending_markers(&at, sink);
            }
        }
    }

    /// Sends the core's diagnostics to the tap every period of recorded time, as the
    /// node's timer does (the first one a period after the start).
    fn diagnostics(&mut self, clock: &Clock, log_time: u64) {
        let (Some(next), Some(t), Some(core)) = (
            self.next_diag.as_mut(),
            self.tap.as_deref_mut(),
            self.core.as_mut(),
        ) else {
            return;
        };
        if *next == 0 {
            *next = self.base_ns + self.diag_ns;
        }
        if log_time >= *next {
            let d = core.diagnostics(clock);
            t.diagnostics(clock, &d);
            while *next <= log_time {
                *next += self.diag_ns;
            }
        }
    }

    /// Gives a decoded input on `topic` to the tap, `--out` and the core, and counts
    /// it; counts an undecodable one (and tells the core).
    fn feed<T: TapInput>(
        &mut self,
        kind: Kind,
        topic: &str,
        clock: &Clock,
        decoded: RecordResult<T>,
    ) {
        let Some(core) = self.core.as_mut() else {
            return;
        };
        match decoded {
            Ok(msg) => {
                if let Some(t) = self.tap.as_deref_mut() {
                    t.input(clock, topic, msg.as_input());
                }
                if let Some(s) = self.sink.as_mut() {
                    if let Some(ch) = s.inputs[kind as usize] {
                        let _ = s.put(ch, clock, msg.stamp(), &msg);
                    }
                }
                msg.feed(core, clock, &mut tee(&mut self.sink, &mut self.tap));
                *self.summary.inputs.entry(topic.to_string()).or_default() += 1;
            }
            Err(e) => {
                self.summary.undecodable += 1;
                core.on_undecodable(
                    T::SOURCE,
                    &e,
                    clock,
                    &mut tee(&mut self.sink, &mut self.tap),
                );
            }
        }
    }

    /// A recorded `/tf` or `/tf_static` message: written to the output and
    /// buffered, as the node does.
    fn tf(&mut self, kind: Kind, topic: &str, clock: &Clock, data: &[u8]) {
        let Some(core) = self.core.as_mut() else {
            return;
        };
        match decode_cdr::<TfMessage>(data) {
            Ok(msg) => {
                if let Some(s) = self.sink.as_mut() {
                    let ch = match s.inputs[kind as usize] {
                        Some(ch) => Some(ch),
                        None => match s.recorder.channel(
                            topic,
                            TfMessage::TYPE,
                            &[offered_qos::tf(kind == Kind::TfStatic)],
                        ) {
                            Ok(ch) => {
                                s.inputs[kind as usize] = Some(ch);
                                Some(ch)
                            }
                            Err(e) => {
                                s.error.get_or_insert(e);
                                None
                            }
                        },
                    };
                    if let Some(ch) = ch {
                        let _ = s.put(ch, clock, msg.stamp(), &msg);
                    }
                }
                core.on_tf(&msg, kind == Kind::TfStatic);
                *self.summary.inputs.entry(topic.to_string()).or_default() += 1;
            }
            Err(e) => {
                self.summary.undecodable += 1;
                core.on_undecodable_other(topic, &e);
            }
        }
    }

    /// Applies a recorded parameter event of the replayed node as the node does
    /// (checked, refusals counted); another node's event is another message.
    fn parameters(&mut self, topic: &str, clock: &Clock, data: &[u8]) {
        let Some(core) = self.core.as_mut() else {
            return;
        };
        let event = match decode_cdr::<params::ParameterEvent>(data) {
            Ok(event) if event.node == self.param_node => event,
            // Another node's parameters.
            Ok(_) => {
                self.summary.other_messages += 1;
                return;
            }
            Err(e) => {
                self.summary.undecodable += 1;
                core.on_undecodable_other(topic, &e);
                return;
            }
        };
        if let Some(s) = self.sink.as_mut() {
            if let Some(ch) = s.inputs[Kind::Parameters as usize] {
                let _ = s.put(ch, clock, Time::default(), &event);
            }
        }
        let (changes, mut refused) = self.runtime.changes_of_event(&event);
        // The node restarts its diagnostics timer on this change.
        for c in &changes {
            if let params::ParamChange::DiagnosticsPeriodS(v) = c {
                self.diag_ns = (v * 1e9) as u64;
            }
        }
        if !changes.is_empty() {
            if let Err(e) =
                core.apply_parameters(&changes, clock, &mut tee(&mut self.sink, &mut self.tap))
            {
                refused.push(e);
            }
        }
        self.summary.parameters_refused += refused.len() as u64;
        let room = 10usize.saturating_sub(self.summary.parameter_refusals.len());
        self.summary
            .parameter_refusals
            .extend(refused.into_iter().take(room));
        *self.summary.inputs.entry(topic.to_string()).or_default() += 1;
    }

    /// Queues the joint states read ahead for analysis on the prefetch thread, after
    /// message `seq` has been fed (so that the predicted joint values continue from
    /// the ones it set), up to the next contact set or until the queue is full.
    fn queue_ahead(&mut self, seq: u64) {
        let Some(core) = self.core.as_mut() else {
            return;
        };
        if self.depth > 0 {
            core.pipeline_mut().prefetch_retire_before(seq);
        }
        for a in self.ahead.iter_mut() {
            if a.seq <= self.queued_upto {
                continue;
            }
            match self.map.kind(&a.as_recorded()) {
                Some((Kind::JointState, _)) => {
                    if a.joint_state.is_none() {
                        a.joint_state = decode_cdr::<JointState>(&a.data).ok();
                    }
                    if let Some(js) = a.joint_state.as_ref() {
                        // Without a rate limit each joint state is an update at
                        // its log time (which the ε forecast needs); coalesced
                        // updates run at slots instead.
                        let at = core
                            .min_period()
                            .is_none()
                            .then(|| Clock::recorded(self.base, self.base_ns, a.log_time).instant);
                        let queued = core.pipeline_mut().prefetch_joint_positions_at(
                            &js.name,
                            &js.position,
                            a.seq,
                            at,
                        );
                        if !queued {
                            // Full: this message again after the next one.
                            break;
                        }
                    }
                }
                // A new contact set: what follows is analysed with it, once set.
                Some((Kind::Contacts | Kind::Gazebo, _)) => break,
                _ => {}
            }
            self.queued_upto = a.seq;
        }
    }

    /// Ends the replay: runs the update still pending, collects the counts of the
    /// core and the tap, finishes `--out`.
    fn finish(mut self, read: ReadReport, wall: Instant) -> RecordResult<ReplaySummary> {
        (self.progress)(self.seen);
        self.summary.skipped += self.skipped_unread;
        self.summary.read = read;
        self.run_due(None);
        if let Some(core) = self.core.take() {
            self.summary.stats = core.stats.clone();
            self.summary.prefetch = core.pipeline().prefetch_stats();
        }
        let mut summary = self.summary;
        summary.stopped = self.pacing.stopped();
        if let Some(t) = self.tap.as_deref() {
            (summary.published, summary.publish_failures) = t.sent();
        }
        if let Some(s) = self.sink {
            if let Some(e) = s.error {
                return Err(e);
            }
            summary.written = s.recorder.messages();
            s.recorder.finish()?;
        }
        summary.wall_s = wall.elapsed().as_secs_f64();
        Ok(summary)
    }
}

fn tee<'a, W: Write + Seek>(
    mcap: &'a mut Option<McapSink<W>>,
    tap: &'a mut Option<&mut dyn ReplayTap>,
) -> Tee<'a, W> {
    Tee {
        mcap: mcap.as_mut(),
        tap: match tap {
            Some(t) => Some(&mut **t),
            None => None,
        },
    }
}
