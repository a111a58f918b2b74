//! Full grasp update — move hand → contacts/H/G/J → quasi-static maps → E → K →
//! the five matrix metrics — for the paradigmatic hand with 4 Santello
//! synergies and 3 or 5 fingertip hard-finger contacts.
//!
//! SynGrasp 2.2 in Octave takes 11.4 ms (3 contacts) and 19.0 ms (5 contacts) for
//! the same work on the project's machine.
//!
//! `update_by_size`: how the cost grows with the joints (every built-in hand, fully
//! actuated, on its reference grasp), the synergies (the paradigmatic hand's 5
//! contacts with 1 … 15 Santello synergies and S = I) and the contacts (the
//! paradigmatic hand, S = I, 3 … 5 of its reference contacts). The reference grasps
//! are the SynGrasp cases in `tests/data/syngrasp/`.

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

fn reference(case: &str) -> serde_json::Value {
    let path = format!(
        "{}/tests/data/syngrasp/{case}.scenario.json",
        env!("CARGO_MANIFEST_DIR")
    );
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let o = v.as_object_mut().unwrap();
    for key in ["force", "delta_zr", "synergies"] {
        o.remove(key);
    }
    v
}

fn time_update(
    group: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    id: String,
    v: serde_json::Value,
) {
    let scenario: Scenario = serde_json::from_value(v).unwrap();
    let (model, q) = scenario.build().unwrap();
    let mut ws = GraspWorkspace::new(&model);
    let mut qv: Vec<f64> = q.iter().copied().collect();
    assert_eq!(
        update(&model, &mut ws, &qv).unwrap(),
        graspkit::analysis::GraspStatus::Ok,
        "{id}"
    );
    let mut k = 0usize;
    group.bench_function(id, |b| {
        b.iter(|| {
            k = (k + 1) % qv.len();
            qv[k] += if k.is_multiple_of(2) { 1e-4 } else { -1e-4 };
            black_box(update(&model, &mut ws, black_box(&qv)).unwrap())
        })
    });
}

fn bench_sizes(c: &mut Criterion) {
    let mut group = c.benchmark_group("update_by_size");
    // Joints: each hand fully actuated on its reference grasp.
    for case in [
        "underactuated1_s7_0",
        "three_fingered_s7_0",
        "modular_s7_0",
        "paradigmatic_s7_0",
        "dlr_ii_s7_1",
        "human24_s7_0",
    ] {
        let v = reference(case);
        let (hand, nq, nc) = (
            v["hand"].as_str().unwrap().to_string(),
            v["q"].as_array().unwrap().len(),
            v["contacts"].as_array().unwrap().len(),
        );
        time_update(&mut group, format!("joints/{hand}_{nq}q_{nc}c_full"), v);
    }
    // Synergies: the paradigmatic hand's 5 reference contacts.
    for nz in [1, 2, 4, 8, 15] {
        let mut v = reference("paradigmatic_s7_0");
        v["synergies"] = serde_json::json!({"santello": nz});
        time_update(&mut group, format!("synergies/paradigmatic_5c_{nz}z"), v);
    }
    time_update(
        &mut group,
        "synergies/paradigmatic_5c_full".into(),
        reference("paradigmatic_s7_0"),
    );
    // Contacts: the paradigmatic hand fully actuated, its first 3, 4 and 5 contacts.
    for nc in [3, 4, 5] {
        let mut v = reference("paradigmatic_s7_0");
        let contacts: Vec<_> = v["contacts"].as_array().unwrap()[..nc].to_vec();
        v["contacts"] = serde_json::Value::Array(contacts);
        time_update(&mut group, format!("contacts/paradigmatic_full_{nc}c"), v);
    }
    group.finish();
}

criterion_group!(benches, bench_update, bench_sizes);
criterion_main!(benches);
