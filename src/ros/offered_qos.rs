//! The QoS recorded as offered on each topic of a recording (`offered_qos_profiles`
//! in the MCAP channel metadata and a bag's metadata.yaml): what `ros2 bag play`
//! offers when it publishes the recording again. Outputs: the profile the node
//! publishes them with. Inputs: the profile the node subscribes with, so that a bag
//! played back to a graspkit node matches its subscription.

use super::config::{QosConfig, Reliability};
use crate::record::OfferedQos;

/// A topic with the config's QoS entry `c` (`qos.joint_states`, `qos.contacts`,
/// `qos.outputs`): its reliability and depth, volatile.
pub fn of(c: QosConfig) -> OfferedQos {
    OfferedQos {
        reliable: c.reliability == Reliability::Reliable,
        transient_local: false,
        // `depth` is validated positive at load.
        depth: c.depth.max(1) as u32,
    }
}

/// `/tf` (tf2's profile: reliable, the last 100) or `/tf_static` (the same, transient
/// local).
pub fn tf(is_static: bool) -> OfferedQos {
    OfferedQos {
        reliable: true,
        transient_local: is_static,
        depth: 100,
    }
}

/// `/parameter_events` (rclcpp's parameter events profile: reliable, the last 1000).
pub const PARAMETER_EVENTS: OfferedQos = OfferedQos {
    reliable: true,
    transient_local: false,
    depth: 1000,
};

/// `robot_description` (robot_state_publisher's: reliable, transient local, the last 1).
pub const ROBOT_DESCRIPTION: OfferedQos = OfferedQos {
    reliable: true,
    transient_local: true,
    depth: 1,
};
