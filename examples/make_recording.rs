//! Writes scripted input recordings (MCAP, ros2 profile) for `graspkit replay`: the
//! sample bags of `bags/` and the replay benchmark's input.
//!
//! ```sh
//! # paradigmatic hand closing along Santello synergy 1 onto the tripod grasp
//! cargo run --release --example make_recording -- santello --out bags/paradigmatic_santello1_tripod.mcap
//! # the same motion back and forth, 5 fingertip contacts, 100 000 joint states at 1 kHz
//! cargo run --release --example make_recording -- santello --contacts 5 --messages 100000 --cycle 2.0 --out /tmp/bench.mcap
//! # underactuated1 closing, contacts from a ros_gz_interfaces/Contacts stream
//! cargo run --release --example make_recording -- gazebo --out bags/underactuated1_gz_contacts.mcap
//! ```
//!
//! Joint states are stamped and logged on one recorded clock starting at
//! 2026-01-01T00:00:00Z; the header stamp is the publish time.

use graspkit::formats::builtin;
use graspkit::model::kinematics::{forward_kinematics, HandData};
use graspkit::record::{OfferedQos, Recorder, RecorderOptions};
use graspkit::ros::config::NodeConfig;
use graspkit::ros::msgs::ns_time;
use graspkit::ros::msgs::*;
use graspkit::ros::offered_qos;
use std::collections::BTreeMap;
use std::path::PathBuf;

const T0: u64 = 1_767_225_600_000_000_000;

struct Args {
    mode: String,
    out: PathBuf,
    messages: usize,
    hz: f64,
    contacts: usize,
    /// Period of the back-and-forth motion, s (0: one closing).
    cycle: f64,
}

fn args() -> Args {
    let mut a = Args {
        mode: String::new(),
        out: PathBuf::from("recording.mcap"),
        messages: 200,
        hz: 100.0,
        contacts: 3,
        cycle: 0.0,
    };
    let mut it = std::env::args().skip(1);
    while let Some(s) = it.next() {
        let mut v = || it.next().expect("a value after the option");
        match s.as_str() {
            "--out" => a.out = v().into(),
            "--messages" => a.messages = v().parse().expect("--messages N"),
            "--hz" => a.hz = v().parse().expect("--hz F"),
            "--contacts" => a.contacts = v().parse().expect("--contacts 3|5"),
            "--cycle" => a.cycle = v().parse().expect("--cycle S"),
            m if !m.starts_with('-') => a.mode = m.into(),
            o => panic!("unknown option {o}"),
        }
    }
    assert!(
        a.mode == "santello" || a.mode == "gazebo",
        "mode: santello | gazebo"
    );
    a
}

fn header(t: u64, frame: &str) -> Header {
    Header {
        stamp: ns_time(t),
        frame_id: frame.into(),
    }
}

/// Closing fraction in [0, 1] of message k: a single closing, or back and forth.
fn closure(a: &Args, k: usize) -> f64 {
    if a.cycle > 0.0 {
        let t = k as f64 / a.hz;
        0.5 - 0.5 * (std::f64::consts::TAU * t / a.cycle).cos()
    } else {
        // Close over the first 80 %, then hold.
        (k as f64 / (0.8 * a.messages as f64)).min(1.0)
    }
}

fn santello(a: &Args, r: &mut Recorder) {
    let hand = builtin::hand("paradigmatic").unwrap();
    let syn = builtin::synergies("santello").unwrap();
    let names: Vec<String> = hand.joint_names().map(str::to_string).collect();
    // The tripod posture of config/scenarios/tripod.json (= shared/reference): the
    // Santello mean posture.
    let q_grasp = syn.q0.clone();
    // Open by 1.5 (synergy units) along synergy 1, close onto the tripod posture.
    let s1: Vec<f64> = syn.s.iter().map(|row| row[0]).collect();
    let fingers = ["thumb", "index", "middle", "ring", "little"];
    let contacts = HandContactArray {
        header: header(T0, "hand"),
        contacts: fingers[..a.contacts]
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
    };
    let ct = r
        .channel(
            "/grasp/contacts",
            HandContactArray::TYPE,
            &[inputs_qos(false)],
        )
        .unwrap();
    let js = r
        .channel("/joint_states", JointState::TYPE, &[inputs_qos(true)])
        .unwrap();
    r.write(ct, T0, T0, &contacts).unwrap();
    let mut msg = JointState {
        name: names,
        ..JointState::default()
    };
    for k in 0..a.messages {
        let t = T0 + ((k + 1) as f64 * 1e9 / a.hz) as u64;
        let open = 1.5 * (1.0 - closure(a, k));
        msg.header = header(t, "");
        msg.position.clear();
        msg.position
            .extend(q_grasp.iter().zip(&s1).map(|(q, s)| q - open * s));
        r.write(js, t, t, &msg).unwrap();
    }
}

/// The QoS the default node config subscribes with: joint states (and Gazebo
/// contacts), or contacts.
fn inputs_qos(joint_states: bool) -> OfferedQos {
    let q = NodeConfig::builtin().qos;
    offered_qos::of(if joint_states {
        q.joint_states
    } else {
        q.contacts
    })
}

fn gazebo(a: &Args, r: &mut Recorder) {
    // underactuated1 in SI, as the node loads it.
    let hand = builtin::hand("underactuated1").unwrap().scaled(1e-3, "m");
    let names: Vec<String> = hand.joint_names().map(str::to_string).collect();
    let mut data = HandData::new(&hand);
    let js = r
        .channel("/joint_states", JointState::TYPE, &[inputs_qos(true)])
        .unwrap();
    let gz = r
        .channel("/grasp/gz_contacts", GzContacts::TYPE, &[inputs_qos(true)])
        .unwrap();
    // Gazebo reports contact positions in the world frame; the hand sits at the
    // world origin (a static transform world → hand, as robot_state_publisher or a
    // static_transform_publisher would give).
    let tf_static = r
        .channel("/tf_static", TfMessage::TYPE, &[offered_qos::tf(true)])
        .unwrap();
    let identity = TfMessage {
        transforms: vec![TransformStamped {
            header: header(T0, "world"),
            child_frame_id: "hand".into(),
            transform: Transform::default(),
        }],
    };
    r.write(tf_static, T0, T0, &identity).unwrap();
    let mut msg = JointState {
        name: names,
        ..JointState::default()
    };
    let nq = hand.nq;
    for k in 0..a.messages {
        let t = T0 + ((k + 1) as f64 * 1e9 / a.hz) as u64;
        let c = closure(a, k);
        // Proximal joints close to 0.5 rad, distal to 0.9 rad.
        let q: Vec<f64> = (0..nq)
            .map(|j| if j % 2 == 0 { 0.5 * c } else { 0.9 * c })
            .collect();
        msg.header = header(t, "");
        msg.position.clone_from(&q);
        r.write(js, t, t, &msg).unwrap();
        // Once 60 % closed, the distal links touch the object: one Gazebo contact per
        // finger at 80 % of the distal link, normal towards the fingertips' centroid,
        // reported every 5th step (a contact sensor's own rate).
        if c >= 0.6 && k % 5 == 0 {
            forward_kinematics(&hand, &mut data, &q).unwrap();
            let n = hand.fingers.len();
            let centroid = data
                .fingertips
                .iter()
                .fold(nalgebra::Vector3::zeros(), |s, p| s + p.coords)
                / n as f64;
            let contacts = (0..n)
                .map(|f| {
                    let p = data.link_point(&hand, f, 1, 0.8);
                    let normal = (centroid - p.coords).normalize();
                    GzContact {
                        collision1: GzEntity {
                            id: f as u64 + 1,
                            name: format!("hand::{}_distal::collision", hand.fingers[f].name),
                            kind: 0,
                        },
                        collision2: GzEntity {
                            id: 100,
                            name: "object::link::collision".into(),
                            kind: 0,
                        },
                        positions: vec![Vector3::from([p.x, p.y, p.z])],
                        normals: vec![Vector3::from([normal.x, normal.y, normal.z])],
                        depths: vec![0.0005],
                        wrenches: vec![],
                    }
                })
                .collect();
            let m = GzContacts {
                header: header(t, "world"),
                contacts,
            };
            r.write(gz, t, t, &m).unwrap();
        }
    }
}

fn main() {
    let a = args();
    let mut r = Recorder::create(
        &a.out,
        RecorderOptions {
            flush_interval: None,
            ..RecorderOptions::default()
        },
    )
    .unwrap();
    let mut meta = BTreeMap::new();
    meta.insert("graspkit_version".into(), env!("CARGO_PKG_VERSION").into());
    meta.insert(
        "kind".into(),
        "scripted input (examples/make_recording.rs)".into(),
    );
    meta.insert(
        "command".into(),
        std::env::args().skip(1).collect::<Vec<_>>().join(" "),
    );
    r.metadata("graspkit_input", meta).unwrap();
    match a.mode.as_str() {
        "santello" => santello(&a, &mut r),
        _ => gazebo(&a, &mut r),
    }
    let n = r.messages();
    r.finish().unwrap();
    eprintln!("{}: {n} messages", a.out.display());
}
