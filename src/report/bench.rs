//! `graspkit bench`: median time of each stage of one update, for users
//! profiling their own hands.

use crate::analysis::{run_stage, GraspWorkspace, Stage, SubspaceDetail};
use crate::formats::scenario::Scenario;
use crate::formats::{InputError, InputResult};
use serde_json::{json, Value};
use std::time::Instant;

fn median(v: &mut [u64]) -> u64 {
    v.sort_unstable();
    v[v.len() / 2]
}

/// The most updates one bench times: it keeps every stage's time of every update
/// (about 100 bytes each) for the medians.
pub const MAX_ITERATIONS: usize = 1_000_000;

/// Times `iterations` updates of the scenario, stage by stage, and returns the
/// median nanoseconds of each stage and of the whole update.
///
/// # Errors
/// An invalid scenario.
pub fn bench(scenario: &Scenario, iterations: usize) -> InputResult<Value> {
    crate::error::Rule::Count {
        min: 1,
        max: MAX_ITERATIONS,
    }
    .check("iterations", iterations as f64)
    .map_err(|e| InputError::Invalid {
        field: e.field.clone(),
        message: e.message(),
    })?;
    let (model, q) = scenario.build()?;
    let mut ws = GraspWorkspace::new(&model);
    let n = iterations.max(1);
    let stages = Stage::ALL;
    // One row of times per stage, and the total.
    let mut t = vec![vec![0u64; n]; stages.len() + 1];
    let mut qv = q.clone();
    for it in 0..n + n / 10 {
        // Perturb q slightly so that no stage sees identical input twice.
        let d = 1e-4 * ((it % 7) as f64 - 3.0);
        for (i, v) in qv.iter_mut().enumerate() {
            *v = q[i] + d;
        }
        let start = Instant::now();
        let mut last = start;
        // The first tenth warms up caches.
        let k = it.checked_sub(n / 10);
        for (s, stage) in stages.iter().enumerate() {
            run_stage(
                &model,
                &mut ws,
                qv.as_slice(),
                *stage,
                SubspaceDetail::Bases,
            )?;
            let now = Instant::now();
            if let Some(k) = k {
                t[s][k] = (now - last).as_nanos() as u64;
            }
            last = now;
        }
        if let Some(k) = k {
            t[stages.len()][k] = (last - start).as_nanos() as u64;
        }
    }
    let mut medians = serde_json::Map::new();
    for (s, stage) in stages.iter().enumerate() {
        medians.insert(stage.name().to_string(), json!(median(&mut t[s])));
    }
    medians.insert("total".to_string(), json!(median(&mut t[stages.len()])));
    Ok(json!({
        "scenario": scenario.name,
        "hand": model.hand.name,
        "contacts": model.nc(),
        "nq": model.nq(),
        "nz": model.nz(),
        "nl": model.nl,
        "iterations": n,
        "median_ns": medians,
    }))
}
