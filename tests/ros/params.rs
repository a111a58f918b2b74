//! Run-time parameters without ROS: a recording with `rcl_interfaces/ParameterEvent`s
//! replays with the changes applied at their recorded time, checked as the node
//! checks them (a refused value is reported, another node's event is ignored).

use crate::common;
use graspkit::record::{decode_cdr, read_messages, OfferedQos, Recorder, RecorderOptions};
use graspkit::replay::{replay, ReplayOptions, ReplaySummary};
use graspkit::ros::config::NodeConfig;
use graspkit::ros::msgs::*;
use graspkit::ros::params::{ParamChange, ParameterEvent, PARAMETER_EVENT_TYPE};
use std::io::Cursor;

fn config() -> NodeConfig {
    let mut c = common::node_test_config();
    c.markers = false;
    c
}

const T0: u64 = 1_000_000_000_000;
/// The event's time: between joint states 50 and 51 (1 kHz from T0 + 1 ms).
const T_EVENT: u64 = T0 + 50_500_000;

fn event(node: &str, changes: &[ParamChange], t: u64) -> ParameterEvent {
    ParameterEvent {
        stamp: graspkit::ros::msgs::ns_time(t).into_ros(),
        node: node.into(),
        new_parameters: vec![],
        changed_parameters: changes.iter().map(ParamChange::to_raw).collect(),
        deleted_parameters: vec![],
    }
}

trait IntoRos {
    fn into_ros(self) -> ros2_client::builtin_interfaces::Time;
}

impl IntoRos for Time {
    fn into_ros(self) -> ros2_client::builtin_interfaces::Time {
        ros2_client::ROSTime::from_nanos(graspkit::ros::msgs::time_ns(&self) as i64).into()
    }
}

/// Tripod contacts, 100 joint states at 1 kHz closing onto the Santello mean, and
/// (when `with_events`) a change of friction, force rate and markers after the 50th,
/// a refused value and another node's event.
fn recording(with_events: bool) -> Vec<u8> {
    let mut r = Recorder::new(
        Cursor::new(Vec::new()),
        RecorderOptions {
            flush_interval: None,
            ..RecorderOptions::default()
        },
    )
    .unwrap();
    let js = r
        .channel(
            "/joint_states",
            JointState::TYPE,
            &[OfferedQos::reliable(10)],
        )
        .unwrap();
    let ct = r
        .channel(
            "/grasp/contacts",
            HandContactArray::TYPE,
            &[OfferedQos::reliable(10)],
        )
        .unwrap();
    let pe = r
        .channel(
            "/parameter_events",
            PARAMETER_EVENT_TYPE,
            &[OfferedQos::reliable(1000)],
        )
        .unwrap();
    r.write(ct, T0, T0, &common::tripod_contacts()).unwrap();
    let q = graspkit::formats::builtin::synergies("santello")
        .unwrap()
        .q0;
    let names: Vec<String> = ["thumb", "index", "middle", "ring", "little"]
        .iter()
        .flat_map(|f| (0..4).map(move |k| format!("{f}_j{k}")))
        .collect();
    for k in 0..100u64 {
        let t = T0 + (k + 1) * 1_000_000;
        let s = 0.8 + 0.2 * (k as f64 / 100.0);
        let msg = JointState {
            header: Header {
                stamp: graspkit::ros::msgs::ns_time(t),
                frame_id: String::new(),
            },
            name: names.clone(),
            position: q.iter().map(|v| v * s).collect(),
            ..JointState::default()
        };
        r.write(js, t, t, &msg).unwrap();
        if with_events && k == 49 {
            let e = event(
                "/graspkit",
                &[
                    ParamChange::Mu(0.9),
                    ParamChange::ForcesMaxRateHz(50.0),
                    ParamChange::Markers(true),
                ],
                T_EVENT,
            );
            r.write(pe, T_EVENT, T_EVENT, &e).unwrap();
            // Another node's parameters are not the node's.
            let other = event("/other_node", &[ParamChange::Mu(0.1)], T_EVENT + 1);
            r.write(pe, T_EVENT + 1, T_EVENT + 1, &other).unwrap();
        }
        if with_events && k == 79 {
            let mut bad = event("/graspkit", &[ParamChange::Mu(0.9)], t + 1);
            bad.changed_parameters[0].value.double_value = -1.0;
            r.write(pe, t + 1, t + 1, &bad).unwrap();
        }
    }
    r.finish().unwrap().into_inner()
}

fn replay_to(input: &[u8], cfg: &NodeConfig, name: &str) -> (ReplaySummary, Vec<u8>) {
    replay_prefetch(input, cfg, name, 0)
}

fn replay_prefetch(
    input: &[u8],
    cfg: &NodeConfig,
    name: &str,
    prefetch: usize,
) -> (ReplaySummary, Vec<u8>) {
    let dir = common::temp_dir(&format!("params-{name}"));
    let inp = dir.join("in.mcap");
    let out = dir.join("out.mcap");
    std::fs::write(&inp, input).unwrap();
    let s = replay(
        &inp,
        cfg,
        cfg.build_pipeline().unwrap(),
        &ReplayOptions {
            out: Some(out.clone()),
            prefetch,
            ..ReplayOptions::default()
        },
        &mut |_| {},
    )
    .unwrap();
    let bytes = std::fs::read(&out).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    (s, bytes)
}

/// (log time, GraspState) of an output, and the log times of its markers.
fn outputs(buf: &[u8]) -> (Vec<(u64, GraspState)>, Vec<u64>) {
    let (mut states, mut markers) = (Vec::new(), Vec::new());
    read_messages(buf, |m| match m.topic {
        "/grasp/state" => {
            let mut s: GraspState = decode_cdr(m.data).unwrap();
            s.compute_time_us = 0.0;
            s.force_solve_time_us = 0.0;
            states.push((m.log_time, s));
        }
        "/grasp/markers" => markers.push(m.log_time),
        _ => {}
    })
    .unwrap();
    (states, markers)
}

#[test]
fn recorded_parameter_changes_apply_at_their_time() {
    let cfg = config();
    let (s, out) = replay_to(&recording(true), &cfg, "events");
    // The same with the analysis on a second thread (the CLI's default).
    let (sp, out_p) = replay_prefetch(&recording(true), &cfg, "events-prefetch", 128);
    assert_eq!(outputs(&out_p), outputs(&out));
    assert!(sp.prefetch.used > 0, "{:?}", sp.prefetch);
    assert_eq!(s.stats.parameter_changes, 3);
    assert_eq!(s.parameters_refused, 1, "{:?}", s.parameter_refusals);
    assert!(
        s.parameter_refusals[0].starts_with("mu: must be finite and ≥ 0, got -1"),
        "{:?}",
        s.parameter_refusals
    );
    assert!(s
        .report("test")
        .contains("params    3 changes applied, 1 refused"));
    assert_eq!(s.inputs["/parameter_events"], 2, "the node's two events");
    assert_eq!(s.other_messages, 1, "another node's event");
    // start + contacts + 100 joint states + the update of the accepted change.
    assert_eq!(s.stats.updates, 103);
    let (states, markers) = outputs(&out);
    assert_eq!(states.len(), 103);
    let at_event = states.iter().position(|(t, _)| *t == T_EVENT).unwrap();
    let ev = &states[at_event].1;
    assert_eq!(graspkit::ros::msgs::time_ns(&ev.header.stamp), T_EVENT);
    assert_eq!(ev.forces_age_s, 0.0, "a friction change solves at once");
    for (t, st) in &states[1..] {
        let mu = if *t >= T_EVENT { 0.9 } else { 0.5 };
        assert!(st.contacts.iter().all(|c| c.friction == mu), "{t}");
    }
    // Before: a solve per update; after: at most 50 per second of recorded time.
    assert!(states[1..at_event]
        .iter()
        .all(|(_, s)| s.forces_age_s == 0.0));
    let fresh = states[at_event..]
        .iter()
        .filter(|(_, s)| s.forces_age_s == 0.0)
        .count();
    assert!((2..=4).contains(&fresh), "{fresh} solves in 50 ms at 50 Hz");
    // Markers from the change on, at most 30 a second (`markers_rate_hz`): at the
    // change, a slot later, and the last state's a slot after that (after the
    // last input).
    assert_eq!(
        markers,
        [T_EVENT, T_EVENT + 33_333_333, T_EVENT + 66_666_666],
        "{} states from the change",
        states.len() - at_event
    );

    // The forces after the change are those of a replay configured with μ = 0.9
    // from the start, at every fresh solve.
    let mut cfg09 = config();
    cfg09.mu = 0.9;
    let (_, out09) = replay_to(&recording(false), &cfg09, "mu09");
    let (ref09, _) = outputs(&out09);
    let mut compared = 0;
    for (t, st) in &states[at_event + 1..] {
        if st.forces_age_s != 0.0 {
            continue;
        }
        let (_, r) = ref09.iter().find(|(t9, _)| t9 == t).unwrap();
        // Equal to the solver's tolerance: the optimiser of a long-lived problem
        // has seen other data before (clarabel's update_data), not the same path.
        assert_eq!(st.contact_forces.len(), r.contact_forces.len(), "at {t}");
        assert!(!st.contact_forces.is_empty(), "at {t}");
        for (a, b) in st.contact_forces.iter().zip(&r.contact_forces) {
            let d = [a.x - b.x, a.y - b.y, a.z - b.z];
            assert!(d.iter().all(|v| v.abs() < 1e-6), "{a:?} vs {b:?} at {t}");
        }
        assert!((st.friction_margin - r.friction_margin).abs() < 1e-6);
        assert_eq!(st.contacts, r.contacts);
        compared += 1;
    }
    assert!(compared >= 1);

    // Deterministic, and the output (which holds the events) replays the same.
    let (_, out2) = replay_to(&recording(true), &cfg, "events2");
    assert_eq!(outputs(&out2), (states.clone(), markers.clone()));
    let (s3, out3) = replay_to(&out, &cfg, "again");
    assert_eq!(s3.stats.parameter_changes, 3);
    assert_eq!(outputs(&out3).0, states);
}
