//! The ROS 2 node and its recordings in one test binary: the rclpy suite of
//! tests/ros/*.py, run-time parameters, MCAP recording and replay (one module each
//! in tests/ros/).

mod common;

#[path = "ros/node.rs"]
mod node;
#[path = "ros/params.rs"]
mod params;
#[path = "ros/record.rs"]
mod record;
#[path = "ros/replay_tap.rs"]
mod replay_tap;
