//! MCAP recording and replay without ROS: round trips, unfinished, truncated and
//! corrupted files (a seeded mutation test bounded in count), replay determinism and
//! rate limits on recorded time.

use crate::common;
use graspkit::record::{decode_cdr, read_messages, OfferedQos, Recorder, RecorderOptions};
use graspkit::replay::{replay, ReplayOptions};
use graspkit::ros::config::NodeConfig;
use graspkit::ros::msgs::*;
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

/// The tripod grasp posture (config/scenarios/tripod.json: the Santello mean).
fn tripod_q() -> Vec<f64> {
    graspkit::formats::builtin::synergies("santello")
        .unwrap()
        .q0
}

/// A recording: the tripod contacts, then `n` joint states at `hz`, closing onto the
/// tripod posture.
fn recording(n: usize, hz: f64, options: RecorderOptions) -> Vec<u8> {
    let mut r = Recorder::new(Cursor::new(Vec::new()), options).unwrap();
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
    let t0 = 1_000_000_000_000u64;
    r.write(ct, t0, t0, &common::tripod_contacts()).unwrap();
    let q = tripod_q();
    let names = joint_names();
    for k in 0..n {
        let t = t0 + ((k + 1) as f64 * 1e9 / hz) as u64;
        let s = 0.8 + 0.2 * (k as f64 / n.max(1) as f64);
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
            assert_eq!(
                graspkit::ros::msgs::time_ns(&msg.header.stamp),
                m.publish_time
            );
            js.push(msg);
        }
    })
    .unwrap();
    assert!(report.is_complete(), "{report:?}");
    assert_eq!(report.messages, 201);
    assert!(report.chunks > 5, "small chunks: {}", report.chunks);
    assert_eq!(report.lost_messages, 0);
    assert_eq!(js.len(), 200);
    assert_eq!(js[0].name, joint_names());
}

#[test]
fn unfinished_file_recovers_complete_chunks() {
    let buf = recording(500, 1000.0, small_chunks());
    let (_, all) = log_times(&buf);
    let full = all.len() as u64;
    // Cut in the middle of the data section: like a SIGKILL between two flushes.
    for cut in [buf.len() / 3, buf.len() / 2, buf.len() * 3 / 4] {
        let (report, times) = log_times(&buf[..cut]);
        let got = times.len() as u64;
        // What is recovered is the start of the recording, nothing is counted lost
        // before it, and the tail after it is reported as uncounted.
        assert_eq!(times, all[..times.len()]);
        assert_eq!(report.lost_messages, 0);
        assert!(report.lost_uncounted);
        assert_eq!(report.last_log_time, times.last().copied());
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
    assert!(report.lost_messages > 0 || report.truncated_bytes > 0);
    assert!(clean.is_complete());
}

/// Seeded mutations (byte flips, truncations, inserted and deleted runs, overwritten
/// length fields) of a small recording: reading and replaying never panics and
/// never delivers more messages than the file holds. Bounded in count for CI; the
/// open-ended version is `fuzz/` (cargo-fuzz).
#[test]
fn seeded_mutations_never_panic() {
    // Three kinds of file: zstd chunks, lz4 chunks, and a killed recorder's file
    // (complete chunks, then an open one with compressed blocks behind a placeholder
    // header).
    let zstd = recording(60, 1000.0, small_chunks());
    let bases = [zstd.clone(), as_lz4(&zstd, 4096), killed_file(400)];
    let totals: Vec<u64> = bases.iter().map(|b| log_times(b).1.len() as u64).collect();
    assert!(log_times(&bases[2]).0.partial_chunk_messages > 0);
    let mut rng = rand::rngs::StdRng::seed_from_u64(0x6d636170);
    let dir = common::temp_dir("mutations");
    let cfg = common::node_test_config();
    for case in 0..400 {
        let which = (case / 5) % bases.len();
        let mut m = bases[which].clone();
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
            assert!(
                got <= totals[which],
                "case {case}: {got} > {}",
                totals[which]
            );
            assert!(report.partial_chunk_messages <= got);
            let _ = report.damage_summary();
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
) -> (graspkit::replay::ReplaySummary, Vec<u8>) {
    replay_with(input, cfg, name, 0)
}

fn replay_with(
    input: &[u8],
    cfg: &NodeConfig,
    name: &str,
    prefetch: usize,
) -> (graspkit::replay::ReplaySummary, Vec<u8>) {
    let dir = common::temp_dir(&format!("replay-{name}"));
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
    let cfg = common::node_test_config();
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
    let t0 = 1_000_000_000_000u64;
    let mut t = t0;
    r.write(ct, t, t, &common::tripod_contacts()).unwrap();
    let q = tripod_q();
    let names = joint_names();
    let joint_state = |t: u64, names: Vec<String>, position: Vec<f64>| JointState {
        header: Header {
            stamp: graspkit::ros::msgs::ns_time(t),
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
    let mut four = common::tripod_contacts();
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
    r.write(ct, t, t, &common::tripod_contacts()).unwrap();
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
    let input = mixed_recording();
    // Without and with coalesced updates (max_rate_hz 100 against joint states every
    // 2 ms: most analyses done ahead are never asked for).
    for max_rate_hz in [0.0, 100.0] {
        let mut cfg = common::node_test_config();
        cfg.max_rate_hz = max_rate_hz;
        let (one, out_one) = replay_with(&input, &cfg, &format!("one-{max_rate_hz}"), 0);
        assert_eq!(one.prefetch.queued, 0);
        let states_one = states_of(&out_one);
        for depth in [1, 8, 64, 128] {
            let (two, out_two) =
                replay_with(&input, &cfg, &format!("two-{max_rate_hz}-{depth}"), depth);
            assert_eq!(two.stats.updates, one.stats.updates);
            assert_eq!(
                states_of(&out_two),
                states_one,
                "max_rate_hz {max_rate_hz}, depth {depth}: the same GraspStates"
            );
            let p = two.prefetch;
            assert!(p.used + p.discarded <= p.queued, "{p:?}");
            if max_rate_hz == 0.0 {
                // Every joint state but the first of each stretch is analysed ahead.
                assert!(p.used >= 100, "depth {depth}: {p:?}");
            } else {
                // The queue must not fill with analyses nobody asks for: the slot
                // updates keep finding theirs (27 of 28 measured). Depth 1 holds
                // one message, never the one a slot analyses next.
                let slots = one.stats.updates - 3;
                assert!(
                    depth == 1 || p.used + 3 >= slots,
                    "depth {depth}: {p:?} for {slots} updates"
                );
            }
        }
        assert!(one.stats.rejected_by_reason.values().sum::<u64>() >= 1);
    }
}

#[test]
fn rate_limits_use_recorded_time() {
    // 1 kHz joint states for 0.5 s of recorded time, forces at most 100 Hz, ε 10 Hz:
    // replayed in far less than 0.5 s, the solves follow the recorded clock.
    let mut cfg = common::node_test_config();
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
    let cfg = common::node_test_config();
    let dir = common::temp_dir("meta");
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
    // Markers at most 30 Hz (`markers_rate_hz`) over the 3 s of joint states, the
    // last state's included: 92 of 302 GraspStates (bags/README.md).
    assert_eq!(s.stats.markers_published, 92);

    let g = run("underactuated1_gz_contacts.mcap", "underactuated1_gz.yaml");
    assert!(g.read.is_complete(), "{:?}", g.read);
    assert_eq!(g.inputs["/joint_states"], 300);
    assert!(g.inputs["/grasp/gz_contacts"] > 10);
    // Open hand: no contacts; once the Gazebo contacts arrive, a 3-contact grasp.
    assert!(g.stats.states_by_status.get(&1).copied().unwrap_or(0) > 100);
    assert!(g.stats.states_by_status.get(&0).copied().unwrap_or(0) > 50);
    // From the /tf_static at the start (10 ms before the first joint state).
    assert_eq!(g.inputs["/tf_static"], 1);
    assert_eq!(g.stats.markers_published, 92);
    assert_eq!(
        g.stats.rejected_by_reason.len(),
        0,
        "{:?}",
        g.stats.rejected_by_reason
    );
}

// --- Recovery counts: killed recorders, cut files, corrupted chunks, lz4 -----------

/// A file shared with the test, like the file a recorder writes on disk: the test
/// reads its bytes while the recorder still writes (a SIGKILL's view of the file).
#[derive(Clone, Default)]
struct SharedFile(std::rc::Rc<std::cell::RefCell<Cursor<Vec<u8>>>>);

impl std::io::Write for SharedFile {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        self.0.borrow_mut().write(b)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl std::io::Seek for SharedFile {
    fn seek(&mut self, p: std::io::SeekFrom) -> std::io::Result<u64> {
        self.0.borrow_mut().seek(p)
    }
}

impl SharedFile {
    fn bytes(&self) -> Vec<u8> {
        self.0.borrow().get_ref().clone()
    }
}

/// Joint state `k` of a test stream: positions that do not repeat (realistic
/// compression), log time `t0 + k ms`.
fn joint_state(k: u64, rng: &mut rand::rngs::StdRng) -> (u64, JointState) {
    let t = 1_000_000_000_000 + k * 1_000_000;
    let msg = JointState {
        header: Header {
            stamp: graspkit::ros::msgs::ns_time(t),
            frame_id: String::new(),
        },
        name: joint_names(),
        position: (0..20).map(|_| rng.random_range(-1.0..1.0)).collect(),
        ..JointState::default()
    };
    (t, msg)
}

/// Log times of every message delivered.
fn log_times(buf: &[u8]) -> (graspkit::record::ReadReport, Vec<u64>) {
    let mut t = Vec::new();
    let r = read_messages(buf, |m| t.push(m.log_time)).unwrap();
    (r, t)
}

/// The bytes a recorder killed while writing leaves: a flushed chunk of 100 joint
/// states, then `n` more in an open chunk (chunk_size 1 MiB).
fn killed_file(n: u64) -> Vec<u8> {
    let file = SharedFile::default();
    let options = RecorderOptions {
        flush_interval: Some(std::time::Duration::from_secs(3600)),
        ..RecorderOptions::default()
    };
    let mut r = Recorder::new(file.clone(), options).unwrap();
    let js = r
        .channel(
            "/joint_states",
            JointState::TYPE,
            &[OfferedQos::reliable(10)],
        )
        .unwrap();
    let mut rng = rand::rngs::StdRng::seed_from_u64(3);
    for k in 0..100 + n {
        let (t, msg) = joint_state(k, &mut rng);
        r.write(js, t, t, &msg).unwrap();
        if k == 99 {
            r.flush().unwrap();
        }
    }
    file.bytes()
}

/// The recorder is killed (its file read as it is at that moment) while a chunk is
/// open: the complete chunk and every message of the open chunk's compressed blocks
/// already on disk are recovered, in order; the rest is reported as uncounted loss
/// after the last recovered message, with the recorder's flush interval.
#[test]
fn killed_recorder_recovers_the_open_chunks_blocks() {
    let file = SharedFile::default();
    let options = RecorderOptions {
        flush_interval: Some(std::time::Duration::from_secs(3600)),
        ..RecorderOptions::default()
    };
    let mut r = Recorder::new(std::io::BufWriter::new(file.clone()), options).unwrap();
    let js = r
        .channel(
            "/joint_states",
            JointState::TYPE,
            &[OfferedQos::reliable(10)],
        )
        .unwrap();
    let mut rng = rand::rngs::StdRng::seed_from_u64(7);
    let mut times = Vec::new();
    let mut sizes = Vec::new();
    let mut buf = Vec::new();
    for k in 0..4000u64 {
        let (t, msg) = joint_state(k, &mut rng);
        r.write(js, t, t, &msg).unwrap();
        graspkit::record::encode_cdr(&msg, &mut buf).unwrap();
        sizes.push(buf.len());
        times.push(t);
        if k == 999 {
            r.flush().unwrap();
        }
    }
    // SIGKILL: no finish, no flush; the file holds what reached it.
    let on_disk = file.bytes();
    let (report, got) = log_times(&on_disk);
    assert!(!report.finished);
    // The flushed chunk and the ones chunk_size (1 MiB) closed.
    assert!(report.chunks >= 2, "{report:?}");
    assert_eq!(report.partial_chunks, 1, "{report:?}");
    assert_eq!(report.damaged_chunks, 0);
    // The recovered messages are exactly the first ones written, in order.
    assert_eq!(got, times[..got.len()]);
    assert_eq!(report.messages, got.len() as u64);
    // The open chunk's compressed blocks already written decode.
    assert!(report.partial_chunk_messages > 0, "{report:?}");
    assert!(report.partial_chunk_messages < got.len() as u64 - 1000);
    // What is not recovered fits in what zstd and the BufWriter hold back: one block
    // of input (128 KiB) and 8 KiB, plus the record overhead.
    let unrecovered: usize = sizes[got.len()..].iter().map(|s| s + 31).sum();
    assert!(
        unrecovered <= (128 + 8) << 10,
        "{unrecovered} bytes not on disk"
    );
    // Nothing lost before the last recovered message; the tail cannot be counted.
    assert_eq!(report.lost_messages, 0);
    assert!(report.lost_uncounted);
    assert_eq!(report.last_log_time, got.last().copied());
    assert_eq!(report.flush_interval_s, Some(3600.0));
    let text = report.damage_summary().unwrap();
    assert!(text.contains("incomplete chunk"), "{text}");
    assert!(text.contains("cannot say how many"), "{text}");
    assert!(
        text.contains(&format!("{} recovered, 0 known lost", got.len())),
        "{text}"
    );
}

/// A finished recording of `n` joint states (after one contact message) in chunks of
/// `chunk_size` bytes, and the log times in write order.
fn chunked_recording(n: u64, chunk_size: u64) -> (Vec<u8>, Vec<u64>) {
    let options = RecorderOptions {
        flush_interval: None,
        chunk_size,
        ..RecorderOptions::default()
    };
    let mut r = Recorder::new(Cursor::new(Vec::new()), options).unwrap();
    let ct = r
        .channel(
            "/grasp/contacts",
            HandContactArray::TYPE,
            &[OfferedQos::reliable(10)],
        )
        .unwrap();
    let js = r
        .channel(
            "/joint_states",
            JointState::TYPE,
            &[OfferedQos::reliable(10)],
        )
        .unwrap();
    let t0 = 1_000_000_000_000u64 - 1;
    r.write(ct, t0, t0, &common::tripod_contacts()).unwrap();
    let mut times = vec![t0];
    let mut rng = rand::rngs::StdRng::seed_from_u64(11);
    for k in 0..n {
        let (t, msg) = joint_state(k, &mut rng);
        r.write(js, t, t, &msg).unwrap();
        times.push(t);
    }
    (r.finish().unwrap().into_inner(), times)
}

/// The chunk indexes of a finished file and the messages each chunk holds, by the
/// mcap crate's own reader (the ground truth of these tests).
fn chunks_of(buf: &[u8]) -> Vec<(mcap::records::ChunkIndex, usize)> {
    let summary = mcap::Summary::read(buf).unwrap().unwrap();
    summary
        .chunk_indexes
        .iter()
        .map(|c| (c.clone(), summary.stream_chunk(buf, c).unwrap().count()))
        .collect()
}

/// Flips a byte in the middle of the compressed data of a chunk.
fn corrupt_chunk(buf: &mut [u8], c: &mcap::records::ChunkIndex) {
    let i = (c.chunk_start_offset + c.chunk_length * 2 / 3) as usize;
    buf[i] ^= 0x5a;
}

#[test]
fn corrupted_middle_chunk_loses_exactly_its_messages() {
    let (buf, times) = chunked_recording(600, 16 << 10);
    let chunks = chunks_of(&buf);
    assert!(chunks.len() > 8, "{} chunks", chunks.len());
    let k = chunks.len() / 2;
    let (ck, held) = chunks[k].clone();
    assert!(held > 10);
    let end = |c: &mcap::records::ChunkIndex| (c.chunk_start_offset + c.chunk_length) as usize;
    let before = |j: usize| chunks[..j].iter().map(|c| c.1 as u64).sum::<u64>();

    // A finished file: the statistics count the chunk's messages.
    let mut bad = buf.clone();
    corrupt_chunk(&mut bad, &ck);
    let (r, got) = log_times(&bad);
    assert_eq!(r.damaged_chunks, 1, "{r:?}");
    assert_eq!(r.lost_messages, held as u64, "{r:?}");
    assert_eq!(r.lost_by_topic["/joint_states"], held as u64);
    assert!(!r.lost_uncounted);
    assert_eq!(got.len() + held, times.len());
    assert!(r
        .damage_summary()
        .unwrap()
        .contains(&format!("{} recovered, {held} lost", got.len())));

    // Unfinished (cut after chunk k+2): no statistics; the sequence gap counts it.
    let cut = chunks[k + 3].0.chunk_start_offset as usize;
    let (r, got) = log_times(&bad[..cut]);
    assert!(!r.finished && r.lost_uncounted);
    assert_eq!(r.lost_messages, held as u64, "{r:?}");
    assert_eq!(got.len() as u64 + r.lost_messages, before(k + 3));

    // Without its message indexes (cut out): the gap alone counts the same.
    let mut no_index = bad[..end(&ck)].to_vec();
    no_index.extend_from_slice(&bad[chunks[k + 1].0.chunk_start_offset as usize..cut]);
    let (r, got) = log_times(&no_index);
    assert_eq!(r.damaged_chunks, 1);
    assert_eq!(r.lost_messages, held as u64, "{r:?}");
    assert_eq!(got.len() as u64 + r.lost_messages, before(k + 3));

    // The last chunk before the cut: no later message, its message indexes count it.
    let cut = chunks[k + 1].0.chunk_start_offset as usize;
    let (r, got) = log_times(&bad[..cut]);
    assert_eq!(r.lost_messages, held as u64, "{r:?}");
    assert_eq!(got.len() as u64 + r.lost_messages, before(k + 1));
    // ... and without them nothing can count it: reported as uncounted, not guessed.
    let (r, _) = log_times(&bad[..end(&ck)]);
    assert_eq!(r.lost_messages, 0, "{r:?}");
    assert!(r.lost_uncounted);
}

/// A finished file cut inside a chunk (its real header, its data short), after a
/// corrupted chunk: every message up to the last recovered one is either recovered
/// or counted lost; the cut chunk's readable start is recovered.
#[test]
fn file_cut_inside_a_chunk_recovers_its_readable_start() {
    let (buf, times) = chunked_recording(3000, 400 << 10);
    let chunks = chunks_of(&buf);
    assert!(chunks.len() >= 3, "{} chunks", chunks.len());
    // A damaged first chunk in a finished file: its channels come from the summary.
    let mut bad = buf.clone();
    corrupt_chunk(&mut bad, &chunks[0].0);
    let (r, got) = log_times(&bad);
    assert_eq!(
        (r.orphan_messages, r.lost_messages),
        (0, chunks[0].1 as u64)
    );
    assert_eq!(got.len() + chunks[0].1, times.len());
    // Cut, it has no summary: the later messages of the channels defined in the
    // damaged chunk are skipped as orphans, so damage the second chunk instead.
    let mut bad = buf.clone();
    corrupt_chunk(&mut bad, &chunks[1].0);
    let c = &chunks[2].0;
    let cut = (c.chunk_start_offset + c.chunk_length * 3 / 4) as usize;
    let (r, got) = log_times(&bad[..cut]);
    assert!(!r.finished);
    assert_eq!(r.partial_chunks, 1, "{r:?}");
    assert!(r.partial_chunk_messages > 0, "{r:?}");
    assert!((r.partial_chunk_messages as usize) < chunks[2].1);
    assert_eq!(r.damaged_chunks, 1);
    assert_eq!(r.lost_messages, chunks[1].1 as u64, "{r:?}");
    assert!(r.lost_uncounted, "the cut chunk's rest cannot be counted");
    // Recovered: chunk 0, then the start of chunk 2, in order.
    let (first, second) = (chunks[0].1, chunks[0].1 + chunks[1].1);
    assert_eq!(got[..first], times[..first]);
    assert_eq!(got[first..], times[second..second + got.len() - first]);
    assert_eq!(
        got.len() as u64 + r.lost_messages,
        times
            .iter()
            .position(|t| Some(*t) == r.last_log_time)
            .unwrap() as u64
            + 1
    );
    // Cut inside the chunk header: nothing of it, the rest as before.
    let (r, got) = log_times(&bad[..c.chunk_start_offset as usize + 20]);
    assert_eq!(r.partial_chunks, 0);
    assert_eq!(got.len(), chunks[0].1);
    // Chunk 1 has no later message, but its message indexes count it.
    assert_eq!(r.lost_messages, chunks[1].1 as u64, "{r:?}");
}

/// The same messages re-written by the mcap crate's writer with lz4 chunks (C
/// liblz4's frame encoder, as rosbag2 and Foxglove write them), keeping sequence
/// numbers and the recorder metadata.
fn as_lz4(buf: &[u8], chunk_size: u64) -> Vec<u8> {
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .compression(Some(mcap::Compression::Lz4))
        .chunk_size(Some(chunk_size))
        .create(Cursor::new(Vec::new()))
        .unwrap();
    for (name, metadata) in read_messages(buf, |_| {}).unwrap().metadata {
        w.write_metadata(&mcap::records::Metadata { name, metadata })
            .unwrap();
    }
    for m in mcap::MessageStream::new(buf).unwrap() {
        w.write(&m.unwrap()).unwrap();
    }
    w.finish().unwrap();
    w.into_inner().into_inner()
}

#[test]
fn lz4_chunks_read_like_zstd_ones_whole_cut_and_corrupted() {
    let (zst, times) = chunked_recording(2000, 1 << 20);
    let lz4 = as_lz4(&zst, 256 << 10);
    let chunks = chunks_of(&lz4);
    assert!(chunks.iter().all(|c| c.0.compression == "lz4"));
    assert!(chunks.len() >= 3);
    let all = |buf: &[u8]| {
        let mut v = Vec::new();
        let r = read_messages(buf, |m| {
            v.push((m.topic.to_string(), m.log_time, m.data.to_vec()))
        })
        .unwrap();
        (r, v)
    };
    let (rz, mz) = all(&zst);
    let (rl, ml) = all(&lz4);
    assert!(rl.is_complete(), "{rl:?}");
    assert_eq!(rl.chunks, chunks.len() as u64);
    assert_eq!(ml, mz);
    assert_eq!(rl.messages, rz.messages);

    // Cut inside the second chunk: the first whole, the second's readable start.
    let c = &chunks[1].0;
    let cut = (c.chunk_start_offset + c.chunk_length / 2) as usize;
    let (r, got) = log_times(&lz4[..cut]);
    assert_eq!(r.chunks, 1);
    assert_eq!(r.partial_chunks, 1);
    assert!(r.partial_chunk_messages > 0, "{r:?}");
    assert!((r.partial_chunk_messages as usize) < chunks[1].1);
    assert_eq!(got, times[..got.len()]);
    assert!(r.lost_uncounted);

    // A corrupted chunk: skipped, its messages counted.
    let mut bad = lz4.clone();
    corrupt_chunk(&mut bad, &chunks[1].0);
    let (r, got) = log_times(&bad);
    assert_eq!(r.damaged_chunks, 1, "{r:?}");
    assert_eq!(r.lost_messages, chunks[1].1 as u64);
    assert_eq!(got.len() + chunks[1].1, times.len());
}
