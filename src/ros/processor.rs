//! The node's message → pipeline → message conversion, without ROS I/O: the node
//! ([`super::run_with_pipeline`]) and offline replay ([`crate::replay`]) both
//! drive a [`NodeCore`], so both give the same GraspState for the same inputs.
//!
//! Time comes in from outside as a [`Clock`]: the node passes the wall clock, replay
//! the recorded receive time, so the rate limits (`max_rate_hz`, `forces.max_rate_hz`,
//! `ferrari_canny.rate_hz`) behave in replay as they did when recording and a replay
//! is deterministic. (Only the measured durations `compute_time_us` and
//! `force_solve_time_us` differ between runs.)

use super::convert::status_code;
use super::msgs::*;
use super::tf::{map_point, rotate, TfBuffer};
use super::{contact_set, fill_grasp_state, gz_located_contacts, markers};
use crate::ros::config::{GazeboConfig, NodeConfig};
use crate::ros::resolve_topic;
use crate::stream::{ForcesStatus, InputRejection, OutputStatus, Pipeline, RejectReason};
use std::collections::{BTreeMap, HashMap};
use std::time::{Duration as StdDuration, Instant};

/// The time of an event: a monotonic instant for rate limits and the ROS time
/// (ns since the epoch) for stamps.
#[derive(Debug, Clone, Copy)]
pub struct Clock {
    /// Monotonic time, for rate limits.
    pub instant: Instant,
    /// ROS time, ns since the epoch: the stamp of outputs whose input had none, and
    /// the log time of recorded messages.
    pub time_ns: u64,
}

impl Clock {
    /// Now: the monotonic clock, and the ROS time derived from it (the system time at
    /// the first call plus the monotonic time since), so that differences of
    /// recorded times are exactly the differences the rate limits saw and a replay
    /// takes the same decisions.
    pub fn now() -> Self {
        static BASE: std::sync::OnceLock<(Instant, u64)> = std::sync::OnceLock::new();
        let (i0, t0) =
            *BASE.get_or_init(|| (Instant::now(), crate::ros::msgs::time_ns(&Time::now())));
        let instant = Instant::now();
        Clock {
            instant,
            time_ns: t0 + instant.duration_since(i0).as_nanos() as u64,
        }
    }

    /// A clock at `time_ns`, its instant `base` + (`time_ns` − `base_ns`): the
    /// recorded timeline of a replay.
    pub fn recorded(base: Instant, base_ns: u64, time_ns: u64) -> Self {
        Clock {
            instant: base + StdDuration::from_nanos(time_ns.saturating_sub(base_ns)),
            time_ns,
        }
    }
}

/// Where a [`NodeCore`]'s outputs go (ROS publishers, an MCAP file).
pub trait OutputSink {
    /// A GraspState (every update).
    ///
    /// # Errors
    /// A description of why it could not be sent (logged, rate-limited).
    fn grasp_state(&mut self, clock: &Clock, msg: &GraspState) -> Result<(), String>;
    /// The net contact wrench G·λ (updates with fresh optimal forces).
    ///
    /// # Errors
    /// As [`OutputSink::grasp_state`].
    fn object_wrench(&mut self, clock: &Clock, msg: &WrenchStamped) -> Result<(), String>;
    /// Markers (when the config enables them; the latest state's, at most
    /// `markers_rate_hz` times a second).
    ///
    /// # Errors
    /// As [`OutputSink::grasp_state`].
    fn markers(&mut self, clock: &Clock, msg: &MarkerArray) -> Result<(), String>;
}

/// An [`OutputSink`] that drops everything (counts only).
#[derive(Debug, Default)]
pub struct NullSink {
    /// GraspStates received.
    pub states: u64,
}

impl OutputSink for NullSink {
    fn grasp_state(&mut self, _: &Clock, _: &GraspState) -> Result<(), String> {
        self.states += 1;
        Ok(())
    }
    fn object_wrench(&mut self, _: &Clock, _: &WrenchStamped) -> Result<(), String> {
        Ok(())
    }
    fn markers(&mut self, _: &Clock, _: &MarkerArray) -> Result<(), String> {
        Ok(())
    }
}

/// Which input a rejection came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(crate) enum Input {
    JointState,
    Contacts,
    Wrench,
    Gazebo,
}

impl Input {
    pub(crate) const ALL: [Input; 4] = [
        Input::JointState,
        Input::Contacts,
        Input::Wrench,
        Input::Gazebo,
    ];

    pub(crate) fn name(self) -> &'static str {
        match self {
            Input::JointState => "joint_states",
            Input::Contacts => "contacts",
            Input::Wrench => "external_wrench",
            Input::Gazebo => "gz_contacts",
        }
    }
}

/// Counters for `/diagnostics` and the replay summary.
#[derive(Debug, Default, Clone)]
#[allow(missing_docs)]
pub struct Stats {
    pub received: BTreeMap<&'static str, u64>,
    pub rejected_by_input: BTreeMap<&'static str, u64>,
    pub rejected_by_reason: BTreeMap<&'static str, u64>,
    pub undecodable: u64,
    pub unknown_joint_names: u64,
    /// Joint states none of whose names is a joint of the hand (they change nothing).
    pub joint_states_unmatched: u64,
    /// The names of the first such joint state.
    pub first_unmatched_names: Vec<String>,
    pub gz_ignored_contacts: u64,
    /// Transforms of `/tf` and `/tf_static` refused (non-finite, malformed).
    pub tf_refused: u64,
    pub updates: u64,
    pub coalesced: u64,
    // since the last diagnostics message
    pub window_updates: u64,
    pub window_compute_sum: f64,
    pub window_compute_max: f64,
    pub window_publish_sum: f64,
    pub window_publish_max: f64,
    pub last_compute: f64,
    pub window_start: Option<Instant>,
    // force stage and ε, since start
    pub force_solves: u64,
    pub forces_optimal: u64,
    pub forces_infeasible: u64,
    pub forces_failed: u64,
    pub epsilon_evaluations: u64,
    // since the last diagnostics message
    pub window_solves: u64,
    pub window_solve_sum: f64,
    pub window_solve_max: f64,
    pub window_epsilon_max: f64,
    // outputs, since start
    pub states_published: u64,
    pub states_by_status: std::collections::BTreeMap<u8, u64>,
    pub wrenches_published: u64,
    pub markers_published: u64,
    /// Run-time parameter changes applied.
    pub parameter_changes: u64,
    /// When the last joint state arrived.
    pub last_joint_state: Option<Instant>,
    // input messages and rejections since the last diagnostics message, and how
    // many diagnostics windows in a row rejected most of their inputs
    pub window_received: u64,
    pub window_rejected: u64,
    pub rejecting_windows: u32,
    /// The last rejection's message.
    pub last_rejection: String,
}

/// Diagnostics windows in a row that rejected at least half their input messages
/// before `/diagnostics` says ERROR.
pub const SUSTAINED_REJECTION_WINDOWS: u32 = 2;
/// Refuses a contact set of `n` contacts over `max`, naming the limit.
fn too_many_contacts(n: usize, max: usize) -> Result<(), InputRejection> {
    if n > max {
        Err(InputRejection {
            reason: RejectReason::TooManyContacts,
            message: format!("contacts: {n} contacts, more than max_contacts = {max}"),
        })
    } else {
        Ok(())
    }
}

/// At most one log line per kind per period, with a count of the suppressed ones.
struct RateLimitedLog {
    last: HashMap<String, (Instant, u64)>,
    period: StdDuration,
    quiet: bool,
}

impl RateLimitedLog {
    fn log(&mut self, kind: &str, message: &str) {
        if self.quiet {
            return;
        }
        let now = Instant::now();
        match self.last.get_mut(kind) {
            Some((t, suppressed)) if now.duration_since(*t) < self.period => *suppressed += 1,
            Some((t, suppressed)) => {
                crate::ros::log::warn(&format!("{message} ({suppressed} similar suppressed)"));
                *t = now;
                *suppressed = 0;
            }
            None => {
                crate::ros::log::warn(message);
                self.last.insert(kind.to_string(), (now, 0));
            }
        }
    }
}

/// An output sink that keeps the last GraspState only.
#[derive(Default)]
struct LastState(Option<GraspState>);

impl OutputSink for LastState {
    fn grasp_state(&mut self, _: &Clock, msg: &GraspState) -> Result<(), String> {
        self.0 = Some(msg.clone());
        Ok(())
    }
    fn object_wrench(&mut self, _: &Clock, _: &WrenchStamped) -> Result<(), String> {
        Ok(())
    }
    fn markers(&mut self, _: &Clock, _: &MarkerArray) -> Result<(), String> {
        Ok(())
    }
}

/// The node's state between messages: the pipeline and what the node adds around
/// it (rate limit of updates, counters, reused output messages).
pub struct NodeCore {
    pipeline: Pipeline,
    /// The hand frame: the frame of every output, and of inputs after TF.
    frame_id: String,
    /// The transforms of `/tf` and `/tf_static`.
    tf: TfBuffer,
    node_name: String,
    state_msg: GraspState,
    /// Counters (diagnostics, replay summary).
    pub stats: Stats,
    log: RateLimitedLog,
    min_period: Option<StdDuration>,
    last_update: Option<Instant>,
    /// A coalesced update waiting for its slot: the stamp of its last input.
    pending: Option<Time>,
    gazebo: Option<GazeboConfig>,
    optimize_forces: bool,
    markers: bool,
    /// Shortest time between marker messages (`markers_rate_hz`).
    markers_period: Option<StdDuration>,
    /// When the last marker message was published.
    last_markers: Option<Instant>,
    /// The header of the latest GraspState when its markers wait for their slot.
    markers_pending: Option<Header>,
    /// Force arrows in the last marker message.
    force_arrows: usize,
    /// When the core started (diagnostics: no joint state yet).
    started: Instant,
    joint_state_timeout: StdDuration,
    hand_name: String,
    /// Most contacts of a contact set (`max_contacts`).
    max_contacts: usize,
    /// The resolved topic of each input, in [`Input::ALL`] order (in messages).
    topics: [String; 4],
}

impl NodeCore {
    /// A core around `pipeline` (built from `config`), starting at `clock`.
    pub fn new(pipeline: Pipeline, config: &NodeConfig, node_name: String, clock: &Clock) -> Self {
        let hand_name = pipeline.hand().name.clone();
        NodeCore {
            frame_id: config.hand_frame(pipeline.hand()),
            tf: TfBuffer::new(),
            pipeline,
            node_name,
            state_msg: GraspState::default(),
            stats: Stats {
                window_start: Some(clock.instant),
                ..Stats::default()
            },
            log: RateLimitedLog {
                last: HashMap::new(),
                period: StdDuration::from_secs(5),
                quiet: false,
            },
            min_period: crate::ros::config::period(config.max_rate_hz),
            last_update: None,
            pending: None,
            gazebo: config.gazebo.clone(),
            optimize_forces: config.forces.optimize,
            markers: config.markers,
            markers_period: crate::ros::config::period(config.markers_rate_hz),
            last_markers: None,
            markers_pending: None,
            force_arrows: 0,
            started: clock.instant,
            joint_state_timeout: StdDuration::from_secs_f64(config.joint_state_timeout_s),
            hand_name,
            max_contacts: config.max_contacts,
            topics: Input::ALL.map(|i| {
                let t = &config.topics;
                let topic = match i {
                    Input::JointState => t.joint_states.as_str(),
                    Input::Contacts => t.contacts.as_str(),
                    Input::Wrench => t.external_wrench.as_str(),
                    Input::Gazebo => config
                        .gazebo
                        .as_ref()
                        .map_or("gz_contacts", |g| g.topic.as_str()),
                };
                resolve_topic(topic, &config.namespace)
            }),
        }
    }

    /// Silences the warning lines (replay reports counts instead).
    pub fn set_quiet(&mut self, quiet: bool) {
        self.log.quiet = quiet;
    }

    /// The pipeline.
    pub fn pipeline(&self) -> &Pipeline {
        &self.pipeline
    }

    /// The pipeline, to queue speculative analyses (replay).
    pub fn pipeline_mut(&mut self) -> &mut Pipeline {
        &mut self.pipeline
    }

    /// The analysis rate limit's period (`max_rate_hz`), if any.
    pub fn min_period(&self) -> Option<StdDuration> {
        self.min_period
    }

    /// The shortest time between marker messages (`markers_rate_hz`), if any.
    pub fn markers_period(&self) -> Option<StdDuration> {
        self.markers_period
    }

    /// The stamp of a coalesced update waiting for its slot.
    pub fn pending(&self) -> Option<Time> {
        self.pending
    }

    /// When the waiting update's slot opens (`None`: nothing waits).
    pub fn pending_due(&self) -> Option<Instant> {
        self.pending?;
        Some(match (self.last_update, self.min_period) {
            // `p` is at most 10⁶ s (`check_rate`); an overflow would mean never.
            (Some(t), Some(p)) => return t.checked_add(p),
            (Some(t), None) => t,
            (None, _) => return None,
        })
    }

    /// Logs a warning (rate-limited per kind).
    pub fn warn(&mut self, kind: &str, message: &str) {
        self.log.log(kind, message);
    }

    fn header(&self, stamp: Time, clock: &Clock) -> Header {
        Header {
            stamp: if stamp.is_zero() {
                crate::ros::msgs::ns_time(clock.time_ns)
            } else {
                stamp
            },
            frame_id: self.frame_id.clone(),
        }
    }

    fn publish_state(&mut self, header: &Header, clock: &Clock, sink: &mut dyn OutputSink) {
        let out = self.pipeline.output();
        fill_grasp_state(
            out,
            self.pipeline.joint_names(),
            header,
            &mut self.state_msg,
        );
        self.stats.states_published += 1;
        *self
            .stats
            .states_by_status
            .entry(status_code(out.status))
            .or_default() += 1;
        if let Err(e) = sink.grasp_state(clock, &self.state_msg) {
            self.log
                .log("publish", &format!("cannot publish GraspState: {e}"));
        }
        if let Some(w) = out.object_wrench {
            let msg = WrenchStamped {
                header: header.clone(),
                wrench: Wrench {
                    force: [w[0], w[1], w[2]].into(),
                    torque: [w[3], w[4], w[5]].into(),
                },
            };
            self.stats.wrenches_published += 1;
            if let Err(e) = sink.object_wrench(clock, &msg) {
                self.log
                    .log("publish", &format!("cannot publish object wrench: {e}"));
            }
        }
        if self.markers {
            let due = match (self.markers_period, self.last_markers) {
                (Some(p), Some(t)) => clock.instant.saturating_duration_since(t) >= p,
                _ => true,
            };
            if due {
                self.publish_markers(header, clock, sink);
            } else {
                self.markers_pending = Some(header.clone());
            }
        }
    }

    /// Publishes the markers of the pipeline's output (the latest GraspState's,
    /// stamped with its `header`).
    fn publish_markers(&mut self, header: &Header, clock: &Clock, sink: &mut dyn OutputSink) {
        let out = self.pipeline.output();
        let m = markers(out, header, self.force_arrows);
        self.force_arrows = out.contact_forces.len();
        self.markers_pending = None;
        self.last_markers = Some(clock.instant);
        self.stats.markers_published += 1;
        if let Err(e) = sink.markers(clock, &m) {
            self.log
                .log("publish", &format!("cannot publish markers: {e}"));
        }
    }

    /// When the latest state's markers, held back by `markers_rate_hz`, are due
    /// (`None`: none wait).
    pub fn markers_due(&self) -> Option<Instant> {
        self.markers_pending.as_ref()?;
        match (self.last_markers, self.markers_period) {
            // `p` is at most 10⁶ s (`check_rate`); an overflow would mean never.
            (Some(t), Some(p)) => t.checked_add(p),
            _ => self.last_markers,
        }
    }

    /// Publishes the latest state's markers if they wait and are due at `clock`.
    pub fn run_pending_markers(&mut self, clock: &Clock, sink: &mut dyn OutputSink) {
        if self.markers_due().is_some_and(|due| due <= clock.instant) {
            if let Some(header) = self.markers_pending.take() {
                self.publish_markers(&header, clock, sink);
            }
        }
    }

    /// An input changed: update now, or at the next slot under the rate limit.
    fn request_update(&mut self, stamp: Time, clock: &Clock, sink: &mut dyn OutputSink) {
        if let (Some(period), Some(last)) = (self.min_period, self.last_update) {
            if clock.instant.saturating_duration_since(last) < period {
                if self.pending.is_some() {
                    self.stats.coalesced += 1;
                }
                self.pending = Some(stamp);
                return;
            }
        }
        self.run_update(stamp, clock, sink);
    }

    /// Runs the waiting coalesced update, if any (at its slot).
    pub fn run_pending(&mut self, clock: &Clock, sink: &mut dyn OutputSink) {
        if let Some(stamp) = self.pending {
            self.run_update(stamp, clock, sink);
        }
    }

    /// Runs one update now and publishes its outputs (stamp: of the input that
    /// caused it; zero: the clock's time).
    pub fn run_update(&mut self, stamp: Time, clock: &Clock, sink: &mut dyn OutputSink) {
        let t0 = Instant::now();
        self.pending = None;
        self.last_update = Some(clock.instant);
        let header = self.header(stamp, clock);
        let compute = self.pipeline.update_at(clock.instant).compute_time_us;
        self.publish_state(&header, clock, sink);
        let total = t0.elapsed().as_secs_f64() * 1e6;
        let s = &mut self.stats;
        s.updates += 1;
        s.window_updates += 1;
        s.last_compute = compute;
        s.window_compute_sum += compute;
        s.window_compute_max = s.window_compute_max.max(compute);
        s.window_publish_sum += total;
        s.window_publish_max = s.window_publish_max.max(total);
        let out = self.pipeline.output();
        if out.forces_solved {
            s.force_solves += 1;
            s.window_solves += 1;
            s.window_solve_sum += out.force_solve_time_us;
            s.window_solve_max = s.window_solve_max.max(out.force_solve_time_us);
            match out.forces_status {
                ForcesStatus::Optimal => s.forces_optimal += 1,
                ForcesStatus::Infeasible => s.forces_infeasible += 1,
                ForcesStatus::NumericalFailure => s.forces_failed += 1,
                ForcesStatus::NotComputed => {}
            }
            if out.forces_status == ForcesStatus::NumericalFailure {
                let m = out.message.clone();
                self.log.log("forces:numerical_failure", &m);
            }
        }
        if out.epsilon_evaluated {
            s.epsilon_evaluations += 1;
            s.window_epsilon_max = s.window_epsilon_max.max(out.epsilon_time_us);
        }
    }

    fn rejected(
        &mut self,
        input: Input,
        stamp: Time,
        r: &InputRejection,
        clock: &Clock,
        sink: &mut dyn OutputSink,
    ) {
        *self
            .stats
            .rejected_by_input
            .entry(input.name())
            .or_default() += 1;
        *self
            .stats
            .rejected_by_reason
            .entry(r.reason.name())
            .or_default() += 1;
        self.stats.window_rejected += 1;
        self.stats.last_rejection = format!("{}: {}", input.name(), r.message);
        self.log.log(
            &format!("{}:{}", input.name(), r.reason.name()),
            &format!("rejected {} message: {}", input.name(), r.message),
        );
        let header = self.header(stamp, clock);
        self.pipeline.reject_output(r);
        self.publish_state(&header, clock, sink);
    }

    /// A `sensor_msgs/JointState`.
    pub fn on_joint_state(&mut self, msg: &JointState, clock: &Clock, sink: &mut dyn OutputSink) {
        *self.stats.received.entry("joint_states").or_default() += 1;
        self.stats.window_received += 1;
        self.stats.last_joint_state = Some(clock.instant);
        match self.apply_joint_state(msg) {
            Ok(()) => self.request_update(msg.header.stamp, clock, sink),
            Err(r) => self.rejected(Input::JointState, msg.header.stamp, &r, clock, sink),
        }
    }

    /// Sets the joint values of `msg`, or why not.
    fn apply_joint_state(&mut self, msg: &JointState) -> Result<(), InputRejection> {
        let effect = self
            .pipeline
            .set_joint_positions(&msg.name, &msg.position)?;
        self.stats.unknown_joint_names += effect.unknown as u64;
        if effect.matched == 0 {
            self.stats.joint_states_unmatched += 1;
            if self.stats.first_unmatched_names.is_empty() {
                self.stats.first_unmatched_names.clone_from(&msg.name);
            }
        }
        Ok(())
    }

    /// A `graspkit_msgs/HandContactArray`.
    pub fn on_contacts(
        &mut self,
        msg: &HandContactArray,
        clock: &Clock,
        sink: &mut dyn OutputSink,
    ) {
        *self.stats.received.entry("contacts").or_default() += 1;
        self.stats.window_received += 1;
        match self.apply_contacts(msg) {
            // A contact change is analysed at once, whatever the rate limit.
            Ok(()) => self.run_update(msg.header.stamp, clock, sink),
            Err(r) => self.rejected(Input::Contacts, msg.header.stamp, &r, clock, sink),
        }
    }

    /// Sets the contact set of `msg`, or why not.
    fn apply_contacts(&mut self, msg: &HandContactArray) -> Result<(), InputRejection> {
        self.check_contact_count(msg.contacts.len())?;
        let mut set = contact_set(msg)?;
        // The object centre is a point in the message's frame.
        if let Some(c) = set.object_center {
            if let Some(t) = self.to_hand(&msg.header, "header.frame_id")? {
                set.object_center = Some(map_point(&t, c));
            }
        }
        self.pipeline.set_contacts(&set)
    }

    /// A `ros_gz_interfaces/Contacts` (ignored without a `gazebo` config).
    pub fn on_gz_contacts(&mut self, msg: &GzContacts, clock: &Clock, sink: &mut dyn OutputSink) {
        *self.stats.received.entry("gz_contacts").or_default() += 1;
        self.stats.window_received += 1;
        let Some(gz) = &self.gazebo else { return };
        let kind = gz.contact_type;
        let friction = gz.mu;
        let max = self.max_contacts;
        let mut header = msg.header.clone();
        if header.frame_id.is_empty() {
            if let Some(f) = &gz.frame_id {
                header.frame_id = f.clone();
            }
        }
        let result = gz_located_contacts(msg, gz).and_then(|(mut located, ignored)| {
            self.stats.gz_ignored_contacts += ignored as u64;
            too_many_contacts(located.len(), max)?;
            if let Some(t) = self.to_hand(&header, "header.frame_id")? {
                for c in &mut located {
                    c.position = map_point(&t, c.position);
                    c.normal = rotate(&t, c.normal);
                }
            }
            self.pipeline.set_located_contacts(&located, kind, friction)
        });
        match result {
            // Gazebo reports at the simulation rate: subject to the rate limit.
            Ok(()) => self.request_update(msg.header.stamp, clock, sink),
            Err(r) => self.rejected(Input::Gazebo, msg.header.stamp, &r, clock, sink),
        }
    }

    /// A `geometry_msgs/WrenchStamped` external load.
    pub fn on_wrench(&mut self, msg: &WrenchStamped, clock: &Clock, sink: &mut dyn OutputSink) {
        *self.stats.received.entry("external_wrench").or_default() += 1;
        self.stats.window_received += 1;
        match self.apply_wrench(msg) {
            Ok(()) => {
                // Only the force stage depends on the load.
                if self.optimize_forces && self.pipeline.has_force_stage() {
                    self.request_update(msg.header.stamp, clock, sink);
                }
            }
            Err(r) => self.rejected(Input::Wrench, msg.header.stamp, &r, clock, sink),
        }
    }

    /// Sets the load of `msg`: force and torque (about the object centre) expressed
    /// in the message's frame, rotated into the hand frame.
    fn apply_wrench(&mut self, msg: &WrenchStamped) -> Result<(), InputRejection> {
        let (f, t) = (msg.wrench.force, msg.wrench.torque);
        let (f, t) = match self.to_hand(&msg.header, "header.frame_id")? {
            Some(tf) => (rotate(&tf, [f.x, f.y, f.z]), rotate(&tf, [t.x, t.y, t.z])),
            None => ([f.x, f.y, f.z], [t.x, t.y, t.z]),
        };
        self.pipeline
            .set_external_wrench([f[0], f[1], f[2], t[0], t[1], t[2]])
    }

    /// A core for one request (`~/analyze`): around `pipeline`, a fresh one of the
    /// same hand, with this core's current settings, transforms and limits.
    ///
    /// # Errors
    /// The settings do not apply to `pipeline` (another hand).
    pub fn request_core(
        &self,
        mut pipeline: Pipeline,
        config: &NodeConfig,
        clock: &Clock,
    ) -> Result<NodeCore, String> {
        pipeline
            .set_settings(self.pipeline.settings().clone())
            .map_err(|e| e.message)?;
        if self.optimize_forces && self.pipeline.has_force_stage() {
            pipeline.set_force_stage(Box::new(crate::stream::OptimizerStage::new()));
        }
        let mut core = NodeCore::new(pipeline, config, self.node_name.clone(), clock);
        core.frame_id = self.frame_id.clone();
        core.tf = self.tf.clone();
        core.max_contacts = self.max_contacts;
        core.optimize_forces = self.optimize_forces;
        core.markers = false;
        core.set_quiet(true);
        Ok(core)
    }

    /// One analysis of a contact set, an optional load and a joint state (in this
    /// order, as a `~/analyze` request gives them): the GraspState, with status
    /// INVALID_INPUT and the reason when one of them is refused.
    pub fn analyze_once(
        &mut self,
        joint_state: &JointState,
        contacts: &HandContactArray,
        wrench: Option<&WrenchStamped>,
        clock: &Clock,
    ) -> GraspState {
        let mut sink = LastState::default();
        let stamp = joint_state.header.stamp;
        let result = self
            .apply_contacts(contacts)
            .map_err(|r| (Input::Contacts, r))
            .and_then(|()| match wrench {
                Some(w) => self.apply_wrench(w).map_err(|r| (Input::Wrench, r)),
                None => Ok(()),
            })
            .and_then(|()| {
                self.apply_joint_state(joint_state)
                    .map_err(|r| (Input::JointState, r))
            });
        match result {
            Ok(()) => self.run_update(stamp, clock, &mut sink),
            Err((input, r)) => self.rejected(input, stamp, &r, clock, &mut sink),
        }
        sink.0.unwrap_or_default()
    }

    /// A `tf2_msgs/TFMessage` of `/tf` (`is_static` false) or `/tf_static`: its
    /// transforms go into the buffer; refused ones are counted and logged.
    pub fn on_tf(&mut self, msg: &TfMessage, is_static: bool) {
        let name = if is_static { "tf_static" } else { "tf" };
        *self.stats.received.entry(name).or_default() += 1;
        let refused = self.tf.insert(&msg.transforms, is_static);
        if !refused.is_empty() {
            self.stats.tf_refused += refused.len() as u64;
            self.log.log(
                name,
                &format!(
                    "/{name}: {} transform(s) refused: {}",
                    refused.len(),
                    refused.join("; ")
                ),
            );
        }
    }

    /// The transform from the frame of `header` to the hand frame: `None` for the
    /// hand frame itself or an empty frame (taken as the hand frame), at the
    /// header's stamp (zero: the latest).
    ///
    /// # Errors
    /// No transform is known: the rejection names the frame and why.
    fn to_hand(
        &self,
        header: &Header,
        field: &str,
    ) -> Result<Option<nalgebra::Isometry3<f64>>, InputRejection> {
        let frame = header.frame_id.trim_start_matches('/');
        if frame.is_empty() || frame == self.frame_id {
            return Ok(None);
        }
        self.tf
            .lookup(&self.frame_id, frame, time_ns(&header.stamp))
            .map(Some)
            .map_err(|e| InputRejection {
                reason: RejectReason::UnknownFrame,
                message: format!(
                    "{field} `{frame}`: no transform to the hand frame `{}`: {e}",
                    self.frame_id
                ),
            })
    }

    /// Refuses a contact set of `n` contacts over `max_contacts`.
    fn check_contact_count(&self, n: usize) -> Result<(), InputRejection> {
        too_many_contacts(n, self.max_contacts)
    }

    /// An input message that could not be decoded: counted, logged (rate-limited)
    /// and answered by a GraspState with status INVALID_INPUT naming the topic, as
    /// a rejected message is; the inputs in force stay.
    pub(crate) fn on_undecodable(
        &mut self,
        input: Input,
        e: &dyn std::fmt::Debug,
        clock: &Clock,
        sink: &mut dyn OutputSink,
    ) {
        self.stats.undecodable += 1;
        let topic = &self.topics[input as usize];
        let r = InputRejection {
            reason: RejectReason::Undecodable,
            message: format!("cannot decode a message on {topic}: {e:?}"),
        };
        self.rejected(input, Time::default(), &r, clock, sink);
    }

    /// A message on `topic` that could not be decoded and is not an input of the
    /// analysis (a recorded parameter event): counted and logged.
    pub fn on_undecodable_other(&mut self, topic: &str, e: &dyn std::fmt::Debug) {
        self.stats.undecodable += 1;
        self.log.log(
            &format!("undecodable:{topic}"),
            &format!("cannot decode a message on {topic}: {e:?}"),
        );
    }

    /// Applies accepted run-time parameter changes ([`super::params`]) and analyses
    /// at once with the new settings, whatever the rate limit (as a contact change
    /// is). Turning force optimisation on plugs in the built-in optimiser if the
    /// pipeline has no force stage.
    ///
    /// # Errors
    /// Settings the pipeline refuses (nothing changes then, nothing is published).
    pub fn apply_parameters(
        &mut self,
        changes: &[super::params::ParamChange],
        clock: &Clock,
        sink: &mut dyn OutputSink,
    ) -> Result<(), String> {
        let mut settings = self.pipeline.settings().clone();
        let mut own = super::params::CoreSettings {
            min_period: self.min_period,
            markers: self.markers,
            markers_period: self.markers_period,
            max_contacts: self.max_contacts,
        };
        for c in changes {
            c.apply(&mut settings, &mut own);
        }
        let optimize = settings.optimize_forces;
        self.pipeline
            .set_settings(settings)
            .map_err(|e| e.message)?;
        if optimize && !self.pipeline.has_force_stage() {
            self.pipeline
                .set_force_stage(Box::new(crate::stream::OptimizerStage::new()));
        }
        self.optimize_forces = optimize;
        self.min_period = own.min_period;
        self.markers = own.markers;
        if !self.markers {
            self.markers_pending = None;
        }
        self.markers_period = own.markers_period;
        self.max_contacts = own.max_contacts;
        self.stats.parameter_changes += changes.len() as u64;
        self.run_update(Time::default(), clock, sink);
        Ok(())
    }

    /// The diagnostics message of the window since the last call.
    pub fn diagnostics(&mut self, clock: &Clock) -> DiagnosticArray {
        let now = clock.instant;
        let s = &mut self.stats;
        let elapsed = s
            .window_start
            .map_or(0.0, |t| now.duration_since(t).as_secs_f64());
        let rate = if elapsed > 0.0 {
            s.window_updates as f64 / elapsed
        } else {
            0.0
        };
        let n = s.window_updates.max(1) as f64;
        let out = self.pipeline.output();
        let analysis_level = match (out.status, out.forces_status) {
            (OutputStatus::Ok, ForcesStatus::NumericalFailure) => DiagnosticStatus::WARN,
            (OutputStatus::Ok, _) => DiagnosticStatus::OK,
            _ => DiagnosticStatus::WARN,
        };
        if s.window_received > 0 && 2 * s.window_rejected >= s.window_received {
            s.rejecting_windows += 1;
        } else {
            s.rejecting_windows = 0;
        }
        let topic = &self.topics[0];
        let timeout = self.joint_state_timeout.as_secs_f64();
        let (level, message) = if s.rejecting_windows >= SUSTAINED_REJECTION_WINDOWS {
            (
                DiagnosticStatus::ERROR,
                format!(
                    "{} of {} input messages rejected in the last {elapsed:.1} s, for {} periods in a row; last: {}",
                    s.window_rejected, s.window_received, s.rejecting_windows, s.last_rejection
                ),
            )
        } else if let Some(t) = s.last_joint_state {
            let since = now.duration_since(t).as_secs_f64();
            if since > timeout {
                (
                    DiagnosticStatus::STALE,
                    format!("no joint state on {topic} for {since:.1} s (joint_state_timeout_s {timeout} s): the analysis is of the last posture received"),
                )
            } else {
                (analysis_level, String::new())
            }
        } else {
            let since = now.duration_since(self.started).as_secs_f64();
            let message = if since > timeout {
                format!("no joint state received on {topic} in {since:.1} s since start")
            } else {
                format!("waiting for the first joint state on {topic}")
            };
            (DiagnosticStatus::WARN, message)
        };
        let kv = |k: &str, v: String| KeyValue {
            key: k.into(),
            value: v,
        };
        let mut values = vec![
            kv("status", format!("{:?}", out.status)),
            kv("status_code", status_code(out.status).to_string()),
            kv("updates", s.updates.to_string()),
            kv("update_rate_hz", format!("{rate:.3}")),
            kv("compute_time_us_last", format!("{:.1}", s.last_compute)),
            kv(
                "compute_time_us_mean",
                format!("{:.1}", s.window_compute_sum / n),
            ),
            kv(
                "compute_time_us_max",
                format!("{:.1}", s.window_compute_max),
            ),
            kv(
                "update_and_publish_us_mean",
                format!("{:.1}", s.window_publish_sum / n),
            ),
            kv(
                "update_and_publish_us_max",
                format!("{:.1}", s.window_publish_max),
            ),
            kv("coalesced_updates", s.coalesced.to_string()),
            kv("undecodable_messages", s.undecodable.to_string()),
            kv("unknown_joint_names", s.unknown_joint_names.to_string()),
            kv("gz_ignored_contacts", s.gz_ignored_contacts.to_string()),
            kv("hand_frame", self.frame_id.clone()),
            kv("tf_frames", self.tf.len().to_string()),
            kv("tf_refused", s.tf_refused.to_string()),
            kv(
                "forces",
                if !self.optimize_forces {
                    "not computed: force optimisation is off".into()
                } else if self.pipeline.has_force_stage() {
                    "optimised".into()
                } else {
                    "not computed: no force optimiser in this build".into()
                },
            ),
            kv("forces_status", format!("{:?}", out.forces_status)),
            kv("force_solves", s.force_solves.to_string()),
            kv("forces_optimal", s.forces_optimal.to_string()),
            kv("forces_infeasible", s.forces_infeasible.to_string()),
            kv("forces_numerical_failure", s.forces_failed.to_string()),
            kv(
                "force_solve_us_mean",
                format!("{:.1}", s.window_solve_sum / s.window_solves.max(1) as f64),
            ),
            kv("force_solve_us_max", format!("{:.1}", s.window_solve_max)),
            kv(
                "ferrari_canny_evaluations",
                s.epsilon_evaluations.to_string(),
            ),
            kv("parameter_changes", s.parameter_changes.to_string()),
            kv(
                "ferrari_canny_time_us_max",
                format!("{:.1}", s.window_epsilon_max),
            ),
        ];
        for input in Input::ALL {
            let name = input.name();
            values.push(kv(
                &format!("received_{name}"),
                s.received.get(name).copied().unwrap_or(0).to_string(),
            ));
            values.push(kv(
                &format!("rejected_{name}"),
                s.rejected_by_input
                    .get(name)
                    .copied()
                    .unwrap_or(0)
                    .to_string(),
            ));
        }
        let total: u64 = s.rejected_by_input.values().sum();
        values.push(kv("rejected_total", total.to_string()));
        // The last rejection's input and message ("" before the first).
        values.push(kv("last_rejection", s.last_rejection.clone()));
        for r in RejectReason::ALL {
            values.push(kv(
                &format!("rejected_{}", r.name()),
                s.rejected_by_reason
                    .get(r.name())
                    .copied()
                    .unwrap_or(0)
                    .to_string(),
            ));
        }
        s.window_updates = 0;
        s.window_compute_sum = 0.0;
        s.window_compute_max = 0.0;
        s.window_publish_sum = 0.0;
        s.window_publish_max = 0.0;
        s.window_solves = 0;
        s.window_solve_sum = 0.0;
        s.window_solve_max = 0.0;
        s.window_epsilon_max = 0.0;
        s.window_received = 0;
        s.window_rejected = 0;
        s.window_start = Some(now);
        DiagnosticArray {
            header: Header {
                stamp: crate::ros::msgs::ns_time(clock.time_ns),
                frame_id: String::new(),
            },
            status: vec![DiagnosticStatus {
                level,
                // diagnostic_updater's name: the node's name without the leading slash.
                name: format!("{}: grasp analysis", self.node_name.trim_start_matches('/')),
                message: if !message.is_empty() {
                    message
                } else if out.message.is_empty() {
                    format!("{:?}", out.status)
                } else {
                    out.message.clone()
                },
                hardware_id: self.hand_name.clone(),
                values,
            }],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every GraspState and marker message, with its log time.
    #[derive(Default)]
    struct Collect {
        states: Vec<(u64, GraspState)>,
        markers: Vec<(u64, MarkerArray)>,
    }

    impl OutputSink for Collect {
        fn grasp_state(&mut self, clock: &Clock, msg: &GraspState) -> Result<(), String> {
            self.states.push((clock.time_ns, msg.clone()));
            Ok(())
        }
        fn object_wrench(&mut self, _: &Clock, _: &WrenchStamped) -> Result<(), String> {
            Ok(())
        }
        fn markers(&mut self, clock: &Clock, msg: &MarkerArray) -> Result<(), String> {
            self.markers.push((clock.time_ns, msg.clone()));
            Ok(())
        }
    }

    const T0: u64 = 1_000_000_000_000;

    fn make_core(extra: &str) -> (NodeCore, Instant) {
        let c = NodeConfig::from_yaml(&format!("forces: {{optimize: false}}\n{extra}"), "test")
            .unwrap();
        let base = Instant::now();
        let clock = Clock::recorded(base, T0, T0);
        let core = NodeCore::new(c.build_pipeline().unwrap(), &c, "/graspkit".into(), &clock);
        (core, base)
    }

    fn joint_state(core: &NodeCore, t: u64) -> JointState {
        JointState {
            header: Header {
                stamp: crate::ros::msgs::ns_time(t),
                frame_id: String::new(),
            },
            name: core.pipeline().joint_names().to_vec(),
            position: core.pipeline().joint_positions().to_vec(),
            ..JointState::default()
        }
    }

    fn contacts(n: usize) -> HandContactArray {
        let fingers = ["thumb", "index", "middle", "ring", "little"];
        HandContactArray {
            contacts: (0..n)
                .map(|i| HandContact {
                    finger: fingers[i % 5].into(),
                    link: 3,
                    alpha: (1 + i / 5) as f64 / (1 + n / 5) as f64,
                    kind: HandContact::HARD_FINGER,
                    friction: 0.0,
                })
                .collect(),
            ..HandContactArray::default()
        }
    }

    #[test]
    fn a_contact_set_over_max_contacts_is_refused_naming_the_limit() {
        let (mut core, base) = make_core("max_contacts: 5\n");
        let mut sink = Collect::default();
        let at = |t| Clock::recorded(base, T0, t);
        core.on_contacts(&contacts(5), &at(T0), &mut sink);
        assert_eq!(sink.states.last().unwrap().1.status, GraspState::OK);
        core.on_contacts(&contacts(6), &at(T0 + 1000), &mut sink);
        let s = &sink.states.last().unwrap().1;
        assert_eq!(s.status, GraspState::INVALID_INPUT);
        assert_eq!(
            s.status_message,
            "contacts: 6 contacts, more than max_contacts = 5"
        );
        assert_eq!(core.stats.rejected_by_reason["too_many_contacts"], 1);
        // The set in force stays: the next joint state is analysed with 5 contacts.
        let js = joint_state(&core, T0 + 2000);
        core.on_joint_state(&js, &at(T0 + 2000), &mut sink);
        let s = &sink.states.last().unwrap().1;
        assert_eq!((s.status, s.contacts.len()), (GraspState::OK, 5));
        // Raised by the parameter, the same set is accepted.
        core.apply_parameters(
            &[crate::ros::params::ParamChange::MaxContacts(6)],
            &at(T0 + 3000),
            &mut sink,
        )
        .unwrap();
        core.on_contacts(&contacts(6), &at(T0 + 4000), &mut sink);
        let s = &sink.states.last().unwrap().1;
        assert_eq!((s.status, s.contacts.len()), (GraspState::OK, 6));
    }

    #[test]
    fn an_undecodable_input_is_answered_with_invalid_input_naming_the_topic() {
        let (mut core, base) = make_core("");
        let mut sink = Collect::default();
        let clock = Clock::recorded(base, T0, T0 + 5);
        core.on_undecodable(Input::Contacts, &"bad CDR", &clock, &mut sink);
        let (t, s) = sink.states.last().unwrap();
        assert_eq!(*t, T0 + 5);
        assert_eq!(s.status, GraspState::INVALID_INPUT);
        assert_eq!(
            s.status_message,
            "cannot decode a message on /grasp/contacts: \"bad CDR\""
        );
        assert_eq!(crate::ros::msgs::time_ns(&s.header.stamp), T0 + 5);
        assert_eq!(core.stats.undecodable, 1);
        assert_eq!(core.stats.rejected_by_input["contacts"], 1);
        assert_eq!(core.stats.rejected_by_reason["undecodable"], 1);
        // The default contact set stays in force.
        let js = joint_state(&core, T0 + 10);
        core.on_joint_state(&js, &Clock::recorded(base, T0, T0 + 10), &mut sink);
        let s = &sink.states.last().unwrap().1;
        assert_eq!((s.status, s.contacts.len()), (GraspState::OK, 3));
    }

    /// The first number of a message that serialises as `null` (NaN or ±inf).
    fn non_finite(msg: &impl serde::Serialize) -> Option<String> {
        fn walk(v: &serde_json::Value, path: String) -> Option<String> {
            match v {
                serde_json::Value::Null => Some(path),
                serde_json::Value::Array(a) => a
                    .iter()
                    .enumerate()
                    .find_map(|(i, x)| walk(x, format!("{path}[{i}]"))),
                serde_json::Value::Object(o) => {
                    o.iter().find_map(|(k, x)| walk(x, format!("{path}.{k}")))
                }
                _ => None,
            }
        }
        walk(&serde_json::to_value(msg).unwrap(), String::new())
    }

    #[test]
    fn a_far_object_center_publishes_only_finite_numbers_markers_included() {
        let (mut core, base) = make_core("markers: true\nmarkers_rate_hz: 0\n");
        let mut sink = Collect::default();
        let mut t = T0;
        for c in [
            1e200,
            -1e200,
            1e300,
            f64::MAX,
            -f64::MAX,
            1e154,
            3e-308,
            0.0,
        ] {
            for axis in 0..3 {
                let mut msg = contacts(3);
                msg.has_object_center = true;
                let mut p = [0.0; 3];
                p[axis] = c;
                msg.object_center = Point {
                    x: p[0],
                    y: p[1],
                    z: p[2],
                };
                t += 1000;
                core.on_contacts(&msg, &Clock::recorded(base, T0, t), &mut sink);
                t += 1000;
                let js = joint_state(&core, t);
                core.on_joint_state(&js, &Clock::recorded(base, T0, t), &mut sink);
            }
        }
        assert_eq!(sink.states.len(), 48);
        assert!(
            sink.markers.len() >= 24,
            "{} marker arrays",
            sink.markers.len()
        );
        for (_, s) in &sink.states {
            assert_eq!(non_finite(s), None, "{}", s.status_message);
        }
        for (_, m) in &sink.markers {
            assert_eq!(non_finite(m), None);
        }
        // The friction cones of a centre at 1e200 m are drawn (normals computed
        // without overflow), not dropped.
        let cones = sink.markers[0]
            .1
            .markers
            .iter()
            .find(|m| m.ns == "friction_cones")
            .unwrap();
        assert_eq!((cones.action, cones.points.len()), (Marker::ADD, 48));
    }

    #[test]
    fn markers_follow_markers_rate_hz_and_the_last_are_published() {
        // 1 kHz joint states for 100 ms, markers at 30 Hz.
        let (mut core, base) = make_core("markers: true\n");
        let mut sink = Collect::default();
        let at = |t| Clock::recorded(base, T0, t);
        core.run_update(Time::default(), &at(T0), &mut sink);
        for k in 1..=100u64 {
            let t = T0 + k * 1_000_000;
            if let Some(due) = core.markers_due() {
                let now = at(t).instant;
                if due <= now {
                    let d = due.duration_since(base).as_nanos() as u64;
                    core.run_pending_markers(&at(T0 + d), &mut sink);
                }
            }
            let js = joint_state(&core, t);
            core.on_joint_state(&js, &at(t), &mut sink);
        }
        assert_eq!(sink.states.len(), 101);
        // At 0 and at each slot of 1/30 s (33.3, 66.7, 100.0 ms: the latest
        // state's then, held back since), and the last state's at its slot.
        let due = core.markers_due().expect("the last state's markers wait");
        let d = due.duration_since(base).as_nanos() as u64;
        core.run_pending_markers(&at(T0 + d - 1), &mut sink);
        assert_eq!(sink.markers.len(), 4, "not due yet");
        core.run_pending_markers(&at(T0 + d), &mut sink);
        assert_eq!(core.markers_due(), None);
        let times: Vec<u64> = sink
            .markers
            .iter()
            .map(|(t, _)| (t - T0) / 1_000_000)
            .collect();
        assert_eq!(times, [0, 33, 66, 99, 133]);
        for w in sink.markers.windows(2) {
            assert!(
                w[1].0 - w[0].0 >= 33_333_333,
                "{} ns apart",
                w[1].0 - w[0].0
            );
        }
        // Each carries the stamp of the latest state at its time; the last the
        // last state's.
        let stamp = |m: &MarkerArray| crate::ros::msgs::time_ns(&m.markers[0].header.stamp);
        let last = &sink.states.last().unwrap().1;
        assert_eq!(
            stamp(&sink.markers.last().unwrap().1),
            crate::ros::msgs::time_ns(&last.header.stamp)
        );
        assert_eq!(stamp(&sink.markers[1].1), T0 + 33_000_000);
        assert_eq!(stamp(&sink.markers[3].1), T0 + 99_000_000);
        assert_eq!(core.stats.markers_published, 5);

        // 0: markers with every GraspState.
        let (mut core, base) = make_core("markers: true\nmarkers_rate_hz: 0\n");
        let mut sink = Collect::default();
        for k in 0..10u64 {
            let t = T0 + k * 1_000_000;
            let js = joint_state(&core, t);
            core.on_joint_state(&js, &Clock::recorded(base, T0, t), &mut sink);
        }
        assert_eq!((sink.states.len(), sink.markers.len()), (10, 10));
        assert_eq!(core.markers_due(), None);
    }
}
