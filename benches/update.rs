//! Full grasp update — move hand → contacts/H/G/J → quasi-static maps → E → K →
//! the five matrix metrics — for the paradigmatic hand with 4 Santello
//! synergies and 3 or 5 fingertip hard-finger contacts.
//!
//! SynGrasp 2.2 in Octave takes 11.4 ms (3 contacts) and 19.0 ms (5 contacts) for
//! the same work on the project's machine (figures from issue 2).

use criterion::{criterion_group, criterion_main, Criterion};
use graspkit::analysis::{update, GraspWorkspace};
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

fn bench_update(c: &mut Criterion) {
    let mut group = c.benchmark_group("full_update_paradigmatic_santello4");
    for nc in [3, 5] {
        let (model, q) = scenario(nc).build().unwrap();
        let mut ws = GraspWorkspace::new(&model);
        let mut qv: Vec<f64> = q.iter().copied().collect();
        let mut k = 0usize;
        group.bench_function(format!("{nc}_contacts"), |b| {
            b.iter(|| {
                // A small change of one joint each iteration, as in a joint-state stream.
                k = (k + 1) % qv.len();
                qv[k] += if k.is_multiple_of(2) { 1e-4 } else { -1e-4 };
                black_box(update(&model, &mut ws, black_box(&qv)).unwrap())
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench_update);
criterion_main!(benches);
