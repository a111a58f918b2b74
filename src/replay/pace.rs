//! Wall-clock pacing of a recorded timeline (`graspkit replay --rate X`, and
//! `--publish`): the message logged at `t` is due at `start + (t − t0) / X`, where
//! `start` is the wall instant the first paced message was played at and `t0` its log
//! time. Each message is scheduled from the first one, not from the previous one, so
//! sleep overshoot does not accumulate: a late message is played at once and the next
//! ones keep the recorded schedule.

use std::time::{Duration, Instant};

/// Schedules recorded log times (ns) on the wall clock at a rate.
#[derive(Debug, Clone)]
pub struct Pacer {
    rate: f64,
    origin: Option<(Instant, u64)>,
}

impl Pacer {
    /// A pacer playing `rate` times faster than recorded (0.5: half speed).
    /// `None` unless `rate` is finite and positive.
    pub fn new(rate: f64) -> Option<Self> {
        (rate.is_finite() && rate > 0.0).then_some(Pacer { rate, origin: None })
    }

    /// The rate.
    pub fn rate(&self) -> f64 {
        self.rate
    }

    /// The wall instant and log time the schedule started from (the first call of
    /// [`Pacer::due`]).
    pub fn origin(&self) -> Option<(Instant, u64)> {
        self.origin
    }

    /// When the message logged at `t_ns` is due. The first call starts the schedule:
    /// that message is due `now`. A log time before the first one (a file not sorted
    /// by log time) is due at the start, that is at once.
    pub fn due(&mut self, t_ns: u64, now: Instant) -> Instant {
        let (start, t0) = *self.origin.get_or_insert((now, t_ns));
        let offset = Duration::try_from_secs_f64(t_ns.saturating_sub(t0) as f64 * 1e-9 / self.rate)
            .unwrap_or(Duration::MAX);
        // A far-future instant (a tiny rate over a long file) saturates to a year.
        start
            .checked_add(offset)
            .unwrap_or_else(|| start + Duration::from_secs(365 * 86_400))
    }

    /// How long to wait at `now` for the message logged at `t_ns` (zero when it is
    /// due or late).
    pub fn delay(&mut self, t_ns: u64, now: Instant) -> Duration {
        self.due(t_ns, now).saturating_duration_since(now)
    }

    /// Sleeps until the message logged at `t_ns` is due.
    pub fn wait(&mut self, t_ns: u64) {
        let d = self.delay(t_ns, Instant::now());
        if !d.is_zero() {
            std::thread::sleep(d);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    #[test]
    fn rejects_rates_that_are_not_positive() {
        for r in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(Pacer::new(r).is_none(), "{r}");
        }
        assert_eq!(Pacer::new(2.5).unwrap().rate(), 2.5);
    }

    #[test]
    fn schedules_from_the_first_message_scaled_by_the_rate() {
        let now = Instant::now();
        let mut p = Pacer::new(4.0).unwrap();
        let t0 = 1_700_000_000_000 * MS;
        assert_eq!(p.due(t0, now), now);
        assert_eq!(p.origin(), Some((now, t0)));
        // 100 ms of recorded time at 4× is 25 ms of wall time.
        assert_eq!(p.due(t0 + 100 * MS, now), now + Duration::from_millis(25));
        assert_eq!(p.due(t0 + 3000 * MS, now), now + Duration::from_millis(750));
        // Half speed.
        let mut slow = Pacer::new(0.5).unwrap();
        slow.due(t0, now);
        assert_eq!(slow.due(t0 + 10 * MS, now), now + Duration::from_millis(20));
    }

    #[test]
    fn a_late_message_is_due_at_once_and_later_ones_keep_the_schedule() {
        let start = Instant::now();
        let mut p = Pacer::new(1.0).unwrap();
        p.due(0, start);
        // 30 ms late for the message at 10 ms: no wait...
        let late = start + Duration::from_millis(40);
        assert_eq!(p.delay(10 * MS, late), Duration::ZERO);
        // ...and the one at 50 ms still waits only until start + 50 ms.
        assert_eq!(p.delay(50 * MS, late), Duration::from_millis(10));
    }

    #[test]
    fn earlier_log_times_and_extreme_rates_do_not_panic() {
        let now = Instant::now();
        let mut p = Pacer::new(1.0).unwrap();
        p.due(5_000 * MS, now);
        assert_eq!(p.due(1_000 * MS, now), now);
        let mut tiny = Pacer::new(1e-300).unwrap();
        tiny.due(0, now);
        assert!(tiny.due(u64::MAX, now) > now + Duration::from_secs(86_400));
        let mut huge = Pacer::new(1e300).unwrap();
        huge.due(0, now);
        assert_eq!(huge.due(u64::MAX, now), now);
    }

    #[test]
    fn wait_sleeps_until_due() {
        let mut p = Pacer::new(10.0).unwrap();
        let start = Instant::now();
        p.wait(0);
        p.wait(200 * MS); // 20 ms of wall time
        let e = start.elapsed();
        assert!(e >= Duration::from_millis(20), "{e:?}");
    }
}
