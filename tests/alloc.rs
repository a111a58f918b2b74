//! A full update allocates nothing after the workspace is built: a counting
//! global allocator checks it for 3- and 5-contact grasps, hard and soft, and for
//! the node's per-joint-state path through the pipeline. `ALLOC_TRACE=1 cargo test
//! --test alloc pipeline` prints the backtraces of the first allocations counted.

mod common;

use graspkit::analysis::{update, GraspStatus, GraspWorkspace};
use graspkit::formats::scenario::Scenario;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;
static TRACE: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

thread_local! {
    // Only the test's own thread counts, into its own counter: the harness's main
    // thread and the other tests allocate concurrently, which is not this update's
    // doing.
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

fn count() {
    if COUNTING.try_with(Cell::get).unwrap_or(false) {
        let _ = ALLOCS.try_with(|a| a.set(a.get() + 1));
        if TRACE.load(std::sync::atomic::Ordering::Relaxed) && ALLOCS.with(Cell::get) <= 3 {
            COUNTING.with(|c| c.set(false));
            eprintln!("{}", std::backtrace::Backtrace::force_capture());
            COUNTING.with(|c| c.set(true));
        }
    }
}

/// Allocations counted on this thread so far.
fn allocs() -> usize {
    ALLOCS.with(Cell::get)
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// The tripod's hand and posture with `contacts` fingertip contacts of `kind`, on
/// the 4 Santello synergies or, `full`, fully actuated (S = I).
fn scenario(contacts: usize, kind: &str, full: bool) -> Scenario {
    let mut v = common::tripod_json();
    v["contacts"] = (0..contacts)
        .map(|f| serde_json::json!({"finger": f, "link": 3, "alpha": 1.0, "type": kind}))
        .collect();
    let o = v.as_object_mut().unwrap();
    o.remove("force");
    if full {
        o.remove("synergies");
        o.remove("delta_zr");
    }
    serde_json::from_value(v).unwrap()
}

#[test]
fn update_does_not_allocate() {
    for (nc, kind, full) in [
        (3, "hard_finger", false),
        (5, "hard_finger", false),
        (3, "soft_finger", false),
        (5, "complete", false),
        (5, "hard_finger", true),
        (3, "soft_finger", true),
    ] {
        let (model, q) = scenario(nc, kind, full).build().unwrap();
        assert_eq!(model.synergies.is_identity(), full);
        let mut ws = GraspWorkspace::new(&model);
        let mut qv: Vec<f64> = q.iter().copied().collect();
        assert_eq!(update(&model, &mut ws, &qv).unwrap(), GraspStatus::Ok);
        let before = allocs();
        COUNTING.with(|c| c.set(true));
        for i in 0..200 {
            let n = qv.len();
            qv[i % n] += 1e-3;
            update(&model, &mut ws, &qv).unwrap();
        }
        COUNTING.with(|c| c.set(false));
        let n = allocs() - before;
        assert_eq!(
            n, 0,
            "{nc} {kind} contacts (S = I: {full}): {n} allocations in 200 updates"
        );
        assert!(ws.subspaces.bases_from_decomposition());
    }
}

#[test]
fn the_counter_sees_allocations_on_this_thread() {
    // Guards the guard: an allocation between the flags is counted.
    let before = allocs();
    COUNTING.with(|c| c.set(true));
    let v: Vec<u64> = std::hint::black_box(Vec::with_capacity(16));
    COUNTING.with(|c| c.set(false));
    drop(v);
    assert_eq!(allocs() - before, 1);
}

/// The node's per-message path: a joint state into the pipeline and an update,
/// with the force stage off (with it on, the rate-limited solves allocate inside
/// clarabel; between solves nothing does).
#[test]
fn pipeline_joint_state_update_does_not_allocate() {
    use graspkit::model::grasp::{Stiffness, StiffnessSpec};
    use graspkit::stream::{
        ContactInput, ContactSetInput, OptimizerStage, OutputStatus, Pipeline, PipelineSettings,
    };
    use std::collections::HashMap;
    use std::time::{Duration, Instant};

    let hand = graspkit::formats::builtin::hand("paradigmatic")
        .unwrap()
        .scaled(0.001, "m");
    let syn = graspkit::formats::builtin::synergies("santello")
        .unwrap()
        .synergies(Some(4))
        .unwrap();
    let settings = PipelineSettings {
        stiffness: StiffnessSpec {
            contact: Stiffness::Scalar(1000.0),
            joint: Stiffness::Scalar(0.001),
            synergy: Stiffness::Scalar(0.001),
            wrist: Stiffness::Scalar(1.0),
        },
        force_period: Some(Duration::from_millis(10)),
        ..PipelineSettings::default()
    };
    let contacts = ContactSetInput {
        contacts: ["thumb", "index", "middle"]
            .iter()
            .map(|f| ContactInput {
                finger: f.to_string(),
                link: 3,
                alpha: 1.0,
                kind: graspkit::model::contact::ContactType::HardFinger,
                mu: 0.0,
                offset: [0.0; 3],
            })
            .collect(),
        object_center: None,
        normals: None,
    };
    let names: Vec<String> = {
        let p =
            Pipeline::new(hand.clone(), syn.clone(), settings.clone(), &HashMap::new()).unwrap();
        p.joint_names().to_vec()
    };
    let q0: Vec<f64> = (0..names.len()).map(|i| 0.1 + 0.01 * i as f64).collect();
    for with_forces in [false, true] {
        let mut p =
            Pipeline::new(hand.clone(), syn.clone(), settings.clone(), &HashMap::new()).unwrap();
        if with_forces {
            p.set_force_stage(Box::new(OptimizerStage::new()));
        }
        p.set_joint_positions(&names, &q0).unwrap();
        p.set_contacts(&contacts).unwrap();
        let t0 = Instant::now();
        // The first update of a contact set solves (and builds the solver).
        assert_eq!(p.update_at(t0).status, OutputStatus::Ok);
        let mut q = q0.clone();
        // Warm-up: the first reuse of the forces grows the status message once.
        for i in 0..5 {
            q[i] += 1e-4;
            p.set_joint_positions(&names, &q).unwrap();
            p.update_at(t0 + Duration::from_nanos(i as u64 + 1));
        }
        TRACE.store(
            std::env::var_os("ALLOC_TRACE").is_some(),
            std::sync::atomic::Ordering::Relaxed,
        );
        let before = allocs();
        COUNTING.with(|c| c.set(true));
        for i in 0..200 {
            let n = q.len();
            q[i % n] += 1e-4;
            p.set_joint_positions(&names, &q).unwrap();
            // Within the 10 ms force period: no solve, the last forces are reused.
            p.update_at(t0 + Duration::from_micros(i as u64 + 1));
        }
        COUNTING.with(|c| c.set(false));
        let n = allocs() - before;
        assert_eq!(
            n, 0,
            "forces {with_forces}: {n} allocations in 200 joint-state updates"
        );
        assert_eq!(
            p.output().status,
            OutputStatus::Ok,
            "{}",
            p.output().message
        );
    }
}
