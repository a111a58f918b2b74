//! Heap allocations of a force solve once the optimiser is built, counted with a
//! global allocator (a measurement the report quotes; the assertion is only
//! that the data-update path allocates no more than a fresh set-up).

mod common;

use graspkit::analysis::{update, GraspWorkspace};
use graspkit::forces::{ForceOptimizer, ForceSettings};
use graspkit::formats::scenario::Scenario;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn allocations_per_solve() {
    let mut v = common::tripod_json();
    v.as_object_mut().unwrap().remove("force");
    let s: Scenario = serde_json::from_value(v).unwrap();
    let (model, q) = s.build().unwrap();
    let mut ws = GraspWorkspace::new(&model);
    update(&model, &mut ws, q.as_slice()).unwrap();
    let w = [0.0, 0.0, -1.0, 0.0, 0.0, 0.0];
    let settings = ForceSettings::default();
    let before = ALLOCS.load(Ordering::SeqCst);
    let mut opt = ForceOptimizer::new(&model, settings).unwrap();
    assert!(opt.solve(&model, &ws, &w).unwrap().is_optimal());
    let setup = ALLOCS.load(Ordering::SeqCst) - before;
    let before = ALLOCS.load(Ordering::SeqCst);
    let n = 50;
    for _ in 0..n {
        assert!(opt.solve(&model, &ws, &w).unwrap().is_optimal());
    }
    let per_solve = (ALLOCS.load(Ordering::SeqCst) - before) as f64 / n as f64;
    // The same count for a bare clarabel re-solve of a problem of the same shape:
    // clarabel resets its timers (a HashMap) on every solve.
    let bare = bare_clarabel_allocations_per_solve();
    eprintln!("force solve allocations: set-up + first solve {setup}, each later solve {per_solve}, bare clarabel re-solve {bare}");
    assert!(per_solve < setup as f64);
    assert!(
        per_solve <= bare + 0.5,
        "graspkit's own code allocates per solve: {per_solve} vs clarabel's {bare}"
    );
}

fn bare_clarabel_allocations_per_solve() -> f64 {
    use clarabel::algebra::CscMatrix;
    use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SupportedConeT};
    // max t s.t. ‖x‖ ≤ 1 − t, t ≥ 0 (x ∈ R²)
    let p = CscMatrix::zeros((3, 3));
    let q = vec![0.0, 0.0, -1.0];
    let a = CscMatrix::new(
        4,
        3,
        vec![0, 1, 2, 4],
        vec![2, 3, 0, 1],
        vec![-1.0, -1.0, -1.0, 1.0],
    );
    let b = vec![0.0, 1.0, 0.0, 0.0];
    let cones = [
        SupportedConeT::NonnegativeConeT(1),
        SupportedConeT::SecondOrderConeT(3),
    ];
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .presolve_enable(false)
        .build()
        .unwrap();
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings).unwrap();
    solver.solve();
    let before = ALLOCS.load(Ordering::SeqCst);
    let n = 50;
    for _ in 0..n {
        solver.solve();
    }
    (ALLOCS.load(Ordering::SeqCst) - before) as f64 / n as f64
}
