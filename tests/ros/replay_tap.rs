//! Paced replay without ROS: a [`ReplayTap`] (what `graspkit replay --publish` plays
//! on ROS topics) sees every input before the core analyses it and every result as
//! it is produced, at the recorded log time scaled by the rate, and the same results
//! as an unpaced replay.

use crate::common;
use graspkit::replay::{replay_with, InputMessage, ReplayOptions, ReplaySummary, ReplayTap};
use graspkit::ros::config::NodeConfig;
use graspkit::ros::msgs::*;
use graspkit::ros::processor::{Clock, OutputSink};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

#[derive(Debug, Clone, PartialEq)]
enum Event {
    Input(&'static str, Time),
    State(Box<GraspState>),
    Wrench,
    Markers,
    /// `received_joint_states` of a diagnostics message.
    Diagnostics(String),
}

/// Records (wall instant, recorded time, event).
#[derive(Default)]
struct RecordingTap {
    events: Vec<(Instant, u64, Event)>,
    /// Set this flag at the n-th input.
    stop_at: Option<(usize, Arc<AtomicBool>)>,
    inputs: usize,
    diagnostics: bool,
}

impl RecordingTap {
    fn push(&mut self, clock: &Clock, e: Event) {
        self.events.push((Instant::now(), clock.time_ns, e));
    }

    fn states(&self) -> Vec<GraspState> {
        self.events
            .iter()
            .filter_map(|(_, _, e)| match e {
                Event::State(s) => {
                    let mut s = (**s).clone();
                    // Measured, not results.
                    s.compute_time_us = 0.0;
                    s.force_solve_time_us = 0.0;
                    Some(s)
                }
                _ => None,
            })
            .collect()
    }
}

impl OutputSink for RecordingTap {
    fn grasp_state(&mut self, clock: &Clock, msg: &GraspState) -> Result<(), String> {
        self.push(clock, Event::State(Box::new(msg.clone())));
        Ok(())
    }
    fn object_wrench(&mut self, clock: &Clock, _: &WrenchStamped) -> Result<(), String> {
        self.push(clock, Event::Wrench);
        Ok(())
    }
    fn markers(&mut self, clock: &Clock, _: &MarkerArray) -> Result<(), String> {
        self.push(clock, Event::Markers);
        Ok(())
    }
}

impl ReplayTap for RecordingTap {
    fn input(&mut self, clock: &Clock, _topic: &str, msg: InputMessage<'_>) {
        let e = match msg {
            InputMessage::JointState(m) => Event::Input("joint_states", m.header.stamp),
            InputMessage::Contacts(m) => Event::Input("contacts", m.header.stamp),
            InputMessage::Wrench(m) => Event::Input("wrench", m.header.stamp),
            InputMessage::Gazebo(m) => Event::Input("gazebo", m.header.stamp),
        };
        self.push(clock, e);
        self.inputs += 1;
        if let Some((n, flag)) = &self.stop_at {
            if self.inputs == *n {
                flag.store(true, Ordering::Relaxed);
            }
        }
    }
    fn wants_diagnostics(&self) -> bool {
        self.diagnostics
    }
    fn diagnostics(&mut self, clock: &Clock, msg: &DiagnosticArray) {
        let v = msg.status[0]
            .values
            .iter()
            .find(|kv| kv.key == "received_joint_states")
            .map(|kv| kv.value.clone())
            .unwrap_or_default();
        self.push(clock, Event::Diagnostics(v));
    }
    fn sent(&self) -> (BTreeMap<String, u64>, u64) {
        let mut m = BTreeMap::new();
        m.insert("events".to_string(), self.events.len() as u64);
        (m, 0)
    }
}

fn bag() -> (PathBuf, NodeConfig) {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("bags");
    let cfg = NodeConfig::from_path(&root.join("paradigmatic_santello.yaml")).unwrap();
    (root.join("paradigmatic_santello1_tripod.mcap"), cfg)
}

fn run(cfg: &NodeConfig, rate: Option<f64>) -> (RecordingTap, ReplaySummary) {
    let (path, _) = bag();
    let mut tap = RecordingTap {
        diagnostics: true,
        ..RecordingTap::default()
    };
    let options = ReplayOptions {
        rate,
        ..ReplayOptions::default()
    };
    let s = replay_with(
        &path,
        cfg,
        cfg.build_pipeline().unwrap(),
        &options,
        &mut |_| {},
        Some(&mut tap),
    )
    .unwrap();
    (tap, s)
}

/// Every event is played no earlier than its scaled recorded time and, loosely (a
/// loaded 2-core machine), not much later; the span is the recorded span / rate.
fn check_schedule(tap: &RecordingTap, rate: f64) {
    let (w0, t0, _) = tap.events[0];
    let mut worst = 0.0f64;
    for (w, t, e) in &tap.events {
        let due = (t - t0) as f64 * 1e-9 / rate;
        let at = w.duration_since(w0).as_secs_f64();
        assert!(at >= due - 1e-4, "{e:?} played {at:.4} s, due {due:.4} s");
        worst = worst.max(at - due);
    }
    assert!(worst < 0.2, "worst lateness {worst:.3} s");
    let (w1, t1, _) = tap.events.last().unwrap();
    let span = w1.duration_since(w0).as_secs_f64();
    let recorded = (t1 - t0) as f64 * 1e-9;
    assert!(
        (span - recorded / rate).abs() < 0.3 * recorded / rate,
        "span {span:.3} s, recorded {recorded:.3} s / {rate}"
    );
}

#[test]
fn paced_replay_plays_inputs_then_results_on_the_scaled_timeline() {
    let (_, cfg) = bag();
    let rate = 5.0;
    let (tap, summary) = run(&cfg, Some(rate));
    assert_eq!(summary.published["events"], tap.events.len() as u64);
    let inputs = tap
        .events
        .iter()
        .filter(|(_, _, e)| matches!(e, Event::Input(..)))
        .count();
    assert_eq!(inputs, 301);
    assert_eq!(tap.states().len(), 302);
    // Each input comes before the GraspState it causes (same stamp), which follows
    // it before the next input.
    let mut last_input: Option<Time> = None;
    let mut followed = 0;
    for (_, _, e) in &tap.events {
        match e {
            Event::Input(_, stamp) => last_input = Some(*stamp),
            Event::State(s) => {
                if let Some(stamp) = last_input {
                    assert_eq!(s.header.stamp, stamp);
                    followed += 1;
                }
            }
            _ => {}
        }
    }
    // At most the state published before the first input follows none.
    assert!(
        followed + 1 >= tap.states().len(),
        "{followed} states checked"
    );
    check_schedule(&tap, rate);
    // Diagnostics every 0.2 s (the config's period) of the 3 s recorded from the
    // contacts to the last joint state, counting the joint states received so far.
    let diags: Vec<(u64, u64)> = tap
        .events
        .iter()
        .filter_map(|(_, t, e)| match e {
            Event::Diagnostics(v) => Some((*t, v.parse().unwrap())),
            _ => None,
        })
        .collect();
    assert_eq!(diags.len(), 15, "{diags:?}");
    let t0 = tap.events[0].1;
    for (k, (t, n)) in diags.iter().enumerate() {
        let period_end = t0 + (k as u64 + 1) * 200_000_000;
        assert!(*t >= period_end && *t < period_end + 10_000_000, "{k}: {t}");
        // Joint states at 100 Hz from 10 ms after the contacts: ~20 per period.
        assert!(n.abs_diff(20 * (k as u64 + 1)) <= 1, "{k}: {n}");
    }

    // Pacing changes when, not what.
    let (fast, _) = run(&cfg, None);
    assert_eq!(fast.states(), tap.states());
}

#[test]
fn coalesced_updates_are_paced_at_their_slot_time() {
    // Joint states at 100 Hz, analyses at most 20 Hz: most updates wait for a slot
    // between two inputs; they are played no earlier than that slot (scaled).
    let (_, mut cfg) = bag();
    cfg.max_rate_hz = 20.0;
    let rate = 5.0;
    let (tap, summary) = run(&cfg, Some(rate));
    assert!(
        summary.stats.coalesced > 100,
        "{:?}",
        summary.stats.coalesced
    );
    // An update run at its slot carries the slot's time, later than its input's.
    let slot_states = tap
        .events
        .windows(2)
        .filter(|w| matches!(w[1].2, Event::State(_)) && w[1].1 > w[0].1)
        .count();
    assert!(
        slot_states > 10,
        "{slot_states} updates played at their slot"
    );
    check_schedule(&tap, rate);
}

#[test]
fn a_stop_ends_the_replay_with_a_finished_output_and_a_count() {
    let (path, cfg) = bag();
    let dir = common::temp_dir("replay-stop");
    let out = dir.join("out.mcap");
    let flag = Arc::new(AtomicBool::new(false));
    let mut tap = RecordingTap {
        stop_at: Some((51, flag.clone())),
        ..RecordingTap::default()
    };
    let options = ReplayOptions {
        rate: Some(5.0),
        out: Some(out.clone()),
        stop: Some(flag),
        ..ReplayOptions::default()
    };
    let s = replay_with(
        &path,
        &cfg,
        cfg.build_pipeline().unwrap(),
        &options,
        &mut |_| {},
        Some(&mut tap),
    )
    .unwrap();
    assert!(s.stopped);
    // The 51st input was fed (the flag is set as it is played), the 250 after not.
    assert_eq!(s.inputs_total(), 51);
    assert_eq!(s.skipped, 250);
    assert!(s.report("test").contains("250 messages not played"));
    // About 50 inputs at 100 Hz, 5×: 0.1 s, not the 0.6 s of the whole file.
    let (w0, _, _) = tap.events[0];
    let (w1, _, _) = tap.events.last().unwrap();
    assert!(w1.duration_since(w0).as_secs_f64() < 0.4);
    // The output is a finished file with the inputs that were played.
    let mut inputs = 0;
    let report = graspkit::record::read_messages(&std::fs::read(&out).unwrap(), |m| {
        if m.topic == "/joint_states" || m.topic == "/grasp/contacts" {
            inputs += 1;
        }
    })
    .unwrap();
    assert!(report.finished, "{report:?}");
    assert_eq!(inputs, 51);
    std::fs::remove_dir_all(&dir).ok();
}
