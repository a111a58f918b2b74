//! A full update allocates nothing after the workspace is built: a counting
//! global allocator checks it for 3- and 5-contact grasps, hard and soft.

use graspkit::analysis::{update, GraspStatus, GraspWorkspace};
use graspkit::io::scenario::Scenario;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    // Only the test's own thread counts: the test harness's main thread allocates
    // its bookkeeping concurrently, which is not the update's doing.
    static COUNTING: Cell<bool> = const { Cell::new(false) };
}

fn count() {
    if COUNTING.try_with(Cell::get).unwrap_or(false) {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
    }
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

fn scenario(contacts: usize, kind: &str) -> Scenario {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/config/scenarios/tripod.json"
    ))
    .unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["contacts"] = (0..contacts)
        .map(|f| serde_json::json!({"finger": f, "link": 3, "alpha": 1.0, "type": kind}))
        .collect();
    v.as_object_mut().unwrap().remove("force");
    serde_json::from_value(v).unwrap()
}

#[test]
fn update_does_not_allocate() {
    for (nc, kind) in [
        (3, "hard_finger"),
        (5, "hard_finger"),
        (3, "soft_finger"),
        (5, "complete"),
    ] {
        let (model, q) = scenario(nc, kind).build().unwrap();
        let mut ws = GraspWorkspace::new(&model);
        let mut qv: Vec<f64> = q.iter().copied().collect();
        assert_eq!(update(&model, &mut ws, &qv).unwrap(), GraspStatus::Ok);
        let before = ALLOCS.load(Ordering::SeqCst);
        COUNTING.with(|c| c.set(true));
        for i in 0..200 {
            let n = qv.len();
            qv[i % n] += 1e-3;
            update(&model, &mut ws, &qv).unwrap();
        }
        COUNTING.with(|c| c.set(false));
        let n = ALLOCS.load(Ordering::SeqCst) - before;
        assert_eq!(n, 0, "{nc} {kind} contacts: {n} allocations in 200 updates");
    }
}

#[test]
fn the_counter_sees_allocations_on_this_thread() {
    // Guards the guard: an allocation between the flags is counted.
    let before = ALLOCS.load(Ordering::SeqCst);
    COUNTING.with(|c| c.set(true));
    let v: Vec<u64> = std::hint::black_box(Vec::with_capacity(16));
    COUNTING.with(|c| c.set(false));
    drop(v);
    assert_eq!(ALLOCS.load(Ordering::SeqCst) - before, 1);
}
