//! The dense interior-point method in front of clarabel ([`SolverChoice::Auto`])
//! gives clarabel's answers: on every reference case, the margin and min_normal
//! objectives and every particular solution, with and without a load, and along
//! 10 000 steps of the replay benchmark's trajectory, the same feasibility
//! decision, and the same optimum (objective value and λ) to 1e-6 (relative to
//! 1 + the value's size). min_torque problems are clarabel's under `Auto`.
//!
//! clarabel is run here at tolerances of 1e-12 with refinement on: at its
//! production tolerances (1e-8) it fixes λ of the margin objective only to
//! about 5e-4 N, the objective being flat in λ near its optimum
//! (tests/core/optimize_refinement.rs), so the comparison would measure
//! clarabel's stopping point rather than the optimum.

use crate::bench_grasp::{self, Trajectory};
use crate::common;
use graspkit::analysis::{update, GraspStatus, GraspWorkspace};
use graspkit::forces::{
    ForceObjective, ForceOptimizer, ForceSettings, ForceSolution, ForceSolver, ForceStatus,
    ParticularSolution, Refinement, SolverChoice,
};
use graspkit::formats::scenario::Scenario;
use graspkit::model::contact::ContactType;
use graspkit::model::grasp::GraspModel;

/// Largest accepted difference of the objective value and of any λ component,
/// relative to 1 + the larger magnitude.
const TOL: f64 = 1e-6;

/// The objectives the dense method answers ([`SolverChoice::Auto`]); min_torque
/// is clarabel's (checked below).
const OBJECTIVES: [ForceObjective; 2] = [ForceObjective::Margin, ForceObjective::MinNormal];

/// clarabel alone, at tight tolerances (on the benchmark grasp's margin problem
/// its λ at 1e-12 is within 3e-7 N of its λ at 1e-14; at 1e-10, 3e-5 N away).
fn clarabel(s: &ForceSettings) -> ForceSettings {
    ForceSettings {
        solver: SolverChoice::Clarabel,
        tol_gap_abs: 1e-12,
        tol_gap_rel: 1e-12,
        tol_feas: 1e-12,
        max_iter: 200,
        iterative_refinement: Refinement::On,
        ..s.clone()
    }
}

/// Tallies of a comparison.
#[derive(Debug, Default)]
struct Tally {
    optimal: usize,
    infeasible: usize,
    /// Optima the dense method certified (the rest clarabel answered).
    dense: usize,
    /// Iterations of the dense method's optima, in all.
    dense_iterations: u64,
    /// Optima the warm active-set method certified, and its Newton steps.
    active: usize,
    active_iterations: u64,
    max_d_objective: f64,
    max_d_lambda: f64,
    /// min_normal optima on the face where every normal force is fmin (Σλₙ =
    /// Σ fmin): the tangential forces are free there, λ is not unique, and only
    /// the objective is compared.
    face: usize,
    /// Optima clarabel answered (the dense method did not certify them).
    fallbacks: usize,
    /// Optima where the fast path's objective is better than clarabel's (clarabel
    /// stopped short of the optimum) and λ differs by more than [`TOL`]; λ is
    /// then held to [`TOL_BETTER`].
    better: usize,
    max_d_lambda_better: f64,
}

/// The λ difference accepted where the fast path's certified objective beats
/// clarabel's: the objectives are flat in λ near the optimum (a difference Δf of
/// the value moves λ by about sqrt(Δf)), so clarabel stopping 1e-10 short of the
/// optimum leaves λ a few 1e-6 away.
const TOL_BETTER: f64 = 1e-5;

impl Tally {
    /// Compares the fast path's answer with clarabel's.
    fn compare(&mut self, label: &str, fast: &ForceSolution, slow: &ForceSolution, fmin_sum: f64) {
        match (&fast.status, &slow.status) {
            (ForceStatus::Optimal, ForceStatus::Optimal)
                if fast.solver == Some(ForceSolver::Clarabel) =>
            {
                // The dense method did not certify: clarabel's answer at its own
                // tolerances.
                self.optimal += 1;
                self.fallbacks += 1;
            }
            (ForceStatus::Optimal, ForceStatus::Optimal) => {
                self.optimal += 1;
                match fast.solver {
                    Some(ForceSolver::DenseIpm) => {
                        self.dense += 1;
                        self.dense_iterations += u64::from(fast.iterations);
                    }
                    Some(ForceSolver::ActiveSet) => {
                        self.active += 1;
                        self.active_iterations += u64::from(fast.iterations);
                    }
                    _ => {}
                }
                let scale = 1.0 + fast.objective_value.abs().max(slow.objective_value.abs());
                let d_obj = (fast.objective_value - slow.objective_value).abs() / scale;
                let lscale = 1.0 + fast.lambda.amax().max(slow.lambda.amax());
                let mut d_lambda = (&fast.lambda - &slow.lambda).amax() / lscale;
                if fast.objective == ForceObjective::MinNormal
                    && (slow.objective_value - fmin_sum).abs() <= 1e-9 * (1.0 + fmin_sum)
                {
                    self.face += 1;
                    d_lambda = 0.0;
                }
                let fast_better = if fast.objective == ForceObjective::Margin {
                    fast.objective_value > slow.objective_value
                } else {
                    fast.objective_value < slow.objective_value
                };
                if d_lambda > TOL && fast_better && d_lambda <= TOL_BETTER {
                    self.better += 1;
                    self.max_d_lambda_better = self.max_d_lambda_better.max(d_lambda);
                    d_lambda = 0.0;
                }
                assert!(
                    d_obj <= TOL && d_lambda <= TOL,
                    "{label}: objective {} vs clarabel's {} ({d_obj:.2e}), λ differs by {d_lambda:.2e} ({:?})",
                    fast.objective_value,
                    slow.objective_value,
                    fast.solver
                );
                self.max_d_objective = self.max_d_objective.max(d_obj);
                self.max_d_lambda = self.max_d_lambda.max(d_lambda);
            }
            (ForceStatus::Infeasible { .. }, ForceStatus::Infeasible { .. }) => {
                self.infeasible += 1;
                assert_eq!(fast.solver, Some(ForceSolver::Clarabel), "{label}");
            }
            (a, b) => panic!("{label}: fast path {a:?}, clarabel {b:?}"),
        }
    }
}

fn analysed(model: &GraspModel, q: &[f64]) -> Option<GraspWorkspace> {
    let mut ws = GraspWorkspace::new(model);
    (update(model, &mut ws, q).ok()? == GraspStatus::Ok).then_some(ws)
}

#[test]
fn the_fast_path_gives_clarabels_answers_on_every_reference_case() {
    let mut tally = Tally::default();
    let mut cases = 0;
    for (name, path) in common::reference_cases() {
        let scenario = Scenario::from_path(&path).unwrap();
        let (model, q) = scenario.build().unwrap();
        let Some(ws) = analysed(&model, q.as_slice()) else {
            continue;
        };
        cases += 1;
        let (base, w) = match &scenario.force {
            Some(f) => (
                ForceSettings {
                    mu: f.mu,
                    fmin: f.fmin,
                    fmax: f.fmax,
                    ..ForceSettings::default()
                },
                f.w.clone().unwrap_or_else(|| vec![0.0; 6]),
            ),
            None => (ForceSettings::default(), vec![0.0; 6]),
        };
        let load = [0.3, -0.2, -1.0, 2.0, -1.0, 0.5];
        for particular in [
            ParticularSolution::GraspStiffness,
            ParticularSolution::ContactStiffness,
            ParticularSolution::PseudoInverse,
        ] {
            for objective in OBJECTIVES {
                if objective == ForceObjective::Margin
                    && model
                        .contacts
                        .iter()
                        .all(|c| c.kind == ContactType::Complete)
                {
                    continue;
                }
                for wv in [&w[..], &load[..]] {
                    let s = ForceSettings {
                        objective,
                        particular,
                        ..base.clone()
                    };
                    assert_eq!(s.solver, SolverChoice::Auto);
                    let fast = ForceOptimizer::new(&model, s.clone())
                        .unwrap()
                        .solve(&model, &ws, wv)
                        .unwrap()
                        .clone();
                    let slow = ForceOptimizer::new(&model, clarabel(&s))
                        .unwrap()
                        .solve(&model, &ws, wv)
                        .unwrap()
                        .clone();
                    assert_eq!(slow.solver, Some(ForceSolver::Clarabel));
                    let label = format!(
                        "{name} {} {} w={wv:?}",
                        particular.as_str(),
                        objective.as_str()
                    );
                    let fmin_sum = s.fmin
                        * model
                            .contacts
                            .iter()
                            .filter(|c| c.kind != ContactType::Complete)
                            .count() as f64;
                    tally.compare(&label, &fast, &slow, fmin_sum);
                }
            }
        }
    }
    eprintln!("reference cases: {cases}; {tally:?}");
    assert!(cases >= 10, "only {cases} analysable reference cases");
    assert!(tally.optimal >= 30 && tally.infeasible >= 1, "{tally:?}");
    // The fast path answers nearly every optimum itself (measured: every one).
    assert!(
        tally.dense * 10 >= tally.optimal * 9,
        "the dense method certified only {} of {} optima",
        tally.dense,
        tally.optimal
    );
}

/// 10 000 steps of the replay benchmark's trajectory (open to closed and back),
/// every objective, alternately without and with a load; one optimiser per
/// objective and solver kept along the way, as the node keeps it.
#[test]
fn the_fast_path_gives_clarabels_answers_along_the_benchmark_trajectory() {
    const STEPS: usize = 10_000;
    let load = [0.5, -0.3, -2.0, 0.01, -0.005, 0.002];
    let mut traj = Trajectory::new();
    let mut tallies: Vec<Tally> = OBJECTIVES.iter().map(|_| Tally::default()).collect();
    let (m, _) = traj.set(0, 2);
    let mut pairs: Vec<(ForceOptimizer, ForceOptimizer)> = OBJECTIVES
        .iter()
        .map(|&objective| {
            let s = ForceSettings {
                objective,
                ..bench_grasp::force_settings()
            };
            (
                ForceOptimizer::new(m, s.clone()).unwrap(),
                ForceOptimizer::new(m, clarabel(&s)).unwrap(),
            )
        })
        .collect();
    // Half a cycle of 1000 configurations, walked back and forth.
    let half = 1000;
    for step in 0..STEPS {
        let k = step % (2 * half);
        let i = if k < half { k } else { 2 * half - 1 - k };
        let (m, ws) = traj.set(i, half);
        let w = if step % 2 == 0 { [0.0; 6] } else { load };
        for (o, (fast, slow)) in pairs.iter_mut().enumerate() {
            let f = fast.solve(m, ws, &w).unwrap();
            let s = slow.solve(m, ws, &w).unwrap();
            let label = format!(
                "step {step} (config {i}) {} w={w:?}",
                OBJECTIVES[o].as_str()
            );
            tallies[o].compare(&label, f, s, 5.0);
        }
    }
    for (o, t) in tallies.iter().enumerate() {
        eprintln!("trajectory {}: {t:?}", OBJECTIVES[o].as_str());
        assert_eq!(t.optimal + t.infeasible, STEPS);
    }
    // The dense method certifies nearly every optimum (measured: all but a few).
    for t in &tallies {
        assert!(t.fallbacks * 100 <= t.optimal, "{t:?}");
    }
    // min_torque is clarabel's.
    let s = ForceSettings {
        objective: ForceObjective::MinTorque,
        ..bench_grasp::force_settings()
    };
    let (m, ws) = traj.set(0, half);
    let sol = ForceOptimizer::new(m, s)
        .unwrap()
        .solve(m, ws, &[0.0; 6])
        .unwrap()
        .clone();
    assert_eq!(sol.solver, Some(ForceSolver::Clarabel));
    // The margin objective's problems all have an optimum on this trajectory.
    assert_eq!(tallies[0].optimal, STEPS);
}
