//! The starting state of `graspkit gui --scenario FILE`: the scenario's hand,
//! joint values, synergies and contacts (each with its contact type, palm contacts
//! included), with the object as a sphere through the contacts around the
//! scenario's object centre; the blocks the page has no controls for (stiffness,
//! `delta_zr`, the external wrench, `k`, `lambda`, the torsional coefficient, the
//! `ferrari_canny` block) kept as they are.

use super::session::Registry;
use crate::formats::scenario::{JointValues, Scenario, SynergySpec};
use crate::formats::{InputError, InputResult};
use serde_json::{json, Value};

/// The page's state of a scenario (its hand kept under the key `scenario`).
/// Santello synergies stay a count (the page offers the first N of them); an
/// explicit matrix or a synergy file becomes the state's `synergy_matrix` (nq
/// rows, through the hand's coupling), one slider per column.
///
/// # Errors
/// The scenario does not analyse.
pub fn state_of_scenario(registry: &Registry, s: &Scenario) -> InputResult<Value> {
    let unsupported = |field: &str, message: &str| InputError::Invalid {
        field: format!("--scenario: {field}"),
        message: message.into(),
    };
    registry.scenario_hand(s)?;
    let report = crate::report::analyze::analyze(s)?;
    let (synergies, synergy_matrix) = match &s.synergies {
        None => (0, None),
        Some(SynergySpec::Santello(n)) => (*n, None),
        Some(SynergySpec::Matrix(_) | SynergySpec::File(_)) => {
            let (model, _) = s.build()?;
            let rows: Vec<Vec<f64>> = model
                .synergies
                .s()
                .row_iter()
                .map(|r| r.iter().copied().collect())
                .collect();
            (model.synergies.nz(), Some(rows))
        }
    };
    let q: Vec<f64> = match (&s.q, report["q"].as_array()) {
        (JointValues::Values(v), _) if v.len() == registry.hand("scenario")?.model.nq => v.clone(),
        (_, Some(a)) => a.iter().filter_map(Value::as_f64).collect(),
        _ => return Err(unsupported("q", "no joint values")),
    };
    let point = |v: &Value| -> Option<[f64; 3]> {
        let a = v.as_array()?;
        Some([
            a.first()?.as_f64()?,
            a.get(1)?.as_f64()?,
            a.get(2)?.as_f64()?,
        ])
    };
    let center = point(&report["object_center"]).unwrap_or([0.0; 3]);
    let points: Vec<[f64; 3]> = report["contact_points"]
        .as_array()
        .map(|a| a.iter().filter_map(point).collect())
        .unwrap_or_default();
    let normals: Vec<[f64; 3]> = report["contact_normals"]
        .as_array()
        .map(|a| a.iter().filter_map(point).collect())
        .unwrap_or_default();
    let dist = |p: &[f64; 3]| {
        ((p[0] - center[0]).powi(2) + (p[1] - center[1]).powi(2) + (p[2] - center[2]).powi(2))
            .sqrt()
    };
    let radius = if points.is_empty() {
        1.0
    } else {
        (points.iter().map(dist).sum::<f64>() / points.len() as f64).max(1e-6)
    };
    let grasp: Vec<Value> = s
        .contacts
        .iter()
        .zip(&normals)
        .map(|(c, n)| match c.palm {
            Some(p) => json!({"palm": p, "normal": n, "type": c.kind}),
            None => json!({"finger": c.finger, "link": c.link, "alpha": c.alpha, "normal": n,
                           "type": c.kind}),
        })
        .collect();
    let force = s.force.as_ref().map_or(
        json!({"mu": 0.5, "fmin": 1.0, "fmax": 30.0}),
        |f| json!({"mu": f.mu, "fmin": f.fmin, "fmax": f.fmax}),
    );
    // What the page has no controls for goes with the grasp, unchanged.
    let mut kept = serde_json::Map::new();
    if let Some(k) = &s.stiffness {
        kept.insert("stiffness".into(), json!(k));
    }
    if let Some(dz) = &s.delta_zr {
        kept.insert("delta_zr".into(), json!(dz));
    }
    if let Some(f) = &s.force {
        kept.insert("k".into(), json!(f.k));
        if let Some(w) = &f.w {
            kept.insert("w".into(), json!(w));
        }
        if let Some(l) = &f.lambda {
            kept.insert("lambda".into(), json!(l));
        }
        if let Some(e) = f.torsional_coefficient {
            kept.insert("torsional_coefficient".into(), json!(e));
        }
    }
    if let Some(fc) = &s.ferrari_canny {
        kept.insert("ferrari_canny".into(), json!(fc));
    }
    Ok(json!({
        "hand": "scenario",
        "synergies": synergies,
        "synergy_matrix": synergy_matrix,
        "q0": q,
        "z": vec![0.0; synergies],
        "wrist": {"position": [0.0, 0.0, 0.0], "rpy": [0.0, 0.0, 0.0]},
        "object": {"shape": "sphere", "radius": radius, "pose": {"position": center, "rpy": [0.0, 0.0, 0.0]}},
        "grasp": grasp,
        "contact_type": s.contacts.first().map_or(json!("hard_finger"), |c| json!(c.kind)),
        "force": force,
        "kept": kept,
    }))
}
