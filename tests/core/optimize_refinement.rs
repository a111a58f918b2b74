//! Iterative refinement of clarabel's KKT solves ([`Refinement`]): the margin
//! objective solves without it by default ([`Refinement::Auto`], a third of the
//! solve's instructions). These tests pin that the forces stay where the refined
//! solve puts them, on the replay benchmark's grasp
//! (bags/bench_paradigmatic_5contacts.yaml: paradigmatic hand, full actuation, 5
//! fingertip hard contacts, μ 0.5, fmin 1 N, fmax 30 N) along the benchmark's
//! trajectory (Santello synergy 1, open to closed), and that solves clarabel
//! does not finish without refinement are repeated with it.

use graspkit::forces::{ForceObjective, ForceOptimizer, ForceSettings, Refinement};

/// Largest accepted |Δλ| between a solve without and with refinement, N.
/// Measured (examples/force_tuning.rs, 2000 solves along this trajectory):
/// 4.1e-6 N; the refined solve itself lies 5.5e-4 N from a solve at 1e-10
/// tolerances (the margin objective is flat in λ near its optimum, so
/// clarabel's 1e-8 tolerances fix λ only to about that).
const LAMBDA_TOL: f64 = 2e-5;
/// Largest accepted difference of the friction margin, N (measured 7.6e-9 N;
/// the refined solve is 7.6e-8 N from the 1e-10 solve's).
const MARGIN_TOL: f64 = 3e-8;

const W_ZERO: [f64; 6] = [0.0; 6];
/// A load on the object (N, N·m).
const W_LOAD: [f64; 6] = [0.5, -0.3, -2.0, 0.01, -0.005, 0.002];

use crate::bench_grasp::{self, equilibrium, violation, Trajectory};

/// The benchmark config's force settings with `objective` and `refinement`,
/// clarabel alone (refinement is clarabel's).
fn settings(objective: ForceObjective, refinement: Refinement) -> ForceSettings {
    ForceSettings {
        objective,
        iterative_refinement: refinement,
        solver: graspkit::forces::SolverChoice::Clarabel,
        ..bench_grasp::force_settings()
    }
}

#[test]
fn default_refinement_is_off_for_margin_only() {
    assert_eq!(
        ForceSettings::default().iterative_refinement,
        Refinement::Auto
    );
    assert!(!Refinement::Auto.enabled_for(ForceObjective::Margin));
    assert!(Refinement::Auto.enabled_for(ForceObjective::MinNormal));
    assert!(Refinement::Auto.enabled_for(ForceObjective::MinTorque));
    assert!(Refinement::On.enabled_for(ForceObjective::Margin));
    assert!(!Refinement::Off.enabled_for(ForceObjective::MinTorque));
}

#[test]
fn margin_without_refinement_matches_the_refined_solve_on_the_benchmark_grasp() {
    let n = 80;
    let mut traj = Trajectory::new();
    let auto_s = settings(ForceObjective::Margin, Refinement::Auto);
    let (m, _) = traj.set(0, n);
    let mut auto = [
        ForceOptimizer::new(m, auto_s.clone()).unwrap(),
        ForceOptimizer::new(m, auto_s.clone()).unwrap(),
    ];
    let on_s = settings(ForceObjective::Margin, Refinement::On);
    let mut on = [
        ForceOptimizer::new(m, on_s.clone()).unwrap(),
        ForceOptimizer::new(m, on_s).unwrap(),
    ];
    let (mut d_lambda, mut d_margin) = (0.0_f64, 0.0_f64);
    for i in 0..n {
        let (m, ws) = traj.set(i, n);
        for (k, w) in [W_ZERO, W_LOAD].iter().enumerate() {
            let a = auto[k].solve(m, ws, w).unwrap().clone();
            let b = on[k].solve(m, ws, w).unwrap().clone();
            let label = format!("config {i}, w {w:?}");
            assert!(
                a.is_optimal() && b.is_optimal(),
                "{label}: {:?} / {:?}",
                a.status,
                b.status
            );
            assert!(!a.reduced_accuracy, "{label}: reduced accuracy");
            let dl = (&a.lambda - &b.lambda).amax();
            let dm = (a.friction_margin - b.friction_margin).abs();
            assert!(dl <= LAMBDA_TOL, "{label}: |Δλ| = {dl:.3e} N");
            assert!(dm <= MARGIN_TOL, "{label}: |Δ margin| = {dm:.3e} N");
            assert!(
                (a.objective_value - b.objective_value).abs() <= MARGIN_TOL,
                "{label}: s {} vs {}",
                a.objective_value,
                b.objective_value
            );
            assert!(
                a.iterations.abs_diff(b.iterations) <= 1,
                "{label}: {} vs {} iterations",
                a.iterations,
                b.iterations
            );
            // As accurate as the refined solve: equilibrium (exact by construction)
            // and the cones and bounds at clarabel's feasibility tolerance.
            assert!(equilibrium(ws, &a, w) <= 1e-9, "{label}: equilibrium");
            assert!(violation(&a, &auto_s) <= 1e-8, "{label}: violation");
            d_lambda = d_lambda.max(dl);
            d_margin = d_margin.max(dm);
        }
    }
    assert!(auto.iter().all(|o| o.refinement_retries() == 0));
    // Refinement really is off: the solves differ in the last digits.
    assert!(d_lambda > 0.0, "no difference: refinement still on?");
    eprintln!("max |Δλ| = {d_lambda:.3e} N, max |Δ margin| = {d_margin:.3e} N");
}

#[test]
fn other_objectives_keep_refinement() {
    let n = 12;
    let mut traj = Trajectory::new();
    for objective in [ForceObjective::MinNormal, ForceObjective::MinTorque] {
        let (m, _) = traj.set(0, n);
        let mut auto = ForceOptimizer::new(m, settings(objective, Refinement::Auto)).unwrap();
        let mut on = ForceOptimizer::new(m, settings(objective, Refinement::On)).unwrap();
        for i in 0..n {
            let (m, ws) = traj.set(i, n);
            let a = auto.solve(m, ws, &W_LOAD).unwrap().clone();
            let b = on.solve(m, ws, &W_LOAD).unwrap();
            assert_eq!(a.status, b.status, "{objective:?} config {i}");
            // The same computation, bit for bit.
            assert_eq!(a.lambda, b.lambda, "{objective:?} config {i}");
            assert_eq!(a.iterations, b.iterations);
        }
        assert_eq!(auto.refinement_retries(), 0);
    }
}

#[test]
fn solves_clarabel_does_not_finish_without_refinement_are_repeated_with_it() {
    // At 1e-10 tolerances a few margin solves without refinement stall
    // (InsufficientProgress / AlmostSolved): Auto repeats them with refinement,
    // which gives exactly the refined solve (clarabel starts each solve afresh).
    let n = 150;
    let tight = |r| ForceSettings {
        tol_gap_abs: 1e-10,
        tol_gap_rel: 1e-10,
        tol_feas: 1e-10,
        ..settings(ForceObjective::Margin, r)
    };
    let mut traj = Trajectory::new();
    let (m, _) = traj.set(0, n);
    let mut auto = ForceOptimizer::new(m, tight(Refinement::Auto)).unwrap();
    let mut on = ForceOptimizer::new(m, tight(Refinement::On)).unwrap();
    let mut off = ForceOptimizer::new(m, tight(Refinement::Off)).unwrap();
    let mut repeated = 0;
    let mut off_unfinished = 0;
    for i in 0..n {
        let (m, ws) = traj.set(i, n);
        for w in [W_ZERO, W_LOAD] {
            let before = auto.refinement_retries();
            let a = auto.solve(m, ws, &w).unwrap().clone();
            let b = on.solve(m, ws, &w).unwrap().clone();
            let c = off.solve(m, ws, &w).unwrap();
            if !c.is_optimal() || c.reduced_accuracy {
                off_unfinished += 1;
            }
            if auto.refinement_retries() > before {
                repeated += 1;
                assert_eq!(a.status, b.status, "config {i}");
                assert_eq!(a.lambda, b.lambda, "config {i}");
                assert_eq!(a.reduced_accuracy, b.reduced_accuracy);
                assert!(a.iterations > b.iterations, "both solves' iterations");
            } else {
                assert!(a.is_optimal(), "config {i}: {:?}", a.status);
                assert!((&a.lambda - &b.lambda).amax() <= 1e-3);
            }
        }
    }
    assert!(repeated > 0, "no solve was repeated");
    assert_eq!(off.refinement_retries(), 0, "Off never repeats");
    assert!(
        repeated <= off_unfinished,
        "{repeated} repeated, {off_unfinished} unfinished"
    );
}
