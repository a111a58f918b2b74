//! Fixtures shared by the integration-test binaries (each declares `mod common;`):
//! the tripod grasp, the SynGrasp reference cases, temporary files, the `graspkit`
//! binary, the node's test configuration and polytopes with a closed-form inradius.
#![allow(dead_code)]

use graspkit::analysis::{update, GraspStatus, GraspWorkspace};
use graspkit::formats::scenario::Scenario;
use graspkit::model::grasp::GraspModel;
use graspkit::ros::config::NodeConfig;
use graspkit::ros::msgs::{HandContact, HandContactArray, Header, Point, Time};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::{AtomicUsize, Ordering};

/// The cross-polytope with semi-axes `axes` (inradius 1/√(Σ 1/aₖ²)), one point per
/// column: columns 2k and 2k + 1 are +aₖeₖ and −aₖeₖ.
pub fn cross_polytope(axes: &[f64; 6]) -> nalgebra::DMatrix<f64> {
    let mut w = nalgebra::DMatrix::zeros(6, 12);
    for (k, a) in axes.iter().enumerate() {
        w[(k, 2 * k)] = *a;
        w[(k, 2 * k + 1)] = -a;
    }
    w
}

/// The 64 vertices of the hypercube [−1, 1]⁶ (inradius 1): column c has +1 in the
/// rows r whose bit is set in c, −1 elsewhere.
pub fn hypercube() -> nalgebra::DMatrix<f64> {
    nalgebra::DMatrix::from_fn(6, 64, |r, c| if c >> r & 1 == 1 { 1.0 } else { -1.0 })
}

/// The repository root.
pub const ROOT: &str = env!("CARGO_MANIFEST_DIR");

// ------------------------------------------------------------------ the tripod

/// The default scenario: the paradigmatic hand's tripod grasp (thumb, index and
/// middle fingertips, hard contacts) at the Santello mean posture with four
/// synergies; the same file as the reference case `paradigmatic_tripod_santello4`.
pub const TRIPOD: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/config/scenarios/tripod.json");

/// The tripod scenario as JSON, to be edited into other scenarios.
pub fn tripod_json() -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(TRIPOD).unwrap()).unwrap()
}

/// The tripod scenario.
pub fn tripod() -> Scenario {
    Scenario::from_path(Path::new(TRIPOD)).unwrap()
}

/// The tripod's model and its analysed workspace (status `Ok`).
pub fn tripod_analysed() -> (GraspModel, GraspWorkspace) {
    let (model, q) = tripod().build().unwrap();
    let mut ws = GraspWorkspace::new(&model);
    assert_eq!(
        update(&model, &mut ws, q.as_slice()).unwrap(),
        GraspStatus::Ok
    );
    (model, ws)
}

/// The tripod's contacts as the node receives them on `/grasp/contacts`
/// (fingertips of thumb, index and middle, hard finger, stamped at 1000 s).
pub fn tripod_contacts() -> HandContactArray {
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

/// The node configuration of the ROS tests (tests/ros/node_test.yaml: the
/// paradigmatic hand in SI units).
pub fn node_test_config() -> NodeConfig {
    NodeConfig::from_path(&Path::new(ROOT).join("tests/ros/node_test.yaml")).unwrap()
}

// ------------------------------------------------------- the reference cases

/// The SynGrasp reference cases (format: README.md there): `$GRASPKIT_REFERENCE`
/// when set, else the copy in tests/data/syngrasp.
pub fn reference_dir() -> PathBuf {
    match std::env::var_os("GRASPKIT_REFERENCE") {
        Some(dir) => PathBuf::from(dir),
        None => Path::new(ROOT).join("tests/data/syngrasp"),
    }
}

/// Every reference case, sorted by name: the name and its `NAME.scenario.json`.
pub fn reference_cases() -> Vec<(String, PathBuf)> {
    let dir = reference_dir();
    let mut cases: Vec<(String, PathBuf)> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("reference folder {} not readable: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter_map(|p| {
            let name = p
                .file_name()?
                .to_str()?
                .strip_suffix(".scenario.json")?
                .to_string();
            Some((name, p))
        })
        .collect();
    cases.sort();
    cases
}

/// `NAME.expected.json` of a reference case: what SynGrasp computed.
pub fn reference_expected(name: &str) -> serde_json::Value {
    let path = reference_dir().join(format!("{name}.expected.json"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

// ------------------------------------------------------------ temporary files

/// A path of its own in the system temporary directory (not created):
/// `graspkit-PID-N-NAME`, unique per call, `NAME` keeping its extension.
pub fn temp_path(name: &str) -> PathBuf {
    static N: AtomicUsize = AtomicUsize::new(0);
    std::env::temp_dir().join(format!(
        "graspkit-{}-{}-{name}",
        std::process::id(),
        N.fetch_add(1, Ordering::SeqCst)
    ))
}

/// A new empty directory of its own in the system temporary directory.
pub fn temp_dir(name: &str) -> PathBuf {
    let dir = temp_path(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// `contents` written to a new [`temp_path`].
pub fn write_temp(name: &str, contents: impl AsRef<[u8]>) -> PathBuf {
    let path = temp_path(name);
    std::fs::write(&path, contents).unwrap();
    path
}

// -------------------------------------------------------- the graspkit binary

/// The `graspkit` binary of this build.
pub fn graspkit() -> Command {
    Command::new(env!("CARGO_BIN_EXE_graspkit"))
}

/// Runs `cmd` to completion: its exit status (-1 when a signal ended it), stdout
/// and stderr.
pub fn output(cmd: &mut Command) -> (i32, String, String) {
    let out = cmd.output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}
