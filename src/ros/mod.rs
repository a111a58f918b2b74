//! The ROS 2 node (`graspkit node`): ROS I/O and conversions around
//! [`crate::stream::Pipeline`], on ros2-client (RustDDS).
//!
//! Inputs: `sensor_msgs/JointState`, `graspkit_msgs/HandContactArray`,
//! `geometry_msgs/WrenchStamped` (external load). Outputs: `graspkit_msgs/GraspState`
//! on every update, `geometry_msgs/WrenchStamped` on `grasp/object_wrench` (G·λ: the
//! net wrench the optimal contact forces exert on the object, about the object
//! centre, in the hand frame; it equals −w for the external wrench w; published
//! whenever forces were solved at that update and are optimal), `visualization_msgs/MarkerArray` (optional), `diagnostic_msgs/DiagnosticArray`
//! periodically. A rejected message gives a GraspState with status `INVALID_INPUT`,
//! a count in the diagnostics and a rate-limited log line; the node keeps running.

pub mod args;
pub mod config;
pub mod convert;
pub mod log;
pub mod markers;
pub mod msgs;
#[cfg(feature = "ros")]
mod node;
pub mod offered_qos;
#[cfg(feature = "ros")]
mod param_server;
pub mod params;
pub mod processor;
pub mod rcl;
mod recording;
pub mod robot_description;
#[cfg(feature = "ros")]
pub mod services;
pub mod tf;
pub mod time;

pub use convert::{contact_set, fill_grasp_state, gz_located_contacts};
pub use markers::markers;
#[cfg(feature = "ros")]
pub use node::*;
pub use recording::*;
