//! `graspkit replay --publish`: a replay played on ROS 2 topics.
//!
//! A [`ReplayPublisher`] is a ROS 2 node (`<node_name>_replay` in the config's
//! namespace, on a DDS participant restricted to the given networks, loopback by
//! default) with
//! - the node's result publishers (`node::result_publishers`: GraspState, object
//!   wrench, markers when the config enables them, on the config's topics with its
//!   `qos.outputs`), fed by the replay's [`crate::ros::processor::NodeCore`] as it
//!   produces results, and the core's diagnostics on `topics.diagnostics` every
//!   `diagnostics_period_s` of recorded time;
//! - one publisher per input topic of the config (`topics.joint_states`,
//!   `topics.contacts`, `topics.external_wrench`, `gazebo.topic`), which re-publishes
//!   each recorded input just before it is analysed. These are **reliable** with the
//!   config's depth whatever the config's subscription reliability: a reliable offer
//!   matches both reliable and best-effort subscriptions (RViz, robot_state_publisher).
//!   Outputs recorded in the input are not re-published: the replay's own results
//!   take their place;
//! - optionally `/clock` (`rosgraph_msgs/Clock`, reliable, depth 1, which matches the
//!   best-effort `/clock` subscriptions of `use_sim_time` nodes too), carrying the
//!   recorded log time of every message just before it is published, so nodes with
//!   `use_sim_time` follow the replay (as `ros2 bag play --clock`).
//!
//! An optional topic prefix (`--topic-prefix /replay`) is put before every resolved
//! topic name except `/clock`, to play next to a live system without crossing it.
//!
//! The timing is the replay's ([`crate::replay::pace::Pacer`]): messages go out at the
//! recorded log time scaled by the rate. A replay that starts publishing before
//! discovery has matched its subscribers loses the first messages (volatile
//! durability): [`ReplayPublisher::wait_for_subscribers`] waits for a number of
//! matched subscriptions first.

use crate::replay::{InputMessage, ReplayTap};
use crate::ros::config::{NodeConfig, QosConfig, Reliability};
use crate::ros::msgs::*;
use crate::ros::processor::{Clock, OutputSink};
use crate::ros::{dds_context, qos, result_publishers, ros_err, topic_name, NodeError};
use crate::ros::{resolve_topic, ResultPublishers};
use ros2_client::{Context, Message, MessageTypeName, Node, NodeName, NodeOptions, Publisher};
use serde::Serialize;
use std::collections::BTreeMap;
use std::net::IpAddr;
use std::time::{Duration, Instant};

/// `rosgraph_msgs/msg/Clock`: the simulated time for `use_sim_time` nodes.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, serde::Deserialize)]
pub struct ClockMsg {
    /// The time.
    pub clock: Time,
}

impl Message for ClockMsg {}

impl ClockMsg {
    /// The type as `pkg/msg/Type`.
    pub const TYPE: &'static str = "rosgraph_msgs/msg/Clock";
    /// The topic `use_sim_time` nodes listen on.
    pub const TOPIC: &'static str = "/clock";
}

/// How to publish a replay.
#[derive(Debug, Clone)]
pub struct PublishOptions {
    /// DDS domain (the binary reads `ROS_DOMAIN_ID`).
    pub domain_id: u16,
    /// Network interfaces DDS may use (default: loopback only).
    pub networks: Vec<IpAddr>,
    /// Put before every resolved topic name except `/clock` (empty: none; else an
    /// absolute name such as `/replay`).
    pub topic_prefix: String,
    /// Publish `/clock` with the recorded time.
    pub clock: bool,
    /// The ROS node name (default: the config's `node_name` + `_replay`).
    pub node_name: Option<String>,
}

impl Default for PublishOptions {
    fn default() -> Self {
        PublishOptions {
            domain_id: 0,
            networks: vec![IpAddr::from([127, 0, 0, 1])],
            topic_prefix: String::new(),
            clock: false,
            node_name: None,
        }
    }
}

/// One publisher and the count of messages it sent.
struct Out<M: Serialize> {
    publisher: Publisher<M>,
    topic: String,
    sent: u64,
}

impl<M: Serialize + Clone + std::fmt::Debug> Out<M> {
    fn new(publisher: Publisher<M>, topic: String) -> Self {
        Out {
            publisher,
            topic,
            sent: 0,
        }
    }

    fn send(&mut self, msg: &M, failures: &mut u64) -> Result<(), String> {
        match self.publisher.publish(msg.clone()) {
            Ok(()) => {
                self.sent += 1;
                Ok(())
            }
            Err(e) => {
                *failures += 1;
                Err(format!("cannot publish on {}: {e:?}", self.topic))
            }
        }
    }
}

/// Plays a replay on ROS 2 topics: a [`ReplayTap`] for
/// [`crate::replay::replay_with`]. See the [module docs](self).
pub struct ReplayPublisher {
    // Fields drop in order: the publishers, then the node, then the context.
    state: Out<GraspState>,
    object_wrench: Out<WrenchStamped>,
    markers: Option<Out<MarkerArray>>,
    diagnostics: Out<DiagnosticArray>,
    joint_states: Out<JointState>,
    contacts: Out<HandContactArray>,
    external_wrench: Out<WrenchStamped>,
    gazebo: Option<Out<GzContacts>>,
    clock: Option<Out<ClockMsg>>,
    last_clock_ns: u64,
    failures: u64,
    spinner: Option<std::thread::JoinHandle<()>>,
    node: Node,
    _context: Context,
}

/// The resolved topic `name` of `config`, behind `prefix`.
fn prefixed(prefix: &str, name: &str, config: &NodeConfig) -> String {
    format!(
        "{}{}",
        prefix.trim_end_matches('/'),
        resolve_topic(name, &config.namespace)
    )
}

impl ReplayPublisher {
    /// Creates the node and its publishers for a replay of `config`'s topics.
    ///
    /// # Errors
    /// An invalid prefix, node name or topic name; DDS cannot start (for example no
    /// usable network interface among `options.networks`).
    pub fn new(config: &NodeConfig, options: &PublishOptions) -> Result<Self, NodeError> {
        let prefix = options.topic_prefix.trim_end_matches('/');
        if !prefix.is_empty() && !prefix.starts_with('/') {
            return Err(NodeError::Name {
                name: options.topic_prefix.clone(),
                reason: "a topic prefix is an absolute name, such as /replay".into(),
            });
        }
        let node_name = options
            .node_name
            .clone()
            .unwrap_or_else(|| format!("{}_replay", config.node_name));
        let context = dds_context(options.domain_id, &options.networks)?;
        let name = NodeName::new(&config.namespace, &node_name).map_err(|e| NodeError::Name {
            name: format!("{}/{node_name}", config.namespace),
            reason: format!("{e:?}"),
        })?;
        let mut node = context
            .new_node(name, NodeOptions::new().enable_rosout(false))
            .map_err(ros_err)?;

        let ResultPublishers {
            state,
            object_wrench,
            markers,
        } = result_publishers(&mut node, config, prefix)?;
        let t = &config.topics;
        let topic = |n: &str| prefixed(prefix, n, config);
        let results = (
            Out::new(state, topic(&t.state)),
            Out::new(object_wrench, topic(&t.object_wrench)),
            markers.map(|m| Out::new(m, topic(&t.markers))),
        );
        // Diagnostics as the node publishes them (its `qos.outputs`).
        let diagnostics = {
            let full = topic(&t.diagnostics);
            let q = qos(config.qos.outputs, true);
            let dt = node
                .create_topic(&topic_name(&full, "/")?, DiagnosticArray::type_name(), &q)
                .map_err(ros_err)?;
            Out::new(node.create_publisher(&dt, Some(q)).map_err(ros_err)?, full)
        };

        // Inputs: reliable (matches every subscription), the config's depth.
        fn input<M: Serialize + Clone + std::fmt::Debug>(
            node: &mut Node,
            full: String,
            ty: MessageTypeName,
            q: QosConfig,
        ) -> Result<Out<M>, NodeError> {
            let q = qos(
                QosConfig {
                    reliability: Reliability::Reliable,
                    ..q
                },
                true,
            );
            let name = topic_name(&full, "/")?;
            let topic = node.create_topic(&name, ty, &q).map_err(ros_err)?;
            let p = node.create_publisher(&topic, Some(q)).map_err(ros_err)?;
            Ok(Out::new(p, full))
        }
        let qc = &config.qos;
        let joint_states = input(
            &mut node,
            topic(&t.joint_states),
            JointState::type_name(),
            qc.joint_states,
        )?;
        let contacts = input(
            &mut node,
            topic(&t.contacts),
            HandContactArray::type_name(),
            qc.contacts,
        )?;
        let external_wrench = input(
            &mut node,
            topic(&t.external_wrench),
            WrenchStamped::type_name(),
            qc.contacts,
        )?;
        let gazebo = match &config.gazebo {
            Some(gz) => Some(input(
                &mut node,
                topic(&gz.topic),
                GzContacts::type_name(),
                qc.joint_states,
            )?),
            None => None,
        };
        let clock = if options.clock {
            Some(input(
                &mut node,
                ClockMsg::TOPIC.to_string(),
                MessageTypeName::new("rosgraph_msgs", "Clock"),
                QosConfig {
                    reliability: Reliability::Reliable,
                    depth: 1,
                },
            )?)
        } else {
            None
        };

        // Discovery (match counts) runs in the spinner; the replay loop is
        // synchronous, so the spinner gets its own thread.
        let spinner = node.spinner().map_err(ros_err)?;
        let handle = std::thread::Builder::new()
            .name("graspkit-replay-spinner".into())
            .spawn(move || {
                if let Err(e) = smol::block_on(spinner.spin()) {
                    eprintln!("[graspkit] warning: ROS 2 spinner stopped: {e:?}");
                }
            })
            .map_err(ros_err)?;
        Ok(ReplayPublisher {
            state: results.0,
            object_wrench: results.1,
            markers: results.2,
            diagnostics,
            joint_states,
            contacts,
            external_wrench,
            gazebo,
            clock,
            last_clock_ns: 0,
            failures: 0,
            spinner: Some(handle),
            node,
            _context: context,
        })
    }

    /// The node's fully qualified name.
    pub fn node_name(&self) -> String {
        self.node.fully_qualified_name()
    }

    /// Matched subscriptions per topic published.
    pub fn subscriptions(&self) -> BTreeMap<String, usize> {
        let n = &self.node;
        let mut m = BTreeMap::new();
        let mut put = |topic: &str, count: usize| {
            *m.entry(topic.to_string()).or_default() += count;
        };
        put(
            &self.state.topic,
            self.state.publisher.get_subscription_count(n),
        );
        put(
            &self.object_wrench.topic,
            self.object_wrench.publisher.get_subscription_count(n),
        );
        if let Some(o) = &self.markers {
            put(&o.topic, o.publisher.get_subscription_count(n));
        }
        put(
            &self.diagnostics.topic,
            self.diagnostics.publisher.get_subscription_count(n),
        );
        put(
            &self.joint_states.topic,
            self.joint_states.publisher.get_subscription_count(n),
        );
        put(
            &self.contacts.topic,
            self.contacts.publisher.get_subscription_count(n),
        );
        put(
            &self.external_wrench.topic,
            self.external_wrench.publisher.get_subscription_count(n),
        );
        if let Some(o) = &self.gazebo {
            put(&o.topic, o.publisher.get_subscription_count(n));
        }
        if let Some(o) = &self.clock {
            put(&o.topic, o.publisher.get_subscription_count(n));
        }
        m
    }

    /// Waits until at least `n` subscriptions in total are matched over the topics
    /// this replay publishes (one per subscriber per topic: a subscriber of the
    /// GraspState and the joint states counts twice), checking every 20 ms.
    /// Returns the matched count.
    ///
    /// # Errors
    /// Fewer than `n` after `timeout` (the message lists the counts per topic).
    pub fn wait_for_subscribers(&self, n: usize, timeout: Duration) -> Result<usize, NodeError> {
        // A timeout past what `Instant` holds waits for ever.
        let end = Instant::now().checked_add(timeout);
        loop {
            let subs = self.subscriptions();
            let total: usize = subs.values().sum();
            if total >= n {
                return Ok(total);
            }
            if end.is_some_and(|end| Instant::now() >= end) {
                let list: Vec<String> = subs.iter().map(|(t, c)| format!("{t} {c}")).collect();
                return Err(NodeError::Ros(format!(
                    "{total} of {n} subscriptions matched after {:.1} s ({}); \
                     are the subscribers on the same ROS_DOMAIN_ID and network?",
                    timeout.as_secs_f64(),
                    list.join(", ")
                )));
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Messages published, by topic.
    pub fn published(&self) -> BTreeMap<String, u64> {
        let mut m = BTreeMap::new();
        let mut put = |topic: &str, count: u64| {
            if count > 0 {
                *m.entry(topic.to_string()).or_default() += count;
            }
        };
        put(&self.state.topic, self.state.sent);
        put(&self.object_wrench.topic, self.object_wrench.sent);
        if let Some(o) = &self.markers {
            put(&o.topic, o.sent);
        }
        put(&self.diagnostics.topic, self.diagnostics.sent);
        put(&self.joint_states.topic, self.joint_states.sent);
        put(&self.contacts.topic, self.contacts.sent);
        put(&self.external_wrench.topic, self.external_wrench.sent);
        if let Some(o) = &self.gazebo {
            put(&o.topic, o.sent);
        }
        if let Some(o) = &self.clock {
            put(&o.topic, o.sent);
        }
        m
    }

    /// Keeps the node up for `drain` so that reliable subscribers can have the last
    /// messages repaired (ros2-client does not expose the writers' acknowledgments),
    /// then stops it; its participant announces its departure.
    pub fn finish(self, drain: Duration) {
        std::thread::sleep(drain);
        drop(self);
    }

    /// `/clock` at `time_ns` when it moved forward.
    fn tick(&mut self, time_ns: u64) {
        if let Some(c) = self.clock.as_mut() {
            if time_ns > self.last_clock_ns {
                self.last_clock_ns = time_ns;
                let msg = ClockMsg {
                    clock: crate::ros::msgs::ns_time(time_ns),
                };
                let _ = c.send(&msg, &mut self.failures);
            }
        }
    }
}

impl Drop for ReplayPublisher {
    fn drop(&mut self) {
        self.node.stop_spinner();
        if let Some(h) = self.spinner.take() {
            let _ = h.join();
        }
    }
}

impl OutputSink for ReplayPublisher {
    fn grasp_state(&mut self, clock: &Clock, msg: &GraspState) -> Result<(), String> {
        self.tick(clock.time_ns);
        self.state.send(msg, &mut self.failures)
    }
    fn object_wrench(&mut self, clock: &Clock, msg: &WrenchStamped) -> Result<(), String> {
        self.tick(clock.time_ns);
        self.object_wrench.send(msg, &mut self.failures)
    }
    fn markers(&mut self, clock: &Clock, msg: &MarkerArray) -> Result<(), String> {
        self.tick(clock.time_ns);
        match self.markers.as_mut() {
            Some(o) => o.send(msg, &mut self.failures),
            None => Ok(()),
        }
    }
}

impl ReplayTap for ReplayPublisher {
    fn input(&mut self, clock: &Clock, _topic: &str, msg: InputMessage<'_>) {
        self.tick(clock.time_ns);
        let f = &mut self.failures;
        let r = match msg {
            InputMessage::JointState(m) => self.joint_states.send(m, f),
            InputMessage::Contacts(m) => self.contacts.send(m, f),
            InputMessage::Wrench(m) => self.external_wrench.send(m, f),
            InputMessage::Gazebo(m) => match self.gazebo.as_mut() {
                Some(o) => o.send(m, f),
                None => Ok(()),
            },
        };
        if let Err(e) = r {
            // Counted in the summary; the first few are worth a line.
            if *f <= 3 {
                eprintln!("[graspkit] warning: {e}");
            }
        }
    }

    fn sent(&self) -> (BTreeMap<String, u64>, u64) {
        (self.published(), self.failures)
    }

    fn wants_diagnostics(&self) -> bool {
        true
    }

    fn diagnostics(&mut self, clock: &Clock, msg: &DiagnosticArray) {
        self.tick(clock.time_ns);
        let _ = self.diagnostics.send(msg, &mut self.failures);
    }
}
