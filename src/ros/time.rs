//! The node's time: the system clock, or with `use_sim_time` the simulated time of
//! `/clock` (`rosgraph_msgs/msg/Clock`, what Gazebo, `ros2 bag play --clock` and
//! ros_gz_bridge publish), as rclcpp's time source does.
//!
//! Every decision that depends on time goes through the [`Clock`] this gives: the
//! stamps of outputs whose input had none, the rate limits, the ages of forces
//! and ε, the joint-state timeout of the diagnostics and the diagnostics period,
//! the log times of a recording. Under simulated time the clock stands still
//! between `/clock` messages and is zero before the first, as rclcpp's; its
//! monotonic instant advances by the simulated time, so rate limits and ages are
//! simulated durations. A `/clock` that goes back (a simulation reset) moves the
//! stamps back and leaves the instant where it was: the rate limits wait no
//! longer than they would have.

use super::msgs::{time_ns, Time};
use super::processor::Clock;
use std::time::{Duration, Instant};

/// `rosgraph_msgs/msg/Clock`.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ClockMsg {
    /// The simulated time.
    pub clock: Time,
}

#[cfg(feature = "ros")]
impl ros2_client::Message for ClockMsg {}

impl ClockMsg {
    /// The type as `pkg/msg/Type`.
    pub const TYPE: &'static str = "rosgraph_msgs/msg/Clock";
    /// The ROS 2 type name.
    #[cfg(feature = "ros")]
    pub fn type_name() -> ros2_client::MessageTypeName {
        ros2_client::MessageTypeName::new("rosgraph_msgs", "Clock")
    }
}

/// Where the node's [`Clock`] comes from.
#[derive(Debug, Clone)]
pub struct TimeSource {
    sim: bool,
    /// The latest simulated time, ns, and the instant it maps to.
    latest: Option<(u64, Instant)>,
    /// The instant of simulated time zero before the first `/clock`.
    origin: Instant,
    /// Whether a backward jump was reported (once).
    warned_back: bool,
}

/// What a `/clock` message did to the time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ClockUpdate {
    /// System time is in use: the message changes nothing now.
    Ignored,
    /// Simulated time advanced (or stood still).
    Advanced,
    /// Simulated time went back: the first time, a warning is due.
    Back {
        /// Whether it is the first backward jump.
        first: bool,
    },
}

impl TimeSource {
    /// A time source on the system clock (`sim` false) or on `/clock`.
    pub fn new(sim: bool) -> Self {
        TimeSource {
            sim,
            latest: None,
            origin: Instant::now(),
            warned_back: false,
        }
    }

    /// Whether simulated time is in use.
    pub fn is_sim(&self) -> bool {
        self.sim
    }

    /// Switches between system and simulated time (the `use_sim_time` parameter).
    /// The simulated clock resumes at its last `/clock` time, from an instant no
    /// earlier than any the system clock gave.
    pub fn set_sim(&mut self, sim: bool) {
        if sim && !self.sim {
            let now = Instant::now();
            self.origin = now;
            self.latest = self.latest.map(|(ns, _)| (ns, now));
        }
        self.sim = sim;
    }

    /// The clock now.
    pub fn now(&self) -> Clock {
        if !self.sim {
            return Clock::now();
        }
        match self.latest {
            Some((ns, instant)) => Clock {
                instant,
                time_ns: ns,
            },
            None => Clock {
                instant: self.origin,
                time_ns: 0,
            },
        }
    }

    /// A `/clock` message (kept while system time is in use, for a later switch).
    pub fn on_clock(&mut self, msg: &ClockMsg) -> ClockUpdate {
        let ns = time_ns(&msg.clock);
        let (update, instant) = match self.latest {
            None => (ClockUpdate::Advanced, self.origin),
            Some((prev, i)) if ns >= prev => {
                (ClockUpdate::Advanced, i + Duration::from_nanos(ns - prev))
            }
            Some((_, i)) => {
                let first = !self.warned_back;
                self.warned_back = true;
                (ClockUpdate::Back { first }, i)
            }
        };
        self.latest = Some((ns, instant));
        if self.sim {
            update
        } else {
            ClockUpdate::Ignored
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(sec: i32, nanosec: u32) -> ClockMsg {
        ClockMsg {
            clock: Time { sec, nanosec },
        }
    }

    #[test]
    fn simulated_time_is_zero_then_follows_clock() {
        let mut t = TimeSource::new(true);
        let c0 = t.now();
        assert_eq!(c0.time_ns, 0);
        assert_eq!(t.on_clock(&at(10, 0)), ClockUpdate::Advanced);
        let c1 = t.now();
        assert_eq!(c1.time_ns, 10_000_000_000);
        // Stands still between messages.
        std::thread::sleep(Duration::from_millis(2));
        assert_eq!(t.now().time_ns, c1.time_ns);
        assert_eq!(t.now().instant, c1.instant);
        t.on_clock(&at(10, 500_000_000));
        let c2 = t.now();
        assert_eq!(
            c2.instant.duration_since(c1.instant),
            Duration::from_millis(500)
        );
    }

    #[test]
    fn a_backward_jump_moves_stamps_not_the_instant() {
        let mut t = TimeSource::new(true);
        t.on_clock(&at(5, 0));
        t.on_clock(&at(6, 0));
        let before = t.now();
        assert_eq!(t.on_clock(&at(1, 0)), ClockUpdate::Back { first: true });
        let after = t.now();
        assert_eq!(after.time_ns, 1_000_000_000);
        assert_eq!(after.instant, before.instant);
        assert_eq!(t.on_clock(&at(0, 5)), ClockUpdate::Back { first: false });
        t.on_clock(&at(2, 0));
        assert_eq!(
            t.now().instant.duration_since(before.instant),
            Duration::from_nanos(2_000_000_000 - 5)
        );
    }

    #[test]
    fn system_time_ignores_clock_until_switched() {
        let mut t = TimeSource::new(false);
        assert_eq!(t.on_clock(&at(3, 0)), ClockUpdate::Ignored);
        let wall = t.now();
        assert!(wall.time_ns > 1_600_000_000_000_000_000);
        t.set_sim(true);
        let sim = t.now();
        assert_eq!(sim.time_ns, 3_000_000_000);
        assert!(sim.instant >= wall.instant);
        t.set_sim(false);
        assert!(t.now().time_ns > 1_600_000_000_000_000_000);
    }
}
