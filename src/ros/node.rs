//! The running node: DDS entities, subscriptions, publishers, recording and the one loop
//! that feeds messages to the [`NodeCore`].

use super::config::{NodeConfig, QosConfig, Reliability};
use super::msgs::*;
use super::param_server::{ParamRequest, ParamServer, ParamStore};
use super::processor::{Clock, NodeCore, OutputSink};
use super::recording::*;
use super::services::{PlanGraspsRequest, PlanGraspsResponse, ServiceRequest, Services};
use super::time::{ClockMsg, ClockUpdate, TimeSource};
use super::{params, robot_description};
use crate::formats::InputError;
use crate::record::RecorderOptions;
use crate::ros::offered_qos;
use crate::stream::Pipeline;
use futures::{FutureExt, StreamExt};
use ros2_client::{
    qos::History, Context, MessageTypeName, Name, Node, NodeName, NodeOptions, Publisher,
    QosProfile, Subscription,
};
use std::net::IpAddr;
use std::time::Duration as StdDuration;

pub(crate) fn ros_err(e: impl std::fmt::Debug) -> NodeError {
    NodeError::Ros(format!("{e:?}"))
}

/// Resolves `s` against the node namespace and parses it as an absolute name.
/// (ros2-client 0.12 turns a relative name in the root namespace into `rt//name`,
/// which no other ROS 2 node matches.)
pub(crate) fn topic_name(s: &str, namespace: &str) -> Result<Name, NodeError> {
    let full = resolve_topic(s, namespace);
    Name::parse(&full).map_err(|e| NodeError::Name {
        name: s.into(),
        reason: format!("{e:?}"),
    })
}

pub(crate) fn qos(c: QosConfig, publisher: bool) -> QosProfile {
    let base = if publisher {
        QosProfile::publisher_default()
    } else {
        QosProfile::subscription_default()
    };
    let base = match c.reliability {
        Reliability::Reliable => base.reliability_reliable(ros2_client::qos::WhenFull::DEFAULT),
        Reliability::BestEffort => base.reliability_best_effort(),
    };
    base.history(History::KeepLast {
        depth: c.depth as usize,
    })
}

/// A ros2-client context on a DDS participant of `domain_id` that uses only
/// `networks` (the node and `graspkit replay --publish`).
///
/// An address that is not one of this machine's is refused here: RustDDS would
/// start without a usable interface and never discover anything.
pub(crate) fn dds_context(domain_id: u16, networks: &[IpAddr]) -> Result<Context, NodeError> {
    for a in networks {
        std::net::UdpSocket::bind((*a, 0)).map_err(|e| {
            NodeError::Ros(format!(
                "network {a} is not usable for DDS (not an address of this machine?): {e}"
            ))
        })?;
    }
    let participant = rustdds::DomainParticipantBuilder::new(domain_id)
        .with_only_networks(networks.iter().copied())
        .build()
        .map_err(ros_err)?;
    Context::from_domain_participant(participant).map_err(ros_err)
}

/// The publishers of the analysis results (GraspState, object wrench, markers), on
/// the config's topics with its `qos.outputs`; `prefix` is put before each resolved
/// topic name (empty for the node). The markers publisher is always created (the
/// `markers` parameter, or a recorded change of it, may turn markers on).
pub(crate) struct ResultPublishers {
    pub(crate) state: Publisher<GraspState>,
    pub(crate) object_wrench: Publisher<WrenchStamped>,
    pub(crate) markers: Option<Publisher<MarkerArray>>,
}

/// Creates the [`ResultPublishers`] of `config` on `node`.
pub(crate) fn result_publishers(
    node: &mut Node,
    config: &NodeConfig,
    prefix: &str,
) -> Result<ResultPublishers, NodeError> {
    let t = &config.topics;
    let q = qos(config.qos.outputs, true);
    let create = |name: &str, ty: MessageTypeName| {
        let name = topic_name(
            &format!("{prefix}{}", resolve_topic(name, &config.namespace)),
            "/",
        )?;
        node.create_topic(&name, ty, &q).map_err(ros_err)
    };
    let state = create(&t.state, GraspState::type_name())?;
    let object_wrench = create(&t.object_wrench, WrenchStamped::type_name())?;
    // Always created: the `markers` parameter (or a recorded change of it) may turn
    // markers on.
    let markers = Some(create(&t.markers, MarkerArray::type_name())?);
    Ok(ResultPublishers {
        state: node
            .create_publisher(&state, Some(q.clone()))
            .map_err(ros_err)?,
        object_wrench: node
            .create_publisher(&object_wrench, Some(q.clone()))
            .map_err(ros_err)?,
        markers: match markers {
            Some(m) => Some(node.create_publisher(&m, Some(q)).map_err(ros_err)?),
            None => None,
        },
    })
}

struct Outputs<'r> {
    state: Publisher<GraspState>,
    object_wrench: Publisher<WrenchStamped>,
    markers: Option<Publisher<MarkerArray>>,
    diagnostics: Publisher<DiagnosticArray>,
    recorder: Option<&'r mut NodeRecorder>,
}

impl Outputs<'_> {
    fn record_input<T: serde::Serialize>(
        &mut self,
        input: In,
        clock: &Clock,
        stamp: Time,
        msg: &T,
    ) {
        if let Some(r) = self.recorder.as_deref_mut() {
            if let Some(ch) = r.inputs[input as usize] {
                if let Err(e) = r.write(ch, clock, stamp, msg) {
                    crate::ros::log::warn(&e.to_string());
                }
            }
        }
    }

    /// Records a `/tf` (`is_static` false) or `/tf_static` message.
    fn record_tf(&mut self, is_static: bool, clock: &Clock, msg: &TfMessage) -> Result<(), String> {
        let Some(r) = self.recorder.as_deref_mut() else {
            return Ok(());
        };
        let ch = match r.tf[is_static as usize] {
            Some(ch) => ch,
            None => {
                let ch = r
                    .recorder
                    .channel(
                        tf_topic(is_static),
                        TfMessage::TYPE,
                        &[offered_qos::tf(is_static)],
                    )
                    .map_err(|e| format!("recording: {e}"))?;
                r.tf[is_static as usize] = Some(ch);
                ch
            }
        };
        r.write(ch, clock, msg.stamp(), msg)
    }

    fn diagnostics(&mut self, clock: &Clock, msg: DiagnosticArray) -> Result<(), String> {
        if let Some(r) = self.recorder.as_deref_mut() {
            let ch = r.diagnostics;
            r.write(ch, clock, msg.header.stamp, &msg)?;
        }
        self.diagnostics
            .publish(msg)
            .map_err(|e| format!("cannot publish diagnostics: {e:?}"))
    }

    /// Records applied parameter changes, one `rcl_interfaces/msg/ParameterEvent`.
    fn record_parameters(
        &mut self,
        clock: &Clock,
        event: params::ParameterEvent,
    ) -> Result<(), String> {
        let Some(r) = self.recorder.as_deref_mut() else {
            return Ok(());
        };
        let ch = match r.parameters {
            Some(ch) => ch,
            None => {
                let ch = r
                    .recorder
                    .channel(
                        params::PARAMETER_EVENTS_TOPIC,
                        params::PARAMETER_EVENT_TYPE,
                        &[offered_qos::PARAMETER_EVENTS],
                    )
                    .map_err(|e| format!("recording: {e}"))?;
                r.parameters = Some(ch);
                ch
            }
        };
        r.write(ch, clock, Time::default(), &event)
    }

    fn flush_recording(&mut self) -> Result<(), String> {
        match self.recorder.as_deref_mut() {
            Some(r) => r
                .recorder
                .flush_if_due()
                .map_err(|e| format!("recording: {e}")),
            None => Ok(()),
        }
    }
}

impl OutputSink for Outputs<'_> {
    fn grasp_state(&mut self, clock: &Clock, msg: &GraspState) -> Result<(), String> {
        if let Some(r) = self.recorder.as_deref_mut() {
            let ch = r.state;
            r.write(ch, clock, msg.header.stamp, msg)?;
        }
        self.state
            .publish(msg.clone())
            .map_err(|e| format!("{e:?}"))
    }

    fn object_wrench(&mut self, clock: &Clock, msg: &WrenchStamped) -> Result<(), String> {
        if let Some(r) = self.recorder.as_deref_mut() {
            let ch = r.object_wrench;
            r.write(ch, clock, msg.header.stamp, msg)?;
        }
        self.object_wrench
            .publish(msg.clone())
            .map_err(|e| format!("{e:?}"))
    }

    fn markers(&mut self, clock: &Clock, msg: &MarkerArray) -> Result<(), String> {
        if let Some(r) = self.recorder.as_deref_mut() {
            let ch = match r.markers {
                Some(ch) => ch,
                None => {
                    let ch = r
                        .recorder
                        .channel(&r.markers_topic, MarkerArray::TYPE, &[r.outputs_qos])
                        .map_err(|e| format!("recording: {e}"))?;
                    r.markers = Some(ch);
                    ch
                }
            };
            let stamp = msg
                .markers
                .first()
                .map(|m| m.header.stamp)
                .unwrap_or_default();
            r.write(ch, clock, stamp, msg)?;
        }
        match &self.markers {
            Some(p) => p.publish(msg.clone()).map_err(|e| format!("{e:?}")),
            None => Ok(()),
        }
    }
}

/// Runs the node until SIGINT or SIGTERM, with the pipeline of `config`.
///
/// # Errors
/// Invalid configuration or names; DDS failures at start-up.
pub fn run(config: &NodeConfig, options: &RunOptions) -> Result<(), NodeError> {
    if config.hand_from_robot_description() {
        let (pipeline, urdf) = robot_description::pipeline(config, options)?;
        run_node(pipeline, config, options, Some(&urdf))
    } else {
        run_node(config.build_pipeline()?, config, options, None)
    }
}

/// Runs the node with a prepared pipeline (for example one with a force optimiser
/// plugged in with [`Pipeline::set_force_stage`]), built from `config`.
///
/// # Errors
/// Invalid names or Gazebo collision map; DDS failures at start-up.
pub fn run_with_pipeline(
    pipeline: Pipeline,
    config: &NodeConfig,
    options: &RunOptions,
) -> Result<(), NodeError> {
    run_node(pipeline, config, options, None)
}

/// [`run_with_pipeline`], with the URDF the pipeline's hand was built from when it
/// came from `robot_description` (recorded with the inputs).
fn run_node(
    pipeline: Pipeline,
    config: &NodeConfig,
    options: &RunOptions,
    robot_description: Option<&str>,
) -> Result<(), NodeError> {
    check_pipeline(&pipeline, config)?;
    let params = params::RuntimeParams::from_config(config)?;
    let context = dds_context(options.domain_id, &options.networks)?;
    let mut node = create_node(&context, config, options)?;
    crate::ros::log::attach_rosout(
        options.rosout.then(|| node.logging_handle()),
        &node.fully_qualified_name(),
    );
    let (subscriptions, diag_topic) = Subscriptions::create(&mut node, config)?;
    let param_server = ParamServer::create(&mut node)?;
    let services = Services::create(&mut node)?;
    let time = TimeSource::new(config.use_sim_time);
    let start = time.now();
    let mut recorder = match &options.record {
        Some(path) => Some(NodeRecorder::create(
            path,
            config,
            pipeline.hand(),
            robot_description,
            options,
            &start,
        )?),
        None => None,
    };
    let outputs = create_outputs(&mut node, config, &diag_topic, recorder.as_mut())?;
    let stop = stop_on_signal()?;
    let mut app = App {
        handler: Handler {
            core: NodeCore::new(pipeline, config, node.fully_qualified_name(), &start),
            outputs,
            params: ParamStore { params },
            time,
            last_sim_diagnostics: None,
        },
        subscriptions,
        param_server,
        services,
        plans: Plans::default(),
        stop,
        node_fqn: node.fully_qualified_name(),
    };

    // The node's own loop serves its parameters and reads /clock (ros2-client's
    // spinner is not run: its /clock reader has the type builtin_interfaces/Time,
    // which no /clock publisher has, and its parameter services cannot describe).
    announce(&node, &app.handler.core, options);
    // The default contact set, analysed once at start.
    let h = &mut app.handler;
    h.core.run_update(Time::default(), &start, &mut h.outputs);
    smol::block_on(app.run(config));

    crate::ros::log::info(&format!(
        "shutting down ({} updates)",
        app.handler.core.stats.updates
    ));
    drop(app.handler.outputs);
    if let Some(r) = recorder {
        let n = r.finish().map_err(|e| NodeError::Record(e.to_string()))?;
        crate::ros::log::info(&format!("recording closed ({n} messages)"));
    }
    crate::ros::log::attach_rosout(None, "");
    Ok(())
}

/// Checks `pipeline` against `config` before the node starts: an error for a Gazebo
/// collision naming a finger or link the hand does not have; a note when
/// `forces.optimize` is on without a force stage.
fn check_pipeline(pipeline: &Pipeline, config: &NodeConfig) -> Result<(), NodeError> {
    if config.forces.optimize && !pipeline.has_force_stage() {
        crate::ros::log::info(
            "forces.optimize is on but the pipeline has no force stage: \
             GraspState.forces_status = FORCES_NOT_COMPUTED, grasp/object_wrench is not published",
        );
    }
    let Some(gz) = &config.gazebo else {
        return Ok(());
    };
    let hand = pipeline.hand();
    for (name, l) in &gz.collisions {
        let bad = |message: String| {
            NodeError::Config(InputError::Invalid {
                field: format!("gazebo.collisions.{name}"),
                message,
            })
        };
        let f = hand
            .finger_by_name(&l.finger)
            .ok_or_else(|| bad(format!("hand `{}` has no finger `{}`", hand.name, l.finger)))?;
        if l.link >= hand.fingers[f].joints.len() {
            return Err(bad(format!(
                "finger `{}` has {} links (0-based), got {}",
                l.finger,
                hand.fingers[f].joints.len(),
                l.link
            )));
        }
    }
    Ok(())
}

/// Creates the node on `context`: named `--node-name` or the config's `node_name` in
/// its namespace, with rosout; without ros2-client's parameter services (the node
/// serves its own, [`ParamServer`]).
fn create_node(
    context: &Context,
    config: &NodeConfig,
    options: &RunOptions,
) -> Result<Node, NodeError> {
    let node_name = options
        .node_name
        .clone()
        .unwrap_or_else(|| config.node_name.clone());
    let name = NodeName::new(&config.namespace, &node_name).map_err(|e| NodeError::Name {
        name: format!("{}/{node_name}", config.namespace),
        reason: format!("{e:?}"),
    })?;
    let node_options = NodeOptions::new()
        .enable_rosout(options.rosout)
        .start_parameter_services(false);
    context.new_node(name, node_options).map_err(ros_err)
}

/// The node's subscriptions: joint states, contacts, external wrench, `/clock`,
/// `/tf`, `/tf_static` and, with a `gazebo` block, ros_gz contacts.
struct Subscriptions {
    joint_states: Subscription<JointState>,
    contacts: Subscription<HandContactArray>,
    wrench: Subscription<WrenchStamped>,
    clock: Subscription<ClockMsg>,
    tf: Subscription<TfMessage>,
    tf_static: Subscription<TfMessage>,
    gazebo: Option<Subscription<GzContacts>>,
}

/// The QoS of tf2's listener: reliable, the last 100; `/tf_static` transient local,
/// so that transforms published before the node started arrive.
fn tf_qos(is_static: bool) -> QosProfile {
    let q = QosProfile::subscription_default()
        .reliability_reliable(ros2_client::qos::WhenFull::DEFAULT)
        .history(History::KeepLast { depth: 100 });
    if is_static {
        q.durability(ros2_client::qos::Durability::TransientLocal)
    } else {
        q.durability(ros2_client::qos::Durability::Volatile)
    }
}

/// The QoS of `/clock` subscriptions (rclcpp's `ClockQoS`: best effort, the last
/// one), which matches reliable and best-effort publishers.
fn clock_qos() -> QosProfile {
    QosProfile::subscription_default()
        .reliability_best_effort()
        .history(History::KeepLast { depth: 1 })
}

impl Subscriptions {
    /// Creates the input topics of `config` and the diagnostics topic (returned) on
    /// `node`, then the subscriptions, with the config's QoS.
    fn create(node: &mut Node, config: &NodeConfig) -> Result<(Self, rustdds::Topic), NodeError> {
        let t = &config.topics;
        let q_js = qos(config.qos.joint_states, false);
        let q_in = qos(config.qos.contacts, false);
        let q_out = qos(config.qos.outputs, true);
        let topic = |name: &str, ty: MessageTypeName, q: &QosProfile| {
            node.create_topic(&topic_name(name, &config.namespace)?, ty, q)
                .map_err(ros_err)
        };
        let js_topic = topic(&t.joint_states, JointState::type_name(), &q_js)?;
        let contacts_topic = topic(&t.contacts, HandContactArray::type_name(), &q_in)?;
        let wrench_topic = topic(&t.external_wrench, WrenchStamped::type_name(), &q_in)?;
        let diag_topic = topic(&t.diagnostics, DiagnosticArray::type_name(), &q_out)?;
        let clock_topic = topic("/clock", ClockMsg::type_name(), &clock_qos())?;
        let tf_topics =
            [false, true].map(|st| topic(tf_topic(st), TfMessage::type_name(), &tf_qos(st)));
        let [tf_topic_dyn, tf_topic_static] = tf_topics;
        let (tf_topic_dyn, tf_topic_static) = (tf_topic_dyn?, tf_topic_static?);
        let gazebo = match &config.gazebo {
            Some(gz) => {
                let gz_topic = topic(&gz.topic, GzContacts::type_name(), &q_js)?;
                Some(
                    node.create_subscription::<GzContacts>(&gz_topic, Some(q_js.clone()))
                        .map_err(ros_err)?,
                )
            }
            None => None,
        };
        let joint_states = node
            .create_subscription::<JointState>(&js_topic, Some(q_js))
            .map_err(ros_err)?;
        let contacts = node
            .create_subscription::<HandContactArray>(&contacts_topic, Some(q_in.clone()))
            .map_err(ros_err)?;
        let wrench = node
            .create_subscription::<WrenchStamped>(&wrench_topic, Some(q_in))
            .map_err(ros_err)?;
        let clock = node
            .create_subscription::<ClockMsg>(&clock_topic, Some(clock_qos()))
            .map_err(ros_err)?;
        let tf = node
            .create_subscription::<TfMessage>(&tf_topic_dyn, Some(tf_qos(false)))
            .map_err(ros_err)?;
        let tf_static = node
            .create_subscription::<TfMessage>(&tf_topic_static, Some(tf_qos(true)))
            .map_err(ros_err)?;
        let subscriptions = Subscriptions {
            joint_states,
            contacts,
            wrench,
            clock,
            tf,
            tf_static,
            gazebo,
        };
        Ok((subscriptions, diag_topic))
    }
}

/// Creates the node's outputs on `node`: the result publishers, the diagnostics
/// publisher on `diag_topic`, and `recorder` when recording.
fn create_outputs<'r>(
    node: &mut Node,
    config: &NodeConfig,
    diag_topic: &rustdds::Topic,
    recorder: Option<&'r mut NodeRecorder>,
) -> Result<Outputs<'r>, NodeError> {
    let results = result_publishers(node, config, "")?;
    Ok(Outputs {
        state: results.state,
        object_wrench: results.object_wrench,
        markers: results.markers,
        diagnostics: node
            .create_publisher(diag_topic, Some(qos(config.qos.outputs, true)))
            .map_err(ros_err)?,
        recorder,
    })
}

/// A channel that receives a message on SIGINT or SIGTERM.
fn stop_on_signal() -> Result<smol::channel::Receiver<()>, NodeError> {
    let (stop_tx, stop_rx) = smol::channel::bounded::<()>(1);
    ctrlc::set_handler(move || {
        let _ = stop_tx.try_send(());
    })
    .map_err(ros_err)?;
    Ok(stop_rx)
}

/// Prints the start-up line: node, domain, hand and recording.
fn announce(node: &Node, core: &NodeCore, options: &RunOptions) {
    crate::ros::log::info(&format!(
        "node {} on domain {} ({} joints, hand `{}`){}",
        node.fully_qualified_name(),
        options.domain_id,
        core.pipeline().hand().nq,
        core.pipeline().hand().name,
        options
            .record
            .as_ref()
            .map_or(String::new(), |p| format!(", recording to {}", p.display()))
    ));
}

/// The running node, in the shape of ros2-client's examples: its subscriptions and
/// what their messages are handled with, and one async loop ([`App::run`]).
struct App<'r> {
    handler: Handler<'r>,
    subscriptions: Subscriptions,
    /// The parameter services.
    param_server: ParamServer,
    /// `~/analyze` and `~/plan_grasps`.
    services: Services,
    /// The plans of `~/plan_grasps` requests, running or waiting.
    plans: Plans,
    /// A message on SIGINT or SIGTERM.
    stop: smol::channel::Receiver<()>,
    /// The node's fully qualified name (in recorded parameter events).
    node_fqn: String,
}

impl App<'_> {
    /// The loop, until SIGINT or SIGTERM: every input to the core as it arrives,
    /// diagnostics every `diagnostics_period_s`, coalesced updates at their slots,
    /// the latest state's markers held back by `markers_rate_hz` when due,
    /// recording flushes, parameter requests (a change may restart the timers),
    /// `/clock`. Under simulated time the timers only poll: what is due is decided
    /// on the simulated clock, also at every `/clock` message.
    async fn run(&mut self, config: &NodeConfig) {
        let subs = &self.subscriptions;
        let h = &mut self.handler;
        let mut js = std::pin::pin!(subs.joint_states.async_stream());
        let mut contacts = std::pin::pin!(subs.contacts.async_stream());
        let mut wrench = std::pin::pin!(subs.wrench.async_stream());
        // Without a Gazebo input, a stream that never yields.
        let mut gz = std::pin::pin!(match &subs.gazebo {
            Some(s) => s.async_stream().left_stream(),
            None => futures::stream::pending().right_stream(),
        }
        .fuse());
        let mut timers = Timers::new(config.diagnostics_period_s, &h.core);
        let mut clock = std::pin::pin!(subs.clock.async_stream());
        let mut tf = std::pin::pin!(subs.tf.async_stream());
        let mut tf_static = std::pin::pin!(subs.tf_static.async_stream());
        let mut stop = std::pin::pin!(self.stop.recv().fuse());
        let server = &self.param_server;
        let mut param_requests = std::pin::pin!(server.requests());
        let services = &self.services;
        let mut service_requests = std::pin::pin!(services.requests());
        let plans = &mut self.plans;
        let plan_done = plans.done_rx.clone();
        let mut plan_results = std::pin::pin!(plan_done.fuse());
        loop {
            let mut changed = TimerChanges::default();
            futures::select! {
                m = js.select_next_some() => h.input(m),
                m = contacts.select_next_some() => h.input(m),
                m = wrench.select_next_some() => h.input(m),
                m = gz.select_next_some() => h.input(m),
                m = clock.select_next_some() => h.clock(m),
                m = tf.select_next_some() => h.tf(m, false),
                m = tf_static.select_next_some() => h.tf(m, true),
                _ = timers.diagnostics.select_next_some() => {
                    if !h.time.is_sim() {
                        h.diagnostics();
                    }
                },
                _ = timers.slot.select_next_some() => {
                    h.core.run_pending(&h.time.now(), &mut h.outputs);
                },
                _ = timers.markers.select_next_some() => {
                    h.core.run_pending_markers(&h.time.now(), &mut h.outputs);
                },
                _ = timers.flush.select_next_some() => h.flush_recording(),
                r = param_requests.select_next_some() => {
                    changed = h.parameter_request(r, server, &self.node_fqn);
                },
                r = service_requests.select_next_some() => match r {
                    ServiceRequest::Analyze(id, req) => {
                        let resp = h.analyze(&req, config);
                        if let Err(e) = services.analyze.send_response(id, resp) {
                            h.core.warn("services", &format!("~/analyze response: {e:?}"));
                        }
                    }
                    ServiceRequest::Plan(id, req) => plans.request(id, req, &h.core, &h.params),
                },
                (id, resp, ran) = plan_results.select_next_some() => {
                    if let Err(e) = services.plan.send_response(id, resp) {
                        h.core.warn("services", &format!("~/plan_grasps response: {e:?}"));
                    }
                    if ran {
                        plans.finished(&h.core, &h.params);
                    }
                },
                _ = stop => break,
            }
            // The timers change outside select!, which borrows them.
            timers.change(changed, &h.core);
        }
    }
}

/// What the loop's messages and timers act on: the node core, its outputs, its
/// parameter values and its time.
struct Handler<'r> {
    core: NodeCore,
    outputs: Outputs<'r>,
    params: ParamStore,
    time: TimeSource,
    /// The simulated instant of the last `/diagnostics` under simulated time.
    last_sim_diagnostics: Option<std::time::Instant>,
}

impl Handler<'_> {
    /// Records an input as it arrives and feeds it to the core, or tells the core it
    /// could not be decoded (answered with INVALID_INPUT).
    fn input<M: NodeInput, I, E: std::fmt::Debug>(&mut self, m: Result<(M, I), E>) {
        let clock = self.time.now();
        match m {
            Ok((msg, _)) => {
                self.outputs
                    .record_input(M::INPUT, &clock, msg.stamp(), &msg);
                msg.feed(&mut self.core, &clock, &mut self.outputs);
            }
            Err(e) => self
                .core
                .on_undecodable(M::SOURCE, &e, &clock, &mut self.outputs),
        }
    }

    /// The answer to an `~/analyze` request: one analysis on a fresh pipeline of
    /// the node's hand, with its current settings and transforms.
    fn analyze(
        &mut self,
        req: &super::services::AnalyzeRequest,
        config: &NodeConfig,
    ) -> super::services::AnalyzeResponse {
        let clock = self.time.now();
        let hand = self.core.pipeline().hand().clone();
        let core = config
            .build_pipeline_with_hand(hand)
            .map_err(|e| e.to_string())
            .and_then(|p| self.core.request_core(p, config, &clock));
        let state = match core {
            Ok(mut core) => core.analyze_once(
                &req.joint_state,
                &req.contacts,
                req.has_wrench.then_some(&req.wrench),
                &clock,
            ),
            Err(e) => GraspState {
                status: GraspState::INVALID_INPUT,
                status_message: format!("cannot analyse: {e}"),
                ..GraspState::default()
            },
        };
        super::services::AnalyzeResponse { state }
    }

    /// A `/tf` or `/tf_static` message: recorded, and its transforms buffered.
    fn tf<I, E: std::fmt::Debug>(&mut self, m: Result<(TfMessage, I), E>, is_static: bool) {
        match m {
            Ok((msg, _)) => {
                let clock = self.time.now();
                if let Err(e) = self.outputs.record_tf(is_static, &clock, &msg) {
                    self.core.warn("record", &e);
                }
                self.core.on_tf(&msg, is_static);
            }
            Err(e) => self.core.on_undecodable_other(tf_topic(is_static), &e),
        }
    }

    /// A `/clock` message: under simulated time, the time advances and what is due
    /// on it runs (coalesced updates, held-back markers, diagnostics).
    fn clock<I, E: std::fmt::Debug>(&mut self, m: Result<(ClockMsg, I), E>) {
        let msg = match m {
            Ok((msg, _)) => msg,
            Err(e) => {
                self.core
                    .warn("clock", &format!("undecodable /clock message: {e:?}"));
                return;
            }
        };
        match self.time.on_clock(&msg) {
            ClockUpdate::Ignored => return,
            ClockUpdate::Back { first: true } => self.core.warn(
                "clock",
                "/clock went back (a simulation reset?): stamps follow it, rate limits do not wait longer",
            ),
            _ => {}
        }
        let now = self.time.now();
        self.core.run_pending(&now, &mut self.outputs);
        self.core.run_pending_markers(&now, &mut self.outputs);
        let due = self
            .last_sim_diagnostics
            .is_none_or(|last| now.instant.duration_since(last) >= self.diagnostics_period());
        if due {
            self.last_sim_diagnostics = Some(now.instant);
            self.diagnostics();
        }
    }

    /// The period of `/diagnostics` in force (the parameter's value).
    fn diagnostics_period(&self) -> StdDuration {
        StdDuration::from_secs_f64(self.params.params.diagnostics_period_s)
    }

    /// Publishes (and records) the core's diagnostics.
    fn diagnostics(&mut self) {
        let clock = self.time.now();
        let d = self.core.diagnostics(&clock);
        if let Err(e) = self.outputs.diagnostics(&clock, d) {
            self.core.warn("publish", &e);
        }
    }

    /// Flushes the recording when a chunk is due.
    fn flush_recording(&mut self) {
        if let Err(e) = self.outputs.flush_recording() {
            self.core.warn("record", &e);
        }
    }

    /// Answers a parameter request; the changes of an accepted set request are
    /// announced on `/parameter_events`, recorded as one event and applied in one
    /// update. Says which timers change.
    fn parameter_request(
        &mut self,
        request: ParamRequest,
        server: &ParamServer,
        node_fqn: &str,
    ) -> TimerChanges {
        let changes = server.answer(&mut self.params, request);
        if changes.is_empty() {
            return TimerChanges::default();
        }
        let clock = self.time.now();
        let event = params::ParameterEvent {
            stamp: ros2_client::ROSTime::from_nanos(clock.time_ns as i64).into(),
            node: node_fqn.into(),
            new_parameters: Vec::new(),
            changed_parameters: changes.iter().map(params::ParamChange::to_raw).collect(),
            deleted_parameters: Vec::new(),
        };
        if let Err(e) = server.announce(event.clone()) {
            self.core.warn("parameters", &e);
        }
        if let Err(e) = self.outputs.record_parameters(&clock, event) {
            self.core.warn("record", &e);
        }
        let mut changed = TimerChanges::default();
        for c in &changes {
            match c {
                params::ParamChange::DiagnosticsPeriodS(v) => changed.diagnostics_period = Some(*v),
                params::ParamChange::MaxRateHz(_) => changed.slot = true,
                params::ParamChange::MarkersRateHz(_) => changed.markers = true,
                params::ParamChange::UseSimTime(b) => {
                    self.time.set_sim(*b);
                    self.last_sim_diagnostics = None;
                }
                _ => {}
            }
        }
        // The update is stamped with the event's time (replay applies the event at
        // its log time).
        match self
            .core
            .apply_parameters(&changes, &clock, &mut self.outputs)
        {
            Ok(()) => {
                let list: Vec<String> = changes
                    .iter()
                    .map(|c| format!("{} = {:?}", c.name(), c.value()))
                    .collect();
                crate::ros::log::info(&format!("parameters set: {}", list.join(", ")));
            }
            Err(e) => self
                .core
                .warn("parameters", &format!("parameters not applied: {e}")),
        }
        changed
    }
}

/// A `~/plan_grasps` answer, and whether it ends the plan that was running (a
/// request refused as busy did not run).
type PlanAnswer = (ros2_client::RmwRequestId, PlanGraspsResponse, bool);

/// The `~/plan_grasps` requests: one plan runs on its own thread at a time (the
/// planner is parallel already), the others wait in order.
struct Plans {
    waiting: std::collections::VecDeque<(ros2_client::RmwRequestId, PlanGraspsRequest)>,
    running: bool,
    done_tx: smol::channel::Sender<PlanAnswer>,
    done_rx: smol::channel::Receiver<PlanAnswer>,
}

impl Default for Plans {
    fn default() -> Self {
        let (done_tx, done_rx) = smol::channel::unbounded();
        Plans {
            waiting: Default::default(),
            running: false,
            done_tx,
            done_rx,
        }
    }
}

impl Plans {
    /// Most requests waiting behind the running plan; more are answered `busy`.
    const MAX_WAITING: usize = 16;

    /// A request: started now, or when the plans before it are done.
    fn request(
        &mut self,
        id: ros2_client::RmwRequestId,
        req: PlanGraspsRequest,
        core: &NodeCore,
        params: &ParamStore,
    ) {
        if self.waiting.len() >= Self::MAX_WAITING {
            let message = format!(
                "busy: {} plans are waiting; call again when one is answered",
                self.waiting.len()
            );
            let _ = self.done_tx.try_send((
                id,
                PlanGraspsResponse {
                    success: false,
                    message,
                    ..PlanGraspsResponse::default()
                },
                false,
            ));
            return;
        }
        self.waiting.push_back((id, req));
        if !self.running {
            self.start_next(core, params);
        }
    }

    /// A plan has been answered: the next one starts.
    fn finished(&mut self, core: &NodeCore, params: &ParamStore) {
        self.running = false;
        self.start_next(core, params);
    }

    /// Starts the oldest waiting request on a thread, with the hand and the μ and
    /// force bounds in force; a bad one is answered at once.
    fn start_next(&mut self, core: &NodeCore, params: &ParamStore) {
        let Some((id, req)) = self.waiting.pop_front() else {
            return;
        };
        let p = &params.params;
        let tx = self.done_tx.clone();
        let settings = match super::services::plan_settings(
            &req,
            p.mu,
            (p.forces_fmin, p.forces_fmax),
            p.forces_torsional_coefficient,
            p.epsilon_edges,
        ) {
            Ok(s) => s,
            Err(message) => {
                let _ = tx.try_send((
                    id,
                    PlanGraspsResponse {
                        success: false,
                        message,
                        ..PlanGraspsResponse::default()
                    },
                    true,
                ));
                self.running = true;
                return;
            }
        };
        let hand = core.pipeline().hand().clone();
        self.running = true;
        let spawned = std::thread::Builder::new()
            .name("graspkit-plan".into())
            .spawn(move || {
                let resp = super::services::plan_response(&hand, &req, &settings);
                let _ = tx.send_blocking((id, resp, true));
            });
        if let Err(e) = spawned {
            let _ = self.done_tx.try_send((
                id,
                PlanGraspsResponse {
                    success: false,
                    message: format!("cannot start the planner: {e}"),
                    ..PlanGraspsResponse::default()
                },
                true,
            ));
        }
    }
}

/// The node's timers: diagnostics, the slots of coalesced updates, held-back
/// markers, recording flushes.
struct Timers {
    diagnostics: futures::stream::Fuse<smol::Timer>,
    slot: futures::stream::Fuse<smol::Timer>,
    markers: futures::stream::Fuse<smol::Timer>,
    flush: futures::stream::Fuse<smol::Timer>,
}

/// Timers a parameter change restarts.
#[derive(Default)]
struct TimerChanges {
    /// The new diagnostics period, s.
    diagnostics_period: Option<f64>,
    /// Whether the update rate limit changed (the slot timer follows the core's).
    slot: bool,
    /// Whether the markers rate changed (the markers timer follows the core's).
    markers: bool,
}

impl Timers {
    /// The timers for a diagnostics period of `diagnostics_period_s`, the update
    /// slots of `core` (hourly without a rate limit) and its markers period.
    fn new(diagnostics_period_s: f64, core: &NodeCore) -> Self {
        let diag_period = StdDuration::from_secs_f64(diagnostics_period_s);
        let slot = core.min_period().unwrap_or(StdDuration::from_secs(3600));
        let flush_period = RecorderOptions::default()
            .flush_interval
            .unwrap_or(StdDuration::from_secs(1));
        Timers {
            diagnostics: StreamExt::fuse(smol::Timer::interval(diag_period)),
            slot: StreamExt::fuse(smol::Timer::interval(slot)),
            markers: Self::markers_timer(core),
            flush: StreamExt::fuse(smol::Timer::interval(flush_period)),
        }
    }

    /// Ticks at `core`'s markers period (hourly without a markers rate, when
    /// markers never wait): a held-back marker message waits less than a period
    /// past its slot.
    fn markers_timer(core: &NodeCore) -> futures::stream::Fuse<smol::Timer> {
        let period = core
            .markers_period()
            .unwrap_or(StdDuration::from_secs(3600));
        StreamExt::fuse(smol::Timer::interval(period))
    }

    /// Restarts the timers `changed` names, the slot timer at `core`'s period.
    fn change(&mut self, changed: TimerChanges, core: &NodeCore) {
        if let Some(v) = changed.diagnostics_period {
            self.diagnostics =
                StreamExt::fuse(smol::Timer::interval(StdDuration::from_secs_f64(v)));
        }
        if changed.slot {
            let slot = core.min_period().unwrap_or(StdDuration::from_secs(3600));
            self.slot = StreamExt::fuse(smol::Timer::interval(slot));
        }
        if changed.markers {
            self.markers = Self::markers_timer(core);
        }
    }
}
