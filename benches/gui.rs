//! One `graspkit gui` slider update on the server (`/api/update` without HTTP):
//! the paradigmatic hand with 4 Santello synergies closed on the page's default box
//! moved 15 mm toward the fingertips, a 5-contact hard-finger grasp (the state the
//! browser benchmark `tests/gui/browser.mjs --bench N` moves). Also the parts of the
//! answer: the state without a grasp (kinematics and live contacts), and the
//! exported scenario's `analyze` report and optimal forces alone.

use criterion::{criterion_group, criterion_main, Criterion};
use graspkit::gui::api;
use graspkit::gui::session::{Registry, State};
use graspkit::report::optimize::{optimize, OptimizeOptions};
use serde_json::Value;
use std::hint::black_box;

fn five_contact_state(registry: &Registry) -> State {
    let info = api::hand_info(registry, "paradigmatic").unwrap();
    let mut state: Value = info["state"].clone();
    let y = state["object"]["pose"]["position"][1].as_f64().unwrap();
    state["object"]["pose"]["position"][1] = (y + 15.0).into();
    let parse = |v: &Value| -> State { serde_json::from_value(v.clone()).unwrap() };
    let closed = api::close(registry, &parse(&state)).unwrap();
    state["q0"] = closed["q0"].clone();
    state["z"] = closed["z"].clone();
    let grasp = api::grasp(registry, &parse(&state)).unwrap();
    state["grasp"] = grasp["grasp"].clone();
    state["kept"] = grasp["kept"].clone();
    parse(&state)
}

fn bench_gui(c: &mut Criterion) {
    let dir = std::env::temp_dir().join(format!("graspkit-bench-gui-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let registry = Registry::new(dir.clone());
    let state = five_contact_state(&registry);
    assert_eq!(state.grasp.len(), 5, "the benchmark grasp has 5 contacts");
    let answer = api::update(&registry, &state).unwrap();
    assert_eq!(answer["analysis"]["force_closure"], true);
    let mut open = state.clone();
    open.grasp.clear();
    let (scenario, _, _) = state.scenario(&registry).unwrap();

    let mut group = c.benchmark_group("gui_update");
    group.bench_function("five_contacts", |b| {
        b.iter(|| black_box(api::update(&registry, &state).unwrap()))
    });
    group.bench_function("no_grasp", |b| {
        b.iter(|| black_box(api::update(&registry, &open).unwrap()))
    });
    group.bench_function("scenario_of_state", |b| {
        b.iter(|| black_box(state.scenario(&registry).unwrap()))
    });
    group.bench_function("analyze", |b| {
        b.iter(|| black_box(graspkit::report::analyze::analyze(&scenario).unwrap()))
    });
    group.bench_function("optimize", |b| {
        b.iter(|| black_box(optimize(&scenario, &OptimizeOptions::default()).unwrap()))
    });
    group.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, bench_gui);
criterion_main!(benches);
