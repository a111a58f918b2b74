//! Ferrari–Canny ε of the replay benchmark's grasp (paradigmatic hand, 5 fingertip
//! hard contacts, μ = 0.5, 8 cone edges: 40 primitive wrenches in R⁶) at 16
//! configurations along its trajectory: the expanding polytope search
//! (`wrench_space::epsilon`, what the pipeline runs), the same search in exact
//! arithmetic (`HullDistance::exact`, its fallback) and, with the `qhull` feature,
//! the whole Qhull hull (`wrench_space::hull_epsilon`, a reference). Each iteration
//! evaluates all 16 sets.

#[path = "../examples/support/bench_grasp.rs"]
mod bench_grasp;

use criterion::{criterion_group, criterion_main, Criterion};
use graspkit::model::contact::ContactType;
#[cfg(feature = "qhull")]
use graspkit::quality::epsilon::hull_epsilon;
use graspkit::quality::epsilon::{epsilon, primitive_wrenches, EpsilonSettings};
use graspkit::quality::hull_distance::HullDistance;
use nalgebra::DMatrix;
use std::hint::black_box;

fn wrench_sets() -> Vec<DMatrix<f64>> {
    let mut t = bench_grasp::Trajectory::new();
    let settings = EpsilonSettings::default();
    (0..16)
        .map(|i| {
            let (model, ws) = t.set(i, 16);
            let kinds: Vec<ContactType> = model.contacts.iter().map(|c| c.kind).collect();
            let g = &ws.grasp;
            primitive_wrenches(
                &g.contact_points,
                &g.contact_normals,
                &kinds,
                &g.object_center,
                &settings,
            )
            .unwrap()
            .0
        })
        .collect()
}

fn bench_epsilon(c: &mut Criterion) {
    let sets = wrench_sets();
    let mut group = c.benchmark_group("epsilon_bench_grasp_16_sets");
    group.bench_function("search", |b| {
        b.iter(|| {
            for w in &sets {
                black_box(epsilon(black_box(w)).unwrap());
            }
        })
    });
    #[cfg(feature = "qhull")]
    group.bench_function("qhull", |b| {
        b.iter(|| {
            for w in &sets {
                black_box(hull_epsilon(black_box(w)).unwrap());
            }
        })
    });
    // Tens of milliseconds per iteration: fewer samples.
    group.sample_size(10);
    group.bench_function("exact", |b| {
        b.iter(|| {
            for w in &sets {
                black_box(HullDistance::exact(black_box(w)));
            }
        })
    });
    group.finish();
}

criterion_group!(benches, bench_epsilon);
criterion_main!(benches);
