//! The hand from the `robot_description` topic (config `hand: robot_description`):
//! the URDF string robot_state_publisher publishes (`std_msgs/String`, reliable,
//! transient local, so a late subscriber still gets it), read once at start-up.
//! The hand is then fixed for the node's life; a new description needs a restart.

#[cfg(feature = "ros")]
use super::{ros_err, topic_name, NodeError, RunOptions};
#[cfg(feature = "ros")]
use crate::ros::config::NodeConfig;
#[cfg(feature = "ros")]
use crate::stream::Pipeline;
#[cfg(feature = "ros")]
use futures::FutureExt;
#[cfg(feature = "ros")]
use ros2_client::qos::{Durability, History, WhenFull};
#[cfg(feature = "ros")]
use ros2_client::{Context, Message, MessageTypeName, NodeName, NodeOptions, QosProfile};
use serde::{Deserialize, Serialize};
#[cfg(feature = "ros")]
use std::time::Duration;

/// `std_msgs/msg/String` carrying a URDF document.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct RobotDescription {
    /// The URDF text.
    pub data: String,
}

#[cfg(feature = "ros")]
impl Message for RobotDescription {}

impl RobotDescription {
    /// The ROS 2 type name (of the recorded channel).
    pub const TYPE: &'static str = "std_msgs/msg/String";
}

#[cfg(feature = "ros")]
/// The QoS robot_state_publisher uses for `robot_description`.
pub fn qos() -> QosProfile {
    QosProfile::subscription_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 1 })
}

#[cfg(feature = "ros")]
/// Waits up to `timeout` for the URDF on `topic` (resolved in `namespace`), on a
/// short-lived participant of its own.
///
/// # Errors
/// DDS failures; [`NodeError::Ros`] when nothing arrives in time.
pub fn fetch(
    topic: &str,
    namespace: &str,
    options: &RunOptions,
    timeout: Duration,
) -> Result<String, NodeError> {
    let participant = rustdds::DomainParticipantBuilder::new(options.domain_id)
        .with_only_networks(options.networks.iter().copied())
        .build()
        .map_err(ros_err)?;
    let context = Context::from_domain_participant(participant).map_err(ros_err)?;
    let name =
        NodeName::new(namespace, "graspkit_robot_description").map_err(|e| NodeError::Name {
            name: format!("{namespace}/graspkit_robot_description"),
            reason: format!("{e:?}"),
        })?;
    // No spinner and no parameter services: the subscription's stream needs
    // neither (and the spinner would add a /clock reader of the wrong type).
    let mut node = context
        .new_node(
            name,
            NodeOptions::new()
                .enable_rosout(false)
                .start_parameter_services(false),
        )
        .map_err(ros_err)?;
    let q = qos();
    let t = node
        .create_topic(
            &topic_name(topic, namespace)?,
            MessageTypeName::new("std_msgs", "String"),
            &q,
        )
        .map_err(ros_err)?;
    let sub = node
        .create_subscription::<RobotDescription>(&t, Some(q))
        .map_err(ros_err)?;
    let got = smol::block_on(async {
        futures::select! {
            m = sub.async_take().fuse() => Some(m),
            _ = FutureExt::fuse(smol::Timer::after(timeout)) => None,
        }
    });
    match got {
        Some(Ok((msg, _))) => Ok(msg.data),
        Some(Err(e)) => Err(NodeError::Ros(format!(
            "cannot decode the URDF on {topic}: {e:?}"
        ))),
        None => Err(NodeError::Ros(format!(
            "no URDF on {topic} (std_msgs/String, transient local) within {} s: is robot_state_publisher running on domain {}?",
            timeout.as_secs_f64(),
            options.domain_id
        ))),
    }
}

#[cfg(feature = "ros")]
/// The pipeline of `config` with the hand read from `robot_description`, and the
/// URDF it was built from.
///
/// # Errors
/// No URDF in time, or a URDF that does not give a hand (naming the link or joint).
pub fn pipeline(
    config: &NodeConfig,
    options: &RunOptions,
) -> Result<(Pipeline, String), NodeError> {
    config.validate()?;
    let rd = config.robot_description_config();
    if !(rd.timeout_s.is_finite() && rd.timeout_s > 0.0) {
        return Err(NodeError::Config(crate::formats::InputError::Invalid {
            field: "robot_description.timeout_s".into(),
            message: format!("{} must be > 0", rd.timeout_s),
        }));
    }
    crate::ros::log::info(&format!(
        "waiting for the hand's URDF on {} (up to {} s)",
        rd.topic, rd.timeout_s
    ));
    let urdf = fetch(
        &rd.topic,
        &config.namespace,
        options,
        Duration::from_secs_f64(rd.timeout_s),
    )?;
    let hand = config.robot_description_hand(&urdf)?;
    Ok((config.build_pipeline_with_hand(hand)?, urdf))
}
