//! MCAP recording and replay without ROS: round trips, unfinished, truncated and
//! corrupted files (a seeded mutation test bounded in count), replay determinism and
//! rate limits on recorded time.

use graspkit::io::node_config::NodeConfig;
use graspkit::node::msgs::*;
use graspkit::record::replay::{replay, ReplayOptions};
use graspkit::record::{decode_cdr, read_messages, Recorder, RecorderOptions};
use rand::{Rng, SeedableRng};
use std::io::Cursor;
use std::path::PathBuf;

const JOINTS: [&str; 5] = ["thumb", "index", "middle", "ring", "little"];

fn joint_names() -> Vec<String> {
    JOINTS
        .iter()
        .flat_map(|f| (0..4).map(move |k| format!("{f}_j{k}")))
        .collect()
}

fn config() -> NodeConfig {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/ros/node_test.yaml");
    NodeConfig::from_path(&path).unwrap()
}

fn tripod() -> HandContactArray {
    HandContactArray {
        header: Header {
            stamp: Time {
                sec: 1000,
                nanosec: 0,
            },
            frame_id: "hand".into(),
        },
        contacts: ["thumb", "index", "middle"]
            .iter()
            .map(|f| HandContact {
                finger: (*f).into(),
                link: 3,
                alpha: 1.0,
                kind: HandContact::HARD_FINGER,
                friction: 0.0,
            })
            .collect(),
        has_object_center: false,
        object_center: Point::default(),
    }
}

/// The tripod grasp posture (config/scenarios/tripod.json: the Santello mean).
fn tripod_q() -> Vec<f64> {
    graspkit::io::builtin::synergies("santello").unwrap().q0
}

/// A recording: the tripod contacts, then `n` joint states at `hz`, closing onto the
/// tripod posture.
fn recording(n: usize, hz: f64, options: RecorderOptions) -> Vec<u8> {
    let mut r = Recorder::new(Cursor::new(Vec::new()), options).unwrap();
    let js = r.channel("/joint_states", JointState::TYPE).unwrap();
    let ct = r
        .channel("/grasp/contacts", HandContactArray::TYPE)
        .unwrap();
    let t0 = 1_000_000_000_000u64;
    r.write(ct, t0, t0, &tripod()).unwrap();
    let q = tripod_q();
    let names = joint_names();
    for k in 0..n {
        let t = t0 + ((k + 1) as f64 * 1e9 / hz) as u64;
        let s = 0.8 + 0.2 * (k as f64 / n.max(1) as f64);
        let msg = JointState {
            header: Header {
                stamp: graspkit::record::ns_time(t),
                frame_id: String::new(),
            },
            name: names.clone(),
            position: q.iter().map(|v| v * s).collect(),
            ..JointState::default()
        };
        r.write(js, t, t, &msg).unwrap();
    }
    r.finish().unwrap().into_inner()
}

fn small_chunks() -> RecorderOptions {
    RecorderOptions {
        flush_interval: None,
        chunk_size: 4096,
        ..RecorderOptions::default()
    }
}

#[test]
fn round_trip_decodes_every_message() {
    let buf = recording(200, 1000.0, small_chunks());
    let mut js = Vec::new();
    let report = read_messages(&buf, |m| {
        if m.topic == "/joint_states" {
            assert_eq!(m.schema, "sensor_msgs/msg/JointState");
            assert_eq!(m.encoding, "cdr");
            let msg: JointState = decode_cdr(m.data).unwrap();
            assert_eq!(graspkit::record::time_ns(&msg.header.stamp), m.publish_time);
            js.push(msg);
        }
    })
    .unwrap();
    assert!(report.is_complete(), "{report:?}");
    assert_eq!(report.messages, 201);
    assert!(report.chunks > 5, "small chunks: {}", report.chunks);
    assert_eq!(report.lost_messages, Some(0));
    assert_eq!(js.len(), 200);
    assert_eq!(js[0].name, joint_names());
}

#[test]
fn unfinished_file_recovers_complete_chunks() {
    let buf = recording(500, 1000.0, small_chunks());
    let mut full = 0;
    read_messages(&buf, |_| full += 1).unwrap();
    // Cut in the middle of the data section: like a SIGKILL between two flushes.
    for cut in [buf.len() / 3, buf.len() / 2, buf.len() * 3 / 4] {
        let mut got = 0u64;
        let report = read_messages(&buf[..cut], |_| got += 1).unwrap();
        assert!(!report.finished);
        assert!(report.chunks >= 1);
        assert!(got > 0 && got < full);
        assert_eq!(report.messages, got);
        assert!(report.truncated_bytes > 0 || report.damaged_chunks == 0);
        assert!(report.damage_summary().unwrap().contains("unfinished"));
    }
}

#[test]
fn not_mcap_is_a_clear_error() {
    assert!(read_messages(b"", |_| {}).unwrap_err().contains("empty"));
    assert!(read_messages(b"\x89MCA", |_| {})
        .unwrap_err()
        .contains("truncated"));
    assert!(read_messages(b"hello world, not mcap", |_| {})
        .unwrap_err()
        .contains("not an MCAP"));
}

#[test]
fn corrupted_chunk_is_skipped_and_counted() {
    let buf = recording(300, 1000.0, small_chunks());
    let mut total = 0;
    let clean = read_messages(&buf, |_| total += 1).unwrap();
    // Flip one byte in the middle of the file (inside a chunk's compressed data).
    let mut bad = buf.clone();
    let i = bad.len() / 2;
    bad[i] ^= 0x5a;
    let mut got = 0;
    let report = read_messages(&bad, |_| got += 1).unwrap();
    assert!(
        report.damaged_chunks + report.damaged_records >= 1 || report.truncated_bytes > 0,
        "{report:?}"
    );
    assert!(got < total && got > 0);
    assert!(report.lost_messages.unwrap_or(0) > 0 || report.truncated_bytes > 0);
    assert!(clean.is_complete());
}

/// Seeded mutations (byte flips, truncations, inserted and deleted runs, overwritten
/// length fields) of a small recording: reading and replaying never panics and
/// never delivers more messages than the file holds. Bounded in count for CI; the
/// open-ended version is `fuzz/` (cargo-fuzz).
#[test]
fn seeded_mutations_never_panic() {
    let buf = recording(60, 1000.0, small_chunks());
    let mut total = 0u64;
    read_messages(&buf, |_| total += 1).unwrap();
    let mut rng = rand::rngs::StdRng::seed_from_u64(0x6d636170);
    let dir = std::env::temp_dir().join(format!("graspkit-mutations-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = config();
    for case in 0..400 {
        let mut m = buf.clone();
        match case % 5 {
            0 => {
                for _ in 0..rng.random_range(1..8) {
                    let i = rng.random_range(0..m.len());
                    m[i] = rng.random();
                }
            }
            1 => m.truncate(rng.random_range(0..m.len())),
            2 => {
                let i = rng.random_range(0..m.len());
                let n = rng.random_range(1..64).min(m.len() - i);
                m.drain(i..i + n);
            }
            3 => {
                let i = rng.random_range(0..m.len());
                let junk: Vec<u8> = (0..rng.random_range(1..64)).map(|_| rng.random()).collect();
                m.splice(i..i, junk);
            }
            _ => {
                // A record length field: 8 bytes after an opcode.
                let i = rng.random_range(8..m.len().saturating_sub(9).max(9));
                let v: u64 = match rng.random_range(0..3) {
                    0 => u64::MAX,
                    1 => rng.random::<u32>() as u64,
                    _ => rng.random(),
                };
                let end = (i + 8).min(m.len());
                m[i..end].copy_from_slice(&v.to_le_bytes()[..end - i]);
            }
        }
        let mut got = 0u64;
        if let Ok(report) = read_messages(&m, |msg| {
            got += 1;
            // Decoding a damaged message is an error, never a panic.
            let _ = decode_cdr::<JointState>(msg.data);
        }) {
            assert_eq!(report.messages, got);
        }
        if case % 10 == 0 {
            // The whole replay path too.
            let path = dir.join(format!("m{case}.mcap"));
            std::fs::write(&path, &m).unwrap();
            let _ = replay(
                &path,
                &cfg,
                cfg.build_pipeline().unwrap(),
                &ReplayOptions::default(),
                &mut |_| {},
            );
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

fn states_of(buf: &[u8]) -> Vec<GraspState> {
    let mut out = Vec::new();
    read_messages(buf, |m| {
        if m.topic == "/grasp/state" {
            let mut s: GraspState = decode_cdr(m.data).unwrap();
            s.compute_time_us = 0.0;
            s.force_solve_time_us = 0.0;
            out.push(s);
        }
    })
    .unwrap();
    out
}

fn replay_to(
    input: &[u8],
    cfg: &NodeConfig,
    name: &str,
) -> (graspkit::record::replay::ReplaySummary, Vec<u8>) {
    replay_with(input, cfg, name, 0)
}

fn replay_with(
    input: &[u8],
    cfg: &NodeConfig,
    name: &str,
    prefetch: usize,
) -> (graspkit::record::replay::ReplaySummary, Vec<u8>) {
    let dir = std::env::temp_dir().join(format!("graspkit-replay-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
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

#[test]
fn replay_is_deterministic_and_analyses_every_joint_state() {
    let cfg = config();
    let input = recording(100, 200.0, small_chunks());
    let (a, out_a) = replay_to(&input, &cfg, "a");
    let (b, out_b) = replay_to(&input, &cfg, "b");
    assert_eq!(a.inputs_total(), 101);
    assert_eq!(a.stats.updates, 102, "start + contacts + 100 joint states");
    assert_eq!(a.stats.states_by_status.get(&0), Some(&101));
    let (sa, sb) = (states_of(&out_a), states_of(&out_b));
    assert_eq!(sa.len(), 102);
    assert_eq!(sa, sb, "two replays give the same GraspStates");
    assert_eq!(b.stats.force_solves, a.stats.force_solves);
    // The output holds the inputs too: replaying it again gives the same states.
    let (c, out_c) = replay_to(&out_a, &cfg, "c");
    assert_eq!(c.inputs_total(), 101);
    assert_eq!(states_of(&out_c), sa);
}

/// Full joint states, a contact change, partial joint states (only the thumb's),
/// a rejected one and a return to the tripod: everything the prediction of the
/// joint values ahead has to follow or give up on.
fn mixed_recording() -> Vec<u8> {
    let mut r = Recorder::new(Cursor::new(Vec::new()), small_chunks()).unwrap();
    let js = r.channel("/joint_states", JointState::TYPE).unwrap();
    let ct = r
        .channel("/grasp/contacts", HandContactArray::TYPE)
        .unwrap();
    let t0 = 1_000_000_000_000u64;
    let mut t = t0;
    r.write(ct, t, t, &tripod()).unwrap();
    let q = tripod_q();
    let names = joint_names();
    let joint_state = |t: u64, names: Vec<String>, position: Vec<f64>| JointState {
        header: Header {
            stamp: graspkit::record::ns_time(t),
            frame_id: String::new(),
        },
        name: names,
        position,
        ..JointState::default()
    };
    for k in 0..60 {
        t += 2_000_000;
        let s = 0.8 + 0.004 * k as f64;
        let msg = joint_state(t, names.clone(), q.iter().map(|v| v * s).collect());
        r.write(js, t, t, &msg).unwrap();
    }
    t += 1_000_000;
    let mut four = tripod();
    four.contacts.push(HandContact {
        finger: "ring".into(),
        ..four.contacts[0].clone()
    });
    r.write(ct, t, t, &four).unwrap();
    for k in 0..40 {
        t += 2_000_000;
        let thumb: Vec<String> = names[..4].to_vec();
        let mut position: Vec<f64> = q[..4]
            .iter()
            .map(|v| v * (1.0 - 0.003 * k as f64))
            .collect();
        if k == 17 {
            position[2] = f64::NAN;
        }
        r.write(js, t, t, &joint_state(t, thumb, position)).unwrap();
    }
    t += 1_000_000;
    r.write(ct, t, t, &tripod()).unwrap();
    for k in 0..30 {
        t += 2_000_000;
        let msg = joint_state(
            t,
            names.clone(),
            q.iter().map(|v| v * (0.9 + 0.002 * k as f64)).collect(),
        );
        r.write(js, t, t, &msg).unwrap();
    }
    r.finish().unwrap().into_inner()
}

#[test]
fn analysis_on_a_second_thread_gives_the_same_states() {
    let cfg = config();
    let input = mixed_recording();
    let (one, out_one) = replay_with(&input, &cfg, "one-thread", 0);
    assert_eq!(one.prefetch.queued, 0);
    for depth in [1, 8, 64] {
        let (two, out_two) = replay_with(&input, &cfg, &format!("two-threads-{depth}"), depth);
        assert_eq!(two.stats.updates, one.stats.updates);
        assert_eq!(
            states_of(&out_two),
            states_of(&out_one),
            "depth {depth}: the same GraspStates"
        );
        let p = two.prefetch;
        // Every joint state but the first of each stretch can be analysed ahead.
        assert!(p.used >= 100, "depth {depth}: {p:?}");
        assert!(p.used + p.discarded <= p.queued, "{p:?}");
    }
    assert!(one.stats.rejected_by_reason.values().sum::<u64>() >= 1);
}

#[test]
fn rate_limits_use_recorded_time() {
    // 1 kHz joint states for 0.5 s of recorded time, forces at most 100 Hz, ε 10 Hz:
    // replayed in far less than 0.5 s, the solves follow the recorded clock.
    let mut cfg = config();
    cfg.forces.max_rate_hz = 100.0;
    let input = recording(500, 1000.0, small_chunks());
    let (s, out) = replay_to(&input, &cfg, "rate");
    assert_eq!(s.stats.updates, 502);
    // One solve per 10 ms slot of the 0.5 s, plus the contact change.
    assert!(
        (50..=53).contains(&s.stats.force_solves),
        "{} solves",
        s.stats.force_solves
    );
    assert!((5..=7).contains(&s.stats.epsilon_evaluations));
    let states = states_of(&out);
    let fresh = states.iter().filter(|s| s.forces_age_s == 0.0).count();
    assert_eq!(fresh as u64, s.stats.force_solves);
    assert!(states.iter().all(|s| s.forces_age_s < 0.0105));
}

#[test]
fn recorded_config_is_in_the_metadata() {
    let cfg = config();
    let dir = std::env::temp_dir().join(format!("graspkit-meta-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let inp = dir.join("in.mcap");
    std::fs::write(&inp, recording(3, 100.0, small_chunks())).unwrap();
    let out = dir.join("out.mcap");
    replay(
        &inp,
        &cfg,
        cfg.build_pipeline().unwrap(),
        &ReplayOptions {
            out: Some(out.clone()),
            config_source: Some(("test".into(), "hand: paradigmatic\n".into())),
            ..ReplayOptions::default()
        },
        &mut |_| {},
    )
    .unwrap();
    let meta = graspkit::record::reader::read_metadata(&out).unwrap();
    let g = &meta["graspkit"];
    assert_eq!(g["kind"], "replay");
    assert_eq!(g["hand_name"], "paradigmatic");
    assert_eq!(g["graspkit_version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(g["config_yaml"], "hand: paradigmatic\n");
    std::fs::remove_dir_all(&dir).ok();
}

/// The sample bags of `bags/` replay with their configs to what bags/README.md says.
#[test]
fn sample_bags_replay() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("bags");
    let run = |bag: &str, cfg: &str| {
        let cfg = NodeConfig::from_path(&root.join(cfg)).unwrap();
        let path = root.join(bag);
        assert!(
            std::fs::metadata(&path).unwrap().len() < 5 << 20,
            "{bag} < 5 MB"
        );
        replay(
            &path,
            &cfg,
            cfg.build_pipeline().unwrap(),
            &ReplayOptions::default(),
            &mut |_| {},
        )
        .unwrap()
    };
    let s = run(
        "paradigmatic_santello1_tripod.mcap",
        "paradigmatic_santello.yaml",
    );
    assert!(s.read.is_complete(), "{:?}", s.read);
    assert_eq!(s.inputs["/grasp/contacts"], 1);
    assert_eq!(s.inputs["/joint_states"], 300);
    // Start (no contacts), then every update of the tripod is OK with optimal forces.
    assert_eq!(s.stats.states_by_status.get(&1), Some(&1));
    assert_eq!(s.stats.states_by_status.get(&0), Some(&301));
    assert_eq!(s.stats.forces_infeasible + s.stats.forces_failed, 0);
    // Joint states at 100 Hz, forces at most 100 Hz: a solve at every update.
    assert_eq!(s.stats.force_solves, 301);

    let g = run("underactuated1_gz_contacts.mcap", "underactuated1_gz.yaml");
    assert!(g.read.is_complete(), "{:?}", g.read);
    assert_eq!(g.inputs["/joint_states"], 300);
    assert!(g.inputs["/grasp/gz_contacts"] > 10);
    // Open hand: no contacts; once the Gazebo contacts arrive, a 3-contact grasp.
    assert!(g.stats.states_by_status.get(&1).copied().unwrap_or(0) > 100);
    assert!(g.stats.states_by_status.get(&0).copied().unwrap_or(0) > 50);
    assert_eq!(
        g.stats.rejected_by_reason.len(),
        0,
        "{:?}",
        g.stats.rejected_by_reason
    );
}
