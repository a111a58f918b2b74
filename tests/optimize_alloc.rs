//! Heap allocations of a force solve once the optimiser is built, counted with a
//! global allocator: none for a solve the dense interior-point method answers
//! (the default), and for clarabel's data-update path no more than a bare
//! clarabel re-solve.

mod common;

use graspkit::analysis::{update, GraspWorkspace};
use graspkit::forces::{ForceObjective, ForceOptimizer, ForceSettings, ForceSolver, SolverChoice};
use graspkit::formats::scenario::Scenario;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// Allocations of this thread (the test harness allocates on others).
    static MINE: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

fn mine() -> usize {
    MINE.with(|c| c.get())
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
        let _ = MINE.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
        let _ = MINE.try_with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// The counter is global: the tests take turns.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

#[test]
fn allocations_per_solve() {
    let _turn = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut v = common::tripod_json();
    v.as_object_mut().unwrap().remove("force");
    let s: Scenario = serde_json::from_value(v).unwrap();
    let (model, q) = s.build().unwrap();
    let mut ws = GraspWorkspace::new(&model);
    update(&model, &mut ws, q.as_slice()).unwrap();
    let w = [0.0, 0.0, -1.0, 0.0, 0.0, 0.0];
    let settings = ForceSettings {
        solver: SolverChoice::Clarabel,
        ..ForceSettings::default()
    };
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

/// The default solver on the tripod (3 hard contacts, margin and min_normal),
/// loads changing from solve to solve: no allocation, on the interior-point
/// method's first solve nor on the warm active-set method's later ones.
#[test]
fn a_dense_solve_allocates_nothing() {
    let _turn = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    // (The soft-finger tripod has no feasible force at the default settings.)
    for soft in [false] {
        let mut v = common::tripod_json();
        v.as_object_mut().unwrap().remove("force");
        if soft {
            for c in v["contacts"].as_array_mut().unwrap() {
                c["type"] = "soft_finger".into();
            }
        }
        let s: Scenario = serde_json::from_value(v).unwrap();
        let (model, q) = s.build().unwrap();
        let mut ws = GraspWorkspace::new(&model);
        update(&model, &mut ws, q.as_slice()).unwrap();
        // min_torque is clarabel's (`SolverChoice::Auto`).
        for objective in [ForceObjective::Margin, ForceObjective::MinNormal] {
            let settings = ForceSettings {
                objective,
                ..ForceSettings::default()
            };
            let mut opt = ForceOptimizer::new(&model, settings).unwrap();
            let w = |k: usize| [0.0, 0.01 * k as f64, -0.5 - 0.01 * k as f64, 0.0, 0.0, 0.0];
            let sol = opt.solve(&model, &ws, &w(0)).unwrap();
            assert_eq!(
                sol.solver,
                Some(ForceSolver::DenseIpm),
                "{objective:?} soft {soft}: {:?}",
                sol.status
            );
            let before = mine();
            let n = 50;
            let mut warm = 0;
            for k in 0..n {
                let sol = opt.solve(&model, &ws, &w(k)).unwrap();
                assert!(
                    matches!(
                        sol.solver,
                        Some(ForceSolver::ActiveSet | ForceSolver::DenseIpm)
                    ),
                    "{:?}",
                    sol.solver
                );
                warm += usize::from(sol.solver == Some(ForceSolver::ActiveSet));
            }
            let count = mine() - before;
            assert_eq!(
                count, 0,
                "{objective:?} soft {soft}: {count} allocations in {n} solves"
            );
            // The warm path answers the later solves (the loads change a little).
            assert!(warm * 10 >= n * 9, "{objective:?}: {warm} of {n} warm");
            assert_eq!(opt.fallbacks(), 0);
        }
    }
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
