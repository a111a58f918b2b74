//! `graspkit bench`: median time of each stage of one update, for users
//! profiling their own hands.

use crate::analysis::quasistatic::{quasistatic_maps, spd_inverse6};
use crate::analysis::stiffness::grasp_stiffness;
use crate::analysis::GraspWorkspace;
use crate::formats::scenario::Scenario;
use crate::formats::InputResult;
use crate::model::grasp::{contact_geometry, grasp_matrices};
use crate::model::kinematics::forward_kinematics;
use crate::quality::quality_metrics;
use serde_json::{json, Value};
use std::time::Instant;

fn median(v: &mut [u64]) -> u64 {
    v.sort_unstable();
    v[v.len() / 2]
}

/// Times `iterations` updates of the scenario, stage by stage, and returns the
/// median nanoseconds of each stage and of the whole update.
///
/// # Errors
/// An invalid scenario.
pub fn bench(scenario: &Scenario, iterations: usize) -> InputResult<Value> {
    let (model, q) = scenario.build()?;
    let mut ws = GraspWorkspace::new(&model);
    let n = iterations.max(1);
    let mut t = vec![vec![0u64; n]; 6];
    let mut qv = q.clone();
    for it in 0..n + n / 10 {
        // Perturb q slightly so that no stage sees identical input twice.
        let d = 1e-4 * ((it % 7) as f64 - 3.0);
        for (i, v) in qv.iter_mut().enumerate() {
            *v = q[i] + d;
        }
        let t0 = Instant::now();
        forward_kinematics(&model.hand, &mut ws.grasp.kin, qv.as_slice())?;
        let t1 = Instant::now();
        contact_geometry(&model, &mut ws.grasp)?;
        grasp_matrices(&model, &mut ws.grasp);
        let t2 = Instant::now();
        quasistatic_maps(&model, &ws.grasp, &mut ws.qs);
        ws.subspaces.update(&ws.qs.p);
        let t3 = Instant::now();
        grasp_stiffness(&model, &ws.grasp, &mut ws.stiffness);
        let t4 = Instant::now();
        let inv = spd_inverse6(&ws.grasp.ggt);
        quality_metrics(&ws.grasp, inv.as_ref(), &ws.grasp.j, &mut ws.quality);
        let t5 = Instant::now();
        // The first tenth warms up caches.
        if it >= n / 10 {
            let k = it - n / 10;
            let ts = [t0, t1, t2, t3, t4, t5];
            for s in 0..5 {
                t[s][k] = (ts[s + 1] - ts[s]).as_nanos() as u64;
            }
            t[5][k] = (t5 - t0).as_nanos() as u64;
        }
    }
    let names = [
        "kinematics",
        "contacts_h_g_j",
        "quasistatic_maps_and_e",
        "stiffness",
        "metrics",
        "total",
    ];
    let mut stages = serde_json::Map::new();
    for (s, name) in names.iter().enumerate() {
        stages.insert(name.to_string(), json!(median(&mut t[s])));
    }
    Ok(json!({
        "scenario": scenario.name,
        "hand": model.hand.name,
        "contacts": model.nc(),
        "nq": model.nq(),
        "nz": model.nz(),
        "nl": model.nl,
        "iterations": n,
        "median_ns": stages,
    }))
}
