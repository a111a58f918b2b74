//! Internal-force optimisation, `margin` objective, for the paradigmatic hand
//! with 4 Santello synergies and 3 or 5 fingertip hard-finger contacts
//! (μ = 1, fmin = 0.1, fmax = 30, a 1 N load on the object: both grasps have an
//! optimum). With SynGrasp's μ = 0.5, fmin = 1 the 5-fingertip grasp has none —
//! its 4 synergy-controllable internal forces cannot press the middle fingertip
//! hard enough — so `5_contacts_infeasible` times the certificate path.
//!
//! `solve` is what a control loop pays per update once the optimiser exists:
//! λ₀, the data of the conic program and the default solver (the dense
//! interior-point method, clarabel's data update and solve where it does not
//! certify). `update_and_solve` adds the full grasp update of a
//! slightly moved hand. `setup_and_solve` builds the optimiser from scratch
//! (clarabel set-up with its symbolic factorisation) for comparison.
//!
//! SynGrasp 2.2's fminsearch over SGVcost takes 118 ms for the tripod on the
//! project's machine (issue 3).

use criterion::{criterion_group, criterion_main, Criterion};
use graspkit::analysis::{update, GraspWorkspace};
use graspkit::forces::{ForceOptimizer, ForceSettings};
use graspkit::formats::scenario::Scenario;
use std::hint::black_box;

fn scenario(contacts: usize) -> Scenario {
    let text = include_str!("../config/scenarios/tripod.json");
    let mut v: serde_json::Value = serde_json::from_str(text).unwrap();
    v["contacts"] = (0..contacts)
        .map(|f| serde_json::json!({"finger": f, "link": 3, "alpha": 1.0, "type": "hard_finger"}))
        .collect();
    v.as_object_mut().unwrap().remove("force");
    serde_json::from_value(v).unwrap()
}

const W: [f64; 6] = [0.0, 0.0, -1.0, 0.0, 0.0, 0.0];

fn settings() -> ForceSettings {
    ForceSettings {
        mu: 1.0,
        fmin: 0.1,
        fmax: 30.0,
        ..ForceSettings::default()
    }
}

fn bench_optimize(c: &mut Criterion) {
    let mut group = c.benchmark_group("margin_paradigmatic_santello4");
    for nc in [3, 5] {
        let (model, q) = scenario(nc).build().unwrap();
        let mut ws = GraspWorkspace::new(&model);
        update(&model, &mut ws, q.as_slice()).unwrap();
        let mut opt = ForceOptimizer::new(&model, settings()).unwrap();
        assert!(opt.solve(&model, &ws, &W).unwrap().is_optimal());
        group.bench_function(format!("{nc}_contacts/solve"), |b| {
            b.iter(|| {
                black_box(
                    opt.solve(&model, &ws, black_box(&W))
                        .unwrap()
                        .friction_margin,
                )
            })
        });
        let mut qv: Vec<f64> = q.iter().copied().collect();
        let mut k = 0usize;
        group.bench_function(format!("{nc}_contacts/update_and_solve"), |b| {
            b.iter(|| {
                k = (k + 1) % qv.len();
                qv[k] += if k.is_multiple_of(2) { 1e-4 } else { -1e-4 };
                update(&model, &mut ws, black_box(&qv)).unwrap();
                black_box(opt.solve(&model, &ws, &W).unwrap().friction_margin)
            })
        });
        update(&model, &mut ws, q.as_slice()).unwrap();
        group.bench_function(format!("{nc}_contacts/setup_and_solve"), |b| {
            b.iter(|| {
                let mut fresh = ForceOptimizer::new(&model, settings()).unwrap();
                black_box(fresh.solve(&model, &ws, &W).unwrap().friction_margin)
            })
        });
        assert_eq!(opt.builds(), 1, "the pattern was rebuilt");
    }
    let (model, q) = scenario(5).build().unwrap();
    let mut ws = GraspWorkspace::new(&model);
    update(&model, &mut ws, q.as_slice()).unwrap();
    let syngrasp = ForceSettings {
        mu: 0.5,
        fmin: 1.0,
        ..settings()
    };
    let mut opt = ForceOptimizer::new(&model, syngrasp).unwrap();
    assert_eq!(
        opt.solve(&model, &ws, &[0.0; 6]).unwrap().status.as_str(),
        "infeasible"
    );
    group.bench_function("5_contacts_infeasible/solve", |b| {
        b.iter(|| {
            black_box(
                opt.solve(&model, &ws, black_box(&[0.0; 6]))
                    .unwrap()
                    .iterations,
            )
        })
    });
    group.finish();
}

/// The replay benchmark's force problem (bags/bench_paradigmatic_5contacts.yaml:
/// paradigmatic hand in SI, full actuation, 5 fingertip hard contacts, μ 0.5,
/// fmin 1 N, fmax 30 N, no load) at the Santello mean posture, with the default
/// refinement (off for the margin objective) and with clarabel's refinement on.
fn bench_replay_problem(c: &mut Criterion) {
    use graspkit::forces::Refinement;
    use graspkit::ros::config::NodeConfig;
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("bags/bench_paradigmatic_5contacts.yaml");
    let mut pipeline = NodeConfig::from_path(&path)
        .unwrap()
        .build_pipeline()
        .unwrap();
    pipeline.update();
    let (model, ws) = pipeline.grasp().unwrap();
    let mut group = c.benchmark_group("margin_replay_benchmark_grasp");
    for refinement in [Refinement::Auto, Refinement::On] {
        let settings = ForceSettings {
            mu: 0.5,
            contact_mu: Some(vec![0.5; 5]),
            fmin: 1.0,
            fmax: 30.0,
            torsional_coefficient: 0.002,
            iterative_refinement: refinement,
            // Refinement is clarabel's.
            solver: graspkit::forces::SolverChoice::Clarabel,
            ..ForceSettings::default()
        };
        let mut opt = ForceOptimizer::new(model, settings).unwrap();
        assert!(opt.solve(model, ws, &[0.0; 6]).unwrap().is_optimal());
        group.bench_function(format!("refinement_{}/solve", refinement.as_str()), |b| {
            b.iter(|| {
                black_box(
                    opt.solve(model, ws, black_box(&[0.0; 6]))
                        .unwrap()
                        .friction_margin,
                )
            })
        });
    }
    group.finish();
}

#[path = "../examples/support/bench_grasp.rs"]
mod bench_grasp;

/// The replay benchmark's force problem along the replay benchmark's trajectory
/// (Santello synergy 1, open to closed, 500 configurations analysed beforehand and
/// solved in turn, no load): the default solver (the warm active-set method from
/// the previous optimum, the dense interior-point method where it does not
/// certify, clarabel where neither does), the interior-point method from its
/// cold start at every solve, clarabel alone re-solving through its data update,
/// and clarabel set up afresh for each solve. Criterion times the next problem
/// in turn, so its figure is the trajectory's mean; before each of the first
/// three, [`per_solve`] prints the distribution of single solves (the median
/// is the measure).
fn bench_replay_trajectory(c: &mut Criterion) {
    use graspkit::forces::{ForceSolver, SolverChoice};
    let n = 500;
    let mut traj = bench_grasp::Trajectory::new();
    let model = traj.set(0, n).0.clone();
    let configs: Vec<GraspWorkspace> = (0..n).map(|i| traj.set(i, n).1.clone()).collect();
    let auto = bench_grasp::force_settings();
    let clarabel = ForceSettings {
        solver: SolverChoice::Clarabel,
        ..auto.clone()
    };
    let mut group = c.benchmark_group("margin_replay_trajectory");
    for warm in [true, false] {
        let mut opt = ForceOptimizer::new(&model, auto.clone()).unwrap();
        opt.set_warm_start(warm);
        let mut by = [0usize; 3];
        for ws in &configs {
            let sol = opt.solve(&model, ws, &[0.0; 6]).unwrap();
            assert!(sol.is_optimal(), "{:?}", sol.status);
            by[match sol.solver {
                Some(ForceSolver::ActiveSet) => 0,
                Some(ForceSolver::DenseIpm) => 1,
                _ => 2,
            }] += 1;
        }
        let name = if warm { "default" } else { "dense_ipm_cold" };
        eprintln!(
            "{name}: of {n} trajectory problems in turn, active set {}, dense IPM {}, clarabel {}",
            by[0], by[1], by[2]
        );
        per_solve(name, &mut opt, &model, &configs);
        let mut k = 0;
        group.bench_function(format!("{name}/solve"), |b| {
            b.iter(|| {
                k = (k + 1) % n;
                black_box(
                    opt.solve(&model, &configs[k], black_box(&[0.0; 6]))
                        .unwrap()
                        .friction_margin,
                )
            })
        });
    }
    let mut k = 0;
    let mut opt = ForceOptimizer::new(&model, clarabel.clone()).unwrap();
    assert!(opt
        .solve(&model, &configs[0], &[0.0; 6])
        .unwrap()
        .is_optimal());
    per_solve("clarabel_resolve", &mut opt, &model, &configs);
    group.bench_function("clarabel/resolve", |b| {
        b.iter(|| {
            k = (k + 1) % n;
            black_box(
                opt.solve(&model, &configs[k], black_box(&[0.0; 6]))
                    .unwrap()
                    .friction_margin,
            )
        })
    });
    group.bench_function("clarabel/setup_and_solve", |b| {
        b.iter(|| {
            k = (k + 1) % n;
            let mut fresh = ForceOptimizer::new(&model, clarabel.clone()).unwrap();
            black_box(
                fresh
                    .solve(&model, &configs[k], black_box(&[0.0; 6]))
                    .unwrap()
                    .friction_margin,
            )
        })
    });
    group.finish();
}

/// The distribution of single solves along the trajectory (criterion's figure
/// for a solve of the next problem in turn is the trajectory's mean, which the
/// few interior-point fallbacks dominate; the target is the median
/// solve): five passes over the trajectory in turn, each solve timed on its
/// own, printed as median, 10th and 90th percentile and mean.
fn per_solve(
    name: &str,
    opt: &mut ForceOptimizer,
    model: &graspkit::model::grasp::GraspModel,
    configs: &[GraspWorkspace],
) {
    let mut t = Vec::with_capacity(5 * configs.len());
    for _ in 0..5 {
        for ws in configs {
            let t0 = std::time::Instant::now();
            black_box(
                opt.solve(model, ws, black_box(&[0.0; 6]))
                    .unwrap()
                    .friction_margin,
            );
            t.push(t0.elapsed().as_secs_f64() * 1e6);
        }
    }
    let mean = t.iter().sum::<f64>() / t.len() as f64;
    t.sort_by(f64::total_cmp);
    let q = |p: f64| t[((t.len() - 1) as f64 * p).round() as usize];
    eprintln!(
        "{name}: single solves along the trajectory ({} timed): median {:.1} µs, \
         10th percentile {:.1} µs, 90th percentile {:.1} µs, mean {:.1} µs",
        t.len(),
        q(0.5),
        q(0.1),
        q(0.9),
        mean
    );
}

criterion_group!(
    benches,
    bench_optimize,
    bench_replay_problem,
    bench_replay_trajectory
);
criterion_main!(benches);
