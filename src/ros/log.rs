//! The node's log: rcutils' console format (`[WARN] [1765900000.123456789]
//! [graspkit]: message`) on stderr and, once the node exists, an
//! `rcl_interfaces/msg/Log` on `/rosout` with the node's logger name (its namespace
//! and name joined by dots, as rclcpp names it); both filtered by the level
//! `--ros-args --log-level` sets. `--disable-stdout-logs` silences stderr,
//! `--disable-rosout-logs` `/rosout`.

use crate::ros::args::LogLevel;
#[cfg(feature = "ros")]
use ros2_client::rosout::{NodeLoggingHandle, RosoutRaw};
use std::sync::atomic::{AtomicBool, AtomicU8, Ordering};
#[cfg(feature = "ros")]
use std::sync::Mutex;
use std::sync::RwLock;

static LEVEL: AtomicU8 = AtomicU8::new(LogLevel::Info as u8);
static CONSOLE: AtomicBool = AtomicBool::new(true);
static NAME: RwLock<String> = RwLock::new(String::new());
#[cfg(feature = "ros")]
static ROSOUT: Mutex<Option<(NodeLoggingHandle, String)>> = Mutex::new(None);

#[cfg(feature = "ros")]
/// Sends the log to `/rosout` through `handle` (the node's), under the logger name
/// of the node `fqn` (`/robot1/grasp` logs as `robot1.grasp`); `None` stops it.
pub fn attach_rosout(handle: Option<NodeLoggingHandle>, fqn: &str) {
    let name = fqn.trim_start_matches('/').replace('/', ".");
    if let Ok(mut r) = ROSOUT.lock() {
        *r = handle.map(|h| (h, name));
    }
}

/// Sets the logger's name (the node's name), its level and whether it prints.
pub fn configure(name: &str, level: LogLevel, console: bool) {
    if let Ok(mut n) = NAME.write() {
        *n = name.to_string();
    }
    LEVEL.store(level as u8, Ordering::Relaxed);
    CONSOLE.store(console, Ordering::Relaxed);
}

/// Whether a message of `level` passes the level.
pub fn enabled(level: LogLevel) -> bool {
    level as u8 >= LEVEL.load(Ordering::Relaxed)
}

/// Logs `message` at `level`.
pub fn log(level: LogLevel, message: &str) {
    if !enabled(level) {
        return;
    }
    #[cfg(feature = "ros")]
    if let Ok(r) = ROSOUT.lock() {
        if let Some((handle, name)) = r.as_ref() {
            let l = match level {
                LogLevel::Debug => ros2_client::log::LogLevel::Debug,
                LogLevel::Info => ros2_client::log::LogLevel::Info,
                LogLevel::Warn => ros2_client::log::LogLevel::Warn,
                LogLevel::Error => ros2_client::log::LogLevel::Error,
                LogLevel::Fatal => ros2_client::log::LogLevel::Fatal,
            };
            handle.rosout_raw(
                ros2_client::builtin_interfaces::Time::now(),
                l,
                name,
                message,
                file!(),
                "graspkit",
                line!(),
            );
        }
    }
    if !CONSOLE.load(Ordering::Relaxed) {
        return;
    }
    let t = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap_or_default();
    let name = NAME.read().map(|n| n.clone()).unwrap_or_default();
    let name = if name.is_empty() { "graspkit" } else { &name };
    eprintln!(
        "[{}] [{}.{:09}] [{name}]: {message}",
        level.as_str(),
        t.as_secs(),
        t.subsec_nanos()
    );
}

/// Logs at info.
pub fn info(message: &str) {
    log(LogLevel::Info, message);
}

/// Logs at warn.
pub fn warn(message: &str) {
    log(LogLevel::Warn, message);
}
