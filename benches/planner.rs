//! The grasp planner: 100 pregrasps of the three-fingered hand on a 50 mm cube,
//! every metric (the five matrix metrics and Ferrari–Canny ε for each grasp).
//!
//! SynGrasp 2.2's SGgraspPlanner takes 0.72 s per pregrasp in Octave on the
//! project's machine (10 pregrasps = 7.24 s, figures from issue 6).

use criterion::{criterion_group, criterion_main, Criterion};
use graspkit::formats::builtin;
use graspkit::model::object::GraspObject;
use graspkit::planning::{plan, Metric, PlannerSettings};
use graspkit::report::plan::open_configuration;
use std::hint::black_box;

fn bench_planner(c: &mut Criterion) {
    let hand = builtin::hand("three_fingered").unwrap();
    let cube = GraspObject::parse("box:50,50,50").unwrap();
    let q_open = open_configuration(&hand);
    let settings = PlannerSettings {
        samples: 100,
        seed: 1,
        metric: Metric::Isotropy,
        ..Default::default()
    };
    let mut group = c.benchmark_group("planner_three_fingered_cube50");
    group.sample_size(10);
    group.bench_function("100_pregrasps_all_metrics", |b| {
        b.iter(|| black_box(plan(&hand, &cube, &q_open, &settings, &|| {}).unwrap()))
    });
    group.finish();
}

criterion_group!(benches, bench_planner);
criterion_main!(benches);
